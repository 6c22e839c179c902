"""Benchmark ``ppc-bag info`` and ``ppc-bag plot`` on a 10-minute full-rate recording.

The bag is the synthetic fixture generator's output (``test/bags/make_fixture.py``)
stretched to ``--duration`` seconds at the graph's rates (100 Hz plant/controller topics
with /controller/reference, as the recorder keeps them; 10 Hz planner/obstacle topics).
Targets (issue #6): info ≤ 5 s, plot ≤ 20 s. Also timed: the metrics of a bag recorded
before /controller/reference existed (rebuilt from the plans; same bag, that topic left
out). Also compares the reader (rosbags + Jazzy typestore) with ``mcap`` raw records +
``rclpy.serialization.deserialize_message`` on every /odom message, as a ratio in the same
run.

Run: ``.venv/bin/python bench/bag_bench.py [--duration 600] [--keep DIR | --bag DIR]``;
writes ``bench/results/bag_bench.json``. ``--bag`` times an existing bag (one written with
``--keep``), so two versions of the code can be compared on the same bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test' / 'bags'))

from make_fixture import make_bag  # noqa: E402

from ppc_ros.bags.info import info_dict  # noqa: E402
from ppc_ros.bags.plot import plot_bag  # noqa: E402
from ppc_ros.bags.reader import read_messages  # noqa: E402
from ppc_ros.bags.series import METRIC_TOPICS, load_bag_data  # noqa: E402
from ppc_ros.metrics import compute_summary  # noqa: E402


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t0, out


def _read_rosbags(bag: Path) -> int:
    n = 0
    for _, msg, _ in read_messages(bag, topics=['/odom']):
        n += msg.pose.pose.position.x is not None
    return n


def _metrics_from_plans(bag: Path) -> dict:
    topics = [t for t in METRIC_TOPICS if t != '/controller/reference']
    return compute_summary(load_bag_data(bag, topics=topics).run_series())


def _read_rclpy(bag: Path) -> int:
    from mcap.reader import make_reader
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    n = 0
    with next(bag.glob('*.mcap')).open('rb') as f:
        for _, _, m in make_reader(f).iter_messages(topics=['/odom']):
            msg = deserialize_message(m.data, Odometry)
            n += msg.pose.pose.position.x is not None
    return n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=600.0, help='bag length (s)')
    ap.add_argument('--keep', default=None, help='write the bag here and keep it')
    ap.add_argument('--bag', default=None, help='time this existing bag (no generation)')
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix='bag_bench_'))
    bag = Path(args.bag or args.keep or tmp / 'run')
    try:
        gen_s = None
        if args.bag is None:
            gen_s, _ = _timed(make_bag, bag, args.duration, tracked_reference=True)
        info_s, info = _timed(info_dict, bag)
        info_nometrics_s, _ = _timed(info_dict, bag, metrics=False)
        from_plans_s, _ = _timed(_metrics_from_plans, bag)
        plot_s, files = _timed(plot_bag, bag, tmp / 'plots')
        rosbags_s, n1 = _timed(_read_rosbags, bag)
        try:
            rclpy_s, n2 = _timed(_read_rclpy, bag)
        except ImportError:
            rclpy_s, n2 = None, None
        result = {
            'bench': 'bag_bench',
            'command': ' '.join(['.venv/bin/python', 'bench/bag_bench.py', *sys.argv[1:]]),
            'machine': f'{platform.machine()}, {os.cpu_count()} cores (shared)',
            'bag_duration_s': info['duration_s'],
            'bag_messages': info['message_count'],
            'bag_size_mib': info['size_bytes'] / 2**20,
            'generate_s': gen_s,
            'info_s': info_s,
            'info_without_metrics_s': info_nometrics_s,
            'metrics_from_plans_s': from_plans_s,
            'plot_s': plot_s,
            'plot_files': len(files),
            'targets': {'info_s': 5.0, 'plot_s': 20.0},
            'odom_messages': n1,
            'read_odom_rosbags_s': rosbags_s,
            'read_odom_mcap_rclpy_s': rclpy_s,
            'rclpy_over_rosbags': None if rclpy_s is None else rclpy_s / rosbags_s,
        }
        assert n2 in (None, n1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(json.dumps(result, indent=2))
    out = ROOT / 'bench' / 'results' / 'bag_bench.json'
    out.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
