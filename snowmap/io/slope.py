"""Terrain slope of the DEM on the output grid: Horn's gradient and the ground size of a pixel.

Knows nothing of files: :class:`snowmap.io.read.SceneReader` reads each DEM window with
a one-pixel halo and calls :func:`slope_horn` with the sizes from :func:`pixel_size_m`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from pyproj import CRS, Transformer
from rasterio.transform import Affine

from snowmap.kernels.common import run_rows


def slope_horn(elevation_m, dx_m, dy_m):
    """Slope of steepest ascent from a 3x3 neighbourhood by Horn's weighted differences.

    Parameters
    ----------
    elevation_m : ndarray, shape (h + 2, w + 2)
        Elevation z [m] of the window with a one-pixel halo on every side (rows run
        north to south as in a north-up raster; the sign of a gradient does not matter).
    dx_m : float or ndarray, shape (h, 1)
        Ground distance between neighbouring columns, Delta x [m]; one value per output
        row on geographic grids.
    dy_m : float or ndarray, shape (h, 1)
        Ground distance between neighbouring rows, Delta y [m].

    Returns
    -------
    ndarray, shape (h, w)
        Slope angle [rad] in [0, pi/2). NaN where the pixel or a neighbour is NaN.

    Notes
    -----
    With the neighbourhood numbered row by row::

        z1 z2 z3
        z4 z5 z6
        z7 z8 z9

    dz/dx = ((z3 + 2 z6 + z9) - (z1 + 2 z4 + z7)) / (8 Delta x)
    dz/dy = ((z7 + 2 z8 + z9) - (z1 + 2 z2 + z3)) / (8 Delta y)
    slope = arctan(sqrt((dz/dx)^2 + (dz/dy)^2))

    The weighted difference Horn recommends in B. K. P. Horn, "Hill shading and the
    reflectance map", Proc. IEEE 69(1), 14-47 (1981). Exact for a plane; z5 enters only
    as the nodata test.
    """
    z = np.ascontiguousarray(elevation_m, dtype=np.float64)
    h, w = z.shape[0] - 2, z.shape[1] - 2
    # One spacing per output row, whether the grid gives one for all rows or one per row.
    dx_rows = np.ascontiguousarray(np.broadcast_to(dx_m, (h, 1))[:, 0], np.float64)
    dy_rows = np.ascontiguousarray(np.broadcast_to(dy_m, (h, 1))[:, 0], np.float64)
    out = np.empty((h, w))
    run_rows(_slope_horn_kernel, h, z, dx_rows, dy_rows, out)
    return out


@njit(cache=True, nogil=True)
def horn_slope_rad(z, i, j, dx_m, dy_m):
    """Horn's slope [rad] of the pixel ``z[i + 1, j + 1]`` (see :func:`slope_horn`)."""
    if math.isnan(z[i + 1, j + 1]):
        return math.nan  # no slope where the DEM itself is nodata
    west = z[i, j] + 2.0 * z[i + 1, j] + z[i + 2, j]              # z1 + 2 z4 + z7
    east = z[i, j + 2] + 2.0 * z[i + 1, j + 2] + z[i + 2, j + 2]  # z3 + 2 z6 + z9
    north = z[i, j] + 2.0 * z[i, j + 1] + z[i, j + 2]             # z1 + 2 z2 + z3
    south = z[i + 2, j] + 2.0 * z[i + 2, j + 1] + z[i + 2, j + 2]  # z7 + 2 z8 + z9
    dzdx = (east - west) / (8.0 * dx_m)
    dzdy = (south - north) / (8.0 * dy_m)
    return math.atan(math.sqrt(dzdx * dzdx + dzdy * dzdy))


# Rows on threads (run_rows), not prange: a parallel loop compiled the slope twice more on
# a first map (0.8 -> 0.3 s CPU, measured).
@njit(cache=True, nogil=True)
def _slope_horn_kernel(z, dx_rows, dy_rows, out, first, step):
    """Rows ``first``, ``first + step``, ... of :func:`slope_horn`."""
    h, w = out.shape
    for i in range(first, h, step):
        for j in range(w):
            out[i, j] = horn_slope_rad(z, i, j, dx_rows[i], dy_rows[i])


def meridian_radius_m(latitude_rad, semi_major_m, eccentricity_sq):
    """Radius of curvature of the ellipsoid along the meridian, M [m].

    M(phi) = a (1 - e^2) / (1 - e^2 sin^2 phi)^(3/2), the standard radius of curvature in
    the meridian (e.g. J. P. Snyder, "Map Projections - A Working Manual", USGS
    Professional Paper 1395, 1987). A small change d phi [rad] of latitude is M d phi
    metres north.
    """
    s2 = np.sin(latitude_rad) ** 2
    return semi_major_m * (1.0 - eccentricity_sq) / (1.0 - eccentricity_sq * s2) ** 1.5


def prime_vertical_radius_m(latitude_rad, semi_major_m, eccentricity_sq):
    """Radius of curvature of the ellipsoid in the prime vertical, N [m].

    N(phi) = a / (1 - e^2 sin^2 phi)^(1/2) (same source as :func:`meridian_radius_m`). The
    parallel at latitude phi has radius N cos(phi), so a change d lambda [rad] of
    longitude is N cos(phi) d lambda metres east.
    """
    s2 = np.sin(latitude_rad) ** 2
    return semi_major_m / np.sqrt(1.0 - eccentricity_sq * s2)


