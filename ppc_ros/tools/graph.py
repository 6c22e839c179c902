"""``ppc-graph``: run a scenario on the whole DDS graph, record it, print the summary.

Starts plant, obstacles, planner, controller and recorder, each its own process
(``python -m <module> --ros-args --params-file <run>/params.yaml``) on a ROS_DOMAIN_ID no
other run on this host uses, with localhost-only discovery (SPEC §10). Then.

Modes: ``--lockstep`` (default; deterministic, the plant waits for each step's command and,
on planning ticks, the trajectory; the run equals ``ppc-sim``) or ``--realtime [--rate R]``
(the plant steps on a wall-clock timer scaled by R; the controller's deadline misses are
reported). ``--base velocity``: a velocity base (unicycle with slip) driven by ``/cmd_vel``.
``--live [--port P]`` adds the live view (``ppc_ros.nodes.live_node``), a Foxglove WebSocket
server fed from the <= 20 Hz topics only, outside the loop.

Details: docs/system.md, "Code notes".
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from ppc_ros.errors import BagError, ConfigError, PpcError
from ppc_ros.nodes.common import take_waiting
from ppc_ros.params_yaml import dump_parameters
from ppc_ros.settings import plain_value
from ppc_ros.sim import TS_NS, StopReason, build
from ppc_ros.tools.lifecycle_manager import LifecycleError, drive, wait_active
from ppc_ros.tools.procs import ProcessGroup, ShmTracker, claim_domain_id, cpu_seconds
from ppc_ros.tools.sim_cli import (
    add_common_arguments,
    overrides_from_args,
    print_summary,
    summary_exit_code,
)
from ppc_ros.tools.supervise import Launch, NodeDiedError, SupervisionPolicy, Supervisor

__all__ = ['main', 'DeliveryBudget', 'GraphRun', 'NODES', 'TOPIC_EXPECTATIONS', 'run_graph']

# node name -> module started with ``python -m``; order = start order.
NODES: dict[str, str] = {
    'recorder': 'ppc_ros.nodes.recorder_node',
    'live': 'ppc_ros.nodes.live_node',  # only with --live (Foxglove WebSocket server)
    'obstacles': 'sim_node.obstacle_node',
    'global_planner': 'ppc_ros.nodes.global_planner_node',  # only for a mission (map + dests)
    'planner': 'ppc_ros.nodes.planner_node',
    'controller': 'ppc_ros.nodes.controller_node',
    'plant': 'sim_node.plant_node',
}
# Lifecycle nodes (ppc_ros.nodes.lifecycle): started with autostart false, then configured and
# activated by ppc-graph (or, with --external-lifecycle, by another manager).
MANAGED = frozenset({'obstacles', 'global_planner', 'planner', 'controller', 'plant'})

# topic -> (minimum publishers, minimum subscribers), not counting this script's own probe.
# Before the plant starts: every other node is up and subscribed (the recorder subscribes to
# every topic, so it is in each subscriber count).
BEFORE_PLANT: dict[str, tuple[int, int]] = {
    '/plant_state': (0, 2),  # -> controller (its one state input per step), recorder
    '/odom': (0, 2),  # -> planner, recorder
    '/joint_states': (0, 1),  # -> recorder
    '/clock': (0, 3),  # -> obstacles, planner, recorder (+ every use_sim_time time source)
    '/obstacles': (1, 2),  # obstacles -> planner, recorder
    '/reference_trajectory': (1, 2),  # planner -> controller, recorder
    '/wheel_torque': (1, 1),  # controller -> recorder (the plant comes next)
    '/goal_pose': (0, 2),  # (us) -> planner, recorder
}
# After the plant started: its publishers and its command subscription.
WITH_PLANT: dict[str, tuple[int, int]] = {
    '/plant_state': (1, 2),
    '/odom': (1, 2),
    '/joint_states': (1, 1),
    '/clock': (1, 3),
    '/wheel_torque': (1, 2),  # controller -> plant, recorder
}
TOPIC_EXPECTATIONS = {**BEFORE_PLANT, **WITH_PLANT}
# A velocity base (``--base velocity``): the controller takes /odom and sends /cmd_vel.
VELOCITY_BEFORE_PLANT: dict[str, tuple[int, int]] = {
    **{t: n for t, n in BEFORE_PLANT.items() if t != '/wheel_torque'},
    '/plant_state': (0, 1),  # -> recorder
    '/odom': (0, 3),  # -> controller, planner, recorder
    '/cmd_vel': (1, 1),  # controller -> recorder (the plant comes next)
}
VELOCITY_WITH_PLANT: dict[str, tuple[int, int]] = {
    **{t: n for t, n in WITH_PLANT.items() if t != '/wheel_torque'},
    '/plant_state': (1, 1),
    '/odom': (1, 3),
    '/cmd_vel': (1, 2),  # controller -> plant, recorder
}


def topic_expectations(base: str) -> tuple[dict, dict]:
    """(before the plant, with the plant) endpoint counts for ``sim.base`` = ``base``."""
    if base == 'velocity':
        return VELOCITY_BEFORE_PLANT, VELOCITY_WITH_PLANT
    return BEFORE_PLANT, WITH_PLANT
# A mission's global planner: its route reaches the planner and the recorder before the plant.
MISSION_BEFORE_PLANT: dict[str, tuple[int, int]] = {
    '/global_plan': (1, 2),  # global_planner -> planner, recorder
    '/map': (1, 1),  # global_planner -> recorder
    '/obstacles': (1, 3),  # obstacles -> planner, global_planner, recorder
}


def has_mission(scenario) -> bool:
    """A scenario with a map and destinations runs the global planner (docs/global_planner.md)."""
    return scenario.map is not None and len(scenario.destinations) > 0


def graph_nodes(scenario, live: bool = False) -> list[str]:
    """The nodes of ``scenario``'s graph, in start order (``live``: with the live view)."""
    return [n for n in NODES if (n != 'global_planner' or has_mission(scenario))
            and (n != 'live' or live)]


# The plant's per-step topics the bag must hold before the lockstep loop starts.
PLANT_TOPICS = ('/plant_state', '/odom', '/joint_states', '/clock')
STATUS_TOPIC = '/recorder/status'  # the recorder's DiagnosticArray: messages per topic

