"""``recorder``: record the graph's topics (raw CDR) into a rosbag2 v9 / MCAP bag.

Subscribes raw (no deserialisation) to every topic of SPEC §5 at start-up (their types are
known, so nothing published after the recorder starts is missed) and, on a steady
discovery timer, to every other listed topic (or every discovered topic with
``record_all``) once a publisher appears. Subscription QoS adapts to the publishers like
rosbag2's: best effort if any publisher is best effort, transient local if all are. A topic's
connection is added to the bag at its first message with the offered QoS profiles and the
RIHS01 type hash its publishers advertise. Log time = the node clock when the batch is
taken (never decreasing). SIGINT/SIGTERM close the bag cleanly; after a SIGKILL,
``ppc-bag reindex`` recovers all but the last ``flush_period``.

Subscriptions live on a :class:`~ppc_ros.nodes.common.TapNode` (``queue_depth`` per topic),
drained in batches every ``DRAIN_PERIOD_S``: no executor event per message. Details:
docs/reference.md, "Code notes".
"""

from __future__ import annotations

import datetime as _dt
import os
import sys
from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ppc_ros.bags.writer import BagWriter
from ppc_ros.conversions.ros_types import import_message as get_message
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError
from ppc_ros.nodes.common import (
    ParameterError,
    ParamSpec,
    TapNode,
    declare_parameters,
    parse_help,
    run_node,
)

NODE_NAME = 'recorder'
DRAIN_PERIOD_S = 0.01
"""Steady-clock period (s) of taking the messages waiting in the middleware."""

# SPEC §5 topics and their types (plus /controller/reference, the reference sample tracked).
GRAPH_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/odom': 'nav_msgs/msg/Odometry',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/plant_state': 'sensor_msgs/msg/JointState',
    '/goal_pose': 'geometry_msgs/msg/PoseStamped',
    '/obstacles': 'sensor_msgs/msg/PointCloud2',
    '/obstacle_markers': 'visualization_msgs/msg/MarkerArray',
    '/reference_trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/controller/reference': 'nav_msgs/msg/Odometry',
    '/plan': 'nav_msgs/msg/Path',
    '/cmd_vel': 'geometry_msgs/msg/Twist',
    '/wheel_torque': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    '/map': 'nav_msgs/msg/OccupancyGrid',
    '/global_plan': 'nav_msgs/msg/Path',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}

PARAMS = [
    ParamSpec('output', '', 'bag directory to create (must not exist); empty = '
              'bags/<scenario or "run">_<UTC time>', read_only=True),
    ParamSpec('topics', list(GRAPH_TOPICS), 'topics to record (types of SPEC §5 topics are '
              'known up front; others are subscribed when discovered)', read_only=True),
    ParamSpec('record_all', False, 'also record every other topic discovered on the graph',
              read_only=True),
    ParamSpec('queue_depth', 1000, 'subscription history depth (KEEP_LAST)', low=1,
              high=100000, read_only=True),
    ParamSpec('discovery_period', 0.2, 'steady-clock period of topic discovery and QoS '
              'adaptation', unit='s', low=0.01, high=10.0, read_only=True),
    ParamSpec('flush_period', 0.5, 'longest time a message stays in memory before its MCAP '
              'chunk is written (bounds the loss on SIGKILL)', unit='s', low=0.01, high=60.0,
              read_only=True),
    ParamSpec('compression', True, 'zstd-compress MCAP chunks', read_only=True),
    ParamSpec('scenario', '', 'scenario name stored in metadata custom_data', read_only=True),
    ParamSpec('robot_radius', 0.3, 'robot radius stored for the bag metrics (clearance)',
              unit='m', low=0.0, high=100.0, read_only=True),
    ParamSpec('goal_position_tolerance', 0.05, 'goal position tolerance stored for the bag '
              'metrics', unit='m', low=1e-6, high=100.0, read_only=True),
    ParamSpec('goal_heading_tolerance', 0.05, 'goal heading tolerance stored for the bag '
              'metrics', unit='rad', low=1e-6, high=3.15, read_only=True),
    ParamSpec('planner_a_v_max', 0.0, "the run's planner a_v_max, stored in custom_data "
              '(ppc_ros.planner.a_v_max) for ppc-bag plot; 0 = not stored', unit='m/s^2',
              low=0.0, high=100.0, read_only=True),
    ParamSpec('planner_a_omega_max', 0.0, "the run's planner a_omega_max, stored in "
              'custom_data (ppc_ros.planner.a_omega_max); 0 = not stored', unit='rad/s^2',
              low=0.0, high=100.0, read_only=True),
    ParamSpec('publish_dividers', '', "the run's publish dividers '/topic:n,...' for the bag"
              ' metadata (ppc_ros.publish_dividers); empty: every topic every step',
              read_only=True),
]

