"""The Monte Carlo kernels: probability of GO and speed percentiles (NRMM vehicles, rovers).

Each realisation perturbs a pixel's inputs (depth, density, slope: per pixel) and the
model (snow motion resistance and traction multipliers: once per realisation for the
whole map), then runs the same row passes as :func:`snowmap.kernels.nrmm.nrmm_kernel`
(:func:`~snowmap.physics.nrmm.model.nrmm_base`, the multipliers applied to its snow
resistance and traction fields, then
:func:`~snowmap.physics.nrmm.model.nrmm_with_chains` per chain scenario). Per pixel it
counts the GO realisations of each scenario, the realisations chains turn from NOGO to
GO, and keeps every realisation's speed for exact percentiles; per row and realisation it
counts the NOGO pixels (the run summary's interval of the NOGO area). Each pixel's speeds
are sorted by a sorting network, the same exchanges for every pixel, which runs on 16
pixels per AVX-512 instruction (a sort's data-dependent branches do not vectorise). The
rover kernel (:func:`rover_uncertainty_kernel`) does the same with the rover table.

Draws come from a counter-based generator: a splitmix64 hash of (seed, realisation, grid
row, grid column, input) gives each draw, so a pixel's realisations are the same whatever
the block size, the engine or the number of threads. Normal deviates are Box-Muller
pairs (depth and density from one, slope from another), in branch-free arithmetic that
vectorises: a logarithm and a quarter-turn sine and cosine to about 1e-9, not to the
last bit as in :mod:`snowmap.physics.elementary` (the three deviates of a pixel took
10.6 ns with those, 6 ns now, on one thread, measured).

Speed percentiles are over ALL realisations, a NOGO realisation counting as 0 km/h:
``speed_p10`` is the speed the vehicle reaches or beats in 90 % of the realisations (0
where P(GO) < 0.9), the number a planner can count on. They are numpy's default
(linear) percentiles of the sorted speeds.

Model error sigmas (lognormal multipliers with median 1, so the fitted model is the
median of the realisations):

* :data:`MOTION_RESISTANCE_SD_LN` = 0.28. The updated motion resistance (Eq. 25) fits its
  data with R^2 = 0.55 only, and the authors single out two tests that differed only in
  tire pressure (275 against 207 kPa) and whose motion resistance differed by 48 %
  ("Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL, Sec. 3.2). Read as the
  difference of two independent errors: sigma = ln(1.48) / sqrt(2) = 0.28.
* :data:`TRACTION_SD_LN` = 0.10. snowmap's traction constants come from published ranges
  (packed-snow coefficient 0.15-0.20, bare ice 0.04-0.08: Nicoletti, Navin and Macnabb,
  SAE 1996; docs/models.md note 5); each range read as +-2 sigma gives 7 % and 17 %; 0.10
  between them.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange

from snowmap.catalogue import CONFIDENT_GO, CONFIDENT_NOGO
from snowmap.codes import NOGO_NODATA, REASON_GO, SINKAGE_BOUNDED
from snowmap.errors import UserError
from snowmap.kernels.nrmm import KEPT_FLAG_FIELDS, KEPT_FLOAT_FIELDS, _base_fields, _base_row, kept_with_chains
from snowmap.physics.elementary import SQRT_HALF_BITS, _bits, _from_bits, exp
from snowmap.physics.nrmm.model import belly_table, unread_belly_table
from snowmap.physics.snow import MAX_SNOW_DEPTH_M
from snowmap.physics.vectorise import compile_vectorised
from snowmap.physics.wheel.rover import rover_point_tabulated, rover_table_work

MOTION_RESISTANCE_SD_LN = 0.28
TRACTION_SD_LN = 0.10

MIN_DENSITY_KG_M3 = 30.0  # a drawn density is kept above (about the lightest new snow)
MAX_DENSITY_KG_M3 = 917.0  # ice
MAX_SLOPE_RAD = math.radians(89.0)
PERCENTILES = (0.10, 0.50, 0.90)
CONFIDENCE_GO, CONFIDENCE_UNCERTAIN, CONFIDENCE_NOGO, CONFIDENCE_NODATA = 0, 1, 2, 255

# The generator's streams, each a pair of normal deviates: (depth, density), (slope, -),
# (resistance, traction), and the correlated fields' (depth, density), (slope, -) at the
# lattice nodes; a model draw uses a row no grid has.
STREAM_DEPTH_DENSITY, STREAM_SLOPE, STREAM_MODEL = 1, 2, 3
STREAM_FIELD_DEPTH_DENSITY, STREAM_FIELD_SLOPE = 4, 5
MODEL_ROW = -1
SORT_CHUNK = 64  # pixels a sorting network runs on at a time (100 x 64 float32 fit in L1)

# Index of each fitted field in the kernel's scratch rows (snowmap.kernels.nrmm).
_SNOW_MR = KEPT_FLOAT_FIELDS.index("snow_resistance_n")
_PEAK = KEPT_FLOAT_FIELDS.index("peak_traction_n")
_HIGH_SLIP = KEPT_FLOAT_FIELDS.index("high_slip_traction_n")

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_HALF_PI = 0.5 * math.pi
_LN2 = math.log(2.0)


@njit(cache=True, nogil=True, inline='always')
def _mix(z):
    """splitmix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
    generators", OOPSLA 2014): a bijection of uint64 that scrambles every bit."""
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True)
def row_key(seed, realisation, row):
    """The generator's key of one grid row in one realisation."""
    return _mix(_mix(_mix(np.uint64(seed)) + np.uint64(realisation)) + np.uint64(row))


