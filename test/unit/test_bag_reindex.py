"""``ppc-bag reindex`` on damaged bags: every intact chunk back, lost time ranges reported.

Bags are written with the package's writer (several chunks: one flush per 60 messages),
then damaged: a middle chunk corrupted (non-zero CRC that does not match, flipped bytes in
its zstd data, or garbage over its header so the record framing is lost), the tail cut
inside a chunk, ``metadata.yaml`` removed (a killed recorder). What reindex recovers is
compared with the ``mcap`` library's reading of the *undamaged* bag, chunk by chunk (chunk
boundaries from its summary's chunk index), and read back with the ``mcap`` library too.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from ppc_ros.bags.reader import read_messages
from ppc_ros.bags.reindex import reindex
from ppc_ros.bags.writer import BagWriter, default_qos
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError

STRING = 'std_msgs/msg/String'
PER_CHUNK = 60
N_CHUNKS = 8
STEP_NS = 1_000_000  # 1 ms between messages
T0_NS = 1_700_000_000_000_000_000


def _string(text: str) -> bytes:
    store = jazzy_typestore()
    return bytes(store.serialize_cdr(store.types[STRING](data=text), STRING))


def _write(path: Path, late_topic_chunk: int | None = None, compress: bool = True) -> None:
    """N_CHUNKS chunks of PER_CHUNK messages on /a and /b (and /late from a given chunk)."""
    with BagWriter(path, flush_period_s=1e9, compress=compress) as bag:
        bag.add_topic('/a', STRING, [default_qos()])
        bag.add_topic('/b', STRING, [default_qos(reliability='best_effort')])
        for i in range(N_CHUNKS * PER_CHUNK):
            chunk = i // PER_CHUNK
            if late_topic_chunk is not None and chunk >= late_topic_chunk and i % 5 == 0:
                if not bag.has_topic('/late'):
                    bag.add_topic('/late', STRING, [default_qos()])
                topic = '/late'
            else:
                topic = '/a' if i % 3 else '/b'
            bag.write(topic, _string(f'msg {i}'), T0_NS + STEP_NS * i)
            if (i + 1) % PER_CHUNK == 0:
                bag.flush()


def _mcap(path: Path) -> Path:
    return next(path.glob('*.mcap'))


def _chunks(path: Path) -> list:
    """The undamaged bag's chunk index (offset, length, start/end log time), file order."""
    with _mcap(path).open('rb') as f:
        index = make_reader(f).get_summary().chunk_indexes
    return sorted(index, key=lambda c: c.chunk_start_offset)


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message, read with the mcap library (file order)."""
    with _mcap(path).open('rb') as f:
        return [(ch.topic, m.log_time, m.data)
                for _, ch, m in make_reader(f).iter_messages(log_time_order=False)]


def _in_chunk(msgs, c) -> list:
    return [m for m in msgs if c.message_start_time <= m[1] <= c.message_end_time]


@pytest.fixture(scope='module')
def original(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('orig') / 'run'
    _write(path)
    return path


def _damage(original: Path, dst: Path, how: str, victim: int, cut: int | None) -> Path:
    """Copy the bag, corrupt chunk ``victim`` (``how``), cut inside chunk ``cut``."""
    shutil.copytree(original, dst)
    mcap = _mcap(dst)
    blob = bytearray(mcap.read_bytes())
    c = _chunks(original)[victim]
    o = c.chunk_start_offset
    if how == 'crc':  # header: opcode, length, start, end, size, crc (4 bytes at +33)
        blob[o + 33:o + 37] = bytes(b ^ 0xFF for b in blob[o + 33:o + 37])
    elif how == 'flip':  # bytes in the middle of the compressed data (the CRC catches it)
        mid = o + c.chunk_length // 2
        blob[mid:mid + 16] = bytes(b ^ 0x5A for b in blob[mid:mid + 16])
    elif how == 'garbage':  # the record header itself: its length is lost
        blob[o:o + 64] = b'\xab' * 64
    else:
        raise AssertionError(how)
    if cut is not None:
        k = _chunks(original)[cut]
        blob = blob[:k.chunk_start_offset + k.chunk_length // 2]
    mcap.write_bytes(bytes(blob))
    if cut is not None:
        (dst / 'metadata.yaml').unlink()  # the recorder was killed
    return dst


@pytest.mark.parametrize('how', ['crc', 'flip', 'garbage'])
def test_reindex_skips_a_corrupt_chunk_and_keeps_the_rest(tmp_path, original, how):
    chunks, msgs = _chunks(original), _messages(original)
    assert len(chunks) == N_CHUNKS and len(msgs) == N_CHUNKS * PER_CHUNK
    victim, cut = 2, 5
    bag = _damage(original, tmp_path / 'bag', how, victim, cut)
    result = reindex(bag, out=tmp_path / 'fixed')
    # every intact chunk back, in order, bytes equal (read by the mcap library)
    want = [m for i, c in enumerate(chunks) if i not in (victim, cut) and i < cut
            for m in _in_chunk(msgs, c)]
    got = _messages(tmp_path / 'fixed')
    assert got == want
    assert result.recovered == len(want) == (cut - 1) * PER_CHUNK
    assert result.chunks == cut - 1 and not result.complete
    assert result.per_topic == {t: sum(m[0] == t for m in want) for t in ('/a', '/b')}
    # the lost ranges: the corrupt chunk, the chunk cut short, the unwritten rest
    bad, cut_chunk, tail = result.lost
    v, k = chunks[victim], chunks[cut]
    assert bad.offset == v.chunk_start_offset
    if how == 'garbage':  # header unreadable: bounded by the intact neighbours (exclusive)
        assert bad.source == 'neighbours'
        assert (bad.start_ns, bad.end_ns) == (chunks[victim - 1].message_end_time,
                                              chunks[victim + 1].message_start_time)
    else:  # its own header still says when
        assert bad.source == 'chunk header'
        assert bad.end == v.chunk_start_offset + v.chunk_length
        assert (bad.start_ns, bad.end_ns) == (v.message_start_time, v.message_end_time)
    assert cut_chunk.source == 'chunk header' and cut_chunk.offset == k.chunk_start_offset
    assert (cut_chunk.start_ns, cut_chunk.end_ns) == (k.message_start_time, k.message_end_time)
    assert tail.start_ns == k.message_end_time and tail.end_ns is None
    # every message not recovered lies in a reported range
    recovered = {m[1] for m in got}
    for m in msgs:
        if m[1] in recovered:
            continue
        assert any((r.start_ns is None or r.start_ns <= m[1] if r.source != 'neighbours'
                    else r.start_ns < m[1])
                   and (r.end_ns is None or (m[1] <= r.end_ns if r.source != 'neighbours'
                                             else m[1] < r.end_ns))
                   for r in result.lost), m
    text = result.describe()
    assert f'lost bytes [{v.chunk_start_offset}, ' in text
    assert f'{(v.message_start_time - T0_NS) * 1e-9:.3f} s' in text or how == 'garbage'
    assert 'writer stopped' in text


def test_the_writer_sets_chunk_crcs(original):
    with _mcap(original).open('rb') as f:  # the mcap library checks every chunk's CRC
        assert len(list(make_reader(f, validate_crcs=True).iter_messages())) == 480
    blob = _mcap(original).read_bytes()
    for c in _chunks(original):
        assert blob[c.chunk_start_offset + 33:c.chunk_start_offset + 37] != bytes(4)


def test_corrupt_chunk_in_a_finished_bag_uses_the_chunk_index(tmp_path, original):
    chunks, msgs = _chunks(original), _messages(original)
    bag = _damage(original, tmp_path / 'bag', 'garbage', 3, None)  # summary intact
    with pytest.raises(BagError, match=r'corrupt .*run `ppc-bag reindex .*bag`'):
        list(read_messages(bag, raw=True))
    result = reindex(bag)  # in place
    assert result.backup == tmp_path / 'bag.orig'
    want = [m for i, c in enumerate(chunks) if i != 3 for m in _in_chunk(msgs, c)]
    assert _messages(bag) == want and result.recovered == len(want)
    lost, = result.lost  # the footer survived: nothing lost at the end
    assert lost.source == 'chunk index'
    assert (lost.start_ns, lost.end_ns) == (chunks[3].message_start_time,
                                            chunks[3].message_end_time)
    assert [t for _, _, t in read_messages(bag, raw=True)] == [m[1] for m in want]


def test_damaged_message_index_loses_no_message(tmp_path, original):
    chunks, msgs = _chunks(original), _messages(original)
    bag = tmp_path / 'bag'
    shutil.copytree(original, bag)
    blob = bytearray(_mcap(bag).read_bytes())
    c = chunks[4]
    after = c.chunk_start_offset + c.chunk_length  # its message index records start here
    blob[after:after + 20] = b'\xff' * 20
    _mcap(bag).write_bytes(bytes(blob))
    result = reindex(bag, out=tmp_path / 'fixed')
    assert _messages(tmp_path / 'fixed') == msgs and result.chunks == N_CHUNKS
    lost, = result.lost
    assert lost.offset == after and lost.end == chunks[5].chunk_start_offset
    assert (lost.start_ns, lost.end_ns, lost.source) == (None, None, 'chunk index')
    assert 'no message lost' in result.describe()


def test_garbage_across_two_chunks_is_bounded_by_the_neighbours(tmp_path, original):
    chunks, msgs = _chunks(original), _messages(original)
    bag = tmp_path / 'bag'
    shutil.copytree(original, bag)
    mcap = _mcap(bag)
    blob = bytearray(mcap.read_bytes())
    a, b = chunks[3], chunks[4]
    lo, hi = a.chunk_start_offset + a.chunk_length // 2, b.chunk_start_offset + 50
    blob[lo:hi] = bytes(hi - lo)
    mcap.write_bytes(bytes(blob[:chunks[7].chunk_start_offset]))  # the last chunk not written
    result = reindex(bag, out=tmp_path / 'fixed')
    want = [m for i, c in enumerate(chunks) if i in (0, 1, 2, 5, 6) for m in _in_chunk(msgs, c)]
    assert _messages(tmp_path / 'fixed') == want
    gap, tail = result.lost
    assert gap.source == 'neighbours'  # chunk 3's header is fine, but chunk 4 went with it
    assert (gap.start_ns, gap.end_ns) == (chunks[2].message_end_time,
                                          chunks[5].message_start_time)
    assert (tail.start_ns, tail.end_ns) == (chunks[6].message_end_time, None)


def test_channels_defined_only_in_a_lost_chunk_are_reported(tmp_path):
    bag = tmp_path / 'late'
    _write(bag, late_topic_chunk=3)  # /late's channel record lives in chunk 3
    chunks, msgs = _chunks(bag), _messages(bag)
    blob = bytearray(_mcap(bag).read_bytes())
    o = chunks[3].chunk_start_offset
    blob[o:o + 64] = b'\xab' * 64
    _mcap(bag).write_bytes(bytes(blob[:chunks[7].chunk_start_offset]))  # no summary either
    (bag / 'metadata.yaml').unlink()
    result = reindex(bag, out=tmp_path / 'fixed')
    late_after = [m for i in (4, 5, 6) for m in _in_chunk(msgs, chunks[i]) if m[0] == '/late']
    assert late_after and result.orphaned == len(late_after)
    assert '/late' not in result.per_topic
    assert f'dropped {len(late_after)} messages whose channel' in result.describe()


def test_uncompressed_chunks_are_checked_by_their_crc(tmp_path):
    bag = tmp_path / 'raw'
    _write(bag, compress=False)
    chunks, msgs = _chunks(bag), _messages(bag)
    blob = bytearray(_mcap(bag).read_bytes())
    c = chunks[6]
    mid = c.chunk_start_offset + c.chunk_length // 2
    blob[mid:mid + 4] = bytes(b ^ 0x01 for b in blob[mid:mid + 4])  # payload bytes
    _mcap(bag).write_bytes(bytes(blob))
    result = reindex(bag, out=tmp_path / 'fixed')
    assert _messages(tmp_path / 'fixed') == [m for i, k in enumerate(chunks) if i != 6
                                             for m in _in_chunk(msgs, k)]
    lost, = result.lost
    assert lost.reason.startswith('CRC mismatch') and lost.source == 'chunk index'


def test_undamaged_bag_is_complete(tmp_path, original):
    result = reindex(original, out=tmp_path / 'copy')
    assert result.complete and result.lost == [] and result.chunks == N_CHUNKS
    assert _messages(tmp_path / 'copy') == _messages(original)


def test_nothing_intact_is_a_one_line_error(tmp_path, original):
    bag = tmp_path / 'bag'
    shutil.copytree(original, bag)
    blob = bytearray(_mcap(bag).read_bytes())
    first = _chunks(original)[0].chunk_start_offset
    _mcap(bag).write_bytes(bytes(blob[:first + 100]))
    with pytest.raises(BagError, match=r'no intact chunk to recover \(.*cut short'):
        reindex(bag, out=tmp_path / 'fixed')
    assert not (tmp_path / 'fixed').exists()


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ppc_ros.bags.cli', *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('keep_metadata', [True, False])
def test_truncated_bag_errors_suggest_reindex(tmp_path, original, keep_metadata):
    bag = tmp_path / 'cut'
    shutil.copytree(original, bag)
    k = _chunks(original)[4]
    blob = _mcap(bag).read_bytes()
    _mcap(bag).write_bytes(blob[:k.chunk_start_offset + k.chunk_length // 2])  # mid-chunk
    if not keep_metadata:
        (bag / 'metadata.yaml').unlink()
    for args in (['info', str(bag)], ['plot', str(bag), '-o', str(tmp_path / 'p')],
                 ['export', str(bag), '-o', str(tmp_path / 'e')], ['play', str(bag)]):
        proc = _cli(*args)
        err = proc.stderr.strip()
        assert proc.returncode == 1, (args, err)
        assert '\n' not in err and err.startswith(f'ppc-bag: error: {bag}'), err
        assert f'ppc-bag reindex {bag}' in err, err
    proc = _cli('reindex', str(bag))
    assert proc.returncode == 0, proc.stderr
    assert f'recovered {4 * PER_CHUNK} messages' in proc.stdout
    assert 'chunk cut short' in proc.stdout and 'writer stopped' in proc.stdout
    assert len(list(read_messages(bag, raw=True))) == 4 * PER_CHUNK
