"""Reading the inputs of a map run onto the depth raster's grid, one window at a time.

:class:`SceneReader` opens the snow depth raster (which defines the output grid) and the
optional density, SWE, DEM, surface and substrate rasters, checks each once (readable,
has a CRS, overlaps the depth raster, not all nodata, values in the declared unit) and
then hands out aligned float arrays per window::

    with SceneReader("depth.tif", density="rho.tif", dem="dem.tif") as scene:
        for window in scene.windows():
            arrays = scene.read(window)   # depth_m, density_kg_m3, slope_rad, ...

Only windows are read, so memory does not grow with the size of the rasters.
"""

from __future__ import annotations

import logging
import math
import os
import re
import threading
import warnings
from typing import NamedTuple

import numpy as np
import rasterio
from pyproj import CRS as ProjCRS
from rasterio._err import CPLE_BaseError
from rasterio.crs import CRS
from rasterio.enums import MaskFlags, Resampling
from rasterio.errors import NotGeoreferencedWarning, RasterioError, RasterioIOError
from rasterio.transform import Affine, array_bounds
from rasterio.vrt import WarpedVRT
from rasterio.warp import transform_bounds
from rasterio.windows import Window

from snowmap.codes import SUBSTRATES, SURFACES
from snowmap.errors import UserError
from snowmap.io.prepare import CLASS_ABSENT, InputRecipe, slope_from_dem
from snowmap.io.slope import nominal_pixel_m, pixel_size_m
from snowmap.physics.snow import ICE_DENSITY_KG_M3, SNOW_CLASSES, snow_class_code, snow_column_valid
from snowmap.units import DENSITY_UNITS, DEPTH_UNITS, SLOPE_MODES, SWE_UNITS, unit_factor

log = logging.getLogger("snowmap")

# Unit plausibility thresholds, chosen by us (not from a paper) so that a real scene in
# the declared unit cannot trip them while the same scene in the other unit always does.
# A tenth of a scene deeper than 20 m, beyond any measured snowpack (about 12 m), is a depth
# in cm or mm; a few percent of artefacts (trees in lidar snow depth) are not. A scene in cm
# trips it unless 90 % of it is under 20 cm, which its values cannot tell from metres
# (the bundled lidar in cm: median 6, 90th percentile 117).
DEPTH_M_P90_MAX = 20.0
# A scene in cm whose deepest pixel is under 5 cm (50 mm in mm) is a scene in m: a real
# map of snow that thin everywhere is not worth mapping, a depth in m always trips it.
DEPTH_LARGEST_MIN = {"cm": 5.0, "mm": 50.0}
DENSITY_KG_M3_MAX_MIN = 1.0   # snow in kg/m^3 always exceeds 1 somewhere; g/cm^3 never does
DENSITY_G_CM3_MEDIAN_MAX = 5.0  # snow in g/cm^3 is at most 0.917
SWE_M_MEDIAN_MAX = 10.0       # a median of 10 m of water equivalent is a SWE in mm
SWE_MM_MAX_MIN = 1.0          # a SWE in mm that never reaches 1 mm is in m

# The checks read a whole file up to SAMPLE_SIDE^2 pixels; a larger one through its
# overviews (decimated to SAMPLE_SIDE a side) or, without overviews, as many of its whole
# blocks as decode about SAMPLE_SIDE^2 pixels (at most SAMPLE_BLOCKS a side, at the
# centres of equal bands of the file, clear of its edges' nodata collars), thinned to
# about SAMPLE_SIDE^2 values when a single block is larger. A bound on pixels decoded,
# not blocks: 8 x 8 blocks of 512 px were every block of a 4096^2 input (0.75 s of a
# run for three inputs); with 512 px blocks it is now 2 x 2 blocks. ~1 Mpx is enough:
# each unit rule compares the sample's percentile, median or largest value with a bound
# a factor 10 to 1000 from what the other unit gives, and the all-nodata check looks at
# every block before it refuses a file whose sample has no valid pixel.
SAMPLE_SIDE = 1024
SAMPLE_BLOCKS = 8

# Same-grid tolerance, in depth-grid pixels, on origin offset and pixel size.
GRID_TOLERANCE_PX = 1e-6
# Largest cosine of the angle between the column and row axes of a grid that still counts
# as perpendicular (1e-9: rounding in a rotated grid's written transform, not a shear).
SHEAR_COS_MAX = 1e-9

