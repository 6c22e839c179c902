"""``controller`` node: EPKC + dynamic controller + ESO → wheel torques, once per plant step.

Subscribes ``/odom`` (nav_msgs/Odometry: pose), ``/joint_states`` (sensor_msgs/JointState:
wheel rates → Ω, the encoder-derived velocity, which slip makes differ from the body
motion) and ``/reference_trajectory`` (trajectory_msgs/MultiDOFJointTrajectory, raw: decoded
with the NumPy CDR codec). Publishes ``/wheel_torque`` (geometry_msgs/WrenchStamped, body
F and T of the saturated wheel torques), ``/cmd_vel`` (geometry_msgs/Twist, û_c),
``/disturbance_estimate`` (geometry_msgs/WrenchStamped, M0·ẑ), ``/controller/reference``
(nav_msgs/Odometry: the sample Xr, Ω_r tracked, on steps tracking a fresh plan) and
``/diagnostics``. ``/cmd_vel`` and ``/disturbance_estimate`` feed viewers and bags only:
with ``cmd_vel_divider`` / ``disturbance_estimate_divider`` = n they go out only for stamps
t_k with k mod n = 0 (default 1); ``/wheel_torque`` always goes out every step.
``output: cmd_vel`` (a velocity base) runs the EPKC alone: no torque topics.

Details: docs/reference.md, "Code notes".
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.conversions.diagnostics import OK, WARN, diagnostic_array
from ppc_ros.conversions.reference import reference_from_wire
from ppc_ros.conversions.state import (
    joint_state_cdr_to_wheel_velocity,
    odometry_cdr_to_arrays,
    plant_state_cdr_to_arrays,
)
from ppc_ros.conversions.tracked_reference import reference_cdr
from ppc_ros.conversions.trajectory import cdr_stamp_ns, trajectory_cdr_to_arrays
from ppc_ros.conversions.wrench import body_wrench_cdr, twist_cdr, wheel_torque_cdr
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.geometry import ns_to_seconds
from ppc_ros.model import VehicleParams
from ppc_ros.nodes.common import KeyedWarnings, ParameterError, ParamSpec, parse_help, run_node
from ppc_ros.nodes.lifecycle import ManagedNode
from ppc_ros.nodes.settings_params import (
    declare_all,
    settings_from_values,
    settings_param_specs,
    with_default_params_file,
)
from ppc_ros.tracking_supervisor import (
    STATE_STALE,
    TRACKING,
    SupervisorSettings,
    TrackingSupervisor,
)

NAME = 'controller'
SUMMARY = (
    'Tracking controller (EPKC + dynamic controller + ESO): /odom, /joint_states and '
    '/reference_trajectory in, /wheel_torque, /cmd_vel, /disturbance_estimate, '
    '/controller/reference and /diagnostics out, once per plant step (output cmd_vel: the '
    'EPKC command on /cmd_vel, no torque topics, for a velocity-controlled base).'
)

STATE_INPUTS = ('odom_joint_states', 'plant_state', 'odom')

NODE_SPECS = [
    ParamSpec('mode', 'realtime', 'realtime: compute on each /odom + /joint_states pair; '
              'lockstep: also wait for the plan stamped t_k on planning ticks',
              choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('state_input', 'odom_joint_states', 'state source: odom_joint_states, '
              'plant_state, or odom (/odom alone; output cmd_vel only)',
              choices=STATE_INPUTS, read_only=True),
    ParamSpec('cmd_vel_topic', 'cmd_vel', 'topic of the Twist command (output cmd_vel: the '
              'command; torque: a copy for viewers and bags)', read_only=True),
    ParamSpec('hold', False, 'start gate: take inputs but compute no command until set false at '
              'run time (ppc-graph lockstep)'),
    ParamSpec('planner_period', 0.1, 'planner period; planning ticks are stamps that are '
              'multiples of it (plan_every = planner_period / control_period)', 's', 1e-3,
              10.0, read_only=True),
    ParamSpec('odom_timeout', 0.1, 'state (odom/joint_states) older than this: zero torque '
              '(output cmd_vel: a zero Twist)', 's', 1e-3, 60.0),
    ParamSpec('reference_wait_timeout', 2.0, 'lockstep: wall-time bound of the wait for the '
              'plan stamped t_k', 's', 0.0, 60.0),
    ParamSpec('diagnostics_period', 0.1, 'publish /diagnostics at most this often (sim '
              'time; always on a watchdog change)', 's', 0.0, 60.0),
    ParamSpec('base_frame', 'base_link', 'frame of /wheel_torque and /disturbance_estimate',
              read_only=True),
    ParamSpec('cmd_vel_divider', 1, 'publish /cmd_vel on every n-th step (stamps t_k with '
              'k mod n = 0; it feeds viewers and bags only); 1 = every step', '', 1, 100000),
    ParamSpec('disturbance_estimate_divider', 1, 'publish /disturbance_estimate on every '
              'n-th step (k mod n = 0; viewers and bags only); 1 = every step', '', 1,
              100000),
]
SUPERVISOR_SPECS = settings_param_specs(SupervisorSettings)
CONTROLLER_SPECS = settings_param_specs(ControllerSettings)
SPECS = NODE_SPECS + SUPERVISOR_SPECS + CONTROLLER_SPECS
_NS = 1_000_000_000


class ControllerNode(ManagedNode):
    """The ``controller`` node (see the module docstring); managed (docs/reference.md).

    Deactivation publishes one zero command (zero wheel torques; output cmd_vel: a zero
    Twist) stamped with the newest state.
    """

    def __init__(self) -> None:
        super().__init__(NAME)

    def configure(self) -> None:
        """Parameters, controller (compiled once), publishers, subscriptions, timers."""
        self._warn = KeyedWarnings(self.get_logger())
        self._values = declare_all(self, SPECS)
        v = self._values
        try:
            settings = settings_from_values(ControllerSettings, v)
            sup_settings = settings_from_values(SupervisorSettings, v)
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        self._cmd_vel_output = settings.output == 'cmd_vel'
        if v['state_input'] == 'odom' and not self._cmd_vel_output:
            raise ParameterError("parameter 'state_input': odom needs output cmd_vel (the "
                                 'torque loop needs the wheel rates of /joint_states)')
        self._lockstep = v['mode'] == 'lockstep'
        self._plan_period_ns = int(round(v['planner_period'] * _NS))
        ts_ns = int(round(settings.control_period * _NS))
        if self._plan_period_ns % ts_ns:
            raise ParameterError(
                f"parameter 'planner_period': {v['planner_period']} s is not a multiple of "
                f'control_period {settings.control_period} s')
        self._ts_ns = ts_ns
        self._nominal = VehicleParams()
        self._frame = v['base_frame']
        self._pending_settings: ControllerSettings | None = None
        controller = TrackingController(settings, self._nominal)
        self._warm_up(controller)
        self._sup = TrackingSupervisor(controller, sup_settings)

        # latest stamps seen (even if the message was malformed) and last good values
        self._odom_seen = -1
        self._js_seen = -1
        self._ref_seen = -1
        self._pose: np.ndarray | None = None
        self._pose_t = -1
        self._omega: np.ndarray | None = None
        self._omega_t = -1
        self._last_step = -1
        self._last_hold = -1
        self._pending_t: int | None = None
        self._pending_since = 0.0
        self._watchdog = ''
        self._last_diag = -(2**62)

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._cmd_pub = self.managed_publisher(Twist, v['cmd_vel_topic'], reliable)
        if not self._cmd_vel_output:
            self._torque_pub = self.managed_publisher(WrenchStamped, 'wheel_torque', reliable)
            self._dist_pub = self.managed_publisher(WrenchStamped, 'disturbance_estimate',
                                                   reliable)
        self._diag_pub = self.managed_publisher(DiagnosticArray, 'diagnostics', reliable)
        self._tracked_pub = self.managed_publisher(Odometry, '~/reference', reliable)
        self._ref_topic = self.resolve_topic_name('reference_trajectory')
        # raw subscriptions + the struct CDR codecs: no message objects on the per-step path
        if v['state_input'] == 'plant_state':
            self.managed_subscription(JointState, 'plant_state', self._on_plant_state,
                                      reliable, raw=True)
        elif v['state_input'] == 'odom':
            self.managed_subscription(Odometry, 'odom', self._on_odom_twist, reliable,
                                      raw=True)
        else:
            self.managed_subscription(Odometry, 'odom', self._on_odom, reliable, raw=True)
            self.managed_subscription(JointState, 'joint_states', self._on_joint_states,
                                      reliable, raw=True)
        self.managed_subscription(MultiDOFJointTrajectory, 'reference_trajectory',
                                  self._on_reference, reliable, raw=True)
        self._wait_timer = self.managed_timer(
            max(v['reference_wait_timeout'], 1e-3), self._on_wait_timeout,
            clock=Clock(clock_type=ClockType.STEADY_TIME), periodic=False)
        if not self._lockstep:
            # Lockstep reads no clock (every time is a stamp; the plant waits for each command,
            # so stale stamps are caught in _step): no timer, and no need for /clock.
            self.managed_timer(0.5 * v['odom_timeout'], self._on_watchdog_timer)
        self.managed_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f'controller configured: mode={v["mode"]} output={settings.output} '
                               f'Ts={settings.control_period} s '
                               f'planner_period={v["planner_period"]} s')

    def deactivate(self) -> None:
        """One zero command stamped with the newest state; forget the plan and observer.

        A wait for a plan ends; the reactivated controller starts from its next state like a
        configured one (no reference until the next plan).
        """
        self._wait_timer.cancel()
        self._pending_t = None
        t_ns = max(self._odom_seen, self._js_seen)
        if t_ns < 0:
            t_ns = max(self.get_clock().now().nanoseconds, 0)
        if self._cmd_vel_output:
            self._cmd_pub.publish(twist_cdr(0.0, 0.0))
        else:
            self._torque_pub.publish(wheel_torque_cdr(t_ns, np.zeros(2), self._nominal,
                                                      self._frame))
        self._sup.reset()
        self.get_logger().info(f'deactivated: zero command stamped {t_ns * 1e-9:.3f} s sent')

    def _warm_up(self, controller: TrackingController) -> None:
        """One step so numba compiles (or loads its cache) before the first real step."""
        z3, z2 = np.zeros(3), np.zeros(2)
        controller.step(z3, z2, z3, z2, z2)
        controller.reset()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate all changes together; controller changes apply at the next step."""
        values = dict(self._values)
        for p in params:
            values[p.name] = p.value
        try:
            settings = settings_from_values(ControllerSettings, values)
            sup_settings = settings_from_values(SupervisorSettings, values)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        released = self._values['hold'] and not values['hold']
        self._values = values
        if settings != self._sup.controller.settings:
            self._pending_settings = settings
        self._sup.settings = sup_settings
        if released and self.active:
            self._try_step()  # the state (and plan) held so far
        return SetParametersResult(successful=True)

    # --- inputs ---------------------------------------------------------------------------
    def _went_back(self, topic: str, t: int, newest: int) -> bool:
        """True (and a throttled warning) when ``t`` is older than ``newest``.

        Time never goes back: an older stamp (a replayed stream, a restarted clock) is ignored.
        """
        if t >= newest:
            return False
        self._warn(f'{topic}_back', f'{topic} stamped {t} ns is older than the newest '
                   f'({newest} ns): ignored (time never goes back; restart the node after a '
                   'simulator reset)')
        return True

    def _on_odom(self, data: bytes) -> None:
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('odom', f'odom ignored (last good pose kept): {exc}')
            return
        if self._went_back('odom', t, self._odom_seen):
            return
        try:
            t_ns, pose, _ = odometry_cdr_to_arrays(data)
            self._pose, self._pose_t = pose, t_ns
        except InputError as exc:
            self._warn('odom', f'odom ignored (last good pose kept): {exc}')
        self._odom_seen = max(self._odom_seen, t)
        self._try_step()

    def _on_joint_states(self, data: bytes) -> None:
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('joint_states',
                       f'joint_states ignored (last good wheel speeds kept): {exc}')
            return
        if self._went_back('joint_states', t, self._js_seen):
            return
        try:
            t_ns, omega = joint_state_cdr_to_wheel_velocity(data, self._nominal)
            self._omega, self._omega_t = np.asarray(omega, dtype=np.float64), t_ns
        except InputError as exc:
            self._warn('joint_states',
                       f'joint_states ignored (last good wheel speeds kept): {exc}')
        self._js_seen = max(self._js_seen, t)
        self._try_step()

    def _on_plant_state(self, data: bytes) -> None:
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('plant_state', f'plant_state ignored (last good state kept): {exc}')
            return
        if self._went_back('plant_state', t, self._odom_seen):
            return
        try:
            t_ns, pose, omega = plant_state_cdr_to_arrays(data, self._nominal)
            self._pose, self._pose_t = pose, t_ns
            self._omega, self._omega_t = omega, t_ns
        except InputError as exc:
            self._warn('plant_state', f'plant_state ignored (last good state kept): {exc}')
        self._odom_seen = max(self._odom_seen, t)
        self._js_seen = max(self._js_seen, t)
        self._try_step()

    def _on_odom_twist(self, data: bytes) -> None:
        """``state_input: odom``: the pose and Ω = (vx, ωz) of one /odom."""
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('odom', f'odom ignored (last good state kept): {exc}')
            return
        if self._went_back('odom', t, self._odom_seen):
            return
        try:
            t_ns, pose, twist = odometry_cdr_to_arrays(data)
            self._pose, self._pose_t = pose, t_ns
            self._omega, self._omega_t = np.array([twist[0], twist[2]]), t_ns
        except InputError as exc:
            self._warn('odom', f'odom ignored (last good state kept): {exc}')
        self._odom_seen = max(self._odom_seen, t)
        self._js_seen = max(self._js_seen, t)
        self._try_step()

    def _on_reference(self, data: bytes) -> None:
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('reference_trajectory', f'reference_trajectory ignored: {exc}')
            return
        self._ref_seen = max(self._ref_seen, t)
        try:
            a = trajectory_cdr_to_arrays(data)
            ref = reference_from_wire(a.t_ns, a.offsets_ns, a.states, a.velocities,
                                      a.accelerations)
        except InputError as exc:
            self._warn('reference_trajectory',
                       f'reference_trajectory ignored (last good plan kept): {exc}')
        else:
            if not self._sup.set_reference(ref):
                self._warn('reference_order',
                           f'reference_trajectory stamped {t} ns is older than the held plan')
        if self._pending_t is not None and self._ref_seen >= self._pending_t:
            self._wait_timer.cancel()
            t_step, self._pending_t = self._pending_t, None
            self._step(t_step)

    # --- steps ----------------------------------------------------------------------------
    def _try_step(self) -> None:
        if self._values['hold']:
            return
        t = self._odom_seen
        if t != self._js_seen or t <= self._last_step or self._pending_t is not None:
            return
        if self._pose is None or self._omega is None:
            self._warn('no_state', 'no valid odometry/joint_states yet: no command')
            return
        if (self._lockstep and t % self._plan_period_ns == 0 and self._ref_seen < t
                and self.count_publishers(self._ref_topic) > 0):
            self._pending_t = t
            self._pending_since = time.monotonic()
            self._wait_timer.reset()
            return
        self._step(t)

    def _on_wait_timeout(self) -> None:
        self._wait_timer.cancel()
        if self._pending_t is None:
            return
        t, self._pending_t = self._pending_t, None
        self._warn('reference_wait',
                   f'no /reference_trajectory stamped {t * 1e-9:.3f} s after '
                   f'{time.monotonic() - self._pending_since:.2f} s: using the plan held')
        self._step(t)

    def _state_stale(self, t_ns: int) -> bool:
        limit = self._values['odom_timeout']
        return (ns_to_seconds(t_ns - self._pose_t) > limit
                or ns_to_seconds(t_ns - self._omega_t) > limit)

    def _step(self, t_ns: int) -> None:
        self._last_step = t_ns
        if self._pending_settings is not None:
            settings, self._pending_settings = self._pending_settings, None
            self._sup.controller = TrackingController(settings, self._nominal)
            self.get_logger().info('controller settings changed: controller rebuilt')
        t = ns_to_seconds(t_ns)
        if self._state_stale(t_ns):
            out = self._sup.hold(t)
        else:
            out = self._sup.step(t, self._pose, self._omega)
        self._publish(t_ns, out)

    def _on_watchdog_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if (now == 0 or self._pose is None or self._omega is None or now <= self._last_step
                or now <= self._last_hold):
            return
        if self._state_stale(now):
            # not _last_step: a state pair stamped `now` arriving next still gets its command
            self._last_hold = now
            self._warn('state_stale', f'state stale at t={now * 1e-9:.3f} s: zero '
                       f'{"velocity" if self._cmd_vel_output else "torque"}')
            self._publish(now, self._sup.hold(ns_to_seconds(now)))

    def _publish(self, t_ns: int, out) -> None:
        tau = out.torque
        if self._cmd_vel_output:  # the command itself: every step
            self._cmd_pub.publish(twist_cdr(out.cmd_velocity[0], out.cmd_velocity[1]))
        else:
            self._torque_pub.publish(wheel_torque_cdr(t_ns, tau, self._nominal, self._frame))
            k = t_ns // self._ts_ns  # step index of the stamp (watchdog holds: the step before)
            if k % self._values['cmd_vel_divider'] == 0:
                self._cmd_pub.publish(twist_cdr(out.cmd_velocity[0], out.cmd_velocity[1]))
            if k % self._values['disturbance_estimate_divider'] == 0:
                self._dist_pub.publish(body_wrench_cdr(t_ns, out.disturbance_estimate,
                                                       self._frame))
        if out.watchdog == TRACKING:  # after the command: nothing in the loop waits for it
            self._tracked_pub.publish(reference_cdr(t_ns, out.ref_pose, out.ref_velocity,
                                                    self._frame))
        changed = out.watchdog != self._watchdog
        if not changed and (t_ns - self._last_diag) * 1e-9 < self._values['diagnostics_period']:
            return
        self._watchdog = out.watchdog
        self._last_diag = t_ns
        level = OK if out.watchdog == TRACKING else WARN
        if out.watchdog != TRACKING:
            self.get_logger().warning(f'watchdog: {out.watchdog} at t={t_ns * 1e-9:.3f} s',
                                      throttle_duration_sec=1.0)
        self._diag_pub.publish(diagnostic_array(t_ns, NAME, level, out.watchdog, {
            'watchdog': out.watchdog,
            'mode': self._values['mode'],
            'output': self._sup.controller.settings.output,
            'cmd_v': float(out.cmd_velocity[0]),
            'cmd_omega': float(out.cmd_velocity[1]),
            'saturated': bool(out.saturated),
            'torque_r': float(tau[0]),
            'torque_l': float(tau[1]),
            'velocity_error_v': float(out.velocity_error[0]),
            'velocity_error_omega': float(out.velocity_error[1]),
            'reference_age_s': float(out.reference_age_s),
            'state_stale': out.watchdog == STATE_STALE,
        }))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``controller`` / ``ppc-controller``; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(ControllerNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
