"""Compiled packing of one plan's inputs into the planner's preallocated arrays.

One call each instead of a dozen NumPy slice operations and checks per plan, which were
most of a short-horizon plan's time (docs/planner.md, "Code notes").
"""

from __future__ import annotations

import math

from numba import njit

from ppc_ros.planning.ocp_kernels import D_X0, set_goal


@njit(cache=True)
def copy_obstacles(src, dst):
    """Copy (M, 5|6) rows x, y, vx, vy, radius[, turn rate] into ``dst`` (≥ M rows, 6 columns).

    A missing sixth column becomes 0. Returns False (``dst`` partly written) when a value is
    not finite or a radius is negative, else True.
    """
    cols = src.shape[1]
    for h in range(src.shape[0]):
        for i in range(cols):
            value = src[h, i]
            if not math.isfinite(value):
                return False
            dst[h, i] = value
        if src[h, 4] < 0.0:
            return False
        if cols == 5:
            dst[h, 5] = 0.0
    return True


@njit(cache=True)
def set_start(data, pose, velocity, goal):
    """Write the start (pose x, y, θ; velocity v, ω) and the goal (``set_goal``) into ``data``."""
    for i in range(3):
        data[D_X0 + i] = pose[i]
    data[D_X0 + 3] = velocity[0]
    data[D_X0 + 4] = velocity[1]
    set_goal(data, goal)
