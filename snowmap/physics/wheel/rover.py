"""A whole snow rover on one pixel: GO/NOGO, speed and drive energy per km.

:func:`rover_point` runs the rigid-wheel model of the rover seed on one pixel of snow depth,
density and slope: the pressure–sinkage law comes from depth and density by the updated NRMM
fit (docs/models.md note 17) and the shear law from a snow preset, whose cohesion follows the
same density when the preset says so (``dry-snow-by-density``: the consistent snow of a map;
other presets are warned about, ``snow_presets.wong_pairing_problems``).
:func:`rover_point_on` runs a preset with its own pressure law instead. The rover drives at its
equilibrium slip (:func:`equilibrium_slip`). :func:`build_rover_table` and
:func:`rover_point_table` are the fast path for rasters: the same equilibrium found on
pull–slip curves interpolated in a table over (z_w, density, slope, slip), solved exactly
at the slip nodes where the curve jumps inside a table cell.

Conventions
-----------
* The slope is a magnitude and the rover is taken to climb it (the worst direction): each
  wheel carries W cos(slope) / N normally, and the required pull is the sled's
  m_s g (mu cos(slope) + sin(slope)) plus the grade W sin(slope).
* All wheels are driven, equally loaded and at the same slip i = 1 - V / (r omega). A
  driven wheel settles where its drawbar pull equals the required pull: the smallest slip
  i* in [SKID_LIMIT, max_slip] with N F_x(i*) = required (Eq. 11, minus bulldozing). In
  cohesive snow Eq. 9 gives shear displacement, and so thrust, even at i = 0, so i* is often
  negative (the rim turns slower than the wheel travels; ``balance.rigid_wheel``).
* Bulldozing (Eq. 13) is subtracted at each slip times the share the grousers leave
  (``extras.grouser_bulldozing_share``): by default 1 - n_g / n_g,min with Eq. 15's minimum
  count at that slip and sinkage, continuous; with ``grouser_rule = "paper"`` all of it
  unless n_g exceeds the minimum (the paper's switch, Sec. 3), which makes the pull jump up
  with slip; where the required pull falls inside a jump the wheel sits at the jump, with
  the torque interpolated linearly across it.
* NOGO reasons: REASON_TRACTION when no slip up to max_slip gives the required pull (tow
  margin <= 0: the wheels cannot pull the load), unless the static sinkage already exceeds
  the ground clearance (REASON_BELLY); REASON_BELLY also when the wheels are buried at every
  slip or the sinkage at i* (with slip-sinkage if switched on) exceeds the clearance;
  REASON_TORQUE only where the wheels could pull the load (tow margin > 0) but the torque per
  wheel at i* exceeds the motor limit; REASON_INVALID for impossible inputs.
* bulldozing_nogo = 1 marks a NOGO that the same curve without Eq. 13 would call GO: how much
  of a NOGO map hangs on the bulldozing term (rigorous for a light wheel it is not: Eq. 13
  is a blade's passive failure, often several times the wheel load in soft cohesive snow).
* drawbar_pull_n is the largest whole-rover pull over the slip nodes (spacing SLIP_STEP, up
  to max_slip), the reserve tow_margin_n = that - required pull. Sinkage and torque are at i*.
* Speed is the top speed unless the drive power limits it: v = eta P r (1 - i*) / (N T).
  Energy is the electrical drive energy N T 2 pi per wheel revolution, times
  1000 / (2 pi r (1 - i*)) revolutions per km, divided by the drive efficiency, in Wh/km;
  hotel loads excluded; a wheel that brakes (T <= 0) draws none. 0 and NaN when NOGO.
"""

import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import njit

from snowmap.codes import REASON_BELLY, REASON_GO, REASON_INVALID, REASON_TORQUE, REASON_TRACTION
from snowmap.physics.snow import snow_column_valid
from snowmap.physics.wheel.balance import WHEEL_BOTTOMED, WHEEL_BURIED, WHEEL_INVALID, rigid_wheel, wheel_forces
from snowmap.physics.wheel.extras import (
    GROUSER_PAPER,
    SLIP_SINKAGE_COEFFICIENT,
    bulldozing_depth,
    bulldozing_resistance,
    grouser_bare_rim_excess,
    grouser_bulldozing_share,
    min_grouser_count,
    slip_sinkage,
)
from snowmap.physics.wheel.params import COHESION_DENSITY, PRESSURE_WONG, SHEAR_PEAK_RESIDUAL, SnowParams
from snowmap.physics.wheel.pressure import dense_layer_depth, wong_max_sinkage, wong_pressure_scale
from snowmap.physics.wheel.shear import STRENGTH_FIT_DENSITY_KG_M3, cohesion_from_density
from snowmap.rovers import RoverParams

# Bits of RoverResult.out_of_range: the answer is an extrapolation of the published models.
OUT_OF_FIT = 1        # depth, density or wheel width outside the updated NRMM fit (docs/models.md note 7)
OUT_BOTTOMED = 2      # the wheel reached the compacted layer (balance.rigid_wheel, beyond the paper)
OUT_SLIP_SINKAGE = 4  # equilibrium slip above 0.33, where Eq. 14 was validated (docs/models.md note 13)
OUT_STRENGTH = 8      # cohesion from a density outside the strength relation's data (shear.py)
# Names of the OUT_* bits, as `snowmap point` lists them.
OUT_NAMES = ((OUT_OF_FIT, "sinkage_fit"), (OUT_BOTTOMED, "bottomed"), (OUT_SLIP_SINKAGE, "slip_sinkage"),
             (OUT_STRENGTH, "strength_density"))

# Updated NRMM sinkage fit ranges (docs/models.md note 7).
FIT_DEPTH_M = (0.035, 0.64)
FIT_DENSITY_KG_M3 = (90.0, 410.0)
FIT_WIDTH_M = (0.156, 0.62)
SLIP_SINKAGE_VALID_TO = 0.33

# Lowest slip searched for the equilibrium (a skid). Eq. 2's theta_m = (c_1 + c_2 i) theta_1
# must stay above theta_2 = 0: c_1 + c_2 i = 0.02 here with the paper's c_1 = 0.18, c_2 = 0.32.
SKID_LIMIT = -0.5
# Spacing of the slip nodes on which the pull–slip curve is scanned (direct and table paths).
SLIP_STEP = 0.05
# Pull residual at which the equilibrium-slip solve stops, as a fraction of the wheel load.
PULL_TOLERANCE = 1e-10
# The same for the table path's exact i* near a torque or sinkage threshold: the torque there
# moves by about r_w times the residual (1e-6 of the load: ~1e-4 N m for FrostyBoy), far
# inside TORQUE_MARGIN_NM, and it takes a wheel solve or two fewer than 1e-10.
CROSSING_TOLERANCE = 1e-6

# The table's density nodes are uniform in density^-DENSITY_AXIS_POWER. 1 suits the Wong law
# (-ln(1 - z / z_w) ~ 1 / P_w), but a cohesion from density (~ density^1.73) then has cells
# of ~120 kg/m^3 near 550 kg/m^3 and 1.9 % pull errors; 1/2 keeps both within 0.3 %
# (frostyboy on dry-snow-by-density and poorly-bonded, 300 random pixels).
DENSITY_AXIS_POWER = 0.5

# Scale of the table's z_w axis (see RoverTable): the nodes are uniform in asinh(z_w / scale),
# so linear below it and logarithmic above. 3 mm beat 1 mm, 10 mm and power spacings on the
# figure 4 benchmark (pull error in snow a few mm deep, where the wheel rests on the base).
ZW_SCALE_M = 3e-3

