"""In-process loop speed: ``ppc_ros.sim.run_scenario`` warm and as a fresh process's first run.

Usage::

    ./dev python bench/inproc_bench.py [--scenario paper_linear] [--rounds 3] [--repeat 5]
        [--fresh 3] [--base DIR] [--out bench/results/inproc_bench.json]

Every sample is a child ``python -c`` with ``PYTHONPATH=<tree>`` (this checkout, and with
``--base`` a second tree, e.g. ``git archive <commit> | tar -x -C DIR``), so both trees run
on the same interpreter and packages. Per round and tree:

* warm: one child runs the scenario once (warm-up), then ``--repeat`` times; the best of
  those is the round's warm time;
* fresh: ``--fresh`` children each time ``import ppc_ros.sim`` and then the first
  ``run_scenario`` call (numba kernels loaded from the on-disk cache inside it; numba's own
  start-up included), and the whole child from the parent (interpreter start included);
* primed: ``--fresh`` more children time numba's own start-up apart (the first call of one
  tiny cached kernel) and then the first run.

The trees alternate within each round, so a busy host slows both alike; the ratios
(base / this) are per round, of wall and of CPU time (``time.process_time``, less moved by
other processes on the host). Children write and use cached byte code, as an ordinary run
does (``PYTHONDONTWRITEBYTECODE`` is dropped for them). Before timing, each tree runs once
to fill its numba and byte-code caches. Speed = simulated seconds / wall seconds ("× real time").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
TARGETS = {'warm_speed': 150.0, 'first_run_speed': 75.0}

_WARM = '''
import json, time
from ppc_ros.sim import run_scenario
s = run_scenario({scenario!r})
walls, cpus = [], []
for _ in range({repeat}):
    c0, t0 = time.process_time(), time.perf_counter()
    s = run_scenario({scenario!r})
    walls.append(time.perf_counter() - t0)
    cpus.append(time.process_time() - c0)
print(json.dumps({{'walls': walls, 'cpus': cpus, 'sim_time_s': s['sim_time_s']}}))
'''

_FRESH = '''
import json, time
t0 = time.perf_counter()
from ppc_ros.sim import run_scenario
t1 = time.perf_counter()
s = run_scenario({scenario!r})
t2 = time.perf_counter()
print(json.dumps({{'import_s': t1 - t0, 'first_run_s': t2 - t1, 'sim_time_s': s['sim_time_s']}}))
'''

# numba's own start-up (its first call of any cached kernel loads its registries and, through
# its BLAS check, scipy.linalg) timed apart: one tiny cached kernel first, then the run
_PRIMED = '''
import json, time
import numpy as np
from ppc_ros.sim import run_scenario
from ppc_ros.finite import all_finite
t0 = time.perf_counter()
all_finite(np.zeros(1))
t1 = time.perf_counter()
s = run_scenario({scenario!r})
t2 = time.perf_counter()
print(json.dumps({{'numba_start_s': t1 - t0, 'first_run_s': t2 - t1}}))
'''


def child(tree: Path, code: str, timeout_s: float = 900.0) -> tuple[dict, float]:
    """Run ``code`` in a fresh interpreter on ``tree``; (its JSON line, its wall time in s)."""
    env = dict(os.environ, PYTHONPATH=str(tree), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('PYTHONDONTWRITEBYTECODE', None)  # byte code cached on disk, as an ordinary run has
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, '-c', code], env=env, cwd='/', capture_output=True,
                          text=True, timeout=timeout_s, check=False)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f'{tree}: child failed ({done.returncode}):\n{done.stderr[-2000:]}')
    return json.loads(done.stdout.strip().splitlines()[-1]), wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='paper_linear')
    parser.add_argument('--rounds', type=int, default=3, help='interleaved rounds')
    parser.add_argument('--repeat', type=int, default=5, help='warm runs per child (best kept)')
    parser.add_argument('--fresh', type=int, default=3, help='fresh children per round and tree')
    parser.add_argument('--base', default=None, help='a second tree to time side by side')
    parser.add_argument('--out', default=str(HERE / 'results' / 'inproc_bench.json'))
    args = parser.parse_args(argv)

    trees = {'this': ROOT}
    if args.base:
        trees['base'] = Path(args.base).resolve()
    warm_code = _WARM.format(scenario=args.scenario, repeat=args.repeat)
    fresh_code = _FRESH.format(scenario=args.scenario)
    primed_code = _PRIMED.format(scenario=args.scenario)
    for name, tree in trees.items():  # fill each tree's numba cache before timing
        child(tree, fresh_code)
        print(f'{name}: cache warm ({tree})', flush=True)

    load_start = os.getloadavg()
    rounds = []
    sim_s = None
    for r in range(args.rounds):
        row: dict = {}
        for name, tree in trees.items():
            warm, _ = child(tree, warm_code)
            sim_s = warm['sim_time_s']
            fresh = [child(tree, fresh_code) for _ in range(args.fresh)]
            primed = [child(tree, primed_code)[0] for _ in range(args.fresh)]
            row[name] = {
                'warm_best_s': min(warm['walls']),
                'warm_walls_s': warm['walls'],
                'warm_best_cpu_s': min(warm['cpus']),
                'first_run_s': [f['first_run_s'] for f, _ in fresh],
                'import_s': [f['import_s'] for f, _ in fresh],
                'process_s': [w for _, w in fresh],
                'numba_start_s': [p['numba_start_s'] for p in primed],
                'first_run_after_numba_start_s': [p['first_run_s'] for p in primed],
            }
        if 'base' in row:
            row['ratio_warm_base_over_this'] = (row['base']['warm_best_s']
                                                / row['this']['warm_best_s'])
            row['ratio_warm_cpu_base_over_this'] = (row['base']['warm_best_cpu_s']
                                                    / row['this']['warm_best_cpu_s'])
            row['ratio_first_run_base_over_this'] = (median(row['base']['first_run_s'])
                                                     / median(row['this']['first_run_s']))
        rounds.append(row)
        print(f'round {r + 1}: ' + ', '.join(
            f'{n} warm {row[n]["warm_best_s"]:.3f} s ({sim_s / row[n]["warm_best_s"]:.0f}×, CPU '
            f'{row[n]["warm_best_cpu_s"]:.3f} s), '
            f'first run {median(row[n]["first_run_s"]):.3f} s '
            f'({sim_s / median(row[n]["first_run_s"]):.0f}×), import '
            f'{median(row[n]["import_s"]):.3f} s, numba start-up '
            f'{median(row[n]["numba_start_s"]):.3f} s, first run after it '
            f'{median(row[n]["first_run_after_numba_start_s"]):.3f} s' for n in trees),
            flush=True)

    def summary(name: str) -> dict:
        warm = min(row[name]['warm_best_s'] for row in rounds)
        warm_cpu = min(row[name]['warm_best_cpu_s'] for row in rounds)
        first = min(min(row[name]['first_run_s']) for row in rounds)
        first_med = median(v for row in rounds for v in row[name]['first_run_s'])
        imp = median(v for row in rounds for v in row[name]['import_s'])
        proc = median(v for row in rounds for v in row[name]['process_s'])
        numba_start = median(v for row in rounds for v in row[name]['numba_start_s'])
        primed = median(v for row in rounds for v in row[name]['first_run_after_numba_start_s'])
        return {
            'warm_best_s': warm,
            'warm_speed': sim_s / warm,
            'warm_us_per_step': warm / round(sim_s / 0.01) * 1e6,
            'warm_best_cpu_s': warm_cpu,
            'warm_cpu_speed': sim_s / warm_cpu,
            'first_run_best_s': first,
            'first_run_median_s': first_med,
            'first_run_speed': sim_s / first_med,
            'import_median_s': imp,
            'first_run_with_import_speed': sim_s / (first_med + imp),
            'process_median_s': proc,
            'numba_start_median_s': numba_start,
            'first_run_after_numba_start_median_s': primed,
            'first_run_after_numba_start_speed': sim_s / primed,
        }

    results = {
        'command': 'python bench/inproc_bench.py ' + ' '.join(argv if argv is not None
                                                             else sys.argv[1:]),
        'scenario': args.scenario,
        'sim_time_s': sim_s,
        'host': {'cpus': os.cpu_count(), 'machine': platform.machine(),
                 'python': platform.python_version(),
                 'load_avg_at_start': list(load_start), 'load_avg_at_end': list(os.getloadavg())},
        'targets': TARGETS,
        'this': summary('this'),
        'rounds': rounds,
    }
    if 'base' in trees:
        results['base'] = summary('base')
        results['base_tree'] = str(trees['base'])
        results['ratio_warm_base_over_this'] = [row['ratio_warm_base_over_this']
                                                for row in rounds]
        results['ratio_first_run_base_over_this'] = [row['ratio_first_run_base_over_this']
                                                     for row in rounds]
        results['ratio_warm_cpu_base_over_this'] = [row['ratio_warm_cpu_base_over_this']
                                                    for row in rounds]
    Path(args.out).write_text(json.dumps(results, indent=2) + '\n')
    s = results['this']
    print(f'this tree: warm {s["warm_best_s"]:.3f} s = {s["warm_speed"]:.0f}× real time '
          f'({s["warm_us_per_step"]:.0f} µs/step; target {TARGETS["warm_speed"]:g}×), first run '
          f'{s["first_run_median_s"]:.3f} s = {s["first_run_speed"]:.0f}× (target '
          f'{TARGETS["first_run_speed"]:g}×), import {s["import_median_s"]:.3f} s, numba '
          f'start-up {s["numba_start_median_s"]:.3f} s, first run after it '
          f'{s["first_run_after_numba_start_median_s"]:.3f} s = '
          f'{s["first_run_after_numba_start_speed"]:.0f}×; '
          f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
