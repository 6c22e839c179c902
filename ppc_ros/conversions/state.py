"""Plant state ↔ ``nav_msgs/Odometry`` (/odom) and ``sensor_msgs/JointState`` (/joint_states).

Readers give back arrays (heading through ``geometry.quaternion_to_yaw``, Ω through
``model.wheel_rates_to_velocity``) and raise ``InputError`` on NaN, a wrong frame or missing
joints.

Details: docs/system.md, "Code notes".
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from sensor_msgs.msg import JointState

from ppc_ros.conversions import cdr
from ppc_ros.conversions.cdr import (
    ENCAP_LE,
    Reader,
    check_finite,
    pad,
    stamp_bytes,
    string_bytes,
)
from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns
from ppc_ros.errors import InputError
from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion
from ppc_ros.model import VehicleParams, velocity_to_wheel_rates, wheel_rates_to_velocity

RIGHT_WHEEL_JOINT = 'right_wheel_joint'
LEFT_WHEEL_JOINT = 'left_wheel_joint'
WHEEL_JOINTS = (RIGHT_WHEEL_JOINT, LEFT_WHEEL_JOINT)

__all__ = [
    'RIGHT_WHEEL_JOINT',
    'LEFT_WHEEL_JOINT',
    'WHEEL_JOINTS',
    'odometry_msg',
    'odometry_to_arrays',
    'joint_state_msg',
    'joint_state_to_arrays',
    'joint_state_to_wheel_velocity',
    'odometry_cdr',
    'odometry_cdr_to_arrays',
    'joint_state_cdr',
    'joint_state_cdr_to_arrays',
    'joint_state_cdr_to_wheel_velocity',
    'PLANT_STATE_JOINTS',
    'plant_state_msg',
    'plant_state_cdr',
    'plant_state_to_arrays',
    'plant_state_cdr_to_arrays',
]

BASE_JOINTS = ('base_x', 'base_y', 'base_yaw')
PLANT_STATE_JOINTS = BASE_JOINTS + WHEEL_JOINTS


def _set_stamp(stamp, t_ns: int) -> None:
    ref = ns_to_stamp(t_ns)
    stamp.sec = ref.sec
    stamp.nanosec = ref.nanosec


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise InputError(f'{name}: must be finite, got {v!r}')


def odometry_msg(
    t_ns: int,
    pose: NDArray[np.float64],
    body_twist: NDArray[np.float64],
    frame_id: str = 'odom',
    child_frame_id: str = 'base_link',
    out: Odometry | None = None,
) -> Odometry:
    """Odometry at ``t_ns`` from pose (x, y, θ) in ``frame_id`` and body twist (vx, vy, ωz).

    ``out``: a message to fill and return instead of a new one (publishers serialise on
    ``publish``, so a node can reuse one message per topic).
    """
    msg = Odometry() if out is None else out
    _set_stamp(msg.header.stamp, t_ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    pos = msg.pose.pose.position
    pos.x = float(pose[0])
    pos.y = float(pose[1])
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(pose[2]))
    tw = msg.twist.twist
    tw.linear.x = float(body_twist[0])
    tw.linear.y = float(body_twist[1])
    tw.angular.z = float(body_twist[2])
    return msg


def odometry_to_arrays(
    msg: Odometry, frame_id: str = 'odom', child_frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Odometry → ``(t_ns, pose (3,) [x, y, θ], twist (3,) [vx, vy, ωz])``.

    Raises:
        InputError: wrong ``header.frame_id``/``child_frame_id``, non-finite pose or twist,
            or a zero-length quaternion.

    """
    if msg.header.frame_id != frame_id:
        raise InputError(f'odometry header.frame_id: expected {frame_id!r}, '
                         f'got {msg.header.frame_id!r}')
    if msg.child_frame_id != child_frame_id:
        raise InputError(f'odometry child_frame_id: expected {child_frame_id!r}, '
                         f'got {msg.child_frame_id!r}')
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    tw = msg.twist.twist
    _finite('odometry pose', p.x, p.y, q.x, q.y, q.z, q.w)
    _finite('odometry twist', tw.linear.x, tw.linear.y, tw.angular.z)
    if q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
        raise InputError('odometry pose.orientation: zero quaternion')
    pose = np.array([p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)])
    twist = np.array([tw.linear.x, tw.linear.y, tw.angular.z])
    return stamp_to_ns(msg.header.stamp), pose, twist


