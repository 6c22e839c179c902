"""``ppc-bag play``: publish a bag back onto DDS with its original timing (rclpy side).

Serialized bytes are published as they are (``Publisher.publish(bytes)``), so a subscriber
receives exactly the recorded bytes, per topic in recorded order. Message k is published at
wall time w_0 + (t_k − t_0)/rate, t_k its log time and t_0 the first log time at or after
``start + start_offset``. Publisher QoS comes from the first recorded offered profile
(reliability, durability, deadline, lifespan, liveliness); history is KEEP_LAST with the
recorded depth, at least 100 (DDS discovery does not carry the publisher's depth, so
recordings often hold 0). ``--clock HZ`` publishes ``/clock`` = the bag time being played (as
``ros2 bag play --clock``) at HZ wall-clock ticks scaled by ``rate``, and then the recorded
``/clock`` topic is not replayed.

``--live [--port P]`` also feeds every live-topic message it publishes, from the bag's bytes,
to a :class:`~ppc_ros.live.view.LiveView` (docs/reference.md, "Live view").
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

from ppc_ros.bags.play_options import PlayOptions
from ppc_ros.bags.reader import bag_summary, read_messages

_NS = 1_000_000_000

_REL = {'reliable': 1, 'best_effort': 2}
_DUR = {'transient_local': 1, 'volatile': 2}
_LIV = {'automatic': 1, 'manual_by_topic': 3}


def qos_from_dict(d: dict | None):
    """rosbag2 v9 QoS dict → rclpy QoSProfile used by the player."""
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    d = d or {}
    kwargs = {
        'history': HistoryPolicy.KEEP_LAST,
        'depth': max(int(d.get('depth', 0) or 0), 100),
        'reliability': ReliabilityPolicy(_REL.get(d.get('reliability'), 1)),
        'durability': DurabilityPolicy(_DUR.get(d.get('durability'), 2)),
        'liveliness': LivelinessPolicy(_LIV.get(d.get('liveliness'), 1)),
    }
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        v = d.get(key)
        if isinstance(v, dict):
            ns = int(v.get('sec', 0)) * _NS + int(v.get('nsec', 0))
            if 0 < ns < 2**63 - 1:
                kwargs[key] = Duration(nanoseconds=ns)
    return QoSProfile(**kwargs)


class Player:
    """Publishers for a bag's topics on ``node`` and the timed playback loop.

    ``live``, a :class:`~ppc_ros.live.view.LiveView`, is fed every played live-topic message.
    """

    def __init__(self, node, path: str | Path, options: PlayOptions, live=None) -> None:
        from ppc_ros.conversions.ros_types import import_message as get_message

        self.node = node
        self.path = Path(path)
        self.options = options
        self.summary = bag_summary(self.path)
        wanted = set(options.topics) if options.topics else None
        self.publishers = {}
        for name, meta in self.summary.topics.items():
            if wanted is not None and name not in wanted:
                continue
            if options.clock_hz and name == '/clock':
                continue
            try:
                cls = get_message(meta.msgtype)
            except (ImportError, ValueError):
                warnings.warn(f'{self.path}: topic {name} has type {meta.msgtype} that rclpy '
                              'cannot import; skipped', stacklevel=2)
                continue
            qos = qos_from_dict(meta.qos[0] if meta.qos else None)
            self.publishers[name] = node.create_publisher(cls, name, qos)
        if wanted is not None and (missing := sorted(wanted - set(self.summary.topics))):
            warnings.warn(f'{self.path}: topics not in the bag: {", ".join(missing)}',
                          stacklevel=2)
        self.clock_pub = None
        if options.clock_hz:
            from rclpy.qos import QoSProfile
            from rosgraph_msgs.msg import Clock

            self.clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=100))
        self.published = 0
        self.live = live
        self._live_bad: set[str] = set()
        self._live_flushed = 0.0

    def _feed_live(self, topic: str, data) -> None:
        from ppc_ros.conversions.live import feed
        from ppc_ros.errors import InputError

        try:
            feed(self.live, topic, data)
        except InputError as exc:
            if topic not in self._live_bad:
                self._live_bad.add(topic)
                warnings.warn(f'{self.path}: live view skips malformed messages: {exc}',
                              stacklevel=2)
        now = time.monotonic()
        if now - self._live_flushed >= 0.05:  # the server's time, latched channels
            self.live.flush()
            self._live_flushed = now

    def wait_for_subscribers(self) -> bool:
        """Wait (bounded) until every publisher is matched; True when all are."""
        deadline = time.monotonic() + self.options.wait_subscribers_s
        pubs = list(self.publishers.values())
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(0.05)
        return all(p.get_subscription_count() > 0 for p in pubs)

    def _publish_clock(self, t_ns: int) -> None:
        from ppc_ros.conversions.time import clock_msg

        self.clock_pub.publish(clock_msg(t_ns))

    def play_once(self, ok=lambda: True) -> int:
        """Play the bag once; return the number of messages published."""
        opts = self.options
        start = self.summary.start_ns + int(round(opts.start_offset_s * _NS))
        count = 0
        wall0 = None
        t0 = start
        # bag-time ns, integers: log times near 1.7e18 ns do not fit a float exactly
        clock_period = max(1, round(_NS / opts.clock_hz)) if opts.clock_hz else None
        next_clock = start
        for topic, data, t_ns in read_messages(self.path, topics=list(self.publishers),
                                                raw=True, start_ns=start):
            if not ok():
                break
            if wall0 is None:
                wall0 = time.monotonic()
            target = wall0 + (t_ns - t0) / _NS / opts.rate
            while clock_period is not None and next_clock <= t_ns:
                self._sleep_until(wall0 + (next_clock - t0) / _NS / opts.rate)
                self._publish_clock(next_clock)
                next_clock += clock_period
            self._sleep_until(target)
            self.publishers[topic].publish(bytes(data))
            if self.live is not None:
                self._feed_live(topic, data)
            count += 1
        self.published += count
        if self.live is not None:
            self.live.flush()
        return count

    @staticmethod
    def _sleep_until(target: float) -> None:
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    def wait_for_delivery(self, timeout_s: float = 5.0) -> bool:
        """Wait (bounded) until reliable subscribers acknowledged every message published.

        Without it the process can exit while the last samples are still in flight.
        """
        from rclpy.duration import Duration

        pubs = list(self.publishers.values())
        if self.clock_pub is not None:
            pubs.append(self.clock_pub)
        return all(p.wait_for_all_acked(Duration(seconds=timeout_s)) for p in pubs)

    def play(self, ok=lambda: True) -> int:
        """Play once, or repeatedly with ``loop`` while ``ok()``; return messages published."""
        while True:
            self.play_once(ok)
            if not self.options.loop or not ok():
                return self.published


def play_main(path: str, options: PlayOptions) -> int:
    """``ppc-bag play``: init rclpy, play, exit 0 (also on SIGINT/SIGTERM)."""
    summary = bag_summary(path)  # bad input fails before DDS starts
    live = _live_view(summary, options.live_port) if options.live else None
    from ppc_ros.nodes.common import ensure_local_dds

    ensure_local_dds()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=sys.argv)
    node = None
    try:
        node = rclpy.create_node('ppc_bag_player')
        player = Player(node, path, options, live)
        if options.wait_subscribers_s > 0 and not player.wait_for_subscribers():
            node.get_logger().warning('not every topic has a subscriber; playing anyway')
        n = player.play(ok=rclpy.ok)
        player.wait_for_delivery()
        print(f'published {n} messages from {path}', file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # publishing after SIGTERM shut the context down
        if rclpy.ok():
            raise
        _ = exc
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        if live is not None:
            live.close()
    return 0


def _live_view(summary, port: int):
    """The live view of a bag: its recorded robot radius, the default viewer settings."""
    from ppc_ros.live.view import LiveSettings, LiveView

    radius = summary.custom_data.get('ppc_ros.robot_radius')
    settings = LiveSettings(port=port, robot_radius=float(radius) if radius else 0.3)
    view = LiveView(settings)
    print(f'ppc-bag play: live view on ws://{settings.host}:{view.port}', file=sys.stderr,
          flush=True)
    return view
