"""Obstacle PointCloud2 / MarkerArray conversions: exact round trip, tolerant parsing, errors."""

import math

import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker

from ppc_ros.conversions.obstacles import (
    POINT_STEP,
    obstacle_markers,
    obstacles_to_pointcloud,
    pointcloud_to_obstacles,
)
from ppc_ros.errors import InputError
from ppc_ros.geometry import quaternion_to_yaw

RNG = np.random.default_rng(3)
ARR = np.c_[RNG.normal(size=(6, 4)) * [3, 3, 0.4, 0.4], RNG.uniform(0.1, 0.5, 6)]
ARR[2, 2:4] = 0.0  # one at rest
IDS = np.array([4, 9, 0, 2**32 - 1, 17, 3], dtype=np.uint32)
T_NS = 12_345_678_901


def test_round_trip_is_exact_and_layout_is_documented():
    msg = obstacles_to_pointcloud(T_NS, ARR, IDS)
    assert msg.header.frame_id == 'odom'
    assert (msg.height, msg.width) == (1, 6)
    assert msg.point_step == POINT_STEP == 44 and msg.row_step == 44 * 6
    assert msg.is_dense and not msg.is_bigendian
    layout = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
    assert layout == [('x', 0, 8, 1), ('y', 8, 8, 1), ('vx', 16, 8, 1), ('vy', 24, 8, 1),
                      ('radius', 32, 8, 1), ('id', 40, 6, 1)]
    assert len(msg.data) == 44 * 6
    t_ns, arr, ids = pointcloud_to_obstacles(msg)
    assert t_ns == T_NS
    np.testing.assert_array_equal(arr, ARR)  # bit for bit
    np.testing.assert_array_equal(ids, IDS)
    assert ids.dtype == np.uint32 and arr.dtype == np.float64


def test_empty_cloud_round_trip():
    msg = obstacles_to_pointcloud(0, np.empty((0, 5)), np.empty(0, dtype=np.uint32), 'map')
    assert msg.width == 0 and len(msg.data) == 0
    t_ns, arr, ids = pointcloud_to_obstacles(msg, expected_frame='map')
    assert t_ns == 0 and arr.shape == (0, 5) and ids.shape == (0,)


def _foreign_cloud(bigendian=False, float_type='f8', row_pad=0):
    """A cloud as another publisher might write it: reordered fields, extras, padding."""
    e = '>' if bigendian else '<'
    fsize = int(float_type[1])
    ftype = PointField.FLOAT64 if float_type == 'f8' else PointField.FLOAT32
    names = ['intensity', 'id', 'radius', 'vy', 'vx', 'y', 'x']
    formats = [e + 'f4', e + 'u4'] + [e + float_type] * 5
    offsets = [0, 4] + [8 + k * fsize for k in range(5)]
    step = 8 + 5 * fsize + 4  # 4 bytes of padding at the end of each point
    dt = np.dtype({'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': step})
    height, width = 2, 3
    pts = np.zeros(6, dtype=dt)
    for k, n in enumerate(['x', 'y', 'vx', 'vy', 'radius']):
        pts[n] = ARR[:, k]
    pts['id'] = IDS
    pts['intensity'] = 7.0
    rows = pts.tobytes()
    data = b''.join(rows[i * width * step:(i + 1) * width * step] + b'\0' * row_pad
                    for i in range(height))
    msg = PointCloud2(height=height, width=width, is_bigendian=bigendian, point_step=step,
                      row_step=width * step + row_pad, is_dense=True, data=data)
    msg.header.frame_id = 'odom'
    msg.fields = [PointField(name='intensity', offset=0, datatype=PointField.FLOAT32, count=1),
                  PointField(name='id', offset=4, datatype=PointField.UINT32, count=1)]
    msg.fields += [PointField(name=n, offset=8 + k * fsize, datatype=ftype, count=1)
                   for k, n in enumerate(['radius', 'vy', 'vx', 'y', 'x'])]
    return msg


@pytest.mark.parametrize('bigendian', [False, True])
@pytest.mark.parametrize('row_pad', [0, 12])
def test_parser_tolerates_field_order_extras_padding_endianness(bigendian, row_pad):
    _, arr, ids = pointcloud_to_obstacles(_foreign_cloud(bigendian, row_pad=row_pad))
    np.testing.assert_array_equal(arr, ARR)
    np.testing.assert_array_equal(ids, IDS)


def test_parser_accepts_float32_fields():
    _, arr, _ = pointcloud_to_obstacles(_foreign_cloud(float_type='f4'))
    np.testing.assert_allclose(arr, ARR.astype(np.float32), rtol=0)


