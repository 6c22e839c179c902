"""The one bag-reading module: ``(topic, message, t_ns)`` over a rosbag2 directory or ``.mcap``.

Built on rosbags with the ROS 2 Jazzy typestore (no ROS import); every other bag tool reads
through :func:`read_messages` / :func:`open_bag`. Messages are rosbags dataclasses with the
ROS field names (``msg.header.stamp.sec``, ``msg.pose.pose.position.x``; numeric arrays are
NumPy arrays). ``t_ns`` is the log time (when the recorder received the message, ns).

Bad input raises :class:`ppc_ros.errors.BagError` with a one-line message naming the file and
the problem; for an MCAP that is truncated or corrupt the message ends with the repair
command, ``ppc-bag reindex <path>``. Topics whose type the Jazzy typestore does not know
are skipped with one warning each (their definition is never guessed).
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9

from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError


class UnknownTypeWarning(UserWarning):
    """A topic's message type is not in the Jazzy typestore; its messages are skipped."""


@dataclass(frozen=True)
class TopicMeta:
    """One recorded topic.

    Attributes:
        name: topic name.
        msgtype: ``pkg/msg/Name``.
        count: recorded messages.
        qos: offered QoS profiles (rosbag2 v9 dicts).
        type_hash: ``RIHS01_...`` or '' when the storage file does not carry it.
        serialization_format: ``cdr``.
        known: the Jazzy typestore can deserialize it.

    """

    name: str
    msgtype: str
    count: int
    qos: list[dict] = field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'
    known: bool = True


@dataclass(frozen=True)
class BagSummary:
    """What ``ros2 bag info`` shows, from the bag's metadata (no message is read).

    Attributes:
        path: bag directory or ``.mcap`` file.
        files: storage files.
        storage: storage identifier (``mcap``).
        size_bytes: total size of the storage files (B).
        start_ns, end_ns: first and last log time (ns); ``end_ns`` is the last message's.
        message_count: all messages.
        topics: per-topic metadata, sorted by name.
        custom_data: ``metadata.yaml`` custom_data (strings).

    """

    path: Path
    files: list[Path]
    storage: str
    size_bytes: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict[str, TopicMeta]
    custom_data: dict[str, str]

    @property
    def duration_ns(self) -> int:
        """end − start (ns)."""
        return max(0, self.end_ns - self.start_ns)


def _check_path(path: Path) -> None:
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir():
        if not (path / 'metadata.yaml').exists():
            mcaps = sorted(path.glob('*.mcap'))
            if mcaps:
                raise BagError(
                    f'{path}: missing metadata.yaml (recorder killed?); '
                    f'run `ppc-bag reindex {path}`'
                )
            raise BagError(f'{path}: not a bag (no metadata.yaml and no .mcap file)')
    elif path.suffix != '.mcap':
        raise BagError(f'{path}: not a bag (expected a directory or a .mcap file)')


_MCAP_MAGIC = b'\x89MCAP0\r\n'


def _damaged(path: Path, detail: str) -> BagError:
    """The error for a truncated/corrupt MCAP: names the file and the repair command."""
    return BagError(f'{path}: truncated or corrupt storage: {detail.rstrip(".")}; '
                    f'run `ppc-bag reindex {path}` to recover its intact chunks')


def _starts_like_mcap(path: Path) -> bool:
    """Every MCAP file of the bag begins with the MCAP magic (so reindex can work on it)."""
    files = sorted(path.glob('*.mcap')) if path.is_dir() else [path]
    heads = []
    try:
        for file in files:
            with file.open('rb') as f:
                heads.append(f.read(len(_MCAP_MAGIC)))
    except OSError:
        return False
    return bool(heads) and all(h == _MCAP_MAGIC for h in heads)


def _open(path: Path) -> Reader:
    _check_path(path)
    try:
        reader = Reader(path)
        reader.open()
    except BagError:
        raise
    except Exception as exc:  # rosbags ReaderError, OSError, struct/zstd errors
        if _starts_like_mcap(path):  # an MCAP cut short or damaged, e.g. no summary/footer
            raise _damaged(path, f'cannot open bag: {_one_line(exc)}') from None
        raise BagError(f'{path}: cannot open bag: {_one_line(exc)}') from None
    return reader


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:300]


def _is_known(msgtype: str) -> bool:
    return msgtype in jazzy_typestore().fielddefs


