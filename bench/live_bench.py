"""Cost of the live view: lockstep ``ppc-graph`` wall time with and without ``--live``.

Runs the same scenario (default paper_linear, to the goal) on the lockstep graph without and
with the live view, alternating (``--repeat`` pairs), and while the live run goes a real
Foxglove WebSocket client (``test/live_client.py``) is subscribed to every channel, as the
app would be. Reports per run the steady loop's wall time (``GraphRun.loop_wall_s``, first
state after t_0 to the end) and speed, the live node's CPU per step and the messages the
client decoded; and the ratio of the loop wall times (with / without). It also checks that
both runs have the same summary numbers (the lockstep run is deterministic).

Usage::

    python bench/live_bench.py [--scenario paper_linear] [--repeat 1]
        [--out bench/results/live_bench.json]

On a shared 2-core machine one pair is noisy (graph runs vary by tens of per cent from one
run to the next, docs/system.md): read the ratio as an order of magnitude, not a number.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import threading
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))  # the protocol client of the tests

DETERMINED = ('reached_goal', 'collision', 'min_clearance_m', 'time_to_goal_s',
              'final_position_error_m', 'final_heading_error_rad', 'tracking_error_m',
              'torque_saturation_fraction', 'sim_time_s')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _client(port: int, out: dict) -> None:
    """Connect (retrying), subscribe to everything, count decoded messages until closed."""
    from live_client import LiveClient

    try:
        client = LiveClient(f'ws://127.0.0.1:{port}', timeout_s=300)
        client.subscribe(client.channels)
        got = client.receive(lambda o: False, timeout_s=1800)
        client.close()
        out['messages'] = {topic: len(items) for topic, items in sorted(got.items())}
    except Exception as exc:  # noqa: BLE001 - reported in the results, the run goes on
        out['error'] = repr(exc)


def run_once(scenario: str, live: bool, bag_root: Path) -> dict:
    from ppc_ros.tools.graph.run import run_graph

    port = _free_port() if live else None
    seen: dict = {}
    thread = None
    if live:
        thread = threading.Thread(target=_client, args=(port, seen), daemon=True)
        thread.start()
    summary, info = run_graph(scenario, {}, mode='lockstep', bag_root=bag_root,
                              live_port=port)
    if thread is not None:
        thread.join(timeout=60)
    steps = max(info.loop_sim_s / 0.01, 1.0)
    cpu = info.cpu_s or {}
    return {
        'live': live,
        'loop_wall_s': info.loop_wall_s,
        'loop_sim_s': info.loop_sim_s,
        'speed_vs_real_time': info.loop_sim_s / max(info.loop_wall_s, 1e-9),
        'cpu_ms_per_step': {k: 1e3 * v / steps for k, v in sorted(cpu.items())},
        'cpu_ms_per_step_total': 1e3 * sum(cpu.values()) / steps,
        'client': seen if live else None,
        'summary': {k: summary[k] for k in DETERMINED},
        'bag': str(info.bag),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='paper_linear')
    parser.add_argument('--repeat', type=int, default=1, help='pairs of runs (default 1)')
    parser.add_argument('--bag-dir', default='/tmp/ppc_live_bench_bags')
    parser.add_argument('--out', default=str(HERE / 'results' / 'live_bench.json'))
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    commit = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'],
                            capture_output=True, text=True).stdout.strip()
    results = {
        'host': {'cpus': os.cpu_count(), 'machine': platform.machine(),
                 'load_avg_at_start': os.getloadavg()},
        'date': datetime.now(timezone.utc).isoformat(timespec='seconds'),
        'commit': commit, 'scenario': args.scenario, 'runs': [],
    }
    for _ in range(args.repeat):
        for live in (False, True):
            run = run_once(args.scenario, live, Path(args.bag_dir))
            results['runs'].append(run)
            print(f"{'live ' if live else 'plain'}: loop {run['loop_wall_s']:.2f} s wall for "
                  f"{run['loop_sim_s']:.2f} s sim ({run['speed_vs_real_time']:.1f}x), CPU "
                  f"{run['cpu_ms_per_step_total']:.2f} ms/step"
                  + (f", live node {run['cpu_ms_per_step'].get('live', 0):.3f} ms/step, "
                     f"client {sum((run['client'] or {}).get('messages', {}).values())} msgs"
                     if live else ''), flush=True)
    plain = [r for r in results['runs'] if not r['live']]
    live = [r for r in results['runs'] if r['live']]
    results['wall_ratio_live_over_plain'] = [
        b['loop_wall_s'] / a['loop_wall_s'] for a, b in zip(plain, live, strict=True)]
    results['same_summary'] = all(a['summary'] == b['summary']
                                  for a, b in zip(plain, live, strict=True))
    results['load_avg_at_end'] = os.getloadavg()
    print(f"wall ratio (live / plain): "
          f"{', '.join(f'{r:.2f}' for r in results['wall_ratio_live_over_plain'])}; "
          f"same summary: {results['same_summary']}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + '\n')
    print(out)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
