"""Parking from anywhere near the goal (issue #16 §2): the planner's escape from the saddle.

The acceptance grid is 5 distances × 8 bearings × 8 start headings from rest, no obstacles
(``bench/parking_grid.py`` runs all 320 cells of both disturbance cases and prints the
table). This file keeps the default test run short: a fixed stratified subset of the grid
that covers every distance, bearing and start heading — 80 cells without disturbance
(within 2 cm, 0.02 rad) and 40 with the default disturbance (within 5 cm, 0.05 rad) — plus
the planner-level checks of the escape on the kinematic problem.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.planning import NmpcPlanner, PlannerSettings

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from bench.parking_grid import (  # noqa: E402
    BEARINGS_DEG,
    CASES,
    DISTANCES,
    HEADINGS_DEG,
    cell_scenario,
    run_cell,
)

# the shipped planner.yaml's stage heading weight and acceleration box (the sim uses them)
SHIPPED = {'q_pose': (6.0, 11.0, 0.2), 'a_v_max': 1.0}


def _subset(offsets: tuple[int, ...]) -> list[tuple[float, int, int]]:
    """Per distance i and bearing j the headings (j + 3i + o) mod 8 for o in offsets.

    For each distance the eight bearings then take every heading once per offset.
    """
    return [(d, b, HEADINGS_DEG[(j + 3 * i + o) % len(HEADINGS_DEG)])
            for i, d in enumerate(DISTANCES) for j, b in enumerate(BEARINGS_DEG)
            for o in offsets]


NO_DISTURBANCE_CELLS = _subset((0, 4))
DISTURBANCE_CELLS = _subset((2,))


def test_subsets_cover_every_distance_bearing_and_heading():
    for cells in (NO_DISTURBANCE_CELLS, DISTURBANCE_CELLS):
        assert {c[0] for c in cells} == set(DISTANCES)
        assert {c[1] for c in cells} == set(BEARINGS_DEG)
        assert {c[2] for c in cells} == set(HEADINGS_DEG)
        for d in DISTANCES:
            assert {c[2] for c in cells if c[0] == d} == set(HEADINGS_DEG)


@pytest.mark.parametrize('field, value', [
    ('park_staging_distance', -0.1), ('park_staging_distance', math.nan),
    ('park_radius', 0.0), ('park_tolerance', 0.0), ('park_heading_tolerance', -1.0),
    ('park_rest_speed', 0.0), ('park_radius', True), ('park_tolerance', math.inf),
])
def test_park_settings_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        PlannerSettings(**{field: value})


def _plan_from_rest(pose, **settings):
    planner = NmpcPlanner(PlannerSettings(**{**SHIPPED, **settings}))
    return planner, planner.plan(0.0, pose, (0.0, 0.0), (0.0, 0.0, 0.0))


def test_lateral_offset_at_rest_is_a_saddle_that_the_escape_leaves():
    # 5 cm beside the goal, heading exact: without the escape the plan does not move
    _, stay = _plan_from_rest((0.0, 0.05, 0.0), park_staging_distance=0.0)
    assert np.max(np.abs(stay.states[:, :2] - [0.0, 0.05])) < 5e-3
    # with it the robot drives along the goal heading towards a staging pose
    planner, escape = _plan_from_rest((0.0, 0.05, 0.0))
    assert escape.status == 'converged'
    assert abs(escape.states[-1, 0]) > 0.1
    assert planner._staging is not None
    assert abs(abs(planner._staging[0]) - planner.settings.park_staging_distance) < 1e-12


def test_heading_error_of_pi_at_the_goal_turns_in_place():
    # from u = 0 (what a warm start at rest is) 2(1 − cos e) has no gradient at e = π
    _, stay = _plan_from_rest((0.0, 0.0, math.pi), park_staging_distance=0.0,
                              cold_start='zero')
    assert abs(math.remainder(stay.states[-1, 2], 2 * math.pi)) > math.pi - 0.05
    planner, turn = _plan_from_rest((0.0, 0.0, math.pi), cold_start='zero')
    assert abs(math.remainder(turn.states[-1, 2], 2 * math.pi)) < math.pi - 0.3
    assert np.max(np.hypot(turn.states[:, 0], turn.states[:, 1])) < 0.05
    assert planner._staging is None


def test_staging_pose_outside_the_workspace_is_not_used():
    # goal heading +x with the wall 0.4 m ahead: the staging pose ahead does not fit
    ws = (-2.0, 0.4, -2.0, 2.0)
    planner, plan = _plan_from_rest((0.0, 0.05, 0.0), workspace=ws)
    assert planner._staging is not None and planner._staging[0] < 0.0
    assert plan.states[-1, 0] < -0.05


def test_escape_is_not_used_away_from_the_goal_or_when_moving():
    planner = NmpcPlanner(PlannerSettings(**SHIPPED))
    planner.plan(0.0, (0.0, 0.05, 0.0), (0.2, 0.0), (0.0, 0.0, 0.0))  # moving
    assert planner._staging is None
    planner.plan(0.0, (2.0, 0.05, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0))  # far away
    assert planner._staging is None


def test_grid_cell_stays_beside_the_goal_without_the_escape():
    # the closed loop's saddle: the same test fails when the escape is missing
    row = run_cell((0.05, 90, 0, 'none', {'planner.park_staging_distance': 0.0}, 0.0))
    assert not row['parked'] and row['final_position_error_m'] > 0.04


@pytest.mark.parametrize('case, cells', [('none', NO_DISTURBANCE_CELLS),
                                         ('default', DISTURBANCE_CELLS)])
def test_grid_subset_parks_within_tolerance(case, cells):
    _, tol_p, tol_h = CASES[case]
    misses = []
    for d, b, h in cells:
        assert cell_scenario(d, b, h, case).goal_tolerance == {'position_m': tol_p,
                                                               'heading_rad': tol_h}
        row = run_cell((d, b, h, case, {}, 0.0))
        ok = (row['parked'] and row['final_position_error_m'] <= tol_p
              and abs(row['final_heading_error_rad']) <= tol_h)
        if not ok:
            misses.append(row)
    assert not misses, misses


@pytest.mark.parametrize('cell', [(0.05, 90, 0), (0.2, 180, 180), (1.0, 45, 135)])
def test_parked_robot_ends_within_tolerance_after_parking(cell):
    # the run continues 8 s past the first parked sample: the robot ends parked, not
    # passing through (a stop above park_tolerance makes one more detour first)
    row = run_cell((*cell, 'none', {}, 8.0))
    assert row['parked']
    assert row['settled_position_error_m'] <= CASES['none'][1], row
    assert row['settled_heading_error_rad'] <= CASES['none'][2], row
