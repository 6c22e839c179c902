"""``plant`` node: the skid-slip vehicle simulator and the graph's clock (SPEC §5, lockstep.md).

Deadman (both modes): without a valid command stamped within ``command_timeout`` of the
plant's sim time, the ``deadman`` policy acts: ``brake`` (default) drives the wheel speeds
to rest within the torque limit (``ppc_ros.plant.deadman``), ``coast`` applies zero torque.
Malformed commands (NaN, wrong frame, empty message) are logged (throttled) and the last
valid command is kept; a wheel torque beyond ``tau_max`` is clipped to it and logged
(throttled).

The per-wheel torque disturbance τd itself is a closed-form function of the
``disturbance.*`` parameters (``ppc_ros.plant.disturbance``); it is also reported in
``/diagnostics`` and in ``PlantState.disturbance_torque`` of the in-process plant.
``base: velocity``: a unicycle with slip (``ppc_ros.plant.velocity_plant``) driven by a Twist.

Details: docs/reference.md, "Code notes".
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from ppc_ros.conversions.diagnostics import OK, WARN, diagnostic_array
from ppc_ros.conversions.state import joint_state_cdr, odometry_cdr, plant_state_cdr
from ppc_ros.conversions.time import clock_cdr
from ppc_ros.conversions.wrench import (
    body_wrench_cdr,
    velocity_command_from_cdr,
    wheel_torques_from_cdr,
)
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.model import VehicleParams
from ppc_ros.nodes.common import KeyedWarnings, ParameterError, ParamSpec, parse_help, run_node
from ppc_ros.nodes.lifecycle import ManagedNode
from ppc_ros.nodes.settings_params import (
    declare_all,
    settings_from_values,
    settings_param_specs,
    with_default_params_file,
)
from ppc_ros.plant.deadman import DEADMAN_POLICIES, deadman_torque
from ppc_ros.plant.disturbance import (
    PROFILES,
    disturbance_from_spec,
    parameter_groups,
    parameters_to_spec,
)
from ppc_ros.plant.plant import Plant, PlantState
from ppc_ros.plant.velocity_plant import VelocityBaseSettings, VelocityPlant

NAME = 'plant'
SUMMARY = (
    'Skid-slip UGV plant and sim clock: /wheel_torque in; /clock, /odom, /joint_states, '
    '/disturbance and /diagnostics out, in real time (rate factor) or lockstep.'
)
_NS = 1_000_000_000

_VEHICLE_KEYS = ('b', 'r', 'd', 'm', 'm_w', 'J_c', 'J', 'J_m')
DISTURBANCE_SPECS = [
    ParamSpec('disturbance.profile', 'paper', 'slip/skid/torque-disturbance profile '
              '(ppc_ros.plant.disturbance)', choices=tuple(PROFILES), read_only=True),
    *(spec for cls, prefix, keys in parameter_groups()
      for spec in settings_param_specs(cls, prefix, keys)),
]


SPECS = [
    ParamSpec('mode', 'realtime', 'realtime: step on a wall-clock timer scaled by rate; lockstep: '
              'step k once /wheel_torque t_k arrived',
              choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('base', 'torque', 'torque: skid-slip plant driven by /wheel_torque; velocity: '
              'unicycle with slip driven by the cmd_vel_topic Twist',
              choices=('torque', 'velocity'), read_only=True),
    ParamSpec('cmd_vel_topic', 'cmd_vel', 'base velocity: the Twist command topic',
              read_only=True),
    ParamSpec('rate', 1.0, 'realtime mode: sim seconds per wall second (1.0 = wall clock, '
              '5.0 = five times faster)', '', 0.01, 1000.0),
    ParamSpec('control_period', 0.01, 'plant step Ts; step k is at t_k = k*Ts', 's', 1e-4,
              1.0, read_only=True),
    ParamSpec('substeps', 4, 'RK4 sub-steps per control period', '', 1, 1000,
              read_only=True),
    ParamSpec('command_timeout', 0.1, 'deadman: the deadman policy acts when no valid '
              'command stamped within this of the plant time arrived (sim time)', 's', 0.0,
              3600.0),
    ParamSpec('deadman', 'brake', 'deadman policy: brake = drive the wheel speeds to rest '
              'within tau_max; coast = zero torque', choices=DEADMAN_POLICIES),
    ParamSpec('deadman_brake_time', 0.02, 'brake policy: time constant of the wheel-speed '
              'decay below the torque limit', 's', 1e-3, 10.0),
    ParamSpec('lockstep_timeout', 1.0, 'lockstep: wall-time bound of the wait for the '
              'command stamped t_k, then step with the deadman policy', 's', 1e-3, 3600.0),
    ParamSpec('startup_republish_period', 0.25, 'until the first valid command, re-publish the '
              't_0 state this often (wall time)', 's', 1e-3, 60.0),
    ParamSpec('wait_for_command', False, 'realtime: hold the t_0 state (re-published) until '
              'the first valid command, then start the clock', read_only=True),
    ParamSpec('initial_x', 0.0, 'initial x in odom', 'm', -1e7, 1e7, read_only=True),
    ParamSpec('initial_y', 0.0, 'initial y in odom', 'm', -1e7, 1e7, read_only=True),
    ParamSpec('initial_theta', 0.0, 'initial heading', 'rad', -1e3, 1e3, read_only=True),
    ParamSpec('initial_v', 0.0, 'initial wheel-derived speed v', 'm/s', -100.0, 100.0,
              read_only=True),
    ParamSpec('initial_omega', 0.0, 'initial wheel-derived yaw rate omega', 'rad/s', -100.0,
              100.0, read_only=True),
    *settings_param_specs(VehicleParams, only=('tau_max',)),
    *settings_param_specs(VehicleParams, 'vehicle.', _VEHICLE_KEYS),
    *settings_param_specs(VelocityBaseSettings, 'velocity_base.'),
    *DISTURBANCE_SPECS,
    ParamSpec('odom_frame', 'odom', 'world frame of /odom', read_only=True),
    ParamSpec('base_frame', 'base_link', 'body frame: /odom child, /wheel_torque and '
              '/disturbance frame', read_only=True),
    ParamSpec('clock_divider', 1, 'publish /clock every n steps', '', 1, 100000),
    ParamSpec('odom_divider', 1, 'publish /odom every n steps (1 in lockstep)', '', 1,
              100000),
    ParamSpec('joint_states_divider', 1, 'publish /joint_states every n steps (1 in '
              'lockstep)', '', 1, 100000),
    ParamSpec('disturbance_divider', 1, 'publish /disturbance every n steps', '', 1, 100000),
    ParamSpec('diagnostics_period', 1.0, 'publish /diagnostics this often (sim time; 0 = '
              'every step)', 's', 0.0, 3600.0),
]


def _check_cross(values: dict[str, Any]) -> str:
    """Cross-parameter rules; returns the reason for rejection or ''."""
    if values['mode'] == 'lockstep':
        for name in ('odom_divider', 'joint_states_divider'):
            if values[name] != 1:
                return (f"parameter '{name}': must be 1 in lockstep mode (the controller "
                        f'answers every state), got {values[name]}')
    return ''


def velocity_base_from_values(values: dict[str, Any]) -> VelocityBaseSettings:
    """VelocityBaseSettings from the ``velocity_base.*`` parameters (ParameterError)."""
    try:
        return settings_from_values(VelocityBaseSettings, values, 'velocity_base.')
    except ConfigError as exc:
        raise ParameterError(str(exc)) from None


def vehicle_from_values(values: dict[str, Any]) -> VehicleParams:
    """VehicleParams from the ``vehicle.*`` and ``tau_max`` parameters (ParameterError)."""
    try:
        vehicle = settings_from_values(VehicleParams, values, 'vehicle.')
        return replace(vehicle, tau_max=values['tau_max'])
    except ConfigError as exc:
        raise ParameterError(str(exc)) from None


class PlantNode(ManagedNode):
    """The ``plant`` node (see the module docstring); managed (docs/reference.md).

    Activation publishes the current state (and the clock) and restarts the wait for a
    command; while inactive the plant neither steps nor takes commands.
    """

    def __init__(self) -> None:
        super().__init__(NAME)

    def configure(self) -> None:
        """Parameters, plant model (compiled once), publishers, command subscription, timer."""
        self._values = v = declare_all(self, SPECS)
        reason = _check_cross(v)
        if reason:
            raise ParameterError(reason)
        params = vehicle_from_values(v)
        try:
            disturbance = disturbance_from_spec(parameters_to_spec(v))
        except ConfigError as exc:
            raise ParameterError(f'parameter {str(exc).split(":")[0]!r}: {exc}') from None
        self._params = params
        self._ts = float(v['control_period'])
        self._ts_ns = int(round(self._ts * _NS))
        self._velocity_base = v['base'] == 'velocity'
        substep = self._ts / v['substeps']
        self._plant = (VelocityPlant(velocity_base_from_values(v), disturbance, params, substep)
                       if self._velocity_base else Plant(params, disturbance, substep))
        self._command_topic = (v['cmd_vel_topic'] if self._velocity_base
                               else 'wheel_torque')
        pose = (v['initial_x'], v['initial_y'], v['initial_theta'])
        velocity = (v['initial_v'], v['initial_omega'])
        self._plant.step((0.0, 0.0), self._ts)  # compile (or load the numba cache) now
        self._state = self._plant.reset(pose, velocity, 0.0)
        self._lockstep = v['mode'] == 'lockstep'
        self._odom_frame = v['odom_frame']
        self._base_frame = v['base_frame']

        self._k = 0
        self._cmd = np.zeros(2)
        self._cmd_t_ns: int | None = None  # sim time the last valid command was accepted
        self._deadman = True
        self._started = False  # a valid command has been accepted
        self._wait_start = time.monotonic()
        self._last_publish_wall = 0.0
        self._accepted = 0
        self._rejected = 0
        self._stale = 0
        self._clipped = 0
        self._warnings = KeyedWarnings(self.get_logger())
        self._timeouts = 0
        self._timeouts_reported = 0
        self._last_diag_ns: int | None = None
        self._diag_wall = (time.monotonic(), 0)

        # The per-step topics go out as bytes built by the struct CDR codecs and the command
        # comes in raw (no message objects, docs/reference.md "Code notes").
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._clock_pub = self.managed_publisher(ClockMsg, 'clock', reliable)
        self._odom_pub = self.managed_publisher(Odometry, 'odom', reliable)
        self._js_pub = self.managed_publisher(JointState, 'joint_states', reliable)
        self._state_pub = self.managed_publisher(JointState, 'plant_state', reliable)
        self._dist_pub = self.managed_publisher(WrenchStamped, 'disturbance', reliable)
        self._diag_pub = self.managed_publisher(DiagnosticArray, 'diagnostics', reliable)
        if self._velocity_base:
            self.managed_subscription(Twist, self._command_topic, self._on_twist, reliable,
                                      raw=True)
        else:
            self.managed_subscription(WrenchStamped, 'wheel_torque', self._on_command,
                                      reliable, raw=True)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self._lockstep:
            check = min(0.05, v['lockstep_timeout'] / 4, v['startup_republish_period'] / 2)
            self._timer = self.managed_timer(check, self._on_lockstep_check, clock=steady)
        else:
            self._timer = self.managed_timer(self._ts / v['rate'], self._on_realtime_timer,
                                            clock=steady)
        self.managed_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'plant configured: mode={v["mode"]} Ts={self._ts} s substeps={v["substeps"]} '
            f'disturbance={disturbance.profile} base={v["base"]}'
            + ('' if self._lockstep else f' rate={v["rate"]}')
        )

    def activate(self) -> None:
        """The state of step k (t_0 at the first activation) out now; the wait starts."""
        self._publish(self._state, force=True)
        self._wait_start = time.monotonic()

    # --- parameters -----------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        values = dict(self._values)
        for p in params:
            values[p.name] = p.value
        reason = _check_cross(values)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        old_rate = self._values['rate']
        self._values = values
        if not self._lockstep and values['rate'] != old_rate:
            self._timer.timer_period_ns = int(round(self._ts / values['rate'] * _NS))
        return SetParametersResult(successful=True)

    # --- input ----------------------------------------------------------------------------
    def _warn(self, text: str, kind: str = 'input') -> None:
        """Warn at most once a second (wall) per kind, so one kind never hides another."""
        self._warnings(kind, text)

    @property
    def _t_ns(self) -> int:
        return self._k * self._ts_ns

    def _on_command(self, data: bytes) -> None:
        try:
            stamp, tau = wheel_torques_from_cdr(data, self._params, self._base_frame)
        except InputError as exc:
            self._rejected += 1
            self._warn(f'/wheel_torque rejected (last valid command kept): {exc}')
            return
        now = self._t_ns
        if not self._lockstep:
            age = now - stamp
            if age > self._values['command_timeout'] * _NS or age < 0:
                self._stale += 1
                self._warn(f'/wheel_torque stamped {stamp * 1e-9:.3f} s dropped: '
                           f'{"stale" if age > 0 else "ahead of the plant"} at plant time '
                           f'{now * 1e-9:.3f} s (command_timeout '
                           f'{self._values["command_timeout"]} s); the deadman is not reset',
                           'stale')
                return
            self._accept(self._clip(tau, stamp), stamp)
            self._started = True
            return
        if stamp < now:
            self._stale += 1
            return  # a repeat, or a command that came after its step's timeout
        if stamp > now:
            self._rejected += 1
            self._warn(f'/wheel_torque stamped {stamp * 1e-9:.3f} s is ahead of the plant '
                       f'({now * 1e-9:.3f} s): ignored')
            return
        self._accept(self._clip(tau, stamp), stamp)
        self._started = True
        try:
            self._advance()
        except Exception:
            # a SIGINT/SIGTERM shut the context down mid-step: publishing fails, which is
            # the normal end of the run, not an error worth a FATAL log
            if self.context.ok():
                raise

    def _on_twist(self, data: bytes) -> None:
        """A velocity command: the command of the step the plant is at (a Twist has no stamp)."""
        try:
            cmd = velocity_command_from_cdr(data)
        except InputError as exc:
            self._rejected += 1
            self._warn(f'/{self._command_topic} rejected (last valid command kept): {exc}')
            return
        self._accept(cmd, self._t_ns)
        self._started = True
        if not self._lockstep:
            return
        try:
            self._advance()
        except Exception:
            if self.context.ok():  # see _on_command
                raise

    def _clip(self, tau: np.ndarray, stamp: int) -> np.ndarray:
        """Log (throttled) and count wheel torques beyond ±tau_max (past wire rounding).

        The plant clips every wheel torque to ±tau_max when it steps (``Plant.step``
        saturates; ``PlantState.saturated`` reports it), so ``tau`` is returned as is: the
        applied torque is the same, and the node stays bit-identical to the in-process plant.
        """
        limit = self._params.tau_max
        if np.all(np.abs(tau) <= limit * (1.0 + 1e-9)):
            return tau
        self._clipped += 1
        self._warn(f'/wheel_torque stamped {stamp * 1e-9:.3f} s: wheel torques '
                   f'({tau[0]:.6g}, {tau[1]:.6g}) N*m beyond tau_max {limit} clipped '
                   f'({self._clipped} commands clipped so far)', 'clipped')
        return tau

    def _accept(self, tau: np.ndarray, stamp: int) -> None:
        self._cmd = tau
        self._cmd_t_ns = min(int(stamp), self._t_ns)
        self._accepted += 1

    def _on_lockstep_check(self) -> None:
        now = time.monotonic()
        if not self._started:
            if now - self._last_publish_wall >= self._values['startup_republish_period']:
                self.get_logger().info(f'lockstep: waiting for the first /{self._command_topic} '
                                       f'stamped {self._t_ns * 1e-9:.3f} s',
                                       throttle_duration_sec=5.0)
                self._publish(self._state, force=True)
            return
        waited = now - self._wait_start
        if waited > self._values['lockstep_timeout']:
            self._timeouts += 1
            self._warn(f'lockstep: no /{self._command_topic} stamped '
                       f'{self._t_ns * 1e-9:.3f} s after '
                       f'{waited:.2f} s: stepping with the deadman policy '
                       f'({self._timeouts} timeouts so far)')
            self._advance()

    # --- stepping -------------------------------------------------------------------------
    def _command_for_step(self) -> np.ndarray | tuple[float, float]:
        timeout_ns = self._values['command_timeout'] * _NS
        fresh = self._cmd_t_ns is not None and self._t_ns - self._cmd_t_ns <= timeout_ns
        if fresh != (not self._deadman):
            self._deadman = not fresh
            if self._deadman and self._cmd_t_ns is not None:
                policy = 'zero velocity' if self._velocity_base else self._values['deadman']
                self._warn(f'deadman: no valid /{self._command_topic} for more than '
                           f'{self._values["command_timeout"]} s: {policy}', 'deadman')
        if fresh:
            return self._cmd
        if self._velocity_base:
            return (0.0, 0.0)
        return deadman_torque(self._values['deadman'], self._params,
                              self._state.wheel_velocity, self._values['deadman_brake_time'])

    def _on_realtime_timer(self) -> None:
        if self._started or not self._values['wait_for_command']:
            self._advance()
            return
        now = time.monotonic()
        if now - self._last_publish_wall >= self._values['startup_republish_period']:
            self.get_logger().info(f'realtime: waiting for the first /{self._command_topic} '
                                   f'stamped {self._t_ns * 1e-9:.3f} s',
                                   throttle_duration_sec=5.0)
            self._publish(self._state, force=True)

    def _advance(self) -> None:
        state = self._plant.step(self._command_for_step(), self._ts)
        self._k += 1
        self._state = state
        self._publish(state)
        self._wait_start = time.monotonic()

    def _publish(self, state: PlantState, force: bool = False) -> None:
        t_ns, k, v = self._t_ns, self._k, self._values
        # The controller's input first (it computes while the rest goes out); then /odom and
        # /clock, in this order: a lockstep planner plans at a /clock tick from the /odom of
        # the same stamp, already delivered then, and on obstacle ticks the obstacle
        # publisher → planner → controller chain starts from /clock; then what only viewers
        # and bags use.
        self._state_pub.publish(plant_state_cdr(t_ns, state.pose, state.body_twist,
                                                state.wheel_velocity, state.applied_torque,
                                                self._params))
        if force or k % v['odom_divider'] == 0:
            self._odom_pub.publish(odometry_cdr(t_ns, state.pose, state.body_twist,
                                                self._odom_frame, self._base_frame))
        if force or k % v['clock_divider'] == 0:
            self._clock_pub.publish(clock_cdr(t_ns))
        if force or k % v['joint_states_divider'] == 0:
            self._js_pub.publish(joint_state_cdr(
                t_ns, state.wheel_velocity,
                None if self._velocity_base else state.applied_torque, self._params))
        if not self._velocity_base and (force or k % v['disturbance_divider'] == 0):
            self._dist_pub.publish(body_wrench_cdr(t_ns, state.lumped_disturbance,
                                                   self._base_frame))
        self._last_publish_wall = time.monotonic()
        period_ns = v['diagnostics_period'] * _NS
        if self._last_diag_ns is None or t_ns - self._last_diag_ns >= period_ns:
            self._publish_diagnostics(t_ns, state)

    def _publish_diagnostics(self, t_ns: int, state: PlantState) -> None:
        wall, k0 = self._diag_wall
        now = time.monotonic()
        rate = (self._k - k0) * self._ts / (now - wall) if now > wall else 0.0
        self._diag_wall = (now, self._k)
        self._last_diag_ns = t_ns
        new_timeouts = self._timeouts - self._timeouts_reported
        self._timeouts_reported = self._timeouts
        problems = []
        if self._deadman:
            problems.append(f'deadman: {self._values["deadman"]}')
        if new_timeouts:
            problems.append(f'{new_timeouts} lockstep timeouts')
        eta1, eta2, mu = (float(x) for x in state.slip)
        x, y, theta = (float(q) for q in state.pose)
        vx, vy, wz = (float(q) for q in state.body_twist)
        self._diag_pub.publish(diagnostic_array(
            t_ns, NAME, WARN if problems else OK, '; '.join(problems) or 'running', {
                'mode': self._values['mode'],
                'step': self._k,
                'sim_time_s': t_ns * 1e-9,
                'rate_achieved': rate,
                'commands_accepted': self._accepted,
                'commands_rejected': self._rejected,
                'commands_stale': self._stale,
                'commands_clipped': self._clipped,
                'deadman_policy': self._values['deadman'],
                'lockstep_timeouts': self._timeouts,
                'deadman': self._deadman,
                'saturated': state.saturated,
                'x': x,
                'y': y,
                'theta': theta,
                'vx': vx,
                'vy': vy,
                'wz': wz,
                'eta1': eta1,
                'eta2': eta2,
                'mu': mu,
                'tau_d_r': float(state.disturbance_torque[0]),
                'tau_d_l': float(state.disturbance_torque[1]),
                'lumped_force': float(state.lumped_disturbance[0]),
                'lumped_torque': float(state.lumped_disturbance[1]),
            }))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``plant`` / ``ppc-plant``; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(PlantNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
