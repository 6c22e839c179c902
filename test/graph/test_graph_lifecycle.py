"""ppc-graph --external-lifecycle: the nodes wait unconfigured; a manager here brings them up.

This test is the external lifecycle manager (Nav2's lifecycle_manager's part): it configures
and activates every managed node it finds through lifecycle_msgs, in whatever order they
appear. The run must then complete with the numbers of ppc-sim (the lockstep start is the
same whoever drives the transitions). Every wait is bounded.
"""

import json
import re
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from ppc_ros.nodes.lifecycle_client import ACTIVE, INACTIVE, UNCONFIGURED, LifecycleClients

pytestmark = [pytest.mark.graph, pytest.mark.slow]

MANAGED = ('obstacles', 'planner', 'controller', 'plant')  # paper_linear: no global planner
SECONDS = 3.0


class Lines:
    """The lines of a pipe, read by a thread (nothing blocks the test)."""

    def __init__(self, pipe) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(pipe,), daemon=True)
        self._thread.start()

    def _read(self, pipe) -> None:
        for line in pipe:
            self.lines.append(line)

    def text(self) -> str:
        return ''.join(self.lines)


def _wait(cond, timeout_s, what, proc, err):
    deadline = time.monotonic() + timeout_s
    while not cond():
        if proc.poll() is not None and not cond():
            raise AssertionError(f'ppc-graph exited ({proc.returncode}) before {what}:\n'
                                 f'{err.text()}')
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}:\n'
                                 f'{err.text()}')
        time.sleep(0.05)


def test_external_manager_brings_the_graph_up_and_the_run_equals_ppc_sim(tmp_path):
    from ppc_ros.sim import simulate

    proc = subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.tools.graph', '--bag-dir', str(tmp_path),
         '--scenario', 'paper_linear', '--lockstep', '--json', '--external-lifecycle',
         '--startup-timeout', '300', '--set', f'time_limit_s={SECONDS}'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err, out = Lines(proc.stderr), Lines(proc.stdout)
    ctx = None
    try:
        _wait(lambda: re.search(r'ROS_DOMAIN_ID=(\d+)', err.text()), 60, 'the domain', proc,
              err)
        domain = int(re.search(r'ROS_DOMAIN_ID=(\d+)', err.text()).group(1))
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain)
        node = rclpy.create_node('external_lifecycle_manager', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        clients = LifecycleClients(node)

        def call(future, what):
            deadline = time.monotonic() + 300  # configure compiles the planner's kernels
            while not future.done():
                assert time.monotonic() < deadline, f'no answer to {what}'
                ex.spin_once(timeout_sec=0.05)
            return future.result()

        def state(name):
            return call(clients.get_state(name), f'{name} get_state').current_state.label

        others = [n for n in MANAGED if n != 'plant']
        _wait(lambda: all(clients.ready(n) for n in others), 120, 'the lifecycle services',
              proc, err)
        assert [state(n) for n in others] == [UNCONFIGURED] * len(others)
        # ppc-graph waits: the plant starts only once the others are active
        assert 'waiting for an external lifecycle manager' in err.text()
        assert not clients.ready('plant') and proc.poll() is None
        brought_up = []
        deadline = time.monotonic() + 300
        while len(brought_up) < len(MANAGED):
            assert time.monotonic() < deadline, f'brought up only {brought_up}:\n{err.text()}'
            assert proc.poll() is None, err.text()
            for name in MANAGED:
                if name in brought_up or not clients.ready(name):
                    continue
                assert state(name) == UNCONFIGURED, name
                assert call(clients.change_state(name, 'configure'), f'{name} configure').success
                assert state(name) == INACTIVE
                assert call(clients.change_state(name, 'activate'), f'{name} activate').success
                assert state(name) == ACTIVE
                brought_up.append(name)
            ex.spin_once(timeout_sec=0.05)
        assert brought_up[-1] == 'plant'
        clients.destroy()
        ex.shutdown()
        node.destroy_node()
        proc.wait(timeout=600)
    finally:
        if ctx is not None:
            rclpy.try_shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode in (0, 1), err.text()
    summary = json.loads(out.text())
    sim = simulate('paper_linear', {'time_limit_s': SECONDS})
    for key in ('reached_goal', 'collision', 'sim_time_s'):
        assert summary[key] == sim.summary[key], key
    assert summary['min_clearance_m'] == pytest.approx(sim.summary['min_clearance_m'], abs=1e-9)


def test_a_refused_configure_names_the_node_and_the_graph_start_stops(ros_env):
    """ppc-graph's own manager (lifecycle_manager.drive) on a node whose configure fails."""
    from ppc_ros.tools.lifecycle_manager import LifecycleError, drive

    node_proc = subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.nodes.controller_node', '--ros-args',
         '-p', 'autostart:=false', '-p', 'planner_period:=0.105'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('graph_manager_test', context=ctx)
    try:
        def alive():
            assert node_proc.poll() is None, 'the node exited on a refused configure'

        with pytest.raises(LifecycleError) as exc:
            drive(node, ctx, ['controller'], ('configure', 'activate'), 120.0, alive)
        assert exc.value.node == 'controller' and 'configure failed' in str(exc.value)
        alive()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        node_proc.kill()
        log, _ = node_proc.communicate(timeout=30)
    assert "configure failed: parameter 'planner_period'" in log
