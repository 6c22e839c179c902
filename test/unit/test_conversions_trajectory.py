"""Plan ↔ MultiDOFJointTrajectory / Path / goal / cmd_vel conversions.

Truth: rclpy's own serialiser and deserialiser (the CDR codec must produce a message that
``deserialize_message`` reads back field for field, and read what ``serialize_message``
writes), the plan's own arrays (round trips are exact: float64 on the wire) and the pure
``reference_through_wire`` (the in-process loop's round trip must equal the node's bit for
bit).
"""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.conversions.reference import reference_from_wire
from ppc_ros.conversions.trajectory import (
    cdr_stamp_ns,
    cmd_vel_msg,
    goal_msg,
    goal_to_array,
    plan_to_path,
    plan_to_trajectory_cdr,
    plan_to_trajectory_msg,
    trajectory_cdr_to_arrays,
    trajectory_msg_to_arrays,
)
from ppc_ros.errors import InputError
from ppc_ros.planning.plan import Plan
from ppc_ros.tracking_supervisor import reference_through_wire


def make_plan(n=19, t=12.34, dt=0.1, seed=0):
    rng = np.random.default_rng(seed)
    times = t + dt * np.arange(n + 1)
    states = rng.uniform(-5, 5, (n + 1, 3))
    states[:, 2] = rng.uniform(-math.pi, math.pi, n + 1)
    vel = rng.uniform(-0.45, 0.45, (n + 1, 2))
    acc = rng.uniform(-3, 3, (n, 2))
    return Plan(times, states, vel, acc, 'converged', 7, 1e-4, 2.5, 0.0, 0.001)


T_NS = 12_340_000_000


