"""The NRMM snow model against published measurements and a published program run.

Three groups of rows (:func:`rows`):

* CRREL TR-01-16 (Shoop, finite-element tire-snow modelling), Table 11: sinkage and snow
  resistance coefficient (snow motion resistance / wheel load) of the CRREL instrumented
  vehicle's Michelin XCH4 tires (radius 0.38 m), 14 tests in 13-21 cm of 160-220 kg/m^3
  snow. VALIDATION data: no snowmap constant is fitted on them. Both model generations
  are run for one leading tire: the legacy model by Eqs. 2-3 and 12 of [1], the updated one
  by Eqs. 9-11 and one tire's share of Eq. 25 (b z_w P_w [bracket] D_r, one rut and one
  axle of the 2 N_a the equation counts).
* CRREL Report 95-7 (Blaisdell, Richmond, Shoop et al.): the CIV in 32-34 cm of 0.16 g/cm^3
  snow, about 28 cm of sinkage, 734 and 770 N of undercarriage drag, and it kept moving (on
  a slope: the report says it would have been immobilised on level ground). VALIDATION.
* CRREL Report 95-1, CRM-1 Table A5: the M113 sample run of the CRM-1 program, five cases.
  VERIFICATION: a program's output, not a measurement, and the tracked rolling resistance
  and most snow traction constants were calibrated on these very cases.

The CIV's tire width (0.24 m), clearance (0.20 m) and belly (1.31 m x 1.82 m) are
estimates (``configs/vehicles/civ.toml``); the tire load is the CIV's front-wheel load
6,800 N (CRREL Report 95-7 Table 2) and its contact pressure the 179 kPa inflation.

[1] "Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL (the NRMM snow seed).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from snowmap.codes import (
    KIND_WHEELED,
    MODEL_LEGACY,
    MODEL_UPDATED,
    SUBSTRATE_FROZEN_GROUND,
    SUBSTRATE_ICE,
    SUBSTRATE_ROAD,
    SUBSTRATE_SOIL,
    SURFACE_DISTURBED,
    SURFACE_UNDISTURBED,
)
from snowmap.physics.nrmm.belly import belly_friction_drag, belly_front_compaction_drag, belly_ploughing_drag
from snowmap.physics.nrmm.model import belly_equilibrium, nrmm_point
from snowmap.physics.nrmm.resistance import (
    COMPACTION_DRAG_RATIO,
    compaction_work_fraction_wong,
    contact_length_tire,
    motion_resistance_compaction,
    motion_resistance_first_wheel_legacy,
)
from snowmap.physics.nrmm.sinkage import max_sinkage_updated, sinkage_legacy, sinkage_updated, strength_updated
from snowmap.validation import ValidationRow
from snowmap.vehicles import load_vehicle

TR_01_16 = "CRREL TR-01-16 (Shoop), Table 11"
CR_95_7 = "CRREL Report 95-7 (Blaisdell, Richmond, Shoop et al.)"
CR_95_1 = "CRREL Report 95-1 (Richmond, Shoop, Blaisdell), CRM-1 Table A5"

# CRREL TR-01-16 Table 11, rows 1-14: depth [m], sinkage [m], resistance coefficient [-],
# density [kg/m^3].
TABLE_11 = (
    (0.13, 0.10, 0.05, 160.0), (0.16, 0.12, 0.06, 160.0), (0.15, 0.12, 0.05, 170.0),
    (0.19, 0.15, 0.08, 170.0), (0.16, 0.13, 0.07, 160.0), (0.17, 0.14, 0.06, 160.0),
    (0.18, 0.15, 0.06, 170.0), (0.19, 0.16, 0.07, 170.0), (0.21, 0.17, 0.07, 220.0),
    (0.21, 0.17, 0.10, 220.0), (0.20, 0.16, 0.07, 220.0), (0.21, 0.17, 0.12, 220.0),
    (0.20, 0.16, 0.07, 220.0), (0.21, 0.16, 0.09, 220.0),
)
CIV_WHEEL_LOAD_N = 6800.0   # front wheel, CRREL Report 95-7 Table 2
CIV_DEEP = (0.33, 160.0)    # 32-34 cm of 0.16 g/cm^3 snow
CIV_SINKAGE_M = 0.28
CIV_DRAG_N = (734.0, 770.0)

LEGACY = "legacy (Eqs. 1-3, 12)"
UPDATED = "updated (Eqs. 9-11, 25)"


def tire_legacy(depth_m: float, density: float, vehicle) -> tuple[float, float]:
    """Sinkage [m] and resistance coefficient [-] of one leading CIV tire, legacy model."""
    z = sinkage_legacy(depth_m, density, vehicle.contact_pressure_kpa, KIND_WHEELED)
    mr = motion_resistance_first_wheel_legacy(
        density, vehicle.width_m, contact_length_tire(vehicle.tire_radius_m, z))
    return z, mr / CIV_WHEEL_LOAD_N


def tire_updated(depth_m: float, density: float, vehicle) -> tuple[float, float]:
    """Sinkage [m] and resistance coefficient [-] of one CIV tire, updated model."""
    p, b = vehicle.contact_pressure_kpa, vehicle.width_m
    strength = strength_updated(density)
    z_w = max_sinkage_updated(depth_m, density, b)
    # Eq. 22 counts two ruts; one tire is half of it, with Eq. 25's D_r.
    mr = 0.5 * motion_resistance_compaction(b, z_w, strength,
                                            compaction_work_fraction_wong(p, strength))
    return sinkage_updated(depth_m, density, b, p), mr * COMPACTION_DRAG_RATIO / CIV_WHEEL_LOAD_N


def table_11_rows() -> list[ValidationRow]:
    civ = load_vehicle("civ").params
    out = []
    for i, (depth, sinkage, coefficient, density) in enumerate(TABLE_11, start=1):
        case = f"{TR_01_16} row {i}: {depth * 100:.0f} cm of {density:.0f} kg/m^3"
        for model, predict in ((LEGACY, tire_legacy), (UPDATED, tire_updated)):
            z, c = predict(depth, density, civ)
            out.append(ValidationRow(case, "sinkage", sinkage, z, "m", model, "independent",
                                     TR_01_16))
            out.append(ValidationRow(case, "snow resistance coefficient", coefficient, c, "-",
                                     model, "independent", TR_01_16,
                                     "one leading tire, 6,800 N"))
    return out


def civ_go_slope_deg(vehicle, depth_m, density) -> float:
    """Smallest downhill slope [deg] at which the model's CIV is GO (0 if GO on level)."""
    def go(deg):
        return nrmm_point(depth_m, density, -math.radians(deg), SURFACE_UNDISTURBED,
                          SUBSTRATE_SOIL, 0, MODEL_UPDATED, vehicle).speed_kmh > 0
    if go(0.0):
        return 0.0
    low, high = 0.0, 45.0
    for _ in range(40):
        mid = 0.5 * (low + high)
        low, high = (low, mid) if go(mid) else (mid, high)
    return high


