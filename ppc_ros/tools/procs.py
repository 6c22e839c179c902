"""Process supervision for ``ppc-graph``: child processes, a free DDS domain, shm clean-up.

* :class:`ProcessGroup` starts each child in its own session (so a terminal's Ctrl-C reaches
  only the supervisor, which then stops the children in order) with ``PR_SET_PDEATHSIG`` =
  SIGTERM (so children die with the supervisor even when it is SIGKILLed), and stops them
  with SIGINT → bounded wait → SIGTERM → bounded wait → SIGKILL.
* :func:`claim_domain_id` picks a ROS_DOMAIN_ID no other ppc-graph run on this host holds
  (an ``flock``-ed lock file per id) and no live DDS participant uses (Fast DDS shared-memory
  port files of that domain in ``/dev/shm``).
* :class:`ShmTracker` remembers the ``/dev/shm`` Fast DDS segments the children map and,
  after they exited, removes those that no live process still uses — never anyone else's.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import random
import signal
import subprocess
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

__all__ = [
    'Child',
    'ProcessGroup',
    'DomainLock',
    'claim_domain_id',
    'ShmTracker',
    'domain_in_use',
    'cpu_seconds',
]

SHM_DIR = Path('/dev/shm')
LOCK_DIR = Path('/tmp/ppc_graph_domains')
# Valid Fast DDS domain ids on Linux with the default port mapping: 0..101 and 215..232.
DOMAIN_IDS = tuple(range(1, 102))
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except OSError:
        pass


@dataclass
class Child:
    """One supervised child process."""

    name: str
    popen: subprocess.Popen
    log_path: Path | None
    log_file: IO | None = field(default=None, repr=False)

    @property
    def pid(self) -> int:
        """Process id (also its process-group id: every child leads its own session)."""
        return self.popen.pid

    def alive(self) -> bool:
        """True while the process has not exited."""
        return self.popen.poll() is None

    def tail(self, lines: int = 20) -> str:
        """Last lines of the child's log (stdout+stderr), for error messages."""
        if self.log_path is None or not self.log_path.is_file():
            return ''
        text = self.log_path.read_text(errors='replace').splitlines()
        return '\n'.join(text[-lines:])


class ProcessGroup:
    """Start children and always stop them: SIGINT, then SIGTERM, then SIGKILL.

    Args:
        sigint_wait_s: how long the children get to exit after SIGINT.
        sigterm_wait_s: how long after SIGTERM before SIGKILL.

    """

    def __init__(self, sigint_wait_s: float = 5.0, sigterm_wait_s: float = 3.0) -> None:
        self.sigint_wait_s = sigint_wait_s
        self.sigterm_wait_s = sigterm_wait_s
        self.children: list[Child] = []

    def start(
        self,
        name: str,
        argv: Sequence[str],
        env: Mapping[str, str],
        log_path: Path | None = None,
        nice: int = 0,
        cpus: Iterable[int] | None = None,
    ) -> Child:
        """Start ``argv`` in its own session with ``env``; output goes to ``log_path``.

        ``nice`` > 0 lowers the child's scheduling priority and ``cpus`` restricts it to
        those CPUs (both set between fork and exec, so every thread it starts inherits them);
        SIGINT is reset to its default there, so :meth:`stop`'s SIGINT reaches the child even
        when this process runs with SIGINT ignored (a background job of a shell script).
        """
        cpu_set = set(cpus) if cpus is not None else None

        def _setup() -> None:  # between fork and exec
            _die_with_parent()
            # stop() starts with SIGINT: a child of a background job would inherit it ignored
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            if nice:
                os.nice(nice)
            if cpu_set:
                os.sched_setaffinity(0, cpu_set)

        log_file = open(log_path, 'wb') if log_path is not None else None  # noqa: SIM115
        out = log_file if log_file is not None else subprocess.DEVNULL
        popen = subprocess.Popen(
            list(argv),
            env=dict(env),
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_setup,  # noqa: PLW1509 - no threads exist at this point
        )
        child = Child(name, popen, log_path, log_file)
        self.children.append(child)
        return child

    def exited(self) -> list[Child]:
        """Children that have already exited."""
        return [c for c in self.children if not c.alive()]

    def stop(self, children: Iterable[Child] | None = None) -> dict[str, int]:
        """Stop ``children`` (all when None); return name → exit code (negative = signal).

        Sends SIGINT to each child's process group and waits up to ``sigint_wait_s`` for all
        of them, then SIGTERM and ``sigterm_wait_s``, then SIGKILL.
        """
        targets = list(self.children if children is None else children)
        for c in targets:  # a paused child cannot act on SIGINT
            if c.alive():
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(c.pid, signal.SIGCONT)
        for sig, wait_s in (
            (signal.SIGINT, self.sigint_wait_s),
            (signal.SIGTERM, self.sigterm_wait_s),
            (signal.SIGKILL, 5.0),
        ):
            live = [c for c in targets if c.alive()]
            if not live:
                break
            for c in live:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(c.pid, sig)
            deadline = time.monotonic() + wait_s
            for c in live:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    c.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
        codes = {}
        for c in targets:
            # Reap stragglers of the child's group (a node's own helpers), then the child.
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(c.pid, signal.SIGKILL)
            codes[c.name] = c.popen.wait()
            if c.log_file is not None:
                c.log_file.close()
                c.log_file = None
        return codes