@njit(cache=True, nogil=True, inline='always')
def _uniform32(bits):
    """A uniform deviate in (0, 1) from 32 bits (never 0 nor 1)."""
    return (np.float64(np.int64(bits & np.uint64(0xFFFFFFFF))) + 0.5) * (1.0 / 4294967296.0)


@njit(cache=True, nogil=True, inline='always')
def pixel_key(key, column):
    """The generator's key of one pixel: its row key and grid column."""
    return _mix(key + np.uint64(column))


@njit(cache=True, nogil=True, inline='always')
def _minus_two_log(u):
    """-2 ln(u) for a uniform deviate u of :func:`_uniform32`, to about 1e-9 relative:
    the classic reduction (u = 2^e m, m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(s),
    s = (m - 1) / (m + 1), |s| <= 0.172) with the series to s^9 (remainder
    s^10 / 11 < 2e-9), which is all a deviate needs; u is a normal number below 1, so
    there are no special cases."""
    bits = _bits(u)
    e = (bits - SQRT_HALF_BITS) >> 52
    m = _from_bits(bits - (e << 52))
    s = (m - 1.0) / (m + 1.0)
    s2 = s * s
    series = 1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))))
    return -2.0 * (float(e) * _LN2 + 2.0 * s * series)


@njit(cache=True, nogil=True, inline='always')
def _unit_circle(bits):
    """(cos theta, sin theta) of a uniform angle theta from 32 bits, to about 2e-9: the
    top two bits pick the quarter turn q, the other 30 the offset r in (-pi/4, pi/4)
    (theta = q pi/2 + r), whose cosine and sine are their Taylor series to r^10 and r^9
    (remainders below 1.2e-10 and 1.8e-9); no range reduction."""
    quarter = (bits >> np.uint64(30)) & np.uint64(3)
    r = ((np.float64(np.int64(bits & np.uint64(0x3FFFFFFF))) + 0.5) * (1.0 / 1073741824.0)
         - 0.5) * _HALF_PI
    r2 = r * r
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (
        1.0 / 40320.0 + r2 * (-1.0 / 3628800.0)))))
    s = r * (1.0 + r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (
        1.0 / 362880.0)))))
    # Rotated by q quarter turns: (c, s), (-s, c), (-c, -s), (s, -c).
    odd = (quarter & np.uint64(1)) != 0
    x, y = (-s, c) if odd else (c, s)
    return (-x, -y) if quarter >= np.uint64(2) else (x, y)


@njit(cache=True, nogil=True, inline='always')
def normal_pair(pixel, stream):
    """Two independent standard normal deviates for (pixel key, stream): Box-Muller
    (R cos theta, R sin theta) on the two 32-bit halves of one hash, R = sqrt(-2 ln u)
    from the high half, theta from the low one (:func:`_unit_circle`). 32 bits bound the
    deviates to |z| < 6.7 (a tail of 2e-11), which no map of probabilities resolves; the
    transform is exact to about 1e-9, which no input error resolves."""
    h = _mix(pixel + np.uint64(stream))
    radius = math.sqrt(_minus_two_log(_uniform32(h >> np.uint64(32))))
    x, y = _unit_circle(h)
    return radius * x, radius * y


@njit(cache=True, nogil=True)
def model_multipliers(seed, samples, resistance_sd_ln, traction_sd_ln):
    """The motion resistance and traction multipliers of each realisation (lognormal,
    median 1; exactly 1 for a sigma of 0)."""
    resistance = np.empty(samples)
    traction = np.empty(samples)
    for r in range(samples):
        z_resistance, z_traction = normal_pair(pixel_key(row_key(seed, r, MODEL_ROW), 0),
                                               STREAM_MODEL)
        resistance[r] = exp(resistance_sd_ln * z_resistance)
        traction[r] = exp(traction_sd_ln * z_traction)
    return resistance, traction


