"""``ppc-stress``: random feasible scenarios through the in-process loop, in parallel.

Usage::

    ppc-stress --count 200 --seed 0 [--jobs 2] [--out DIR] [--horizon paper|14,19,...]

Exit code 0 when the goal rate is at least ``--goal-rate`` and no run collided; 1
otherwise; 2 on bad arguments.

Details: docs/stress.md, "Code notes".
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import shlex
import sys
import time
import traceback
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ppc_ros.errors import ConfigError
from ppc_ros.stress import GENERATOR_VERSION, StressSettings, generate_scenario, scenario_yaml

__all__ = ['classify', 'main', 'run_one']

PARKING_RADIUS = 0.5
"""m: a run that ends within this distance of the goal without reaching it is a parking miss."""
AT_REST_WINDOW_S = 0.5  # s, AT_REST_SPEED m/s and AT_REST_YAW_RATE rad/s: "hit at rest"
AT_REST_SPEED = 0.02
AT_REST_YAW_RATE = 0.05


# --------------------------------------------------------------------------------------------
# arguments


def _int_at_least(low: int):
    """argparse type: an integer >= ``low``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
        if value < low:
            raise argparse.ArgumentTypeError(f'must be >= {low}, got {value}')
        return value
    return parse


_positive_int = _int_at_least(1)
_seed = _int_at_least(0)


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f'must be in [0, 1], got {text}')
    return value


def _validated(**fields: Any) -> StressSettings:
    """StressSettings with ``fields`` (its checks, the one place of the ranges) for argparse."""
    try:
        return StressSettings(**fields)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _horizons(text: str) -> tuple[int, ...]:
    if text == 'paper':
        return ()
    try:
        values = tuple(int(v) for v in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected 'paper' or comma-separated integers, got {text!r}") from None
    return _validated(horizons=values).horizons


def _area(text: str) -> tuple[float, float, float, float]:
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'expected SIZE or X_MIN,X_MAX,Y_MIN,Y_MAX, got {text!r}') from None
    if len(values) == 1:
        values = [0.0, values[0], 0.0, values[0]]
    return _validated(area=values).area


def _obstacle_range(text: str) -> tuple[int, int]:
    try:
        lo, hi = (int(v) for v in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected MIN,MAX, got {text!r}') from None
    s = _validated(min_obstacles=lo, max_obstacles=hi)
    return s.min_obstacles, s.max_obstacles


_DEFAULT = StressSettings()
_DEFAULT_OBSTACLES = (_DEFAULT.min_obstacles, _DEFAULT.max_obstacles)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='ppc-stress', description='Random feasible scenarios '
                                'through the in-process loop, in parallel (docs/stress.md).',
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--count', type=_positive_int, default=200,
                   help='number of scenarios (default: %(default)s)')
    p.add_argument('--seed', type=_seed, default=0,
                   help='seed of the first scenario; scenario i has seed SEED+i '
                        '(default: %(default)s)')
    p.add_argument('--jobs', type=_positive_int, default=os.cpu_count() or 1,
                   help='worker processes (default: the core count, %(default)s)')
    p.add_argument('--out', type=Path, default=None,
                   help='directory for the YAML files and the report '
                        '(default: bags/stress-SEED)')
    p.add_argument('--horizon', type=_horizons, default=(), metavar='paper|N[,N...]',
                   help="planner horizons to draw from; 'paper' = 14 static-only, 19 "
                        'dynamic (default: paper)')
    p.add_argument('--area', type=_area, default=_DEFAULT.area,
                   metavar='SIZE|X_MIN,X_MAX,Y_MIN,Y_MAX',
                   help='area of the start and goal positions, m; SIZE = 0,SIZE,0,SIZE '
                        f'(default: {",".join(f"{v:g}" for v in _DEFAULT.area)})')
    p.add_argument('--obstacles', type=_obstacle_range, default=_DEFAULT_OBSTACLES,
                   metavar='MIN,MAX',
                   help=f'obstacle count range (default: {_DEFAULT.min_obstacles},'
                        f'{_DEFAULT.max_obstacles})')
    p.add_argument('--goal-rate', type=_fraction, default=0.98,
                   help='least goal rate for exit code 0 (default: %(default)s)')
    p.add_argument('--generate-only', action='store_true',
                   help='write the YAML files and exit without running them')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def _settings(args) -> StressSettings:
    return StressSettings(area=tuple(args.area), min_obstacles=args.obstacles[0],
                          max_obstacles=args.obstacles[1], horizons=tuple(args.horizon))


