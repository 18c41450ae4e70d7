"""The command line says what it does: --help defaults and choices, -v logging, compile line."""

import logging

import pytest
from engine_scene import make_scene

import snowmap.commands.run as run_command
from snowmap.cli import build_parser, main


def help_of(*command):
    with pytest.raises(SystemExit):
        build_parser().parse_args([*command, "--help"])


def test_map_help_shows_defaults_and_choices(capsys):
    help_of("map")
    text = " ".join(capsys.readouterr().out.split())  # unwrap argparse's line breaks
    for needle in ("unit of the depth raster (default: m)", "(default: kg/m3)",
                   "alpine, maritime, prairie, tundra, taiga",
                   "NRMM vehicles only (default both)", "NRMM vehicles only (default updated)",
                   "(default undisturbed)", "(default soil)",
                   "output folder (default: out/map-<vehicle>)", "-v, --verbose"):
        assert needle in text, needle
    assert "(default: None)" not in text and "(default: False)" not in text


def test_run_help_names_the_scenario_output(capsys):
    help_of("run")
    assert "(default: the scenario's 'output')" in " ".join(capsys.readouterr().out.split())


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    return folder, make_scene(folder, height=40, width=50)


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_logs_the_sources_of_the_run(scene, capsys, where):
    folder, paths = scene
    args = ["map", "--depth", str(paths["depth"]), "--density", str(paths["density"]),
            "--vehicle", "hmmwv", "--out", str(folder / where), "--quiet"]
    args = ["-v", *args] if where == "before" else [*args, "-v"]
    try:
        assert main(args) == 0
    finally:
        logging.getLogger("snowmap").setLevel(logging.NOTSET)
    err = capsys.readouterr().err
    assert "snowmap: density from the density raster" in err
    assert "snowmap: slope: level everywhere (no DEM given)" in err
    assert "% of the mapped area is extrapolated" in err
    # hmmwv: 0.3175 m tires, 152 kPa, 2 axles (configs/vehicles/hmmwv.toml): inside the ranges.
    assert "hmmwv: ground contact pressure 152 kPa is inside the fitted range 13.3-413.7 kPa" in err
    assert "pixels with snow depth h outside 0.035-0.64 m are extrapolated" in err


def test_quiet_by_default(scene, capsys):
    folder, paths = scene
    try:
        assert main(["map", "--depth", str(paths["depth"]), "--density", str(paths["density"]),
                     "--vehicle", "hmmwv", "--out", str(folder / "plain"), "--quiet"]) == 0
    finally:
        logging.getLogger("snowmap").setLevel(logging.NOTSET)
    captured = capsys.readouterr()
    assert "snowmap: density from" not in captured.err
    assert "slope: level everywhere (no DEM given)" in captured.out  # the summary says it


@pytest.mark.parametrize("cached, quiet, said", [(False, False, True), (True, False, False),
                                                 (False, True, False)])
def test_a_line_before_the_kernels_compile(monkeypatch, capsys, cached, quiet, said):
    monkeypatch.setattr(run_command, "kernels_cached", lambda family="nrmm", settings=None: cached)
    run_command.announce_compile(quiet)
    assert ("compiling the map kernels" in capsys.readouterr().err) is said


def test_the_compile_check_reads_each_familys_own_kernel_cache():
    # After a block of each family has run (compiled and written to numba's cache), the
    # check finds that family's kernel for this CPU; a rover run does not look at the
    # NRMM kernel's cache, nor the other way round.
    import numpy as np

    from snowmap.codes import MODEL_UPDATED, SUBSTRATE_SOIL, SURFACE_UNDISTURBED
    from snowmap.kernels.nrmm import run_nrmm_block
    from snowmap.kernels.rover import run_rover_block
    from snowmap.physics.wheel.rover import build_rover_table
    from snowmap.rovers import load_rover
    from snowmap.snow_presets import load_snow_preset
    from snowmap.vehicles import load_vehicle

    one = np.full((1, 1), 0.3), np.full((1, 1), 250.0), np.zeros((1, 1))
    run_nrmm_block(*one, load_vehicle("hemtt").params, (0, 1), MODEL_UPDATED,
                   SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    table = build_rover_table(load_rover("frostyboy").params,
                              load_snow_preset("poorly-bonded").params(), n_zw=6, n_density=5,
                              n_slope=3)
    run_rover_block(*one, table)
    assert run_command.kernels_cached("nrmm") and run_command.kernels_cached("rover")
    assert not run_command.kernels_cached("no such family")


LEGACY_ONLY = """
import json
import numpy as np
import snowmap.commands.run as run_command
from snowmap.codes import MODEL_LEGACY, SUBSTRATE_SOIL, SURFACE_UNDISTURBED
from snowmap.kernels.nrmm import run_nrmm_block
from snowmap.vehicles import load_vehicle

nrmm = dict(chains="both", model="legacy", sinkage="bounded", surface="undisturbed",
            substrate="soil")
before = run_command.kernels_cached("nrmm", nrmm)
run_nrmm_block(np.full((1, 1), 0.3), np.full((1, 1), 250.0), np.zeros((1, 1)),
               load_vehicle("m113").params, (0,), MODEL_LEGACY, SURFACE_UNDISTURBED,
               SUBSTRATE_SOIL)
print(json.dumps([before, run_command.kernels_cached("nrmm", nrmm),
                  run_command.kernels_cached("nrmm", {**nrmm, "model": "updated"})]))
"""


@pytest.mark.slow
def test_the_compile_check_looks_for_the_kernel_of_the_scenarios_own_model(tmp_path):
    # Each model has a kernel of its own (snowmap.kernels.nrmm.map_kernel), whose cache
    # entries share one index: after a legacy map the legacy kernel is cached and the
    # updated one is not, so a legacy-only user hears the line once and an updated-model
    # user still hears it before the updated kernel compiles.
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.run([sys.executable, "-c", LEGACY_ONLY], env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.splitlines()[-1]) == [False, True, False]
