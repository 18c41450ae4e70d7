"""OutputSet: COG round trip, styles, atomic commit (exceptions and SIGKILL), refusals.

The fault tests of the writer and its commit are in test_io_write_faults.py.
"""

import dataclasses
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import rasterio
import rasterio.shutil
from rasterio.crs import CRS
from rasterio.transform import from_origin
from rasterio.windows import Window
from rio_cogeo.cogeo import cog_validate

from snowmap.errors import UserError
from snowmap.io import write as write_module
from snowmap.io.read import Grid
from snowmap.io.write import OutputSet, ProductSpec, write_json_atomic

REPO = Path(__file__).resolve().parents[2]
GRID = Grid(CRS.from_epsg(32633), from_origin(500_000.0, 6_650_000.0, 10.0, 10.0), 1100, 900)
GO, NOGO = (26, 150, 65, 255), (215, 25, 28, 255)
SPECS = {
    "speed": ProductSpec("float32", math.nan, "speed with chains", "km/h", ramp="speed"),
    "sinkage": ProductSpec("float32", -9999.0, "sinkage", "m"),
    "nogo": ProductSpec("uint8", 255, "GO/NOGO", "class", categories={0: "go", 1: "NOGO"},
                        colors={0: GO, 1: NOGO}),
    "reason": ProductSpec("uint8", 255, "why NOGO", "class",
                          categories={0: "go", 1: "traction", 2: "belly", 3: "invalid_input"}),
}
TAGS = {"vehicle": "m113", "scenario": "test", "model": "updated", "snowmap_version": "0.1.0",
        "created": "2024-01-01T00:00:00Z"}


def windows(grid, block=512):
    for row in range(0, grid.height, block):
        for col in range(0, grid.width, block):
            yield Window(col, row, min(block, grid.width - col), min(block, grid.height - row))


def checkerboard(window):
    rows, cols = np.indices((window.height, window.width))
    return ((rows + window.row_off + cols + window.col_off) % 2).astype(np.uint8)


def write_set(out_dir, speed=40.0, overwrite=False, specs=SPECS):
    """A full set: speed constant except one NaN pixel, sinkage and nogo checkerboards."""
    with OutputSet(out_dir, GRID, specs, TAGS, overwrite=overwrite) as out:
        for w in windows(GRID):
            board = checkerboard(w)
            values = np.full((w.height, w.width), speed)
            if w.row_off == 0 and w.col_off == 0:
                values[0, 0] = np.nan
            out.write("speed", w, values)
            out.write("sinkage", w, np.where(board == 1, np.nan, board.astype(float)))
            out.write("nogo", w, board)
            out.write("reason", w, 3 * board)


def assert_same_pixels(folder, reference):
    """Every product of ``folder`` has the pixels of ``reference``'s, full resolution and
    an overview level."""
    for name in SPECS:
        with rasterio.open(folder / f"{name}.tif") as ds, \
                rasterio.open(reference / f"{name}.tif") as ref:
            assert ds.read(1).tobytes() == ref.read(1).tobytes()
            assert ds.read(1, out_shape=(450, 550)).tobytes() == \
                ref.read(1, out_shape=(450, 550)).tobytes()