def _with_field(msg, name, **changes):
    for f in msg.fields:
        if f.name == name:
            for k, v in changes.items():
                setattr(f, k, v)
    return msg


def _nan_cloud():
    bad = ARR.copy()
    msg = obstacles_to_pointcloud(T_NS, bad, IDS)
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).copy()
    raw[44 * 4 + 8: 44 * 4 + 16] = np.frombuffer(np.float64(np.nan).tobytes(), np.uint8)
    msg.data = raw.tobytes()
    return msg


def _negative_radius_cloud():
    msg = obstacles_to_pointcloud(T_NS, ARR, IDS)
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).copy()
    raw[44 + 32: 44 + 40] = np.frombuffer(np.float64(-0.1).tobytes(), np.uint8)
    msg.data = raw.tobytes()
    return msg


def _good():
    return obstacles_to_pointcloud(T_NS, ARR, IDS)


def _frame(msg, frame):
    msg.header.frame_id = frame
    return msg


def _drop(msg, name):
    msg.fields = [f for f in msg.fields if f.name != name]
    return msg


def _truncate(msg):
    msg.data = bytes(msg.data)[:-1]
    return msg


BAD = [
    (lambda: _frame(_good(), 'base_link'), r"frame_id must be 'odom', got 'base_link'"),
    (lambda: _drop(_good(), 'vy'), r"field 'vy' missing"),
    (lambda: _frame(PointCloud2(), 'odom'), r"field 'x' missing \(fields: none\)"),
    (lambda: _with_field(_good(), 'radius', datatype=PointField.UINT8),
     r"field 'radius' must be FLOAT64 or FLOAT32, got UINT8"),
    (lambda: _with_field(_good(), 'id', datatype=PointField.FLOAT64),
     r"field 'id' must be UINT32, got FLOAT64"),
    (lambda: _with_field(_good(), 'x', count=2), r"field 'x' count must be 1, got 2"),
    (lambda: _with_field(_good(), 'id', offset=42), r"field 'id' at offset 42 .* point_step 44"),
    (lambda: _truncate(_good()), r'data has 263 bytes, header needs 264'),
    (_nan_cloud, r"point 4 field 'y' is nan"),
    (_negative_radius_cloud, r'point 1 radius must be >= 0, got -0\.1'),
]


@pytest.mark.parametrize(('make', 'message'), BAD, ids=[b[1][:30] for b in BAD])
def test_parser_rejects_malformed_clouds_naming_the_problem(make, message):
    with pytest.raises(InputError, match=message):
        pointcloud_to_obstacles(make())


def test_writer_rejects_bad_arrays():
    with pytest.raises(InputError, match=r'expected shape \(M, 5\), got \(6, 4\)'):
        obstacles_to_pointcloud(0, ARR[:, :4], IDS)
    with pytest.raises(InputError, match=r'ids: expected shape \(6,\), got \(5,\)'):
        obstacles_to_pointcloud(0, ARR, IDS[:5])
    bad = ARR.copy()
    bad[1, 0] = np.inf
    with pytest.raises(InputError, match='must be finite'):
        obstacles_to_pointcloud(0, bad, IDS)


def test_markers_deleteall_cylinders_and_velocity_arrows():
    ma = obstacle_markers(T_NS, ARR, IDS, frame_id='odom')
    first, rest = ma.markers[0], ma.markers[1:]
    assert first.action == Marker.DELETEALL
    cyl = [m for m in rest if m.type == Marker.CYLINDER]
    arrows = [m for m in rest if m.type == Marker.ARROW]
    assert [m.id for m in cyl] == IDS.astype(int).tolist()
    assert {m.ns for m in cyl} == {'obstacles'} and {m.ns for m in arrows} == {'obstacle_velocity'}
    assert len(arrows) == 5  # the obstacle at rest has none
    for m in cyl:
        k = IDS.tolist().index(m.id)
        assert (m.pose.position.x, m.pose.position.y) == (ARR[k, 0], ARR[k, 1])
        assert m.scale.x == m.scale.y == pytest.approx(2 * ARR[k, 4])
        assert m.header.frame_id == 'odom'
        assert m.header.stamp.sec == 12 and m.header.stamp.nanosec == 345_678_901
    for m in arrows:
        k = IDS.tolist().index(m.id)
        o = m.pose.orientation
        yaw = quaternion_to_yaw(o.x, o.y, o.z, o.w)
        assert yaw == pytest.approx(math.atan2(ARR[k, 3], ARR[k, 2]), abs=1e-12)
        assert m.scale.x == pytest.approx(math.hypot(ARR[k, 2], ARR[k, 3]))
