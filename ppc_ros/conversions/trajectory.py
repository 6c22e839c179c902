"""Plans ↔ ``trajectory_msgs/MultiDOFJointTrajectory``, ``nav_msgs/Path``; goals; ``/cmd_vel``.

Wire format of ``/reference_trajectory`` (one joint, ``base_link``, frame ``odom``):

* ``header.stamp`` = plan time t_k (integer ns), ``header.frame_id`` = world frame;
* point i (stage i = 0..N): ``transforms[0]`` translation (x_i, y_i, 0) m and rotation
  ``geometry.yaw_to_quaternion(θ_i)``; ``velocities[0]`` linear.x = v_i (m/s), angular.z = ω_i
  (rad/s); ``accelerations[0]`` linear.x = a_v,i (m/s²), angular.z = a_ω,i (rad/s²), the
  acceleration applied over stage i → i+1 (zero on the last point, which is held);
  ``time_from_start`` = ``geometry.seconds_to_ns(times[i] − times[0])`` ns.

Details: docs/system.md, "Code notes".
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import (
    Pose,
    PoseStamped,
    Quaternion,
    Transform,
    Twist,
    Vector3,
)
from nav_msgs.msg import Path
from numpy.typing import NDArray
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from ppc_ros.conversions import cdr
from ppc_ros.conversions.cdr import ENCAP_LE, TRAJECTORY_POINT, pad, string_bytes
from ppc_ros.conversions.cdr import header_stamp_ns as cdr_stamp_ns  # noqa: F401 - nodes' name
from ppc_ros.conversions.reference import stage_offsets_ns
from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns
from ppc_ros.errors import InputError
from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion

JOINT = 'base_link'
_NS = 1_000_000_000


@dataclass(frozen=True)
class TrajectoryArrays:
    """A parsed reference trajectory (what ``ReferenceTrajectory`` is built from).

    Attributes:
        t_ns: header stamp = plan time t_k (ns).
        frame_id: world frame of the poses.
        offsets_ns: (n,) int64 ``time_from_start`` of each stage (ns), strictly increasing.
        states: (n, 3) poses [x, y, θ] (m, m, rad), θ from ``quaternion_to_yaw``.
        velocities: (n, 2) [v, ω] (m/s, rad/s).
        accelerations: (n − 1, 2) [a_v, a_ω] (m/s², rad/s²) over each stage interval.

    """

    t_ns: int
    frame_id: str
    offsets_ns: NDArray[np.int64]
    states: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]


def _plan_arrays(plan: Any) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Validate a Plan's arrays: times (n,), states (n, 3), velocities (n, 2), accels (n−1, 2)."""
    times = np.asarray(plan.times, dtype=np.float64)
    states = np.asarray(plan.states, dtype=np.float64)
    vel = np.asarray(plan.velocities, dtype=np.float64)
    acc = np.asarray(plan.accelerations, dtype=np.float64)
    n = times.shape[0] if times.ndim == 1 else -1
    if n < 2 or states.shape != (n, 3) or vel.shape != (n, 2) or acc.shape != (n - 1, 2):
        raise InputError(
            'plan: expected times (n,), states (n, 3), velocities (n, 2), accelerations '
            f'(n-1, 2) with n >= 2, got {times.shape}, {states.shape}, {vel.shape}, {acc.shape}'
        )
    return times, states, vel, acc


