"""Motion resistance in snow (legacy and updated NRMM), rolling, grade and chain terms.

Source [1]: "Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL (the NRMM
snow seed), Sec. 2.2, 2.3 and 3.2, Eqs. 12-25; read with docs/models.md notes 3-4 and 6.
[2]: CRREL Report 95-7, Eq. 8, trailing-axle terms of the legacy wheeled model, as
quoted in docs/models.md note 3 (reconstructed from a damaged copy).
[3]: CRREL Report 95-1, CRM-1 Table A5, an M113 sample run (docs/models.md note 5).
[4]: J. Y. Wong, "Theory of Ground Vehicles", Table 1.1 (after Bekker): rolling
resistance coefficients of truck tires.

Forces in N, density in kg/m^3, lengths in m, pressure in kPa, slope in rad.
"""

from __future__ import annotations

import math

from numba import njit

from snowmap.codes import KIND_TRACKED, SUBSTRATE_FROZEN_GROUND, SUBSTRATE_ICE, SUBSTRATE_ROAD, SUBSTRATE_SOIL
from snowmap.physics import elementary

TRACK_ENTRY_ANGLE_RAD = math.radians(26.0)  # theta of Eq. 15, "assumed 26 deg" in [1]
COMPACTION_DRAG_RATIO = 1.633               # D_r of Eq. 24-25, regression in Sec. 3.2 of [1]
CHAIN_RESISTANCE_COEFFICIENT = 0.012        # added by chains on packed snow or ice, Sec. 2.3 of [1]

# Trailing-axle coefficients of the legacy wheeled model [2] (docs/models.md note 3).
LEGACY_AXLE2_COEFFICIENT = 0.0475
LEGACY_AXLE3_COEFFICIENT = 0.0246
LEGACY_REFERENCE_DEPTH_M = 0.22

# Hard-surface rolling resistance coefficients [-], indexed by substrate code.
# Tracked: calibrated on [3]: 15 cm of disturbed snow (no compaction, so all resistance is
# rolling) over road 3,904 N and over off-road ground 5,465 N, W = 104,092 N:
# 3904 / 104092 = 0.0375 and 5465 / 104092 = 0.0525. Ice is given the road value (hard,
# smooth); frozen ground the off-road value.
TRACKED_ROLLING = {
    SUBSTRATE_ROAD: 0.0375,
    SUBSTRATE_ICE: 0.0375,
    SUBSTRATE_FROZEN_GROUND: 0.0525,
    SUBSTRATE_SOIL: 0.0525,
}
# Wheeled: truck tires on concrete 0.012 and on medium-hard soil 0.06 [4]; ice given the
# concrete value; frozen ground 0.03 is our assumption, between concrete and soil.
WHEELED_ROLLING = {
    SUBSTRATE_ROAD: 0.012,
    SUBSTRATE_ICE: 0.012,
    SUBSTRATE_FROZEN_GROUND: 0.03,
    SUBSTRATE_SOIL: 0.06,
}
_TRACKED_ROAD = TRACKED_ROLLING[SUBSTRATE_ROAD]
_TRACKED_OFFROAD = TRACKED_ROLLING[SUBSTRATE_SOIL]
_WHEELED_ROAD = WHEELED_ROLLING[SUBSTRATE_ROAD]
_WHEELED_ICE = WHEELED_ROLLING[SUBSTRATE_ICE]
_WHEELED_FROZEN = WHEELED_ROLLING[SUBSTRATE_FROZEN_GROUND]
_WHEELED_SOIL = WHEELED_ROLLING[SUBSTRATE_SOIL]


@njit(cache=True, nogil=True, error_model='numpy')
def contact_length_tire(radius_m, sinkage_m):
    """Length of tire in contact with the snow.

    Parameters
    ----------
    radius_m : float
        Tire radius r [m].
    sinkage_m : float
        Sinkage z [m].

    Returns
    -------
    float
        a [m]; 0 at z = 0.

    Notes
    -----
    a = r arccos[(r - z) / r], Eq. 14 of [1]. The argument is clipped to [-1, 1] so
    that z > 2r (outside any sensible use) gives the half circumference, not NaN.
    """
    return radius_m * math.acos(max(-1.0, min(1.0, (radius_m - sinkage_m) / radius_m)))


