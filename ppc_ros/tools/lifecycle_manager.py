"""``ppc-graph`` as the lifecycle manager of its managed nodes (docs/system.md, "Start-up").

:func:`drive` sends each transition to every named node at once and waits for all answers
(the nodes configure in parallel: the planner's numba warm-up does not serialise the start);
:func:`wait_active` only watches, for ``--external-lifecycle``, until another manager made
every named node active. Both are bounded and call ``check`` on every poll (ppc-graph raises
there when a child died). rclpy is imported when called, so this module loads without ROS.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from ppc_ros.errors import PpcError

POLL_S = 0.05  # s: spin / poll step of the waits


class LifecycleError(PpcError):
    """A managed node refused a transition or did not answer in time.

    ``node`` names it (the reason is in its log: configure logs why it failed).
    """

    def __init__(self, message: str, node: str) -> None:
        super().__init__(message)
        self.node = node


def _executor(node, context):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    return ex


def _wait_services(clients, names: Sequence[str], deadline: float, timeout_s: float,
                   check: Callable[[], None]) -> None:
    while True:
        check()
        missing = [n for n in names if not clients.ready(n)]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise LifecycleError(f'node {missing[0]}: no lifecycle services '
                                 f'(/{missing[0]}/change_state) after {timeout_s:.0f} s',
                                 missing[0])
        time.sleep(POLL_S)


def drive(node, context, names: Sequence[str], transitions: Sequence[str], timeout_s: float,
          check: Callable[[], None] = lambda: None) -> None:
    """Take every node in ``names`` through ``transitions`` (e.g. configure, activate).

    Args:
        node: an rclpy node of the caller, not spun elsewhere meanwhile.
        context: its context.
        names: node names (``/<name>/change_state``).
        transitions: labels of ``ppc_ros.nodes.lifecycle_client.TRANSITIONS``, in order;
            each goes to every node at once and all answers are awaited before the next.
        timeout_s: bound of the whole call (wall s).
        check: called on every poll; may raise to abort.

    Raises:
        LifecycleError: a node refused a transition, or no answer within ``timeout_s``.

    """
    from ppc_ros.nodes.lifecycle_client import LifecycleClients

    clients = LifecycleClients(node)
    deadline = time.monotonic() + timeout_s
    ex = _executor(node, context)
    try:
        _wait_services(clients, names, deadline, timeout_s, check)
        for transition in transitions:
            futures = {n: clients.change_state(n, transition) for n in names}
            while not all(f.done() for f in futures.values()):
                check()
                if time.monotonic() > deadline:
                    late = next(n for n, f in futures.items() if not f.done())
                    raise LifecycleError(f'node {late}: no answer to {transition} within '
                                         f'{timeout_s:.0f} s', late)
                ex.spin_once(timeout_sec=POLL_S)
            for name, future in futures.items():
                if not future.result().success:
                    raise LifecycleError(f'node {name}: {transition} failed', name)
    finally:
        ex.remove_node(node)
        ex.shutdown()
        clients.destroy()


def wait_active(node, context, names: Sequence[str], timeout_s: float,
                check: Callable[[], None] = lambda: None,
                log: Callable[[str], None] = lambda _text: None) -> None:
    """Wait until every node in ``names`` reports ``active`` (GetState), polled.

    ``log`` hears each state change once. Raises :class:`LifecycleError` naming the first
    node not active after ``timeout_s`` and its state.
    """
    from ppc_ros.nodes.lifecycle_client import ACTIVE, LifecycleClients

    clients = LifecycleClients(node)
    deadline = time.monotonic() + timeout_s
    states: dict[str, str] = dict.fromkeys(names, 'not started')
    pending: dict[str, object] = {}
    ex = _executor(node, context)
    try:
        while any(s != ACTIVE for s in states.values()):
            check()
            for name in names:
                if states[name] == ACTIVE:
                    continue
                future = pending.get(name)
                if future is not None and future.done():
                    label = future.result().current_state.label
                    if label != states[name]:
                        log(f'node {name}: {label}')
                    states[name] = label
                    del pending[name]
                elif future is None and clients.ready(name):
                    pending[name] = clients.get_state(name)
            if time.monotonic() > deadline:
                name = next(n for n, s in states.items() if s != ACTIVE)
                raise LifecycleError(f'node {name} is {states[name]}, not active, after '
                                     f'{timeout_s:.0f} s (--external-lifecycle: the external '
                                     'manager must configure and activate it)', name)
            ex.spin_once(timeout_sec=POLL_S)
            time.sleep(POLL_S)  # one GetState per node per poll, not a request loop
    finally:
        ex.remove_node(node)
        ex.shutdown()
        clients.destroy()
