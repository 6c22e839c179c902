"""``ppc-bag reindex``: rebuild a damaged bag (recorder SIGKILL, power loss, bad bytes).

Such a bag lacks ``metadata.yaml`` and/or the MCAP summary and footer, its last chunk may be
cut short, and a chunk in the middle may be corrupt. The MCAP data section is walked record
by record (no summary needed). Every chunk is checked on its own before any of its messages
is kept: record length inside the file, header fields consistent with the length, known
compression, decompressed size, CRC (when the writer set one; rosbags writes 0), and every
inner record well-framed with log times inside the chunk's [start, end]. An intact chunk is
kept whole, a damaged one is skipped whole. After a damaged record whose length cannot be
trusted, the walk resynchronises on the next offset where an intact chunk starts, so the
intact chunks after a corrupt one are recovered too.

Details: docs/bags.md, "Code notes".
"""

from __future__ import annotations

import mmap
import shutil
import struct
import tempfile
import warnings
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import yaml
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Message, Schema

from ppc_ros.bags.writer import BagWriter
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError

MAGIC = b'\x89MCAP0\r\n'
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_OP_DATA_END = 0x0F
_KNOWN_OPS = frozenset(range(0x01, 0x10))
_COMPRESSIONS = ('', 'zstd', 'lz4')
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start, end, uncompressed size, crc, compression length
_MAX_RECORD = 2**34  # 16 GiB: a larger length is garbage


class _DamagedError(BagError):
    """A record failed a check (the message says which)."""


@dataclass(frozen=True)
class LostRange:
    """Bytes ``[offset, end)`` of the MCAP file that were skipped, and the log times they held.

    Attributes:
        offset, end: byte range in the source file (``offset == end``: nothing on disk, the
            writer stopped before flushing).
        reason: what was wrong (first check that failed).
        start_ns, end_ns: log-time bounds (ns) of the lost messages; None = unbounded (before
            the first / after the last message recovered); both None with source ``'chunk
            index'``: no chunk started in the range (index records only, nothing lost).
        source: where the bounds come from: ``'chunk index'`` (the summary), ``'chunk
            header'`` (the damaged chunk's own header) or ``'neighbours'`` (exclusive bounds:
            the end of the intact chunk before, the start of the one after).

    """

    offset: int
    end: int
    reason: str
    start_ns: int | None
    end_ns: int | None
    source: str

    def describe(self, t0_ns: int | None) -> str:
        """One line; times also as seconds after ``t0_ns`` (the earliest known log time)."""

        def t(ns: int) -> str:
            return f'{ns} ns' + ('' if t0_ns is None else f' ({(ns - t0_ns) * 1e-9:.3f} s)')

        where = (f'bytes [{self.offset}, {self.end})' if self.end > self.offset
                 else f'after byte {self.offset}')
        lo, hi = self.start_ns, self.end_ns
        if self.source != 'neighbours' and lo is not None and hi is not None:
            when = f'messages logged {t(lo)} to {t(hi)}, from the {self.source}'
        elif self.source == 'chunk index':
            when = 'no chunk started there (chunk index): no message lost'
        elif lo is None and hi is None:
            when = 'messages logged at unknown times'
        else:
            parts = ([f'after {t(lo)}'] if lo is not None else []) + (
                [f'before {t(hi)}'] if hi is not None else [])
            side = ('between the neighbouring intact chunks' if lo is not None and hi is not None
                    else 'after the last intact chunk' if lo is not None
                    else 'before the first intact chunk')
            when = f'messages logged {" and ".join(parts)} ({side})'
        return f'lost {where} ({self.reason}): {when}'


