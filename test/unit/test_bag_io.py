"""Bag writing/reading: independent readers, rosbag2 Jazzy metadata, counts, bad input, reindex."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from ppc_ros.bags.cli import main as cli_main
from ppc_ros.bags.info import info_dict
from ppc_ros.bags.reader import UnknownTypeWarning, bag_summary, read_messages
from ppc_ros.bags.reindex import reindex
from ppc_ros.bags.writer import BagWriter, default_qos
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'
STRING = 'std_msgs/msg/String'

# rosbag2 Jazzy (metadata version 9) reads these keys (rosbag2_storage/yaml.hpp)
REQUIRED = {
    'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
    'topics_with_message_count', 'compression_format', 'compression_mode',
    'relative_file_paths', 'files', 'custom_data', 'ros_distro',
}
TOPIC_REQUIRED = {'name', 'type', 'serialization_format', 'offered_qos_profiles',
                  'type_description_hash'}
QOS_REQUIRED = {'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions'}


def _string(text: str) -> bytes:
    store = jazzy_typestore()
    return bytes(store.serialize_cdr(store.types[STRING](data=text), STRING))


def _write_strings(path: Path, n: int, flush_every: int = 0) -> list[int]:
    """n String messages on /chatter at 1 ms steps; return the file size after each flush."""
    sizes = []
    with BagWriter(path, flush_period_s=1e9, custom_data={'k': 'v'}) as bag:
        bag.add_topic('/chatter', STRING, [default_qos()])
        for i in range(n):
            bag.write('/chatter', _string(f'msg {i}'), 1_000_000 * (i + 1))
            if flush_every and (i + 1) % flush_every == 0:
                bag.flush()
                sizes.append((path / f'{path.name}.mcap').stat().st_size)
    return sizes


def test_metadata_has_every_field_rosbag2_jazzy_reads():
    meta = yaml.safe_load((FIXTURE / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert REQUIRED <= set(meta)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert set(meta['duration']) == {'nanoseconds'}
    assert set(meta['starting_time']) == {'nanoseconds_since_epoch'}
    assert meta['relative_file_paths'] == ['tiny.mcap']
    assert {'path', 'starting_time', 'duration', 'message_count'} <= set(meta['files'][0])
    store = jazzy_typestore()
    for entry in meta['topics_with_message_count']:
        tm = entry['topic_metadata']
        assert TOPIC_REQUIRED <= set(tm)
        assert tm['type_description_hash'] == store.hash_rihs01(tm['type'])
        assert tm['offered_qos_profiles'] and QOS_REQUIRED <= set(tm['offered_qos_profiles'][0])
    assert sum(e['message_count'] for e in meta['topics_with_message_count']) == \
        meta['message_count']


def test_fixture_opens_with_the_mcap_library_and_counts_agree():
    with (FIXTURE / 'tiny.mcap').open('rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        topics = {c.id: c.topic for c in summary.channels.values()}
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
            assert 'reliability' in ch.metadata['offered_qos_profiles']
        raw = Counter(topics[m.channel_id] for _, _, m in reader.iter_messages())
    with (FIXTURE / 'tiny.mcap').open('rb') as f:  # record by record, summary unused
        stream = Counter(
            r.channel_id for r in StreamReader(f).records if type(r).__name__ == 'Message'
        )
    assert sum(stream.values()) == sum(raw.values())
    info = info_dict(FIXTURE, metrics=False)
    assert info['message_count'] == sum(raw.values()) == summary.statistics.message_count
    assert {t['name']: t['count'] for t in info['topics']} == dict(raw)
    ours = Counter(topic for topic, _, _ in read_messages(FIXTURE, raw=True))
    assert ours == raw


def test_round_trip_with_rosbags_and_mcap(tmp_path):
    path = tmp_path / 'strings'
    _write_strings(path, 250, flush_every=50)
    store = jazzy_typestore()
    got = [(t, m.data, ts) for t, m, ts in read_messages(path)]
    assert got == [('/chatter', f'msg {i}', 1_000_000 * (i + 1)) for i in range(250)]
    with (path / 'strings.mcap').open('rb') as f:
        reader = make_reader(f)
        msgs = list(reader.iter_messages())
        assert len(reader.get_summary().chunk_indexes) == 5  # one per flush
    assert [store.deserialize_cdr(m.data, STRING).data for _, _, m in msgs] == \
        [f'msg {i}' for i in range(250)]
    assert bag_summary(path).custom_data['k'] == 'v'
    # a single .mcap opens too (no metadata.yaml needed)
    assert sum(1 for _ in read_messages(path / 'strings.mcap')) == 250


def test_flush_writes_a_chunk_after_the_flush_period(tmp_path):
    path = tmp_path / 'timed'
    bag = BagWriter(path, flush_period_s=0.0)  # every write is "overdue"
    bag.add_topic('/chatter', STRING)
    mcap = path / 'timed.mcap'
    bag.write('/chatter', _string('a'), 1)
    size1 = mcap.stat().st_size
    bag.write('/chatter', _string('b'), 2)
    assert mcap.stat().st_size > size1 > 0  # both messages are on disk before close
    bag.close()


def test_reindex_recovers_every_complete_chunk(tmp_path):
    path = tmp_path / 'killed'
    sizes = _write_strings(path, 500, flush_every=100)
    mcap = path / 'killed.mcap'
    (path / 'metadata.yaml').unlink()
    data = mcap.read_bytes()
    cut = sizes[2] + 40  # inside the 4th chunk record (its message index follows it)
    mcap.write_bytes(data[:cut])
    result = reindex(path)
    assert result.recovered == 300 and not result.complete
    assert result.per_topic == {'/chatter': 300}
    assert result.backup == tmp_path / 'killed.orig'
    got = [m.data for _, m, _ in read_messages(path)]
    assert got == [f'msg {i}' for i in range(300)]
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 300 and meta['custom_data']['ppc_ros.reindexed_from']


def test_reindex_cli_reports_recovered_count_and_keeps_qos(tmp_path, capsys):
    path = tmp_path / 'nometa'
    shutil.copytree(FIXTURE, path)
    (path / 'nometa.mcap').unlink(missing_ok=True)
    (path / 'tiny.mcap').rename(path / 'nometa.mcap')
    (path / 'metadata.yaml').unlink()
    out = tmp_path / 'fixed'
    assert cli_main(['reindex', str(path), '-o', str(out)]) == 0
    text = capsys.readouterr().out
    total = bag_summary(FIXTURE).message_count
    assert f'recovered {total} messages' in text and 'complete' in text
    fixed = bag_summary(out)
    want = bag_summary(FIXTURE)
    for name, meta in want.topics.items():
        assert fixed.topics[name].count == meta.count
        assert fixed.topics[name].qos == meta.qos
        assert fixed.topics[name].type_hash == meta.type_hash


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ppc_ros.bags.cli', *args],
                          capture_output=True, text=True, timeout=120)


def _assert_one_line_error(proc, *needles):
    assert proc.returncode != 0
    err = proc.stderr.strip()
    assert '\n' not in err and 'Traceback' not in err, err
    assert err.startswith('ppc-bag: error: ')
    for n in needles:
        assert n in err, err


def test_bad_inputs_are_one_line_errors(tmp_path):
    _assert_one_line_error(_cli('info', str(tmp_path)), str(tmp_path), 'not a bag')
    _assert_one_line_error(_cli('info', str(tmp_path / 'nope')), 'no such file')
    # truncated: metadata intact, MCAP cut in half (no footer, partial chunk)
    trunc = tmp_path / 'trunc'
    shutil.copytree(FIXTURE, trunc)
    data = (trunc / 'tiny.mcap').read_bytes()
    (trunc / 'tiny.mcap').write_bytes(data[: len(data) // 2])
    fix = f'ppc-bag reindex {trunc}'  # the error says how to recover
    _assert_one_line_error(_cli('info', str(trunc)), str(trunc), fix)
    _assert_one_line_error(_cli('plot', str(trunc), '-o', str(tmp_path / 'p')), str(trunc), fix)
    # corrupted: bytes of the compressed chunk overwritten
    bad = tmp_path / 'corrupt'
    shutil.copytree(FIXTURE, bad)
    blob = bytearray((bad / 'tiny.mcap').read_bytes())
    blob[2000:6000] = b'\xff' * 4000
    (bad / 'tiny.mcap').write_bytes(bytes(blob))
    _assert_one_line_error(_cli('export', str(bad), '-o', str(tmp_path / 'c')), str(bad),
                           f'ppc-bag reindex {bad}')
    # not an MCAP at all
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file' * 100)
    _assert_one_line_error(_cli('info', str(junk)), str(junk))
    _assert_one_line_error(_cli('reindex', str(junk)), str(junk), 'not an MCAP file')
    # missing metadata.yaml: points at reindex
    nometa = tmp_path / 'nometa'
    shutil.copytree(FIXTURE, nometa)
    (nometa / 'metadata.yaml').unlink()
    _assert_one_line_error(_cli('info', str(nometa)), 'metadata.yaml', 'reindex')
    # empty bag
    empty = tmp_path / 'empty'
    with BagWriter(empty) as bag:
        bag.add_topic('/chatter', STRING)
    _assert_one_line_error(_cli('info', str(empty)), str(empty), 'empty')


def test_unknown_types_are_skipped_with_a_warning(tmp_path):
    path = tmp_path / 'custom'
    with BagWriter(path) as bag:
        bag.add_topic('/mine', 'my_pkg/msg/Thing', msgdef='float64 x\n',
                      type_hash='RIHS01_' + '1' * 64)
        bag.add_topic('/chatter', STRING)
        bag.write('/mine', b'\x00\x01\x00\x00' + np.float64(1.5).tobytes(), 1)
        bag.write('/chatter', _string('hi'), 2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        got = [(t, m.data) for t, m, _ in read_messages(path)]
    assert got == [('/chatter', 'hi')]
    assert [w.category for w in caught] == [UnknownTypeWarning]
    assert 'my_pkg/msg/Thing' in str(caught[0].message)
    proc = _cli('export', str(path), '-o', str(tmp_path / 'csv'))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count('warning:') == 1 and 'my_pkg/msg/Thing' in proc.stderr
    with pytest.raises(BagError, match='unknown message type'):
        with BagWriter(tmp_path / 'x') as bag:
            bag.add_topic('/y', 'my_pkg/msg/Other')


def test_info_json_matches_raw_counts_and_has_metrics():
    proc = _cli('info', str(FIXTURE), '--json')
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    with (FIXTURE / 'tiny.mcap').open('rb') as f:
        n = sum(1 for r in StreamReader(f).records if type(r).__name__ == 'Message')
    assert d['message_count'] == n == sum(t['count'] for t in d['topics'])
    odom = next(t for t in d['topics'] if t['name'] == '/odom')
    assert odom['type'] == 'nav_msgs/msg/Odometry' and odom['rate_hz'] == pytest.approx(100.0)
    assert odom['qos'][0]['reliability'] == 'reliable'
    assert d['metrics']['reached_goal'] is True and d['metrics']['collision'] is False
    text = _cli('info', str(FIXTURE))
    assert text.returncode == 0
    for needle in ('Files:', 'Bag size:', 'Storage id:', 'Duration:', 'Start:', 'End:',
                   'Messages:', 'Topic: /odom', 'Run metrics', 'min_clearance_m'):
        assert needle in text.stdout


def test_newest_messages_are_the_last_second_newest_first():
    from ppc_ros.bags.reader import newest_messages

    summary = bag_summary(FIXTURE)
    everything = [(raw, t) for _, raw, t in read_messages(FIXTURE, topics=['/wheel_torque'],
                                                          raw=True)]
    tail = newest_messages(summary, '/wheel_torque', window_ns=10**9)
    newest = everything[-1][1]
    want = [(bytes(raw), t) for raw, t in everything if t >= newest - 10**9][::-1]
    assert [(bytes(raw), t) for raw, t in tail] == want
    assert len(want) == 101  # 100 Hz: the last second and its first sample
    assert newest_messages(summary, '/no_such_topic') == []
