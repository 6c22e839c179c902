"""Parking acceptance grid (issue #16 §2): park at the goal from rest anywhere near it.

Usage::

    .venv/bin/python bench/parking_grid.py [--jobs J] [--disturbance none|default|both]
        [--distances 0.05,0.1,0.2,0.5,1] [--set section.key=value ...]
        [--out bench/results/parking_grid.json]

Cells: the robot starts at rest at distance d from the goal (0, 0, 0), at bearing β (the
start position is d·(cos β, sin β) in the goal frame) and with heading h relative to the
goal heading; β and h every 45°, no obstacles, no workspace: 5 × 8 × 8 = 320 cells per
disturbance case. A cell parks when ``ppc_ros.sim.simulate`` stops at the goal (within the
case's tolerance, parked on the wheels) before the time limit. Without disturbance the
tolerance is 2 cm / 0.02 rad, with the default disturbance (the scenario schema's default
profile) 5 cm / 0.05 rad. Prints, per case and distance: cells parked, the worst final
errors and the time to park (median / max); writes every cell to the JSON file.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DISTANCES = (0.05, 0.1, 0.2, 0.5, 1.0)
BEARINGS_DEG = tuple(range(0, 360, 45))
HEADINGS_DEG = tuple(range(0, 360, 45))
TIME_LIMIT_S = 40.0
# disturbance case -> (scenario disturbance spec or None for the default, tolerance m, rad)
CASES = {
    'none': ({'profile': 'none'}, 0.02, 0.02),
    'default': (None, 0.05, 0.05),
}


def grid(distances=DISTANCES) -> list[tuple[float, int, int]]:
    """Every (distance m, bearing deg, heading deg) cell."""
    return [(d, b, h) for d in distances for b in BEARINGS_DEG for h in HEADINGS_DEG]


def cell_scenario(distance: float, bearing_deg: float, heading_deg: float, case: str,
                  time_limit_s: float = TIME_LIMIT_S):
    """The validated scenario of one cell (goal at the origin, heading 0)."""
    from ppc_ros.scenario import validate_scenario_dict

    spec, tol_p, tol_h = CASES[case]
    b = math.radians(bearing_deg)
    data: dict[str, Any] = {
        'name': f'park_{case}_{distance:g}_{bearing_deg:g}_{heading_deg:g}',
        'start': {'x': distance * math.cos(b), 'y': distance * math.sin(b),
                  'theta_deg': float(heading_deg)},
        'goal': {'x': 0.0, 'y': 0.0, 'theta_deg': 0.0},
        'obstacles': [],
        'time_limit_s': time_limit_s,
        'goal_tolerance': {'position_m': tol_p, 'heading_rad': tol_h},
    }
    if spec is not None:
        data['disturbance'] = spec
    return validate_scenario_dict(data, data['name'])


def run_cell(args: tuple) -> dict:
    """Simulate one cell: (distance, bearing, heading, case, overrides, settle) → result row.

    ``settle`` > 0 (s): a parked cell runs again without the stop at the goal until
    settle seconds after parking; the row then also holds the largest position and heading
    errors over that window and those at its end (the loop is deterministic: the same run
    up to parking).
    """
    distance, bearing, heading, case, overrides, settle = args
    import numpy as np

    from ppc_ros.geometry import wrap_angles
    from ppc_ros.sim import simulate

    sc = cell_scenario(distance, bearing, heading, case)
    r = simulate(sc, overrides)
    s = r.summary
    row = {'case': case, 'distance_m': distance, 'bearing_deg': bearing,
           'heading_deg': heading, 'parked': bool(s['reached_goal']),
           'time_to_park_s': s['time_to_goal_s'],
           'final_position_error_m': s['final_position_error_m'],
           'final_heading_error_rad': s['final_heading_error_rad']}
    if settle > 0.0 and row['parked']:
        t_park = float(s['time_to_goal_s'])
        more = simulate(sc, {**overrides, 'sim.stop_at_goal': False,
                             'time_limit_s': t_park + settle})
        t = more.arrays['t']
        pose = more.arrays['pose'][t >= t_park - 1e-9]
        row['settle_max_position_error_m'] = float(np.max(np.hypot(pose[:, 0], pose[:, 1])))
        heading = np.abs(wrap_angles(pose[:, 2]))
        row['settle_max_heading_error_rad'] = float(np.max(heading))
        row['settled_position_error_m'] = float(np.hypot(pose[-1, 0], pose[-1, 1]))
        row['settled_heading_error_rad'] = float(heading[-1])
    return row


def table(rows: list[dict]) -> list[str]:
    """Per case and distance: parked / cells, worst final errors, time to park median / max."""
    lines = [f'{"case":8s} {"d (m)":>6s} {"parked":>8s} {"worst pos (m)":>14s} '
             f'{"worst head (rad)":>17s} {"t median (s)":>13s} {"t max (s)":>10s}']
    for case in CASES:
        for d in sorted({r['distance_m'] for r in rows if r['case'] == case}):
            cell = [r for r in rows if r['case'] == case and r['distance_m'] == d]
            times = [r['time_to_park_s'] for r in cell if r['parked']]
            med = f'{statistics.median(times):.2f}' if times else '-'
            tmax = f'{max(times):.2f}' if times else '-'
            lines.append(f'{case:8s} {d:6.2f} {sum(r["parked"] for r in cell):4d}/{len(cell):<3d} '
                         f'{max(r["final_position_error_m"] for r in cell):14.4f} '
                         f'{max(abs(r["final_heading_error_rad"]) for r in cell):17.4f} '
                         f'{med:>13s} {tmax:>10s}')
    settled = [r for r in rows if 'settle_max_position_error_m' in r]
    if settled:
        lines.append('after parking (settle window): worst position '
                     f'{max(r["settle_max_position_error_m"] for r in settled):.4f} m, worst '
                     f'heading {max(r["settle_max_heading_error_rad"] for r in settled):.4f} rad '
                     f'over {len(settled)} cells; at its end '
                     f'{max(r["settled_position_error_m"] for r in settled):.4f} m, '
                     f'{max(r["settled_heading_error_rad"] for r in settled):.4f} rad')
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the grid; returns 0 when every cell parked, else 1."""
    from ppc_ros.tools.sim_cli import parse_set

    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--jobs', type=int, default=2, help='worker processes (default 2)')
    ap.add_argument('--disturbance', choices=('none', 'default', 'both'), default='both')
    ap.add_argument('--distances', default=','.join(f'{d:g}' for d in DISTANCES),
                    help='comma-separated start distances (m)')
    ap.add_argument('--settle', type=float, default=0.0,
                    help='also run each parked cell this long past parking (s) and report '
                         'the largest errors over that window')
    ap.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help='override, as ppc-sim --set')
    ap.add_argument('--out', type=Path, default=ROOT / 'bench/results/parking_grid.json')
    args = ap.parse_args(argv)
    overrides = parse_set(args.set)
    cases = list(CASES) if args.disturbance == 'both' else [args.disturbance]
    distances = tuple(float(v) for v in args.distances.split(','))
    work = [(d, b, h, case, overrides, args.settle)
            for case in cases for d, b, h in grid(distances)]
    wall0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(run_cell, work, chunksize=4))
    else:
        rows = [run_cell(w) for w in work]
    wall = time.perf_counter() - wall0
    for line in table(rows):
        print(line)
    misses = [r for r in rows if not r['parked']]
    for r in misses:
        print(f'MISS {r["case"]:8s} d {r["distance_m"]:.2f} bearing {r["bearing_deg"]:3d} '
              f'heading {r["heading_deg"]:3d}: {r["final_position_error_m"]:.4f} m '
              f'{r["final_heading_error_rad"]:+.4f} rad')
    print(f'parked {len(rows) - len(misses)}/{len(rows)} ({wall:.0f} s, {args.jobs} jobs)')
    command = ' '.join(['bench/parking_grid.py', *(sys.argv[1:] if argv is None else argv)])
    result = {'command': command, 'overrides': overrides, 'time_limit_s': TIME_LIMIT_S,
              'settle_s': args.settle,
              'tolerances': {c: {'position_m': CASES[c][1], 'heading_rad': CASES[c][2]}
                             for c in cases},
              'parked': len(rows) - len(misses), 'cells': len(rows), 'table': table(rows),
              'rows': rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + '\n')
    print(f'wrote {args.out}')
    return 0 if not misses else 1


if __name__ == '__main__':
    raise SystemExit(main())
