"""``run_graph``: start the graph, bring it up in order, watch the run, stop it, summarise.

The start-up order and the lockstep hand-shake: docs/system.md ("Code notes") and the
comment in :func:`run_graph`.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import tempfile
import time
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from ppc_ros.errors import BagError, ConfigError
from ppc_ros.sim import TS_NS, build
from ppc_ros.tools.graph.budget import DeliveryBudget
from ppc_ros.tools.graph.launch import child_env, node_command, uses_sim_time, write_params_file
from ppc_ros.tools.graph.layout import (
    MANAGED,
    MISSION_BEFORE_PLANT,
    PLANT_TOPICS,
    graph_nodes,
    has_mission,
    topic_expectations,
)
from ppc_ros.tools.graph.log import log
from ppc_ros.tools.graph.params import LOCKSTEP_WAIT_S, node_parameters
from ppc_ros.tools.graph.probe import Probe
from ppc_ros.tools.graph.result import GraphError, GraphInterruptedError, GraphRun
from ppc_ros.tools.graph.summary import summary_from_bag
from ppc_ros.tools.graph.wait import check_children, wait_ready, wait_recording
from ppc_ros.tools.graph.watcher import Watcher
from ppc_ros.tools.lifecycle_manager import LifecycleError, drive, wait_active
from ppc_ros.tools.procs import ProcessGroup, ShmTracker, claim_domain_id, cpu_seconds
from ppc_ros.tools.supervise import Launch, NodeDiedError, SupervisionPolicy, Supervisor

__all__ = ['run_graph']


def _run_id(scenario_name: str) -> str:
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S')
    return f'{scenario_name}_{stamp}_{os.getpid()}'


def _install_signal_handlers() -> dict:
    """SIGTERM/SIGHUP raise SystemExit in the main thread so every ``finally`` runs."""

    def _raise(signum, _frame):
        raise SystemExit(128 + signum)

    old = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        with contextlib.suppress(ValueError, OSError):
            old[sig] = signal.signal(sig, _raise)
    return old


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
    budget: DeliveryBudget | None = None,
    respawn: bool | None = None,
    max_respawns: int = SupervisionPolicy.max_respawns,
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

    supervisor = Supervisor(group, launches, policy, log, before_respawn=respawn_argv)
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
        log(f'run {run_id}: ROS_DOMAIN_ID={lock.domain_id}, mode {mode}, logs in {log_dir}')
        # Start-up order (docs/system.md): every node started at once, unconfigured (autostart
        # false; with an external lifecycle manager the plant only after the goal, so the manager
        # cannot activate it first); all but the plant configured and activated through their
        # lifecycle services, the controller holding its commands (parameter hold); the goal
        # (acknowledged); the plant configured and activated the same way, which on activation
        # publishes its t_0 state again every startup_republish_period until a command arrives
        # (in real time too: wait_for_command, so no step runs before the controller answers);
        # the recorder's report of the plant's topics (once the loop runs, a busy host delays
        # discovery and the first seconds would go unrecorded); then hold := false and the
        # controller's answer to t_0 starts the loop. The planner has the goal before its first
        # plan, and the controller (running all along) holds that t_0 plan, exactly as the
        # in-process loop's step 0.
        nodes = graph_nodes(sc, live=live_port is not None)
        mission = has_mission(sc)
        others = [n for n in nodes if n != 'plant']
        for node in others if external_lifecycle else nodes:
            start(node)
        probe = Probe(lock.domain_id, budget.watch)

        def bring_up(names: Sequence[str]) -> None:
            managed = [n for n in names if n in MANAGED]
            try:
                if external_lifecycle:
                    log(f'waiting for an external lifecycle manager to activate '
                         f'{", ".join(managed)}')
                    wait_active(probe.node, probe.context, managed, startup_timeout_s,
                                lambda: check_children(group), log)
                else:
                    drive(probe.node, probe.context, managed, ('configure', 'activate'),
                          startup_timeout_s, lambda: check_children(group))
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
        if external_lifecycle:
            start('plant')
        bring_up(['plant'])  # publishes its t_0 state on activation
        wait_ready(probe, group, nodes, with_plant, startup_timeout_s)
        if mode == 'realtime' and c.options.base == 'torque':  # a Twist has no stamp
            probe.monitor_deadlines(TS_NS * 1e-9 / rate)
        recorded = PLANT_TOPICS + (('/disturbance',) if c.options.base == 'torque' else ())
        wait_recording(probe, group, recorded + (('/global_plan',) if mission else ()),
                       startup_timeout_s)
        probe.set_parameter('controller', 'hold', False, timeout_s=20.0)
        shm.scan(ch.pid for ch in group.children)
        info.subscribers = probe.subscriber_counts()
        log(f'graph up after {time.monotonic() - wall0:.1f} s; '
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
    summary = summary_from_bag(c, bag, run_wall, last_t)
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
            log(f'no summary: the bag could not be recovered: {exc}')
            return None
        log(f'the recorder left an unfinished bag; {info.recovered_bag}')
    try:
        return summary_from_bag(c, bag, wall_s, last_t)
    except (BagError, ConfigError, OSError, ValueError) as exc:
        log(f'no summary from {bag}: {exc}')
        return None