@njit(cache=True, nogil=True, error_model='numpy')
def contact_length_track(sinkage_m):
    """Length of the leading track run in contact with the snow.

    Parameters
    ----------
    sinkage_m : float
        Sinkage z [m].

    Returns
    -------
    float
        a [m].

    Notes
    -----
    a = z / sin(theta), Eq. 15 of [1], theta = 26 deg, the angle of the leading track
    edge to the ground "assumed for all tracked vehicles".
    """
    return sinkage_m / math.sin(TRACK_ENTRY_ANGLE_RAD)


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_first_wheel_legacy(density_kg_m3, width_m, contact_length_m):
    """Legacy NRMM snow motion resistance of the first (leading) wheel.

    Parameters
    ----------
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Tire width b [m].
    contact_length_m : float
        Tire contact length a [m] (Eq. 14).

    Returns
    -------
    float
        MR_1w [N].

    Notes
    -----
    MR_1w = 13.6041 (rho_0 b a)^1.26 with rho_0 b a in kg/m, Eq. 12 of [1]
    (Richmond et al., 1995), docs/models.md note 3.
    """
    return 13.6041 * (density_kg_m3 * width_m * contact_length_m) ** 1.26


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_first_track_legacy(density_kg_m3, width_m, contact_length_m):
    """Legacy NRMM snow motion resistance of the first track.

    Parameters
    ----------
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Track width b [m].
    contact_length_m : float
        Contact length a of the leading track run [m] (Eq. 15).

    Returns
    -------
    float
        MR_1t [N].

    Notes
    -----
    MR_1t = 157.54 (rho_0 b a)^0.833 with rho_0 b a in kg/m, Eq. 13 of [1]
    (Richmond, 1993), docs/models.md note 3.
    """
    return 157.54 * (density_kg_m3 * width_m * contact_length_m) ** 0.833


@njit(cache=True, nogil=True, error_model='numpy')
def depth_ratio_legacy(depth_m):
    """Depth factor h_r of the legacy trailing-axle terms.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].

    Returns
    -------
    float
        h_r = h / 0.22 for h > 0.22 m, else 1 [-] ([2], docs/models.md note 3).
    """
    if depth_m > LEGACY_REFERENCE_DEPTH_M:
        return depth_m / LEGACY_REFERENCE_DEPTH_M
    return 1.0


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_wheeled_legacy(depth_m, density_kg_m3, width_m, radius_m, sinkage_m,
                                     axle2_wheel_load_n, axle3plus_wheel_load_n):
    """Legacy NRMM snow motion resistance of a whole wheeled vehicle.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Tire width b [m].
    radius_m : float
        Tire radius r [m].
    sinkage_m : float
        Sinkage z [m] (legacy, Eq. 2).
    axle2_wheel_load_n : float
        Load L2 on one wheel of the 2nd axle [N].
    axle3plus_wheel_load_n : float
        Summed one-side wheel loads L3 of the 3rd and later axles [N].

    Returns
    -------
    float
        MR [N]; 0 when there is no sinkage (no rut is compacted).

    Notes
    -----
    MR = 2 [MR_1w + 0.0475 h_r L2 + 0.0246 h_r L3] (two sides), MR_1w from Eq. 12 of
    [1] with a from Eq. 14, h_r from :func:`depth_ratio_legacy`. The trailing-axle
    terms are CRREL Report 95-7 Eq. 8 [2] as reconstructed from a damaged copy (docs/models.md note 3);
    giving axles 4 and later the 3rd-axle coefficient is our assumption. The terms are
    dropped with the first wheel's when z = 0 so that snow-free or very dense snow
    gives no snow resistance. Regression of the early 1990s (R^2 = 0.06 on the 2018
    data set, Sec. 3.2 of [1]).
    """
    if sinkage_m <= 0.0:
        return 0.0
    first = motion_resistance_first_wheel_legacy(
        density_kg_m3, width_m, contact_length_tire(radius_m, sinkage_m))
    h_r = depth_ratio_legacy(depth_m)
    return 2.0 * (first + LEGACY_AXLE2_COEFFICIENT * h_r * axle2_wheel_load_n
                  + LEGACY_AXLE3_COEFFICIENT * h_r * axle3plus_wheel_load_n)


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_tracked_legacy(density_kg_m3, width_m, sinkage_m):
    """Legacy NRMM snow motion resistance of a whole tracked vehicle.

    Parameters
    ----------
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Track width b [m].
    sinkage_m : float
        Sinkage z [m] (legacy, Eq. 2).

    Returns
    -------
    float
        MR [N].

    Notes
    -----
    Eq. 13 of [1] once for the vehicle, with a from Eq. 15. [1] gives only the first
    track; applied once, it reproduces the snow part of the CRM-1 M113 sample run [3]
    (15 cm, 0.2 g/cm^3: 5,585 - 3,904 = 1,681 N measured by difference, 1,557 N here),
    whereas twice (one per track, 3,114 N) does not.
    """
    return motion_resistance_first_track_legacy(
        density_kg_m3, width_m, contact_length_track(sinkage_m))