EXIT_TIMEOUT = 3  # the graph did not come up, stalled or a node died
# Lockstep waits (wall time) of the nodes: long, so a loaded host slows a run down instead of
# making it take a different path; the watcher's stall timeout is longer still.
LOCKSTEP_WAIT_S = 20.0


class GraphError(PpcError):
    """The graph did not come up, stalled, or a node died; the message says which and why.

    ``summary`` and ``info`` hold what the run had when it ended (the summary of the bag
    recorded so far and the run's :class:`GraphRun`), or None.
    """

    def __init__(self, message: str, summary: dict | None = None,
                 info: GraphRun | None = None) -> None:
        super().__init__(message)
        self.summary = summary
        self.info = info


class GraphInterruptedError(GraphError):
    """Ctrl-C, SIGTERM or SIGHUP ended the run; ``exit_code`` is 130 or 128 + the signal."""

    exit_code = 130


# Topics that only viewers and bags consume; the loop's own (/odom, /joint_states,
# /wheel_torque) always go out every step.
VIEWER_TOPICS = ('/cmd_vel', '/disturbance', '/disturbance_estimate')
WATCH_SOURCES = ('diagnostics', 'odom')


@dataclass(frozen=True)
class DeliveryBudget:
    """Which messages a run delivers per 10 ms step (docs/system.md, "delivery budget").

    Attributes:
        viewer_divider: n: viewer-only topics go out on steps k with k mod n = 0 (1 = all).
        watch: the watcher's progress source: ``'diagnostics'`` (the plant's) or ``'odom'``.
        recorder_nice: nice increment of the recorder process (0 = none).
        pin_loop: plant and controller on the last CPU, every other node on the rest.

    """

    viewer_divider: int = 5
    watch: str = 'diagnostics'
    recorder_nice: int = 0
    pin_loop: bool = False

    def cpus(self, node: str) -> set[int] | None:
        """CPUs ``node`` may run on (None = any)."""
        allowed = sorted(os.sched_getaffinity(0))
        if not self.pin_loop or len(allowed) < 2:
            return None
        return {allowed[-1]} if node in ('plant', 'controller') else set(allowed[:-1])

    def __post_init__(self) -> None:
        if not (isinstance(self.viewer_divider, int) and 1 <= self.viewer_divider <= 100000):
            raise ConfigError(f'DeliveryBudget.viewer_divider: must be an int in [1, 100000], '
                              f'got {self.viewer_divider!r}')
        if self.watch not in WATCH_SOURCES:
            raise ConfigError(f'DeliveryBudget.watch: must be one of '
                              f'{", ".join(WATCH_SOURCES)}, got {self.watch!r}')
        if not (isinstance(self.recorder_nice, int) and 0 <= self.recorder_nice <= 19):
            raise ConfigError(f'DeliveryBudget.recorder_nice: must be an int in [0, 19], '
                              f'got {self.recorder_nice!r}')

    def dividers(self, base: str = 'torque') -> dict[str, int]:
        """Topic → publish divider of the viewer-only topics.

        A velocity base has none: ``/cmd_vel`` is its command (every step) and neither
        ``/disturbance`` nor ``/disturbance_estimate`` is published.
        """
        if base == 'velocity':
            return {'/cmd_vel': 1}
        return dict.fromkeys(VIEWER_TOPICS, self.viewer_divider)


@dataclass
class GraphRun:
    """Where one run put its files and how it went (besides the summary)."""

    run_id: str
    domain_id: int
    bag: Path
    log_dir: Path
    reason: str = ''
    deadlines: dict | None = None
    run_wall_s: float = 0.0
    # the steady loop: from the first state the watcher saw after t_0 to the end (excludes
    # the start-up handshake of the resumed controller; what ppc-sim's wall time measures)
    loop_wall_s: float = 0.0
    loop_sim_s: float = 0.0
    loop_t0_ns: int = 0
    sim_time_s: float = 0.0
    cpu_s: dict | None = None
    exit_codes: dict | None = None
    removed_shm: list | None = None
    leftover_shm: list | None = None
    subscribers: dict | None = None  # topic -> subscriptions at run start (ppc-graph's too)
    events: list | None = None  # supervision: (wall s since start, node, what happened)
    respawns: dict | None = None  # node -> times it was respawned
    recovered_bag: str = ''  # the reindex report when the recorder left no finished bag


def _run_id(scenario_name: str) -> str:
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S')
    return f'{scenario_name}_{stamp}_{os.getpid()}'


def child_env(domain_id: int, log_dir: Path) -> dict[str, str]:
    """Environment of every child: our domain, localhost discovery, logs in the run dir.

    Discovery stays on this host unless the user set ROS_AUTOMATIC_DISCOVERY_RANGE.
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # unless the user chose
    env['ROS_LOG_DIR'] = str(log_dir / 'ros')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def write_params_file(path: Path, params: Mapping[str, Mapping[str, Any]]) -> None:
    """``{node: {param: value}}`` → a ``--params-file`` YAML (``node: ros__parameters:``)."""
    path.write_text(dump_parameters(params, sort_keys=True), encoding='utf-8')


# ``--executor single`` runs a node module as ``__main__`` with ``run_node``'s executor
# default replaced by the SingleThreadedExecutor (for comparisons, docs/system.md); the
# default ``events`` starts ``python -m <module>`` as is.
_LAUNCH_SINGLE = (
    'import runpy, sys\n'
    'from ppc_ros.nodes import common\n'
    "common.run_node.__defaults__ = (None, 'single')\n"
    'module = sys.argv[1]\n'
    'sys.argv = [module] + sys.argv[2:]\n'
    "runpy.run_module(module, run_name='__main__', alter_sys=True)\n"
)
EXECUTORS = ('events', 'single')


def node_command(node: str, params_file: Path, sim_time: bool,
                 executor: str = 'events') -> list[str]:
    """``python -m <module> --ros-args --params-file <file> [-p use_sim_time:=true]``.

    With ``executor='single'`` the module runs through ``_LAUNCH_SINGLE`` instead.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f'executor must be one of {", ".join(EXECUTORS)}, got {executor!r}')
    if executor == 'single':
        argv = [sys.executable, '-c', _LAUNCH_SINGLE, NODES[node]]
    else:
        argv = [sys.executable, '-m', NODES[node]]
    argv += ['--ros-args', '--params-file', str(params_file)]
    if sim_time:
        argv += ['-p', 'use_sim_time:=true']
    return argv


