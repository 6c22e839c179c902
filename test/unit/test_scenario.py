"""Scenario loader: shipped files, SPEC §7 numbers, and rejection of bad files by key path."""

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from ppc_ros.errors import ConfigError
from ppc_ros.obstacles import load_obstacles, obstacle_array
from ppc_ros.resources import scenario_dir
from ppc_ros.scenario import (
    Scenario,
    initial_obstacle_position,
    list_scenarios,
    load_scenario,
    validate_obstacles,
    validate_scenario_dict,
)

REQUIRED = ['paper_linear', 'paper_nonlinear', 'paper_static', 'crossing_traffic',
            'forced_reverse']


def test_required_scenarios_are_shipped():
    assert set(REQUIRED) <= set(list_scenarios())


@pytest.mark.parametrize('name', list_scenarios())
def test_every_shipped_scenario_loads(name):
    sc = load_scenario(name)
    assert isinstance(sc, Scenario) and sc.name == name
    assert sc.path == scenario_dir() / f'{name}.yaml'
    assert len(load_obstacles(sc.obstacles)) == len(sc.obstacles)


@pytest.mark.parametrize('name', REQUIRED)
def test_small_scenarios_use_the_paper_geometry(name):
    sc = load_scenario(name)
    assert sc.start.shape == (3,) and sc.goal.shape == (3,)
    assert not sc.start.flags.writeable
    assert sc.robot_radius == 0.3 and sc.time_limit_s > 0
    assert sc.workspace == (-0.5, 3.5, -0.5, 4.5)
    obs = load_obstacles(sc.obstacles)
    assert len(obs) == len(sc.obstacles) > 0
    # the robot starts clear of every obstacle
    a = obstacle_array(obs, 0.0)
    clearance = np.hypot(a[:, 0] - sc.start[0], a[:, 1] - sc.start[1]) - a[:, 4] - sc.robot_radius
    assert clearance.min() > 0.1
    assert sc.goal_tolerance['position_m'] > 0 and 0 < sc.goal_tolerance['heading_rad'] < 1
    dynamic = any(o['motion']['type'] != 'static' for o in sc.obstacles)
    assert sc.planner == {'horizon': 19 if dynamic else 14}
    assert sc.disturbance['profile'] == ('pwl' if dynamic else 'paper')


def test_shipped_disturbances_build():
    from ppc_ros.plant.disturbance import disturbance_from_spec

    for name in REQUIRED:
        dist = disturbance_from_spec(load_scenario(name).disturbance)
        assert np.all(np.isfinite(dist.eval(3.0)))


def test_paper_linear_matches_spec_section_7():
    sc = load_scenario('paper_linear')
    np.testing.assert_array_equal(sc.start, [0, 0, 0])
    np.testing.assert_array_equal(sc.goal, [3, 4, 0])
    paper = {(3.5, 1.5): (180.0, 0.40), (4.0, 0.0): (135.0, 0.35), (3.0, 4.0): (255.0, 0.10)}
    seen = 0
    for spec in sc.obstacles:
        assert spec['radius'] == 0.2 and spec['motion']['type'] == 'linear'
        key = spec['motion']['start']
        if key in paper:
            heading, speed = paper[key]
            assert spec['motion']['heading_rad'] == pytest.approx(math.radians(heading))
            assert spec['motion']['speed'] == speed
            seen += 1
    assert seen == 3 and len(sc.obstacles) == 4


def test_forced_reverse_starts_moving():
    assert load_scenario('forced_reverse').plant == {'initial_velocity': (0.3, 0.0)}


def test_load_by_path_and_unknown_name(tmp_path):
    src = scenario_dir() / 'paper_static.yaml'
    dst = tmp_path / 'my_case.yaml'
    data = yaml.safe_load(src.read_text())
    del data['name']
    dst.write_text(yaml.safe_dump(data))
    sc = load_scenario(str(dst))
    assert sc.name == 'my_case' and sc.path == dst
    with pytest.raises(ConfigError, match='unknown scenario .nope.*paper_linear'):
        load_scenario('nope')
    with pytest.raises(ConfigError, match='does not exist'):
        load_scenario(tmp_path / 'missing.yaml')


def test_theta_units():
    base = yaml.safe_load((scenario_dir() / 'paper_static.yaml').read_text())
    a = copy.deepcopy(base)
    a['goal'] = {'x': 3.0, 'y': 4.0, 'theta_deg': 90.0}
    b = copy.deepcopy(base)
    b['goal'] = {'x': 3.0, 'y': 4.0, 'theta_rad': math.pi / 2}
    assert validate_scenario_dict(a, 'a').goal[2] == validate_scenario_dict(b, 'b').goal[2]
    c = copy.deepcopy(base)
    c['goal'] = {'x': 3.0, 'y': 4.0}
    assert validate_scenario_dict(c, 'c').goal[2] == 0.0


