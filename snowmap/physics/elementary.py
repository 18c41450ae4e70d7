"""exp, sin and cos that LLVM can vectorise: branch-free, call-free numba functions.

The PyPI build of llvmlite has no vector maths library (no SVML, and LLVM's
``-vector-library`` option is ignored), so a loop that calls ``math.exp`` stays scalar and
pays a glibc call per pixel: the three calls took 11 of an NRMM map pixel's 43 ns when the
kernel made them. These versions are plain arithmetic, so a per-pixel loop that inlines
them vectorises.

Accuracy against glibc, checked in ``tests/physics/test_elementary.py``:

* :func:`exp`: within 1 ulp for ln(DBL_MIN) <= x <= ln(DBL_MAX); 0 below (no subnormal
  results), inf above, NaN for NaN.
* :func:`sin`, :func:`cos`: within 2 ulp for |x| <= pi/2 (slopes), within 2.3e-16
  absolute for |x| <= 8.2e5 rad (2^19 quarter turns), NaN beyond.

Method: Cody-Waite range reduction (x = n ln 2 + r, x = n pi/2 + r, with ln 2 and pi/2 split
so that n times the leading part is exact), then the Taylor series of the reduced argument
to the degree where its remainder is below half an ulp. The Monte Carlo kernel's
logarithm (:mod:`snowmap.kernels.uncertainty`) reads its octave off the bits with
:data:`SQRT_HALF_BITS`.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

ROUND_SHIFT = 6755399441055744.0  # 1.5 * 2^52
LOG2_E = 1.4426950408889634
LN2_HI = 0.6931471806019545    # ln 2 rounded to 33 bits: n * LN2_HI is exact, |n| < 2^20
LN2_LO = -4.2009150726810846e-11  # ln 2 - LN2_HI
EXP_MAX = 709.782712893384     # ln(DBL_MAX): above, exp overflows
EXP_MIN = -708.3964185322641   # ln(DBL_MIN): below, exp would be subnormal

SQRT_HALF_BITS = 0x3FE6A09E667F3BCD  # the mantissa bits of sqrt(1/2) with exponent -1

TWO_OVER_PI = 0.6366197723675814
PIO2_1 = 1.5707963267341256    # pi/2 rounded to 33 bits
PIO2_2 = 6.077100506303966e-11  # the rest, rounded to 33 bits
PIO2_3 = 2.0222662487959506e-21  # what remains, to double precision
TRIG_MAX = 2.0 ** 19 * PIO2_1  # n * PIO2_1 stays exact up to here


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64 (a bit cast, no conversion)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, i):
    """The float64 whose IEEE-754 bits are the int64 ``i``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@njit(cache=True, nogil=True, inline='always')
def _round(x):
    """x rounded to the nearest integer (ties to even), and that integer's low bits.

    Adding 1.5 * 2^52 leaves no fraction bits, so the sum is rounded, and its low mantissa
    bits hold the integer in two's complement: plain float and integer arithmetic, unlike
    ``int(math.floor(x))``, which a vectorised loop would do one lane at a time.
    """
    shifted = x + ROUND_SHIFT
    return shifted - ROUND_SHIFT, _bits(shifted) - _bits(ROUND_SHIFT)


@njit(cache=True, nogil=True, inline='always')
def _exp_taylor(r):
    # Degree 13 for |r| <= ln(2)/2: the remainder r^14/14! < 5e-18.
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    return p * r + 1.0


@njit(cache=True, nogil=True, inline='always')
def exp(x):
    """e^x.

    Parameters
    ----------
    x : float

    Returns
    -------
    float
        e^x, within 1 ulp of glibc's; 0 for x < ln(DBL_MIN) = -708.3964 (no subnormals),
        inf for x > ln(DBL_MAX), NaN for NaN.
    """
    clamped = min(max(x, EXP_MIN), EXP_MAX)  # keeps 2^n a normal number
    n, k = _round(clamped * LOG2_E)
    r = (clamped - n * LN2_HI) - n * LN2_LO
    half = k >> 1  # 2^k in two factors: 2^1024 itself is not a double
    y = _exp_taylor(r) * _from_bits((half + 1023) << 52) * _from_bits((k - half + 1023) << 52)
    y = 0.0 if x < EXP_MIN else y
    y = math.inf if x > EXP_MAX else y
    return x if math.isnan(x) else y


@njit(cache=True, nogil=True, inline='always')
def _sin_taylor(r):
    # Degree 17 for |r| <= pi/4: the remainder r^19/19! < 1e-18.
    r2 = r * r
    p = 1.0 / 355687428096000.0
    p = p * r2 - 1.0 / 1307674368000.0
    p = p * r2 + 1.0 / 6227020800.0
    p = p * r2 - 1.0 / 39916800.0
    p = p * r2 + 1.0 / 362880.0
    p = p * r2 - 1.0 / 5040.0
    p = p * r2 + 1.0 / 120.0
    p = p * r2 - 1.0 / 6.0
    return r + r * r2 * p


@njit(cache=True, nogil=True, inline='always')
def _cos_taylor(r):
    # Degree 18 for |r| <= pi/4: the remainder r^20/20! < 1e-19.
    r2 = r * r
    p = -1.0 / 6402373705728000.0
    p = p * r2 + 1.0 / 20922789888000.0
    p = p * r2 - 1.0 / 87178291200.0
    p = p * r2 + 1.0 / 479001600.0
    p = p * r2 - 1.0 / 3628800.0
    p = p * r2 + 1.0 / 40320.0
    p = p * r2 - 1.0 / 720.0
    p = p * r2 + 1.0 / 24.0
    p = p * r2 - 0.5
    return 1.0 + r2 * p


@njit(cache=True, nogil=True, inline='always')
def _quarter_turns(x):
    """x = n pi/2 + r with |r| <= pi/4: returns (n mod 4, r)."""
    n, k = _round(x * TWO_OVER_PI)
    r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3
    return k & 3, r


@njit(cache=True, nogil=True, inline='always')
def _sin_of_quadrant(quadrant, r):
    # sin(n pi/2 + r) for n mod 4 = 0, 1, 2, 3: sin r, cos r, -sin r, -cos r.
    y = _cos_taylor(r) if quadrant & 1 else _sin_taylor(r)
    return -y if quadrant & 2 else y


@njit(cache=True, nogil=True, inline='always')
def sin(x):
    """sin(x), x [rad]: within 2 ulp of glibc's for |x| <= pi/2, NaN beyond 8.2e5."""
    quadrant, r = _quarter_turns(x)
    y = _sin_of_quadrant(quadrant, r)
    return y if abs(x) <= TRIG_MAX else math.nan


@njit(cache=True, nogil=True, inline='always')
def cos(x):
    """cos(x), x [rad]: within 2 ulp of glibc's for |x| <= pi/2, NaN beyond 8.2e5."""
    quadrant, r = _quarter_turns(x)
    y = _sin_of_quadrant((quadrant + 1) & 3, r)
    return y if abs(x) <= TRIG_MAX else math.nan


