"""Velocity base on DDS: the plant node with ``base: velocity`` and the ``cmd_vel`` controller.

Both run as subprocesses; the test publishes their inputs and computes every expected value
with the in-process classes fed through the same conversions. Every wait is bounded.
"""

import math
import signal
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import Twist, WrenchStamped
from harness import NodeProcess, RosTestNode
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.conversions.state import odometry_msg, odometry_to_arrays
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.conversions.trajectory import plan_to_trajectory_msg
from ppc_ros.geometry import ns_to_seconds, quaternion_to_yaw, yaw_to_quaternion
from ppc_ros.model import VehicleParams
from ppc_ros.planning.plan import Plan
from ppc_ros.plant.velocity_plant import VelocityBaseSettings, VelocityPlant
from ppc_ros.tracking_supervisor import TrackingSupervisor, reference_through_wire

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TS = 10_000_000
PARAMS = VehicleParams()
SETTINGS = ControllerSettings(output='cmd_vel', skid_observer_bandwidth=5.0)
GAIN_ARGS = {k: (str(v).lower() if isinstance(v, bool) else
                 (v if isinstance(v, str) else repr(v)))
             for k, v in SETTINGS.to_dict().items()}


def twist(v, w):
    msg = Twist()
    msg.linear.x = float(v)
    msg.angular.z = float(w)
    return msg


def _stamps(msgs):
    return [stamp_to_ns(m.header.stamp) for m in msgs]


@pytest.fixture
def plant(ros_env):
    proc = NodeProcess('sim_node.plant_node', {
        'base': 'velocity', 'mode': 'lockstep', 'lockstep_timeout': 60.0,
        'startup_republish_period': 0.2, 'initial_x': 1.0, 'initial_theta': 0.5,
        'velocity_base.v_max': 0.8}, ros_env, sim_time=False)
    tn = RosTestNode('velocity_plant_probe')
    tn.publisher('/cmd_vel', Twist)
    for topic, kind in (('/odom', Odometry), ('/joint_states', JointState),
                        ('/plant_state', JointState), ('/disturbance', WrenchStamped),
                        ('/clock', Clock)):
        tn.collect(topic, kind)
    try:
        tn.wait_for_node(proc, ['/cmd_vel'], ['/odom', '/joint_states'])
        yield proc, tn
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)


def test_lockstep_velocity_plant_steps_once_per_twist_like_the_in_process_plant(plant):
    proc, tn = plant
    rx = tn.received
    tn.wait_until(lambda: len(rx['/odom']) > 0, 30, 'the t_0 state')
    tn.spin_for(1.0)
    assert set(_stamps(rx['/odom'])) == {0}  # re-published until the first command
    ref = VelocityPlant(VelocityBaseSettings(v_max=0.8), params=PARAMS)
    ref.reset(pose=(1.0, 0.0, 0.5))
    rng = np.random.default_rng(5)
    for k in range(60):
        cmd = rng.uniform([-1.0, -2.0], [1.0, 2.0])  # beyond the limits at times: clipped
        if k == 30:  # a malformed Twist is rejected and does not step the plant
            tn.publish('/cmd_vel', twist(math.nan, 0.0))
            tn.spin_for(0.3)
            assert max(_stamps(rx['/odom'])) == k * TS
        tn.publish('/cmd_vel', twist(*cmd))
        tn.wait_until(lambda t=(k + 1) * TS: max(_stamps(rx['/odom']), default=-1) == t, 30,
                      f'the state stamped {(k + 1) * TS}')
        expected = ref.step(cmd, 0.01)
    t, pose, body = odometry_to_arrays(rx['/odom'][-1])
    assert t == 60 * TS
    # bit-identical to the in-process velocity plant (Twist fields are float64)
    assert pose[:2].tolist() == expected.pose[:2].tolist()
    assert pose[2] == quaternion_to_yaw(*yaw_to_quaternion(expected.pose[2]))
    assert body.tolist() == expected.body_twist.tolist()
    assert abs(body[1]) > 0.0  # the motion-scaled skid acts
    # /odom as the torque plant publishes it: frames, zero (ground-truth) covariances
    last = rx['/odom'][-1]
    assert (last.header.frame_id, last.child_frame_id) == ('odom', 'base_link')
    assert not any(last.pose.covariance) and not any(last.twist.covariance)
    tn.wait_until(lambda: any(stamp_to_ns(m.header.stamp) == 60 * TS
                              for m in rx['/joint_states']), 10, 'the last joint state')
    js = rx['/joint_states'][-1]
    assert len(js.velocity) == 2 and len(js.effort) == 0  # no wheel torques on this base
    assert rx['/disturbance'] == []
    assert proc.stop(signal.SIGTERM) == 0, proc.log()


