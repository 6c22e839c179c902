"""Route coupling: moving goal along the global path, last stretch, re-plan triggers."""

import math

import numpy as np
import pytest

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning.costmap import CostLayer, layered_cost
from ppc_ros.global_planning.grid import OCCUPIED, OccupancyMap
from ppc_ros.global_planning.route import (
    BLOCKED,
    CHEAPER_DESTINATION,
    LEFT_CORRIDOR,
    GlobalRoute,
    RouteFollower,
    RouteSettings,
    arc_length,
    cheaper_destination,
    cheapest,
    heading_at,
    point_at,
    project,
)

STRAIGHT = np.column_stack([np.linspace(0.0, 20.0, 21), np.zeros(21)])
# L: east 10 m along y = 0, then north 10 m along x = 10
L_PATH = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [10.0, 5.0], [10.0, 10.0]])


def test_arc_length_point_and_heading_on_an_l():
    s = arc_length(L_PATH)
    np.testing.assert_allclose(s, [0, 5, 10, 15, 20])
    np.testing.assert_allclose(point_at(L_PATH, s, 12.5), [10.0, 2.5])
    np.testing.assert_allclose(point_at(L_PATH, s, -3.0), [0.0, 0.0])  # clamped
    np.testing.assert_allclose(point_at(L_PATH, s, 99.0), [10.0, 10.0])
    assert heading_at(L_PATH, s, 5.0, 0.0) == pytest.approx(0.0)
    assert heading_at(L_PATH, s, 15.0, 0.0) == pytest.approx(math.pi / 2)
    # at the corner the chord of ±1 m bisects the turn
    assert heading_at(L_PATH, s, 10.0, 1.0) == pytest.approx(math.pi / 4)


def test_progress_is_searched_only_lookahead_plus_corridor_ahead():
    f = RouteFollower(STRAIGHT, (20.0, 0.0, 0.0), RouteSettings(lookahead=3.0, corridor=1.0))
    step = f.step((12.0, 0.0, 0.0))  # a jump far along: progress stops at the window's end
    assert step.progress == pytest.approx(4.0) and step.replan == LEFT_CORRIDOR


def test_project_finds_the_nearest_point_within_the_window():
    s = arc_length(L_PATH)
    assert project(L_PATH, s, (4.0, -1.5)) == pytest.approx((4.0, 1.5))
    assert project(L_PATH, s, (11.0, 7.0)) == pytest.approx((17.0, 1.0))
    # restricted to s >= 12 the point near the first leg maps to the window's start
    s_star, e = project(L_PATH, s, (4.0, 0.0), s_min=12.0)
    assert s_star == pytest.approx(12.0) and e == pytest.approx(math.hypot(6.0, 2.0))


def test_straight_path_goal_is_lookahead_ahead_with_path_heading():
    f = RouteFollower(STRAIGHT, (20.0, 0.0, 0.3), RouteSettings(lookahead=4.0, corridor=2.0))
    for x in (0.0, 3.2, 7.5, 11.0):
        step = f.step((x, 0.4, 0.0))
        np.testing.assert_allclose(step.goal, [x + 4.0, 0.0, 0.0], atol=1e-12)
        assert step.progress == pytest.approx(x) and step.cross_track == pytest.approx(0.4)
        assert not step.final and step.replan == ''


def test_progress_never_runs_backwards():
    f = RouteFollower(STRAIGHT, (20.0, 0.0, 0.0), RouteSettings(lookahead=3.0, corridor=1.0))
    for x in (2.0, 4.0, 6.0, 8.0):
        f.step((x, 0.0, 0.0))
    step = f.step((6.0, 0.0, 0.0))  # the robot backed off (e.g. fleeing an obstacle)
    assert step.progress == pytest.approx(8.0)
    np.testing.assert_allclose(step.goal[:2], [11.0, 0.0])


def test_l_path_goal_turns_the_corner_ahead_of_the_robot():
    f = RouteFollower(L_PATH, (10.0, 10.0, math.pi / 2),
                      RouteSettings(lookahead=4.0, heading_window=0.0))
    for x in (1.0, 3.0, 5.0):
        f.step((x, 0.2, 0.0))
    step = f.step((8.0, 0.2, 0.0))  # 2 m before the corner
    np.testing.assert_allclose(step.goal, [10.0, 2.0, math.pi / 2], atol=1e-12)
    step = f.step((9.6, 1.0, 1.0))  # cutting the corner: nearest point on the north leg
    assert step.progress == pytest.approx(11.0)
    np.testing.assert_allclose(step.goal, [10.0, 5.0, math.pi / 2], atol=1e-12)


