"""The NRMM snow mobility model at one point: sinkage, forces, GO/NOGO and speed.

:func:`nrmm_point` is the one entry point ``snowmap point`` calls; the raster kernels call its
two halves, :func:`nrmm_base` and :func:`nrmm_with_chains`, so that comparing chain scenarios
computes the sinkage and resistances once. It chains the equations of :mod:`.sinkage`,
:mod:`.resistance`, :mod:`.traction`, :mod:`.speed` and :mod:`.validity` for one vehicle, one
snow column and one scenario.

Decisions made here:

* Disturbed snow and bare ice are not compacted: sinkage and snow motion resistance are 0.
* The vehicle's nominal contact pressure (``contact_pressure_kpa``) serves as both the
  legacy P_max of Eq. 3 and the updated P_c of Eq. 11; vehicle files carry no peak value.
  A mean maximum pressure (Rowland 1972 for tracks, Maclaurin 1997 for wheels) is not
  used: Rowland's needs the road-wheel count and diameter and the track pitch, Maclaurin's
  the tire deflection, and the vehicle files carry none of them. Among the shipped vehicles
  it would change a legacy result only for the M1 (Rowland's MMP about 240 kPa with seven
  0.64 m road wheels and a 0.19 m pitch, recalled values, so rho_f 550 instead of 500
  kg/m^3); the M113's (about 113 kPa) stays in the same class. The updated model's P_c
  range (13.3-413.7 kPa, 13.3 being an over-snow carrier's nominal pressure) suggests it
  was fitted on nominal pressures too.
* N_a of Eq. 25 is 1 for a tracked vehicle: [1] fitted Eq. 25 on 2-5 "axles" with tracked
  vehicles among the data without saying how it counted them; N_a = 1 reproduces the
  snow part of CRM-1's M113 run best (1,427 N against 1,681 N; N_a = 2 would give 2,854 N),
  and the ``mr_axles`` validity bit flags it as an extrapolation.
* Tracked traction on slopes (tan phi_u = 0.3533, calibrated on CRM-1 cases 1-2) has been
  checked only against CRM-1 itself (an M113 NOGO on 30 deg); no published tracked-vehicle
  gradeability in snow was at hand to check the Bv206's limit (about 17 deg in 1.45 m of
  213 kg/m^3 snow, where its belly drags).
* ``out_of_range`` flags only undisturbed snow, the one case the fitted sinkage and MR
  models are used for.
* Deep snow: the updated sinkage keeps Eqs. 9-11 to the fitted depth (64 cm) and bounds
  them below it by the pressure bulb of one footing (a tire patch or a track,
  :func:`.sinkage.compaction_layer_depths`), unless ``sinkage`` is
  ``codes.SINKAGE_UNBOUNDED`` (the seed's form over the whole column). The legacy model
  stays as published (Eq. 2 over the whole column).
* Belly: when the gear sinks deeper than the ground clearance, the belly takes a share W_b
  of the weight (:func:`belly_equilibrium`, :mod:`.belly`) and drags; the gear's traction
  and rolling resistance are those of W - W_b, and the belly drag joins the total
  resistance. Speed and drawbar change continuously as the sinkage crosses the clearance.
  NOGO is reason BELLY when the belly touches the snow and traction no longer exceeds the
  resistance (high-centred), reason TRACTION when it is clear of the snow.
* A wheel's contact pressure is its inflation pressure: when the belly unloads a tire, its
  patch shrinks at the same pressure (so its sinkage in the fitted range stays); a track
  keeps its area and its pressure falls with its load.
* The legacy model has no asymptotic sinkage; its mass-conservation sinkage (Eq. 2) is
  already the fully compacted state and is reported as ``max_sinkage_m`` too.
* A depth of 0 is snow-free ground (unless the surface is ice): no sinkage, no snow
  resistance, the substrate's own traction (:func:`.traction.bare_ground_traction`), and
  the density is not used (it may be NaN, as SWE / depth is for a snow-free pixel). Snow
  thinner than 3.5 cm (the shallowest of the fitted data) blends the bare ground's peak
  traction linearly into the snow's, so the traction is continuous at h = 0 (it used to
  fall from 0.6 W to the snow's Mohr-Coulomb value at the first millimetre).

[1] "Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL (the NRMM snow seed).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numba
import numpy as np
from numba import njit

from snowmap.codes import (
    KIND_WHEELED,
    MODEL_LEGACY,
    MODEL_UPDATED,
    REASON_BELLY,
    REASON_GO,
    REASON_INVALID,
    REASON_TRACTION,
    SINKAGE_BOUNDED,
    SINKAGE_BOUNDED_CLEAR,
    SINKAGE_FITTED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_ROAD,
    SUBSTRATE_SOIL,
    SURFACE_ICE,
    SURFACE_UNDISTURBED,
)
from snowmap.physics.interpolation import cubic_weights
from snowmap.physics.nrmm.belly import (
    belly_friction_drag,
    belly_front_compaction_drag,
    belly_ploughing_drag,
    belly_sinkage,
)
from snowmap.physics.nrmm.belly_table import (
    DENSITY_NODES,
    DEPTH_NODES,
    BellyTable,
    make_table,
    node_density,
    node_depth,
    tabulated_belly_fraction,
)
from snowmap.physics.nrmm.belly_table import TOLERANCE as BELLY_TABLE_TOLERANCE
from snowmap.physics.nrmm.resistance import (
    CHAIN_RESISTANCE_COEFFICIENT,
    coefficient_resistance,
    compaction_work_fraction_wong,
    contact_length_tire,
    contact_length_track,
    grade_resistance,
    motion_resistance_tracked_legacy,
    motion_resistance_updated,
    motion_resistance_wheeled_legacy,
    normal_load,
    rolling_resistance_coefficient,
)
from snowmap.physics.nrmm.sinkage import (
    FINAL_DENSITY_UPDATED_KG_M3,
    FIT_DEPTH_M,
    SIZE_CONSTANT_M,
    footing_radius,
    sinkage_legacy,
    sinkage_updated_deep,
    strength_updated,
)
from snowmap.physics.nrmm.speed import speed_power_limited
from snowmap.physics.nrmm.traction import bare_ground_traction, chain_factors, high_slip_ratio, peak_traction
from snowmap.physics.nrmm.validity import out_of_range_mask
from snowmap.physics.snow import snow_column_valid

MS_TO_KMH = 3.6
# The shallowest snow of the updated sinkage data, Sec. 3.1 of [1] (3.5-64 cm); the
# traction of thinner snow is blended with the bare ground's (see nrmm_base).
THIN_SNOW_DEPTH_M = 0.035


class NrmmResult(NamedTuple):
    """Everything :func:`nrmm_point` computes (forces in N, lengths in m).

    reason                 ``codes.REASON_*``: GO, TRACTION, BELLY or INVALID
    sinkage_m              rut depth z (Eq. 11 updated, Eq. 2 legacy) [m]
    max_sinkage_m          asymptotic sinkage z_w (Eq. 9); legacy: z itself [m]
    snow_resistance_n      snow compaction motion resistance (Eq. 25 or legacy) [N]
    chain_resistance_n     0.012 W cos(slope) of chains on packed snow or ice [N]
    slope_resistance_n     W sin(slope), negative downhill [N]
    rolling_resistance_n   hard-surface rolling resistance of the substrate [N]
    total_resistance_n     sum of the four resistances [N]
    peak_traction_n        peak gross traction, chains included [N]
    high_slip_traction_n   gross traction at high slip, chains included [N]
    gross_traction_n       usable traction: peak with traction control, else high slip [N]
    drawbar_n              gross_traction_n - total_resistance_n [N]
    drawbar_coefficient    drawbar_n / W [-]
    speed_kmh              power-limited speed, 0 when NOGO [km/h]
    belly_load_n           normal load the belly carries, W_b cos(slope) [N]; 0 when clear
    belly_drag_n           belly drag (front compaction, friction, passive), in the total [N]
    belly_penetration_m    z_b = sinkage - ground clearance, 0 when the belly is clear [m]
    out_of_range           bitmask of :mod:`.validity` ranges the inputs leave
    """

    reason: int
    sinkage_m: float
    max_sinkage_m: float
    snow_resistance_n: float
    chain_resistance_n: float
    slope_resistance_n: float
    rolling_resistance_n: float
    total_resistance_n: float
    peak_traction_n: float
    high_slip_traction_n: float
    gross_traction_n: float
    drawbar_n: float
    drawbar_coefficient: float
    speed_kmh: float
    belly_load_n: float
    belly_drag_n: float
    belly_penetration_m: float
    out_of_range: int


@njit(cache=True, nogil=True, error_model='numpy')
def inputs_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model):
    """Whether the inputs are physically possible and the codes known.

    Parameters
    ----------
    depth_m : float
        Snow depth [m]: in [0, 50] (:func:`snowmap.physics.snow.snow_column_valid`).
    density_kg_m3 : float
        Snow density [kg/m^3]: finite, in (0, 917] (917 is ice); not checked where
        the depth is 0 (snow-free ground).
    slope_rad : float
        Slope [rad]: finite, |slope| < pi/2.
    surface, substrate, model : int
        ``codes.SURFACE_*``, ``codes.SUBSTRATE_*``, ``codes.MODEL_*``.

    Returns
    -------
    bool
    """
    return (snow_column_valid(depth_m, density_kg_m3)
            and math.isfinite(slope_rad) and abs(slope_rad) < 0.5 * math.pi
            and SURFACE_UNDISTURBED <= surface <= SURFACE_ICE
            and SUBSTRATE_ROAD <= substrate <= SUBSTRATE_SOIL
            and (model == MODEL_UPDATED or model == MODEL_LEGACY))


class NrmmBase(NamedTuple):
    """The part of :func:`nrmm_point` that tire chains do not change (see its fields there).

    ``valid`` is False for invalid input (:func:`inputs_valid`); ``normal_load_n`` is
    W cos(slope) [N], the whole vehicle's (chains act on the gear's share, but their
    resistance is on it all); ``peak_traction_n`` and ``high_slip_traction_n`` are without
    chains, of the gear's share of the load; ``on_ice`` selects the ice chain factors.
    """

    valid: bool
    sinkage_m: float
    max_sinkage_m: float
    snow_resistance_n: float
    slope_resistance_n: float
    rolling_resistance_n: float
    normal_load_n: float
    peak_traction_n: float
    high_slip_traction_n: float
    belly_load_n: float
    belly_drag_n: float
    belly_penetration_m: float
    on_ice: bool
    out_of_range: int


@njit(cache=True, nogil=True, error_model='numpy')
def nrmm_point(depth_m, density_kg_m3, slope_rad, surface, substrate, chains, model, vehicle,
               sinkage=SINKAGE_BOUNDED, belly_table=None):
    """NRMM snow mobility of one vehicle at one point.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    slope_rad : float
        Slope along the direction of travel [rad], > 0 uphill, < 0 downhill.
    surface : int
        ``codes.SURFACE_UNDISTURBED | SURFACE_DISTURBED | SURFACE_ICE``.
    substrate : int
        ``codes.SUBSTRATE_ROAD | SUBSTRATE_FROZEN_GROUND | SUBSTRATE_ICE | SUBSTRATE_SOIL``.
    chains : int
        1 to fit tire chains (ignored unless ``vehicle.chains_fit``), else 0.
    model : int
        ``codes.MODEL_UPDATED`` (Eqs. 9-11, 25 of [1]) or ``codes.MODEL_LEGACY``
        (Eqs. 1-3, 12-15).
    vehicle : VehicleParams
        Flat vehicle record (:mod:`snowmap.vehicles`).
    sinkage : int, optional
        ``codes.SINKAGE_BOUNDED`` (default: the deep-snow bound below 64 cm) or
        ``codes.SINKAGE_UNBOUNDED`` (Eqs. 9-11 over the whole column); updated model only.
        The map kernels' internal ``SINKAGE_FITTED`` and ``SINKAGE_BOUNDED_CLEAR`` take the
        belly as clear (see ``snowmap.codes``).
    belly_table : BellyTable, optional
        The vehicle's :func:`belly_table` for ``model`` and ``sinkage``, as the map kernels
        and ``snowmap point`` pass it: the belly's share of the weight is read off it where
        it is readable (within 1e-5 of the root search, :mod:`.belly_table`). Without it
        the share is solved at every point (the validation does).

    Returns
    -------
    NrmmResult
        For invalid input (see :func:`inputs_valid`): reason ``REASON_INVALID``, every
        float NaN and ``out_of_range`` 0.

    Notes
    -----
    Total resistance R = snow MR + chain term + W sin(slope) + f_r (W - W_b) cos(slope)
    + belly drag. NOGO when the usable traction <= R: reason BELLY if the belly touches the
    snow, else TRACTION; otherwise speed = min(v_max, eta P / R) (v_max when R <= 0).
    It is :func:`nrmm_with_chains` of :func:`nrmm_base`: a map that compares chain
    scenarios evaluates the base once per pixel and finishes it once per scenario.
    """
    base = nrmm_base(depth_m, density_kg_m3, slope_rad, surface, substrate, model, vehicle,
                     sinkage, belly_table)
    return nrmm_with_chains(base, surface, chains, vehicle)


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def gear_sinkage(depth_m, density_kg_m3, load_fraction, model, vehicle, sinkage):
    """Sinkage of the running gear when it carries a fraction of the vehicle's weight.

    Parameters
    ----------
    depth_m, density_kg_m3, model, vehicle, sinkage
        As for :func:`nrmm_point`.
    load_fraction : float
        (W - W_b) / W [-], the share of the weight on the gear.

    Returns
    -------
    sinkage_m : float
        z [m]: Eq. 11 (updated, with the deep-snow bound) or Eq. 2 (legacy).
    max_sinkage_m : float
        z_w [m] of the sinkage (legacy: z itself).
    work_max_sinkage_m : float
        z_w [m] of the compaction work, Eq. 25 (legacy: z).
    pressure_kpa : float
        The gear's contact pressure [kPa]: a tire's stays at its inflation pressure (its
        patch shrinks with the load), a track's falls with the load (its area stays).

    Notes
    -----
    The footing of the pressure bulb is one tire patch or one track
    (``vehicle.footing_area_m2``), the tire patch scaled with the load.
    """
    wheeled = vehicle.kind == KIND_WHEELED
    pressure = vehicle.contact_pressure_kpa * (1.0 if wheeled else load_fraction)
    area = vehicle.footing_area_m2 * (load_fraction if wheeled else 1.0)
    if model == MODEL_UPDATED:
        z, z_w, z_work = sinkage_updated_deep(depth_m, density_kg_m3, vehicle.width_m,
                                              pressure, footing_radius(area), sinkage)
        return z, z_w, z_work, pressure
    z = sinkage_legacy(depth_m, density_kg_m3, pressure, vehicle.kind)
    return z, z, z, pressure


@njit(cache=True, nogil=True, error_model='numpy')
def gear_sinkage_called(depth_m, density_kg_m3, load_fraction, model, vehicle, sinkage):
    """:func:`gear_sinkage`, called rather than inlined: the belly solver evaluates it 4-8
    times, and as many inlined copies of the deep-snow sinkage were most of the map
    kernels' first compile (measured with the quadrature the tables replaced)."""
    return gear_sinkage(depth_m, density_kg_m3, load_fraction, model, vehicle, sinkage)


