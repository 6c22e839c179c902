"""``ppc-bag play``: a subscriber receives the recorded bytes, per topic in recorded order.

The fixture ``test/bags/tiny`` is played by the CLI in a subprocess; the test process
subscribes raw to every topic and compares with the bag read by ``ppc_ros.bags.reader``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ppc_ros.bags.reader import bag_summary, read_messages
from ppc_ros.conversions.ros_types import import_message

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'


def _recorded(topics=None, start_ns=None) -> dict[str, list[bytes]]:
    out = defaultdict(list)
    for topic, data, _ in read_messages(FIXTURE, topics=topics, raw=True, start_ns=start_ns):
        out[topic].append(bytes(data))
    return dict(out)


class Collector:
    def __init__(self, topics: dict[str, str]) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('play_test_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.got: dict[str, list[bytes]] = defaultdict(list)
        for topic, msgtype in topics.items():
            durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic == '/goal_pose'
                          else DurabilityPolicy.VOLATILE)
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=durability)
            self.node.create_subscription(
                import_message(msgtype), topic,
                lambda data, topic=topic: self.got[topic].append(bytes(data)), qos, raw=True)

    def run_until(self, proc: subprocess.Popen, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        # drain what is in flight: until nothing new arrives for 1 s (bounded)
        end = time.monotonic() + 30.0
        last, quiet_since = -1, time.monotonic()
        while time.monotonic() < end and time.monotonic() - quiet_since < 1.0:
            self.executor.spin_once(timeout_sec=0.05)
            n = sum(len(v) for v in self.got.values())
            if n != last:
                last, quiet_since = n, time.monotonic()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _play(env, *args) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.bags.cli', 'play', str(FIXTURE), *args],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_subscriber_receives_same_bytes_in_same_order(ros_env):
    types = {name: meta.msgtype for name, meta in bag_summary(FIXTURE).topics.items()}
    col = Collector(types)
    try:
        proc = _play(ros_env, '--rate', '3', '--wait-subscribers', '60')
        col.run_until(proc, timeout=120)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    finally:
        col.close()
    want = _recorded()
    assert sorted(col.got) == sorted(want)
    for topic, msgs in want.items():
        assert len(col.got[topic]) == len(msgs), topic
        assert col.got[topic] == msgs, f'{topic}: bytes or order differ'


def test_topic_filter_start_offset_and_clock(ros_env):
    col = Collector({'/odom': 'nav_msgs/msg/Odometry', '/clock': 'rosgraph_msgs/msg/Clock',
                     '/cmd_vel': 'geometry_msgs/msg/Twist'})
    try:
        proc = _play(ros_env, '--rate', '4', '--topics', '/odom', '/clock',
                     '--start-offset', '3.0', '--clock', '50', '--wait-subscribers', '60')
        col.run_until(proc, timeout=120)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    finally:
        col.close()
    summary = bag_summary(FIXTURE)
    start = summary.start_ns + 3 * 10**9
    want = _recorded(topics=['/odom'], start_ns=start)['/odom']
    assert col.got['/odom'] == want  # filtered and offset: the last 3 s of /odom only
    assert '/cmd_vel' not in col.got
    # /clock comes from --clock (bag time, 50 Hz over the 3 s played), not from the bag's
    # recorded /clock (whose stamps start at 0)
    from ppc_ros.conversions.typestore import jazzy_typestore

    store = jazzy_typestore()
    stamps = [store.deserialize_cdr(b, 'rosgraph_msgs/msg/Clock').clock for b in col.got['/clock']]
    ns = [s.sec * 10**9 + s.nanosec for s in stamps]
    assert ns == sorted(ns)
    assert start <= ns[0] and ns[-1] <= summary.end_ns
    assert 140 <= len(ns) <= 151  # 3 s × 50 Hz, +1 for the tick at the start
    steps = {b - a for a, b in zip(ns, ns[1:], strict=False)}
    assert steps == {20_000_000}


def test_bad_rate_is_one_line_error(ros_env):
    proc = subprocess.run([sys.executable, '-m', 'ppc_ros.bags.cli', 'play', str(FIXTURE),
                           '--rate', '0'], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().count('\n') == 0 and '--rate' in proc.stderr


def test_loop_repeats_until_sigint(ros_env):
    import signal

    col = Collector({'/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'})
    proc = _play(ros_env, '--loop', '--rate', '10', '--topics', '/diagnostics',
                 '--wait-subscribers', '60')
    try:
        deadline = time.monotonic() + 90
        once = len(_recorded(topics=['/diagnostics'])['/diagnostics'])
        while len(col.got['/diagnostics']) < 2 * once + 5 and time.monotonic() < deadline:
            col.executor.spin_once(timeout_sec=0.05)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        col.close()
    got = col.got['/diagnostics']
    assert len(got) >= 2 * once + 5  # played more than twice
    want = _recorded(topics=['/diagnostics'])['/diagnostics']
    assert got[: 2 * once] == want + want  # each pass replays the bag in order


def test_live_serves_the_playback_to_a_foxglove_client(ros_env):
    """``--live``: a WebSocket client decodes the bag's robot, obstacles, plans and plots."""
    import socket

    pytest.importorskip('foxglove')
    from live_client import LiveClient

    from ppc_ros.live.view import CHANNELS

    sample = FIXTURE.parents[2] / 'bags' / 'sample'  # 8 s of a paper_linear ppc-graph run
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.bags.cli', 'play', str(sample), '--live', '--port',
         str(port)], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        client = LiveClient(f'ws://127.0.0.1:{port}', timeout_s=60)
        client.subscribe(CHANNELS)
        got = client.receive(lambda o: False, timeout_s=120)  # until the player ends
        client.close()
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert f'live view on ws://127.0.0.1:{port}' in err
    # a bag without a map: every other channel had data; the footprint came on subscribing
    assert set(got) == set(CHANNELS) - {'/live/map', '/live/global_plan'}, err
    steps = np.array([round(t / 1e7) for t, _ in got['/live/tf']])
    assert steps.shape[0] > 50 and np.all(steps % 5 == 0)  # /odom shown every 5th step
    assert np.median(np.diff(steps)) == 5
    radius = got['/live/robot'][0][1].entities[0].cylinders[0].size.x / 2
    assert radius == pytest.approx(0.3)  # the bag's recorded robot radius