# Lockstep controller and planner read no clock (every time is a message stamp; the
# planner's ticks come from its own /clock subscription): without use_sim_time their time
# sources do not subscribe to /clock, two deliveries fewer per /clock.
_NO_SIM_TIME_IN_LOCKSTEP = ('controller', 'planner')


def uses_sim_time(node: str, mode: str) -> bool:
    """Whether ``node`` runs with ``use_sim_time`` in ``mode``.

    The plant is the clock; the live view reads only message stamps.
    """
    if node in ('plant', 'live'):
        return False
    return not (mode == 'lockstep' and node in _NO_SIM_TIME_IN_LOCKSTEP)


def _install_signal_handlers() -> dict:
    """SIGTERM/SIGHUP raise SystemExit in the main thread so every ``finally`` runs."""

    def _raise(signum, _frame):
        raise SystemExit(128 + signum)

    old = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        with contextlib.suppress(ValueError, OSError):
            old[sig] = signal.signal(sig, _raise)
    return old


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
        self.latencies_ns: list[int] = []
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


def settings_values(settings: Any) -> dict[str, Any]:
    """A settings dataclass → ROS parameter values (vectors → float lists, None → [])."""
    return {f.name: plain_value(getattr(settings, f.name))
            for f in fields(settings)}


def _plant_parameters(c, mode: str, rate: float,
                      budget: DeliveryBudget | None = None) -> dict[str, Any]:
    """The plant node's parameters: start state, true vehicle, disturbance, pacing.

    ``/clock`` is published only on obstacle and planning ticks (``clock_divider`` = the
    gcd of both periods in steps): every node takes its time from message stamps
    (docs/lockstep.md), the obstacle publisher needs the clock only at its own period and a
    lockstep planner plans at the ticks it sees on ``/clock``, so a per-step ``/clock``
    would cost ~6 deliveries per step (every ``use_sim_time`` node's time source) for
    nothing. ``/disturbance`` goes out
    every ``budget.viewer_divider`` steps; ``/diagnostics`` (the watcher's progress feed)
    at the obstacle period.
    """
    budget = budget or DeliveryBudget()
    from ppc_ros.plant.disturbance import spec_to_parameters

    sc = c.scenario
    p = c.plant_params
    v0, w0 = sc.plant.get('initial_velocity', (0.0, 0.0))
    out: dict[str, Any] = {
        'mode': mode,
        'base': c.options.base,
        'rate': float(rate),
        'control_period': TS_NS * 1e-9,
        'substeps': 4,  # Plant's default max_substep = Ts / 4, as ppc_ros.sim uses
        'initial_x': float(sc.start[0]),
        'initial_y': float(sc.start[1]),
        'initial_theta': float(sc.start[2]),
        'initial_v': float(v0),
        'initial_omega': float(w0),
        'tau_max': p.tau_max,
        'clock_divider': math.gcd(c.options.obstacle_every, c.options.plan_every),
        'disturbance_divider': budget.viewer_divider,
        'lockstep_timeout': LOCKSTEP_WAIT_S,
        # the t_0 state again every 0.1 s until the controller, resumed after the settle
        # time, answers (it may have to match the plant first)
        'startup_republish_period': 0.1,
        'wait_for_command': mode == 'realtime',
    }
    if budget.watch == 'diagnostics':
        out['diagnostics_period'] = c.options.obstacle_every * TS_NS * 1e-9
    for name in ('b', 'r', 'd', 'm', 'm_w', 'J_c', 'J', 'J_m'):
        out[f'vehicle.{name}'] = getattr(p, name)
    out.update({f'velocity_base.{k}': v for k, v in c.velocity_base.to_dict().items()})
    out.update(spec_to_parameters(dict(sc.disturbance)))
    return out


def _obstacle_parameters(c) -> dict[str, Any]:
    """The obstacle node's parameters: the scenario file and the obstacle rate."""
    return {'scenario': str(c.scenario.path), 'rate': c.options.obstacle_rate_hz}


def _controller_parameters(c, mode: str, budget: DeliveryBudget | None = None
                           ) -> dict[str, Any]:
    """The controller node's parameters: watchdogs, publish dividers, ControllerSettings.

    A velocity base's controller (``output: cmd_vel``) takes the pose and twist of ``/odom``
    (what a robot's base provides); the torque controller takes ``/plant_state``.
    """
    from ppc_ros.tracking_supervisor import SupervisorSettings

    budget = budget or DeliveryBudget()
    sup = SupervisorSettings()  # what ppc_ros.sim's TrackingSupervisor uses
    return {
        'mode': mode,
        'hold': True,  # released by ppc-graph once every node matched the plant
        'state_input': 'odom' if c.options.base == 'velocity' else 'plant_state',
        'planner_period': 1.0 / c.options.planner_rate_hz,
        'reference_wait_timeout': LOCKSTEP_WAIT_S,
        **settings_values(sup),
        'cmd_vel_divider': budget.viewer_divider,
        'disturbance_estimate_divider': budget.viewer_divider,
        **settings_values(c.controller_settings),
    }


