"""Robustness of the in-process closed loop: every shipped scenario from perturbed starts.

Usage::

    .venv/bin/python bench/scenario_sweep.py [--offsets "0,0 0.05,0 ..."]
        [--set section.key=value ...] [--jobs J] [--out bench/results/scenario_sweep.json]

Each run is ``ppc_ros.sim.simulate`` of a shipped small scenario with its start position
moved by (dx, dy) m (heading unchanged) and the ``--set`` overrides; it reports per run
whether the goal was reached without collision, the time to goal, the final errors and the
minimum clearance, and the totals (success count, collisions). The loop is deterministic,
so a run's outcome depends only on the code, the configs and the offsets (``--jobs`` runs
them in worker processes; the results are the same as with one).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

from ppc_ros.scenario import load_scenario
from ppc_ros.sim import simulate
from ppc_ros.tools.sim_cli import parse_set

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ('paper_linear', 'paper_nonlinear', 'paper_static', 'crossing_traffic',
             'forced_reverse')


def _offsets(text: str) -> list[tuple[float, float]]:
    out = []
    for pair in text.split():
        dx, dy = (float(v) for v in pair.split(','))
        out.append((dx, dy))
    return out


def run_one(task: tuple[str, float, float, dict]) -> dict:
    """One sweep run: scenario ``name`` from its start moved by (dx, dy) m; the run's record."""
    name, dx, dy, overrides = task
    start = load_scenario(name).start
    moved = [float(start[0]) + dx, float(start[1]) + dy, float(start[2])]
    r = simulate(name, {**overrides, 'start': moved})
    s = r.summary
    ok = bool(s['reached_goal'] and not s['collision'])
    return {'scenario': name, 'offset_m': [dx, dy], 'success': ok,
            'collision': bool(s['collision']), 'stop_reason': r.stop_reason,
            'end_time_s': float(r.arrays['t'][-1]),
            'time_to_goal_s': s['time_to_goal_s'],
            'final_position_error_m': s['final_position_error_m'],
            'final_heading_error_rad': s['final_heading_error_rad'],
            'min_clearance_m': s['min_clearance_m']}


def main(argv: list[str] | None = None) -> int:
    """Run the sweep; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--offsets', default='0,0 0.05,0 0,0.05 -0.05,0.03 -0.05,0 0,-0.05 '
                                         '0.1,0.1 0.03,-0.08',
                    help='start offsets "dx,dy dx,dy ..." (m)')
    ap.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help='override, as ppc-sim --set')
    ap.add_argument('--jobs', type=int, default=1, help='worker processes (default 1)')
    ap.add_argument('--out', type=Path, default=ROOT / 'bench/results/scenario_sweep.json')
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f'--jobs must be >= 1, got {args.jobs}')
    overrides = parse_set(args.set)
    tasks = [(name, dx, dy, overrides) for name in SCENARIOS
             for dx, dy in _offsets(args.offsets)]
    wall0 = time.perf_counter()
    if args.jobs == 1:
        results = map(run_one, tasks)
        pool = None
    else:
        pool = multiprocessing.get_context('spawn').Pool(args.jobs)
        results = pool.imap(run_one, tasks)
    runs = []
    try:
        for run in results:
            runs.append(run)
            (dx, dy), t = run['offset_m'], run['time_to_goal_s']
            hit = f'  COLLISION at {run["end_time_s"]:.2f} s' if run['collision'] else ''
            print(f'{run["scenario"]:16s} ({dx:+.3f}, {dy:+.3f}) '
                  f'{"ok  " if run["success"] else "MISS"} '
                  f'goal {"-" if t is None else f"{t:5.2f} s"}  err '
                  f'{run["final_position_error_m"]:.3f} m '
                  f'{run["final_heading_error_rad"]:.3f} rad'
                  f'  clearance {run["min_clearance_m"]:+.4f} m'
                  f'{hit}',
                  flush=True)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    ok = sum(r['success'] for r in runs)
    collisions = sum(r['collision'] for r in runs)
    print(f'success {ok}/{len(runs)}, collisions {collisions} '
          f'({time.perf_counter() - wall0:.0f} s)')
    result = {'command': ' '.join(['bench/scenario_sweep.py', *(sys.argv[1:] if argv is None
                                                                else argv)]),
              'overrides': overrides, 'success': ok, 'runs_total': len(runs),
              'collisions': collisions, 'runs': runs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + '\n')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
