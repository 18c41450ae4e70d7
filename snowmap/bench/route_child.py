"""``python -m snowmap.bench.route_child MODE SIDE OUT.json``: timed travel-time searches.

Run by figure 6 of the benchmarks in a process of its own (through
:func:`snowmap.bench.measure.run_child`, for its peak RSS). The scenes are synthetic but
map-like: the DEM of :mod:`snowmap.bench.scenes`, its Horn slope, a resistance that grows
with the snow load and the grade, the power-limited speed of the HEMTT, NOGO where the
snow is deep or the resistance high, nodata outside the "survey" of the scene's depth; one
scene without chains and one with (:func:`scenes_pair`). Every mode does both, one after
the other in one process as ``snowmap route`` does, and times the sum.

MODE
    ``snowmap``: what ``snowmap route`` does for the chain scenarios once the rasters are
    read: per scenario the move graph (:func:`snowmap.routes.cost.move_graph`, both into
    the same :class:`~snowmap.routes.cost.GraphBuffers`), the search from the start, the
    route to the far corner and the travel-time raster, timed together.
    ``bare``: per scenario the same graph built untimed, then only the library call on it
    (``scipy.sparse.csgraph.dijkstra`` from the start, with predecessors).
    ``isotropic``: the move graph of the map's speeds alone (no DEM: level moves, the same
    problem as ``mcp``'s) and the search from the start, timed together.
    ``mcp``: scikit-image's ``MCP_Geometric`` on the isotropic cost array (s/m, inf where
    impassable) from the same start: the library the issue suggested, for reference.
"""

from __future__ import annotations

import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np

from snowmap.bench import scenes
from snowmap.io.slope import slope_horn
from snowmap.routes.cost import CostScene, Drive, GraphBuffers, move_graph
from snowmap.routes.search import hours_raster, route_through, travel_time_h
from snowmap.vehicles import load_vehicle

STRIP = 512


# Chains: their resistance term on packed snow (0.012 W, see snowmap.routes.cost) and the
# traction they add, as a higher resistance the vehicle can still climb against.
CHAINS_RESISTANCE = 0.012
NOGO_RESISTANCE = (0.6, 0.7)  # of the weight, without and with chains


def scenes_pair(side: int) -> tuple[CostScene, CostScene]:
    """The synthetic cost scenes of ``side`` x ``side`` pixels without and with chains,
    built strip by strip: chains add GO pixels and slow the GO ones a little. The two
    share the DEM and slope, as a run's chain scenarios do."""
    drive = Drive.of(load_vehicle("hemtt").params)
    speed = np.empty((2, side, side), np.float32)
    resistance = np.empty((2, side, side), np.float32)
    slope = np.empty((side, side), np.float32)
    dem = np.empty((side, side), np.float32)
    for row in range(0, side, STRIP):
        h = min(STRIP, side - row)
        f = scenes.fields(row - 1, -1, h + 2, side + 2)
        inner = (slice(1, -1), slice(1, -1))
        theta = slope_horn(f["dem"], scenes.PIXEL_M, scenes.PIXEL_M)
        depth, density = f["depth"][inner], f["density"][inner]
        rows = slice(row, row + h)
        for chains in (0, 1):
            r = drive.weight_n * (0.06 + CHAINS_RESISTANCE * chains
                                  + 0.2 * depth * density / 400.0 + np.sin(theta))
            v = np.minimum(drive.max_speed_ms,
                           drive.driveline_efficiency * drive.power_w / r) * 3.6
            v[(depth > 1.0) | (r > NOGO_RESISTANCE[chains] * drive.weight_n)] = 0.0
            v[np.isnan(depth)] = np.nan
            speed[chains, rows], resistance[chains, rows] = v, r
        slope[rows], dem[rows] = theta, f["dem"][inner]
    spacing = np.full(side, scenes.PIXEL_M)
    return tuple(CostScene(speed[c], spacing, spacing, dem, slope, resistance[c], drive)
                 for c in (0, 1))


