"""Obstacle arrays ↔ ``sensor_msgs/PointCloud2`` and ``visualization_msgs/MarkerArray``.

Wire layout of :func:`obstacles_to_pointcloud` (little-endian, height 1, dense):

======  =======  ======  =====================================
x       FLOAT64  0       position x in ``frame_id`` (m)
y       FLOAT64  8       position y (m)
vx      FLOAT64  16      velocity x (m/s)
vy      FLOAT64  24      velocity y (m/s)
radius  FLOAT64  32      disc radius (m)
id      UINT32   40      obstacle id
======  =======  ======  =====================================

``point_step`` = 44, ``row_step`` = 44·M; float64 keeps the in-process loop's values exactly.
:func:`pointcloud_to_obstacles` also reads other layouts (docs/system.md, "Code notes").
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Quaternion
from numpy.typing import NDArray
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker, MarkerArray

from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns
from ppc_ros.errors import InputError
from ppc_ros.geometry import yaw_to_quaternion

__all__ = [
    'FLOAT_FIELDS',
    'POINT_DTYPE',
    'POINT_STEP',
    'obstacle_markers',
    'obstacles_to_pointcloud',
    'pointcloud_to_obstacles',
]

FLOAT_FIELDS = ('x', 'y', 'vx', 'vy', 'radius')
POINT_STEP = 44
POINT_DTYPE = np.dtype(
    {
        'names': [*FLOAT_FIELDS, 'id'],
        'formats': ['<f8'] * 5 + ['<u4'],
        'offsets': [0, 8, 16, 24, 32, 40],
        'itemsize': POINT_STEP,
    }
)


def _fields() -> list[PointField]:
    # fresh objects per message: a message's fields must not alias another's
    out = [
        PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
        for k, n in enumerate(FLOAT_FIELDS)
    ]
    return [*out, PointField(name='id', offset=40, datatype=PointField.UINT32, count=1)]

_FLOAT_TYPES = {PointField.FLOAT64: 'f8', PointField.FLOAT32: 'f4'}
_TYPE_NAMES = {
    PointField.INT8: 'INT8',
    PointField.UINT8: 'UINT8',
    PointField.INT16: 'INT16',
    PointField.UINT16: 'UINT16',
    PointField.INT32: 'INT32',
    PointField.UINT32: 'UINT32',
    PointField.FLOAT32: 'FLOAT32',
    PointField.FLOAT64: 'FLOAT64',
}


def _check_array(obstacles: NDArray, ids: NDArray) -> tuple[NDArray, NDArray]:
    arr = np.asarray(obstacles, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 5:
        raise InputError(f'obstacles: expected shape (M, 5), got {arr.shape}')
    idx = np.asarray(ids)
    if idx.shape != (arr.shape[0],):
        raise InputError(f'ids: expected shape ({arr.shape[0]},), got {idx.shape}')
    if not np.isfinite(arr).all():
        raise InputError(f'obstacles: values must be finite, got {arr[~np.isfinite(arr).all(1)]}')
    if (arr[:, 4] < 0.0).any():
        raise InputError(f'obstacles: radius must be >= 0, got {arr[:, 4].tolist()}')
    if idx.size and (idx.min() < 0 or idx.max() > 2**32 - 1):
        raise InputError(f'ids: must fit in uint32, got {idx.tolist()}')
    return arr, idx.astype(np.uint32)


def obstacles_to_pointcloud(
    t_ns: int, obstacles: NDArray, ids: NDArray, frame_id: str = 'odom'
) -> PointCloud2:
    """(M, 5) array [x, y, vx, vy, r] + ids (M,) → PointCloud2 stamped ``t_ns``.

    Raises:
        InputError: wrong shapes, non-finite values, negative radius, id outside uint32.

    """
    arr, idx = _check_array(obstacles, ids)
    pts = np.zeros(arr.shape[0], dtype=POINT_DTYPE)
    for k, name in enumerate(FLOAT_FIELDS):
        pts[name] = arr[:, k]
    pts['id'] = idx
    msg = PointCloud2()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.height = 1
    msg.width = int(arr.shape[0])
    msg.fields = _fields()
    msg.is_bigendian = False
    msg.point_step = POINT_STEP
    msg.row_step = POINT_STEP * msg.width
    msg.is_dense = True
    msg.data = pts.tobytes()
    return msg


def pointcloud_to_obstacles(
    msg: PointCloud2, expected_frame: str | None = 'odom'
) -> tuple[int, NDArray[np.float64], NDArray[np.uint32]]:
    """PointCloud2 → (t_ns, (M, 5) array [x, y, vx, vy, r], ids (M,) uint32).

    Args:
        msg: the cloud; fields x, y, vx, vy, radius (FLOAT64/FLOAT32) and id (UINT32) in any
            order, extra fields ignored.
        expected_frame: reject clouds in another frame (None accepts any).

    Raises:
        InputError: wrong frame, a field missing / of the wrong type / count ≠ 1, a field
            outside ``point_step``, data shorter than the header says, non-finite values or a
            negative radius — naming the field and the value.

    """
    if expected_frame is not None and msg.header.frame_id != expected_frame:
        raise InputError(
            f'obstacles: frame_id must be {expected_frame!r}, got {msg.header.frame_id!r}'
        )
    by_name = {f.name: f for f in msg.fields}
    endian = '>' if msg.is_bigendian else '<'
    names, formats, offsets = [], [], []
    for name in (*FLOAT_FIELDS, 'id'):
        f = by_name.get(name)
        if f is None:
            raise InputError(
                f'obstacles: field {name!r} missing (fields: {sorted(by_name) or "none"})'
            )
        if name == 'id':
            code = 'u4' if f.datatype == PointField.UINT32 else None
        else:
            code = _FLOAT_TYPES.get(f.datatype)
        if code is None:
            want = 'UINT32' if name == 'id' else 'FLOAT64 or FLOAT32'
            got = _TYPE_NAMES.get(f.datatype, str(f.datatype))
            raise InputError(f'obstacles: field {name!r} must be {want}, got {got}')
        if f.count != 1:
            raise InputError(f'obstacles: field {name!r} count must be 1, got {f.count}')
        size = int(code[1])
        if f.offset + size > msg.point_step:
            raise InputError(
                f'obstacles: field {name!r} at offset {f.offset} (+{size}) exceeds point_step '
                f'{msg.point_step}'
            )
        names.append(name)
        formats.append(endian + code)
        offsets.append(f.offset)
    width, height = int(msg.width), int(msg.height)
    n = width * height
    if n and msg.row_step < msg.point_step * width:
        raise InputError(
            f'obstacles: row_step {msg.row_step} < point_step {msg.point_step} × width {width}'
        )
    need = msg.row_step * height
    data = msg.data  # array.array('B') from rclpy, bytes when built by hand
    if len(data) < need:
        raise InputError(f'obstacles: data has {len(data)} bytes, header needs {need}')
    t_ns = stamp_to_ns(msg.header.stamp)
    if n == 0:
        return t_ns, np.empty((0, 5)), np.empty(0, dtype=np.uint32)
    dtype = np.dtype(
        {'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': msg.point_step}
    )
    if msg.row_step == msg.point_step * width:
        pts = np.frombuffer(data, dtype=dtype, count=n)
    else:  # padded rows
        rows = np.frombuffer(data, dtype=np.uint8, count=need).reshape(height, msg.row_step)
        packed = rows[:, : msg.point_step * width].tobytes()
        pts = np.frombuffer(packed, dtype=dtype, count=n)
    arr = np.empty((n, 5))
    for k, name in enumerate(FLOAT_FIELDS):
        arr[:, k] = pts[name]
    bad = ~np.isfinite(arr)
    if bad.any():
        i, k = map(int, np.argwhere(bad)[0])
        raise InputError(f'obstacles: point {i} field {FLOAT_FIELDS[k]!r} is {float(arr[i, k])!r}')
    if (arr[:, 4] < 0.0).any():
        i = int(np.argmax(arr[:, 4] < 0.0))
        raise InputError(f'obstacles: point {i} radius must be >= 0, got {float(arr[i, 4])!r}')
    return t_ns, arr, pts['id'].astype(np.uint32)


def _yaw_quaternion(vx: float, vy: float) -> Quaternion:
    x, y, z, w = yaw_to_quaternion(math.atan2(vy, vx))
    return Quaternion(x=x, y=y, z=z, w=w)


def obstacle_markers(
    t_ns: int,
    obstacles: NDArray,
    ids: NDArray,
    frame_id: str = 'odom',
    height: float = 0.5,
    horizon_s: float = 1.0,
) -> MarkerArray:
    """MarkerArray for viewers: DELETEALL, then per obstacle a CYLINDER and a velocity ARROW.

    Marker ids are the obstacle ids (namespaces ``obstacles`` and ``obstacle_velocity``), so
    they are stable across messages; the leading DELETEALL removes obstacles that vanished.
    The cylinder's diameter is 2r (m) and height ``height`` (m); the arrow starts at the
    centre and has length |v|·``horizon_s`` (the distance covered in ``horizon_s`` seconds).
    Obstacles at rest get no arrow.
    """
    arr, idx = _check_array(obstacles, ids)
    stamp = ns_to_stamp(t_ns)
    clear = Marker(action=Marker.DELETEALL)
    clear.header.stamp = stamp
    clear.header.frame_id = frame_id
    markers = [clear]
    for (x, y, vx, vy, r), oid in zip(arr.tolist(), idx.tolist(), strict=True):
        cyl = Marker(ns='obstacles', id=int(oid), type=Marker.CYLINDER, action=Marker.ADD)
        cyl.header.stamp = stamp
        cyl.header.frame_id = frame_id
        cyl.pose.position.x, cyl.pose.position.y = x, y
        cyl.pose.position.z = 0.5 * height
        cyl.pose.orientation.w = 1.0
        cyl.scale.x = cyl.scale.y = max(2.0 * r, 1e-3)
        cyl.scale.z = height
        cyl.color.r, cyl.color.g, cyl.color.b, cyl.color.a = 0.9, 0.3, 0.1, 0.8
        markers.append(cyl)
        speed = math.hypot(vx, vy)
        if speed <= 0.0:
            continue
        arrow = Marker(ns='obstacle_velocity', id=int(oid), type=Marker.ARROW, action=Marker.ADD)
        arrow.header.stamp = stamp
        arrow.header.frame_id = frame_id
        arrow.pose.position.x, arrow.pose.position.y = x, y
        arrow.pose.position.z = height
        arrow.pose.orientation = _yaw_quaternion(vx, vy)
        arrow.scale.x = speed * horizon_s
        arrow.scale.y = arrow.scale.z = 0.05
        arrow.color.r, arrow.color.g, arrow.color.b, arrow.color.a = 1.0, 1.0, 0.0, 1.0
        markers.append(arrow)
    return MarkerArray(markers=markers)