def _generator_options(args) -> list[str]:
    """The generator options that differ from the defaults (for the regenerate command)."""
    out = []
    if tuple(args.horizon):
        out += ['--horizon', ','.join(str(h) for h in args.horizon)]
    if tuple(args.area) != _DEFAULT.area:
        out += ['--area', ','.join(f'{v:g}' for v in args.area)]
    if tuple(args.obstacles) != _DEFAULT_OBSTACLES:
        out += ['--obstacles', f'{args.obstacles[0]},{args.obstacles[1]}']
    return out


# --------------------------------------------------------------------------------------------
# one scenario (runs in a worker)


def classify(summary: dict | None) -> str:
    """Outcome of one run: ``goal``, ``collision``, ``parking_miss``, ``timeout`` or ``error``.

    ``parking_miss``: no goal, no collision, ended within PARKING_RADIUS of the goal;
    ``timeout``: ended farther away; ``error``: the run raised (no summary).
    """
    if summary is None:
        return 'error'
    if summary.get('collision'):
        return 'collision'
    if summary.get('reached_goal'):
        return 'goal'
    err = summary.get('final_position_error_m')
    if err is not None and err <= PARKING_RADIUS:
        return 'parking_miss'
    return 'timeout'


def run_one(task: tuple[int, dict, str, bool]) -> dict:
    """Generate, write and (unless ``generate_only``) run the scenario of one seed.

    ``task`` = (seed, StressSettings.to_dict(), output directory, generate_only). Returns a
    record with the seed, YAML path, scenario facts, summary (or the error) and the run's
    planner solve times (ms).
    """
    seed, settings_dict, out_dir, generate_only = task
    record: dict[str, Any] = {'seed': seed, 'yaml': None, 'kind': 'error', 'summary': None,
                              'solve_ms': [], 'error': None}
    try:
        settings = StressSettings(**settings_dict)
        data = generate_scenario(seed, settings)
        path = Path(out_dir) / f'stress-{seed}.yaml'
        path.write_text(scenario_yaml(data), encoding='utf-8')
        record['yaml'] = str(path)
        record['facts'] = _facts(data)
        if generate_only:
            record['kind'] = 'generated'
            return record
        from ppc_ros.sim import run_scenario

        summary, series = run_scenario(str(path), return_series=True)
        record['summary'] = _plain(summary)
        record['solve_ms'] = [float(v) * 1e3 for v in np.asarray(series.solve_time_s)]
        record['kind'] = classify(summary)
        record['end'] = _end_state(series)
    except Exception:  # noqa: BLE001 - a failing scenario is a result, not the end of the run
        record['error'] = traceback.format_exc(limit=6)
        record['kind'] = 'error'
    return record


def _end_state(series) -> dict:
    """The robot's motion at the end of the run (for a collision: when it hit).

    ``speed_mps``: body v_x at the last sample (negative = reversing); ``at_rest``: |v_x|
    ≤ AT_REST_SPEED and |ω| ≤ AT_REST_YAW_RATE over the last AT_REST_WINDOW_S — a
    collision with the robot at rest is the generator's fault, not the planner's.
    """
    t = np.asarray(series.t)
    tw = np.asarray(series.twist)
    if not len(t):
        return {'speed_mps': None, 'at_rest': None}
    window = t >= t[-1] - AT_REST_WINDOW_S
    at_rest = bool(np.abs(tw[window, 0]).max() <= AT_REST_SPEED
                   and np.abs(tw[window, 2]).max() <= AT_REST_YAW_RATE)
    return {'speed_mps': float(tw[-1, 0]), 'at_rest': at_rest}


def _facts(data: dict) -> dict:
    kinds = Counter(ob['motion']['type'] for ob in data['obstacles'])
    start, goal = data['start'], data['goal']
    return {
        'distance_m': math.dist((start['x'], start['y']), (goal['x'], goal['y'])),
        'obstacles': len(data['obstacles']),
        'motions': dict(sorted(kinds.items())),
        'disturbance': data['disturbance']['profile'],
        'horizon': data['planner']['horizon'],
        'workspace': 'workspace' in data,
        'time_limit_s': data['time_limit_s'],
    }


def _plain(value: Any) -> Any:
    from ppc_ros.tools.sim_cli import jsonable

    return jsonable(value)


# --------------------------------------------------------------------------------------------
# the report


