"""Managed nodes: every lifecycle transition of the five graph nodes, through lifecycle_msgs.

Each node runs as a subprocess with ``autostart:=false`` and this test is its lifecycle
manager: GetState after every ChangeState (configure, activate, deactivate, activate,
deactivate, cleanup, configure, shutdown), inputs while inactive and while active. "Nothing
while inactive" is checked by order, not by waiting: an input sent while inactive carries an
older stamp than the one sent after activation; the node's outputs come from one publisher in
order, so once the answer to the newer input arrived, an answer to the older one would have
arrived before it. A bad parameter fails configure (the node stays unconfigured and logs the
reason) and the unconfigured node shuts down on request. Every wait is bounded.
"""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from harness import NodeProcess, RosTestNode
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.conversions.diagnostics import parse_diagnostics
from ppc_ros.conversions.state import odometry_msg, plant_state_msg
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.conversions.trajectory import trajectory_msg_to_arrays
from ppc_ros.conversions.wrench import wheel_torque_msg
from ppc_ros.model import VehicleParams

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TICK = 100_000_000  # ns: the planner period at 10 Hz; every input here is stamped i * TICK
PARAMS = VehicleParams()
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
EXIT_TIMEOUT = 30.0  # s: a node's exit after the shutdown transition


def stamp(msg) -> int:
    return stamp_to_ns(msg.header.stamp)


class Managed:
    """One node under test and its manager (this test), with the state checked each time."""

    def __init__(self, ros_env, module, name, params, sim_time=True):
        self.name = name
        self.proc = NodeProcess(module, {'autostart': 'false', **params}, ros_env, sim_time)
        self.tn = RosTestNode(f'{name}_lifecycle_test')

    def transition(self, transition: str, expect: str) -> None:
        assert self.tn.change_state(self.name, transition), \
            f'{transition} refused:\n{self.proc.log()}'
        assert self.tn.lifecycle_state(self.name) == expect, transition

    def publishers(self, topic: str) -> int:
        return self.tn.node.count_publishers(topic)

    def wait_publishers(self, topic: str, present: bool) -> None:
        self.tn.wait_until(lambda: (self.publishers(topic) > 0) == present, 30.0,
                           f'{topic} publisher {"up" if present else "gone"}')

    def shutdown(self, transition: str) -> None:
        """Shut down (from the state ``transition`` names); the process exits with code 0."""
        assert self.tn.change_state(self.name, transition), self.proc.log()
        self.proc.proc.wait(timeout=EXIT_TIMEOUT)
        assert self.proc.proc.returncode == 0, self.proc.log()
        assert 'shut down from' in self.proc.log()

    def close(self) -> None:
        self.tn.close()
        if self.proc.alive():
            self.proc.stop()

    def first_cycle(self, outputs: list[str]) -> None:
        """Unconfigured at start with no publishers; configure → inactive, publishers up."""
        assert self.tn.lifecycle_state(self.name) == 'unconfigured'
        assert all(self.publishers(t) == 0 for t in outputs)
        self.transition('configure', 'inactive')

    def last_cycle(self, output: str) -> None:
        """Cleanup (publishers gone), configure again, shut down from inactive."""
        self.transition('cleanup', 'unconfigured')
        self.wait_publishers(output, False)
        self.transition('configure', 'inactive')
        self.wait_publishers(output, True)
        self.shutdown('inactive_shutdown')


def bad_parameter_fails_configure(ros_env, module, name, params, reason, sim_time=True):
    """Configure fails with ``reason`` logged; unconfigured; unconfigured shutdown exits 0."""
    m = Managed(ros_env, module, name, params, sim_time)
    try:
        assert m.tn.lifecycle_state(name) == 'unconfigured'
        assert not m.tn.change_state(name, 'configure')
        assert m.tn.lifecycle_state(name) == 'unconfigured'
        assert m.proc.alive()
        m.tn.wait_until(lambda: 'configure failed' in m.proc.log(), 10.0, 'the logged reason')
        assert reason in m.proc.log()
        m.shutdown('unconfigured_shutdown')
    finally:
        m.close()


