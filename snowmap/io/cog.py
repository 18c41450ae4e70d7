"""Cloud-Optimized GeoTIFFs assembled from tiles compressed here, in one pass.

GDAL's COG driver decodes its source and encodes every tile itself, at ZSTD level 1 or
above; this module encodes the tiles itself (the TIFF floating-point predictor in numba,
ZSTD by :mod:`zstandard`, both without the GIL) and takes everything else from GDAL: the
driver writes a *template* of the same COG from a source with no pixels (``SPARSE_OK``:
every tile left out, so the file is its header alone: the structural metadata, every IFD
and tag GDAL would write), and :func:`assemble_cog` copies that header, appends the tiles
in GDAL's COG order (smallest overview first, each level's tiles row by row, each with
GDAL's 4-byte size leader and its last 4 bytes repeated after it, :func:`write_tile`) and
fills in the header's tile offsets and sizes. Tiles encoded earlier and stored that way
(:class:`Stored`) are copied in the kernel (:func:`copy_range`), not through Python. The
tags, GeoTIFF keys, nodata, colour table and the layout GDAL reports (``LAYOUT=COG``) are
GDAL's own.
"""

from __future__ import annotations

import errno
import os
import struct
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
import zstandard

# The compressions encoded here (``--compress`` keys); the others go through GDAL's driver.
ASSEMBLED = ("zstd", "none")
# ZSTD levels: float bands after the predictor at zstd's fastest level above its default
# ("--fast=1", -1): as small as level 1 on them (within 0.5 %) in 60 % of the time; a
# level is the encoder's choice alone (every zstd decoder, libtiff's too, reads any
# frame), which GDAL does not offer below 1. Integer codes compress 20x: level 1.
ZSTD_LEVELS = {"f": -1, "i": 1, "u": 1}
# Each file's tiles are encoded on ENCODERS threads, ENCODE_AHEAD tiles read at a time.
ENCODERS = max(2, min(4, os.cpu_count() or 1))
ENCODE_AHEAD = 4 * ENCODERS
_compressors = threading.local()  # a zstandard compressor (or a buffer) is not shared between threads

_TILE_OFFSETS, _TILE_BYTE_COUNTS = 324, 325
_LONG, _LONG8 = 4, 16


def encode_tile(tile: np.ndarray, compress: str) -> bytes:
    """One tile's bytes as libtiff stores them: ZSTD after the floating-point predictor
    (TIFF predictor 3, along the rows) on float bands; ``none``: raw. Bytes are a tile
    encoded already. ``tile`` may be a view into a window (rows not next to each other)."""
    if isinstance(tile, bytes):
        return tile
    if tile.dtype.byteorder == ">":
        tile = tile.astype(tile.dtype.newbyteorder("<"))  # GDAL writes "II"
    if compress == "none":
        return tile.tobytes()
    kind = tile.dtype.kind
    if kind == "f":
        data = float_predictor(tile, _buffer((tile.shape[0], tile.shape[1] * tile.itemsize),
                                             np.dtype(np.uint8)))
    elif tile.flags.c_contiguous:
        data = tile
    else:  # a view into its window: its rows next to each other for zstd
        data = _buffer(tile.shape, tile.dtype)
        np.copyto(data, tile)
    compressors = getattr(_compressors, "by_kind", None)
    if compressors is None:
        compressors = _compressors.by_kind = {}
    if kind not in compressors:
        compressors[kind] = zstandard.ZstdCompressor(level=ZSTD_LEVELS[kind])
    return compressors[kind].compress(data)


