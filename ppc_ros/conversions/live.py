"""Serialised messages of the live topics → arrays → :class:`ppc_ros.live.view.LiveView`.

One function, :func:`feed`, for both sources of the live view: the live node's raw DDS
subscriptions and ``ppc-bag play --live`` (the bag's recorded bytes). The per-step and
stamped types go through the struct CDR readers (``conversions.state``, ``wrench``,
``trajectory``, ``cdr.diagnostics``); the point cloud, path and map through the rosbags
typestore and the message converters that accept its messages (``pointcloud_to_obstacles``,
``path_to_arrays``, ``occupancy_grid_to_arrays``). Malformed data raises ``InputError`` (or
``ValueError``/``struct.error`` from the typestore) naming the topic.
"""

from __future__ import annotations

import struct

from ppc_ros.conversions import cdr
from ppc_ros.conversions.global_plan import occupancy_grid_to_arrays, path_to_arrays
from ppc_ros.conversions.obstacles import pointcloud_to_obstacles
from ppc_ros.conversions.state import odometry_cdr_to_arrays
from ppc_ros.conversions.trajectory import trajectory_cdr_to_arrays
from ppc_ros.conversions.wrench import body_wrench_from_cdr, wheel_torques_from_cdr
from ppc_ros.errors import InputError
from ppc_ros.model import VehicleParams

__all__ = ['LIVE_TOPICS', 'PER_STEP_TOPICS', 'feed']

# ROS topic → type of every topic the live view draws
LIVE_TOPICS: dict[str, str] = {
    '/odom': 'nav_msgs/msg/Odometry',
    '/wheel_torque': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    '/obstacles': 'sensor_msgs/msg/PointCloud2',
    '/reference_trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/global_plan': 'nav_msgs/msg/Path',
    '/map': 'nav_msgs/msg/OccupancyGrid',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
# published at every 10 ms step: a subscriber to them is one more delivery per step
PER_STEP_TOPICS = ('/odom', '/wheel_torque')
_NOMINAL = VehicleParams()  # the controller's geometry turns /wheel_torque's (F, T) into τ


def _deserialize(raw: bytes, topic: str):
    from ppc_ros.conversions.typestore import jazzy_typestore

    return jazzy_typestore().deserialize_cdr(bytes(raw), LIVE_TOPICS[topic])


def feed(view, topic: str, raw: bytes | memoryview) -> bool:
    """Decode one serialised message of ``topic`` and log it on ``view``.

    Returns:
        False when ``topic`` is not one of :data:`LIVE_TOPICS` (nothing logged).

    Raises:
        InputError: malformed data, naming the topic.

    """
    if topic not in LIVE_TOPICS:
        return False
    try:
        if topic == '/odom':
            view.odometry(*odometry_cdr_to_arrays(raw))
        elif topic == '/wheel_torque':
            view.wheel_torque(*wheel_torques_from_cdr(raw, _NOMINAL))
        elif topic in ('/disturbance', '/disturbance_estimate'):
            t_ns, wrench = body_wrench_from_cdr(raw)
            view.disturbance(t_ns, wrench, estimate=topic == '/disturbance_estimate')
        elif topic == '/reference_trajectory':
            arrays = trajectory_cdr_to_arrays(raw)
            view.plan(arrays.t_ns, arrays.states, arrays.frame_id)
        elif topic == '/diagnostics':
            t_ns, _, statuses = cdr.diagnostics(raw)
            view.diagnostics(t_ns, statuses)
        else:
            msg = _deserialize(raw, topic)
            frame = msg.header.frame_id
            if topic == '/obstacles':
                t_ns, obstacles, ids = pointcloud_to_obstacles(msg, expected_frame=None)
                view.obstacles(t_ns, obstacles, ids, frame)
            elif topic == '/global_plan':
                t_ns, xy, _ = path_to_arrays(msg)
                view.global_plan(t_ns, xy, frame)
            else:
                t_ns, occupancy, resolution, origin = occupancy_grid_to_arrays(msg)
                view.occupancy_map(t_ns, occupancy, resolution, origin, frame)
    except InputError as exc:
        raise InputError(f'{topic}: {exc}') from None
    except (ValueError, IndexError, AttributeError, KeyError, struct.error) as exc:
        raise InputError(f'{topic}: malformed {LIVE_TOPICS[topic]}: {exc}') from None
    return True