@dataclass
class ReindexResult:
    """What :func:`reindex` recovered.

    Attributes:
        path: the rebuilt bag directory.
        source: the MCAP file read.
        recovered: messages written to the rebuilt bag.
        per_topic: recovered messages per topic.
        complete: nothing was lost (every chunk intact, data-end record reached).
        stopped_at: byte offset of the first damage, or None.
        reason: what the first damage was ('' when complete).
        backup: where the original directory was moved (in-place repair) or None.
        chunks: intact chunks recovered.
        lost: the skipped byte ranges with the log times they held.
        orphaned: messages of intact chunks dropped because their channel was only defined
            in a lost chunk.

    """

    path: Path
    source: Path
    recovered: int
    per_topic: dict[str, int] = field(default_factory=dict)
    complete: bool = False
    stopped_at: int | None = None
    reason: str = ''
    backup: Path | None = None
    chunks: int = 0
    lost: list[LostRange] = field(default_factory=list)
    orphaned: int = 0
    first_ns: int | None = None

    def describe(self) -> str:
        """One paragraph for the CLI."""
        lines = [f'recovered {self.recovered} messages on {len(self.per_topic)} topic(s) '
                 f'from {self.chunks} intact chunk(s) of {self.source} into {self.path}']
        if self.complete:
            lines.append('the MCAP file was complete (every chunk intact, footer present)')
        for lost in self.lost:
            lines.append(lost.describe(self.first_ns))
        if self.orphaned:
            lines.append(f'dropped {self.orphaned} messages whose channel was defined only in '
                         'a lost chunk')
        if self.backup is not None:
            lines.append(f'original kept as {self.backup}')
        return '\n'.join(lines)


# --- record-level checks ----------------------------------------------------------------


@dataclass(frozen=True)
class _ChunkHeader:
    start_ns: int
    end_ns: int
    size: int
    crc: int
    compression: str
    data_offset: int
    data_length: int


def _u64(buf, pos: int) -> int:
    return struct.unpack_from('<Q', buf, pos)[0]


def _chunk_header(buf, pos: int, n: int) -> _ChunkHeader | None:
    """The fixed fields of the chunk record at ``pos`` if present and plausible, else None."""
    body = pos + 9
    if body + _CHUNK_FIXED > n:
        return None
    start, end, size, crc, clen = struct.unpack_from('<QQQII', buf, body)
    p = body + _CHUNK_FIXED
    if clen > 8 or p + clen + 8 > n:
        return None
    try:
        compression = bytes(buf[p:p + clen]).decode('ascii')
    except UnicodeDecodeError:
        return None
    if compression not in _COMPRESSIONS:
        return None
    data_length = _u64(buf, p + clen)
    if data_length > _MAX_RECORD or size > _MAX_RECORD:
        return None
    return _ChunkHeader(start, end, size, crc, compression, p + clen + 8, data_length)


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == 'zstd':
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=max(size, 1))
    if compression == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(data)
    return data


def _parse_chunk(buf, pos: int, n: int) -> tuple[_ChunkHeader, list]:
    """Check the chunk record at ``pos`` and return its header and inner records.

    Raises:
        _DamagedError: any check failed (the message names it).

    """
    length = _u64(buf, pos + 1)
    end = pos + 9 + length
    if end > n:
        raise _DamagedError(f'chunk cut short ({n - pos - 9} of {length} bytes on disk)')
    h = _chunk_header(buf, pos, n)
    if h is None:
        raise _DamagedError('unreadable chunk header')
    if h.data_offset + h.data_length != end:
        raise _DamagedError('chunk header inconsistent with the record length')
    try:
        data = _decompress(bytes(buf[h.data_offset:end]), h.compression, h.size)
    except Exception as exc:  # zstandard.ZstdError, lz4 RuntimeError: not one common base
        raise _DamagedError(f'{h.compression} data does not decompress ({exc})') from None
    if len(data) != h.size:
        raise _DamagedError(f'decompressed {len(data)} bytes, header says {h.size}')
    if h.crc and zlib.crc32(data) != h.crc:
        raise _DamagedError(f'CRC mismatch (header {h.crc:#010x}, data {zlib.crc32(data):#010x})')
    records: list = []
    p = 0
    while p < len(data):
        if p + 9 > len(data):
            raise _DamagedError('inner record header cut short')
        op, rlen = data[p], _u64(data, p + 1)
        start, p = p + 9, p + 9 + rlen
        if p > len(data):
            raise _DamagedError('inner record overruns the chunk')
        if op == _OP_MESSAGE:  # channel id u16, sequence u32, log and publish time u64, data
            if rlen < 22:
                raise _DamagedError('message record too short')
            cid, seq, log_time, publish_time = struct.unpack_from('<HIQQ', data, start)
            if h.start_ns <= h.end_ns and not h.start_ns <= log_time <= h.end_ns:
                raise _DamagedError(f'message log time {log_time} outside the '
                                    f"chunk's [{h.start_ns}, {h.end_ns}]")
            records.append(Message(channel_id=cid, sequence=seq, log_time=log_time,
                                   publish_time=publish_time, data=data[start + 22:p]))
            continue
        stream = ReadDataStream(BytesIO(data[start:p]))
        try:
            if op == _OP_SCHEMA:
                rec = Schema.read(stream)
            elif op == _OP_CHANNEL:
                rec = Channel.read(stream)
            else:
                raise _DamagedError(f'unexpected record opcode {op:#04x} inside a chunk')
        except _DamagedError:
            raise
        except Exception as exc:  # EndOfFile, UnicodeDecodeError, struct.error
            raise _DamagedError(f'malformed inner record ({type(exc).__name__})') from None
        if stream.count > rlen:
            raise _DamagedError('inner record longer than its length')
        records.append(rec)
    messages = [r for r in records if isinstance(r, Message)]
    if messages and h.start_ns > h.end_ns:
        raise _DamagedError('chunk start time after its end time')
    return h, records