def test_validation_is_idempotent():
    for name in REQUIRED:
        specs = load_scenario(name).obstacles
        assert validate_obstacles(specs) == specs


def _base():
    return yaml.safe_load((scenario_dir() / 'paper_linear.yaml').read_text())


def _set(d, path, value):
    keys = re.findall(r'[^.\[\]]+', path)
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d[k]
    last = keys[-1]
    if value is _DELETE:
        del d[last]
    elif last.isdigit():
        d[int(last)] = value
    else:
        d[last] = value


_DELETE = object()
NAN = float('nan')
INF = float('inf')

# (key path to change, new value, regex the message must contain besides the file name)
BAD = [
    ('colour', 'red', r'<top level>: unknown key\(s\) colour'),
    ('goal', _DELETE, r'missing required key\(s\) goal'),
    ('robot_radius', -0.3, r'robot_radius: must be > 0, got -0\.3'),
    ('robot_radius', NAN, r'robot_radius: must be finite, got nan'),
    ('start.x', INF, r'start\.x: must be finite, got inf'),
    ('start.x', 'zero', r"start\.x: expected a number, got 'zero'"),
    ('start.x', True, r'start\.x: expected a number, got True'),
    ('start.z', 1.0, r'start: unknown key\(s\) z'),
    ('goal.theta_rad', 0.0, r'goal: give exactly one of theta_deg, theta_rad'),
    ('time_limit_s', 0.0, r'time_limit_s: must be > 0, got 0\.0'),
    ('obstacles[2].radius', -0.2, r'obstacles\[2\]\.radius: must be > 0, got -0\.2'),
    ('obstacles[2].motion.speed', NAN, r'obstacles\[2\]\.motion\.speed: must be finite, got nan'),
    ('obstacles[2].motion.speed', -0.1, r'obstacles\[2\]\.motion\.speed: must be >= 0, got -0\.1'),
    ('obstacles[1].motion.start', [1.0], r'obstacles\[1\]\.motion\.start: expected a list of 2'),
    ('obstacles[1].motion.start[0]', INF, r'obstacles\[1\]\.motion\.start\[0\]: must be finite'),
    ('obstacles[0].motion.heading_deg', _DELETE,
     r'obstacles\[0\]\.motion: give exactly one of heading_deg, heading_rad, got neither'),
    ('obstacles[0].motion.heading', 3.0, r'obstacles\[0\]\.motion: unknown key\(s\) heading'),
    ('obstacles[0].motion.type', 'orbit',
     r"obstacles\[0\]\.motion\.type: expected one of .*'orbit'"),
    ('obstacles[3].id', 1, r'obstacles\[3\]\.id: duplicates the id of obstacles\[0\], got 1'),
    ('obstacles[3].id', -4, r'obstacles\[3\]\.id: expected an integer in \[0, 4294967295\]'),
    ('obstacles[3].shape', 'box', r'obstacles\[3\]: unknown key\(s\) shape'),
    ('obstacles', {}, r'obstacles: expected a list of obstacles'),
    ('workspace.x_max', -1.0, r'workspace\.x_max: must be > x_min = -0\.5, got -1\.0'),
    ('workspace.x_min', 0.1, r'start: robot \(radius 0\.3 m\) must lie inside the workspace'),
    ('disturbance.profile', 'storm', r"disturbance\.profile: expected one of .*'storm'"),
    ('disturbance.torque_amplitude', NAN, r'disturbance\.torque_amplitude: must be finite'),
    ('disturbance.gust', 1.0, r'disturbance\.gust'),
    ('planner.horizon', INF, r'planner\.horizon: must be finite'),
    ('planner.bogus', 1, r'planner: .*bogus'),
    ('controller', {'k_x': -1.0}, r'controller: .*k_x.*-1'),
    ('plant', {'initial_speed': 1.0}, r'plant: unknown key\(s\) initial_speed'),
    ('plant', {'params': {'m': -1.0}}, r'plant\.params: .*VehicleParams\.m'),
    ('goal_tolerance', {'position_m': 0.0}, r'goal_tolerance\.position_m: must be > 0'),
]


