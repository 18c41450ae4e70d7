"""Speed a vehicle can hold against a resistance: the power limit and the top speed.

Steady motion needs the tractive power eta P to cover R v, so v = eta P / R, capped at
the top speed. This is the standard power-limited speed of vehicle dynamics (e.g. Wong,
"Theory of Ground Vehicles", Ch. 3), used here as the speed part of the NRMM snow module;
whether the vehicle can move at all (NOGO) is decided in :mod:`snowmap.physics.nrmm.model`.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True, error_model='numpy')
def speed_power_limited(power_w, efficiency, resistance_n, max_speed_ms):
    """Steady speed limited by engine power and by the vehicle's top speed.

    Parameters
    ----------
    power_w : float
        Net engine power P [W].
    efficiency : float
        Driveline efficiency eta [-].
    resistance_n : float
        Total resistance R [N] (snow, rolling, grade, chains).
    max_speed_ms : float
        Top speed v_max [m/s].

    Returns
    -------
    float
        v = min(v_max, eta P / R) [m/s] for R > 0; v_max for R <= 0 (downhill, where
        gravity covers the resistance; braking limits are not modelled).
    """
    if resistance_n <= 0.0:
        return max_speed_ms
    return min(max_speed_ms, efficiency * power_w / resistance_n)