def _percentiles(values: Sequence[float], qs=(0, 5, 50, 95, 100)) -> list[float | None]:
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return [None] * len(qs)
    return [float(np.percentile(arr, q)) for q in qs]


def _stat_row(name: str, values, fmt: str = '{:8.3f}') -> str:
    cells = _percentiles(values)
    text = ''.join(f'{"—":>8s}' if c is None else fmt.format(c) for c in cells)
    return f'{name:<26s}{text}   n={len([v for v in values if v is not None])}'


def build_report(records: list[dict], args, settings: StressSettings, out_dir: Path,
                 wall_s: float) -> dict:
    """The report dict (what ``report.json`` holds)."""
    n = len(records)
    kinds = Counter(r['kind'] for r in records)
    goals = kinds.get('goal', 0)
    collisions = kinds.get('collision', 0)
    summaries = [r['summary'] for r in records if r['summary'] is not None]

    def column(key):
        return [s.get(key) for s in summaries]

    solve = [v for r in records for v in r['solve_ms']]
    goal_rate = goals / n if n else 0.0
    opts = _generator_options(args)
    failures = []
    for r in records:
        if r['kind'] == 'goal':
            continue
        s = r['summary'] or {}
        failures.append({
            'seed': r['seed'],
            'kind': r['kind'],
            'yaml': r['yaml'],
            'replay': f'ppc-sim --scenario {shlex.quote(str(r["yaml"]))} --json',
            'regenerate': shlex.join(['ppc-stress', '--count', '1', '--seed', str(r['seed']),
                                      *opts]),
            'final_position_error_m': s.get('final_position_error_m'),
            'final_heading_error_rad': s.get('final_heading_error_rad'),
            'min_clearance_m': s.get('min_clearance_m'),
            'sim_time_s': s.get('sim_time_s'),
            'facts': r.get('facts'),
            'end': r.get('end'),
            'error': r['error'],
        })
    by: dict[str, dict[str, list[int]]] = {'disturbance': {}, 'horizon': {}, 'obstacles': {}}
    for r in records:
        f = r.get('facts')
        if not f:
            continue
        for key, value in (('disturbance', f['disturbance']), ('horizon', f['horizon']),
                           ('obstacles', f['obstacles'])):
            cell = by[key].setdefault(str(value), [0, 0])
            cell[0] += r['kind'] == 'goal'
            cell[1] += 1
    return {
        'command': shlex.join(['ppc-stress', '--count', str(args.count), '--seed',
                               str(args.seed), '--jobs', str(args.jobs), *opts]),
        'generator_version': GENERATOR_VERSION,
        'settings': settings.to_dict(),
        'seeds': [args.seed, args.seed + args.count - 1],
        'out': str(out_dir),
        'count': n,
        'goals': goals,
        'goal_rate': goal_rate,
        'goal_rate_target': args.goal_rate,
        'collisions': collisions,
        'collisions_at_rest': sum(1 for r in records if r['kind'] == 'collision'
                                  and (r.get('end') or {}).get('at_rest')),
        'collisions_reversing': sum(1 for r in records if r['kind'] == 'collision'
                                    and ((r.get('end') or {}).get('speed_mps') or 0.0) < 0.0),
        'outcomes': {k: kinds.get(k, 0) for k in
                     ('goal', 'parking_miss', 'timeout', 'collision', 'error')},
        'targets_met': bool(goal_rate >= args.goal_rate and collisions == 0),
        'percentiles': [0, 5, 50, 95, 100],
        'min_clearance_m': _percentiles(column('min_clearance_m')),
        'time_to_goal_s': _percentiles(column('time_to_goal_s')),
        'final_position_error_m': _percentiles(column('final_position_error_m')),
        'final_heading_error_rad': _percentiles(column('final_heading_error_rad')),
        'solve_ms': dict(zip(('p50', 'p90', 'p99', 'max'),
                             _percentiles(solve, (50, 90, 99, 100)), strict=True)),
        'solves': len(solve),
        'by': by,
        'wall_time_s': wall_s,
        'failures': failures,
        'runs': [{k: v for k, v in r.items() if k != 'solve_ms'} for r in records],
    }


