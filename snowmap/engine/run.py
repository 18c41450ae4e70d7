"""Run a scenario: inputs -> aligned windows -> kernels -> COGs, summary and Fig. 5.

The scenario's engine (:mod:`snowmap.engine`) computes the windows; the results are
handed here to each consumer of the run in turn (the writer, the summaries, the strict
check, the figure preview), and the writing goes through one
:class:`~snowmap.io.write.OutputSet`, so the files are committed all or nothing.
"""

from __future__ import annotations

import datetime
import logging
import math
from pathlib import Path

import numpy as np
import rasterio
from rasterio.windows import Window
from tqdm import tqdm

from snowmap import __version__
from snowmap.catalogue import run_consumers
from snowmap.codes import REASON_INVALID
from snowmap.engine import engine
from snowmap.engine.job import Job, scenario_blocks
from snowmap.errors import UserError
from snowmap.families import resolve_model
from snowmap.io.read import open_scene
from snowmap.io.slope import pixel_size_m
from snowmap.io.write import OutputSet
from snowmap.products import RunSummary, format_summary
from snowmap.report import RUN_DOCUMENTS, write_run_documents
from snowmap.scenario import Scenario, ScenarioError

log = logging.getLogger("snowmap")

SUMMARY_FILE = "summary.json"
GDAL_CACHE_MB = 256
FIG5_FILE = "fig5.png"


def pixel_area_m2(grid, window) -> np.ndarray | float:
    """Ground area of the pixels of ``window`` [m^2] (per row on a geographic grid)."""
    dx, dy = pixel_size_m(grid.crs, grid.transform, int(window.row_off), int(window.height))
    return dx * dy


def run_scenario(scenario: Scenario, overwrite: bool = False, progress: bool = True,
                 echo=print) -> dict:
    """Map one scenario; return the summary document (also written as summary.json)."""
    # GDAL's block cache defaults to 5 % of RAM; a fixed size keeps memory flat.
    with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB):
        return _run_scenario(scenario, overwrite, progress, echo)


def _run_scenario(scenario, overwrite, progress, echo) -> dict:
    if scenario.scheduler is not None and scenario.engine != "dask":
        raise ScenarioError(f"{scenario.path}: a scheduler ({scenario.scheduler}) needs engine "
                            f"'dask' (--engine dask), the engine is '{scenario.engine}'")
    family, record, settings = resolve_model(scenario)
    job = Job.for_run(family, record, settings, scenario.products, scenario.uncertainty)
    created = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    from snowmap.plots.maps import Preview, plot_fig5  # matplotlib: only when a map is drawn

    with open_scene(scenario.inputs) as scene:
        family_tags = family.tags(record, settings)
        tags = {"vehicle": record.name, "vehicle_file": record.path.name,
                "scenario": scenario.name, **family_tags,
                "snowmap_version": __version__, "created": created,
                **{f"input_{role}": Path(p).name for role, p in scene.paths.items()}}
        names = job.output_names()
        specs = job.specs()
        preview = Preview(scene.grid, job.scenarios)
        # The catalogue's other consumers of this run's products (e.g. the Monte Carlo's).
        consumers = run_consumers(job.context(scene.grid, scenario.uncertainty))
        summary = RunSummary(family, job.scenarios, consumers)
        consumer_files = tuple(name for c in consumers for name in c.files)
        windows = list(scene.windows(scenario.block_size))
        # Every row's pixel area once (PROJ and a geodesic per row: 0.16 s of an 8192^2
        # run's main thread, window by window).
        areas = pixel_area_m2(scene.grid, Window(0, 0, scene.grid.width, scene.grid.height))
        compute_windows = engine(scenario.engine)
        # One bar over the windows and the COG conversions at the commit.
        bar = tqdm(total=len(windows) + len(specs), desc=scenario.name, unit="step",
                   disable=not progress, leave=False)
        with OutputSet(scenario.output, scene.grid, specs, tags, overwrite=overwrite,
                       json_files=(SUMMARY_FILE,),
                       extra_files=(FIG5_FILE, *RUN_DOCUMENTS, *consumer_files),
                       progress=lambda _: bar.update(), compress=scenario.compress) as out:
            for window, results in compute_windows(job, scenario, scene, windows):
                area = areas[int(window.row_off):int(window.row_off) + int(window.height)]
                for key, name in names.items():
                    out.write(name, window, results[key])
                summary.add(window, results, area)
                for s in job.scenarios:
                    block = scenario_blocks(results, s)
                    if scenario.strict:
                        _refuse_invalid(block, window, scene)
                    preview.add(s, window, block)
                bar.update()
            out.rasters_written()  # the COGs are finished while the summary and figures are drawn
            meta = {"scenario": scenario.name, "vehicle": record.name,
                    "vehicle_kind": record.kind_name, **family_tags,
                    "snowmap_version": __version__, "created": created,
                    "grid": {"crs": scene.grid.crs.to_string(), "width": scene.grid.width,
                             "height": scene.grid.height,
                             "transform": list(scene.grid.transform)[:6]},
                    "inputs": dict(scene.paths), "slope": scenario.inputs.slope,
                    "engine": scenario.engine}
            doc = summary.document(meta)
            out.write_json(SUMMARY_FILE, doc)
            plot_fig5(preview, out.staged_path(FIG5_FILE), _fig5_title(record, family, doc),
                      date=scenario.date, palette=scenario.palette,
                      extrapolated={s: d.get("extrapolated_percent")
                                    for s, d in doc["scenarios"].items()})
            heading = (record.description, f"{doc['model']}{family.title_words} model")
            for consumer in consumers:
                consumer.write(out, doc, heading)
            write_run_documents(out, doc, scenario)
        bar.close()
    echo(format_summary(doc))
    for consumer in consumers:
        if text := consumer.text(doc):
            echo(text)
    documents = [SUMMARY_FILE, FIG5_FILE, *RUN_DOCUMENTS, *consumer_files]
    echo(f"wrote {len(specs)} GeoTIFFs, {', '.join(documents)} to {scenario.output}")
    return doc


def _refuse_invalid(block, window, scene) -> None:
    invalid = block["reason"] == REASON_INVALID
    if not invalid.any():  # 50x cheaper than the argwhere of a clean block
        return
    bad = np.argwhere(invalid)
    path = scene.impossible_input_file(window, *bad[0])
    row, col = bad[0] + (int(window.row_off), int(window.col_off))
    raise UserError(f"{path}: {len(bad)} pixel(s) with physically impossible "
                    f"input in the window at row {row}, column {col} (--strict)")


def _fig5_title(record, family, doc) -> str:
    reduction = doc.get("comparison", {}).get("nogo_reduction_percent")
    tail = "" if reduction is None or math.isnan(reduction) else \
        f" - NOGO area reduced by {reduction:.0f} % with chains"
    return f"{record.description}\n({doc['model']}{family.title_words} model){tail}"