@functools.cache
def merge_exchange_network(n: int) -> np.ndarray:
    """The comparators ``(a, b)``, a < b, of Batcher's merge-exchange sort of ``n`` items
    (K. E. Batcher, "Sorting networks and their applications", AFIPS 1968; D. E. Knuth,
    The Art of Computer Programming 3, Sec. 5.2.2, Algorithm M), in order: exchanging
    each pair that is out of order sorts any ``n`` values. A network, unlike a sort,
    does the same operations whatever the values, so :func:`_sort_columns` runs it on
    many pixels at once in vector registers.
    """
    pairs = []
    if n > 1:
        t = (n - 1).bit_length()  # 2^t >= n
        p = 1 << (t - 1)
        while p > 0:
            q, r, d = 1 << (t - 1), 0, p
            while True:
                pairs += [(i, i + d) for i in range(n - d) if i & p == r]
                if q == p:
                    break
                d, q, r = q - p, q >> 1, p
            p >>= 1
    return np.array(pairs, np.int64).reshape(-1, 2)


def uncertainty_kernel(depth_m, density_kg_m3, slope_rad, surface, substrate, mapped,
                       default_surface, default_substrate, chains, model, vehicle, row0, col0,
                       seed, cell_px, depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad, resistance,
                       traction, network, turn, p_go, percentiles, confidence, p_turn, nogo_counts,
                       sinkage):
    """Monte Carlo over a block: see the module docstring.

    Parameters
    ----------
    depth_m, density_kg_m3, slope_rad, surface, substrate, default_surface,
    default_substrate, chains, model, vehicle
        As for :func:`snowmap.kernels.nrmm.nrmm_kernel`.
    mapped : 2-D uint8 array
        1 where the deterministic run maps the pixel (inputs neither nodata nor invalid);
        elsewhere every output is nodata.
    row0, col0 : int
        Grid row and column of the block's first pixel (the generator's counters).
    seed : int
    cell_px : float
        Lattice spacing of the correlated input errors [pixels] (:func:`input_deviates`;
        <= 1: independent per pixel).
    depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad : float
        Input error sigmas: depth [m] and relative [-], density [kg/m^3], slope [rad].
    resistance, traction : 1-D float64 arrays (realisation)
        The model multipliers (:func:`model_multipliers`); their length is the number of
        realisations N.
    network : int64 array (comparator, 2)
        :func:`merge_exchange_network` of N (sorts each pixel's speeds).
    turn : int
        1 to count the realisations chains turn from NOGO to GO (scenario 0 without,
        scenario 1 with chains), else 0.
    p_go : float32 array (scenario, row, column)   probability of GO; filled.
    percentiles : float32 array (scenario, len(PERCENTILES), row, column)   [km/h]; filled.
    confidence : uint8 array (scenario, row, column)   ``CONFIDENCE_*``; filled.
    p_turn : float32 array (row, column)   filled when ``turn``.
    nogo_counts : int32 array (scenario, N, row)   NOGO pixels per realisation and row.
    sinkage : int   ``codes.SINKAGE_*``, as for the deterministic kernel (whose belly
        table, :func:`~snowmap.physics.nrmm.model.belly_table`, each realisation reads).
    """
    args = (depth_m, density_kg_m3, slope_rad, surface, substrate, mapped, default_surface,
            default_substrate, chains, model, vehicle, row0, col0, seed, cell_px, depth_sd_m,
            depth_rel_sd, density_sd, slope_sd_rad, resistance, traction, network, turn, p_go,
            percentiles, confidence, p_turn, nogo_counts, sinkage)
    # Compiled before the table is built, as nrmm_kernel does (the build calls the solver
    # this compile compiles); drawn depths may pass the clearance anywhere: always built.
    compile_vectorised(_uncertainty_kernel, args + (unread_belly_table(vehicle, model, sinkage),))
    _uncertainty_kernel(*args, belly_table(vehicle, model, sinkage))


