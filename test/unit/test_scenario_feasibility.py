"""Plausibility of the shipped scenarios, without the planner (SPEC §7, issue #5).

Not a closed-loop check: these tests show that each scenario is *hard* in the intended way
(driving straight at full speed collides, forced_reverse cannot be done forward-only) and
*not impossible* (a collision-free motion exists within the paper's limits
|v| ≤ 0.45 m/s, |a| ≤ 3 m/s²). The search is an exact reachability sweep on a grid along the
straight start → goal line (1-D, the robot keeps its lane and may wait or reverse), with a
5 cm safety margin on the clearance r_robot + r_obstacle to cover the 0.1 s time sampling;
the static case gets a 2-D free-space connectivity check instead.
"""

import numpy as np
import pytest
from scipy import ndimage

from ppc_ros.obstacles import load_obstacles, obstacle_array
from ppc_ros.scenario import load_scenario

V_MAX = 0.45  # m/s (paper)
A_MAX = 3.0  # m/s² (paper)
DT = 0.1  # s
DV = 0.05  # m/s; positions are then multiples of DV·DT = 5 mm
MARGIN = 0.05  # m


def _lane(sc):
    p0, p1 = sc.start[:2], sc.goal[:2]
    length = float(np.linalg.norm(p1 - p0))
    return p0, (p1 - p0) / length, length


def straight_line_clearance(name: str) -> float:
    """Minimum clearance (m) when driving start → goal at V_MAX along the straight line."""
    sc = load_scenario(name)
    obs = load_obstacles(sc.obstacles)
    p0, u, length = _lane(sc)
    worst = np.inf
    for t in np.arange(0.0, length / V_MAX, 0.02):
        a = obstacle_array(obs, t)
        p = p0 + V_MAX * t * u
        d = np.hypot(a[:, 0] - p[0], a[:, 1] - p[1]) - a[:, 4] - sc.robot_radius
        worst = min(worst, float(d.min()))
    return worst


def lane_reachable(name: str, v_min: float = -V_MAX) -> float | None:
    """Earliest time (s) the robot can be parked at the goal, or None if it cannot.

    State grid (v, s): v in steps of DV within [v_min, V_MAX], s in steps of DV·DT along the
    line; per step |Δv| ≤ A_MAX·DT and s += v·DT (exact on the grid). A state is allowed
    when the robot disc is inside the workspace and clear of every obstacle by MARGIN at that
    time. The goal counts when reached at rest and clear from then to the time limit.
    """
    sc = load_scenario(name)
    obs = load_obstacles(sc.obstacles)
    p0, u, length = _lane(sc)
    s = np.arange(-2.0, length + 2.0, DV * DT)
    pts = p0 + s[:, None] * u
    x0, x1, y0, y1 = sc.workspace
    r = sc.robot_radius
    inside = (pts[:, 0] >= x0 + r) & (pts[:, 0] <= x1 - r)
    inside &= (pts[:, 1] >= y0 + r) & (pts[:, 1] <= y1 - r)
    steps = int(round(sc.time_limit_s / DT))
    free = np.empty((steps + 1, len(s)), bool)
    for k in range(steps + 1):
        a = obstacle_array(obs, k * DT)
        d = np.linalg.norm(pts[:, None, :] - a[None, :, :2], axis=2) - (r + a[None, :, 4])
        free[k] = inside & (d.min(axis=1) >= MARGIN)
    v_cells = np.arange(round(v_min / DV), round(V_MAX / DV) + 1)  # v / DV = cells per step
    jump = int(round(A_MAX * DT / DV))
    i_start = int(np.argmin(np.abs(s)))
    i_goal = int(np.argmin(np.abs(s - length)))
    j_rest = int(np.flatnonzero(v_cells == 0)[0])
    goal_clear_after = np.flip(np.logical_and.accumulate(np.flip(free[:, i_goal])))
    v0 = sc.plant.get('initial_velocity', (0.0, 0.0))[0]
    reach = np.zeros((len(v_cells), len(s)), bool)
    reach[int(np.argmin(np.abs(v_cells * DV - v0))), i_start] = free[0, i_start]
    for k in range(1, steps + 1):
        new = np.zeros_like(reach)
        for j, cells in enumerate(v_cells):
            src = reach[max(0, j - jump): j + jump + 1].any(axis=0)
            if cells > 0:
                new[j, cells:] = src[:-cells]
            elif cells < 0:
                new[j, :cells] = src[-cells:]
            else:
                new[j] = src
        reach = new & free[k]
        if reach[j_rest, i_goal] and goal_clear_after[k]:
            return k * DT
        if not reach.any():
            return None
    return None


@pytest.mark.parametrize(
    'name', ['paper_linear', 'paper_nonlinear', 'crossing_traffic', 'forced_reverse']
)
def test_dynamic_scenarios_are_hard_but_possible(name):
    assert straight_line_clearance(name) < 0.0  # full speed straight ahead collides
    arrival = lane_reachable(name)
    assert arrival is not None
    sc = load_scenario(name)
    assert arrival < 0.6 * sc.time_limit_s  # leaves the planner time to spare


def test_crossing_traffic_needs_waiting():
    sc = load_scenario('crossing_traffic')
    arrival = lane_reachable('crossing_traffic', v_min=0.0)
    assert arrival is not None
    assert arrival > 2.0 * np.linalg.norm(sc.goal[:2] - sc.start[:2]) / V_MAX


def test_forced_reverse_cannot_be_done_forward_only():
    assert lane_reachable('forced_reverse', v_min=0.0) is None
    assert lane_reachable('forced_reverse') is not None


def test_forced_reverse_corridor_leaves_no_way_round():
    """Inside the corridor the robot cannot sidestep: the walls leave it < 0.2 m either way."""
    sc = load_scenario('forced_reverse')
    walls = np.array([o['motion']['position'] for o in sc.obstacles
                      if o['motion']['type'] == 'static'])
    gap = np.min(np.abs(walls[:, 0] - sc.start[0])) - 0.2 - sc.robot_radius
    assert 0.1 <= gap < 0.2  # room for tracking error, not for passing the 0.4 m obstacle
    ys = np.sort(np.unique(walls[:, 1]))
    assert np.all(np.diff(ys) < 2 * 0.2)  # discs overlap: no gap between them


def test_static_scenario_has_a_free_path_but_not_the_straight_line():
    sc = load_scenario('paper_static')
    assert straight_line_clearance('paper_static') < 0.0
    x0, x1, y0, y1 = sc.workspace
    h = 0.01
    xs, ys = np.arange(x0, x1 + h / 2, h), np.arange(y0, y1 + h / 2, h)
    X, Y = np.meshgrid(xs, ys, indexing='ij')
    r = sc.robot_radius
    free = (X >= x0 + r) & (X <= x1 - r) & (Y >= y0 + r) & (Y <= y1 - r)
    for o in sc.obstacles:
        cx, cy = o['motion']['position']
        free &= np.hypot(X - cx, Y - cy) >= r + o['radius'] + MARGIN
    labels, _ = ndimage.label(free)
    i0 = (round((sc.start[0] - x0) / h), round((sc.start[1] - y0) / h))
    i1 = (round((sc.goal[0] - x0) / h), round((sc.goal[1] - y0) / h))
    assert labels[i0] != 0 and labels[i0] == labels[i1]