@njit(cache=True, nogil=True, error_model='numpy')
def _gear_sinkage_alone(depth_m, density_kg_m3, load_fraction, model, vehicle, sinkage):
    """The sinkage z of :func:`gear_sinkage` alone, called: all the belly solver's steps
    need, and LLVM drops the reads of the work depth's table (measured 61 -> 40 ns)."""
    return gear_sinkage(depth_m, density_kg_m3, load_fraction, model, vehicle, sinkage)[0]


@njit(cache=True, nogil=True, error_model='numpy')
def _belly_sinkage_called(depth_m, density_kg_m3, pressure_kpa, belly_width_m,
                          belly_radius_m, sinkage):
    """:func:`.belly.belly_sinkage`, called rather than inlined (see
    :func:`gear_sinkage_called`)."""
    return belly_sinkage(depth_m, density_kg_m3, pressure_kpa, belly_width_m, belly_radius_m,
                         sinkage)


BELLY_ITERATIONS = 60      # regula falsi (Anderson-Bjorck) steps at most; 4-6 are typical
BELLY_TOLERANCE_M = 1e-7   # the gear's and the belly's sinkages agree to 0.1 micrometre
BELLY_TABLE_CONTINUED = 4  # nodes below the first touch that a belly table continues r to


# Not inlined by numba: inlined, it made the kernels' first compile 207 s instead of 89 s
# (measured). The map kernels' passes with the belly clear (sinkage codes SINKAGE_FITTED,
# SINKAGE_BOUNDED_CLEAR) take only its first step, the gear's sinkage (nrmm_base_of_valid).
@njit(cache=True, nogil=True, error_model='numpy')
def belly_equilibrium(depth_m, density_kg_m3, model, vehicle, sinkage, belly_table=None,
                      clear_sinkage_m=math.nan):
    """How the weight splits between running gear and belly, and where both come to rest.

    Parameters
    ----------
    depth_m, density_kg_m3, model, vehicle, sinkage
        As for :func:`nrmm_point` (undisturbed snow).
    belly_table : BellyTable, optional
        The vehicle's :func:`belly_table` for ``model`` and ``sinkage``: f is read off it
        where it is readable (:func:`.belly_table.tabulated_belly_fraction`), else (and
        without it) solved.
    clear_sinkage_m : float, optional
        z_0 [m], the gear's sinkage under the whole weight (:func:`gear_sinkage` with
        ``load_fraction`` 1 and this ``sinkage``), where the caller has it: the map kernels'
        belly pass, whose earlier passes computed it with the belly taken as clear (their
        internal codes give the same number as the user's there: ``snowmap.codes``). It
        must be that number: another load or code gives a wrong equilibrium. NaN (default)
        or a value not above the clearance: computed here.

    Returns
    -------
    belly_fraction : float
        f = W_b / W [-], 0 when the belly is clear of the snow, 1 when it carries it all.
    sinkage_m, max_sinkage_m, work_max_sinkage_m, gear_pressure_kpa : float
        :func:`gear_sinkage` of the gear's share 1 - f.
    penetration_m : float
        z_b = z - c [m], the belly's penetration into the snow (0 when clear).
    belly_pressure_kpa : float
        f W / A_b [kPa].

    Notes
    -----
    Solves z_gear(1 - f) - c = z_belly(f W / A_b) for f in [0, 1] (:func:`_belly_root`);
    the belly's pressure-sinkage is the snow's own (:mod:`.belly`).
    """
    clearance = vehicle.ground_clearance_m
    z0 = clear_sinkage_m
    if not z0 > clearance:  # NaN too
        z0, zw0, zwork0, p0 = gear_sinkage_called(depth_m, density_kg_m3, 1.0, model,
                                                   vehicle, sinkage)
        if not z0 > clearance:
            return 0.0, z0, zw0, zwork0, p0, 0.0, 0.0
    f = math.nan
    if belly_table is not None:
        f = tabulated_belly_fraction(depth_m, density_kg_m3, z0 - clearance, model, vehicle,
                                     sinkage, belly_table)
    if not f == f:  # not tabulated here
        f = _belly_root(depth_m, density_kg_m3, model, vehicle, sinkage, z0 - clearance)
    z, z_w, z_work, pressure = gear_sinkage_called(depth_m, density_kg_m3, 1.0 - f, model,
                                                    vehicle, sinkage)
    belly_area = vehicle.belly_width_m * vehicle.belly_length_m
    # At the root the two agree; z - c is the gear's side (it is what a rut shows).
    return (f, z, z_w, z_work, pressure, max(z - clearance, 0.0),
            f * (vehicle.weight_n / (belly_area * 1e3)))


