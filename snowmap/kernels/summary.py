"""Summary kernels: the counters of a run's summary, accumulated block by block.

They keep memory flat however large the map (see :mod:`snowmap.products`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from snowmap.codes import NOGO_GO, NOGO_NODATA, NOGO_NOGO


@njit(cache=True, nogil=True)
def summary_kernel(nogo, reason, speed, row_area_m2, speed_bin_kmh, pixels, area_m2,
                   reason_pixels, nogo_area_m2, speed_sum, speed_hist):
    """Accumulate the counters of :class:`snowmap.products.ScenarioSummary` over a block.

    Parameters
    ----------
    nogo, reason : 2-D uint8 arrays
    speed : 2-D float32 array [km/h]
    row_area_m2 : 1-D float64 array
        Pixel area of each row [m^2].
    speed_bin_kmh : float
        Width of the speed histogram bins [km/h]; the last bin takes every faster pixel.
    pixels, area_m2 : int64 and float64 arrays of 3
        Pixel count and area [m^2] of GO, NOGO and nodata pixels; added to in place.
    reason_pixels, nogo_area_m2 : int64 and float64 arrays of 256
        Pixel count per reason code, NOGO area per reason code [m^2]; added to.
    speed_sum : float64 array of 1
        Sum of the GO speeds [km/h]; added to.
    speed_hist : int64 array
        GO pixels per speed bin; added to.
    """
    last = speed_hist.size - 1
    ny, nx = nogo.shape
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            n = nogo[i, j]
            r = reason[i, j]
            reason_pixels[r] += 1
            if n == NOGO_GO:
                k = 0
                s = np.float64(speed[i, j])
                speed_sum[0] += s
                speed_hist[min(int(np.rint(s / speed_bin_kmh)), last)] += 1
            elif n == NOGO_NOGO:
                k = 1
                nogo_area_m2[r] += a
            else:
                k = 2
            pixels[k] += 1
            area_m2[k] += a


@njit(cache=True, nogil=True)
def comparison_kernel(nogo_without, speed_without, nogo_with, speed_with, row_area_m2, sums,
                      both_without, both_with, newly_with):
    """Accumulate the counters of :class:`snowmap.products.ChainComparison` over a block,
    and gather the speeds its means are summed from.

    Parameters
    ----------
    nogo_without, nogo_with : 2-D uint8 arrays
        The nogo bands without and with chains.
    speed_without, speed_with : 2-D float32 arrays [km/h]
    row_area_m2 : 1-D float64 array
        Pixel area of each row [m^2].
    sums : float64 array of 4
        Added to in place: pixels GO in both scenarios, the sum of their speed gains
        [km/h], the area NOGO without and GO with chains [m^2], and the reverse [m^2].
    both_without, both_with, newly_with : 1-D float32 arrays of the block's size
        Filled with the speeds without and with chains of the pixels GO in both, and with
        chains of the pixels newly GO, in the block's order [km/h].

    Returns
    -------
    (int, int)
        Pixels GO in both and pixels newly GO in the block (the filled lengths).
    """
    ny, nx = nogo_without.shape
    both = 0
    newly = 0
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            before, after = nogo_without[i, j], nogo_with[i, j]
            if before == NOGO_GO and after == NOGO_GO:
                sums[0] += 1.0
                sums[1] += np.float64(speed_with[i, j]) - np.float64(speed_without[i, j])
                both_without[both] = speed_without[i, j]
                both_with[both] = speed_with[i, j]
                both += 1
            elif before == NOGO_NOGO and after == NOGO_GO:
                sums[2] += a
                newly_with[newly] = speed_with[i, j]
                newly += 1
            elif before == NOGO_GO and after == NOGO_NOGO:
                sums[3] += a
    return both, newly


@njit(cache=True, nogil=True)
def row_areas_where_kernel(band, value, nogo, mapped_only, row_area_m2, out):
    """Gather into ``out`` the pixel area [m^2] of each pixel where ``band == value``
    (and, with ``mapped_only``, ``nogo`` is not nodata), in the block's order; return how
    many. Summed by numpy, they give the sum of a boolean selection of the areas."""
    ny, nx = band.shape
    k = 0
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            if band[i, j] == value and not (mapped_only and nogo[i, j] == NOGO_NODATA):
                out[k] = a
                k += 1
    return k


@njit(cache=True, nogil=True)
def uncertainty_summary_kernel(confidence, p_go, row_area_m2, class_area_m2, expected_nogo_m2):
    """Accumulate the counters of :class:`snowmap.products.UncertaintySummary` over a block.

    Parameters
    ----------
    confidence : 2-D uint8 array   confidence class (0 GO, 1 uncertain, 2 NOGO, 255 nodata).
    p_go : 2-D float32 array   probability of GO (NaN nodata).
    row_area_m2 : 1-D float64 array   pixel area of each row [m^2].
    class_area_m2 : float64 array of 3   area per confidence class [m^2]; added to.
    expected_nogo_m2 : float64 array of 1   sum of (1 - P(GO)) x area [m^2]; added to.
    """
    ny, nx = confidence.shape
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            c = confidence[i, j]
            if c < 3:
                class_area_m2[c] += a
                expected_nogo_m2[0] += (1.0 - np.float64(p_go[i, j])) * a


@njit(cache=True, nogil=True)
def weighted_sum_kernel(values, row_area_m2, total):
    """Add the sum of ``values`` x pixel area over the finite values of a block to
    ``total[0]`` (e.g. the expected area chains turn GO from its probability)."""
    ny, nx = values.shape
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            v = np.float64(values[i, j])
            if not np.isnan(v):
                total[0] += v * a
