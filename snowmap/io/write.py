"""Writing the product rasters of a run as Cloud-Optimized GeoTIFFs, all or nothing.

:class:`OutputSet` streams windows (on writer threads) into encoded tiles and tiled
temporary GeoTIFFs in a staging folder inside the output folder, makes each a COG with
overviews, tags, colour table, category names and a QGIS style when the ``with`` block
ends without error, and only then renames the finished files into place::

    specs = {"speed": ProductSpec("float32", math.nan, "speed with chains", "km/h", ramp="speed")}
    with OutputSet("out/run1", scene.grid, specs, tags={"vehicle": "hmmwv"}) as out:
        for window in scene.windows():
            out.write("speed", window, speed_block)

Each finished file is checked (every tile within the file) before anything is committed.
The committed set lives in a hidden folder ``<out>/.snowmap-set-*``; ``<out>/<name>.tif`` and the other final
names are relative symbolic links through the one link ``<out>/.snowmap-current`` to it,
so replacing that link (one :func:`os.replace`) swaps the whole set at once: a reader,
a failure or a kill at any moment sees the whole previous set or the whole new one. A run
holds a lock on the folder (:mod:`filelock`), and removes what killed runs left behind.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import json
import logging
import math
import os
import shutil
import tempfile
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import filelock
import numba
import numpy as np
import rasterio
import rasterio.errors
import rasterio.shutil
from rasterio._err import CPLE_BaseError
from rasterio.transform import Affine
from rasterio.windows import Window

from snowmap.errors import UserError
from snowmap.io.cog import (
    ASSEMBLED,
    ENCODE_AHEAD,
    ENCODERS,
    Stored,
    assemble_cog,
    decode_tile,
    encode_tile,
    full_tile,
    tiles_of,
    write_tile,
)
from snowmap.io.compression import COMPRESSIONS, DEFAULT_COMPRESS
from snowmap.io.styles import RAMPS, bitmask_qml, paletted_qml, pseudocolor_qml, ramp_stops

log = logging.getLogger("snowmap")

TILE = 512  # COG tile size [px]; block windows that are multiples of it write whole tiles

COG_OPTIONS = {"BLOCKSIZE": TILE, "BIGTIFF": "IF_SAFER", "NUM_THREADS": "ALL_CPUS"}
# The staging files are read back once, from the page cache: uncompressed is the fastest,
# up to a set of STAGING_RAW_MAX bytes; a larger one (16384^2 px: 12 GB) would spill the
# page cache to the disk and need as much free space, and is staged as ZSTD level 1.
STAGING_OPTIONS = {"driver": "GTiff", "tiled": True, "blockxsize": TILE, "blockysize": TILE,
                   "bigtiff": "IF_SAFER"}
STAGING_RAW_MAX = 4 << 30
STAGING_COMPRESSED = {"compress": "ZSTD", "zstd_level": 1}
# The overview levels, computed here and encoded into the COG: level k is tiled in
# tiles of TILE >> (k - 1) px (16 px at least), so that each 1024 px block (the default)
# writes whole tiles of levels 1-6 (no tile read back and merged); deeper levels, on grids
# over ~32k px, take partial tiles.
LEVEL_OPTIONS = {"driver": "GTiff", "tiled": True, "interleave": "band", "bigtiff": "IF_SAFER"}
STAGING_PREFIX = ".snowmap-staging-"
SET_PREFIX = ".snowmap-set-"        # a verified set, committed once CURRENT points at it
CURRENT = ".snowmap-current"        # link to the committed set; every final name links through it
LINK_PREFIX = ".snowmap-link-"      # a final name's link before it is renamed into place
LOCK_FILE = ".snowmap.lock"
COG_CONVERSIONS = max(2, min(4, os.cpu_count() or 1))  # products finished at once
# The windows are written (nodata, range, halving, encoding, appending) on WRITERS threads
# while the caller computes the next ones, up to WRITE_AHEAD_BYTES of windows handed over
# and not yet written (the caller then waits): memory stays flat.
WRITERS = ENCODERS
BIG_WINDOW_TILES = 16  # more tiles than a 2048 px window: encoded on threads of their own
WRITE_AHEAD_BYTES = 128 << 20
# What a failing write raises: the OS, rasterio, or GDAL's own error (e.g. a TIFF
# directory that cannot be written when a staged file is closed on a full disk).
WRITE_ERRORS = (OSError, rasterio.errors.RasterioError, CPLE_BaseError)
FULL_DISK_BYTES = 1 << 20  # less free space than this after a failed write: a full disk
# errno values of a disk that is full, read-only or failing: an output fault wherever raised.
_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO}

# Fault injection: when set, called with the name of each step of the writing and commit
# ("write <product>", "converted <product>", "verified", "set", "linked <file>",
# "switched", "cleaned"); the tests raise or SIGKILL there to prove every step safe.
fault_hook = None


def _step(step: str) -> None:
    if fault_hook is not None:
        fault_hook(step)


class OutputError(UserError):
    """The output folder failed while a set was written (full disk, folder removed, I/O
    error): nothing was committed and the earlier set is intact. Exit status 1."""

    exit_code = 1


@dataclass(frozen=True)
class ProductSpec:
    """How one product band is stored and shown.

    Parameters
    ----------
    dtype : str   numpy dtype of the band, e.g. ``"float32"``, ``"uint8"``.
    nodata : float   nodata value. For floats we recommend NaN: GDAL, QGIS and ArcGIS Pro
        honour a NaN nodata, and unlike -9999 a reader that ignores the nodata tag cannot
        mistake it for a value (a NaN in a written float array becomes ``nodata`` either
        way).
    description : str   band description (shown by QGIS and ``gdalinfo``).
    units : str   band unit, e.g. ``"km/h"``, ``"m"``, ``"N"``, ``"-"``.
    categories : {code: name}, optional   makes the band categorical: GDAL category names,
        a paletted QGIS style and NEAREST overviews. Continuous bands get AVERAGE ones.
    colors : {code: (r, g, b, a)}, optional   colour table of a categorical uint8/uint16 band.
    ramp : str   colour ramp of a continuous band's QGIS style: ``"speed"`` (red at 0 =
        NOGO to green at the maximum), ``"diverging"`` (about 0) or ``"sequential"``.
    style_group : str, optional   continuous products of one group get one ramp, over the
        range of all their values (e.g. the speed without and with chains).
    bitmask : bool   an integer band whose bits are flags: NEAREST overviews (an average
        of two masks would set other bits), like a categorical band.
    bits : ((value, name), ...)   a bitmask's flags (value 1 << i for bit i): a ``BITS``
        band tag, the STAC item's bitfields and the QGIS style's legend name them.
    group : str   the layer group a QGIS project shows the band in.
    """

    dtype: str
    nodata: float
    description: str
    units: str
    categories: Mapping[int, str] | None = None
    colors: Mapping[int, tuple[int, int, int, int]] | None = None
    ramp: str = "sequential"
    style_group: str | None = None
    bitmask: bool = False
    bits: tuple[tuple[int, str], ...] = ()
    group: str = ""

    def __post_init__(self):
        kind = np.dtype(self.dtype).kind
        if kind in "ui":
            info = np.iinfo(self.dtype)
            if (math.isnan(self.nodata) or self.nodata != int(self.nodata)
                    or not info.min <= self.nodata <= info.max):
                raise ValueError(f"nodata {self.nodata} does not fit dtype {self.dtype}")
        elif kind != "f":
            raise ValueError(f"dtype {self.dtype} is neither integer nor float")
        if self.categories is not None and (kind not in "ui" or min(self.categories) < 0):
            raise ValueError("categories need an integer dtype and codes >= 0")
        if self.colors is not None and (self.categories is None
                                        or self.dtype not in ("uint8", "uint16")):
            raise ValueError("a colour table needs a categorical uint8 or uint16 band")
        if self.ramp not in RAMPS:
            raise ValueError(f"unknown ramp {self.ramp!r} (use {', '.join(RAMPS)})")
        if self.bitmask and kind not in "ui":
            raise ValueError("a bitmask needs an integer dtype")
        if self.bits and not (self.bitmask and all(v > 0 and v & (v - 1) == 0
                                                   for v, _ in self.bits)):
            raise ValueError("bits need a bitmask band and one power of two per flag")

    @property
    def categorical(self) -> bool:
        return self.categories is not None


class OutputSet:
    """The product files of one run, written window by window and committed together.

    Parameters
    ----------
    out_dir : path   output folder (created if missing).
    grid : :class:`snowmap.io.read.Grid`   CRS, transform, width, height of every band.
    specs : {name: ProductSpec}   one file ``<out_dir>/<name>.tif`` (plus ``<name>.qml``
        and, for categorical bands, ``<name>.tif.aux.xml`` with the category names) each.
    tags : {key: value}   dataset tags of every file (vehicle, scenario, model, snowmap
        version, created...); ``product`` is set to the name.
    overwrite : bool   replace existing files, and on commit delete the products an earlier
        set left in the folder that this one does not write (a folder holds one run);
        otherwise refuse before any work.
    json_files : names of small JSON files (e.g. ``summary.json``) that
        :meth:`write_json` will stage and commit with the rasters.
    extra_files : names of other files (e.g. ``fig5.png``) the caller writes itself to
        :meth:`staged_path`; they are committed with the rasters too.
    progress : callable, optional   called with a product's name when its COG is written
        (the conversions at the commit take longer than the windows on small maps).
    compress : str   the COGs' compression, a key of :data:`COMPRESSIONS` (default ZSTD).

    Raises
    ------
    UserError   a final file (or an earlier set) exists and not ``overwrite``, a final
        name is a folder, another run holds the folder, or the folder cannot be written.
    OutputError   writing or committing failed (e.g. the disk is full); nothing committed.

    Notes
    -----
    :meth:`write` hands each window to :data:`WRITERS` writer threads and returns: the
    nodata fill, the value range, the halving into every overview level of its product
    (the top-left pixel of each 2 x 2 for categorical and bitmask bands, the mean of the
    valid pixels for continuous ones), the encoding and the appending happen there, at
    most :data:`WRITE_AHEAD_BYTES` of windows ahead (the caller then waits). A failure
    there is raised, as an :class:`OutputError` like any other, at the next ``write`` or
    at the commit.

    With ZSTD (the default) or no compression every tile is encoded as the windows come
    (floating-point predictor on floats) and appended to ``<name>.tiles`` already as the
    COG stores it (GDAL's size leader, the data, its last 4 bytes): the full-resolution
    tiles of a window on the 512 px tile grid at once, and each overview tile as soon as
    the last window it covers is written. Until then an overview tile waits in memory. In
    the reader's Z order of windows (:func:`snowmap.io.read.grid_windows`) that is one
    tile per overview level and product, plus those of the windows being written at once
    (a few MiB per product, whatever the raster's size); in windows given row by row it
    is a row of tiles per level (for the 18 products of a default run, ~195 MiB at
    16384^2 in 1024 px windows). GDAL's COG driver writes each file's header at the start
    (:meth:`_make_template`, from a band of the product's metadata without pixels), and
    on a clean exit of the ``with`` block :func:`snowmap.io.cog.assemble_cog` copies the
    header and the stored tiles into the COG, in the COG's order, in the kernel
    (:func:`os.copy_file_range`, runs of consecutive tiles at once), encoding only the
    tiles of windows off the tile grid, which are staged. A product written in windows
    that do not cover whole cells of the coarsest level (offsets and sizes not
    multiples of ``2 ** levels``) gets the same overviews from its staged band at the
    end instead (with the tiles streamed before decoded back into it). The other
    compressions stage every window, and its overview pieces in files of their own (one
    per level and dtype), and GDAL's COG driver encodes the staged band and its
    overviews in one pass. No file can be written while the windows still
    come: a COG stores the overviews' tiles ahead of the full-resolution ones (smallest
    level first, as COG readers and validators require). The products are finished a
    few at a time; each COG is checked (size, type, CRS, COG layout, every tile of
    every level within the file).
    :meth:`rasters_written` starts this before the ``with`` block ends. The staging folder then becomes the set folder
    ``.snowmap-set-*``, every final name becomes a relative link
    ``<name> -> .snowmap-current/<name>`` (unchanged when it already is one) and the link
    ``.snowmap-current`` is switched to the new set with one atomic rename. Until that
    rename every final name shows the previous set (a name the previous set lacks shows
    nothing); after it, the new one. Then the previous set folder and the links of names
    the new set does not have are removed.

    The run holds ``.snowmap.lock`` in the folder from the constructor to the end of the
    ``with`` block; a second set for the same folder is refused. Holding it, the
    constructor removes what killed runs left: staging and set folders other than the
    current one and links of names no set has.

    Where the file system has no symbolic links (FAT/exFAT, Windows without developer
    mode), the files are renamed into place one by one instead: each rename is atomic,
    but a kill during the renames can leave products of both sets.

    ``write`` may be called from several threads; memory stays flat whatever the raster
    size (the windows ahead, and the overview tiles waiting, above).
    """

    def __init__(self, out_dir, grid, specs: Mapping[str, ProductSpec], tags: Mapping[str, object],
                 overwrite: bool = False, json_files=(), extra_files=(), progress=None,
                 compress: str = DEFAULT_COMPRESS):
        if compress not in COMPRESSIONS:
            raise ValueError(f"unknown compression {compress!r} (use {', '.join(COMPRESSIONS)})")
        _silence_libtiff_stderr()
        self.compress = compress
        self.out_dir = Path(out_dir)
        self.progress = progress
        self.grid = grid
        self.specs = dict(specs)
        self.tags = {str(k): str(v) for k, v in tags.items()}
        self.json_files = tuple(json_files)
        self.extra_files = tuple(extra_files)
        for name in (*self.specs, *self.json_files, *self.extra_files):
            if not name or Path(name).name != name or name.startswith(".snowmap"):
                raise ValueError(f"product or file name {name!r} is not a plain file name")
        # A failed first run removes the folders it created: no output, no folder either.
        self._created = [p for p in (self.out_dir, *self.out_dir.parents) if not p.exists()]
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise self._unwritable(exc.strerror) from None
        if not self.out_dir.is_dir() or not os.access(self.out_dir, os.W_OK | os.X_OK):
            raise self._unwritable("permission denied")
        self.overwrite = overwrite
        self._check_final_names()
        self._run_lock = filelock.FileLock(self.out_dir / LOCK_FILE, timeout=0)
        try:
            self._run_lock.acquire()
        except filelock.Timeout:
            raise UserError(f"output folder '{self.out_dir}' is being written by another snowmap "
                            f"run; wait for it to end or choose another output folder") from None
        except OSError as exc:
            raise self._unwritable(exc.strerror) from None
        try:
            self._check_final_names()  # again: a run that just ended may have committed
            self._remove_leftovers()
        except BaseException:
            self._release_lock()
            raise
        self._lock = threading.Lock()
        self._staging: Path | None = None
        self._links = True
        self._datasets: dict[str, object] = {}
        # The overview levels, computed from the windows as they are written, in one file
        # per level and dtype with a band per product of that dtype (few open files: each
        # holds a compressor and a tile buffer). A product leaves ``_streamed`` once a
        # window is not aligned on the coarsest level's cells: its overviews are then
        # computed from its staged band at the end.
        self._overviews = _overview_count(grid.width, grid.height)
        groups: dict[str, list[str]] = {}
        for name, spec in self.specs.items():
            groups.setdefault(spec.dtype, []).append(name)
        self._band = {name: (dtype, band) for dtype, names in groups.items()
                      for band, name in enumerate(names, 1)}
        self._levels: dict[str, list] = {}     # dtype -> open level files (GDAL's compressions)
        self._unfinished = {dtype: len(names) for dtype, names in groups.items()}
        self._streamed = set(self.specs) if self._overviews else set()
        self._written = dict.fromkeys(self.specs, 0)
        self._range: dict[str, tuple[float, float]] = {}
        self._pool: ThreadPoolExecutor | None = None  # finishing the rasters
        self._jobs: dict[str, object] | None = None
        # The assembled compressions: every tile encoded as its windows come, into
        # ``<name>.tiles`` (a :class:`_TileStore`): the full-resolution ones of windows on
        # the tile grid (the staged band holds only the others: it is sparse), and each
        # overview tile once the windows covering it are written.
        self._assembled = compress in ASSEMBLED
        self._stores: dict[str, _TileStore] = {}
        self._product_locks = {name: threading.Lock() for name in self.specs}  # its staged band
        # The windows handed to the writer threads: bytes not written yet, the first failure.
        self._writers: ThreadPoolExecutor | None = None
        self._ahead = threading.Condition()
        self._ahead_bytes = 0
        self._failure: BaseException | None = None
        self._synced: set[Path] = set()  # COGs fsynced already
        self._templates: dict[str, object] = {}  # name -> future of its COG's header

    @property
    def paths(self) -> dict[str, Path]:
        """Final path of every file of the set: products by name, styles as ``<name>.qml``."""
        paths = {}
        for name in self.specs:
            paths[name] = self.out_dir / f"{name}.tif"
            paths[f"{name}.qml"] = self.out_dir / f"{name}.qml"
        for name in (*self.json_files, *self.extra_files):
            paths[name] = self.out_dir / name
        return paths

    @property
    def _link_names(self) -> list[str]:
        """Every final name: the files of the set and the categorical products' sidecars."""
        names = [path.name for path in self.paths.values()]
        return names + [f"{name}.tif.aux.xml" for name, spec in self.specs.items()
                        if spec.categorical]

    def _check_final_names(self) -> None:
        for name in self._link_names:
            path = self.out_dir / name
            if path.is_dir() and not path.is_symlink():
                raise UserError(f"output path '{path}' is a folder, not a file; move it away or "
                                f"choose another output folder")
        if self.overwrite:
            return
        for path in self.paths.values():
            if os.path.lexists(path):
                raise UserError(f"output file '{path}' exists; use --overwrite to replace it")
        if os.path.lexists(self.out_dir / CURRENT):
            raise UserError(f"output folder '{self.out_dir}' holds the outputs of an earlier run; "
                            f"use --overwrite to replace them")

    def _remove_leftovers(self) -> None:
        """Remove what killed runs left (called holding the lock, so no run is live)."""
        current = _link_target(self.out_dir / CURRENT)
        names = _set_names(self.out_dir / current) if current else set()
        for entry in os.scandir(self.out_dir):
            name = entry.name
            try:
                if name.startswith(STAGING_PREFIX) or (name.startswith(SET_PREFIX)
                                                       and name != current):
                    shutil.rmtree(entry.path)
                elif name.startswith(LINK_PREFIX) or name.startswith(CURRENT + "."):
                    os.unlink(entry.path)
                elif name not in names and _is_our_link(entry.path):
                    os.unlink(entry.path)  # a name of a set that was never committed
            except OSError as exc:
                log.warning("%s: a killed run's leftover, not removed (%s)", entry.path,
                            exc.strerror)

    def __enter__(self):
        try:
            self._staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.out_dir))
        except OSError as exc:
            self._release_lock()
            raise self._unwritable(exc.strerror) from None
        try:
            self._links = _symlinks_work(self._staging)
            sizes = _level_sizes(self.grid.width, self.grid.height, self._overviews)
            for name, spec in self.specs.items():
                self._datasets[name] = self._open_staged(name, spec)
                if self._assembled:
                    self._stores[name] = _TileStore(self._staging / f"{name}.tiles", spec.dtype,
                                                    sizes)
            self._writers = ThreadPoolExecutor(WRITERS, thread_name_prefix="snowmap-write")
            if self._assembled:  # the COGs' headers, while the first windows are computed
                self._templates = {name: self._writers.submit(self._make_template, name, spec)
                                   for name, spec in self.specs.items()}
            if not self._assembled:
                for dtype, count in self._unfinished.items():
                    self._levels[dtype] = self._open_levels(dtype, count)
        except BaseException as exc:
            self._discard()
            self._release_lock(remove_file=bool(self._created))
            self._remove_created_folders()
            if isinstance(exc, WRITE_ERRORS):
                raise self._failed(exc) from None
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        committed = False
        try:
            if exc_type is None:
                try:
                    self._commit()
                except WRITE_ERRORS as error:
                    raise self._failed(error) from None
                committed = True
            elif isinstance(exc, OSError) and self._is_output_fault(exc):
                # The caller's own staged files (summary.json, fig5.png) hit the disk too.
                raise self._failed(exc) from None
        finally:
            self._discard()
            self._release_lock(remove_file=not committed and bool(self._created))
            if not committed:
                self._remove_created_folders()
        return False

    def _is_output_fault(self, exc: OSError) -> bool:
        """Whether an error raised inside the ``with`` block is this folder's: a full or
        failing disk, or a file of the staging folder."""
        if exc.errno in _DISK_ERRNOS:
            return True
        staging = os.fspath(self._staging) if self._staging is not None else None
        return bool(staging and exc.filename and os.fspath(exc.filename).startswith(staging))

    def _release_lock(self, remove_file: bool = False) -> None:
        self._run_lock.release()
        if remove_file:  # a folder this run created and now removes: no lock left in it
            with contextlib.suppress(OSError):
                (self.out_dir / LOCK_FILE).unlink()

    def _remove_created_folders(self) -> None:
        for folder in self._created:  # the output folder first, then its new parents
            try:
                folder.rmdir()
            except OSError:  # not empty (or gone): leave it and those above it
                return

    def write(self, name: str, window, array) -> None:
        """Write one window of product ``name``; NaN becomes the band's nodata value.

        The window is written on a writer thread after this returns: ``array`` must not
        be changed afterwards. A failure of an earlier window is raised here (or at the
        commit)."""
        spec = self.specs[name]
        if self._jobs is not None:
            raise RuntimeError(f"{name}: written after rasters_written()")
        values = np.asarray(array)
        if values.shape != (int(window.height), int(window.width)):
            raise ValueError(f"{name}: array shape {values.shape} does not match {window}")
        if values.dtype.kind == "f" and np.dtype(spec.dtype).kind != "f":
            raise TypeError(f"{name}: float array for an integer band ({spec.dtype})")
        size = values.nbytes  # held until its window is written
        with self._ahead:
            while (self._failure is None and self._ahead_bytes
                   and self._ahead_bytes + size > WRITE_AHEAD_BYTES):
                self._ahead.wait()
            if self._failure is None:
                self._ahead_bytes += size
        self._raise_failure()
        try:
            _step(f"write {name}")
            future = self._writers.submit(self._write_window, name, spec, window, values)
        except BaseException as exc:
            self._window_done(size, None)
            if isinstance(exc, WRITE_ERRORS):
                raise self._failed(exc) from None
            raise
        future.add_done_callback(functools.partial(self._window_done, size))

    def _window_done(self, size, future) -> None:
        with self._ahead:
            self._ahead_bytes -= size
            if future is not None and not future.cancelled() \
                    and future.exception() is not None and self._failure is None:
                self._failure = future.exception()
            self._ahead.notify_all()

    def _raise_failure(self) -> None:
        """Raise the first failure of a window written on a writer thread, if any."""
        failure = self._failure
        if failure is None:
            return
        if isinstance(failure, WRITE_ERRORS):
            raise self._failed(failure) from None
        raise failure

    def _drain(self, cancel: bool = False) -> None:
        """Wait for the windows handed to the writer threads; ``cancel`` (or after a
        failure): the ones not started are dropped."""
        if self._writers is not None:
            self._writers.shutdown(wait=True, cancel_futures=cancel or self._failure is not None)
            self._writers = None

    def _write_window(self, name, spec, window, values) -> None:
        """Write one window (on a writer thread): its nodata and range, its full-resolution
        tiles, its share of every overview level."""
        values = values.astype(spec.dtype, copy=False)
        if values.dtype.kind == "f" and not math.isnan(spec.nodata):
            values = np.where(np.isnan(values), values.dtype.type(spec.nodata), values)
        if not spec.categorical:
            self._update_range(name, values, spec)
        store = self._stores.get(name)
        tiles = self._window_tiles(window, values) if store is not None else None
        if tiles is None:
            with self._product_locks[name]:
                self._datasets[name].write(values, 1, window=window)
        elif len(tiles) > BIG_WINDOW_TILES:
            # A window far larger than a block (a route's travel-time map is one window)
            # would be encoded on this one thread: its tiles go to threads of their own.
            with ThreadPoolExecutor(ENCODERS, thread_name_prefix="snowmap-encode") as pool:
                for start in range(0, len(tiles), ENCODE_AHEAD):
                    part = tiles[start:start + ENCODE_AHEAD]
                    encoded = pool.map(encode_tile, [t for _, t in part], [self.compress] * len(part))
                    for (cell, _), data in zip(part, encoded):
                        store.append(0, cell, data)
        else:
            for cell, tile in tiles:
                store.append(0, cell, encode_tile(tile, self.compress))
        # Once a product's overviews come from its staged band, its windows need no halving.
        pieces = self._overview_pieces(window, values, spec) if name in self._streamed else None
        if pieces is None:
            with self._lock:
                self._streamed.discard(name)
        elif store is not None:
            for k, piece in enumerate(pieces, 1):
                for cell, tile in store.fill(k, int(window.col_off) >> k,
                                             int(window.row_off) >> k, piece):
                    store.append(k, cell, encode_tile(tile, self.compress))
        else:
            with self._lock:  # the level files hold a band per product of a dtype
                if name in self._streamed:
                    dtype, band = self._band[name]
                    for k, (out, piece) in enumerate(zip(self._levels[dtype], pieces), 1):
                        out.write(piece, band, window=Window(int(window.col_off) >> k,
                                                             int(window.row_off) >> k,
                                                             piece.shape[1], piece.shape[0]))
        with self._lock:
            self._written[name] += values.size

    def write_json(self, filename: str, obj) -> None:
        """Stage a JSON file declared in ``json_files``; it is committed with the rasters."""
        if filename not in self.json_files:
            raise ValueError(f"{filename!r} was not declared in json_files")
        write_json_atomic(self._staging / filename, obj)

    def staged_path(self, filename: str) -> Path:
        """Where to write an extra file declared in ``extra_files`` before the commit."""
        if filename not in self.extra_files:
            raise ValueError(f"{filename!r} was not declared in extra_files")
        return self._staging / filename

    def value_range(self, name: str) -> tuple[float, float] | None:
        """(min, max) of the valid values of a continuous product: of every window once
        :meth:`rasters_written` has returned (the windows are written on threads, so
        before it, of those written so far)."""
        return self._range.get(name)

    def style(self, name: str) -> str:
        """The QGIS style (``.qml`` text) product ``name`` gets, from its
        :meth:`value_range`."""
        return self._style(name, self.specs[name])

    def _unwritable(self, reason) -> UserError:
        return UserError(f"output folder '{self.out_dir}' cannot be written ({reason})")

    def _failed(self, exc) -> OutputError:
        while exc.__cause__ is not None:  # GDAL's first error says most
            exc = exc.__cause__
        reason = getattr(exc, "strerror", None) or str(exc).strip().splitlines()[0]
        if getattr(exc, "filename", None):
            reason = f"{reason}: {exc.filename}"
        with contextlib.suppress(OSError):
            # GDAL's message for a full disk is "Write error at scanline 0": say why.
            if getattr(exc, "errno", None) not in _DISK_ERRNOS and \
                    shutil.disk_usage(self.out_dir).free < FULL_DISK_BYTES:
                reason = f"{reason}; the disk is full"
        return OutputError(f"output folder '{self.out_dir}': writing the outputs failed "
                           f"({reason}); nothing was replaced")

    def _open_staged(self, name, spec, path=None):
        """The staged band of product ``name`` (at ``path``: another file of its metadata)."""
        options = {**STAGING_OPTIONS, **self._staging_options()}
        if self._assembled:  # a tile no window wrote here (it was streamed) takes no space
            options["sparse_ok"] = True
        path = path or self._staging / f"{name}.staged.tif"
        ds = rasterio.open(path, "w", width=self.grid.width,
                           height=self.grid.height, count=1, dtype=spec.dtype, nodata=spec.nodata,
                           crs=self.grid.crs, transform=self.grid.transform, **options)
        ds.set_band_description(1, spec.description)
        ds.set_band_unit(1, spec.units)
        ds.update_tags(**self.tags, product=name)
        if spec.categorical:
            names = {str(code): name for code, name in sorted(spec.categories.items())}
            ds.update_tags(1, CATEGORIES=json.dumps(names))
        if spec.bits:
            ds.update_tags(1, BITS=json.dumps({str(value): flag for value, flag in spec.bits}))
        if spec.colors:
            ds.write_colormap(1, dict(spec.colors))
        return ds

    def _staging_options(self) -> dict:
        raw = self.grid.width * self.grid.height * sum(np.dtype(s.dtype).itemsize
                                                       for s in self.specs.values())
        return STAGING_COMPRESSED if raw > STAGING_RAW_MAX else {}

    def _level_paths(self, dtype) -> list[Path]:
        return [self._staging / f"{STAGING_PREFIX}overviews-{dtype}-{k}.tif"
                for k in range(1, self._overviews + 1)]

    def _open_levels(self, dtype, bands) -> list:
        """The overview files of the products of ``dtype``, written as their windows are.

        Their nodata is the products' when all of them share one, so that a tile no window
        wrote reads back as nodata, not as 0 (the pixel counts of ``rasters_written``
        catch a missing window too)."""
        nodata = [s.nodata for s in self.specs.values() if s.dtype == dtype]
        shared = all(math.isnan(v) for v in nodata) or len(set(nodata)) == 1
        fill = {"nodata": nodata[0]} if nodata and shared else {}
        sizes = _level_sizes(self.grid.width, self.grid.height, self._overviews)
        levels = []
        try:
            for k, (path, (w, h)) in enumerate(zip(self._level_paths(dtype), sizes), 1):
                tile = max(16, TILE >> (k - 1))
                levels.append(rasterio.open(
                    path, "w", width=w, height=h, count=bands, dtype=dtype, crs=self.grid.crs,
                    transform=self.grid.transform @ Affine.scale(2 ** k), blockxsize=tile,
                    blockysize=tile, **fill, **LEVEL_OPTIONS, **self._staging_options()))
        except BaseException:
            for ds in levels:
                with contextlib.suppress(*WRITE_ERRORS):
                    ds.close()
            raise
        return levels

    def _overview_pieces(self, window, values, spec) -> list[np.ndarray] | None:
        """The overview levels of one window, or None when the window does not cover
        whole cells of the coarsest level (its cells would take pixels of other windows)."""
        if not self._overviews:
            return []
        unit = 1 << self._overviews
        col, row = int(window.col_off), int(window.row_off)
        width, height = values.shape[1], values.shape[0]
        if col % unit or row % unit or (width % unit and col + width != self.grid.width) \
                or (height % unit and row + height != self.grid.height):
            return None
        pieces = []
        for _ in range(self._overviews):
            values = _halve(values, spec)
            pieces.append(values)
        return pieces

    def _window_tiles(self, window, values) -> list | None:
        """The full-resolution tiles of one window, [((row, col), tile)] (edge tiles
        padded), or None when the window is not on the tile grid."""
        col, row = int(window.col_off), int(window.row_off)
        height, width = values.shape
        if col % TILE or row % TILE or (width % TILE and col + width != self.grid.width) \
                or (height % TILE and row + height != self.grid.height):
            return None
        return [(((row + y) // TILE, (col + x) // TILE), full_tile(values[y:y + TILE, x:x + TILE], TILE))
                for y in range(0, height, TILE) for x in range(0, width, TILE)]

    def _finished(self, name) -> None:
        """A product is converted (or failed): the last of its dtype frees their overviews."""
        dtype = self.specs[name].dtype
        with self._lock:
            self._unfinished[dtype] -= 1
            last = self._unfinished[dtype] == 0
        if last:
            for path in self._level_paths(dtype):
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()

    def _update_range(self, name, values, spec):
        if values.dtype.kind == "f" and math.isnan(spec.nodata):
            # fmin/fmax skip NaN without a copy; an infinity needs the slow path below
            lo, hi = float(np.fmin.reduce(values, axis=None)), float(np.fmax.reduce(values, axis=None))
            if math.isnan(lo):
                return  # no valid value
        else:
            lo = hi = math.inf
        if math.isinf(lo) or math.isinf(hi):
            valid = values[np.isfinite(values) & (values != spec.nodata)]
            if valid.size == 0:
                return
            lo, hi = float(valid.min()), float(valid.max())
        with self._lock:
            if name in self._range:
                lo, hi = min(lo, self._range[name][0]), max(hi, self._range[name][1])
            self._range[name] = (lo, hi)

    def rasters_written(self) -> None:
        """Say that every window of every product is written: the rasters are finished
        (overviews, COGs, checks) on background threads from now on, while the caller
        writes its other files (a summary, a figure); the commit waits for them. Calling
        it is optional: the commit starts them otherwise."""
        if self._jobs is not None:
            return
        try:
            self._start_finishing()
        except WRITE_ERRORS as exc:
            raise self._failed(exc) from None

    def _start_finishing(self):
        self._drain()
        self._raise_failure()
        self._close_staged()
        total = self.grid.width * self.grid.height
        for name, count in self._written.items():
            if count != total:
                raise RuntimeError(f"product {name}: {count} of {total} pixels written")
        for name in self.specs:
            # GDAL writes the last blocks when a file is closed, and a full disk there is
            # only logged: a tile it could not write would read back as zeros.
            dtype, band = self._band[name]
            # The tiles streamed to <name>.tiles are not in the staged band.
            streamed = self._stores[name].index[0] if self._assembled else {}
            files = [(self._staging / f"{name}.staged.tif", 1, streamed)]
            if name in self._streamed and not self._assembled:
                files += [(path, band, ()) for path in self._level_paths(dtype)]
            for staged, bidx, streamed in files:
                with rasterio.open(staged) as ds:
                    if problem := _tile_outside(ds, staged.stat().st_size, bidx, streamed):
                        raise OSError(f"staged band {name}: {problem}")
        # Several products at a time: the single-threaded stretches of one (its overviews,
        # GDAL's layout) leave the cores to the others. The widest types start first.
        order = sorted(self.specs, key=lambda n: -np.dtype(self.specs[n].dtype).itemsize)
        self._pool = ThreadPoolExecutor(max_workers=COG_CONVERSIONS)
        self._jobs = {name: self._pool.submit(self._to_cog, name, self.specs[name],
                                              self._staging / f"{name}.tif") for name in order}

    def _commit(self):
        if self._jobs is None:
            self._start_finishing()
        for name in self.specs:  # a first failure in the products' order
            self._jobs[name].result()
            if self.progress is not None:
                self.progress(name)
        self._stop_finishing()
        for name, spec in self.specs.items():
            (self._staging / f"{name}.qml").write_text(self._style(name, spec), encoding="utf-8")
        _step("verified")
        for path in self._staging.iterdir():
            if path not in self._synced:
                _fsync(path)
        if self._links:
            self._commit_by_link()
        else:
            self._commit_by_renames()
        _step("cleaned")

    def _commit_by_link(self):
        """Make the staging folder the current set with one atomic rename (see Notes)."""
        suffix = self._staging.name[len(STAGING_PREFIX):]
        set_dir = self.out_dir / f"{SET_PREFIX}{suffix}"
        os.rename(self._staging, set_dir)
        self._staging = set_dir
        _fsync(self.out_dir)
        _step("set")
        previous = _link_target(self.out_dir / CURRENT)
        shown = _set_names(self.out_dir / previous) if previous else set()
        added = []  # links of names the previous set lacks: removed again on a failure
        plain = []  # plain files (an older snowmap's, a user's): replaced after the switch
        try:
            for name in self._link_names:
                final = self.out_dir / name
                target = f"{CURRENT}/{name}"
                if final.is_symlink() and os.readlink(final) == target:
                    continue
                if os.path.lexists(final) and not final.is_symlink():
                    plain.append(final)
                    continue
                _replace_with_link(self.out_dir / f"{LINK_PREFIX}{suffix}", target, final)
                if name not in shown:
                    added.append(final)
                _step(f"linked {name}")
            _fsync(self.out_dir)
            _replace_with_link(self.out_dir / f"{CURRENT}.{suffix}", set_dir.name,
                               self.out_dir / CURRENT)
        except BaseException:
            if _link_target(self.out_dir / CURRENT) != set_dir.name:  # not switched after all
                for link in added:
                    with contextlib.suppress(OSError):
                        link.unlink()
            raise
        self._staging = None  # committed: the set folder is no longer ours to discard
        _step("switched")
        # The new set is in place; what follows only tidies, and a failure is a warning.
        try:
            for final in plain:
                _replace_with_link(self.out_dir / f"{LINK_PREFIX}{suffix}",
                                   f"{CURRENT}/{final.name}", final)
            _fsync(self.out_dir)
            if previous and previous != set_dir.name and previous.startswith(SET_PREFIX):
                shutil.rmtree(self.out_dir / previous)
            keep = set(self._link_names)
            for entry in os.scandir(self.out_dir):
                if entry.name not in keep and _is_our_link(entry.path):
                    os.unlink(entry.path)  # a file of the previous set this one lacks
            for name, spec in self.specs.items():
                if not spec.categorical:  # a stale sidecar would lend the band old categories
                    with contextlib.suppress(FileNotFoundError):
                        (self.out_dir / f"{name}.tif.aux.xml").unlink()
            if self.overwrite:
                self._delete_stale_products()
        except OSError as exc:
            log.warning("%s: the previous outputs were not all removed (%s)", self.out_dir,
                        exc.strerror)

    def _commit_by_renames(self):
        """Rename the finished files into place one by one (no symbolic links here)."""
        renames = []  # (staged file or None to delete, final path); each .tif goes last
        for name in self.specs:
            cog = self._staging / f"{name}.tif"
            aux = cog.with_name(cog.name + ".aux.xml")
            renames.append((self._staging / f"{name}.qml", self.out_dir / f"{name}.qml"))
            # Without a new sidecar, a stale one would lend the band old category names.
            renames.append((aux if aux.exists() else None, self.out_dir / aux.name))
            renames.append((cog, self.out_dir / cog.name))
        renames += [(self._staging / name, self.out_dir / name)
                    for name in (*self.json_files, *self.extra_files)
                    if (self._staging / name).exists()]
        for staged, final in renames:
            if staged is not None:
                os.replace(staged, final)
                _step(f"linked {final.name}")
            else:
                with contextlib.suppress(FileNotFoundError):
                    final.unlink()
        _step("switched")
        if self.overwrite:
            # Last, after the new set is in place: a product of an earlier run that this one
            # does not write (another chain choice, another vehicle kind) would pass for it.
            self._delete_stale_products()
        _fsync(self.out_dir)

    def _delete_stale_products(self) -> None:
        """Delete the GeoTIFFs of earlier sets that this set does not write (each tagged
        ``product`` = its name, as every set writes them), then their style and sidecar.
        The new set is already committed: a file that cannot be deleted is a warning."""
        for tif in sorted(self.out_dir.glob("*.tif")):
            if tif.stem in self.specs or tif.is_symlink() or not _is_product(tif):
                continue
            try:
                tif.unlink()
            except OSError as exc:
                log.warning("%s: an earlier run's product, not deleted (%s)", tif, exc.strerror)
                continue
            for sidecar in (tif.with_suffix(".qml"), tif.with_name(tif.name + ".aux.xml")):
                with contextlib.suppress(OSError):
                    sidecar.unlink()

    def _to_cog(self, name, spec, cog):
        staged = self._staging / f"{name}.staged.tif"
        source = self._staging / f"{name}.vrt"
        own = []  # files of this product alone
        try:
            if name not in self._streamed:  # from the staged band
                store = self._stores.get(name)
                streamed = (_stored_overlay(store.path, store.index[0], spec.dtype, self.compress)
                            if store is not None and store.index[0] else None)
                own = _write_overviews(staged, spec, self._overviews, streamed)
                bands = [(path, 1) for path in own]
            elif self._assembled:  # encoded as the windows came, in <name>.tiles
                bands = None
            else:  # computed from the windows, in the level files
                dtype, band = self._band[name]
                bands = [(path, band) for path in self._level_paths(dtype)]
            if self._assembled:
                own += self._assemble(name, staged, bands, cog)
            else:
                # GDAL copies an overview's whole dataset: a one-band VRT of each level
                levels = [_band_vrt(path, band, self._staging / f"{name}.ovr{k}.vrt")
                          for k, (path, band) in enumerate(bands, 1)]
                own += levels
                _source_vrt(staged, source, spec.categories, levels)
                rasterio.shutil.copy(source, cog, driver="COG", **self._cog_options(spec))
        finally:
            for path in (source, staged, *own):  # free the disk before the next product
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
            self._finished(name)
        _step(f"converted {name}")
        self._verify(name, spec, cog)
        _fsync(cog)  # now, on this thread, while other products are compressed
        self._synced.add(cog)

    def _cog_options(self, spec) -> dict:
        options = {**COG_OPTIONS, **COMPRESSIONS[self.compress]}
        if np.dtype(spec.dtype).kind == "f" and self.compress != "none":
            options["PREDICTOR"] = "FLOATING_POINT"
        # AUTO takes the source's overviews as they are; NONE where there are none.
        options["OVERVIEWS"] = "AUTO" if self._overviews else "NONE"
        return options

    def _make_template(self, name, spec) -> list[Path]:
        """GDAL's COG of product ``name`` without its tiles (the header the COG gets), from
        a band of its metadata alone (no pixel: GDAL finds every tile empty); made on a
        writer thread while the first windows are computed. The files it made, the
        template first."""
        source = self._staging / f"{name}.header.tif"
        self._open_staged(name, spec, source).close()
        vrt = self._staging / f"{name}.vrt"
        template = self._staging / f"{name}.template.tif"
        made = [template, source, vrt, *_source_vrt(source, vrt, spec.categories, [], empty=True)]
        rasterio.shutil.copy(vrt, template, driver="COG", SPARSE_OK=True, **self._cog_options(spec))
        return made

    def _assemble(self, name, staged, bands, cog) -> list[Path]:
        """Write ``cog`` with :func:`snowmap.io.cog.assemble_cog`: the header is GDAL's
        (:meth:`_make_template`); the tiles are the product's :class:`_TileStore`'s,
        copied as they are, and those of the staged band and of the overview bands
        ``bands`` (``(path, band)`` each, largest first; None: every overview is in the
        store), encoded here; the files it made."""
        made = self._templates[name].result()
        template = made[0]
        store = self._stores[name]
        made.append(store.path)
        with contextlib.ExitStack() as stack:
            levels = []
            for path, band in [(staged, 1), *(bands or [])]:
                ds = stack.enter_context(rasterio.open(path))
                fd = os.open(path, os.O_RDONLY)
                stack.callback(os.close, fd)
                levels.append(_level_tiles(ds, band, fd))
            fd = os.open(store.path, os.O_RDONLY)
            stack.callback(os.close, fd)
            if store.index[0]:
                levels[0] = functools.partial(_streamed_tile, store.index[0], fd, levels[0])
            if bands is None:
                levels += [functools.partial(_stored_tile, index, fd) for index in store.index[1:]]
            assemble_cog(template, cog, levels, self.compress)
        sidecar = template.with_name(template.name + ".aux.xml")  # the category names
        if sidecar.exists():
            os.replace(sidecar, cog.with_name(cog.name + ".aux.xml"))
        return made

    def _verify(self, name, spec, cog):
        """Check a finished COG: GDAL can report success on a full disk and leave a
        truncated file, which must never be committed. Every tile of every level must lie
        within the file, and the last one (the end of the file) must decode. Reading it
        all back would only read the page cache GDAL has just written."""
        size = cog.stat().st_size
        with rasterio.open(cog) as ds:
            problem = None
            if (ds.width, ds.height, ds.count) != (self.grid.width, self.grid.height, 1):
                problem = f"{ds.width} x {ds.height} x {ds.count} pixels"
            elif ds.dtypes[0] != spec.dtype or ds.crs != self.grid.crs:
                problem = f"type {ds.dtypes[0]}, CRS {ds.crs}"
            elif ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") != "COG":
                problem = "not a cloud-optimized layout"
            else:
                problem = _tile_outside(ds, size)
                *_, (_, last) = ds.block_windows(1)
                ds.read(1, window=last)
            levels = len(ds.overviews(1))
        for level in range(levels):
            if problem is None:
                with rasterio.open(cog, overview_level=level) as ds:
                    problem = _tile_outside(ds, size)
        if problem is not None:
            raise OutputError(f"output file '{self.out_dir / cog.name}': the written COG does "
                              f"not read back ({problem}); nothing was replaced")

    def _style(self, name, spec):
        if spec.categorical:
            colors = spec.colors or {}
            entries = [(code, colors.get(code, (128, 128, 128, 255)), label)
                       for code, label in sorted(spec.categories.items())]
            return paletted_qml(entries)
        if spec.bitmask:
            return bitmask_qml(spec.bits)
        group = [other for other, s in self.specs.items()
                 if other == name or (spec.style_group is not None and s.style_group == spec.style_group)]
        ranges = [self._range[other] for other in group if other in self._range]
        vmin, vmax = (min(r[0] for r in ranges), max(r[1] for r in ranges)) if ranges else (None, None)
        return pseudocolor_qml(ramp_stops(spec.ramp, vmin, vmax, spec.units))

    def _close_staged(self):
        """Close every staged file (GDAL writes its last blocks then), then raise the
        first failure."""
        self._drain()
        datasets, self._datasets = self._datasets, {}
        levels, self._levels = [ds for files in self._levels.values() for ds in files], {}
        failure = None
        for ds in [*datasets.values(), *levels, *self._stores.values()]:
            try:
                ds.close()
            except WRITE_ERRORS as exc:
                failure = failure or exc
        if failure is not None:
            raise failure

    def _stop_finishing(self):
        """Wait for the rasters being finished (the ones not started are not)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _discard(self):
        try:
            # The threads stopped before the files go; a second interrupt while they stop
            # still removes the staging folder.
            self._stop_finishing()
            self._drain(cancel=True)
            with contextlib.suppress(*WRITE_ERRORS):  # the files are deleted anyway
                self._close_staged()
        finally:
            staging, self._staging = self._staging, None
            # An interrupt right after the switch: the folder is the committed set, keep it.
            if staging is not None and _link_target(self.out_dir / CURRENT) != staging.name:
                shutil.rmtree(staging, ignore_errors=True)


def _tile_outside(ds, file_size: int, bidx: int = 1, elsewhere=()) -> str | None:
    """Which tile of band ``bidx`` of a GeoTIFF level (``ds``) is missing or ends past
    ``file_size``, if any; the tiles (row, col) in ``elsewhere`` are not looked for."""
    height, width = ds.block_shapes[bidx - 1]
    for row in range(-(-ds.height // height)):
        for col in range(-(-ds.width // width)):
            if (row, col) in elsewhere:
                continue
            offset = ds.get_tag_item(f"BLOCK_OFFSET_{col}_{row}", "TIFF", bidx=bidx)
            size = ds.get_tag_item(f"BLOCK_SIZE_{col}_{row}", "TIFF", bidx=bidx)
            if not offset or not size or int(offset) + int(size) > file_size:
                return f"tile {row}, {col} of the {ds.width} x {ds.height} level is cut off"
    return None


def _is_product(tif: Path) -> bool:
    """Whether a GeoTIFF was written by an :class:`OutputSet` (its ``product`` tag is its name)."""
    try:
        with warnings.catch_warnings():  # a user's plain TIFF has no georeferencing
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(tif) as ds:
                return ds.tags().get("product") == tif.stem
    except rasterio.errors.RasterioError:
        return False  # not a raster GDAL reads: not ours


@functools.cache
def _silence_libtiff_stderr() -> None:
    """Switch off libtiff's default error handler, which prints the I/O errors of GDAL's
    file layer ("_tiffWriteProc: No space left on device", once per block) straight to
    stderr, past GDAL's error handler: the same failure reaches us as a GDAL error and
    becomes the one-line :class:`OutputError`. Where the loaded libtiff cannot be found
    (no /proc/self/maps, i.e. not Linux) the lines stay."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            libraries = {line.split()[-1] for line in maps if "/libtiff" in line}
    except OSError:
        return
    for path in libraries:
        with contextlib.suppress(OSError, AttributeError):
            handler = ctypes.CDLL(path).TIFFSetErrorHandler
            handler.argtypes, handler.restype = [ctypes.c_void_p], ctypes.c_void_p
            handler(None)


def _link_target(path) -> str | None:
    """The target of a symbolic link, None when ``path`` is not one."""
    try:
        return os.readlink(path)
    except OSError:
        return None


def _is_our_link(path) -> bool:
    """Whether ``path`` is a final name's link (``<name> -> .snowmap-current/<name>``)."""
    target = _link_target(path)
    return target is not None and target == f"{CURRENT}/{os.path.basename(path)}"


def _set_names(set_dir: Path) -> set[str]:
    """The final names a set folder serves: its files and each product's sidecar."""
    try:
        files = os.listdir(set_dir)
    except OSError:
        return set()
    return set(files) | {f"{f}.aux.xml" for f in files if f.endswith(".tif")}


def _replace_with_link(tmp: Path, target: str, final: Path) -> None:
    """Point ``final`` at ``target`` atomically: a new link renamed over it."""
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    os.symlink(target, tmp)
    os.replace(tmp, final)


def _symlinks_work(folder: Path) -> bool:
    """Whether the file system of ``folder`` has symbolic links (not FAT, not Windows
    without the privilege)."""
    probe = folder / ".link-probe"
    try:
        os.symlink(".", probe)
    except (OSError, NotImplementedError):
        log.info("%s: no symbolic links on this file system; files are renamed into place "
                 "one by one", folder.parent)
        return False
    probe.unlink()
    return True


def write_json_atomic(path, obj) -> None:
    """Write ``obj`` as strict JSON (NaN refused) to ``path`` via a temporary file and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _band_vrt(path: Path, band: int, vrt: Path) -> Path:
    """Write ``vrt``, a VRT of band ``band`` of the GeoTIFF ``path`` alone; its path."""
    rasterio.shutil.copy(path, vrt, driver="VRT")
    tree = ET.parse(vrt)
    root = tree.getroot()
    for element in root.findall("VRTRasterBand"):
        if element.get("band") == str(band):
            element.set("band", "1")
        else:
            root.remove(element)
    tree.write(vrt, encoding="utf-8")
    return vrt


def _source_vrt(staged, vrt, categories, levels, empty=False):
    """A VRT of ``staged`` with the overview files ``levels`` and, for a categorical band,
    GDAL category names; the COG copy carries both over (GTiff keeps the names in a
    ``.aux.xml`` sidecar: TIFF has no tag for them). ``empty``: without its pixels, and
    with overviews of the COG's level sizes, as empty VRTs too; the VRTs it wrote."""
    rasterio.shutil.copy(staged, vrt, driver="VRT")
    tree = ET.parse(vrt)
    root = tree.getroot()
    band = root.find("VRTRasterBand")
    written = []
    if empty:
        for source in [e for e in band if e.tag.endswith("Source")]:
            band.remove(source)
        width, height = int(root.get("rasterXSize")), int(root.get("rasterYSize"))
        for k, (w, h) in enumerate(_level_sizes(width, height, _overview_count(width, height)), 1):
            level = vrt.with_name(f"{vrt.stem}.empty{k}.vrt")
            dataset = ET.Element("VRTDataset", rasterXSize=str(w), rasterYSize=str(h))
            level_band = ET.SubElement(dataset, "VRTRasterBand", dataType=band.get("dataType"),
                                       band="1")
            if band.find("NoDataValue") is not None:  # so that GDAL finds its tiles empty
                ET.SubElement(level_band, "NoDataValue").text = band.find("NoDataValue").text
            ET.ElementTree(dataset).write(level, encoding="utf-8")
            written.append(level)
        levels = written
    if categories is not None:
        names = ET.SubElement(band, "CategoryNames")
        for code in range(max(categories) + 1):
            ET.SubElement(names, "Category").text = categories.get(code, "")
    for level in levels:
        overview = ET.SubElement(band, "Overview")
        ET.SubElement(overview, "SourceFilename", relativeToVRT="1").text = level.name
        ET.SubElement(overview, "SourceBand").text = "1"
    tree.write(vrt, encoding="utf-8")
    return written


class _TileStore:
    """One product's tiles encoded as its windows come, in one file (``path``) as a COG
    stores them (:func:`snowmap.io.cog.write_tile`), appended from several threads.

    ``index[k]`` is ``{(row, col): (offset, size)}`` of level k's tiles there (0 the full
    resolution). An overview tile is filled in memory by the windows it covers
    (:meth:`fill`) and appended once the last of them is written."""

    def __init__(self, path: Path, dtype: str, sizes: list[tuple[int, int]]):
        self.path = path
        self.dtype = np.dtype(dtype)
        self.sizes = sizes  # (width, height) of each overview level
        self.index: list[dict[tuple[int, int], tuple[int, int]]] = [{} for _ in range(len(sizes) + 1)]
        self._partial: dict[tuple[int, int, int], list] = {}  # (level, row, col) -> [tile, px to go]
        self._end = 0
        self._lock = threading.Lock()
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o644)

    def append(self, level: int, cell: tuple[int, int], data: bytes) -> None:
        with self._lock:
            at = self._end
            self._end += len(data) + 8
        write_tile(self._fd, at, data)  # at its own place: no lock held while writing
        with self._lock:
            self.index[level][cell] = (at, len(data))

    def fill(self, level: int, col: int, row: int, piece: np.ndarray) -> list:
        """Copy ``piece``, the pixels of overview ``level`` from (``row``, ``col``), into
        its tiles; the tiles it completes, [((row, col), tile)] (edge tiles padded)."""
        width, height = self.sizes[level - 1]
        rows, cols = piece.shape
        completed = []
        with self._lock:
            for ty in range(row // TILE, (row + rows - 1) // TILE + 1):
                for tx in range(col // TILE, (col + cols - 1) // TILE + 1):
                    top, left = max(row, ty * TILE), max(col, tx * TILE)
                    bottom, right = min(row + rows, (ty + 1) * TILE), min(col + cols, (tx + 1) * TILE)
                    pixels = min(TILE, height - ty * TILE) * min(TILE, width - tx * TILE)
                    entry = self._partial.get((level, ty, tx))
                    if entry is None and (bottom - top) * (right - left) == pixels:
                        # The whole tile in this piece: encoded from where it is.
                        completed.append(((ty, tx), full_tile(piece[top - row:bottom - row,
                                                                    left - col:right - col], TILE)))
                        continue
                    if entry is None:
                        entry = self._partial[level, ty, tx] = [np.zeros((TILE, TILE), self.dtype),
                                                                pixels]
                    entry[0][top - ty * TILE:bottom - ty * TILE, left - tx * TILE:right - tx * TILE] = \
                        piece[top - row:bottom - row, left - col:right - col]
                    entry[1] -= (bottom - top) * (right - left)
                    if entry[1] == 0:
                        del self._partial[level, ty, tx]
                        completed.append(((ty, tx), entry[0]))
        return completed

    def close(self) -> None:
        self._partial.clear()
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)


def _streamed_tile(index, fd, staged, row, col):
    """Full-resolution tile (row, col): where its window streamed it (``index``: (row,
    col) -> (offset, size) in the file ``fd``), the stored tile, else from ``staged``."""
    if (row, col) not in index:
        return staged(row, col)
    return _stored_tile(index, fd, row, col)


def _stored_tile(index, fd, row, col):
    """Tile (row, col) of a level whose every tile was stored in ``fd`` (``index``)."""
    return Stored(fd, *index[row, col])


def _level_tiles(ds, band, fd):
    """Tile (row, col) of band ``band`` of a staged GeoTIFF ``ds`` (open as ``fd`` too),
    TILE x TILE px. A staged tile of that size, uncompressed, is read from the file as it
    is (a TIFF stores the edge tiles whole too); others are read through GDAL."""
    dtype = np.dtype(ds.dtypes[band - 1])
    if "COMPRESSION" in ds.tags(ns="IMAGE_STRUCTURE") or ds.block_shapes[band - 1] != (TILE, TILE):
        def read(col, row, width, height):
            return ds.read(band, window=Window(col, row, width, height))
        return tiles_of(read, ds.width, ds.height, TILE, 0)
    size = TILE * TILE * dtype.itemsize

    def raw(row, col):
        offset = int(ds.get_tag_item(f"BLOCK_OFFSET_{col}_{row}", "TIFF", bidx=band))
        data = os.pread(fd, size, offset)
        if len(data) != size:
            raise OSError(f"{ds.name}: tile {row}, {col} is cut off")
        return np.frombuffer(data, dtype.newbyteorder("<")).reshape(TILE, TILE)
    return raw


def _overview_count(width: int, height: int) -> int:
    """How many overviews GDAL's COG driver would build: halvings until both sides fit one
    tile. None for a strip one pixel wide or high, which could be decimated along one axis
    only (COG readers reject such overviews)."""
    if min(width, height) < 2:
        return 0
    count = 0
    while width > TILE or height > TILE:
        width, height, count = -(-width // 2), -(-height // 2), count + 1
    return count


def _level_sizes(width: int, height: int, count: int) -> list[tuple[int, int]]:
    """(width, height) of each of ``count`` overview levels, each side halved rounding up
    (as :func:`_halve` halves a band)."""
    sizes = []
    for _ in range(count):
        width, height = -(-width // 2), -(-height // 2)
        sizes.append((width, height))
    return sizes


def _halve(values: np.ndarray, spec: ProductSpec) -> np.ndarray:
    """The next overview of ``values`` (each side halved, rounding up): categorical and
    bitmask bands take the top-left pixel of each 2 x 2 (a code that exists, as GDAL's
    NEAREST), the others the mean of its valid pixels (GDAL's AVERAGE), nodata where none
    is valid."""
    if spec.categorical or spec.bitmask:
        return np.ascontiguousarray(values[::2, ::2])
    out = np.empty((-(-values.shape[0] // 2), -(-values.shape[1] // 2)), values.dtype)
    _mean_2x2(values, float(spec.nodata), values.dtype.kind != "f", out)
    return out


@numba.njit(cache=True, nogil=True)
def _mean_2x2(values, nodata, rounded, out):
    """Mean of the valid pixels (not NaN, not ``nodata``) of each 2 x 2 cell of ``values``
    into ``out`` (a cell cut by the last row or column has fewer); ``nodata`` where none.
    The whole cells first, in a loop without bounds (it vectorises), then the cut ones;
    every cell sums its pixels row by row, left to right."""
    height, width = values.shape
    for i in range(height // 2):
        for j in range(width // 2):
            total = 0.0
            count = 0
            for v in (values[2 * i, 2 * j], values[2 * i, 2 * j + 1],
                      values[2 * i + 1, 2 * j], values[2 * i + 1, 2 * j + 1]):
                if v == v and v != nodata:
                    total += v
                    count += 1
            out[i, j] = _cell_mean(total, count, nodata, rounded)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            if 2 * i + 1 < height and 2 * j + 1 < width:
                continue  # a whole cell, done above
            total = 0.0
            count = 0
            for y in range(2 * i, min(2 * i + 2, height)):
                for x in range(2 * j, min(2 * j + 2, width)):
                    v = values[y, x]
                    if v == v and v != nodata:
                        total += v
                        count += 1
            out[i, j] = _cell_mean(total, count, nodata, rounded)


@numba.njit(cache=True, nogil=True, inline="always")
def _cell_mean(total, count, nodata, rounded):
    if count == 0:
        return nodata
    if rounded:
        return np.rint(total / count)
    return total / count


def _stored_overlay(path: Path, index, dtype, compress):
    """``overlay(values, row)``: the full-resolution tiles stored in ``path`` (``index``:
    (row, col) -> (offset, size)), decoded, put into ``values``, the rows from ``row`` of
    a staged band (which lacks them), in whole rows of tiles."""
    def overlay(values, row):
        height, width = values.shape
        fd = os.open(path, os.O_RDONLY)
        try:
            for ty in range(row // TILE, (row + height - 1) // TILE + 1):
                for tx in range(-(-width // TILE)):
                    if (ty, tx) not in index:
                        continue
                    offset, size = index[ty, tx]
                    data = os.pread(fd, size, offset + 4)  # after its size leader
                    if len(data) != size:
                        raise OSError(errno.EIO, f"{path}: tile {ty}, {tx} is cut off")
                    y, x = ty * TILE - row, tx * TILE
                    h, w = min(TILE, height - y), min(TILE, width - x)
                    values[y:y + h, x:x + w] = decode_tile(data, dtype, compress, TILE)[:h, :w]
        finally:
            os.close(fd)
    return overlay


def _write_overviews(staged: Path, spec: ProductSpec, count: int, streamed=None) -> list[Path]:
    """Write ``count`` overviews of ``staged`` (each half the previous one) to files next
    to it, in one pass over it in strips of rows; their paths, largest first. For a
    product whose windows did not allow computing them as they were written; ``streamed``
    puts the tiles its windows streamed (not in ``staged``) into each strip
    (:func:`_stored_overlay`)."""
    if count == 0:
        return []
    paths = [staged.with_name(f"{staged.stem}.ovr{k}.tif") for k in range(1, count + 1)]
    strip = max(TILE, 2 ** count)  # rows per strip: every level's strip starts on a row
    with rasterio.open(staged) as src:
        sizes = _level_sizes(src.width, src.height, count)
        outs = [rasterio.open(path, "w", width=w, height=h, count=1, dtype=spec.dtype,
                              crs=src.crs, transform=src.transform @ Affine.scale(2 ** level),
                              **LEVEL_OPTIONS)
                for level, (path, (w, h)) in enumerate(zip(paths, sizes), 1)]
        try:
            for row in range(0, src.height, strip):
                values = src.read(1, window=Window(0, row, src.width, min(strip, src.height - row)))
                if streamed is not None:
                    streamed(values, row)
                for level, out in enumerate(outs, 1):
                    values = _halve(values, spec)
                    out.write(values, 1, window=Window(0, row >> level, values.shape[1],
                                                       values.shape[0]))
        finally:
            for out in outs:
                out.close()
    return paths


def _fsync(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