@njit(cache=True, nogil=True, error_model='numpy')
def _belly_root(depth_m, density_kg_m3, model, vehicle, sinkage, gap_m):
    """The belly's share f of :func:`belly_equilibrium` by a root search, where the gear's
    sinkage under the whole weight exceeds the clearance by ``gap_m`` > 0.

    Solves g(f) = z_gear(1 - f) - c - z_belly(f W / A_b) = 0 for f in [0, 1]: the gear's
    sinkage falls and the belly's rises with f, so there is one root; f = 1 when even the
    whole weight on the belly leaves the gear deeper than c (the vehicle is high-centred).
    Regula falsi with the Anderson-Bjorck step (Anderson and Bjorck, "A new high order
    method of regula falsi type for computing a root of an equation", BIT 13, 1973),
    bracketing, at most :data:`BELLY_ITERATIONS` steps, until |g| <
    :data:`BELLY_TOLERANCE_M`: the same root as the Illinois step it replaced, in about 7
    evaluations of the two sinkages instead of 9 (measured on the HEMTT in 0.7-3 m of
    100-400 kg/m^3 snow).
    """
    clearance = vehicle.ground_clearance_m
    belly_area = vehicle.belly_width_m * vehicle.belly_length_m
    belly_radius = footing_radius(belly_area)
    full_pressure = vehicle.weight_n / (belly_area * 1e3)  # belly carries W [kPa]

    # g(0) = z0 - c > 0.
    f_low, g_low = 0.0, gap_m
    g_high = (_gear_sinkage_alone(depth_m, density_kg_m3, 0.0, model, vehicle, sinkage)
              - clearance
              - _belly_sinkage_called(depth_m, density_kg_m3, full_pressure,
                                      vehicle.belly_width_m, belly_radius, sinkage))
    if not g_high < 0.0:  # high-centred: the belly carries it all
        return 1.0
    f_high = 1.0
    f = 1.0
    side = 0
    for _ in range(BELLY_ITERATIONS):
        f = (f_low * g_high - f_high * g_low) / (g_high - g_low)
        g = (_gear_sinkage_alone(depth_m, density_kg_m3, 1.0 - f, model, vehicle, sinkage)
             - clearance
             - _belly_sinkage_called(depth_m, density_kg_m3, f * full_pressure,
                                     vehicle.belly_width_m, belly_radius, sinkage))
        # Anderson-Bjorck: when one end has stayed twice, its g is scaled by
        # 1 - g / g(the end just replaced) (by 1/2, Illinois, if that is not positive).
        if g > 0.0:
            if side == 1:
                scale = 1.0 - g / g_low
                g_high *= scale if scale > 0.0 else 0.5
            f_low, g_low = f, g
            side = 1
        else:
            if side == -1:
                scale = 1.0 - g / g_high
                g_low *= scale if scale > 0.0 else 0.5
            f_high, g_high = f, g
            side = -1
        if abs(g) < BELLY_TOLERANCE_M or f_high - f_low < 1e-12:
            break
    return f


