"""Shear stress under the rim: Mohr–Coulomb strength and two shear–displacement laws.

Sec. 2.2 of the rover seed, Eq. 6–9 (Wong 2001). Shear stress is positive when it pushes
the wheel forward (a driven wheel at positive slip).
"""

import math

from numba import njit

from snowmap.physics.wheel.params import SHEAR_EXPONENTIAL

ICE_DENSITY_KG_M3 = 917.0
# Shear strength of dry snow against density, Jamieson and Johnston (2001), Table 8, Group I:
# see cohesion_from_density. Coefficient [Pa] and exponent [-]; data range [kg/m^3].
STRENGTH_COEFFICIENT_PA = 14.5e3
STRENGTH_EXPONENT = 1.73
STRENGTH_FIT_DENSITY_KG_M3 = (50.0, 270.0)


@njit(cache=True, nogil=True)
def mohr_coulomb_strength(normal_stress_pa, cohesion_pa, phi_rad):
    """Mohr–Coulomb shear strength.

    Parameters
    ----------
    normal_stress_pa : float  normal stress sigma [Pa]
    cohesion_pa : float       cohesion c [Pa] (0.6–6 kPa in snow, Sec. 2.2)
    phi_rad : float           angle of internal friction phi [rad] (9°–23° in snow)

    Returns
    -------
    float  tau_max [Pa]

    Notes
    -----
    tau = c + sigma tan phi, Eq. 6 of the rover seed. tan phi is taken as sin phi / cos phi
    (equal to within a rounding): the compiler hoists those two out of the rim quadrature's
    loop (``balance.wheel_forces``), where tan, a library call, was 12 % of the time.
    """
    return cohesion_pa + normal_stress_pa * (math.sin(phi_rad) / math.cos(phi_rad))


@njit(cache=True, nogil=True)
def cohesion_from_density(density_kg_m3):
    """Cohesion of dry seasonal snow from its density: the shear strength at no normal load.

    Parameters
    ----------
    density_kg_m3 : float  snow density rho [kg/m^3]

    Returns
    -------
    float  c [Pa]

    Notes
    -----
    c = 14.5 kPa (rho / rho_ice)^1.73 with rho_ice = 917 kg/m^3: the "Group I" regression
    (precipitation particles, decomposed and fragmented particles, rounded grains) of the
    shear strength of dry snow layers against density in Jamieson, B. and Johnston, C. D.
    (2001), "Evaluation of the shear frame test for weak snowpack layers", Annals of
    Glaciology 32, 59-68, doi:10.3189/172756401781819472, Table 8: 107 layers thick enough
    to sample for density, out of over 800 sets of 7-12 shear-frame tests in western Canada;
    R^2 = 0.63; densities 50-270 kg/m^3 (STRENGTH_FIT_DENSITY_KG_M3). The strength is the
    size-corrected one of a large area (0.65 times that of the 0.025 m^2 frame, after
    Sommerfeld 1980). The primary text was not available to us: the coefficient, exponent,
    grain forms, count, R^2 and density range are as two independent tabulations of that
    Table 8 give them, which agree (faceted grains and depth hoar, "Group II", 110-330
    kg/m^3, are 25-50 % weaker at the same density and not used here). A shear frame fails
    the snow at almost no normal load, so its strength is taken as the Mohr-Coulomb
    cohesion of Eq. 6; the friction angle stays a preset value. Denser snow than 270 kg/m^3
    is an extrapolation and is flagged (the fit is not for wind-packed or firn snow). It
    gives 0.6 kPa at 150 kg/m^3, 1.2 kPa at 218 kg/m^3 and 2.5 kPa at 330 kg/m^3: inside the
    0.6-6 kPa of the rover seed (Sec. 2.2), and rising steeply with density as in the
    shear-vane and shear-box data Mellor reviews ("A review of basic snow mechanics", 1975).
    """
    return STRENGTH_COEFFICIENT_PA * (density_kg_m3 / ICE_DENSITY_KG_M3) ** STRENGTH_EXPONENT


