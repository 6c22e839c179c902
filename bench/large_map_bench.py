"""Speed of the large-map mission (issue #19): in-process, on the lockstep graph, re-plans.

* ``ppc-sim``: ``ppc_ros.sim.simulate('large_map')`` twice in one process — the first run
  includes loading the map, the cost layer and the compiled kernels — reporting wall time
  over sim time (target ≤ 0.1, i.e. at least 10× faster than real time) and the mission's
  set-up time (map, cost layer, three cost-to-go fields);
* the global re-plans of that run: trigger and latency (wall time of the tick that
  re-planned: blocking test, drawing, the PPQ field re-solved, the descent);
* with ``--graph``: ``ppc-graph --scenario large_map --lockstep`` (six nodes), its wall
  time over sim time.

    .venv/bin/python bench/large_map_bench.py [--graph]   # writes bench/results/large_map.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def sim_runs(n: int = 2) -> list[dict]:
    """``n`` in-process runs of large_map: wall/sim ratio, set-up and re-plans of each."""
    from ppc_ros.sim import simulate

    rows = []
    for k in range(n):
        t0 = time.perf_counter()
        res = simulate('large_map')
        wall = time.perf_counter() - t0
        s = res.summary
        rows.append({
            'run': 'first (fresh process)' if k == 0 else 'warm',
            'wall_s': wall, 'sim_s': s['sim_time_s'], 'ratio': wall / s['sim_time_s'],
            'reached_goal': s['reached_goal'], 'collision': s['collision'],
            'setup_s': s['route']['setup_time_s'],
            'replans': [{'t_s': e['t_s'], 'reason': e['reason'],
                         'latency_ms': e['latency_ms']} for e in s['route']['replan_events']],
        })
    return rows


def graph_run() -> dict:
    """One lockstep graph run of large_map: wall over sim time of the loop."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, '-m', 'ppc_ros.tools.graph', '--scenario',
                               'large_map', '--lockstep', '--json', '--bag-dir', tmp],
                              capture_output=True, text=True, env=env, timeout=3600)
        total = time.perf_counter() - t0
    if proc.returncode != 0:
        return {'error': proc.stderr[-2000:]}
    s = json.loads(proc.stdout)
    return {'wall_s': s['wall_time_s'], 'sim_s': s['sim_time_s'],
            'ratio': s['wall_time_s'] / s['sim_time_s'], 'command_wall_s': total,
            'reached_goal': s['reached_goal'], 'collision': s['collision']}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--graph', action='store_true', help='also run the lockstep graph')
    ap.add_argument('--output', default=str(ROOT / 'bench' / 'results' / 'large_map.json'))
    args = ap.parse_args(argv)
    rows = sim_runs()
    print('== ppc-sim large_map (wall / sim; target <= 0.1) ==')
    for r in rows:
        print(f'{r["run"]:22s} wall {r["wall_s"]:7.2f} s  sim {r["sim_s"]:7.2f} s  '
              f'ratio {r["ratio"]:.3f}  set-up {r["setup_s"]:.2f} s  goal {r["reached_goal"]}'
              f'  collision {r["collision"]}')
    print('== global re-plans (warm run) ==')
    for e in rows[-1]['replans']:
        print(f't = {e["t_s"]:7.2f} s  {e["reason"]:20s} latency {e["latency_ms"]:7.1f} ms')
    result = {'command': 'bench/large_map_bench.py' + (' --graph' if args.graph else ''),
              'machine': platform.platform(), 'python': platform.python_version(),
              'load_average': os.getloadavg(), 'sim': rows}
    if args.graph:
        g = graph_run()
        result['graph'] = g
        if 'error' in g:
            print('graph run failed:\n' + g['error'])
        else:
            print(f'== ppc-graph --lockstep large_map ==\nwall {g["wall_s"]:.2f} s  sim '
                  f'{g["sim_s"]:.2f} s  ratio {g["ratio"]:.3f}  goal {g["reached_goal"]}  '
                  f'collision {g["collision"]}')
    Path(args.output).write_text(json.dumps(result, indent=2) + '\n')
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