def node_parameters(c, mode: str, rate: float, bag: Path,
                    budget: DeliveryBudget | None = None,
                    live_port: int | None = None) -> dict[str, dict[str, Any]]:
    """Every node's parameters for this run, from the same Components ``ppc-sim`` builds.

    All algorithm settings are written out in full (not only the scenario's overrides), so
    the nodes run with exactly the in-process loop's values whatever their shipped defaults.
    ``live_port``: also the live view's, serving on that port.
    """
    sc, opts = c.scenario, c.options
    budget = budget or DeliveryBudget()
    period = 1.0 / opts.obstacle_rate_hz
    planner = {
        'mode': mode,
        **settings_values(c.planning_policy),
        'rate': opts.planner_rate_hz,
        'control_period': TS_NS * 1e-9,
        'obstacle_period': period if mode == 'lockstep' else 0.0,
        'obstacle_wait_timeout': LOCKSTEP_WAIT_S,
        # the mission's goal: a respawned planner resumes it without a new /goal_pose (a
        # route mission's goal comes from the latched /global_plan instead)
        'goal': [] if has_mission(sc) else [float(v) for v in sc.goal],
        **settings_values(c.planner_settings),
    }
    recorder = {
        'output': str(bag),
        'scenario': str(sc.name),
        'robot_radius': float(sc.robot_radius),
        'goal_position_tolerance': float(sc.goal_tolerance['position_m']),
        'goal_heading_tolerance': float(sc.goal_tolerance['heading_rad']),
        'planner_a_v_max': float(c.planner_settings.a_v_max),
        'planner_a_omega_max': float(c.planner_settings.a_omega_max),
        'publish_dividers': ','.join(f'{t}:{n}' for t, n in
                                     budget.dividers(opts.base).items()),
        # every graph topic is subscribed at start-up (types known) and every publisher
        # here is reliable and volatile: discovery only watches for others (each pass
        # queries the graph for all 16 topics)
        'discovery_period': 1.0,
    }
    out = {
        'planner': planner,
        'recorder': recorder,
        'obstacles': _obstacle_parameters(c),
        'plant': _plant_parameters(c, mode, rate, budget),
        'controller': _controller_parameters(c, mode, budget),
    }
    if live_port is not None:
        out['live'] = _live_parameters(c, live_port, budget)
    if has_mission(sc):
        out['global_planner'] = _global_planner_parameters(c)
        planner.update({f'route.{k}': v for k, v in _route_settings(c).items()
                        if k in ('lookahead', 'corridor', 'heading_window')})
    if not planner['goal']:
        del planner['goal']  # an empty list is not a typed parameter value
    return out


def _live_parameters(c, port: int, budget: DeliveryBudget) -> dict[str, Any]:
    """The live view of the run: its robot radius, the planner's horizon, the viewer rate.

    Only topics at <= 20 Hz are taken (``per_step_topics`` false): the robot's state and
    torques come from the plant's and controller's /diagnostics, so the live view adds no
    delivery to the loop's per-step topics.
    """
    ps = c.planner_settings
    return {
        'port': int(port),
        'robot_radius': float(c.scenario.robot_radius),
        'prediction_horizon': float(ps.horizon * ps.dt),
        'stage_period': float(ps.dt),
        'divider': budget.viewer_divider,
        'control_period': TS_NS * 1e-9,
        'per_step_topics': False,
    }


def _route_settings(c) -> dict[str, float]:
    """The route settings the in-process mission uses (``ppc_ros.sim._mission``)."""
    from dataclasses import asdict

    from ppc_ros.global_planning.route import RouteSettings

    return asdict(RouteSettings.from_dict(dict(c.scenario.route or {})))


def _global_planner_parameters(c) -> dict[str, Any]:
    """The global planner of a mission: the in-process loop's map, cost layer and route."""
    from dataclasses import asdict

    from ppc_ros.global_planning.costmap import CostLayer

    sc = c.scenario
    layer = asdict(CostLayer.from_dict({'robot_radius': float(sc.robot_radius),
                                        **dict(sc.cost_layer or {})}))
    dest = np.array([np.asarray(d, dtype=float) for d in sc.destinations])
    return {
        'map': str(sc.map),
        'destinations': [float(v) for v in dest[:, :2].reshape(-1)],
        'destination_headings': [float(v) for v in dest[:, 2]],
        'robot_radius': layer['robot_radius'],
        **{f'cost_layer.{k}': layer[k] for k in ('margin', 'wall_weight', 'wall_decay')},
        **{f'route.{k}': v for k, v in _route_settings(c).items()},
        'route_period': 1.0 / c.options.planner_rate_hz,
        'frame_id': 'odom',
    }


def _log(text: str) -> None:
    print(f'ppc-graph: {text}', file=sys.stderr, flush=True)


def wait_ready(
    probe: Probe,
    group: ProcessGroup,
    nodes: Sequence[str],
    expected: Mapping[str, tuple[int, int]],
    timeout_s: float,
) -> None:
    """Wait until ``nodes`` are discovered and the topics have their ``expected`` endpoints.

    Raises:
        GraphError: a child exited, or ``timeout_s`` passed (names what is missing).

    """
    deadline = time.monotonic() + timeout_s
    while True:
        _check_children(group)
        names = probe.node_names()
        missing_nodes = [n for n in nodes if n not in names]
        missing = probe.missing_endpoints(expected) if not missing_nodes else []
        if not missing_nodes and not missing:
            return
        if time.monotonic() > deadline:
            what = (f'nodes not discovered: {", ".join(missing_nodes)}' if missing_nodes
                    else 'endpoints missing: ' + '; '.join(missing))
            raise GraphError(f'graph not ready after {timeout_s:.0f} s: {what}')
        time.sleep(0.1)


def wait_recording(probe: Probe, group: ProcessGroup, topics: Sequence[str],
                   timeout_s: float) -> None:
    """Wait until the recorder reports messages on every one of ``topics``.

    The plant re-publishes its t_0 state until the loop starts, so this holds the loop until
    the bag has the plant's topics (a fixed settle time alone once lost the first 5 s of
    sim: the recorder had matched the plant's publishers only after the loop had started).

    Raises:
        GraphError: a child exited, or ``timeout_s`` passed (names the topics missing).

    """
    deadline = time.monotonic() + timeout_s
    missing = list(topics)
    while True:
        _check_children(group)
        recorded = probe.recorded_topics()
        if recorded is not None:
            missing = [t for t in topics if t not in recorded]
            if not missing:
                return
        if time.monotonic() > deadline:
            raise GraphError(f'recorder has no messages on {", ".join(missing)} after '
                             f'{timeout_s:.0f} s')
        time.sleep(0.1)


def _check_children(group: ProcessGroup) -> None:
    for child in group.exited():
        code = child.popen.returncode
        raise GraphError(
            f'node {child.name} exited early with code {code}; last log lines '
            f'({child.log_path}):\n{child.tail()}'
        )


