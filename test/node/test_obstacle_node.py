"""The ``obstacles`` node as a subprocess: topics, types, sim-time multiples, rates, exits."""

import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from ppc_ros.conversions.obstacles import pointcloud_to_obstacles
from ppc_ros.conversions.time import clock_msg, stamp_to_ns
from ppc_ros.obstacles import load_obstacles, obstacle_array
from ppc_ros.resources import config_path
from ppc_ros.scenario import load_scenario
from sim_node.obstacle_node import NAME, SPECS

pytestmark = pytest.mark.ros

PERIOD_NS = 50_000_000  # default rate 20 Hz


def _start(ros_env, *params):
    args = [sys.executable, '-m', 'sim_node.obstacle_node', '--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _stop(proc, sig):
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f'node did not exit on {sig!r}: {err}')
    return proc.returncode, out, err


class Probe:
    """A test-side node in its own context, spun in a thread; records what arrives."""

    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('probe', context=self.ctx)
        self.lock = threading.Lock()
        self.clouds, self.markers, self.diags, self.wall = [], [], [], []
        self.node.create_subscription(PointCloud2, 'obstacles', self._on_cloud, 100)
        self.node.create_subscription(MarkerArray, 'obstacle_markers',
                                      lambda m: self._add(self.markers, m), 100)
        self.node.create_subscription(DiagnosticArray, 'diagnostics',
                                      lambda m: self._add(self.diags, m), 100)
        self.clock_pub = self.node.create_publisher(Clock, 'clock', 100)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _add(self, bucket, msg):
        with self.lock:
            bucket.append(msg)

    def _on_cloud(self, msg):
        with self.lock:
            self.clouds.append(msg)
            self.wall.append(time.monotonic())

    def publish_clock(self, t_ns):
        self.clock_pub.publish(clock_msg(t_ns))

    def publish_raw_clock(self, sec, nanosec):
        self.clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.01)
        pytest.fail(f'timed out after {timeout} s waiting for {what}')

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=5)


@pytest.fixture
def probe():
    p = Probe()
    yield p
    p.close()


def _expected(name, t_ns):
    return obstacle_array(load_obstacles(load_scenario(name).obstacles), t_ns * 1e-9)


def test_sim_time_publishes_states_at_period_multiples(ros_env, probe):
    proc = _start(ros_env, 'use_sim_time:=true', 'scenario:=paper_nonlinear')
    try:
        node = probe.node
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
            node.count_publishers('/obstacles') and node.count_subscribers('/clock')
        ):
            time.sleep(0.05)
        assert node.count_publishers('/obstacles') >= 1, 'node not discovered'
        time.sleep(0.5)  # no /clock yet: nothing may be published
        assert not probe.clouds
        probe.publish_raw_clock(-1, 0)  # malformed: negative time, logged and ignored
        # t = 3 ms lies in multiple 0: the state at exactly t = 0 is published
        _clock_until(probe, lambda: probe.clouds, 60, 'first /obstacles', t_ns=3_000_000)
        # steps of 10 ms (the plant's Ts) up to 2 s: multiples 50 ms .. 2 s
        for k in range(1, 201):
            probe.publish_clock(k * 10_000_000)
            time.sleep(0.004)
        probe.wait_for(lambda: stamp_to_ns(probe.clouds[-1].header.stamp) == 2_000_000_000,
                       10, 'the /obstacles stamped 2 s')
        probe.publish_clock(2_000_000_000)  # same multiple again: no new message
        probe.publish_clock(510_000_000)  # clock jumps back: ignored (time never goes back)
        probe.publish_clock(2_050_000_000)  # forward again: the next multiple, 2.05 s
        probe.wait_for(lambda: stamp_to_ns(probe.clouds[-1].header.stamp) == 2_050_000_000,
                       10, 'the /obstacles stamped 2.05 s')
        time.sleep(0.3)
        with probe.lock:
            clouds, markers = list(probe.clouds), list(probe.markers)
            diags = list(probe.diags)
        stamps = [stamp_to_ns(c.header.stamp) for c in clouds]
        assert stamps[0] == 0 and stamps[-1] == 2_050_000_000
        assert all(s % PERIOD_NS == 0 for s in stamps)
        assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False)), 'never back'
        assert len(stamps) == 42  # reliable /clock: every multiple 0, 50 ms, ..., 2.05 s
        for c in clouds:
            t_ns, arr, ids = pointcloud_to_obstacles(c)
            np.testing.assert_array_equal(arr, _expected('paper_nonlinear', t_ns))
            np.testing.assert_array_equal(ids, [1, 2, 3])
        assert markers and markers[0].markers[0].action == Marker.DELETEALL
        assert sum(m.type == Marker.CYLINDER for m in markers[-1].markers) == 3
        assert diags and diags[0].status[0].name == 'obstacles'
        assert proc.poll() is None, 'node died'
    finally:
        rc, _, err = _stop(proc, signal.SIGINT)
    assert rc == 0, err
    assert 'negative time' in err
    assert 'went back to 500000000 ns from 2000000000 ns' in err