def civ_deep_rows() -> list[ValidationRow]:
    civ = load_vehicle("civ").params
    depth, density = CIV_DEEP
    r = nrmm_point(depth, density, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0,
                   MODEL_UPDATED, civ)
    fraction, _, _, _, _, penetration, belly_pressure = belly_equilibrium(
        depth, density, MODEL_UPDATED, civ, 0)
    compaction = belly_front_compaction_drag(civ.belly_width_m, penetration, density)
    friction = belly_friction_drag(fraction * civ.weight_n)
    plough = belly_ploughing_drag(civ.belly_width_m, penetration, density)
    case = f"{CR_95_7}: CIV in 32-34 cm of 160 kg/m^3 snow"
    measured_drag = 0.5 * sum(CIV_DRAG_N)
    verdict = "GO" if r.speed_kmh > 0 else "NOGO"
    # The drawbar with the belly drag left out: what the running gear alone would do.
    gear_drawbar = r.drawbar_n + r.belly_drag_n
    slope = civ_go_slope_deg(civ, depth, density)
    form = ("the belly drag's form (no cohesive ploughing term) was chosen after this "
            "comparison; no constant is fitted on it")
    return [
        ValidationRow(case, "sinkage", CIV_SINKAGE_M, r.sinkage_m, "m", UPDATED, "independent",
                      CR_95_7, "measured 'about 28 cm'"),
        ValidationRow(case, "undercarriage drag", measured_drag, r.belly_drag_n, "N",
                      "belly: front compaction + friction + passive", "calibrated",
                      CR_95_7,
                      f"measured 734 and 770 N; predicted front compaction {compaction:.0f} N, "
                      f"friction {friction:.0f} N (W_b = {fraction * civ.weight_n:.0f} N, "
                      f"{belly_pressure:.1f} kPa), passive {plough:.0f} N at z_b = "
                      f"{penetration * 100:.1f} cm; {form}"),
        ValidationRow(case, "verdict on level ground", None, None, "-", UPDATED, "independent",
                      CR_95_7, f"predicted {verdict} ({r.drawbar_n:,.0f} N drawbar; "
                               f"{gear_drawbar:,.0f} N without any belly drag); GO from "
                               f"{slope:.1f} deg downhill. The CIV kept moving on a slope and, "
                               "the report says, would have been immobilised without it (the "
                               "slope is not given)"),
    ]


