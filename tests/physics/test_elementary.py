"""The vectorisable exp, sin and cos against glibc's (numba's ``math`` functions), across
their domains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from snowmap.physics import elementary


def _over(f):
    """``f`` applied to each element of an array, in a numba loop."""
    @njit
    def apply(xs):
        return np.array([f(x) for x in xs])
    return apply


_exp, _sin, _cos = _over(elementary.exp), _over(elementary.sin), _over(elementary.cos)
# glibc's, which the kernels called before (NumPy's own SIMD exp differs from it by 1 ulp
# in a few % of arguments on AVX-512 machines).
_glibc_exp, _glibc_sin, _glibc_cos = _over(math.exp), _over(math.sin), _over(math.cos)


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.abs(want))


RNG = np.random.default_rng(20261215)


def test_exp_is_within_one_ulp_of_glibc():
    xs = np.concatenate([RNG.uniform(elementary.EXP_MIN, elementary.EXP_MAX, 300_000),
                         RNG.uniform(-30.0, 1.0, 300_000),  # -P/P_w of the NRMM maps
                         -np.abs(RNG.standard_normal(10_000)) * 1e-9,
                         [0.0, -0.0, 1.0, -1.0, elementary.EXP_MIN, elementary.EXP_MAX]])
    assert _ulps(_exp(xs), _glibc_exp(xs)).max() <= 1.0


def test_exp_at_the_ends_of_its_range():
    xs = np.array([math.nan, math.inf, -math.inf, -709.0, -1e300, 710.0, 1e300])
    got = _exp(xs)
    assert math.isnan(got[0])
    assert got[1:].tolist() == [math.inf, 0.0, 0.0, 0.0, math.inf, math.inf]


@pytest.mark.parametrize("mine, theirs", [(_sin, _glibc_sin), (_cos, _glibc_cos)])
def test_sin_and_cos_are_within_two_ulp_of_glibc_on_slopes(mine, theirs):
    xs = np.concatenate([RNG.uniform(-0.5 * math.pi, 0.5 * math.pi, 300_000),
                         RNG.standard_normal(10_000) * 1e-9, [0.0, 0.5 * math.pi, -0.5 * math.pi]])
    assert _ulps(mine(xs), theirs(xs)).max() <= 2.0


@pytest.mark.parametrize("mine, theirs", [(_sin, _glibc_sin), (_cos, _glibc_cos)])
def test_sin_and_cos_are_within_2e16_absolute_far_out(mine, theirs):
    # Away from +-pi/2 the result can be near 0, where a relative bound says little.
    xs = RNG.uniform(-elementary.TRIG_MAX, elementary.TRIG_MAX, 300_000)
    assert np.abs(mine(xs) - theirs(xs)).max() <= 2.3e-16


@pytest.mark.parametrize("mine", [_sin, _cos])
def test_sin_and_cos_beyond_their_range_are_nan(mine):
    xs = np.array([math.nan, math.inf, -math.inf, 1e6, -1e6])
    assert np.isnan(mine(xs)).all()


