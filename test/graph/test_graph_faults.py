"""Faults on the real graph (real-time mode): each test states the bound it checks.

``ppc-graph --realtime`` runs ``paper_linear``; a probe of the test on the run's domain reads
``/clock`` so that every fault happens at a set *sim* time, mid-encounter (obstacles within
0.4 m of the robot from t ≈ 4.3 s to 11.5 s in ``ppc-sim``). docs/robustness.md has the table
of faults and these tests. Every wait is bounded; the assertions read the run's summary and
its bag, never wall-clock timing.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]

STARTUP_S = 180.0  # wall s: a first start compiles (or loads) numba kernels
RUN_S = 400.0  # wall s: the whole run


class GraphRun:
    """``ppc-graph --realtime --json`` in the background, with a /clock probe on its domain."""

    def __init__(self, tmp_path: Path, *args: str) -> None:
        self.tmp_path = tmp_path
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'ppc_ros.tools.graph', '--scenario', 'paper_linear',
             '--realtime', '--json', '--bag-dir', str(tmp_path), *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err_lines: list[str] = []
        self.out_lines: list[str] = []
        # one reader per pipe, so neither fills up and nothing else reads them
        self._readers = [threading.Thread(target=self._read, args=(pipe, lines), daemon=True)
                         for pipe, lines in ((self.proc.stderr, self.err_lines),
                                             (self.proc.stdout, self.out_lines))]
        for reader in self._readers:
            reader.start()
        self.sim_ns = -1
        self._probe = None

    @staticmethod
    def _read(pipe, lines: list[str]) -> None:
        for line in pipe:
            lines.append(line)

    @property
    def stderr(self) -> str:
        return ''.join(self.err_lines)

    def _wait(self, cond, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if self.proc.poll() is not None:
                raise AssertionError(f'ppc-graph exited while waiting for {what}:\n{self.stderr}')
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}:\n'
                                     f'{self.stderr}')
            self._spin()
            time.sleep(0.005)

    def _spin(self) -> None:
        if self._probe is not None:
            self._probe[2].spin_once(timeout_sec=0.0)

    def wait_up(self) -> None:
        """Until the graph is up; then start the /clock probe on the run's domain."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self._wait(lambda: 'graph up' in self.stderr, STARTUP_S, 'graph up')
        domain = int(re.search(r'ROS_DOMAIN_ID=(\d+)', self.stderr).group(1))
        ctx = rclpy.Context()
        rclpy.init(args=[], context=ctx, domain_id=domain)
        node = rclpy.create_node('fault_test_probe', context=ctx,
                                 start_parameter_services=False)

        def on_clock(msg) -> None:
            self.sim_ns = max(self.sim_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

        node.create_subscription(Clock, '/clock', on_clock,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        self._probe = (ctx, node, ex)

    def wait_sim(self, t_s: float) -> None:
        self._wait(lambda: self.sim_ns >= t_s * 1e9, 120.0, f'sim time {t_s} s')

    def pid(self, module: str) -> int:
        """Pid of the run's node ``module`` (its params file lies in the run's log dir)."""
        log_dir = re.search(r'logs in (\S+)', self.stderr).group(1)
        for entry in os.listdir('/proc'):
            if not entry.isdigit():
                continue
            try:
                cmd = Path(f'/proc/{entry}/cmdline').read_bytes().replace(b'\0', b' ').decode()
            except OSError:
                continue
            if module in cmd and log_dir in cmd and 'python' in cmd:
                return int(entry)
        raise AssertionError(f'no process of {module} in {log_dir}')

    def finish(self) -> tuple[int, dict | None]:
        """Wait for the exit; return (exit code, summary JSON or None)."""
        try:
            self.proc.wait(timeout=RUN_S)
        finally:
            self.close()
        for reader in self._readers:
            reader.join(timeout=10)
        out = ''.join(self.out_lines)
        summary = json.loads(out) if out.strip() else None
        return self.proc.returncode, summary

    def close(self) -> None:
        if self._probe is not None:
            import rclpy

            ctx, node, ex = self._probe
            self._probe = None
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()


@pytest.fixture
def graph(tmp_path):
    runs = []

    def start(*args: str) -> GraphRun:
        run = GraphRun(tmp_path, *args)
        runs.append(run)
        return run

    yield start
    for run in runs:
        run.close()


def _bag(summary: dict) -> Path:
    assert summary is not None and summary['bag'], summary
    return Path(summary['bag'])


def test_planner_killed_mid_encounter_respawns_and_resumes_without_collision(graph):
    """kill -9 of the planner at t = 5 s (obstacles within 0.4 m): no collision, goal reached.

    Bound: the controller follows the last plan to its end (N·dt = 1.9 s) and then stops; the
    respawned planner resumes the goal from its ``goal`` parameter (no /goal_pose resend).
    """
    run = graph()
    run.wait_up()
    run.wait_sim(5.0)
    os.kill(run.pid('ppc_ros.nodes.planner_node'), signal.SIGKILL)
    code, summary = run.finish()
    assert 'node planner exited with code -9; respawned (1 of 3)' in run.stderr
    assert summary['collision'] is False and summary['min_clearance_m'] > 0.0, summary
    assert summary['reached_goal'] is True and code == 0, (summary, run.stderr)


def test_planner_stopped_for_1_5_s_mid_encounter_no_collision(graph):
    """SIGSTOP of the planner from t = 4.5 s to 6.0 s: reported, no collision, goal reached.

    Bound: a stall shorter than the plan's horizon (1.9 s) is ridden out on the last plan.
    """
    run = graph()
    run.wait_up()
    run.wait_sim(4.5)
    pid = run.pid('ppc_ros.nodes.planner_node')
    os.kill(pid, signal.SIGSTOP)
    try:
        run.wait_sim(6.0)
    finally:
        os.kill(pid, signal.SIGCONT)
    code, summary = run.finish()
    assert 'node planner stalled' in run.stderr and 'node planner resumed' in run.stderr
    assert summary['collision'] is False and summary['min_clearance_m'] > 0.0, summary
    assert summary['reached_goal'] is True and code == 0, (summary, run.stderr)


def test_controller_killed_the_plant_brakes_to_rest_then_the_run_resumes(graph):
    """kill -9 of the controller at t = 12 s (no obstacle near): the deadman brakes the robot.

    Bound: without commands the plant is at rest (|v| ≤ 0.01 m/s, |ω| ≤ 0.01 rad/s) from
    0.5 s after its deadman fired (``command_timeout``, 0.1 s, after the last command) for as
    long as it stays on, i.e. until the respawned controller's first command; then the goal
    is still reached. The deadman's span is read from the plant's own ``/diagnostics``: the
    bag may miss the respawned controller's first commands while the recorder discovers it.
    """
    from ppc_ros.bags.reader import read_messages
    from ppc_ros.conversions.time import stamp_to_ns

    run = graph()
    run.wait_up()
    run.wait_sim(12.0)
    os.kill(run.pid('ppc_ros.nodes.controller_node'), signal.SIGKILL)
    code, summary = run.finish()
    assert 'node controller exited with code -9; respawned' in run.stderr
    bag = _bag(summary)
    cmd_t = np.array(sorted(stamp_to_ns(m.header.stamp) for _, m, _ in
                            read_messages(bag, ['/wheel_torque']))) * 1e-9
    gaps = np.flatnonzero(np.diff(cmd_t) > 0.5)
    assert gaps.size == 1, f'expected one gap in /wheel_torque, got {cmd_t[gaps]}'
    flags = []  # (stamp s, deadman on) of the plant's diagnostics
    for _, m, _ in read_messages(bag, ['/diagnostics']):
        for st in m.status:
            if st.name == 'plant':
                values = {kv.key: kv.value for kv in st.values}
                flags.append((stamp_to_ns(m.header.stamp) * 1e-9, values['deadman'] == 'True'))
    flags.sort()
    on = [t for t, flag in flags if flag and t >= cmd_t[gaps[0]]]
    assert on, 'the plant never reported its deadman'
    t_fired = on[0]
    t_off = next((t for t, flag in flags if t > t_fired and not flag), np.inf)
    t_still_on = max(t for t in on if t < t_off)  # the last report with the deadman on
    twist = [(stamp_to_ns(m.header.stamp) * 1e-9, m.twist.twist.linear.x,
              m.twist.twist.angular.z) for _, m, _ in read_messages(bag, ['/odom'])]
    rest = np.array([(v, w) for t, v, w in twist if t_fired + 0.5 <= t <= t_still_on])
    assert rest.size, (t_fired, t_still_on)
    assert np.abs(rest[:, 0]).max() <= 0.01 and np.abs(rest[:, 1]).max() <= 0.01, rest
    assert summary['collision'] is False, summary
    assert summary['reached_goal'] is True and code == 0, (summary, run.stderr)


def test_recorder_killed_the_bag_is_recovered_up_to_the_flush_period(graph):
    """kill -9 of the recorder at t = 5 s: the run ends (exit 3) with the recovered bag.

    Bound: what the recorder had not flushed is lost, at most ``flush_period`` (0.5 s) plus
    one drain of sim time before the kill.
    """
    from ppc_ros.bags.reader import bag_summary

    run = graph()
    run.wait_up()
    run.wait_sim(5.0)
    t_kill = run.sim_ns * 1e-9
    os.kill(run.pid('ppc_ros.nodes.recorder_node'), signal.SIGKILL)
    code, summary = run.finish()
    assert code == 3, run.stderr
    assert 'node recorder exited with code -9 (not respawnable)' in run.stderr
    assert 'recovered' in run.stderr
    bag = _bag(summary)
    info = bag_summary(bag)
    assert info.topics['/odom'].count > 0
    assert info.end_ns * 1e-9 >= t_kill - 0.5 - 0.2, (info.end_ns, t_kill)
    assert summary['sim_time_s'] >= t_kill - 0.7