def digest(folder):
    """Hash of every file a user sees in the folder (through the set's links)."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).iterdir()) if p.is_file() and not p.name.startswith(".")}


def visible(folder):
    """The names a user sees in the folder (the set's own hidden entries left out)."""
    return sorted(p for p in os.listdir(folder) if not p.startswith(".snowmap"))


def leftovers(folder):
    """Hidden entries other than the lock, the current-set link and the current set."""
    current = os.readlink(Path(folder) / ".snowmap-current") \
        if os.path.islink(Path(folder) / ".snowmap-current") else None
    return sorted(p for p in os.listdir(folder) if p.startswith(".snowmap")
                  and p not in (".snowmap.lock", ".snowmap-current", current))


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("set")
    write_set(out_dir)
    return out_dir


def test_files_of_the_set(written):
    assert leftovers(written) == []
    assert visible(written) == [
        "nogo.qml", "nogo.tif", "nogo.tif.aux.xml",
        "reason.qml", "reason.tif", "reason.tif.aux.xml",
        "sinkage.qml", "sinkage.tif", "speed.qml", "speed.tif"]


def test_round_trip_of_grid_data_and_metadata(written):
    with rasterio.open(written / "speed.tif") as ds:
        assert ds.crs == GRID.crs and ds.transform == GRID.transform
        assert (ds.width, ds.height, ds.dtypes[0]) == (1100, 900, "float32")
        assert math.isnan(ds.nodata)
        assert ds.descriptions == ("speed with chains",) and ds.units == ("km/h",)
        assert ds.tags() == {**TAGS, "product": "speed", "AREA_OR_POINT": "Area"}
        speed = ds.read(1, masked=True)
    assert speed.mask.sum() == 1 and speed.mask[0, 0] and (speed.compressed() == 40.0).all()
    with rasterio.open(written / "sinkage.tif") as ds:
        assert ds.nodata == -9999.0
        sinkage = ds.read(1)
    board = checkerboard(Window(0, 0, 1100, 900))
    np.testing.assert_array_equal(sinkage, np.where(board == 1, -9999.0, 0.0))  # NaN -> nodata
    with rasterio.open(written / "nogo.tif") as ds:
        assert ds.nodata == 255 and ds.units == ("class",)
        assert ds.colormap(1)[0] == GO and ds.colormap(1)[1] == NOGO
        assert json.loads(ds.tags(1)["CATEGORIES"]) == {"0": "go", "1": "NOGO"}
        np.testing.assert_array_equal(ds.read(1), board)


def test_category_names_are_read_by_gdal(written, tmp_path):
    # GDAL keeps category names in the .aux.xml sidecar; a VRT copy shows what GDAL reads.
    rasterio.shutil.copy(written / "nogo.tif", tmp_path / "nogo.vrt", driver="VRT")
    names = ET.parse(tmp_path / "nogo.vrt").getroot().find("VRTRasterBand/CategoryNames")
    assert [c.text for c in names] == ["go", "NOGO"]


@pytest.mark.parametrize("name", list(SPECS))
def test_outputs_are_valid_cogs(written, name):
    path = written / f"{name}.tif"
    valid, errors, warnings = cog_validate(path, quiet=True)
    assert valid and errors == [] and warnings == []
    with rasterio.open(path) as ds:
        assert ds.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        assert ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "ZSTD"
        assert ds.tags(ns="IMAGE_STRUCTURE").get("PREDICTOR") == (
            "3" if ds.dtypes[0] == "float32" else None)  # floating point; none on codes
        assert ds.block_shapes == [(512, 512)]
        assert ds.overviews(1) == [2, 4]


@pytest.mark.parametrize("compress, predictor", [("deflate", "3"), ("lzw", "3"), ("none", None)])
def test_other_compressions_keep_the_pixels(tmp_path, written, compress, predictor):
    specs = {"speed": SPECS["speed"]}
    with OutputSet(tmp_path, GRID, specs, TAGS, compress=compress) as out:
        for w in windows(GRID):
            values = np.full((w.height, w.width), 40.0)
            if w.row_off == 0 and w.col_off == 0:
                values[0, 0] = np.nan
            out.write("speed", w, values)
    assert cog_validate(tmp_path / "speed.tif", quiet=True)[0]
    with rasterio.open(tmp_path / "speed.tif") as ds, rasterio.open(written / "speed.tif") as zstd:
        structure = ds.tags(ns="IMAGE_STRUCTURE")
        assert structure.get("COMPRESSION", "NONE") == compress.upper()
        assert structure.get("PREDICTOR") == predictor
        assert ds.read(1).tobytes() == zstd.read(1).tobytes()
        assert ds.read(1, out_shape=(450, 550)).tobytes() == zstd.read(1, out_shape=(450, 550)).tobytes()
    with pytest.raises(ValueError, match="unknown compression 'jpeg'"):
        OutputSet(tmp_path / "x", GRID, specs, TAGS, compress="jpeg")


def test_a_large_set_is_staged_compressed_with_the_same_result(tmp_path, written, monkeypatch):
    monkeypatch.setattr(write_module, "STAGING_RAW_MAX", 0)
    opened = []
    real_open = write_module.rasterio.open

    def spy(path, mode="r", **kw):
        if mode == "w" and str(path).endswith(".staged.tif"):
            opened.append(kw.get("compress"))
        return real_open(path, mode, **kw)

    monkeypatch.setattr(write_module.rasterio, "open", spy)
    write_set(tmp_path)
    monkeypatch.undo()
    assert opened == ["ZSTD"] * len(SPECS)
    assert_same_pixels(tmp_path, written)


def test_a_window_of_many_tiles_is_encoded_on_threads_to_the_same_files(tmp_path, written,
                                                                        monkeypatch):
    # The whole grid as one window, its tiles encoded on threads of their own (as for a
    # route's travel-time map): the same files as window by window.
    monkeypatch.setattr(write_module, "BIG_WINDOW_TILES", 1)
    threads = set()
    real_encode = write_module.encode_tile

    def spy(tile, compress):
        threads.add(threading.current_thread().name)
        return real_encode(tile, compress)

    monkeypatch.setattr(write_module, "encode_tile", spy)
    whole = Window(0, 0, GRID.width, GRID.height)
    with OutputSet(tmp_path, GRID, SPECS, TAGS) as out:
        values = np.full((GRID.height, GRID.width), 40.0)
        values[0, 0] = np.nan
        board = checkerboard(whole)
        out.write("speed", whole, values)
        out.write("sinkage", whole, np.where(board == 1, np.nan, board.astype(float)))
        out.write("nogo", whole, board)
        out.write("reason", whole, 3 * board)
    assert any(name.startswith("snowmap-encode") for name in threads)
    assert_same_pixels(tmp_path, written)


def test_in_z_order_at_most_one_overview_tile_a_level_waits_in_memory(tmp_path, monkeypatch):
    # 4096 x 1024 px in 512 px windows: three overview levels. Row by row, the first row
    # of windows leaves every tile of level 1 and 2 waiting (7 tiles); in the reader's Z
    # order each tile is finished by consecutive windows.
    from snowmap.io.read import grid_windows

    grid = Grid(GRID.crs, GRID.transform, 4096, 1024)
    spec = {"speed": SPECS["speed"]}
    waiting = []
    real_fill = write_module._TileStore.fill

    def spy(store, *args):
        completed = real_fill(store, *args)
        waiting.append(len(store._partial))
        return completed

    monkeypatch.setattr(write_module._TileStore, "fill", spy)
    # One writer thread, so that the windows are written in the order given (with more,
    # the windows being written at once may each hold a tile of a level too).
    monkeypatch.setattr(write_module, "WRITERS", 1)
    with OutputSet(tmp_path, grid, spec, TAGS) as out:
        for w in grid_windows(grid.width, grid.height, 512):
            out.write("speed", w, np.full((w.height, w.width), 10.0 + w.col_off / 512))
    assert 0 < max(waiting) <= 3
    with rasterio.open(tmp_path / "speed.tif") as ds:
        assert len(ds.overviews(1)) == 3
        assert np.array_equal(ds.read(1)[0, ::512], 10.0 + np.arange(8))


def test_overviews_are_nearest_for_classes_and_average_for_values(written):
    # Reason is a 0/3 checkerboard: NEAREST keeps codes 0 and 3 where AVERAGE would
    # invent 1 or 2. Sinkage is 0 or nodata: the average leaves nodata out and stays 0.
    with rasterio.open(written / "reason.tif", overview_level=0) as ds:
        assert set(np.unique(ds.read(1))) <= {0, 3}
    with rasterio.open(written / "sinkage.tif", overview_level=0) as ds:
        assert (ds.read(1) == 0.0).all()   # nodata pixels left out of the average


def test_average_overview_of_continuous_band(tmp_path):
    specs = {"drawbar": ProductSpec("float32", math.nan, "drawbar", "-", ramp="diverging")}
    with OutputSet(tmp_path, GRID, specs, TAGS) as out:
        for w in windows(GRID):
            out.write("drawbar", w, checkerboard(w).astype(np.float32))
    with rasterio.open(tmp_path / "drawbar.tif", overview_level=0) as ds:
        np.testing.assert_allclose(ds.read(1), 0.5)  # mean of 0 and 1 over 2x2 blocks


def test_bitmask_overviews_keep_masks_that_exist(tmp_path):
    # Masks 1 and 256 side by side: an average (128) would set a third range's bit.
    specs = {"out_of_range": ProductSpec("uint16", 65535, "ranges", "-", bitmask=True)}
    with OutputSet(tmp_path, GRID, specs, TAGS) as out:
        for w in windows(GRID):
            out.write("out_of_range", w,
                      np.where(checkerboard(w) == 1, 256, 1).astype(np.uint16))
    with rasterio.open(tmp_path / "out_of_range.tif", overview_level=0) as ds:
        assert set(np.unique(ds.read(1))) <= {1, 256}


def test_bitmask_names_its_flags_in_a_tag_and_its_style(tmp_path):
    bits = ((1, "depth"), (2, "density"), (4, "width"))
    specs = {"out_of_range": ProductSpec("uint16", 65535, "ranges", "-", bitmask=True,
                                         bits=bits)}
    with OutputSet(tmp_path, GRID, specs, TAGS) as out:
        for w in windows(GRID):
            out.write("out_of_range", w, np.full((w.height, w.width), 5, np.uint16))
    with rasterio.open(tmp_path / "out_of_range.tif") as ds:
        assert json.loads(ds.tags(1)["BITS"]) == {"1": "depth", "2": "density", "4": "width"}
    shader = ET.parse(tmp_path / "out_of_range.qml").getroot().find(
        "pipe/rasterrenderer/rastershader/colorrampshader")
    assert shader.get("colorRampType") == "DISCRETE"  # a class per highest flag, not a ramp
    # Class i holds 2^i .. 2^(i+1) - 1: value 5 (depth and width) falls in width's class.
    items = [(float(i.get("value")), i.get("label").split(" ")[0]) for i in shader.iter("item")]
    assert items == [(0.0, "0:"), (1.0, "depth"), (3.0, "density"), (7.0, "width")]
    with pytest.raises(ValueError, match="bitmask"):
        ProductSpec("uint16", 65535, "x", "-", bits=bits)
    with pytest.raises(ValueError, match="power of two"):
        ProductSpec("uint16", 65535, "x", "-", bitmask=True, bits=((3, "two bits"),))


def test_qgis_styles(written):
    palette = ET.parse(written / "nogo.qml").getroot().find("pipe/rasterrenderer")
    assert palette.get("type") == "paletted"
    entries = [(e.get("value"), e.get("color"), e.get("label"))
               for e in palette.find("colorPalette")]
    assert entries == [("0", "#1a9641", "go"), ("1", "#d7191c", "NOGO")]
    ramp = ET.parse(written / "speed.qml").getroot().find("pipe/rasterrenderer")
    assert ramp.get("type") == "singlebandpseudocolor"
    items = ramp.find("rastershader/colorrampshader").findall("item")
    assert (items[0].get("value"), items[0].get("color"), items[0].get("label")) == (
        "0.0", "#cc3311", "0 km/h (NOGO)")
    # A second stop at 0 starts the GO colours: no GO speed is painted red (or near it).
    assert (items[1].get("value"), items[1].get("color")) == ("0.0", "#c6dbef")
    assert (items[-1].get("value"), items[-1].get("color")) == ("40.0", "#08306b")  # max speed


def test_products_of_one_style_group_share_a_ramp(tmp_path):
    # speed without and with chains: the same colour must mean the same speed in both maps.
    slow = dataclasses.replace(SPECS["speed"], style_group="speed")
    specs = {"speed_a": slow, "speed_b": slow, "alone": SPECS["sinkage"]}
    with OutputSet(tmp_path, GRID, specs, TAGS) as out:
        for w in windows(GRID):
            shape = (w.height, w.width)
            out.write("speed_a", w, np.full(shape, 10.0))
            out.write("speed_b", w, np.full(shape, 30.0))
            out.write("alone", w, np.full(shape, 2.0))

    def top(name):
        ramp = ET.parse(tmp_path / f"{name}.qml").getroot().find("pipe/rasterrenderer")
        return ramp.find("rastershader/colorrampshader").findall("item")[-1].get("value")

    assert top("speed_a") == top("speed_b") == "30.0" and float(top("alone")) < 10.0  # own range


def test_exception_leaves_previous_set_intact(tmp_path):
    write_set(tmp_path, speed=40.0)
    before = digest(tmp_path)
    with pytest.raises(RuntimeError, match="kernel failed"):
        with OutputSet(tmp_path, GRID, SPECS, TAGS, overwrite=True) as out:
            out.write("speed", Window(0, 0, 512, 512), np.zeros((512, 512)))
            raise RuntimeError("kernel failed")
    assert digest(tmp_path) == before
    assert visible(tmp_path) == sorted(before) and leftovers(tmp_path) == []  # no staging left


def test_exception_while_the_rasters_are_finished_leaves_previous_set_intact(tmp_path):
    # rasters_written() finishes the COGs on background threads while the caller draws its
    # figures; a failure of the caller then waits for them and commits nothing.
    write_set(tmp_path, speed=40.0)
    before = digest(tmp_path)
    with pytest.raises(RuntimeError, match="figure failed"):
        with OutputSet(tmp_path, GRID, SPECS, TAGS, overwrite=True) as out:
            for w in windows(GRID):
                for name in SPECS:
                    out.write(name, w, checkerboard(w))
            out.rasters_written()
            with pytest.raises(RuntimeError, match="speed: written after rasters_written"):
                out.write("speed", Window(0, 0, 512, 512), np.zeros((512, 512)))
            raise RuntimeError("figure failed")
    assert digest(tmp_path) == before
    assert visible(tmp_path) == sorted(before) and leftovers(tmp_path) == []


def test_exception_on_first_run_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with OutputSet(tmp_path / "new" / "runs" / "out", GRID, SPECS, TAGS):
            raise RuntimeError("kernel failed")
    assert os.listdir(tmp_path) == []  # the folders it created are gone too


def test_missing_windows_are_an_error_and_commit_nothing(tmp_path):
    with pytest.raises(RuntimeError, match="product speed: 262144 of 990000 pixels written"):
        with OutputSet(tmp_path, GRID, {"speed": SPECS["speed"]}, TAGS) as out:
            out.write("speed", Window(0, 0, 512, 512), np.zeros((512, 512)))
    assert visible(tmp_path) == [] and leftovers(tmp_path) == []


def test_refuses_existing_file_before_any_work(tmp_path):
    (tmp_path / "nogo.qml").write_text("old")
    with pytest.raises(UserError) as info:
        OutputSet(tmp_path, GRID, SPECS, TAGS)
    path = tmp_path / "nogo.qml"
    assert str(info.value) == f"output file '{path}' exists; use --overwrite to replace it"
    assert os.listdir(tmp_path) == ["nogo.qml"]


def test_unwritable_folder_is_refused(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError) as info:
        OutputSet(tmp_path / "file" / "out", GRID, SPECS, TAGS)
    path = tmp_path / "file" / "out"
    assert str(info.value) == f"output folder '{path}' cannot be written (Not a directory)"


def test_stale_category_sidecar_is_removed(tmp_path):
    write_set(tmp_path)
    plain = dict(SPECS, nogo=ProductSpec("uint8", 255, "GO/NOGO", "class"))
    write_set(tmp_path, overwrite=True, specs=plain)
    assert not (tmp_path / "nogo.tif.aux.xml").exists()


def test_overwrite_deletes_the_products_an_earlier_set_left(tmp_path):
    # A run with fewer products (chains "none" after "both") must not leave the others behind.
    write_set(tmp_path)
    mine = tmp_path / "notes.tif"  # a user's raster in the folder: not a product, kept
    with rasterio.open(mine, "w", driver="GTiff", width=2, height=2, count=1, dtype="uint8") as ds:
        ds.write(np.zeros((1, 2, 2), np.uint8))
    specs = {"speed": SPECS["speed"]}
    with OutputSet(tmp_path, GRID, specs, TAGS, overwrite=True) as out:
        for w in windows(GRID):
            out.write("speed", w, np.full((w.height, w.width), 3.0))
    assert visible(tmp_path) == ["notes.tif", "speed.qml", "speed.tif"]
    assert leftovers(tmp_path) == []  # the previous set's folder is gone too


def test_a_stale_product_that_cannot_be_deleted_is_a_warning(tmp_path, monkeypatch, caplog):
    # The earlier set as plain files (a folder without symbolic links, or an older snowmap).
    monkeypatch.setattr(write_module, "_symlinks_work", lambda folder: False)
    write_set(tmp_path)
    monkeypatch.undo()
    real_unlink = Path.unlink

    def unlink(path, *args, **kwargs):
        if path.name == "nogo.tif":  # e.g. another user's file in a sticky folder
            raise PermissionError(13, "Permission denied")
        return real_unlink(path, *args, **kwargs)

    monkeypatch.setattr(Path, "unlink", unlink)
    with OutputSet(tmp_path, GRID, {"speed": SPECS["speed"]}, TAGS, overwrite=True) as out:
        for w in windows(GRID):
            out.write("speed", w, np.full((w.height, w.width), 3.0))
    assert "nogo.tif: an earlier run's product, not deleted (Permission denied)" in caplog.text
    assert {"speed.tif", "nogo.tif", "nogo.qml"} <= set(os.listdir(tmp_path))
    assert "sinkage.tif" not in os.listdir(tmp_path)


def test_json_is_committed_with_the_set(tmp_path):
    specs = {"speed": SPECS["speed"]}
    with OutputSet(tmp_path, GRID, specs, TAGS, json_files=("summary.json",)) as out:
        for w in windows(GRID):
            out.write("speed", w, np.full((w.height, w.width), 12.5))
        out.write_json("summary.json", {"max_speed_kmh": out.value_range("speed")[1]})
        assert not (tmp_path / "summary.json").exists()
    assert json.loads((tmp_path / "summary.json").read_text()) == {"max_speed_kmh": 12.5}
    with pytest.raises(UserError, match="summary.json' exists"):
        OutputSet(tmp_path, GRID, {}, TAGS, json_files=("summary.json",))


def test_extra_file_is_committed_with_the_set(tmp_path):
    specs = {"speed": SPECS["speed"]}
    with OutputSet(tmp_path, GRID, specs, TAGS, extra_files=("fig5.png",)) as out:
        for w in windows(GRID):
            out.write("speed", w, np.full((w.height, w.width), 12.5))
        out.staged_path("fig5.png").write_bytes(b"png")
        assert not (tmp_path / "fig5.png").exists()
    assert (tmp_path / "fig5.png").read_bytes() == b"png"
    with pytest.raises(UserError, match="fig5.png' exists"):
        OutputSet(tmp_path, GRID, {}, TAGS, extra_files=("fig5.png",))


def test_write_json_atomic_refuses_nan_and_keeps_old_file(tmp_path):
    path = tmp_path / "summary.json"
    write_json_atomic(path, {"a": 1})
    with pytest.raises(ValueError):
        write_json_atomic(path, {"a": math.nan})
    assert json.loads(path.read_text()) == {"a": 1} and os.listdir(tmp_path) == ["summary.json"]


def test_spec_validation():
    with pytest.raises(ValueError, match="does not fit"):
        ProductSpec("uint8", 300, "x", "-")
    with pytest.raises(ValueError, match="colour table"):
        ProductSpec("float32", math.nan, "x", "-", colors={0: GO})


# The child writes a 2048 x 2048 set, announces "paused" at the chosen point and waits
# on stdin, so the parent's SIGKILL lands mid-write without any timing.
CHILD = textwrap.dedent("""
    import math, os, sys
    import numpy as np
    from rasterio.crs import CRS
    from rasterio.transform import from_origin
    from rasterio.windows import Window
    from snowmap.io.read import Grid
    from snowmap.io.write import OutputSet, ProductSpec

    out_dir, stop, value = sys.argv[1], sys.argv[2], float(sys.argv[3])
    grid = Grid(CRS.from_epsg(32633), from_origin(500000, 6650000, 10, 10), 2048, 2048)
    specs = {"speed": ProductSpec("float32", math.nan, "speed", "km/h", ramp="speed"),
             "nogo": ProductSpec("uint8", 255, "nogo", "class", categories={0: "go", 1: "NOGO"})}

    def pause():
        print("paused", flush=True)
        sys.stdin.read()

    with OutputSet(out_dir, grid, specs, {"run": value}, overwrite=True) as out:
        for i in range(16):
            w = Window(i % 4 * 512, i // 4 * 512, 512, 512)
            out.write("speed", w, np.full((512, 512), value, dtype=np.float32))
            out.write("nogo", w, np.full((512, 512), int(value) % 2, dtype=np.uint8))
            if stop == "stream" and i == 8:
                pause()
    print("done", flush=True)
""")


def run_child(out_dir, stop, value, kill=True):
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(out_dir), stop, str(value)],
                             cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    line = child.stdout.readline().strip()
    if kill:
        assert line == "paused"
        child.send_signal(signal.SIGKILL)
    else:
        child.stdin.close()
    child.wait(timeout=60)
    child.stdout.close()
    child.stdin.close()
    return child.returncode