def joint_state_msg(
    t_ns: int,
    wheel_velocity: NDArray[np.float64],
    applied_torque: NDArray[np.float64] | None,
    params: VehicleParams,
    out: JointState | None = None,
) -> JointState:
    """JointState at ``t_ns``: wheel rates from Ω = (v, ω), efforts = (τR, τL).

    ``applied_torque`` None: no efforts (a velocity base). ``out``: a message to fill and
    return instead of a new one.
    """
    msg = JointState() if out is None else out
    _set_stamp(msg.header.stamp, t_ns)
    msg.name = list(WHEEL_JOINTS)
    msg.velocity = list(velocity_to_wheel_rates(params, float(wheel_velocity[0]),
                                                float(wheel_velocity[1])))
    msg.effort = ([] if applied_torque is None
                  else [float(applied_torque[0]), float(applied_torque[1])])
    return msg


def joint_state_to_arrays(
    msg: JointState, params: VehicleParams
) -> tuple[int, NDArray[np.float64], NDArray[np.float64] | None]:
    """JointState → ``(t_ns, Ω (2,) [v, ω], effort (2,) [τR, τL] or None if absent)``.

    Joints are found by name (any order, other joints ignored).

    Raises:
        InputError: a wheel joint is missing, ``velocity`` does not match ``name`` in
            length, or a wheel value is not finite.

    """
    names = list(msg.name)
    idx = []
    for joint in WHEEL_JOINTS:
        if joint not in names:
            raise InputError(f'joint_states: joint {joint!r} missing (got {names!r})')
        idx.append(names.index(joint))
    if len(msg.velocity) != len(names):
        raise InputError(f'joint_states velocity: expected {len(names)} values (one per '
                         f'name), got {len(msg.velocity)}')
    rate_r, rate_l = float(msg.velocity[idx[0]]), float(msg.velocity[idx[1]])
    _finite('joint_states velocity', rate_r, rate_l)
    effort = None
    if len(msg.effort) > 0:
        if len(msg.effort) != len(names):
            raise InputError(f'joint_states effort: expected {len(names)} values (one per '
                             f'name) or none, got {len(msg.effort)}')
        effort = np.array([float(msg.effort[idx[0]]), float(msg.effort[idx[1]])])
        _finite('joint_states effort', *effort)
    omega = np.array(wheel_rates_to_velocity(params, rate_r, rate_l))
    return stamp_to_ns(msg.header.stamp), omega, effort


def joint_state_to_wheel_velocity(
    msg: JointState, params: VehicleParams
) -> tuple[int, NDArray[np.float64]]:
    """JointState → ``(t_ns, Ω (2,) [v, ω])`` (see :func:`joint_state_to_arrays`)."""
    t_ns, omega, _ = joint_state_to_arrays(msg, params)
    return t_ns, omega


# --- CDR codec (writes little endian; reads both orders with ppc_ros.conversions.cdr) ------
#
# Odometry: stamp, frame_id, child_frame_id, [pad to 8], pose 7 f64 (position xyz,
# orientation xyzw), 36 f64 covariance, twist 6 f64 (linear xyz, angular xyz), 36 f64.
# JointState: stamp, frame_id (''), names, position[], velocity[], effort[].

_ZEROS36 = bytes(8 * 36)
_POSE = struct.Struct('<7d')
_TWIST = struct.Struct('<6d')


@lru_cache(maxsize=16)
def _odometry_layout(frame_id: str, child_frame_id: str) -> bytes:
    """The bytes between the stamp and the pose (frame ids and padding)."""
    mid = string_bytes(frame_id)
    mid += bytes(pad(8 + len(mid), 4))
    mid += string_bytes(child_frame_id)
    return mid + bytes(pad(8 + len(mid), 8))


def odometry_cdr(
    t_ns: int,
    pose: NDArray[np.float64],
    body_twist: NDArray[np.float64],
    frame_id: str = 'odom',
    child_frame_id: str = 'base_link',
) -> bytes:
    """Serialised Odometry, the bytes ``serialize_message(odometry_msg(...))`` gives."""
    qx, qy, qz, qw = yaw_to_quaternion(float(pose[2]))
    return b''.join((
        ENCAP_LE, stamp_bytes(t_ns), _odometry_layout(frame_id, child_frame_id),
        _POSE.pack(float(pose[0]), float(pose[1]), 0.0, qx, qy, qz, qw), _ZEROS36,
        _TWIST.pack(float(body_twist[0]), float(body_twist[1]), 0.0, 0.0, 0.0,
                    float(body_twist[2])), _ZEROS36,
    ))


