"""The COGs assembled from tiles encoded by snowmap.io.cog against GDAL's own COG driver:
the same header to the byte (tile offsets and sizes aside), the same pixels at every level."""

import errno
import math
import struct
import threading
from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.crs import CRS
from rasterio.transform import from_origin
from rio_cogeo.cogeo import cog_validate

from snowmap.io import cog
from snowmap.io import write as write_module
from snowmap.io.read import Grid
from snowmap.io.write import OutputSet, ProductSpec

# Not a multiple of the tile: partial edge tiles at every level; two overviews.
GRID = Grid(CRS.from_epsg(32633), from_origin(500_000.0, 6_650_000.0, 10.0, 10.0), 1300, 1030)
SPECS = {
    "speed": ProductSpec("float32", math.nan, "speed with chains", "km/h", ramp="speed"),
    "drag": ProductSpec("float64", -9999.0, "belly drag", "N"),
    "nogo": ProductSpec("uint8", 255, "GO/NOGO", "class", categories={0: "go", 1: "NOGO"},
                        colors={0: (0, 200, 0, 255), 1: (200, 0, 0, 255)}),
    "flags": ProductSpec("uint16", 0, "out of range", "-", bitmask=True, bits=((1, "a"), (2, "b"))),
}
TAGS = {"vehicle": "m113", "created": "2024-01-01T00:00:00Z"}
GRID_WINDOW = rasterio.windows.Window(0, 0, GRID.width, GRID.height)


def full_band(name, rng):
    shape = (GRID.height, GRID.width)
    if name == "speed":
        v = rng.gamma(2.0, 10.0, shape).astype(np.float32)  # full mantissas, like the kernels'
        v[rng.random(shape) < 0.05] = np.nan
        return v
    if name == "drag":
        return np.where(rng.random(shape) < 0.05, np.nan, rng.normal(500.0, 80.0, shape))
    if name == "nogo":
        return (rng.random(shape) < 0.3).astype(np.uint8)
    return rng.integers(0, 4, shape).astype(np.uint16)


BANDS = {name: full_band(name, np.random.default_rng(7)) for name in SPECS}


def blocks(block, top=0):
    for row in range(top, GRID.height, block):
        for col in range(0, GRID.width, block):
            yield rasterio.windows.Window(col, row, min(block, GRID.width - col),
                                          min(block, GRID.height - row))


def write(out_dir, windows, compress="zstd"):
    with OutputSet(out_dir, GRID, SPECS, TAGS, compress=compress) as out:
        for w in windows:
            for name in SPECS:
                out.write(name, w, BANDS[name][w.toslices()])


def header(path):
    """The file's header (everything before the first tile) with the tile offsets and
    sizes zeroed."""
    data = bytearray(path.read_bytes())
    ifds = cog._entries(bytes(data))
    first = min(struct.unpack_from("<I" if tags[324][0] == 4 else "<Q", data, tags[324][2])[0]
                for tags in ifds)
    for tags in ifds:
        for tag in (324, 325):
            kind, n, at = tags[tag]
            data[at:at + n * (4 if kind == 4 else 8)] = bytes(n * (4 if kind == 4 else 8))
    return bytes(data[:first - 4])  # the first tile's size leader


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    """The same set written twice: tiles encoded here (streamed, as the windows are on the
    tile grid), and by GDAL's COG driver."""
    root = tmp_path_factory.mktemp("cog")
    write(root / "assembled", blocks(512))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(write_module, "ASSEMBLED", ())
        write(root / "gdal", blocks(256))
    return root / "assembled", root / "gdal"