def format_report(rep: dict) -> str:
    """The stdout table."""
    n = rep['count']
    o = rep['outcomes']
    lines = [
        f'{rep["command"]}  ->  {rep["out"]}  ({rep["wall_time_s"]:.0f} s wall)',
        f'goal rate      {rep["goals"]}/{n} = {100.0 * rep["goal_rate"]:.1f} %   '
        f'(target >= {100.0 * rep["goal_rate_target"]:.0f} %)',
        f'collisions     {rep["collisions"]}   (target 0; reversing when hit: '
        f'{rep["collisions_reversing"]}, robot at rest when hit: {rep["collisions_at_rest"]})',
        f'outcomes       goal {o["goal"]}, parking miss {o["parking_miss"]}, timeout '
        f'{o["timeout"]}, collision {o["collision"]}, error {o["error"]}',
        f'{"":26s}{"min":>8s}{"p5":>8s}{"p50":>8s}{"p95":>8s}{"max":>8s}',
    ]
    runs = [r['summary'] for r in rep['runs'] if r['summary']]
    for key, label in (('min_clearance_m', 'min clearance (m)'),
                       ('time_to_goal_s', 'time to goal (s)'),
                       ('final_position_error_m', 'final position error (m)'),
                       ('final_heading_error_rad', 'final heading error (rad)')):
        lines.append(_stat_row(label, [s.get(key) for s in runs]))
    sm = rep['solve_ms']
    if sm['p50'] is not None:
        lines.append(f'planner solve (ms)        p50 {sm["p50"]:.3f}  p90 {sm["p90"]:.3f}  '
                     f'p99 {sm["p99"]:.3f}  max {sm["max"]:.1f}   n={rep["solves"]}')
    for key, cells in rep['by'].items():
        items = sorted(cells.items(), key=lambda kv: (len(kv[0]), kv[0]))
        lines.append(f'goals by {key:<12s}  ' + '  '.join(f'{k} {g}/{t}' for k, (g, t) in items))
    if rep['failures']:
        lines.append(f'failures ({len(rep["failures"])}):')
        for f in rep['failures']:
            err = f['final_position_error_m']
            hd = f['final_heading_error_rad']
            clr = f['min_clearance_m']
            end = f.get('end') or {}
            detail = ('' if err is None else f'  end {err:.3f} m {hd:.3f} rad') + (
                '' if clr is None else f'  clearance {clr:+.4f} m') + (
                '' if f['sim_time_s'] is None else f'  at {f["sim_time_s"]:.1f} s') + (
                '' if end.get('speed_mps') is None else f'  v {end["speed_mps"]:+.3f} m/s') + (
                '' if not end.get('at_rest') else
                '  HIT AT REST' if f['kind'] == 'collision' else '  stopped')
            lines.append(f'  seed {f["seed"]:<8d} {f["kind"]:<13s}{detail}')
            lines.append(f'    replay: {f["replay"]}')
            if f['error']:
                lines.append('    error: ' + f['error'].strip().splitlines()[-1])
    lines.append(f'targets {"met" if rep["targets_met"] else "NOT met"}')
    return '\n'.join(lines)


