"""Validity ranges of the NRMM snow sinkage and motion-resistance models, as data.

[1] "Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL, Sec. 3.1 (sinkage) and
Sec. 3.2 (motion resistance) give the ranges of the data the models were fitted and
checked on (docs/models.md note 7), and say the models "should not be applied outside" them.
snowmap still computes a result there but flags it: :func:`out_of_range_mask` returns one
bit per range in :data:`RANGES` (bit i for ``RANGES[i]``) and :func:`out_of_range_names`
turns the mask into names. Ranges are closed intervals.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class ValidityRange(NamedTuple):
    """One fitted range: a bit name, what it bounds, the bounds and where they come from."""

    name: str
    quantity: str
    low: float
    high: float
    unit: str
    source: str


RANGES = (
    ValidityRange("sinkage_depth", "snow depth h", 0.035, 0.64, "m",
                  "[1] Sec. 3.1: depths 3.5-64 cm"),
    ValidityRange("sinkage_density", "snow density rho_0", 90.0, 410.0, "kg/m^3",
                  "[1] Sec. 3.1: 0.090-0.410 g/cm^3"),
    ValidityRange("sinkage_width", "tire or track width b", 0.156, 0.62, "m",
                  "[1] Sec. 3.1: widths 0.156-0.62 m"),
    ValidityRange("sinkage_pressure", "ground contact pressure", 13.3, 413.7, "kPa",
                  "[1] Sec. 3.1: pressures 13.3-413.7 kPa"),
    ValidityRange("mr_depth", "snow depth h", 0.15, 0.553, "m",
                  "[1] Sec. 3.2: depths 15-55.3 cm"),
    ValidityRange("mr_density", "snow density rho_0", 110.0, 360.0, "kg/m^3",
                  "[1] Sec. 3.2: 0.11-0.36 g/cm^3"),
    ValidityRange("mr_width", "tire or track width b", 0.254, 0.62, "m",
                  "[1] Sec. 3.2: widths 0.254-0.62 m"),
    ValidityRange("mr_axles", "number of axles N_a", 2.0, 5.0, "-",
                  "[1] Sec. 3.2: 2-5 axles, tracked vehicles among the data; snowmap gives a "
                  "tracked vehicle N_a = 1, an extrapolation"),
    ValidityRange("mr_clearance", "snow depth / ground clearance", 0.0, 1.0, "-",
                  "[1] Sec. 3.2: snow below the vehicle ground clearance"),
)
BITS = {r.name: 1 << i for i, r in enumerate(RANGES)}
NAMES = tuple(r.name for r in RANGES)
_BIT_VALUES = tuple(BITS.values())

# Frozen into the compiled code as constants.
_LOW = np.array([r.low for r in RANGES])
_HIGH = np.array([r.high for r in RANGES])
_SINKAGE_DEPTH, _SINKAGE_DENSITY, _SINKAGE_WIDTH, _SINKAGE_PRESSURE = 0, 1, 2, 3
_MR_DEPTH, _MR_DENSITY, _MR_WIDTH, _MR_AXLES, _MR_CLEARANCE = 4, 5, 6, 7, 8


@njit(cache=True, nogil=True, error_model='numpy')
def _flag(value, index):
    if value < _LOW[index] or value > _HIGH[index]:
        return 1 << index
    return 0


@njit(cache=True, nogil=True, error_model='numpy')
def _flag_ratio(numerator, denominator, index):
    # _flag of numerator / denominator (> 0) by products, not a division per pixel: with a
    # ratio's bounds 0 and 1 the products are exact, and a rounded quotient is on the same
    # side of 0 and 1 as the exact one.
    if numerator < _LOW[index] * denominator or numerator > _HIGH[index] * denominator:
        return 1 << index
    return 0


@njit(cache=True, nogil=True, error_model='numpy')
def out_of_range_mask(depth_m, density_kg_m3, width_m, pressure_kpa, axles,
                      ground_clearance_m):
    """Bitmask of the inputs outside the fitted ranges of the sinkage and MR models.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Tire or track width b [m].
    pressure_kpa : float
        Ground contact pressure [kPa].
    axles : float
        Number of axles N_a [-]. A tracked vehicle's N_a = 1 is outside 2-5 and flagged:
        the source fitted Eq. 25 on 2-5 "axles" with tracked vehicles among the data but
        does not say how it counted a track.
    ground_clearance_m : float
        Vehicle ground clearance [m], > 0.

    Returns
    -------
    int
        Bit i set when the quantity of ``RANGES[i]`` is outside [low, high]; 0 when
        every input is inside (see :data:`BITS`).
    """
    mask = (_flag(depth_m, _SINKAGE_DEPTH) | _flag(density_kg_m3, _SINKAGE_DENSITY)
            | _flag(width_m, _SINKAGE_WIDTH) | _flag(pressure_kpa, _SINKAGE_PRESSURE)
            | _flag(depth_m, _MR_DEPTH) | _flag(density_kg_m3, _MR_DENSITY)
            | _flag(width_m, _MR_WIDTH) | _flag_ratio(depth_m, ground_clearance_m, _MR_CLEARANCE)
            | _flag(axles, _MR_AXLES))
    return mask


def out_of_range_names(mask: int) -> list[str]:
    """Names of the ranges whose bit is set in ``mask``, in :data:`RANGES` order."""
    return [name for name, bit in BITS.items() if int(mask) & bit]


def out_of_range_areas(masks, mapped, row_area_m2, bits=_BIT_VALUES) -> np.ndarray:
    """Mapped area outside each fitted range, from a block of ``out_of_range`` bitmasks.

    Parameters
    ----------
    masks : 2-D unsigned integer array
        ``NrmmResult.out_of_range`` per pixel (what :func:`out_of_range_mask` returned).
    mapped : 2-D bool array
        Pixels with a GO or NOGO verdict (not nodata).
    row_area_m2 : 1-D float array
        Pixel area of each row [m^2].
    bits : tuple of int, optional
        The bit of each range (default :data:`BITS`, the NRMM ranges; a family declares its
        own, ``ModelFamily.validity_bits``).

    Returns
    -------
    numpy.ndarray
        len(bits) + 1 areas [m^2]: outside range i for i < len(bits), then outside any of
        them. Summed over the blocks of a map and divided by its mapped area, they are the
        shares a summary reports (:func:`out_of_range_shares`).
    """
    masks, mapped = np.asarray(masks), np.asarray(mapped, bool)
    row_area = np.ascontiguousarray(np.broadcast_to(np.asarray(row_area_m2, np.float64),
                                                    masks.shape[:1]))
    # The area of each mask value in one pass, then of each bit from those (a boolean
    # selection per bit took 16x as long: 5 s of an 8192^2 run; a bincount weighted by
    # np.where(mapped, area, 0) 10x as long: 15 ms a Mpx; measured). Added pixel by pixel
    # in the block's order, as bincount adds them, so the sums are the same to the bit.
    per_value = np.zeros(int(masks.max()) + 1 if masks.size else 1)
    _mapped_area_per_value(masks, mapped, row_area, per_value)
    values = np.arange(per_value.size)
    areas = [float(per_value[(values & bit) != 0].sum()) for bit in bits]
    return np.array(areas + [float(per_value[1:].sum())])


@njit(cache=True, nogil=True)
def _mapped_area_per_value(masks, mapped, row_area_m2, per_value):
    # per_value[mask] += the pixel's area, for each mapped pixel in C order; the sum of a
    # run of one mask value is kept in a register (the same adds in the same order).
    ny, nx = masks.shape
    current, total = -1, 0.0
    for i in range(ny):
        a = row_area_m2[i]
        for j in range(nx):
            if mapped[i, j]:
                m = np.int64(masks[i, j])
                if m != current:
                    if current >= 0:
                        per_value[current] = total
                    current, total = m, per_value[m]
                total += a
    if current >= 0:
        per_value[current] = total


def out_of_range_shares(areas, mapped_area_m2: float, names=NAMES) -> dict[str, float]:
    """The areas of :func:`out_of_range_areas` as % of the mapped area, by range name.

    ``names`` are the ranges' names in the order of the areas (default :data:`NAMES`). The
    last entry is ``"any"``: the share of the map that is an extrapolation in at least one
    respect. All 0 for an empty map.
    """
    names = tuple(names) + ("any",)
    if mapped_area_m2 <= 0:
        return {name: 0.0 for name in names}
    return {name: 100.0 * float(a) / mapped_area_m2 for name, a in zip(names, areas)}
