"""The travel time of every move between neighbouring pixels: a directed graph for Dijkstra.

A vehicle may move from a pixel to any of its 8 neighbours. A move of ground length l
(the horizontal distance between the pixel centres and the DEM's rise dz between them,
l = sqrt(L^2 + dz^2)) costs, like the trapezoid rule of scikit-image's ``MCP_Geometric``,

    t = l / 2 * (1 / v_a + 1 / v_b)

with v_a and v_b the speeds at the two pixels *along the move's own grade*
sin(g) = dz / l, not the map's speeds, which are for the steepest uphill slope theta (see
:func:`speed_along_grade_ms`; g is clipped to [-theta, theta] of each pixel, so no speed
falls below the map's). Without a DEM, resistance map or vehicle the map's speed is used
in every direction (``ISOTROPIC``). NOGO and nodata pixels are impassable, and so is a diagonal
move between two impassable pixels (a wall one pixel thick along a diagonal does not leak).

The grid metric: on a uniform speed map the least time is the 8-neighbour ("octile")
distance / speed, exact along the grid axes and diagonals and at most
:data:`OCTILE_ERROR` (8.24 %, at 22.5 degrees off an axis) longer than the straight
line / speed elsewhere.
"""

from __future__ import annotations

import math
import mmap
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse
from numba import njit, prange

from snowmap.physics.nrmm.resistance import grade_resistance
from snowmap.physics.nrmm.speed import speed_power_limited

# (row, column) steps of the 8 moves; a pixel's graph row holds them in this order.
MOVES = np.array([(-1, 0), (0, -1), (0, 1), (1, 0), (-1, -1), (-1, 1), (1, -1), (1, 1)], np.int64)
# (forward, reverse) slots: E and W, S and N, SW and NE, SE and NW.
MOVE_PAIRS = np.array([(2, 1), (3, 0), (6, 5), (7, 4)], np.int64)
SECONDS_PER_HOUR = 3600.0
KMH_PER_MS = 3.6
# Largest relative excess of the octile distance over the straight line, at 22.5 degrees:
# cos(pi/8) + (sqrt(2) - 1) sin(pi/8) - 1.
OCTILE_ERROR = math.cos(math.pi / 8) + (math.sqrt(2.0) - 1.0) * math.sin(math.pi / 8) - 1.0
ISOTROPIC = "isotropic"
DIRECTIONAL = "grade along each move"


class Drive(NamedTuple):
    """What the speed along a grade needs of the vehicle (:class:`snowmap.vehicles.VehicleParams`)."""

    weight_n: float              # W [N]
    power_w: float               # P [W]
    driveline_efficiency: float  # eta [-]
    max_speed_ms: float          # v_max [m/s]

    @classmethod
    def of(cls, params) -> Drive:
        return cls(params.weight_n, params.power_w, params.driveline_efficiency,
                   params.max_speed_ms)


