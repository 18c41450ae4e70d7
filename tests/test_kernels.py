"""Hypothesis tests of the raster kernel: any block in, physical bounds out, never a crash."""

from __future__ import annotations

import math
import re

import llvmlite.binding as llvm
import numpy as np
import pytest
from asm import own_assembly
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numba import njit
from strategies import vehicles

from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    NOGO_NODATA,
    REASON_INVALID,
    REASON_NODATA,
    SINKAGE_BOUNDED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.kernels import nrmm as kernels
from snowmap.kernels.nrmm import run_nrmm_block
from snowmap.physics.nrmm.model import NrmmBase, belly_table, inputs_valid, nrmm_point, unread_belly_table
from snowmap.physics.vectorise import assume, compile_vectorised
from snowmap.vehicles import load_vehicle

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
            r = nrmm_point(d, rho, s, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, chains, model, vehicle,
                           SINKAGE_BOUNDED, belly_table(vehicle, model, SINKAGE_BOUNDED))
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


CODES = np.int8


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, SHAPE, elements=st.floats(0.0, 2.0)),
       arrays(np.float64, SHAPE, elements=st.floats(50.0, 600.0)),
       arrays(np.float64, SHAPE, elements=st.floats(-0.8, 0.8)),
       arrays(CODES, SHAPE, elements=st.integers(-1, 2)),
       arrays(CODES, SHAPE, elements=st.integers(-1, 3)), vehicles(),
       st.sampled_from([MODEL_UPDATED, MODEL_LEGACY]),
       st.sampled_from([SINKAGE_BOUNDED, SINKAGE_UNBOUNDED]))
def test_every_product_of_every_class_equals_the_point_model(depth, density, slope, surface,
                                                             substrate, vehicle, model, sinkage):
    # The kernel's passes are branch-free rewrites of the point model's control flow (and
    # its deep-snow pass recomputes the pixels the fast pass cannot take): each surface and
    # substrate code (negative: the scenario default) must give nrmm_point.
    default_surface, default_substrate = SURFACE_UNDISTURBED, SUBSTRATE_SOIL
    blocks = run_nrmm_block(depth, density, slope, vehicle, (0, 1), model, default_surface,
                            default_substrate, surface=surface, substrate=substrate,
                            sinkage=sinkage)
    products = ("speed", "sinkage", "resistance", "drawbar", "belly_drag", "reason")
    for (i, j), d in np.ndenumerate(depth):
        surf = default_surface if surface[i, j] < 0 else int(surface[i, j])
        sub = default_substrate if substrate[i, j] < 0 else int(substrate[i, j])
        for chains, out in zip((0, 1), blocks):
            r = nrmm_point(d, density[i, j], slope[i, j], surf, sub, chains, model, vehicle,
                           sinkage, belly_table(vehicle, model, sinkage))
            got = [out[p][i, j] for p in products]
            want = [np.float32(r.speed_kmh), np.float32(r.sinkage_m),
                    np.float32(r.total_resistance_n), np.float32(r.drawbar_coefficient),
                    np.float32(r.belly_drag_n), r.reason]
            np.testing.assert_array_equal(got, want, err_msg=f"pixel {i, j}, chains {chains}")
            assert out["valid_range"][i, j] == (r.out_of_range != 0)


def test_an_unknown_model_code_maps_invalid_input_as_the_point_model_says():
    depth = np.array([[0.5, math.nan, 0.0]])
    out, = run_nrmm_block(depth, np.full(depth.shape, 200.0), np.zeros(depth.shape),
                          load_vehicle("hemtt").params, (1,), 7, SURFACE_UNDISTURBED,
                          SUBSTRATE_SOIL)
    assert nrmm_point(0.5, 200.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 1, 7,
                      load_vehicle("hemtt").params).reason == REASON_INVALID
    assert out["reason"].tolist() == [[REASON_INVALID, REASON_NODATA, REASON_INVALID]]
    assert (out["nogo"] == NOGO_NODATA).all() and np.isnan(out["speed"]).all()


def test_an_unknown_sinkage_code_maps_invalid_input_as_the_point_model_says():
    depth, hemtt = np.array([[0.5, math.nan, 2.0]]), load_vehicle("hemtt").params
    out, = run_nrmm_block(depth, np.full(depth.shape, 200.0), np.zeros(depth.shape), hemtt,
                          (0,), MODEL_UPDATED, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, sinkage=7)
    assert out["reason"].tolist() == [[REASON_INVALID, REASON_NODATA, REASON_INVALID]]
    assert nrmm_point(0.5, 200.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0, MODEL_UPDATED,
                      hemtt, 7).reason == REASON_INVALID


# Packed float64 arithmetic on 4 or 8 lanes; a scalar loop has only the "sd" forms, and
# LLVM's SLP vectoriser, which packs pairs of scalar operations, uses xmm registers.
WIDE_PACKED_DOUBLE = re.compile(r"\bv(?:mul|add|sub)pd\s+%[yz]mm")


@pytest.mark.skipif(not llvm.get_host_cpu_features().get("avx", False),
                    reason="the host has no 256-bit vector registers")