def test_sigkill_mid_write_leaves_no_final_file(tmp_path):
    assert run_child(tmp_path, "stream", 1.0) == -signal.SIGKILL
    assert visible(tmp_path) == []


def test_sigkill_mid_write_keeps_previous_set(tmp_path):
    assert run_child(tmp_path, "none", 1.0, kill=False) == 0
    before = digest(tmp_path)
    assert sorted(before) == ["nogo.qml", "nogo.tif", "nogo.tif.aux.xml", "speed.qml", "speed.tif"]
    assert run_child(tmp_path, "stream", 2.0) == -signal.SIGKILL
    assert digest(tmp_path) == before


@pytest.mark.parametrize("dtype, nodata", [("float32", math.nan), ("float32", -9999.0),
                                           ("uint16", 65535)])
def test_an_overview_is_the_mean_of_the_valid_pixels_of_each_cell(dtype, nodata):
    # 5 x 7: the last row and column make cells of 2 x 1, 1 x 2 and 1 x 1 pixels.
    rng = np.random.default_rng(1)
    values = rng.integers(0, 1000, (5, 7)).astype(dtype)
    values[rng.random((5, 7)) < 0.3] = nodata
    values[0:2, 0:2] = nodata  # a cell with no valid pixel
    spec = ProductSpec(dtype, nodata, "x", "-")
    got = write_module._halve(values, spec)
    assert got.shape == (3, 4) and got.dtype == values.dtype
    for i in range(3):
        for j in range(4):
            cell = values[2 * i:2 * i + 2, 2 * j:2 * j + 2].astype(float)
            valid = cell[~np.isnan(cell) & (cell != nodata)]
            want = nodata if valid.size == 0 else valid.mean()
            want = np.rint(want) if dtype == "uint16" else want
            np.testing.assert_equal(got[i, j], np.asarray(want).astype(dtype))


