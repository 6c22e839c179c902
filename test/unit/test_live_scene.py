"""Live view, pure part: our arrays → Foxglove messages and JSON samples.

Messages are decoded back through their own protobuf schemas; the view's rules (decimation,
state source) are checked on an MCAP sink.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('foxglove')  # the live extra (./dev installs it)
from live_client import decode_message, protobuf_class  # noqa: E402

from ppc_ros.errors import ConfigError  # noqa: E402
from ppc_ros.geometry import quaternion_to_yaw  # noqa: E402
from ppc_ros.live import scene  # noqa: E402
from ppc_ros.live.view import CHANNELS, LiveSettings, LiveView  # noqa: E402


def test_robot_transform_carries_the_planar_pose():
    m = decode_message(scene.robot_transform(1_230_000_000, [1.5, -2.0, 2.5]))
    assert (m.timestamp.seconds, m.timestamp.nanos) == (1, 230_000_000)
    assert (m.parent_frame_id, m.child_frame_id) == ('odom', 'base_link')
    assert (m.translation.x, m.translation.y, m.translation.z) == (1.5, -2.0, 0.0)
    q = m.rotation
    assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(2.5, abs=1e-12)


def test_footprint_is_the_robot_disc_locked_to_base_link():
    m = decode_message(scene.footprint_scene(0, 0.3))
    (e,) = m.entities
    assert (e.frame_id, e.id, e.frame_locked) == ('base_link', 'robot', True)
    (cyl,) = e.cylinders
    assert (cyl.size.x, cyl.size.y) == pytest.approx((0.6, 0.6))
    (outline,) = e.lines
    r = [math.hypot(p.x, p.y) for p in outline.points]
    assert len(r) == scene.CIRCLE_POINTS and np.allclose(r, 0.3)
    assert e.arrows[0].shaft_length > 0


def test_obstacles_get_discs_and_constant_velocity_tracks_over_the_horizon():
    obs = np.array([[1.0, 2.0, 0.4, -0.2, 0.2], [3.0, 0.0, 0.0, 0.0, 0.5]])
    m = decode_message(scene.obstacle_scene(2_000_000_000, obs, [7, 9], horizon_s=1.9,
                                            stage_s=0.1))
    assert [d.type for d in m.deletions] == [1]  # ALL: the previous obstacles go
    assert [e.id for e in m.entities] == ['obstacle/7', 'obstacle/9']
    for e, (x, y, vx, vy, r) in zip(m.entities, obs, strict=True):
        (cyl,) = e.cylinders
        assert (cyl.pose.position.x, cyl.pose.position.y) == (x, y)
        assert (cyl.size.x, cyl.size.y) == pytest.approx((2 * r, 2 * r))
        track, end_disc = e.lines
        pts = np.array([(p.x, p.y) for p in track.points])
        assert pts.shape == (20, 2)  # stages 0, 0.1, ..., 1.8 and the horizon 1.9 s
        np.testing.assert_allclose(pts[-1], (x + 1.9 * vx, y + 1.9 * vy), atol=1e-12)
        np.testing.assert_allclose(pts[10], (x + vx, y + vy), atol=1e-12)
        ring = np.array([(p.x, p.y) for p in end_disc.points])
        np.testing.assert_allclose(np.hypot(*(ring - pts[-1]).T), r, atol=1e-12)


def test_path_scene_draws_the_vertices_and_nothing_for_one_point():
    xy = np.array([[0.0, 0.0, 0.1], [1.0, 0.5, 0.2], [2.0, 2.0, 0.3]])
    m = decode_message(scene.path_scene(5, xy, 'plan'))
    (line,) = m.entities[0].lines
    np.testing.assert_array_equal([(p.x, p.y) for p in line.points], xy[:, :2])
    assert m.entities[0].frame_id == 'odom'
    assert not decode_message(scene.path_scene(5, xy[:1], 'plan')).entities[0].lines


def test_map_grid_keeps_rows_from_the_origin_and_int8_cells():
    occ = np.array([[0, 100, -1], [0, 0, 100]], dtype=np.int8)  # row 0 = lowest y
    m = decode_message(scene.map_grid(0, occ, 0.2, (-1.0, 3.0), frame='map'))
    assert (m.frame_id, m.column_count, m.row_stride, m.cell_stride) == ('map', 3, 3, 1)
    assert (m.cell_size.x, m.cell_size.y) == pytest.approx((0.2, 0.2))
    assert (m.pose.position.x, m.pose.position.y) == (-1.0, 3.0)
    (field,) = m.fields
    assert field.name == 'occupancy' and field.type == 2  # INT8
    np.testing.assert_array_equal(np.frombuffer(m.data, np.int8).reshape(2, 3), occ)
    with pytest.raises(ValueError, match='expected'):
        scene.map_grid(0, occ[0], 0.2, (0, 0))


def test_solver_sample_reports_no_solve_time_when_nothing_was_solved():
    s = scene.solver_sample(1_500_000_000, {'solve_time_ms': '2.5', 'iterations': '40',
                                            'residual': 'nan', 'status': 'converged',
                                            'solver_status': 'converged'})
    assert s == {'t': 1.5, 'solve_time_ms': 2.5, 'iterations': 40, 'residual': None,
                 'status': 'converged', 'solver_status': 'converged'}
    held = scene.solver_sample(0, {'solve_time_ms': '0.0', 'solver_status': 'not run'})
    assert held['solve_time_ms'] is None and held['iterations'] is None


@pytest.mark.parametrize('field, value', [
    ('port', 70000), ('robot_radius', 0.0), ('prediction_horizon', float('nan')),
    ('divider', 0), ('stage_period', -0.1), ('host', ''), ('port', True),
])
def test_bad_settings_name_the_field(field, value):
    with pytest.raises(ConfigError, match=f'LiveSettings.{field}'):
        LiveSettings(**{field: value})


def _recorded(view: LiveView, tmp_path, feed) -> dict[str, list]:
    """Run ``feed(view)`` with an MCAP sink on the view's context; decoded messages per topic."""
    import foxglove
    from mcap.reader import make_reader

    path = tmp_path / 'live.mcap'
    writer = foxglove.open_mcap(str(path), context=view.context)
    feed(view)
    writer.close()
    out: dict[str, list] = {}
    with path.open('rb') as f:
        for schema, channel, msg in make_reader(f).iter_messages():
            if channel.message_encoding == 'json':
                import json

                value = json.loads(msg.data)
            else:
                value = protobuf_class(schema.name, schema.data).FromString(msg.data)
            out.setdefault(channel.topic, []).append((msg.log_time, value))
    return out


