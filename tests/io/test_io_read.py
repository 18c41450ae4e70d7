"""SceneReader: error messages, units, nodata, SWE -> density and resampling onto the depth grid."""

import logging
import math

import numpy as np
import pytest
from rasterio.transform import from_origin

import snowmap.io.read as read_module
from snowmap.errors import UserError
from snowmap.io.prepare import CLASS_ABSENT
from snowmap.io.read import InputError, SceneReader

SHAPE = (30, 40)
DEPTH_TRANSFORM = from_origin(500_000.0, 6_650_000.0, 10.0, 10.0)  # conftest's UTM grid


def full(value, shape=SHAPE):
    return np.full(shape, value, dtype=np.float64)


def with_share(value, share, rest, shape=SHAPE):
    """An array holding ``value`` in the first ``share`` of its pixels and ``rest`` elsewhere."""
    array = full(rest, shape)
    array.flat[: round(share * array.size)] = value
    return array


def with_values(*values, shape=SHAPE):
    """An array holding the given values in its first pixels and the last one elsewhere."""
    array = full(values[-1], shape)
    array.flat[: len(values)] = values
    return array


# (case id, builder(raster, tmp_path) -> (SceneReader kwargs, expected message)).
# Every message is one line that names the role and the file.
ERROR_CASES = [
    ("missing depth", lambda r, t: (
        dict(depth=str(t / "nope.tif")),
        f"depth raster '{t / 'nope.tif'}': file not found")),
    ("density not a raster", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), density=_text(t / "rho.tif")),
        f"density raster '{t / 'rho.tif'}': not a raster GDAL can read")),
    ("dem without CRS", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), dem=r("dem.tif", full(100.0), crs=None)),
        f"dem raster '{t / 'dem.tif'}': has no coordinate reference system (CRS)")),
    ("swe off the depth grid", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)),
             swe=r("swe.tif", full(100.0), transform=from_origin(600_000, 6_650_000, 10, 10))),
        f"swe raster '{t / 'swe.tif'}': does not overlap the depth raster '{t / 'd.tif'}'")),
    ("surface all nodata", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), surface=r("s.tif", full(255), nodata=255, dtype="uint8")),
        f"surface raster '{t / 's.tif'}': has no valid pixel (all nodata)")),
    ("depth all NaN", lambda r, t: (
        dict(depth=r("d.tif", full(np.nan))),
        f"depth raster '{t / 'd.tif'}': has no valid pixel (all nodata)")),
    ("depth m given cm", lambda r, t: (
        dict(depth=r("d.tif", with_values(10.0, 45.0)), depth_unit="m"),
        f"depth raster '{t / 'd.tif'}': values look like cm or mm, not the declared m "
        "(90th percentile 45 > 20); declare the depth unit cm or mm")),
    ("shallow depth m given cm", lambda r, t: (
        # Like the bundled lidar in cm: median 6 cm, but a sixth of it drifts metres deep.
        dict(depth=r("d.tif", with_share(372.0, 0.15, 6.0)), depth_unit="m"),
        f"depth raster '{t / 'd.tif'}': values look like cm or mm, not the declared m "
        "(90th percentile 372 > 20); declare the depth unit cm or mm")),
    ("depth cm given m", lambda r, t: (
        dict(depth=r("d.tif", with_values(0.8, 0.45)), depth_unit="cm"),
        f"depth raster '{t / 'd.tif'}': values look like m, not the declared cm "
        "(largest 0.8 < 5); declare the depth unit m")),
    ("depth mm given m", lambda r, t: (
        dict(depth=r("d.tif", full(0.45)), depth_unit="mm"),
        f"depth raster '{t / 'd.tif'}': values look like m, not the declared mm "
        "(largest 0.45 < 50); declare the depth unit m")),
    ("deep snow in m declared cm", lambda r, t: (
        # The Lakes Basin snowpack in m (up to 2.3) read as cm would be 1-2 cm of snow.
        dict(depth=r("d.tif", with_values(2.3, 1.44)), depth_unit="cm"),
        f"depth raster '{t / 'd.tif'}': values look like m, not the declared cm "
        "(largest 2.3 < 5); declare the depth unit m")),
    ("density kg/m3 given g/cm3", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), density=r("rho.tif", with_values(0.45, 0.3))),
        f"density raster '{t / 'rho.tif'}': values look like g/cm3, not the declared kg/m3 "
        "(largest 0.45 <= 1); declare the density unit g/cm3")),
    ("density g/cm3 given kg/m3", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), density=r("rho.tif", full(300.0)), density_unit="g/cm3"),
        f"density raster '{t / 'rho.tif'}': values look like kg/m3, not the declared g/cm3 "
        "(median 300 > 5); declare the density unit kg/m3")),
    ("density above ice everywhere", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), density=r("rho.tif", with_values(1200.0, 1000.0))),
        f"density raster '{t / 'rho.tif'}': no value inside (0, 917] kg/m3, the range of snow "
        "(values span 1000 to 1200 kg/m3)")),
    ("swe m given mm", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), swe=r("swe.tif", full(250.0)), swe_unit="m"),
        f"swe raster '{t / 'swe.tif'}': values look like mm or kg/m2, not the declared m "
        "(median 250 > 10); declare the swe unit mm")),
    ("swe kg/m2 given m", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), swe=r("swe.tif", full(0.25)), swe_unit="kg/m2"),
        f"swe raster '{t / 'swe.tif'}': values look like m, not the declared kg/m2 "
        "(largest 0.25 < 1); declare the swe unit m")),
    ("unknown surface code", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), surface=r("s.tif", with_values(7, 1), dtype="uint8")),
        f"surface raster '{t / 's.tif'}': value 7 is not a surface code "
        "(0 undisturbed, 1 disturbed, 2 ice)")),
    ("density and swe", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), density=r("rho.tif", full(300.0)),
             swe=r("swe.tif", full(100.0))),
        "give at most one density source: a density raster, a SWE raster or a Sturm snow class")),
    ("unknown depth unit", lambda r, t: (
        dict(depth=r("d.tif", full(0.5)), depth_unit="ft"),
        "unknown depth unit 'ft' (use m, cm, mm)")),
]