# CRM-1 Table A5: (label, depth, density, slope deg, surface, substrate,
# gross traction, total resistance, drawbar, rut depth or None).
CRM1 = (
    ("1: 15 cm undisturbed over road", 0.15, 200.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_ROAD,
     44134.3, 5585.4, 38548.9, 0.090),
    ("2: as 1 on a 30 deg slope", 0.15, 200.0, 30.0, SURFACE_UNDISTURBED, SUBSTRATE_ROAD,
     39207.1, 57631.6, -18424.5, 0.090),
    ("3: 15 cm disturbed over road", 0.15, 200.0, 0.0, SURFACE_DISTURBED, SUBSTRATE_ROAD,
     29692.1, 3903.5, 25788.6, None),
    ("4: 15 cm disturbed over off-road ground", 0.15, 200.0, 0.0, SURFACE_DISTURBED,
     SUBSTRATE_FROZEN_GROUND, 29692.1, 5464.8, 24227.2, None),
    ("5: 12 cm undisturbed over ice", 0.12, 200.0, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_ICE,
     16741.3, 5275.1, 11466.2, 0.072),
)


def crm1_rows() -> list[ValidationRow]:
    m113 = load_vehicle("m113").params
    out = []
    for label, depth, density, slope, surface, substrate, traction, total, drawbar, rut in CRM1:
        case = f"{CR_95_1} case {label}"
        for model, code in ((LEGACY, MODEL_LEGACY), (UPDATED, MODEL_UPDATED)):
            r = nrmm_point(depth, density, math.radians(slope), surface, substrate, 0, code, m113)
            note = "traction constants calibrated on cases 1, 2, 3/4 and 5"
            out += [ValidationRow(case, "gross traction", traction, r.gross_traction_n, "N",
                                  model, "verification", CR_95_1, note),
                    ValidationRow(case, "total resistance", total, r.total_resistance_n, "N",
                                  model, "verification", CR_95_1,
                                  "rolling coefficients calibrated on cases 3 and 4"),
                    ValidationRow(case, "drawbar", drawbar, r.drawbar_n, "N", model,
                                  "verification", CR_95_1)]
            if rut is not None:
                out.append(ValidationRow(case, "rut depth", rut, r.sinkage_m, "m", model,
                                         "verification", CR_95_1))
    return out


class Constant(NamedTuple):
    """One model constant: where it lives, its value and what it was calibrated on."""

    name: str
    value: str
    where: str
    basis: str        # "fitted by the source", "calibrated by snowmap", "assumed", "derived"
    calibrated_on: str


