"""``planner`` node: NMPC (PANOC) reference trajectories from odometry, goal and obstacles.

Subscribes ``/odom`` (nav_msgs/Odometry) through a :class:`~ppc_ros.nodes.common.TapNode`
(the messages wait in the middleware and only the newest is taken and decoded when a plan
needs the state: no executor event per plant step), ``/goal_pose``
(geometry_msgs/PoseStamped), ``/obstacles`` (sensor_msgs/PointCloud2, fields x, y, vx, vy,
radius, id) and, in ``lockstep``, ``/clock`` (raw). Publishes ``/reference_trajectory``
(trajectory_msgs/MultiDOFJointTrajectory, stamped with the plan time), ``/plan``
(nav_msgs/Path) and ``/diagnostics``.

Details: docs/reference.md, "Code notes".
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.conversions.diagnostics import OK, WARN, diagnostic_array
from ppc_ros.conversions.global_plan import path_to_arrays
from ppc_ros.conversions.obstacles import pointcloud_to_obstacles
from ppc_ros.conversions.state import odometry_cdr_to_arrays
from ppc_ros.conversions.trajectory import (
    cdr_stamp_ns,
    goal_to_array,
    plan_to_path_cdr,
    plan_to_trajectory_cdr,
)
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.geometry import ns_to_seconds
from ppc_ros.global_planning.route import RouteFollower, RouteSettings, RouteStep
from ppc_ros.nodes.common import (
    KeyedWarnings,
    ParameterError,
    ParamSpec,
    TapNode,
    parse_help,
    run_node,
)
from ppc_ros.nodes.lifecycle import ManagedNode
from ppc_ros.nodes.settings_params import (
    declare_all,
    settings_from_values,
    settings_param_specs,
    with_default_params_file,
)
from ppc_ros.planning import NmpcPlanner, PlannerSettings, PlanStatus
from ppc_ros.planning_supervisor import (
    NO_GOAL,
    NO_ODOMETRY,
    PlanDecision,
    PlanningPolicy,
    PlanningSupervisor,
)

NAME = 'planner'
SUMMARY = (
    'NMPC planner (PANOC): plans from /odom, /goal_pose and /obstacles and publishes '
    '/reference_trajectory, /plan and /diagnostics; brakes to rest when no good plan exists.'
)

NODE_SPECS = [
    ParamSpec('mode', 'realtime', 'realtime: plan on a timer at rate; lockstep: plan on each '
              '/odom stamped at a planning tick', choices=('realtime', 'lockstep'),
              read_only=True),
    ParamSpec('rate', 10.0, 'planning rate; planner period = 1/rate', 'Hz', 0.1, 100.0,
              read_only=True),
    ParamSpec('control_period', 0.01, 'plant step Ts; in lockstep 1/rate must be a multiple '
              '(plan_every = round(1/(rate*Ts)))', 's', 1e-4, 1.0, read_only=True),
    ParamSpec('obstacle_period', 0.1, 'period of /obstacles on sim time; lockstep waits for '
              'the message of the latest multiple <= t_k (0: never wait)', 's', 0.0, 10.0),
    ParamSpec('obstacle_wait_timeout', 2.0, 'lockstep: wall-time bound of the waits for the '
              "tick's /obstacles and /odom", 's', 0.0, 60.0),
    ParamSpec('odom_poll_period', 0.0005, "lockstep: how often the /odom of a tick is looked "
              'for until it arrives (wall time)', 's', 1e-5, 1.0, read_only=True),
    ParamSpec('frame_id', 'odom', 'world frame of odometry, goal, obstacles and plans',
              read_only=True),
    ParamSpec('publish_path', True, 'also publish /plan (nav_msgs/Path)'),
    ParamSpec('goal', [], 'goal [x, y, theta] in frame_id held from start-up; /goal_pose '
              'replaces it (empty: wait for one)', 'm, m, rad', read_only=True),
    ParamSpec('route_topic', 'global_plan', 'nav_msgs/Path followed as a moving goal '
              'route.lookahead ahead along it (empty: no route)', read_only=True),
    ParamSpec('route_durability', 'transient_local', 'QoS durability of the route subscription: '
              'transient_local (latched) or volatile (Nav2)',
              choices=('transient_local', 'volatile'), read_only=True),
]
_ROUTE_KEYS = ('lookahead', 'corridor', 'heading_window')
ROUTE_SPECS = settings_param_specs(RouteSettings, 'route.', _ROUTE_KEYS)
POLICY_SPECS = settings_param_specs(PlanningPolicy)
PLANNER_SPECS = settings_param_specs(PlannerSettings)
SPECS = NODE_SPECS + ROUTE_SPECS + POLICY_SPECS + PLANNER_SPECS
_NS = 1_000_000_000


class PlannerNode(ManagedNode):
    """The ``planner`` node (see the module docstring); managed (docs/reference.md).

    Deactivation publishes one braking plan from the latest odometry.
    """

    def __init__(self) -> None:
        super().__init__(NAME)

    def configure(self) -> None:
        """Parameters, planner (compiled once), goal, publishers, subscriptions, timers."""
        self._warn = KeyedWarnings(self.get_logger())
        self._values = declare_all(self, SPECS)
        v = self._values
        try:
            settings = settings_from_values(PlannerSettings, v)
            policy = settings_from_values(PlanningPolicy, v)
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        self._period_ns = int(round(_NS / v['rate']))
        ts_ns = int(round(v['control_period'] * _NS))
        if v['mode'] == 'lockstep' and self._period_ns % ts_ns:
            raise ParameterError(
                f"parameter 'rate': planner period {self._period_ns} ns is not a multiple of "
                f'control_period {ts_ns} ns (lockstep plans on plant steps)')
        self._frame = v['frame_id']
        self._lockstep = v['mode'] == 'lockstep'
        self._obstacle_period_ns = int(round(v['obstacle_period'] * _NS))
        self._pending_settings: PlannerSettings | None = None

        planner = NmpcPlanner(settings)
        self._warm_up(planner, settings)
        self._sup = PlanningSupervisor(planner, settings, policy)
        try:
            self._route_settings = settings_from_values(RouteSettings, v, 'route.')
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        self._route: RouteFollower | None = None
        self._route_step: RouteStep | None = None
        if v['goal'] is not None:
            reason = self._sup.set_goal(v['goal'])
            if reason:
                raise ParameterError(f"parameter 'goal': {reason}")
            self.get_logger().info(f'goal set from parameter: {v["goal"]}')

        self._odom_raw: bytes | None = None
        self._odom_raw_t = -1
        self._odom_parsed_t = -1
        self._odom_stamp: int | None = None  # stamp (ns) of the state the supervisor holds
        self._obstacle_stamp: int | None = None  # stamp (ns) of its newest obstacles
        self._last_tick = -1
        self._pending_t: int | None = None
        self._pending_since = 0.0
        self._last_plan_t = -1
        self._last_now = -1  # realtime: the latest node-clock time a plan was considered at

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._traj_pub = self.managed_publisher(MultiDOFJointTrajectory, 'reference_trajectory',
                                               reliable)
        self._path_pub = self.managed_publisher(Path, 'plan', reliable)
        self._diag_pub = self.managed_publisher(DiagnosticArray, 'diagnostics', reliable)
        self._obstacle_topic = self.resolve_topic_name('obstacles')
        # keep-last 1: only the newest /odom is ever used
        self._taps = self.own(TapNode(self))
        self._odom_tap = self._taps.tap(
            Odometry, 'odom', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.managed_subscription(PoseStamped, 'goal_pose', self._on_goal, reliable)
        if v['route_topic']:
            own = self.resolve_topic_name('plan')
            if self.resolve_topic_name(v['route_topic']) == own:
                raise ParameterError(
                    f"parameter 'route_topic': {v['route_topic']!r} is the planner's own "
                    f'output {own} (its NMPC plan); point it at the global path, e.g. remap '
                    "a Nav2 planner server's plan to /global_plan")
            durability = (DurabilityPolicy.TRANSIENT_LOCAL
                          if v['route_durability'] == 'transient_local'
                          else DurabilityPolicy.VOLATILE)
            self.managed_subscription(
                Path, v['route_topic'], self._on_route,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=durability))
        self.managed_subscription(PointCloud2, 'obstacles', self._on_obstacles, reliable)
        self._wait_timer = self.managed_timer(
            max(v['obstacle_wait_timeout'], 1e-3), self._on_wait_timeout,
            clock=Clock(clock_type=ClockType.STEADY_TIME), periodic=False)
        self._odom_poll = self.managed_timer(
            v['odom_poll_period'], self._on_odom_poll,
            clock=Clock(clock_type=ClockType.STEADY_TIME), periodic=False)
        if self._lockstep:
            self.managed_subscription(ClockMsg, 'clock', self._on_clock, reliable, raw=True)
        else:
            self.managed_timer(1.0 / v['rate'], self._on_timer)
        self.managed_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'planner configured: mode={v["mode"]} rate={v["rate"]} Hz N={settings.horizon} '
            f'dt={settings.dt} s')

    # --- set-up ---------------------------------------------------------------------------
    def _warm_up(self, planner, settings: PlannerSettings) -> None:
        """Run one plan so numba compiles (or loads its cache) before the first real tick."""
        t0 = time.perf_counter()
        planner.plan(0.0, np.zeros(3), np.zeros(2), np.array([1.0, 0.0, 0.0]),
                     np.array([[0.5, 1.0, 0.0, 0.0, 0.1]]))
        planner.reset()
        self.get_logger().info(f'planner warm-up (compile/cache load) took '
                               f'{time.perf_counter() - t0:.2f} s')

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate first (settings constructor / policy), apply at the next planning tick."""
        values = dict(self._values)
        for p in params:
            values[p.name] = p.value
        try:
            settings = settings_from_values(PlannerSettings, values)
            policy = settings_from_values(PlanningPolicy, values)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._values = values
        if settings != self._sup.settings:
            self._pending_settings = settings
        self._sup.policy = policy
        return SetParametersResult(successful=True)

    def _apply_pending_settings(self) -> None:
        if self._pending_settings is None:
            return
        settings, self._pending_settings = self._pending_settings, None
        self._sup.planner = NmpcPlanner(settings)
        self._sup.settings = settings
        self.get_logger().info('planner settings changed: planner rebuilt (warm start dropped)')

    # --- inputs ---------------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        try:
            t = cdr_stamp_ns(data)
        except InputError as exc:
            self._warn('clock', f'clock ignored: {exc}')
            return
        if t < self._last_tick:
            self._warn('clock_back', f'clock went back to {t} ns from {self._last_tick} ns: '
                       'ignored (time never goes back)')
            return
        if t % self._period_ns == 0 and t > self._last_tick:
            self._last_tick = t
            self._pending_t = t
            self._pending_since = time.monotonic()
            self._service_pending()

    def _take_odom(self) -> None:
        """Keep the newest /odom waiting in the tap (its stamp read, the rest not yet)."""
        for data in self._odom_tap.take_all():
            try:
                t = cdr_stamp_ns(data)
            except InputError as exc:
                self._warn('odom', f'odom ignored: {exc}')
                continue
            if t >= self._odom_raw_t:
                self._odom_raw, self._odom_raw_t = data, t
            else:
                self._warn('odom_back', f'odom stamped {t} ns is older than the newest '
                           f'({self._odom_raw_t} ns): ignored (time never goes back)')

    def _on_odom_poll(self) -> None:
        self._service_pending()

    def _parse_latest_odom(self) -> None:
        """Deserialise the newest /odom (only when a plan needs it); keep the last good one."""
        self._take_odom()
        if self._odom_raw is None or self._odom_raw_t == self._odom_parsed_t:
            return
        self._odom_parsed_t = self._odom_raw_t
        try:
            t_ns, pose, twist = odometry_cdr_to_arrays(self._odom_raw, self._frame)
            self._sup.set_odometry(ns_to_seconds(t_ns), pose, (twist[0], twist[2]))
            self._odom_stamp = t_ns
        except InputError as exc:
            self._warn('odom', f'odom ignored (last good state kept): {exc}')

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            _, goal = goal_to_array(msg, self._frame)
        except InputError as exc:
            self.get_logger().warning(f'goal ignored: {exc}')  # user input: never throttled
            return
        if self._route is not None:
            self._route = self._route_step = None
            self.get_logger().info('/goal_pose replaces the route being followed')
        reason = self._sup.set_goal(goal)
        if reason:
            self.get_logger().warning(reason)
        else:
            self.get_logger().info(f'goal set: {goal.tolist()}')

    def _on_route(self, msg: Path) -> None:
        """A new route replaces the old one; an empty one ends it (the goal reached is kept)."""
        topic = self._values['route_topic']
        if msg.header.frame_id != self._frame:
            self._warn('route', f'{topic} ignored: frame {msg.header.frame_id!r}, expected '
                       f'{self._frame!r} (no tf lookup; publish the route in frame_id)')
            return
        try:
            _, xy, headings = path_to_arrays(msg)
        except InputError as exc:
            self._warn('route', f'{topic} ignored (route kept): {exc}')
            return
        if len(xy) == 0:
            if self._route is not None:
                self.get_logger().info(f'{topic}: empty route; the last goal is kept')
            self._route = self._route_step = None
            return
        destination = np.array([xy[-1, 0], xy[-1, 1], headings[-1]])
        self._route = RouteFollower(xy, destination, self._route_settings)
        self._route_step = None
        self.get_logger().info(f'{topic}: route of {len(xy)} poses, {self._route.length:.1f} m '
                               f'to {np.round(destination, 3).tolist()}')

    def _follow_route(self) -> None:
        """Move the goal along the route to the robot's latest odometry (RouteFollower)."""
        pose = self._sup.odometry_pose
        if self._route is None or pose is None:
            return
        step = self._route.step(pose)
        self._route_step = step
        reason = self._sup.set_goal(step.goal)
        if reason:
            self._warn('route_goal', f'route goal: {reason}')
        if step.replan:
            self._warn('route_corridor', f'robot {step.cross_track:.2f} m from the route '
                       f'(corridor {self._route_settings.corridor} m): it needs a new route')

    _obstacle_count = 0  # obstacles in the last accepted /obstacles cloud

    def _on_obstacles(self, msg: PointCloud2) -> None:
        """Store the cloud; an empty one is legal ("no obstacles") but logged after non-empty."""
        try:
            t_ns, arr, _ = pointcloud_to_obstacles(msg, self._frame)
            latest = self._obstacle_stamp
            if latest is not None and t_ns < latest:
                self._warn('obstacles_back', f'/obstacles stamped {t_ns} ns is older than the '
                           f'newest ({latest} ns): ignored (time never goes back)')
                return
            self._sup.set_obstacles(ns_to_seconds(t_ns), arr)
            self._obstacle_stamp = t_ns
        except InputError as exc:
            self._warn('obstacles', f'obstacles ignored (last good kept): {exc}')
            return
        count, previous = int(arr.shape[0]), self._obstacle_count
        self._obstacle_count = count
        if count == 0 and previous > 0:
            self._warn('obstacles_empty',
                       f'{self._obstacle_topic}: empty cloud at t={t_ns * 1e-9:.3f} s after '
                       f'{previous} obstacle(s): planning with no obstacles')
        self._service_pending()

    # --- planning ticks -------------------------------------------------------------------
    def _missing_obstacles(self, t_ns: int) -> bool:
        """Lockstep: the obstacle message of the latest period multiple ≤ t_ns is due."""
        if self._obstacle_period_ns <= 0 or self.count_publishers(self._obstacle_topic) == 0:
            return False
        expected = (t_ns // self._obstacle_period_ns) * self._obstacle_period_ns
        latest = self._obstacle_stamp
        return latest is None or latest < expected

    def _service_pending(self, timed_out: bool = False) -> None:
        t = self._pending_t
        if t is None:
            return
        self._take_odom()
        missing_odom = self._odom_raw_t < t
        if missing_odom or self._missing_obstacles(t):
            if not timed_out:
                if self._wait_timer.is_canceled():
                    self._wait_timer.reset()
                if missing_odom and self._odom_poll.is_canceled():
                    self._odom_poll.reset()
                elif not missing_odom:
                    self._odom_poll.cancel()
                return
            waited = time.monotonic() - self._pending_since
            if missing_odom:
                self._warn('odom_wait', f'planning at t={t * 1e-9:.3f} s without the /odom '
                           f'stamped then (waited {waited:.2f} s)')
            else:
                self._warn('obstacle_wait',
                           f'planning at t={t * 1e-9:.3f} s without the obstacle message due '
                           f'(waited {waited:.2f} s)')
        self._wait_timer.cancel()
        self._odom_poll.cancel()
        self._pending_t = None
        self._parse_latest_odom()
        self._plan_and_publish(t)

    def _on_wait_timeout(self) -> None:
        self._wait_timer.cancel()
        self._service_pending(timed_out=True)

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if now == 0:
            return
        if now < self._last_now:
            self._warn('clock_back', f'clock went back to {now} ns from {self._last_now} ns: '
                       'no plan until it is there again (time never goes back)')
            return
        self._last_now = now
        self._parse_latest_odom()
        t_odom = self._odom_stamp
        fresh = t_odom is not None and (now - t_odom) * 1e-9 <= self._sup.policy.odom_timeout
        if fresh and t_odom == self._last_plan_t:
            return  # no new state since the last plan (the plant is paused)
        self._plan_and_publish(t_odom if fresh else now)

    def _plan_and_publish(self, t_ns: int) -> None:
        self._apply_pending_settings()
        self._follow_route()
        self._publish_decision(t_ns, self._sup.plan(ns_to_seconds(t_ns)))

    def deactivate(self) -> None:
        """One braking plan from the latest odometry; a tick being waited for is dropped."""
        self._wait_timer.cancel()
        self._odom_poll.cancel()
        self._pending_t = None
        self._parse_latest_odom()
        t_odom = self._odom_stamp
        if t_odom is None:
            self.get_logger().info('deactivated: no odometry yet, so no braking plan')
            return
        t_ns = max(self._last_plan_t, self._last_tick, t_odom)
        self._publish_decision(t_ns, self._sup.brake(ns_to_seconds(t_ns), 'planner deactivated'))
        self.get_logger().info(f'deactivated: braking plan stamped {t_ns * 1e-9:.3f} s sent')

    def _publish_decision(self, t_ns: int, d: PlanDecision) -> None:
        """Publish a decision's plan (trajectory, path) and its diagnostics, stamped t_ns."""
        if d.plan is None:
            self._warn('no_plan', f'no plan at t={t_ns * 1e-9:.3f} s: {d.fallback_reason}')
            self._diag_pub.publish(diagnostic_array(
                t_ns, NAME, WARN, NO_ODOMETRY, self._diagnostic_values(d)))
            return
        self._last_plan_t = t_ns
        self._traj_pub.publish(plan_to_trajectory_cdr(t_ns, d.plan, self._frame))
        if self._values['publish_path']:
            self._path_pub.publish(plan_to_path_cdr(t_ns, d.plan, self._frame))
        status = str(d.plan.status)
        if d.fallback_reason and d.fallback_reason != NO_GOAL:
            level, message = WARN, f'braking: {d.fallback_reason}'
            self._warn('braking', f'publishing a braking trajectory: {d.fallback_reason}')
        elif d.fallback_reason:
            level, message = OK, f'holding: {d.fallback_reason}'
        elif d.warning:
            level, message = WARN, d.warning
            self._warn('violating', f'publishing a violating plan: {d.warning}')
        else:
            level = OK if status == PlanStatus.CONVERGED else WARN
            message = status
        self._diag_pub.publish(diagnostic_array(t_ns, NAME, level, message,
                                                self._diagnostic_values(d)))

    def _diagnostic_values(self, d: PlanDecision) -> dict[str, object]:
        """The key/values of every planner diagnostic: the same keys with or without a plan."""
        solved = d.solved
        nan = math.nan
        step = self._route_step if self._route is not None else None
        return {
            'status': str(d.plan.status) if d.plan is not None else 'not run',
            'solver_status': str(solved.status) if solved is not None else 'not run',
            'solve_time_ms': 1e3 * float(solved.solve_time_s) if solved is not None else 0.0,
            'iterations': int(solved.iterations) if solved is not None else 0,
            'residual': float(solved.residual) if solved is not None else nan,
            'max_violation': float(solved.max_violation) if solved is not None else nan,
            'cost': float(solved.cost) if solved is not None else nan,
            'horizon': int(d.plan.horizon if d.plan is not None else self._sup.settings.horizon),
            'fallback_reason': d.fallback_reason,
            'warning': d.warning,
            'start': d.start,
            'obstacles': int(d.obstacles.shape[0]),
            'goal': '' if self._sup.goal is None else repr(self._sup.goal.tolist()),
            'route': ('' if self._route is None else
                      'final' if self._route.final else 'following'),
            'route_progress_m': nan if step is None else float(step.progress),
            'route_cross_track_m': nan if step is None else float(step.cross_track),
            'route_replan': '' if step is None else step.replan,
        }


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``planner`` / ``ppc-planner``; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(PlannerNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
