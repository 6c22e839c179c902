"""Detour around static obstacles (ppc_ros.planning.detour, NmpcPlanner detour_lookahead).

Truth: plane geometry for the segment test and the grid route, and, for the planner, the
kinematic closed loop (each plan's first stage becomes the next start) in front of two
static discs whose gap is narrower than the robot: without the detour the plan stays where
it is; with it the robot goes round and reaches the goal without entering the margin.
"""

import math

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.planning import NmpcPlanner, PlannerSettings
from ppc_ros.planning.detour import (
    RESOLUTION,
    detour_waypoint,
    segment_clear,
    static_discs,
)

# two discs of radius 0.25 at (0.6, ±0.45): an edge gap of 0.4 m, narrower than the robot
WEDGE = np.array([[0.6, 0.45, 0.0, 0.0, 0.25], [0.6, -0.45, 0.0, 0.0, 0.25]])
GOAL = np.array([3.0, 0.0, 0.0])


def test_segment_clear_is_the_distance_to_the_segment():
    disc = np.array([[1.0, 0.5, 0.2]])  # 0.3 m from the segment's interior
    assert segment_clear((0, 0), (2, 0), disc, 0.29)
    assert not segment_clear((0, 0), (2, 0), disc, 0.31)
    # beyond the end point the distance is to the end point: (0.5, 0) → (2, 0) is 1.5 − 0.5
    far = np.array([[2.0, 0.0, 0.5]])
    assert segment_clear((0, 0), (0.5, 0), far, 0.99)
    assert not segment_clear((0, 0), (0.5, 0), far, 1.01)
    assert segment_clear((0, 0), (1, 0), np.zeros((0, 3)), 10.0)


def test_static_discs_keeps_the_resting_rows():
    rows = np.array([[1, 2, 0, 0, 0.3], [3, 4, 0.2, 0, 0.1], [5, 6, 0, 1e-4, 0.2]])
    np.testing.assert_array_equal(static_discs(rows), [[1, 2, 0.3], [5, 6, 0.2]])
    assert static_discs(None).shape == (0, 3)


def test_free_route_is_the_straight_line():
    wp = detour_waypoint((0, 0, 0), (3, 0, 0), np.zeros((0, 3)), 0.35, 1.0)
    assert abs(wp[1]) <= RESOLUTION and wp[0] == pytest.approx(1.0, abs=2 * RESOLUTION)
    assert abs(wp[2]) <= 0.05
    near = detour_waypoint((0, 0, 0), (0.4, 0.3, 0), np.zeros((0, 3)), 0.35, 1.0)
    np.testing.assert_allclose(near[:2], [0.4, 0.3])


def test_route_goes_round_the_wedge_and_the_waypoint_is_visible():
    discs = static_discs(WEDGE)
    start = np.array([0.2, 0.0, 0.0])
    wp = detour_waypoint(start, GOAL, discs, 0.35, 1.0, see=0.325)
    assert wp is not None
    # not through the gap: the waypoint lies beyond a disc's outer edge or before them
    assert abs(wp[1]) > 0.45 or wp[0] < 0.6 - 0.25 - 0.3
    assert segment_clear(start[:2], wp[:2], discs, 0.325)
    # a goal inside a grown disc has no route
    assert detour_waypoint(start, (0.6, 0.6, 0.0), discs, 0.35, 1.0) is None


def test_no_detour_over_a_grid_too_large_for_a_planning_tick():
    # (20 + 4 m)² / (5 cm)² = 230 400 cells: routed; (22 + 4 m)² = 270 400: too many
    assert detour_waypoint((0, 0, 0), (20, 20, 0), np.zeros((0, 3)), 0.35, 1.0) is not None
    assert detour_waypoint((0, 0, 0), (22, 22, 0), np.zeros((0, 3)), 0.35, 1.0) is None


def _closed_loop(lookahead, steps):
    s = PlannerSettings(horizon=19, a_v_max=1.0, clearance_margin=0.05,
                        clearance_closing_time=1.0, q_pose=(6.0, 11.0, 0.2),
                        detour_lookahead=lookahead)
    planner = NmpcPlanner(s)
    pose, vel = np.array([0.2, 0.0, 0.0]), np.zeros(2)
    clearance = math.inf
    for k in range(steps):
        plan = planner.plan(0.1 * k, pose, vel, GOAL, WEDGE)
        pose, vel = plan.states[1].copy(), plan.velocities[1].copy()
        gap = np.hypot(WEDGE[:, 0] - pose[0], WEDGE[:, 1] - pose[1]) - WEDGE[:, 4] - 0.3
        clearance = min(clearance, float(gap.min()))
    return pose, clearance


def test_without_the_detour_the_plan_stalls_in_front_of_the_gap():
    pose, _ = _closed_loop(0.0, 30)
    assert math.hypot(pose[0] - 0.2, pose[1]) < 0.01


def test_with_the_detour_the_robot_goes_round_and_reaches_the_goal():
    pose, clearance = _closed_loop(1.0, 200)
    assert math.hypot(pose[0] - GOAL[0], pose[1] - GOAL[1]) < 0.05
    assert clearance > 0.05 - 2e-3  # the margin, within the constraint tolerance


def test_detour_lookahead_is_validated():
    with pytest.raises(ConfigError, match='detour_lookahead'):
        PlannerSettings(detour_lookahead=-1.0)