@pytest.mark.parametrize("name", list(SPECS))
def test_assembled_cogs_are_gdals_to_the_byte_but_the_tiles(both, name):
    assembled, gdal = (folder / f"{name}.tif" for folder in both)
    assert cog_validate(assembled, quiet=True) == (True, [], [])
    assert header(assembled) == header(gdal)
    with rasterio.open(assembled) as a, rasterio.open(gdal) as g:
        assert a.tags(ns="IMAGE_STRUCTURE") == g.tags(ns="IMAGE_STRUCTURE")
        assert a.overviews(1) == g.overviews(1) == [2, 4]
        assert a.read(1).tobytes() == g.read(1).tobytes()
        expected = BANDS[name].astype(SPECS[name].dtype)
        if name == "drag":
            expected[np.isnan(expected)] = -9999.0
        assert a.read(1).tobytes() == expected.tobytes()
    for level in range(2):
        with rasterio.open(assembled, overview_level=level) as a, \
                rasterio.open(gdal, overview_level=level) as g:
            assert a.read(1).tobytes() == g.read(1).tobytes()
    sidecars = [(folder / f"{name}.tif.aux.xml") for folder in both]
    assert [p.exists() for p in sidecars] == [SPECS[name].categorical] * 2
    if SPECS[name].categorical:
        assert sidecars[0].read_text() == sidecars[1].read_text()


def test_unaligned_windows_and_no_compression_give_the_same_pixels(both, tmp_path):
    # Windows of 300 px: the tiles and overviews come from the staged band at the end;
    # "mixed": the first row of tiles streamed, the rest staged.
    write(tmp_path / "unaligned", blocks(300))
    write(tmp_path / "mixed", [*blocks(512)][:3] + [*blocks(300, top=512)])
    write(tmp_path / "none", blocks(1024), compress="none")
    for name in SPECS:
        with rasterio.open(both[0] / f"{name}.tif") as ref:
            expected = ref.read(1).tobytes(), ref.read(1, out_shape=(258, 325)).tobytes()
        for folder in ("unaligned", "mixed", "none"):
            path = tmp_path / folder / f"{name}.tif"
            assert cog_validate(path, quiet=True)[0]
            with rasterio.open(path) as ds:
                assert (ds.read(1).tobytes(), ds.read(1, out_shape=(258, 325)).tobytes()) == expected


def test_a_bigtiff_is_assembled_as_gdal_writes_it(tmp_path, monkeypatch):
    # The products of a map over ~32k px a side (4 GB a band) are BigTIFFs: 8-byte offsets.
    monkeypatch.setattr(write_module, "COG_OPTIONS", {**write_module.COG_OPTIONS, "BIGTIFF": "YES"})
    write(tmp_path / "assembled", blocks(512))
    monkeypatch.setattr(write_module, "ASSEMBLED", ())
    write(tmp_path / "gdal", blocks(512))
    for name in ("speed", "nogo"):
        assembled, gdal = (tmp_path / folder / f"{name}.tif" for folder in ("assembled", "gdal"))
        assert assembled.read_bytes()[2:4] == b"+\x00"  # 43: BigTIFF
        assert cog_validate(assembled, quiet=True) == (True, [], [])
        assert header(assembled) == header(gdal)
        with rasterio.open(assembled) as a, rasterio.open(gdal) as g:
            assert a.read(1).tobytes() == g.read(1).tobytes()
            assert a.read(1, out_shape=(258, 325)).tobytes() == g.read(1, out_shape=(258, 325)).tobytes()


def test_the_float_predictor_is_tiffs():
    # Worked by hand: float32 1.0 = 3f 80 00 00, 2.0 = 40 00 00 00, one row; the bytes by
    # significance 3f 40 | 80 00 | 00 00 | 00 00, then each less the one before (mod 256).
    row = np.array([[1.0, 2.0]], np.float32)
    assert cog.float_predictor(row).tolist() == [[0x3F, 0x01, 0x40, 0x80, 0x00, 0x00, 0x00, 0x00]]


def test_the_float32_word_predictor_is_the_byte_predictor():
    # float32 tiles take the word path; it must give the byte gather's bytes for any values.
    rng = np.random.default_rng(7)
    tile = rng.normal(0, 1e3, (37, 53)).astype(np.float32)
    tile[::5, ::3] = np.nan
    tile[1, :4] = [np.inf, -np.inf, 0.0, -0.0]
    by_bytes = np.empty((37, 53 * 4), np.uint8)
    cog._float_predictor(tile.view(np.uint8).reshape(37, 53, 4), by_bytes)
    assert np.array_equal(cog.float_predictor(tile), by_bytes)


def test_a_template_with_tiles_is_refused(tmp_path, both):
    with pytest.raises(ValueError, match="not a header alone"):
        cog.assemble_cog(both[1] / "speed.tif", tmp_path / "x.tif", [None] * 3, "zstd")