@dataclass
class CostScene:
    """The rasters a travel-time graph is built from, all on one grid of shape (h, w).

    Parameters
    ----------
    speed_kmh : ndarray   the map's speed [km/h]: NaN nodata, 0 NOGO.
    dx_m, dy_m : ndarray, shape (h,)   ground distance [m] between neighbouring columns and
        rows, per row (:func:`snowmap.io.slope.pixel_size_m`).
    elevation_m : ndarray, optional   DEM on the grid [m]; without it every move is level.
    slope_rad : ndarray, optional   the steepest slope [rad] the speed map was computed for.
    resistance_n : ndarray, optional   the map's total resistance R [N] at that slope.
    drive : Drive, optional   the vehicle.

    With all four optional inputs the cost is direction-dependent; otherwise it is
    isotropic (the map's speed whatever the direction of the move).
    """

    speed_kmh: np.ndarray
    dx_m: np.ndarray
    dy_m: np.ndarray
    elevation_m: np.ndarray | None = None
    slope_rad: np.ndarray | None = None
    resistance_n: np.ndarray | None = None
    drive: Drive | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.speed_kmh.shape

    @property
    def passable(self) -> np.ndarray:
        """GO pixels: finite speed > 0."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.speed_kmh) & (self.speed_kmh > 0)

    @property
    def cost_model(self) -> str:
        directional = all(a is not None for a in (self.elevation_m, self.slope_rad,
                                                  self.resistance_n, self.drive))
        return DIRECTIONAL if directional else ISOTROPIC


@njit(cache=True, nogil=True, error_model='numpy')
def speed_along_grade_ms(level_resistance_n, sin_grade, weight_n, power_w, efficiency,
                         max_speed_ms):
    """Power-limited speed [m/s] on a grade, from the resistance on the level.

    Parameters
    ----------
    level_resistance_n : float   R_0 [N]: the total resistance without the grade term,
        R_0 = R(theta) - W sin(theta), R the map's resistance at its steepest slope theta.
    sin_grade : float   sine of the grade along the move [-], > 0 uphill.
    weight_n, power_w, efficiency, max_speed_ms : float   W [N], P [W], eta [-], v_max [m/s].

    Returns
    -------
    float   v = min(v_max, eta P / (R_0 + W sin g)), v_max where that resistance is <= 0
    (:func:`snowmap.physics.nrmm.speed.speed_power_limited`).

    Notes
    -----
    The NRMM resistance is snow + chains + W sin(slope) + f_r W cos(slope), the chain term
    0.012 W cos(slope) on packed snow and ice (see
    :func:`snowmap.physics.nrmm.model.nrmm_point`): only the grade term and the cosines
    depend on the slope. This keeps the cosine terms at the map's steepest slope theta, an
    error of at most (f_r + 0.012) W (1 - cos theta) in R: 0.43 % of the weight for the
    largest coefficient (f_r = 0.06, wheels on soil) on a 20 deg slope, 0.11 % on 10 deg
    (tests/routes/test_cost.py checks it against ``nrmm_point`` on the grade itself). The
    traction is not re-evaluated: the normal load W cos(g) on a gentler grade only adds
    traction, so a pixel GO uphill stays GO.
    """
    return speed_power_limited(power_w, efficiency, level_resistance_n + weight_n * sin_grade,
                               max_speed_ms)


@njit(cache=True, nogil=True, error_model='numpy')
def pace_along_grade_s_per_m(level_resistance_n, sin_grade, weight_n, inverse_pull_w,
                             inverse_max_speed):
    """1 / :func:`speed_along_grade_ms` [s/m] without a division: the graph kernel's form
    (the divisions made the kernel 1.7x slower, measured).

    Parameters
    ----------
    level_resistance_n, sin_grade, weight_n : float   as for :func:`speed_along_grade_ms`.
    inverse_pull_w : float   1 / (eta P) [1/W].
    inverse_max_speed : float   1 / v_max [s/m].

    Returns
    -------
    float   max(1 / v_max, (R_0 + W sin g) / (eta P)): 1 / min(v_max, eta P / R), and
    1 / v_max where R <= 0, as :func:`snowmap.physics.nrmm.speed.speed_power_limited`.
    """
    return max(inverse_max_speed, (level_resistance_n + weight_n * sin_grade) * inverse_pull_w)


@njit(cache=True, nogil=True)
def move_length_m(i, j, i2, j2, dx_rows, dy_rows, z, has_z):
    """Ground length l [m] and rise dz [m] of the move from pixel (i, j) to (i2, j2)."""
    dx = 0.5 * (dx_rows[i] + dx_rows[i2]) * abs(j2 - j)
    dy = 0.5 * (dy_rows[i] + dy_rows[i2]) * abs(i2 - i)
    dz = 0.0
    if has_z:
        dz = z[i2, j2] - z[i, j]
        if math.isnan(dz):
            dz = 0.0  # a DEM hole inside the mapped area: take the move as level
    return math.sqrt(dx * dx + dy * dy + dz * dz), dz


@njit(cache=True, nogil=True, parallel=True, error_model='numpy')
def _level_resistance(resistance, slope, weight_n, level, sin_slope):
    """Per pixel: R_0 = R - W sin(theta) [N] and sin(theta), once, not once per move."""
    h, w = resistance.shape
    for i in prange(h):
        for j in range(w):
            grade = grade_resistance(weight_n, slope[i, j])
            level[i, j] = resistance[i, j] - grade
            sin_slope[i, j] = grade / weight_n


@njit(cache=True, nogil=True, parallel=True)
def _passable_padded(speed_kmh, go):
    """``go[1:-1, 1:-1]`` = 1 where the speed is finite and > 0 (:attr:`CostScene.passable`),
    a border of 0 around it: the move count needs no bounds checks."""
    h, w = speed_kmh.shape
    for i in prange(h + 2):
        if i == 0 or i == h + 1:
            go[i, :] = 0
            continue
        go[i, 0] = 0
        go[i, w + 1] = 0
        for j in range(w):
            v = speed_kmh[i - 1, j]
            go[i, j + 1] = (v > 0.0) & (v < math.inf)


@njit(cache=True, nogil=True, parallel=True)
def _count_moves(go, mask, indptr):
    """Per pixel p: the bit mask of its moves (bit k: :data:`MOVES` [k]) and their count in
    ``indptr[p + 1]``. A move needs both pixels passable, and a diagonal one also one of the
    two pixels beside it (a diagonal wall does not leak)."""
    h, w = go.shape[0] - 2, go.shape[1] - 2
    for i in prange(h):
        up, row, down = go[i], go[i + 1], go[i + 2]
        for j in range(w):
            c = row[j + 1]
            n, s = up[j + 1], down[j + 1]
            west, east = row[j], row[j + 2]
            nw = up[j] & (n | west)
            ne = up[j + 2] & (n | east)
            sw = down[j] & (s | west)
            se = down[j + 2] & (s | east)
            # Bits in MOVES order: N, W, E, S, NW, NE, SW, SE.
            m = (n | (west << 1) | (east << 2) | (s << 3) | (nw << 4) | (ne << 5) | (sw << 6)
                 | (se << 7)) * c
            mask[i * w + j] = m
            indptr[i * w + j + 1] = (n + west + east + s + nw + ne + sw + se) * c


# PREFIX[m, k]: how many of the moves before slot k the move mask m holds (the place of
# move k in its pixel's row of the graph).
PREFIX = np.array([[bin(m & ((1 << k) - 1)).count("1") for k in range(len(MOVES))]
                   for m in range(1 << len(MOVES))], np.int32)


@njit(cache=True, nogil=True, error_model='numpy')
def _pair_times(zp, zq, has_z, lp, lq, sp, sq, vp, vq, directional, drive3, flat2, fwd, back):
    """The times [h] of the moves p -> q (``fwd``) and q -> p (``back``) of one pair
    direction along a row: element t of each array is pixel p or q of move t.

    A move's length is :func:`move_length_m`'s with the per-row terms taken out (the same
    bits); its pace at each end is :func:`pace_along_grade_s_per_m` on the move's grade
    clipped to the pixel's steepest slope (no speed below the map's), or the map's speed
    (isotropic). One loop without stores to the graph, which the compiler vectorises:
    the times of every pair of a row, passable or not, then a copy of the ones the graph
    holds took about 0.8x the CPU time of timing only the graph's moves (measured at 2048^2).
    """
    for t in range(fwd.size):
        dz = 0.0
        if has_z:
            dz = np.float64(zq[t] - zp[t])
            dz = 0.0 if math.isnan(dz) else dz  # a DEM hole inside the mapped area: level
        length = math.sqrt(flat2 + dz * dz)
        g = dz / length
        if directional:
            sa, sb = np.float64(sp[t]), np.float64(sq[t])
            la, lb = np.float64(lp[t]), np.float64(lq[t])
            forward = (pace_along_grade_s_per_m(la, min(max(g, -sa), sa), *drive3)
                       + pace_along_grade_s_per_m(lb, min(max(g, -sb), sb), *drive3))
            reverse = (pace_along_grade_s_per_m(lb, min(max(-g, -sb), sb), *drive3)
                       + pace_along_grade_s_per_m(la, min(max(-g, -sa), sa), *drive3))
        else:
            pa, pb = KMH_PER_MS / vp[t], KMH_PER_MS / vq[t]
            forward = pa + pb
            reverse = pb + pa
        fwd[t] = 0.5 * length * forward / SECONDS_PER_HOUR
        back[t] = 0.5 * length * reverse / SECONDS_PER_HOUR


@njit(cache=True, nogil=True, parallel=True, error_model='numpy')
def _fill_moves(speed_kmh, z, has_z, level, sin_slope, directional, drive, dx_rows, dy_rows,
                moves, pairs, mask, prefix, indptr, indices, hours):
    """Each move's target and time [h] into the CSR arrays ``indices`` and ``hours``.

    Each forward move p -> q (E, S, SW, SE) is timed with its reverse q -> p: one length
    and rise for both (1.3x faster than each move on its own, measured at 2048^2), a row
    at a time (:func:`_pair_times`). Row i writes the forward moves of row i and the
    reverse ones of rows i and i + 1, no place another row writes.
    """
    h, w = speed_kmh.shape
    drive3 = (drive[0], drive[1], drive[2])  # W, 1 / (eta P), 1 / v_max
    none = speed_kmh[0, :0]  # for the rasters a scene does not have
    for i in prange(h):
        fwd = np.empty(w)
        back = np.empty(w)
        for f in range(pairs.shape[0]):
            k, r = pairs[f, 0], pairs[f, 1]
            di, dj = moves[k, 0], moves[k, 1]
            i2 = i + di
            if i2 >= h:
                continue
            dx = 0.5 * (dx_rows[i] + dx_rows[i2]) * abs(dj)
            dy = 0.5 * (dy_rows[i] + dy_rows[i2]) * abs(di)
            j0, j1 = max(0, -dj), min(w, w - dj)
            p, q = slice(j0, j1), slice(j0 + dj, j1 + dj)
            zp, zq = (z[i, p], z[i2, q]) if has_z else (none, none)
            lp, lq = (level[i, p], level[i2, q]) if directional else (none, none)
            sp, sq = (sin_slope[i, p], sin_slope[i2, q]) if directional else (none, none)
            _pair_times(zp, zq, has_z, lp, lq, sp, sq, speed_kmh[i, p], speed_kmh[i2, q],
                        directional, drive3, dx * dx + dy * dy, fwd[p], back[p])
            bit = np.uint8(1 << k)
            for j in range(j0, j1):
                a = i * w + j
                mp = mask[a]
                if not mp & bit:
                    continue
                b = a + di * w + dj
                slot = indptr[a] + prefix[mp, k]
                indices[slot] = b
                hours[slot] = fwd[j]
                slot = indptr[b] + prefix[mask[b], r]
                indices[slot] = a
                hours[slot] = back[j]


class MoveGraph(NamedTuple):
    """The moves of a :class:`CostScene`: ``matrix`` [h], the CSR graph scipy searches."""

    matrix: scipy.sparse.csr_matrix
    shape: tuple[int, int]
    cost_model: str


def _lazy_array(count: int, dtype) -> np.ndarray:
    """An uninitialised array in an anonymous private mapping of its own.

    Untouched pages cost neither time nor memory, so a buffer can be sized for the most
    moves a grid can have (8 per pixel) and only the pages the moves fill are ever faulted
    in. The pages are 4 KiB: numpy advises huge pages for its large arrays, and on a
    virtual machine whose host takes back freed memory a huge page first touched costs
    more than the same memory in small pages (2.7 s against 1.8 s of system time for
    1.3 GB, measured on the benchmark machine).
    """
    dtype = np.dtype(dtype)
    if not hasattr(mmap, "MAP_PRIVATE"):  # not a POSIX system: numpy's own allocation
        return np.empty(count, dtype)
    memory = mmap.mmap(-1, max(count * dtype.itemsize, 1),
                       flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    return np.frombuffer(memory, dtype, count)


class GraphBuffers:
    """The CSR arrays of a move graph, kept to build the next graph into.

    The chain scenarios of a run are graphs of the same grid: building the second into
    the first one's memory needs no fresh pages, which cost more than the fill pass
    itself when the kernel has to supply them (BENCHMARKS.md figure 6). A graph built
    into the buffers is overwritten by the next one.
    """

    def __init__(self):
        self._pixels = -1
        self._arrays = None

    def take(self, pixels: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(indptr, indices, hours) for a grid of ``pixels``: row pointers, and room for
        8 moves per pixel."""
        if pixels > self._pixels:
            self._arrays = (_lazy_array(pixels + 1, np.int32),
                            _lazy_array(8 * pixels, np.int32),
                            _lazy_array(8 * pixels, np.float64))
            self._pixels = pixels
        indptr, indices, hours = self._arrays
        return indptr[:pixels + 1], indices, hours