@njit(cache=True, nogil=True, error_model='numpy')
def compaction_work_fraction(sinkage_m, max_sinkage_m):
    """The bracket of Eq. 22: compaction work relative to its asymptote.

    Parameters
    ----------
    sinkage_m : float
        Final sinkage z_f [m], 0 <= z_f <= z_w.
    max_sinkage_m : float
        Maximum asymptotic sinkage z_w [m], > 0.

    Returns
    -------
    float
        (1 - z_f/z_w) ln(1 - z_f/z_w) - (1 - z_f/z_w) + 1 [-], in [0, 1].

    Notes
    -----
    Bracket of Eq. 22 of [1]. At z_f = z_w the limit 1 (Eq. 23) is returned instead of
    evaluating 0 ln 0 (docs/models.md note 4).
    """
    u = 1.0 - sinkage_m / max_sinkage_m
    if u <= 0.0:
        return 1.0
    return u * math.log(u) - u + 1.0


# Inlined by numba: with the exp polynomial it is too large for LLVM to inline, and a
# call keeps the map kernel's loop from vectorising.
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def compaction_work_fraction_wong(pressure_kpa, strength_kpa):
    """The bracket of Eq. 22 at the sinkage of the Wong law (Eq. 11), without a logarithm.

    Parameters
    ----------
    pressure_kpa : float
        Ground contact pressure P_c [kPa].
    strength_kpa : float
        Snow strength P_w [kPa].

    Returns
    -------
    float
        1 - (1 + P_c/P_w) exp(-P_c/P_w) [-], in [0, 1]; for P_w <= 0 the limit 1, where
        :func:`.sinkage.sinkage_wong` returns z_f = z_w.

    Notes
    -----
    Eq. 11 of [1] sinks the rut to 1 - z_f/z_w = exp(-P_c/P_w), so ln(1 - z_f/z_w) =
    -P_c/P_w and the bracket of Eq. 22 (:func:`compaction_work_fraction`) becomes the
    expression above: the same number to rounding, with the exponential the sinkage
    already needs and no logarithm (the slowest libm call of a map pixel). It tends to 1,
    the limit of Eq. 23, as P_c/P_w grows.
    """
    # Beyond P_c/P_w = 700, (1 + P_c/P_w) exp(-P_c/P_w) < 1e-301: the bracket is 1 to double
    # precision, and inf * 0 (a strength that underflows) is not NaN.
    # -P_c/P_w as sinkage_wong writes it and its exponential taken before the test, so
    # that a caller of both divides once and takes one exponential (LLVM would simplify
    # an exponential behind the test into another one); 1 - (-P_c/P_w) is 1 + P_c/P_w.
    exponent = -pressure_kpa / strength_kpa
    bracket = 1.0 - (1.0 - exponent) * elementary.exp(exponent)
    return bracket if strength_kpa > 0.0 and exponent >= -700.0 else 1.0


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_compaction(width_m, max_sinkage_m, strength_kpa, work_fraction):
    """Snow compaction motion resistance of two ruts (ideal compaction work).

    Parameters
    ----------
    width_m : float
        Rut (tire or track) width b [m].
    max_sinkage_m : float
        Maximum asymptotic sinkage z_w [m].
    strength_kpa : float
        Snow strength P_w [kPa].
    work_fraction : float
        The bracket of Eq. 22 [-]: :func:`compaction_work_fraction` of the final sinkage
        z_f, or :func:`compaction_work_fraction_wong` where z_f is Eq. 11's.

    Returns
    -------
    float
        MR [N]; 0 when z_w = 0 (snow too dense to compact).

    Notes
    -----
    MR = 2 b z_w P_w [(1 - z_f/z_w) ln(1 - z_f/z_w) - (1 - z_f/z_w) + 1], Eq. 22 of
    [1], from equating vehicle work to the compaction work of Eq. 4 (Eqs. 16-21).
    b z_w P_w is in kN (m m kPa), hence the factor 1000 N/kN (docs/models.md note 4). The 2 counts
    the two ruts. Eq. 23 is its limit z_f -> z_w.
    """
    if max_sinkage_m <= 0.0:
        return 0.0
    return 2.0 * width_m * max_sinkage_m * strength_kpa * work_fraction * 1000.0


