"""The belly's share of the weight, tabulated per vehicle over snow depth and density.

Where a vehicle's gear sinks deeper than its ground clearance, :func:`.model.belly_equilibrium`
solves for the share f = W_b / W of the weight that the belly carries, by a root search of
about 7 steps (9 evaluations of the deep-snow sinkage of the gear and of the belly): about
0.8 us per pixel, 5-40x a pixel whose belly is clear. f depends on the snow only through
its depth h and density rho_0 (slope, substrate and chains act after it), so a map can read
it off a table of the vehicle's own solution, solved once per node by the same root search.

What is tabulated is the ratio r = f / (z_0 - c) of the share to the gap between the gear's
sinkage under the whole weight, z_0, and the clearance c: the caller knows z_0 exactly
(it decides whether the belly touches), and f = r (z_0 - c) then starts from 0 at the
belly's first touch without the kink f itself has there, where most dragging pixels of a
map lie. Below the first touch (nodes where z_0 <= c) r is continued by quadratic
extrapolation along the depth axis, so that cells next to the touch line read too.

The table (:class:`BellyTable`, built by :func:`.model.belly_table`):

* Nodes uniform in u = h / (h + 1 m) (:data:`DEPTH_NODES`, from h = 0 to the deepest valid
  snow, 50 m: steps of 1.5-3 % of h where bellies drag, 0.5-5 m) and in rho_0
  (:data:`DENSITY_NODES`, 20-916 kg/m^3 in steps of 7 kg/m^3), read by bicubic Lagrange
  interpolation (:mod:`snowmap.physics.interpolation`).
* A cell is read only where the interpolation is known good: its 4 x 4 nodes all have r
  (none high-centred, f = 1, the other kink of f), none of them across a kink of the
  sinkages (the fitted depth of 64 cm for the bounded sinkage, where its slope with depth
  drops; the densities at which Eq. 9 compacts nothing under the gear's or the belly's
  width), and the f it gives agrees within :data:`TOLERANCE` with the root search at the
  cell's centre (where the error of a cubic between its nodes peaks) or, in cells that use
  continued nodes, at 25 points over the cell, its edges and corners included; where the
  belly touches there. Elsewhere (the legacy model too, whose tracked sinkage steps with
  pressure) the pixel is solved as before.

What it changes: f within about :data:`TOLERANCE` (1e-5) of the root search, whose own
tolerance (1e-7 m on the sinkages) leaves f uncertain by up to about 1e-5 where the
sinkages change slowly with f (measured between the checked points: tests/physics/
test_belly_table.py); the sinkage, the resistances and the speed then follow from that f by
the same equations. For a 200 kN vehicle 1e-5 of the weight is 2 N of drawbar. Fitted on
nothing: the table is the model's own solution at its nodes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from snowmap.codes import MODEL_UPDATED
from snowmap.physics.interpolation import cubic_weights
from snowmap.physics.snow import MAX_SNOW_DEPTH_M

DEPTH_NODES = 257
DENSITY_NODES = 129
DEPTH_SCALE_M = 1.0  # u = h / (h + DEPTH_SCALE_M)
DENSITY_FIRST_KG_M3 = 20.0
DENSITY_STEP_KG_M3 = 7.0  # to 916 kg/m^3, about ice (917)
_DEPTH_STEP = MAX_SNOW_DEPTH_M / (MAX_SNOW_DEPTH_M + DEPTH_SCALE_M) / (DEPTH_NODES - 1)
TOLERANCE = 1e-5  # on f [-], checked at the centre of every cell read


# The planes of a BellyTable's nodes array.
RATIO, READABLE, KEY = 0, 1, 2


class BellyTable(NamedTuple):
    """A vehicle's belly share f(h, rho_0) for one model and sinkage code.

    nodes      float64 (3, DEPTH_NODES, DENSITY_NODES), three planes:
               RATIO: r = f / (z_0 - c) at the nodes [1/m], NaN where there is none;
               READABLE: 1.0 where the cell from node (i, j) to (i + 1, j + 1) is read off
               the table, 0.0 where it is solved;
               KEY: in its first row, the fields of the VehicleParams it was built for that
               the belly's share depends on (:func:`vehicle_key`), 0.0 elsewhere
    model      ``codes.MODEL_*`` it was built for (the legacy model's table reads nothing)
    sinkage    ``codes.SINKAGE_*`` it was built for

    One array: a map reads the table once per dragging pixel, and numba counts a reference
    to each array of the tuple at each read; with three arrays (r, the cells, the vehicle
    key) that was 40 ns of the 57 a read took, with one 2 ns (measured). A tuple of floats
    for the key would do too, but numba's parallel loops take no tuple nested in a tuple.
    """

    nodes: np.ndarray
    model: int
    sinkage: int

    @property
    def ratio(self) -> np.ndarray:
        """r at the nodes [1/m]."""
        return self.nodes[RATIO]

    @property
    def readable(self) -> np.ndarray:
        """Whether each cell is read off the table (bool)."""
        return self.nodes[READABLE] != 0.0


_KEY_FIELDS = ("kind", "weight_n", "contact_pressure_kpa", "width_m", "footing_area_m2",
               "ground_clearance_m", "belly_width_m", "belly_length_m")


def vehicle_key(vehicle) -> np.ndarray:
    """The fields of a VehicleParams that the belly's share depends on, as a table keeps
    them."""
    return np.array([getattr(vehicle, name) for name in _KEY_FIELDS], np.float64)


def make_table(ratio, readable, vehicle, model, sinkage) -> BellyTable:
    """A :class:`BellyTable` of r and the readable cells (arrays (DEPTH_NODES,
    DENSITY_NODES)) for ``vehicle`` (VehicleParams), a model and a sinkage code."""
    nodes = np.zeros((3, DEPTH_NODES, DENSITY_NODES))
    nodes[RATIO], nodes[READABLE] = ratio, readable
    nodes[KEY, 0, :len(_KEY_FIELDS)] = vehicle_key(vehicle)
    return BellyTable(nodes, int(model), int(sinkage))


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _built_for(nodes, vehicle):
    """Whether a table's ``nodes`` hold the :func:`vehicle_key` of ``vehicle`` (the fields
    in the order of :data:`_KEY_FIELDS`: numba reads a record's fields by name only)."""
    return (nodes[KEY, 0, 0] == vehicle.kind and nodes[KEY, 0, 1] == vehicle.weight_n
            and nodes[KEY, 0, 2] == vehicle.contact_pressure_kpa
            and nodes[KEY, 0, 3] == vehicle.width_m
            and nodes[KEY, 0, 4] == vehicle.footing_area_m2
            and nodes[KEY, 0, 5] == vehicle.ground_clearance_m
            and nodes[KEY, 0, 6] == vehicle.belly_width_m
            and nodes[KEY, 0, 7] == vehicle.belly_length_m)


def node_depth(position):
    """Snow depth h [m] at (fractional) node positions of the depth axis (numpy)."""
    u = position * _DEPTH_STEP
    return DEPTH_SCALE_M * u / (1.0 - u)


def node_density(position):
    """Snow density rho_0 [kg/m^3] at (fractional) node positions of the density axis
    (numpy)."""
    return DENSITY_FIRST_KG_M3 + position * DENSITY_STEP_KG_M3


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def interpolated_ratio(ratio, i, j, t, s):
    """Bicubic r at offsets (t, s) from node (i, j), from nodes i - 1 .. i + 2, j - 1 .. j + 2."""
    a0, a1, a2, a3 = cubic_weights(t)
    b0, b1, b2, b3 = cubic_weights(s)
    total = 0.0
    for k, a in enumerate((a0, a1, a2, a3)):
        # Indexed, not a row view: a view per row costs a reference count each.
        r = i - 1 + k
        total += a * (b0 * ratio[r, j - 1] + b1 * ratio[r, j] + b2 * ratio[r, j + 1]
                      + b3 * ratio[r, j + 2])
    return total


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def tabulated_belly_fraction(depth_m, density_kg_m3, gap_m, model, vehicle, sinkage, table):
    """The belly's share f of the weight read off a vehicle's table, or NaN where it is not.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    gap_m : float
        z_0 - c [m], > 0: how far the gear's sinkage under the whole weight passes the
        ground clearance.
    model, vehicle, sinkage
        ``codes.MODEL_*``, VehicleParams and ``codes.SINKAGE_*`` of the caller: a table
        built for others reads nothing.
    table : BellyTable

    Returns
    -------
    float
        f = r (z_0 - c) [-] within :data:`TOLERANCE` of :func:`.model.belly_equilibrium`'s
        root search, or NaN where the cell is not readable or f reaches 1 (the caller
        solves).
    """
    nodes = table.nodes
    if not (model == MODEL_UPDATED and table.model == model and table.sinkage == sinkage
            and _built_for(nodes, vehicle)):
        return np.nan
    p = depth_m / (depth_m + DEPTH_SCALE_M) * (1.0 / _DEPTH_STEP)
    q = (density_kg_m3 - DENSITY_FIRST_KG_M3) * (1.0 / DENSITY_STEP_KG_M3)
    # Cells with a node on each side: i - 1 and i + 2 exist (NaN fails both tests).
    if not (1.0 <= p < DEPTH_NODES - 2 and 1.0 <= q < DENSITY_NODES - 2):
        return np.nan
    i, j = int(p), int(q)
    if nodes[READABLE, i, j] == 0.0:
        return np.nan
    f = interpolated_ratio(nodes[RATIO], i, j, p - i, q - j) * gap_m
    return f if f < 1.0 else np.nan