# Band units an input file may carry (GDAL band unit type or a "units" band tag), after
# normalisation by _normalise_unit: quantity and factor to its SI unit.
BAND_UNITS = {
    **{name: ("length", 1.0) for name in ("m", "metre", "metres", "meter", "meters")},
    **{name: ("length", 0.01) for name in ("cm", "centimetre", "centimetres", "centimeter",
                                           "centimeters")},
    **{name: ("length", 0.001) for name in ("mm", "millimetre", "millimetres", "millimeter",
                                            "millimeters")},
    **{name: ("length", 0.3048) for name in ("ft", "foot", "feet")},
    "kg/m3": ("density", 1.0), "g/cm3": ("density", 1000.0), "kg/m2": ("areal_mass", 1.0),
}
# The band units each role accepts, with the factor of each quantity to the role's SI unit
# (a SWE in a length unit is a depth of water: 1 mm = 1 kg/m^2).
ROLE_QUANTITIES = {"depth": {"length": 1.0}, "density": {"density": 1.0},
                   "swe": {"length": 1000.0, "areal_mass": 1.0}, "dem": {"length": 1.0}}

CLASS_CODES = {"surface": SURFACES, "substrate": SUBSTRATES}


class InputError(UserError):
    """An input raster is missing, unreadable, off the depth grid or in the wrong unit."""


class Grid(NamedTuple):
    """The output grid, which is the depth raster's."""

    crs: CRS
    transform: Affine
    width: int
    height: int


class _Input(NamedTuple):
    role: str             # depth, density, swe, dem, surface or substrate
    path: str
    dataset: object       # the opened file
    source: object        # the file itself, or a WarpedVRT of it onto the depth grid
    factor: float         # declared unit -> SI