def _mcap_type_hashes(path: Path) -> dict[str, str]:
    """Topic → ``topic_type_hash`` from an MCAP file's channel metadata (rosbag2 Jazzy)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with path.open('rb') as f:
            summary = make_reader(f).get_summary()
    except (McapError, OSError, ValueError):
        return {}
    if summary is None:
        return {}
    return {c.topic: c.metadata.get('topic_type_hash', '') for c in summary.channels.values()}


def _summary(path: Path, reader: Reader) -> BagSummary:
    files = [path]
    if path.is_dir():
        files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.db3'))
    topics: dict[str, TopicMeta] = {}
    hashes = {} if path.is_dir() else _mcap_type_hashes(path)
    for conn in sorted(reader.connections, key=lambda c: c.topic):
        prev = topics.get(conn.topic)
        qos = dump_qos_v9(list(conn.ext.offered_qos_profiles))
        if prev is not None:
            topics[conn.topic] = TopicMeta(
                conn.topic, prev.msgtype, prev.count + conn.msgcount, prev.qos + qos,
                prev.type_hash, prev.serialization_format, prev.known,
            )
            continue
        topics[conn.topic] = TopicMeta(
            name=conn.topic,
            msgtype=conn.msgtype,
            count=conn.msgcount,
            qos=qos,
            type_hash=conn.digest or hashes.get(conn.topic, ''),
            serialization_format=conn.ext.serialization_format,
            known=_is_known(conn.msgtype),
        )
    count = reader.message_count
    custom = {}
    if path.is_dir():
        custom = dict(reader.storage.metadata.custom or {})
    return BagSummary(
        path=path,
        files=files,
        storage='mcap' if all(f.suffix == '.mcap' for f in files) else 'sqlite3',
        size_bytes=sum(f.stat().st_size for f in files),
        start_ns=reader.start_time if count else 0,
        end_ns=reader.end_time - 1 if count else 0,
        message_count=count,
        topics=topics,
        custom_data={str(k): str(v) for k, v in custom.items()},
    )


def bag_summary(path: str | Path, *, allow_empty: bool = False) -> BagSummary:
    """Metadata of a bag directory or ``.mcap`` file (reads no message).

    Raises:
        BagError: not a bag, unreadable, corrupt, or empty (unless ``allow_empty``).

    """
    path = Path(path)
    reader = _open(path)
    try:
        summary = _summary(path, reader)
    finally:
        reader.close()
    if summary.message_count == 0 and not allow_empty:
        raise BagError(f'{path}: empty bag (no messages)')
    return summary


def read_messages(
    path: str | Path,
    topics: Iterable[str] | None = None,
    *,
    raw: bool = False,
    start_ns: int | None = None,
    stop_ns: int | None = None,
) -> Iterator[tuple[str, Any, int]]:
    """Yield ``(topic, message, t_ns)`` in log-time order.

    Args:
        path: bag directory or ``.mcap`` file.
        topics: only these topics (None = all).
        raw: yield the serialized CDR bytes instead of deserialized messages.
        start_ns, stop_ns: log-time window ``[start_ns, stop_ns)`` (ns).

    Raises:
        BagError: not a bag, or the storage is truncated/corrupt (message names the file).

    Warns:
        UnknownTypeWarning: once per topic whose type is not in the Jazzy typestore (its
            messages are skipped unless ``raw``).

    """
    path = Path(path)
    reader = _open(path)
    store = jazzy_typestore()
    try:
        wanted = None if topics is None else set(topics)
        conns = []
        for conn in reader.connections:
            if wanted is not None and conn.topic not in wanted:
                continue
            if not raw and not _is_known(conn.msgtype):
                warnings.warn(
                    f'{path}: topic {conn.topic} has type {conn.msgtype} unknown to the '
                    'Jazzy typestore; skipped',
                    UnknownTypeWarning,
                    stacklevel=2,
                )
                continue
            conns.append(conn)
        if not conns:
            return
        deserialize = store.deserialize_cdr
        it = reader.messages(connections=conns, start=start_ns, stop=stop_ns)
        # rosbags can stop early, silently, inside a damaged chunk: hold the count read
        # against the count the metadata promises (when the window holds the whole bag)
        expected = sum(c.msgcount for c in conns)
        whole = ((start_ns is None or start_ns <= reader.start_time)
                 and (stop_ns is None or stop_ns >= reader.end_time))
        count = 0
        while True:
            try:
                conn, t_ns, data = next(it)
            except StopIteration:
                if whole and count != expected:
                    raise _damaged(path, f'read {count} of the {expected} messages the '
                                   'metadata lists') from None
                break
            except Exception as exc:  # truncated chunk, bad zstd frame, bad record
                raise _damaged(path, _one_line(exc)) from None
            count += 1
            if raw:
                yield conn.topic, data, t_ns
                continue
            try:
                msg = deserialize(data, conn.msgtype)
            except Exception as exc:
                raise BagError(
                    f'{path}: cannot deserialize a {conn.msgtype} on {conn.topic} at '
                    f't={t_ns} ns: {_one_line(exc)}'
                ) from None
            yield conn.topic, msg, t_ns
    finally:
        reader.close()


def newest_messages(
    summary: BagSummary, topic: str, window_ns: int = 1_000_000_000
) -> list[tuple[bytes, int]]:
    """``(serialized message, log time ns)`` of ``topic`` logged in the last ``window_ns``.

    Newest first, from the newest MCAP file holding the topic; only the chunks of that
    window are read (``mcap`` reader, reverse log-time order), so this is cheap on any bag
    length. Empty when no MCAP file holds the topic or a file cannot be read.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    for path in sorted((f for f in summary.files if f.suffix == '.mcap'), reverse=True):
        out: list[tuple[bytes, int]] = []
        try:
            with path.open('rb') as f:
                for _, _, msg in make_reader(f).iter_messages(topics=[topic], reverse=True):
                    if out and msg.log_time < out[0][1] - window_ns:
                        break
                    out.append((msg.data, msg.log_time))
        except (McapError, OSError, ValueError):
            continue
        if out:
            return out
    return []


def warn_to_stderr(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` replacement for the CLI: one line, no source echo."""
    print(f'warning: {message}', file=sys.stderr)