def _next_chunk(buf, start: int, n: int) -> int | None:
    """Offset of the next intact chunk record at or after ``start``, or None."""
    i = start
    while True:
        i = buf.find(b'\x06', i, n)
        if i < 0:
            return None
        if i + 9 <= n:
            length = _u64(buf, i + 1)
            if length <= n - i - 9 and _chunk_header(buf, i, n) is not None:
                try:
                    _parse_chunk(buf, i, n)
                    return i
                except _DamagedError:
                    pass
        i += 1


def _record_ok(buf, pos: int, n: int) -> bool:
    """A plausible record (known opcode, length inside the file) starts at ``pos``."""
    if pos == n:
        return True
    if pos + 9 > n or buf[pos] not in _KNOWN_OPS:
        return False
    return _u64(buf, pos + 1) <= n - pos - 9


# --- the walk -----------------------------------------------------------------------------


@dataclass
class _Walk:
    chunks: list[tuple[int, _ChunkHeader]] = field(default_factory=list)
    definitions: list = field(default_factory=list)  # Schema/Channel records of intact chunks
    top_level: list = field(default_factory=list)  # unchunked Schema/Channel/Message
    damage: list[tuple[int, int, str, _ChunkHeader | None]] = field(default_factory=list)
    finished: bool = False  # reached the data-end record or the footer
    cut_at: int | None = None  # offset of a non-chunk record the end of the file cuts short


def _walk(buf, n: int, data_end: int) -> _Walk:
    w = _Walk()
    pos = len(MAGIC)
    while pos < data_end:
        if data_end - pos < 9:
            w.damage.append((pos, data_end, 'record header cut short', None))
            break
        op, length = buf[pos], _u64(buf, pos + 1)
        end = pos + 9 + length
        if op == _OP_CHUNK:
            try:
                h, records = _parse_chunk(buf, pos, data_end)
                w.chunks.append((pos, h))
                w.definitions += [r for r in records if not isinstance(r, Message)]
                pos = end
                continue
            except _DamagedError as exc:
                reason = str(exc)
            header = _chunk_header(buf, pos, data_end)
            trusted = (end <= data_end and header is not None
                       and header.data_offset + header.data_length == end)
            if trusted and _record_ok(buf, end, data_end):
                w.damage.append((pos, end, reason, header))  # its length is trustworthy
                pos = end
                continue
        elif op in _KNOWN_OPS and end <= data_end:
            if op in (_OP_DATA_END, _OP_FOOTER):
                w.finished = True
                break
            if op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
                rec = _top_level_record(buf, pos, op, length)
                if rec is not None:
                    w.top_level.append(rec)
                    pos = end
                    continue
                reason = f'malformed record (opcode {op:#04x})'
            else:
                pos = end  # message indexes, attachments, metadata: not needed
                continue
        elif op in _KNOWN_OPS:
            nxt = _next_chunk(buf, pos + 1, data_end)
            if nxt is None:  # e.g. a message index the end of the file cuts: no data in it
                w.cut_at = pos
                break
            reason = f'garbage (opcode {op:#04x} with length {length} beyond the file end)'
            w.damage.append((pos, nxt, reason, None))
            pos = nxt
            continue
        else:
            reason = f'garbage (no record starts here: opcode {op:#04x})'
        header = _chunk_header(buf, pos, data_end) if op == _OP_CHUNK else None
        nxt = _next_chunk(buf, pos + 1, data_end)
        w.damage.append((pos, data_end if nxt is None else nxt, reason, header))
        if nxt is None:
            break
        pos = nxt
    return w