@njit(cache=True, nogil=True, parallel=True)
def _uncertainty_kernel(depth_m, density_kg_m3, slope_rad, surface, substrate, mapped,
                        default_surface, default_substrate, chains, model, vehicle, row0, col0,
                        seed, cell_px, depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad, resistance,
                        traction, network, turn, p_go, percentiles, confidence, p_turn,
                        nogo_counts, sinkage, belly_table):
    ny, nx = depth_m.shape
    absent = np.full(nx, -1, np.int8)
    for i in prange(ny):
        # Not in the call: a call of over 30 arguments with a condition in it is bytecode
        # numba does not read.
        surface_row = surface[i] if surface.size else absent
        substrate_row = substrate[i] if substrate.size else absent
        _uncertainty_row(depth_m[i], density_kg_m3[i], slope_rad[i], surface_row, substrate_row,
                         mapped[i],
                         default_surface, default_substrate, chains, model, vehicle, row0 + i,
                         col0, seed, cell_px, depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad,
                         resistance, traction, network, turn, p_go, percentiles, confidence,
                         p_turn, nogo_counts, i, sinkage, belly_table)


@njit(cache=True, nogil=True, error_model='numpy')
def _uncertainty_row(depth_m, density_kg_m3, slope_rad, surface, substrate, mapped,
                     default_surface, default_substrate, chains, model, vehicle, row, col0,
                     seed, cell_px, depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad, resistance,
                     traction, network, turn, p_go, percentiles, confidence, p_turn,
                     nogo_counts, i, sinkage, belly_table):
    """Row ``i`` (grid row ``row``) of the kernel: every realisation, then the statistics."""
    nx = depth_m.size
    samples = resistance.size
    n_scen = chains.size
    d = np.empty(nx)
    rho = np.empty(nx)
    s = np.empty(nx)
    z = np.empty((3, nx))
    floats_kept = np.empty((len(KEPT_FLOAT_FIELDS), nx))
    flags_kept = np.empty((len(KEPT_FLAG_FIELDS) + 2, nx), np.uint16)
    speeds = np.empty((n_scen, samples, nx), np.float32)
    go = np.empty((n_scen, nx), np.uint8)
    go_count = np.zeros((n_scen, nx), np.int32)
    turn_count = np.zeros(nx, np.int32)
    columns = field_columns(row, col0, cell_px, nx)
    for r in range(samples):
        _row_deviates(seed, r, row, col0, cell_px, columns, z)
        _perturb(depth_m, density_kg_m3, slope_rad, mapped, z, depth_sd_m, depth_rel_sd,
                 density_sd, slope_sd_rad, d, rho, s)
        _base_row(d, rho, s, surface, substrate, default_surface, default_substrate, model,
                  vehicle, floats_kept, flags_kept, sinkage, belly_table)
        _scale(floats_kept, resistance[r], traction[r])
        for k in range(n_scen):
            _mc_scenario_pass(chains[k], vehicle, floats_kept, flags_kept, speeds[k, r], go[k])
            nogo_counts[k, r, i] = _count(go[k], go_count[k], mapped)
        if turn:
            _count_turns(go[0], go[1], turn_count)
    _statistics(speeds, network, go_count, turn_count, mapped, turn, p_go, percentiles,
                confidence, p_turn, i)


@njit(cache=True, nogil=True)
def input_deviates(seed, realisation, row, col0, cell_px, z):
    """The standard normal deviates of the depth, density and slope errors (rows of ``z``)
    of one realisation on grid row ``row``, columns ``col0 ..``: independent per pixel
    when ``cell_px`` <= 1, else the correlated fields of :func:`_field_deviates`."""
    _row_deviates(seed, realisation, row, col0, cell_px,
                  field_columns(row, col0, cell_px, z.shape[1]), z)


@njit(cache=True, nogil=True)
def _row_deviates(seed, realisation, row, col0, cell_px, columns, z):
    """:func:`input_deviates` with the row's :func:`field_columns`, which the kernels
    compute once for all the realisations of a row."""
    if cell_px > 1.0:
        _field_deviates(seed, realisation, row, col0, cell_px, columns, z)
    else:
        _pixel_deviates(row_key(seed, realisation, row), col0, z)


@njit(cache=True, nogil=True, error_model='numpy')
def _pixel_deviates(key, col0, z):
    """Deviates independent from pixel to pixel: the hash of each pixel's key."""
    for j in range(z.shape[1]):
        pixel = pixel_key(key, col0 + j)
        z[0, j], z[1, j] = normal_pair(pixel, STREAM_DEPTH_DENSITY)
        z[2, j] = normal_pair(pixel, STREAM_SLOPE)[0]


