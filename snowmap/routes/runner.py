"""Routes on the output folder of a run: travel-time COGs, route files, summary, figures.

:func:`route_run` reads the speed (and resistance) maps of each chain scenario from a run
folder, the DEM the run used, and writes into ``<run>/route/``, all or nothing through an
:class:`~snowmap.io.write.OutputSet` (a folder of its own: a set with ``overwrite``
deletes the other products of its folder)::

    traveltime_<s>.tif     hours from the start, float32 COG, NaN where unreachable
    route_<s>.geojson      the least-time route (LineString, map CRS) and its numbers
    route_<s>.gpx          the same route as a GPX track (WGS84)
    isochrones_<s>.geojson reached-within polygons at the requested hours
    route_summary.json     time and length per scenario and the time chains save
    route.png, traveltime.png   the routes over the speed maps; travel time with isochrones
"""

from __future__ import annotations

import datetime
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError
from rasterio.enums import Resampling
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window

from snowmap import __version__
from snowmap.catalogue import SCENARIO_LABELS, output_name
from snowmap.errors import UserError
from snowmap.io.compression import DEFAULT_COMPRESS
from snowmap.io.read import Grid
from snowmap.io.slope import pixel_size_m, slope_horn
from snowmap.io.write import OutputSet, ProductSpec
from snowmap.report import write_route_report
from snowmap.routes.cost import (
    ISOTROPIC,
    OCTILE_ERROR,
    CostScene,
    Drive,
    GraphBuffers,
    move_graph,
)
from snowmap.routes.export import feature_collection, isochrone_features, route_feature, write_gpx
from snowmap.routes.search import (
    NoRoute,
    hours_raster,
    no_route_reason,
    route_through,
    travel_time_h,
)
from snowmap.scenario import RouteSpec

log = logging.getLogger("snowmap")

ROUTE_DIR = "route"
SUMMARY_FILE = "route_summary.json"
ROUTE_PNG = "route.png"
TRAVELTIME_PNG = "traveltime.png"
REPORT_FILE = "report.html"
ISOCHRONE_COUNT = 4  # levels chosen when none are given
ISOTROPIC_NOTE = ("isotropic cost: the map's speed, for the steepest uphill slope, in every "
                  "direction; overestimates the time of moves across or down a slope")
LEVEL_NOTE = "isotropic cost: the run ignored the slope (slope = level), and so do the routes"
DIRECTIONAL_NOTE = ("speed along each move's own grade from the DEM (the map's speed is for the "
                    "steepest uphill slope)")


class RouteError(UserError):
    """A route request that cannot be served: bad point, bad CRS, not a run folder."""


@dataclass
class RunMaps:
    """What a route needs of a run folder, on the run's grid."""

    run_dir: Path
    summary: dict
    grid: Grid
    tags: dict
    scenarios: tuple[str, ...]
    speed_kmh: dict
    resistance_n: dict
    elevation_m: np.ndarray | None
    slope_rad: np.ndarray | None
    dx_m: np.ndarray
    dy_m: np.ndarray
    drive: Drive | None

    def cost_scene(self, scenario: str, rows=slice(None), cols=slice(None)) -> CostScene:
        """The cost inputs of ``scenario`` in the window ``rows`` x ``cols``."""
        def cut(a):
            return None if a is None else a[rows, cols]
        return CostScene(cut(self.speed_kmh[scenario]), self.dx_m[rows], self.dy_m[rows],
                         cut(self.elevation_m), cut(self.slope_rad),
                         cut(self.resistance_n.get(scenario)), self.drive)