def test_last_stretch_returns_the_destination_pose_and_stays_final():
    dest = (20.0, 0.0, -0.7)  # the destination's own heading, not the path's
    f = RouteFollower(STRAIGHT, dest, RouteSettings(lookahead=4.0))
    for x in np.arange(0.0, 15.0, 1.0):
        assert not f.step((x, 0.0, 0.0)).final
    assert not f.step((15.9, 0.0, 0.0)).final
    step = f.step((16.0, 0.0, 0.0))
    assert step.final
    np.testing.assert_array_equal(step.goal, dest)
    assert f.step((14.0, 0.5, 0.0)).final  # pushed back: still parking at the destination


def test_leaving_the_corridor_is_reported():
    f = RouteFollower(STRAIGHT, (20.0, 0.0, 0.0), RouteSettings(corridor=1.5))
    assert f.step((5.0, 1.4, 0.0)).replan == ''
    step = f.step((6.0, -1.6, 0.0))
    assert step.replan == LEFT_CORRIDOR and step.cross_track == pytest.approx(1.6)


def test_cheapest_and_cheaper_destination_with_hysteresis():
    assert cheapest([5.0, 3.0, math.inf]) == 1
    assert cheapest([math.inf, math.inf]) == -1
    assert cheaper_destination([10.0, 9.5], current=0, margin=1.0) == -1  # within margin
    assert cheaper_destination([10.0, 8.5], current=0, margin=1.0) == 1
    assert cheaper_destination([math.inf, 50.0], current=0, margin=1.0) == 1
    assert cheaper_destination([3.0, 8.5], current=0, margin=0.0) == -1


@pytest.mark.parametrize('field, value', [
    ('lookahead', 0.0), ('lookahead', math.inf), ('corridor', 150.0), ('corridor', True),
    ('switch_margin', -1.0), ('heading_window', math.nan), ('lookahead', '3'),
])
def test_settings_reject_values_naming_field_value_and_range(field, value):
    with pytest.raises(ConfigError, match=f'RouteSettings.{field}') as err:
        RouteSettings(**{field: value})
    assert repr(value) in str(err.value) and '[' in str(err.value)


def test_settings_from_dict_rejects_unknown_keys():
    assert RouteSettings.from_dict({'lookahead': 3}).lookahead == 3.0
    with pytest.raises(ConfigError, match='look_ahead'):
        RouteSettings.from_dict({'look_ahead': 3.0})


def test_follower_rejects_bad_input():
    with pytest.raises(InputError, match='path'):
        RouteFollower(np.zeros((3, 3)), (0, 0, 0))
    with pytest.raises(InputError, match='destination'):
        RouteFollower(STRAIGHT, (0.0, math.nan, 0.0))
    with pytest.raises(InputError, match='pose'):
        RouteFollower(STRAIGHT, (20.0, 0.0, 0.0)).step((math.nan, 0.0, 0.0))


# --- GlobalRoute on a small map ----------------------------------------------------------


def _two_room_map():
    """60 x 40 m at 1 m: a wall along x = 30 with a door at y in [4, 8)."""
    occ = np.zeros((40, 60), dtype=np.int8)
    occ[[0, -1], :] = OCCUPIED
    occ[:, [0, -1]] = OCCUPIED
    occ[:, 30] = OCCUPIED
    occ[4:8, 30] = 0
    return OccupancyMap(occ, 1.0, (0.0, 0.0))


def _route(dest, **settings):
    grid = _two_room_map()
    layer = CostLayer(robot_radius=0.3, margin=0.2, wall_weight=0.0)
    return GlobalRoute(grid, layered_cost(grid, layer), np.array(dest, dtype=float),
                       RouteSettings(**settings), layer=layer)


def test_global_route_plans_to_the_cheapest_destination_through_the_door():
    r = _route([[50.5, 30.5, 0.0], [10.5, 30.5, 1.0]])
    plan = r.replan((20.5, 20.5))
    assert plan.destination == 1 and plan.reason == 'start'
    np.testing.assert_allclose(plan.path[0], [20.5, 20.5])
    np.testing.assert_allclose(plan.path[-1], [10.5, 30.5])
    r = _route([[50.5, 30.5, 0.0]])
    path = r.replan((20.5, 20.5)).path
    crossing = path[np.argmin(np.abs(path[:, 0] - 30.5))]
    assert 4.0 <= crossing[1] < 8.0  # through the door
    costs = r.costs_at((20.5, 20.5))
    assert costs.shape == (1,) and math.isfinite(costs[0])


def test_global_route_replans_when_the_robot_leaves_the_corridor():
    r = _route([[50.5, 5.5, 0.0]], corridor=1.0, lookahead=3.0)
    r.replan((5.5, 5.5))
    assert r.step((6.5, 5.5, 0.0)).replan == ''
    step = r.step((8.5, 9.0, 0.0))  # 3.5 m off the straight path along y = 5.5
    assert step.replan == LEFT_CORRIDOR and r.replans == 1
    np.testing.assert_allclose(r.plan.path[0], [8.5, 9.0])  # the new plan starts there
    assert step.cross_track == pytest.approx(0.0)


