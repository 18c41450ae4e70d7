"""Hypothesis tests of the raster kernel: any block in, physical bounds out, never a crash."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from snowmap.codes import (MODEL_LEGACY, MODEL_UPDATED, NOGO_NODATA, REASON_INVALID,
                           REASON_NODATA, SUBSTRATE_SOIL, SURFACE_UNDISTURBED)
from snowmap.kernels import run_nrmm_block
from snowmap.physics.nrmm.model import inputs_valid, nrmm_point
from snowmap.vehicles import load_vehicle
from strategies import vehicles

SHAPE = (6, 7)
# Any float, including NaN, inf, negatives and values beyond ice density.
wild = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                 st.floats(-1.0, 1000.0))


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, SHAPE, elements=wild), arrays(np.float64, SHAPE, elements=wild),
       arrays(np.float64, SHAPE, elements=st.floats(-1.6, 1.6)), vehicles(),
       st.integers(0, 1), st.sampled_from([MODEL_UPDATED, MODEL_LEGACY]))
def test_kernel_bounds_and_codes(depth, density, slope, vehicle, chains, model):
    out, = run_nrmm_block(depth, density, slope, vehicle, (chains,), model,
                          SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    vmax_kmh = vehicle.max_speed_ms * 3.6
    for (i, j), d in np.ndenumerate(depth):
        rho, s = density[i, j], slope[i, j]
        if math.isnan(d) or math.isnan(s) or (math.isnan(rho) and 0.0 < d <= 50.0):
            assert out["reason"][i, j] == REASON_NODATA and out["nogo"][i, j] == NOGO_NODATA
            assert math.isnan(out["speed"][i, j])
        elif not inputs_valid(d, rho, s, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, model):
            assert out["reason"][i, j] == REASON_INVALID and out["nogo"][i, j] == NOGO_NODATA
            assert math.isnan(out["speed"][i, j]) and math.isnan(out["sinkage"][i, j])
        else:
            assert out["nogo"][i, j] in (0, 1)
            assert 0.0 <= out["speed"][i, j] <= np.float32(vmax_kmh)
            assert (out["speed"][i, j] == 0.0) == (out["nogo"][i, j] == 1)
            assert 0.0 <= out["sinkage"][i, j] <= np.float32(d)
            assert math.isfinite(out["resistance"][i, j]) and math.isfinite(out["drawbar"][i, j])
            assert out["valid_range"][i, j] in (0, 1)
            r = nrmm_point(d, rho, s, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, chains, model, vehicle)
            assert out["speed"][i, j] == np.float32(r.speed_kmh)


def test_an_impossible_depth_is_invalid_even_without_a_density():
    # The Sturm density of a negative depth is NaN: the pixel is invalid input, not nodata,
    # so that --strict and the summary's invalid_input count see it.
    depth = np.array([[-0.5, math.inf, 60.0, 0.5]])
    density = np.full(depth.shape, math.nan)
    out, = run_nrmm_block(depth, density, np.zeros(depth.shape), load_vehicle("hemtt").params,
                          (0,), MODEL_UPDATED, SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    assert out["reason"].tolist() == [[REASON_INVALID] * 3 + [REASON_NODATA]]
    assert (out["nogo"] == NOGO_NODATA).all() and np.isnan(out["speed"]).all()


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, SHAPE, elements=wild), arrays(np.float64, SHAPE, elements=wild),
       arrays(np.float64, SHAPE, elements=st.floats(-1.6, 1.6)), vehicles(),
       st.sampled_from([MODEL_UPDATED, MODEL_LEGACY]))
def test_both_chain_scenarios_in_one_pass_equal_one_at_a_time(depth, density, slope, vehicle,
                                                              model):
    # The kernel shares the chain-independent part of a pixel between the scenarios.
    args = (SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    both = run_nrmm_block(depth, density, slope, vehicle, (0, 1), model, *args)
    for k, chains in enumerate((0, 1)):
        alone, = run_nrmm_block(depth, density, slope, vehicle, (chains,), model, *args)
        for product, values in alone.items():
            np.testing.assert_array_equal(both[k][product], values, err_msg=product)