# Margins of the table path (rover_point_table), set against the interpolation error of
# each quantity measured against the direct solve (frostyboy, yeti, cool-robot on both
# Table 3 presets). A jump of the pull–slip curve (burial, the Eq. 15 grouser switch) or a
# GO/NOGO threshold that the interpolated values do not clear by the margin is decided by
# exact wheel solves instead.
SINKAGE_MARGIN_M = 3e-4     # sinkage, against the grouser switch and the belly clearance [m]
# Sinkage at i* with Eq. 14's slip-sinkage, against the clearance [m]: Eq. 14 multiplies z_0's
# error by 1 + S i (2.6 at i = 0.9) and adds S z_0 times the error of i*; 0.8 mm on one of
# figure 4's 5,000 pixels (0.25 m sinkage at i* = 0.8), which 3e-4 m let change its reason.
BELLY_MARGIN_M = 2e-3
PULL_MARGIN = 0.005         # pull, as a fraction of the wheel load [-]
# Torque at i*, against the motor limit [N m], by the preset's shear law: twice the worst
# error of the interpolated torque (1,500 pixels of figure 4's scene, frostyboy): 0.07 N m
# under Eq. 8 (dry-snow-by-density), 0.76 N m under Eq. 7 (well-bonded), whose peak at a
# few per cent slip bends the pull-slip curve between the slip nodes. (Before the grouser
# share was tabulated through its zero, Eq. 8's worst was 1.3 N m.)
TORQUE_MARGIN_NM = 0.15
TORQUE_MARGIN_PEAK_RESIDUAL_NM = 1.5
# Where some cell corners are buried the estimate from the others is off by up to 0.02 of
# the load, but nearly always too high (nearer burial the pull is lower): on 11,000 such
# nodes (frostyboy, poorly-bonded) at most 0.001 of the load too low, so the margin on the
# bound is twice that.
BURIED_PULL_MARGIN = 0.002  # pull where some cell corners are buried, as a fraction of the load [-]
BURIED_SINKAGE_MARGIN_M = 0.02  # sinkage there (the estimate is off by up to 0.016 m) [m]
CAPACITY_MARGIN = 0.01      # load / interpolated capacity, against burial [-]
# z_w cells from 0 whose pixels take the exact largest pull (_exact_top): across the first
# two (z_w below 1.1 mm for FrostyBoy's table) the wheel goes from the base's Coulomb
# friction to shearing the snow, and the interpolated pull was off by up to 11 % (5 of 30,000
# random pixels of figure 4's scene, all NOGO for traction); 0.02 % of the scene's pixels.
THIN_SNOW_CELLS = 2
# Interpolated pull of the node below the largest-pull node, against the exact largest pull
# and the required pull, as a fraction of the load [-] (_exact_top): where its cell corners
# do not straddle, the interpolated pull there was off by at most 0.016 of the load (34,485
# pixels of figure 4's scene that take _exact_top; where they straddle, 0.057, so those
# nodes are always solved), and the exact node below exceeded the exact top on 2 of them,
# by 2e-6 of the load.
TOP_BELOW_MARGIN = 0.02


SNOW_FREE_DENSITY_KG_M3 = 300.0  # see _column_density: the value does not matter

class RoverResult(NamedTuple):
    """Whole-rover answer on one pixel (NaN where not defined)."""

    reason: int              # snowmap.codes REASON_GO / _TRACTION / _TORQUE / _BELLY / _INVALID
    sinkage_m: float         # wheel sinkage at i*; includes slip-sinkage when the rover switches it on
    drawbar_pull_n: float    # whole rover, largest over the slip nodes, before tow and grade
    tow_margin_n: float      # drawbar_pull_n - (sled resistance + W sin(slope)); NOGO if <= 0
    torque_nm: float         # per wheel, driving torque at the equilibrium slip i*
    energy_wh_per_km: float  # electrical drive energy (NaN when NOGO)
    speed_kmh: float         # 0 when NOGO
    out_of_range: int        # OUT_* bits, 0 inside every fit range
    bulldozing_nogo: int = 0  # 1: NOGO, but GO with the Eq. 13 bulldozing left out (a second
                              # evaluation of the same curve); 0 otherwise
    slip: float = math.nan    # the equilibrium slip i*; NaN where there is none


class Equilibrium(NamedTuple):
    """One wheel at the rover's equilibrium slip (:func:`equilibrium_slip`)."""

    found: int           # 1: i* exists; 0: no slip up to max_slip gives the pull; -1: buried at every slip
    slip: float          # i* [-]; when not found, the slip node of the largest pull
    sinkage_m: float     # static sinkage z_0 at that slip [m] (no slip-sinkage)
    pull_n: float        # drawbar pull per wheel at that slip, bulldozing included where on [N]
    torque_nm: float     # driving torque per wheel at that slip [N m]
    max_pull_n: float    # largest pull per wheel over the slip nodes [N]
    bottomed: int        # 1 when the wheel rests on the compacted layer there


class RoverTable(NamedTuple):
    """Per-wheel solutions on a (z_w, density, slope, slip) grid for one rover and snow.

    The wheel sees depth only through the Wong law's z_w (docs/models.md note 17), so the first axis is z_w,
    with nodes uniform in asinh(z_w / ZW_SCALE_M) from 0 to zw_max_m: finest in shallow
    snow, where the wheel goes from resting on the firm base to floating on the snow within
    a few millimetres. Density nodes are uniform in density^-1/2 (DENSITY_AXIS_POWER), between
    the 1 / density of the Wong law (-ln(1 - z / z_w) ~ 1 / P_w, P_w linear in density) and
    the steep rise of a cohesion from density; slope nodes uniform
    in cos(slope) (the wheel load); the slip nodes are :func:`slip_nodes` of the rover's
    max_slip.
    """

    zw_max_m: float
    density_min_kg_m3: float
    density_max_kg_m3: float
    slope_max_rad: float
    slip: np.ndarray         # the slip nodes, :func:`slip_nodes` of the rover's max_slip
    status: np.ndarray       # int8 [z_w, density, slope, slip]: WHEEL_* status
    buried: np.ndarray       # int8 [z_w, density, slope]: 1 where some slip node is buried or invalid
    wheel: np.ndarray        # [z_w, density, slope, slip, 4]: per wheel z_0 [m], pull without
                             # bulldozing [N], Eq. 13 bulldozing (0 when switched off) [N], torque [N m];
                             # with the continuous grouser rule R_b times the grouser share before
                             # its clip at 0 (_bulldozing_excess), whose positive part is the
                             # bulldozing left: smooth where the share reaches 0
    inv_capacity: np.ndarray # [z_w, density, slip]: 1 / the largest load the snow carries [1/N]
    switch_sinkage: np.ndarray  # [slip]: sinkage above which Eq. 15 turns bulldozing on [m] (inf: never)
    rover: tuple             # the RoverParams the table was built for
    snow: tuple              # the SnowParams preset (shear law, c_1, c_2, theta_2, gamma)


@njit(cache=True, nogil=True)
def pixel_snow(depth_m, density_kg_m3, width_m, snow):
    """The preset's shear law with the Wong pressure–sinkage law of this pixel (docs/models.md note 17).

    P_w and z_w come from :func:`wong_pressure_scale` and :func:`wong_max_sinkage`, and so
    does the cohesion, from :func:`~snowmap.physics.wheel.shear.cohesion_from_density`, when
    the preset says ``cohesion = "density"`` (COHESION_DENSITY); every other field is the
    preset's.
    """
    return _wong_snow(wong_pressure_scale(density_kg_m3), wong_max_sinkage(depth_m, density_kg_m3, width_m),
                      density_kg_m3, snow)


@njit(cache=True, nogil=True)
def _wong_snow(pw_pa, zw_m, density_kg_m3, snow):
    """The preset with the Wong law p = P_w [-ln(1 - z / z_w)] in place of its own (and its
    cohesion from the density, for a COHESION_DENSITY preset)."""
    cohesion = cohesion_from_density(density_kg_m3) if snow.cohesion_model == COHESION_DENSITY else snow.cohesion_pa
    return SnowParams(PRESSURE_WONG, snow.n, snow.kc, snow.kphi, snow.k_pa_m, snow.zm_m, pw_pa, zw_m,
                      snow.shear_model, cohesion, snow.phi_rad, snow.ks_m, snow.kw_m, snow.kr,
                      snow.c1, snow.c2, snow.theta2_rad, snow.unit_weight_n_m3, snow.cohesion_model)


@njit(cache=True, nogil=True)
def slip_nodes(max_slip):
    """Slip nodes from SKID_LIMIT to max_slip, spaced at most SLIP_STEP [-]."""
    n = int(math.ceil((max_slip - SKID_LIMIT) / SLIP_STEP - 1e-9)) + 1
    return np.linspace(SKID_LIMIT, max_slip, n)


@njit(cache=True, nogil=True)
def _fit_flags(depth_m, density_kg_m3, rover, snow):
    flags = 0
    if snow.cohesion_model == COHESION_DENSITY and depth_m > 0.0 and not (
            STRENGTH_FIT_DENSITY_KG_M3[0] <= density_kg_m3 <= STRENGTH_FIT_DENSITY_KG_M3[1]):
        flags = OUT_STRENGTH
    if not (FIT_DEPTH_M[0] <= depth_m <= FIT_DEPTH_M[1]
            and FIT_DENSITY_KG_M3[0] <= density_kg_m3 <= FIT_DENSITY_KG_M3[1]
            and FIT_WIDTH_M[0] <= rover.wheel_width_m <= FIT_WIDTH_M[1]):
        return flags | OUT_OF_FIT
    return flags


@njit(cache=True, nogil=True)
def _valid_inputs(depth_m, density_kg_m3, slope_rad):
    return (snow_column_valid(depth_m, density_kg_m3) and math.isfinite(slope_rad)
            and 0.0 <= slope_rad < 0.5 * math.pi)


@njit(cache=True, nogil=True)
def _column_density(depth_m, density_kg_m3):
    """The density the Wong law is given: snow-free ground (depth 0) has none (SWE / depth
    is NaN there), and any value gives it no deformable layer (z_w = 0), so use one."""
    return SNOW_FREE_DENSITY_KG_M3 if depth_m == 0.0 else density_kg_m3