@pytest.mark.parametrize("shape", [(900, 1100), (903, 1101)])  # odd: a short last cell
def test_overviews_from_the_windows_equal_those_from_the_staged_band(tmp_path, shape):
    # 512 px windows cover whole cells of the coarsest level (2 levels: 4 x 4 px): their
    # overviews are computed as they are written. 90 px windows cut cells: the band's
    # overviews come from the staged band at the end. Both are the same, bit for bit.
    rng = np.random.default_rng(3)
    values = {"speed": rng.uniform(0, 40, shape).astype(np.float32),
              "sinkage": rng.uniform(0, 1, shape).astype(np.float32),
              "nogo": rng.integers(0, 2, shape).astype(np.uint8),
              "reason": rng.integers(0, 4, shape).astype(np.uint8)}
    values["speed"][rng.random(shape) < 0.2] = np.nan
    values["sinkage"][rng.random(shape) < 0.2] = -9999.0
    grid = Grid(GRID.crs, GRID.transform, shape[1], shape[0])
    levels = {}
    for block in (512, 90):
        with OutputSet(tmp_path / str(block), grid, SPECS, TAGS) as out:
            for w in windows(grid, block):
                for name, band in values.items():
                    out.write(name, w, band[w.toslices()])
        streamed = {name: name in out._streamed for name in SPECS}  # once every window is written
        assert all(streamed.values()) == (block == 512)
        for name in SPECS:
            with rasterio.open(tmp_path / str(block) / f"{name}.tif") as ds:
                assert len(ds.overviews(1)) == 2
                np.testing.assert_array_equal(ds.read(1), values[name])
            for level in range(2):
                with rasterio.open(tmp_path / str(block) / f"{name}.tif",
                                   overview_level=level) as ds:
                    levels[block, name, level] = ds.read(1)
    for name in SPECS:
        for level in range(2):
            np.testing.assert_array_equal(levels[512, name, level], levels[90, name, level])
