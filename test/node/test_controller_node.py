"""``controller`` node: one command per state stamp, same numbers as the in-process loop.

The node runs as a subprocess with sim time. This test publishes /clock, /odom,
/joint_states and /reference_trajectory and computes what every command must be with the
pure TrackingSupervisor fed through the same conversions (independent of the node's
message plumbing); torques are compared exactly (float64 on the wire). Every wait is bounded.
"""

import math
import signal

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from harness import NodeProcess, RosTestNode
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.conversions.diagnostics import parse_diagnostics
from ppc_ros.conversions.state import (
    joint_state_msg,
    joint_state_to_wheel_velocity,
    odometry_msg,
    odometry_to_arrays,
    plant_state_msg,
    plant_state_to_arrays,
)
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.conversions.tracked_reference import reference_cdr_to_arrays
from ppc_ros.conversions.trajectory import plan_to_trajectory_msg
from ppc_ros.conversions.wrench import wheel_torque_msg
from ppc_ros.model import VehicleParams
from ppc_ros.planning.plan import Plan
from ppc_ros.tracking_supervisor import TrackingSupervisor, reference_through_wire

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TS = 10_000_000
PARAMS = VehicleParams()
SETTINGS = ControllerSettings()
# Every control-law key explicitly, so the shipped (tuned) config/controller.yaml cannot
# make the node differ from the expectation computed here.
GAIN_ARGS = {k: (str(v).lower() if isinstance(v, bool) else repr(v))
             for k, v in SETTINGS.to_dict().items()}