_ENUM_NAMES = {
    'history': {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'},
    'reliability': {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                    4: 'best_available'},
    'durability': {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
                   4: 'best_available'},
    'liveliness': {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
                   5: 'best_available'},
}


def _duration(ns: int) -> dict:
    return {'sec': int(ns) // 1_000_000_000, 'nsec': int(ns) % 1_000_000_000}


def qos_to_dict(profile) -> dict:
    """rclpy QoSProfile (as offered by a publisher) → rosbag2 Jazzy v9 metadata dict."""
    return {
        'history': _ENUM_NAMES['history'].get(int(profile.history), 'unknown'),
        'depth': int(profile.depth),
        'reliability': _ENUM_NAMES['reliability'].get(int(profile.reliability), 'unknown'),
        'durability': _ENUM_NAMES['durability'].get(int(profile.durability), 'unknown'),
        'deadline': _duration(profile.deadline.nanoseconds),
        'lifespan': _duration(profile.lifespan.nanoseconds),
        'liveliness': _ENUM_NAMES['liveliness'].get(int(profile.liveliness), 'unknown'),
        'liveliness_lease_duration': _duration(profile.liveliness_lease_duration.nanoseconds),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def default_output(scenario: str) -> str:
    """``bags/<scenario or run>_<YYYYmmdd_HHMMSS>`` (UTC)."""
    stamp = _dt.datetime.now(tz=_dt.timezone.utc).strftime('%Y%m%d_%H%M%S')
    return os.path.join('bags', f'{scenario or "run"}_{stamp}')


class RecorderNode(Node):
    """Raw subscriptions → :class:`BagWriter`; see the module docstring."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMS)
        self._closing = False
        self._last_log_ns = -(2 ** 63)
        p = self.params
        out = p['output'] or default_output(p['scenario'])
        use_sim = bool(self.get_parameter('use_sim_time').value)
        custom = {
            'ppc_ros.scenario': p['scenario'],
            'ppc_ros.robot_radius': repr(float(p['robot_radius'])),
            'ppc_ros.goal_position_tolerance': repr(float(p['goal_position_tolerance'])),
            'ppc_ros.goal_heading_tolerance': repr(float(p['goal_heading_tolerance'])),
            'ppc_ros.log_clock': 'sim' if use_sim else 'wall',
        }
        if p['publish_dividers']:
            custom['ppc_ros.publish_dividers'] = p['publish_dividers']
        for key in ('a_v_max', 'a_omega_max'):
            if p['planner_' + key] > 0.0:
                custom['ppc_ros.planner.' + key] = repr(float(p['planner_' + key]))
        try:
            self.writer = BagWriter(out, flush_period_s=p['flush_period'],
                                    custom_data=custom, compress=p['compression'])
        except BagError as exc:
            raise ParameterError(f'parameter \'output\': {exc}') from None
        self.bag_path = out
        self._store = jazzy_typestore()
        self._wanted = list(dict.fromkeys(p['topics']))
        # topic -> (subscription, type, reliability, durability)
        self._subs: dict[str, tuple] = {}
        self._skipped: set[str] = set()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._taps = TapNode(self)
        for topic in self._wanted:
            if topic in GRAPH_TOPICS:
                self._subscribe(topic, GRAPH_TOPICS[topic], 'reliable', 'volatile')
        self._discover()
        self._timer = self.create_timer(p['discovery_period'], self._tick,
                                        clock=self._steady)
        self._drain_timer = self.create_timer(DRAIN_PERIOD_S, self._drain,
                                              clock=self._steady)
        # status on ~/status (name 'recorder'): messages recorded per topic, on each
        # discovery tick and when a topic gets its first message (ppc-graph starts the
        # lockstep loop only once the plant's topics are being recorded); not on
        # /diagnostics, which is recorded: the bag holds what the graph published
        self._status_pub = self.create_publisher(DiagnosticArray, '~/status', 10)
        self.get_logger().info(
            f'recording {len(self._wanted)} topic(s)'
            f'{" + all discovered" if p["record_all"] else ""} to {out}'
        )

    # -- subscriptions -------------------------------------------------------------
    def _subscribe(self, topic: str, msgtype: str, reliability: str, durability: str):
        if msgtype not in self._store.fielddefs:
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(
                    f'{topic}: type {msgtype} is not in the Jazzy typestore; not recorded'
                )
            return
        try:
            cls = get_message(msgtype)
        except (ImportError, ValueError):
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(f'{topic}: cannot import {msgtype}; not recorded')
            return
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.params['queue_depth'],
            reliability=(ReliabilityPolicy.BEST_EFFORT if reliability == 'best_effort'
                         else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == 'transient_local'
                        else DurabilityPolicy.VOLATILE),
        )
        old = self._subs.get(topic)
        if old is not None:
            self._drain_topic(topic, old[0], self._log_time())
        tap = self._taps.tap(cls, topic, qos)
        self._subs[topic] = (tap, msgtype, reliability, durability)
        if old is not None:
            old[0].destroy()

    def _adapted(self, infos) -> tuple[str, str]:
        rel = [qos_to_dict(i.qos_profile)['reliability'] for i in infos]
        dur = [qos_to_dict(i.qos_profile)['durability'] for i in infos]
        reliability = 'best_effort' if 'best_effort' in rel else 'reliable'
        latched = all(d == 'transient_local' for d in dur)
        durability = 'transient_local' if latched else 'volatile'
        return reliability, durability

    def _discover(self) -> None:
        names_types = dict(self.get_topic_names_and_types())
        candidates = list(self._wanted)
        if self.params['record_all']:
            candidates += [t for t in names_types if t not in candidates]
        for topic in candidates:
            infos = [i for i in self.get_publishers_info_by_topic(topic)
                     if i.node_name != NODE_NAME]
            if not infos:
                continue
            reliability, durability = self._adapted(infos)
            current = self._subs.get(topic)
            if current is None:
                types = names_types.get(topic) or [infos[0].topic_type]
                self._subscribe(topic, types[0], reliability, durability)
            elif self._needs_resubscribe(topic, current, reliability, durability):
                self._subscribe(topic, current[1], reliability, durability)

    def _needs_resubscribe(self, topic, current, reliability, durability) -> bool:
        # A reliable subscription does not match a best-effort publisher and a
        # transient-local one does not match a volatile publisher: always adapt. Upgrading
        # volatile → transient local only helps while nothing was received (to fetch the
        # latched history); afterwards it would record that history a second time.
        if current[2] != reliability:
            return True
        if current[3] == durability:
            return False
        if durability == 'volatile':
            return True
        # what already reached the middleware counts as received: take it first (a
        # latched sample that waited in the tap was recorded twice when the count was
        # read before it was taken — /goal_pose in the recorder test, once in 3 runs)
        self._drain_topic(topic, current[0], self._log_time())
        return self.writer.counts().get(topic, 0) == 0

    def _tick(self) -> None:
        self._discover()
        if self.writer.flush_due():
            self.writer.flush()
        self._publish_status()

    def _publish_status(self) -> None:
        from ppc_ros.conversions.diagnostics import OK, diagnostic_array

        if self._closing:  # after SIGINT/SIGTERM the context may already be gone
            return
        counts = self.writer.counts()
        self._status_pub.publish(diagnostic_array(
            self.get_clock().now().nanoseconds, NODE_NAME, OK,
            f'{sum(counts.values())} messages recorded', counts))

    # -- writing -------------------------------------------------------------------
    def _drain(self) -> None:
        """Write every waiting message, logged at the node clock now."""
        t_ns = self._log_time()
        for topic, entry in list(self._subs.items()):
            self._drain_topic(topic, entry[0], t_ns)

    def _log_time(self) -> int:
        """The node clock now (ns), never below a log time already written.

        Time never goes back (docs/robustness.md): after a /clock that went back the log
        time holds at the newest one (logged, throttled), so the bag stays in order.
        """
        now = self.get_clock().now().nanoseconds
        if now < self._last_log_ns:
            self.get_logger().warning(
                f'clock went back to {now} ns from {self._last_log_ns} ns: log time held '
                '(time never goes back)', throttle_duration_sec=1.0)
            return self._last_log_ns
        self._last_log_ns = now
        return now

    def _drain_topic(self, topic: str, tap, t_ns: int) -> None:
        for data in tap.take_all():
            self._on_message(topic, data, t_ns)

    def _on_message(self, topic: str, data: bytes, t_ns: int) -> None:
        if not self.writer.has_topic(topic):
            msgtype = self._subs[topic][1]
            infos = [i for i in self.get_publishers_info_by_topic(topic)
                     if i.node_name != NODE_NAME]
            qos = [qos_to_dict(i.qos_profile) for i in infos]
            hashes = [str(i.topic_type_hash) for i in infos
                      if str(i.topic_type_hash).startswith('RIHS01_')]
            self.writer.add_topic(topic, msgtype, qos, hashes[0] if hashes else None)
            self.writer.write(topic, data, t_ns)
            self._publish_status()
            return
        self.writer.write(topic, data, t_ns)

    def close(self) -> None:
        """Take what is still waiting, finish the bag (last chunk, summary, metadata)."""
        self._closing = True
        self._drain()
        self.writer.close()
        self._taps.destroy()
        counts = self.writer.counts()
        # printed, not logged: after SIGTERM the context (and /rosout) is already gone
        print(f'recorder: closed {self.bag_path}: {sum(counts.values())} messages on '
              f'{len(counts)} topic(s)', file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run ppc_ros recorder`` / ``ppc-recorder``)."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NODE_NAME, __doc__.splitlines()[0], PARAMS)
    return run_node(RecorderNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