def _text(path):
    path.write_text("depth,density\n0.5,300\n")
    return str(path)


@pytest.mark.parametrize("build", [c[1] for c in ERROR_CASES], ids=[c[0] for c in ERROR_CASES])
def test_error_messages(build, raster, tmp_path):
    kwargs, expected = build(raster, tmp_path)
    with pytest.raises(UserError) as info:
        SceneReader(**kwargs)
    assert str(info.value) == expected


def test_file_errors_are_input_errors(tmp_path):
    with pytest.raises(InputError):
        SceneReader(tmp_path / "missing.tif")


def test_units_convert_to_si(raster):
    # 50 cm -> 0.5 m; 0.3 g/cm3 -> 300 kg/m3.
    depth = raster("d.tif", full(50.0))
    rho = raster("rho.tif", full(0.3))
    with SceneReader(depth, density=rho, depth_unit="cm", density_unit="g/cm3") as scene:
        block = scene.read(next(scene.windows()))
    np.testing.assert_allclose(block["depth_m"], 0.5)
    np.testing.assert_allclose(block["density_kg_m3"], 300.0)


def test_swe_gives_density_and_depth_zero_gives_nan(raster):
    # 100 mm SWE over 0.5 m of snow: 100 kg/m2 / 0.5 m = 200 kg/m3; the same as 0.1 m SWE.
    depth = with_values(0.0, -9999.0, 0.5)
    depth_path = raster("d.tif", depth, nodata=-9999.0)
    for unit, value in (("mm", 100.0), ("kg/m2", 100.0), ("m", 0.1)):
        swe = raster(f"swe_{value}.tif", full(value))
        with SceneReader(depth_path, swe=swe, swe_unit=unit) as scene:
            block = scene.read(next(scene.windows()))
        assert block["depth_m"][0, 0] == 0.0        # snow-free, not nodata
        assert np.isnan(block["density_kg_m3"][0, 0])
        assert np.isnan(block["depth_m"][0, 1]) and np.isnan(block["density_kg_m3"][0, 1])
        np.testing.assert_allclose(block["density_kg_m3"].flat[2:], 200.0)


def test_nodata_value_nan_and_impossible_values(raster):
    depth = raster("d.tif", with_values(-9999.0, np.nan, -0.2, 0.5), nodata=-9999.0)
    rho = raster("rho.tif", with_values(0.0, 1500.0, -1.0, 300.0), nodata=0.0)
    with SceneReader(depth, density=rho) as scene:
        block = scene.read(next(scene.windows()))
    d, r = block["depth_m"].flat, block["density_kg_m3"].flat
    assert np.isnan(d[0]) and np.isnan(d[1])       # nodata value, NaN
    assert d[2] == -0.2 and r[1] == 1500.0 and r[2] == -1.0  # passed on for the kernel
    assert np.isnan(r[0])
    assert "surface" in block and (block["surface"] == CLASS_ABSENT).all()
    assert block["surface"].dtype == np.int8