@pytest.mark.parametrize(('path', 'value', 'message'), BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios_are_rejected_naming_file_key_and_value(tmp_path, path, value, message):
    data = _base()
    _set(data, path, value)
    f = tmp_path / 'bad.yaml'
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_scenario(f)
    text = str(info.value)
    assert text.startswith(f'{f}: '), text
    assert re.search(message, text), text


def test_duplicate_yaml_key_and_bad_yaml(tmp_path):
    f = tmp_path / 'dup.yaml'
    f.write_text((scenario_dir() / 'paper_linear.yaml').read_text() + '\ntime_limit_s: 5.0\n')
    with pytest.raises(ConfigError, match=r"dup\.yaml: line \d+: duplicate key 'time_limit_s'"):
        load_scenario(f)
    g = tmp_path / 'broken.yaml'
    g.write_text('start: {x: 0\n')
    with pytest.raises(ConfigError, match=r'broken\.yaml: not valid YAML'):
        load_scenario(g)
    h = tmp_path / 'list.yaml'
    h.write_text('- 1\n- 2\n')
    with pytest.raises(ConfigError, match=r'list\.yaml: <top level>: expected a mapping'):
        load_scenario(h)


def test_the_documented_example_loads(tmp_path):
    doc = (Path(__file__).resolve().parents[2] / 'docs' / 'scenarios.md').read_text()
    example = doc.split('## Example', 1)[1].split('```yaml\n', 1)[1].split('```', 1)[0]
    f = tmp_path / 'example.yaml'
    f.write_text(example)
    sc = load_scenario(f)
    assert sc.name == 'my_case' and len(load_obstacles(sc.obstacles)) == 2
    assert sc.goal_tolerance == {'position_m': 0.05, 'heading_rad': pytest.approx(math.pi / 18)}


def test_destinations_and_map(tmp_path):
    data = _base()
    del data['goal']
    data['destinations'] = [{'x': 3.0, 'y': 4.0, 'theta_deg': 90}, {'x': 1.0, 'y': 4.0}]
    data['map'] = 'grid.pgm'
    (tmp_path / 'grid.pgm').write_bytes(b'P5 1 1 255\n\0')
    f = tmp_path / 'big.yaml'
    f.write_text(yaml.safe_dump(data))
    sc = load_scenario(f)
    assert len(sc.destinations) == 2 and sc.map == tmp_path / 'grid.pgm'
    np.testing.assert_array_equal(sc.goal, [3.0, 4.0, math.pi / 2])
    small = load_scenario('paper_linear')
    assert small.destinations == () and small.map is None
    data['map'] = 'missing.pgm'
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"map: no such map file .*got 'missing.pgm'"):
        load_scenario(f)
    data['map'] = 'grid.pgm'
    data['destinations'][1]['x'] = 9.0
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r'destinations\[1\]: robot .* inside the workspace'):
        load_scenario(f)


def test_route_and_cost_layer_sections(tmp_path):
    data = _base()
    data['route'] = {'lookahead': 6.0, 'corridor': 3.0}
    data['cost_layer'] = {'margin': 0.4}
    f = tmp_path / 'mission.yaml'
    f.write_text(yaml.safe_dump(data))
    sc = load_scenario(f)
    assert sc.route == {'lookahead': 6.0, 'corridor': 3.0} and sc.cost_layer == {'margin': 0.4}
    assert load_scenario('large_map').route == {}
    data['route'] = {'lookahead': 0.0}
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError,
                       match=r'route: RouteSettings.lookahead: expected a number in \[0.1, 100\]'):
        load_scenario(f)
    data['route'] = {'look_ahead': 4.0}
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match='route: RouteSettings: unknown key.*look_ahead'):
        load_scenario(f)


# --- feasibility at t = 0: start clear of every obstacle, goal clear of static ones --------

# one spec per motion type whose disc centre at t = 0 is (1.0, 1.0)
_AT_1_1 = {
    'static': {'type': 'static', 'position': [1.0, 1.0]},
    'linear': {'type': 'linear', 'start': [1.0, 1.0], 'heading_deg': 30.0, 'speed': 0.3},
    'arc': {'type': 'arc', 'center': [0.0, 1.0], 'radius': 1.0, 'speed': 0.3,
            'start_angle_deg': 0.0, 'direction': 'cw'},
    'weave': {'type': 'weave', 'start': [1.0, 1.0], 'heading_deg': 90.0, 'speed': 0.2,
              'amplitude': 0.3, 'wavelength': 1.0},
    'spline': {'type': 'spline', 'waypoints': [[1.0, 1.0], [2.0, 1.5], [3.0, 1.0]],
               'speed': 0.2},
    'spline_loop': {'type': 'spline', 'waypoints': [[1.0, 1.0], [2.0, 1.5], [2.0, 0.5]],
                    'speed': 0.2, 'loop': True},
}


