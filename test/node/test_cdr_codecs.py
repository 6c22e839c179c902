"""Struct CDR codecs of the per-step topics against rclpy's (de)serialisation.

Independent truth: ``rclpy.serialization`` (the C type support rmw_fastrtps publishes
with). Bytes are compared through it (padding bytes of rclpy's output are not zeroed, so
raw byte equality holds only outside the padding), values bit for bit.
"""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ppc_ros.conversions.state import (
    joint_state_cdr,
    joint_state_cdr_to_arrays,
    joint_state_msg,
    joint_state_to_arrays,
    odometry_cdr,
    odometry_cdr_to_arrays,
    odometry_msg,
    odometry_to_arrays,
    plant_state_cdr,
    plant_state_cdr_to_arrays,
    plant_state_msg,
    plant_state_to_arrays,
)
from ppc_ros.conversions.time import clock_cdr, clock_msg
from ppc_ros.conversions.trajectory import cmd_vel_msg
from ppc_ros.conversions.wrench import (
    body_wrench_cdr,
    body_wrench_from_cdr,
    body_wrench_msg,
    twist_cdr,
    wheel_torque_cdr,
    wheel_torque_msg,
    wheel_torques_from_cdr,
    wheel_torques_from_msg,
)
from ppc_ros.errors import InputError
from ppc_ros.model import VehicleParams

RNG = np.random.default_rng(7)
STAMPS = [0, 10_000_000, 1_234_567_891, 3_999_999_999_999]


def _same_bits(a, b) -> bool:
    return np.array_equal(np.asarray(a).view(np.uint64), np.asarray(b).view(np.uint64))


@pytest.mark.parametrize('t_ns', STAMPS)
@pytest.mark.parametrize('frames', [('odom', 'base_link'), ('map', 'b'), ('', 'robot_1/base')])
def test_odometry_codec_matches_rclpy(t_ns, frames):
    for _ in range(20):
        pose = RNG.normal(size=3) * [10.0, 10.0, 4.0]
        twist = RNG.normal(size=3)
        data = odometry_cdr(t_ns, pose, twist, *frames)
        msg = odometry_msg(t_ns, pose, twist, *frames)
        assert deserialize_message(data, Odometry) == msg
        assert len(data) == len(serialize_message(msg))
        mine = odometry_cdr_to_arrays(serialize_message(msg), *frames)
        ref = odometry_to_arrays(msg, *frames)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])


@pytest.mark.parametrize('t_ns', STAMPS)
def test_joint_state_codec_matches_rclpy(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.101, b=0.26)
    for _ in range(20):
        wv, tq = RNG.normal(size=2), RNG.normal(size=2) * 5
        data = joint_state_cdr(t_ns, wv, tq, params)
        msg = joint_state_msg(t_ns, wv, tq, params)
        assert deserialize_message(data, JointState) == msg
        mine = joint_state_cdr_to_arrays(serialize_message(msg), nominal)
        ref = joint_state_to_arrays(msg, nominal)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])


def test_joint_state_reader_finds_joints_by_name_and_checks_lengths():
    params = VehicleParams()
    msg = JointState(name=['arm', 'left_wheel_joint', 'right_wheel_joint'],
                     position=[0.1, 0.2, 0.3], velocity=[9.0, 2.0, 4.0], effort=[])
    msg.header.stamp.sec = 3
    t_ns, omega, effort = joint_state_cdr_to_arrays(serialize_message(msg), params)
    assert t_ns == 3_000_000_000 and effort is None
    ref = joint_state_to_arrays(msg, params)[1]
    assert _same_bits(omega, ref)
    for bad in (JointState(name=['right_wheel_joint'], velocity=[1.0]),
                JointState(name=['right_wheel_joint', 'left_wheel_joint'], velocity=[1.0]),
                JointState(name=['right_wheel_joint', 'left_wheel_joint'],
                           velocity=[1.0, math.nan])):
        with pytest.raises(InputError, match='joint_states'):
            joint_state_cdr_to_arrays(serialize_message(bad), params)