# Not _deep_snow_pass: it gathers the deep pixels for _deep_columns, whose loop is the
# vectorised one (its own assembly, tests/asm.py: the whole listing would also hold the
# vectorised loops of callees linked beside a scalar pass).
@pytest.mark.parametrize("name", ["_fast_pass_updated", "_scenario_pass", "_deep_columns"])
def test_the_nrmm_passes_compile_to_vector_code(name):
    # A fresh copy of the pass, compiled as run_nrmm_block compiles the kernel. A libm call,
    # or a branch LLVM cannot turn into a select, would leave the loop scalar and 3x slower.
    fresh = njit(nogil=True, error_model="numpy")(getattr(kernels, name).py_func)
    n, vehicle = 64, load_vehicle("hemtt").params
    kept = (np.zeros((len(kernels.KEPT_FLOAT_FIELDS), n)),
            np.zeros((len(kernels.KEPT_FLAG_FIELDS) + 2, n), np.uint16))
    if name == "_deep_columns":
        args = (np.full(n, 1.5), np.full(n, 200.0), vehicle) + tuple(np.zeros((3, n)))
    elif name != "_scenario_pass":
        args = (np.ones(n), np.full(n, 200.0), np.zeros(n), np.full(n, -1, CODES),
                np.full(n, -1, CODES), SURFACE_UNDISTURBED, SUBSTRATE_SOIL, vehicle,
                unread_belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED)) + kept
    else:
        args = (1, vehicle) + kept + (
            np.zeros((1, len(kernels.FLOAT_PRODUCTS), 1, n), np.float32),
            np.zeros((1, len(kernels.CODE_PRODUCTS), 1, n), np.uint8), 0, 0)
    compile_vectorised(fresh, args)
    assembly = own_assembly(fresh)
    assert WIDE_PACKED_DOUBLE.search(assembly)  # the pass's own loop, no callee
    # Contiguous stores: scattered ones came with overlap checks that sent the loop to its
    # scalar copy on the rows of one array (_deep_columns with a signed index).
    assert "vscatter" not in assembly


def test_compiling_vectorised_prints_no_llvm_remarks(capfd):
    # A forced vector width cannot vectorise a loop with an early exit, and LLVM would
    # print a "remark: ... loop not vectorized" line for it.
    @njit
    def doubled_until_positive(xs, out):
        for j in range(xs.size):
            if xs[j] > 0.0:
                break
            out[j] = 2.0 * xs[j]

    xs = np.linspace(-1.0, 1.0, 8)
    compile_vectorised(doubled_until_positive, (xs, np.empty_like(xs)))
    assert "remark" not in capfd.readouterr().err


def test_an_assumed_condition_drops_its_test_from_the_compiled_code():
    # _deep_columns assumes its depths deeper than 64 cm so that the bound's test, which
    # guards the table reads, is gone (on AVX2 it was a branch per lane).
    @njit(nogil=True)
    def halved_if_deep(depth):
        return 0.5 * depth if depth > 0.64 else depth

    @njit(nogil=True)
    def halved_assumed_deep(depth):
        assume(depth > 0.64)
        return 0.5 * depth if depth > 0.64 else depth

    assert halved_if_deep(2.0) == halved_assumed_deep(2.0) == 1.0
    tested, assumed = (f.inspect_llvm(f.signatures[0]) for f in (halved_if_deep,
                                                                 halved_assumed_deep))
    assert "fcmp" in tested and "fcmp" not in assumed
    # In Python (NUMBA_DISABLE_JIT, or a kernel's py_func) it does nothing.
    assert halved_assumed_deep.py_func(2.0) == 1.0 and assume(False) is None


def test_the_row_scratch_keeps_every_nrmm_base_field():
    # A field added to NrmmBase must be kept between the passes (or be `valid`, which the
    # pixel status carries), else the scenario pass would rebuild a different NrmmBase.
    kept = kernels.KEPT_FLOAT_FIELDS + kernels.KEPT_FLAG_FIELDS
    assert sorted(kept + ("valid",)) == sorted(NrmmBase._fields)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, SHAPE, elements=wild), arrays(np.float64, SHAPE, elements=wild),
       arrays(np.int8, SHAPE, elements=st.integers(-1, 2)), vehicles(),
       st.sampled_from([MODEL_UPDATED, MODEL_LEGACY]))
def test_the_out_of_range_mask_is_the_kernels_and_names_each_range(depth, density, surface,
                                                                   vehicle, model):
    # The summary's share per fitted range (issue 19) comes from this mask: on every mapped
    # pixel it must be nrmm_point's out_of_range, and nonzero exactly where valid_range is 1.
    from snowmap.kernels.validity import nrmm_out_of_range

    out, = run_nrmm_block(depth, density, np.zeros(SHAPE), vehicle, (0,), model,
                          SURFACE_UNDISTURBED, SUBSTRATE_SOIL, surface=surface)
    mask = nrmm_out_of_range(depth, density, vehicle, SURFACE_UNDISTURBED, surface)
    mapped = out["nogo"] != NOGO_NODATA
    assert ((mask != 0) == (out["valid_range"] == 1))[mapped].all()
    for i, j in zip(*np.nonzero(mapped)):
        s = int(surface[i, j]) if surface[i, j] >= 0 else SURFACE_UNDISTURBED
        r = nrmm_point(depth[i, j], density[i, j], 0.0, s, SUBSTRATE_SOIL, 0, model, vehicle)
        assert mask[i, j] == r.out_of_range
