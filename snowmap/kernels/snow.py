"""Snow-property kernels: bulk density per pixel from SWE or from the Sturm et al. (2010)
snow-class model, for the input edge (:mod:`snowmap.io.prepare`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from snowmap.kernels.common import run_rows
from snowmap.physics.snow import bulk_density_sturm2010, density_from_swe


def sturm_density_kernel(depth_m, day_of_year, snow_class, out):
    """Density [kg/m^3] from depth by :func:`~snowmap.physics.snow.bulk_density_sturm2010`,
    per pixel (NaN depth stays NaN), into ``out``; rows on threads (:func:`run_rows`)."""
    run_rows(_sturm_rows, depth_m.shape[0], np.ascontiguousarray(depth_m, np.float64),
             day_of_year, snow_class, out)


@njit(cache=True, nogil=True)
def _sturm_rows(depth_m, day_of_year, snow_class, out, first, step):
    """Rows ``first``, ``first + step``, ... of :func:`sturm_density_kernel`."""
    ny, nx = depth_m.shape
    for i in range(first, ny, step):
        for j in range(nx):
            d = depth_m[i, j]
            out[i, j] = np.nan if math.isnan(d) else bulk_density_sturm2010(d, day_of_year, snow_class)


@njit(cache=True, nogil=True)
def swe_density_kernel(swe_kg_m2, depth_m, out):
    """Density [kg/m^3] = SWE / depth by :func:`~snowmap.physics.snow.density_from_swe`,
    per pixel (NaN where there is no snow column to divide by)."""
    ny, nx = depth_m.shape
    for i in range(ny):
        for j in range(nx):
            out[i, j] = density_from_swe(swe_kg_m2[i, j], depth_m[i, j])