CONSTANTS = (
    Constant("b_s", "0.614817 m", "sinkage.SIZE_CONSTANT_M", "fitted by the source",
             "[1] Sec. 3.1: sinkage data, 3.5-64 cm of snow (literature, West Yellowstone and "
             "Bardufoss 2018); may overlap the CIV data of Table 11"),
    Constant("rho_f (updated)", "416.604 kg/m^3", "sinkage.FINAL_DENSITY_UPDATED_KG_M3",
             "fitted by the source", "[1] Sec. 3.1, same data"),
    Constant("C_r", "48.36 kPa per g/cm^3", "sinkage.STRENGTH_PER_DENSITY_KPA",
             "fitted by the source", "[1] Sec. 3.1, same data"),
    Constant("rho_f (legacy)", "Eq. 3; 500-650 kg/m^3 tracked classes",
             "sinkage.final_density_legacy_*", "fitted by the source",
             "Richmond et al. 1995 (CRREL data of the early 1990s, CIV among them)"),
    Constant("MR_1w, MR_1t regressions", "13.6041 (.)^1.26, 157.54 (.)^0.833",
             "resistance.motion_resistance_first_*_legacy", "fitted by the source",
             "Richmond et al. 1995, Richmond 1993 (CRREL data, CIV among them)"),
    Constant("trailing-axle terms", "0.0475, 0.0246, h/0.22", "resistance.LEGACY_*",
             "fitted by the source", "CRREL Report 95-7 Eq. 8 (CIV and other vehicles)"),
    Constant("D_r", "1.633", "resistance.COMPACTION_DRAG_RATIO", "fitted by the source",
             "[1] Sec. 3.2: MR data 15-55.3 cm, 2-5 axles"),
    Constant("theta (track entry)", "26 deg", "resistance.TRACK_ENTRY_ANGLE_RAD", "assumed",
             "[1] Sec. 2.2, 'assumed 26 deg for all tracked vehicles'"),
    Constant("tracked rolling", "0.0375 road/ice, 0.0525 off-road",
             "resistance.TRACKED_ROLLING", "calibrated by snowmap",
             "CRM-1 cases 3 and 4 (verification rows below agree by construction)"),
    Constant("wheeled rolling", "0.012 road/ice, 0.03 frozen, 0.06 soil",
             "resistance.WHEELED_ROLLING", "fitted by the source / assumed",
             "Wong, Theory of Ground Vehicles Table 1.1; frozen ground assumed"),
    Constant("c_ref, tan phi_u", "3.621 kPa, 0.3533", "traction.COHESION_REF_KPA, "
             "TAN_PHI_UNDISTURBED", "calibrated by snowmap", "CRM-1 cases 1 and 2 (M113)"),
    Constant("cohesion exponent", "2", "traction.COHESION_DENSITY_EXPONENT", "assumed",
             "Mellor 1975: strength rises steeply with density; untested"),
    Constant("c_p, tan phi_p", "5.90 kPa, 0.17", "traction.COHESION_PACKED_KPA, TAN_PHI_PACKED",
             "calibrated by snowmap / published", "c_p on CRM-1 case 3; tan phi_p midpoint of "
             "SAE 1996 packed-snow coefficients"),
    Constant("mu_int (ice)", "0.161", "traction.MU_INTERFACE_ICE", "calibrated by snowmap",
             "CRM-1 case 5"),
    Constant("mu_int (bonded), mu_bare", "0.6", "traction.MU_INTERFACE_BONDED", "assumed",
             "no data"),
    Constant("mu_ice", "0.06", "traction.MU_BARE_ICE", "published",
             "midpoint of 0.04-0.08, SAE 1996 field tests"),
    Constant("high-slip ratios", "0.736 wheeled snow, 0.6 wheeled ice, 1.0 tracked",
             "traction.HIGH_SLIP_*", "derived / assumed",
             "[1] Sec. 2.3 chain factors (0.736); ice and tracks assumed"),
    Constant("chain factors", "1.2, 1.63, 1.3, 1.25; +0.012 MR", "vehicles.DEFAULT_CHAINS",
             "fitted by the source", "[1] Sec. 2.3, CRREL chain tests"),
    Constant("fitted depth H", "0.64 m", "sinkage.FIT_DEPTH_M", "published",
             "[1] Sec. 3.1: deepest snow of the sinkage data"),
    Constant("pressure bulb", "Boussinesq circle", "sinkage.stress_ratio_boussinesq",
             "published form, nothing fitted", "elastic half-space (Boussinesq); Dandekar "
             "1982 for snow"),
    Constant("pressure-bulb tables", "F_z, F_W on 129 x 129 nodes, bicubic",
             "sinkage.pressure_bulb_tables", "computed, nothing fitted",
             "the bulb's compaction integrals, built at import; within 1e-6 of adaptive "
             "quadrature"),
    Constant("mu_b (belly friction)", "0.1", "belly.BELLY_FRICTION_COEFFICIENT", "assumed",
             "a round value of the order of runners' kinetic friction on snow; not fitted on "
             "the CIV case"),
    Constant("belly front compaction", "Eq. 23 of [1] over b_b x z_b",
             "belly.belly_front_compaction_drag", "fitted by the source",
             "[1] Sec. 3.1 (rho_f, b_s, C_r); the form (replacing Bekker's cohesive ploughing) "
             "was chosen after the CIV comparison, no constant fitted on it"),
    Constant("belly passive term phi", "tan phi_u = 0.3533, c = 0", "belly.belly_ploughing_drag",
             "calibrated by snowmap (on traction)", "CRM-1 cases 1 and 2; its use for "
             "ploughing is an assumption"),
    Constant("belly geometry", "per vehicle file", "configs/vehicles/*.toml", "estimated",
             "overall width minus two running-gear widths; wheelbase minus a tire diameter or "
             "the track length"),
)


def rows() -> list[ValidationRow]:
    """Every NRMM comparison, Table 11 first."""
    return table_11_rows() + civ_deep_rows() + crm1_rows()
