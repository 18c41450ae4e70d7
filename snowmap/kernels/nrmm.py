"""The NRMM vehicle kernel: the NRMM snow model over aligned numpy blocks.

A kernel owns no physics constants and knows nothing of files, CRSs or dask. The block
engine, the dask engine and the xarray API all call it, and it calls the same scalar
functions as ``snowmap point`` (:func:`~snowmap.physics.nrmm.model.nrmm_point` is
:func:`nrmm_base` then :func:`nrmm_with_chains`), which is why their results agree to the
last bit.

Conventions for the output blocks (:data:`FLOAT_PRODUCTS`, :data:`CODE_PRODUCTS`):
- NaN in depth, slope or (under a possible snow depth, > 0) density means nodata: every
  float output is NaN, ``nogo`` is ``NOGO_NODATA`` and ``reason`` is ``REASON_NODATA``.
- A physically impossible input (negative or infinite depth, density outside (0, 917])
  is nodata in every band except ``reason``, which records ``REASON_INVALID``.
- A NOGO pixel has speed 0 km/h; its other bands keep their physical values.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit

from snowmap.catalogue import BELLY_DRAG, DRAWBAR, NOGO, REASON_NRMM, RESISTANCE, SINKAGE, SPEED, VALID_RANGE
from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    NOGO_GO,
    NOGO_NODATA,
    NOGO_NOGO,
    REASON_GO,
    REASON_INVALID,
    REASON_NODATA,
    SINKAGE_BOUNDED,
    SINKAGE_BOUNDED_CLEAR,
    SINKAGE_FITTED,
    SINKAGE_UNBOUNDED,
    SURFACE_UNDISTURBED,
)
from snowmap.kernels.common import NO_CLASSES, VALID_NODATA, is_nodata, run_rows
from snowmap.physics.nrmm.model import (
    NrmmBase,
    base_inputs_valid,
    belly_table_for,
    gear_sinkage,
    nrmm_base_of_valid,
    nrmm_with_chains,
    snow_resistance_updated,
    unread_belly_table,
)
from snowmap.physics.nrmm.sinkage import FIT_DEPTH_M
from snowmap.physics.vectorise import assume, compile_vectorised

# The kernel's output bands, in the order of its two stacks (float32 bands, uint8 bands).
FLOAT_PRODUCTS = (SPEED, SINKAGE, RESISTANCE, DRAWBAR, BELLY_DRAG)
CODE_PRODUCTS = (NOGO, REASON_NRMM, VALID_RANGE)
PRODUCTS = FLOAT_PRODUCTS + CODE_PRODUCTS
# Band indexes (numba reads module-level ints as constants).
_SPEED, _SINKAGE, _RESISTANCE, _DRAWBAR, _BELLY_DRAG = (
    FLOAT_PRODUCTS.index(p) for p in (SPEED, SINKAGE, RESISTANCE, DRAWBAR, BELLY_DRAG))
_NOGO, _REASON, _VALID = (CODE_PRODUCTS.index(p) for p in (NOGO, REASON_NRMM, VALID_RANGE))

# Between its base pass and its scenario passes a row keeps every NrmmBase field but
# ``valid`` (the pixel status says it), floats in one scratch array and the integer
# fields, pixel status and surface code in another (see _base_fields, test_kernels).
KEPT_FLOAT_FIELDS = ("sinkage_m", "max_sinkage_m", "snow_resistance_n", "slope_resistance_n",
                     "rolling_resistance_n", "normal_load_n", "peak_traction_n",
                     "high_slip_traction_n", "belly_load_n", "belly_drag_n",
                     "belly_penetration_m")
KEPT_FLAG_FIELDS = ("on_ice", "out_of_range")
_BELLY_DRAG_ROW = KEPT_FLOAT_FIELDS.index("belly_drag_n")
_SINKAGE_ROW = KEPT_FLOAT_FIELDS.index("sinkage_m")
_MAX_SINKAGE_ROW = KEPT_FLOAT_FIELDS.index("max_sinkage_m")
_SNOW_MR_ROW = KEPT_FLOAT_FIELDS.index("snow_resistance_n")


def nrmm_kernel(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
                default_substrate, chains, model, vehicle, floats, codes, sinkage=SINKAGE_BOUNDED):
    """Run :func:`~snowmap.physics.nrmm.model.nrmm_point` over a block, for each chain scenario.

    Per pixel :func:`~snowmap.physics.nrmm.model.nrmm_base` runs once and
    :func:`~snowmap.physics.nrmm.model.nrmm_with_chains` once per scenario, which is
    ``nrmm_point`` for each, to the last bit (an unknown model code makes every pixel that
    is not nodata invalid input, as ``nrmm_point`` does). The numba kernel behind it,
    :func:`map_kernel` of the model and sinkage code, is compiled vectorised
    (:func:`~snowmap.physics.vectorise.compile_vectorised`).

    Parameters
    ----------
    depth_m, density_kg_m3, slope_rad : 2-D float64 arrays
        Snow depth [m], initial snow density [kg/m^3], slope in the direction of travel
        [rad] (positive uphill). NaN is nodata.
    surface, substrate : 2-D int8 arrays or empty arrays
        Class rasters (``snowmap.codes``); negative or absent means the scenario default.
    default_surface, default_substrate, model : int
        Scenario values.
    chains : 1-D int64 array
        The ``chains`` flag (0 or 1) of each scenario.
    vehicle : VehicleParams
    floats : float32 array (scenario, len(FLOAT_PRODUCTS), row, column)
        Filled in place with :data:`FLOAT_PRODUCTS`: speed [km/h], sinkage [m],
        total resistance [N], drawbar coefficient [-], belly drag [N].
    codes : uint8 array (scenario, len(CODE_PRODUCTS), row, column)
        Filled in place with :data:`CODE_PRODUCTS`: nogo, reason, valid_range.
    sinkage : int
        ``codes.SINKAGE_*``, the deep-snow sinkage of the updated model.

    The belly's share of the weight comes from the vehicle's
    :func:`~snowmap.physics.nrmm.model.belly_table`, built once per process, as for
    ``snowmap point``; a block whose snow is nowhere deeper than the ground clearance (the
    gear cannot reach it) reads none and builds none.
    """
    kernel = map_kernel(model, sinkage)
    unread = unread_belly_table(vehicle, model, sinkage)
    args = (depth_m, density_kg_m3, slope_rad, surface, substrate, np.int64(default_surface),
            np.int64(default_substrate), chains, vehicle, unread, floats, codes)
    # Compiled before the table is built: the build calls the kernel's solver, which the
    # kernel's compile should be the one to compile (under the forced vector width).
    compile_vectorised(kernel, args + (0, 1))
    args = args[:9] + (belly_table_for(vehicle, model, sinkage, depth_m),) + args[10:]
    run_rows(kernel, depth_m.shape[0], *args)


def map_kernel(model, sinkage):
    """The numba kernel of :func:`nrmm_kernel` for a model and a sinkage code (``codes``):
    the one dispatcher a map of them compiles, and whose numba cache entry tells whether a
    first map will (``NrmmFamily.map_kernel_for``)."""
    known = (model in (MODEL_UPDATED, MODEL_LEGACY)
             and sinkage in (SINKAGE_BOUNDED, SINKAGE_UNBOUNDED, SINKAGE_FITTED))
    # Every unknown code maps to invalid input alike: one kernel serves them all.
    return _kernel_for(int(model), int(sinkage)) if known else _kernel_for(-1, -1)


# Threads of Python's, as the rover kernel's, not numba's prange: a parallel loop compiles
# the whole kernel twice more (its gufunc and its caller), which was about a fifth of the
# map kernels' first compile (24 -> 21 s CPU without, measured).
@functools.cache
def _kernel_for(model, sinkage):
    """The kernel of :func:`map_kernel`, compiled with ``model`` and ``sinkage`` as
    constants: numba then types and compiles only the passes and the physics of that model
    and code (one kernel for both models compiled the other model's fast pass and physics
    too, about 1.5 s CPU of an updated map's first compile, measured)."""
    # error_model as the row it inlines: numba compiles a numpy allocation once per error
    # model, and the passes' are numpy's.
    @njit(cache=True, nogil=True, error_model='numpy')
    def kernel(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
               default_substrate, chains, vehicle, table, floats, codes, first, step):
        """Rows ``first``, ``first + step``, ... of :func:`nrmm_kernel`."""
        ny, nx = depth_m.shape
        absent = np.full(nx, -1, np.int8)  # the row of an absent class raster
        for i in range(first, ny, step):
            _nrmm_row(depth_m[i], density_kg_m3[i], slope_rad[i],
                      surface[i] if surface.size else absent,
                      substrate[i] if substrate.size else absent,
                      default_surface, default_substrate, chains, model, vehicle, floats,
                      codes, i, sinkage, table)
    return kernel


# What the base pass of a row tells its scenario passes about a pixel, and its row in the
# pass's integer scratch array (see _base_fields).
_PIXEL_OK, _PIXEL_NODATA, _PIXEL_INVALID = 0, 1, 2
_STATUS_ROW = len(KEPT_FLAG_FIELDS)
_SURFACE_ROW = _STATUS_ROW + 1


# error_model='numpy' here and in the passes: a division by zero gives inf or NaN instead
# of raising, which keeps the loops free of exits, so that LLVM vectorises them. The row and
# its base pass are inlined into their caller: numba links and re-optimises every callee
# into each caller, so each level of calls over the passes costs a compile of them all
# (two levels fewer: the map kernel's first compile 21 -> 18 s CPU, measured).
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _nrmm_row(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
              default_substrate, chains, model, vehicle, floats, codes, i, sinkage, table):
    """Row ``i`` of :func:`nrmm_kernel`: the base passes, then a pass per chain scenario.

    Each pass but the belly one is a loop of branch-free arithmetic, over the row or (the
    deep-snow pass's :func:`_deep_columns`) its deep pixels gathered into columns, which
    LLVM vectorises (see :func:`run_nrmm_block`).
    Between them the row's NrmmBase is kept field by field, in the rows of two scratch
    arrays (:func:`_base_fields`).
    """
    nx = depth_m.size
    # uint16: the out_of_range mask has a bit per fitted range, 9 of them.
    floats_kept = np.empty((len(KEPT_FLOAT_FIELDS), nx))
    flags_kept = np.empty((len(KEPT_FLAG_FIELDS) + 2, nx), np.uint16)
    _base_row(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
              default_substrate, model, vehicle, floats_kept, flags_kept, sinkage, table)
    for k in range(chains.size):
        _scenario_pass(chains[k], vehicle, floats_kept, flags_kept, floats, codes, k, i)
        _belly_drag_pass(floats_kept, flags_kept, floats[k, _BELLY_DRAG, i])


@njit(cache=True, nogil=True)
def _belly_drag_pass(floats_kept, flags_kept, out):
    """The belly drag band of one scenario: the base pass's, which chains do not change.

    Apart from :func:`_scenario_pass`: an eighth output band there keeps LLVM from
    vectorising its loop (measured).
    """
    belly_drag = floats_kept[_BELLY_DRAG_ROW]
    status = flags_kept[_STATUS_ROW]
    for j in range(status.size):
        out[j] = belly_drag[j] if status[j] == _PIXEL_OK else np.nan


@njit(cache=True, nogil=True)
def _base_fields(floats_kept, flags_kept):
    """The kept NrmmBase fields of a row as 1-D arrays (:data:`KEPT_FLOAT_FIELDS`,
    :data:`KEPT_FLAG_FIELDS`), then the pixels' ``_PIXEL_*`` status and surface codes.

    Both passes unpack them before their loop: an array read from a tuple inside the loop
    would cost reference counting, a call, per pixel.
    """
    return (floats_kept[0], floats_kept[1], floats_kept[2], floats_kept[3], floats_kept[4],
            floats_kept[5], floats_kept[6], floats_kept[7], floats_kept[8], floats_kept[9],
            floats_kept[10], flags_kept[0], flags_kept[1], flags_kept[_STATUS_ROW],
            flags_kept[_SURFACE_ROW])


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _base_row(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
              default_substrate, model, vehicle, floats_kept, flags_kept, sinkage, table):
    """:func:`~snowmap.physics.nrmm.model.nrmm_base` over a row, into the scratch arrays.

    The deep-snow physics (the bounded sinkage's tables, the belly's root search) would keep a
    loop over the row from vectorising, and few pixels need it; so, in up to three passes:
    the fast pass, nrmm_base with ``codes.SINKAGE_FITTED`` (Eqs. 9-11 over the column, the
    belly clear), vectorised, over the whole row; for the bounded updated model the pass
    of :func:`_deep_snow_pass` over the undisturbed snow deeper than the fitted 64 cm,
    vectorised over those pixels gathered; then :func:`_belly_pass`, scalar, where the gear
    sinks deeper than its ground clearance. Their results are
    nrmm_base's with ``sinkage`` and ``table`` to the last bit (tests/test_kernels.py). An
    unknown model or sinkage code makes every pixel that is not nodata invalid input.
    """
    if not (sinkage == SINKAGE_BOUNDED or sinkage == SINKAGE_UNBOUNDED
            or sinkage == SINKAGE_FITTED):
        _unknown_code_pass(depth_m, density_kg_m3, slope_rad, flags_kept)
    elif model == MODEL_UPDATED:
        _fast_pass_updated(depth_m, density_kg_m3, slope_rad, surface, substrate,
                           default_surface, default_substrate, vehicle, table, floats_kept,
                           flags_kept)
        if sinkage == SINKAGE_BOUNDED:
            _deep_snow_pass(depth_m, density_kg_m3, vehicle, floats_kept, flags_kept)
        _belly_pass_updated(depth_m, density_kg_m3, slope_rad, substrate, default_substrate,
                            vehicle, floats_kept, flags_kept, np.int64(sinkage), table)
    elif model == MODEL_LEGACY:
        _fast_pass_legacy(depth_m, density_kg_m3, slope_rad, surface, substrate,
                          default_surface, default_substrate, vehicle, table, floats_kept,
                          flags_kept)
        _belly_pass_legacy(depth_m, density_kg_m3, slope_rad, substrate, default_substrate,
                           vehicle, floats_kept, flags_kept, np.int64(sinkage), table)
    else:
        _unknown_code_pass(depth_m, density_kg_m3, slope_rad, flags_kept)


def _fast_pass_for(model):
    """A vectorised base pass of a row for one model: nrmm_base with the internal sinkage
    code ``codes.SINKAGE_FITTED`` (Eqs. 9-11 over the column, the belly clear), compiled with
    the model and the code as constants: its part for valid input (``nrmm_base_of_valid``),
    the pixel status from ``base_inputs_valid``.

    With them fixed, LLVM drops the other model's code (the legacy model's pow and acos
    calls would keep the updated model's loop from vectorising) and, once it has inlined
    the gear's sinkage (nrmm_base's call for this code), the table reads of the bounded
    sinkage and the belly's root search.
    """
    sinkage_code = SINKAGE_FITTED

    @njit(cache=True, nogil=True, error_model='numpy')
    def fast_pass(depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
                  default_substrate, vehicle, table, floats_kept, flags_kept):
        (sinkage, max_sinkage, snow_mr, grade, rolling, normal, peak, high_slip, belly_load,
         belly_drag, penetration, on_ice, out_of_range, status,
         surf) = _base_fields(floats_kept, flags_kept)
        for j in range(depth_m.size):
            d, rho, s = depth_m[j], density_kg_m3[j], slope_rad[j]
            surf[j] = default_surface if surface[j] < 0 else surface[j]
            sub = default_substrate if substrate[j] < 0 else substrate[j]
            # Every pixel is computed (an invalid one to fields the status makes unread) and
            # marked: a loop with no way out of it vectorises. The belly table is not read
            # with this code; passed, so that the solver's function compiles once for every
            # pass (a second typing of it cost ~4 s).
            b = nrmm_base_of_valid(d, rho, s, surf[j], sub, model, vehicle, sinkage_code,
                                   table, np.nan)
            status[j] = (_PIXEL_NODATA if is_nodata(d, rho, s)
                         else _PIXEL_OK if base_inputs_valid(d, rho, s, surf[j], sub, model,
                                                             sinkage_code)
                         else _PIXEL_INVALID)
            sinkage[j] = b.sinkage_m
            max_sinkage[j] = b.max_sinkage_m
            snow_mr[j] = b.snow_resistance_n
            grade[j] = b.slope_resistance_n
            rolling[j] = b.rolling_resistance_n
            normal[j] = b.normal_load_n
            peak[j] = b.peak_traction_n
            high_slip[j] = b.high_slip_traction_n
            belly_load[j] = b.belly_load_n
            belly_drag[j] = b.belly_drag_n
            penetration[j] = b.belly_penetration_m
            on_ice[j] = b.on_ice
            out_of_range[j] = b.out_of_range
    return fast_pass


_fast_pass_updated = _fast_pass_for(MODEL_UPDATED)
_fast_pass_legacy = _fast_pass_for(MODEL_LEGACY)


@njit(cache=True, nogil=True, error_model='numpy')
def _deep_snow_pass(depth_m, density_kg_m3, vehicle, floats_kept, flags_kept):
    """After the fast pass, bounded updated model: where undisturbed snow is deeper than the
    fitted 64 cm, the belly-clear sinkage (SINKAGE_BOUNDED_CLEAR) overwrites the fast pass's
    three fields that the bound changes: the sinkage, its asymptote and the snow motion
    resistance (the rest of nrmm_base does not depend on the sinkage while the belly is
    clear; tests/test_kernels.py checks every product against the point model).

    The deep pixels are gathered into contiguous columns, computed there by the vectorised
    loop of :func:`_deep_columns` and scattered back. The belly stays clear here:
    :func:`_belly_pass` recomputes the pixels where it is not.
    """
    status, surf = flags_kept[_STATUS_ROW], flags_kept[_SURFACE_ROW]
    sinkage, max_sinkage = floats_kept[_SINKAGE_ROW], floats_kept[_MAX_SINKAGE_ROW]
    snow_mr = floats_kept[_SNOW_MR_ROW]
    nx = status.size
    where = np.empty(nx, np.int64)
    columns = np.empty((5, nx))  # depth, density in; sinkage, asymptote, resistance out
    n = 0
    for j in range(nx):
        if (status[j] == _PIXEL_OK and surf[j] == SURFACE_UNDISTURBED
                and depth_m[j] > FIT_DEPTH_M):
            where[n] = j
            columns[0, n] = depth_m[j]
            columns[1, n] = density_kg_m3[j]
            n += 1
    if n == 0:
        return
    _deep_columns(columns[0, :n], columns[1, :n], vehicle, columns[2, :n], columns[3, :n],
                  columns[4, :n])
    for m in range(n):
        j = where[m]
        sinkage[j], max_sinkage[j], snow_mr[j] = columns[2, m], columns[3, m], columns[4, m]


@njit(cache=True, nogil=True, error_model='numpy')
def _deep_columns(depth_m, density_kg_m3, vehicle, sinkage, max_sinkage, snow_mr):
    """The three fields of :func:`_deep_snow_pass` for columns of undisturbed snow deeper
    than the fitted 64 cm (every ``depth_m`` must be: see below), belly clear: nrmm_base's
    with SINKAGE_BOUNDED_CLEAR, the gear's sinkage and its snow motion resistance, one pixel
    per element of the 1-D arrays.

    A loop that LLVM vectorises (forced, :func:`~snowmap.physics.vectorise.compile_vectorised`):
    the gear's sinkage is inlined with its pressure-bulb table reads (gathers on AVX-512),
    and the arrays are indexed with unsigned ints. With a signed index LLVM kept numba's
    wrap-around of negative indexes in the loop: its loads and stores became gathers and
    scatters, and its runtime overlap checks covered each array's wrapped range too (from
    its end on), which meets the next row of a 2-D array or the next allocation, so the
    loop ran its scalar copy: 70 ns a pixel against 22 (AVX-512, one thread, measured). The
    depth is assumed deeper than 64 cm (:func:`~snowmap.physics.vectorise.assume`), which
    drops the bound's test for it: on AVX2 the table reads it guarded were a test and a
    branch per lane (68 against 31 ns a pixel with NUMBA_CPU_NAME=haswell, measured).
    """
    code = np.int64(SINKAGE_BOUNDED_CLEAR)  # an int64, not a literal, as nrmm_base passes codes
    for k in range(depth_m.size):
        u = np.uint64(k)
        depth = depth_m[u]
        assume(depth > FIT_DEPTH_M)
        z, z_w, z_work, pressure = gear_sinkage(depth, density_kg_m3[u], 1.0,
                                                np.int64(MODEL_UPDATED), vehicle, code)
        sinkage[u] = z
        max_sinkage[u] = z_w
        snow_mr[u] = snow_resistance_updated(density_kg_m3[u], z_work, pressure, vehicle)


# Inlined where the model is a constant (_belly_pass_for): an inlined function is typed in
# its caller, no cache entry of its own.
@njit(nogil=True, error_model='numpy', inline='always')
def _belly_pass(depth_m, density_kg_m3, slope_rad, substrate, default_substrate, model,
                vehicle, floats_kept, flags_kept, sinkage, table):
    """Last: nrmm_base with the user's ``sinkage`` and the vehicle's belly ``table`` where
    the sinkage so far (the belly clear) exceeds the ground clearance, overwriting the kept
    fields (the pixel status stays). Scalar: the belly's root search, where the table is not
    read, has a loop with early exits. The kept sinkage is the gear's under the whole weight,
    belly_equilibrium's first step: passed on, not computed again (a deep-snow sinkage,
    about 60 ns, of a dragging pixel's 400: measured).
    """
    status, surf = flags_kept[_STATUS_ROW], flags_kept[_SURFACE_ROW]
    z = floats_kept[_SINKAGE_ROW]
    clearance = vehicle.ground_clearance_m
    for j in range(status.size):
        if not (status[j] == _PIXEL_OK and surf[j] == SURFACE_UNDISTURBED
                and z[j] > clearance):
            continue
        b = nrmm_base_of_valid(depth_m[j], density_kg_m3[j], slope_rad[j], surf[j],
                               default_substrate if substrate[j] < 0 else substrate[j], model,
                               vehicle, sinkage, table, z[j])
        # In the order of KEPT_FLOAT_FIELDS and KEPT_FLAG_FIELDS.
        for f, value in enumerate((b.sinkage_m, b.max_sinkage_m, b.snow_resistance_n,
                                   b.slope_resistance_n, b.rolling_resistance_n,
                                   b.normal_load_n, b.peak_traction_n, b.high_slip_traction_n,
                                   b.belly_load_n, b.belly_drag_n, b.belly_penetration_m)):
            floats_kept[f, j] = value
        flags_kept[0, j] = b.on_ice
        flags_kept[1, j] = b.out_of_range


def _belly_pass_for(model):
    """:func:`_belly_pass` of one model, compiled with the model as a constant: numba then
    types only that model's physics (an updated-model map compiles no legacy motion
    resistance, a legacy map no updated one; about 1 s CPU, measured). The map kernels and
    the Monte Carlo kernel call the same two, with the sinkage code a plain int64."""
    @njit(cache=True, nogil=True, error_model='numpy')
    def belly_pass(depth_m, density_kg_m3, slope_rad, substrate, default_substrate, vehicle,
                   floats_kept, flags_kept, sinkage, table):
        _belly_pass(depth_m, density_kg_m3, slope_rad, substrate, default_substrate, model,
                    vehicle, floats_kept, flags_kept, sinkage, table)
    return belly_pass


_belly_pass_updated = _belly_pass_for(MODEL_UPDATED)
_belly_pass_legacy = _belly_pass_for(MODEL_LEGACY)


@njit(cache=True, nogil=True)
def _unknown_code_pass(depth_m, density_kg_m3, slope_rad, flags_kept):
    """The base pass for an unknown model or sinkage code: nodata stays nodata, the rest is
    invalid input (the scenario pass then writes no other field)."""
    status = flags_kept[_STATUS_ROW]
    for j in range(depth_m.size):
        status[j] = (_PIXEL_NODATA if is_nodata(depth_m[j], density_kg_m3[j], slope_rad[j])
                     else _PIXEL_INVALID)


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def kept_with_chains(j, chains, vehicle, sinkage, max_sinkage, snow_mr, grade, rolling, normal,
                     peak, high_slip, belly_load, belly_drag, penetration, on_ice, out_of_range,
                     status, surf):
    """``(ok, nrmm_with_chains result)`` of pixel ``j`` from the kept fields of its row (the
    arrays of :func:`_base_fields`); ``ok`` when the base pass mapped it. Inlined: a call
    per pixel would keep the scenario passes' loops from vectorising."""
    ok = status[j] == _PIXEL_OK
    base = NrmmBase(ok, sinkage[j], max_sinkage[j], snow_mr[j], grade[j], rolling[j],
                    normal[j], peak[j], high_slip[j], belly_load[j], belly_drag[j],
                    penetration[j], on_ice[j] != 0, np.int64(out_of_range[j]))
    return ok, nrmm_with_chains(base, np.int64(surf[j]), chains, vehicle)


@njit(cache=True, nogil=True, error_model='numpy')
def _scenario_pass(chains, vehicle, floats_kept, flags_kept, floats, codes, k, i):
    """Chain scenario ``k`` of row ``i``: nrmm_with_chains per pixel, from the base pass.

    A function of its own, not a loop in :func:`_nrmm_row`: there LLVM vectorised only the
    first scenario's loop (the second ran ~10x slower, measured).
    """
    (sinkage, max_sinkage, snow_mr, grade, rolling, normal, peak, high_slip, belly_load,
     belly_drag, penetration, on_ice, out_of_range, status,
     surf) = _base_fields(floats_kept, flags_kept)
    speed, sinkage_out, resistance, drawbar = (floats[k, _SPEED, i], floats[k, _SINKAGE, i],
                                               floats[k, _RESISTANCE, i], floats[k, _DRAWBAR, i])
    nogo, reason, valid_range = codes[k, _NOGO, i], codes[k, _REASON, i], codes[k, _VALID, i]
    for j in range(status.size):
        ok, r = kept_with_chains(j, chains, vehicle, sinkage, max_sinkage, snow_mr, grade,
                                 rolling, normal, peak, high_slip, belly_load, belly_drag,
                                 penetration, on_ice, out_of_range, status, surf)
        speed[j] = r.speed_kmh if ok else np.nan
        sinkage_out[j] = r.sinkage_m if ok else np.nan
        resistance[j] = r.total_resistance_n if ok else np.nan
        drawbar[j] = r.drawbar_coefficient if ok else np.nan
        nogo[j] = NOGO_NODATA if not ok else NOGO_GO if r.reason == REASON_GO else NOGO_NOGO
        reason[j] = (REASON_NODATA if status[j] == _PIXEL_NODATA
                     else REASON_INVALID if status[j] == _PIXEL_INVALID else r.reason)
        valid_range[j] = VALID_NODATA if not ok else 1 if r.out_of_range != 0 else 0


def run_nrmm_block(depth_m, density_kg_m3, slope_rad, vehicle, chains, model,
                   default_surface, default_substrate, surface=None, substrate=None,
                   sinkage=SINKAGE_BOUNDED):
    """Allocate outputs and run :func:`nrmm_kernel` for the chain flags in ``chains``.

    Returns one ``{product name: block}`` dict per entry of ``chains`` (views of two
    stacked arrays, one per dtype).
    """
    shape = depth_m.shape
    floats = np.empty((len(chains), len(FLOAT_PRODUCTS)) + shape, np.float32)
    codes = np.empty((len(chains), len(CODE_PRODUCTS)) + shape, np.uint8)
    nrmm_kernel(np.ascontiguousarray(depth_m, np.float64),
                np.ascontiguousarray(density_kg_m3, np.float64),
                np.ascontiguousarray(slope_rad, np.float64),
                NO_CLASSES if surface is None else np.ascontiguousarray(surface, np.int8),
                NO_CLASSES if substrate is None else np.ascontiguousarray(substrate, np.int8),
                default_surface, default_substrate, np.asarray(chains, np.int64), model,
                vehicle, floats, codes, sinkage)
    names = [p.name for p in PRODUCTS]
    return [dict(zip(names, (*f, *c))) for f, c in zip(floats, codes)]