# --- controller ------------------------------------------------------------------------------
def test_controller_transitions_zero_torque_once_on_deactivate(ros_env):
    m = Managed(ros_env, 'ppc_ros.nodes.controller_node', 'controller',
                {'state_input': 'plant_state'})
    tn = m.tn
    try:
        tn.publisher('/plant_state', JointState)
        torques = tn.collect('/wheel_torque', WrenchStamped)

        def state(i):  # moving at 0.3 m/s: the controller's answer is a braking torque
            tn.publish('/plant_state', plant_state_msg(
                i * TICK, np.array([0.03 * i, 0.0, 0.0]), np.array([0.3, 0.0, 0.0]),
                np.array([0.3, 0.0]), np.zeros(2), PARAMS))

        def answered(i):
            return any(stamp(w) == i * TICK for w in torques)

        m.first_cycle(['/wheel_torque'])
        tn.wait_for_node(m.proc, ['/plant_state'], ['/wheel_torque'])
        state(1)  # inactive: no command
        m.transition('activate', 'active')
        state(2)
        tn.wait_until(lambda: answered(2), 20.0, 'the command stamped t2')
        assert [stamp(w) for w in torques] == [2 * TICK], 'a command for the inactive state'
        assert torques[0].wrench.force.x != 0.0 or torques[0].wrench.torque.z != 0.0

        m.transition('deactivate', 'inactive')
        tn.wait_until(lambda: len(torques) == 2, 20.0, 'the zero command')
        zero = torques[1]
        assert stamp(zero) == 2 * TICK  # the newest state's stamp
        assert (zero.wrench.force.x, zero.wrench.torque.z) == (0.0, 0.0)
        state(3)  # inactive: no command
        m.transition('activate', 'active')
        state(4)
        tn.wait_until(lambda: answered(4), 20.0, 'the command stamped t4')
        assert [stamp(w) for w in torques] == [2 * TICK, 2 * TICK, 4 * TICK], \
            'one zero command, nothing for the inactive state'

        m.transition('deactivate', 'inactive')
        tn.wait_until(lambda: len(torques) == 4, 20.0, 'the second zero command')
        assert stamp(torques[3]) == 4 * TICK and torques[3].wrench.force.x == 0.0
        m.last_cycle('/wheel_torque')
        assert len(torques) == 4
    finally:
        m.close()


def test_controller_shutdown_from_active_sends_the_zero_command(ros_env):
    m = Managed(ros_env, 'ppc_ros.nodes.controller_node', 'controller',
                {'state_input': 'plant_state'})
    try:
        torques = m.tn.collect('/wheel_torque', WrenchStamped)
        m.first_cycle(['/wheel_torque'])
        m.transition('activate', 'active')
        m.tn.wait_for_node(m.proc, ['/plant_state'], ['/wheel_torque'])
        m.shutdown('active_shutdown')
        m.tn.wait_until(lambda: torques, 20.0, 'the zero command')
        assert len(torques) == 1 and torques[0].wrench.torque.z == 0.0
    finally:
        m.close()


def test_velocity_controller_deactivate_sends_one_zero_twist(ros_env):
    m = Managed(ros_env, 'ppc_ros.nodes.controller_node', 'controller',
                {'output': 'cmd_vel', 'state_input': 'odom'})
    tn = m.tn
    try:
        tn.publisher('/odom', Odometry)
        twists = tn.collect('/cmd_vel', Twist)
        m.first_cycle(['/cmd_vel'])
        m.transition('activate', 'active')
        tn.wait_for_node(m.proc, ['/odom'], ['/cmd_vel'])
        tn.publish('/odom', odometry_msg(TICK, np.zeros(3), np.array([0.3, 0.0, 0.2])))
        tn.wait_until(lambda: twists, 20.0, 'the command of the state')
        m.transition('deactivate', 'inactive')
        tn.wait_until(lambda: len(twists) == 2, 20.0, 'the zero Twist')
        assert (twists[1].linear.x, twists[1].angular.z) == (0.0, 0.0)
        m.shutdown('inactive_shutdown')
        assert len(twists) == 2
    finally:
        m.close()


def test_controller_bad_parameter_fails_configure(ros_env):
    bad_parameter_fails_configure(ros_env, 'ppc_ros.nodes.controller_node', 'controller',
                                  {'planner_period': 0.105}, "parameter 'planner_period'")


