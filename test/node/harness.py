"""Node-test harness: start a node as a subprocess, drive it from a test-side rclpy node.

Every wait is bounded. The node under test runs with ``use_sim_time:=true``; the test node
publishes ``/clock`` itself, so "rates on sim time" are counted against the stamps it sent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ppc_ros.conversions.time import clock_msg

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
STARTUP_TIMEOUT = 180.0  # s: the planner's first start compiles numba kernels


class NodeProcess:
    """``python -m <module> --ros-args ...`` with stdout/stderr captured to a file."""

    def __init__(self, module: str, params: dict, env: dict, sim_time: bool = True) -> None:
        args = [sys.executable, '-m', module, '--ros-args',
                '-p', f'use_sim_time:={"true" if sim_time else "false"}']
        for k, v in params.items():
            args += ['-p', f'{k}:={v}']
        fd, name = tempfile.mkstemp(prefix='ppc_node_', suffix='.log')
        os.close(fd)
        self.log_path = Path(name)
        self._log = open(self.log_path, 'w')  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(args, env=env, stdout=self._log,
                                     stderr=subprocess.STDOUT)

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int | None:
        """Send ``sig`` and return the exit code (None if it had to be killed)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
                self._log.close()
                return None
        self._log.close()
        return self.proc.returncode


class RosTestNode:
    """A test-side node: publishers, collecting subscriptions and bounded spinning."""

    def __init__(self, name: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.pubs: dict[str, object] = {}
        self.received: dict[str, list] = {}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def publisher(self, topic: str, msg_type) -> None:
        self.pubs[topic] = self.node.create_publisher(msg_type, topic, RELIABLE)

    def collect(self, topic: str, msg_type, raw: bool = False) -> list:
        box: list = []
        self.received[topic] = box
        self.node.create_subscription(msg_type, topic, box.append, RELIABLE, raw=raw)
        return box

    def publish(self, topic: str, msg) -> None:
        self.pubs[topic].publish(msg)

    def clock(self, t_ns: int) -> None:
        self.publish('/clock', clock_msg(t_ns))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.01))

    def wait_until(self, pred: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def set_parameters(self, node_name: str, values: dict, timeout: float = 10.0) -> list:
        """Call ``/<node_name>/set_parameters``; return the SetParametersResult list."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.node.create_client(SetParameters, f'/{node_name}/set_parameters')
        try:
            self.wait_until(client.service_is_ready, timeout, f'{node_name}/set_parameters')
            req = SetParameters.Request(
                parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
            future = client.call_async(req)
            self.wait_until(future.done, timeout, 'set_parameters response')
            return list(future.result().results)
        finally:
            self.node.destroy_client(client)

    def lifecycle(self):
        """The :class:`~ppc_ros.nodes.lifecycle_client.LifecycleClients` of this node."""
        if not hasattr(self, '_lifecycle'):
            from ppc_ros.nodes.lifecycle_client import LifecycleClients

            self._lifecycle = LifecycleClients(self.node)
        return self._lifecycle

    def change_state(self, node_name: str, transition: str,
                     timeout: float = STARTUP_TIMEOUT) -> bool:
        """Call ``/<node_name>/change_state`` with ``transition``; return ``success``.

        The default bound is the start-up one: configure compiles the planner's kernels.
        """
        clients = self.lifecycle()
        self.wait_until(lambda: clients.ready(node_name), timeout, f'{node_name} lifecycle')
        future = clients.change_state(node_name, transition)
        self.wait_until(future.done, timeout, f'{node_name} {transition} response')
        return bool(future.result().success)

    def lifecycle_state(self, node_name: str, timeout: float = 20.0) -> str:
        """The label of ``/<node_name>/get_state``'s current state ('active', ...)."""
        clients = self.lifecycle()
        self.wait_until(lambda: clients.ready(node_name), timeout, f'{node_name} lifecycle')
        future = clients.get_state(node_name)
        self.wait_until(future.done, timeout, f'{node_name} get_state response')
        return future.result().current_state.label

    def wait_for_node(self, proc: NodeProcess, sub_topics: list[str], pub_topics: list[str],
                      timeout: float = STARTUP_TIMEOUT) -> None:
        """Until the node under test subscribes to and publishes the given topics."""
        def ready() -> bool:
            if not proc.alive():
                raise AssertionError(f'node exited early:\n{proc.log()}')
            return (all(self.node.count_subscribers(t) > 0 for t in sub_topics)
                    and all(self.node.count_publishers(t) > 0 for t in pub_topics))
        self.wait_until(ready, timeout, f'node topics {sub_topics} / {pub_topics}')