class Watcher:
    """Decides when the run is over from the latest /odom (same tests as the sim loop)."""

    def __init__(self, c) -> None:
        from ppc_ros.sim import _PARKED_SPEED, _PARKED_YAW_RATE

        sc = c.scenario
        self.obstacles = c.obstacles
        self.radii = [ob.radius + float(sc.robot_radius) for ob in c.obstacles]
        # a mission ends parked at whichever destination its route led to
        self.goals = ([tuple(float(v) for v in d) for d in sc.destinations]
                      if has_mission(sc) else [tuple(float(v) for v in sc.goal)])
        self.tol = (float(sc.goal_tolerance['position_m']),
                    float(sc.goal_tolerance['heading_rad']))
        self.parked = (_PARKED_SPEED, _PARKED_YAW_RATE)
        self.limit_ns = int(round(float(sc.time_limit_s) * 1e9))
        self.stop_at_goal = c.options.stop_at_goal
        self.stop_on_collision = c.options.stop_on_collision

    def parked_at(self, pose, twist) -> tuple[float, float, float] | None:
        """The goal the robot is parked at within tolerance, or None."""
        from ppc_ros.sim import _at_goal_parked

        for goal in self.goals:
            if _at_goal_parked(pose, twist, *goal, *self.tol, *self.parked):
                return goal
        return None

    def verdict(self, t_ns: int, pose, twist) -> StopReason | str:
        """'' while running, else the StopReason."""
        t = t_ns * 1e-9
        if self.stop_on_collision:
            for ob, rr in zip(self.obstacles, self.radii, strict=True):
                x, y = ob.state(t)[:2]
                if (x - pose[0]) ** 2 + (y - pose[1]) ** 2 < rr * rr:
                    return StopReason.COLLISION
        if self.stop_at_goal and self.parked_at(pose, twist) is not None:
            return StopReason.GOAL
        if t_ns >= self.limit_ns:
            return StopReason.TIME_LIMIT
        return ''


def _summary_from_bag(c, bag: Path, wall_time_s: float, stop_t_ns: int | None) -> dict:
    """SPEC §6 summary of the recorded bag, cut at the run's end event like ``ppc-sim``.

    The plant keeps stepping for the moment the watcher needs to notice the end and stop it;
    the series is cut at the first recorded sample where the in-process loop would have
    stopped (goal reached and parked, collision, time limit), so both summaries describe
    the same run.
    """
    from ppc_ros.bags.series import METRIC_TOPICS, load_bag_data
    from ppc_ros.sim import summarise

    sc = c.scenario
    data = load_bag_data(bag, topics=METRIC_TOPICS)
    series = data.run_series(float(sc.robot_radius))
    series = cut_at_end(series, c)
    series.wall_time_s = wall_time_s
    series.scenario = sc.name
    series.bag = str(bag)
    mission = has_mission(sc) and series.t.shape[0] > 0
    if mission:  # judged against the destination the robot ended at (nearest to it)
        from dataclasses import replace

        end = series.pose[-1]
        dest = min(Watcher(c).goals, key=lambda g: math.hypot(g[0] - end[0], g[1] - end[1]))
        sc = replace(sc, goal=np.asarray(dest, dtype=float))
        series.goal = np.asarray(dest, dtype=float)
    if series.goal is None:
        series.goal = np.asarray(sc.goal, dtype=float)
    summary = summarise(sc, series)
    if mission:
        summary['route'] = _route_summary(sc, series)
        summary['collision'] = bool(summary['collision']
                                    or summary['route']['map_clearance_m'] < 0.0)
    return summary


def _route_summary(sc, series) -> dict[str, Any]:
    """Destination reached and the robot disc's clearance to the map's walls over the run."""
    from ppc_ros.global_planning.costmap import disc_clearance
    from ppc_ros.global_planning.grid import load_map

    grid = load_map(sc.map)
    clearance = disc_clearance(grid, series.pose[:, :2], float(sc.robot_radius), reach=10.0)
    index = min(range(len(sc.destinations)), key=lambda i: float(np.hypot(
        *(np.asarray(sc.destinations[i])[:2] - series.goal[:2]))))
    return {'destination': index,
            'destination_pose': [float(v) for v in series.goal],
            'map_clearance_m': float(clearance.min()) if len(clearance) else math.inf}


def cut_at_end(series, c):
    """The RunSeries up to the first sample where the sim loop ends (goal, collision, limit)."""
    from ppc_ros.metrics import RunSeries, clearances

    sc = c.scenario
    t = series.t
    if t.shape[0] == 0:
        return series
    w = Watcher(c)
    end = t.shape[0] - 1
    clr = clearances(series)
    hit = np.zeros(t.shape[0], dtype=bool)
    if clr.size and w.stop_on_collision:
        hit |= np.nan_to_num(clr, nan=np.inf).min(axis=1) < 0.0
    limit = np.flatnonzero(np.rint(t * 1e9) >= w.limit_ns)
    for k in range(t.shape[0]):
        if hit[k] or (w.stop_at_goal
                      and w.parked_at(series.pose[k], series.twist[k]) is not None):
            end = k
            break
    if limit.size:
        end = min(end, int(limit[0]))
    t_end = t[end]
    keep_obs = series.obstacle_t <= t_end + 1e-12
    keep_tq = series.torque_t <= t_end + 1e-12
    keep_solve = series.solve_t <= t_end + 1e-12
    return RunSeries(
        t=t[: end + 1], pose=series.pose[: end + 1], twist=series.twist[: end + 1],
        # the in-process loop stops at t_end before its controller step: nothing is tracked
        ref_pose=np.vstack([series.ref_pose[:end], np.full((1, 3), np.nan)]),
        robot_radius=series.robot_radius,
        goal=series.goal, obstacle_t=series.obstacle_t[keep_obs],
        obstacles=series.obstacles[keep_obs], torque_t=series.torque_t[keep_tq],
        torque=series.torque[keep_tq], solve_t=series.solve_t[keep_solve],
        solve_time_s=series.solve_time_s[keep_solve], tau_max=float(sc.plant.get(
            'params', {}).get('tau_max', series.tau_max)),
        scenario=series.scenario, wall_time_s=series.wall_time_s, bag=series.bag,
    )


