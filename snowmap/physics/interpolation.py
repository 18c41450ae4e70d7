"""Cubic Lagrange interpolation on uniform grids: the tables of the deep-snow physics.

Two tables use it: the pressure-bulb integrals of :mod:`snowmap.physics.nrmm.sinkage`
(the same for every vehicle) and the belly's load share of
:mod:`snowmap.physics.nrmm.belly_table` (one per vehicle). Four nodes per axis, so a
bicubic read takes the 4 x 4 nodes around the point.
"""

from __future__ import annotations

from numba import njit

_SIXTH = 1.0 / 6.0


@njit(cache=True, nogil=True, error_model='numpy')
def cubic_node(position, nodes):
    """Index i of the node left of ``position`` (in steps of a uniform grid of ``nodes``
    nodes), kept where i - 1 and i + 2 exist, and the offset position - i, in [-1, 2]."""
    i = min(max(int(position), 1), nodes - 3)
    return i, position - i


@njit(cache=True, nogil=True, error_model='numpy')
def cubic_weights(t):
    """Lagrange weights of the nodes -1, 0, 1, 2 of a uniform grid at offset t."""
    t_minus_1, t_minus_2, t_plus_1 = t - 1.0, t - 2.0, t + 1.0
    # Products, not divisions by 6 (a division costs 5-10 multiplications' time).
    return (-_SIXTH * t * t_minus_1 * t_minus_2, 0.5 * t_plus_1 * t_minus_1 * t_minus_2,
            -0.5 * t_plus_1 * t * t_minus_2, _SIXTH * t_plus_1 * t * t_minus_1)