@njit(cache=True, nogil=True, error_model='numpy')
def field_columns(row, col0, cell_px, nx):
    """What the bilinear interpolation of :func:`_field_deviates` takes of each pixel of
    a row, the same in every realisation: its lattice cell (relative to the row's first),
    its weight along the row and its scale to unit variance. Empty when ``cell_px`` <= 1
    (independent deviates)."""
    n = nx if cell_px > 1.0 else 0
    cell = np.empty(n, np.int64)
    weight = np.empty(n)
    scale = np.empty(n)
    if n:
        u = row / cell_px
        fu = u - math.floor(u)
        row_var = (1.0 - fu) * (1.0 - fu) + fu * fu
        b0 = int(math.floor(col0 / cell_px))
        for j in range(nx):
            v = (col0 + j) / cell_px
            b = math.floor(v)
            fv = v - b
            cell[j] = int(b) - b0
            weight[j] = fv
            scale[j] = 1.0 / math.sqrt(row_var * ((1.0 - fv) * (1.0 - fv) + fv * fv))
    return cell, weight, scale


@njit(cache=True, nogil=True, error_model='numpy')
def _field_deviates(seed, realisation, row, col0, cell_px, columns, z):
    """Spatially correlated deviates: a standard normal value per input on each node of a
    square lattice of spacing ``cell_px`` pixels aligned on the grid's pixel (0, 0), keyed
    by (seed, realisation, node row, node column) like a pixel's draws, bilinearly
    interpolated to the pixel and divided by the interpolation's standard deviation, so
    each pixel's deviate is standard normal (``columns``: :func:`field_columns`). Two
    pixels share the nodes of their cells: correlated within about a cell, independent at
    two cells apart or more. Each value is a function of the grid position only, not of
    ``col0``.
    """
    nx = z.shape[1]
    u = row / cell_px
    a = math.floor(u)
    fu = u - a
    b0 = int(math.floor(col0 / cell_px))
    nodes = int(math.floor((col0 + nx - 1) / cell_px)) - b0 + 2
    # Each node column's values interpolated between node rows a and a + 1.
    along = np.empty((3, nodes))
    key0, key1 = row_key(seed, realisation, a), row_key(seed, realisation, a + 1)
    for k in range(nodes):
        top, bottom = pixel_key(key0, b0 + k), pixel_key(key1, b0 + k)
        d0, r0 = normal_pair(top, STREAM_FIELD_DEPTH_DENSITY)
        d1, r1 = normal_pair(bottom, STREAM_FIELD_DEPTH_DENSITY)
        s0 = normal_pair(top, STREAM_FIELD_SLOPE)[0]
        s1 = normal_pair(bottom, STREAM_FIELD_SLOPE)[0]
        along[0, k] = (1.0 - fu) * d0 + fu * d1
        along[1, k] = (1.0 - fu) * r0 + fu * r1
        along[2, k] = (1.0 - fu) * s0 + fu * s1
    cell, weight, scale = columns
    for j in range(nx):
        k, fv = cell[j], weight[j]
        for f in range(3):
            z[f, j] = ((1.0 - fv) * along[f, k] + fv * along[f, k + 1]) * scale[j]


@njit(cache=True, nogil=True, error_model='numpy')
def _perturb(depth_m, density_kg_m3, slope_rad, mapped, z, depth_sd_m, depth_rel_sd,
             density_sd, slope_sd_rad, d, rho, s):
    """One realisation's inputs of a row from its deviates ``z`` (depth, density, slope;
    NaN where not mapped: the base pass's nodata).

    Each bound keeps an input that already lies beyond it, so zero sigmas reproduce the
    inputs exactly. A snow-free pixel (depth 0) stays snow-free.
    """
    for j in range(depth_m.size):
        h, r0, s0 = depth_m[j], density_kg_m3[j], slope_rad[j]
        z_depth, z_density, z_slope = z[0, j], z[1, j], z[2, j]
        sd = math.sqrt(depth_sd_m * depth_sd_m + (depth_rel_sd * h) * (depth_rel_sd * h))
        dh = h + sd * z_depth
        dh = max(min(dh, max(h, MAX_SNOW_DEPTH_M)), 0.0)
        dr = r0 + density_sd * z_density
        dr = max(min(dr, max(r0, MAX_DENSITY_KG_M3)), min(r0, MIN_DENSITY_KG_M3))
        ds = s0 + slope_sd_rad * z_slope
        ds = max(min(ds, max(s0, MAX_SLOPE_RAD)), min(s0, -MAX_SLOPE_RAD))
        ok = mapped[j] != 0
        d[j] = (dh if h > 0.0 else h) if ok else np.nan
        rho[j] = dr if ok else np.nan
        s[j] = ds if ok else np.nan