def straight_plan(t_ns, x0=0.0, v=0.3, n=19, dt=0.1):
    t0 = t_ns * 1e-9
    times = t0 + dt * np.arange(n + 1)
    states = np.column_stack([x0 + v * dt * np.arange(n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    vel = np.tile([v, 0.0], (n + 1, 1))
    return Plan(times, states, vel, np.zeros((n, 2)), 'converged', 1, 0.0, 0.0, 0.0, 0.0)


def make_test_node(name):
    tn = RosTestNode(name)
    for topic, typ in (('/clock', Clock), ('/odom', Odometry), ('/joint_states', JointState),
                       ('/plant_state', JointState),
                       ('/reference_trajectory', MultiDOFJointTrajectory)):
        tn.publisher(topic, typ)
    tn.collect('/wheel_torque', WrenchStamped)
    tn.collect('/cmd_vel', Twist)
    tn.collect('/disturbance_estimate', WrenchStamped)
    tn.collect('/diagnostics', DiagnosticArray)
    tn.collect('/controller/reference', Odometry)
    return tn


def wait_ready(tn, proc, inputs=('/odom', '/joint_states')):
    tn.wait_for_node(proc, [*inputs, '/reference_trajectory'],
                     ['/wheel_torque', '/cmd_vel', '/disturbance_estimate', '/diagnostics',
                      '/controller/reference'])


def diag_values(tn):
    return [d['values'] for m in tn.received['/diagnostics'] for d in parse_diagnostics(m)
            if d['name'] == 'controller']


class Loop:
    """Publishes the state of step k and keeps the expected command of each stamp."""

    def __init__(self, tn, plant_state=False):
        self.tn = tn
        self.plant_state = plant_state  # feed /plant_state instead of /odom + /joint_states
        self.k = 0
        self.expected = TrackingSupervisor(TrackingController(SETTINGS, PARAMS))
        self.want = {}  # stamp -> expected WrenchStamped
        self.tracked = {}  # stamp -> the reference sample the supervisor tracked (fresh plan)
        self.last_pose = None

    def state(self, k):
        t = k * 0.01
        pose = np.array([0.3 * t - 0.01, 0.02 * math.sin(t), 0.05 * math.cos(3 * t)])
        return pose, np.array([0.28 + 0.01 * math.sin(5 * t), 0.02])

    def reference(self, plan, t_ns):
        self.tn.publish('/reference_trajectory', plan_to_trajectory_msg(t_ns, plan))
        self.expected.set_reference(reference_through_wire(plan, t_ns * 1e-9))
        self.tn.spin_for(0.2)

    def step(self, n, odom_on=True, nan_odom=False, wall=0.001, wait=True):
        for _ in range(n):
            t_ns = self.k * TS
            pose, omega = self.state(self.k)
            od = odometry_msg(t_ns, pose, np.array([omega[0], 0.0, omega[1]]))
            js = joint_state_msg(t_ns, omega, np.zeros(2), PARAMS)
            if nan_odom:
                od.pose.pose.position.y = math.nan
            self.tn.clock(t_ns)
            if self.plant_state:
                ps = plant_state_msg(t_ns, pose, np.zeros(3), omega, np.zeros(2), PARAMS)
                self.tn.publish('/plant_state', ps)
            else:
                if odom_on:
                    self.tn.publish('/odom', od)
                self.tn.publish('/joint_states', js)
            if odom_on:
                # what the node parses (the same conversions), then the same supervisor
                if self.plant_state:  # the heading as is, Ω as /joint_states gives it
                    _, self.last_pose, w = plant_state_to_arrays(ps, PARAMS)
                    assert self.last_pose.tolist() == pose.tolist()
                else:
                    if not nan_odom:
                        self.last_pose = odometry_to_arrays(od)[1]
                    w = joint_state_to_wheel_velocity(js, PARAMS)[1]
                out = self.expected.step(t_ns * 1e-9, self.last_pose, w)
                self.want[t_ns] = (wheel_torque_msg(t_ns, out.torque, PARAMS), out.watchdog)
                if out.watchdog == 'tracking':
                    self.tracked[t_ns] = (out.ref_pose, out.ref_velocity)
                if wait:  # paced by the node: no wall-time assumption about its latency
                    self.tn.wait_until(lambda t=t_ns: t in self.stamps(), 10.0, f'cmd {t_ns}')
            self.tn.spin_for(wall)
            self.k += 1

    def stamps(self):
        return {stamp_to_ns(m.header.stamp) for m in self.tn.received['/wheel_torque']}


def by_stamp(msgs):
    return {stamp_to_ns(m.header.stamp): m for m in msgs}


@pytest.fixture(scope='module')
def realtime(ros_env):
    proc = NodeProcess('ppc_ros.nodes.controller_node', GAIN_ARGS, ros_env)
    tn = make_test_node('controller_rt_test')
    try:
        wait_ready(tn, proc)
        yield proc, tn, Loop(tn)
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)


def assert_commands_match(tn, loop, stamps):
    got = by_stamp(tn.received['/wheel_torque'])
    for t in stamps:
        assert t in got, f'no /wheel_torque stamped {t}'
        want = loop.want[t][0]
        assert (got[t].wrench.force.x, got[t].wrench.torque.z) == \
            (want.wrench.force.x, want.wrench.torque.z), f'command at {t} ns differs'
        assert got[t].header.frame_id == 'base_link'


def test_one_command_per_state_stamp_equal_to_the_in_process_supervisor(realtime):
    proc, tn, loop = realtime
    loop.step(50)  # no plan yet: a stop at the current pose
    loop.reference(straight_plan(50 * TS), 50 * TS)
    loop.step(50)  # tracking
    loop.step(40)  # no new plan: stale after 0.3 s, followed to its end (2.4 s)
    loop.step(110)  # past the plan's end: the stop from its last stage
    tn.spin_for(0.3)
    stamps = [k * TS for k in range(250)]
    torques = tn.received['/wheel_torque']
    # rate on sim time: exactly one command per plant step (100 per simulated second)
    assert sorted(stamp_to_ns(m.header.stamp) for m in torques) == stamps
    assert len(tn.received['/cmd_vel']) == 250
    assert sorted(stamp_to_ns(m.header.stamp) for m in tn.received['/disturbance_estimate']) \
        == stamps
    assert_commands_match(tn, loop, stamps)
    assert {loop.want[k * TS][1] for k in range(50)} == {'no_reference'}
    assert {loop.want[k * TS][1] for k in range(50, 80)} == {'tracking'}
    assert {loop.want[k * TS][1] for k in range(81, 240)} == {'following_stale'}
    assert {loop.want[k * TS][1] for k in range(241, 250)} == {'reference_stale'}
    # /controller/reference: the sample tracked, on exactly the steps tracking a fresh plan
    refs = by_stamp(tn.received['/controller/reference'])
    assert len(tn.received['/controller/reference']) == len(refs)  # one per stamp
    assert sorted(refs) == sorted(loop.tracked) and len(refs) >= 30
    for t_ns, msg in refs.items():
        raw = serialize_message(msg)
        t, pose, omega = reference_cdr_to_arrays(raw)
        want_pose, want_omega = loop.tracked[t_ns]
        assert t == t_ns and msg.header.frame_id == 'odom'
        assert msg.child_frame_id == 'base_link'
        assert pose[:2].tolist() == want_pose[:2].tolist()  # float64 on the wire: exact
        assert abs(pose[2] - want_pose[2]) <= 1e-12  # one quaternion rounding
        assert omega.tolist() == want_omega.tolist()
    watchdogs = [v['watchdog'] for v in diag_values(tn)]
    assert watchdogs[0] == 'no_reference' and 'tracking' in watchdogs
    assert 'following_stale' in watchdogs and watchdogs[-1] == 'reference_stale'
    assert 20 <= len(watchdogs) <= 35  # ~10/s of sim time plus watchdog changes
    vals = diag_values(tn)[-1]
    for key in ('saturated', 'torque_r', 'torque_l', 'reference_age_s', 'mode', 'watchdog'):
        assert key in vals
    assert vals['mode'] == 'realtime'


def test_malformed_input_is_logged_and_last_good_state_kept(realtime):
    proc, tn, loop = realtime
    loop.reference(straight_plan(loop.k * TS, x0=0.4), loop.k * TS)
    bad = plan_to_trajectory_msg(loop.k * TS, straight_plan(loop.k * TS))
    bad.joint_names = ['left_wheel_joint']
    tn.publish('/reference_trajectory', bad)
    nan_plan = plan_to_trajectory_msg(loop.k * TS, straight_plan(loop.k * TS))
    nan_plan.points[3].velocities[0].linear.x = math.nan
    tn.publish('/reference_trajectory', nan_plan)
    tn.spin_for(0.2)
    k0 = loop.k
    loop.step(1, nan_odom=True)  # command from the last good pose
    loop.step(5)
    tn.spin_for(0.3)
    assert proc.alive()
    assert_commands_match(tn, loop, [k * TS for k in range(k0, loop.k)])
    log = proc.log()
    assert 'odom ignored' in log and 'must be finite' in log
    assert 'reference_trajectory ignored' in log


def test_a_state_older_than_the_newest_is_ignored_and_logged(realtime):
    """Time never goes back: a replayed (older) odometry and joint state change nothing."""
    proc, tn, loop = realtime
    loop.step(2)
    t_old = (loop.k - 20) * TS
    pose = np.array([5.0, -3.0, 1.0])  # far from the loop's pose: would change the command
    tn.publish('/odom', odometry_msg(t_old, pose, np.zeros(3)))
    tn.publish('/joint_states', joint_state_msg(t_old, np.array([3.0, -3.0]), np.zeros(2),
                                                PARAMS))
    tn.wait_until(lambda: 'older than the newest' in proc.log(), 10.0, 'the log line')
    k0 = loop.k
    loop.step(5)
    tn.spin_for(0.3)
    assert proc.alive()
    assert_commands_match(tn, loop, [k * TS for k in range(k0, loop.k)])
    log = proc.log()
    assert f'odom stamped {t_old} ns is older than the newest' in log
    assert f'joint_states stamped {t_old} ns is older than the newest' in log


def test_stale_odometry_gives_zero_torque_then_recovers(realtime):
    proc, tn, loop = realtime
    k0 = loop.k
    loop.step(40, odom_on=False)  # clock and joint states go on, odometry stops
    tn.spin_for(0.3)
    later = [m for m in tn.received['/wheel_torque'] if stamp_to_ns(m.header.stamp) > k0 * TS]
    assert later, 'the watchdog must publish while the state is stale'
    assert all(m.wrench.force.x == 0.0 and m.wrench.torque.z == 0.0 for m in later)
    assert 'state_stale' in [v['watchdog'] for v in diag_values(tn)]
    loop.expected.hold(loop.k * TS * 1e-9)  # what the node did: reset before the next step
    k1 = loop.k
    loop.step(10)
    tn.spin_for(0.3)
    assert_commands_match(tn, loop, [k * TS for k in range(k1, loop.k)])


def test_parameters_validated_at_run_time(realtime):
    proc, tn, loop = realtime
    ok, = tn.set_parameters('controller', {'reference_timeout': 0.5})
    assert ok.successful
    bad, = tn.set_parameters('controller', {'eso_bandwidth': 300.0})  # x Ts = 3 > 2
    assert not bad.successful and 'eso_bandwidth' in bad.reason
    out_of_range, = tn.set_parameters('controller', {'k_v': 500.0})
    assert not out_of_range.successful
    read_only, = tn.set_parameters('controller', {'control_period': 0.02})
    assert not read_only.successful
    ok, = tn.set_parameters('controller', {'reference_timeout': 0.3})
    assert ok.successful and proc.alive()


def test_sigint_exits_zero(realtime):
    proc, tn, loop = realtime
    assert proc.stop(signal.SIGINT) == 0, proc.log()


def test_lockstep_waits_for_the_plan_of_a_planning_tick(ros_env):
    # (also: the viewer-only topics on every n-th step with the publish dividers)
    proc = NodeProcess('ppc_ros.nodes.controller_node',
                       {**GAIN_ARGS, 'mode': 'lockstep', 'reference_wait_timeout': 1.0,
                        'cmd_vel_divider': 3, 'disturbance_estimate_divider': 4},
                       ros_env)
    tn = make_test_node('controller_ls_test')
    try:
        wait_ready(tn, proc)
        tn.spin_for(0.5)  # the node must see this test's /reference_trajectory publisher
        loop = Loop(tn)
        torques = tn.received['/wheel_torque']

        def has(t):
            return any(stamp_to_ns(m.header.stamp) == t for m in torques)

        plan = straight_plan(0)
        loop.expected.set_reference(reference_through_wire(plan, 0.0))
        loop.step(1, wait=False)  # k = 0, a planning tick, before its plan
        tn.spin_for(0.4)
        assert not has(0), 'computed a planning tick before its plan arrived'
        tn.publish('/reference_trajectory', plan_to_trajectory_msg(0, plan))
        tn.wait_until(lambda: has(0), 5.0, 'command at t=0 after the plan')
        loop.step(9)  # k = 1..9: no plan due, one command per step, each awaited
        loop.step(1, wait=False)  # k = 10: the plan never comes; bounded wait, then held
        tn.wait_until(lambda: has(10 * TS), 5.0, 'command after the bounded wait')
        assert 'no /reference_trajectory stamped 0.100' in proc.log()
        tn.spin_for(0.1)
        assert_commands_match(tn, loop, [k * TS for k in range(11)])
        # /wheel_torque every step; /cmd_vel for k = 0, 3, 6, 9; the estimate for 0, 4, 8
        assert len(tn.received['/cmd_vel']) == 4
        assert sorted(stamp_to_ns(m.header.stamp)
                      for m in tn.received['/disturbance_estimate']) == [0, 4 * TS, 8 * TS]
        assert proc.stop(signal.SIGTERM) == 0, proc.log()
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)


def test_plant_state_input_one_message_per_step_same_commands(ros_env):
    # (also: the start gate: with hold, inputs are kept but no command goes out)
    proc = NodeProcess('ppc_ros.nodes.controller_node',
                       {**GAIN_ARGS, 'state_input': 'plant_state', 'hold': 'true'},
                       ros_env)
    tn = make_test_node('controller_ps_test')
    try:
        wait_ready(tn, proc, inputs=('/plant_state',))
        assert tn.node.count_subscribers('/odom') == 0
        assert tn.node.count_subscribers('/joint_states') == 0
        tn.spin_for(0.5)
        loop = Loop(tn, plant_state=True)
        plan = straight_plan(0)
        loop.reference(plan, 0)
        loop.step(1, wait=False)
        tn.spin_for(0.4)
        assert not tn.received['/wheel_torque'], 'a command while held'
        ok, = tn.set_parameters('controller', {'hold': False})
        assert ok.successful
        tn.wait_until(lambda: 0 in loop.stamps(), 5.0, 'the held step after the release')
        loop.step(29)
        tn.spin_for(0.1)
        assert_commands_match(tn, loop, [k * TS for k in range(30)])
        assert {loop.want[k * TS][1] for k in range(30)} == {'tracking'}
        assert proc.stop(signal.SIGINT) == 0, proc.log()
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)
