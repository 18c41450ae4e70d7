"""What every family kernel shares: the nodata rule and the output conventions."""

from __future__ import annotations

import functools
import math
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numba import njit

from snowmap.physics.snow import MAX_SNOW_DEPTH_M

VALID_NODATA = 255  # valid_range band value where the pixel is nodata
NO_CLASSES = np.empty((0, 0), np.int8)  # an absent surface or substrate class raster


@njit(cache=True, nogil=True)
def is_nodata(depth_m, density_kg_m3, slope_rad):
    """Whether a pixel's inputs are nodata (NaN), as opposed to impossible.

    A missing density matters only under a possible snow depth: a snow-free pixel (depth 0,
    where SWE / depth is NaN) needs none, and an impossible depth (negative, where the
    Sturm density is NaN) is invalid input whatever the density.
    """
    return (math.isnan(depth_m) or math.isnan(slope_rad)
            or (math.isnan(density_kg_m3) and 0.0 < depth_m <= MAX_SNOW_DEPTH_M))


@functools.cache
def thread_pool() -> ThreadPoolExecutor:
    """The kernels' one pool of Python threads (as many as numba's): the map kernels are
    serial numba functions that release the GIL, run a share of the rows each."""
    return ThreadPoolExecutor(max_workers=numba.config.NUMBA_NUM_THREADS)


def run_rows(kernel, rows, *args) -> None:
    """``kernel(*args, first, step)`` on every thread of :func:`thread_pool` (as many as
    numba's, at most ``rows``): a serial numba kernel that releases the GIL and does rows
    ``first``, ``first + step``, ... of a block.

    Instead of numba's ``prange``, whose parallel loop compiles the kernel twice more (its
    gufunc and its caller) on the first run.
    """
    threads = min(numba.get_num_threads(), rows)
    if threads <= 1:
        kernel(*args, 0, 1)
        return
    for done in [thread_pool().submit(kernel, *args, first, threads) for first in range(threads)]:
        done.result()