def run_graph(
    scenario,
    overrides: Mapping[str, Any] | None = None,
    *,
    mode: str = 'lockstep',
    rate: float = 1.0,
    bag_root: Path | str = 'bags',
    domain_id: int | None = None,
    startup_timeout_s: float = 90.0,
    stall_timeout_s: float = 3 * LOCKSTEP_WAIT_S,
    executor: str = 'events',
    settle_s: float = 1.5,
    budget: DeliveryBudget | None = None,
    respawn: bool | None = None,
    max_respawns: int = 3,
    heartbeat_timeout_s: float | None = None,
    live_port: int | None = None,
    external_lifecycle: bool = False,
) -> tuple[dict, GraphRun]:
    """Run ``scenario`` on the DDS graph; return (summary from the bag, run info).

    ``budget`` chooses the per-step deliveries (default :class:`DeliveryBudget`: viewer
    topics at 20 Hz, the watcher on the plant's /diagnostics). ``respawn`` (default: on in
    real-time mode, off in lockstep, where a new node could not replay the steps it missed)
    starts a dead planner, controller or obstacle node again, at most ``max_respawns`` times
    each; ``heartbeat_timeout_s`` (wall s; default real time max(1, 1/rate) s, lockstep 0 =
    off) reports a node whose ``/diagnostics`` stopped (:mod:`ppc_ros.tools.supervise`).
    ``live_port`` starts the live view (``ppc_ros.nodes.live_node``) on that port, outside the
    loop (a lockstep run's numbers do not change). ``external_lifecycle``: see ``main``.

    Raises:
        ConfigError: bad scenario or override (nothing was started).
        GraphError: the graph did not come up, stalled, or a node died (everything stopped);
            its ``summary`` is the bag's summary up to then when the loop had started.

    """
    import rclpy  # noqa: F401  (before any node starts: a missing ROS install is one line)

    if live_port is not None:
        import foxglove  # noqa: F401  (likewise a missing live extra)

    overrides = dict(overrides or {})
    budget = budget or DeliveryBudget()
    realtime = mode == 'realtime'
    policy = SupervisionPolicy(
        respawn=realtime if respawn is None else bool(respawn), max_respawns=max_respawns,
        stall_timeout_s=(max(1.0, 1.0 / rate) if realtime else 0.0)
        if heartbeat_timeout_s is None else heartbeat_timeout_s)
    if mode == 'realtime':
        overrides.setdefault('sim.deterministic', False)  # a real-time graph keeps its budget
    c = build(scenario, overrides)
    sc = c.scenario
    run_id = _run_id(sc.name)
    bag = Path(bag_root).resolve() / run_id
    bag.parent.mkdir(parents=True, exist_ok=True)
    log_dir = Path(tempfile.mkdtemp(prefix=f'ppc_graph_{run_id}_'))
    try:
        lock = claim_domain_id(domain_id)
    except RuntimeError as exc:
        raise GraphError(str(exc)) from None
    info = GraphRun(run_id=run_id, domain_id=lock.domain_id, bag=bag, log_dir=log_dir)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_LOG_DIR', str(log_dir / 'ros'))
    env = child_env(lock.domain_id, log_dir)
    params_file = log_dir / 'params.yaml'
    params = node_parameters(c, mode, rate, bag, budget, live_port)
    for node in MANAGED.intersection(params):
        params[node]['autostart'] = False
    write_params_file(params_file, params)
    group = ProcessGroup()
    launches: dict[str, Launch] = {}

    def respawn_argv(node: str) -> list[str]:
        # a respawned controller must not wait for the start gate that opened long ago, and a
        # respawned managed node activates itself (with an external manager: the manager's job)
        argv = list(launches[node].argv)
        if node == 'controller':
            argv += ['-p', 'hold:=false']
        if node in MANAGED and not external_lifecycle:
            argv += ['-p', 'autostart:=true']
        return argv

    supervisor = Supervisor(group, launches, policy, _log, before_respawn=respawn_argv)
    shm = ShmTracker(lock.domain_id)
    probe: Probe | None = None
    stopped = False
    error: GraphError | None = None
    loop_started = False
    last_t = -1
    run_wall = 0.0

    def start(node: str) -> None:
        launch = Launch(node_command(node, params_file, uses_sim_time(node, mode), executor),
                        env, log_dir, nice=budget.recorder_nice if node == 'recorder' else 0,
                        cpus=frozenset(budget.cpus(node) or ()) or None)
        launches[node] = launch
        group.start(node, launch.argv, env, log_dir / f'{node}.log', nice=launch.nice,
                    cpus=launch.cpus)

    def stop_all() -> None:
        nonlocal stopped
        if stopped:
            return
        stopped = True
        shm.scan(c.pid for c in group.children if c.alive())
        codes = {}
        by_name = {ch.name: ch for ch in group.children}
        # The plant first (no new steps), then the loop's nodes, the recorder last so it
        # has every message in flight when it closes the bag.
        for names in (('plant',),
                      ('controller', 'planner', 'global_planner', 'obstacles', 'live'),
                      ('recorder',)):
            chosen = [by_name[n] for n in names if n in by_name]
            if chosen:
                if names == ('recorder',):
                    time.sleep(0.3)
                codes.update(group.stop(chosen))
        if probe is not None:
            probe.close()
        info.exit_codes = codes
        info.removed_shm = shm.cleanup()
        info.leftover_shm = shm.leftovers()
        lock.release()

    atexit.register(stop_all)
    old_handlers = _install_signal_handlers()
    wall0 = time.monotonic()
    try:
        _log(f'run {run_id}: ROS_DOMAIN_ID={lock.domain_id}, mode {mode}, logs in {log_dir}')
        # Start-up order (docs/system.md): everything but the plant, unconfigured (autostart
        # false), then configured and activated through their lifecycle services, the controller
        # holding its commands (parameter hold); the goal (acknowledged); the plant, configured
        # and activated the same way, which on activation publishes its t_0
        # state again every startup_republish_period until a command arrives (in real time too:
        # wait_for_command, so no step runs before the controller answers); a settle time for every
        # node to match the plant (the recorder above all: once the loop runs, a busy host delays
        # discovery and the first seconds would go unrecorded); then hold := false and the
        # controller's answer to t_0 starts the loop. The planner has the goal before its first
        # plan, and the controller (running all along, so matched with planner and plant) holds that
        # t_0 plan, exactly as the in-process loop's step 0. (The controller used to be SIGSTOPped
        # instead: after SIGCONT it first had to catch up with the discovery it missed, 0.2-3 s
        # here.)
        nodes = graph_nodes(sc, live=live_port is not None)
        mission = has_mission(sc)
        others = [n for n in nodes if n != 'plant']
        for node in others:
            start(node)
        probe = Probe(lock.domain_id, budget.watch)

        def bring_up(names: Sequence[str]) -> None:
            managed = [n for n in names if n in MANAGED]
            try:
                if external_lifecycle:
                    _log(f'waiting for an external lifecycle manager to activate '
                         f'{", ".join(managed)}')
                    wait_active(probe.node, probe.context, managed, startup_timeout_s,
                                lambda: _check_children(group), _log)
                else:
                    drive(probe.node, probe.context, managed, ('configure', 'activate'),
                          startup_timeout_s, lambda: _check_children(group))
            except LifecycleError as exc:
                child = next(ch for ch in group.children if ch.name == exc.node)
                raise GraphError(f'{exc}; last log lines ({child.log_path}):\n'
                                 f'{child.tail()}') from None

        bring_up(others)
        before_plant, with_plant = topic_expectations(c.options.base)
        wait_ready(probe, group, others,
                   {**before_plant, **(MISSION_BEFORE_PLANT if mission else {})},
                   startup_timeout_s)
        if not mission:  # a mission's goal is the route's (the global planner's first plan)
            probe.send_goal(sc.goal, timeout_s=10.0)
        start('plant')
        bring_up(['plant'])  # publishes its t_0 state on activation
        wait_ready(probe, group, nodes, with_plant, startup_timeout_s)
        if mode == 'realtime' and c.options.base == 'torque':  # a Twist has no stamp
            probe.monitor_deadlines(TS_NS * 1e-9 / rate)
        time.sleep(settle_s)
        wait_recording(probe, group, PLANT_TOPICS + (('/global_plan',) if mission else ()),
                       startup_timeout_s)
        probe.set_parameter('controller', 'hold', False, timeout_s=20.0)
        shm.scan(ch.pid for ch in group.children)
        info.subscribers = probe.subscriber_counts()
        _log(f'graph up after {time.monotonic() - wall0:.1f} s; '
             f'{"route received" if mission else "goal sent"}')
        cpu0 = {ch.name: cpu_seconds(ch.pid) or 0.0 for ch in group.children}
        cpu0['ppc-graph'] = time.process_time()
        run_wall0 = time.monotonic()
        watcher = Watcher(c)
        last_progress = time.monotonic()
        first = None  # (t_ns, wall) of the first state after t_0
        loop_started = True
        supervisor.arm()
        while True:
            supervisor.poll(probe.heartbeats)
            probe.drain_deadlines()
            state = probe.latest_state()
            now = time.monotonic()
            if state is not None:
                t_ns, pose, twist = state
                if t_ns > last_t:
                    last_t, last_progress = t_ns, now
                    if first is None and t_ns > 0:
                        first = (t_ns, now)
                verdict = watcher.verdict(t_ns, pose, twist)
                if verdict:
                    info.reason = verdict
                    break
            if now - last_progress > stall_timeout_s:
                raise GraphError(f'no sim-time progress for {stall_timeout_s:.0f} s '
                                 f'(last sim time {max(last_t, 0) * 1e-9:.2f} s)')
            time.sleep(0.02)
        run_wall = time.monotonic() - run_wall0
        probe.drain_deadlines()
        if mode == 'realtime':
            info.deadlines = probe.deadline_report()
        info.run_wall_s = run_wall
        info.sim_time_s = max(last_t, 0) * 1e-9
        if first is not None and last_t > first[0]:
            info.loop_t0_ns = first[0]
            info.loop_sim_s = (last_t - first[0]) * 1e-9
            info.loop_wall_s = last_progress - first[1]
        info.cpu_s = {ch.name: (cpu_seconds(ch.pid) or 0.0) - cpu0[ch.name]
                      for ch in group.children}
        info.cpu_s['ppc-graph'] = time.process_time() - cpu0['ppc-graph']
        shm.scan(ch.pid for ch in group.children if ch.alive())
    except NodeDiedError as exc:
        error = GraphError(str(exc))
    except GraphError as exc:
        error = exc
    except (KeyboardInterrupt, SystemExit) as exc:  # Ctrl-C; SIGTERM/SIGHUP (handlers)
        error = GraphInterruptedError('interrupted; every node stopped')
        error.exit_code = 130 if isinstance(exc, KeyboardInterrupt) else int(exc.code or 1)
    finally:
        stop_all()
        atexit.unregister(stop_all)
        for sig, handler in old_handlers.items():
            with contextlib.suppress(ValueError, OSError):
                signal.signal(sig, handler)
        info.events = [(round(t - wall0, 3), node, what) for t, node, what in supervisor.events]
        info.respawns = dict(supervisor.respawns)
    if error is None and not (bag / 'metadata.yaml').is_file():
        error = GraphError(f'the recorder left no finished bag at {bag} '
                           f'(log: {log_dir / "recorder.log"})')
    if error is not None:
        error.info = info
        if loop_started:
            error.summary = _partial_summary(c, bag, info, time.monotonic() - wall0, last_t)
        raise error
    summary = _summary_from_bag(c, bag, run_wall, last_t)
    if info.deadlines is not None:
        summary['controller_deadlines'] = info.deadlines
    return summary, info


