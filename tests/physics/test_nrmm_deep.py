"""Deep snow: the bounded sinkage, the belly model and the cases of issue 19."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import gammainc
from strategies import vehicles

from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    REASON_BELLY,
    REASON_GO,
    SINKAGE_BOUNDED,
    SINKAGE_BOUNDED_CLEAR,
    SINKAGE_FITTED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.physics.nrmm.model import nrmm_base, nrmm_point
from snowmap.physics.nrmm.sinkage import (
    FIT_DEPTH_M,
    compaction_layer_depths,
    footing_radius,
    sinkage_updated,
    sinkage_updated_deep,
    stress_ratio_boussinesq,
)
from snowmap.vehicles import load_vehicle


def point(vehicle, depth, density, slope_deg=0.0, sinkage=SINKAGE_BOUNDED, model=MODEL_UPDATED):
    return nrmm_point(depth, density, math.radians(slope_deg), SURFACE_UNDISTURBED,
                      SUBSTRATE_SOIL, 0, model, load_vehicle(vehicle).params, sinkage)


def _adaptive_layer_depths(depth, x, radius):
    """The two integrals of compaction_layer_depths' docstring in y, by scipy's adaptive
    quad (not the table's substitution), with their limits at x = 0."""
    def ratio(y):
        return stress_ratio_boussinesq(y, radius)

    def weight_z(y):
        return ratio(y) if x == 0 else math.expm1(-x * ratio(y)) / math.expm1(-x)

    def weight_w(y):
        if x == 0:
            return ratio(y) ** 2
        # 1 - (1 + u) e^-u is P(2, u), the regularised incomplete gamma function: no
        # cancellation at small u.
        return gammainc(2, x * ratio(y)) / gammainc(2, x)

    return tuple(min(FIT_DEPTH_M + quad(w, FIT_DEPTH_M, depth, limit=400, epsrel=1e-11)[0],
                     depth) for w in (weight_z, weight_w))


@pytest.mark.parametrize("depth, x, radius", [(1.0, 1.0, 0.3), (2.0, 33.0, 0.28),
                                              (5.0, 0.92, 0.63), (50.0, 100.0, 1.2),
                                              (3.0, 500.0, 0.3), (10.0, 700.0, 0.05),
                                              (2.0, 0.0, 0.5), (2.0, 1e-6, 0.5),
                                              (0.65, 5.0, 2.5), (50.0, 0.01, 0.02)])
def test_compaction_layer_depths_match_adaptive_quadrature(depth, x, radius):
    # The tabulated integrals within 1e-6 of the effective depths (measured: 4e-7 at
    # worst; the 16-node rule of before was within 0.3 % for x <= 100, 0.8 % at 500).
    exact = _adaptive_layer_depths(depth, x, radius)
    assert compaction_layer_depths(depth, x, 1.0, radius, SINKAGE_BOUNDED) == pytest.approx(
        exact, rel=1e-6)


def test_compaction_layer_depths_are_accurate_over_the_whole_table():
    # 300 draws over the ranges a map meets and beyond: x log-uniform in 1e-3..700, footing
    # radius 0.03..2 m (tire patches to bellies), snow 0.65..50 m.
    rng = np.random.default_rng(19)
    worst = 0.0
    for x, radius, depth in zip(10 ** rng.uniform(-3, math.log10(700), 300),
                                10 ** rng.uniform(-1.5, 0.3, 300),
                                10 ** rng.uniform(math.log10(0.65), math.log10(50), 300)):
        exact = np.array(_adaptive_layer_depths(depth, x, radius))
        table = np.array(compaction_layer_depths(depth, x, 1.0, radius, SINKAGE_BOUNDED))
        worst = max(worst, np.max(np.abs(table - exact) / exact))
    assert worst < 1e-6


def test_a_footing_without_area_compacts_the_fitted_layer_only():
    # a = 0: no stress below the surface layer, h_z = h_W = H to the bit.
    assert compaction_layer_depths(3.0, 10.0, 1.0, 0.0, SINKAGE_BOUNDED) == (FIT_DEPTH_M,
                                                                              FIT_DEPTH_M)


def test_boussinesq_circle_is_one_at_the_surface_and_falls_as_one_over_y_squared():
    # sigma_z/q = 1 - (1 + (a/y)^2)^-1.5: 1 at y -> 0, 1.5 a^2 / y^2 far below.
    assert stress_ratio_boussinesq(0.0, 0.5) == 1.0
    assert stress_ratio_boussinesq(100.0, 0.5) == pytest.approx(1.5 * 0.25 / 1e4, rel=1e-3)


@pytest.mark.parametrize("depth", [0.05, 0.3, 0.64])
@pytest.mark.parametrize("width, pressure", [(0.62, 13.33), (0.406, 159.0), (0.381, 51.2)])
def test_bounded_equals_the_seed_inside_the_fitted_depth(depth, width, pressure):
    # Eqs. 9-11 to the last bit up to the deepest fitted snow (64 cm, Sec. 3.1).
    z, z_w, z_work = sinkage_updated_deep(depth, 200.0, width, pressure, 0.5, SINKAGE_BOUNDED)
    assert z == sinkage_updated(depth, 200.0, width, pressure)
    assert z_w == z_work


def test_unbounded_is_the_seed_at_any_depth():
    z, _, _ = sinkage_updated_deep(3.0, 150.0, 0.4, 159.0, 0.28, SINKAGE_UNBOUNDED)
    assert z == sinkage_updated(3.0, 150.0, 0.4, 159.0)


def test_bounded_sinkage_levels_off_and_depends_on_load_and_footing():
    def z(depth, pressure, area):
        return sinkage_updated_deep(depth, 150.0, 0.4, pressure, footing_radius(area),
                                    SINKAGE_BOUNDED)[0]

    # Continuous at 64 cm, rising with depth, levelling off: the 25 m from 25 to 50 m of
    # snow add less than 5 % (the seed's form would double the sinkage).
    assert z(FIT_DEPTH_M + 1e-9, 100.0, 0.3) == pytest.approx(z(FIT_DEPTH_M, 100.0, 0.3))
    assert z(1.0, 100.0, 0.3) < z(2.0, 100.0, 0.3) < z(25.0, 100.0, 0.3) < z(50.0, 100.0, 0.3)
    assert z(50.0, 100.0, 0.3) < 1.05 * z(25.0, 100.0, 0.3)
    # Unlike a constant asymptote (Bodin's z_w = 0.53 m), the bound grows with the pressure
    # and the footing: deep powder stops a heavy footing, not a light one.
    assert z(3.0, 20.0, 0.3) < z(3.0, 160.0, 0.3)
    assert z(3.0, 100.0, 0.1) < z(3.0, 100.0, 1.0)
    assert z(3.0, 160.0, 1.0) > 1.0 > 0.53


def test_over_snow_carrier_goes_in_deep_settled_snow():
    # Issue 19: an over-snow tracked carrier (Bv206, 13.3 kPa) must be GO at a finite speed in
    # deep settled snow where such carriers operate: 1.5 m of 300 kg/m^3 and the demo's median
    # 1.44 m at 250 kg/m^3. Unbounded, its asymptotic rut z_w would be 0.96 m under 0.35 m
    # of clearance; bounded the rut is about 0.4 m and the belly only touches.
    for depth, density in ((1.5, 300.0), (1.44, 250.0), (3.0, 350.0)):
        r = point("bv206", depth, density)
        assert r.reason == REASON_GO
        assert 5.0 < r.speed_kmh < 52.0
        assert r.sinkage_m < 0.5
    assert point("bv206", 1.5, 300.0, sinkage=SINKAGE_UNBOUNDED).max_sinkage_m > 0.9


def test_heavy_truck_in_two_metres_of_powder_is_high_centred():
    # Issue 19: the HEMTT in 2 m of 100 kg/m^3 snow stays NOGO, for the belly: its tires sink
    # about 1.6 m, the belly is about 1 m deep in the snow and drags with 23 kN (13.4 kN of
    # it the passive resistance of the snow's weight); without the belly drag the gear alone
    # would pull 22 kN. The margin is small (-1.3 kN, 0.4 % of the weight).
    r = point("hemtt", 2.0, 100.0)
    assert r.reason == REASON_BELLY
    assert r.speed_kmh == 0.0
    assert r.belly_penetration_m > 0.9
    assert r.belly_drag_n > r.drawbar_n + r.belly_drag_n > 0.0
    assert r.drawbar_n < 0.0


def test_truck_does_clearly_worse_than_the_carrier_in_a_metre_of_fresh_snow():
    # Issue 19: in 1 m of fresh snow (100 kg/m^3) the trucks' drawbar coefficient is at most
    # half the Bv206's (0.218): HEMTT 0.106, FMTV 0.052, HMMWV NOGO.
    carrier = point("bv206", 1.0, 100.0)
    assert carrier.reason == REASON_GO
    for truck in ("hemtt", "fmtv", "hmmwv"):
        r = point(truck, 1.0, 100.0)
        assert r.drawbar_coefficient < 0.5 * carrier.drawbar_coefficient
    assert point("hmmwv", 1.0, 100.0).reason == REASON_BELLY


def test_civ_undercarriage_case_of_crrel_95_7():
    # CRREL Report 95-7: the CIV in 32-34 cm of 0.16 g/cm^3 snow sank about 28 cm and its
    # undercarriage dragged with 734-770 N, on a slope without which, the report says, it
    # would have been immobilised. VALIDATION data: no constant is fitted on it (the form of
    # the belly drag was chosen after comparing with it; docs/VALIDATION.md says so).
    r = point("civ", 0.33, 160.0)
    assert r.sinkage_m == pytest.approx(0.28, abs=0.02)           # model 0.294 m
    assert r.belly_penetration_m > 0.0 and r.belly_load_n > 0.0
    # Within a factor of 3 of the measured 752 N: the model says 1.77 kN (front compaction
    # 707 N, friction 904 N, passive 161 N).
    assert 752.0 / 3 < r.belly_drag_n < 3 * 752.0
    # Immobilised on level ground, as the report says; the gear alone, without any belly
    # drag, would already be 305 N short there.
    assert r.reason == REASON_BELLY
    # It kept moving on a slope: GO from about 4.8 deg downhill.
    assert point("civ", 0.33, 160.0, slope_deg=-5.0).reason == REASON_GO
    assert point("civ", 0.33, 160.0, slope_deg=-4.5).reason == REASON_BELLY


@pytest.mark.parametrize("vehicle, density", [("bv206", 250.0), ("hemtt", 150.0),
                                               ("m113", 200.0)])
def test_speed_and_drawbar_are_continuous_where_the_belly_touches(vehicle, density):
    # The depth at which the sinkage reaches the clearance, by bisection; across it the
    # drawbar and the speed move by what 0.1 mm of extra snow explains, not by a cliff.
    clearance = load_vehicle(vehicle).params.ground_clearance_m
    low, high = 0.1, 3.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if point(vehicle, mid, density).sinkage_m <= clearance else (low, mid)
    before, after = point(vehicle, low - 1e-4, density), point(vehicle, high + 1e-4, density)
    assert before.belly_penetration_m == 0.0 < after.belly_penetration_m < 1e-3
    assert after.belly_drag_n < 100.0
    assert abs(after.drawbar_n - before.drawbar_n) < 100.0
    assert abs(after.speed_kmh - before.speed_kmh) < 0.5
    assert before.reason == after.reason


def test_legacy_model_keeps_its_unbounded_sinkage():
    # Eq. 2: z = h (1 - 100/500) at any depth; the bound is a property of the updated model.
    r = point("m113", 3.0, 100.0, model=MODEL_LEGACY)
    assert r.sinkage_m == pytest.approx(2.4)


def test_traction_is_continuous_from_bare_ground_into_thin_snow():
    # Issue 19: the CIV had 10.7 kN of high-slip traction on bare ground and 6.7 kN at 1 mm of
    # snow. Now 1 mm moves it by 1/35 of the way to the snow's value, reached at 3.5 cm (the
    # shallowest fitted snow), where the model is as before.
    civ = load_vehicle("civ").params
    def traction(depth):
        return nrmm_point(depth, 200.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0,
                          MODEL_UPDATED, civ).gross_traction_n
    bare, snow = traction(0.0), traction(0.035)
    assert bare == pytest.approx(0.6 * civ.weight_n * 1.2 / 1.63)   # 10.9 kN
    assert traction(0.001) == pytest.approx(bare + (snow - bare) / 35)
    assert abs(traction(1e-9) - bare) < 1e-3


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.floats(0.0, 0.7), st.floats(0.0, 3.0)), st.floats(50.0, 600.0),
       st.floats(-0.8, 0.8), st.integers(0, 2), st.integers(0, 3), vehicles(),
       st.sampled_from([MODEL_UPDATED, MODEL_LEGACY]),
       st.sampled_from([SINKAGE_BOUNDED, SINKAGE_UNBOUNDED]))
def test_the_belly_clear_sinkages_are_the_users_where_the_map_kernels_keep_them(
        depth, density, slope, surface, substrate, vehicle, model, sinkage):
    # The map kernels' fast pass computes SINKAGE_FITTED everywhere, then the bounded updated
    # model SINKAGE_BOUNDED_CLEAR on undisturbed snow deeper than 64 cm, then the user's code
    # where the gear so far sinks below its clearance (snowmap.kernels.nrmm); every pixel
    # they keep must be the user's to the last bit.
    kept = nrmm_base(depth, density, slope, surface, substrate, model, vehicle, SINKAGE_FITTED)
    undisturbed = surface == SURFACE_UNDISTURBED
    if (undisturbed and model == MODEL_UPDATED and sinkage == SINKAGE_BOUNDED
            and depth > FIT_DEPTH_M):
        kept = nrmm_base(depth, density, slope, surface, substrate, model, vehicle,
                         SINKAGE_BOUNDED_CLEAR)
    if not (undisturbed and kept.sinkage_m > vehicle.ground_clearance_m):
        user = nrmm_base(depth, density, slope, surface, substrate, model, vehicle, sinkage)
        assert np.array(kept, float).tobytes() == np.array(user, float).tobytes()
