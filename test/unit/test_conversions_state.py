"""Plant messages (/odom, /joint_states, /wheel_torque, /disturbance) ↔ arrays.

Round trips go through CDR serialisation (what DDS carries), and the values that come back
equal the pure round-trip functions the in-process loop applies, bit for bit.
"""

import math

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from ppc_ros.conversions.state import (
    WHEEL_JOINTS,
    joint_state_msg,
    joint_state_to_arrays,
    joint_state_to_wheel_velocity,
    odometry_msg,
    odometry_to_arrays,
)
from ppc_ros.conversions.wrench import (
    body_wrench_from_msg,
    body_wrench_msg,
    wheel_torque_msg,
    wheel_torques_from_msg,
)
from ppc_ros.errors import InputError
from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion
from ppc_ros.model import (
    VehicleParams,
    wheel_torques_through_wire,
    wheel_velocity_through_wire,
)
from ppc_ros.plant.plant import Plant

P = VehicleParams()


def wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_odometry_round_trip_carries_ground_truth_pose_and_body_twist():
    plant = Plant()
    for _ in range(700):
        s = plant.step((6.0, -2.0), 0.01)
    t_ns = 7_000_000_000
    msg = wire(odometry_msg(t_ns, s.pose, s.body_twist))
    assert msg.header.frame_id == 'odom' and msg.child_frame_id == 'base_link'
    t, pose, twist = odometry_to_arrays(msg)
    assert t == t_ns
    assert pose[:2].tolist() == s.pose[:2].tolist()
    assert pose[2] == quaternion_to_yaw(*yaw_to_quaternion(s.pose[2]))
    assert abs(pose[2] - s.pose[2]) < 1e-15
    np.testing.assert_array_equal(twist, s.body_twist)
    assert twist[1] == 0.03  # the paper's lateral skid reaches /odom


def test_joint_states_carry_wheel_rates_and_applied_torques():
    plant = Plant()
    s = plant.step((14.0, -3.0), 0.01)
    msg = wire(joint_state_msg(10_000_000, s.wheel_velocity, s.applied_torque, P))
    assert tuple(msg.name) == WHEEL_JOINTS
    v, w = s.wheel_velocity
    assert list(msg.velocity) == [(v + P.b * w) / P.r, (v - P.b * w) / P.r]
    t, omega, effort = joint_state_to_arrays(msg, P)
    assert t == 10_000_000 and effort.tolist() == [10.0, -3.0]
    assert tuple(omega) == wheel_velocity_through_wire(P, v, w)
    np.testing.assert_allclose(omega, s.wheel_velocity, rtol=1e-14, atol=1e-17)


def test_joint_states_are_found_by_name_in_any_order():
    msg = JointState(name=['caster', 'left_wheel_joint', 'right_wheel_joint'],
                     velocity=[9.0, 1.0, 3.0])
    _, omega = joint_state_to_wheel_velocity(msg, P)
    np.testing.assert_allclose(omega, [P.r * (3.0 + 1.0) / 2, P.r * (3.0 - 1.0) / (2 * P.b)])
    assert joint_state_to_arrays(msg, P)[2] is None


def test_wheel_torque_round_trip_through_b():
    rng = np.random.default_rng(0)
    for tau in rng.uniform(-10, 10, size=(50, 2)):
        msg = wire(wheel_torque_msg(123, tau, P))
        assert msg.header.frame_id == 'base_link'
        assert msg.wrench.force.x == pytest.approx((tau[0] + tau[1]) / P.r)
        assert msg.wrench.torque.z == pytest.approx(P.b * (tau[0] - tau[1]) / P.r)
        t, back = wheel_torques_from_msg(msg, P)
        assert t == 123
        assert tuple(back) == wheel_torques_through_wire(P, *tau)
        np.testing.assert_allclose(back, tau, atol=1e-13)


def test_body_wrench_round_trip_is_exact():
    msg = wire(body_wrench_msg(5, np.array([0.25, -1.5])))
    assert body_wrench_from_msg(msg) == (5, pytest.approx([0.25, -1.5], abs=0))


def _odom(**change):
    msg = odometry_msg(0, np.zeros(3), np.zeros(3))
    for path, value in change.items():
        obj = msg
        parts = path.split('__')
        for part in parts[:-1]:
            obj = getattr(obj, part)
        setattr(obj, parts[-1], value)
    return msg


@pytest.mark.parametrize('msg, match', [
    (_odom(header__frame_id='map'), 'frame_id'),
    (_odom(child_frame_id=''), 'child_frame_id'),
    (_odom(pose__pose__position__x=math.nan), 'pose'),
    (_odom(twist__twist__linear__y=math.inf), 'twist'),
    (_odom(pose__pose__orientation__w=0.0), 'quaternion'),
    (Odometry(), 'frame_id'),
])
def test_bad_odometry_is_rejected(msg, match):
    with pytest.raises(InputError, match=match):
        odometry_to_arrays(msg)


@pytest.mark.parametrize('msg, match', [
    (JointState(), 'missing'),
    (JointState(name=['right_wheel_joint'], velocity=[1.0]), 'left_wheel_joint'),
    (JointState(name=list(WHEEL_JOINTS), velocity=[1.0]), 'velocity'),
    (JointState(name=list(WHEEL_JOINTS), velocity=[1.0, math.nan]), 'finite'),
    (JointState(name=list(WHEEL_JOINTS), velocity=[1.0, 2.0], effort=[1.0]), 'effort'),
])
def test_bad_joint_states_are_rejected(msg, match):
    with pytest.raises(InputError, match=match):
        joint_state_to_arrays(msg, P)


def _wrench(frame='base_link', **values):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    for name, v in values.items():
        part, axis = name.split('_')
        setattr(getattr(msg.wrench, part), axis, v)
    return msg


@pytest.mark.parametrize('msg, match', [
    (WrenchStamped(), 'frame_id'),
    (_wrench(frame='odom'), 'frame_id'),
    (_wrench(force_x=math.nan), 'force.x'),
    (_wrench(torque_z=-math.inf), 'torque.z'),
    (_wrench(force_y=math.nan), 'force.y'),
])
def test_bad_wheel_torque_messages_are_rejected(msg, match):
    with pytest.raises(InputError, match=match):
        wheel_torques_from_msg(msg, P)


def test_controller_reference_is_an_odometry_of_the_sample_and_reads_back():
    from ppc_ros.conversions.tracked_reference import reference_cdr, reference_cdr_to_arrays

    t_ns = 1_234_560_000
    pose, omega = np.array([1.5, -0.25, 2.9]), np.array([0.4, -0.3])
    raw = reference_cdr(t_ns, pose, omega)
    msg = deserialize_message(raw, Odometry)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_560_000)
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
    assert (msg.pose.pose.position.x, msg.pose.pose.position.y) == (1.5, -0.25)
    assert (msg.twist.twist.linear.x, msg.twist.twist.linear.y,
            msg.twist.twist.angular.z) == (0.4, 0.0, -0.3)
    t, p, w = reference_cdr_to_arrays(raw)
    assert t == t_ns and p[:2].tolist() == [1.5, -0.25] and w.tolist() == [0.4, -0.3]
    assert p[2] == quaternion_to_yaw(*yaw_to_quaternion(2.9))
    with pytest.raises(InputError, match='child_frame_id'):
        reference_cdr_to_arrays(reference_cdr(t_ns, pose, omega, child_frame_id='base'))