def _solved_nodes(vehicle, sinkage, depths, densities):
    """f by the root search (:func:`belly_equilibrium` without a table to read) and the gap
    z_0 - c [m] at points of the updated model (f 0 where the gap is not positive).

    Plain Python loops over the map kernels' own compiled solver and gear sinkage (an njit
    loop over them would compile both once more, about 2 s of a first map, measured),
    called through their compiled entry points: numba's dispatch types the vehicle record
    anew at every call, 4.5 us of the 5.4 a call took.
    """
    unread = unread_belly_table(vehicle, MODEL_UPDATED, sinkage)
    gear = _entry_point(gear_sinkage_called, 1.0, 1.0, 1.0, MODEL_UPDATED, vehicle, sinkage)
    # With the map kernels' argument types, z_0 (NaN) included: their compiled function.
    solve = _entry_point(belly_equilibrium, 1.0, 1.0, MODEL_UPDATED, vehicle, sinkage, unread,
                         math.nan)
    clearance = vehicle.ground_clearance_m
    fractions, gaps = np.zeros(len(depths)), np.full(len(depths), -clearance)
    for k, (depth, density) in enumerate(zip(depths.tolist(), densities.tolist())):
        if depth > clearance:  # the gear cannot sink deeper than the snow
            gaps[k] = gear(depth, density, 1.0, MODEL_UPDATED, vehicle, sinkage)[0] - clearance
            if gaps[k] > 0.0:
                fractions[k] = solve(depth, density, MODEL_UPDATED, vehicle, sinkage, unread,
                                     math.nan)[0]
    return fractions, gaps


