"""Obstacle motion models against closed forms, finite differences and arc-length truth."""

import math

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.obstacles import (
    ArcObstacle,
    LinearObstacle,
    SplineObstacle,
    StaticObstacle,
    WeaveObstacle,
    load_obstacles,
    obstacle_array,
    obstacle_ids,
)
from ppc_ros.scenario import validate_obstacles

TIMES = np.linspace(-3.0, 40.0, 977)

SPECS = {
    'static': {'type': 'static', 'position': [1.0, -2.0]},
    'linear': {'type': 'linear', 'start': [3.5, 1.5], 'heading_deg': 180.0, 'speed': 0.4},
    'arc_ccw': {
        'type': 'arc', 'center': [1.5, 2.0], 'radius': 1.0, 'speed': 0.3,
        'start_angle_deg': 164.0, 'direction': 'ccw',
    },
    'arc_cw': {
        'type': 'arc', 'center': [0.0, 0.0], 'radius': 2.0, 'speed': 0.5,
        'start_angle_rad': 0.3, 'direction': 'cw',
    },
    'weave': {
        'type': 'weave', 'start': [3.8, 3.0], 'heading_deg': 200.0, 'speed': 0.25,
        'amplitude': 0.3, 'wavelength': 1.5,
    },
    'spline': {
        'type': 'spline', 'waypoints': [[0, 0], [1, 1], [2, 0], [3, 2], [2.5, 3]], 'speed': 0.5,
    },
    'spline_loop': {
        'type': 'spline', 'waypoints': [[1.8, 3.2], [2.8, 2.6], [2.2, 1.6], [1.2, 2.2]],
        'speed': 0.2, 'loop': True,
    },
}


def one(motion, radius=0.2, oid=7):
    return load_obstacles(validate_obstacles([{'id': oid, 'radius': radius, 'motion': motion}]))[0]


def states(ob, times=TIMES):
    return np.array([ob.state(float(t)) for t in times])


@pytest.mark.parametrize('name', sorted(SPECS))
def test_velocity_is_the_time_derivative(name):
    ob = one(SPECS[name])
    h = 1e-5
    for t in TIMES:
        x, y, vx, vy, r = ob.state(float(t))
        p_plus = np.array(ob.state(float(t) + h)[:2])
        p_minus = np.array(ob.state(float(t) - h)[:2])
        fd = (p_plus - p_minus) / (2 * h)
        if name == 'spline' and not (h < 0.5 * t < ob.length - h):
            continue  # the one-shot spline starts/stops there (velocity jumps)
        assert fd == pytest.approx([vx, vy], abs=1e-7), f'{name} at t={t}'
        assert r == 0.2


def test_static_and_linear_closed_forms():
    s = states(one(SPECS['static']))
    assert np.all(s[:, :2] == [1.0, -2.0]) and np.all(s[:, 2:4] == 0.0)
    lin = one(SPECS['linear'])
    s = states(lin)
    want = np.c_[3.5 - 0.4 * TIMES, 1.5 + 0.4 * math.sin(math.pi) * TIMES]
    np.testing.assert_allclose(s[:, :2], want, atol=1e-12)
    np.testing.assert_allclose(s[:, 2:4], [[-0.4, 0.4 * math.sin(math.pi)]] * len(TIMES))
    assert isinstance(lin, LinearObstacle) and lin.id == 7


def test_heading_degrees_equal_radians():
    deg = one({'type': 'linear', 'start': [4.0, 0.0], 'heading_deg': 135.0, 'speed': 0.35})
    rad = one({'type': 'linear', 'start': [4.0, 0.0], 'heading_rad': 0.75 * math.pi, 'speed': 0.35})
    np.testing.assert_array_equal(states(deg), states(rad))
    # (4, 0) heading 135° at 0.35 m/s: after 10 s it moved 3.5 m up-left
    x, y = deg.state(10.0)[:2]
    assert (x, y) == pytest.approx((4.0 - 3.5 / math.sqrt(2), 3.5 / math.sqrt(2)), abs=1e-12)


@pytest.mark.parametrize('name', ['arc_ccw', 'arc_cw'])
def test_arc_circle_speed_and_direction(name):
    m = SPECS[name]
    ob = one(m)
    assert isinstance(ob, ArcObstacle)
    s = states(ob)
    c = np.array(m['center'])
    np.testing.assert_allclose(np.linalg.norm(s[:, :2] - c, axis=1), m['radius'], atol=1e-12)
    np.testing.assert_allclose(np.hypot(s[:, 2], s[:, 3]), m['speed'], atol=1e-12)
    rel = s[:, :2] - c
    ang_mom = rel[:, 0] * s[:, 3] - rel[:, 1] * s[:, 2]
    sign = 1.0 if m['direction'] == 'ccw' else -1.0
    np.testing.assert_allclose(ang_mom, sign * m['radius'] * m['speed'], atol=1e-12)
    phi0 = math.radians(m['start_angle_deg']) if 'start_angle_deg' in m else m['start_angle_rad']
    start = c + m['radius'] * np.array([math.cos(phi0), math.sin(phi0)])
    assert ob.state(0.0)[:2] == pytest.approx(start, abs=1e-12)
    period = 2 * math.pi * m['radius'] / m['speed']
    assert ob.state(1.3 + period)[:2] == pytest.approx(ob.state(1.3)[:2], abs=1e-12)