def endpoints(cost: CostScene) -> tuple[int, int]:
    """The two pixels of the largest connected GO region nearest the top-left and the
    bottom-right corner (flat indices)."""
    import scipy.ndimage

    labels, _ = scipy.ndimage.label(cost.passable)
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    pixels = np.flatnonzero(labels.ravel() == largest)
    del labels
    rank = pixels // cost.shape[1] + pixels % cost.shape[1]
    return int(pixels[np.argmin(rank)]), int(pixels[np.argmax(rank)])


def _clock() -> np.ndarray:
    """Wall, CPU (all threads), user and system time [s]."""
    u = resource.getrusage(resource.RUSAGE_SELF)
    return np.array([time.perf_counter(), time.process_time(), u.ru_utime, u.ru_stime])


def main(mode: str, side: int, out: Path) -> int:
    pair = scenes_pair(side)
    start, end = endpoints(pair[0])
    # Load the numba kernels from their cache (or compile them) before any clock starts:
    # the first use is figure 8's subject, not this one's.
    tiny = scenes_pair(16)[0]
    graph = move_graph(tiny)
    hours_raster(travel_time_h(graph, 0)[0], tiny.shape)
    route_through(graph, [0, 0], tiny.elevation_m, tiny.dx_m, tiny.dy_m)
    result = {"mode": mode, "side": side, "scenarios": []}
    total = np.zeros(4)
    if mode == "snowmap":
        rasters, buffers = [], GraphBuffers()
        for cost in pair:
            t0 = _clock()
            graph = move_graph(cost, buffers)
            t1 = _clock()
            first = travel_time_h(graph, start)
            t2 = _clock()
            route = route_through(graph, [start, end], cost.elevation_m, cost.dx_m, cost.dy_m,
                                  first)
            t3 = _clock()
            rasters.append(hours_raster(first[0], cost.shape))  # the travel-time raster
            t4 = _clock()
            total += t4 - t0
            m = graph.matrix
            result["scenarios"].append({
                "graph_s": t1[0] - t0[0], "graph_cpu_s": t1[1] - t0[1],
                "graph_user_s": t1[2] - t0[2], "graph_sys_s": t1[3] - t0[3],
                "search_s": t2[0] - t1[0], "search_cpu_s": t2[1] - t1[1],
                "route_s": t3[0] - t2[0], "raster_s": t4[0] - t3[0], "time_h": route.time_h,
                "reached": float(np.isfinite(rasters[-1]).mean()),
                "graph_bytes": m.data.nbytes + m.indices.nbytes + m.indptr.nbytes})
            del graph, first, m
    elif mode == "isotropic":
        buffers = GraphBuffers()
        for cost in pair:
            flat = CostScene(cost.speed_kmh, cost.dx_m, cost.dy_m)
            t0 = _clock()
            graph = move_graph(flat, buffers)
            t1 = _clock()
            hours, _ = travel_time_h(graph, start)
            t2 = _clock()
            total += t2 - t0
            result["scenarios"].append({"graph_s": t1[0] - t0[0], "time_h": float(hours[end])})
            del graph, hours, _
    elif mode == "bare":
        from scipy.sparse.csgraph import dijkstra
        for cost in pair:
            graph = move_graph(cost)
            t0 = _clock()
            hours, _ = dijkstra(graph.matrix, directed=True, indices=start,
                                return_predecessors=True)
            total += _clock() - t0
            result["scenarios"].append({"time_h": float(hours[end])})
            del graph, hours, _
    elif mode == "mcp":
        from skimage.graph import MCP_Geometric
        for cost in pair:
            with np.errstate(divide="ignore", invalid="ignore"):
                pace = np.where(cost.passable, 3.6 / cost.speed_kmh / 3600.0, np.inf)  # h/m
            t0 = _clock()
            mcp = MCP_Geometric(pace, sampling=(scenes.PIXEL_M, scenes.PIXEL_M))
            hours, _ = mcp.find_costs([divmod(start, side)])
            total += _clock() - t0
            result["scenarios"].append({"time_h": float(hours.ravel()[end])})
            del mcp, hours, _, pace
    else:
        raise SystemExit(f"unknown mode {mode!r}")
    result.update(seconds=total[0], cpu_s=total[1], user_s=total[2], sys_s=total[3])
    out.write_text(json.dumps(result))
    return 0 if all(math.isfinite(s["time_h"]) for s in result["scenarios"]) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])))