@njit(cache=True, nogil=True)
def _invalid():
    nan = math.nan
    return RoverResult(REASON_INVALID, nan, nan, nan, nan, nan, nan, 0, 0, nan)


@njit(cache=True, nogil=True)
def required_pull(slope_rad, rover):
    """Whole-rover pull the wheels must deliver to climb ``slope_rad`` with the sled [N].

    m_s g (mu cos(slope) + sin(slope)) + W sin(slope): sled drag (coefficient mu of the
    rover file, assumed) and the grade of sled and rover.
    """
    return (rover.tow_weight_n * (rover.tow_resistance_coefficient * math.cos(slope_rad) + math.sin(slope_rad))
            + rover.weight_n * math.sin(slope_rad))


@njit(cache=True, nogil=True)
def wheel_at_slip(px, load_n, slip, rover, sinkage_guess_m=math.nan):
    """One wheel of the rover at one slip: (status, z_0 [m], pull without bulldozing [N],
    bulldozing R_b of Eq. 13 [N] or 0 when switched off, torque [N m]). A sinkage guess
    (0 < guess < radius) starts the entry-angle solve near its root: same answer, fewer
    evaluations of Eq. 10."""
    radius = rover.wheel_radius_m
    guess = math.acos(1.0 - sinkage_guess_m / radius) if 0.0 < sinkage_guess_m < radius else math.nan
    w = rigid_wheel(load_n, slip, radius, rover.wheel_width_m, px, False, guess)
    if w.status == WHEEL_BURIED or w.status == WHEEL_INVALID:
        return w.status, w.sinkage_m, math.nan, math.nan, math.nan
    rb = 0.0
    if rover.bulldozing:
        depth = bulldozing_depth(w.theta1_rad, w.thetam_rad, rover.wheel_radius_m)
        rb = bulldozing_resistance(rover.wheel_width_m, depth,
                                   px.cohesion_pa, px.phi_rad, px.unit_weight_n_m3)
    return w.status, w.sinkage_m, w.drawbar_pull_n, rb, w.torque_nm


@njit(cache=True, nogil=True)
def _net_pull(pull_n, bulldozing_n, slip, sinkage_m, rover):
    """Pull minus the share of the bulldozing that the grousers leave at this slip and sinkage
    (:func:`~snowmap.physics.wheel.extras.grouser_bulldozing_share`, the rover's rule)."""
    if bulldozing_n > 0.0:
        need = min_grouser_count(slip, rover.grouser_height_m, sinkage_m, rover.wheel_radius_m)
        return pull_n - grouser_bulldozing_share(rover.grousers, need, rover.grouser_rule) * bulldozing_n
    return pull_n


@njit(cache=True, nogil=True)
def _bulldozing_excess(bulldozing_n, slip, sinkage_m, rover):
    """What a table keeps of the bulldozing for the continuous grouser rule [N]: R_b times the
    unclipped share (:func:`~snowmap.physics.wheel.extras.grouser_bare_rim_excess`), smooth
    through the slip and sinkage where the share reaches 0; the remaining bulldozing is its
    positive part."""
    if bulldozing_n > 0.0:
        need = min_grouser_count(slip, rover.grouser_height_m, sinkage_m, rover.wheel_radius_m)
        return grouser_bare_rim_excess(rover.grousers, need) * bulldozing_n
    return 0.0


@njit(cache=True, nogil=True)
def _table_bulldozing(bulldozing_n, slip, sinkage_m, rover):
    """The table's bulldozing column from a wheel solve's R_b: R_b for the paper's switch,
    :func:`_bulldozing_excess` for the continuous rule."""
    if rover.grouser_rule == GROUSER_PAPER:
        return bulldozing_n
    return _bulldozing_excess(bulldozing_n, slip, sinkage_m, rover)


@njit(cache=True, nogil=True)
def _table_net(pull_n, bulldozing_n, slip, sinkage_m, rover):
    """Net pull from a table's interpolated columns: :func:`_net_pull` for the paper's switch,
    pull minus the positive part of the interpolated :func:`_bulldozing_excess` for the
    continuous rule."""
    if rover.grouser_rule == GROUSER_PAPER:
        return _net_pull(pull_n, bulldozing_n, slip, sinkage_m, rover)
    return pull_n - max(bulldozing_n, 0.0)


@njit(cache=True, nogil=True)
def _pull_at(px, load_n, slip, rover, sinkage_guess_m=math.nan):
    status, z0, p, rb, t = wheel_at_slip(px, load_n, slip, rover, sinkage_guess_m)
    return status, z0, _net_pull(p, rb, slip, z0, rover), t


@njit(cache=True, nogil=True)
def equilibrium_slip(depth_m, density_kg_m3, slope_rad, rover, snow):
    """Equilibrium (operating) slip of the rover's driven wheels on one pixel.

    Parameters
    ----------
    depth_m : float        snow depth h above a firm base [m]
    density_kg_m3 : float  snow density rho_0 [kg/m^3]
    slope_rad : float      slope climbed [rad]
    rover : RoverParams    the rover; its max_slip bounds the search
    snow : SnowParams      snow preset (pressure law replaced by the pixel's, docs/models.md note 17)

    Returns
    -------
    Equilibrium
        The smallest slip i* in [SKID_LIMIT, max_slip] at which the wheel's drawbar pull
        F_x(i*) (Eq. 11, with bulldozing per the rover's switches) equals the required pull
        over N (:func:`required_pull`), each wheel carrying W cos(slope) / N (Eq. 10).

    Notes
    -----
    F_x(i) rises with slip under Eq. 8 but peaks at a few per cent slip and then falls under
    Eq. 7 (peak–residual, well-bonded snow), and jumps up where the grousers start to
    suppress bulldozing (Eq. 15). So F_x is scanned on :func:`slip_nodes` and the first
    interval where it reaches the required pull is solved by a bracketing (Illinois
    regula falsi) search, to |F_x - required| <= 1e-10 W. If the interval holds a jump the
    search closes on the jump and the torque and sinkage are interpolated across it. A
    wheel buried at the node below a crossing takes i* at the node above it. If even
    SKID_LIMIT gives the pull, i* = SKID_LIMIT.
    """
    return equilibrium_on(pixel_snow(depth_m, density_kg_m3, rover.wheel_width_m, snow), slope_rad, rover)


@njit(cache=True, nogil=True)
def equilibrium_on(px, slope_rad, rover):
    """:func:`equilibrium_slip` on a snow record used as it is (its own pressure law)."""
    load = rover.weight_n * math.cos(slope_rad) / rover.wheels
    need = required_pull(slope_rad, rover) / rover.wheels
    nodes = slip_nodes(rover.max_slip)
    best = -math.inf
    best_k = -1
    prev_p = prev_z = prev_t = math.nan
    for k in range(nodes.size):
        status, z0, p, t = _pull_at(px, load, nodes[k], rover)
        if status == WHEEL_INVALID:
            return Equilibrium(-2, math.nan, math.nan, math.nan, math.nan, math.nan, 0)
        if math.isfinite(p) and p > best:
            best = p
            best_k = k
        if math.isfinite(p) and p >= need:
            bottomed = int(status == WHEEL_BOTTOMED)
            if k == 0 or not math.isfinite(prev_p):
                return Equilibrium(1, nodes[k], z0, p, t, _max_pull_from(best, px, load, nodes, k, rover), bottomed)
            return _refine(px, load, need, nodes[k - 1], nodes[k], prev_p, p, prev_z, z0, prev_t, t, status,
                           _max_pull_from(best, px, load, nodes, k, rover), rover, PULL_TOLERANCE)
        prev_p = p
        prev_z = z0
        prev_t = t
    if best_k < 0:
        return Equilibrium(-1, math.nan, rover.wheel_radius_m, math.nan, math.nan, math.nan, 0)
    status, z0, p, t = _pull_at(px, load, nodes[best_k], rover)
    return Equilibrium(0, nodes[best_k], z0, p, t, best, int(status == WHEEL_BOTTOMED))


@njit(cache=True, nogil=True)
def _max_pull_from(best, px, load_n, nodes, k, rover):
    """Largest pull over the nodes, given the largest up to node k."""
    for m in range(k + 1, nodes.size):
        p = _pull_at(px, load_n, nodes[m], rover)[2]
        if math.isfinite(p) and p > best:
            best = p
    return best


