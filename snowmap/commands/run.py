"""`snowmap run SCENARIO.toml`: map a scenario file."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from snowmap.engine import ENGINES
from snowmap.io.compression import COMPRESSIONS, DEFAULT_COMPRESS
from snowmap.scenario import load_scenario

log = logging.getLogger("snowmap")

EPILOG = """examples:
  snowmap run configs/scenarios/lakes-hemtt-lidar.toml
  snowmap run configs/scenarios/lakes-hemtt-lidar.toml --out out/mine --overwrite
  snowmap run my.toml --engine dask --scheduler tcp://10.0.0.5:8786
"""


def add_parser(sub):
    p = sub.add_parser("run", help="map the scenario of a TOML file", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", type=Path, help="scenario file (configs/scenarios/*.toml)")
    add_run_options(p)
    p.set_defaults(func=run)


def add_run_options(p, out_help="output folder (default: the scenario's 'output')"):
    """Options shared by `run` and `map`."""
    p.add_argument("--out", type=Path, help=out_help)
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--engine", choices=tuple(ENGINES),
                   help="blocks: this process; dask: dask workers (default: the scenario's, "
                   "else blocks)")
    p.add_argument("--scheduler", help="dask.distributed scheduler address, tcp://HOST:PORT or "
                   "tls://HOST:PORT (with --engine dask; default: a local cluster). A scheduler "
                   "runs the code it is sent and unpickles its data: use only one you trust")
    p.add_argument("--tls-ca-file", type=Path, metavar="PEM",
                   help="CA certificate of a tls:// scheduler (with --tls-cert and --tls-key)")
    p.add_argument("--tls-cert", type=Path, metavar="PEM",
                   help="client certificate for a tls:// scheduler")
    p.add_argument("--tls-key", type=Path, metavar="PEM",
                   help="client private key for a tls:// scheduler")
    p.add_argument("--block-size", type=int, help="window size in pixels, a multiple of 16 "
                   "(default: the scenario's, else 1024)")
    p.add_argument("--strict", action="store_true",
                   help="fail on any physically impossible pixel instead of mapping it as nodata")
    p.add_argument("--products", type=_product_list, metavar="NAME,...",
                   help="write only these products, e.g. speed,nogo (default: every product "
                   "of the vehicle's family; see the README's Outputs table)")
    p.add_argument("--samples", type=int, metavar="N",
                   help="Monte Carlo realisations: probability of GO, speed percentiles and "
                   "confidence maps (default: the scenario's [uncertainty] samples, else 0)")
    p.add_argument("--seed", type=int, help="Monte Carlo seed (default: the scenario's, else 0)")
    p.add_argument("--compress", choices=tuple(COMPRESSIONS),
                   help="compression of the GeoTIFFs: zstd (fast; GDAL >= 2.3, QGIS 3) or "
                   "deflate or lzw (every reader, ArcGIS included; slower) or none (default: "
                   f"the scenario's 'compress', else {DEFAULT_COMPRESS})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _product_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("give at least one product name")
    return names


def overrides(args) -> dict:
    return {"output": args.out, "engine": args.engine, "scheduler": args.scheduler,
            "tls_ca_file": args.tls_ca_file, "tls_cert": args.tls_cert, "tls_key": args.tls_key,
            "block_size": args.block_size, "strict": args.strict or None,
            "products": args.products, "samples": args.samples, "seed": args.seed,
            "compress": args.compress}


def kernels_cached(family_name: str = "nrmm", settings=None) -> bool:
    """Whether numba's cache holds the map kernel of the family for these scenario
    settings (``ModelFamily.map_kernel_for``; default: the family's default settings)
    compiled for this CPU: an entry for this process's target CPU and features (numba's
    cache key holds both, so a cache left by another CPU does not count) and for this
    kernel's code and constants (a family's kernels of other settings share the index) in
    an index that is not stale."""
    try:
        from snowmap.families import FAMILIES

        family = FAMILIES[family_name]
        dispatcher = family.map_kernel_for(settings or family.scenario_fields)
        codegen = dispatcher.targetctx.codegen()
        cache = dispatcher._cache
        wanted = cache._index_key(None, codegen)[1:]  # (CPU, (code hash, constants hash))
        index = cache._cache_file._load_index()  # {} when stale or absent
        return any(key[1:] == wanted for key in index)
    except Exception:  # noqa: BLE001 - numba internals: unknown means "say it"
        return False


def announce_compile(quiet: bool, scenario=None) -> None:
    """One line before a run that will compile the kernels (the first run sits silent
    for a while otherwise): those of the scenario's family and settings (default: the
    NRMM ones of the default settings, which the demo compiles first)."""
    family, settings = "nrmm", None
    if scenario is not None:
        from snowmap.families import resolve_model

        found, _, settings = resolve_model(scenario)
        family = found.name
    if not quiet and not kernels_cached(family, settings):
        print("snowmap: compiling the map kernels for this CPU (first run only, about 15 s; "
              "cached for later runs)...", file=sys.stderr, flush=True)


def log_validity(scenario) -> None:
    """Say (``-v``) what the valid_range products mark as extrapolated, and which fitted
    ranges the vehicle itself is outside (then every pixel is extrapolated)."""
    if not log.isEnabledFor(logging.INFO):
        return
    from snowmap.codes import KIND_WHEELED
    from snowmap.families import load_model
    from snowmap.physics.nrmm.validity import RANGES

    family, vehicle = load_model(scenario.vehicle,
                                 None if scenario.path is None else scenario.path.parent)
    if family.name != "nrmm":
        log.info("valid_range marks pixels outside the %s model's fitted ranges", family.name)
        return
    p = vehicle.params
    constants = {"sinkage_width": p.width_m, "mr_width": p.width_m,
                 "sinkage_pressure": p.contact_pressure_kpa}
    if p.kind == KIND_WHEELED:
        constants["mr_axles"] = p.axles
    for r in RANGES:
        unit = "" if r.unit == "-" else f" {r.unit}"
        if r.name in constants:
            value = constants[r.name]
            where = "inside" if r.low <= value <= r.high else "OUTSIDE (every pixel extrapolated)"
            log.info("%s: %s %g%s is %s the fitted range %g-%g%s (%s)", vehicle.name,
                     r.quantity, value, unit, where, r.low, r.high, unit, r.source)
        elif r.name != "mr_axles":
            log.info("pixels with %s outside %g-%g%s are extrapolated (%s)", r.quantity,
                     r.low, r.high, unit, r.source)


def run(args) -> int:
    scenario = load_scenario(args.scenario).with_overrides(**overrides(args))
    from snowmap.engine.run import run_scenario  # heavy: rasterio, matplotlib

    log_validity(scenario)
    announce_compile(args.quiet, scenario)
    run_scenario(scenario, overwrite=args.overwrite, progress=not args.quiet)
    if scenario.route is not None:
        from snowmap.routes.runner import route_scenario  # scipy: 0.2 s, only to route

        route_scenario(scenario, overwrite=args.overwrite)
    return 0