def _top_level_record(buf, pos: int, op: int, length: int):
    body = bytes(buf[pos + 9:pos + 9 + length])
    stream = ReadDataStream(BytesIO(body))
    try:
        if op == _OP_MESSAGE:
            return Message.read(stream, length) if length >= 22 else None
        return Schema.read(stream) if op == _OP_SCHEMA else Channel.read(stream)
    except Exception:  # EndOfFile, UnicodeDecodeError, struct.error
        return None


def _summary(source: Path, buf, n: int):
    """``(summary, summary_start)`` from an intact footer, else ``(None, n)``.

    The summary holds the schemas, channels and chunk indexes; ``summary_start`` is where
    the data section ends.
    """
    from mcap.reader import make_reader

    foot = n - len(MAGIC) - 29  # footer record: opcode, length 20, two u64 offsets, u32 crc
    if foot < len(MAGIC) or bytes(buf[n - len(MAGIC):n]) != MAGIC or buf[foot] != _OP_FOOTER:
        return None, n
    length, summary_start = struct.unpack_from('<QQ', buf, foot + 1)
    if length != 20 or not len(MAGIC) < summary_start <= foot:
        return None, n
    try:
        with source.open('rb') as f:
            summary = make_reader(f).get_summary()
    except Exception:  # any damage: McapError, EndOfFile, struct.error, ValueError
        return None, n
    return summary, (summary_start if summary is not None else n)


def _lost_ranges(w: _Walk, n: int, chunk_index: list) -> list[LostRange]:
    """The skipped byte ranges with the log times they held (see the module docstring)."""
    intact = w.chunks
    out = []
    for offset, end, reason, header in w.damage:
        idx = [c for c in chunk_index if offset <= c.chunk_start_offset < end]
        if idx:
            out.append(LostRange(offset, end, reason, min(c.message_start_time for c in idx),
                                 max(c.message_end_time for c in idx), 'chunk index'))
            continue
        if chunk_index:  # the index lists every chunk: none started in these bytes
            out.append(LostRange(offset, end, reason, None, None, 'chunk index'))
            continue
        # the damaged chunk's own times, when the range lies within that one chunk record
        if (header is not None and header.start_ns <= header.end_ns
                and header.data_offset + header.data_length >= end):
            out.append(LostRange(offset, end, reason, header.start_ns, header.end_ns,
                                 'chunk header'))
            continue
        before = [h for off, h in intact if off < offset and h.start_ns <= h.end_ns]
        after = [h for off, h in intact if off >= end and h.start_ns <= h.end_ns]
        out.append(LostRange(offset, end, reason,
                             max(h.end_ns for h in before) if before else None,
                             min(h.start_ns for h in after) if after else None, 'neighbours'))
    if not w.finished:
        ends = [h.end_ns for _, h in w.chunks if h.start_ns <= h.end_ns]
        ends += [r.end_ns for r in out if r.end_ns is not None]
        offset = n if w.cut_at is None else w.cut_at
        out.append(LostRange(offset, n, 'no data-end record or footer: the writer stopped; '
                             'what it had not flushed is lost', max(ends) if ends else None,
                             None, 'neighbours'))
    return out


# --- the rebuild --------------------------------------------------------------------------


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