@njit(cache=True, nogil=True)
def _refine(px, load_n, need, a, b, fa, fb, za, zb, ta, tb, status_b, max_pull, rover, tolerance):
    """Illinois regula falsi for F_x(i) = need on [a, b], F_x(a) < need <= F_x(b), to a pull
    residual of ``tolerance`` times the wheel load."""
    wa = fa - need  # secant weights: the residuals, halved on the side that stays put
    wb = fb - need
    tol = tolerance * load_n
    side = 0
    for _ in range(200):
        if fb - need <= tol or b - a <= 1e-13:
            break
        s = b - wb * (b - a) / (wb - wa)
        if not a < s < b:
            s = 0.5 * (a + b)
        # The sinkage between the ends starts the entry-angle solve near its root (fewer
        # evaluations of Eq. 10, the same root to its 1e-10 load tolerance).
        status, z, f, t = _pull_at(px, load_n, s, rover, za + (s - a) / (b - a) * (zb - za))
        if f < need:
            a, fa, za, ta, wa = s, f, z, t, f - need
            if side == -1:
                wb *= 0.5
            side = -1
        else:
            b, fb, zb, tb, wb, status_b = s, f, z, t, f - need, status
            if side == 1:
                wa *= 0.5
            side = 1
    if fb - need <= tol:
        return Equilibrium(1, b, zb, fb, tb, max_pull, int(status_b == WHEEL_BOTTOMED))
    # A jump in F_x (the grouser rule, or static friction on the layer): the wheel sits on it.
    frac = (need - fa) / (fb - fa)
    return Equilibrium(1, b, za + frac * (zb - za), need, ta + frac * (tb - ta), max_pull,
                       int(status_b == WHEEL_BOTTOMED))


@njit(cache=True, nogil=True)
def _outcome(eq, slope_rad, flags, rover):
    """Whole-rover result from one wheel's equilibrium (shared by the direct and table paths)."""
    nan = math.nan
    if eq.found == -1:
        return RoverResult(REASON_BELLY, rover.wheel_radius_m, nan, nan, nan, nan, 0.0, flags, 0, nan)
    if eq.bottomed:
        flags |= OUT_BOTTOMED
    slip = eq.slip
    if rover.slip_sinkage and slip > SLIP_SINKAGE_VALID_TO:
        flags |= OUT_SLIP_SINKAGE
    pull = rover.wheels * eq.max_pull_n
    margin = pull - required_pull(slope_rad, rover)
    torque = eq.torque_nm
    if eq.found == 0:
        # No slip gives the pull: the wheels cannot pull the load. Only a static sinkage past
        # the clearance makes it the belly's fault (no operating slip excavates the rut).
        sinkage = eq.sinkage_m
        reason = REASON_BELLY if sinkage > rover.ground_clearance_m else REASON_TRACTION
        return RoverResult(reason, sinkage, pull, margin, torque, nan, 0.0, flags, 0, nan)
    sinkage = _belly_sinkage(eq.sinkage_m, slip, rover)
    if sinkage > rover.ground_clearance_m:
        reason = REASON_BELLY
    elif torque > rover.motor_torque_limit_nm:
        reason = REASON_TORQUE
    else:
        reason = REASON_GO
    if reason != REASON_GO:
        return RoverResult(reason, sinkage, pull, margin, torque, nan, 0.0, flags, 0, slip)
    wheel_travel_m = rover.wheel_radius_m * (1.0 - slip)  # ground travel per radian of wheel turn
    drive = max(torque, 0.0)  # a braking wheel draws no drive power
    speed = rover.max_speed_ms
    if drive > 0.0:
        speed = min(speed, rover.drive_efficiency * rover.drive_power_w * wheel_travel_m / (rover.wheels * drive))
    energy = rover.wheels * drive / wheel_travel_m * 1000.0 / rover.drive_efficiency / 3600.0
    return RoverResult(reason, sinkage, pull, margin, torque, energy, 3.6 * speed, flags, 0, slip)


@njit(cache=True, nogil=True)
def _with_bulldozing_flag(res, eq_without, slope_rad, rover):
    """``res`` with bulldozing_nogo set: NOGO, and GO by the equilibrium without Eq. 13."""
    flag = 0
    if res.reason != REASON_GO and eq_without.found != -2:
        flag = int(_outcome(eq_without, slope_rad, 0, rover).reason == REASON_GO)
    return RoverResult(res.reason, res.sinkage_m, res.drawbar_pull_n, res.tow_margin_n, res.torque_nm,
                       res.energy_wh_per_km, res.speed_kmh, res.out_of_range, flag, res.slip)


@njit(cache=True, nogil=True)
def without_bulldozing(rover):
    """The rover with the Eq. 13 bulldozing switched off (for :attr:`RoverResult.bulldozing_nogo`)."""
    return RoverParams(rover.weight_n, rover.wheels, rover.wheel_radius_m, rover.wheel_width_m, rover.grousers,
                       rover.grouser_height_m, rover.ground_clearance_m, rover.motor_torque_limit_nm,
                       rover.tow_weight_n, rover.tow_resistance_coefficient, rover.max_slip,
                       rover.drive_efficiency, rover.drive_power_w, rover.max_speed_ms, 0, rover.slip_sinkage,
                       rover.grouser_rule)


@njit(cache=True, nogil=True)
def rover_point(depth_m, density_kg_m3, slope_rad, rover, snow):
    """GO/NOGO, speed and energy of a snow rover on one pixel, by the full rigid-wheel solve.

    Parameters
    ----------
    depth_m : float        snow depth h above a firm base [m]
    density_kg_m3 : float  snow density rho_0 [kg/m^3]
    slope_rad : float      terrain slope magnitude [rad], 0 <= slope < pi/2
    rover : RoverParams    the rover (``snowmap.rovers.load_rover(...).params``)
    snow : SnowParams      snow preset; its shear law, c, phi, K, c_1, c_2, theta_2, gamma are
                           used, its pressure law is replaced by the pixel's (docs/models.md note 17)

    Returns
    -------
    RoverResult
        At the equilibrium slip of :func:`equilibrium_slip`; see the module conventions.
        Depth 0, or snow denser than its compacted state, leaves no deformable layer: the
        wheels run on the firm base with Coulomb friction tan(phi) (``balance.rigid_wheel``,
        flagged OUT_BOTTOMED).
    """
    if not _valid_inputs(depth_m, density_kg_m3, slope_rad):
        return _invalid()
    density_kg_m3 = _column_density(depth_m, density_kg_m3)
    eq = equilibrium_slip(depth_m, density_kg_m3, slope_rad, rover, snow)
    if eq.found == -2:
        return _invalid()
    res = _outcome(eq, slope_rad, _fit_flags(depth_m, density_kg_m3, rover, snow), rover)
    if res.reason == REASON_GO or not rover.bulldozing:
        return res
    return _with_bulldozing_flag(res, equilibrium_slip(depth_m, density_kg_m3, slope_rad, without_bulldozing(rover),
                                                       snow), slope_rad, rover)


@njit(cache=True, nogil=True)
def rover_point_on(slope_rad, rover, snow):
    """:func:`rover_point` on a snow preset with its own pressure–sinkage law (Bekker or
    Preston-Thomas, e.g. a snow fitted to a place), which no depth or density replaces.

    Parameters
    ----------
    slope_rad : float    terrain slope magnitude [rad], 0 <= slope < pi/2
    rover : RoverParams  the rover
    snow : SnowParams    the snow, used as it is

    Returns
    -------
    RoverResult  as :func:`rover_point`; out_of_range has no OUT_OF_FIT bit (no NRMM fit)
    """
    if not (math.isfinite(slope_rad) and 0.0 <= slope_rad < 0.5 * math.pi):
        return _invalid()
    eq = equilibrium_on(snow, slope_rad, rover)
    if eq.found == -2:
        return _invalid()
    res = _outcome(eq, slope_rad, 0, rover)
    if res.reason == REASON_GO or not rover.bulldozing:
        return res
    return _with_bulldozing_flag(res, equilibrium_on(snow, slope_rad, without_bulldozing(rover)), slope_rad, rover)


@njit(cache=True, nogil=True)
def _fill_table(a0, a1, zw, density, slope, slips, rover, snow, status, wheel, inv_capacity):
    for a in range(a0, a1):
        for b in range(density.size):
            px = _wong_snow(wong_pressure_scale(density[b]), zw[a], density[b], snow)
            for k in range(slips.size):
                inv_capacity[a, b, k] = _inverse_capacity(px, slips[k], rover)
            for c in range(slope.size):
                load = rover.weight_n * math.cos(slope[c]) / rover.wheels
                for k in range(slips.size):
                    st, z0, p, rb, t = wheel_at_slip(px, load, slips[k], rover)
                    # Continuous rule: R_b times the share before its clip at 0, smooth where
                    # the share reaches 0, so that the interpolation places that kink.
                    rb = _table_bulldozing(rb, slips[k], z0, rover)
                    status[a, b, c, k] = st
                    wheel[a, b, c, k, 0] = z0
                    wheel[a, b, c, k, 1] = p
                    wheel[a, b, c, k, 2] = rb
                    wheel[a, b, c, k, 3] = t