@pytest.mark.parametrize('frame', ['odom', 'map', 'od', 'odomx', ''])
@pytest.mark.parametrize('n', [1, 2, 19, 50])
def test_cdr_codec_matches_rclpy_serialiser(frame, n):
    plan = make_plan(n)
    msg = plan_to_trajectory_msg(T_NS, plan, frame)
    ref_bytes = serialize_message(msg)
    data = plan_to_trajectory_cdr(T_NS, plan, frame)
    # Same length; padding bytes may differ (rclpy leaves them uninitialised), so compare
    # what rclpy reads back.
    assert len(data) == len(ref_bytes)
    assert deserialize_message(data, MultiDOFJointTrajectory) == msg
    a = trajectory_cdr_to_arrays(ref_bytes)
    b = trajectory_msg_to_arrays(msg)
    for name in ('offsets_ns', 'states', 'velocities', 'accelerations'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.t_ns == b.t_ns == T_NS
    assert a.frame_id == frame
    assert cdr_stamp_ns(data) == T_NS


def test_round_trip_values():
    plan = make_plan()
    a = trajectory_msg_to_arrays(plan_to_trajectory_msg(T_NS, plan))
    np.testing.assert_array_equal(a.states[:, :2], plan.states[:, :2])
    wrapped = np.angle(np.exp(1j * (a.states[:, 2] - plan.states[:, 2])))
    assert np.max(np.abs(wrapped)) < 1e-15 * 10
    np.testing.assert_array_equal(a.velocities, plan.velocities)
    np.testing.assert_array_equal(a.accelerations, plan.accelerations)
    np.testing.assert_array_equal(a.offsets_ns, 100_000_000 * np.arange(20))


def test_message_fields():
    plan = make_plan(3)
    msg = plan_to_trajectory_msg(T_NS, plan, 'odom')
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 340_000_000
    assert list(msg.joint_names) == ['base_link']
    p = msg.points[1]
    assert p.transforms[0].translation.x == plan.states[1, 0]
    assert p.transforms[0].rotation.z == pytest.approx(math.sin(plan.states[1, 2] / 2), abs=0)
    assert p.velocities[0].linear.x == plan.velocities[1, 0]
    assert p.velocities[0].angular.z == plan.velocities[1, 1]
    assert p.accelerations[0].linear.x == plan.accelerations[1, 0]
    assert msg.points[-1].accelerations[0].linear.x == 0.0
    assert p.time_from_start.sec == 0 and p.time_from_start.nanosec == 100_000_000


def test_reference_through_wire_is_bit_identical_to_the_node_path():
    plan = make_plan()
    a = trajectory_cdr_to_arrays(plan_to_trajectory_cdr(T_NS, plan))
    node_ref = reference_from_wire(a.t_ns, a.offsets_ns, a.states, a.velocities,
                                   a.accelerations)
    sim_ref = reference_through_wire(plan, T_NS * 1e-9)
    for name in ('times', 'states', 'velocities', 'accelerations'):
        np.testing.assert_array_equal(getattr(node_ref, name), getattr(sim_ref, name))
    assert node_ref.t0 == sim_ref.t0 == T_NS * 1e-9
    for t in (12.34, 12.345, 13.0, 20.0):
        for x, y in zip(node_ref.sample(t), sim_ref.sample(t), strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize('name, fn', [
    ('nan pose', lambda m: setattr(m.points[2].transforms[0].translation, 'x', math.nan)),
    ('inf velocity', lambda m: setattr(m.points[0].velocities[0].linear, 'x', math.inf)),
    ('wrong joint', lambda m: setattr(m, 'joint_names', ['wheel'])),
    ('no transforms', lambda m: setattr(m.points[1], 'transforms', [])),
    ('one point', lambda m: setattr(m, 'points', m.points[:1])),
    ('time not increasing', lambda m: setattr(m.points[3].time_from_start, 'nanosec', 0)),
    ('zero quaternion', lambda m: setattr(m.points[1].transforms[0], 'rotation',
                                          type(m.points[1].transforms[0].rotation)(w=0.0))),
])
def test_malformed_trajectories_raise_input_error(name, fn):
    plan = make_plan(5)
    msg = plan_to_trajectory_msg(T_NS, plan)
    fn(msg)
    with pytest.raises(InputError):
        trajectory_msg_to_arrays(msg)
    with pytest.raises(InputError):
        trajectory_cdr_to_arrays(serialize_message(msg))


def test_truncated_cdr_raises_input_error():
    data = plan_to_trajectory_cdr(T_NS, make_plan(5))
    for cut in (3, 10, 30, len(data) - 8):
        with pytest.raises(InputError):
            trajectory_cdr_to_arrays(data[:cut])


def test_bad_plan_shapes_raise():
    plan = make_plan(5)
    bad = Plan(plan.times, plan.states[:, :2], plan.velocities, plan.accelerations,
               'converged', 1, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(InputError):
        plan_to_trajectory_msg(T_NS, bad)
    with pytest.raises(InputError):
        plan_to_trajectory_cdr(T_NS, bad)


def test_path():
    plan = make_plan(4)
    path = plan_to_path(T_NS, plan, 'odom')
    assert path.header.frame_id == 'odom' and len(path.poses) == 5
    p = path.poses[2]
    assert p.header.stamp.sec == 12 and p.header.stamp.nanosec == 540_000_000
    assert p.pose.position.x == plan.states[2, 0] and p.pose.position.y == plan.states[2, 1]
    q = p.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(plan.states[2, 2], abs=1e-12)


def test_goal_round_trip_and_validation():
    goal = np.array([3.0, 4.0, 2.5])
    t_ns, g = goal_to_array(goal_msg(5, goal))
    assert t_ns == 5
    np.testing.assert_allclose(g, goal, rtol=0, atol=1e-15)
    msg = goal_msg(0, goal)
    msg.header.frame_id = ''
    goal_to_array(msg)  # empty frame = planner frame
    # a non-unit quaternion is normalised: same heading
    msg = goal_msg(0, goal)
    msg.pose.orientation.z *= 3.0
    msg.pose.orientation.w *= 3.0
    assert goal_to_array(msg)[1][2] == pytest.approx(2.5, abs=1e-12)
    for edit in (
        lambda m: setattr(m.header, 'frame_id', 'map'),
        lambda m: setattr(m.pose.position, 'x', math.nan),
        lambda m: setattr(m.pose, 'orientation', type(m.pose.orientation)(w=0.0)),
    ):
        m = goal_msg(0, goal)
        edit(m)
        with pytest.raises(InputError):
            goal_to_array(m)


def test_cmd_vel():
    tw = cmd_vel_msg(0.3, -0.2)
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == (0.3, 0.0, -0.2)
