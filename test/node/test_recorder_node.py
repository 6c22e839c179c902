"""Recorder node: records every published message (bytes, order), exits cleanly, survives SIGKILL.

The fixture bag ``test/bags/tiny`` is published with ``ppc-bag play`` (real message types at
the graph's rates, here ×4) and recorded; the recording must hold exactly the fixture's bytes
per topic, in order.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest
import yaml

from ppc_ros.bags.reader import bag_summary, read_messages
from ppc_ros.bags.reindex import reindex
from ppc_ros.conversions.typestore import jazzy_typestore

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'


def _raw(path) -> dict[str, list[bytes]]:
    out = defaultdict(list)
    for topic, data, _ in read_messages(path, raw=True):
        out[topic].append(bytes(data))
    return dict(out)


def _recorder(out: Path, env: dict, *params: str) -> subprocess.Popen:
    args = [sys.executable, '-m', 'ppc_ros.nodes.recorder_node', '--ros-args',
            '-p', f'output:={out}']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def _play_cmd(*extra: str) -> list[str]:
    return [sys.executable, '-m', 'ppc_ros.bags.cli', 'play', str(FIXTURE),
            '--wait-subscribers', '60', *extra]


def _on_disk(mcap: Path) -> int:
    """Messages in the complete chunks of a bag still being written (no footer yet)."""
    from mcap.exceptions import McapError
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    n = 0
    if not mcap.exists():
        return 0
    with mcap.open('rb') as f:
        try:
            for rec in StreamReader(f).records:
                n += isinstance(rec, Message)
        except (McapError, EOFError, ValueError):
            pass
    return n


def _wait_on_disk(mcap: Path, expected: int, timeout: float = 60.0) -> int:
    """Wait (bounded) until the recorder has flushed ``expected`` messages.

    Under load it may still be draining its DDS queues when the player exits.
    """
    deadline = time.monotonic() + timeout
    n = _on_disk(mcap)
    while n < expected and time.monotonic() < deadline:
        time.sleep(0.25)
        n = _on_disk(mcap)
    return n


def _stop(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate(timeout=10)
        pytest.fail(f'recorder did not exit on signal {sig}:\n{out}')
    return proc.returncode, out


def test_help_lists_parameters(ros_env):
    proc = subprocess.run([sys.executable, '-m', 'ppc_ros.nodes.recorder_node', '--help'],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for name in ('output', 'topics', 'record_all', 'flush_period', 'robot_radius'):
        assert f'  {name} (' in proc.stdout


def test_existing_output_is_rejected(ros_env, tmp_path):
    proc = _recorder(tmp_path, ros_env)  # tmp_path exists
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    assert "parameter 'output'" in out and 'exists' in out


def test_records_every_message_at_4x_rate_and_closes_on_sigint(ros_env, tmp_path):
    out = tmp_path / 'rec'
    rec = _recorder(out, ros_env, 'scenario:=fixture_replay', 'robot_radius:=0.3')
    try:
        play = subprocess.run(_play_cmd('--rate', '4'), env=ros_env, capture_output=True,
                              text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        _wait_on_disk(out / 'rec.mcap', bag_summary(FIXTURE).message_count)
        code, log = _stop(rec, signal.SIGINT)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert code == 0, log
    want, got = _raw(FIXTURE), _raw(out)
    assert sorted(got) == sorted(want)
    for topic in want:
        assert len(got[topic]) == len(want[topic]), topic
        assert got[topic] == want[topic], f'{topic}: bytes or order differ'
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['custom_data']['ppc_ros.scenario'] == 'fixture_replay'
    store = jazzy_typestore()
    for entry in meta['topics_with_message_count']:
        tm = entry['topic_metadata']
        # the hash the publisher advertised equals the Jazzy definition's
        assert tm['type_description_hash'] == store.hash_rihs01(tm['type'])
        assert tm['offered_qos_profiles'], tm['name']
        durability = tm['offered_qos_profiles'][0]['durability']
        assert durability == ('transient_local' if tm['name'] == '/goal_pose' else 'volatile')


def test_sigterm_closes_the_bag(ros_env, tmp_path):
    out = tmp_path / 'rec'
    rec = _recorder(out, ros_env)
    try:
        play = subprocess.run(_play_cmd('--rate', '8', '--topics', '/odom', '/goal_pose'),
                              env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        _wait_on_disk(out / 'rec.mcap', 602)
        code, log = _stop(rec, signal.SIGTERM)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert code == 0, log
    summary = bag_summary(out)
    assert summary.topics['/odom'].count == 601
    assert summary.topics['/goal_pose'].count == 1


def test_sigkill_loses_at_most_about_a_second(ros_env, tmp_path):
    out = tmp_path / 'rec'
    rec = _recorder(out, ros_env, 'flush_period:=0.5')
    play = subprocess.Popen(_play_cmd(), env=ros_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        mcap = out / 'rec.mcap'
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size > 0):
            time.sleep(0.05)  # the first chunk reached the disk: playback is under way
        assert mcap.exists() and mcap.stat().st_size > 0, 'recorder never flushed'
        time.sleep(2.5)
        rec.kill()
        t_kill_ns = time.time_ns()
        rec.wait(timeout=10)
    finally:
        if rec.poll() is None:
            rec.kill()
        play.wait(timeout=60)
    assert not (out / 'metadata.yaml').exists()
    result = reindex(out)
    assert result.recovered > 0 and not result.complete
    last_log = max(t for _, _, t in read_messages(out, raw=True))
    lost_s = (t_kill_ns - last_log) * 1e-9
    assert lost_s <= 1.0, f'lost the last {lost_s:.2f} s of messages'
    want, got = _raw(FIXTURE), _raw(out)
    assert sum(len(v) for v in got.values()) == result.recovered
    for topic, msgs in got.items():
        assert msgs == want[topic][: len(msgs)], f'{topic}: recovered messages differ'


def test_record_all_discovers_topics_and_adapts_to_best_effort(ros_env, tmp_path):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    out = tmp_path / 'rec'
    rec = _recorder(out, ros_env, 'topics:=[/odom]', 'record_all:=true',
                    'discovery_period:=0.1')
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('record_all_talker', context=context)
    try:
        pub = node.create_publisher(
            String, '/chatter', QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, 'recorder never subscribed to /chatter'
        time.sleep(0.5)  # matching is symmetric only after both sides discovered each other
        for i in range(50):
            pub.publish(String(data=f'hello {i}'))
            time.sleep(0.01)
        time.sleep(1.0)
        code, log = _stop(rec, signal.SIGINT)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        if rec.poll() is None:
            rec.kill()
    assert code == 0, log
    got = [m.data for _, m, _ in read_messages(out, topics=['/chatter'])]
    assert got == [f'hello {i}' for i in range(50)]
    meta = bag_summary(out).topics['/chatter']
    assert meta.qos[0]['reliability'] == 'best_effort'
    assert meta.type_hash == jazzy_typestore().hash_rihs01('std_msgs/msg/String')


def test_shipped_yaml_declares_every_parameter_with_its_default():
    from ppc_ros.nodes.recorder_node import PARAMS

    path = Path(__file__).resolve().parents[2] / 'config' / 'recorder.yaml'
    values = yaml.safe_load(path.read_text())['recorder']['ros__parameters']
    assert set(values) == {p.name for p in PARAMS}
    for p in PARAMS:
        assert values[p.name] == p.default, p.name


def test_params_file_and_default_output_name(ros_env, tmp_path):
    config = Path(__file__).resolve().parents[2] / 'config' / 'recorder.yaml'
    rec = subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.nodes.recorder_node', '--ros-args', '--params-file',
         str(config), '-p', 'scenario:=paper_linear'],
        env=ros_env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not list((tmp_path / 'bags').glob('paper_linear_*')):
            time.sleep(0.1)
        time.sleep(1.0)
        code, log = _stop(rec, signal.SIGINT)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert code == 0, log
    (bag,) = list((tmp_path / 'bags').glob('paper_linear_*'))
    assert (bag / 'metadata.yaml').exists()
    assert bag_summary(bag, allow_empty=True).custom_data['ppc_ros.scenario'] == 'paper_linear'


def test_a_clock_that_goes_back_holds_the_log_time(ros_env, tmp_path):
    """Time never goes back (docs/robustness.md): the log time holds, the bag stays in order."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from harness import NodeProcess, RosTestNode
    from rosgraph_msgs.msg import Clock

    from ppc_ros.conversions.time import stamp_to_ns
    from ppc_ros.conversions.trajectory import goal_msg

    out = tmp_path / 'rec'
    proc = NodeProcess('ppc_ros.nodes.recorder_node',
                       {'output': str(out), 'discovery_period': 0.05}, ros_env)
    tn = RosTestNode('recorder_clock_test')
    try:
        tn.publisher('/clock', Clock)
        tn.publisher('/goal_pose', PoseStamped)
        status = tn.collect('/recorder/status', DiagnosticArray)
        tn.wait_for_node(proc, ['/clock', '/goal_pose'], ['/recorder/status'])

        def at(t_ns: int) -> None:  # until the recorder's clock reads t_ns (its status stamp)
            status.clear()
            tn.wait_until(lambda: (tn.clock(t_ns) or True) and any(
                stamp_to_ns(m.header.stamp) == t_ns for m in status), 30.0, f'clock {t_ns}')

        def goal(x: float) -> None:  # published and recorded (the status counts it)
            tn.publish('/goal_pose', goal_msg(0, (x, 0.0, 0.0)))
            n = round(x)
            tn.wait_until(lambda: any(kv.key == '/goal_pose' and int(kv.value) >= n
                                      for m in status for kv in m.status[0].values),
                          30.0, f'goal {n} recorded')

        at(1_000_000_000)
        goal(1.0)
        at(500_000_000)  # back (the node clock follows /clock): the log time stays at 1 s
        goal(2.0)
        at(2_000_000_000)
        goal(3.0)
    finally:
        tn.close()
        code = proc.stop(signal.SIGINT)
    assert code == 0, proc.log()
    times = [t for _, _, t in read_messages(out, ['/goal_pose'], raw=True)]
    assert len(times) == 3
    assert times[0] >= 1_000_000_000 and times[1] >= times[0] and times[2] >= 2_000_000_000
    assert 'clock went back to 500000000 ns' in proc.log()
