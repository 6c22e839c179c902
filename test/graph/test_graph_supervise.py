"""ppc-graph's supervisor (no DDS): respawn with a cap, stop detection, heartbeat stalls.

Children are plain Python processes; every wait is bounded.
"""

import os
import signal
import sys
import textwrap
import time

import pytest

from ppc_ros.tools.procs import ProcessGroup
from ppc_ros.tools.supervise import (
    Launch,
    NodeDiedError,
    SupervisionPolicy,
    Supervisor,
    process_state,
)

PY = sys.executable


def _argv(body: str) -> list[str]:
    return [PY, '-c', textwrap.dedent(body)]


def _wait(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
        time.sleep(0.02)


def _group_with(tmp_path, name: str, argv: list[str]):
    group = ProcessGroup(sigint_wait_s=1.0, sigterm_wait_s=1.0)
    launch = Launch(argv, dict(os.environ), tmp_path)
    group.start(name, argv, launch.env, tmp_path / f'{name}.log')
    return group, {name: launch}


def test_a_dead_planner_is_respawned_up_to_the_cap(tmp_path):
    # each run of the child exits at once with code 7
    group, launches = _group_with(tmp_path, 'planner', _argv('import sys; sys.exit(7)'))
    lines = []
    sup = Supervisor(group, launches, SupervisionPolicy(respawn=True, max_respawns=2),
                     lines.append)
    try:
        with pytest.raises(NodeDiedError, match=r'planner exited with code 7 .*limit 2'):
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline:
                sup.poll()
                time.sleep(0.02)
        assert sup.respawns == {'planner': 2}
        assert sum('respawned' in line for line in lines) == 2
        # each respawn logs to a file of its own; the first run's log is kept
        assert (tmp_path / 'planner.1.log').exists() and (tmp_path / 'planner.2.log').exists()
    finally:
        group.stop()


@pytest.mark.parametrize('name, policy, why', [
    ('plant', SupervisionPolicy(respawn=True), 'not respawnable'),
    ('recorder', SupervisionPolicy(respawn=True), 'not respawnable'),
    ('planner', SupervisionPolicy(respawn=False), 'respawn is off'),
])
def test_deaths_that_end_the_run(tmp_path, name, policy, why):
    group, launches = _group_with(tmp_path, name, _argv('import sys; sys.exit(3)'))
    sup = Supervisor(group, launches, policy, lambda _line: None)
    try:
        _wait(lambda: group.exited(), 20.0, 'the child to exit')
        with pytest.raises(NodeDiedError, match=why):
            sup.poll()
        assert sup.respawns == {}
    finally:
        group.stop()


def test_a_stopped_child_is_reported_once_and_its_recovery_too(tmp_path):
    group, launches = _group_with(tmp_path, 'controller', _argv('import time; time.sleep(60)'))
    lines = []
    sup = Supervisor(group, launches, SupervisionPolicy(), lines.append)
    child = group.children[0]
    try:
        sup.poll()
        assert sup.stalled == {}
        os.kill(child.pid, signal.SIGSTOP)
        _wait(lambda: process_state(child.pid) == 'T', 10.0, 'the stop')
        sup.poll()
        sup.poll()
        assert 'controller' in sup.stalled
        assert [line for line in lines if 'stalled' in line] == [
            'node controller stalled: stopped (process state T)']
        os.kill(child.pid, signal.SIGCONT)
        _wait(lambda: process_state(child.pid) != 'T', 10.0, 'the continue')
        sup.poll()
        assert sup.stalled == {} and lines[-1] == 'node controller resumed'
    finally:
        group.stop()


def test_a_silent_heartbeat_is_a_stall(tmp_path):
    group, launches = _group_with(tmp_path, 'planner', _argv('import time; time.sleep(60)'))
    lines = []
    sup = Supervisor(group, launches, SupervisionPolicy(stall_timeout_s=0.2), lines.append)
    try:
        sup.poll({'planner': time.monotonic()})
        assert sup.stalled == {}
        sup.poll({'planner': time.monotonic() - 1.0})
        assert sup.stalled['planner'].startswith('no /diagnostics for')
        sup.poll({'planner': time.monotonic()})
        assert sup.stalled == {} and lines[-1] == 'node planner resumed'
    finally:
        group.stop()


def test_policy_validation():
    with pytest.raises(ValueError, match='max_respawns'):
        SupervisionPolicy(max_respawns=-1)
    with pytest.raises(ValueError, match='max_respawns'):
        SupervisionPolicy(max_respawns=True)
    with pytest.raises(ValueError, match='stall_timeout_s'):
        SupervisionPolicy(stall_timeout_s=float('nan'))


def test_process_state_of_a_missing_pid_is_empty():
    assert process_state(2 ** 22 + 12345) == ''
    assert process_state(os.getpid()) in ('R', 'S')
