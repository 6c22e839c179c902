"""Detour around static obstacles for a planner stalled far from its goal (no ROS).

A short-horizon NMPC that meets two static discs whose gap is narrower than the robot stops
in front of the gap (a local minimum: the goal's pull and the clearance constraints
balance). :func:`detour_waypoint` finds a route around the static discs on a grid and
returns the point ``lookahead`` metres along it, which the planner aims at instead of the
goal (``NmpcPlanner``, ``detour_lookahead``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError
from ppc_ros.global_planning.path import descend, nearest_reachable
from ppc_ros.global_planning.ppq import ppq_dijkstra

STATIC_SPEED = 1e-3
"""Obstacles slower than this (m/s) count as static for the detour."""

RESOLUTION = 0.05
"""Grid cell (m)."""

PADDING = 2.0
"""The grid covers the robot and the goal and this much around them (m)."""

MAX_CELLS = 250_000
"""Larger grids (start and goal more than ≈ 21 m apart in x and y) give no detour: the
route is computed inside a planning tick."""


def static_discs(obstacles: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """(K, 3) x, y, radius of the rows of (M, ≥ 5) ``obstacles`` with speed < STATIC_SPEED."""
    if obstacles is None:
        return np.zeros((0, 3))
    arr = np.asarray(obstacles, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 3))
    still = np.hypot(arr[:, 2], arr[:, 3]) < STATIC_SPEED
    return arr[still][:, [0, 1, 4]].copy()


def segment_clear(a, b, discs: NDArray[np.float64], clearance: float) -> bool:
    """True when the segment a → b keeps more than ``clearance`` (m) from every disc edge."""
    a = np.asarray(a, dtype=np.float64)
    d = np.asarray(b, dtype=np.float64) - a
    if discs.shape[0] == 0:
        return True
    length2 = float(d @ d)
    rel = discs[:, :2] - a
    s = np.clip(rel @ d / length2, 0.0, 1.0) if length2 > 0.0 else np.zeros(len(discs))
    gap = np.hypot(*(rel - s[:, None] * d).T) - discs[:, 2]
    return bool(np.all(gap > clearance))


def detour_waypoint(start, goal, discs: NDArray[np.float64], clearance: float,
                    lookahead: float, workspace=None, wall: float = 0.0,
                    see: float = 0.0) -> NDArray[np.float64] | None:
    """(x, y, heading) ``lookahead`` (m) along a shortest grid route start → goal, or None.

    The route avoids the discs (x, y, radius) grown by ``clearance`` (m; robot radius plus
    margin) on an 8-connected grid of RESOLUTION covering start, goal and PADDING around
    them, and keeps ``wall`` (m, the robot radius) inside ``workspace`` (x_min, x_max,
    y_min, y_max) when given. A start inside the grown discs (a stalled robot touches them
    at the margin) leaves from the nearest free cell within 0.5 m. The point is the
    farthest route vertex within ``lookahead`` whose straight segment from the start keeps
    ``see`` (m) from every disc (else the first vertex after the start); the heading is
    the route's direction there. None when the goal is blocked, no route exists or the grid
    would exceed MAX_CELLS.
    """
    start = np.asarray(start, dtype=np.float64)[:2]
    goal = np.asarray(goal, dtype=np.float64)[:2]
    lo = np.minimum(start, goal) - PADDING
    hi = np.maximum(start, goal) + PADDING
    cols = int(math.ceil((hi[0] - lo[0]) / RESOLUTION))
    rows = int(math.ceil((hi[1] - lo[1]) / RESOLUTION))
    if rows * cols > MAX_CELLS:
        return None
    xs = lo[0] + (np.arange(cols) + 0.5) * RESOLUTION
    ys = lo[1] + (np.arange(rows) + 0.5) * RESOLUTION
    gx, gy = np.meshgrid(xs, ys)
    blocked = np.zeros((rows, cols), dtype=bool)
    for x, y, r in discs:
        blocked |= np.hypot(gx - x, gy - y) <= r + clearance
    if workspace is not None:
        x0, x1, y0, y1 = workspace
        blocked |= (gx < x0 + wall) | (gx > x1 - wall) | (gy < y0 + wall) | (gy > y1 - wall)
    cost = np.where(blocked, math.inf, 1.0)

    def cell(p):
        return (min(max(int((p[1] - lo[1]) / RESOLUTION), 0), rows - 1),
                min(max(int((p[0] - lo[0]) / RESOLUTION), 0), cols - 1))

    g_cell = cell(goal)
    if blocked[g_cell]:
        return None
    dist = ppq_dijkstra(cost, [g_cell])
    s_cell = nearest_reachable(dist, cell(start), 0.5 / RESOLUTION)
    if s_cell is None:
        return None
    try:
        cells = descend(dist, cost, s_cell)
    except InputError:
        return None
    xy = np.column_stack([xs[cells[:, 1]], ys[cells[:, 0]]])
    xy[0] = start
    xy[-1] = goal
    seg = np.hypot(*np.diff(xy, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    # the farthest route point within the lookahead that the robot sees from the start:
    # the straight segment to it keeps robot_radius + margin/2 from every disc (the robot
    # itself stands at the margin)
    last = min(int(np.searchsorted(along, lookahead, side='right')), len(xy)) - 1
    i = min(1, len(xy) - 1)
    for k in range(max(last, i), i - 1, -1):
        if segment_clear(start, xy[k], discs, see):
            i = k
            break
    j = max(i - 1, 0)
    heading = math.atan2(xy[i, 1] - xy[j, 1], xy[i, 0] - xy[j, 0]) if i > 0 else 0.0
    return np.array([xy[i, 0], xy[i, 1], heading])