def build_rover_table(rover, snow, depth_max_m=4.0, n_zw=48, density_min_kg_m3=50.0,
                      density_max_kg_m3=600.0, n_density=48, slope_max_deg=45.0, n_slope=10, threads=None):
    """Precompute the wheel solutions :func:`rover_point_table` interpolates.

    Parameters
    ----------
    rover : RoverParams, snow : SnowParams
    depth_max_m : float         the z_w axis ends at the z_w of depth_max_m of density_min_kg_m3
                                snow [m]; pixels with a larger z_w take the direct solve
    n_zw : int                  z_w nodes, uniform in asinh(z_w / ZW_SCALE_M)
    density_min_kg_m3, density_max_kg_m3 : float  tabulated density range [kg/m^3]
    n_density : int             density nodes, uniform in density^-DENSITY_AXIS_POWER
    slope_max_deg : float       steepest tabulated slope [degrees]
    n_slope : int               slope nodes, uniform in cos(slope) on [0, slope_max_deg]
    threads : int or None       build threads (default: all CPUs)

    Returns
    -------
    RoverTable
        For :func:`rover_point_table`, with one wheel solve per (z_w, density, slope, slip
        node); the defaults make 23,040 x 29 for max_slip = 0.9. Building it takes tens of
        seconds; ``snowmap.families.rover.rover_table`` keeps built tables on disk (this
        module does no I/O).
    """
    zw_max = wong_max_sinkage(depth_max_m, density_min_kg_m3, rover.wheel_width_m)
    zw = ZW_SCALE_M * np.sinh(np.linspace(0.0, math.asinh(zw_max / ZW_SCALE_M), n_zw))
    # Uniform in density^-1/2 (DENSITY_AXIS_POWER).
    density = np.linspace(density_min_kg_m3 ** -DENSITY_AXIS_POWER, density_max_kg_m3 ** -DENSITY_AXIS_POWER,
                          n_density) ** (-1.0 / DENSITY_AXIS_POWER)
    # Uniform in the wheel load, which goes as cos(slope).
    slope = np.arccos(np.linspace(1.0, math.cos(math.radians(slope_max_deg)), n_slope))
    slips = slip_nodes(rover.max_slip)
    shape = (n_zw, n_density, n_slope, slips.size)
    status = np.empty(shape, np.int8)
    wheel = np.empty(shape + (4,))
    inv_capacity = np.empty((n_zw, n_density, slips.size))
    threads = threads or os.cpu_count() or 1
    edges = np.linspace(0, n_zw, min(threads * 4, n_zw) + 1).astype(int)
    with ThreadPoolExecutor(threads) as pool:  # _fill_table is nogil
        jobs = [pool.submit(_fill_table, int(a0), int(a1), zw, density, slope, slips, rover, snow,
                            status, wheel, inv_capacity)
                for a0, a1 in zip(edges[:-1], edges[1:])]
        for job in jobs:
            job.result()
    buried = ((status == WHEEL_BURIED) | (status == WHEEL_INVALID)).any(axis=3).astype(np.int8)
    switch = np.array([_grouser_switch_sinkage(i, rover) for i in slips])
    return RoverTable(float(zw_max), float(density_min_kg_m3), float(density_max_kg_m3),
                      float(np.radians(slope_max_deg)), slips, status, buried, wheel, inv_capacity, switch,
                      rover, snow)


@njit(cache=True, nogil=True)
def _inverse_capacity(px, slip, rover):
    """1 / the largest load the snow carries at this slip [1/N]: the Eq. 10 load at theta_1 =
    90 deg (sinkage = radius), where ``balance.solve_entry_angle`` calls a heavier wheel
    buried; 0 where the dense layer is above that depth (the wheel bottoms, never buries)."""
    radius = rover.wheel_radius_m
    if dense_layer_depth(px) < radius:
        return 0.0
    return 1.0 / wheel_forces(0.5 * math.pi, slip, radius, rover.wheel_width_m, px)[0]


@njit(cache=True, nogil=True)
def _grouser_switch_sinkage(slip, rover):
    """Sinkage [m] above which the grouser rule (Eq. 15, :func:`_net_pull`) subtracts the
    bulldozing at this slip: the rover's grouser count is then no longer above the minimum,
    which rises with sinkage. Bisection to 1e-12 m; inf if the grousers suffice down to the axle,
    and for the continuous grouser rule, whose pull has no jump there."""
    lo = 0.0
    hi = rover.wheel_radius_m
    if rover.grouser_rule == GROUSER_PAPER and not rover.grousers > min_grouser_count(
            slip, rover.grouser_height_m, hi, rover.wheel_radius_m):
        while hi - lo > 1e-12:
            mid = 0.5 * (lo + hi)
            if rover.grousers > min_grouser_count(slip, rover.grouser_height_m, mid, rover.wheel_radius_m):
                lo = mid
            else:
                hi = mid
        return hi
    return math.inf


@njit(cache=True, nogil=True)
def _buried_at(depth_m, density_kg_m3, load_n, slip, inv_capacity_estimate, rover, snow):
    """Whether the wheel is buried at this slip: from the interpolated 1 / capacity, or, within
    CAPACITY_MARGIN of the load, from the exact capacity."""
    x = load_n * inv_capacity_estimate
    if abs(x - 1.0) > CAPACITY_MARGIN:
        return x > 1.0
    px = pixel_snow(depth_m, density_kg_m3, rover.wheel_width_m, snow)
    return load_n * _inverse_capacity(px, slip, rover) > 1.0


# Rows of the per-pixel node array of rover_point_table.
_ROW_BURIED = 0     # weight of the buried corners
_ROW_N_BURIED = 1   # number of buried corners
_ROW_Z = 2          # weighted z_0, pull without bulldozing, bulldozing, torque of the others
_ROW_PULL = 3
_ROW_DOZING = 4
_ROW_TORQUE = 5
_ROW_NET = 6        # the node's net pull, z_0, torque (NaN pull: buried)
_ROW_NET_Z = 7
_ROW_NET_T = 8
_ROW_UPPER = 9      # for a node to solve exactly, a bound of its pull; else -inf
_ROW_BOTTOMED = 10  # 1 when on the dense layer
_ROW_EXACT = 11     # 1 once the node is solved exactly for this pixel (_solve_node)
_ROWS = 12


@njit(cache=True, nogil=True)
def _belly_sinkage(sinkage_m, slip, rover):
    """Sinkage checked against the ground clearance: Eq. 14 when the rover switches it on.

    Eq. 14 is the excavation of a slipping wheel; a skidding one (i < 0) excavates nothing.
    """
    if rover.slip_sinkage:
        return slip_sinkage(sinkage_m, max(slip, 0.0), SLIP_SINKAGE_COEFFICIENT)
    return sinkage_m


@njit(cache=True, nogil=True)
def _node_equilibrium(slips, node, need, radius_m, kinked):
    """:func:`equilibrium_slip` on the pull–slip curve of rover_point_table's node rows (NaN
    pull: buried), linear between the slip nodes; and the node where the pull first reaches
    ``need`` (-1: none). Rows, not row views: a view costs a reference-count pair.

    ``kinked`` (:func:`_kinked`): the net pull is pull minus the positive part of the
    bulldozing row, with both rows linear between the nodes, so where that row changes sign
    between the two nodes around the crossing the curve has a kink there
    (:func:`_kinked_fraction`)."""
    top = -math.inf
    top_m = -1
    cross = -1
    for m in range(slips.size):
        net = node[_ROW_NET, m]
        if math.isfinite(net):
            if net > top:
                top = net
                top_m = m
            if cross < 0 and net >= need:
                cross = m
    if cross == 0 or (cross > 0 and not math.isfinite(node[_ROW_NET, cross - 1])):
        return Equilibrium(1, slips[cross], node[_ROW_NET_Z, cross], node[_ROW_NET, cross], node[_ROW_NET_T, cross],
                           top, int(node[_ROW_BOTTOMED, cross])), cross
    if cross > 0:
        a = cross - 1
        frac = (need - node[_ROW_NET, a]) / (node[_ROW_NET, cross] - node[_ROW_NET, a])
        if kinked:
            frac = _kinked_fraction(node, a, cross, need, frac)
        return Equilibrium(1, slips[a] + frac * (slips[cross] - slips[a]),
                           node[_ROW_NET_Z, a] + frac * (node[_ROW_NET_Z, cross] - node[_ROW_NET_Z, a]), need,
                           node[_ROW_NET_T, a] + frac * (node[_ROW_NET_T, cross] - node[_ROW_NET_T, a]), top,
                           int(node[_ROW_BOTTOMED, cross])), cross
    if top_m < 0:
        return Equilibrium(-1, math.nan, radius_m, math.nan, math.nan, math.nan, 0), -1
    return Equilibrium(0, slips[top_m], node[_ROW_NET_Z, top_m], node[_ROW_NET, top_m], node[_ROW_NET_T, top_m], top,
                       int(node[_ROW_BOTTOMED, top_m])), -1