def test_no_density_input_gives_no_density_key(raster):
    with SceneReader(raster("d.tif", full(0.5))) as scene:
        assert "density_kg_m3" not in scene.read(next(scene.windows()))


def test_a_reader_takes_at_most_one_density_source(raster):
    depth = raster("d.tif", full(0.5))
    with pytest.raises(UserError, match="at most one density source"):
        SceneReader(depth, density=depth, sturm=(0, 60))


def test_sturm_density_comes_from_the_depth(raster):
    from snowmap.physics.snow import SNOW_CLASSES, bulk_density_sturm2010

    with SceneReader(raster("d.tif", full(0.5)), sturm=(SNOW_CLASSES["maritime"], 60)) as scene:
        rho = scene.read(next(scene.windows()))["density_kg_m3"]
    assert (rho == bulk_density_sturm2010(0.5, 60, SNOW_CLASSES["maritime"])).all()


def test_windows_tile_the_grid(raster):
    with SceneReader(raster("d.tif", full(0.5, (130, 70)))) as scene:
        windows = list(scene.windows(block=64))
    assert [(w.row_off, w.col_off, w.height, w.width) for w in windows] == [
        (0, 0, 64, 64), (0, 64, 64, 6), (64, 0, 64, 64), (64, 64, 64, 6),
        (128, 0, 2, 64), (128, 64, 2, 6)]