@njit(cache=True, nogil=True)
def shear_displacement(theta_rad, theta1_rad, slip, radius_m):
    """Shear displacement j of the snow at rim angle theta.

    Parameters
    ----------
    theta_rad, theta1_rad : float  rim angle theta and entry angle theta_1 [rad]
    slip : float                   slip ratio i [-]
    radius_m : float               wheel radius R_w [m]

    Returns
    -------
    float  j [m], >= 0 for 0 <= i < 1 and theta <= theta_1

    Notes
    -----
    j(theta) = R_w [theta_1 - theta - (1 - i)(sin theta_1 - sin theta)], Eq. 9 of the rover
    seed (Wong 2001): the slip displacement accumulated from the entry point to theta.
    """
    return radius_m * (theta1_rad - theta_rad - (1.0 - slip) * (math.sin(theta1_rad) - math.sin(theta_rad)))


@njit(cache=True, nogil=True)
def shear_stress_exponential(normal_stress_pa, displacement_m, cohesion_pa, phi_rad, ks_m):
    """Shear stress of poorly bonded snow (Janosi–Hanamoto exponential law).

    Parameters
    ----------
    normal_stress_pa : float  normal stress sigma [Pa]
    displacement_m : float    shear displacement j [m]
    cohesion_pa, phi_rad : float  Mohr–Coulomb c [Pa] and phi [rad]
    ks_m : float              shear deformation modulus K_s [m] (2.5–5 cm in snow, Wong 2001)

    Returns
    -------
    float  tau [Pa]

    Notes
    -----
    tau = (c + sigma tan phi)(1 - exp(-j / K_s)), Eq. 8 of the rover seed: the stress rises
    towards the Mohr–Coulomb strength and stays there. Written for j >= 0; a negative j (snow
    sheared backwards under a skidding wheel, slip < 0) gives tau(j) = -tau(|j|): the law
    gives the magnitude and the stress opposes the displacement (Wong 2001, Ch. 2, towed
    and braked wheels).
    """
    strength = mohr_coulomb_strength(normal_stress_pa, cohesion_pa, phi_rad)
    magnitude = strength * (1.0 - math.exp(-abs(displacement_m) / ks_m))
    return magnitude if displacement_m >= 0.0 else -magnitude


@njit(cache=True, nogil=True)
def shear_stress_peak_residual(normal_stress_pa, displacement_m, cohesion_pa, phi_rad, kw_m, kr):
    """Shear stress of well bonded snow, with a peak and a lower residual value.

    Parameters
    ----------
    normal_stress_pa : float  normal stress sigma [Pa]
    displacement_m : float    shear displacement j [m]
    cohesion_pa, phi_rad : float  Mohr–Coulomb c [Pa] and phi [rad]
    kw_m : float              shear displacement at the peak K_w [m] (about 2.2 cm, Wong 2001)
    kr : float                residual / peak shear stress K_r [-] (about 0.66, Wong 2001)

    Returns
    -------
    float  tau [Pa]; equals c + sigma tan phi at j = K_w and tends to K_r times it

    Notes
    -----
    tau = (c + sigma tan phi) K_r {1 + [1 / (K_r (1 - 1/e)) - 1] exp(1 - j/K_w)}
    (1 - exp(-j/K_w)), Eq. 7 of the rover seed (Wong 2001). Written for j >= 0; a negative j
    (slip < 0) gives tau(j) = -tau(|j|), as for :func:`shear_stress_exponential`.
    """
    tau_max = mohr_coulomb_strength(normal_stress_pa, cohesion_pa, phi_rad)
    j = abs(displacement_m)
    hump = 1.0 + (1.0 / (kr * (1.0 - math.exp(-1.0))) - 1.0) * math.exp(1.0 - j / kw_m)
    magnitude = tau_max * kr * hump * (1.0 - math.exp(-j / kw_m))
    return magnitude if displacement_m >= 0.0 else -magnitude


@njit(cache=True, nogil=True)
def shear_stress(normal_stress_pa, displacement_m, snow):
    """Shear stress [Pa] under the law that ``snow.shear_model`` selects (Eq. 7 or Eq. 8)."""
    if snow.shear_model == SHEAR_EXPONENTIAL:
        return shear_stress_exponential(normal_stress_pa, displacement_m, snow.cohesion_pa, snow.phi_rad, snow.ks_m)
    return shear_stress_peak_residual(normal_stress_pa, displacement_m, snow.cohesion_pa, snow.phi_rad,
                                      snow.kw_m, snow.kr)