@njit(cache=True, nogil=True)
def _kinked(rover):
    """Whether the table's net pull has the continuous grouser rule's kink (bulldozing on)."""
    return rover.bulldozing != 0 and rover.grouser_rule != GROUSER_PAPER


@njit(cache=True, nogil=True)
def _kinked_fraction(node, a, b, need, frac):
    """Where between slip nodes a and b = a + 1 the net pull reaches ``need``, as a fraction of
    the interval, when the bulldozing row (R_b times the unclipped grouser share) changes sign
    there: the net pull is linear on either side of that zero, not across it (``frac``, the
    linear answer, otherwise)."""
    da = node[_ROW_DOZING, a]
    db = node[_ROW_DOZING, b]
    if (da > 0.0) == (db > 0.0):
        return frac
    t0 = da / (da - db)
    kink = node[_ROW_PULL, a] + t0 * (node[_ROW_PULL, b] - node[_ROW_PULL, a])  # no bulldozing left there
    na = node[_ROW_NET, a]
    if kink >= need:
        return t0 * (need - na) / (kink - na)
    return t0 + (1.0 - t0) * (need - kink) / (node[_ROW_NET, b] - kink)


@njit(cache=True, nogil=True)
def _pull_near_threshold(eq, load_n, need):
    """Whether the largest interpolated pull is within PULL_MARGIN of the required pull."""
    return eq.found != -1 and abs(eq.max_pull_n - need) < PULL_MARGIN * load_n


@njit(cache=True, nogil=True)
def _top_straddles_layer(status, wheel, i, j, k, slips, node):
    """Whether the corners of cell (i, j, k) disagree, at the largest-pull node, on the wheel's
    state (resting on the dense layer, or buried): the pull has a kink or a jump there
    (Coulomb friction on the layer starts; buried corners are left out of the sum), which the
    interpolation rounds off by up to a few per cent of the pull. So does the continuous
    grouser share where it reaches 0 (some corners with remaining bulldozing, some without:
    the interpolated share through its zero is still off by ~1 % of a small pull in deep soft
    snow, where R_b is kN); both checked at the largest-pull node and the node below it."""
    top = _top_node(slips, node)
    if top < 0:
        return False
    return _node_straddles(status, wheel, i, j, k, top) or (top > 0 and _node_straddles(status, wheel, i, j, k,
                                                                                          top - 1))


@njit(cache=True, nogil=True)
def _top_node(slips, node):
    """The slip node of the largest finite net pull of rover_point_table's curve (-1: none)."""
    top = -1
    for m in range(slips.size):
        if math.isfinite(node[_ROW_NET, m]) and (top < 0 or node[_ROW_NET, m] > node[_ROW_NET, top]):
            top = m
    return top


@njit(cache=True, nogil=True)
def _node_straddles(status, wheel, i, j, k, m):
    """Whether the 8 corners of cell (i, j, k) disagree at slip node m on the wheel's status
    or on the sign of the bulldozing column (:func:`_top_straddles_layer`)."""
    first = status[i, j, k, m]
    dozed = wheel[i, j, k, m, 2] > 0.0
    for c in range(1, 8):
        a, b, d = i + (c >> 2), j + ((c >> 1) & 1), k + (c & 1)
        if status[a, b, d, m] != first or (wheel[a, b, d, m, 2] > 0.0) != dozed:
            return True
    return False


@njit(cache=True, nogil=True)
def _exact_crossing(depth_m, density_kg_m3, load_n, need, slips, rover, snow, node, eq):
    """i* of rover_point_table's curve solved exactly, as :func:`equilibrium_on` finds it: from
    the interpolated crossing, exact wheel solves walk to the slip node where the exact pull
    first reaches the required pull (up while it falls short, down while the node below
    reaches it too), then :func:`_refine` between that node and the one below; i* is the node
    itself where the node below is buried or there is none. found = -2 when the walk runs off
    the slip nodes (the caller then takes the direct solve)."""
    cross = -1
    for m in range(slips.size):
        if math.isfinite(node[_ROW_NET, m]) and node[_ROW_NET, m] >= need:
            cross = m
            break
    if cross < 0:
        return Equilibrium(-2, math.nan, math.nan, math.nan, math.nan, math.nan, 0)
    px = pixel_snow(depth_m, density_kg_m3, rover.wheel_width_m, snow)
    _solve_node_once(px, load_n, slips, cross, rover, node)
    while not node[_ROW_NET, cross] >= need:  # short of the pull, or buried (NaN)
        cross += 1
        if cross == slips.size:
            return Equilibrium(-2, math.nan, math.nan, math.nan, math.nan, math.nan, 0)
        _solve_node_once(px, load_n, slips, cross, rover, node)
    while cross > 0:
        _solve_node_once(px, load_n, slips, cross - 1, rover, node)
        if not node[_ROW_NET, cross - 1] >= need:
            break
        cross -= 1
    fb = node[_ROW_NET, cross]
    bottomed = int(node[_ROW_BOTTOMED, cross] > 0.5)
    if cross == 0 or not math.isfinite(node[_ROW_NET, cross - 1]):
        return Equilibrium(1, slips[cross], node[_ROW_NET_Z, cross], fb, node[_ROW_NET_T, cross],
                           max(eq.max_pull_n, fb), bottomed)
    a = cross - 1
    return _refine(px, load_n, need, slips[a], slips[cross], node[_ROW_NET, a], fb, node[_ROW_NET_Z, a],
                   node[_ROW_NET_Z, cross], node[_ROW_NET_T, a], node[_ROW_NET_T, cross],
                   WHEEL_BOTTOMED if bottomed else 0, max(eq.max_pull_n, fb), rover, CROSSING_TOLERANCE)


@njit(cache=True, nogil=True)
def _exact_top(depth_m, density_kg_m3, load_n, need, slips, status, wheel, i, j, k, rover, snow, node):
    """The equilibrium of rover_point_table's curve after solving its largest-pull node exactly
    (warm-started at its interpolated sinkage; again if another node's interpolated pull is
    then the largest), and the one below where it may matter: one or two wheel solves instead
    of a whole direct solve decide whether the largest pull reaches the required pull. The
    node below is solved when its cell corners straddle
    (:func:`_node_straddles`) or when its interpolated pull is within TOP_BELOW_MARGIN of the
    exact top or of the required pull (it could be the true largest pull, a kink between the
    two, or hold the crossing)."""
    top = _top_node(slips, node)
    if top >= 0:
        px = pixel_snow(depth_m, density_kg_m3, rover.wheel_width_m, snow)
        while node[_ROW_EXACT, top] == 0.0:  # until the largest pull is an exact one
            _solve_node(px, load_n, slips, top, rover, node)
            top = max(_top_node(slips, node), 0)
        below = top - 1
        if below >= 0 and math.isfinite(node[_ROW_NET, below]) and (
                _node_straddles(status, wheel, i, j, k, below)
                or node[_ROW_NET, below] + TOP_BELOW_MARGIN * load_n >= min(node[_ROW_NET, top], need)):
            _solve_node_once(px, load_n, slips, below, rover, node)
    return _node_equilibrium(slips, node, need, rover.wheel_radius_m, _kinked(rover))[0]


@njit(cache=True, nogil=True)
def _state_near_threshold(eq, rover, snow):
    """At i*, the sinkage near the clearance or the torque near the motor limit (by the
    margin of the snow's shear law, TORQUE_MARGIN_NM)."""
    margin = TORQUE_MARGIN_PEAK_RESIDUAL_NM if snow.shear_model == SHEAR_PEAK_RESIDUAL else TORQUE_MARGIN_NM
    return eq.found == 1 and (
        abs(_belly_sinkage(eq.sinkage_m, eq.slip, rover) - rover.ground_clearance_m)
        < (BELLY_MARGIN_M if rover.slip_sinkage else SINKAGE_MARGIN_M)
        or abs(eq.torque_nm - rover.motor_torque_limit_nm) < margin)


@njit(cache=True, nogil=True)
def _solve_node(px, load_n, slips, m, rover, node):
    """Replace slip node m of rover_point_table's curve by the exact wheel solve."""
    status, z0, p, rb, torque = wheel_at_slip(px, load_n, slips[m], rover, node[_ROW_NET_Z, m])
    node[_ROW_NET, m] = _net_pull(p, rb, slips[m], z0, rover)  # NaN when buried
    node[_ROW_PULL, m] = p
    node[_ROW_DOZING, m] = _table_bulldozing(rb, slips[m], z0, rover)
    node[_ROW_NET_Z, m] = z0
    node[_ROW_NET_T, m] = torque
    node[_ROW_BOTTOMED, m] = 1.0 if status == WHEEL_BOTTOMED else 0.0
    node[_ROW_UPPER, m] = -math.inf
    node[_ROW_EXACT, m] = 1.0


