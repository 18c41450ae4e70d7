"""The exact-solve helpers of the rover table path and the jumps they exist for."""

import math

import numpy as np
import pytest

from snowmap.families.rover import rover_table
from snowmap.physics.wheel.balance import WHEEL_BURIED, WHEEL_OK
from snowmap.physics.wheel.extras import GROUSER_PAPER, min_grouser_count
from snowmap.physics.wheel.rover import (
    TORQUE_MARGIN_NM,
    _grouser_switch_sinkage,
    _inverse_capacity,
    build_rover_table,
    pixel_snow,
    rover_point,
    rover_point_table,
    slip_nodes,
    wheel_at_slip,
)
from snowmap.rovers import load_rover
from snowmap.snow_presets import load_snow_preset

FROSTY = load_rover("frostyboy").params
POOR = load_snow_preset("poorly-bonded").params()
DENSITY = load_snow_preset("dry-snow-by-density").params()
PAPER = FROSTY._replace(grouser_rule=GROUSER_PAPER)  # the Eq. 15 switch, whose jumps the table must follow


@pytest.fixture(scope="module")
def table():
    return build_rover_table(PAPER, POOR)


@pytest.mark.parametrize("guess_factor", [0.9, 0.999, 1.001, 1.2])
def test_warm_started_wheel_solve_equals_the_cold_one(guess_factor):
    # 1.06 m of 140 kg/m^3 snow (z_w = 0.91 m > radius, so the wheel can bury) at 11 deg:
    # whatever the sinkage guess, the bracketed solve must land on wheel_at_slip's root.
    px = pixel_snow(1.061, 140.1, FROSTY.wheel_width_m, POOR)
    load = FROSTY.weight_n * math.cos(math.radians(11.15)) / FROSTY.wheels
    for slip in slip_nodes(FROSTY.max_slip):
        cold = wheel_at_slip(px, load, slip, FROSTY)
        guess = min(cold[1] * guess_factor, 0.99 * FROSTY.wheel_radius_m)
        warm = wheel_at_slip(px, load, slip, FROSTY, guess)
        assert warm[0] == cold[0]
        if cold[0] == WHEEL_OK:
            np.testing.assert_allclose(warm[1:], cold[1:], rtol=1e-7, atol=1e-7)


def test_capacity_is_where_the_wheel_buries():
    # solve_entry_angle calls a wheel buried when the 90 deg entry angle cannot carry the
    # load: 0.1 % either side of 1 / _inverse_capacity must give OK and BURIED.
    px = pixel_snow(1.061, 140.1, FROSTY.wheel_width_m, POOR)
    for slip in (0.0, 0.45, 0.5, 0.9):
        capacity = 1.0 / _inverse_capacity(px, slip, FROSTY)
        assert wheel_at_slip(px, 0.999 * capacity, slip, FROSTY)[0] == WHEEL_OK
        assert wheel_at_slip(px, 1.001 * capacity, slip, FROSTY)[0] == WHEEL_BURIED
    # Shallower than the radius the dense layer stops the wheel first: never buried.
    assert _inverse_capacity(pixel_snow(0.2, 140.1, FROSTY.wheel_width_m, POOR), 0.5, FROSTY) == 0.0


def test_grouser_switch_sinkage_brackets_the_eq15_rule():
    # With the paper's switch, FrostyBoy's 68 grousers stop counting (bulldozing on) just
    # above the switch sinkage; the continuous rule has no switch.
    assert _grouser_switch_sinkage(0.0, FROSTY) == math.inf
    paper = PAPER
    for slip in (-0.5, 0.0, 0.3):
        z = _grouser_switch_sinkage(slip, paper)
        assert 0.0 < z < FROSTY.wheel_radius_m
        count = [min_grouser_count(slip, FROSTY.grouser_height_m, s, FROSTY.wheel_radius_m)
                 for s in (z - 1e-9, z + 1e-9)]
        assert count[0] < FROSTY.grousers <= count[1]
    # At slip 0.5 Eq. 15 asks 2 pi (1 - 0.5) / (h / r) = 62.8 grousers even at the axle
    # (z = r, gap = h / r = 0.05): they always count.
    assert _grouser_switch_sinkage(0.5, paper) == math.inf