class SceneReader:
    """The inputs of one map run, aligned on the depth raster's grid.

    Parameters
    ----------
    depth : path   snow depth raster; defines the output CRS, transform and shape.
    density : path, optional   snow density raster.
    swe : path, optional   snow water equivalent raster; density = SWE / depth.
    sturm : (class code, day of year), optional   density from depth by Sturm et al.
        (2010) instead. Give at most one of ``density``, ``swe`` and ``sturm``; with
        none, ``read`` returns no ``density_kg_m3`` (a scenario always has one).
    dem : path, optional   elevation raster for the slope; elevations must be in metres
        (horizontal CRS units are converted, see :func:`snowmap.io.slope.pixel_size_m`).
    surface, substrate : path, optional   class rasters with the codes of
        :data:`snowmap.codes.SURFACES` / :data:`snowmap.codes.SUBSTRATES`.
    depth_unit : {"m", "cm", "mm"}
    density_unit : {"kg/m3", "g/cm3"}
    swe_unit : {"mm", "kg/m2", "m"}   (1 mm of water is 1 kg/m^2)
    slope_mode : {"steepest", "level"}   the slope of the steepest ascent from the DEM, or
        level ground everywhere (DEM not read).

    Notes
    -----
    Band 1 of every file is read. Inputs on another grid or CRS are resampled onto the
    depth grid on the fly (:class:`rasterio.vrt.WarpedVRT`; bilinear for depth-like
    rasters and the DEM, nearest for class rasters) and the ``snowmap`` logger says so.

    Each file is checked once when the reader opens, on a sample of about 1 Mpx: the
    whole file when smaller, else its overviews or 64 of its blocks spread over it (cheap
    for huge files, exact for small ones). The unit rules (values that look like another
    unit are an error, never a guess):

    ========  ==============  ============================================
    input     declared        error when the valid values have
    ========  ==============  ============================================
    depth     m               90th percentile > 20 (looks like cm or mm)
    depth     cm / mm         maximum < 5 cm / 50 mm (looks like m)
    density   kg/m3           maximum <= 1.0 (looks like g/cm3)
    density   g/cm3           median > 5 (looks like kg/m3)
    density   either          no value in (0, 917] kg/m^3 after conversion
    swe       m               median > 10 (looks like mm or kg/m2)
    swe       mm, kg/m2       maximum < 1 (looks like m)
    ========  ==============  ============================================

    Nodata (the file's nodata value, NaN, masks, or outside the file's extent) reads as
    NaN; impossible values (negative depth, density above ice) are passed through for
    the kernel to mark invalid. A depth of 0 is snow-free ground: its SWE-derived
    density is NaN, and the caller must treat ``depth_m == 0`` as snow-free, not nodata.
    """

    def __init__(self, depth, density=None, swe=None, dem=None, surface=None, substrate=None,
                 depth_unit="m", density_unit="kg/m3", swe_unit="mm", slope_mode="steepest",
                 sturm=None):
        if sum(x is not None for x in (density, swe, sturm)) > 1:
            raise UserError("give at most one density source: a density raster, a SWE raster "
                            "or a Sturm snow class")
        if slope_mode not in SLOPE_MODES:
            raise UserError(f"slope mode must be 'steepest' or 'level', not {slope_mode!r}")
        depth_factor = unit_factor("depth", depth_unit, DEPTH_UNITS)
        density_factor = unit_factor("density", density_unit, DENSITY_UNITS)
        swe_factor = unit_factor("swe", swe_unit, SWE_UNITS)
        sturm_class, sturm_day = (-1, 0) if sturm is None else sturm
        self.recipe = InputRecipe(depth_unit, density_unit, swe_unit, sturm_class, sturm_day)
        self.slope_mode = slope_mode
        self._lock = threading.Lock()
        self._opened: list[object] = []
        try:
            ds = self._open("depth", depth)
            if _sheared(ds.transform):
                raise InputError(f"depth raster '{os.fspath(depth)}': its geotransform is sheared "
                                 f"(columns and rows not perpendicular), so pixel areas and "
                                 f"slopes are undefined; warp it to a north-up grid first "
                                 f"(gdalwarp)")
            self.grid = Grid(ds.crs, ds.transform, ds.width, ds.height)
            self._depth = _Input("depth", os.fspath(depth), ds, ds, depth_factor)
            _check_band_unit(self._depth, depth_unit)
            _check_depth_unit(self._depth, depth_unit, _sample("depth", depth, ds))
            self._density = self._align("density", density, density_factor,
                                        lambda inp, v: (_check_band_unit(inp, density_unit),
                                                        _check_density_unit(inp, density_unit, v)))
            self._swe = self._align("swe", swe, swe_factor,
                                    lambda inp, v: (_check_band_unit(inp, swe_unit),
                                                    _check_swe_unit(inp, swe_unit, v)))
            self._dem = self._align("dem", dem, 1.0, lambda inp, v: _check_band_unit(inp, "m"))
            self._surface = self._align("surface", surface, 1.0, _check_codes)
            self._substrate = self._align("substrate", substrate, 1.0, _check_codes)
            self._slope_crs = None
            if self._dem is not None and slope_mode == "steepest":
                self._slope_crs = ProjCRS.from_user_input(self.grid.crs)
                try:
                    pixel_size_m(self._slope_crs, self.grid.transform, 0, 1)
                except ValueError as exc:
                    raise InputError(f"depth raster '{self._depth.path}': {exc}") from None
            # Only a correlated Monte Carlo needs it, and it says so where it is missing.
            try:
                self.pixel_m = nominal_pixel_m(self.grid.crs, self.grid.transform,
                                               self.grid.height)
            except ValueError:
                self.pixel_m = math.nan
        except BaseException:
            self.close()
            raise
        self._log_sources(depth_unit, density_unit, swe_unit)

    def _log_sources(self, depth_unit, density_unit, swe_unit) -> None:
        log.info("depth from '%s' (%s) defines the grid %s", self._depth.path, depth_unit,
                 _describe(*self.grid))
        if self._density is not None:
            log.info("density from the density raster '%s' (%s)", self._density.path,
                     density_unit)
        elif self._swe is not None:
            log.info("density = SWE / depth, SWE from '%s' (%s)", self._swe.path, swe_unit)
        elif self.recipe.sturm_class >= 0:
            name = next(k for k, v in SNOW_CLASSES.items() if v == self.recipe.sturm_class)
            log.info("density from depth by Sturm et al. (2010), snow class %s, day %d of the "
                     "snow season", name, self.recipe.sturm_day)
        else:
            log.info("no density source")
        if self._dem is None:
            log.info("slope: level everywhere (no DEM given)")
        elif self.slope_mode == "level":
            log.info("slope: level everywhere (slope mode 'level'; the DEM '%s' is not read)",
                     self._dem.path)
        else:
            log.info("slope: steepest ascent from the DEM '%s' (Horn's 3 x 3 gradient)",
                     self._dem.path)

    @property
    def paths(self) -> dict[str, str]:
        """The file of each given input, by role."""
        inputs = (self._depth, self._density, self._swe, self._dem, self._surface, self._substrate)
        return {inp.role: inp.path for inp in inputs if inp is not None}

    def windows(self, block: int = 1024):
        """Windows of at most ``block`` x ``block`` pixels covering the grid
        (:func:`grid_windows`)."""
        return iter(grid_windows(self.grid.width, self.grid.height, block))

    def read(self, window: Window) -> dict[str, np.ndarray]:
        """The inputs in ``window``, in SI units, as arrays of the window's shape.

        Returns
        -------
        dict with
            ``depth_m`` float64 [m], NaN = nodata;
            ``density_kg_m3`` float64 [kg/m^3], NaN = nodata or no snow column (SWE /
            depth at depth 0);
            ``slope_rad`` float64 [rad], 0 without DEM or in ``level`` mode, NaN where the
            DEM is nodata around the pixel;
            ``surface``, ``substrate`` int8 codes, ``CLASS_ABSENT`` (-1) where no class
            raster gives a value (the caller uses the scenario's value);
            ``origin`` (row, column) of the window in the grid;
            ``pixel_m`` the grid's nominal pixel size [m] (:func:`nominal_pixel_m`).

        Safe to call from several threads: the file reads are serialised (GDAL datasets
        are not thread-safe), the arithmetic is not.
        """
        inputs = (self._depth, self._density, self._swe, self._surface, self._substrate)
        with self._lock:
            raw = {inp.role: _read_float(inp, window) for inp in inputs if inp is not None}
            dem = self._read_dem_halo(window) if self._slope_crs is not None else None
        depth = raw["depth"]
        slope = (np.zeros(depth.shape) if dem is None else
                 slope_from_dem(dem, self._slope_crs, self.grid.transform, int(window.row_off)))
        arrays = self.recipe.prepare(
            depth, slope, density=raw.get("density"), swe=raw.get("swe"),
            surface=_classes(self._surface, raw.get("surface"), depth.shape),
            substrate=_classes(self._substrate, raw.get("substrate"), depth.shape))
        # The window's first grid row and column: the Monte Carlo generator's counters;
        # the grid's pixel size: its correlation lattice's unit.
        arrays["origin"] = (int(window.row_off), int(window.col_off))
        arrays["pixel_m"] = self.pixel_m
        return arrays

    def impossible_input_file(self, window: Window, row: int, col: int) -> str:
        """The file that makes pixel ``(row, col)`` of ``window`` physically impossible (a
        depth outside [0, 50] m, a density outside (0, 917] kg/m^3, a slope of 90 degrees),
        for the error of a ``--strict`` run; the depth file when no input alone is."""
        values = {key: array[row, col] for key, array in self.read(window).items()
                  if key not in ("origin", "pixel_m")}
        depth = values["depth_m"]
        if not snow_column_valid(depth, 1.0):
            return self._depth.path
        density = values.get("density_kg_m3", math.nan)
        source = self._density or self._swe
        if source is not None and not snow_column_valid(depth, density):
            return source.path
        if self._dem is not None and not abs(values["slope_rad"]) < 0.5 * math.pi:
            return self._dem.path
        return self._depth.path

    def close(self):
        for ds in reversed(self._opened):
            ds.close()
        self._opened.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _open(self, role, path):
        """Open one file, or raise the one-line error that says what is wrong with it."""
        path = os.fspath(path)
        remote = path.startswith("/vsi") or "://" in path
        if not remote and not os.path.exists(path):
            raise InputError(f"{role} raster '{path}': file not found")
        if not remote and not os.access(path, os.R_OK):
            raise InputError(f"{role} raster '{path}': cannot be read (permission denied)")
        try:
            with warnings.catch_warnings():  # the missing CRS is reported below, in one line
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                ds = rasterio.open(path)
        except RasterioIOError:
            raise InputError(f"{role} raster '{path}': not a raster GDAL can read") from None
        self._opened.append(ds)
        if ds.count == 0:
            raise InputError(f"{role} raster '{path}': has no raster band")
        if ds.crs is None:
            raise InputError(f"{role} raster '{path}': has no coordinate reference system (CRS)")
        if np.dtype(ds.dtypes[0]).kind == "c":
            raise InputError(f"{role} raster '{path}': has complex values ({ds.dtypes[0]}); "
                             f"give a real-valued band")
        return ds

    def _align(self, role, path, factor, check=None):
        """Open an optional input, check its sample with ``check(input, values)`` and put
        it on the depth grid; None when not given."""
        if path is None:
            return None
        path = os.fspath(path)
        ds = self._open(role, path)
        if not _overlaps(role, path, ds, self.grid):
            raise InputError(f"{role} raster '{path}': does not overlap the depth raster "
                             f"'{self._depth.path}'")
        values = _sample(role, path, ds)  # raises when all nodata
        if check is not None:
            check(_Input(role, path, ds, ds, factor), values)
        if _same_grid(ds, self.grid):
            return _Input(role, path, ds, ds, factor)
        categorical = role in CLASS_CODES
        method = Resampling.nearest if categorical else Resampling.bilinear
        options = dict(crs=self.grid.crs, transform=self.grid.transform, width=self.grid.width,
                       height=self.grid.height, resampling=method)
        if ds.nodata is not None:
            options["src_nodata"] = ds.nodata
        if categorical:
            options.update(dtype="int16", nodata=CLASS_ABSENT)
        else:
            options.update(dtype="float64", nodata=np.nan)
        vrt = WarpedVRT(ds, **options)
        self._opened.append(vrt)
        log.info("%s raster '%s' resampled (%s) from %s onto the depth grid %s", role, path,
                 method.name, _describe(ds.crs, ds.transform, ds.width, ds.height),
                 _describe(*self.grid))
        return _Input(role, path, ds, vrt, factor)

    def _read_dem_halo(self, window):
        """The DEM in ``window`` plus a one-pixel halo, edge-replicated at the raster border."""
        shape = (int(window.height), int(window.width))
        row0, col0 = int(window.row_off), int(window.col_off)
        r0, c0 = max(row0 - 1, 0), max(col0 - 1, 0)
        r1 = min(row0 + shape[0] + 1, self.grid.height)
        c1 = min(col0 + shape[1] + 1, self.grid.width)
        z = np.empty((shape[0] + 2, shape[1] + 2))
        top, left = 1 - (row0 - r0), 1 - (col0 - c0)  # 1 where the halo is off the raster
        z[top:top + r1 - r0, left:left + c1 - c0] = _read_float(
            self._dem, Window(c0, r0, c1 - c0, r1 - r0))
        # Edge-replicated where the halo leaves the raster (rows first, then whole columns).
        if top:
            z[0] = z[1]
        if top + r1 - r0 < z.shape[0]:
            z[-1] = z[-2]
        if left:
            z[:, 0] = z[:, 1]
        if left + c1 - c0 < z.shape[1]:
            z[:, -1] = z[:, -2]
        return z