@njit(cache=True, nogil=True)
def _solve_node_once(px, load_n, slips, m, rover, node):
    """:func:`_solve_node` unless this pixel has solved node m already (_settle_unsure, _exact_top)."""
    if node[_ROW_EXACT, m] == 0.0:
        _solve_node(px, load_n, slips, m, rover, node)


@njit(cache=True, nogil=True)
def rover_table_work(table):
    """Scratch rows for :func:`rover_point_table` (``work``): a map allocates them once."""
    return np.empty((_ROWS, table.slip.size))


@njit(cache=True, nogil=True)
def rover_point_table(depth_m, density_kg_m3, slope_rad, table, work=None):
    """:func:`rover_point` with the pull–slip curve interpolated in a :func:`build_rover_table` table.

    Parameters
    ----------
    depth_m, density_kg_m3, slope_rad : float  as for :func:`rover_point`
    table : RoverTable
    work : array or None        :func:`rover_table_work` scratch rows, reused by a map's
                                pixels (None: allocated per call)

    Returns
    -------
    RoverResult
        At each slip node the sinkage, pull without bulldozing, bulldozing and torque are
        trilinear in (asinh(z_w / ZW_SCALE_M), density^-1/2, 1 - cos slope); the paper's grouser
        switch (Eq. 15) is applied to the interpolated sinkage, while the continuous rule's
        remaining bulldozing is tabulated as it is. i* is where the net pull reaches the
        required pull, linear between the two slip nodes around it; drawbar pull is the
        largest net pull over the nodes. Reason, speed and energy follow as in
        :func:`rover_point`. Pixels outside the table take the direct solve.

    Notes
    -----
    The pull–slip curve jumps where the wheel is buried and where the grousers start to
    count (Eq. 15); the interpolation cannot place such a jump inside a cell. The capacity
    (the load the snow carries at 90 deg entry angle) rises with density and falls with z_w,
    and the load falls with slope, so a cell whose 8 corners are all buried at a node (or
    none) holds no other pixel. Where they disagree, the pixel's burial is decided by the
    interpolated capacity (exactly near the load), and an unburied node by the exact wheel
    solve (:func:`wheel_at_slip` started from the interpolated sinkage). So is a node whose
    interpolated sinkage is within SINKAGE_MARGIN_M of the grouser switch
    (:func:`_grouser_switch_sinkage`). Either only when an upper bound of its pull (the
    pull, without the bulldozing unless it stays on across the sinkage margin, plus a
    margin) reaches the required pull or the largest sure pull; on figure 4's scene about
    1 % of the pixels take one or two such solves. Where the GO/NOGO reason is within the
    margins of changing, the nodes that decide it are solved exactly: the largest-pull node
    and, where it may matter, the one below (:func:`_exact_top`), or the two around i* and
    the refine between them (:func:`_exact_crossing`, :func:`_state_near_threshold`).

    Call it from a ``nogil`` njit loop and run blocks on threads: numba's ``prange`` cannot
    pass this NamedTuple (nested records) into its parallel loop body.
    """
    node = rover_table_work(table) if work is None else work
    return rover_point_tabulated(depth_m, density_kg_m3, slope_rad, table.zw_max_m, table.density_min_kg_m3,
                                 table.density_max_kg_m3, table.slope_max_rad, table.slip, table.status,
                                 table.buried, table.wheel, table.inv_capacity, table.switch_sinkage,
                                 table.rover, table.snow, node)


# The table's arrays come one by one, so that a map's kernel unpacks its table once. The
# loops are in leaf functions that make no array views and call nothing that may raise while
# an array is live: numba then prunes the atomic reference-count pair that each array
# argument takes (those pairs, and the views, were ~23 % of a pixel's time).
@njit(cache=True, nogil=True)
def rover_point_tabulated(depth_m, density_kg_m3, slope_rad, zw_max_m, density_min_kg_m3,
                          density_max_kg_m3, slope_max_rad, slips, status, buried, wheel, inv_capacity,
                          switch_sinkage, rover, snow, node):
    """:func:`rover_point_table` on the fields of its table, one by one.

    Parameters
    ----------
    depth_m, density_kg_m3, slope_rad : float  as for :func:`rover_point`
    zw_max_m, density_min_kg_m3, density_max_kg_m3, slope_max_rad, slips, status, buried,
    wheel, inv_capacity, switch_sinkage, rover, snow
        The fields of the :class:`RoverTable` (``slips`` is its ``slip``).
    node : array                :func:`rover_table_work` scratch rows

    Returns
    -------
    RoverResult
    """
    if not _valid_inputs(depth_m, density_kg_m3, slope_rad):
        return _invalid()
    density_kg_m3 = _column_density(depth_m, density_kg_m3)
    zw = wong_max_sinkage(depth_m, density_kg_m3, rover.wheel_width_m)
    nd, nr, ns, _ = status.shape
    u = math.asinh(zw / ZW_SCALE_M) / math.asinh(zw_max_m / ZW_SCALE_M) * (nd - 1)
    inv_min = density_min_kg_m3 ** -DENSITY_AXIS_POWER
    v = ((inv_min - density_kg_m3 ** -DENSITY_AXIS_POWER) / (inv_min - density_max_kg_m3 ** -DENSITY_AXIS_POWER)
         * (nr - 1))
    w = (1.0 - math.cos(slope_rad)) / (1.0 - math.cos(slope_max_rad)) * (ns - 1)
    if not (u <= nd - 1 and 0.0 <= v <= nr - 1 and w <= ns - 1):
        return rover_point(depth_m, density_kg_m3, slope_rad, rover, snow)
    i = min(int(u), nd - 2)
    j = min(int(v), nr - 2)
    k = min(int(w), ns - 2)
    fu = u - i
    fv = v - j
    fw = w - k
    weights = _corner_weights(fu, fv, fw)
    load = rover.weight_n * math.cos(slope_rad) / rover.wheels
    need = required_pull(slope_rad, rover) / rover.wheels
    if not _some_corner_buried(buried, i, j, k):
        best_sure, unsure = _unburied_curve(status, wheel, slips, switch_sinkage, i, j, k, weights, load, rover,
                                            node)
    else:
        if not _accumulate_corners(status, buried, wheel, i, j, k, weights, node):
            return _invalid()
        best_sure, unsure = _node_curve(depth_m, density_kg_m3, load, slips, status, inv_capacity, switch_sinkage,
                                        i, j, k, fu, fv, rover, snow, node)
    if not unsure:
        eq = _node_equilibrium(slips, node, need, rover.wheel_radius_m, _kinked(rover))[0]
    else:
        eq = _settle_unsure(depth_m, density_kg_m3, load, need, best_sure, slips, rover, snow, node)
    if (_pull_near_threshold(eq, load, need) or (i < THIN_SNOW_CELLS and u > 0.0)
            or _top_straddles_layer(status, wheel, i, j, k, slips, node)):
        # Decided by the exact largest pull: worth one wheel solve, not a whole direct solve
        # (on a scene near its critical slope a few % of the pixels are this close).
        eq = _exact_top(depth_m, density_kg_m3, load, need, slips, status, wheel, i, j, k, rover, snow, node)
    if _state_near_threshold(eq, rover, snow):
        # Torque or sinkage near its limit at i*: solve i* exactly between the slip nodes
        # around it, as the direct solve does (a few wheel solves, not the whole curve).
        eq = _exact_crossing(depth_m, density_kg_m3, load, need, slips, rover, snow, node, eq)
        if eq.found == -2:
            return rover_point(depth_m, density_kg_m3, slope_rad, rover, snow)
    res = _outcome(eq, slope_rad, _fit_flags(depth_m, density_kg_m3, rover, snow), rover)
    if res.reason == REASON_GO or not rover.bulldozing:
        return res
    top = -math.inf
    for m in range(slips.size):  # the same curve without bulldozing: the pull rows
        if math.isfinite(node[_ROW_NET, m]):
            node[_ROW_NET, m] = node[_ROW_PULL, m]
            top = max(top, node[_ROW_PULL, m])
    if top < need:  # no slip pulls the load even so: NOGO either way (most NOGO pixels)
        return res
    return _with_bulldozing_flag(res, _node_equilibrium(slips, node, need, rover.wheel_radius_m, False)[0], slope_rad,
                                 rover)


@njit(cache=True, nogil=True)
def _corner_weights(fu, fv, fw):
    """Trilinear weights of the 8 corners of a cell at fractions fu, fv, fw, corner
    c = (di, dj, dk) = (c >> 2, (c >> 1) & 1, c & 1)."""
    return ((1.0 - fu) * (1.0 - fv) * (1.0 - fw), (1.0 - fu) * (1.0 - fv) * fw,
            (1.0 - fu) * fv * (1.0 - fw), (1.0 - fu) * fv * fw,
            fu * (1.0 - fv) * (1.0 - fw), fu * (1.0 - fv) * fw,
            fu * fv * (1.0 - fw), fu * fv * fw)