def plan_to_trajectory_msg(t_ns: int, plan: Any, frame_id: str = 'odom') -> MultiDOFJointTrajectory:
    """Plan → MultiDOFJointTrajectory stamped ``t_ns`` (format in the module docstring)."""
    times, states, vel, acc = _plan_arrays(plan)
    offsets = stage_offsets_ns(times)
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.joint_names = [JOINT]
    n = times.shape[0]
    points = []
    for i in range(n):
        qx, qy, qz, qw = yaw_to_quaternion(float(states[i, 2]))
        a = acc[i] if i < n - 1 else (0.0, 0.0)
        off = int(offsets[i])
        points.append(
            MultiDOFJointTrajectoryPoint(
                transforms=[
                    Transform(
                        translation=Vector3(x=float(states[i, 0]), y=float(states[i, 1])),
                        rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
                    )
                ],
                velocities=[
                    Twist(
                        linear=Vector3(x=float(vel[i, 0])), angular=Vector3(z=float(vel[i, 1]))
                    )
                ],
                accelerations=[
                    Twist(linear=Vector3(x=float(a[0])), angular=Vector3(z=float(a[1])))
                ],
                time_from_start=Duration(sec=off // _NS, nanosec=off % _NS),
            )
        )
    msg.points = points
    return msg


def _finish_arrays(
    t_ns: int,
    frame_id: str,
    offsets: NDArray[np.int64],
    xyq: NDArray[np.float64],
    vel: NDArray[np.float64],
    acc: NDArray[np.float64],
) -> TrajectoryArrays:
    """Check values and turn (x, y, qx, qy, qz, qw) rows into [x, y, θ] states."""
    n = offsets.shape[0]
    if n < 2:
        raise InputError(f'reference_trajectory: need at least 2 points, got {n}')
    for name, arr in (('transforms', xyq), ('velocities', vel), ('accelerations', acc)):
        if not np.all(np.isfinite(arr)):
            raise InputError(f'reference_trajectory: non-finite value in {name}')
    if offsets[0] < 0 or np.any(np.diff(offsets) <= 0):
        raise InputError(
            'reference_trajectory: time_from_start must be >= 0 and strictly increasing, got '
            f'{offsets.tolist()[:5]}...'
        )
    norms = np.einsum('ij,ij->i', xyq[:, 2:], xyq[:, 2:])
    if np.any(np.abs(norms - 1.0) > 1e-6):
        raise InputError(
            'reference_trajectory: rotation quaternions must be unit, got |q|^2 = '
            f'{float(norms[np.argmax(np.abs(norms - 1.0))])!r}'
        )
    states = np.empty((n, 3))
    states[:, :2] = xyq[:, :2]
    for i in range(n):
        states[i, 2] = quaternion_to_yaw(
            float(xyq[i, 2]), float(xyq[i, 3]), float(xyq[i, 4]), float(xyq[i, 5])
        )
    return TrajectoryArrays(t_ns, frame_id, offsets, states, vel, acc[: n - 1].copy())


def trajectory_msg_to_arrays(msg: MultiDOFJointTrajectory) -> TrajectoryArrays:
    """MultiDOFJointTrajectory → :class:`TrajectoryArrays`.

    Raises:
        InputError: joint other than ``base_link``, a point without exactly one transform,
            velocity and acceleration, non-finite values, non-unit quaternions, or
            non-increasing ``time_from_start``.

    """
    if list(msg.joint_names) != [JOINT]:
        raise InputError(
            f'reference_trajectory: joint_names must be [{JOINT!r}], got {list(msg.joint_names)}'
        )
    n = len(msg.points)
    xyq = np.empty((n, 6))
    vel = np.empty((n, 2))
    acc = np.empty((n, 2))
    offsets = np.empty(n, dtype=np.int64)
    for i, p in enumerate(msg.points):
        if len(p.transforms) != 1 or len(p.velocities) != 1 or len(p.accelerations) != 1:
            raise InputError(
                f'reference_trajectory: point {i} needs one transform, velocity and '
                f'acceleration, got {len(p.transforms)}, {len(p.velocities)}, '
                f'{len(p.accelerations)}'
            )
        tr = p.transforms[0]
        q = tr.rotation
        xyq[i] = (tr.translation.x, tr.translation.y, q.x, q.y, q.z, q.w)
        vel[i] = (p.velocities[0].linear.x, p.velocities[0].angular.z)
        acc[i] = (p.accelerations[0].linear.x, p.accelerations[0].angular.z)
        offsets[i] = int(p.time_from_start.sec) * _NS + int(p.time_from_start.nanosec)
    return _finish_arrays(stamp_to_ns(msg.header.stamp), msg.header.frame_id, offsets, xyq,
                          vel, acc)


# --- CDR codec (writes little endian; reads both orders with ppc_ros.conversions.cdr) ------
#
# Layout after the 4-byte encapsulation header (alignment counted from its end):
#   int32 sec, uint32 nanosec, string frame_id (uint32 length incl. NUL, bytes, NUL),
#   sequence<string> joint_names, uint32 n_points, then the points (cdr.TRAJECTORY_POINT).


def plan_to_trajectory_cdr(t_ns: int, plan: Any, frame_id: str = 'odom') -> bytes:
    """Plan → serialised MultiDOFJointTrajectory (bytes equal to ``serialize_message``).

    Publish with ``publisher.publish(data)``; same content as :func:`plan_to_trajectory_msg`.
    """
    times, states, vel, acc = _plan_arrays(plan)
    n = times.shape[0]
    offsets = stage_offsets_ns(times)
    t_ns = int(t_ns)
    head = bytearray(struct.pack('<iI', t_ns // _NS, t_ns % _NS))
    head += string_bytes(frame_id)
    head += b'\x00' * pad(len(head), 4)
    head += struct.pack('<I', 1)
    head += string_bytes(JOINT)
    head += b'\x00' * pad(len(head), 4)
    head += struct.pack('<I', n)
    pts = np.zeros(n, dtype=TRAJECTORY_POINT)
    pts['n_tr'] = 1
    pts['n_vel'] = 1
    pts['n_acc'] = 1
    pts['tr'][:, 0] = states[:, 0]
    pts['tr'][:, 1] = states[:, 1]
    half = 0.5 * states[:, 2]
    # yaw_to_quaternion per stage (math.sin/cos, bit-identical to the message path).
    pts['tr'][:, 5] = [math.sin(h) for h in half]
    pts['tr'][:, 6] = [math.cos(h) for h in half]
    pts['vel'][:, 0] = vel[:, 0]
    pts['vel'][:, 5] = vel[:, 1]
    pts['acc'][:-1, 0] = acc[:, 0]
    pts['acc'][:-1, 5] = acc[:, 1]
    pts['sec'] = offsets // _NS
    pts['nsec'] = offsets % _NS
    body = pts.tobytes()
    if len(head) % 8 == 4:
        # The first point starts at 4 mod 8: its transform count needs no padding after it.
        body = body[:4] + body[8:]
    return ENCAP_LE + bytes(head) + body


def trajectory_cdr_to_arrays(data: bytes) -> TrajectoryArrays:
    """Serialised MultiDOFJointTrajectory → :class:`TrajectoryArrays` without message objects.

    Either CDR byte order (:func:`ppc_ros.conversions.cdr.trajectory`).

    Raises:
        InputError: as :func:`trajectory_msg_to_arrays`, or truncated/corrupt bytes.

    """
    t_ns, frame_id, names, offsets, tr, vel, acc = cdr.trajectory(data)
    if names != [JOINT]:
        raise InputError(f'reference_trajectory: joint_names must be [{JOINT!r}], got {names}')
    xyq = np.column_stack((tr[:, 0], tr[:, 1], tr[:, 3], tr[:, 4], tr[:, 5], tr[:, 6]))
    return _finish_arrays(t_ns, frame_id, offsets, xyq, vel[:, [0, 5]], acc[:, [0, 5]])


def plan_to_path(t_ns: int, plan: Any, frame_id: str = 'odom') -> Path:
    """Plan → nav_msgs/Path: one PoseStamped per stage, stamped t_k + time_from_start."""
    times, states, _, _ = _plan_arrays(plan)
    offsets = stage_offsets_ns(times)
    msg = Path()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    poses = []
    for i in range(times.shape[0]):
        qx, qy, qz, qw = yaw_to_quaternion(float(states[i, 2]))
        ps = PoseStamped()
        ps.header.stamp = ns_to_stamp(int(t_ns) + int(offsets[i]))
        ps.header.frame_id = frame_id
        ps.pose = Pose()
        ps.pose.position.x = float(states[i, 0])
        ps.pose.position.y = float(states[i, 1])
        ps.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
        poses.append(ps)
    msg.poses = poses
    return msg


def plan_to_path_cdr(t_ns: int, plan: Any, frame_id: str = 'odom') -> bytes:
    """Plan → serialised nav_msgs/Path, the message of :func:`plan_to_path`, without objects.

    Layout: stamp, frame_id, uint32 n, then per pose: stamp, frame_id, [pad to 8],
    position xyz, orientation xyzw (7 float64).
    """
    times, states, _, _ = _plan_arrays(plan)
    offsets = stage_offsets_ns(times)
    t_ns = int(t_ns)
    frame = string_bytes(frame_id)
    parts = [ENCAP_LE, struct.pack('<iI', t_ns // _NS, t_ns % _NS), frame]
    pos = 8 + len(frame)
    parts.append(bytes(pad(pos, 4)) + struct.pack('<I', times.shape[0]))
    pos += pad(pos, 4) + 4
    pose = struct.Struct('<7d')
    for i in range(times.shape[0]):
        stamp = t_ns + int(offsets[i])
        head = bytes(pad(pos, 4)) + struct.pack('<iI', stamp // _NS, stamp % _NS) + frame
        pos += len(head)
        head += bytes(pad(pos, 8))
        pos += pad(pos, 8) + 56
        qx, qy, qz, qw = yaw_to_quaternion(float(states[i, 2]))
        parts.append(head)
        parts.append(pose.pack(float(states[i, 0]), float(states[i, 1]), 0.0, qx, qy, qz, qw))
    return b''.join(parts)


def goal_msg(t_ns: int, goal: Any, frame_id: str = 'odom') -> PoseStamped:
    """Goal pose [x, y, θ] → PoseStamped (heading through ``yaw_to_quaternion``)."""
    g = np.asarray(goal, dtype=np.float64).reshape(3)
    qx, qy, qz, qw = yaw_to_quaternion(float(g[2]))
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(g[0])
    msg.pose.position.y = float(g[1])
    msg.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
    return msg


def goal_to_array(msg: PoseStamped, frame_id: str = 'odom') -> tuple[int, NDArray[np.float64]]:
    """PoseStamped goal → (t_ns, [x, y, θ]) with θ = ``quaternion_to_yaw`` of the orientation.

    An empty ``frame_id`` is taken as ``frame_id``. A quaternion within 1e-6 of unit norm is
    used as is (so a goal built by :func:`goal_msg` round-trips bit for bit); others are
    normalised first.

    Raises:
        InputError: wrong frame, non-finite values, zero quaternion.

    """
    if msg.header.frame_id not in ('', frame_id):
        raise InputError(f'goal_pose: frame_id must be {frame_id!r}, got {msg.header.frame_id!r}')
    p = msg.pose.position
    q = msg.pose.orientation
    vals = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f'goal_pose: non-finite value in {vals}')
    qx, qy, qz, qw = q.x, q.y, q.z, q.w
    n2 = qx * qx + qy * qy + qz * qz + qw * qw
    if n2 < 1e-12:
        raise InputError('goal_pose: zero orientation quaternion')
    if abs(n2 - 1.0) > 1e-6:
        s = 1.0 / math.sqrt(n2)
        qx, qy, qz, qw = qx * s, qy * s, qz * s, qw * s
    return stamp_to_ns(msg.header.stamp), np.array([p.x, p.y, quaternion_to_yaw(qx, qy, qz, qw)])


def cmd_vel_msg(v: float, omega: float) -> Twist:
    """EPKC velocity command û_c = (v, ω) → Twist (linear.x m/s, angular.z rad/s)."""
    return Twist(linear=Vector3(x=float(v)), angular=Vector3(z=float(omega)))
