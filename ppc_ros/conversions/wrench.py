"""Wheel torques and body wrenches ↔ ``geometry_msgs/WrenchStamped``.

* ``/wheel_torque`` (controller → plant): ``header.stamp`` = t_k of the state the command
  answers, ``header.frame_id`` = ``base_link``; ``wrench.force.x`` = F = (τR + τL)/r (N),
  ``wrench.torque.z`` = T = b(τR − τL)/r (N·m), i.e. [F, T] = B τ
  (``model.wheel_torques_to_wrench``); the plant recovers τ = B⁻¹[F, T]
  (``model.wrench_to_wheel_torques``). The other four components are zero when written and
  ignored when read (a differential drive cannot apply them), but must be finite.
* ``/disturbance`` (plant truth) and ``/disturbance_estimate`` (ESO): a body wrench
  [F, T] (N, N·m) in ``base_link`` in the same two fields.
* ``/cmd_vel`` (geometry_msgs/Twist, no header; ``base_link``): linear.x = v (m/s),
  angular.z = ω (rad/s); the other four are zero when written, ignored (but finite) when read.

The struct CDR codecs give the same bytes and values without message objects (raw
subscriptions and publishing bytes on the per-step path).
"""

from __future__ import annotations

import math
import struct
from functools import lru_cache

import numpy as np
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray

from ppc_ros.conversions import cdr
from ppc_ros.conversions.cdr import ENCAP_LE, check_finite, pad, stamp_bytes, string_bytes
from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns
from ppc_ros.errors import InputError
from ppc_ros.model import VehicleParams, wheel_torques_to_wrench, wrench_to_wheel_torques

__all__ = [
    'body_wrench_msg',
    'body_wrench_from_msg',
    'wheel_torque_msg',
    'wheel_torques_from_msg',
    'body_wrench_cdr',
    'body_wrench_from_cdr',
    'wheel_torque_cdr',
    'wheel_torques_from_cdr',
    'twist_cdr',
    'velocity_command_from_cdr',
]


def body_wrench_msg(
    t_ns: int,
    wrench: NDArray[np.float64],
    frame_id: str = 'base_link',
    out: WrenchStamped | None = None,
) -> WrenchStamped:
    """WrenchStamped at ``t_ns`` with force.x = F (N), torque.z = T (N·m).

    ``out``: a message to fill and return instead of a new one (publishers serialise on
    ``publish``, so a node can reuse one message per topic).
    """
    msg = WrenchStamped() if out is None else out
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(wrench[0])
    msg.wrench.torque.z = float(wrench[1])
    return msg


def body_wrench_from_msg(
    msg: WrenchStamped, frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64]]:
    """WrenchStamped → ``(t_ns, [F, T])``.

    Raises:
        InputError: wrong ``header.frame_id`` or a non-finite component.

    """
    if msg.header.frame_id != frame_id:
        raise InputError(f'wrench header.frame_id: expected {frame_id!r}, '
                         f'got {msg.header.frame_id!r}')
    f, t = msg.wrench.force, msg.wrench.torque
    for name, v in (('force.x', f.x), ('force.y', f.y), ('force.z', f.z),
                    ('torque.x', t.x), ('torque.y', t.y), ('torque.z', t.z)):
        if not math.isfinite(v):
            raise InputError(f'wrench {name}: must be finite, got {v!r}')
    return stamp_to_ns(msg.header.stamp), np.array([f.x, t.z])


def wheel_torque_msg(
    t_ns: int,
    tau: NDArray[np.float64],
    params: VehicleParams,
    frame_id: str = 'base_link',
) -> WrenchStamped:
    """Wheel torques (τR, τL) (N·m) → WrenchStamped [F, T] = B τ at ``t_ns``."""
    return body_wrench_msg(
        t_ns, wheel_torques_to_wrench(params, float(tau[0]), float(tau[1])), frame_id
    )


def wheel_torques_from_msg(
    msg: WrenchStamped, params: VehicleParams, frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64]]:
    """WrenchStamped → ``(t_ns, (τR, τL) = B⁻¹[F, T])`` (N·m, not saturated).

    Raises:
        InputError: wrong ``header.frame_id`` or a non-finite component.

    """
    t_ns, (force, torque) = body_wrench_from_msg(msg, frame_id)
    return t_ns, np.array(wrench_to_wheel_torques(params, float(force), float(torque)))


# --- CDR codec: stamp, frame_id, [pad to 8], force xyz, torque xyz (6 float64) -----------
_WRENCH = struct.Struct('<6d')


@lru_cache(maxsize=16)
def _frame_bytes(frame_id: str) -> bytes:
    out = string_bytes(frame_id)
    return out + bytes(pad(8 + len(out), 8))


def body_wrench_cdr(t_ns: int, wrench: NDArray[np.float64], frame_id: str = 'base_link') -> bytes:
    """Serialised WrenchStamped, the bytes of ``serialize_message(body_wrench_msg(...))``."""
    return b''.join((ENCAP_LE, stamp_bytes(t_ns), _frame_bytes(frame_id),
                     _WRENCH.pack(float(wrench[0]), 0.0, 0.0, 0.0, 0.0, float(wrench[1]))))


def wheel_torque_cdr(
    t_ns: int,
    tau: NDArray[np.float64],
    params: VehicleParams,
    frame_id: str = 'base_link',
) -> bytes:
    """Wheel torques (τR, τL) (N·m) → serialised WrenchStamped [F, T] = B τ at ``t_ns``."""
    return body_wrench_cdr(
        t_ns, wheel_torques_to_wrench(params, float(tau[0]), float(tau[1])), frame_id)


def body_wrench_from_cdr(
    data: bytes, frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64]]:
    """Serialised WrenchStamped → ``(t_ns, [F, T])`` as :func:`body_wrench_from_msg`.

    Either CDR byte order (:func:`ppc_ros.conversions.cdr.wrench_stamped`).

    Raises:
        InputError: as :func:`body_wrench_from_msg`, or truncated data.

    """
    t_ns, frame, w = cdr.wrench_stamped(data)
    if frame != frame_id:
        raise InputError(f'wrench header.frame_id: expected {frame_id!r}, got {frame!r}')
    check_finite('wrench', w)
    return t_ns, np.array([w[0], w[5]])


def wheel_torques_from_cdr(
    data: bytes, params: VehicleParams, frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64]]:
    """Serialised WrenchStamped → ``(t_ns, (τR, τL) = B⁻¹[F, T])`` (N·m, not saturated).

    Raises:
        InputError: as :func:`wheel_torques_from_msg`, or truncated data.

    """
    t_ns, (force, torque) = body_wrench_from_cdr(data, frame_id)
    return t_ns, np.array(wrench_to_wheel_torques(params, float(force), float(torque)))


def twist_cdr(v: float, omega: float) -> bytes:
    """Serialised geometry_msgs/Twist with linear.x = v (m/s), angular.z = ω (rad/s)."""
    return ENCAP_LE + _WRENCH.pack(float(v), 0.0, 0.0, 0.0, 0.0, float(omega))


def velocity_command_from_cdr(data: bytes) -> NDArray[np.float64]:
    """Serialised geometry_msgs/Twist → the command (v, ω) = (linear.x, angular.z).

    Raises:
        InputError: truncated data or a non-finite component.

    """
    w = cdr.twist(data)
    check_finite('cmd_vel', w)
    return np.array([w[0], w[5]])