def odometry_cdr_to_arrays(
    data: bytes, frame_id: str = 'odom', child_frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Serialised Odometry → ``(t_ns, pose, twist)`` as :func:`odometry_to_arrays` gives.

    Either CDR byte order (:func:`ppc_ros.conversions.cdr.odometry`).

    Raises:
        InputError: as :func:`odometry_to_arrays`, or truncated data.

    """
    t_ns, frame, child, pose, twist = cdr.odometry(data)
    if frame != frame_id:
        raise InputError(f'odometry header.frame_id: expected {frame_id!r}, got {frame!r}')
    if child != child_frame_id:
        raise InputError(f'odometry child_frame_id: expected {child_frame_id!r}, '
                         f'got {child!r}')
    px, py, _, qx, qy, qz, qw = pose
    vx, vy, _, _, _, wz = twist
    check_finite('odometry pose', (px, py, qx, qy, qz, qw))
    check_finite('odometry twist', (vx, vy, wz))
    if qx * qx + qy * qy + qz * qz + qw * qw < 1e-12:
        raise InputError('odometry pose.orientation: zero quaternion')
    return (t_ns, np.array([px, py, quaternion_to_yaw(qx, qy, qz, qw)]),
            np.array([vx, vy, wz]))


def _joint_names_cdr(frame_id: str, joints: Sequence[str], positions: int) -> bytes:
    """JointState bytes from offset 8 (after the stamp) up to the position values.

    frame_id, the joint names and the position count (4-aligned), padded to 8 when
    position values follow.
    """
    out = string_bytes(frame_id)
    out += bytes(pad(8 + len(out), 4)) + struct.pack('<I', len(joints))
    for name in joints:
        out += bytes(pad(8 + len(out), 4)) + string_bytes(name)
    out += bytes(pad(8 + len(out), 4)) + struct.pack('<I', positions)
    return out + bytes(pad(8 + len(out), 8)) if positions else out


_JOINT_STATE_HEAD = _joint_names_cdr('', WHEEL_JOINTS, 0)  # position: empty


def joint_state_cdr(
    t_ns: int,
    wheel_velocity: NDArray[np.float64],
    applied_torque: NDArray[np.float64] | None,
    params: VehicleParams,
) -> bytes:
    """Serialised JointState, the bytes ``serialize_message(joint_state_msg(...))`` gives.

    ``applied_torque`` None: no effort values (a velocity base knows no wheel torques).
    """
    names = _JOINT_STATE_HEAD
    rate_r, rate_l = velocity_to_wheel_rates(params, float(wheel_velocity[0]),
                                             float(wheel_velocity[1]))
    pos = 8 + len(names)  # velocity count at pos (4-aligned), then 8-aligned values
    gap = bytes(pad(pos + 4, 8))
    head = (ENCAP_LE, stamp_bytes(t_ns), names, b'\x02\x00\x00\x00', gap,
            struct.pack('<2d', rate_r, rate_l))
    if applied_torque is None:
        return b''.join((*head, bytes(8)))  # empty effort: count 0, padding as rclpy
    # effort count after 16 bytes of velocity: same alignment as the velocity count
    return b''.join((*head, b'\x02\x00\x00\x00', gap,
                     struct.pack('<2d', float(applied_torque[0]), float(applied_torque[1]))))


def joint_state_cdr_to_arrays(
    data: bytes, params: VehicleParams
) -> tuple[int, NDArray[np.float64], NDArray[np.float64] | None]:
    """Serialised JointState → ``(t_ns, Ω, effort or None)`` as :func:`joint_state_to_arrays`.

    Raises:
        InputError: as :func:`joint_state_to_arrays`, or truncated data.

    """
    t_ns, _, names, _, velocity, effort_all = cdr.joint_state(Reader(data, 'joint_states'))
    n = len(names)
    idx = []
    for joint in WHEEL_JOINTS:
        if joint not in names:
            raise InputError(f'joint_states: joint {joint!r} missing (got {names!r})')
        idx.append(names.index(joint))
    if len(velocity) != n:
        raise InputError(f'joint_states velocity: expected {n} values (one per name), got '
                         f'{len(velocity)}')
    rate_r, rate_l = velocity[idx[0]], velocity[idx[1]]
    check_finite('joint_states velocity', (rate_r, rate_l))
    effort = None
    if effort_all:
        if len(effort_all) != n:
            raise InputError(f'joint_states effort: expected {n} values (one per name) or '
                             f'none, got {len(effort_all)}')
        effort = np.array([effort_all[idx[0]], effort_all[idx[1]]])
        check_finite('joint_states effort', effort)
    return t_ns, np.array(wheel_rates_to_velocity(params, rate_r, rate_l)), effort


def joint_state_cdr_to_wheel_velocity(
    data: bytes, params: VehicleParams
) -> tuple[int, NDArray[np.float64]]:
    """Serialised JointState → ``(t_ns, Ω (2,) [v, ω])``."""
    t_ns, omega, _ = joint_state_cdr_to_arrays(data, params)
    return t_ns, omega


def plant_state_msg(
    t_ns: int,
    pose: NDArray[np.float64],
    body_twist: NDArray[np.float64],
    wheel_velocity: NDArray[np.float64],
    applied_torque: NDArray[np.float64],
    params: VehicleParams,
) -> JointState:
    """The ``/plant_state`` JointState at ``t_ns`` (format in the module docstring)."""
    nan = math.nan
    msg = JointState()
    _set_stamp(msg.header.stamp, t_ns)
    msg.header.frame_id = 'odom'
    msg.name = list(PLANT_STATE_JOINTS)
    rate_r, rate_l = velocity_to_wheel_rates(params, float(wheel_velocity[0]),
                                             float(wheel_velocity[1]))
    msg.position = [float(pose[0]), float(pose[1]), float(pose[2]), nan, nan]
    msg.velocity = [float(body_twist[0]), float(body_twist[1]), float(body_twist[2]),
                    rate_r, rate_l]
    msg.effort = [nan, nan, nan, float(applied_torque[0]), float(applied_torque[1])]
    return msg


_PLANT_STATE_HEAD = _joint_names_cdr('odom', PLANT_STATE_JOINTS, len(PLANT_STATE_JOINTS))

_FIVE = struct.Struct('<5d')
_COUNT5 = struct.pack('<I', 5) + bytes(4)  # count, padding to 8
_NAN2 = struct.pack('<2d', math.nan, math.nan)
_NAN3 = struct.pack('<3d', math.nan, math.nan, math.nan)


def plant_state_cdr(
    t_ns: int,
    pose: NDArray[np.float64],
    body_twist: NDArray[np.float64],
    wheel_velocity: NDArray[np.float64],
    applied_torque: NDArray[np.float64],
    params: VehicleParams,
) -> bytes:
    """Serialised ``/plant_state`` (the message of :func:`plant_state_msg`)."""
    names = _PLANT_STATE_HEAD
    rate_r, rate_l = velocity_to_wheel_rates(params, float(wheel_velocity[0]),
                                             float(wheel_velocity[1]))
    # the position values start 8-aligned; after their 40 bytes the velocity count is at
    # 0 mod 8, so 4 padding bytes precede the velocity values; the same for the effort
    return b''.join((
        ENCAP_LE, stamp_bytes(t_ns), names,
        struct.pack('<3d', float(pose[0]), float(pose[1]), float(pose[2])), _NAN2,
        _COUNT5, _FIVE.pack(float(body_twist[0]), float(body_twist[1]),
                            float(body_twist[2]), rate_r, rate_l),
        _COUNT5, _NAN3, struct.pack('<2d', float(applied_torque[0]),
                                    float(applied_torque[1])),
    ))


def _plant_state_values(
    t_ns: int, names: list[str], position, velocity, params: VehicleParams
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    idx = []
    for joint in PLANT_STATE_JOINTS:
        if joint not in names:
            raise InputError(f'plant_state: joint {joint!r} missing (got {names!r})')
        idx.append(names.index(joint))
    n = len(names)
    if len(position) != n or len(velocity) != n:
        raise InputError(f'plant_state: position and velocity need {n} values (one per '
                         f'name), got {len(position)} and {len(velocity)}')
    pose = (position[idx[0]], position[idx[1]], position[idx[2]])
    rates = (velocity[idx[3]], velocity[idx[4]])
    check_finite('plant_state pose', pose)
    check_finite('plant_state wheel velocity', rates)
    return t_ns, np.array(pose), np.array(wheel_rates_to_velocity(params, *rates))


def plant_state_to_arrays(
    msg: JointState, params: VehicleParams
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """``/plant_state`` → ``(t_ns, pose (3,) [x, y, θ], Ω (2,) [v, ω])`` (Ω with ``params``).

    Joints are found by name (any order, other joints ignored).

    Raises:
        InputError: a joint missing, lengths that do not match ``name``, non-finite values.

    """
    return _plant_state_values(stamp_to_ns(msg.header.stamp), list(msg.name),
                               list(msg.position), list(msg.velocity), params)


def plant_state_cdr_to_arrays(
    data: bytes, params: VehicleParams
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Serialised ``/plant_state`` → as :func:`plant_state_to_arrays`.

    Raises:
        InputError: as :func:`plant_state_to_arrays`, or truncated data.

    """
    t_ns, _, names, position, velocity, _ = cdr.joint_state(Reader(data, 'plant_state'))
    return _plant_state_values(t_ns, names, position, velocity, params)