def _entry_point(dispatcher, *args):
    """The compiled function of ``dispatcher`` for the types of ``args`` (compiled or loaded
    first), called without numba's dispatch; the plain function under NUMBA_DISABLE_JIT."""
    if not hasattr(dispatcher, "overloads"):
        return dispatcher
    signature = tuple(numba.typeof(a) for a in args)
    if signature not in dispatcher.overloads:
        dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point


def _interpolated_ratios(ratio, cells_i, cells_j, t, s):
    """:func:`.belly_table.interpolated_ratio` at offsets (t, s) in many cells (numpy, the
    same operations in the same order: the same numbers)."""
    a, b = cubic_weights.py_func(t), cubic_weights.py_func(s)
    total = 0.0
    for k in range(4):
        row = cells_i - 1 + k
        total = total + a[k] * (b[0] * ratio[row, cells_j - 1] + b[1] * ratio[row, cells_j]
                                + b[2] * ratio[row, cells_j + 1] + b[3] * ratio[row, cells_j + 2])
    return total


def _build_belly_table(vehicle, sinkage):
    """r = f / (z_0 - c) at the nodes and which cells pass the checks of :mod:`.belly_table`
    (updated model)."""
    depths = node_depth(np.arange(DEPTH_NODES, dtype=float))
    nodes_h, nodes_rho = np.meshgrid(depths, node_density(np.arange(DENSITY_NODES, dtype=float)),
                                     indexing="ij")
    f, gap = (a.reshape(nodes_h.shape)
              for a in _solved_nodes(vehicle, sinkage, nodes_h.ravel(), nodes_rho.ravel()))
    clear = ~(gap > 0.0)
    ratio = np.full(f.shape, np.nan)
    touching = ~clear & (f < 1.0)
    ratio[touching] = f[touching] / gap[touching]
    # r continued below the first touch (the gap grows with depth) by the quadratic of the
    # three nodes above it, BELLY_TABLE_CONTINUED nodes deep: a stencil reaches two nodes
    # past a touching pixel in depth, more across the touch line (which runs deeper with
    # the density); continued 8 deep, the quadratic erred by 6.6e-5 between the checked
    # points of the M1's cells (measured), 4 deep by 8.5e-6.
    for j in range(DENSITY_NODES):
        below = 0  # clear nodes met since the last touching one
        for i in range(DEPTH_NODES - 4, -1, -1):
            if not clear[i, j]:
                below = 0
                continue
            below += 1
            if below <= BELLY_TABLE_CONTINUED and np.isfinite(ratio[i + 1:i + 4, j]).all():
                ratio[i, j] = 3.0 * ratio[i + 1, j] - 3.0 * ratio[i + 2, j] + ratio[i + 3, j]
    # Candidate cells (i, j): a 4 x 4 stencil with r everywhere, not across a kink of the
    # sinkages: the fitted depth, 64 cm, and the densities at which Eq. 9 compacts nothing
    # under a footing as wide as the gear's or the belly's (z_w = 0 beyond them).
    candidate = np.zeros(ratio.shape, bool)
    candidate[1:-2, 1:-2] = np.lib.stride_tricks.sliding_window_view(
        np.isfinite(ratio), (4, 4)).all(axis=(2, 3))
    if sinkage == SINKAGE_BOUNDED:
        candidate[1:-2][(depths[:-3] < FIT_DEPTH_M) & (FIT_DEPTH_M < depths[3:])] = False
    densities = node_density(np.arange(DENSITY_NODES, dtype=float))
    for width in (vehicle.width_m, vehicle.belly_width_m):
        kink = FINAL_DENSITY_UPDATED_KG_M3 * (1.0 + SIZE_CONSTANT_M / width)
        candidate[:, 1:-2][:, (densities[:-3] < kink) & (kink < densities[3:])] = False
    cells_i, cells_j = np.nonzero(candidate)
    # Checked at the centre, where a cubic's error between its nodes peaks; where r is
    # continued (a stencil with a clear node: the extrapolation errs most at the corners)
    # at 25 points over the cell, its edges and corners included.
    continued = np.zeros(ratio.shape, bool)
    continued[1:-2, 1:-2] = np.lib.stride_tricks.sliding_window_view(
        clear, (4, 4)).any(axis=(2, 3))
    good = np.ones(cells_i.size, bool)
    quarters = (0.0, 0.25, 0.5, 0.75, 1.0)
    for t, s in [(t, s) for t in quarters for s in quarters]:
        at = (slice(None) if t == s == 0.5 else continued[cells_i, cells_j])
        f_exact, gap_exact = _solved_nodes(vehicle, sinkage, node_depth(cells_i[at] + t),
                                           node_density(cells_j[at] + s))
        read = _interpolated_ratios(ratio, cells_i[at], cells_j[at], t, s)
        good[at] &= ~(gap_exact > 0.0) | (np.abs(read * gap_exact - f_exact)
                                          <= BELLY_TABLE_TOLERANCE)
    readable = np.zeros(ratio.shape, np.uint8)
    readable[cells_i[good], cells_j[good]] = 1
    return ratio, readable


