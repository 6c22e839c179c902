"""ppc-graph's own DDS node on the run's domain: discovery counts, goal, parameters, watcher.

Nothing here is spun by an executor: samples are taken straight from the middleware on a
wall-clock poll (``take_waiting``), and service calls spin a short-lived executor.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Mapping

import numpy as np

from ppc_ros.nodes.common import take_waiting
from ppc_ros.tools.graph.layout import STATUS_TOPIC
from ppc_ros.tools.graph.result import GraphError


class Probe:
    """A node of our own on the run's domain: discovery counts, goal sender, state watcher.

    The watcher is a subscription that is never spun: :meth:`latest_state` takes the queued
    samples straight from the middleware on a wall-clock poll. With ``watch='diagnostics'``
    it reads the plant's ``/diagnostics`` (true pose and twist at the obstacle period), so
    the step rate costs this process no delivery; with ``'odom'`` it takes a keep-last-1
    ``/odom`` (one delivery per step, no Python work).
    """

    def __init__(self, domain_id: int, watch: str = 'diagnostics') -> None:
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import (
            DurabilityPolicy,
            HistoryPolicy,
            QoSProfile,
            ReliabilityPolicy,
        )

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('ppc_graph_probe', context=self.context,
                                      start_parameter_services=False)
        goal_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1,
            reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
        )
        self.goal_pub = self.node.create_publisher(PoseStamped, '/goal_pose', goal_qos)
        latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT)
        from diagnostic_msgs.msg import DiagnosticArray

        self._odom_type = Odometry
        self._watch = watch
        self._status_sub = None
        if watch == 'odom':
            self._watch_type = Odometry
            self._watch_topic = '/odom'
        else:
            # several nodes publish /diagnostics: keep enough to find the plant's newest
            latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                                reliability=ReliabilityPolicy.BEST_EFFORT)
            self._watch_type = DiagnosticArray
            self._watch_topic = '/diagnostics'
        self.watch_sub = self.node.create_subscription(
            self._watch_type, self._watch_topic, lambda _m: None, latest, raw=True)
        self.heartbeats: dict[str, float] = {}  # node -> wall time of its newest diagnostics
        self.latencies_ns: list[int] = []  # monitor_deadlines: controller latency per step
        self._deadline_period_ns = 0

    def monitor_deadlines(self, period_s: float) -> None:
        """Real-time mode: measure the controller's latency per step from middleware stamps.

        For the state stamped t_k, latency = (wall time this process received the
        ``/wheel_torque`` stamped t_k) − (wall time the plant published ``/odom`` stamped
        t_k, its DDS source timestamp). The plant steps again ``period_s`` after it
        published, so a latency above ``period_s`` is a deadline miss: the plant applied the
        previous command to step k. (Received here, not at the plant: same host, same
        transport.)
        """
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self._deadline_period_ns = int(round(period_s * 1e9))
        self._odom_sent: dict[int, int] = {}
        self._cmd_type = WrenchStamped
        self._state_sub = self.node.create_subscription(Odometry, '/odom', lambda _m: None, qos,
                                                        raw=True)
        self._cmd_sub = self.node.create_subscription(WrenchStamped, '/wheel_torque',
                                                      lambda _m: None, qos, raw=True)

    def drain_deadlines(self) -> None:
        """Take every queued /odom and /wheel_torque and record the latencies."""
        from ppc_ros.conversions.trajectory import cdr_stamp_ns

        if not hasattr(self, '_state_sub'):
            return
        for sub, typ, is_cmd in ((self._state_sub, self._odom_type, False),
                                 (self._cmd_sub, self._cmd_type, True)):
            for data, info in take_waiting(sub, typ, stop_on_error=True):
                stamp = cdr_stamp_ns(data)
                if is_cmd:
                    sent = self._odom_sent.pop(stamp, None)
                    if sent is not None:
                        self.latencies_ns.append(int(info['received_timestamp']) - sent)
                else:
                    self._odom_sent[stamp] = int(info['source_timestamp'])

    def deadline_report(self) -> dict:
        """Steps measured, deadline misses and latency percentiles (ms)."""
        lat = np.asarray(self.latencies_ns, dtype=float) * 1e-6
        if lat.size == 0:
            return {'steps_measured': 0, 'deadline_misses': None}
        return {
            'steps_measured': int(lat.size),
            'deadline_s': self._deadline_period_ns * 1e-9,
            'deadline_misses': int(np.sum(lat > self._deadline_period_ns * 1e-6)),
            'latency_ms': {'median': float(np.median(lat)),
                           'p99': float(np.percentile(lat, 99)), 'max': float(lat.max())},
        }

    def subscriber_counts(self) -> dict[str, int]:
        """Topic → number of subscriptions on the domain (this watcher's included)."""
        return {name: self.node.count_subscribers(name)
                for name, _ in self.node.get_topic_names_and_types()}

    def node_names(self) -> set[str]:
        """Names of the nodes discovered on the domain."""
        return set(self.node.get_node_names())

    def missing_endpoints(self, expected: Mapping[str, tuple[int, int]]) -> list[str]:
        """Topics whose publisher/subscriber counts (ours excluded) are below ``expected``."""
        missing = []
        for topic, (pubs, subs) in expected.items():
            n_pub = self.node.count_publishers(topic) - (topic == '/goal_pose')
            n_sub = self.node.count_subscribers(topic) - (topic == self._watch_topic)
            if n_pub < pubs or n_sub < subs:
                missing.append(f'{topic} (publishers {n_pub}/{pubs}, subscribers {n_sub}/{subs})')
        return missing

    def set_parameter(self, node: str, name: str, value, timeout_s: float) -> None:
        """Set one parameter of ``node`` and wait for its answer.

        Raises:
            GraphError: no parameter service, no answer within ``timeout_s`` or rejected.

        """
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node)
        if not client.wait_for_services(timeout_sec=timeout_s):
            raise GraphError(f'{node}: no parameter service within {timeout_s} s')
        future = client.set_parameters([Parameter(name, value=value)])
        ex = SingleThreadedExecutor(context=self.context)
        ex.add_node(self.node)
        try:
            ex.spin_until_future_complete(future, timeout_sec=timeout_s)
        finally:
            ex.remove_node(self.node)
            ex.shutdown()
        if not future.done() or not future.result().results[0].successful:
            reason = future.result().results[0].reason if future.done() else 'no answer'
            raise GraphError(f'{node}: setting {name} = {value!r} failed: {reason}')

    def send_goal(self, goal, timeout_s: float) -> None:
        """Publish the goal pose and wait until every matched subscriber acknowledged it.

        Raises:
            GraphError: not acknowledged within ``timeout_s``.

        """
        from rclpy.duration import Duration

        from ppc_ros.conversions.trajectory import goal_msg

        self.goal_pub.publish(goal_msg(0, goal))
        if not self.goal_pub.wait_for_all_acked(Duration(seconds=timeout_s)):
            raise GraphError(f'/goal_pose not acknowledged by the planner within {timeout_s} s')

    def _take_all(self, sub=None, msg_type=None) -> list:
        return [data for data, _ in take_waiting(sub or self.watch_sub,
                                                 msg_type or self._watch_type,
                                                 stop_on_error=True)]

    def latest_state(self):
        """(t_ns, pose (3,), twist (vx, vy, ωz)) of the newest state seen, or None.

        From the plant's ``/diagnostics`` (``watch='diagnostics'``) or ``/odom``.
        """
        raws = self._take_all()
        if self._watch == 'odom':
            return self._odom_state(raws[-1]) if raws else None
        from ppc_ros.conversions import cdr

        newest = None
        for raw in raws:
            try:
                t_ns, _, statuses = cdr.diagnostics(raw)
            except Exception:  # noqa: BLE001, S112 - a malformed message is skipped
                continue
            now = time.monotonic()
            for _, name, values in statuses:
                self.heartbeats[name] = now
                if name != 'plant' or (newest is not None and t_ns <= newest[0]):
                    continue
                try:
                    pose = tuple(float(values[k]) for k in ('x', 'y', 'theta'))
                    twist = tuple(float(values[k]) for k in ('vx', 'vy', 'wz'))
                except (KeyError, ValueError):
                    continue
                newest = (t_ns, pose, twist)
        return newest

    def recorded_topics(self) -> set[str] | None:
        """Topics the recorder reports messages of, from its newest ``/recorder/status``.

        None when no status arrived since the last call.
        """
        from diagnostic_msgs.msg import DiagnosticArray

        from ppc_ros.conversions import cdr

        if self._status_sub is None:
            from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE)
            self._status_sub = self.node.create_subscription(
                DiagnosticArray, STATUS_TOPIC, lambda _m: None, qos, raw=True)
        newest = None
        for raw in self._take_all(self._status_sub, DiagnosticArray):
            try:
                _, _, statuses = cdr.diagnostics(raw)
            except Exception:  # noqa: BLE001, S112 - a malformed message is skipped
                continue
            for _, name, values in statuses:
                if name == 'recorder':
                    newest = {t for t, n in values.items() if str(n).isdigit() and int(n) > 0}
        return newest

    def _odom_state(self, raw):
        from rclpy.serialization import deserialize_message

        from ppc_ros.conversions.time import stamp_to_ns
        from ppc_ros.geometry import quaternion_to_yaw

        msg = deserialize_message(raw, self._odom_type)
        p = msg.pose.pose
        tw = msg.twist.twist
        pose = (p.position.x, p.position.y, quaternion_to_yaw(
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
        return stamp_to_ns(msg.header.stamp), pose, (tw.linear.x, tw.linear.y, tw.angular.z)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        with contextlib.suppress(Exception):
            self.node.destroy_node()
        with contextlib.suppress(Exception):
            self._rclpy.try_shutdown(context=self.context)