class _Rebuild:
    """Adds topics as their channels become known and writes the messages of intact chunks."""

    def __init__(self, writer: BagWriter, source: Path) -> None:
        self.writer = writer
        self.source = source
        self.store = jazzy_typestore()
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.topics: dict[int, str] = {}
        self.skipped: set[int] = set()
        self.per_topic: dict[str, int] = {}
        self.orphaned = 0

    def define(self, rec) -> None:
        if isinstance(rec, Schema):
            self.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            self.channels.setdefault(rec.id, rec)

    def _topic(self, channel_id: int) -> str | None:
        if channel_id in self.topics:
            return self.topics[channel_id]
        ch = self.channels.get(channel_id)
        if ch is None or channel_id in self.skipped:
            return None
        schema = self.schemas.get(ch.schema_id)
        name = schema.name if schema else ''
        qos, type_hash = _channel_meta(ch)
        if not type_hash and name not in self.store.fielddefs:
            warnings.warn(f'{self.source}: topic {ch.topic} has type {name!r} with no '
                          'recorded hash and unknown to the Jazzy typestore; skipped',
                          stacklevel=3)
            self.skipped.add(channel_id)
            return None
        msgdef = schema.data.decode() if schema and schema.data else None
        if not self.writer.has_topic(ch.topic):
            self.writer.add_topic(ch.topic, name, qos, type_hash, msgdef)
        self.topics[channel_id] = ch.topic
        self.per_topic.setdefault(ch.topic, 0)
        return ch.topic

    def write(self, msg: Message) -> None:
        topic = self._topic(msg.channel_id)
        if topic is None:
            if msg.channel_id not in self.skipped:
                self.orphaned += 1
            return
        self.writer.write(topic, msg.data, msg.log_time)
        self.per_topic[topic] += 1

    def feed(self, records) -> None:
        for rec in records:
            if isinstance(rec, Message):
                self.write(rec)
            else:
                self.define(rec)


def reindex(path: str | Path, out: str | Path | None = None) -> ReindexResult:
    """Rebuild the bag at ``path`` (directory or ``.mcap``) from its intact chunks.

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
    with source.open('rb') as f:
        n = source.stat().st_size
        if n < len(MAGIC) or f.read(len(MAGIC)) != MAGIC:
            raise BagError(f'{source}: not an MCAP file (bad magic); nothing to recover')
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            return _rebuild(source, buf, n, bag_dir, target, in_place)


def _rebuild(source: Path, buf, n: int, bag_dir: Path | None, target: Path,
             in_place: bool) -> ReindexResult:
    summary, data_end = _summary(source, buf, n)
    walk = _walk(buf, n, data_end)
    if summary is None and not walk.chunks and not walk.top_level:
        reason = walk.damage[0][2] if walk.damage else 'empty'
        raise BagError(f'{source}: no intact chunk to recover ({reason})')
    if summary is not None and data_end < n:
        walk.finished = True  # the footer and summary survived: the data section is whole
    lost = _lost_ranges(walk, n, list(summary.chunk_indexes) if summary is not None else [])

    custom = _old_custom(bag_dir) if bag_dir is not None else {}
    custom['ppc_ros.reindexed_from'] = str(source)
    tmp_root = Path(tempfile.mkdtemp(prefix='.reindex_', dir=target.parent))
    tmp_bag = tmp_root / target.name
    try:
        with BagWriter(tmp_bag, custom_data=custom, flush_period_s=1e9) as writer:
            rebuild = _Rebuild(writer, source)
            if summary is not None:
                for rec in list(summary.schemas.values()) + list(summary.channels.values()):
                    rebuild.define(rec)
            for rec in walk.definitions:
                rebuild.define(rec)
            rebuild.feed(walk.top_level)
            for offset, _ in walk.chunks:  # parsed again: only one chunk in memory at a time
                rebuild.feed(_parse_chunk(buf, offset, data_end)[1])
            if not any(rebuild.per_topic.values()):
                reason = lost[0].reason if lost else 'no messages'
                if rebuild.orphaned:
                    reason += (f'; the {rebuild.orphaned} messages of the intact chunks belong '
                               'to channels defined only in lost chunks')
                raise BagError(f'{source}: no message to recover ({reason})')
        backup = None
        if in_place:
            backup = bag_dir.with_name(bag_dir.name + '.orig')
            if backup.exists():
                raise BagError(f'{backup}: exists already; move it away first')
            bag_dir.rename(backup)
        tmp_bag.rename(target)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    starts = [h.start_ns for _, h in walk.chunks if h.start_ns <= h.end_ns]
    starts += [r.start_ns for r in lost if r.start_ns is not None]
    first = lost[0] if lost else None
    return ReindexResult(
        path=target,
        source=source if not in_place else backup / source.name,
        recovered=sum(rebuild.per_topic.values()),
        per_topic=rebuild.per_topic,
        complete=not lost,
        stopped_at=None if first is None else first.offset,
        reason='' if first is None else first.reason,
        backup=backup,
        chunks=len(walk.chunks),
        lost=lost,
        orphaned=rebuild.orphaned,
        first_ns=min(starts) if starts else None,
    )
