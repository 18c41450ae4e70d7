"""Force balance of a driven rigid wheel on snow (Sec. 2.3 of the rover seed, Eq. 10–12).

:func:`wheel_forces` integrates the rim stresses for a given entry angle; :func:`solve_entry_angle`
finds the entry angle that carries the wheel load; :func:`rigid_wheel` assembles sinkage,
drawbar pull, torque and the mobility efficiency. The classic closed-form Bekker sinkage and
compaction resistance (Bekker 1956, as in Wong 2001) are here too, for comparison (docs/models.md note 16).

Quadrature is fixed-order Gauss–Legendre on the front (theta_m..theta_1) and rear
(theta_2..theta_m) regions separately, because sigma has a kink at theta_m.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from snowmap.physics.wheel.extras import bulldozing_depth, bulldozing_resistance
from snowmap.physics.wheel.pressure import dense_layer_depth
from snowmap.physics.wheel.shear import shear_displacement, shear_stress
from snowmap.physics.wheel.stress import front_normal_stress, max_stress_angle, rear_normal_stress

# 24 nodes per region: adaptive scipy quadrature agrees to 5e-8 relative (the tests ask 1e-6).
QUAD_NODES = 24
_GL_X, _GL_W = np.polynomial.legendre.leggauss(QUAD_NODES)

# Outcome of the entry-angle solve.
WHEEL_OK = 0        # the snow carries the load at a sinkage below the dense layer and the axle
WHEEL_BURIED = 1    # no entry angle up to 90° (sinkage = radius) carries the load
WHEEL_BOTTOMED = 2  # the wheel reaches the dense layer z_m (z_w); the layer carries the rest
WHEEL_INVALID = 3   # a non-physical input (load, radius or width <= 0, slip outside (-1, 1))

# Load residual at which the entry-angle solve stops, as a fraction of the load.
LOAD_TOLERANCE = 1e-10
# Half-width of the first bracket of an entry-angle solve from a guess [rad] (the rover
# table's interpolated sinkages); each widening quadruples it.
WARM_BRACKET_RAD = 2e-3
# The wheel_forces tuple of an end of a bracket that was never integrated.
_NO_FORCES = (math.nan, math.nan, math.nan, math.nan, math.nan)


class WheelResult(NamedTuple):
    """One driven wheel in equilibrium; forces in N, torque in N m, angles in rad."""

    status: int                  # WHEEL_OK, WHEEL_BURIED, WHEEL_BOTTOMED or WHEEL_INVALID
    theta1_rad: float            # entry angle theta_1
    thetam_rad: float            # angle of maximum normal stress theta_m (Eq. 2)
    sinkage_m: float             # static sinkage z_0 = r (1 - cos theta_1)
    snow_load_n: float           # vertical force the snow carries (Eq. 10)
    layer_load_n: float          # vertical force carried by the dense layer (WHEEL_BOTTOMED)
    thrust_n: float              # first term of Eq. 11 (+ layer friction when bottomed)
    compaction_resistance_n: float  # second term of Eq. 11
    bulldozing_n: float          # Eq. 13, 0 when switched off
    drawbar_pull_n: float        # thrust - compaction - bulldozing, positive forward
    torque_nm: float             # driving torque = resistive torque T_r of Eq. 12
    mobility_efficiency: float   # drawbar pull / torque [N/(N m)]


@njit(cache=True, nogil=True)
def _region_integrals(lo, hi, theta1, thetam, theta2, slip, radius_m, width_m, snow, front):
    """Gauss–Legendre integrals over [lo, hi] of sigma cos, tau sin, tau cos, sigma sin, tau,
    on the front region (Eq. 3, ``front``: [theta_m, theta_1]) or the rear one (Eq. 4,
    [theta_2, theta_m]); :func:`~snowmap.physics.wheel.stress.normal_stress` without its
    region test, which is known here."""
    s_cos = 0.0
    t_sin = 0.0
    t_cos = 0.0
    s_sin = 0.0
    t_sum = 0.0
    if hi <= lo:
        return s_cos, t_sin, t_cos, s_sin, t_sum
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    for k in range(QUAD_NODES):
        theta = mid + half * _GL_X[k]
        w = half * _GL_W[k]
        # First, so that the cos and sin in the stress laws below (Eq. 3, Eq. 9) reuse them
        # (after inlining): 40 % of a wheel_forces when each was computed twice.
        c = math.cos(theta)
        s = math.sin(theta)
        if theta > theta1 or theta < theta2:  # off the arc: theta_m below theta_2 in a hard skid
            sigma = 0.0
        elif front:
            sigma = front_normal_stress(theta, theta1, radius_m, width_m, snow)
        else:
            sigma = rear_normal_stress(theta, theta1, thetam, theta2, radius_m, width_m, snow)
        tau = shear_stress(sigma, shear_displacement(theta, theta1, slip, radius_m), snow)
        s_cos += w * sigma * c
        t_sin += w * tau * s
        t_cos += w * tau * c
        s_sin += w * sigma * s
        t_sum += w * tau
    return s_cos, t_sin, t_cos, s_sin, t_sum


@njit(cache=True, nogil=True)
def wheel_forces(theta1_rad, slip, radius_m, width_m, snow):
    """Rim-stress resultants of a rigid wheel for a given entry angle.

    Parameters
    ----------
    theta1_rad : float        entry angle theta_1 [rad]
    slip : float              slip ratio i [-]
    radius_m, width_m : float wheel radius r_w and width b [m]
    snow : SnowParams         terrain record (pressure and shear laws, c_1, c_2, theta_2)

    Returns
    -------
    tuple of float
        (W [N], thrust [N], compaction resistance [N], T_r [N m], theta_m [rad]) with
        W = r_w b [int sigma cos + int tau sin] (Eq. 10),
        thrust = r_w b int tau cos and compaction = r_w b int sigma sin, whose difference
        is the drawbar pull F_x of Eq. 11, and T_r = r_w^2 b int tau (Eq. 12), all
        integrals over theta_2..theta_1 d theta (rover seed Sec. 2.3).
    """
    thetam = max_stress_angle(theta1_rad, slip, snow.c1, snow.c2)
    theta2 = snow.theta2_rad
    f = _region_integrals(thetam, theta1_rad, theta1_rad, thetam, theta2, slip, radius_m, width_m, snow, True)
    r = _region_integrals(theta2, thetam, theta1_rad, thetam, theta2, slip, radius_m, width_m, snow, False)
    rb = radius_m * width_m
    load = rb * (f[0] + r[0] + f[1] + r[1])
    thrust = rb * (f[2] + r[2])
    compaction = rb * (f[3] + r[3])
    torque = radius_m * rb * (f[4] + r[4])
    return load, thrust, compaction, torque, thetam


@njit(cache=True, nogil=True)
def _load_residual(theta1_rad, load_n, slip, radius_m, width_m, snow):
    """(W(theta_1) - load [N], the :func:`wheel_forces` tuple at theta_1): the solve keeps
    the tuple of its root, so that :func:`rigid_wheel` need not integrate the rim again."""
    forces = wheel_forces(theta1_rad, slip, radius_m, width_m, snow)
    return forces[0] - load_n, forces


@njit(cache=True, nogil=True)
def _brent(a, b, fa, fb, forces_a, forces_b, load_n, slip, radius_m, width_m, snow):
    """Brent's bracketing root finder on the load residual; fa < 0 < fb (or the reverse).
    Returns the root and the :func:`wheel_forces` tuple there (``forces_a``, ``forces_b``:
    those of the ends, NaN where never evaluated)."""
    tol_f = LOAD_TOLERANCE * load_n
    if abs(fa) < abs(fb):
        a, b, fa, fb, forces_a, forces_b = b, a, fb, fa, forces_b, forces_a
    c, fc = a, fa
    d = b - a
    bisected = True
    for _ in range(200):
        if abs(fb) <= tol_f or abs(b - a) <= 4e-16 * abs(b) + 1e-300:
            break
        if fa != fc and fb != fc:
            s = (a * fb * fc / ((fa - fb) * (fa - fc)) + b * fa * fc / ((fb - fa) * (fb - fc))
                 + c * fa * fb / ((fc - fa) * (fc - fb)))
        else:
            s = b - fb * (b - a) / (fb - fa)
        lo = (3.0 * a + b) / 4.0
        outside = (s - lo) * (s - b) > 0.0
        slow = (abs(s - b) >= 0.5 * abs(b - c)) if bisected else (abs(s - b) >= 0.5 * abs(c - d))
        if outside or slow:
            s = 0.5 * (a + b)
            bisected = True
        else:
            bisected = False
        fs, forces_s = _load_residual(s, load_n, slip, radius_m, width_m, snow)
        d, c, fc = c, b, fb
        if fa * fs < 0.0:
            b, fb, forces_b = s, fs, forces_s
        else:
            a, fa, forces_a = s, fs, forces_s
        if abs(fa) < abs(fb):
            a, b, fa, fb, forces_a, forces_b = b, a, fb, fa, forces_b, forces_a
    if not forces_b[0] == forces_b[0]:  # an end that was never evaluated (NaN)
        forces_b = wheel_forces(b, slip, radius_m, width_m, snow)
    return b, forces_b


@njit(cache=True, nogil=True)
def _bracket_around(guess, theta_max, load_n, slip, radius_m, width_m, snow):
    """A sign change of the load residual near ``guess`` on [0, theta_max]: (lo, hi, f(lo),
    f(hi)), f(lo) <= 0; f(hi) < 0 only when even theta_max does not carry the load."""
    step = WARM_BRACKET_RAD
    lo = max(guess - step, 0.0)
    hi = min(guess + step, theta_max)
    f_lo, forces_lo = _residual_above_zero(lo, load_n, slip, radius_m, width_m, snow)
    f_hi, forces_hi = _load_residual(hi, load_n, slip, radius_m, width_m, snow)
    while f_lo > 0.0:
        hi, f_hi, forces_hi = lo, f_lo, forces_lo
        step *= 4.0
        lo = max(guess - step, 0.0)
        f_lo, forces_lo = _residual_above_zero(lo, load_n, slip, radius_m, width_m, snow)
    while f_hi < 0.0 and hi < theta_max:
        lo, f_lo, forces_lo = hi, f_hi, forces_hi
        step *= 4.0
        hi = min(guess + step, theta_max)
        f_hi, forces_hi = _load_residual(hi, load_n, slip, radius_m, width_m, snow)
    return lo, hi, f_lo, f_hi, forces_lo, forces_hi


@njit(cache=True, nogil=True)
def _residual_above_zero(theta1_rad, load_n, slip, radius_m, width_m, snow):
    """:func:`_load_residual`, and -load with NaN forces at theta_1 <= 0 (no contact)."""
    if theta1_rad > 0.0:
        return _load_residual(theta1_rad, load_n, slip, radius_m, width_m, snow)
    return -load_n, _NO_FORCES


@njit(cache=True, nogil=True)
def solve_entry_angle(load_n, slip, radius_m, width_m, snow, theta1_guess_rad=math.nan):
    """Entry angle theta_1 at which the vertical balance Eq. 10 carries the wheel load.

    Parameters
    ----------
    load_n : float            vertical load on the wheel W [N], > 0
    slip : float              slip ratio i, -1 < i < 1 [-] (i < 0: skid, see :func:`rigid_wheel`)
    radius_m, width_m : float wheel radius and width [m]
    snow : SnowParams         terrain record
    theta1_guess_rad : float  optional estimate of theta_1 [rad] (NaN: none); the bracket
                              then starts WARM_BRACKET_RAD either side of it and widens
                              fourfold until it holds the root

    Returns
    -------
    tuple (float, int)
        theta_1 [rad] and a WHEEL_* status. The root is bracketed on 0 < theta_1 <= theta_max
        and polished by Brent's method until |W(theta_1) - W| <= 1e-10 W, with or without a
        guess (the vertical load grows with theta_1, so there is one root). theta_max is 90°
        (sinkage equal to the radius), or the angle at which the sinkage reaches the dense
        layer of the Preston-Thomas or Wong law. WHEEL_BURIED: no theta_1 up to 90° carries
        the load. WHEEL_BOTTOMED: the snow cannot carry it above the dense layer; theta_1 is
        then theta_max and the layer carries the rest.
    """
    theta1, status, _ = _solve_entry(load_n, slip, radius_m, width_m, snow, theta1_guess_rad)
    return theta1, status


@njit(cache=True, nogil=True)
def _solve_entry(load_n, slip, radius_m, width_m, snow, theta1_guess_rad):
    """:func:`solve_entry_angle`, and the :func:`wheel_forces` tuple at the theta_1 it returns
    (NaN where none was integrated: invalid, or no contact)."""
    if not (load_n > 0.0 and radius_m > 0.0 and width_m > 0.0 and -1.0 < slip < 1.0):
        return math.nan, WHEEL_INVALID, _NO_FORCES
    layer = dense_layer_depth(snow)
    if layer <= 0.0:
        return 0.0, WHEEL_BOTTOMED, _NO_FORCES
    by_layer = layer < radius_m
    # Just above the layer, so that the stress at theta_m = 0 (c_1 = c_2 i = 0) stays finite.
    theta_max = math.acos(1.0 - layer * (1.0 - 1e-12) / radius_m) if by_layer else 0.5 * math.pi
    if 0.0 < theta1_guess_rad < theta_max:
        lo, hi, f_lo, f_hi, forces_lo, forces_hi = _bracket_around(theta1_guess_rad, theta_max, load_n, slip,
                                                                   radius_m, width_m, snow)
        if f_hi < 0.0:
            return theta_max, WHEEL_BOTTOMED if by_layer else WHEEL_BURIED, forces_hi
        theta1, forces = _brent(lo, hi, f_lo, f_hi, forces_lo, forces_hi, load_n, slip, radius_m, width_m, snow)
        return theta1, WHEEL_OK, forces
    f_max, forces_max = _load_residual(theta_max, load_n, slip, radius_m, width_m, snow)
    if f_max < 0.0:
        return theta_max, WHEEL_BOTTOMED if by_layer else WHEEL_BURIED, forces_max
    theta1, forces = _brent(0.0, theta_max, -load_n, f_max, _NO_FORCES, forces_max, load_n, slip, radius_m,
                            width_m, snow)
    return theta1, WHEEL_OK, forces


@njit(cache=True, nogil=True)
def rigid_wheel(load_n, slip, radius_m, width_m, snow, with_bulldozing, theta1_guess_rad=math.nan):
    """Equilibrium of a driven rigid wheel on snow: sinkage, drawbar pull, torque.

    Parameters
    ----------
    load_n : float            vertical wheel load W [N]
    slip : float              slip ratio i = 1 - V / (r_w omega), -1 < i < 1 [-]
    radius_m, width_m : float wheel radius r_w and width b [m]
    snow : SnowParams         terrain record
    with_bulldozing : bool    subtract the bulldozing resistance of Eq. 13 from the pull
    theta1_guess_rad : float  optional estimate of the entry angle (:func:`solve_entry_angle`)

    Returns
    -------
    WheelResult
        NaN forces when the status is WHEEL_BURIED or WHEEL_INVALID.

    Notes
    -----
    Eq. 10–12 of the rover seed. Drawbar pull = r_w b [int tau cos - int sigma sin] - R_b.
    Mobility efficiency = drawbar pull / T_r (Sec. 3, Fig. 6).

    The paper drives its wheels at 0 <= i < 1. A negative slip (skid: the rim turns slower
    than the wheel travels) is accepted for the rover's equilibrium slip
    (:func:`snowmap.physics.wheel.rover.equilibrium_slip`): Eq. 9 then gives j < 0 near the
    bottom of the rim, where the shear stress turns backwards (``shear``), and theta_m of
    Eq. 2 must stay above theta_2, so c_1 + c_2 i must stay positive (Wong 2001, Ch. 2).

    Beyond the paper, for WHEEL_BOTTOMED: the part of the load the snow cannot carry rests on
    the dense layer under bottom dead centre (a line contact, no area, so no cohesion, and
    no horizontal component of its normal force). A rigid layer cannot store shear
    displacement, so any slip > 0 mobilises full Coulomb friction tan(phi) there; it adds
    W_layer tan(phi) to the thrust and r_w W_layer tan(phi) to the torque (subtracts them at
    slip < 0; at i = 0 static friction is anything in between). On snow that is already
    compacted (z_m = 0) the whole load is carried this way.
    """
    nan = math.nan
    theta1, status, forces = _solve_entry(load_n, slip, radius_m, width_m, snow, theta1_guess_rad)
    if status == WHEEL_INVALID or status == WHEEL_BURIED:
        thetam = nan if status == WHEEL_INVALID else max_stress_angle(theta1, slip, snow.c1, snow.c2)
        return WheelResult(status, theta1, thetam, nan if status == WHEEL_INVALID else radius_m,
                           nan, nan, nan, nan, nan, nan, nan, nan)
    if not forces[0] == forces[0]:  # none integrated at theta_1 (no contact: snow already compacted)
        forces = wheel_forces(theta1, slip, radius_m, width_m, snow)
    snow_load, thrust, compaction, torque, thetam = forces
    layer_load = 0.0
    if status == WHEEL_BOTTOMED:
        layer_load = max(load_n - snow_load, 0.0)
        if slip != 0.0:
            friction = math.copysign(layer_load * math.tan(snow.phi_rad), slip)
            thrust += friction
            torque += radius_m * friction
    bulldozing = 0.0
    if with_bulldozing:
        depth = bulldozing_depth(theta1, thetam, radius_m)
        bulldozing = bulldozing_resistance(width_m, depth, snow.cohesion_pa, snow.phi_rad, snow.unit_weight_n_m3)
    pull = thrust - compaction - bulldozing
    efficiency = pull / torque if torque > 0.0 else nan
    return WheelResult(status, theta1, thetam, radius_m * (1.0 - math.cos(theta1)), snow_load, layer_load,
                       thrust, compaction, bulldozing, pull, torque, efficiency)


@njit(cache=True, nogil=True)
def bekker_closed_form_sinkage(load_n, radius_m, width_m, n, kc, kphi):
    """Classic closed-form sinkage of a rigid wheel under the Bekker law.

    Parameters
    ----------
    load_n : float            wheel load W [N]
    radius_m, width_m : float wheel radius r and width b [m]
    n, kc, kphi : float       Bekker n [-], k_c [N/m^(n+1)], k_phi [N/m^(n+2)]

    Returns
    -------
    float  z_0 [m]

    Notes
    -----
    z_0 = [3 W / ((3 - n)(k_c + b k_phi) sqrt(2 r))]^(2 / (2n + 1)) (Bekker 1956; Wong 2001,
    Theory of Ground Vehicles, Ch. 2). It assumes the plate pressure acts vertically over
    the chord of a shallow rut (z_0 << r) and approximates int_0^1 (1 - u^2)^n du by
    (3 - n)/3, which is exact at n = 0 and n = 1. docs/models.md note 16: this is the model
    behind Fig. 4's ranking of radius over width.
    """
    return (3.0 * load_n / ((3.0 - n) * (kc + width_m * kphi) * math.sqrt(2.0 * radius_m))) ** (2.0 / (2.0 * n + 1.0))


@njit(cache=True, nogil=True)
def bekker_compaction_resistance(sinkage_m, width_m, n, kc, kphi):
    """Compaction resistance of a rigid wheel at sinkage z_0 under the Bekker law.

    Parameters
    ----------
    sinkage_m : float     sinkage z_0 [m]
    width_m : float       wheel width b [m]
    n, kc, kphi : float   Bekker n [-], k_c [N/m^(n+1)], k_phi [N/m^(n+2)]

    Returns
    -------
    float  R_c [N]

    Notes
    -----
    R_c = b (k_c/b + k_phi) z_0^(n+1) / (n + 1), the work per unit travel of compacting a
    rut of depth z_0 (Bekker 1956; Wong 2001). Exact for a pressure p(z) acting over the
    front of the rim, whatever the rim shape.
    """
    return width_m * (kc / width_m + kphi) * sinkage_m ** (n + 1.0) / (n + 1.0)