def _partial_summary(c, bag: Path, info: GraphRun, wall_s: float, last_t: int) -> dict | None:
    """The summary of what a failed run recorded; reindexes a bag its recorder left unfinished.

    None (and a log line saying why) when nothing could be read.
    """
    from ppc_ros.bags.reindex import reindex

    if not (bag / 'metadata.yaml').is_file():
        try:
            info.recovered_bag = reindex(bag).describe()
        except (BagError, OSError) as exc:
            _log(f'no summary: the bag could not be recovered: {exc}')
            return None
        _log(f'the recorder left an unfinished bag; {info.recovered_bag}')
    try:
        return _summary_from_bag(c, bag, wall_s, last_t)
    except (BagError, ConfigError, OSError, ValueError) as exc:
        _log(f'no summary from {bag}: {exc}')
        return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ppc-graph``; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='ppc-graph',
        description='Run a scenario on the whole DDS graph (plant, obstacles, planner, '
        'controller, recorder; each its own process on an isolated localhost-only domain), '
        'record it to bags/<scenario>_<time>/ and print the summary computed from the bag. '
        'Exit code 0 only if the goal was reached without collision.',
    )
    add_common_arguments(parser)
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--lockstep', dest='mode', action='store_const', const='lockstep',
                       help='deterministic: the plant waits for every command (default)')
    group.add_argument('--realtime', dest='mode', action='store_const', const='realtime',
                       help='wall-clock pacing at --rate times real time')
    parser.set_defaults(mode='lockstep')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='real-time factor of --realtime (default 1.0)')
    parser.add_argument('--bag-dir', default='bags', help='where run bags go (default bags/)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='use this ROS_DOMAIN_ID instead of a free one')
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help="executor every node spins: the nodes' EventsExecutor (default) "
                        'or SingleThreadedExecutor (for comparison)')
    parser.add_argument('--viewer-divider', type=int, default=DeliveryBudget.viewer_divider,
                        help='publish /cmd_vel, /disturbance and /disturbance_estimate (viewers '
                        'and the bag only) on every n-th step (default 5 = 20 Hz; 1 = every '
                        'step); /odom, /joint_states and /wheel_torque always every step')
    parser.add_argument('--startup-timeout', type=float, default=90.0,
                        help='seconds to wait for the graph to come up (default 90)')
    parser.add_argument('--respawn', action=argparse.BooleanOptionalAction, default=None,
                        help='start a dead planner, controller or obstacle node again '
                        '(default: on with --realtime, off with --lockstep)')
    parser.add_argument('--max-respawns', type=int, default=3,
                        help='respawns per node before its death ends the run (default 3)')
    parser.add_argument('--heartbeat-timeout', type=float, default=None,
                        help='report a node whose /diagnostics stopped for this many wall '
                        'seconds (default: real time max(1, 1/rate) s; lockstep off)')
    parser.add_argument('--live', action='store_true',
                        help='serve the run to Foxglove over WebSocket (ws://127.0.0.1:PORT; '
                        'layout config/foxglove/ppc.json); needs the live extra')
    parser.add_argument('--port', type=int, default=8765,
                        help='TCP port of --live (default 8765)')
    parser.add_argument('--external-lifecycle', action='store_true',
                        help='start the managed nodes (obstacles, global_planner, planner, '
                        'controller, plant) unconfigured and wait, up to --startup-timeout, '
                        'for another lifecycle manager (e.g. Nav2 lifecycle_manager) to '
                        'activate them; the plant starts once the others are active. Default: '
                        'ppc-graph configures and activates them itself')
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if not (args.rate > 0.0):
        parser.error(f'--rate must be > 0, got {args.rate}')
    if args.max_respawns < 0:
        parser.error(f'--max-respawns must be >= 0, got {args.max_respawns}')
    if not 0 < args.port <= 65535:
        parser.error(f'--port must be in [1, 65535], got {args.port}')
    if args.heartbeat_timeout is not None and not (args.heartbeat_timeout >= 0.0):
        parser.error(f'--heartbeat-timeout must be >= 0 s, got {args.heartbeat_timeout}')
    # Fast DDS writes its own log lines to file descriptor 1; keep stdout for the summary
    # (so ``--json`` output parses) by pointing fd 1 at stderr while DDS runs.
    sys.stdout.flush()
    summary_out = os.fdopen(os.dup(1), 'w')
    os.dup2(2, 1)
    try:
        return _main(args, summary_out)
    finally:
        summary_out.close()