def move_graph(scene: CostScene, buffers: GraphBuffers | None = None) -> MoveGraph:
    """The directed graph of every move's travel time [h] (see the module notes).

    Built straight into scipy's CSR arrays, each pixel's moves in :data:`MOVES` order:
    a count pass (the moves between passable pixels), the row pointers, a fill pass.
    No move of an impassable pixel is stored, so the graph holds 12 bytes (float64 time,
    int32 target) per possible move and 4 per pixel. With ``buffers`` the arrays are
    those of the previous graph built into them (which this one overwrites).
    """
    h, w = scene.shape
    n = h * w
    if 8 * n >= 2 ** 31:
        raise ValueError(f"a {h} x {w} grid has too many moves for scipy's int32 graph indices")
    indptr, indices, hours = (buffers or GraphBuffers()).take(n)
    speed = np.ascontiguousarray(scene.speed_kmh, np.float32)
    has_z = scene.elevation_m is not None
    z = np.ascontiguousarray(scene.elevation_m if has_z else np.zeros((1, 1)), np.float32)
    go = np.empty((h + 2, w + 2), np.uint8)
    _passable_padded(speed, go)
    mask = np.empty(n, np.uint8)
    indptr[0] = 0
    _count_moves(go, mask, indptr)
    del go
    np.cumsum(indptr, out=indptr)
    nnz = int(indptr[-1])
    directional = scene.cost_model == DIRECTIONAL
    if directional:
        level = np.empty((h, w), np.float32)
        sin_slope = np.empty((h, w), np.float32)
        _level_resistance(np.ascontiguousarray(scene.resistance_n, np.float32),
                          np.ascontiguousarray(scene.slope_rad, np.float32),
                          scene.drive.weight_n, level, sin_slope)
        d = scene.drive
        drive = np.array([d.weight_n, 1.0 / (d.driveline_efficiency * d.power_w),
                          1.0 / d.max_speed_ms])
    else:
        level = sin_slope = np.zeros((1, 1), np.float32)
        drive = np.zeros(3)
    dx = np.ascontiguousarray(np.broadcast_to(np.asarray(scene.dx_m, np.float64).ravel(), (h,)))
    dy = np.ascontiguousarray(np.broadcast_to(np.asarray(scene.dy_m, np.float64).ravel(), (h,)))
    indices, hours = indices[:nnz], hours[:nnz]
    _fill_moves(speed, z, has_z, level, sin_slope, directional, drive, dx, dy, MOVES, MOVE_PAIRS,
                mask, PREFIX, indptr, indices, hours)
    del level, sin_slope, mask
    matrix = scipy.sparse.csr_matrix((hours, indices, indptr), shape=(n, n), copy=False)
    return MoveGraph(matrix, (h, w), scene.cost_model)
