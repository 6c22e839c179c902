"""The large_map mission in the in-process loop: global route → moving NMPC goal → parked."""

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from ppc_ros.errors import ConfigError
from ppc_ros.global_planning.costmap import CostLayer, layered_cost
from ppc_ros.global_planning.grid import OCCUPIED, OccupancyMap
from ppc_ros.global_planning.mission import Mission
from ppc_ros.global_planning.route import GlobalRoute, project
from ppc_ros.scenario import load_scenario, scenario_path, validate_scenario_dict
from ppc_ros.sim import simulate

pytestmark = pytest.mark.slow  # runs the ~110 s (sim) mission once, ~10 s of wall time


@pytest.fixture(scope='module')
def scenario():
    return load_scenario('large_map')


@pytest.fixture(scope='module')
def run(scenario):
    return simulate(scenario)


def test_scenario_has_map_three_destinations_and_fast_limits(scenario):
    assert scenario.map is not None and scenario.map.name == 'campus.yaml'
    assert len(scenario.destinations) == 3
    assert scenario.planner['v_max'] == 1.5
    kinds = [o['motion']['type'] for o in scenario.obstacles]
    assert kinds.count('static') >= 2 and len(kinds) - kinds.count('static') >= 2


def test_route_goes_to_the_cheapest_destination_through_the_obstacles(scenario):
    m = Mission.from_scenario(scenario)
    costs = m.route.costs_at(scenario.start)
    assert m.initial_destination == int(np.argmin(costs)) == 0
    path = m.initial_path
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert 100.0 <= length <= 200.0  # the scenario's stated mission length
    s_cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    for spec in scenario.obstacles:  # the static ones lie on the route (not in the map)
        if spec['motion']['type'] == 'static':
            _, e = project(path, s_cum, spec['motion']['position'])
            assert e < spec['radius'] + scenario.robot_radius


def test_mission_reaches_the_destination_without_collision(scenario, run):
    s = run.summary
    assert run.stop_reason == 'goal'
    assert s['reached_goal'] and not s['collision']
    assert s['min_clearance_m'] > 0.0
    assert s['route']['map_clearance_m'] > 0.0
    assert s['route']['destination'] == 0
    np.testing.assert_allclose(s['route']['destination_pose'], scenario.destinations[0])
    assert s['final_position_error_m'] <= scenario.goal_tolerance['position_m']
    assert s['time_to_goal_s'] < scenario.time_limit_s


def test_robot_follows_the_route_at_mission_speed(scenario, run):
    pose = run.arrays['pose']
    v = run.arrays['body_twist'][:, 0]
    e = run.summary['route']['cross_track_m']  # distance to the path followed at each tick
    assert e['median'] < 0.5 and e['max'] < 2.5  # on the route except when avoiding
    assert np.percentile(v, 50) > 1.3  # mostly at the 1.5 m/s limit
    moved = float(np.hypot(*np.diff(pose[:, :2], axis=0).T).sum())
    assert moved > 0.95 * run.summary['route']['initial_path_length_m']
    # both static obstacles were drawn into the cost grid and the route went round them
    assert run.summary['route']['obstacles_drawn'] == 2
    assert {ev['reason'] for ev in run.summary['route']['replan_events']} >= {'blocked'}


def _with(scenario_dict_changes, tmp_path):
    data = yaml.safe_load(scenario_path('large_map').read_text())
    data.update(scenario_dict_changes)
    data['map'] = str(scenario_path('large_map').parent.parent / 'maps' / 'campus.yaml')
    return validate_scenario_dict(data, 'large_map_bad', tmp_path / 'bad.yaml')


def test_destination_in_a_wall_is_rejected_naming_it(tmp_path):
    dest = [{'x': 475.0, 'y': 300.0}, {'x': 1.0, 'y': 300.0}]  # x = 1: the border wall
    sc = _with({'destinations': dest}, tmp_path)
    with pytest.raises(ConfigError, match=r'destinations\[1\].*obstacle'):
        Mission.from_scenario(sc)


def test_destination_off_the_map_is_rejected_naming_it(tmp_path):
    sc = _with({'destinations': [{'x': 2000.0, 'y': 300.0}], 'workspace': None}, tmp_path)
    with pytest.raises(ConfigError, match=r'destinations\[0\].*off the map'):
        Mission.from_scenario(sc)


def test_unreachable_destination_is_rejected_naming_it(scenario):
    grid = Mission.from_scenario(scenario).grid
    occ = grid.occupancy.copy()
    occ[290:311, 465:486] = OCCUPIED  # a closed 21 m box of wall around destination 0
    occ[292:309, 467:484] = 0
    boxed = OccupancyMap(occ, grid.resolution, grid.origin, 'boxed')
    cost = layered_cost(boxed, CostLayer(robot_radius=scenario.robot_radius))
    dest = np.array([[300.0, 500.0, 0.0], [475.0, 300.0, 0.0]])
    route = GlobalRoute(boxed, cost, dest)  # destination 1 is passable, but enclosed
    with pytest.raises(ConfigError, match=r'destinations\[1\].*not reachable'):
        Mission(route, scenario.start, scenario.robot_radius)


def test_map_that_does_not_parse_is_rejected_naming_the_file(tmp_path, scenario):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('image: broken.pgm\nresolution: 1.0\norigin: [0, 0, 0]\n')
    (tmp_path / 'broken.pgm').write_bytes(b'P5\n10 10\n255\n' + bytes(20))
    with pytest.raises(ConfigError, match='broken.pgm'):
        Mission.from_scenario(replace(scenario, map=bad))


def test_bad_route_setting_is_rejected_naming_field(scenario):
    with pytest.raises(ConfigError, match='RouteSettings.lookahead'):
        Mission.from_scenario(scenario, route={'lookahead': -1.0})
    with pytest.raises(ConfigError, match='margin'):
        Mission.from_scenario(scenario, cost_layer={'margin': math.nan})