def _with_obstacle(motion, start=(0.0, 0.0), goal=(3.0, 4.0), radius=0.2, oid=7):
    data = _base()
    data['start'] = {'x': start[0], 'y': start[1]}
    data['goal'] = {'x': goal[0], 'y': goal[1]}
    data['obstacles'].append({'id': oid, 'radius': radius, 'motion': copy.deepcopy(motion)})
    return data


def _load(tmp_path, data, name='case.yaml'):
    f = tmp_path / name
    f.write_text(yaml.safe_dump(data))
    return f, load_scenario(f)


@pytest.mark.parametrize('kind', sorted(_AT_1_1))
def test_initial_position_matches_the_motion_model(kind):
    spec = validate_obstacles([{'id': 1, 'radius': 0.2, 'motion': _AT_1_1[kind]}])[0]
    model = load_obstacles([spec])[0]
    x, y = initial_obstacle_position(spec)
    assert (x, y) == pytest.approx((1.0, 1.0), abs=1e-12)
    assert model.state(0.0)[:2] == pytest.approx((x, y), abs=1e-9)


@pytest.mark.parametrize('name', list_scenarios())
def test_initial_positions_match_the_models_for_shipped_scenarios(name):
    specs = load_scenario(name).obstacles
    a = obstacle_array(load_obstacles(specs), 0.0)
    closed = np.array([initial_obstacle_position(s) for s in specs])
    np.testing.assert_allclose(closed, a[:, :2], atol=1e-9)


@pytest.mark.parametrize('kind', sorted(_AT_1_1))
def test_start_inside_an_obstacle_at_t0_is_rejected_for_every_motion(tmp_path, kind):
    # robot 0.3 + obstacle 0.2 = 0.5 m; the start is 0.4 m from the centre (1, 1)
    data = _with_obstacle(_AT_1_1[kind], start=(1.4, 1.0))
    with pytest.raises(ConfigError) as info:
        _load(tmp_path, data)
    text = str(info.value)
    assert text.startswith(f'{tmp_path / "case.yaml"}: start (1.4, 1) lies inside obstacle 7 '
                           'at t = 0 (distance 0.4 m < 0.5 m = robot 0.3 + obstacle 0.2'), text
    assert 'obstacles[4]' in text, text


def test_start_just_clear_or_touching_is_accepted(tmp_path):
    for x in (1.5, 1.6):  # touching (d = 0.5 m) and 0.1 m clear
        _, sc = _load(tmp_path, _with_obstacle(_AT_1_1['linear'], start=(x, 1.0)))
        assert sc.start[0] == x
    # a moving obstacle that is *later* where the robot starts is not a t = 0 overlap
    moving = {'type': 'linear', 'start': [1.0, 1.0], 'heading_deg': 180.0, 'speed': 0.5}
    _, sc = _load(tmp_path, _with_obstacle(moving, start=(0.0, 1.0)))
    assert len(sc.obstacles) == 5


def test_goal_inside_a_static_obstacle_is_rejected(tmp_path):
    data = _with_obstacle(_AT_1_1['static'], goal=(1.0, 1.3), radius=0.25)
    with pytest.raises(ConfigError) as info:
        _load(tmp_path, data)
    text = str(info.value)
    assert text.startswith(f'{tmp_path / "case.yaml"}: goal (1, 1.3) lies inside static '
                           'obstacle 7 (distance 0.3 m < 0.55 m = robot 0.3 + obstacle 0.25'), text


@pytest.mark.parametrize('kind', ['linear', 'arc', 'weave', 'spline', 'spline_loop'])
def test_goal_where_a_moving_obstacle_starts_is_accepted(tmp_path, kind):
    # paper_linear's obstacle 3 also starts on the goal; moving obstacles leave it
    _, sc = _load(tmp_path, _with_obstacle(_AT_1_1[kind], goal=(1.0, 1.0)))
    np.testing.assert_array_equal(sc.goal[:2], [1.0, 1.0])


def test_destination_inside_a_static_obstacle_is_rejected(tmp_path):
    data = _with_obstacle(_AT_1_1['static'])
    del data['goal']
    data['destinations'] = [{'x': 3.0, 'y': 4.0}, {'x': 1.1, 'y': 1.1}]
    with pytest.raises(ConfigError, match=r'case\.yaml: destinations\[1\] \(1\.1, 1\.1\) lies '
                                          r'inside static obstacle 7 \(distance 0\.141 m'):
        _load(tmp_path, data)
    data['destinations'].reverse()  # the goal defaults to destinations[0]: named as such
    with pytest.raises(ConfigError, match=r'case\.yaml: destinations\[0\] \(1\.1, 1\.1\)'):
        _load(tmp_path, data)