def test_global_route_switches_to_a_destination_that_became_cheaper():
    # destination 0 beyond the door, destination 1 in the west room; from (25.5, 5.5) the
    # east one is cheaper; a robot pushed far north-west makes the west one cheaper
    r = _route([[40.5, 5.5, 0.0], [5.5, 35.5, 0.0]], corridor=100.0, switch_margin=0.5)
    assert r.replan((25.5, 5.5)).destination == 0
    costs = r.costs_at((10.5, 30.5))
    assert costs[1] + 0.5 < costs[0]
    step = r.step((10.5, 30.5, 0.0))
    assert step.replan == CHEAPER_DESTINATION and r.plan.destination == 1


def test_global_route_rejects_bad_destinations_naming_them():
    with pytest.raises(ConfigError, match=r'destinations\[1\].*off the map'):
        _route([[10.5, 10.5, 0.0], [70.0, 10.0, 0.0]])
    with pytest.raises(ConfigError, match=r'destinations\[0\].*obstacle'):
        _route([[30.5, 20.5, 0.0]])
    r = _route([[10.5, 10.5, 0.0]])
    with pytest.raises(InputError, match='off the map'):
        r.replan((-5.0, 3.0))


def test_static_obstacle_on_the_path_is_drawn_in_and_the_new_path_goes_round_it():
    r = _route([[27.5, 20.5, 0.0]], block_range=10.0, block_clearance=0.5, corridor=5.0)
    r.replan((3.5, 20.5))  # straight east along y = 20.5 (no wall term: wall_weight 0)
    far = np.array([[20.5, 20.5, 0.0, 0.0, 0.5]])  # on the path, 17 m ahead: not yet
    assert r.step((3.5, 20.5, 0.0), far).replan == ''
    moving = np.array([[12.5, 20.5, 0.0, 0.3, 0.5]])  # on the path but moving: the NMPC's
    assert r.step((4.5, 20.5, 0.0), moving).replan == ''
    near = np.array([[14.5, 20.5, 0.0, 0.0, 0.5]])
    step = r.step((5.5, 20.5, 0.0), near)
    assert step.replan == BLOCKED and r.drawn == [(14.5, 20.5, 0.5)]
    path = r.plan.path
    gap = np.hypot(path[:, 0] - 14.5, path[:, 1] - 20.5).min()
    assert gap > 0.5 + 0.5  # clear of the disc by more than the inflation radius (0.5 m)
    assert np.isinf(r.cost[r.grid.world_to_cell(14.5, 20.5)])
    assert r.step((6.0, 20.5, 0.0), near).replan == ''  # drawn once, no re-plan loop


def test_blocking_off_and_obstacle_off_the_path_do_not_trigger():
    r = _route([[27.5, 20.5, 0.0]], block_range=0.0)
    r.replan((3.5, 20.5))
    assert r.step((4.0, 20.5, 0.0), np.array([[8.5, 20.5, 0.0, 0.0, 0.5]])).replan == ''
    r = _route([[27.5, 20.5, 0.0]], block_range=10.0, block_clearance=0.5)
    r.replan((3.5, 20.5))
    beside = np.array([[10.5, 22.5, 0.0, 0.0, 0.5]])  # 2 m from the path > 0.5 + 0.5
    assert r.step((4.0, 20.5, 0.0), beside).replan == ''


def test_drawing_re_solves_the_current_field_and_keeps_the_others_as_lower_bounds():
    from ppc_ros.global_planning import ppq_dijkstra

    r = _route([[27.5, 20.5, 0.0], [50.5, 20.5, 0.0]], block_range=10.0, block_clearance=0.5)
    assert r.replan((3.5, 20.5)).destination == 0
    old_east = r.fields[1].copy()
    r.step((5.5, 20.5, 0.0), np.array([[14.5, 20.5, 0.0, 0.0, 0.5]]))
    assert r.stale == {1}
    np.testing.assert_array_equal(r.fields[0], ppq_dijkstra(r.cost, [r.goal_cells[0]]))
    fresh_east = ppq_dijkstra(r.cost, [r.goal_cells[1]])
    fin = np.isfinite(fresh_east)
    assert np.all(old_east[fin] <= fresh_east[fin])  # the stale field is a lower bound
    # a robot pushed far east makes destination 1 look cheaper: it is re-solved first
    step = r.step((45.5, 20.5, 0.0))
    assert step.replan in (CHEAPER_DESTINATION, LEFT_CORRIDOR) and r.plan.destination == 1
    assert 1 not in r.stale
    np.testing.assert_array_equal(r.fields[1], fresh_east)
