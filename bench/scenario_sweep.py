"""Robustness of the in-process closed loop: every shipped scenario from perturbed starts.

Usage::

    .venv/bin/python bench/scenario_sweep.py [--offsets "0,0 0.05,0 ..."]
        [--set section.key=value ...] [--out bench/results/scenario_sweep.json]

Each run is ``ppc_ros.sim.simulate`` of a shipped small scenario with its start position
moved by (dx, dy) m (heading unchanged) and the ``--set`` overrides; it reports per run
whether the goal was reached without collision, the time to goal, the final errors and the
minimum clearance, and the totals (success count, collisions). The loop is deterministic,
so a run's outcome depends only on the code, the configs and the offsets.
"""

from __future__ import annotations

import argparse
import json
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


def main(argv: list[str] | None = None) -> int:
    """Run the sweep; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--offsets', default='0,0 0.05,0 0,0.05 -0.05,0.03 -0.05,0 0,-0.05 '
                                         '0.1,0.1 0.03,-0.08',
                    help='start offsets "dx,dy dx,dy ..." (m)')
    ap.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help='override, as ppc-sim --set')
    ap.add_argument('--out', type=Path, default=ROOT / 'bench/results/scenario_sweep.json')
    args = ap.parse_args(argv)
    overrides = parse_set(args.set)
    runs = []
    wall0 = time.perf_counter()
    for name in SCENARIOS:
        start = load_scenario(name).start
        for dx, dy in _offsets(args.offsets):
            moved = [float(start[0]) + dx, float(start[1]) + dy, float(start[2])]
            s = simulate(name, {**overrides, 'start': moved}).summary
            ok = bool(s['reached_goal'] and not s['collision'])
            runs.append({'scenario': name, 'offset_m': [dx, dy], 'success': ok,
                         'collision': bool(s['collision']),
                         'time_to_goal_s': s['time_to_goal_s'],
                         'final_position_error_m': s['final_position_error_m'],
                         'final_heading_error_rad': s['final_heading_error_rad'],
                         'min_clearance_m': s['min_clearance_m']})
            t = s['time_to_goal_s']
            print(f'{name:16s} ({dx:+.2f}, {dy:+.2f}) {"ok  " if ok else "MISS"} '
                  f'goal {"-" if t is None else f"{t:5.2f} s"}  err '
                  f'{s["final_position_error_m"]:.3f} m {s["final_heading_error_rad"]:.3f} rad'
                  f'  clearance {s["min_clearance_m"]:+.4f} m'
                  f'{"  COLLISION" if s["collision"] else ""}')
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
