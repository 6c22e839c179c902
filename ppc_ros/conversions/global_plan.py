"""Occupancy maps ↔ ``nav_msgs/OccupancyGrid`` (/map) and polylines ↔ ``nav_msgs/Path``.

Wire format:

* ``/map``: ``info.resolution`` m/cell (a float32 field: 0.2 reads back as 0.2000000030),
  ``info.width``/``height`` = W/H cells,
  ``info.origin`` = (origin_x, origin_y, 0) with identity orientation, ``data`` row-major
  from the origin row (row 0 = lowest y), 0 free, 100 occupied, −1 unknown — the layout of
  :class:`ppc_ros.global_planning.grid.OccupancyMap`.
* ``/global_plan``: one PoseStamped per vertex (x, y, 0), orientation
  ``geometry.yaw_to_quaternion`` of the heading towards the next vertex; every pose carries
  the path's header (stamp and frame).
"""

from __future__ import annotations

import array
import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from numpy.typing import NDArray

from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns
from ppc_ros.errors import InputError
from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion

__all__ = ['occupancy_grid_msg', 'occupancy_grid_to_arrays', 'path_msg', 'path_to_arrays']


def occupancy_grid_msg(
    t_ns: int,
    occupancy: NDArray[np.int8],
    resolution: float,
    origin: tuple[float, float],
    frame_id: str = 'map',
) -> OccupancyGrid:
    """OccupancyGrid stamped ``t_ns`` (also ``info.map_load_time``) from an (H, W) int8 grid."""
    occ = np.asarray(occupancy)
    if occ.ndim != 2:
        raise InputError(f'occupancy: expected (H, W), got shape {occ.shape}')
    msg = OccupancyGrid()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.info.map_load_time = ns_to_stamp(t_ns)
    msg.info.resolution = float(resolution)
    msg.info.height, msg.info.width = (int(v) for v in occ.shape)
    msg.info.origin.position.x = float(origin[0])
    msg.info.origin.position.y = float(origin[1])
    msg.info.origin.orientation.w = 1.0
    msg.data = array.array('b', np.ascontiguousarray(occ, dtype=np.int8).tobytes())
    return msg


def occupancy_grid_to_arrays(
    msg: OccupancyGrid,
) -> tuple[int, NDArray[np.int8], float, tuple[float, float]]:
    """OccupancyGrid → ``(t_ns, occupancy (H, W) int8, resolution, (origin_x, origin_y))``.

    Raises:
        InputError: ``data`` length ≠ width·height, or a non-positive resolution.

    """
    h, w = int(msg.info.height), int(msg.info.width)
    data = np.asarray(msg.data, dtype=np.int8)
    if data.size != h * w:
        raise InputError(f'occupancy grid data: {data.size} cells, expected {h}x{w}')
    if not msg.info.resolution > 0:
        raise InputError(f'occupancy grid info.resolution: must be > 0, got '
                         f'{msg.info.resolution!r}')
    origin = (msg.info.origin.position.x, msg.info.origin.position.y)
    return stamp_to_ns(msg.header.stamp), data.reshape(h, w), float(msg.info.resolution), origin


def path_msg(
    t_ns: int, xy: NDArray[np.float64], headings: NDArray[np.float64], frame_id: str = 'map'
) -> Path:
    """Path stamped ``t_ns`` through the vertices ``xy`` (N, 2) m with ``headings`` (N,) rad."""
    xy = np.asarray(xy, dtype=np.float64)
    headings = np.asarray(headings, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or headings.shape != (len(xy),):
        raise InputError(f'path: expected xy (N, 2) and headings (N,), got {xy.shape} and '
                         f'{headings.shape}')
    msg = Path()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    poses = []
    for (x, y), th in zip(xy, headings, strict=True):
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x = float(x)
        ps.pose.position.y = float(y)
        q = yaw_to_quaternion(float(th))
        ps.pose.orientation.x, ps.pose.orientation.y = q[0], q[1]
        ps.pose.orientation.z, ps.pose.orientation.w = q[2], q[3]
        poses.append(ps)
    msg.poses = poses
    return msg


def path_to_arrays(msg: Path) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Path → ``(t_ns, xy (N, 2) m, headings (N,) rad)``.

    Raises:
        InputError: a non-finite position or a zero quaternion.

    """
    xy = np.empty((len(msg.poses), 2))
    th = np.empty(len(msg.poses))
    for i, ps in enumerate(msg.poses):
        p, q = ps.pose.position, ps.pose.orientation
        if not (math.isfinite(p.x) and math.isfinite(p.y)):
            raise InputError(f'path poses[{i}].position: must be finite, got ({p.x}, {p.y})')
        if q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
            raise InputError(f'path poses[{i}].orientation: zero quaternion')
        xy[i] = (p.x, p.y)
        th[i] = quaternion_to_yaw(q.x, q.y, q.z, q.w)
    return stamp_to_ns(msg.header.stamp), xy, th