@njit(cache=True, nogil=True, error_model='numpy')
def _scale(floats_kept, resistance, traction):
    """The realisation's model error: snow motion resistance and traction multipliers."""
    snow_mr, peak, high_slip = floats_kept[_SNOW_MR], floats_kept[_PEAK], floats_kept[_HIGH_SLIP]
    for j in range(snow_mr.size):
        snow_mr[j] *= resistance
        peak[j] *= traction
        high_slip[j] *= traction


@njit(cache=True, nogil=True, error_model='numpy')
def _mc_scenario_pass(chains, vehicle, floats_kept, flags_kept, speed, go):
    """One realisation of one chain scenario over a row: speed (0 where NOGO or not
    mapped) and the GO flag, by the deterministic pass's
    :func:`~snowmap.kernels.nrmm.kept_with_chains`."""
    (sinkage, max_sinkage, snow_mr, grade, rolling, normal, peak, high_slip, belly_load,
     belly_drag, penetration, on_ice, out_of_range, status,
     surf) = _base_fields(floats_kept, flags_kept)
    for j in range(status.size):
        ok, r = kept_with_chains(j, chains, vehicle, sinkage, max_sinkage, snow_mr, grade,
                                 rolling, normal, peak, high_slip, belly_load, belly_drag,
                                 penetration, on_ice, out_of_range, status, surf)
        _store_realisation(ok and r.reason == REASON_GO, r.speed_kmh, speed, go, j)


@njit(cache=True, nogil=True, inline='always')
def _store_realisation(is_go, speed_kmh, speed, go, j):
    """A pixel's realisation: its speed (0 km/h unless GO) and GO flag."""
    speed[j] = speed_kmh if is_go else 0.0
    go[j] = 1 if is_go else 0


@njit(cache=True, nogil=True)
def _count(go, go_count, mapped):
    """Add a realisation's GO flags to the counts; its number of NOGO mapped pixels."""
    nogo = 0
    for j in range(go.size):
        go_count[j] += go[j]
        nogo += (mapped[j] != 0) & (go[j] == 0)
    return nogo


@njit(cache=True, nogil=True)
def _count_turns(go_without, go_with, turn_count):
    for j in range(go_without.size):
        turn_count[j] += (go_without[j] == 0) & (go_with[j] != 0)


@njit(cache=True, nogil=True)
def _sort_columns(values, network, scratch):
    """Sort each column of ``values`` (realisation, pixel) by the comparators of
    :func:`merge_exchange_network`, :data:`SORT_CHUNK` columns at a time in ``scratch``
    (realisation, SORT_CHUNK).

    The exchange loop runs over a whole chunk (a constant trip count, the tail zero-padded)
    from column 0 of the scratch: with a loop over columns ``c0 .. c1`` of ``values`` LLVM
    kept it scalar (4.6x slower, measured). The copies index ``values`` unsigned: with a
    signed index LLVM kept numba's wrap-around of negative indexes in them, a gather and a
    scatter (the sort 2.1 -> 1.3 ns a pixel-realisation at N = 100, measured).
    """
    samples, nx = values.shape
    for c0 in range(0, nx, SORT_CHUNK):
        n = min(SORT_CHUNK, nx - c0)
        for r in range(samples):
            for j in range(n):
                scratch[r, j] = values[r, np.uint64(c0 + j)]
            for j in range(n, SORT_CHUNK):
                scratch[r, j] = 0.0
        for m in range(network.shape[0]):
            a, b = network[m, 0], network[m, 1]
            for j in range(SORT_CHUNK):
                x, y = scratch[a, j], scratch[b, j]
                scratch[a, j] = min(x, y)
                scratch[b, j] = max(x, y)
        for r in range(samples):
            for j in range(n):
                values[r, np.uint64(c0 + j)] = scratch[r, j]


@njit(cache=True, nogil=True)
def _statistics(speeds, network, go_count, turn_count, mapped, turn, p_go, percentiles,
                confidence, p_turn, i):
    """P(GO), confidence class, speed percentiles (numpy's linear ones, of the sorted
    speeds) and P(chains turn GO) of row ``i``."""
    n_scen, samples, nx = speeds.shape
    scratch = np.empty((samples, SORT_CHUNK), np.float32)
    for k in range(n_scen):
        _sort_columns(speeds[k], network, scratch)
        for j in range(nx):
            if mapped[j] == 0:
                p_go[k, i, j] = np.nan
                confidence[k, i, j] = CONFIDENCE_NODATA
                for q in range(len(PERCENTILES)):
                    percentiles[k, q, i, j] = np.nan
                continue
            p = go_count[k, j] / samples
            p_go[k, i, j] = p
            confidence[k, i, j] = (CONFIDENCE_GO if p >= CONFIDENT_GO else
                                   CONFIDENCE_NOGO if p <= CONFIDENT_NOGO else
                                   CONFIDENCE_UNCERTAIN)
            for q in range(len(PERCENTILES)):
                pos = PERCENTILES[q] * (samples - 1)
                lo = int(math.floor(pos))
                a = np.float64(speeds[k, lo, j])
                b = np.float64(speeds[k, min(lo + 1, samples - 1), j])
                percentiles[k, q, i, j] = a + (b - a) * (pos - lo)
    if turn:
        for j in range(nx):
            p_turn[i, j] = turn_count[j] / samples if mapped[j] != 0 else np.nan