def ground_spacing_m(crs, transform: Affine, rows):
    """Ground distances between the neighbours of the first pixel of each row of a
    projected grid, on the CRS's own ellipsoid.

    Parameters
    ----------
    crs : :class:`pyproj.CRS`   a projected (or compound with a projected) CRS
    transform : Affine   the grid's pixel-to-CRS transform
    rows : ndarray   row numbers (pixel centres at ``rows + 0.5``)

    Returns
    -------
    (dx_m, dy_m) : ndarrays   half the geodesic distance [m] between the west and east
        (north and south) neighbours of pixel ``(row, 0)``: a central difference, exact
        to second order in the pixel size.

    Notes
    -----
    The neighbours are taken to longitude and latitude by PROJ's inverse projection and
    measured along the geodesic (C. F. F. Karney, "Algorithms for geodesics", J. Geodesy
    87, 43-55, 2013, via :class:`pyproj.Geod`). This is the ground distance whatever the
    projection: it includes the point scale factor (k = 1/0.9996 at the UTM central
    meridian, k = 1/cos(phi) on Mercator) and Web Mercator's use of a sphere for
    ellipsoidal coordinates, which PROJ's own scale factors leave out (0.25 % at 60 N,
    0.67 % at the equator).
    """
    to_lonlat, geod = _projection(crs.to_wkt())
    centre = np.full(rows.shape, 0.5)
    r = rows + 0.5

    def lonlat(col, row):
        return to_lonlat.transform(*(transform @ (col, row)))

    west, east = lonlat(centre - 1.0, r), lonlat(centre + 1.0, r)
    north, south = lonlat(centre, r - 1.0), lonlat(centre, r + 1.0)
    dx = geod.inv(*west, *east)[2] / 2.0
    dy = geod.inv(*north, *south)[2] / 2.0
    dx, dy = np.asarray(dx, np.float64), np.asarray(dy, np.float64)
    if not (np.isfinite(dx).all() and np.isfinite(dy).all() and (dx > 0).all() and (dy > 0).all()):
        raise ValueError("the grid lies (partly) outside the domain of its projection")
    return dx, dy


@functools.lru_cache(maxsize=8)
def _projection(wkt: str):
    """(CRS -> lon/lat transformer, :class:`pyproj.Geod` of its ellipsoid) of a projected
    CRS, cached: every window of a run asks for them."""
    crs = CRS.from_wkt(wkt)
    if crs.is_compound:
        crs = next(sub for sub in crs.sub_crs_list if sub.is_projected)
    geodetic = crs.geodetic_crs
    return (Transformer.from_crs(crs, geodetic, always_xy=True),
            geodetic.get_geod())


def pixel_size_m(crs, transform: Affine, row_off: int, height: int):
    """Ground size of the pixels of rows ``row_off .. row_off + height - 1`` of a grid.

    Parameters
    ----------
    crs : rasterio CRS or anything :class:`pyproj.CRS` accepts
    transform : Affine   the grid's pixel-to-CRS transform
    row_off, height : int   the rows wanted

    Returns
    -------
    (dx_m, dy_m) : arrays of shape (height, 1): the ground distance [m] between
    neighbouring columns and rows of each row.

    Notes
    -----
    Projected CRS: the geodesic distances between neighbouring pixel centres at each
    row's first pixel (:func:`ground_spacing_m`), so any projection and unit (feet,
    kilometres) gives ground metres: Web Mercator at 60 N about half the CRS size, UTM at
    its central meridian 10 / 0.9996 m for a 10 m pixel. Along a row the scale changes
    by less than 0.05 % on a UTM grid inside its zone, not at all on Mercator.
    Geographic CRS (north-up grids only): at the latitude phi of each row centre,
    dy = M(phi) |Delta phi| and dx = N(phi) cos(phi) |Delta lambda| on the CRS ellipsoid
    (:func:`meridian_radius_m`, :func:`prime_vertical_radius_m`). Horn's 3x3 stencil
    then uses the centre row's sizes for all three rows, an error of order
    (Delta phi)^2, i.e. below 1e-6 for pixels finer than 0.05 degree.
    """
    crs = CRS.from_user_input(crs)
    unit = crs.axis_info[0].unit_conversion_factor  # metres (or radians) per CRS unit
    if not crs.is_geographic:
        dx, dy = ground_spacing_m(crs, transform,
                                  np.arange(row_off, row_off + height, dtype=np.float64))
        return dx[:, None], dy[:, None]
    if transform.b != 0.0 or transform.d != 0.0:
        raise ValueError("slope on a geographic grid needs a north-up transform (no rotation)")
    ellipsoid = crs.ellipsoid
    a = ellipsoid.semi_major_metre
    e2 = 1.0 - (ellipsoid.semi_minor_metre / a) ** 2
    rows = np.arange(row_off, row_off + height, dtype=np.float64) + 0.5
    latitude = (transform.f + transform.e * rows) * unit
    dy = meridian_radius_m(latitude, a, e2) * abs(transform.e) * unit
    dx = prime_vertical_radius_m(latitude, a, e2) * np.cos(latitude) * abs(transform.a) * unit
    return dx[:, None], dy[:, None]


def nominal_pixel_m(crs, transform: Affine, height: int) -> float:
    """One ground pixel size for a whole grid [m]: the geometric mean of
    :func:`pixel_size_m` at its centre row (the Monte Carlo's correlation lattice is
    spaced in it, the same for every window)."""
    dx, dy = pixel_size_m(crs, transform, height // 2, 1)
    return float(np.sqrt(dx[0, 0] * dy[0, 0]))