def decode_tile(data: bytes, dtype, compress: str, tile: int) -> np.ndarray:
    """The ``tile`` x ``tile`` tile of ``dtype`` that :func:`encode_tile` encoded as ``data``."""
    dtype = np.dtype(dtype).newbyteorder("<")
    raw = data if compress == "none" else zstandard.ZstdDecompressor().decompress(data)
    if compress == "none" or dtype.kind != "f":
        return np.frombuffer(raw, dtype).reshape(tile, tile)
    # The predictor undone: each row's bytes summed up (mod 256), then regrouped by sample.
    planes = np.cumsum(np.frombuffer(raw, np.uint8).reshape(tile, tile * dtype.itemsize), axis=1,
                       dtype=np.uint8).reshape(tile, dtype.itemsize, tile)
    return np.ascontiguousarray(planes[:, ::-1, :].transpose(0, 2, 1)).view(dtype).reshape(tile, tile)


def _buffer(shape, dtype) -> np.ndarray:
    """This thread's buffer of that shape and type, reused tile after tile (zstd copies
    what it keeps): no fresh memory (and page faults) per tile."""
    buffers = getattr(_compressors, "buffers", None)
    if buffers is None:
        buffers = _compressors.buffers = {}
    if (shape, dtype) not in buffers:
        buffers[shape, dtype] = np.empty(shape, dtype)
    return buffers[shape, dtype]


