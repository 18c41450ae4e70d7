"""Least travel time from a start, and the least-time route through given points.

The search is scipy's Dijkstra (:func:`scipy.sparse.csgraph.dijkstra`) on the directed
move graph of :mod:`snowmap.routes.cost`. scikit-image's ``MCP_Geometric`` cannot give a
move a cost that depends on its direction, and ``MCP_Flexible`` does so only through a
Python call per move: 0.7 microseconds a call with a minimal grade hook, about four calls
per pixel (measured at 256^2), so some 50 s of hooks alone on a 4096^2 map. scipy's
Dijkstra takes the direction-dependent costs as they are; on an isotropic cost the move
graph and this search took 0.86-1.38x ``MCP_Geometric``'s CPU time at 4096^2 and
0.96-1.00x at 8192^2 over three runs of BENCHMARKS.md figure 6, so in CPU time no run
favours ``MCP_Geometric`` even there; in wall time on the loaded machine it was faster in
some (1.48x at 8192^2 in the spliced run), and it needs less memory (one cost per pixel,
not one per move).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage
from numba import njit, prange
from scipy.sparse.csgraph import dijkstra

from snowmap.routes.cost import MoveGraph, move_length_m

# Speed classes of the route shares [km/h]: (lower bound, label).
SPEED_CLASSES = ((0.0, "0-5"), (5.0, "5-10"), (10.0, "10-20"), (20.0, "20-40"), (40.0, "40+"))


def travel_time_h(graph: MoveGraph, start: int) -> tuple[np.ndarray, np.ndarray]:
    """Least travel time [h] from pixel ``start`` (a flat index) to every pixel.

    Returns
    -------
    (hours, predecessors) : float64 (n,), inf where unreachable; int32 (n,), the pixel each
    least-time path arrives from, -9999 for the start and unreachable pixels.
    """
    hours, predecessors = dijkstra(graph.matrix, directed=True, indices=start,
                                   return_predecessors=True)
    return hours, predecessors


def hours_raster(hours: np.ndarray, shape) -> np.ndarray:
    """The travel times of :func:`travel_time_h` as a float32 raster of ``shape``, NaN
    (the COG's nodata) where unreachable."""
    raster = np.empty(hours.size, np.float32)
    _float32_nan_for_inf(hours, raster)
    return raster.reshape(shape)


@njit(cache=True, nogil=True, parallel=True)
def _float32_nan_for_inf(hours, out):
    """``out`` = ``hours`` rounded to float32, NaN where that is infinite: one pass on every
    core, not a cast, a mask and a copy."""
    for p in prange(hours.size):
        v = np.float32(hours[p])
        out[p] = np.float32(np.nan) if math.isinf(v) else v


def trace(predecessors: np.ndarray, start: int, end: int) -> np.ndarray:
    """The pixels (flat indices) of the least-time path from ``start`` to ``end``."""
    path = [end]
    while path[-1] != start:
        before = predecessors[path[-1]]
        if before < 0:
            raise ValueError(f"pixel {end} is not reachable from pixel {start}")
        path.append(int(before))
    return np.array(path[::-1], np.int64)


class NoRoute(Exception):
    """Leg ``leg`` (0: from the first point to the second) has no route."""

    def __init__(self, leg: int):
        super().__init__(f"leg {leg} has no route")
        self.leg = leg


@dataclass
class Route:
    """A least-time route: its pixels, time, length and the share of it per speed class."""

    pixels: np.ndarray            # flat indices, start to end
    time_h: float
    length_km: float
    leg_times_h: list[float]
    share_by_speed_kmh: dict[str, float] = field(default_factory=dict)

    @property
    def mean_speed_kmh(self) -> float:
        return self.length_km / self.time_h if self.time_h > 0 else 0.0


def route_through(graph: MoveGraph, points: list[int], elevation_m, dx_m, dy_m,
                  first_leg=None) -> Route:
    """The least-time route from ``points[0]`` through each of ``points`` in turn.

    ``first_leg`` may pass the :func:`travel_time_h` result from ``points[0]`` to save its
    search. Raises :class:`NoRoute` naming the first leg without a route.
    """
    pixels, legs = [np.array(points[:1], np.int64)], []
    for k, (a, b) in enumerate(zip(points[:-1], points[1:])):
        hours, pred = first_leg if (k == 0 and first_leg is not None) else travel_time_h(graph, a)
        if not np.isfinite(hours[b]):
            raise NoRoute(k)
        legs.append(float(hours[b]))
        pixels.append(trace(pred, a, b)[1:])
    path = np.concatenate(pixels)
    lengths, hours = move_costs(graph, path, elevation_m, dx_m, dy_m)
    total_km = float(lengths.sum()) / 1000.0
    share = {}
    if lengths.size:
        with np.errstate(divide="ignore"):
            speed = lengths / 1000.0 / hours
        bounds = [lo for lo, _ in SPEED_CLASSES[1:]]
        klass = np.digitize(speed, bounds)
        share = {label: float(lengths[klass == c].sum() / lengths.sum())
                 for c, (_, label) in enumerate(SPEED_CLASSES)}
    return Route(path, float(hours.sum()), total_km, legs, share)


def move_costs(graph: MoveGraph, path: np.ndarray, elevation_m, dx_m, dy_m):
    """Ground length [m] and time [h] of each move of ``path``."""
    h, w = graph.shape
    has_z = elevation_m is not None
    z = np.ascontiguousarray(elevation_m if has_z else np.zeros((1, 1)), np.float32)
    dx = np.ascontiguousarray(np.broadcast_to(np.asarray(dx_m, np.float64).ravel(), (h,)))
    dy = np.ascontiguousarray(np.broadcast_to(np.asarray(dy_m, np.float64).ravel(), (h,)))
    lengths = np.empty(max(path.size - 1, 0))
    hours = np.empty_like(lengths)
    m = graph.matrix
    _path_moves(np.ascontiguousarray(path, np.int64), w, dx, dy, z, has_z, m.indptr, m.indices,
                m.data, lengths, hours)
    if np.isnan(hours).any():  # the path comes from this graph's search: a bug, not input
        raise RuntimeError("a move of the route is not in the move graph")
    return lengths, hours


@njit(cache=True, nogil=True)
def _path_moves(path, w, dx, dy, z, has_z, indptr, indices, data, lengths, hours):
    """:func:`move_costs` per move: :func:`move_length_m` and the graph's time of the move."""
    for k in range(path.size - 1):
        a, b = path[k], path[k + 1]
        lengths[k] = move_length_m(a // w, a % w, b // w, b % w, dx, dy, z, has_z)[0]
        hours[k] = math.nan  # found below, or the caller raises
        for e in range(indptr[a], indptr[a + 1]):
            if indices[e] == b:
                hours[k] = data[e]
                break


def no_route_reason(valid: np.ndarray, start: int, end: int) -> str:
    """Why there is no route from ``start`` to ``end`` (flat indices) on a grid whose
    mapped (not nodata) pixels are ``valid``: whether nodata cuts them apart, or NOGO."""
    # 4-connected: a diagonal move between two impassable pixels is not allowed (cost.py),
    # so what diagonal moves reach, orthogonal moves reach too.
    labels, _ = scipy.ndimage.label(valid)
    flat = labels.ravel()
    if flat[start] != flat[end]:
        return "every path leaves the mapped area (crosses nodata)"
    return "every path crosses NOGO"
