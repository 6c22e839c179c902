"""How a graph run went: :class:`GraphRun` (its files and numbers), :class:`GraphError`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ppc_ros.errors import PpcError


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
