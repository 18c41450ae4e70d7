"""Vehicle sinkage in snow: the legacy NRMM, Wong / Bodin and updated NRMM models.

Source [1]: "Recent Improvements to Snow Mobility Algorithms", ERDC-CRREL (the NRMM
snow seed), Sec. 2.1 and 3.1, Eqs. 1-11 and Table 1; read with docs/models.md notes 1-2.

Deep snow (:func:`compaction_layer_depths`): the updated model compacts the whole column,
so its sinkage grows in proportion to the depth far beyond the deepest fitted snow (64 cm).
Under a finite footing the compaction is confined to a pressure bulb (Richmond and
Blaisdell, "A macroscopic view of snow deformation under a vehicle", CRREL SR 81-17: the
load transfer through the snow is attenuated and the density varies through the deformed
zone). snowmap keeps Eqs. 9-11 for the top 64 cm and lets each deeper layer compact under
the Boussinesq stress of the footing instead of the full contact pressure, which bounds the
sinkage by an amount that grows with the load and the footing size.

Units: depth h and sinkage z [m], density [kg/m^3], pressure [kPa], width and plate
size [m].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from snowmap.codes import KIND_WHEELED, SINKAGE_FITTED, SINKAGE_UNBOUNDED
from snowmap.physics import elementary
from snowmap.physics.interpolation import cubic_node, cubic_weights

# Updated model regression constants, Sec. 3.1 of [1] (docs/models.md note 1).
SIZE_CONSTANT_M = 0.614817             # b_s of Eq. 9 [m]
FINAL_DENSITY_UPDATED_KG_M3 = 416.604  # rho_f of Eq. 9, 0.416604 g/cm^3 [kg/m^3]
# C_r of Eq. 10 is 48.36 kPa per g/cm^3, i.e. 0.04836 kPa per kg/m^3.
STRENGTH_PER_DENSITY_KPA = 0.04836     # C_r [kPa / (kg/m^3)]

# Table 1 of [1], regression constants of Bodin (2000) for 70-80 cm deep snow.
BODIN_KP1_KPA = 7.35       # k_p1 [kPa]
BODIN_KP2_KPA_M = 141.5    # k_p2 [kPa/m]
BODIN_KZ1_M = 0.51         # k_z1 [m]
BODIN_KZ2_M2 = 0.011       # k_z2 [m^2]

ICE_DENSITY_KG_M3 = 917.0  # upper bound of Eq. 3 (0.917 g/cm^3)

# The deepest snow of the updated model's sinkage data, Sec. 3.1 of [1] (3.5-64 cm):
# above it Eqs. 9-11 hold as fitted, below it the pressure bulb takes over.
FIT_DEPTH_M = 0.64
# Beyond this P/P_w, 1 - (1 + x) e^-x is 1 to double precision (see resistance.py).
_PRESSURE_RATIO_MAX = 700.0
# Nodes of the pressure-bulb tables (:func:`pressure_bulb_tables`) in v = x / (1 + x) and in
# s = q / (q + y): bicubic interpolation on 129 x 129 keeps the effective depths within
# 1e-6 of adaptive quadrature (tests/physics/test_nrmm_deep.py).
BULB_RATIO_NODES = 129
BULB_DEPTH_NODES = 129
_BULB_RATIO_STEP = _PRESSURE_RATIO_MAX / (1.0 + _PRESSURE_RATIO_MAX) / (BULB_RATIO_NODES - 1)
# Gauss-Legendre nodes per table interval in s when the table is built: with 8 the
# tabulated integrals agree with scipy.integrate.quad to 1e-6 or better (the test's bound).
_BULB_BUILD_NODES = 8


def _compaction_bracket_work(y):
    """1 - (1 + y) e^-y [-] for y >= 0 (numpy), without the cancellation of the plain form
    below y = 1 (its series, sum over n >= 2 of (-1)^n (n - 1) y^n / n!, 20 terms: the rest
    is below 1e-17 there)."""
    y = np.asarray(y, np.float64)
    small = np.minimum(y, 1.0)
    series = np.zeros_like(small)
    power, factorial = small * small, 2.0
    for n in range(2, 22):
        series += (-1.0) ** n * (n - 1) * power / factorial
        power = power * small
        factorial *= n + 1
    return np.where(y < 1.0, series, -np.expm1(-y) - y * np.exp(-y))


def pressure_bulb_integrands(x, sigma):
    """The integrands of :func:`pressure_bulb_tables` (numpy, broadcasting).

    Parameters
    ----------
    x : array_like
        Pressure ratio P_c / P_w [-], >= 0.
    sigma : array_like
        Table coordinate s in (0, 1) [-].

    Returns
    -------
    g_z, g_W : ndarray
        phi_z(x, I) / s^2 and phi_W(x, I) / s^2 [-], with I the Boussinesq ratio
        (:func:`stress_ratio_boussinesq`) at a / y = t = s / ((1 - s) sqrt(1 + 1.5 x)),
        phi_z = (1 - e^(-x I)) / (1 - e^-x) and
        phi_W = [1 - (1 + x I) e^(-x I)] / [1 - (1 + x) e^-x]; at x = 0 their limits
        I and I^2.

    Notes
    -----
    The integrals of :func:`compaction_layer_depths` (Eqs. 9-11 of [1] per layer under the
    Boussinesq stress) after the substitution y = q (1 - s) / s, q = a sqrt(1 + 1.5 x),
    which maps the column's depths to s in (0, 1) and keeps the integrand bounded: derived
    here, no equation of [1] itself.
    """
    x = np.asarray(x, np.float64)
    sigma = np.asarray(sigma, np.float64)
    t = sigma / ((1.0 - sigma) * np.sqrt(1.0 + 1.5 * x))
    # 1 - (1 + t^2)^-1.5 without its cancellation at small t.
    ratio = -np.expm1(-1.5 * np.log1p(t * t))
    positive = x > 0.0
    safe_x = np.where(positive, x, 1.0)
    phi_z = np.where(positive, np.expm1(-safe_x * ratio) / np.expm1(-safe_x), ratio)
    phi_w = np.where(positive, _compaction_bracket_work(safe_x * ratio)
                     / _compaction_bracket_work(safe_x), ratio * ratio)
    return phi_z / (sigma * sigma), phi_w / (sigma * sigma)


def pressure_bulb_tables():
    """F_z and F_W of :func:`compaction_layer_depths` on their grid, built at import.

    Returns
    -------
    ndarray, shape (BULB_RATIO_NODES, BULB_DEPTH_NODES, 2)
        [i, j, 0] = F_z(x_i, s_j), [i, j, 1] = F_W(x_i, s_j) [-] at
        v_i = x_i / (1 + x_i) = i dv (dv: :data:`BULB_RATIO_NODES` nodes up to
        x = 700) and s_j = j / (BULB_DEPTH_NODES - 1).

    Notes
    -----
    F(x, s) = int_0^s g(x, sigma) d sigma, the integrands g of
    :func:`pressure_bulb_integrands`, by an 8-node Gauss-Legendre rule on each of the
    table's intervals in s, summed from s = 0 (the integrands are smooth and bounded on
    [0, 1]: g_z -> 1.5 x / ((1 - e^-x)(1 + 1.5 x)) at s -> 0, both -> 1 at s -> 1). This is
    the math of the Boussinesq bulb and [1]'s compaction law, the same for every vehicle:
    nothing here is fitted. About 2 ms of numpy.
    """
    v = np.arange(BULB_RATIO_NODES) * _BULB_RATIO_STEP
    x = v / (1.0 - v)
    s = np.linspace(0.0, 1.0, BULB_DEPTH_NODES)
    nodes, weights = np.polynomial.legendre.leggauss(_BULB_BUILD_NODES)
    half, mid = 0.5 * np.diff(s), 0.5 * (s[1:] + s[:-1])
    sigma = mid[:, None] + half[:, None] * nodes
    g_z, g_w = pressure_bulb_integrands(x[:, None, None], sigma)
    table = np.zeros((BULB_RATIO_NODES, BULB_DEPTH_NODES, 2))
    table[:, 1:, 0] = np.cumsum((g_z * weights).sum(axis=2) * half, axis=1)
    table[:, 1:, 1] = np.cumsum((g_w * weights).sum(axis=2) * half, axis=1)
    return table


# Frozen into the compiled code of every function that reads it (numba keeps global arrays
# as constants): built here, in the module of those functions, so that a change to how it
# is built changes this file and numba recompiles them (its cache is keyed by the file).
_BULB_TABLE = pressure_bulb_tables()
_BULB_FLAT = _BULB_TABLE.ravel()


@njit(cache=True, nogil=True, error_model='numpy')
def final_density_legacy_wheeled(pressure_kpa):
    """Final (compacted) snow density under a wheel, legacy NRMM.

    Parameters
    ----------
    pressure_kpa : float
        Maximum ground contact pressure P_max [kPa].

    Returns
    -------
    float
        rho_f [kg/m^3].

    Notes
    -----
    rho_f = min(0.917, 0.519 + 0.0023 P_max) 1000, Eq. 3 of [1] (Richmond et al., 1995).
    The 0.917 g/cm^3 cap is the density of ice.
    """
    return min(0.917, 0.519 + 0.0023 * pressure_kpa) * 1000.0


@njit(cache=True, nogil=True, error_model='numpy')
def final_density_legacy_tracked(pressure_kpa):
    """Final (compacted) snow density under a track, legacy NRMM.

    Parameters
    ----------
    pressure_kpa : float
        Maximum ground contact pressure P_max [kPa].

    Returns
    -------
    float
        rho_f [kg/m^3].

    Notes
    -----
    Pressure table of Sec. 2.1 of [1]: > 700 kPa: 650; > 350 kPa: 600; > 210 kPa: 550;
    <= 210 kPa: 500 kg/m^3. The text announces five categories but lists four; the four
    are used (docs/models.md note 2).
    """
    if pressure_kpa > 700.0:
        return 650.0
    if pressure_kpa > 350.0:
        return 600.0
    if pressure_kpa > 210.0:
        return 550.0
    return 500.0


@njit(cache=True, nogil=True, error_model='numpy')
def sinkage_mass_conservation(depth_m, density_kg_m3, final_density_kg_m3):
    """Sinkage from conservation of snow mass under the contact area.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    final_density_kg_m3 : float
        Final (compacted) density rho_f [kg/m^3].

    Returns
    -------
    float
        z [m]; zero where rho_0 >= rho_f (the snow is already as dense as the rut).

    Notes
    -----
    m = rho_0 A h = rho_f A (h - z) (Eq. 1), so z = h [1 - rho_0 / rho_f] (Eq. 2) of [1].
    Valid for shallow snow (Fig. 1 of [1]), where compaction is vertical.
    """
    if density_kg_m3 >= final_density_kg_m3:
        return 0.0
    return depth_m * (1.0 - density_kg_m3 / final_density_kg_m3)


@njit(cache=True, nogil=True, error_model='numpy')
def sinkage_legacy(depth_m, density_kg_m3, pressure_kpa, kind):
    """Legacy NRMM sinkage of a wheeled or tracked vehicle.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    pressure_kpa : float
        Maximum ground contact pressure P_max [kPa].
    kind : int
        ``codes.KIND_WHEELED`` or ``codes.KIND_TRACKED``.

    Returns
    -------
    float
        z [m], 0 <= z <= h.

    Notes
    -----
    Eq. 2 with rho_f from Eq. 3 (wheeled) or the four-category track table of [1].
    Checked in [1] (Fig. 3) against sinkages of 2-51.5 cm in 3.5-64 cm of snow.
    """
    if kind == KIND_WHEELED:
        final = final_density_legacy_wheeled(pressure_kpa)
    else:
        final = final_density_legacy_tracked(pressure_kpa)
    return sinkage_mass_conservation(depth_m, density_kg_m3, final)


@njit(cache=True, nogil=True, error_model='numpy')
def pressure_wong(sinkage_m, strength_kpa, max_sinkage_m):
    """Normal pressure at a given sinkage, Wong, Graber and Preston-Thomas.

    Parameters
    ----------
    sinkage_m : float
        Sinkage z [m].
    strength_kpa : float
        Snow strength parameter P_w [kPa].
    max_sinkage_m : float
        Maximum asymptotic sinkage z_w [m].

    Returns
    -------
    float
        P_c [kPa]; infinite for z >= z_w (the snow cannot be compacted further).

    Notes
    -----
    P_c = P_w [-ln(1 - z / z_w)], Eq. 4 of [1] (Wong et al., 1984; Wong and
    Preston-Thomas, 1987, 1988).
    """
    if sinkage_m >= max_sinkage_m:
        return math.inf
    return strength_kpa * -math.log(1.0 - sinkage_m / max_sinkage_m)


# Inlined by numba: with the exp polynomial it is too large for LLVM to inline, and a
# call keeps the map kernel's loop from vectorising.
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def sinkage_wong(pressure_kpa, strength_kpa, max_sinkage_m):
    """Sinkage under a normal pressure, Eq. 4 solved for z.

    Parameters
    ----------
    pressure_kpa : float
        Normal (ground contact) pressure P_c [kPa].
    strength_kpa : float
        Snow strength parameter P_w [kPa].
    max_sinkage_m : float
        Maximum asymptotic sinkage z_w [m].

    Returns
    -------
    float
        z [m], 0 <= z <= z_w.

    Notes
    -----
    z = z_w [1 - exp(-P_c / P_w)], Eq. 5 (and Eq. 11) of [1]. For P_w <= 0 (snow without
    strength, e.g. a density that underflows in Eq. 10) the limit z = z_w is returned.
    """
    if strength_kpa <= 0.0:
        return max_sinkage_m
    return max_sinkage_m * (1.0 - elementary.exp(-pressure_kpa / strength_kpa))


@njit(cache=True, nogil=True, error_model='numpy')
def contact_radius(contact_area_m2):
    """Radius of the circle with the area of one tire's contact patch.

    Parameters
    ----------
    contact_area_m2 : float
        Contact area of one tire [m^2].

    Returns
    -------
    float
        c = sqrt(A / pi) [m], the plate size c of Eq. 7 for a wheel (Sec. 2.1 of [1]).
    """
    return math.sqrt(contact_area_m2 / math.pi)


@njit(cache=True, nogil=True, error_model='numpy')
def strength_bodin(width_m):
    """Size-dependent snow strength parameter of Bodin (2000).

    Parameters
    ----------
    width_m : float
        Loaded width b [m] as Eq. 6 prints it (for a track its width, which is also
        the plate size c of Eq. 7).

    Returns
    -------
    float
        P_w [kPa].

    Notes
    -----
    P_w = k_p1 + b k_p2, Eq. 6 of [1], k_p1 = 7.35 kPa, k_p2 = 141.5 kPa/m (Table 1).
    Fitted by Bodin (2000) on bevameter tests in 70-80 cm deep snow.
    """
    return BODIN_KP1_KPA + width_m * BODIN_KP2_KPA_M


@njit(cache=True, nogil=True, error_model='numpy')
def max_sinkage_bodin(plate_size_m):
    """Size-dependent maximum asymptotic sinkage of Bodin (2000).

    Parameters
    ----------
    plate_size_m : float
        c [m]: radius of the tire contact area (:func:`contact_radius`) for a wheel,
        track width for a track (Sec. 2.1 of [1]).

    Returns
    -------
    float
        z_w [m].

    Notes
    -----
    z_w = k_z1 + k_z2 / c, Eq. 7 of [1], k_z1 = 0.51 m, k_z2 = 0.011 m^2 (Table 1).
    Fitted by Bodin (2000) in 70-80 cm deep snow; it ignores the actual depth.
    """
    return BODIN_KZ1_M + BODIN_KZ2_M2 / plate_size_m


@njit(cache=True, nogil=True, error_model='numpy')
def max_sinkage_updated(depth_m, density_kg_m3, width_m):
    """Maximum asymptotic sinkage z_w of the updated NRMM snow model.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].
    width_m : float
        Tire or track width b [m].

    Returns
    -------
    float
        z_w [m], 0 <= z_w <= h; zero when the snow is already denser than the
        compacted state.

    Notes
    -----
    z_w = h [1 - rho_0 / (rho_f (1 + b_s / b))], Eq. 9 of [1] (mass conservation with
    lateral displacement, Eq. 8), rho_f = 416.604 kg/m^3, b_s = 0.614817 m (Sec. 3.1,
    docs/models.md note 1). Fitted for b in 0.156-0.62 m, rho_0 in 90-410 kg/m^3, h in 3.5-64 cm.
    """
    z_w = depth_m * (1.0 - density_kg_m3
                     / (FINAL_DENSITY_UPDATED_KG_M3 * (1.0 + SIZE_CONSTANT_M / width_m)))
    return max(z_w, 0.0)


@njit(cache=True, nogil=True, error_model='numpy')
def strength_updated(density_kg_m3):
    """Snow strength parameter P_w of the updated NRMM snow model.

    Parameters
    ----------
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3].

    Returns
    -------
    float
        P_w [kPa].

    Notes
    -----
    P_w = C_r rho_0, Eq. 10 of [1], C_r = 48.36 kPa per g/cm^3 = 0.04836 kPa per kg/m^3
    (Sec. 3.1, docs/models.md note 1). Fitted for rho_0 in 90-410 kg/m^3.
    """
    return STRENGTH_PER_DENSITY_KPA * density_kg_m3


@njit(cache=True, nogil=True, error_model='numpy')
def sinkage_updated(depth_m, density_kg_m3, width_m, pressure_kpa):
    """Sinkage of the updated NRMM snow model.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    density_kg_m3 : float
        Initial snow density rho_0 [kg/m^3], > 0.
    width_m : float
        Tire or track width b [m].
    pressure_kpa : float
        Ground contact pressure P_c [kPa] (docs/models.md note 1).

    Returns
    -------
    float
        z [m], 0 <= z <= z_w <= h.

    Notes
    -----
    z = z_w [1 - exp(-P_c / P_w)], Eq. 11 of [1], with z_w from Eq. 9
    (:func:`max_sinkage_updated`) and P_w from Eq. 10 (:func:`strength_updated`).
    Fitted (R^2 = 0.95) for b in 0.156-0.62 m, rho_0 in 90-410 kg/m^3, h in 3.5-64 cm,
    P_c in 13.3-413.7 kPa; outside these ranges it is an extrapolation.
    """
    return sinkage_wong(pressure_kpa, strength_updated(density_kg_m3),
                        max_sinkage_updated(depth_m, density_kg_m3, width_m))


@njit(cache=True, nogil=True, error_model='numpy')
def footing_radius(area_m2):
    """Radius of the circle with the area of one footing (a tire patch, a track, a belly).

    Parameters
    ----------
    area_m2 : float
        Loaded area of the footing [m^2].

    Returns
    -------
    float
        a = sqrt(A / pi) [m], the radius of the pressure bulb's circle in
        :func:`stress_ratio_boussinesq`.
    """
    # abs: LLVM keeps a sqrt of what it cannot prove >= 0 as a libm call (for errno), and
    # a call keeps the map kernels' deep-snow loop from vectorising.
    return math.sqrt(abs(area_m2) / math.pi)


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def stress_ratio_boussinesq(depth_below_m, radius_m):
    """Vertical stress under the centre of a uniformly loaded circle, per unit pressure.

    Parameters
    ----------
    depth_below_m : float
        Depth y below the loaded surface [m], >= 0.
    radius_m : float
        Radius a of the loaded circle [m] (:func:`footing_radius`).

    Returns
    -------
    float
        I = sigma_z / q = 1 - [1 + (a / y)^2]^(-3/2) [-]; 1 at y = 0, about 1.5 a^2 / y^2
        deep down.

    Notes
    -----
    Boussinesq's point-load solution for an elastic half-space integrated over a circle
    (e.g. Holtz and Kovacs, "An Introduction to Geotechnical Engineering", Ch. 10). Snow is
    not elastic, but the stress under a footing on snow spreads much like it: Dandekar (1982,
    "A constitutive equation for snow subjected to long-duration small strain-rates", MSc
    thesis, Montana State University) finds the Boussinesq distribution under footings on
    snow. A footing is replaced by the circle of its area: for a long track this overstates
    the stress at depths between its width and its length, so the bound errs toward deeper
    sinkage.
    """
    ratio = radius_m / depth_below_m
    s = 1.0 + ratio * ratio
    return 1.0 - 1.0 / (s * math.sqrt(s))


# Both table readers inlined by numba: LLVM does not inline _bulb_integrals, and a call keeps
# the map kernels' deep-snow loop (kernels/nrmm.py: _deep_columns) from vectorising. A map's
# first compile did not grow with it (13.0 against 13.2 s CPU, measured side by side).
@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _bulb_row(i, j, c0, c1, c2, c3, k):
    """Row i of table k of :data:`_BULB_TABLE`, interpolated between s nodes j - 1 .. j + 2."""
    # An unsigned index into the flat table: numba adds no wrap-around of negative indexes.
    n = np.uint64(2 * (i * BULB_DEPTH_NODES + j - 1) + k)
    return (c0 * _BULB_FLAT[n] + c1 * _BULB_FLAT[n + np.uint64(2)]
            + c2 * _BULB_FLAT[n + np.uint64(4)] + c3 * _BULB_FLAT[n + np.uint64(6)])


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _bulb_integrals(i, w0, w1, w2, w3, s):
    """F_z and F_W at table coordinate s, the pressure ratio's node i and weights w."""
    j, t = cubic_node(s * (BULB_DEPTH_NODES - 1), BULB_DEPTH_NODES)
    c0, c1, c2, c3 = cubic_weights(t)
    f_z = (w0 * _bulb_row(i - 1, j, c0, c1, c2, c3, 0) + w1 * _bulb_row(i, j, c0, c1, c2, c3, 0)
           + w2 * _bulb_row(i + 1, j, c0, c1, c2, c3, 0)
           + w3 * _bulb_row(i + 2, j, c0, c1, c2, c3, 0))
    f_w = (w0 * _bulb_row(i - 1, j, c0, c1, c2, c3, 1) + w1 * _bulb_row(i, j, c0, c1, c2, c3, 1)
           + w2 * _bulb_row(i + 1, j, c0, c1, c2, c3, 1)
           + w3 * _bulb_row(i + 2, j, c0, c1, c2, c3, 1))
    return f_z, f_w


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def compaction_layer_depths(depth_m, pressure_kpa, strength_kpa, footing_radius_m, sinkage):
    """Depths of snow that a footing compacts as fully as Eqs. 9-11 compact the fitted column.

    Parameters
    ----------
    depth_m : float
        Undisturbed snow depth h [m].
    pressure_kpa : float
        Contact pressure P_c of the footing [kPa].
    strength_kpa : float
        Snow strength P_w [kPa] (Eq. 10).
    footing_radius_m : float
        Radius a of the footing's circle [m] (:func:`footing_radius`), >= 0.
    sinkage : int
        ``codes.SINKAGE_BOUNDED``, ``codes.SINKAGE_UNBOUNDED`` or the internal
        ``codes.SINKAGE_FITTED`` (as unbounded).

    Returns
    -------
    sinkage_depth_m : float
        h_z [m]: the depth to put into Eq. 9 for the sinkage of Eq. 11.
    work_depth_m : float
        h_W [m]: the depth to put into Eq. 9 for the compaction work of Eqs. 22-25.
        Both are h where h <= 0.64 m or the sinkage is unbounded, and at most h.

    Notes
    -----
    Eqs. 9-11 of [1] treat the column as one layer: each slice dy of it compacts by
    eps_max [1 - exp(-P_c/P_w)] dy, eps_max = 1 - rho_0 / (rho_f (1 + b_s/b)), so that
    z = eps_max h [1 - exp(-P_c/P_w)] and the work is eps_max h P_w [1 - (1 + x) e^-x] with
    x = P_c/P_w (the bracket of Eq. 22 at Eq. 11's sinkage). Below the fitted depth
    H = 0.64 m a slice at depth y is loaded by the footing's Boussinesq stress
    P_c I(y) (:func:`stress_ratio_boussinesq`) instead of P_c, and compacts by the same law
    at that stress. So, with x_y = x I(y),

        h_z = H + int_H^h phi_z dy,  phi_z = [1 - exp(-x_y)] / [1 - exp(-x)],
        h_W = H + int_H^h phi_W dy,  phi_W = [1 - (1 + x_y) e^-x_y] / [1 - (1 + x) e^-x].

    The integrands fall off as 1/y^2 (h_z) and 1/y^4 (h_W), so both stay finite however deep
    the snow: a light, large footing on strong snow compacts little below 64 cm, a heavy one
    on weak snow (large x) compacts far deeper.

    Both are read off two tables of dimensionless integrals. I depends on y only through
    t = a / y; with S = sqrt(1 + 1.5 x), q = a S and the coordinate
    s = q / (q + y) = tau / (1 + tau), tau = S t, the substitution y = q (1 - s) / s gives

        int_H^h phi dy = q [F(x, q / (q + H)) - F(x, q / (q + h))],
        F(x, s) = int_0^s phi(x, I(t(sigma))) / sigma^2 d sigma,

    with t(sigma) = sigma / ((1 - sigma) S) (:func:`pressure_bulb_integrands`). The
    integrand is smooth and bounded on [0, 1] for every x (S scales the boundary layer
    of width t ~ 1 / sqrt(1.5 x) that a large x puts near s = 0, and s = 1 is y = 0, so
    the 1/y^2 tail has no cut-off), and F is smooth in v = x / (1 + x) from x = 0 (where
    phi_z -> I, phi_W -> I^2) to x = 700 (beyond which x is clamped). F_z and F_W are
    tabulated on 129 x 129 nodes uniform in (v, s) (:func:`pressure_bulb_tables`) and read
    by bicubic Lagrange interpolation: within 1e-6 of the effective depths by adaptive
    quadrature of the integrals in y (tests/physics/test_nrmm_deep.py; the 16-node
    Gauss-Legendre rule in 1/y used before was within 0.3 % for x <= 100, 0.8 % at 500).

    Fitted on: nothing. The layers above 0.64 m are [1]'s fit (Sec. 3.1: snow 3.5-64 cm
    deep); below, the model is the Boussinesq stress with [1]'s own compaction law, no
    constant of its own, and it is an extrapolation (flagged by the ``sinkage_depth``
    validity bit). The tables are that math, the same for every vehicle, not a fit. The
    sinkage is continuous at 0.64 m; its slope with depth drops there.
    """
    if sinkage == SINKAGE_UNBOUNDED or sinkage == SINKAGE_FITTED or not depth_m > FIT_DEPTH_M:
        return depth_m, depth_m
    # A strengthless snow (P_w <= 0) compacts to the bottom: x is clamped, not inf.
    x = _PRESSURE_RATIO_MAX
    if strength_kpa > 0.0:
        x = min(pressure_kpa / strength_kpa, _PRESSURE_RATIO_MAX)
    i, t = cubic_node(x / (1.0 + x) * (1.0 / _BULB_RATIO_STEP), BULB_RATIO_NODES)
    w0, w1, w2, w3 = cubic_weights(t)
    q = footing_radius_m * math.sqrt(1.0 + 1.5 * x)
    top_z, top_w = _bulb_integrals(i, w0, w1, w2, w3, q / (q + FIT_DEPTH_M))
    bottom_z, bottom_w = _bulb_integrals(i, w0, w1, w2, w3, q / (q + depth_m))
    # The interpolation may round a hair past h.
    return (min(FIT_DEPTH_M + q * (top_z - bottom_z), depth_m),
            min(FIT_DEPTH_M + q * (top_w - bottom_w), depth_m))


