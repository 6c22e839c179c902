"""Supervision of ``ppc-graph``'s children: respawn a node that died, report one that stalls.

A child that exits is started again with the same command (its log goes to
``<node>.<n>.log``) while ``respawn`` is on, the node is respawnable and its respawn count is
below ``max_respawns``; otherwise the run ends with :class:`NodeDiedError`. The plant (the
simulated robot and the graph's clock) and the recorder (the run's bag) are never respawned:
a new plant would put the robot back at the start, a new recorder would start a second bag.
The live view (``--live``) is respawned even with ``respawn`` off: the loop never waits for it.

A child is *stalled* when its process is stopped (state ``T``, e.g. SIGSTOP) or, in real-time
mode, when its ``/diagnostics`` heartbeat is older than ``stall_timeout_s`` (wall time).
Each stall and each recovery is reported once.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ppc_ros.errors import PpcError
from ppc_ros.settings import check, setting
from ppc_ros.tools.procs import Child, ProcessGroup

__all__ = ['NodeDiedError', 'Launch', 'SupervisionPolicy', 'Supervisor', 'process_state']

RESPAWNABLE = frozenset({'planner', 'controller', 'obstacles', 'global_planner', 'live'})
# The live view replays nothing and the loop does not wait for it: respawned even when
# respawn is off (lockstep), so a viewer's crash never ends a run.
ALWAYS_RESPAWNED = frozenset({'live'})


class NodeDiedError(PpcError):
    """A child exited and is not (or no more) respawned."""


@dataclass(frozen=True)
class Launch:
    """How a child was started: command, environment, log directory, niceness, CPUs."""

    argv: Sequence[str]
    env: Mapping[str, str]
    log_dir: Path
    nice: int = 0
    cpus: frozenset[int] | None = None


@dataclass(frozen=True)
class SupervisionPolicy:
    """What the supervisor does (``ppc-graph --respawn, --max-respawns, --heartbeat-timeout``).

    Attributes:
        heartbeat_nodes: nodes whose ``/diagnostics`` heartbeat is watched (no flag).

    """

    respawn: bool = setting(False, 'start a dead respawnable node (planner, controller, '
                            'obstacles, global_planner) again')
    max_respawns: int = setting(3, 'respawns per node before a death ends the run', low=0)
    stall_timeout_s: float = setting(0.0, 'a heartbeat older than this (wall time) is a stall '
                                     '(0 = heartbeats off)', unit='s', low=0.0, finite=False)
    heartbeat_nodes: frozenset[str] = frozenset({'planner', 'controller', 'plant'})

    def __post_init__(self) -> None:
        check(self)


def process_state(pid: int) -> str:
    """The one-letter state of ``pid`` from ``/proc/<pid>/stat`` ('' when unknown)."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return ''
    # "pid (comm) S ...": comm may hold spaces and parentheses; the state follows the last ')'
    rest = text[text.rfind(')') + 1:].split()
    return rest[0] if rest else ''


@dataclass
class Supervisor:
    """Watches a :class:`ProcessGroup`; call :meth:`poll` from the run loop.

    Args:
        group: the run's children.
        launches: node name → how it was started (needed to respawn it).
        policy: respawn and stall rules.
        log: where events are reported (one line each).
        before_respawn: called with the node name just before a respawn (e.g. to change
            its command); returns the argv to use, or None to keep the launch's.

    """

    group: ProcessGroup
    launches: dict[str, Launch]
    policy: SupervisionPolicy
    log: Callable[[str], None]
    before_respawn: Callable[[str], Sequence[str] | None] | None = None
    respawns: dict[str, int] = field(default_factory=dict)
    stalled: dict[str, str] = field(default_factory=dict)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    _started: float = field(default_factory=time.monotonic)

    def arm(self) -> None:
        """Start the heartbeat clock now: a node silent since this moment counts as stalled."""
        self._started = time.monotonic()

    def _event(self, node: str, what: str) -> None:
        self.events.append((time.monotonic(), node, what))
        self.log(f'node {node} {what}')

    def poll(self, heartbeats: Mapping[str, float] | None = None) -> None:
        """Respawn or report dead children, report stalls and recoveries.

        Args:
            heartbeats: node name → wall time (``time.monotonic``) of its newest
                ``/diagnostics``.

        Raises:
            NodeDiedError: a child exited and may not be respawned.

        """
        for child in self.group.exited():
            self._on_exit(child)
        now = time.monotonic()
        for child in self.group.children:
            reason = ''
            if process_state(child.pid) == 'T':
                reason = 'stopped (process state T)'
            elif (self.policy.stall_timeout_s > 0.0 and heartbeats is not None
                  and child.name in self.policy.heartbeat_nodes):
                last = heartbeats.get(child.name, self._started)
                if now - last > self.policy.stall_timeout_s:
                    reason = f'no /diagnostics for {now - last:.1f} s'
            if reason and child.name not in self.stalled:
                self.stalled[child.name] = reason
                self._event(child.name, f'stalled: {reason}')
            elif not reason and child.name in self.stalled:
                del self.stalled[child.name]
                self._event(child.name, 'resumed')

    def _on_exit(self, child: Child) -> None:
        code = child.popen.returncode
        count = self.respawns.get(child.name, 0)
        launch = self.launches.get(child.name)
        respawn = self.policy.respawn or child.name in ALWAYS_RESPAWNED
        if (not respawn or child.name not in RESPAWNABLE or launch is None
                or count >= self.policy.max_respawns):
            why = ('respawn is off' if not respawn
                   else 'not respawnable' if child.name not in RESPAWNABLE
                   else f'respawn limit {self.policy.max_respawns} reached')
            raise NodeDiedError(f'node {child.name} exited with code {code} ({why}); last log '
                           f'lines ({child.log_path}):\n{child.tail()}')
        self.group.children.remove(child)
        if child.log_file is not None:
            child.log_file.close()
            child.log_file = None
        self.stalled.pop(child.name, None)
        argv = self.before_respawn(child.name) if self.before_respawn is not None else None
        self.respawns[child.name] = count + 1
        self.group.start(child.name, list(argv or launch.argv), launch.env,
                         launch.log_dir / f'{child.name}.{count + 1}.log', nice=launch.nice,
                         cpus=launch.cpus)
        self._event(child.name, f'exited with code {code}; respawned '
                                f'({count + 1} of {self.policy.max_respawns})')