def load_run(run_dir, vehicle=None) -> RunMaps:
    """Read the maps of a run folder (``summary.json`` and the GeoTIFFs ``snowmap run`` wrote).

    ``vehicle`` (a :class:`snowmap.vehicles.Vehicle`) gives the weight, power and top speed
    for direction-dependent costs; by default the run's vehicle is loaded by its name.
    Without a DEM, resistance maps or vehicle the cost is isotropic (logged).
    """
    run_dir = Path(run_dir)
    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        scenarios = tuple(summary["scenarios"])
        crs = summary["grid"]["crs"]
        if not scenarios:
            raise ValueError("no chain scenarios")
    except FileNotFoundError:
        raise RouteError(f"'{run_dir}': not the output folder of a run (no summary.json)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RouteError(f"'{run_dir / 'summary.json'}': not a snowmap run summary ({exc})") from None
    speed, resistance = {}, {}
    tags, grid = {}, None
    for s in scenarios:
        path = run_dir / f"{output_name('speed', s)}.tif"
        if not path.exists():
            raise RouteError(f"'{run_dir}': the run's speed map '{path.name}' is missing")
        with rasterio.open(path) as ds:
            speed[s] = ds.read(1, masked=True).astype(np.float32).filled(np.nan)
            tags = {k: v for k, v in ds.tags().items() if k not in ("product", "AREA_OR_POINT")}
            grid = Grid(ds.crs, ds.transform, ds.width, ds.height)
        path = run_dir / f"{output_name('resistance', s)}.tif"
        if path.exists():
            with rasterio.open(path) as ds:
                resistance[s] = ds.read(1, masked=True).astype(np.float32).filled(np.nan)
    h = grid.height
    dx, dy = (np.broadcast_to(np.asarray(v, np.float64), (h, 1))[:, 0].copy()
              for v in pixel_size_m(crs, grid.transform, 0, h))
    elevation = slope = None
    dem = summary.get("inputs", {}).get("dem")
    if dem is not None and summary.get("slope", "steepest") == "steepest":
        if Path(dem).exists():
            elevation = _dem_on_grid(dem, grid)
            slope = slope_horn(np.pad(elevation, 1, mode="edge"), dx[:, None],
                               dy[:, None]).astype(np.float32)
        else:
            log.warning("%s: the run's DEM '%s' is missing: routes ignore the grade", run_dir, dem)
    drive = None
    if summary.get("vehicle_kind") != "rover" and resistance:
        drive = _drive(summary["vehicle"], vehicle)
    maps = RunMaps(run_dir, summary, grid, tags, scenarios, speed, resistance, elevation, slope,
                   dx, dy, drive)
    return maps


def _dem_on_grid(path, grid: Grid) -> np.ndarray:
    """The DEM [m] on the run's grid, resampled as the run's reader does (bilinear)."""
    with rasterio.open(path) as ds:
        same = (ds.crs == grid.crs and ds.transform == grid.transform
                and (ds.width, ds.height) == (grid.width, grid.height))
        if same:
            return ds.read(1, masked=True).astype(np.float32).filled(np.nan)
        with WarpedVRT(ds, crs=grid.crs, transform=grid.transform, width=grid.width,
                       height=grid.height, resampling=Resampling.bilinear, dtype="float32",
                       nodata=np.nan) as vrt:
            return vrt.read(1)


def _drive(name: str, vehicle) -> Drive | None:
    if vehicle is None:
        from snowmap.families import load_model
        try:
            _, vehicle = load_model(name)
        except UserError as exc:
            log.warning("vehicle %s not found (%s): routes use the isotropic cost", name, exc)
            return None
    return Drive.of(vehicle.params)


@dataclass
class Point:
    name: str       # "from", "via 1", ..., "to"
    given: tuple[float, float]
    xy: tuple[float, float]   # in the map CRS
    row: int
    col: int

    def describe(self) -> str:
        return f"route point '{self.name}' ({self.given[0]:.10g}, {self.given[1]:.10g})"


def locate_points(request: RouteSpec, maps: RunMaps) -> list[Point]:
    """The request's points on the grid; a point outside the map, on nodata, or NOGO in
    every chain scenario is an error naming it."""
    named = [("from", request.start), *((f"via {k}", p) for k, p in enumerate(request.via, 1)),
             ("to", request.end)]
    given = np.array([p for _, p in named], np.float64)
    xy = given
    if request.crs is not None:
        try:
            source = CRS.from_user_input(request.crs)
        except CRSError:
            raise RouteError(f"route CRS {request.crs!r}: not a CRS pyproj knows") from None
        transformer = Transformer.from_crs(source, CRS.from_user_input(maps.grid.crs),
                                           always_xy=True)
        xs, ys = transformer.transform(given[:, 0], given[:, 1])
        xy = np.column_stack([xs, ys])
    inverse = ~maps.grid.transform
    points = []
    for (name, p), (x, y) in zip(named, xy):
        col, row = (math.floor(v) for v in inverse @ (x, y)) if np.isfinite([x, y]).all() else (-1, -1)
        point = Point(name, p, (float(x), float(y)), row, col)
        if not (0 <= row < maps.grid.height and 0 <= col < maps.grid.width):
            raise RouteError(f"{point.describe()} is outside the map "
                             f"({_bounds(maps.grid)} in {maps.grid.crs})")
        speeds = {s: maps.speed_kmh[s][row, col] for s in maps.scenarios}
        if all(math.isnan(v) for v in speeds.values()):
            raise RouteError(f"{point.describe()} is on nodata (row {row}, column {col}): "
                             "the map has no speed there")
        if all(not v > 0 for v in speeds.values()):
            raise RouteError(f"{point.describe()} is on a NOGO pixel (row {row}, column {col}) "
                             f"{_scenarios_text(maps.scenarios)}")
        points.append(point)
    return points


def _scenarios_text(scenarios) -> str:
    return " and ".join(SCENARIO_LABELS.get(s, s) for s in scenarios)


def _bounds(grid: Grid) -> str:
    t = grid.transform
    xs = sorted((t.c, t.c + t.a * grid.width))
    ys = sorted((t.f, t.f + t.e * grid.height))
    return f"x {xs[0]:g}..{xs[1]:g}, y {ys[0]:g}..{ys[1]:g}"


def route_run(run_dir, request: RouteSpec, out_dir=None, overwrite: bool = False, echo=print,
              vehicle=None, compress: str = DEFAULT_COMPRESS) -> dict:
    """Travel times, routes, isochrones and figures for ``request`` on a run folder.

    Returns the summary document (also written as ``route_summary.json``).
    """
    maps = load_run(run_dir, vehicle)
    points = locate_points(request, maps)
    out_dir = Path(out_dir) if out_dir is not None else maps.run_dir / ROUTE_DIR
    w = maps.grid.width
    window = corridor(maps, points, request.corridor_km)
    cost_model = maps.cost_scene(maps.scenarios[0]).cost_model
    specs = {output_name("traveltime", s): ProductSpec("float32", math.nan,
                                            f"least travel time from the start, {SCENARIO_LABELS.get(s, s)}",
                                            "h", ramp="sequential", style_group="traveltime")
             for s in maps.scenarios}
    json_files = (SUMMARY_FILE, *(f"{output_name(kind, s)}.geojson" for s in maps.scenarios
                                  for kind in ("route", "isochrones")))
    extra_files = (*(f"{output_name('route', s)}.gpx" for s in maps.scenarios), ROUTE_PNG, TRAVELTIME_PNG,
                   REPORT_FILE)
    tags = {**maps.tags, "cost_model": cost_model, "route_from": f"{points[0].xy}",
            "route_to": f"{points[-1].xy}", "snowmap_version": __version__}
    results, hours_maps, lines, pixels_of = {}, {}, {}, {}
    valid = np.isfinite(maps.speed_kmh[maps.scenarios[0]])
    buffers = GraphBuffers()  # every scenario's graph in the same memory
    with OutputSet(out_dir, maps.grid, specs, tags, overwrite=overwrite, json_files=json_files,
                   extra_files=extra_files, compress=compress) as out:
        for s in maps.scenarios:
            results[s], hours_maps[s], pixels_of[s] = _route_scenario(maps, s, points, valid,
                                                                      request.corridor_km, buffers)
            out.write(output_name("traveltime", s), Window(0, 0, w, maps.grid.height), hours_maps[s])
        # One set of levels for every scenario, so that their isochrones compare.
        levels = request.isochrones or nice_levels(max(hours_maps.values(), key=_longest))
        for s in maps.scenarios:
            result, pixels = results[s], pixels_of[s]
            coords = None
            if pixels is not None:
                rows, cols = np.divmod(pixels, w)
                coords = np.column_stack(maps.grid.transform @ (cols + 0.5, rows + 0.5))
            lines[s] = coords
            props = {"scenario": s, "vehicle": maps.summary.get("vehicle"),
                     "cost_model": cost_model, **result}
            out.write_json(f"{output_name('route', s)}.geojson",
                           feature_collection([route_feature(coords, props)], maps.grid.crs))
            out.write_json(f"{output_name('isochrones', s)}.geojson", feature_collection(
                isochrone_features(hours_maps[s], levels, maps.grid.transform), maps.grid.crs))
            elevation = None
            if pixels is not None and maps.elevation_m is not None:
                elevation = maps.elevation_m.ravel()[pixels]
            write_gpx(out.staged_path(f"{output_name('route', s)}.gpx"), coords, maps.grid.crs,
                      f"{maps.summary.get('vehicle')} {SCENARIO_LABELS.get(s, s)}",
                      _describe_result(result), elevation)
        doc = _summary(maps, points, cost_model, levels, results)
        if request.corridor_km is not None:
            doc["corridor"] = {"km": request.corridor_km, **_window_doc(window)}
        out.write_json(SUMMARY_FILE, doc)
        from snowmap.plots.route import plot_routes, plot_traveltime  # heavy: matplotlib
        title = f"{maps.summary.get('vehicle')}: least-time route ({cost_model})"
        plot_routes(maps, lines, points, out.staged_path(ROUTE_PNG), title, results)
        plot_traveltime(maps, hours_maps, lines, points, levels, out.staged_path(TRAVELTIME_PNG),
                        title)
        write_route_report(out.staged_path(REPORT_FILE), doc,
                           [out.staged_path(ROUTE_PNG), out.staged_path(TRAVELTIME_PNG)])
    echo(format_route_summary(doc))
    echo(f"wrote {len(specs)} travel-time GeoTIFFs, routes, isochrones and figures to {out_dir}")
    return doc


def _longest(hours: np.ndarray) -> float:
    finite = hours[np.isfinite(hours)]
    return float(finite.max()) if finite.size else 0.0


def nice_levels(hours: np.ndarray, count: int = ISOCHRONE_COUNT) -> tuple[float, ...]:
    """Up to ``count`` isochrone levels [h] at the largest round step (1, 2, 2.5 or 5 x 10^k)
    that still gives ``count - 1`` of them below the longest travel time reached."""
    top = _longest(hours)
    if top <= 0.0:
        return (1.0,)
    scale = 10.0 ** math.floor(math.log10(top / count))
    steps = [m * scale for m in (10.0, 5.0, 2.5, 2.0, 1.0)]
    step = next((s for s in steps if math.floor(top / s + 1e-9) >= count - 1), steps[-1])
    return tuple(round(step * k, 12) for k in range(1, count + 1) if step * k <= top + 1e-12)


def corridor(maps: RunMaps, points, km: float | None) -> tuple[slice, slice]:
    """The rows and columns within ``km`` of the bounding box of the points (all without)."""
    h, w = maps.grid.height, maps.grid.width
    if km is None:
        return slice(0, h), slice(0, w)
    rows_margin = math.ceil(km * 1000.0 / float(maps.dy_m.min()))
    cols_margin = math.ceil(km * 1000.0 / float(maps.dx_m.min()))
    r = [p.row for p in points]
    c = [p.col for p in points]
    return (slice(max(min(r) - rows_margin, 0), min(max(r) + rows_margin + 1, h)),
            slice(max(min(c) - cols_margin, 0), min(max(c) + cols_margin + 1, w)))


def _window_doc(window) -> dict:
    rows, cols = window
    return {"row_off": rows.start, "col_off": cols.start, "height": rows.stop - rows.start,
            "width": cols.stop - cols.start}


def _route_scenario(maps: RunMaps, s: str, points, valid, corridor_km, buffers):
    """(result properties, travel-time raster [h], route pixels or None) of one scenario.

    Within a corridor of ``corridor_km``, a route that runs along the corridor's edge may
    have been cut off from a faster way: the corridor is then doubled until the route
    keeps off its edges (or it covers the map), and the result says what was searched.
    """
    h, w = maps.grid.height, maps.grid.width
    nogo = [p for p in points if not maps.speed_kmh[s][p.row, p.col] > 0]
    if nogo:
        return ({"route": False, "reason": f"{nogo[0].describe()} is NOGO {SCENARIO_LABELS.get(s, s)}"},
                np.full((h, w), np.nan, np.float32), None)
    km = corridor_km
    while True:
        window = corridor(maps, points, km)
        result, hours, pixels = _search_window(maps, s, points, window, valid, km, buffers)
        if corridor_km is not None:
            result["corridor_km"] = km
            result["corridor_window"] = _window_doc(window)
        if pixels is None or not on_corridor_edge(*np.divmod(pixels, w), window, (h, w)):
            return result, hours, pixels
        log.info("%s: the route runs along the edge of the %g km corridor: searching %g km",
                 s, km, 2 * km)
        km *= 2


def _search_window(maps: RunMaps, s: str, points, window, valid, corridor_km, buffers):
    """:func:`_route_scenario` searched within ``window`` (rows, cols); the graph is built
    into ``buffers`` (:class:`~snowmap.routes.cost.GraphBuffers`)."""
    h, w = maps.grid.height, maps.grid.width
    rows, cols = window
    scene = maps.cost_scene(s, rows, cols)
    wl = scene.shape[1]
    local = [(p.row - rows.start) * wl + (p.col - cols.start) for p in points]
    graph = move_graph(scene, buffers)
    first = travel_time_h(graph, local[0])
    hours = hours_raster(first[0], scene.shape)
    if scene.shape != (h, w):  # a corridor: nodata outside it
        whole = np.full((h, w), np.nan, np.float32)
        whole[rows, cols] = hours
        hours = whole
    try:
        route = route_through(graph, local, scene.elevation_m, scene.dx_m, scene.dy_m, first)
    except NoRoute as exc:
        a, b = local[exc.leg], local[exc.leg + 1]
        leg = f"from '{points[exc.leg].name}' to '{points[exc.leg + 1].name}'"
        inside = "" if corridor_km is None else f" within {corridor_km:g} km of the points"
        reason = no_route_reason(valid[rows, cols], a, b)
        return {"route": False, "reason": f"no route {leg}{inside}: {reason}"}, hours, None
    result = {"route": True, "time_h": route.time_h, "length_km": route.length_km,
              "mean_speed_kmh": route.mean_speed_kmh, "leg_times_h": route.leg_times_h,
              "share_by_speed_kmh": route.share_by_speed_kmh}
    local_rows, local_cols = np.divmod(route.pixels, wl)
    return result, hours, (local_rows + rows.start) * w + local_cols + cols.start


def on_corridor_edge(rows, cols, window, shape) -> bool:
    """Whether route pixels (grid ``rows``, ``cols``) lie on an edge of the search
    ``window`` that is not an edge of the map (where the corridor may have cut off a
    faster way)."""
    (r, c), (h, w) = window, shape
    return bool((r.start > 0 and np.any(rows == r.start))
                or (r.stop < h and np.any(rows == r.stop - 1))
                or (c.start > 0 and np.any(cols == c.start))
                or (c.stop < w and np.any(cols == c.stop - 1)))


def _describe_result(result: dict) -> str:
    if not result["route"]:
        return f"no route: {result['reason']}"
    return (f"{result['time_h']:.2f} h, {result['length_km']:.2f} km, "
            f"mean {result['mean_speed_kmh']:.1f} km/h")


def _cost_note(maps: RunMaps, cost_model: str) -> str:
    if cost_model != ISOTROPIC:
        return DIRECTIONAL_NOTE
    return LEVEL_NOTE if maps.summary.get("slope") == "level" else ISOTROPIC_NOTE


def _summary(maps: RunMaps, points, cost_model, levels, results) -> dict:
    doc = {"run": str(maps.run_dir), "scenario": maps.summary.get("scenario"),
           "vehicle": maps.summary.get("vehicle"), "map_created": maps.summary.get("created"),
           "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
           "snowmap_version": __version__, "crs": maps.grid.crs.to_string(),
           "cost_model": cost_model,
           "cost_note": _cost_note(maps, cost_model),
           "grid_metric_max_excess": OCTILE_ERROR,
           "points": [{"name": p.name, "x": p.xy[0], "y": p.xy[1], "row": p.row, "col": p.col}
                      for p in points],
           "isochrones_h": list(levels), "scenarios": results}
    no, ch = results.get("nochains"), results.get("chains")
    if no is not None and ch is not None:
        if no["route"] and ch["route"]:
            saved = no["time_h"] - ch["time_h"]
            doc["comparison"] = {"time_saved_h": saved,
                                 "time_saved_percent": 100.0 * saved / no["time_h"]
                                 if no["time_h"] > 0 else 0.0,
                                 "length_change_km": ch["length_km"] - no["length_km"]}
        elif ch["route"]:
            doc["comparison"] = {"time_saved_h": None, "note": "a route only with chains"}
        elif no["route"]:
            doc["comparison"] = {"time_saved_h": None, "note": "a route only without chains"}
    return doc


def format_route_summary(doc: dict) -> str:
    """The summary as a few lines of text."""
    names = [p["name"] for p in doc["points"]]
    lines = [f"route {' -> '.join(names)} ({doc['vehicle']}; cost: {doc['cost_model']})"]
    for s, result in doc["scenarios"].items():
        lines.append(f"{SCENARIO_LABELS.get(s, s):>15}: {_describe_result(result)}")
        if "corridor" in doc and result.get("corridor_km", 0.0) > doc["corridor"]["km"]:
            lines.append(f"{'':>17}(the route ran along the corridor's edge: searched within "
                         f"{result['corridor_km']:g} km)")
    comparison = doc.get("comparison")
    if comparison is not None:
        if comparison["time_saved_h"] is None:
            lines.append(f"with chains: {comparison['note']}")
        else:
            saved = comparison["time_saved_h"]
            lines.append(f"with chains: {saved * 60:.1f} min saved "
                         f"({comparison['time_saved_percent']:.0f} % of the time without chains)")
    if doc["cost_model"] == ISOTROPIC:
        lines.append(f"note: {doc['cost_note']}")
    return "\n".join(lines)


def route_scenario(scenario, overwrite: bool = False) -> dict | None:
    """The routes of a scenario's ``[route]`` table on its finished run (None without one)."""
    if scenario.route is None:
        return None
    from snowmap.families import resolve_model

    return route_run(scenario.output, scenario.route, overwrite=overwrite,
                     vehicle=resolve_model(scenario)[1], compress=scenario.compress)