def test_wall_time_rate_and_sigterm(ros_env, probe):
    proc = _start(ros_env, 'use_sim_time:=false', 'scenario:=paper_linear', 'rate:=20.0')
    try:
        probe.wait_for(lambda: len(probe.clouds) >= 1, 30, 'first /obstacles')
        first_wall = probe.wall[-1]
        probe.wait_for(lambda: probe.wall[-1] - first_wall >= 2.0, 10, '2 s of /obstacles')
        with probe.lock:
            wall = np.array(probe.wall)
            stamps = np.array([stamp_to_ns(c.header.stamp) for c in probe.clouds])
            last = probe.clouds[-1]
        window = wall >= first_wall
        rate = (window.sum() - 1) / (wall[window][-1] - first_wall)
        assert 14.0 < rate < 26.0, f'{rate:.1f} Hz'
        assert np.all(np.diff(stamps) % PERIOD_NS == 0) and np.all(np.diff(stamps) > 0)
        _, arr, ids = pointcloud_to_obstacles(last)
        assert arr.shape == (4, 5) and ids.tolist() == [1, 2, 3, 4]
    finally:
        rc, _, err = _stop(proc, signal.SIGTERM)
    assert rc == 0, err


def test_bad_scenario_and_bad_rate_exit_2_naming_the_problem(ros_env, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(
        'start: {x: 0, y: 0}\ngoal: {x: 1, y: 1}\ntime_limit_s: 10\nobstacles:\n'
        '  - {id: 1, radius: -0.2, motion: {type: static, position: [1, 0]}}\n'
    )
    proc = _start(ros_env, f'scenario:={bad}')
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert f'{bad}: obstacles[0].radius: must be > 0, got -0.2' in err
    proc = _start(ros_env, 'rate:=0.0')
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "parameter 'rate'" in err


def _clock_until(probe, predicate, timeout, what, t_ns=0):
    """Publish /clock = t_ns every 50 ms until ``predicate`` holds.

    A node that is not yet active drops the readings, so one reading may not be enough.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with probe.lock:
            if predicate():
                return
        probe.publish_clock(t_ns)
        time.sleep(0.05)
    pytest.fail(f'timed out after {timeout} s waiting for {what}')


def _wait_clock_matched(probe):
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and probe.clock_pub.get_subscription_count() < 1:
        time.sleep(0.05)
    assert probe.clock_pub.get_subscription_count() >= 1, 'node not discovered'


def test_first_cloud_waits_for_the_expected_readers(ros_env, probe):
    """wait_for_subscribers holds the t = 0 cloud until a late reader matched (bounded)."""
    proc = _start(ros_env, 'use_sim_time:=true', 'wait_for_subscribers:=2')
    late = []
    try:
        _wait_clock_matched(probe)
        # a node without the hold would publish at the first reading once active
        with pytest.raises(pytest.fail.Exception):
            _clock_until(probe, lambda: probe.clouds, 1.5, 'a cloud with one reader of two')
        created = time.monotonic()
        probe.node.create_subscription(PointCloud2, 'obstacles',
                                       lambda m: probe._add(late, m), 100)
        _clock_until(probe, lambda: late and probe.clouds, 30, 'the first cloud at both readers')
        with probe.lock:
            assert stamp_to_ns(late[0].header.stamp) == 0
            assert stamp_to_ns(probe.clouds[0].header.stamp) == 0
            assert probe.wall[0] >= created
    finally:
        code, _, err = _stop(proc, signal.SIGINT)
    assert code == 0, err
    assert 'publishing the first cloud anyway' not in err


def test_first_cloud_hold_is_bounded(ros_env, probe):
    proc = _start(ros_env, 'use_sim_time:=true', 'wait_for_subscribers:=5',
                  'subscriber_wait_timeout:=1.0')
    try:
        _wait_clock_matched(probe)
        sent = time.monotonic()
        _clock_until(probe, lambda: probe.clouds, 30, 'the first cloud after the hold')
        with probe.lock:
            assert probe.wall[0] - sent >= 1.0
            assert stamp_to_ns(probe.clouds[0].header.stamp) == 0
    finally:
        code, _, err = _stop(proc, signal.SIGINT)
    assert code == 0, err
    assert re.search(r'\d of 5 subscriptions matched after 1 s; publishing the first cloud anyway',
                     err), err


def test_shipped_params_file_is_declared_and_in_range():
    values = yaml.safe_load(config_path('obstacles.yaml').read_text())[NAME]['ros__parameters']
    specs = {s.name: s for s in SPECS}
    assert set(values) <= set(specs) | {'use_sim_time'}
    for name, value in values.items():
        if name == 'use_sim_time':
            continue
        spec = specs[name]
        assert type(value) is type(spec.default), name
        if spec.low is not None:
            assert spec.low <= value <= spec.high, name
        assert value == spec.default, f'{name}: config and ParamSpec default differ'


def test_help_lists_parameters():
    env = dict(os.environ)
    proc = subprocess.run([sys.executable, '-m', 'sim_node.obstacle_node', '--help'], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for name in ('scenario', 'rate', 'frame_id', 'clock_qos', 'publish_markers',
                 'marker_horizon'):
        assert f'  {name} (' in proc.stdout
