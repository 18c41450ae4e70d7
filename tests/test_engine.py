"""The block engine end to end on a synthetic scene: values, nodata, metadata, summary."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import rasterio
from engine_scene import (
    CRS,
    DENSE,
    INF_DEPTH,
    NAN_DEPTH,
    NEGATIVE_DEPTH,
    NODATA_DEPTH,
    SNOW_FREE,
    TRANSFORM,
    make_scene,
    scenario_toml,
)

from snowmap import __version__
from snowmap.codes import (
    MODEL_UPDATED,
    REASON_INVALID,
    REASON_NODATA,
    SINKAGE_BOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.engine.run import run_scenario
from snowmap.errors import UserError
from snowmap.io.read import SceneReader
from snowmap.io.slope import pixel_size_m
from snowmap.physics.nrmm.model import belly_table, nrmm_point
from snowmap.physics.nrmm.validity import NAMES
from snowmap.products import SPEED_BIN_KMH
from snowmap.scenario import load_scenario
from snowmap.vehicles import load_vehicle

PRODUCTS = ("speed", "nogo", "reason", "sinkage", "resistance", "drawbar", "valid_range")
RUN_PRODUCTS = ("comparison_speed", "out_of_range")  # one band for the run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    paths = make_scene(folder)
    scenario = load_scenario(scenario_toml(folder, paths))
    doc = run_scenario(scenario, progress=False, echo=lambda *_: None)
    return folder, paths, scenario, doc


def slope_at(run, pixel):
    paths = run[1]
    with SceneReader(paths["depth"], density=paths["density"], dem=paths["dem"]) as scene:
        from rasterio.windows import Window
        return scene.read(Window(pixel[1], pixel[0], 1, 1))["slope_rad"][0, 0]


def read(folder, name):
    with rasterio.open(folder / "out" / f"{name}.tif") as ds:
        return ds.read(1)


def test_every_file_is_written(run):
    folder = run[0]
    names = {p.name for p in (folder / "out").iterdir()}
    for scen in ("nochains", "chains"):
        for product in PRODUCTS:
            assert f"{product}_{scen}.tif" in names and f"{product}_{scen}.qml" in names
    assert {*(f"{p}.tif" for p in RUN_PRODUCTS), "summary.json", "fig5.png"} <= names
    assert not [n for n in names if n.startswith("out_of_range_")]  # not one per scenario
    assert not [n for n in names if n.startswith(".snowmap-staging")]


@pytest.mark.parametrize("scen", ["nochains", "chains"])
def test_pixels_equal_the_point_model_exactly(run, scen):
    folder, paths, scenario, _ = run
    vehicle = load_vehicle("hemtt").params
    rng = np.random.default_rng(7)
    with SceneReader(paths["depth"], density=paths["density"], dem=paths["dem"]) as scene:
        from rasterio.windows import Window
        full = scene.read(Window(0, 0, scene.grid.width, scene.grid.height))
    speed, sinkage = read(folder, f"speed_{scen}"), read(folder, f"sinkage_{scen}")
    resistance, drawbar = read(folder, f"resistance_{scen}"), read(folder, f"drawbar_{scen}")
    reason = read(folder, f"reason_{scen}")
    for _ in range(60):
        i, j = rng.integers(1, speed.shape[0]), rng.integers(0, speed.shape[1])
        r = nrmm_point(full["depth_m"][i, j], full["density_kg_m3"][i, j], full["slope_rad"][i, j],
                       SURFACE_UNDISTURBED, SUBSTRATE_SOIL, int(scen == "chains"), MODEL_UPDATED,
                       vehicle, SINKAGE_BOUNDED, belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED))
        # The same float64 result, stored as float32: equal to the last bit.
        assert speed[i, j] == np.float32(r.speed_kmh)
        assert sinkage[i, j] == np.float32(r.sinkage_m)
        assert resistance[i, j] == np.float32(r.total_resistance_n)
        assert drawbar[i, j] == np.float32(r.drawbar_coefficient)
        assert reason[i, j] == r.reason


def test_nodata_and_invalid_pixels_are_nodata_never_nogo(run):
    folder = run[0]
    for scen in ("nochains", "chains"):
        speed, nogo = read(folder, f"speed_{scen}"), read(folder, f"nogo_{scen}")
        reason, valid = read(folder, f"reason_{scen}"), read(folder, f"valid_range_{scen}")
        for pixel in (NODATA_DEPTH, NAN_DEPTH):
            assert math.isnan(speed[pixel]) and nogo[pixel] == 255 and valid[pixel] == 255
            assert reason[pixel] == REASON_NODATA
        for pixel in (NEGATIVE_DEPTH, INF_DEPTH, DENSE):
            assert math.isnan(speed[pixel]) and nogo[pixel] == 255
            assert reason[pixel] == REASON_INVALID
        # Snow-free ground is mapped (bare substrate), not nodata: exactly the point model.
        bare = nrmm_point(0.0, math.nan, slope_at(run, SNOW_FREE), SURFACE_UNDISTURBED,
                          SUBSTRATE_SOIL, int(scen == "chains"), MODEL_UPDATED,
                          load_vehicle("hemtt").params)
        assert nogo[SNOW_FREE] == (bare.reason != 0) and speed[SNOW_FREE] == np.float32(bare.speed_kmh)
    gain = read(folder, "comparison_speed")
    assert math.isnan(gain[NODATA_DEPTH]) and math.isnan(gain[DENSE])


def test_metadata_tags_colour_table_and_cog_layout(run):
    folder = run[0]
    with rasterio.open(folder / "out" / "nogo_nochains.tif") as ds:
        assert ds.crs.to_string() == CRS and ds.transform == TRANSFORM
        assert ds.nodata == 255 and ds.dtypes[0] == "uint8"
        assert ds.descriptions[0] == "GO/NOGO without chains" and ds.units[0] == "-"
        cmap = ds.colormap(1)
        assert cmap[0] == (26, 152, 80, 255) and cmap[1] == (215, 25, 28, 255)
        tags = ds.tags()
        assert tags["vehicle"] == "hemtt" and tags["scenario"] == "synthetic"
        assert tags["model"] == "updated" and tags["snowmap_version"] == __version__
        assert ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"
    with rasterio.open(folder / "out" / "speed_chains.tif") as ds:
        assert math.isnan(ds.nodata) and ds.units[0] == "km/h" and ds.dtypes[0] == "float32"
        assert ds.profile["tiled"] and ds.profile["blockxsize"] == 512


def test_outputs_pass_the_cog_validator(run):
    cog_validate = pytest.importorskip("rio_cogeo.cogeo").cog_validate
    folder = run[0]
    for name in ("speed_chains", "nogo_nochains", "comparison_speed"):
        valid, errors, _ = cog_validate(str(folder / "out" / f"{name}.tif"), strict=True)
        assert valid, errors


def test_summary_recomputed_from_the_rasters(run):
    folder, _, _, doc = run
    written = json.loads((folder / "out" / "summary.json").read_text())
    assert written == json.loads(json.dumps(doc))
    # Ground area of each row's pixels (10 m UTM pixels are 10 m / k on the ground).
    with rasterio.open(folder / "out" / "nogo_chains.tif") as ds:
        dx, dy = pixel_size_m(ds.crs, ds.transform, 0, ds.height)
    row_km2 = dx * dy / 1e6

    def km2(mask):
        return float((mask * row_km2).sum())
    nogo_area = {}
    for scen in ("nochains", "chains"):
        nogo, reason, speed = (read(folder, f"{p}_{scen}") for p in ("nogo", "reason", "speed"))
        s = written["scenarios"][scen]
        go, no = nogo == 0, nogo == 1
        assert s["area_km2"]["go"] == pytest.approx(km2(go), rel=1e-12)
        assert s["area_km2"]["nogo"] == pytest.approx(km2(no), rel=1e-12)
        assert s["area_km2"]["nodata"] == pytest.approx(km2(nogo == 255), rel=1e-12)
        assert s["area_percent"]["nogo"] == pytest.approx(100 * no.sum() / (go.sum() + no.sum()))
        # Each base sums to 100 %: GO + NOGO of the mapped area, GO + NOGO + nodata of the grid.
        assert s["area_percent"]["go"] + s["area_percent"]["nogo"] == pytest.approx(100)
        assert s["area_percent_of_grid"]["nodata"] == pytest.approx(100 * (nogo == 255).mean())
        assert sum(s["area_percent_of_grid"].values()) == pytest.approx(100)
        assert s["nogo_by_reason_km2"]["traction"] == pytest.approx(
            km2(no & (reason == 1)), rel=1e-12)
        assert s["nogo_by_reason_km2"]["belly"] == pytest.approx(
            km2(no & (reason == 2)), rel=1e-12)
        assert s["nodata_pixels"] == {"nodata_input": 2, "invalid_input": 3}
        assert s["mean_go_speed_kmh"] == pytest.approx(float(speed[go].astype(np.float64).mean()),
                                                       rel=1e-9)
        assert abs(s["median_go_speed_kmh"] - float(np.median(speed[go]))) <= SPEED_BIN_KMH
        nogo_area[scen] = no.sum()
        # Issue 19: the share of the mapped area outside each fitted range, and "any" the
        # valid_range band's; the depth ranges follow from the depth raster itself.
        shares = s["extrapolated_percent"]
        assert list(shares) == [*NAMES, "any"]
        mapped = go | no
        outside = mapped & (read(folder, f"valid_range_{scen}") == 1)
        assert shares["any"] == pytest.approx(100 * km2(outside) / km2(mapped), rel=1e-9)
        assert all(0.0 <= v <= shares["any"] for v in shares.values())
        with rasterio.open(run[1]["depth"]) as ds:
            depth = ds.read(1).astype(np.float64)
        deep = mapped & (depth != 0) & ((depth < 0.035) | (depth > 0.64))
        assert shares["sinkage_depth"] == pytest.approx(100 * km2(deep) / km2(mapped), rel=1e-9)
        assert shares["mr_axles"] == 0.0  # the HEMTT's four axles are inside 2-5
    assert written["comparison"]["nogo_reduction_percent"] == pytest.approx(
        100 * (nogo_area["nochains"] - nogo_area["chains"]) / nogo_area["nochains"])
    # Each pixel against itself: the speed gain where both scenarios go, the area chains open.
    before, after = read(folder, "nogo_nochains"), read(folder, "nogo_chains")
    both = (before == 0) & (after == 0)
    gain = read(folder, "comparison_speed")[both].astype(np.float64)
    assert both.any() and (gain >= 0).all()
    assert written["comparison"]["mean_speed_gain_where_both_go_kmh"] == pytest.approx(gain.mean(),
                                                                                      rel=1e-6)
    assert written["comparison"]["newly_go_km2"] == pytest.approx(
        km2((before == 1) & (after == 0)), rel=1e-12)
    assert written["comparison"]["newly_nogo_km2"] == 0.0
    # The mean GO speed of each scenario splits into pixels GO in both and newly GO pixels.
    newly = (before == 1) & (after == 0)
    c = written["comparison"]
    assert (c["both_go_pixels"], c["newly_go_pixels"]) == (both.sum(), newly.sum())
    with_chains = read(folder, "speed_chains").astype(np.float64)
    assert c["mean_speed_where_both_go_kmh"]["chains"] == pytest.approx(
        with_chains[both].mean(), rel=1e-9)
    assert c["mean_speed_newly_go_kmh"] == pytest.approx(with_chains[newly].mean(), rel=1e-9)
    assert written["percent_bases"]["area_percent"].startswith("mapped area")


def test_results_do_not_depend_on_block_size(run, tmp_path):
    folder, paths, scenario, _ = run
    small = scenario.with_overrides(output=tmp_path / "b64", block_size=64)
    run_scenario(small, progress=False, echo=lambda *_: None)
    for scen in ("nochains", "chains"):
        for product in PRODUCTS:
            with rasterio.open(tmp_path / "b64" / f"{product}_{scen}.tif") as ds:
                assert np.array_equal(ds.read(1), read(folder, f"{product}_{scen}"), equal_nan=True)
    for product in RUN_PRODUCTS:
        with rasterio.open(tmp_path / "b64" / f"{product}.tif") as ds:
            assert np.array_equal(ds.read(1), read(folder, product), equal_nan=True)


def test_existing_outputs_need_overwrite(run):
    folder, _, scenario, _ = run
    with pytest.raises(UserError, match="exists; use --overwrite to replace it"):
        run_scenario(scenario, progress=False, echo=lambda *_: None)


def test_strict_refuses_impossible_pixels_and_writes_nothing(run, tmp_path):
    _, _, scenario, _ = run
    strict = scenario.with_overrides(output=tmp_path / "strict", strict=True)
    with pytest.raises(UserError, match=r"3 pixel\(s\) with physically impossible input"):
        run_scenario(strict, progress=False, echo=lambda *_: None)
    assert not any((tmp_path / "strict").glob("*.tif"))


def test_results_do_not_depend_on_thread_count(run, tmp_path):
    import numba

    folder, _, scenario, _ = run
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        run_scenario(scenario.with_overrides(output=tmp_path / "t1"), progress=False,
                     echo=lambda *_: None)
    finally:
        numba.set_num_threads(threads)
    for name in (*(f"{p}_chains" for p in PRODUCTS), *RUN_PRODUCTS):
        with rasterio.open(tmp_path / "t1" / f"{name}.tif") as ds:
            assert np.array_equal(ds.read(1), read(folder, name), equal_nan=True)


@pytest.mark.slow
def test_rover_map_equals_the_rover_point_function(run, tmp_path):
    from snowmap.families import resolve_model
    from snowmap.physics.wheel.rover import rover_point_table

    folder, paths, _, _ = run
    scenario = load_scenario(scenario_toml(tmp_path, paths, vehicle="frostyboy", chains=None,
                                           extra='snow = "well-bonded"'))
    doc = run_scenario(scenario, progress=False, echo=lambda *_: None)
    # No chain scenarios for a rover: one scenario, products without a scenario suffix.
    assert doc["vehicle_kind"] == "rover" and list(doc["scenarios"]) == ["base"]
    out = tmp_path / "out"
    names = {p.name for p in out.glob("*.tif")}
    assert names == {f"{p}.tif" for p in ("speed", "nogo", "reason", "sinkage", "tow_margin",
                                          "torque", "energy", "valid_range", "bulldozing_nogo",
                                          "out_of_range")}
    # The share outside each of the rover's fitted ranges, not only "any" (OUT_NAMES).
    shares = doc["scenarios"]["base"]["extrapolated_percent"]
    assert {"any", "sinkage_fit", "bottomed", "slip_sinkage", "strength_density"} <= set(shares)
    assert max(v for k, v in shares.items() if k != "any") <= shares["any"]
    family, rover, settings = resolve_model(scenario)
    table = family.block_model(rover, settings).table
    with SceneReader(paths["depth"], density=paths["density"], dem=paths["dem"]) as scene:
        from rasterio.windows import Window
        full = scene.read(Window(0, 0, scene.grid.width, scene.grid.height))
    with rasterio.open(out / "torque.tif") as ds:
        torque = ds.read(1)
    with rasterio.open(out / "reason.tif") as ds:
        reason = ds.read(1)
    rng = np.random.default_rng(3)
    for _ in range(40):
        i, j = rng.integers(1, torque.shape[0]), rng.integers(0, torque.shape[1])
        r = rover_point_table(full["depth_m"][i, j], full["density_kg_m3"][i, j],
                              full["slope_rad"][i, j], table)
        assert reason[i, j] == r.reason
        assert torque[i, j] == np.float32(r.torque_nm) or (math.isnan(torque[i, j])
                                                          and math.isnan(r.torque_nm))
    assert reason[NODATA_DEPTH] == REASON_NODATA and reason[DENSE] == REASON_INVALID


def test_a_tracked_vehicle_runs_one_scenario_and_refuses_chains(run, tmp_path):
    folder, paths, _, _ = run
    doc = run_scenario(load_scenario(scenario_toml(tmp_path, paths, vehicle="m113", chains=None)),
                       progress=False, echo=lambda *_: None)
    assert list(doc["scenarios"]) == ["base"] and "comparison" not in doc
    assert (tmp_path / "out" / "speed.tif").exists()
    assert not list((tmp_path / "out").glob("*chains*"))
    with pytest.raises(UserError, match="m113 is tracked and cannot fit tire chains"):
        run_scenario(load_scenario(scenario_toml(tmp_path, paths, vehicle="m113", chains="both")),
                     overwrite=True, progress=False, echo=lambda *_: None)


def test_products_selects_the_files_written(run, tmp_path):
    _, _, scenario, _ = run
    out = tmp_path / "some"
    doc = run_scenario(scenario.with_overrides(output=out, products=("speed", "nogo")),
                       progress=False, echo=lambda *_: None)
    assert sorted(p.name for p in out.glob("*.tif")) == [
        "nogo_chains.tif", "nogo_nochains.tif", "speed_chains.tif", "speed_nochains.tif"]
    assert doc["scenarios"]["chains"]["nogo_by_reason_km2"]  # the summary is whole
    with pytest.raises(UserError, match="unknown product 'tow_margin' for hemtt"):
        run_scenario(scenario.with_overrides(output=out, products=("tow_margin",)),
                     overwrite=True, progress=False, echo=lambda *_: None)


def test_compress_changes_the_files_not_the_pixels(run, tmp_path):
    folder, _, scenario, _ = run
    out = tmp_path / "deflate"
    run_scenario(scenario.with_overrides(output=out, products=("speed", "reason"),
                                         compress="deflate"), progress=False, echo=lambda *_: None)
    for name in ("speed_chains", "reason_nochains"):
        with rasterio.open(out / f"{name}.tif") as ds, \
                rasterio.open(folder / "out" / f"{name}.tif") as default:
            assert ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
            assert default.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "ZSTD"
            assert ds.read(1).tobytes() == default.read(1).tobytes()


def test_a_rover_summary_says_how_much_nogo_hangs_on_bulldozing(run, tmp_path):
    folder, paths, _, _ = run
    scenario = load_scenario(scenario_toml(tmp_path, paths, vehicle="frostyboy", chains=None))
    doc = run_scenario(scenario, progress=False, echo=lambda *_: None)
    s = doc["scenarios"]["base"]
    with rasterio.open(tmp_path / "out" / "bulldozing_nogo.tif") as ds:
        band = ds.read(1)
    with rasterio.open(tmp_path / "out" / "nogo.tif") as ds:
        nogo = ds.read(1)
    assert not ((band == 1) & (nogo != 1)).any()  # only NOGO pixels can hang on bulldozing
    assert s["nogo_only_through_bulldozing_km2"] <= s["area_km2"]["nogo"]
    assert 0.0 <= s["nogo_only_through_bulldozing_percent_of_nogo"] <= 100.0
