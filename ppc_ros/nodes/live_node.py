"""``live`` node: serve the graph's topics to Foxglove over WebSocket (``ppc-graph --live``).

Raw subscriptions on a :class:`~ppc_ros.nodes.common.TapNode` (no executor event, thread
wake-up or callback per message), taken every ``drain_period`` (wall s), merged in DDS
publication order (source timestamps) and handed to :func:`ppc_ros.conversions.live.feed`,
which logs them on a :class:`~ppc_ros.live.view.LiveView` (Foxglove channels ``/live/*``,
docs/reference.md). Subscriptions are best effort, keep last ``queue_depth`` (a slow live
view drops samples, it never slows a publisher); ``/map`` and ``/global_plan`` reliable and
transient local (latched). By default only topics published at ≤ 20 Hz are taken (the
robot's pose and torques then come from the plant's and the controller's ``/diagnostics``),
so the lockstep loop's per-step topics get no extra subscriber; ``per_step_topics`` adds
``/odom`` and ``/wheel_torque`` (logged every ``divider``-th step). The node publishes
nothing and reads no clock. A malformed message is skipped with a warning (at most one per
second per topic); a port that is taken stops the node at start-up (exit 2).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ppc_ros.conversions.live import LIVE_TOPICS, PER_STEP_TOPICS, feed
from ppc_ros.conversions.ros_types import import_message
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.live.view import LiveSettings, LiveView
from ppc_ros.nodes.common import (
    KeyedWarnings,
    ParameterError,
    ParamSpec,
    TapNode,
    declare_parameters,
    parse_help,
    run_node,
    take_waiting,
)
from ppc_ros.nodes.settings_params import settings_from_values, settings_param_specs

NAME = 'live'
SUMMARY = ('Live view: the run on a Foxglove WebSocket server (robot, obstacles and their '
           'predicted tracks, plan, route, map, plots); open ws://<host>:<port> in Foxglove '
           'and import config/foxglove/ppc.json.')
SPECS = settings_param_specs(LiveSettings) + [
    ParamSpec('per_step_topics', False, 'also subscribe to /odom and /wheel_torque (one more '
              'delivery per 10 ms step each); else the robot state and torques come from '
              '/diagnostics', read_only=True),
    ParamSpec('drain_period', 0.05, 'wall-clock period of taking the waiting messages',
              's', 0.005, 10.0, read_only=True),
    ParamSpec('queue_depth', 100, 'keep-last depth of every subscription', '', 1, 100000,
              read_only=True),
]


class LiveNode(Node):
    """Taps on the live topics → :func:`feed` → :class:`LiveView` (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NAME, enable_rosout=False)
        p = declare_parameters(self, SPECS)
        try:
            self.view = LiveView(settings_from_values(LiveSettings, p))
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        self._warn = KeyedWarnings(self.get_logger())
        self._taps = TapNode(self)
        latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=p['queue_depth'],
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._subs = []
        for topic, msgtype in LIVE_TOPICS.items():
            if topic in PER_STEP_TOPICS and not p['per_step_topics']:
                continue
            cls = import_message(msgtype)
            qos = latched if topic in ('/map', '/global_plan') else latest
            self._subs.append((topic, cls, self._taps.tap(cls, topic, qos).subscription))
        self._timer = self.create_timer(p['drain_period'], self._drain,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'live view on ws://{self.view.settings.host}:{self.view.port} '
                               f'({len(self._subs)} topics)')

    def _drain(self) -> None:
        batch = []
        for topic, cls, sub in self._subs:
            for data, info in take_waiting(sub, cls, stop_on_error=True):
                batch.append((int(info['source_timestamp']), topic, data))
        batch.sort(key=lambda item: item[0])  # publication order across topics
        for _, topic, data in batch:
            try:
                feed(self.view, topic, data)
            except InputError as exc:
                self._warn(topic, f'malformed message skipped: {exc}')
        self.view.flush()

    def close(self) -> None:
        """Stop the WebSocket server (``run_node`` calls it before destroying the node)."""
        self.view.close()
        self._taps.destroy()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``live`` / ``ppc-live``; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(LiveNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