def grid_windows(width: int, height: int, block: int = 1024) -> list[Window]:
    """Windows of at most ``block`` x ``block`` pixels covering a ``width`` x ``height``
    grid, at offsets that are multiples of ``block`` (a multiple of the output tile size,
    512, writes whole tiles), in Z order: the windows of every aligned 2 x 2, 4 x 4, ...
    group of blocks come one after the other. An overview tile of the writer is then
    finished by consecutive windows, so one per level (and per window being written at
    once) waits in memory for the rest of its pixels; row by row, a whole row of them
    per level did (memory that grew with the raster's width: 195 MiB of 18 products at
    16384^2)."""
    def z_code(row: int, col: int) -> int:
        code = 0
        for bit in range(max(row, col).bit_length()):
            code |= ((row >> bit) & 1) << (2 * bit + 1) | ((col >> bit) & 1) << (2 * bit)
        return code

    cells = [(r, c) for r in range(-(-height // block)) for c in range(-(-width // block))]
    return [Window(c * block, r * block, min(block, width - c * block),
                   min(block, height - r * block))
            for r, c in sorted(cells, key=lambda cell: z_code(*cell))]


def _sample(role, path, ds) -> np.ndarray:
    """Finite valid values of a bounded sample of band 1 (1-D float64, never empty)."""
    try:
        return _sample_values(role, path, ds)
    except (RasterioError, CPLE_BaseError) as exc:
        raise _unreadable(role, path, exc) from None


def _unreadable(role, path, exc) -> InputError:
    """The one-line error of a file that opened but whose pixels cannot be read (a
    truncated or corrupted file, or one changed while the run reads it)."""
    while exc.__cause__ is not None:  # GDAL's first error says most ("got 0 bytes, ...")
        exc = exc.__cause__
    reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return InputError(f"{role} raster '{os.fspath(path)}': cannot be read, truncated or "
                      f"corrupted? ({reason})")


def _sample_values(role, path, ds) -> np.ndarray:
    if ds.width * ds.height <= SAMPLE_SIDE ** 2:
        return _nonempty(role, path, _valid(ds.read(1, masked=True)))
    if ds.overviews(1):
        step = max(ds.height, ds.width) / SAMPLE_SIDE
        shape = (math.ceil(ds.height / step), math.ceil(ds.width / step))
        values = _valid(ds.read(1, out_shape=shape, masked=True))
    else:
        block_h, block_w = ds.block_shapes[0]
        rows, cols = _sample_blocks(-(-ds.height // block_h), -(-ds.width // block_w),
                                    block_h * block_w)
        thin = max(1, math.ceil(math.sqrt(len(rows) * len(cols) * block_h * block_w)
                                / SAMPLE_SIDE))
        values = np.concatenate([
            _valid(ds.read(1, masked=True, window=Window(
                c * block_w, r * block_h, min(block_w, ds.width - c * block_w),
                min(block_h, ds.height - r * block_h)))[::thin, ::thin])
            for r in rows for c in cols])
    if values.size == 0:
        # The sample can miss every valid pixel of a sparse raster: look block by block.
        for _, block in ds.block_windows(1):
            values = _valid(ds.read(1, window=block, masked=True))
            if values.size:
                break
    return _nonempty(role, path, values)


def _sample_blocks(n_rows, n_cols, block_pixels) -> tuple[list[int], list[int]]:
    """Block rows and columns of the sample of a file of ``n_rows`` x ``n_cols`` blocks:
    as many as decode about SAMPLE_SIDE^2 pixels (at least one block), as near square in
    blocks as the file allows, at most SAMPLE_BLOCKS a side, each at the centre of one of
    equal bands of the file."""
    budget = max(1, SAMPLE_SIDE ** 2 // block_pixels)
    k_cols = min(n_cols, SAMPLE_BLOCKS, max(1, math.isqrt(budget)))
    k_rows = min(n_rows, SAMPLE_BLOCKS, max(1, budget // k_cols))
    k_cols = min(n_cols, SAMPLE_BLOCKS, max(1, budget // k_rows))
    return ([(2 * i + 1) * n_rows // (2 * k_rows) for i in range(k_rows)],
            [(2 * j + 1) * n_cols // (2 * k_cols) for j in range(k_cols)])


def _nonempty(role, path, values):
    if values.size == 0:
        raise InputError(f"{role} raster '{os.fspath(path)}': has no valid pixel (all nodata)")
    return values


def _valid(masked) -> np.ndarray:
    values = masked.compressed().astype(np.float64)
    return values[np.isfinite(values)]


def _normalise_unit(text: str) -> str:
    """``kg m-3``, ``kg/m^3``, ``kg.m**-3`` -> ``kg/m3``; ``Metres`` -> ``metres``."""
    unit = text.strip().lower().replace("**", "").replace("^", "").replace("\u00b7", " ")
    unit = unit.replace("\u207b\u00b3", "-3").replace("\u207b\u00b2", "-2").replace(".", " ")
    unit = re.sub(r"\s*([a-z]+)-([23])\b", r"/\1\2", unit)  # "kg m-3" -> "kg/m3"
    return re.sub(r"\s+", "", unit)


def _check_band_unit(inp, declared) -> None:
    """Refuse a band unit that contradicts the declared unit; log one it does not know."""
    band = (inp.dataset.units[0] if inp.dataset.units else None) or \
        inp.dataset.tags(1).get("units") or inp.dataset.tags(1).get("unit")
    if not band:
        log.debug("%s raster '%s': no band unit; the declared unit %s is used", inp.role,
                  inp.path, declared)
        return
    known = BAND_UNITS.get(_normalise_unit(band))
    accepted = ROLE_QUANTITIES[inp.role]
    if known is None or known[0] not in accepted:
        log.info("%s raster '%s': band unit %r is not one snowmap knows for a %s; the declared "
                 "unit %s is used", inp.role, inp.path, band, inp.role, declared)
        return
    factor = known[1] * accepted[known[0]]
    if not math.isclose(factor, inp.factor):
        units = {"depth": DEPTH_UNITS, "density": DENSITY_UNITS, "swe": SWE_UNITS,
                 "dem": {"m": 1.0}}[inp.role]
        match = [u for u, f in units.items() if math.isclose(f, factor)]
        if inp.role == "dem":
            advice = "elevations must be in metres"
        elif match:
            advice = f"declare the {inp.role} unit {match[0]}"
        else:
            advice = f"snowmap reads {inp.role} in {', '.join(units)}: convert the raster"
        raise InputError(f"{inp.role} raster '{inp.path}': its band unit is '{band}', not the "
                         f"declared {declared}; {advice}")
    log.debug("%s raster '%s': band unit '%s' agrees with the declared %s", inp.role, inp.path,
              band, declared)


def _check_depth_unit(inp, unit, values):
    if unit == "m" and (p90 := np.percentile(values, 90)) > DEPTH_M_P90_MAX:
        raise InputError(f"depth raster '{inp.path}': values look like cm or mm, not the declared "
                         f"m (90th percentile {p90:.4g} > {DEPTH_M_P90_MAX:g}); "
                         f"declare the depth unit cm or mm")
    largest = DEPTH_LARGEST_MIN[unit] if unit in DEPTH_LARGEST_MIN else None
    if largest is not None and values.max() < largest:
        raise InputError(f"depth raster '{inp.path}': values look like m, not the declared "
                         f"{unit} (largest {values.max():.4g} < {largest:g}); "
                         f"declare the depth unit m")


def _check_density_unit(inp, unit, values):
    if unit == "kg/m3" and values.max() <= DENSITY_KG_M3_MAX_MIN:
        raise InputError(f"density raster '{inp.path}': values look like g/cm3, not the declared "
                         f"kg/m3 (largest {values.max():.4g} <= {DENSITY_KG_M3_MAX_MIN:g}); "
                         f"declare the density unit g/cm3")
    if unit == "g/cm3" and np.median(values) > DENSITY_G_CM3_MEDIAN_MAX:
        raise InputError(f"density raster '{inp.path}': values look like kg/m3, not the declared "
                         f"g/cm3 (median {np.median(values):.4g} > {DENSITY_G_CM3_MEDIAN_MAX:g}); "
                         f"declare the density unit kg/m3")
    density = values * inp.factor
    if not np.any((density > 0.0) & (density <= ICE_DENSITY_KG_M3)):
        raise InputError(f"density raster '{inp.path}': no value inside (0, "
                         f"{ICE_DENSITY_KG_M3:g}] kg/m3, the range of snow (values span "
                         f"{density.min():.4g} to {density.max():.4g} kg/m3)")


def _check_swe_unit(inp, unit, values):
    if unit == "m" and np.median(values) > SWE_M_MEDIAN_MAX:
        raise InputError(f"swe raster '{inp.path}': values look like mm or kg/m2, not the "
                         f"declared m (median {np.median(values):.4g} > {SWE_M_MEDIAN_MAX:g}); "
                         f"declare the swe unit mm")
    if unit in ("mm", "kg/m2") and values.max() < SWE_MM_MAX_MIN:
        raise InputError(f"swe raster '{inp.path}': values look like m, not the declared "
                         f"{unit} (largest {values.max():.4g} < {SWE_MM_MAX_MIN:g}); "
                         f"declare the swe unit m")


def _check_codes(inp, values):
    codes = CLASS_CODES[inp.role]
    unknown = values[~np.isin(values, list(codes.values()))]
    if unknown.size:
        listing = ", ".join(f"{code} {name}" for name, code in codes.items())
        raise InputError(f"{inp.role} raster '{inp.path}': value {unknown[0]:g} is not a "
                         f"{inp.role} code ({listing})")


def _read_float(inp, window) -> np.ndarray:
    """Band 1 in ``window`` as float64, nodata as NaN (CLASS_ABSENT for warped classes)."""
    try:
        return _read_window(inp, window)
    except (RasterioError, CPLE_BaseError) as exc:
        raise _unreadable(inp.role, inp.path, exc) from None


def _read_window(inp, window) -> np.ndarray:
    if inp.source is not inp.dataset:
        # The warped VRT already writes its nodata (NaN or CLASS_ABSENT) for the source's
        # nodata and outside it; a masked read would warp every window twice.
        return inp.source.read(1, window=window, out_dtype=np.float64)
    ds = inp.source
    if _plain_nodata(ds):
        # GDAL's nodata mask is the pixels equal to the nodata value in the band's type:
        # the same comparison here, without a second read of the window through the mask.
        values = ds.read(1, window=window)
        out = values.astype(np.float64)
        out[values == values.dtype.type(ds.nodata)] = np.nan
        return out
    masked = ds.read(1, window=window, masked=True)
    return np.ma.filled(masked.astype(np.float64), np.nan)


def _plain_nodata(ds) -> bool:
    """Whether band 1's mask is its nodata value alone, one that the band's own type holds
    exactly (a float band, or a whole number on an integer band of at most 32 bits): then
    pixel == nodata in that type is GDAL's mask. A fractional nodata on an integer band
    (GDAL masks its rounding) or a 64-bit integer one go through GDAL's mask instead."""
    if list(ds.mask_flag_enums[0]) != [MaskFlags.nodata]:
        return False
    dtype = np.dtype(ds.dtypes[0])
    if dtype.kind == "f":
        return True
    return dtype.itemsize <= 4 and float(ds.nodata).is_integer()


def _classes(inp, values, shape) -> np.ndarray:
    """int8 class codes from a float read, CLASS_ABSENT where nodata or no raster."""
    if inp is None:
        return np.full(shape, CLASS_ABSENT, dtype=np.int8)
    values[np.isnan(values)] = CLASS_ABSENT
    _check_codes(inp, values[values != CLASS_ABSENT])
    return values.astype(np.int8)


def _same_grid(ds, grid: Grid) -> bool:
    """Same CRS, shape and pixel grid as the depth raster (to ``GRID_TOLERANCE_PX``)."""
    if ds.crs != grid.crs or (ds.width, ds.height) != (grid.width, grid.height):
        return False
    # The input's pixel coordinates expressed in depth-grid pixels: identity if aligned.
    relative = ~grid.transform @ ds.transform
    identity = Affine.identity()
    return all(abs(p - q) <= GRID_TOLERANCE_PX for p, q in zip(relative[:6], identity[:6]))


def _overlaps(role, path, ds, grid: Grid) -> bool:
    try:
        left, bottom, right, top = transform_bounds(ds.crs, grid.crs, *_ordered(ds.bounds),
                                                    densify_pts=21)
    except Exception as exc:  # GDAL/PROJ raise several types for out-of-domain extents
        raise InputError(f"{role} raster '{path}': its extent cannot be expressed in the depth "
                         f"raster's CRS ({str(exc).splitlines()[0]})") from None
    g_left, g_bottom, g_right, g_top = _ordered(
        array_bounds(grid.height, grid.width, grid.transform))
    return min(right, g_right) > max(left, g_left) and min(top, g_top) > max(bottom, g_bottom)


def _ordered(bounds):
    """(left, bottom, right, top) with left < right and bottom < top: a south-up raster
    (positive y pixel size) has its "bottom" above its "top"."""
    x0, y0, x1, y1 = bounds
    return min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)


def _sheared(transform) -> bool:
    """Whether the column and row axes of a geotransform are not perpendicular."""
    columns, rows = (transform.a, transform.d), (transform.b, transform.e)
    dot = columns[0] * rows[0] + columns[1] * rows[1]
    return abs(dot) > SHEAR_COS_MAX * math.hypot(*columns) * math.hypot(*rows)


def _describe(crs, transform, width, height) -> str:
    epsg = crs.to_epsg()
    name = f"EPSG:{epsg}" if epsg else crs.to_string()
    return f"{name}, {abs(transform.a):.6g} x {abs(transform.e):.6g} pixels, {width} x {height}"


def input_recipe(inputs) -> InputRecipe:
    """The :class:`~snowmap.io.prepare.InputRecipe` of a scenario's
    :class:`~snowmap.scenario.Inputs` (the xarray API uses it without opening files)."""
    sturm_class, sturm_day = -1, 0
    if inputs.sturm_snow_class is not None:
        sturm_class, sturm_day = snow_class_code(inputs.sturm_snow_class), inputs.sturm_day_of_year
    return InputRecipe(inputs.depth_unit, inputs.density_unit, inputs.swe_unit, sturm_class,
                       sturm_day)


def open_scene(inputs) -> SceneReader:
    """The :class:`SceneReader` of a scenario's :class:`~snowmap.scenario.Inputs`."""
    recipe = input_recipe(inputs)
    return SceneReader(inputs.depth, density=inputs.density, swe=inputs.swe, dem=inputs.dem,
                       surface=inputs.surface_raster, substrate=inputs.substrate_raster,
                       depth_unit=inputs.depth_unit, density_unit=inputs.density_unit,
                       swe_unit=inputs.swe_unit, slope_mode=inputs.slope,
                       sturm=None if recipe.sturm_class < 0 else
                       (recipe.sturm_class, recipe.sturm_day))


def check_unit(role: str, name: str, recipe: InputRecipe, values: np.ndarray) -> None:
    """The unit rules of :class:`SceneReader` for values not read from a file (the xarray
    API): a one-line :class:`InputError` naming ``name`` when the values look like another
    unit than the recipe declares for ``role`` (depth, density or swe)."""
    units = {"depth": (recipe.depth_unit, DEPTH_UNITS), "density": (recipe.density_unit,
             DENSITY_UNITS), "swe": (recipe.swe_unit, SWE_UNITS)}
    unit, factors = units[role]
    checks = {"depth": _check_depth_unit, "density": _check_density_unit, "swe": _check_swe_unit}
    values = _nonempty(role, name, values)
    checks[role](_Input(role, name, None, None, factors[unit]), unit, values)