@functools.lru_cache(maxsize=64)
def belly_table(vehicle, model, sinkage) -> BellyTable:
    """The belly share table of ``vehicle`` (:mod:`.belly_table`) for a model and sinkage
    code, built once per process (0.1-0.3 s): the map kernels and ``snowmap point`` read
    the same one, so their numbers agree to the bit. The legacy model's (whose tracked
    sinkage steps with pressure) and an unknown code's read nothing."""
    if model == MODEL_UPDATED and sinkage in (SINKAGE_BOUNDED, SINKAGE_UNBOUNDED):
        return make_table(*_build_belly_table(vehicle, int(sinkage)), vehicle, model, sinkage)
    return unread_belly_table(vehicle, model, sinkage)


def belly_table_for(vehicle, model, sinkage, depths_m) -> BellyTable:
    """:func:`belly_table` where some of ``depths_m`` (snow depths [m], a block or a point)
    is deeper than the ground clearance, else :func:`unread_belly_table`: the gear sinks
    less than the snow is deep, so no belly there can touch, and no table is built for it.
    Maps and ``snowmap point`` choose alike."""
    if np.any(np.asarray(depths_m) > vehicle.ground_clearance_m):
        return belly_table(vehicle, model, sinkage)
    return unread_belly_table(vehicle, model, sinkage)


