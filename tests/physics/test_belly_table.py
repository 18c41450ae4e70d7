"""The belly's share of the weight read off a vehicle's table against the root search."""

import math

import numpy as np
import pytest

from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    REASON_GO,
    SINKAGE_BOUNDED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.physics.nrmm.belly_table import TOLERANCE
from snowmap.physics.nrmm.model import belly_equilibrium, belly_table, nrmm_point, unread_belly_table
from snowmap.vehicles import load_vehicle


def _samples(vehicle, sinkage, n, seed):
    """Snow columns where the belly carries part of the weight (0 < f < 1, solved)."""
    rng = np.random.default_rng(seed)
    depth = np.exp(rng.uniform(math.log(0.3), math.log(8.0), n))
    density = rng.uniform(30.0, 700.0, n)
    solved = unread_belly_table(MODEL_UPDATED, sinkage)
    for h, rho in zip(depth.tolist(), density.tolist()):
        f = belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, sinkage, solved)[0]
        if 0.0 < f < 1.0:
            yield h, rho, f


# A wheeled truck, a tracked carrier and the heaviest tank; bounded and unbounded sinkage.
@pytest.mark.parametrize("name", ["hemtt", "bv206", "m1"])
@pytest.mark.parametrize("sinkage", [SINKAGE_BOUNDED, SINKAGE_UNBOUNDED])
def test_the_tabulated_belly_share_is_the_root_searchs(name, sinkage):
    vehicle = load_vehicle(name).params
    table, solved = belly_table(vehicle, MODEL_UPDATED, sinkage), unread_belly_table(MODEL_UPDATED, sinkage)
    read = total = 0
    rng = np.random.default_rng(1)
    for h, rho, f in _samples(vehicle, sinkage, 2500, seed=7):
        total += 1
        tabulated = belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, sinkage, table)
        if tabulated[0] == f:
            continue  # not readable there: solved, the same to the bit
        read += 1
        # The cells are checked at their centre only (where a cubic errs most): 2x margin.
        assert abs(tabulated[0] - f) <= 2 * TOLERANCE
        slope = math.radians(rng.uniform(0.0, 20.0))
        exact = nrmm_point(h, rho, slope, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0, MODEL_UPDATED,
                           vehicle, sinkage, solved)
        fast = nrmm_point(h, rho, slope, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0, MODEL_UPDATED,
                          vehicle, sinkage, table)
        assert fast.reason == exact.reason
        if exact.reason == REASON_GO:
            assert fast.speed_kmh == pytest.approx(exact.speed_kmh, rel=1e-5)
        assert fast.belly_drag_n == pytest.approx(exact.belly_drag_n, rel=1e-3, abs=1.0)
    # Measured 83-99 % of such columns read (the rest lie by the kinks of f: where the
    # belly first touches beyond the continued nodes, high-centred, 64 cm): a table that
    # stopped being read would fail here.
    assert total > 300 and read >= 0.75 * total


def test_the_share_starts_from_zero_where_the_belly_first_touches():
    # f = r (z_0 - c): read where the gear passes its clearance by a hair, it is a hair.
    vehicle = load_vehicle("hemtt").params
    table = belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED)
    density = 250.0
    low, high = 0.7, 2.0  # clear at 0.7 m, touching at 2 m
    for _ in range(60):
        mid = 0.5 * (low + high)
        touching = belly_equilibrium(mid, density, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, table)[0] > 0
        low, high = (low, mid) if touching else (mid, high)
    f = belly_equilibrium(high + 1e-6, density, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, table)[0]
    solved = belly_equilibrium(high + 1e-6, density, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED,
                               unread_belly_table(MODEL_UPDATED, SINKAGE_BOUNDED))[0]
    assert 0.0 < f < 1e-4 and f != solved  # read off the table, not solved
    assert f == pytest.approx(solved, abs=TOLERANCE)


@pytest.mark.parametrize("model, sinkage", [(MODEL_LEGACY, SINKAGE_BOUNDED), (MODEL_UPDATED, 7)])
def test_the_legacy_model_and_unknown_codes_read_nothing(model, sinkage):
    # The legacy tracked sinkage steps with pressure (Eq. 3's classes): no table for it.
    table = belly_table(load_vehicle("m113").params, model, sinkage)
    assert not table.readable.any() and np.isnan(table.ratio).all()


def test_a_table_built_for_another_code_reads_nothing():
    vehicle = load_vehicle("hemtt").params
    unbounded = belly_table(vehicle, MODEL_UPDATED, SINKAGE_UNBOUNDED)
    solved = unread_belly_table(MODEL_UPDATED, SINKAGE_BOUNDED)
    for h, rho, f in _samples(vehicle, SINKAGE_BOUNDED, 200, seed=3):
        assert belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, unbounded)[0] == f
        assert belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, solved)[0] == f