_PORT_PREFIXES = ('fastrtps_port', 'fastdds_port')


def _port_number(name: str) -> int | None:
    """P of a Fast DDS shm port file name ``fastrtps_port<P>[_el|_sl]`` (None: not one)."""
    for prefix in _PORT_PREFIXES:
        if name.startswith(prefix):
            digits = ''.join(ch for ch in name[len(prefix):].split('_')[0] if ch.isdigit())
            return int(digits) if digits else None
    return None


def mapped_ports() -> tuple[set[int], bool]:
    """Ports P whose ``SHM_DIR`` port segment a process maps, and whether every process was read.

    A participant maps its listening port for its whole life; a port file nobody maps was
    left by a process that died (SIGKILL), and no participant uses it.
    """
    prefix = str(SHM_DIR) + '/'
    ports: set[int] = set()
    complete = True
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open(f'/proc/{pid}/maps', encoding='utf-8', errors='replace') as fh:
                for line in fh:
                    at = line.find(prefix)
                    if at >= 0:
                        port = _port_number(line[at + len(prefix):].split()[0])
                        if port is not None:
                            ports.add(port)
        except FileNotFoundError:
            continue  # the process ended
        except OSError:
            complete = False  # another user's process: its mappings cannot be read
    return ports, complete


def domain_in_use(domain_id: int, mapped: tuple[set[int], bool] | None = None) -> bool:
    """True when a live Fast DDS participant of ``domain_id`` has a shm port in ``SHM_DIR``.

    Fast DDS names its shared-memory ports ``fastrtps_port<P>`` with P in the domain's port
    block ``7400 + 250·id … 7400 + 250·id + 249`` (default RTPS port mapping). A port file
    counts when a process maps it (``mapped``: :func:`mapped_ports`, read when None), or when
    it belongs to another user and not every process could be read; files left by dead
    processes do not, so crashed runs cannot use up the domains.
    """
    lo = 7400 + 250 * domain_id
    try:
        names = os.listdir(SHM_DIR)
    except OSError:
        return False
    ports = [(name, p) for name in names if (p := _port_number(name)) is not None
             and lo <= p < lo + 250]
    if not ports:
        return False
    live, complete = mapped if mapped is not None else mapped_ports()
    uid = os.getuid()
    for name, port in ports:
        if port in live:
            return True
        if not complete:
            with contextlib.suppress(OSError):
                if (SHM_DIR / name).stat().st_uid != uid:
                    return True
    return False