@functools.lru_cache(maxsize=64)
def unread_belly_table(vehicle, model, sinkage) -> BellyTable:
    """A :class:`.belly_table.BellyTable` with no readable cell (every belly is solved), of
    the same numba type as a built one: the same compiled functions read it."""
    return make_table(np.full((DEPTH_NODES, DENSITY_NODES), np.nan),
                      np.zeros((DEPTH_NODES, DENSITY_NODES)), vehicle, model, sinkage)


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def snow_resistance_updated(density_kg_m3, work_max_sinkage_m, pressure_kpa, vehicle):
    """Snow motion resistance of the updated model for the gear's sinkage state [N]: Eq. 25
    of [1] (:func:`.resistance.motion_resistance_updated`) with the compaction work fraction
    of Wong's pressure-sinkage law at the gear's pressure; ``work_max_sinkage_m`` is z_w of
    the work depth (:func:`gear_sinkage`). Apart from :func:`nrmm_base` for the map kernels'
    deep-snow pass, which recomputes only this and the sinkage."""
    strength = strength_updated(density_kg_m3)
    return motion_resistance_updated(vehicle.width_m, work_max_sinkage_m, strength,
                                     compaction_work_fraction_wong(pressure_kpa, strength),
                                     vehicle.axles)


# Inlined by numba into its callers: LLVM does not inline a function this large by itself,
# and the call left it opaque to the kernel's loop (a map pixel ~18 % slower, measured).
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def nrmm_base(depth_m, density_kg_m3, slope_rad, surface, substrate, model, vehicle,
              sinkage=SINKAGE_BOUNDED, belly_table=None):
    """Sinkage, belly, snow, grade and rolling resistance and chain-free traction at one point.

    Parameters are those of :func:`nrmm_point` without ``chains``.

    Returns
    -------
    NrmmBase
    """
    if not base_inputs_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model,
                             sinkage):
        nan = math.nan
        return NrmmBase(False, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, False, 0)
    return nrmm_base_of_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model,
                              vehicle, sinkage, belly_table, math.nan)


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def base_inputs_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model, sinkage):
    """Whether :func:`nrmm_base` maps these inputs: :func:`inputs_valid` and a known
    sinkage code (the user's two and the map kernels' two, ``codes.SINKAGE_*``)."""
    return (inputs_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model)
            and SINKAGE_BOUNDED <= sinkage <= SINKAGE_BOUNDED_CLEAR)


# Apart from nrmm_base for the map kernels' fast passes, which mark invalid input from
# base_inputs_valid themselves: the NaN of every field of an invalid pixel, a select per
# field in their vectorised loop, was about 1.3 ns of the fast pass's 18 a pixel on AVX2
# and of its 12 on AVX-512 (measured).
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def nrmm_base_of_valid(depth_m, density_kg_m3, slope_rad, surface, substrate, model, vehicle,
                       sinkage, belly_table, clear_sinkage_m):
    """:func:`nrmm_base` of inputs that :func:`base_inputs_valid` accepts; of others, whatever
    the arithmetic gives (not NaN, nor ``valid`` False). ``clear_sinkage_m``: as for
    :func:`belly_equilibrium` (NaN but in the map kernels' belly pass)."""
    weight = vehicle.weight_n
    width = vehicle.width_m
    wheeled = vehicle.kind == KIND_WHEELED

    z = 0.0
    max_sinkage = 0.0
    snow_mr = 0.0
    belly_fraction = 0.0
    penetration = 0.0
    belly_drag = 0.0
    out_of_range = 0
    normal = normal_load(weight, slope_rad)
    snow_free = depth_m == 0.0 and surface != SURFACE_ICE
    if surface == SURFACE_UNDISTURBED and not snow_free:
        # np.int64: a map pass passes its codes as compile-time literals, and numba would
        # compile these functions once per literal (5 s more of a first map, measured); as
        # plain ints, belly_table builds its table with the map's own compiled functions.
        if sinkage == SINKAGE_FITTED or sinkage == SINKAGE_BOUNDED_CLEAR:
            # The map kernels' passes with the belly clear: belly_equilibrium's first step.
            z, max_sinkage, work_max_sinkage, pressure = gear_sinkage_called(
                depth_m, density_kg_m3, 1.0, np.int64(model), vehicle, np.int64(sinkage))
        else:
            (belly_fraction, z, max_sinkage, work_max_sinkage, pressure, penetration,
             _) = belly_equilibrium(depth_m, density_kg_m3, np.int64(model), vehicle,
                                    np.int64(sinkage), belly_table, clear_sinkage_m)
        if model == MODEL_UPDATED:
            snow_mr = snow_resistance_updated(density_kg_m3, work_max_sinkage, pressure,
                                              vehicle)
        elif wheeled:
            snow_mr = motion_resistance_wheeled_legacy(
                depth_m, density_kg_m3, width, vehicle.tire_radius_m, z,
                vehicle.axle2_wheel_load_n, vehicle.axle3plus_wheel_load_n)
        else:
            snow_mr = motion_resistance_tracked_legacy(density_kg_m3, width, z)
        # A clear belly has no drag (each term is 0 to the bit): not computed, which keeps
        # its calls out of the map kernels' fast pass (SINKAGE_FITTED, belly clear).
        if belly_fraction > 0.0 or penetration > 0.0:
            belly_drag = (belly_front_compaction_drag(vehicle.belly_width_m, penetration,
                                                      density_kg_m3)
                          + belly_friction_drag(belly_fraction * normal)
                          + belly_ploughing_drag(vehicle.belly_width_m, penetration,
                                                 density_kg_m3))
        out_of_range = out_of_range_mask(depth_m, density_kg_m3, width,
                                         vehicle.contact_pressure_kpa, vehicle.axles,
                                         vehicle.ground_clearance_m)
    gear_share = 1.0 - belly_fraction
    gear_normal = gear_share * normal
    # A tire's patch shrinks with its load; a track's area stays.
    gear_area = vehicle.contact_area_m2 * (gear_share if wheeled else 1.0)
    # Both evaluated, then one chosen: a branch between two (peak, on_ice) pairs would
    # keep LLVM from vectorising the map kernels' loops.
    bare_peak, bare_on_ice = bare_ground_traction(substrate, normal)
    snow_peak, snow_on_ice = peak_traction(surface, substrate, density_kg_m3, gear_area,
                                           gear_normal)
    # Below the shallowest fitted snow (3.5 cm) the tread reaches through the snow to the
    # ground: the traction blends linearly from the bare ground's to the snow's, so that it
    # is continuous at h = 0 (a snow-free pixel's density may be NaN, hence the select).
    thin = min(depth_m / THIN_SNOW_DEPTH_M, 1.0) if surface != SURFACE_ICE else 1.0
    peak = bare_peak if snow_free else bare_peak + thin * (snow_peak - bare_peak)
    on_ice = bare_on_ice if snow_free else snow_on_ice
    high_slip = peak * high_slip_ratio(vehicle.kind, on_ice)
    grade = grade_resistance(weight, slope_rad)
    rolling = coefficient_resistance(rolling_resistance_coefficient(vehicle.kind, substrate),
                                     gear_normal)
    return NrmmBase(True, z, max_sinkage, snow_mr, grade, rolling, normal, peak,
                    high_slip, belly_fraction * normal, belly_drag, penetration, on_ice,
                    out_of_range)