def straight_plan(t_ns, x0=0.0, v=0.3, n=19, dt=0.1):
    t0 = t_ns * 1e-9
    times = t0 + dt * np.arange(n + 1)
    states = np.column_stack([x0 + v * dt * np.arange(n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    vel = np.tile([v, 0.0], (n + 1, 1))
    return Plan(times, states, vel, np.zeros((n, 2)), 'converged', 1, 0.0, 0.0, 0.0, 0.0)


@pytest.fixture
def controller(ros_env):
    proc = NodeProcess('ppc_ros.nodes.controller_node',
                       {**GAIN_ARGS, 'state_input': 'odom', 'cmd_vel_topic': 'base/cmd_vel'},
                       ros_env)
    tn = RosTestNode('velocity_controller_probe')
    for topic, typ in (('/clock', Clock), ('/odom', Odometry),
                       ('/reference_trajectory', MultiDOFJointTrajectory)):
        tn.publisher(topic, typ)
    tn.collect('/base/cmd_vel', Twist)
    tn.collect('/wheel_torque', WrenchStamped)
    try:
        tn.wait_for_node(proc, ['/odom', '/reference_trajectory'], ['/base/cmd_vel'])
        yield proc, tn
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)


def test_cmd_vel_controller_answers_each_odom_with_the_in_process_command(controller):
    proc, tn = controller
    assert tn.node.count_publishers('/wheel_torque') == 0
    cmds = tn.received['/base/cmd_vel']
    expected = TrackingSupervisor(TrackingController(SETTINGS, PARAMS))
    want = []

    def step(k, publish_odom=True):
        t_ns = k * TS
        t = k * 0.01
        pose = np.array([0.3 * t - 0.01, 0.02 * math.sin(t), 0.05 * math.cos(3 * t)])
        body = np.array([0.28 + 0.01 * math.sin(5 * t), 0.01, 0.02])
        od = odometry_msg(t_ns, pose, body)
        tn.clock(t_ns)
        if not publish_odom:
            return
        n = len(cmds)
        tn.publish('/odom', od)
        _, pose_in, tw = odometry_to_arrays(od)  # heading through the quaternion
        out = expected.step(ns_to_seconds(t_ns), pose_in, (tw[0], tw[2]))
        want.append(tuple(out.cmd_velocity))
        tn.wait_until(lambda: len(cmds) > n, 10.0, f'the command of {t_ns}')

    for k in range(30):
        step(k)
    plan_t = 30 * TS
    plan = straight_plan(plan_t, x0=0.08)  # from where the robot is
    tn.publish('/reference_trajectory', plan_to_trajectory_msg(plan_t, plan))
    expected.set_reference(reference_through_wire(plan, ns_to_seconds(plan_t)))
    tn.spin_for(0.3)
    for k in range(30, 90):
        step(k)
    got = [(m.linear.x, m.angular.z) for m in cmds[:len(want)]]
    assert got == want  # float64 on the wire: exact
    assert all(abs(v - 0.3) < 0.05 for v, _ in got[35:])  # it tracks the plan at 0.3 m/s
    assert all((m.linear.y, m.linear.z, m.angular.x, m.angular.y) == (0, 0, 0, 0) for m in cmds)
    # odometry stops: the watchdog sends zero Twists (realtime, on the node's sim clock)
    n = len(cmds)
    for k in range(90, 130):
        step(k, publish_odom=False)
        tn.spin_for(0.01)
    tn.spin_for(0.3)
    later = cmds[n:]
    assert later and all(m.linear.x == 0.0 and m.angular.z == 0.0 for m in later)
    assert proc.stop(signal.SIGINT) == 0, proc.log()


@pytest.mark.parametrize('params, name', [
    (['output:=velocity'], 'output'),
    (['state_input:=odom'], 'state_input'),  # the torque loop needs the wheel rates
])
def test_controller_bad_output_parameters_exit_2_naming_the_parameter(ros_env, params, name):
    args = [sys.executable, '-m', 'ppc_ros.nodes.controller_node', '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert name in proc.stderr


@pytest.mark.parametrize('params, name', [
    (['base:=wheels'], 'base'),
    (['base:=velocity', 'velocity_base.accel_v_max:=0.0'], 'velocity_base.accel_v_max'),
])
def test_plant_bad_base_parameters_exit_2_naming_the_parameter(ros_env, params, name):
    args = [sys.executable, '-m', 'sim_node.plant_node', '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert name in proc.stderr