def test_windows_come_in_z_order():
    # 4 x 3 blocks: each aligned 2 x 2 group one after the other, the cut groups too.
    windows = read_module.grid_windows(256, 192, 64)
    assert [(w.row_off // 64, w.col_off // 64) for w in windows] == [
        (0, 0), (0, 1), (1, 0), (1, 1), (0, 2), (0, 3), (1, 2), (1, 3),
        (2, 0), (2, 1), (2, 2), (2, 3)]


def test_other_grid_is_resampled_bilinear_and_logged(raster, caplog):
    # Density on a 20 m grid shifted by 5 m, linear in x: rho = 200 + 0.01 kg/m3 per m east.
    # Bilinear interpolation reproduces a linear field exactly at the 10 m pixel centres.
    coarse = from_origin(499_995.0, 6_650_005.0, 20.0, 20.0)
    rows, cols = np.indices((17, 22))
    rho = 200.0 + 0.01 * (coarse @ (cols + 0.5, rows + 0.5))[0] - 0.01 * 499_995.0
    depth = raster("d.tif", full(0.5))
    rho_path = raster("rho.tif", rho, transform=coarse)
    with caplog.at_level(logging.INFO, logger="snowmap"):
        with SceneReader(depth, density=rho_path) as scene:
            block = scene.read(next(scene.windows()))
    x_centre = (DEPTH_TRANSFORM @ (np.arange(SHAPE[1]) + 0.5, np.zeros(SHAPE[1])))[0]
    expected = 200.0 + 0.01 * (x_centre - 499_995.0)
    np.testing.assert_allclose(block["density_kg_m3"][1:-1, 1:-1],
                               np.broadcast_to(expected[1:-1], (28, 38)), rtol=1e-9)
    assert [m for m in caplog.messages if " resampled (" in m] == [
        f"density raster '{rho_path}' resampled (bilinear) from EPSG:32633, 20 x 20 pixels, "
        "22 x 17 onto the depth grid EPSG:32633, 10 x 10 pixels, 40 x 30"]


def test_same_grid_is_read_directly_without_log(raster, caplog):
    depth = raster("d.tif", full(0.5))
    with caplog.at_level(logging.INFO, logger="snowmap"):
        SceneReader(depth, density=raster("rho.tif", full(300.0))).close()
    assert not [m for m in caplog.messages if " resampled (" in m]


def test_class_raster_is_resampled_nearest_with_absent_outside(raster):
    # Surface codes on a 5 m grid covering only the western half of the depth grid.
    fine = from_origin(500_000.0, 6_650_000.0, 5.0, 5.0)
    codes = np.zeros((60, 40), dtype=np.uint8)
    codes[:, 20:] = 2
    depth = raster("d.tif", full(0.5))
    with SceneReader(depth, surface=raster("s.tif", codes, transform=fine)) as scene:
        surface = scene.read(next(scene.windows()))["surface"]
    assert (surface[:, :10] == 0).all() and (surface[:, 10:20] == 2).all()
    assert (surface[:, 20:] == CLASS_ABSENT).all()


def test_geographic_input_onto_projected_depth_grid(raster, caplog):
    # A constant 300 kg/m3 density on a lat/lon grid around the UTM depth grid (60 N, 15 E).
    geo = from_origin(14.98, 60.03, 0.001, 0.001)
    depth = raster("d.tif", full(0.5))
    rho_path = raster("rho.tif", full(300.0, (100, 100)), crs="EPSG:4326", transform=geo)
    with caplog.at_level(logging.INFO, logger="snowmap"):
        with SceneReader(depth, density=rho_path) as scene:
            block = scene.read(next(scene.windows()))
    np.testing.assert_allclose(block["density_kg_m3"], 300.0)
    assert [m for m in caplog.messages if " resampled (" in m][0].startswith(
        f"density raster '{rho_path}' resampled (bilinear) from "
        "EPSG:4326, 0.001 x 0.001 pixels, 100 x 100 onto")


def test_sparse_raster_is_not_taken_for_all_nodata(raster):
    # 2100 x 2100 in 256 px tiles (9 x 9 tiles, no overviews): the checks sample 4 x 4
    # tiles, which skips tile row and column 4 where the only valid pixel is; the reader
    # must then look at every tile before calling the file empty.
    depth = np.full((2100, 2100), -9999.0, dtype=np.float32)
    depth[1027, 1027] = 0.5
    path = raster("d.tif", depth, nodata=-9999.0, tiled=True, blockxsize=256, blockysize=256)
    with SceneReader(path) as scene:
        assert scene.grid.width == 2100
    depth[1027, 1027] = -9999.0
    path = raster("empty.tif", depth, nodata=-9999.0, tiled=True, blockxsize=256, blockysize=256)
    with pytest.raises(InputError, match="has no valid pixel"):
        SceneReader(path)


def test_a_depth_in_m_with_a_few_tree_artefacts_is_accepted(raster):
    # Lidar snow depth (snow-on minus snow-off) keeps some canopy: 5 % of the pixels at 35 m.
    SceneReader(raster("d.tif", with_share(35.0, 0.05, 0.8))).close()


def test_large_file_is_checked_on_a_sample(raster, monkeypatch):
    # 2100 x 2100 in cm, 45 everywhere: whether read through overviews or sampled tiles,
    # a declared m still trips the 90th percentile > 20 rule.
    reads = []
    path = raster("d.tif", np.full((2100, 2100), 45.0, dtype=np.float32), tiled=True,
                  blockxsize=256, blockysize=256)
    real_valid = read_module._valid
    monkeypatch.setattr(read_module, "_valid", lambda m: reads.append(m.size) or real_valid(m))
    with pytest.raises(InputError, match="90th percentile 45 > 20"):
        SceneReader(path)
    # Whole tiles that decode SAMPLE_SIDE^2 = 1 Mpx (issue 22: a bound on pixels decoded,
    # not tiles; it read 8 x 8 of the 9 x 9 tiles before): 4 x 4 tiles (rows/columns 1, 3,
    # 5, 7), 1,048,576 values, not the 4.4 Mpx of the file.
    assert sum(reads) == 4 * 4 * 256 * 256


def with_unit(path, unit):
    """Give band 1 of ``path`` the GDAL unit type ``unit``."""
    import rasterio

    with rasterio.open(path, "r+") as ds:
        ds.set_band_unit(1, unit)
    return path


@pytest.mark.parametrize("role, unit, declared, advice", [
    ("density", "kg m-3", "g/cm3", "declare the density unit kg/m3"),
    ("density", "g cm^-3", "kg/m3", "declare the density unit g/cm3"),
    ("depth", "centimetres", "m", "declare the depth unit cm"),
    ("depth", "ft", "m", "snowmap reads depth in m, cm, mm: convert the raster"),
    ("swe", "m", "mm", "declare the swe unit m"),
    ("dem", "feet", None, "elevations must be in metres"),
])
def test_band_unit_that_contradicts_the_declared_unit_is_refused(raster, role, unit, declared,
                                                                  advice):
    # Values plausible in both units, so only the band unit can tell.
    values = {"density": 0.3 if declared == "g/cm3" else 300.0, "depth": 0.5, "swe": 150.0,
              "dem": 2000.0}[role]
    path = with_unit(raster(f"{role}.tif", full(values)), unit)
    kwargs = {"depth": raster("d.tif", full(0.5))} if role != "depth" else {}
    kwargs[role] = path
    if declared is not None:
        kwargs[f"{role}_unit"] = declared
    with pytest.raises(InputError) as info:
        SceneReader(**kwargs)
    assert str(info.value) == (f"{role} raster '{path}': its band unit is '{unit}', not the "
                               f"declared {declared or 'm'}; {advice}")


def test_band_units_that_agree_or_are_unknown_are_accepted(raster, caplog):
    depth = with_unit(raster("d.tif", full(50.0)), "cm")
    swe = with_unit(raster("swe.tif", full(100.0)), "kg m-2")  # = mm of water
    dem = with_unit(raster("dem.tif", full(2000.0)), "m a.s.l. (EGM96)")
    with caplog.at_level(logging.INFO, logger="snowmap"):
        SceneReader(depth, swe=swe, dem=dem, depth_unit="cm", swe_unit="mm").close()
    assert any("band unit 'm a.s.l. (EGM96)' is not one snowmap knows" in m
               for m in caplog.messages)


def test_sources_of_density_and_slope_are_logged(raster, caplog):
    depth = raster("d.tif", full(0.5))
    with caplog.at_level(logging.INFO, logger="snowmap"):
        SceneReader(depth, density=raster("rho.tif", full(300.0))).close()
        SceneReader(depth, swe=raster("swe.tif", full(150.0)),
                    dem=raster("dem.tif", full(2000.0))).close()
    messages = "\n".join(caplog.messages)
    assert "density from the density raster" in messages
    assert "slope: level everywhere (no DEM given)" in messages
    assert "density = SWE / depth" in messages and "slope: steepest ascent from the DEM" in messages


@pytest.mark.parametrize("n_rows, n_cols, block", [(8, 8, 512), (9, 9, 256), (64, 64, 128),
                                                   (1, 1, 8192), (40, 3, 1024)])
def test_sample_decodes_a_bounded_number_of_pixels(n_rows, n_cols, block):
    # Issue 22: without overviews the sample is bounded by the pixels it decodes (a block
    # at least), not by a number of blocks; the blocks are inside the file, spread over it.
    rows, cols = read_module._sample_blocks(n_rows, n_cols, block * block)
    decoded = len(rows) * len(cols) * block * block
    assert decoded <= max(read_module.SAMPLE_SIDE ** 2, block * block)
    assert decoded > read_module.SAMPLE_SIDE ** 2 / 4 or len(rows) * len(cols) == n_rows * n_cols \
        or block * block > read_module.SAMPLE_SIDE ** 2
    assert rows == sorted(set(rows)) and cols == sorted(set(cols))
    assert 0 <= rows[0] and rows[-1] < n_rows and 0 <= cols[0] and cols[-1] < n_cols


# (dtype, nodata): the nodata values the read path compares itself (a float band; a whole
# number on an integer band of at most 32 bits) and those it leaves to GDAL's mask (a
# fractional nodata on an integer band, which GDAL rounds; a 64-bit integer).
NODATA_CASES = [("float32", -9999.9), ("float32", np.nan), ("float64", 1e300),
                ("uint8", 255), ("int16", -9999), ("uint16", 65535), ("int32", -2**31),
                ("uint8", 0.5), ("int16", 1.5), ("int64", -2**63 + 1)]


@pytest.mark.parametrize("dtype,nodata", NODATA_CASES)
def test_a_window_read_masks_what_gdals_nodata_mask_masks(raster, dtype, nodata):
    import rasterio
    from rasterio.windows import Window

    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    values = np.arange(SHAPE[0] * SHAPE[1], dtype=np.float64).reshape(SHAPE) % 7
    if info is not None:
        values[::3, ::2] = info.min if info.min < 0 else 0
        values[1::4] = info.max
    cast = np.float32(nodata) if dtype == "float32" else nodata
    values.flat[::5] = cast if not (info is not None and not float(nodata).is_integer()) \
        else math.floor(nodata)
    path = raster("n.tif", values.astype(dtype), nodata=nodata, dtype=dtype)
    window = Window(3, 2, 25, 20)
    with rasterio.open(path) as ds:
        expected = np.ma.filled(ds.read(1, window=window, masked=True).astype(np.float64), np.nan)
        got = read_module._read_window(read_module._Input("depth", path, ds, ds, 1.0), window)
    np.testing.assert_array_equal(got, expected)