def correlation_cell_px(arrays, uncertainty) -> float:
    """The correlated errors' lattice spacing [pixels]: the ``correlation_length_m`` of
    ``uncertainty`` over the grid's nominal pixel size (``arrays["pixel_m"]``, one number
    for the whole grid, so no spacing depends on the window); 0 for independent errors."""
    length = float(uncertainty.correlation_length_m)
    if length <= 0.0:
        return 0.0
    pixel_m = float(arrays.get("pixel_m", math.nan))
    if not math.isfinite(pixel_m):
        raise UserError("uncertainty.correlation_length_m needs a grid with a CRS and, if "
                        "geographic, a north-up transform (the pixel size in metres)")
    return length / pixel_m


def run_uncertainty_block(arrays, deterministic_nogo, vehicle, chains, model, default_surface,
                          default_substrate, origin, uncertainty, sinkage=SINKAGE_BOUNDED,
                          model_sd=None):
    """Allocate the Monte Carlo outputs of a block and fill them.

    ``deterministic_nogo`` is the deterministic nogo band (its nodata marks the unmapped
    pixels), ``origin`` the block's (row, column) in the grid, ``uncertainty`` a
    :class:`snowmap.scenario.Uncertainty`; ``model_sd`` overrides the model sigmas
    (resistance, traction). Returns ``(per-scenario dicts, run dict)``: per scenario
    ``p_go``, ``speed_p10/p50/p90``, ``confidence`` and ``nogo_counts`` (realisation,
    row); for the run ``p_chains_turn_go`` when both chain scenarios run (scenario 0
    without, 1 with chains).
    """
    depth_m = np.ascontiguousarray(arrays["depth_m"], np.float64)
    shape = depth_m.shape
    n_scen, samples = len(chains), uncertainty.samples
    mr_sd, tr_sd = model_sd or ((MOTION_RESISTANCE_SD_LN, TRACTION_SD_LN) if uncertainty.model
                                else (0.0, 0.0))
    resistance, traction = model_multipliers(uncertainty.seed, samples, mr_sd, tr_sd)
    turn = int(list(chains) == [0, 1])
    p_go = np.empty((n_scen,) + shape, np.float32)
    percentiles = np.empty((n_scen, len(PERCENTILES)) + shape, np.float32)
    confidence = np.empty((n_scen,) + shape, np.uint8)
    p_turn = np.empty(shape if turn else (0, 0), np.float32)
    nogo_counts = np.empty((n_scen, samples, shape[0]), np.int32)
    surface, substrate = arrays["surface"], arrays["substrate"]
    uncertainty_kernel(
        depth_m, np.ascontiguousarray(arrays["density_kg_m3"], np.float64),
        np.ascontiguousarray(arrays["slope_rad"], np.float64),
        np.ascontiguousarray(surface, np.int8), np.ascontiguousarray(substrate, np.int8),
        np.ascontiguousarray(deterministic_nogo != NOGO_NODATA, np.uint8), default_surface,
        default_substrate, np.asarray(chains, np.int64), model, vehicle, int(origin[0]),
        int(origin[1]), int(uncertainty.seed), correlation_cell_px(arrays, uncertainty),
        float(uncertainty.depth_sd_m),
        float(uncertainty.depth_rel_sd), float(uncertainty.density_sd_kg_m3),
        math.radians(uncertainty.slope_sd_deg), resistance, traction,
        merge_exchange_network(samples), turn, p_go, percentiles, confidence, p_turn, nogo_counts,
        sinkage)
    blocks = [{"p_go": p_go[k], "speed_p10": percentiles[k, 0], "speed_p50": percentiles[k, 1],
               "speed_p90": percentiles[k, 2], "confidence": confidence[k],
               "nogo_counts": nogo_counts[k]} for k in range(n_scen)]
    return blocks, ({"p_chains_turn_go": p_turn} if turn else {})


