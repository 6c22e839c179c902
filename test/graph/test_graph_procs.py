"""Process supervision of ppc-graph (no DDS).

Stop escalation, death with the parent, domain claims and shared-memory clean-up.
"""

import mmap
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from ppc_ros.tools import procs
from ppc_ros.tools.procs import ProcessGroup, ShmTracker, claim_domain_id, domain_in_use

PY = sys.executable


def _script(body: str) -> list[str]:
    return [PY, '-c', textwrap.dedent(body)]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie counts as gone
    with open(f'/proc/{pid}/stat') as fh:
        return fh.read().split(')')[-1].split()[0] != 'Z'


def test_stop_escalates_sigint_sigterm_sigkill(tmp_path):
    # waits long enough for a loaded machine: a polite child must die of SIGINT in time
    group = ProcessGroup(sigint_wait_s=3.0, sigterm_wait_s=3.0)
    polite = group.start('polite', _script('''
        import time
        print('ready', flush=True)
        time.sleep(60)'''), os.environ, tmp_path / 'a.log')
    stubborn = group.start('stubborn', _script('''
        import signal, time
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print('ready', flush=True)
        time.sleep(60)'''), os.environ, tmp_path / 'b.log')
    deaf = group.start('deaf', _script('''
        import signal, time
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print('ready', flush=True)
        time.sleep(60)'''), os.environ, tmp_path / 'c.log')
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not all(
            'ready' in (tmp_path / f).read_text() for f in ('a.log', 'b.log', 'c.log')):
        time.sleep(0.05)
    t0 = time.monotonic()
    codes = group.stop()
    assert time.monotonic() - t0 < 20.0
    assert codes['polite'] == -signal.SIGINT  # uncaught KeyboardInterrupt re-raises SIGINT
    assert codes['stubborn'] == -signal.SIGTERM
    assert codes['deaf'] == -signal.SIGKILL
    for child in (polite, stubborn, deaf):
        assert not _alive(child.pid)


def test_children_die_with_a_killed_supervisor(tmp_path):
    # A supervisor that starts a child through ProcessGroup and is then SIGKILLed: the child
    # gets SIGTERM from PR_SET_PDEATHSIG and exits.
    pid_file = tmp_path / 'child.pid'
    sup = subprocess.Popen(_script(f'''
        import os, sys, time
        from ppc_ros.tools.procs import ProcessGroup
        g = ProcessGroup()
        c = g.start('sleeper', [sys.executable, '-c', 'import time; time.sleep(60)'],
                    os.environ)
        open({str(pid_file)!r}, 'w').write(str(c.pid))
        time.sleep(60)'''))
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not pid_file.exists():
        time.sleep(0.05)
    time.sleep(0.2)
    child = int(pid_file.read_text())
    assert _alive(child)
    sup.kill()
    sup.wait(timeout=10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _alive(child):
        time.sleep(0.05)
    assert not _alive(child)


def test_domain_claims_are_exclusive(tmp_path, monkeypatch):
    monkeypatch.setattr(procs, 'LOCK_DIR', tmp_path)
    monkeypatch.setattr(procs, 'SHM_DIR', tmp_path / 'shm')
    (tmp_path / 'shm').mkdir()
    monkeypatch.setattr(procs, 'DOMAIN_IDS', (5, 6, 7))
    # domain 7 has a live participant's port file (7400 + 250*7 + 11): this process maps it;
    # domain 6 only a dead one's (nobody maps it), which must not use the domain up
    live = tmp_path / 'shm' / 'fastrtps_port9161'
    live.write_bytes(b'\0' * 4096)
    (tmp_path / 'shm' / 'fastrtps_port8911').write_bytes(b'\0' * 4096)
    (tmp_path / 'shm' / 'fastrtps_port8911_el').write_bytes(b'')
    fh = open(live, 'r+b')
    segment = mmap.mmap(fh.fileno(), 4096)
    assert 9161 in procs.mapped_ports()[0] and 8911 not in procs.mapped_ports()[0]
    assert domain_in_use(7) and not domain_in_use(6)
    a = claim_domain_id()
    b = claim_domain_id()
    assert {a.domain_id, b.domain_id} == {5, 6}
    with pytest.raises(RuntimeError, match='no free ROS_DOMAIN_ID'):
        claim_domain_id()
    a.release()
    c = claim_domain_id()
    assert c.domain_id == a.domain_id
    b.release()
    c.release()
    segment.close()
    fh.close()
    assert not domain_in_use(7)  # its participant is gone


def test_shm_cleanup_removes_only_unused_files_of_our_children(tmp_path, monkeypatch):
    shm = tmp_path / 'shm'
    shm.mkdir()
    monkeypatch.setattr(procs, 'SHM_DIR', shm)
    ours = shm / 'fastrtps_0123abcd'
    ours_lock = shm / 'fastrtps_0123abcd_el'
    ours_sem = shm / 'sem.fastrtps_0123abcd_mutex'
    busy = shm / 'fastrtps_feedbeef'
    port_ours = shm / 'fastrtps_port8661'  # domain 5: 7400 + 1250 + 11
    port_other = shm / 'fastrtps_port7000'
    theirs = shm / 'fastrtps_99999999'
    for p in (ours, ours_lock, ours_sem, busy, port_ours, port_other, theirs):
        p.write_bytes(b'\0' * 4096)
    tracker = ShmTracker(domain_id=5)
    tracker.paths = {str(ours), str(busy), str(port_other)}
    with open(busy, 'r+b') as fh, mmap.mmap(fh.fileno(), 4096) as _mapped:
        removed = tracker.cleanup()
        assert sorted(removed) == sorted(map(str, (ours, ours_lock, ours_sem, port_ours)))
        assert busy.exists() and port_other.exists() and theirs.exists()
        assert tracker.leftovers() == [str(busy)]