def test_odometry_reader_rejects_like_the_message_reader():
    good = serialize_message(odometry_msg(5, np.zeros(3), np.zeros(3)))
    with pytest.raises(InputError, match='frame_id'):
        odometry_cdr_to_arrays(good, 'map')
    with pytest.raises(InputError, match='child_frame_id'):
        odometry_cdr_to_arrays(good, 'odom', 'other')
    msg = odometry_msg(5, np.zeros(3), np.zeros(3))
    msg.pose.pose.position.x = math.inf
    with pytest.raises(InputError, match='finite'):
        odometry_cdr_to_arrays(serialize_message(msg))
    msg = odometry_msg(5, np.zeros(3), np.zeros(3))
    msg.pose.pose.orientation.w = 0.0
    with pytest.raises(InputError, match='zero quaternion'):
        odometry_cdr_to_arrays(serialize_message(msg))
    for cut in (3, 10, 30, len(good) - 8):
        with pytest.raises(InputError):
            odometry_cdr_to_arrays(good[:cut])


@pytest.mark.parametrize('t_ns', STAMPS)
def test_wrench_codecs_match_rclpy(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.099)
    for _ in range(20):
        tau, w = RNG.normal(size=2) * 5, RNG.normal(size=2)
        data = wheel_torque_cdr(t_ns, tau, nominal)
        msg = wheel_torque_msg(t_ns, tau, nominal)
        assert deserialize_message(data, WrenchStamped) == msg
        mine = wheel_torques_from_cdr(serialize_message(msg), params)
        ref = wheel_torques_from_msg(msg, params)
        assert mine[0] == ref[0] == t_ns and _same_bits(mine[1], ref[1])
        assert deserialize_message(body_wrench_cdr(t_ns, w, 'b'), WrenchStamped) == \
            body_wrench_msg(t_ns, w, 'b')
        assert _same_bits(body_wrench_from_cdr(body_wrench_cdr(t_ns, w))[1], w)
    bad = wheel_torque_msg(t_ns, np.ones(2), params)
    bad.wrench.force.y = math.nan
    with pytest.raises(InputError, match='finite'):
        wheel_torques_from_cdr(serialize_message(bad), params)
    with pytest.raises(InputError, match='frame_id'):
        wheel_torques_from_cdr(serialize_message(bad), params, 'odom')


def test_clock_and_twist_codecs_match_rclpy():
    for t_ns in STAMPS:
        assert clock_cdr(t_ns) == serialize_message(clock_msg(t_ns))
        assert deserialize_message(clock_cdr(t_ns), Clock) == clock_msg(t_ns)
    v, w = RNG.normal(size=2)
    assert twist_cdr(v, w) == serialize_message(cmd_vel_msg(v, w))
    assert deserialize_message(twist_cdr(v, w), Twist) == cmd_vel_msg(v, w)


def _nan_equal(a, b) -> bool:
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                          equal_nan=True)


@pytest.mark.parametrize('t_ns', STAMPS)
def test_plant_state_codec_matches_rclpy_and_carries_odom_and_joint_states(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.101, b=0.26)
    for _ in range(20):
        pose, twist = RNG.normal(size=3) * 5, RNG.normal(size=3)
        wv, tq = RNG.normal(size=2), RNG.normal(size=2) * 5
        data = plant_state_cdr(t_ns, pose, twist, wv, tq, params)
        msg = plant_state_msg(t_ns, pose, twist, wv, tq, params)
        got = deserialize_message(data, JointState)
        assert got.header == msg.header and list(got.name) == list(msg.name)
        for field in ('position', 'velocity', 'effort'):
            assert _nan_equal(getattr(got, field), getattr(msg, field)), field
        mine = plant_state_cdr_to_arrays(serialize_message(msg), nominal)
        ref = plant_state_to_arrays(msg, nominal)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])
        # the heading as is (no quaternion); Ω exactly as /joint_states delivers it
        assert _same_bits(mine[1], pose)
        js = joint_state_cdr_to_arrays(joint_state_cdr(t_ns, wv, tq, params), nominal)
        assert _same_bits(mine[2], js[1])
        # the /odom twist and /joint_states efforts are in it too
        assert _same_bits(np.asarray(got.velocity)[:3], twist)
        assert _same_bits(np.asarray(got.effort)[3:], tq)


def test_plant_state_reader_rejects_missing_joints_and_nan():
    params = VehicleParams()
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.name = ['base_x', 'base_y', 'yaw', 'right_wheel_joint', 'left_wheel_joint']
    with pytest.raises(InputError, match="'base_yaw' missing"):
        plant_state_cdr_to_arrays(serialize_message(msg), params)
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.position[1] = math.nan
    with pytest.raises(InputError, match='finite'):
        plant_state_cdr_to_arrays(serialize_message(msg), params)
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.velocity = [0.0, 0.0]
    with pytest.raises(InputError, match='one per name'):
        plant_state_cdr_to_arrays(serialize_message(msg), params)