def test_weave_lateral_offset_and_progress():
    m = SPECS['weave']
    ob = one(m)
    assert isinstance(ob, WeaveObstacle)
    s = states(ob)
    psi = math.radians(m['heading_deg'])
    u = np.array([math.cos(psi), math.sin(psi)])
    n = np.array([-u[1], u[0]])
    rel = s[:, :2] - np.array(m['start'])
    a = m['speed'] * TIMES
    np.testing.assert_allclose(rel @ u, a, atol=1e-12)
    lateral = m['amplitude'] * np.sin(2 * math.pi * a / m['wavelength'])
    np.testing.assert_allclose(rel @ n, lateral, atol=1e-12)


def polyline_length(points):
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


@pytest.mark.parametrize('name', ['spline', 'spline_loop'])
def test_spline_constant_speed_through_waypoints(name):
    m = SPECS[name]
    ob = one(m)
    assert isinstance(ob, SplineObstacle)
    duration = ob.length / m['speed']
    t = np.linspace(1e-6, duration - 1e-6, 20001)
    s = states(ob, t)
    np.testing.assert_allclose(np.hypot(s[:, 2], s[:, 3]), m['speed'], rtol=1e-5)
    # independent arc length: the dense polyline through the positions
    closed = np.vstack([s[:, :2], s[:1, :2]]) if m.get('loop') else s[:, :2]
    assert polyline_length(closed) == pytest.approx(ob.length, rel=1e-6)
    # the path passes through every waypoint
    for wp in m['waypoints']:
        assert np.min(np.linalg.norm(s[:, :2] - wp, axis=1)) < 1e-3 * m['speed'] * 2
    assert s[0, :2] == pytest.approx(m['waypoints'][0], abs=1e-5)


def test_spline_one_shot_holds_the_ends_and_loop_repeats():
    ob = one(SPECS['spline'])
    end = ob.length / 0.5
    assert ob.state(end + 5.0) == (2.5, 3.0, 0.0, 0.0, 0.2)
    assert ob.state(-1.0)[:4] == (0.0, 0.0, 0.0, 0.0)
    loop = one(SPECS['spline_loop'])
    period = loop.length / 0.2
    for t in (0.3, 7.7, 19.0):
        assert loop.state(t + period) == pytest.approx(loop.state(t), abs=1e-9)


def test_collinear_spline_is_the_straight_line():
    ob = one({'type': 'spline', 'waypoints': [[0, 0], [1, 1], [3, 3]], 'speed': 1.0})
    assert ob.length == pytest.approx(3 * math.sqrt(2), rel=1e-9)
    x, y, vx, vy, _ = ob.state(2.0)
    assert (x, y) == pytest.approx((math.sqrt(2), math.sqrt(2)), abs=1e-9)
    assert (vx, vy) == pytest.approx((1 / math.sqrt(2), 1 / math.sqrt(2)), abs=1e-9)


def test_obstacle_array_matches_state_and_fills_out():
    obs = load_obstacles(validate_obstacles(
        [{'id': i, 'radius': 0.1 + 0.05 * i, 'motion': SPECS[k]} for i, k in enumerate(SPECS)]
    ))
    for t in (0.0, 2.5, 31.0):
        arr = obstacle_array(obs, t)
        assert arr.shape == (len(SPECS), 5) and arr.dtype == np.float64
        np.testing.assert_array_equal(arr, [ob.state(t) for ob in obs])
    out = np.full((len(SPECS), 5), np.nan)
    assert obstacle_array(obs, 4.0, out) is out
    np.testing.assert_array_equal(out, obstacle_array(obs, 4.0))
    np.testing.assert_array_equal(obstacle_ids(obs), np.arange(len(SPECS), dtype=np.uint32))
    assert obstacle_array([], 1.0).shape == (0, 5)
    assert isinstance(obs[0], StaticObstacle)


@pytest.mark.parametrize(
    ('motion', 'where'),
    [
        ({'type': 'linear', 'start': [0, 0], 'heading_deg': 0, 'speed': -1.0}, 'motion.speed'),
        ({'type': 'arc', 'center': [0, 0], 'radius': 0.0, 'speed': 1.0, 'start_angle_deg': 0},
         'motion.radius'),
        ({'type': 'weave', 'start': [0, 0], 'heading_deg': 0, 'speed': 1, 'amplitude': 1,
          'wavelength': float('nan')}, 'motion.wavelength'),
        ({'type': 'spline', 'waypoints': [[0, 0], [0, 0], [1, 1]], 'speed': 1},
         'motion.waypoints[1]'),
        ({'type': 'spline', 'waypoints': [[0, 0], [1, 1]], 'speed': 1, 'loop': True},
         'motion.waypoints'),
        ({'type': 'teleport', 'position': [0, 0]}, 'motion.type'),
    ],
)
def test_validation_names_the_key(motion, where):
    specs = [{'id': 1, 'radius': 0.2, 'motion': SPECS['static']},
             {'id': 2, 'radius': 0.2, 'motion': motion}]
    with pytest.raises(ConfigError, match=r'obstacles\[1\]\.' + where.replace('[', r'\[')
                       .replace(']', r'\]').replace('.', r'\.')):
        load_obstacles(validate_obstacles(specs))


def test_load_obstacles_rejects_an_unvalidated_spec():
    # the models take the normalised form (radians keys); a raw scenario spec is named
    raw = [{'id': 1, 'radius': 0.2, 'motion': SPECS['static']},
           {'id': 2, 'radius': 0.2, 'motion': SPECS['linear']}]
    with pytest.raises(ConfigError, match=r'obstacles\[1\]: not a validated .*heading_rad.*'
                       r'validate_obstacles'):
        load_obstacles(raw)
    assert len(load_obstacles(validate_obstacles(raw))) == 2