def write_figure(rep: dict, solve_ms: Sequence[float], path: Path) -> None:
    """The report figure (PNG), six panels.

    Minimum clearance, time to goal, time against start–goal distance, final position and
    heading errors (log axes) and the planner solve times (log axis, wall clock).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    runs = [r for r in rep['runs'] if r['summary']]
    fig = Figure(figsize=(15, 8))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3)
    colours = {'goal': 'tab:green', 'parking_miss': 'tab:orange', 'timeout': 'tab:purple',
               'collision': 'tab:red'}

    def log_bins(groups):
        lo = min(min(g) for g in groups)
        hi = max(max(g) for g in groups)
        return np.geomspace(lo, hi * 1.0001 if hi > lo else lo * 10.0, 30)

    def hist(ax, key, label, log=False):
        groups, names, cols = [], [], []
        for kind, col in colours.items():
            vals = [r['summary'][key] for r in runs if r['kind'] == kind
                    and r['summary'].get(key) is not None]
            if vals:
                groups.append(np.maximum(vals, 1e-4) if log else vals)
                names.append(f'{kind} ({len(vals)})')
                cols.append(col)
        if groups:
            ax.hist(groups, bins=log_bins(groups) if log else 30, stacked=True, color=cols,
                    label=names)
            ax.legend(fontsize=8)
        if log:
            ax.set_xscale('log')
        ax.set_xlabel(label)
        ax.set_ylabel('runs')

    hist(axes[0, 0], 'min_clearance_m', 'minimum clearance (m)')
    axes[0, 0].axvline(0.0, color='k', lw=0.8)
    hist(axes[0, 1], 'time_to_goal_s', 'time to goal (s)')
    ax = axes[0, 2]
    dist = [r['facts']['distance_m'] for r in runs]
    ttg = [r['summary']['time_to_goal_s'] for r in runs]
    hit = [(d, t) for d, t in zip(dist, ttg, strict=True) if t is not None]
    miss = [(d, r['summary']['sim_time_s']) for d, r, t in zip(dist, runs, ttg, strict=True)
            if t is None]
    if hit:
        ax.scatter(*zip(*hit, strict=True), s=10, color='tab:green', label='goal')
    if miss:
        ax.scatter(*zip(*miss, strict=True), s=14, color='tab:red', marker='x',
                   label='miss (end of run)')
    top = max(dist, default=1.0)
    ax.plot([0.0, top], [0.0, top / 0.45], 'k--', lw=0.8, label='distance / 0.45 m/s')
    ax.set_xlabel('start–goal distance (m)')
    ax.set_ylabel('time (s)')
    ax.legend(fontsize=8)
    hist(axes[1, 0], 'final_position_error_m', 'final position error (m)', log=True)
    hist(axes[1, 1], 'final_heading_error_rad', 'final heading error (rad)', log=True)
    ax = axes[1, 2]
    solve = np.asarray([v for v in solve_ms if v > 0.0])
    if solve.size:
        ax.hist(solve, bins=log_bins([solve]), color='tab:blue')
        ax.set_xscale('log')
        for q, ls in ((50, '-'), (90, '--'), (99, ':')):
            ax.axvline(np.percentile(solve, q), color='k', lw=0.8, ls=ls, label=f'p{q}')
        ax.legend(fontsize=8)
    ax.set_xlabel('planner solve time (ms, wall clock)')
    ax.set_ylabel('solves')
    fig.suptitle(f'{rep["command"]}: {rep["goals"]}/{rep["count"]} goals, '
                 f'{rep["collisions"]} collisions')
    fig.tight_layout()
    fig.savefig(path, dpi=100)


# --------------------------------------------------------------------------------------------
# main


def _run_all(tasks: list, jobs: int, progress: bool) -> list[dict]:
    bar = None
    if progress:
        try:
            from tqdm import tqdm
        except ImportError:  # the 'bags' extra is not installed: no bar
            tqdm = None
        if tqdm is not None:
            bar = tqdm(total=len(tasks), desc='ppc-stress', unit='run', file=sys.stderr)
    records = []
    kinds: Counter = Counter()

    def done(rec):
        records.append(rec)
        kinds[rec['kind']] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix({k: v for k, v in sorted(kinds.items())})

    try:
        if jobs == 1 or len(tasks) == 1:
            for task in tasks:
                done(run_one(task))
        else:
            ctx = multiprocessing.get_context('spawn')
            with ctx.Pool(min(jobs, len(tasks))) as pool:
                for rec in pool.imap_unordered(run_one, tasks):
                    done(rec)
    finally:
        if bar is not None:
            bar.close()
    return sorted(records, key=lambda r: r['seed'])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ppc-stress``; returns the exit code (0 targets met, 1 not, 2 usage)."""
    parser = _parser()
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        settings = _settings(args)
    except ConfigError as exc:
        parser.error(str(exc))
    out_dir = args.out if args.out is not None else Path('bags') / f'stress-{args.seed}'
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f'argument --out: cannot create {str(out_dir)!r}: {exc}')
    tasks = [(args.seed + i, settings.to_dict(), str(out_dir), args.generate_only)
             for i in range(args.count)]
    wall0 = time.perf_counter()
    records = _run_all(tasks, args.jobs, not args.no_progress)
    wall = time.perf_counter() - wall0
    if args.generate_only:
        errors = [r for r in records if r['kind'] == 'error']
        for r in records:
            print(r['yaml'] if r['kind'] != 'error' else f'seed {r["seed"]}: {r["error"]}')
        return 1 if errors else 0
    rep = build_report(records, args, settings, out_dir, wall)
    (out_dir / 'report.json').write_text(json.dumps(rep, indent=1) + '\n', encoding='utf-8')
    try:
        write_figure(rep, [v for r in records for v in r['solve_ms']],
                     out_dir / 'report.png')
        figure = f'{out_dir / "report.png"}'
    except Exception as exc:  # noqa: BLE001 - the figure is optional; the numbers are not
        figure = f'no figure ({type(exc).__name__}: {exc})'
    print(format_report(rep))
    print(f'report: {out_dir / "report.json"}, figure: {figure}')
    return 0 if rep['targets_met'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
