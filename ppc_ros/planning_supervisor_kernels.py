"""Compiled per-tick kernels of the planning supervisor (numba, no Python objects inside).

``ppc_ros.planning_supervisor.PlanningSupervisor`` owns the obstacle history and calls these
on its arrays; equations at each function.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def turn_rates(a, b, gap, min_speed, max_rate, out) -> None:
    """Turn rate of each obstacle row between message b and the newer a, ``gap`` s apart.

    Rows are [x, y, vx, vy, r, ...] (a and b the same shape (M, ≥ 5)). With every radius
    equal in both, row i gets ω = atan2(v_b × v_a, v_b · v_a)/gap clipped to ±``max_rate``
    (rad/s) where both speeds |v| exceed ``min_speed`` (m/s); every other entry of ``out``
    (M,) is left as it is (the caller zeroes it).
    """
    m = a.shape[0]
    for i in range(m):
        if a[i, 4] != b[i, 4]:
            return
    for i in range(m):
        if np.hypot(a[i, 2], a[i, 3]) > min_speed and np.hypot(b[i, 2], b[i, 3]) > min_speed:
            turn = np.arctan2(b[i, 2] * a[i, 3] - b[i, 3] * a[i, 2],
                              b[i, 2] * a[i, 2] + b[i, 3] * a[i, 3]) / gap
            out[i] = min(max(turn, -max_rate), max_rate)