@pytest.mark.slow
def test_table_follows_burial_and_grouser_jumps(table):
    # Figure 4's former worst pixel: at slip 0.5, 7 of the 8 cell corners are buried and the
    # eighth counts its grousers (-23 N). The direct solve is buried at that node, so the
    # largest pull is that of the bulldozed nodes below it, -2119 N for the rover, which the
    # old table reported as -119 N. Now within 0.5 %.
    for h, rho, deg in [(1.061, 140.1, 11.15), (1.0729, 154.44, 9.768), (1.0482, 134.72, 27.04)]:
        d = rover_point(h, rho, math.radians(deg), PAPER, POOR)
        t = rover_point_table(h, rho, math.radians(deg), table)
        assert t.reason == d.reason
        assert abs(t.drawbar_pull_n - d.drawbar_pull_n) <= 0.005 * abs(d.drawbar_pull_n)


def test_table_torque_is_within_its_margin_where_the_grouser_share_reaches_zero():
    # The map's snow (dry-snow-by-density), the continuous grouser rule: where the share
    # reaches 0 between the slip nodes around i*, the table once interpolated the clipped share
    # and was off by up to 1.3 N m in torque (figure 4's scene), over its 0.3 N m margin. With
    # the share tabulated before the clip and the kink placed between the nodes, every pixel's
    # torque at i* is within TORQUE_MARGIN_NM of the direct solve, and the reasons agree.
    table = rover_table(FROSTY, DENSITY)
    rng = np.random.default_rng(21)
    kinked = 0
    for depth, density, deg in zip(rng.uniform(0.05, 1.2, 400), rng.uniform(150.0, 300.0, 400),
                                   rng.uniform(0.0, 12.0, 400)):
        direct = rover_point(depth, density, math.radians(deg), FROSTY, DENSITY)
        tab = rover_point_table(depth, density, math.radians(deg), table)
        assert tab.reason == direct.reason
        if math.isfinite(direct.slip):
            assert abs(tab.torque_nm - direct.torque_nm) <= TORQUE_MARGIN_NM
            px = pixel_snow(depth, density, FROSTY.wheel_width_m, DENSITY)
            load = FROSTY.weight_n * math.cos(math.radians(deg)) / FROSTY.wheels
            below = slip_nodes(FROSTY.max_slip)[np.searchsorted(slip_nodes(FROSTY.max_slip), direct.slip) - 1]
            shares = [_share(px, load, s) for s in (below, below + 0.05)]
            kinked += int(shares[0] > 0.0 >= shares[1])
    assert kinked >= 20  # the case the test is for is common among these pixels


def _share(px, load, slip):
    """The continuous grouser share's unclipped value (1 - n_g / n_g,min) of FrostyBoy at a slip."""
    z = wheel_at_slip(px, load, slip, FROSTY)[1]
    return 1.0 - FROSTY.grousers / min_grouser_count(slip, FROSTY.grouser_height_m, z, FROSTY.wheel_radius_m)


@pytest.mark.parametrize("depth, density, deg", [
    (0.000206418, 300.0266, 26.3088), (0.000194265, 299.6418, 27.7070),  # figure 4's scene, 10 % off
    (0.000312432, 292.2620, 16.1985), (0.000629407, 285.1634, 17.8109),
    (0.000228677, 210.0329, 7.4136), (0.000353605, 212.9037, 6.7737),    # the FrostyBoy demo: GO, wrongly
])
def test_table_pull_in_snow_thinner_than_a_millimetre(depth, density, deg):
    # Across the first z_w cells (0 to ~1 mm) the wheel goes from the base's Coulomb friction
    # to shearing the snow, and the interpolated largest pull was off by up to 11 % (figure
    # 4's scene); the last two pixels the demo map called GO with +0.4 and +8.7 N of tow
    # margin, which the direct solve puts at -14.3 and -4.9 N (NOGO, traction). Those cells
    # now take the exact largest pull (THIN_SNOW_CELLS).
    table = rover_table(FROSTY, DENSITY)
    d = rover_point(depth, density, math.radians(deg), FROSTY, DENSITY)
    t = rover_point_table(depth, density, math.radians(deg), table)
    assert t.reason == d.reason
    assert abs(t.drawbar_pull_n - d.drawbar_pull_n) <= 0.005 * abs(d.drawbar_pull_n)