@njit(cache=True, nogil=True)
def rover_uncertainty_kernel(depth_m, density_kg_m3, slope_rad, mapped, table, row0, col0, seed,
                             cell_px, depth_sd_m, depth_rel_sd, density_sd, slope_sd_rad,
                             samples, network, p_go, percentiles, confidence, nogo_counts):
    """The Monte Carlo of a rover over a block: per realisation the inputs are perturbed as
    for the NRMM kernel and each pixel is
    :func:`~snowmap.physics.wheel.rover.rover_point_tabulated` on the rover's table, the
    deterministic rover kernel's function. The rover model's constants are not drawn
    (its snow preset is the scenario's choice). Outputs as :func:`uncertainty_kernel`'s
    with one scenario; serial but ``nogil``, like the rover kernel (row bands on threads).
    """
    ny, nx = depth_m.shape
    work = rover_table_work(table)
    slips, status, buried, wheel = table.slip, table.status, table.buried, table.wheel
    inv_capacity, switch_sinkage = table.inv_capacity, table.switch_sinkage
    zw_max, rho_min, rho_max, slope_max = (table.zw_max_m, table.density_min_kg_m3,
                                           table.density_max_kg_m3, table.slope_max_rad)
    rover, snow = table.rover, table.snow
    d = np.empty(nx)
    rho = np.empty(nx)
    s = np.empty(nx)
    z = np.empty((3, nx))
    speeds = np.empty((1, samples, nx), np.float32)
    go = np.empty(nx, np.uint8)
    go_count = np.empty((1, nx), np.int32)
    no_turns = np.empty(0, np.int32)
    no_p_turn = np.empty((0, 0), np.float32)
    for i in range(ny):
        go_count[:] = 0
        columns = field_columns(row0 + i, col0, cell_px, nx)
        for r in range(samples):
            _row_deviates(seed, r, row0 + i, col0, cell_px, columns, z)
            _perturb(depth_m[i], density_kg_m3[i], slope_rad[i], mapped[i], z, depth_sd_m,
                     depth_rel_sd, density_sd, slope_sd_rad, d, rho, s)
            for j in range(nx):
                is_go, speed = False, 0.0
                if mapped[i, j] != 0:
                    res = rover_point_tabulated(d[j], rho[j], s[j], zw_max, rho_min, rho_max,
                                                slope_max, slips, status, buried, wheel,
                                                inv_capacity, switch_sinkage, rover, snow, work)
                    is_go, speed = res.reason == REASON_GO, res.speed_kmh
                _store_realisation(is_go, speed, speeds[0, r], go, j)
            nogo_counts[0, r, i] = _count(go, go_count[0], mapped[i])
        _statistics(speeds, network, go_count, no_turns, mapped[i], 0, p_go, percentiles,
                    confidence, no_p_turn, i)


def run_rover_uncertainty_block(arrays, deterministic_nogo, table, origin, uncertainty):
    """The rover's Monte Carlo outputs of a block (as :func:`run_uncertainty_block`, one
    scenario), row bands on threads like :func:`snowmap.kernels.rover.run_rover_block`."""
    from snowmap.kernels.rover import row_bands

    depth_m = np.ascontiguousarray(arrays["depth_m"], np.float64)
    density = np.ascontiguousarray(arrays["density_kg_m3"], np.float64)
    slope = np.ascontiguousarray(arrays["slope_rad"], np.float64)
    mapped = np.ascontiguousarray(deterministic_nogo != NOGO_NODATA, np.uint8)
    shape, samples = depth_m.shape, uncertainty.samples
    p_go = np.empty((1,) + shape, np.float32)
    percentiles = np.empty((1, len(PERCENTILES)) + shape, np.float32)
    confidence = np.empty((1,) + shape, np.uint8)
    nogo_counts = np.empty((1, samples, shape[0]), np.int32)
    network = merge_exchange_network(samples)
    cell_px = correlation_cell_px(arrays, uncertainty)

    def band(rows):
        rover_uncertainty_kernel(
            depth_m[rows], density[rows], slope[rows], mapped[rows], table,
            int(origin[0]) + rows.start, int(origin[1]), int(uncertainty.seed), cell_px,
            float(uncertainty.depth_sd_m), float(uncertainty.depth_rel_sd),
            float(uncertainty.density_sd_kg_m3), math.radians(uncertainty.slope_sd_deg),
            samples, network, p_go[:, rows], percentiles[:, :, rows], confidence[:, rows],
            nogo_counts[:, :, rows])

    row_bands(shape[0], band)
    return {"p_go": p_go[0], "speed_p10": percentiles[0, 0], "speed_p50": percentiles[0, 1],
            "speed_p90": percentiles[0, 2], "confidence": confidence[0],
            "nogo_counts": nogo_counts[0]}
