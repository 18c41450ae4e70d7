"""The input edge: raw input values in their declared units -> the arrays a kernel takes.

The scene reader (:class:`snowmap.io.read.SceneReader`, files) and the xarray API
(:mod:`snowmap.api`, arrays) both hand their raw window values to :class:`InputRecipe`,
so unit conversion, density (from a density raster, SWE / depth, or the Sturm et al.
(2010) snow-class model) and slope are done in one place, the same way for both::

    recipe = InputRecipe(depth_unit="cm", swe_unit="mm")
    arrays = recipe.prepare(depth=raw_depth, swe=raw_swe, slope_rad=slope)

The units each input may be declared in are those of :mod:`snowmap.units`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snowmap.io.slope import pixel_size_m, slope_horn
from snowmap.kernels.snow import sturm_density_kernel, swe_density_kernel
from snowmap.units import DENSITY_UNITS, DEPTH_UNITS, SWE_UNITS, unit_factor

CLASS_ABSENT = -1  # surface/substrate value where no class raster gives one


@dataclass(frozen=True)
class InputRecipe:
    """How one run turns its raw inputs into kernel arrays (small and picklable).

    depth_unit, density_unit, swe_unit : declared units (keys of the ``*_UNITS`` dicts).
    sturm_class : int   >= 0: density from depth by Sturm et al. (2010), this class code
        (:data:`snowmap.physics.snow.SNOW_CLASSES`); -1: from a density or SWE raster.
    sturm_day : int   Sturm day of year of that model.
    """

    depth_unit: str = "m"
    density_unit: str = "kg/m3"
    swe_unit: str = "mm"
    sturm_class: int = -1
    sturm_day: int = 0

    def __post_init__(self):
        unit_factor("depth", self.depth_unit, DEPTH_UNITS)
        unit_factor("density", self.density_unit, DENSITY_UNITS)
        unit_factor("swe", self.swe_unit, SWE_UNITS)

    def prepare(self, depth, slope_rad, density=None, swe=None, surface=None,
                substrate=None) -> dict[str, np.ndarray]:
        """The kernel arrays of one window from its raw values (declared units, NaN nodata).

        Returns ``depth_m`` [m], ``density_kg_m3`` [kg/m^3] (NaN where nodata, and where
        SWE / depth has no snow column; absent without a density source), ``slope_rad``
        [rad] and the ``surface`` and ``substrate`` int8 codes (``CLASS_ABSENT`` where no
        class raster gives one).
        """
        depth_m = _in_unit(depth, DEPTH_UNITS[self.depth_unit])
        absent = np.full(depth_m.shape, CLASS_ABSENT, np.int8)
        out = {"depth_m": depth_m, "slope_rad": np.asarray(slope_rad, np.float64),
               "surface": absent if surface is None else surface,
               "substrate": absent if substrate is None else substrate}
        if self.sturm_class >= 0:
            out["density_kg_m3"] = np.empty_like(depth_m)
            sturm_density_kernel(depth_m, self.sturm_day, self.sturm_class, out["density_kg_m3"])
        elif density is not None:
            out["density_kg_m3"] = _in_unit(density, DENSITY_UNITS[self.density_unit])
        elif swe is not None:
            out["density_kg_m3"] = np.empty_like(depth_m)
            swe_kg_m2 = np.ascontiguousarray(swe, np.float64) * SWE_UNITS[self.swe_unit]
            swe_density_kernel(swe_kg_m2, depth_m, out["density_kg_m3"])
        return out


def _in_unit(values, factor: float) -> np.ndarray:
    """``values`` times ``factor`` as float64; not copied when in SI already (a window's
    arrays are read-only to the kernels, and a copy of each costs its fresh pages)."""
    values = np.asarray(values, np.float64)
    return values if factor == 1.0 else values * factor


def slope_from_dem(dem_with_halo, crs, transform, row_off: int) -> np.ndarray:
    """Steepest slope [rad] of the pixels inside a one-pixel DEM halo.

    ``dem_with_halo`` holds the DEM [m] of the window's rows and columns plus one pixel
    on each side (edge-replicated at the raster border); ``row_off`` is the window's first
    row in the grid, which sets the pixel size on a geographic grid.
    """
    rows = dem_with_halo.shape[0] - 2
    dx_m, dy_m = pixel_size_m(crs, transform, int(row_off), rows)
    return slope_horn(dem_with_halo, dx_m, dy_m)