@njit(cache=True, nogil=True)
def _some_corner_buried(buried, i, j, k):
    """Whether some corner of cell (i, j, k) is buried (or invalid) at some slip node."""
    for c in range(8):
        if buried[i + (c >> 2), j + ((c >> 1) & 1), k + (c & 1)]:
            return True
    return False


@njit(cache=True, nogil=True)
def _corner_sum(wheel, i, j, k, m, q, weights):
    """Quantity q of slip node m, trilinear over the 8 corners of cell (i, j, k), summed in
    corner order from 0 (as :func:`_accumulate_corners` does)."""
    total = 0.0
    for c in range(8):
        total += weights[c] * wheel[i + (c >> 2), j + ((c >> 1) & 1), k + (c & 1), m, q]
    return total


@njit(cache=True, nogil=True)
def _unburied_curve(status, wheel, slips, switch_sinkage, i, j, k, weights, load_n, rover, node):
    """:func:`_accumulate_corners` then :func:`_node_curve` for a cell with no buried corner,
    the common case, with the corner sums in registers. Every corner counts, so the known
    weight is exactly 1 and the division by it is left out (x / 1.0 == x)."""
    for m in range(slips.size):  # the corner sums first
        node[_ROW_NET_Z, m] = _corner_sum(wheel, i, j, k, m, 0, weights)
        node[_ROW_PULL, m] = _corner_sum(wheel, i, j, k, m, 1, weights)
        node[_ROW_DOZING, m] = _corner_sum(wheel, i, j, k, m, 2, weights)
        node[_ROW_NET_T, m] = _corner_sum(wheel, i, j, k, m, 3, weights)
    # Then the net pulls alone, a short loop with nothing carried from node to node, so that
    # the nodes' Eq. 15 divisions and square roots overlap (they were most of a pixel's time).
    for m in range(slips.size):
        node[_ROW_NET, m] = _table_net(node[_ROW_PULL, m], node[_ROW_DOZING, m], slips[m], node[_ROW_NET_Z, m], rover)
    best_sure = -math.inf
    unsure = False
    for m in range(slips.size):
        node[_ROW_BOTTOMED, m] = 1.0 if status[i, j, k, m] == WHEEL_BOTTOMED else 0.0
        node[_ROW_UPPER, m] = -math.inf
        node[_ROW_EXACT, m] = 0.0
        if node[_ROW_DOZING, m] > 0.0 and abs(node[_ROW_NET_Z, m] - switch_sinkage[m]) < SINKAGE_MARGIN_M:
            node[_ROW_UPPER, m] = node[_ROW_PULL, m] + PULL_MARGIN * load_n
            unsure = True
        elif node[_ROW_NET, m] > best_sure:
            best_sure = node[_ROW_NET, m]
    return best_sure, unsure


@njit(cache=True, nogil=True)
def _accumulate_corners(status, buried, wheel, i, j, k, weights, node):
    """Sum the 8 corners of cell (i, j, k), with :func:`_corner_weights` ``weights``, into the
    accumulator rows of ``node``, node by node (slip is the contiguous axis); buried corners
    are left out, their weight and number summed. False if a corner is invalid."""
    ni = node.shape[1]
    for row in range(_ROW_NET):  # scratch rows reused from pixel to pixel
        for m in range(ni):
            node[row, m] = 0.0
    for corner in range(8):
        wt = weights[corner]
        a, b, c = i + (corner >> 2), j + ((corner >> 1) & 1), k + (corner & 1)
        if not buried[a, b, c]:  # no status to check
            for m in range(ni):
                node[_ROW_Z, m] += wt * wheel[a, b, c, m, 0]
                node[_ROW_PULL, m] += wt * wheel[a, b, c, m, 1]
                node[_ROW_DOZING, m] += wt * wheel[a, b, c, m, 2]
                node[_ROW_TORQUE, m] += wt * wheel[a, b, c, m, 3]
            continue
        for m in range(ni):
            st = status[a, b, c, m]
            if st == WHEEL_INVALID:
                return False
            if st == WHEEL_BURIED:
                node[_ROW_BURIED, m] += wt
                node[_ROW_N_BURIED, m] += 1.0
                continue
            node[_ROW_Z, m] += wt * wheel[a, b, c, m, 0]
            node[_ROW_PULL, m] += wt * wheel[a, b, c, m, 1]
            node[_ROW_DOZING, m] += wt * wheel[a, b, c, m, 2]
            node[_ROW_TORQUE, m] += wt * wheel[a, b, c, m, 3]
    return True


@njit(cache=True, nogil=True)
def _node_curve(depth_m, density_kg_m3, load_n, slips, status, inv_capacity, switch_sinkage, i, j, k, fu, fv,
                rover, snow, node):
    """Fill the node rows (net pull, z_0, torque, bound, bottomed) of rover_point_table's
    pull–slip curve from the accumulated corners; return the largest sure net pull and
    whether some node is unsure (to solve exactly if its bound matters)."""
    best_sure = -math.inf
    unsure = False
    for m in range(slips.size):
        node[_ROW_UPPER, m] = -math.inf
        node[_ROW_EXACT, m] = 0.0
        node[_ROW_BOTTOMED, m] = 1.0 if status[i, j, k, m] == WHEEL_BOTTOMED else 0.0
        n_buried = node[_ROW_N_BURIED, m]
        if n_buried > 0.0 and (n_buried == 8.0 or _buried_at(depth_m, density_kg_m3, load_n, slips[m], _bilinear(
                inv_capacity, i, j, m, fu, fv), rover, snow)):
            node[_ROW_NET, m] = node[_ROW_NET_T, m] = math.nan
            node[_ROW_NET_Z, m] = rover.wheel_radius_m
            continue
        known = 1.0 - node[_ROW_BURIED, m]
        if known <= 0.0:  # unburied, but only corners without weight say so
            node[_ROW_NET, m] = node[_ROW_NET_T, m] = node[_ROW_NET_Z, m] = math.nan
            node[_ROW_UPPER, m] = math.inf
            unsure = True
            continue
        z = node[_ROW_Z, m] / known
        p = node[_ROW_PULL, m] / known
        rb = node[_ROW_DOZING, m] / known
        node[_ROW_NET_Z, m] = z
        node[_ROW_NET_T, m] = node[_ROW_TORQUE, m] / known
        node[_ROW_PULL, m] = p  # for the evaluation without bulldozing
        node[_ROW_DOZING, m] = rb  # for the grouser kink between slip nodes
        net = _table_net(p, rb, slips[m], z, rover)
        node[_ROW_NET, m] = net
        if n_buried > 0.0:
            # Bulldozing that stays on across the sinkage margin stays in the bound.
            node[_ROW_UPPER, m] = (_table_net(p, rb, slips[m], z - BURIED_SINKAGE_MARGIN_M, rover)
                                   + BURIED_PULL_MARGIN * load_n)
            unsure = True
        elif rb > 0.0 and abs(z - switch_sinkage[m]) < SINKAGE_MARGIN_M:
            node[_ROW_UPPER, m] = p + PULL_MARGIN * load_n
            unsure = True
        elif net > best_sure:
            best_sure = net
    return best_sure, unsure


@njit(cache=True, nogil=True)
def _settle_unsure(depth_m, density_kg_m3, load_n, need, best_sure, slips, rover, snow, node):
    """The equilibrium of rover_point_table's curve with its unsure nodes solved exactly where
    they matter: those that could reach the required pull or the largest pull, from the
    highest bound down until the bound falls below both, and the node below the crossing."""
    px = pixel_snow(depth_m, density_kg_m3, rover.wheel_width_m, snow)
    upper = node[_ROW_UPPER]
    best = best_sure
    while True:
        m = np.argmax(upper)
        if upper[m] == -math.inf or upper[m] < min(best, need):
            break
        _solve_node(px, load_n, slips, m, rover, node)
        if node[_ROW_NET, m] > best:
            best = node[_ROW_NET, m]
    while True:
        eq, cross = _node_equilibrium(slips, node, need, rover.wheel_radius_m, _kinked(rover))
        if not (cross > 0 and upper[cross - 1] > -math.inf):
            break
        _solve_node(px, load_n, slips, cross - 1, rover, node)  # the node below the crossing sets i*
    return eq


@njit(cache=True, nogil=True)
def _bilinear(grid, i, j, m, fu, fv):
    """grid[., ., m] bilinear between nodes i, i + 1 and j, j + 1 at fractions fu, fv."""
    return ((1.0 - fu) * ((1.0 - fv) * grid[i, j, m] + fv * grid[i, j + 1, m])
            + fu * ((1.0 - fv) * grid[i + 1, j, m] + fv * grid[i + 1, j + 1, m]))