def test_per_step_samples_are_decimated_and_odometry_wins_over_diagnostics(tmp_path):
    view = LiveView(LiveSettings(divider=5), serve=False)
    plant = [(0, 'plant', {'x': '9', 'y': '9', 'theta': '0', 'vx': '0', 'vy': '0', 'wz': '0'})]

    def feed(v):
        v.diagnostics(0, plant)  # before any /odom: the state comes from the plant's values
        for k in range(1, 21):
            v.odometry(k * 10_000_000, [0.01 * k, 0.0, 0.0], [1.0, 0.0, 0.0])
            v.wheel_torque(k * 10_000_000, [k, -k])
        v.diagnostics(200_000_000, plant)  # after: ignored for the state
    got = _recorded(view, tmp_path, feed)
    tf = got['/live/tf']
    assert [t for t, _ in tf] == [0] + [k * 10_000_000 for k in (5, 10, 15, 20)]
    assert tf[0][1].translation.x == 9.0 and tf[-1][1].translation.x == pytest.approx(0.2)
    assert [s['right'] for _, s in got['/live/torque']] == [5, 10, 15, 20]
    assert len(got['/live/robot']) == 1  # the footprint once (again only for new clients)
    assert len(got['/live/diagnostics']) == 2
    assert set(got) <= set(CHANNELS)