def test_write_returns_before_its_window_is_encoded(tmp_path, monkeypatch):
    # The caller's thread only hands the window over: the encoding waits here until the
    # caller has returned from write().
    returned = threading.Event()
    waited = []
    encode = write_module.encode_tile

    def slow_encode(tile, compress):
        waited.append(returned.wait(timeout=30))
        return encode(tile, compress)

    monkeypatch.setattr(write_module, "encode_tile", slow_encode)
    with OutputSet(tmp_path, GRID, {"speed": SPECS["speed"]}, TAGS) as out:
        out.write("speed", GRID_WINDOW, BANDS["speed"])
        returned.set()
    assert waited and all(waited)
    with rasterio.open(tmp_path / "speed.tif") as ds:
        assert ds.read(1).tobytes() == BANDS["speed"].tobytes()


def test_tiles_copied_by_hand_where_copy_file_range_fails_give_the_same_files(both, tmp_path,
                                                                            monkeypatch):
    # Without copy_file_range (an old kernel, another file system), without room for more
    # than one window ahead, and with windows smaller than a tile (every overview tile
    # made of several windows): the same files, byte for byte.
    def unavailable(*args):
        raise OSError(errno.EXDEV, "Invalid cross-device link")

    monkeypatch.setattr(cog, "_copy_file_range", unavailable)
    monkeypatch.setattr(write_module, "WRITE_AHEAD_BYTES", 0)
    write(tmp_path / "by-hand", blocks(512))
    write(tmp_path / "small", blocks(128))
    for name in SPECS:
        expected = (both[0] / f"{name}.tif").read_bytes()
        assert (tmp_path / "by-hand" / f"{name}.tif").read_bytes() == expected
        with rasterio.open(tmp_path / "small" / f"{name}.tif") as ds, \
                rasterio.open(both[0] / f"{name}.tif") as ref:
            for factor in (1, 2, 4):
                shape = (-(-GRID.height // factor), -(-GRID.width // factor))
                assert ds.read(1, out_shape=shape).tobytes() == ref.read(1, out_shape=shape).tobytes()


def test_no_overview_file_is_staged_when_the_windows_stream(tmp_path, monkeypatch):
    opened = []
    real_open = write_module.rasterio.open

    def spy(path, mode="r", **kw):
        if mode == "w":
            opened.append(Path(path).name)
        return real_open(path, mode, **kw)

    monkeypatch.setattr(write_module.rasterio, "open", spy)
    write(tmp_path, blocks(512))
    assert sorted(opened) == sorted([f"{n}.staged.tif" for n in SPECS] + [f"{n}.header.tif" for n in SPECS])


def test_overviews_from_the_staged_band_take_the_streamed_tiles_too(both, tmp_path):
    # A first window on the tile grid streams its tiles (not staged); a later one cuts the
    # coarsest level's cells, so the overviews come from the staged band at the end: the
    # streamed tiles are decoded back into it, and the overviews are the streamed set's.
    first = rasterio.windows.Window(0, 0, 512, 512)
    rest = [rasterio.windows.Window(512, 0, 301, 512), rasterio.windows.Window(813, 0, GRID.width - 813, 512),
            rasterio.windows.Window(0, 512, GRID.width, GRID.height - 512)]
    for compress in ("zstd", "none"):
        write(tmp_path / compress, [first, *rest], compress=compress)
        for name in SPECS:
            for level in range(2):
                with rasterio.open(tmp_path / compress / f"{name}.tif", overview_level=level) as ds, \
                        rasterio.open(both[0] / f"{name}.tif", overview_level=level) as ref:
                    assert ds.read(1).tobytes() == ref.read(1).tobytes()


@pytest.mark.parametrize("dtype", ["float32", "float64", "uint8", "uint16"])
def test_a_decoded_tile_is_the_tile_encoded(dtype):
    tile = np.random.default_rng(5).normal(100, 30, (512, 512)).astype(dtype)
    for compress in ("zstd", "none"):
        decoded = cog.decode_tile(cog.encode_tile(tile, compress), dtype, compress, 512)
        assert decoded.tobytes() == tile.tobytes()