def float_predictor(tile: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """TIFF predictor 3 (Adobe Photoshop TIFF Technical Note 3) of a little-endian float
    tile: each row's bytes regrouped by significance (every sample's most significant
    byte first, then the next...), then each byte less the one before it (mod 256).
    ``out``: a uint8 array of rows x (width x sample size) to write it to."""
    rows, width = tile.shape
    if out is None:
        out = np.empty((rows, width * tile.itemsize), np.uint8)
    if tile.strides[1] != tile.itemsize:  # the bytes of a sample must be next to each other
        tile = np.ascontiguousarray(tile)
    if tile.itemsize == 4 and sys.byteorder == "little":
        _float32_predictor(tile.view(np.uint32), out)
    else:
        _float_predictor(tile.view(np.uint8).reshape(rows, width, tile.itemsize), out)
    return out


@numba.njit(cache=True, nogil=True)
def _float32_predictor(words, out):
    """:func:`_float_predictor` of float32 samples read as words: a byte plane is a shift
    of every word (the loops vectorise; 3x the byte gather's speed, measured), then each
    byte less the one before it, from the planes (no carried dependency either)."""
    rows, width = words.shape
    planes = np.empty(4 * width, np.uint8)
    for row in range(rows):
        samples = words[row]
        for byte in range(4):
            shift = np.uint32(8 * (3 - byte))  # the most significant byte first
            for col in range(width):
                planes[byte * width + col] = np.uint8((samples[col] >> shift) & np.uint32(0xFF))
        out[row, 0] = planes[0]
        for i in range(1, 4 * width):
            out[row, i] = planes[i] - planes[i - 1]


@numba.njit(cache=True, nogil=True)
def _float_predictor(values, out):
    rows, width, size = values.shape
    for row in range(rows):
        previous = np.uint8(0)
        for byte in range(size):
            for col in range(width):
                value = values[row, col, size - 1 - byte]
                out[row, byte * width + col] = value - previous
                previous = value


def _entries(header: bytes):
    """{tag: (type, count, position of its value)} of each IFD of a little-endian TIFF or
    BigTIFF header, in file order."""
    if header[:2] != b"II":
        raise ValueError("not a little-endian TIFF")
    big = struct.unpack_from("<H", header, 2)[0] == 43
    count_fmt, entry_fmt, entry_size, inline = ("<Q", "<HHQ", 20, 8) if big else ("<H", "<HHI", 12, 4)
    offset = struct.unpack_from("<Q" if big else "<I", header, 8 if big else 4)[0]
    ifds = []
    while offset:
        (count,) = struct.unpack_from(count_fmt, header, offset)
        first = offset + struct.calcsize(count_fmt)
        tags = {}
        for i in range(count):
            position = first + i * entry_size
            tag, kind, n = struct.unpack_from(entry_fmt, header, position)
            value_at = position + 4 + inline
            size = {3: 2, 4: 4, 16: 8}.get(kind, 1) * n
            if size > inline:
                value_at = struct.unpack_from("<Q" if big else "<I", header, value_at)[0]
            tags[tag] = (kind, n, value_at)
        ifds.append(tags)
        (offset,) = struct.unpack_from("<Q" if big else "<I", header, first + count * entry_size)
    return ifds


def _value(header: bytes, entry) -> int:
    kind, _, at = entry
    return struct.unpack_from({3: "<H", 4: "<I", 16: "<Q"}[kind], header, at)[0]


class Stored(NamedTuple):
    """A tile encoded already, as a COG stores it, in an open file: ``size`` bytes of
    data after its 4-byte size leader at ``offset``, then the data's last 4 bytes
    (:func:`write_tile`): ``size + 8`` bytes that are copied as they are."""

    fd: int
    offset: int
    size: int


def write_tile(fd: int, position: int, data) -> int:
    """Write one encoded tile at ``position`` of ``fd`` as GDAL's COG driver stores it:
    its size (4 bytes), the data, its last 4 bytes again (a reader that fetched a tile
    with its neighbours checks both); the bytes written (``len(data) + 8``)."""
    chunks = [struct.pack("<I", len(data)), data, data[-4:]]
    total = len(data) + 8
    done = os.pwritev(fd, chunks, position)
    if done != total:  # a short write: the rest from where it stopped (ENOSPC then raises)
        pwrite_all(fd, memoryview(b"".join(chunks))[done:], position + done)
    return total


def pwrite_all(fd: int, data, position: int) -> None:
    """``os.pwrite`` until every byte of ``data`` is written; a write of nothing is EIO
    (it would loop for ever, or leave a hole)."""
    data = memoryview(data)
    while data:
        n = os.pwrite(fd, data, position)
        if n == 0:
            raise OSError(errno.EIO, "nothing written")
        data, position = data[n:], position + n


def copy_range(src: int, dst: int, offset: int, position: int, count: int) -> None:
    """Copy ``count`` bytes at ``offset`` of ``src`` to ``position`` of ``dst``: in the
    kernel (:func:`os.copy_file_range`, no copy through user space) where the system
    has it, else read and written here."""
    while count:
        try:
            n = _copy_file_range(src, dst, count, offset, position)
        except OSError as exc:
            if exc.errno not in _NO_COPY_FILE_RANGE:
                raise
            n = _copy_by_hand(src, dst, count, offset, position)
        if n == 0:
            raise OSError(errno.EIO, f"a stored tile at byte {offset} is cut off")
        offset, position, count = offset + n, position + n, count - n


def _copy_by_hand(src, dst, count, offset, position):
    data = os.pread(src, min(count, 1 << 24), offset)
    pwrite_all(dst, data, position)
    return len(data)


def _copy_unavailable(*args):
    raise OSError(errno.ENOSYS, "no copy_file_range")


_copy_file_range = getattr(os, "copy_file_range", _copy_unavailable)
# What copy_file_range raises where it cannot copy these files (another file system on an
# old kernel, a file system or a kernel without it, a sandbox): read and written instead.
_NO_COPY_FILE_RANGE = {errno.EXDEV, errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP,
                       errno.EPERM, errno.EBADF}


def assemble_cog(template: Path, cog: Path,
                 levels: Sequence[Callable[[int, int], np.ndarray | bytes | Stored]],
                 compress: str) -> None:
    """Write ``cog``: the header of the GDAL ``template`` (a COG of the same raster with
    every tile left out), then the tiles of each level, encoded.

    Parameters
    ----------
    template : path   GDAL's COG with ``SPARSE_OK``: no tile written, so the file is the header.
    cog : path   the file to write.
    levels : callables   ``levels[k](row, col)`` is tile (row, col) of level k (0 the full
        resolution, then each overview in the template's order): a full tile (partial
        tiles at the right and bottom edges padded) encoded here, or a :class:`Stored`
        one, copied as it is (runs of consecutive ones in one copy).
    compress : str   a key of :data:`ASSEMBLED`.
    """
    header = template.read_bytes()
    ifds = _entries(header)
    if any(struct.unpack_from("<%d%s" % (n, "I" if kind == _LONG else "Q"), header, at) != (0,) * n
           for tags in ifds for kind, n, at in [tags[_TILE_OFFSETS]]):
        raise ValueError(f"{template}: not a header alone (GDAL wrote tiles)")
    if len(ifds) != len(levels):
        raise ValueError(f"{template}: {len(ifds)} levels, {len(levels)} given")
    patched = bytearray(header)
    position = len(header)
    fd = os.open(cog, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)  # less the umask, as open()
    try:
        with ThreadPoolExecutor(ENCODERS) as pool:
            pwrite_all(fd, header, 0)  # offsets filled in below
            run = None  # [source fd, offset, bytes]: stored tiles next to each other there
            for tags, tile_of in reversed(list(zip(ifds, levels))):  # smallest overview first
                width, height = _value(header, tags[256]), _value(header, tags[257])
                tw, th = _value(header, tags[322]), _value(header, tags[323])
                rows, cols = -(-height // th), -(-width // tw)
                offsets, sizes = [], []
                cells = [(row, col) for row in range(rows) for col in range(cols)]
                for start in range(0, len(cells), ENCODE_AHEAD):
                    # Read here (a GDAL dataset is not shared between threads), encode there.
                    tiles = [tile_of(row, col) for row, col in cells[start:start + ENCODE_AHEAD]]
                    fresh = [t for t in tiles if not isinstance(t, Stored)]
                    encoded = iter(pool.map(encode_tile, fresh, [compress] * len(fresh)))
                    for tile in tiles:
                        if isinstance(tile, Stored):
                            if run is not None and run[0] == tile.fd and run[1] + run[2] == tile.offset:
                                run[2] += tile.size + 8
                            else:
                                if run is not None:
                                    copy_range(run[0], fd, run[1], position - run[2], run[2])
                                run = [tile.fd, tile.offset, tile.size + 8]
                            size = tile.size
                            position += size + 8
                        else:
                            if run is not None:
                                copy_range(run[0], fd, run[1], position - run[2], run[2])
                                run = None
                            data = next(encoded)
                            size = len(data)
                            position += write_tile(fd, position, data)
                        offsets.append(position - size - 4)
                        sizes.append(size)
                for tag, values in ((_TILE_OFFSETS, offsets), (_TILE_BYTE_COUNTS, sizes)):
                    kind, n, at = tags[tag]
                    if n != len(values):
                        raise ValueError(f"{template}: {n} tiles in the header, {len(values)} written")
                    if kind == _LONG and position > 0xFFFFFFFF:  # GDAL chose a classic TIFF
                        raise ValueError(f"{cog}: over 4 GB, more than a classic TIFF holds")
                    struct.pack_into("<%d%s" % (n, "I" if kind == _LONG else "Q"), patched, at, *values)
            if run is not None:
                copy_range(run[0], fd, run[1], position - run[2], run[2])
        pwrite_all(fd, patched, 0)
    finally:
        os.close(fd)


def tiles_of(read: Callable[[int, int, int, int], np.ndarray], width: int, height: int,
             tile: int, fill) -> Callable[[int, int], np.ndarray]:
    """Tile (row, col) of a ``width`` x ``height`` level from ``read(col_off, row_off,
    w, h)``, padded with ``fill`` to a full ``tile`` x ``tile`` at the edges."""
    def tile_at(row: int, col: int) -> np.ndarray:
        x, y = col * tile, row * tile
        return full_tile(read(x, y, min(tile, width - x), min(tile, height - y)), tile, fill)
    return tile_at


def full_tile(values: np.ndarray, tile: int, fill=0) -> np.ndarray:
    """``values``, a tile or an edge tile's part of one, as a full ``tile`` x ``tile``
    tile padded with ``fill`` (TIFF stores edge tiles whole)."""
    if values.shape == (tile, tile):
        return values
    full = np.full((tile, tile), fill, values.dtype)
    full[:values.shape[0], :values.shape[1]] = values
    return full