# --- planner ---------------------------------------------------------------------------------
def test_planner_transitions_one_braking_plan_on_deactivate(ros_env):
    m = Managed(ros_env, 'ppc_ros.nodes.planner_node', 'planner',
                {'mode': 'lockstep', 'goal': '[3.0, 0.0, 0.0]', 'obstacle_period': 0.0})
    tn = m.tn
    try:
        tn.publisher('/clock', Clock)
        tn.publisher('/odom', Odometry)
        plans = tn.collect('/reference_trajectory', MultiDOFJointTrajectory)
        diags = tn.collect('/diagnostics', DiagnosticArray)

        def tick(i):  # the state of tick i, then the tick
            tn.publish('/odom', odometry_msg(i * TICK, np.array([0.05 * i, 0.0, 0.0]),
                                             np.array([0.5, 0.0, 0.0])))
            tn.clock(i * TICK)

        def planned(i):
            return any(stamp(p) == i * TICK for p in plans)

        def braking_messages():
            return [d['message'] for msg in diags for d in parse_diagnostics(msg)
                    if d['name'] == 'planner' and 'planner deactivated' in d['message']]

        m.first_cycle(['/reference_trajectory'])
        tn.wait_for_node(m.proc, ['/clock', '/odom'], ['/reference_trajectory'])
        tick(1)  # inactive: no plan
        m.transition('activate', 'active')
        tick(2)
        tn.wait_until(lambda: planned(2), 60.0, 'the plan of tick 2')
        assert [stamp(p) for p in plans] == [2 * TICK], 'a plan for the inactive tick'

        m.transition('deactivate', 'inactive')
        tn.wait_until(lambda: len(plans) == 2, 20.0, 'the braking plan')
        assert stamp(plans[1]) == 2 * TICK
        velocities = trajectory_msg_to_arrays(plans[1]).velocities
        assert abs(velocities[0, 0]) > 0.1 and np.all(velocities[-1] == 0.0), 'brakes to rest'
        tn.wait_until(lambda: braking_messages(), 20.0, 'the braking diagnostics')
        tick(3)  # inactive: no plan
        m.transition('activate', 'active')
        tick(4)
        tn.wait_until(lambda: planned(4), 60.0, 'the plan of tick 4')
        assert [stamp(p) for p in plans] == [2 * TICK, 2 * TICK, 4 * TICK], \
            'one braking plan, nothing for the inactive tick'

        m.transition('deactivate', 'inactive')
        tn.wait_until(lambda: len(plans) == 4, 20.0, 'the second braking plan')
        assert stamp(plans[3]) == 4 * TICK
        m.last_cycle('/reference_trajectory')
        assert len(plans) == 4 and len(braking_messages()) == 2
    finally:
        m.close()


def test_planner_bad_parameter_fails_configure(ros_env):
    bad_parameter_fails_configure(ros_env, 'ppc_ros.nodes.planner_node', 'planner',
                                  {'rate': 1000.0}, "parameter 'rate'")


# --- plant -----------------------------------------------------------------------------------
def test_plant_transitions_no_step_while_inactive(ros_env):
    ts = 10_000_000
    # no deadman step however slow this host is: every step here is commanded
    m = Managed(ros_env, 'sim_node.plant_node', 'plant',
                {'mode': 'lockstep', 'lockstep_timeout': 600.0}, sim_time=False)
    tn = m.tn
    try:
        tn.publisher('/wheel_torque', WrenchStamped)
        states = tn.collect('/plant_state', JointState)

        def command(t_ns):
            tn.publish('/wheel_torque', wheel_torque_msg(t_ns, np.array([1.0, 1.0]), PARAMS))

        m.first_cycle(['/plant_state', '/clock', '/odom'])
        tn.wait_for_node(m.proc, ['/wheel_torque'], ['/plant_state'])
        command(0)  # inactive: not applied, no step
        m.transition('activate', 'active')
        tn.wait_until(lambda: states, 20.0, 'the state published on activation')
        assert stamp(states[0]) == 0, 'the plant stepped while inactive'
        command(0)
        tn.wait_until(lambda: stamp(states[-1]) == ts, 20.0, 'step 1')

        m.transition('deactivate', 'inactive')
        n = len(states)
        command(ts)  # inactive: not applied
        m.transition('activate', 'active')
        tn.wait_until(lambda: len(states) > n, 20.0, 'the state published on activation')
        assert stamp(states[n]) == ts, 'the plant stepped while inactive'
        command(ts)
        tn.wait_until(lambda: stamp(states[-1]) == 2 * ts, 20.0, 'step 2')
        assert all(stamp(s) <= 2 * ts for s in states)

        m.transition('deactivate', 'inactive')
        m.last_cycle('/plant_state')
    finally:
        m.close()


