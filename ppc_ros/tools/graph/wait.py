"""Start-up waits of a graph run: nodes discovered, endpoints matched, topics recorded.

Each wait polls on wall time with a bound and fails at once when a child exited.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

from ppc_ros.tools.graph.probe import Probe
from ppc_ros.tools.graph.result import GraphError
from ppc_ros.tools.procs import ProcessGroup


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
        check_children(group)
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
        check_children(group)
        recorded = probe.recorded_topics()
        if recorded is not None:
            missing = [t for t in topics if t not in recorded]
            if not missing:
                return
        if time.monotonic() > deadline:
            raise GraphError(f'recorder has no messages on {", ".join(missing)} after '
                             f'{timeout_s:.0f} s')
        time.sleep(0.1)


def check_children(group: ProcessGroup) -> None:
    """Raise GraphError naming the first child that exited, with its last log lines."""
    for child in group.exited():
        code = child.popen.returncode
        raise GraphError(
            f'node {child.name} exited early with code {code}; last log lines '
            f'({child.log_path}):\n{child.tail()}'
        )
