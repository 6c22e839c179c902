"""``ppc-bag reindex``: rebuild a bag whose recorder died (SIGKILL, power loss).

Such a bag lacks ``metadata.yaml`` and/or the MCAP summary and footer, and its last chunk
may be cut short. The MCAP file is read record by record with the ``mcap`` library's
``StreamReader`` (it needs no summary section): schemas, channels and the messages of every
complete chunk are kept; reading stops at the first truncated or corrupt record. The
messages are written to a fresh bag (``ppc_ros.bags.writer``) with the channels' recorded
QoS and type hashes and the old ``custom_data`` when a ``metadata.yaml`` survived.

In place (default), the original directory is kept as ``<bag>.orig`` and the rebuilt bag
takes its name; with ``out`` the original is left untouched.
"""

from __future__ import annotations

import shutil
import struct
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from ppc_ros.bags.writer import BagWriter, jazzy_typestore
from ppc_ros.errors import BagError


@dataclass
class ReindexResult:
    """What :func:`reindex` recovered.

    Attributes:
        path: the rebuilt bag directory.
        source: the MCAP file read.
        recovered: messages written to the rebuilt bag.
        per_topic: recovered messages per topic.
        complete: the source had its footer (nothing was cut off).
        stopped_at: byte offset where reading stopped early, or None.
        reason: why reading stopped early ('' when complete).
        backup: where the original directory was moved (in-place repair) or None.

    """

    path: Path
    source: Path
    recovered: int
    per_topic: dict[str, int] = field(default_factory=dict)
    complete: bool = False
    stopped_at: int | None = None
    reason: str = ''
    backup: Path | None = None

    def describe(self) -> str:
        """One paragraph for the CLI."""
        lines = [f'recovered {self.recovered} messages on {len(self.per_topic)} topic(s) '
                 f'from {self.source} into {self.path}']
        if self.complete:
            lines.append('the MCAP file was complete (footer present)')
        else:
            lines.append(f'the MCAP file ended early at byte {self.stopped_at}: {self.reason}; '
                         'messages after the last complete chunk are lost')
        if self.backup is not None:
            lines.append(f'original kept as {self.backup}')
        return '\n'.join(lines)


def _find_mcap(path: Path) -> Path:
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_file():
        if path.suffix != '.mcap':
            raise BagError(f'{path}: not an MCAP file')
        return path
    mcaps = sorted(path.glob('*.mcap'))
    if not mcaps:
        raise BagError(f'{path}: no .mcap file to reindex')
    if len(mcaps) > 1:
        raise BagError(f'{path}: {len(mcaps)} .mcap files; reindex one file at a time')
    return mcaps[0]


def _channel_meta(channel: Channel) -> tuple[list[dict], str | None]:
    qos: list[dict] = []
    text = channel.metadata.get('offered_qos_profiles', '')
    if text:
        try:
            loaded = yaml.safe_load(text)
            qos = loaded if isinstance(loaded, list) else []
        except yaml.YAMLError:
            qos = []
    return qos, channel.metadata.get('topic_type_hash') or None


def _old_custom(bag_dir: Path) -> dict[str, str]:
    meta = bag_dir / 'metadata.yaml'
    if not meta.exists():
        return {}
    try:
        d = yaml.safe_load(meta.read_text())
        custom = d['rosbag2_bagfile_information'].get('custom_data') or {}
        return {str(k): str(v) for k, v in custom.items()}
    except (yaml.YAMLError, KeyError, TypeError, AttributeError, OSError):
        return {}


def reindex(path: str | Path, out: str | Path | None = None) -> ReindexResult:
    """Rebuild the bag at ``path`` (directory or ``.mcap``) from its chunks.

    Args:
        path: the damaged bag directory (or its MCAP file).
        out: where to write the rebuilt bag (must not exist); None = in place (the original
            becomes ``<bag>.orig``). For a bare ``.mcap`` the default is ``<stem>_reindexed``
            beside it.

    Raises:
        BagError: no MCAP file, not an MCAP file at all, or nothing recoverable.

    """
    path = Path(path)
    source = _find_mcap(path)
    bag_dir = path if path.is_dir() else None
    in_place = out is None and bag_dir is not None
    if out is None and bag_dir is None:
        out = source.with_name(f'{source.stem}_reindexed')
    target = Path(out) if out is not None else bag_dir
    if out is not None and Path(out).exists():
        raise BagError(f'{out}: exists already; choose a new output directory')
    custom = _old_custom(bag_dir) if bag_dir is not None else {}
    custom['ppc_ros.reindexed_from'] = str(source)
    tmp_root = Path(tempfile.mkdtemp(prefix='.reindex_', dir=target.parent))
    tmp_bag = tmp_root / target.name
    store = jazzy_typestore()
    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    skipped: set[int] = set()
    per_topic: dict[str, int] = {}
    complete = False
    stopped_at = None
    reason = ''
    try:
        with source.open('rb') as f, BagWriter(tmp_bag, custom_data=custom,
                                               flush_period_s=1e9) as writer:
            reader = StreamReader(f, record_size_limit=2**31)
            try:
                for rec in reader.records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        if rec.id in topics or rec.id in skipped:
                            continue
                        schema = schemas.get(rec.schema_id)
                        name = schema.name if schema else ''
                        qos, type_hash = _channel_meta(rec)
                        if not type_hash and name not in store.fielddefs:
                            warnings.warn(f'{source}: topic {rec.topic} has type {name!r} with '
                                          'no recorded hash and unknown to the Jazzy '
                                          'typestore; skipped', stacklevel=2)
                            skipped.add(rec.id)
                            continue
                        msgdef = schema.data.decode() if schema and schema.data else None
                        writer.add_topic(rec.topic, name, qos, type_hash, msgdef)
                        topics[rec.id] = rec.topic
                        per_topic.setdefault(rec.topic, 0)
                    elif isinstance(rec, Message):
                        topic = topics.get(rec.channel_id)
                        if topic is None:
                            continue
                        writer.write(topic, rec.data, rec.log_time)
                        per_topic[topic] += 1
                complete = True
            except (McapError, EOFError, struct.error, ValueError, OSError) as exc:
                stopped_at = f.tell()
                reason = str(exc).strip().splitlines()[0] if str(exc).strip() else (
                    type(exc).__name__)
            except Exception as exc:  # zstandard/lz4 errors of a cut chunk
                stopped_at = f.tell()
                reason = f'{type(exc).__name__}: {exc}'.splitlines()[0]
            if not per_topic or not any(per_topic.values()):
                raise BagError(f'{source}: no complete chunk to recover ({reason or "empty"})')
        backup = None
        if in_place:
            backup = bag_dir.with_name(bag_dir.name + '.orig')
            if backup.exists():
                raise BagError(f'{backup}: exists already; move it away first')
            bag_dir.rename(backup)
        tmp_bag.rename(target)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return ReindexResult(
        path=target,
        source=source if not in_place else backup / source.name,
        recovered=sum(per_topic.values()),
        per_topic=per_topic,
        complete=complete,
        stopped_at=stopped_at,
        reason=reason,
        backup=backup,
    )