@njit(cache=True, nogil=True, error_model='numpy')
def motion_resistance_updated(width_m, max_sinkage_m, strength_kpa, work_fraction, axles):
    """Updated NRMM snow motion resistance of a whole vehicle.

    Parameters
    ----------
    width_m : float
        Tire or track width b [m].
    max_sinkage_m : float
        Maximum asymptotic sinkage z_w [m] (Eq. 9).
    strength_kpa : float
        Snow strength P_w [kPa] (Eq. 10).
    work_fraction : float
        The bracket of Eq. 22 at the final sinkage z_f of Eq. 11 [-]
        (:func:`compaction_work_fraction_wong`).
    axles : float
        Number of axles N_a [-] (tracked vehicles: 1).

    Returns
    -------
    float
        MR [N].

    Notes
    -----
    MR = 2 b z_w P_w [bracket of Eq. 22] N_a D_r, Eq. 25 of [1], D_r = 1.633 (Sec. 3.2).
    Fitted (R^2 = 0.55) for h in 15-55.3 cm, rho_0 in 110-360 kg/m^3, b in
    0.254-0.62 m, 2-5 axles, and snow shallower than the ground clearance.
    """
    return (motion_resistance_compaction(width_m, max_sinkage_m, strength_kpa, work_fraction)
            * axles * COMPACTION_DRAG_RATIO)


@njit(cache=True, nogil=True, error_model='numpy')
def rolling_resistance_coefficient(kind, substrate):
    """Hard-surface rolling resistance coefficient of the ground under the snow.

    Parameters
    ----------
    kind : int
        ``codes.KIND_WHEELED`` or ``codes.KIND_TRACKED``.
    substrate : int
        ``codes.SUBSTRATE_*``.

    Returns
    -------
    float
        f_r [-]; NaN for an unknown substrate code.

    Notes
    -----
    Tracked: road and ice 0.0375, frozen ground and soil 0.0525, calibrated on the
    CRM-1 M113 run [3] (disturbed snow over road 3,904 N, over off-road 5,465 N).
    Wheeled: road and ice 0.012, soil 0.06 (truck tires on concrete and medium-hard
    soil [4]); frozen ground 0.03 assumed, between the two.
    """
    # A sum of products with 0/1 flags, not branches: LLVM would turn branches on the code
    # into a table lookup, which keeps the map kernels' loops from vectorising.
    road, ice = substrate == SUBSTRATE_ROAD, substrate == SUBSTRATE_ICE
    frozen, soil = substrate == SUBSTRATE_FROZEN_GROUND, substrate == SUBSTRATE_SOIL
    tracked = (road | ice) * _TRACKED_ROAD + (frozen | soil) * _TRACKED_OFFROAD
    wheeled = (road * _WHEELED_ROAD + ice * _WHEELED_ICE + frozen * _WHEELED_FROZEN
               + soil * _WHEELED_SOIL)
    coefficient = tracked if kind == KIND_TRACKED else wheeled
    return coefficient if road | ice | frozen | soil else math.nan


@njit(cache=True, nogil=True, error_model='numpy')
def normal_load(weight_n, slope_rad):
    """Weight component normal to the slope, the load the ground carries.

    Parameters
    ----------
    weight_n : float
        Vehicle weight W [N].
    slope_rad : float
        Slope angle [rad].

    Returns
    -------
    float
        N = W cos(slope) [N]. The rolling and chain resistances and the traction
        are proportional to it.
    """
    return weight_n * elementary.cos(slope_rad)


@njit(cache=True, nogil=True, error_model='numpy')
def coefficient_resistance(coefficient, normal_load_n):
    """Resistance proportional to the normal load, f N = f W cos(slope).

    Parameters
    ----------
    coefficient : float
        Resistance coefficient f [-] (rolling, or the 0.012 of chains).
    normal_load_n : float
        Normal load N [N] (:func:`normal_load`).

    Returns
    -------
    float
        [N].
    """
    return coefficient * normal_load_n


@njit(cache=True, nogil=True, error_model='numpy')
def grade_resistance(weight_n, slope_rad):
    """Weight component along the slope.

    Parameters
    ----------
    weight_n : float
        Vehicle weight W [N].
    slope_rad : float
        Slope angle [rad], > 0 uphill, < 0 downhill.

    Returns
    -------
    float
        W sin(slope) [N]; negative downhill (gravity assists). CRM-1 [3] adds exactly
        W sin(30 deg) to the level-ground resistance (docs/models.md note 5).
    """
    return weight_n * elementary.sin(slope_rad)
