"""The benchmarks of ``make bench``; each returns a :class:`Section` of the report."""

from __future__ import annotations

import json
import math
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
import rasterio

from snowmap.bench import scenes
from snowmap.bench.measure import ChildRun, best_of, best_of_interleaved, run_child, snowmap_command
from snowmap.bench.nrmm_numpy import nrmm_numpy
from snowmap.bench.rover_scipy import rover_pull_scipy
from snowmap.catalogue import COMPARISON_SPEED, output_name
from snowmap.codes import (
    MODEL_UPDATED,
    NOGO_NODATA,
    REASON_GO,
    REASON_TORQUE,
    REASON_TRACTION,
    SINKAGE_BOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.engine.job import Job
from snowmap.families import resolve_model
from snowmap.families.nrmm import NrmmBlocks
from snowmap.io.prepare import CLASS_ABSENT
from snowmap.io.read import Grid, grid_windows, open_scene
from snowmap.io.slope import slope_horn
from snowmap.io.write import OutputSet
from snowmap.kernels.nrmm import CODE_PRODUCTS, FLOAT_PRODUCTS, nrmm_kernel, run_nrmm_block
from snowmap.kernels.rover import run_rover_block
from snowmap.physics.nrmm.sinkage import FIT_DEPTH_M
from snowmap.physics.vectorise import VECTOR_WIDTH
from snowmap.physics.wheel.rover import build_rover_table, rover_point
from snowmap.rovers import load_rover
from snowmap.scenario import load_scenario
from snowmap.snow_presets import load_snow_preset
from snowmap.vehicles import load_vehicle

BENCH = "python -m snowmap.bench"
VEHICLE = "hemtt"            # wheeled, fits chains: both chain scenarios differ
ROVER = "frostyboy"
ROVER_SNOW = "dry-snow-by-density"  # the consistent snow of a rover map
KERNEL_SIDE = 2048           # 4.2 Mpx per kernel call
KERNEL_REPEATS = 5
ROVER_SIDE = 2048
ROVER_DIRECT_SAMPLE = 5_000  # pixels solved directly (numba) for the accuracy figures
ROVER_SCIPY_SAMPLE = 20      # pixels solved with scipy (about 0.4 s each)
E2E_SIDES = (4096, 8192)
E2E_GOAL = 3.0             # run / raw floor
DASK_GOAL = 1.25            # dask LocalCluster / block engine
COG_CONVERSIONS_NOTE = "a few at a time on threads (`snowmap.io.write.COG_CONVERSIONS`)"
MEMORY_SIDES = (4096, 16384)
SCALING_SIDES = (1024, 2048, 4096, 8192, 16384)
E2E_REPEATS = 3
SCALING_REPEATS = 2          # runs per size in figure 5 (best of)
GIB = 1024 ** 3
UNCERTAINTY_SIDE = 8192     # figure 6
UNCERTAINTY_SAMPLES = 100
DASK_OPTIONS = (("--engine", "dask", "--scheduler", "threads"), ("--engine", "dask"))


@dataclass
class Section:
    """One figure of the report: the headline, the goal verdict, details and the command."""

    title: str
    measured: str
    goal: str
    verdict: str              # "met", "missed: ...", or "not measured: ..."
    command: str
    lines: list[str] = field(default_factory=list)


def _arrays(side: int) -> dict[str, np.ndarray]:
    """Kernel inputs as the reader hands them over: float64 SI arrays, absent class rasters."""
    f = scenes.fields(0, 0, side + 2, side + 2)  # one-pixel halo for the slope
    inner = (slice(1, -1), slice(1, -1))
    return {"depth_m": f["depth"][inner].copy(), "density_kg_m3": f["density"][inner].copy(),
            "slope_rad": slope_horn(f["dem"], scenes.PIXEL_M, scenes.PIXEL_M),
            "surface": np.full((side, side), CLASS_ABSENT, np.int8),
            "substrate": np.full((side, side), CLASS_ABSENT, np.int8)}


def _pixel_classes(arrays, got) -> dict[str, dict[str, np.ndarray]]:
    """The mapped pixels of ``arrays`` by the kernel passes they take: within the fitted
    64 cm, deeper with the belly clear, the belly on the snow; each class gathered into rows
    of 1024 pixels (kernel inputs)."""
    depth = arrays["depth_m"]
    mapped = got["nogo", "nochains"] != NOGO_NODATA
    belly = mapped & (got["belly_drag", "nochains"] > 0)
    masks = {"within the fitted 64 cm": mapped & ~belly & (depth <= FIT_DEPTH_M),
             "deeper, the belly clear": mapped & ~belly & (depth > FIT_DEPTH_M),
             "the belly on the snow": belly}
    classes = {}
    for name, mask in masks.items():
        if mask.sum() < 1024:
            continue
        n = int(mask.sum()) // 1024 * 1024
        rows = {key: arrays[key][mask][:n].reshape(-1, 1024)
                for key in ("depth_m", "density_kg_m3", "slope_rad", "surface", "substrate")}
        classes[name] = rows
    return classes


def _numpy_chain(arrays, vehicle):
    blocks = nrmm_numpy(arrays["depth_m"], arrays["density_kg_m3"], arrays["slope_rad"], vehicle,
                        chains=(False, True), substrate=SUBSTRATE_SOIL)
    results = {(product, scen): block for scen, products in zip(("nochains", "chains"), blocks)
               for product, block in products.items()}
    results["comparison_speed", None] = COMPARISON_SPEED.derive(results)
    return results


def _kernel_call(arrays, job):
    """A call of :func:`snowmap.kernels.nrmm.nrmm_kernel` on ``arrays`` for ``job``, writing into
    outputs allocated once."""
    m = job.model
    chains = np.array([int(name == "chains") for name in m.scenarios], np.int64)
    block = arrays["depth_m"].shape
    floats = np.empty((chains.size, len(FLOAT_PRODUCTS)) + block, np.float32)
    codes = np.empty((chains.size, len(CODE_PRODUCTS)) + block, np.uint8)

    def call():
        nrmm_kernel(arrays["depth_m"], arrays["density_kg_m3"], arrays["slope_rad"],
                    arrays["surface"], arrays["substrate"], m.surface, m.substrate, chains,
                    m.model, m.vehicle, floats, codes, m.sinkage)
    return call


def kernel_throughput() -> Section:
    """Figure 1: the numba NRMM chain against the same equations in vectorised NumPy."""
    vehicle = load_vehicle(VEHICLE).params
    job = Job(model=NrmmBlocks(vehicle=vehicle, model=MODEL_UPDATED, surface=SURFACE_UNDISTURBED,
                               substrate=SUBSTRATE_SOIL, scenarios=("nochains", "chains"),
                               sinkage=SINKAGE_BOUNDED),
              products=FLOAT_PRODUCTS + CODE_PRODUCTS, derived=(COMPARISON_SPEED,))
    arrays = _arrays(KERNEL_SIDE)
    pixels = KERNEL_SIDE ** 2
    got = job.compute(arrays)  # compiles the kernel vectorised, or loads it from the cache
    kernel = _kernel_call(arrays, job)
    # The same scene with its snow cut to the deepest the sinkage model was fitted on: what
    # the kernel costs where neither the deep-snow bound nor the belly solver runs, and where
    # the NumPy chain (the seed's equations only) computes the same model.
    fitted = dict(arrays, depth_m=np.minimum(arrays["depth_m"], FIT_DEPTH_M))
    got_fitted, expected = job.compute(fitted), _numpy_chain(fitted, vehicle)
    kernel_fitted = _kernel_call(fitted, job)
    threads = numba.get_num_threads()

    def on_one_thread(call):
        def run():
            numba.set_num_threads(1)
            try:
                call()
            finally:
                numba.set_num_threads(threads)
        return run

    # The scene's pixels by the passes they take (kernels/nrmm.py), each class gathered into
    # rows of its own: what a pixel of each costs.
    classes = _pixel_classes(arrays, got)
    class_calls = [on_one_thread(_kernel_call(a, job)) for a in classes.values()]
    (seconds, seconds_1, seconds_job, seconds_np, seconds_fit, seconds_fit_1,
     *seconds_class) = best_of_interleaved(
        KERNEL_REPEATS, [kernel, on_one_thread(kernel), lambda: job.compute(arrays),
                         lambda: _numpy_chain(arrays, vehicle), kernel_fitted,
                         on_one_thread(kernel_fitted)] + class_calls)

    mismatches = [output_name(*key) for key, values in got_fitted.items()
                  if key in expected and not np.array_equal(values, expected[key],
                                                            equal_nan=values.dtype.kind == "f")]
    rate, rate_1, rate_job, rate_np, rate_fit, rate_fit_1 = (
        pixels / t / 1e6 for t in (seconds, seconds_1, seconds_job, seconds_np, seconds_fit,
                                   seconds_fit_1))
    reasons = np.bincount(got["reason", "nochains"].ravel(), minlength=256)
    deep = float(np.nanmean(arrays["depth_m"] > FIT_DEPTH_M))
    belly = float(np.mean(got["belly_drag", "nochains"] > 0))
    ns, ns_fit = seconds_1 * 1e9 / pixels, seconds_fit_1 * 1e9 / pixels
    mapped = sum(a["depth_m"].size for a in classes.values())
    class_rows = [f"| {name} | {a['depth_m'].size / mapped:.1%} | {t * 1e9 / a['depth_m'].size:.0f} "
                  f"| {t / sum(seconds_class):.0%} |"
                  for (name, a), t in zip(classes.items(), seconds_class)]
    met = rate >= 100.0 and rate / rate_np >= 10.0
    verdict = "met" if met else (
        "missed: " + "; ".join(([f"{rate:.1f} Mpx/s is short of 100 Mpx/s"] if rate < 100.0 else [])
                               + ([f"{rate / rate_np:.1f}x NumPy is short of 10x"]
                                  if rate / rate_np < 10.0 else [])))
    output_mb = sum(v.nbytes for v in got.values()) / 1e6
    lines = [
        f"The numba kernel maps a {KERNEL_SIDE} x {KERNEL_SIDE} block ({pixels / 1e6:.1f} Mpx) "
        f"for the {VEHICLE} (updated model, undisturbed snow over soil): sinkage, motion resistance, "
        "traction, speed and NOGO for both chain scenarios. Both implementations "
        "compute what chains do not change (sinkage, resistances, chain-free traction) once per "
        "pixel and finish it per scenario. Inputs: the synthetic scene of `snowmap/bench/scenes.py` "
        f"(depth 0-1.2 m with snow-free patches, density 100-400 kg/m^3, slope 0-35 deg); "
        f"{reasons[REASON_GO] / pixels:.0%} of the pixels are GO without chains.",
        "",
        "| implementation | threads | best time [s] | Mpx/s | vs NumPy |",
        "|---|---|---|---|---|",
        f"| numba kernel (`snowmap.kernels.nrmm.nrmm_kernel`) | {threads} | {seconds:.3f} | {rate:.1f} | {rate / rate_np:.1f}x |",
        f"| numba kernel | 1 | {seconds_1:.3f} | {rate_1:.1f} | {rate_1 / rate_np:.1f}x |",
        f"| `Job.compute`: allocates the outputs, adds the speed gain | {threads} | {seconds_job:.3f} | {rate_job:.1f} | {rate_job / rate_np:.1f}x |",
        f"| vectorised NumPy (`snowmap/bench/nrmm_numpy.py`) | 1 | {seconds_np:.3f} | {rate_np:.1f} | 1.0x |",
        f"| numba kernel, the scene's snow cut to the fitted 64 cm | {threads} | {seconds_fit:.3f} | {rate_fit:.1f} | {rate_fit / rate_np:.1f}x |",
        f"| numba kernel, snow cut to 64 cm | 1 | {seconds_fit_1:.3f} | {rate_fit_1:.1f} | {rate_fit_1 / rate_np:.1f}x |",
        "",
        f"What limits it: {deep:.0%} of this scene's pixels are deeper than the 64 cm the "
        f"sinkage was fitted on, and on {belly:.1%} the HEMTT's belly touches the snow. On one "
        f"thread a pixel costs {ns:.0f} ns here, against {ns_fit:.0f} ns with the same snow cut "
        "to 64 cm, where only the vectorised passes run: the difference is the deep-snow "
        "physics. The mapped pixels by the passes they take, each class gathered into rows of "
        "its own (one thread, both chain scenarios):",
        "",
        "| pixels | share | ns per pixel | share of the time |",
        "|---|---|---|---|",
        *class_rows,
        "",
        "Snow within the fitted 64 cm runs only the vectorised passes. Deeper snow adds the "
        "pass of the pressure-bulb bound (the sinkage, its asymptote and the snow resistance "
        "recomputed, `kernels/nrmm.py: _deep_snow_pass`): the row's deep pixels gathered into "
        "columns for a vectorised loop (`_deep_columns`) whose lanes read the bicubic tables "
        "of `physics/nrmm/sinkage.py` (two 4 x 4 reads of two tables) with gathers on "
        "AVX-512, one element at a time on AVX2 (where LLVM emits no gather). Where the gear sinks past its clearance the belly's share of the "
        "weight is read off the vehicle's table (`physics/nrmm/belly_table.py`) or, where it "
        "cannot be read, solved by a root search of about 7 steps; either way the pixel then "
        "evaluates the gear's sinkage and the belly's drag, scalar. To reach 100 Mpx/s on this "
        "scene a deep pixel would have to cost what a shallow one does: that needs the deep "
        "column's state tabulated per vehicle and read in vectorised code, not another "
        "instruction set.",
        "",
        f"Best of {KERNEL_REPEATS}, every timing of this figure taken in turns, so that a busy "
        "spell of the machine hits all alike. The goal is judged on the first row: the kernel, "
        "writing into outputs allocated once. `Job.compute`, what the engines call per window, "
        f"also allocates its outputs ({output_mb:.0f} MB here) and computes the speed gain on "
        "every call; until December 2026 this figure timed it instead.",
        "",
        "Agreement, on the scene cut to 64 cm (the NumPy chain has the seed's equations "
        "only, no deep-snow bound, no belly): " + (
            "every product of both chain scenarios is bit-identical between `Job.compute` "
            "and the NumPy implementation." if not mismatches else
                         "products that differ: " + ", ".join(mismatches) + "."),
        "",
        f"On one thread a map pixel (both scenarios) costs {seconds_1 * 1e9 / pixels:.1f} ns. "
        "The kernel is vectorised where the snow is in the fitted range: per row, a base "
        "pass (`nrmm_base`) and a pass per chain scenario (`nrmm_with_chains`), each a "
        "branch-free loop that LLVM compiles to "
        f"{VECTOR_WIDTH}-lane float64 vector code (two 256-bit registers on AVX2, one 512-bit "
        "register on AVX-512). The loops call no libm: exp, sin and cos "
        "come from `snowmap.physics.elementary` (within 1-2 ulp of glibc, tested), because the "
        "PyPI llvmlite has no vector maths library. LLVM's cost model declines to vectorise "
        "these loops, so `snowmap.physics.vectorise` forces the vector width while numba compiles them; "
        "unforced, the same kernel ran 3.3x slower when this was measured.",
    ]
    return Section("Kernel throughput of the NRMM chain",
                   f"{rate:.1f} Mpx/s ({rate / rate_np:.1f}x NumPy); snow cut to the fitted 64 cm: "
                   f"{rate_fit:.1f} Mpx/s",
                   ">= 100 Mpx/s and >= 10x NumPy", verdict, f"{BENCH} --only kernel", lines)


def _scene(work: Path, side: int) -> tuple[Path, Path]:
    """Generate the scene of ``side`` x ``side`` px and its scenario; (scenario, output dir)."""
    folder = work / f"scene-{side}"
    paths = scenes.write_scene(folder, side)
    output = folder / "out"
    return scenes.write_scenario(folder, paths, output, vehicle=VEHICLE), output


def run_map(scenario: Path, output: Path, *options: str) -> ChildRun:
    """One `snowmap run` of the scenario in a fresh process (old outputs removed first)."""
    shutil.rmtree(output, ignore_errors=True)
    return run_child(snowmap_command("run", scenario, "--overwrite", "--quiet", *options))


@dataclass
class FloorInputs:
    """What the I/O floors write: the run's windows, products and their values."""

    scenario: object
    grid: Grid
    specs: dict
    windows: list
    blocks: dict  # (product, window) -> contiguous block, as the kernels hand them over


def floor_inputs(scenario_path: Path, reference: Path) -> FloorInputs:
    """The run's windows and product values, loaded from the finished run in ``reference``."""
    scenario = load_scenario(scenario_path)
    job = Job.for_run(*resolve_model(scenario))
    specs = job.specs()
    block = scenario.block_size
    with rasterio.open(scenario.inputs.depth) as ds:
        grid = Grid(ds.crs, ds.transform, ds.width, ds.height)
    windows = grid_windows(grid.width, grid.height, block)  # as the run's reader
    blocks = {}
    for name in specs:
        with rasterio.open(reference / f"{name}.tif") as ds:
            values = ds.read(1)
        for window in windows:
            blocks[name, window] = np.ascontiguousarray(values[window.toslices()])
        del values
    return FloorInputs(scenario, grid, specs, windows, blocks)


def _floor(inputs: FloorInputs, output: Path, open_output) -> float:
    """Seconds to read every window of the scenario's inputs and hand the product blocks
    to ``open_output(output)`` (a context manager with ``write(name, window, block)``)."""
    paths = inputs.scenario.inputs
    shutil.rmtree(output, ignore_errors=True)
    output.mkdir(parents=True)
    start = time.perf_counter()
    sources = [rasterio.open(p) for p in (paths.depth, paths.density, paths.dem)]
    try:
        with open_output(output) as out:
            for window in inputs.windows:
                for src in sources:
                    src.read(1, window=window)
                for name in inputs.specs:
                    out.write(name, window, inputs.blocks[name, window])
    finally:
        for src in sources:
            src.close()
    return time.perf_counter() - start


def io_floor(inputs: FloorInputs, output: Path) -> float:
    """The OutputSet floor: the run's reads and its outputs written through the same
    :class:`OutputSet` (staging, overviews, COGs, checks, styles, fsync, commit)."""
    return _floor(inputs, output, lambda out: OutputSet(
        out, inputs.grid, inputs.specs, {"scenario": inputs.scenario.name}, overwrite=True))


class _RawFiles:
    """Plain tiled GeoTIFFs (512 px tiles, no compression, no overviews), one per product."""

    def __init__(self, output: Path, inputs: FloorInputs):
        g = inputs.grid
        self.files = {name: rasterio.open(output / f"{name}.tif", "w", driver="GTiff", tiled=True,
                                          blockxsize=512, blockysize=512, bigtiff="IF_SAFER",
                                          width=g.width, height=g.height, count=1,
                                          dtype=spec.dtype, nodata=spec.nodata, crs=g.crs,
                                          transform=g.transform)
                      for name, spec in inputs.specs.items()}

    def write(self, name, window, block):
        self.files[name].write(block, 1, window=window)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for ds in self.files.values():
            ds.close()


def raw_floor(inputs: FloorInputs, output: Path) -> float:
    """The raw floor: the same reads, and the same bytes written as plain tiled GeoTIFFs
    (no compression, no overviews, no fsync)."""
    return _floor(inputs, output, lambda out: _RawFiles(out, inputs))


# Where an OutputSet's time goes: the steps timed by io_floor_breakdown (seconds summed
# over the threads that finish the products in parallel).
BREAKDOWN_STEPS = (("_assemble", "the COGs: GDAL's header (made at the start), every tile, "
                                 "encoded as the windows came, copied in COG order"),
                   ("_verify", "check of every tile of every level"),
                   ("_fsync", "fsync of the set"))


def io_floor_breakdown(inputs: FloorInputs, output: Path) -> tuple[float, dict[str, float]]:
    """:func:`io_floor` with its steps timed: (seconds, {step: seconds}); ``windows`` is the
    wall time to the end of the windows, ``commit`` the wall time of the commit."""
    from snowmap.io import write as write_module

    spent = dict.fromkeys([name for name, _ in BREAKDOWN_STEPS] + ["windows", "commit"], 0.0)
    lock = threading.Lock()

    def timed(key, func):
        def call(*args, **kw):
            begin = time.perf_counter()
            try:
                return func(*args, **kw)
            finally:
                with lock:
                    spent[key] += time.perf_counter() - begin
        return call

    assemble, verify, commit = OutputSet._assemble, OutputSet._verify, OutputSet._commit
    patched = {"_fsync": write_module._fsync}

    def timed_commit(self):
        spent["windows"] = time.perf_counter() - started
        timed("commit", commit)(self)

    try:
        for name, func in patched.items():
            setattr(write_module, name, timed(name, func))
        OutputSet._assemble, OutputSet._verify = timed("_assemble", assemble), timed("_verify", verify)
        OutputSet._commit = timed_commit
        started = time.perf_counter()
        seconds = io_floor(inputs, output)
    finally:
        for name, func in patched.items():
            setattr(write_module, name, func)
        OutputSet._assemble, OutputSet._verify, OutputSet._commit = assemble, verify, commit
    return seconds, spent


# The phases of a run that figure 2 shows: (key, label), in order; each ends at the mark
# of its key and starts at the previous one's (run_phases.py sets the marks).
RUN_PHASES = (("run", "start-up: interpreter, imports, scenario, matplotlib"),
              ("inputs open", "opening and checking the inputs"),
              ("first window", "the first window (the kernels loaded from numba's cache)"),
              ("windows", "the other windows: reading, kernels, summary (their tiles encoded "
                          "on writer threads meanwhile)"),
              ("rasters written", "waiting for the last windows' writes, the stored tiles checked"),
              ("fig5 start", "the summary document"),
              ("fig5", "Fig. 5"),
              ("commit", "the run's other documents (report, QGIS project, STAC item)"),
              ("committed", "the commit: waiting for the COGs, their checks, fsync, links"),
              ("end", "printing the summary, exit"))


def run_phases(scenario: Path, output: Path, marks: Path) -> dict[str, float]:
    """One `snowmap run` in a process of its own, timed phase by phase: {key: seconds}
    for the keys of :data:`RUN_PHASES`, and ``total`` (the whole process, exit included)."""
    shutil.rmtree(output, ignore_errors=True)
    child = run_child([sys.executable, "-m", "snowmap.bench.run_phases", marks, "run",
                       scenario, "--overwrite", "--quiet"])
    at = json.loads(marks.read_text())
    marks.unlink()
    phases, previous = {}, 0.0
    for key, _ in RUN_PHASES:
        phases[key] = at[key] - previous
        previous = at[key]
    phases["end"] += child.seconds - at["end"]  # the interpreter's exit
    phases["total"] = child.seconds
    return phases


def read_and_compute(scenario_path: Path, compute: bool) -> float:
    """Seconds to read every window through the run's reader (slope included) and, if
    ``compute``, to run the kernels on it: the block engine's loop without any writing."""
    scenario = load_scenario(scenario_path)
    job = Job.for_run(*resolve_model(scenario))
    start = time.perf_counter()
    with open_scene(scenario.inputs) as scene:
        for window in scene.windows(scenario.block_size):
            arrays = scene.read(window)
            if compute:
                job.compute(arrays)
    return time.perf_counter() - start


def end_to_end(scenes: dict[int, tuple[Path, Path]], work: Path) -> Section:
    """Figure 2: `snowmap run` at 4096^2 and 8192^2 against the raw and OutputSet floors."""
    rows = {}
    for side in E2E_SIDES:
        scenario, output = scenes[side]
        runs = [run_map(scenario, output)]  # the reference values of the floors
        inputs = floor_inputs(scenario, output)
        products = len(inputs.specs)
        floors, raws, breakdowns = [], [], []
        for _ in range(E2E_REPEATS):  # interleaved, so that a busy spell hits all alike
            seconds, steps = io_floor_breakdown(inputs, work / "floor-out")
            floors.append(seconds)
            breakdowns.append(steps)
            raws.append(raw_floor(inputs, work / "raw-out"))
            if len(runs) < E2E_REPEATS:
                runs.append(run_map(scenario, output))
        del inputs
        shutil.rmtree(work / "floor-out", ignore_errors=True)
        shutil.rmtree(work / "raw-out", ignore_errors=True)
        computing = read_and_compute(scenario, compute=True)
        phases = run_phases(scenario, output, work / "phases.json")
        best = min(r.seconds for r in runs)
        rows[side] = dict(run=best, runs=[r.seconds for r in runs], floor=min(floors),
                          floors=floors, raw=min(raws), raws=raws, computing=computing,
                          steps=breakdowns[floors.index(min(floors))],
                          products=products, phases=phases)
    side = E2E_SIDES[-1]
    scenario, _ = scenes[side]
    dask_runs = {options: run_map(scenario, work / "dask-out", "--out", work / "dask-out", *options)
                 for options in DASK_OPTIONS}
    shutil.rmtree(work / "dask-out", ignore_errors=True)
    ratios = {s: r["run"] / r["raw"] for s, r in rows.items()}
    cluster = dask_runs[DASK_OPTIONS[-1]].seconds / rows[side]["run"]
    problems = [f"{ratios[s]:.1f}x the raw floor at {s}^2" for s in E2E_SIDES
                if ratios[s] > E2E_GOAL]
    if cluster > DASK_GOAL:
        problems.append(f"dask LocalCluster {cluster:.2f}x the block engine")
    verdict = "met" if not problems else "missed: " + "; ".join(problems) + \
        f" (goal {E2E_GOAL:.0f}x, dask {DASK_GOAL}x)"
    products = rows[side]["products"]
    lines = [
        f"`snowmap run` (block engine, {VEHICLE}, both chain scenarios: {products} COGs, "
        "summary.json, Fig. 5, report) on the generated scenes (inputs depth, density, DEM as "
        "tiled DEFLATE float32 GeoTIFFs), timed as a whole process (start-up, numba cache "
        "load, input checks included). The **raw floor** reads the same windows of the same "
        f"inputs and writes the same {products} products (values taken from the run's own "
        "outputs, loaded before the clock starts) as plain tiled GeoTIFFs: the same bytes, no "
        "compression, no overviews, no fsync. The **OutputSet floor** writes them through "
        "`OutputSet` instead, as the run does (staging, overviews, COGs, checks, styles, fsync, "
        f"commit); no slope, no physics, no summary or figure. Best of {E2E_REPEATS} each, "
        "runs and floors interleaved.",
        "",
        "| scene | `snowmap run` [s] | raw floor [s] | OutputSet floor [s] | run / raw floor | "
        "run / OutputSet floor | reading and kernels, no writing [s] |",
        "|---|---|---|---|---|---|---|",
        *[f"| {s} x {s} | {r['run']:.1f} | {r['raw']:.1f} | {r['floor']:.1f} | "
          f"**{r['run'] / r['raw']:.2f}x** | {r['run'] / r['floor']:.2f}x | {r['computing']:.1f} |"
          for s, r in rows.items()],
        "",
        "Where the run's time goes (one more run of each, wall time of each phase in the "
        "order they run, from `python -m snowmap.bench.run_phases`):",
        "",
        "| phase | " + " | ".join(f"{s}^2 [s]" for s in rows) + " |",
        "|---|" + "---|" * len(rows),
        *[f"| {label} | " + " | ".join(f"{r['phases'][key]:.2f}" for r in rows.values()) + " |"
          for key, label in RUN_PHASES],
        "| the whole process | " + " | ".join(f"{r['phases']['total']:.2f}" for r in rows.values())
        + " |",
        "",
        "Where the OutputSet floor's time goes (its best run; the products are finished "
        f"{COG_CONVERSIONS_NOTE}, so the steps are seconds summed over those threads):",
        "",
        "| step | " + " | ".join(f"{s}^2 [s]" for s in rows) + " |",
        "|---|" + "---|" * len(rows),
        "| reading the inputs, the windows' tiles and their overviews' tiles encoded (ZSTD) on "
        "the writer threads | "
        + " | ".join(f"{r['steps']['windows']:.1f}" for r in rows.values()) + " |",
        *[f"| {label} | " + " | ".join(f"{r['steps'][key]:.1f}" for r in rows.values()) + " |"
          for key, label in BREAKDOWN_STEPS],
        "| the commit (wall time: waits for the products, styles, fsync, links) | "
        + " | ".join(f"{r['steps']['commit']:.1f}" for r in rows.values()) + " |",
        "",
        f"Dask at {side}^2, one run each (the pixels are the block engine's, bit for bit: "
        "tests/test_engine_dask.py):",
        "",
        "| engine | time [s] | vs the block engine |",
        "|---|---|---|",
        f"| blocks | {rows[side]['run']:.1f} | 1.00x |",
        *[f"| `{' '.join(options)}` | {r.seconds:.1f} | {r.seconds / rows[side]['run']:.2f}x |"
          for options, r in dask_runs.items()],
        "",
        "All runs: " + "; ".join(
            f"{s}^2 run {', '.join(f'{t:.1f}' for t in r['runs'])} s, raw floor "
            f"{', '.join(f'{t:.1f}' for t in r['raws'])} s, OutputSet floor "
            f"{', '.join(f'{t:.1f}' for t in r['floors'])} s" for s, r in rows.items()) + ".",
        "The run's time beyond the OutputSet floor is the kernels, the fixed cost (start-up, numba cache load, input checks, Fig. 5, "
        "report) and this machine's spread; the COGs are finished on background threads while "
        "Fig. 5 and the report are drawn. Until issue 22 this figure's floor was the OutputSet "
        "floor alone, with DEFLATE level 6 and GDAL's overviews: 47.9 s = 1.13x at 8192^2.",
        f"Reproduce a map alone with `{BENCH} --only e2e --keep --work DIR`, then "
        f"`snowmap run DIR/scene-{side}/scenario.toml --overwrite`.",
    ]
    measured = ", ".join(f"{s}^2: {r['run']:.1f} s = {ratios[s]:.2f}x the raw floor "
                         f"({r['raw']:.1f} s), {r['run'] / r['floor']:.2f}x the OutputSet floor"
                         for s, r in rows.items()) + f"; dask {cluster:.2f}x"
    return Section("End-to-end `snowmap run` against the raw I/O floor", measured,
                   f"<= {E2E_GOAL:.0f}x the raw floor at 4096^2 and 8192^2, dask <= "
                   f"{DASK_GOAL}x the block engine", verdict, f"{BENCH} --only e2e", lines)


def peak_memory(runs: dict[int, ChildRun]) -> Section:
    """Figure 3: peak RSS of `snowmap run` for 4096^2 and 16384^2 inputs."""
    small, large = (runs[side].peak_rss_bytes for side in MEMORY_SIDES)
    flat = large <= 1.25 * small
    met = flat and max(small, large) <= GIB
    verdict = "met" if met else "missed: " + "; ".join(
        ([] if flat else [f"grows {large / small:.2f}x for 16x the pixels"])
        + ([] if max(small, large) <= GIB else [f"peak {max(small, large) / GIB:.2f} GiB > 1 GiB"]))
    lines = [
        "Peak resident set size of the whole `snowmap run` process (kernel rusage `ru_maxrss` of the "
        "child, from `os.wait4`), same scenario as figure 2.",
        "",
        "| scene | pixels | peak RSS [MiB] |",
        "|---|---|---|",
        *[f"| {side} x {side} | {side * side / 1e6:.0f} Mpx | {runs[side].peak_rss_bytes / 2**20:.0f} |"
          for side in sorted(runs)],
        "",
        "Flat means the 16384^2 run needs at most 1.25x the memory of the 4096^2 run.",
    ]
    return Section("Peak resident memory", f"{small / 2**20:.0f} MiB at 4096^2, {large / 2**20:.0f} MiB at 16384^2",
                   "flat, <= 1 GiB", verdict, f"{BENCH} --only memory", lines)


def scaling(runs: dict[int, ChildRun]) -> Section:
    """Figure 5: wall time of `snowmap run` against pixel count."""
    sides = sorted(runs)
    mpx = np.array([s * s / 1e6 for s in sides])
    seconds = np.array([runs[s].seconds for s in sides])
    slope, intercept = np.polyfit(mpx, seconds, 1)
    fitted = slope * mpx + intercept
    r2 = 1.0 - np.sum((seconds - fitted) ** 2) / np.sum((seconds - seconds.mean()) ** 2)
    per_mpx = seconds / mpx
    # Linear: the marginal cost per Mpx from 64 to 256 Mpx within 15 % of that from 16 to
    # 64 Mpx (the fixed start-up cost cancels in the differences), and a straight-line fit.
    low = (runs[8192].seconds - runs[4096].seconds) / ((8192 ** 2 - 4096 ** 2) / 1e6)
    high = (runs[16384].seconds - runs[8192].seconds) / ((16384 ** 2 - 8192 ** 2) / 1e6)
    drift = high / low
    met = abs(drift - 1.0) <= 0.15 and r2 >= 0.99
    verdict = "met" if met else (f"missed: marginal cost {high:.3f} s/Mpx from 64 to 256 Mpx is "
                                 f"{drift:.2f}x that from 16 to 64 Mpx ({low:.3f}); R^2 {r2:.4f}")
    lines = [
        f"`snowmap run` per size (same scenario as figure 2), whole process, best of "
        f"{SCALING_REPEATS} runs, the sizes mapped in turns.",
        "",
        "| scene | Mpx | time [s] | s per Mpx | fit a + b N [s] |",
        "|---|---|---|---|---|",
        *[f"| {s} x {s} | {m:.0f} | {t:.1f} | {p:.3f} | {f:.1f} |"
          for s, m, t, p, f in zip(sides, mpx, seconds, per_mpx, fitted)],
        "",
        f"Least-squares line: t = {intercept:.1f} s + {slope:.3f} s/Mpx x N (R^2 = {r2:.4f}); the "
        f"intercept is the fixed cost (interpreter, imports, numba cache, input checks, figure). "
        f"Marginal cost: {low:.3f} s/Mpx from 16 to 64 Mpx, {high:.3f} s/Mpx from 64 to 256 Mpx "
        f"({drift:.2f}x). Linear means R^2 >= 0.99 and the two marginal costs within 15 %.",
    ]
    return Section("Time against pixel count, 1 to 256 Mpx",
                   f"{slope:.3f} s/Mpx, R^2 = {r2:.4f}", "linear", verdict, f"{BENCH} --only scaling",
                   lines)


def rover_map() -> Section:
    """Figure 4: the rigid-wheel rover map by table, against direct and scipy solves."""
    rover = load_rover(ROVER).params
    snow = load_snow_preset(ROVER_SNOW).params()
    start = time.perf_counter()
    table = build_rover_table(rover, snow)  # the build itself, not a cached copy
    build = time.perf_counter() - start
    arrays = _arrays(ROVER_SIDE)
    pixels = ROVER_SIDE ** 2
    threads = numba.get_num_threads()
    depth, density, slope = arrays["depth_m"], arrays["density_kg_m3"], arrays["slope_rad"]
    out = run_rover_block(depth, density, slope, table)  # compiles or loads the numba cache
    seconds = best_of(3, run_rover_block, depth, density, slope, table)
    # CPU time of one map, summed over its threads: what a loaded machine inflates least.
    cpu = time.process_time()
    run_rover_block(depth, density, slope, table)
    cpu_us = (time.process_time() - cpu) / pixels * 1e6
    margin, reason = out["tow_margin"].ravel(), out["reason"].ravel()
    rate = pixels / seconds / 1e6

    rng = np.random.default_rng(4)
    flat = [arrays[k].ravel() for k in ("depth_m", "density_kg_m3", "slope_rad")]
    sample = rng.choice(pixels, ROVER_DIRECT_SAMPLE, replace=False)
    rover_point(0.3, 250.0, 0.1, rover, snow)
    start = time.perf_counter()
    direct = [rover_point(flat[0][k], flat[1][k], flat[2][k], rover, snow) for k in sample]
    direct_rate = len(sample) / (time.perf_counter() - start)
    w = rover.weight_n
    worst_abs = worst_rel = 0.0
    worst_pixel = None
    reason_differs = verdict_differs = nan_differs = over_goal = 0
    for k, d in zip(sample, direct):
        reason_differs += int(reason[k] != d.reason)
        verdict_differs += int((reason[k] == REASON_GO) != (d.reason == REASON_GO))
        if math.isnan(d.tow_margin_n) or math.isnan(margin[k]):
            nan_differs += int(math.isnan(d.tow_margin_n) != math.isnan(margin[k]))
            continue
        # Tow margin = pull - (sled + grade resistance), the resistance being exact in both:
        # the margin's error is the drawbar pull's.
        err = abs(float(margin[k]) - d.tow_margin_n)
        if err / w > worst_abs:
            worst_abs = err / w
            worst_pixel = (flat[0][k], flat[1][k], math.degrees(flat[2][k]), d.drawbar_pull_n,
                           d.drawbar_pull_n + float(margin[k]) - d.tow_margin_n)
        if abs(d.drawbar_pull_n) > 0.05 * w:
            worst_rel = max(worst_rel, err / abs(d.drawbar_pull_n))
            over_goal += int(err > 0.005 * abs(d.drawbar_pull_n))

    scipy_sample = sample[:ROVER_SCIPY_SAMPLE]
    start = time.perf_counter()
    scipy_pull = [rover_pull_scipy(flat[0][k], flat[1][k], flat[2][k], rover, snow)
                  for k in scipy_sample]
    scipy_rate = len(scipy_sample) / (time.perf_counter() - start)
    scipy_err = max((abs(s - d.drawbar_pull_n) / w for s, d in zip(scipy_pull, direct)
                     if not math.isnan(s)), default=0.0)
    go = float(np.mean(reason == REASON_GO))
    traction = float(np.mean(reason == REASON_TRACTION))
    torque = float(np.mean(reason == REASON_TORQUE))
    met = rate >= 1.0 and worst_rel <= 0.005
    verdict = "met" if met else "missed: " + "; ".join(
        ([] if rate >= 1.0 else [f"{rate:.2f} Mpx/s < 1 Mpx/s"])
        + ([] if worst_rel <= 0.005 else [f"error {worst_rel:.2%} > 0.5 %"]))
    lines = [
        f"Rover {ROVER} in the `{ROVER_SNOW}` snow preset at its equilibrium slip, on the "
        f"{ROVER_SIDE} x {ROVER_SIDE} synthetic scene ({pixels / 1e6:.1f} Mpx, slope as a magnitude; "
        f"{go:.0%} GO, {traction:.0%} NOGO for traction, {torque:.0%} for motor torque). The map is `snowmap.kernels.rover.run_rover_block`: "
        "`rover_point_table` on every pixel, interpolating a `build_rover_table` table (pixels outside "
        "the table take the direct solve), one band of rows per thread.",
        "",
        "| method | throughput | vs scipy |",
        "|---|---|---|",
        f"| table map, {threads} threads | {rate:.2f} Mpx/s | {rate * 1e6 / scipy_rate:,.0f}x |",
        f"| table map, CPU time per pixel (all threads) | {cpu_us:.2f} us: {2 / cpu_us:.2f} Mpx/s on 2 idle cores "
        f"| |",
        f"| direct numba solve per pixel (`rover_point`), 1 thread | {direct_rate:,.0f} px/s | {direct_rate / scipy_rate:,.0f}x |",
        f"| direct scipy solve per pixel (`snowmap/bench/rover_scipy.py`: brentq + quad), 1 thread | {scipy_rate:,.0f} px/s | 1x |",
        "",
        f"The table itself ({table.status.size:,} wheel solves) takes {build:.1f} s to build, once per "
        "rover and snow preset.",
        "",
        f"Accuracy of the table map against the direct solve on {len(sample):,} random pixels of the map: "
        f"worst drawbar-pull error {worst_abs:.3%} of the rover weight; worst relative error "
        f"{worst_rel:.3%} where |pull| > 5 % of the weight, and {over_goal} pixel(s) there over 0.5 %; "
        f"the GO/NOGO verdict differs on {verdict_differs} pixel(s), the reason on {reason_differs}, "
        f"buried (NaN pull) on {nan_differs}. The scipy baseline agrees with the direct "
        f"numba solve to {scipy_err:.1e} of the weight on its {len(scipy_sample)} pixels.",
        "",
        "Where the table would go wrong: in deep soft snow the pull-slip curve jumps where the "
        "wheel is buried at high slip (and, with the paper's grouser switch, where Eq. 15 turns "
        "the Eq. 13 bulldozing on or off), and it has kinks where the wheel reaches the dense "
        "layer and where the grousers' share of the bulldozing reaches zero; a table cell whose "
        "corners straddle one cannot interpolate across it. There, and where the verdict is "
        "within the margins of changing, the table path solves the wheel exactly at the slip "
        "nodes that decide it (one to a few solves); the rest of the error above is "
        "interpolation. With no equilibrium slip the belly-or-traction reason hangs on pulls "
        "that differ by hundredths of a newton.",
    ]
    if worst_pixel is not None:
        lines.append("The worst pixel: depth {:.3f} m, density {:.1f} kg/m^3, slope {:.2f} deg; "
                     "direct pull {:.1f} N, table {:.1f} N.".format(*worst_pixel))
    return Section("Rover (rigid-wheel) map",
                   f"{rate:.2f} Mpx/s ({cpu_us:.2f} us CPU per pixel), pull error <= {worst_rel:.2%}",
                   ">= 1 Mpx/s on 2 cores, <= 0.5 % drawbar pull", verdict,
                   f"{BENCH} --only rover", lines)


def map_runs(work: Path, sides, with_e2e: bool, keep: bool, repeats: int = SCALING_REPEATS):
    """Generate the scenes and map them with `snowmap run`: the runs by side, and figure 2.

    Each of ``sides`` is mapped ``repeats`` times in rounds over all of them, so that a busy
    spell of the machine falls on several sizes rather than on every run of one. With
    figure 2, the 4096^2 and 8192^2 scenes are first mapped E2E_REPEATS times against the
    floors (figure 2's own runs).
    """
    scenes = {side: _scene(work, side) for side in sorted({*sides, *(E2E_SIDES if with_e2e else ())})}
    e2e = end_to_end(scenes, work) if with_e2e else None
    done = {side: [] for side in sides}
    for _ in range(repeats):
        for side in sides:
            done[side].append(run_map(*scenes[side]))
    runs = {side: ChildRun(min(r.seconds for r in d), max(r.peak_rss_bytes for r in d))
            for side, d in done.items()}
    if not keep:
        for scenario, _ in scenes.values():
            shutil.rmtree(scenario.parent, ignore_errors=True)
    return runs, e2e


ROUTE_SIDES = (4096, 8192)
ROUTE_MODES = ("snowmap", "bare", "isotropic", "mcp")
ROUTE_GOAL = 1.2                 # snowmap's travel time at most this times the bare search
ROUTE_MEMORY_MARGIN = 2 * GIB    # left to the rest of the machine when deciding to run a size


def _available_memory() -> int:
    """MemAvailable of /proc/meminfo [bytes] (0 if unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _route_child(mode: str, side: int, work: Path) -> tuple[ChildRun, dict]:
    out = work / f"route-{mode}-{side}.json"
    run = run_child([sys.executable, "-m", "snowmap.bench.route_child", mode, str(side), str(out)])
    return run, json.loads(out.read_text())


def route_travel_time(work: Path) -> Section:
    """Figure 6: travel time (move graph + Dijkstra + route) against the bare library call."""
    runs, skipped, per_px = {}, {}, None
    for side in ROUTE_SIDES:
        need = None if per_px is None else per_px * side * side
        available = _available_memory()
        if need is not None and need > available - ROUTE_MEMORY_MARGIN:
            skipped[side] = (need, available)
            continue
        runs[side] = {mode: _route_child(mode, side, work) for mode in ROUTE_MODES}
        per_px = max(r.peak_rss_bytes for r, _ in runs[side].values()) / (side * side)
    ratios = {side: r["snowmap"][1]["seconds"] / r["bare"][1]["seconds"] for side, r in runs.items()}
    cpu_ratios = {side: r["snowmap"][1]["cpu_s"] / r["bare"][1]["cpu_s"] for side, r in runs.items()}
    worst, worst_cpu = max(ratios.values()), max(cpu_ratios.values())
    verdict = ("met" if max(worst, worst_cpu) <= ROUTE_GOAL
               else f"missed: {worst:.2f}x the bare search, goal {ROUTE_GOAL}x")
    verdict += f" (CPU time: {worst_cpu:.2f}x)"
    if skipped:
        verdict += "; " + ", ".join(f"{s}^2 not run (needs ~{n / GIB:.1f} GiB, {a / GIB:.1f} GiB available)"
                                    for s, (n, a) in skipped.items())
    lines = [
        "Least travel time from one pixel to every pixel of two synthetic map-like scenes, "
        "without and with chains (the DEM of `snowmap/bench/scenes.py` and its Horn slope; a "
        "resistance growing with snow load and grade, plus 0.012 W with chains; the HEMTT's "
        "power-limited speed; NOGO where the snow is deep or the resistance above 0.6 W, 0.7 W "
        "with chains, so chains add GO pixels), then the route to the far end of the largest GO "
        "region; each size and method in a process of its own (`snowmap/bench/route_child.py`) "
        "that does both chain scenarios one after the other, the times summed. `snowmap` times "
        "what `snowmap route` does once the rasters are read: per scenario the direction-"
        "dependent move graph (`snowmap.routes.cost.move_graph`: 8 moves per pixel, each costing "
        "its ground length over the speed along its own grade; both scenarios' graphs built into "
        "the same `GraphBuffers`), scipy's Dijkstra from the start with predecessors, the "
        "route's trace and statistics, and the float32 travel-time raster. "
        "`bare` is the library call alone on each scenario's graph (built untimed): "
        "`scipy.sparse.csgraph.dijkstra(graph, directed=True, indices=start, "
        "return_predecessors=True)`, which includes its input check, its distance and predecessor "
        "arrays and the search (single-threaded; the graph build runs on every core). "
        "`isotropic` is snowmap's graph of the map's speeds alone (level moves) and the search, "
        "the problem `MCP_Geometric` (scikit-image's search on the isotropic cost array, "
        "`find_costs` from the same start) solves: it cannot take direction-dependent costs.",
        "",
        "| scene | method (both chain scenarios) | time [s] | vs bare | CPU [s] | CPU vs bare "
        "| system [s] | peak RSS [MiB] | bytes/px | route time [h], without / with chains |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for side, r in runs.items():
        bare = r["bare"][1]["seconds"]
        for mode, label in (("snowmap", "snowmap (graph + search + route + raster)"),
                            ("bare", "bare `scipy.sparse.csgraph.dijkstra`"),
                            ("isotropic", "snowmap isotropic (graph + search)"),
                            ("mcp", "`skimage.graph.MCP_Geometric`, isotropic")):
            child, result = r[mode]
            times = " / ".join(f"{s['time_h']:.3f}" for s in result["scenarios"])
            lines.append(f"| {side} x {side} | {label} | {result['seconds']:.2f} | "
                         f"{result['seconds'] / bare:.2f}x | {result['cpu_s']:.2f} | "
                         f"{result['cpu_s'] / r['bare'][1]['cpu_s']:.2f}x | "
                         f"{result['sys_s']:.2f} | {child.peak_rss_bytes / 2**20:.0f} | "
                         f"{child.peak_rss_bytes / side / side:.0f} | {times} |")
    lines.append("")
    for side, r in runs.items():
        for name, s in zip(("without chains", "with chains"), r["snowmap"][1]["scenarios"]):
            lines.append(f"{side}^2 `snowmap` {name}: graph {s['graph_s']:.2f} s, search "
                         f"{s['search_s']:.2f} s, route {s['route_s']:.2f} s, raster "
                         f"{s['raster_s']:.2f} s; {s['reached']:.0%} of the pixels reached; "
                         f"the graph holds {s['graph_bytes'] / side / side:.0f} B/px and took "
                         f"{s['graph_cpu_s']:.2f} s of CPU time (all threads: user "
                         f"{s['graph_user_s']:.2f} s, system {s['graph_sys_s']:.2f} s), the "
                         f"search {s['search_cpu_s']:.2f} s.")
        own = r["snowmap"][1]
        calls = [sum(x[key] for x in own["scenarios"]) for key in ("search_s", "search_cpu_s")]
        lines.append(f"{side}^2 `snowmap` against its own library calls (the same `dijkstra` call "
                     "on the same graphs in the same process, so that a busy spell of the machine "
                     f"hits both alike): {own['seconds']:.2f} s for {calls[0]:.2f} s in the calls, "
                     f"{own['seconds'] / calls[0]:.2f}x; CPU time {own['cpu_s']:.2f} s for "
                     f"{calls[1]:.2f} s, {own['cpu_s'] / calls[1]:.2f}x.")
        iso = r["isotropic"][1]
        lines.append(f"{side}^2 `isotropic`: graphs {sum(s['graph_s'] for s in iso['scenarios']):.2f} s "
                     f"of {iso['seconds']:.2f} s, {iso['seconds'] / r['mcp'][1]['seconds']:.2f}x "
                     "`MCP_Geometric`.")
    lines += [
        "",
        "What `snowmap` adds to the bare calls is the graph builds (the routes and the rasters "
        "are small): a count pass, the row pointers and a fill pass written straight into scipy's "
        "CSR arrays, on every core. The second scenario's graph is built into the first one's "
        "memory (`GraphBuffers`): fresh memory pages are what cost most here, because this "
        "machine is a virtual machine whose host takes back memory freed for a few seconds "
        "(free page reporting), and the first touch of such a page costs about 1.4-1.6 s of system "
        "time per GB in 4 KiB pages, 2.0-2.4 s in huge pages (measured; the graph's buffers use "
        "4 KiB pages), against some 0.3 s per GB once the guest has it. The first graph pays that "
        "for its 12 bytes per move; the bare call pays it only for its own arrays (distances, "
        "predecessors, its heap). "
        "The wall-time ratios depend on how much of the two cores the other processes left to the "
        "parallel graph build against the single-threaded search; the CPU-time ratios less so.",
        "",
        "Peak RSS is the whole process: the two scenes' float32 rasters (speed and resistance "
        "each, a shared DEM and slope: 24 B/px), the graph (12 B per possible move, float64 time "
        "and int32 target, and a 4 B row pointer per pixel; the moves of NOGO and nodata pixels "
        "are not stored; scipy's Dijkstra takes float64 weights and int32 indices only, anything "
        "else it copies), Dijkstra's own arrays and the travel-time rasters. A few GiB hold about "
        f"{(3 * GIB / per_px / 1e6) if per_px else float('nan'):.0f} Mpx (3 GiB at the bytes/px "
        "measured above). Larger regions: `snowmap route --corridor-km KM` searches only the "
        "bounding box of the points with a margin of KM (graph, search and memory scale with the "
        "corridor, not the map), or route a run made on inputs resampled to twice the pixel size "
        "(`gdalwarp -tr`: a quarter of the pixels and of the memory).",
    ]
    measured = ", ".join(f"{side}^2: {ratios[side]:.2f}x bare ({cpu_ratios[side]:.2f}x CPU), "
                         f"{runs[side]['snowmap'][0].peak_rss_bytes / GIB:.1f} GiB"
                         for side in runs)
    return Section("Travel time and least-time routes", measured or "-",
                   f"<= {ROUTE_GOAL}x the bare search", verdict, f"{BENCH} --only route", lines)


# The strips of figure 7's cost per pixel-realisation: the bench scene, and the same with
# the depth capped at 30 cm, where the deep-snow physics (deeper than the fitted 64 cm)
# runs on no pixel even with the drawn depth errors (3 sigma of the default 10 cm).
SHALLOW_DEPTH_M = 0.30


@dataclass
class RealisationCost:
    """CPU seconds per pixel on one thread (figure 7): the deterministic kernel (both
    chain scenarios) on the scene and on one realisation's drawn inputs, and one
    Monte Carlo realisation; the share of pixels deeper than the fitted 64 cm."""

    deterministic: float
    deterministic_drawn: float
    realisation: float
    deep_share: float

    @property
    def overhead(self) -> float:
        """What a realisation costs beyond the deterministic physics of its inputs."""
        return self.realisation - self.deterministic_drawn


def _cpu_best(func, *args, repeats: int = 3) -> float:
    func(*args)  # compiled
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        func(*args)
        best = min(best, time.process_time() - start)
    return best


def _realisation_costs(strip_rows: int = 64, width: int = 1024,
                       samples: int = UNCERTAINTY_SAMPLES) -> dict[str, RealisationCost]:
    """In this process on one thread, on a strip of the bench scene and of its shallow
    version: the CPU per pixel of the deterministic kernel and of a realisation (``samples``
    of them, best of three), which predict what N realisations cost against the kernel.
    The strip is 8 bands of rows spread over 2048 rows, so its depths are the scene's."""
    from snowmap.families import load_model
    from snowmap.kernels.uncertainty import _perturb, input_deviates, run_uncertainty_block
    from snowmap.scenario import Uncertainty

    family, record = load_model(VEHICLE)
    model = Job.for_run(family, record, family.settings({}, "bench", record)).model
    uncertainty = Uncertainty(samples=samples, seed=1)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    costs = {}
    try:
        for name, cap in (("shallow", SHALLOW_DEPTH_M), ("bench", math.inf)):
            bands = [scenes.fields(row, 0, strip_rows // 8, width)
                     for row in range(0, 2048, 256)]
            values = {k: np.concatenate([b[k] for b in bands]) for k in bands[0]}
            shape = values["depth"].shape
            arrays = {"depth_m": np.minimum(values["depth"], cap).astype(np.float64),
                      "density_kg_m3": values["density"].astype(np.float64),
                      "slope_rad": np.zeros(shape),
                      "surface": np.full(shape, CLASS_ABSENT, np.int8),
                      "substrate": np.full(shape, CLASS_ABSENT, np.int8), "origin": (0, 0),
                      "pixel_m": scenes.PIXEL_M}

            def deterministic(a):
                return run_nrmm_block(a["depth_m"], a["density_kg_m3"], a["slope_rad"],
                                      model.vehicle, [0, 1], model.model, model.surface,
                                      model.substrate, a["surface"], a["substrate"],
                                      model.sinkage)[0]["nogo"]

            nogo = deterministic(arrays)
            # Realisation 0's inputs, as the Monte Carlo kernel draws them.
            drawn = dict(arrays, depth_m=np.empty(shape), density_kg_m3=np.empty(shape),
                         slope_rad=np.empty(shape))
            z = np.empty((3, width))
            mapped = (nogo != NOGO_NODATA).astype(np.uint8)
            for i in range(strip_rows):
                input_deviates(1, 0, i, 0, 0.0, z)
                _perturb(arrays["depth_m"][i], arrays["density_kg_m3"][i],
                         arrays["slope_rad"][i], mapped[i], z, uncertainty.depth_sd_m,
                         uncertainty.depth_rel_sd, uncertainty.density_sd_kg_m3,
                         math.radians(uncertainty.slope_sd_deg), drawn["depth_m"][i],
                         drawn["density_kg_m3"][i], drawn["slope_rad"][i])
            pixels = strip_rows * width
            monte_carlo = _cpu_best(run_uncertainty_block, arrays, nogo, model.vehicle, [0, 1],
                                    model.model, model.surface, model.substrate, (0, 0),
                                    uncertainty, model.sinkage, repeats=2)
            costs[name] = RealisationCost(
                _cpu_best(deterministic, arrays) / pixels,
                _cpu_best(deterministic, drawn) / pixels,
                monte_carlo / pixels / samples,
                float(np.nanmean(arrays["depth_m"] > FIT_DEPTH_M)))
    finally:
        numba.set_num_threads(threads)
    return costs


def uncertainty_runs(work: Path, side: int = UNCERTAINTY_SIDE, keep: bool = False) -> Section:
    """Figure 7: `snowmap run --samples 100` against the deterministic run of the same scene."""
    costs = _realisation_costs()
    scenario, output = _scene(work, side)
    samples = ("--samples", str(UNCERTAINTY_SAMPLES), "--seed", "1")
    # Each run once untimed first: a first run compiles (or loads) kernels the benchmark
    # process has not, which would weigh on the deterministic run's time alone.
    run_map(scenario, output, "--samples", "1")
    deterministic = run_map(scenario, output)
    cogs = {"deterministic": len(list(Path(output).glob("*.tif")))}
    monte_carlo = run_map(scenario, output, *samples)
    cogs["monte_carlo"] = len(list(Path(output).glob("*.tif")))
    if not keep:
        shutil.rmtree(scenario.parent, ignore_errors=True)
    ratio = monte_carlo.seconds / deterministic.seconds
    cpu_ratio = monte_carlo.cpu_seconds / deterministic.cpu_seconds
    peak = max(deterministic.peak_rss_bytes, monte_carlo.peak_rss_bytes)
    problems = ([] if ratio <= 3.0 else [f"{ratio:.2f}x the deterministic run, goal 3x"]) + (
        [] if monte_carlo.peak_rss_bytes <= GIB else [f"peak {peak / GIB:.2f} GiB > 1 GiB"])
    verdict = "met" if not problems else "missed: " + "; ".join(problems)
    pixels = side * side
    run_px_ns = deterministic.cpu_seconds / pixels * 1e9
    budget_ns = 2.0 * run_px_ns / UNCERTAINTY_SAMPLES  # N realisations in 2x the run
    # The whole scene's realisations, from the two runs' CPU (its deep pixels reach the
    # belly solver more often than the strip's).
    scene_ns = ((monte_carlo.cpu_seconds - deterministic.cpu_seconds)
                / (UNCERTAINTY_SAMPLES * pixels) * 1e9)
    bench, shallow = costs["bench"], costs["shallow"]
    rows = [f"| {name} ({100 * c.deep_share:.0f} % deeper than 64 cm) | "
            f"{c.deterministic * 1e9:.1f} | {c.deterministic_drawn * 1e9:.1f} | "
            f"{c.realisation * 1e9:.1f} | {c.realisation / c.deterministic:.2f}x | "
            f"{c.overhead * 1e9:.1f} |" for name, c in (("bench scene", bench),
                                                     ("shallow (depth <= 30 cm)", shallow))]
    lines = [
        f"`snowmap run` (block engine, {VEHICLE}, both chain scenarios) on the {side} x {side} "
        f"scene ({pixels / 1e6:.0f} Mpx), deterministic ({cogs['deterministic']} COGs) and with "
        f"`--samples {UNCERTAINTY_SAMPLES}` (the same plus P(GO), speed p10/p50/p90 and "
        f"confidence per scenario and P(chains turn GO): {cogs['monte_carlo']} COGs, and pgo.png), "
        "one run each, one after the other, each a whole process. Wall time is inflated by the "
        "load; CPU time (user + system of the process, both threads) less so.",
        "",
        "| run | wall [s] | CPU [s] | Mpx/s (wall) | pixel-realisations/s (wall) | peak RSS [MiB] |",
        "|---|---|---|---|---|---|",
        f"| deterministic | {deterministic.seconds:.1f} | {deterministic.cpu_seconds:.1f} | "
        f"{pixels / deterministic.seconds / 1e6:.2f} | - | "
        f"{deterministic.peak_rss_bytes / 2**20:.0f} |",
        f"| `--samples {UNCERTAINTY_SAMPLES}` | {monte_carlo.seconds:.1f} | "
        f"{monte_carlo.cpu_seconds:.1f} | {pixels / monte_carlo.seconds / 1e6:.2f} | "
        f"{UNCERTAINTY_SAMPLES * pixels / monte_carlo.seconds / 1e6:.1f} M | "
        f"{monte_carlo.peak_rss_bytes / 2**20:.0f} |",
        "",
        f"Ratio {ratio:.2f}x wall, {cpu_ratio:.2f}x CPU. Memory does not grow with N or the "
        "raster: a row's realisations are computed together (its N speeds per pixel, "
        "float32, sorted for the percentiles at the row's end: 2 x N x row width x 4 B per "
        "thread), so a window holds only its outputs; the run's peak is the figures' drawing "
        "and the COG conversions at the end, as in the deterministic run.",
        "",
        "What a realisation costs, CPU per pixel on one thread in the benchmark process, on a "
        "64 x 1024 strip of the scene (8 bands of 8 rows, 256 rows apart: the scene's depths; "
        "best of 3) and of the same strip with the depth capped "
        f"at {100 * SHALLOW_DEPTH_M:.0f} cm (no deep-snow physics even with the drawn depth "
        "errors), against the deterministic kernel (both chain scenarios) on the strip and on "
        "one realisation's drawn inputs:",
        "",
        "| strip | deterministic [ns/px] | deterministic, drawn inputs [ns/px] | "
        "realisation [ns/px] | realisation / deterministic | beyond the physics [ns/px] |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        "A realisation is the deterministic kernel's work on its drawn inputs (one base pass "
        "per pixel shared by the two chain passes) plus the column 'beyond the physics': its "
        "three normal deviates (two counter-based hashes and two Box-Muller transforms, about "
        "6 ns), its share of the sorting network of the percentiles (about 2 ns per chain "
        "scenario at N = 100) and the P(GO) counts (under 1 ns), measured apart. Every "
        "realisation moves the depth and density of every pixel, so the deep-snow physics "
        "(the bounded sinkage's table reads, the belly solver) reruns on the deep pixels each "
        f"time. The run's own CPU is {run_px_ns:.0f} ns per pixel (reading, slope, kernel, "
        "writing, COGs, figures), so the MC run costs about 1 + N x realisation / "
        f"{run_px_ns:.0f} ns deterministic runs: the goal (3x with N = {UNCERTAINTY_SAMPLES}) "
        f"needs a realisation of <= {budget_ns:.1f} ns per pixel, against "
        f"{bench.realisation * 1e9:.0f} ns on the bench scene's strip, {scene_ns:.0f} ns "
        "over the whole scene (the two runs' CPU difference per pixel-realisation, both "
        "threads: deeper snow, where the belly solver runs more often, and the load) and "
        f"{shallow.realisation * 1e9:.0f} ns where the snow is shallow "
        f"({shallow.overhead * 1e9:.0f} ns of them beyond the physics).",
    ]
    return Section(f"Monte Carlo: {UNCERTAINTY_SAMPLES} realisations at {side}^2 against the "
                   "deterministic run", f"{monte_carlo.seconds:.1f} s = {ratio:.2f}x "
                   f"({deterministic.seconds:.1f} s), peak {monte_carlo.peak_rss_bytes / 2**20:.0f} MiB",
                   "<= 3x the deterministic run, <= 1 GiB", verdict,
                   f"{BENCH} --only uncertainty" + (
                       "" if side == UNCERTAINTY_SIDE else f" --uncertainty-side {side}"), lines)