class DomainLock:
    """An exclusive claim on one ROS_DOMAIN_ID among ppc-graph runs on this host."""

    def __init__(self, domain_id: int, handle: IO | None) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def release(self) -> None:
        """Give the id back (closing the file drops the flock)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def claim_domain_id(requested: int | None = None, rng: random.Random | None = None) -> DomainLock:
    """Claim a free ROS_DOMAIN_ID (or exactly ``requested`` when given).

    A candidate is free when no other process holds the lock file
    ``/tmp/ppc_graph_domains/<id>.lock`` and no DDS participant of that domain is running.

    Raises:
        RuntimeError: every id is taken.

    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(OSError):
        os.chmod(LOCK_DIR, 0o1777)
    if requested is not None:
        return DomainLock(int(requested), _try_lock(int(requested)))
    ids = list(DOMAIN_IDS)
    (rng or random.Random()).shuffle(ids)
    mapped = mapped_ports()  # once: reading every process's mappings takes a few ms
    for domain_id in ids:
        if domain_in_use(domain_id, mapped):
            continue
        handle = _try_lock(domain_id)
        if handle is not None:
            if domain_in_use(domain_id):  # a participant appeared between the two checks
                handle.close()
                continue
            return DomainLock(domain_id, handle)
    raise RuntimeError('no free ROS_DOMAIN_ID: every id 1..101 is locked or in use')


def _try_lock(domain_id: int) -> IO | None:
    path = LOCK_DIR / f'{domain_id}.lock'
    handle = open(path, 'a+')  # noqa: SIM115 - kept open while the claim lasts
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    return handle


def _shm_paths_of(pid: int) -> set[str]:
    """Paths under /dev/shm that process ``pid`` maps or holds open."""
    found: set[str] = set()
    prefix = str(SHM_DIR) + '/'
    with contextlib.suppress(OSError):
        with open(f'/proc/{pid}/maps') as fh:
            for line in fh:
                idx = line.find(prefix)
                if idx >= 0:
                    found.add(line[idx:].strip().removesuffix(' (deleted)'))
    with contextlib.suppress(OSError):
        for fd in os.listdir(f'/proc/{pid}/fd'):
            with contextlib.suppress(OSError):
                target = os.readlink(f'/proc/{pid}/fd/{fd}')
                if target.startswith(prefix):
                    found.add(target.removesuffix(' (deleted)'))
    return found


def _shm_in_use() -> set[str]:
    used: set[str] = set()
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            used |= _shm_paths_of(int(entry))
    return used


def _is_fastdds(name: str) -> bool:
    return name.startswith(('fastrtps_', 'sem.fastrtps_', 'fastdds_', 'sem.fastdds_'))


class ShmTracker:
    """The Fast DDS shared-memory files our children use, removed once nobody uses them."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.paths: set[str] = set()

    def scan(self, pids: Iterable[int]) -> None:
        """Remember the Fast DDS files under /dev/shm that ``pids`` map or hold open."""
        for pid in pids:
            for path in _shm_paths_of(pid):
                if _is_fastdds(os.path.basename(path)):
                    self.paths.add(path)

    def _candidates(self) -> set[str]:
        # Segments (``fastrtps_<hex>`` + ``_el`` lock + ``sem.…_mutex``) our children mapped,
        # and the port files of our domain's port block; shared port files of other blocks
        # (e.g. the localhost-discovery port) are left alone.
        out: set[str] = set()
        for path in self.paths:
            base = os.path.basename(path)
            stem = base.removeprefix('sem.').removesuffix('_mutex').removesuffix('_el')
            if 'port' in stem:
                continue
            for name in (stem, stem + '_el', f'sem.{stem}_mutex'):
                out.add(str(SHM_DIR / name))
        lo = 7400 + 250 * self.domain_id
        with contextlib.suppress(OSError):
            for name in os.listdir(SHM_DIR):
                if not _is_fastdds(name) or 'port' not in name:
                    continue
                digits = ''.join(ch for ch in name.split('port', 1)[1] if ch.isdigit())
                if digits and lo <= int(digits) < lo + 250:
                    out.add(str(SHM_DIR / name))
        return out

    def cleanup(self) -> list[str]:
        """Remove our leftover files that no live process uses; return what was removed."""
        used = _shm_in_use()
        removed = []
        for path in sorted(self._candidates()):
            if path in used or not os.path.exists(path):
                continue
            with contextlib.suppress(OSError):
                os.unlink(path)
                removed.append(path)
        return removed

    def leftovers(self) -> list[str]:
        """Our files still present (after :meth:`cleanup`, only ones in use by others)."""
        return sorted(p for p in self._candidates() if os.path.exists(p))


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time (s) a live process has used so far; None if it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as fh:
            fields_ = fh.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    ticks = os.sysconf('SC_CLK_TCK')
    return (int(fields_[11]) + int(fields_[12])) / ticks