def test_plant_bad_parameter_fails_configure(ros_env):
    bad_parameter_fails_configure(ros_env, 'sim_node.plant_node', 'plant',
                                  {'mode': 'lockstep', 'odom_divider': 2},
                                  "parameter 'odom_divider'", sim_time=False)


# --- obstacles -------------------------------------------------------------------------------
def test_obstacles_transitions_publish_only_while_active(ros_env):
    period = 50_000_000  # default rate 20 Hz
    m = Managed(ros_env, 'sim_node.obstacle_node', 'obstacles', {})
    tn = m.tn
    try:
        tn.publisher('/clock', Clock)
        clouds = tn.collect('/obstacles', PointCloud2)

        def published(i):
            return any(stamp(c) == i * period for c in clouds)

        m.first_cycle(['/obstacles'])
        tn.wait_for_node(m.proc, ['/clock'], ['/obstacles'])
        tn.clock(1 * period)  # inactive
        m.transition('activate', 'active')
        tn.clock(2 * period)
        tn.wait_until(lambda: published(2), 20.0, 'the obstacles at 2 periods')
        assert [stamp(c) for c in clouds] == [2 * period]

        m.transition('deactivate', 'inactive')
        tn.clock(3 * period)  # inactive
        m.transition('activate', 'active')
        tn.clock(4 * period)
        tn.wait_until(lambda: published(4), 20.0, 'the obstacles at 4 periods')
        assert [stamp(c) for c in clouds] == [2 * period, 4 * period]

        m.transition('deactivate', 'inactive')
        m.last_cycle('/obstacles')
        assert len(clouds) == 2
    finally:
        m.close()


def test_obstacles_bad_parameter_fails_configure(ros_env):
    bad_parameter_fails_configure(ros_env, 'sim_node.obstacle_node', 'obstacles',
                                  {'scenario': 'no_such_scenario'}, "parameter 'scenario'")


# --- global planner --------------------------------------------------------------------------
def test_global_planner_transitions_publish_only_while_active(ros_env):
    m = Managed(ros_env, 'ppc_ros.nodes.global_planner_node', 'global_planner', {},
                sim_time=False)
    tn = m.tn
    try:
        tn.publisher('/odom', Odometry)
        maps, plans = [], []
        tn.node.create_subscription(OccupancyGrid, 'map', maps.append, LATCHED)
        tn.node.create_subscription(PathMsg, 'global_plan', plans.append, LATCHED)

        def odom(i):
            tn.publish('/odom', odometry_msg(i * 10 * TICK, np.zeros(3), np.zeros(3)))

        def wait_plan(i):  # /odom is best effort on the node's side: sent until answered
            def answered():
                odom(i)
                tn.spin_for(0.05)
                return any(stamp(p) == i * 10 * TICK for p in plans)
            tn.wait_until(answered, 60.0, f'the route planned at {i} s')

        m.first_cycle(['/map', '/global_plan'])
        tn.wait_for_node(m.proc, ['/odom'], ['/map', '/global_plan'], timeout=120)
        odom(1)  # inactive: no route
        m.transition('activate', 'active')
        tn.wait_until(lambda: maps, 20.0, 'the map published on activation')
        wait_plan(2)
        assert [stamp(p) for p in plans] == [2 * 10 * TICK]

        m.transition('deactivate', 'inactive')
        odom(3)  # inactive: no route
        m.transition('activate', 'active')
        tn.wait_until(lambda: len(maps) == 2, 20.0, 'the map published on reactivation')
        wait_plan(4)
        assert [stamp(p) for p in plans] == [2 * 10 * TICK, 4 * 10 * TICK]

        m.transition('deactivate', 'inactive')
        m.last_cycle('/global_plan')
        assert len(maps) == 2
    finally:
        m.close()


def test_global_planner_bad_parameter_fails_configure(ros_env):
    bad_parameter_fails_configure(ros_env, 'ppc_ros.nodes.global_planner_node',
                                  'global_planner', {'map': '/no/such/map.yaml'},
                                  "parameter 'map'", sim_time=False)