def _main(args: argparse.Namespace, summary_out) -> int:
    try:
        summary, info = run_graph(
            args.scenario, overrides_from_args(args), mode=args.mode, rate=args.rate,
            bag_root=args.bag_dir, domain_id=args.domain_id,
            startup_timeout_s=args.startup_timeout, executor=args.executor,
            budget=DeliveryBudget(viewer_divider=args.viewer_divider),
            respawn=args.respawn, max_respawns=args.max_respawns,
            heartbeat_timeout_s=args.heartbeat_timeout,
            live_port=args.port if args.live else None,
            external_lifecycle=args.external_lifecycle,
        )
    except ConfigError as exc:
        print(f'ppc-graph: error: {exc}', file=sys.stderr)
        return 2
    except GraphError as exc:
        interrupted = isinstance(exc, GraphInterruptedError)
        print(f'ppc-graph: {"" if interrupted else "error: "}{exc}', file=sys.stderr)
        if exc.info is not None:
            _report(exc.summary, exc.info, args.json, summary_out)
        return exc.exit_code if interrupted else EXIT_TIMEOUT
    except KeyboardInterrupt:
        print('ppc-graph: interrupted; every node stopped', file=sys.stderr)
        return 130
    _report(summary, info, args.json, summary_out)
    return summary_exit_code(summary)


def _report(summary: dict | None, info: GraphRun, as_json: bool, out) -> None:
    """Print the summary (when there is one) and the bag path."""
    with contextlib.redirect_stdout(out):
        if summary is not None:
            print_summary(summary, as_json)
        if not as_json:
            bag = info.bag if info.bag.exists() else None
            print(f'\nbag: {bag or "none (nothing was recorded)"}')
            if bag is not None:
                print(f'figures: ppc-bag plot {bag} (PNG files go to {bag / "plots"})')
    if info.leftover_shm:
        _log(f'shared-memory files still in use by others: {", ".join(info.leftover_shm)}')


if __name__ == '__main__':
    raise SystemExit(main())
