"""Scenario loader: shipped files, SPEC §7 numbers, and rejection of bad files by key path."""

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from ppc_ros.errors import ConfigError
from ppc_ros.resources import scenario_dir
from ppc_ros.scenario import (
    Scenario,
    list_scenarios,
    load_scenario,
    validate_obstacles,
    validate_scenario_dict,
)
from sim_node.obstacles import load_obstacles, obstacle_array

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
    from sim_node.disturbance import disturbance_from_spec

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
