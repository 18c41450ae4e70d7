"""The xarray API gives the same numbers as the GeoTIFFs of `snowmap run`."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import rasterio
import rioxarray
from engine_scene import make_scene, scenario_toml

import snowmap.api
from snowmap.engine.run import run_scenario
from snowmap.errors import UserError
from snowmap.scenario import load_scenario
from snowmap.vehicles import load_vehicle


def open_da(path):
    return rioxarray.open_rasterio(path, masked=True).squeeze("band", drop=True)


@pytest.mark.slow
def test_api_equals_the_geotiffs_bit_for_bit(tmp_path):
    paths = make_scene(tmp_path, height=60, width=70)
    run_scenario(load_scenario(scenario_toml(tmp_path, paths)), progress=False,
                 echo=lambda *_: None)
    ds = snowmap.api.mobility(open_da(paths["depth"]), "hemtt", density=open_da(paths["density"]),
                              dem=open_da(paths["dem"]))
    assert ds.attrs["vehicle"] == "hemtt"
    names = [p.stem for p in (tmp_path / "out").glob("*.tif")]
    assert sorted(names) == sorted(ds.data_vars)
    for name in names:
        with rasterio.open(tmp_path / "out" / f"{name}.tif") as f:
            assert np.array_equal(f.read(1), ds[name].values, equal_nan=True), name
    assert ds["speed_chains"].attrs["units"] == "km/h"
    # CF flags: a bitmask's masks and their names, as the GeoTIFF's BITS tag has them.
    with rasterio.open(tmp_path / "out" / "out_of_range.tif") as f:
        bits = json.loads(f.tags(1)["BITS"])
    attrs = ds["out_of_range"].attrs
    assert [str(m) for m in attrs["flag_masks"]] == list(bits)
    assert attrs["flag_meanings"].split() == list(bits.values())
    assert ds["nogo_chains"].attrs["flag_meanings"] == "GO NOGO"


@pytest.mark.slow
def test_api_maps_a_rover_like_snowmap_run(tmp_path):
    paths = make_scene(tmp_path, height=30, width=40)
    run_scenario(load_scenario(scenario_toml(tmp_path, paths, vehicle="frostyboy", chains=None,
                                             extra='snow = "well-bonded"')),
                 progress=False, echo=lambda *_: None)
    ds = snowmap.api.mobility(open_da(paths["depth"]), "frostyboy", snow="well-bonded",
                              density=open_da(paths["density"]), dem=open_da(paths["dem"]))
    names = [p.stem for p in (tmp_path / "out").glob("*.tif")]
    assert sorted(names) == sorted(ds.data_vars) and "tow_margin" in names
    assert "surface" not in ds.attrs and "substrate" not in ds.attrs
    assert ds.attrs["model"] == "rigid-wheel (well-bonded snow)"
    for name in names:
        with rasterio.open(tmp_path / "out" / f"{name}.tif") as f:
            assert np.array_equal(f.read(1), ds[name].values, equal_nan=True), name


def test_api_products_carry_their_nodata_to_a_geotiff(tmp_path):
    paths = make_scene(tmp_path, height=20, width=20)
    hemtt = Path(__file__).resolve().parents[1] / "configs" / "vehicles" / "hemtt.toml"  # a Path
    ds = snowmap.api.mobility(open_da(paths["depth"]), hemtt, density=open_da(paths["density"]))
    ds["speed_chains"].rio.to_raster(tmp_path / "speed.tif")
    ds["nogo_chains"].rio.to_raster(tmp_path / "nogo.tif")
    with rasterio.open(tmp_path / "speed.tif") as f:
        assert np.isnan(f.nodata)
    with rasterio.open(tmp_path / "nogo.tif") as f:
        assert f.nodata == 255


def test_api_refuses_arrays_off_the_depth_grid(tmp_path):
    paths = make_scene(tmp_path, height=20, width=20)
    depth = open_da(paths["depth"])
    with pytest.raises(UserError, match="density: not on the depth grid"):
        snowmap.api.mobility(depth, "hemtt", density=open_da(paths["density"])[:10])


@pytest.mark.parametrize("field", ["width_m", "ground_clearance_m", "weight_n"])
def test_api_refuses_a_hand_built_vehicle_that_would_divide_by_zero(tmp_path, field):
    # The NRMM physics maps a zero divisor as inf or NaN (error_model='numpy'), so the zero
    # the vehicle loader refuses must be refused here too.
    paths = make_scene(tmp_path, height=20, width=20)
    hemtt = load_vehicle("hemtt")
    broken = dataclasses.replace(hemtt, params=hemtt.params._replace(**{field: 0.0}))
    with pytest.raises(UserError, match=f"vehicle 'hemtt': {field} must be positive, got 0.0"):
        snowmap.api.mobility(open_da(paths["depth"]), broken, density=open_da(paths["density"]))


def test_dask_backed_arrays_give_a_lazy_dataset_with_the_same_bits(tmp_path):
    # Chunks of 32 rows/cols on a 60 x 70 grid: the DEM halo crosses chunk borders.
    paths = make_scene(tmp_path, height=60, width=70)
    run_scenario(load_scenario(scenario_toml(tmp_path, paths)), progress=False,
                 echo=lambda *_: None)

    def lazy(path):
        return rioxarray.open_rasterio(path, masked=True, chunks=32).squeeze("band", drop=True)

    ds = snowmap.api.mobility(lazy(paths["depth"]), "hemtt", density=lazy(paths["density"]),
                              dem=lazy(paths["dem"]))
    assert ds["speed_chains"].chunks is not None  # lazy until computed
    for name in ds.data_vars:
        with rasterio.open(tmp_path / "out" / f"{name}.tif") as f:
            assert np.array_equal(f.read(1), ds[name].values, equal_nan=True), name


def test_api_refuses_a_depth_in_cm_declared_as_metres(tmp_path):
    # The CLI's unit rule: a 90th percentile over 20 m is a depth in cm or mm.
    paths = make_scene(tmp_path, height=30, width=30)
    depth_cm = open_da(paths["depth"]) * 100.0
    with pytest.raises(UserError, match="depth raster 'depth \\(array\\)': values look like cm"):
        snowmap.api.mobility(depth_cm, "hemtt", density=open_da(paths["density"]))
    ds = snowmap.api.mobility(depth_cm, "hemtt", density=open_da(paths["density"]),
                              depth_unit="cm", products=["speed"])
    assert sorted(ds.data_vars) == ["speed_chains", "speed_nochains"]


def test_api_summary_equals_the_run_summary(tmp_path):
    paths = make_scene(tmp_path, height=40, width=50)
    doc = run_scenario(load_scenario(scenario_toml(tmp_path, paths)), progress=False,
                       echo=lambda *_: None)
    ds = snowmap.api.mobility(open_da(paths["depth"]), "hemtt", density=open_da(paths["density"]),
                              dem=open_da(paths["dem"]))
    summary = snowmap.api.summary(ds)
    assert summary["scenarios"] == doc["scenarios"]
    assert summary["comparison"] == doc["comparison"]