@njit(cache=True, nogil=True, error_model='numpy', inline='always')
def sinkage_updated_deep(depth_m, density_kg_m3, width_m, pressure_kpa, footing_radius_m,
                         sinkage):
    """Sinkage of the updated NRMM model with the deep-snow bound, and its two asymptotes.

    Parameters
    ----------
    depth_m, density_kg_m3, width_m, pressure_kpa
        As for :func:`sinkage_updated`.
    footing_radius_m : float
        Radius of the footing's circle [m] (:func:`footing_radius` of one tire patch or
        one track).
    sinkage : int
        ``codes.SINKAGE_BOUNDED`` (default of snowmap) or ``codes.SINKAGE_UNBOUNDED``.

    Returns
    -------
    sinkage_m : float
        z [m], Eq. 11 with z_w of Eq. 9 at the depth h_z of :func:`compaction_layer_depths`.
    max_sinkage_m : float
        That z_w [m] (the sinkage this footing approaches at any pressure ratio it has).
    work_max_sinkage_m : float
        z_w of Eq. 9 at the work depth h_W [m], for the motion resistance (Eqs. 22-25).

    Notes
    -----
    Up to 0.64 m of snow, or with ``SINKAGE_UNBOUNDED``, this is :func:`sinkage_updated`
    to the last bit and both asymptotes are Eq. 9's z_w. Fitted on [1]'s data to 64 cm;
    deeper, see :func:`compaction_layer_depths` (no constant fitted).
    """
    strength = strength_updated(density_kg_m3)
    depth_sinkage, depth_work = compaction_layer_depths(depth_m, pressure_kpa, strength,
                                                        footing_radius_m, sinkage)
    max_sinkage = max_sinkage_updated(depth_sinkage, density_kg_m3, width_m)
    return (sinkage_wong(pressure_kpa, strength, max_sinkage), max_sinkage,
            max_sinkage_updated(depth_work, density_kg_m3, width_m))
