"""Planner solve time against the number of moving obstacles (issue #20, item 5).

For M = 0, 5, 10, 25, 50 moving obstacles and horizons N = 19 and 50, one closed-loop run
of ``ppc_ros.sim.simulate`` (the shipped planner settings with their wall-time budget, as
the planner node runs: ``sim.deterministic=false``) on a seeded
scenario: start (0, 0) → goal (6, 6), M linear obstacles of radius 0.2 m at 0.1–0.3 m/s
whose straight paths cross the start–goal diagonal at random points and times, none within
1 m of the start or the goal at t = 0. Reported per cell: median, p90 and max of the
planner's solve times over the run, the share of plans the budget cut short (status
``time_limit``, or a fallback after one) and of solves longer than the budget
(``time_budget_s``, 50 ms), and whether the goal was reached without collision (dense
crossing traffic may make the goal unreachable in the time limit: the solve times are the
point).

    .venv/bin/python bench/obstacle_count_bench.py    # writes bench/results/obstacle_count.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COUNTS = (0, 5, 10, 25, 50)
HORIZONS = (19, 50)


def scenario(count: int, horizon: int, seed: int) -> dict:
    """The scenario mapping of one cell (see the module docstring)."""
    rng = np.random.default_rng(seed)
    obstacles = []
    while len(obstacles) < count:
        s = rng.uniform(0.15, 0.85)  # where the path crosses the diagonal
        cross = np.array([6.0 * s, 6.0 * s])
        heading = rng.uniform(-math.pi, math.pi)
        speed = rng.uniform(0.1, 0.3)
        t_cross = rng.uniform(2.0, 30.0)  # when it is there
        start = cross - speed * t_cross * np.array([math.cos(heading), math.sin(heading)])
        if min(np.hypot(*start), np.hypot(*(start - 6.0))) < 1.0:
            continue
        obstacles.append({'id': len(obstacles) + 1, 'radius': 0.2, 'motion': {
            'type': 'linear', 'start': [float(v) for v in np.round(start, 3)],
            'heading_rad': float(round(heading, 4)), 'speed': float(round(speed, 3))}})
    return {'name': f'obstacles_{count}_N{horizon}', 'start': {'x': 0.0, 'y': 0.0},
            'goal': {'x': 6.0, 'y': 6.0, 'theta_deg': 45.0}, 'obstacles': obstacles,
            'time_limit_s': 60.0, 'disturbance': {'profile': 'paper'},
            'planner': {'horizon': horizon}}


def run_cell(count: int, horizon: int, seed: int) -> dict:
    from ppc_ros.planning import PlanStatus
    from ppc_ros.scenario import validate_scenario_dict
    from ppc_ros.sim import build, simulate

    sc = validate_scenario_dict(scenario(count, horizon, seed), f'obstacles_{count}')
    overrides = {'sim.deterministic': False}
    budget = build(sc, overrides).planner_settings.time_budget_s
    res = simulate(sc, overrides)
    ms = 1e3 * np.asarray(res.series.solve_time_s)
    solved = [d.solved for d in res.plans if d.solved is not None]
    cut = float(np.mean([p.status == PlanStatus.TIME_LIMIT for p in solved])) if solved else 0.0
    s = res.summary
    return {'obstacles': count, 'horizon': horizon, 'seed': seed, 'solves': int(ms.size),
            'median_ms': float(np.median(ms)), 'p90_ms': float(np.percentile(ms, 90)),
            'max_ms': float(ms.max()), 'budget_ms': 1e3 * budget,
            'over_budget': float(np.mean(ms > 1e3 * budget)), 'time_limited': cut,
            'reached_goal': s['reached_goal'], 'collision': s['collision'],
            'sim_time_s': s['sim_time_s']}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--output', default=str(ROOT / 'bench' / 'results' / 'obstacle_count.json'))
    args = ap.parse_args(argv)
    rows = []
    print(f'{"M":>3s} {"N":>3s} {"solves":>6s} {"median ms":>10s} {"p90 ms":>8s} {"max ms":>8s} '
          f'{"> budget":>9s} {"cut":>7s}  goal  collision')
    for horizon in HORIZONS:
        for count in COUNTS:
            r = run_cell(count, horizon, args.seed + count)
            rows.append(r)
            print(f'{count:3d} {horizon:3d} {r["solves"]:6d} {r["median_ms"]:10.3f} '
                  f'{r["p90_ms"]:8.3f} {r["max_ms"]:8.2f} {100 * r["over_budget"]:8.2f}% '
                  f'{100 * r["time_limited"]:6.2f}%  '
                  f'{str(r["reached_goal"]):5s} {r["collision"]}')
    result = {'command': 'bench/obstacle_count_bench.py', 'machine': platform.platform(),
              'python': platform.python_version(), 'load_average': os.getloadavg(),
              'rows': rows}
    Path(args.output).write_text(json.dumps(result, indent=2) + '\n')
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