@njit(cache=True, nogil=True, error_model='numpy')
def nrmm_with_chains(base, surface, chains, vehicle):
    """Finish :func:`nrmm_base` for one chain scenario: traction aid, verdict and speed.

    Parameters
    ----------
    base : NrmmBase
        :func:`nrmm_base` at the point.
    surface, chains, vehicle
        As for :func:`nrmm_point`.

    Returns
    -------
    NrmmResult
    """
    if not base.valid:
        nan = math.nan
        return NrmmResult(REASON_INVALID, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                          nan, nan, nan, nan, nan, nan, 0)
    weight = vehicle.weight_n
    peak = base.peak_traction_n
    high_slip = base.high_slip_traction_n
    chain_mr = 0.0
    if chains != 0 and vehicle.chains_fit != 0:
        peak_factor, high_slip_factor = chain_factors(
            base.on_ice, vehicle.chain_peak_snow, vehicle.chain_high_slip_snow,
            vehicle.chain_peak_ice, vehicle.chain_high_slip_ice)
        peak *= peak_factor
        high_slip *= high_slip_factor
        if surface != SURFACE_UNDISTURBED:  # [1] Sec. 2.3: on packed snow or ice only
            chain_mr = coefficient_resistance(CHAIN_RESISTANCE_COEFFICIENT, base.normal_load_n)
    usable = peak if vehicle.traction_control != 0 else high_slip

    grade = base.slope_resistance_n
    rolling = base.rolling_resistance_n
    total = base.snow_resistance_n + chain_mr + grade + rolling + base.belly_drag_n
    drawbar = usable - total

    if usable > total:
        reason = REASON_GO
    # The belly touches where it carries load (its penetration is 0 on snow it cannot
    # compact: denser than Eq. 9's compacted state under its width).
    elif base.belly_penetration_m > 0.0 or base.belly_load_n > 0.0:
        reason = REASON_BELLY
    else:
        reason = REASON_TRACTION
    speed = 0.0
    if reason == REASON_GO:
        speed = speed_power_limited(vehicle.power_w, vehicle.driveline_efficiency, total,
                                    vehicle.max_speed_ms) * MS_TO_KMH
    return NrmmResult(reason, base.sinkage_m, base.max_sinkage_m, base.snow_resistance_n,
                      chain_mr, grade, rolling, total, peak, high_slip, usable, drawbar,
                      drawbar / weight, speed, base.belly_load_n, base.belly_drag_n,
                      base.belly_penetration_m, base.out_of_range)


@njit(cache=True, nogil=True, error_model='numpy')
def contact_length(vehicle, sinkage_m):
    """Ground contact length of a vehicle at a sinkage: tire (Eq. 14) or leading track (Eq. 15).

    Parameters
    ----------
    vehicle : VehicleParams
    sinkage_m : float
        Sinkage z [m].

    Returns
    -------
    float
        Contact length a [m]. A diagnostic of ``snowmap point``: the legacy motion
        resistance computes its own, and the maps do not need it.
    """
    if vehicle.kind == KIND_WHEELED:
        return contact_length_tire(vehicle.tire_radius_m, sinkage_m)
    return contact_length_track(sinkage_m)
