"""The belly's share of the weight read off a vehicle's table against the root search."""

import math

import numpy as np
import pytest

from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    REASON_BELLY,
    REASON_GO,
    SINKAGE_BOUNDED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.kernels.nrmm import run_nrmm_block
from snowmap.physics.nrmm.belly_table import (
    TOLERANCE,
    node_density,
    node_depth,
    tabulated_belly_fraction,
)
from snowmap.physics.nrmm.model import (
    _solved_nodes,
    belly_equilibrium,
    belly_table,
    nrmm_point,
    unread_belly_table,
)
from snowmap.vehicles import load_vehicle


def _samples(vehicle, sinkage, n, seed):
    """Snow columns where the belly carries part of the weight (0 < f < 1, solved)."""
    rng = np.random.default_rng(seed)
    depth = np.exp(rng.uniform(math.log(0.3), math.log(8.0), n))
    density = rng.uniform(30.0, 700.0, n)
    solved = unread_belly_table(vehicle, MODEL_UPDATED, sinkage)
    for h, rho in zip(depth.tolist(), density.tolist()):
        f = belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, sinkage, solved)[0]
        if 0.0 < f < 1.0:
            yield h, rho, f


# A wheeled truck, a tracked carrier and the heaviest tank; bounded and unbounded sinkage.
@pytest.mark.parametrize("name", ["hemtt", "bv206", "m1"])
@pytest.mark.parametrize("sinkage", [SINKAGE_BOUNDED, SINKAGE_UNBOUNDED])
def test_the_tabulated_belly_share_is_the_root_searchs(name, sinkage):
    vehicle = load_vehicle(name).params
    table = belly_table(vehicle, MODEL_UPDATED, sinkage)
    solved = unread_belly_table(vehicle, MODEL_UPDATED, sinkage)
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
    # Measured 78-98 % of such columns read (the rest lie by the kinks of f: where the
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
                               unread_belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED))[0]
    assert 0.0 < f < 1e-4 and f != solved  # read off the table, not solved
    assert f == pytest.approx(solved, abs=TOLERANCE)


@pytest.mark.parametrize("model, sinkage", [(MODEL_LEGACY, SINKAGE_BOUNDED), (MODEL_UPDATED, 7)])
def test_the_legacy_model_and_unknown_codes_read_nothing(model, sinkage):
    # The legacy tracked sinkage steps with pressure (Eq. 3's classes): no table for it.
    table = belly_table(load_vehicle("m113").params, model, sinkage)
    assert not table.readable.any() and np.isnan(table.ratio).all()


def test_a_table_built_for_another_code_or_vehicle_reads_nothing():
    vehicle = load_vehicle("hemtt").params
    unbounded = belly_table(vehicle, MODEL_UPDATED, SINKAGE_UNBOUNDED)
    m1 = load_vehicle("m1").params
    another = belly_table(m1, MODEL_UPDATED, SINKAGE_BOUNDED)
    assert another.readable.any()
    for h, rho, f in _samples(vehicle, SINKAGE_BOUNDED, 200, seed=3):
        assert belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, unbounded)[0] == f
        assert belly_equilibrium(h, rho, MODEL_UPDATED, vehicle, SINKAGE_BOUNDED, another)[0] == f


@pytest.mark.parametrize("name, sinkage", [("m1", SINKAGE_UNBOUNDED), ("hemtt", SINKAGE_BOUNDED)])
def test_cells_next_to_the_first_touch_read_well_everywhere_in_them(name, sinkage):
    # Cells whose stencil holds nodes continued below the touch line err most at their
    # corners (a review found 2.8e-4 on the M1 when only centres and edge midpoints were
    # checked; continued 8 nodes deep, 6.6e-5 between the 25 points checked now): every
    # readable one, on a 7 x 7 grid between the points the build checks.
    vehicle = load_vehicle(name).params
    table = belly_table(vehicle, MODEL_UPDATED, sinkage)
    # The gap grows with depth and falls with density: a stencil's clear nodes, if any, lie
    # in its shallowest row, at its densest end.
    cells = [(i, j) for i, j in zip(*np.nonzero(table.readable))
             if _gap_node(vehicle, sinkage, i - 1, j + 2) <= 0.0]
    assert len(cells) > 50
    offsets = np.linspace(0.05, 0.95, 7)
    t, s = (a.ravel() for a in np.meshgrid(offsets, offsets, indexing="ij"))
    for i, j in cells:
        f, gap = _solved_nodes(vehicle, sinkage, node_depth(i + t), node_density(j + s))
        read = np.array([tabulated_belly_fraction(node_depth(i + a), node_density(j + b), g,
                                                  MODEL_UPDATED, vehicle, sinkage, table)
                         for a, b, g in zip(t, s, gap)])
        touching = (gap > 0.0) & np.isfinite(read)
        assert np.abs(read[touching] - f[touching]).max(initial=0.0) <= 2 * TOLERANCE


def _gap_node(vehicle, sinkage, i, j):
    """z_0 - c [m] at node (i, j)."""
    return _solved_nodes(vehicle, sinkage, node_depth(np.array([float(i)])),
                         node_density(np.array([float(j)])))[1][0]


def test_the_belly_is_the_reason_where_it_carries_load_on_snow_it_cannot_compact():
    # M1 in 2 m of 560 kg/m^3 snow: denser than Eq. 9's compacted state under its 2.39 m
    # belly (524 kg/m^3), so the belly carries 201 kN without sinking in (penetration 0);
    # on 20 deg it is NOGO, and the reason is the belly, not traction.
    m1 = load_vehicle("m1").params
    r = nrmm_point(2.0, 560.0, math.radians(20.0), SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0,
                   MODEL_UPDATED, m1, SINKAGE_BOUNDED)
    assert r.belly_penetration_m == 0.0 and r.belly_load_n > 1e5
    assert r.reason == REASON_BELLY


def test_a_map_reads_the_table_and_builds_none_where_no_gear_reaches_its_clearance():
    # A vehicle no other test builds a table for (the cache counts the builds).
    hemtt = load_vehicle("hemtt").params
    vehicle = hemtt._replace(weight_n=hemtt.weight_n * 1.001)
    shallow = np.full((2, 3), 0.9 * vehicle.ground_clearance_m)
    builds = belly_table.cache_info().misses
    run_nrmm_block(shallow, np.full(shallow.shape, 250.0), np.zeros(shallow.shape), vehicle, (0,),
                   MODEL_UPDATED, SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    assert belly_table.cache_info().misses == builds
    # 1.75 m of 380 kg/m^3 snow: the belly drags, in a readable cell where the table's f
    # differs from the root search's visibly in float32 products.
    out, = run_nrmm_block(np.full((2, 3), 1.75), np.full((2, 3), 380.0), np.zeros((2, 3)), vehicle,
                          (0,), MODEL_UPDATED, SURFACE_UNDISTURBED, SUBSTRATE_SOIL)
    assert belly_table.cache_info().misses == builds + 1
    table = belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED)
    args = (1.75, 380.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0, MODEL_UPDATED, vehicle,
            SINKAGE_BOUNDED)
    read, solved = nrmm_point(*args, table), nrmm_point(*args, unread_belly_table(vehicle, MODEL_UPDATED,
                                                                                 SINKAGE_BOUNDED))
    assert read.belly_drag_n > 0.0 and np.float32(read.belly_drag_n) != np.float32(solved.belly_drag_n)
    assert (out["belly_drag"] == np.float32(read.belly_drag_n)).all()
    assert (out["sinkage"] == np.float32(read.sinkage_m)).all()
