"""Write docs/benchmarks.md from bench/results/*.json, so no benchmark number is typed by hand.

Usage::

    ./dev python bench/benchmarks_doc.py [--results DIR] [--out FILE] [--date YYYY-MM-DD]

One section per results file: the command that produced it (its ``command`` key, else the
bench script that writes that file name), the machine if recorded, and its key numbers in
tables. Known files have a formatter each; any other file gets the generic one (every
scalar field). The results record no timestamps, so the document carries the date it was
generated (``--date``, default today); a results file with a ``timestamp``/``date`` key shows
it in its section. ``test/unit/test_benchmarks_doc.py`` regenerates the document and fails
when it differs from the committed one: re-run this script after every benchmark run.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from statistics import median
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / 'bench' / 'results'
OUT = ROOT / 'docs' / 'benchmarks.md'
DATE_PREFIX = 'Generated on '
_STAMP_KEYS = ('timestamp', 'date', 'started', 'generated', 'time_utc')


def fmt(value: Any) -> str:
    """A cell: 4 significant digits, yes/no for booleans, lists joined by ' / '."""
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, (list, tuple)):
        return ' / '.join(fmt(v) for v in value)
    if isinstance(value, dict):
        return ', '.join(f'{k} {fmt(v)}' for k, v in value.items())
    if value is None:
        return '–'
    return str(value).replace('|', '\\|')


def table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A Markdown table."""
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    out += ['| ' + ' | '.join(fmt(c) for c in row) + ' |' for row in rows]
    return out + ['']


def scalars(data: dict, prefix: str = '') -> list[tuple[str, Any]]:
    """Every scalar (and short numeric list) of a nested dict as (dotted key, value)."""
    out: list[tuple[str, Any]] = []
    for key, value in data.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out += scalars(value, name + '.')
        elif isinstance(value, list):
            if len(value) <= 6 and all(isinstance(v, (int, float, str)) for v in value):
                out.append((name, value))
        else:
            out.append((name, value))
    return out


def generic(data: Any) -> list[str]:
    """Fallback: a table of the scalar fields (a list of records: its length and keys)."""
    if isinstance(data, list):
        keys = sorted({k for row in data if isinstance(row, dict) for k in row})
        return [f'{len(data)} records with fields {", ".join(keys)}.', '']
    return table(('field', 'value'), scalars(data))


def _bag_bench(d: dict) -> list[str]:
    rows = [(k, d[k], d.get('targets', {}).get(k)) for k in d
            if k not in ('bench', 'command', 'machine', 'targets')]
    return table(('quantity', 'value', 'target'), rows)


def _controller(d: dict) -> list[str]:
    out = ['Step timings (µs unless named):', '']
    out += table(('quantity', 'value'), d['timing'].items())
    out += [f'Position/heading std targets (m, m, rad; paper Fig. 4d): {fmt(d["target_std"])}. '
            'Variants: ' + '; '.join(f'{k} = {v}' for k, v in d['variants'].items()) + '.', '']
    out += table(('reference', 'gains', 'ESO', 'window (s)', 'std x, y, θ (m, m, rad)',
                  'meets target', 'torque max (N·m)', 'saturated'),
                 ((t['reference'], t['gains'], t['eso'], t['window_s'], t['std_ref_window'],
                   t['meets_target_window'], t['torque_max_abs'], t['saturation_fraction'])
                  for t in d['tracking']))
    out += ['Skid spread bound (cost J of the window):', '']
    out += table(('reference', 'achieved J', 'bound, free', 'bound, constant μ', 'mean μ'),
                 ((b['reference'], b['achieved_J'], b['bound_free_J'],
                   b['bound_constant_mu_J'], b['mu_mean']) for b in d['skid_bound']))
    return out


_GRAPH_COLS = ('speed_vs_real_time', 'us_per_step', 'cpu_ms_per_step_total',
               'speed_without_solves', 'deliveries_per_step_total')


def _graph_bench(d: dict) -> list[str]:
    out = [f'Scenario {d["scenario"]}; planner iterations {fmt(d["planner_iterations"])}; '
           f'targets: {fmt(d["targets"])}.', '']
    rows = []
    for key, run in d.items():
        if isinstance(run, dict) and 'speed_vs_real_time' in run:
            rows.append([key] + [run.get(c) for c in _GRAPH_COLS])
    out += table(('run', 'speed (× real time)', 'µs per step', 'CPU ms per step',
                  'speed without solves', 'deliveries per step'), rows)
    for key, value in d.items():
        if key.endswith('_speeds') or key.endswith('_without_solves') or key.startswith('ratio'):
            out.append(f'* {key}: {fmt(value)}')
    ip = d['in_process']
    out += [f'* in_process.planner_solve_ms: {fmt(ip["planner_solve_ms"])}; planner share of '
            f'wall time {fmt(ip["planner_share_of_wall"])}', '']
    rt = d.get('realtime_graph')
    if rt:
        out += ['Real-time graph CPU per node (ms per step): ' + fmt(rt['cpu_ms_per_step']),
                '']
    return out


def _large_map(d: dict) -> list[str]:
    out = table(('run', 'wall (s)', 'sim (s)', 'wall / sim', 'goal', 'collision', 'set-up (s)',
                 're-plan latencies (ms)'),
                ((r['run'], r['wall_s'], r['sim_s'], r['ratio'], r['reached_goal'],
                  r['collision'], r['setup_s'], [p['latency_ms'] for p in r['replans']])
                 for r in d['sim']))
    g = d.get('graph')
    if g:
        out += ['Lockstep graph:', '']
        out += table(('wall (s)', 'sim (s)', 'wall / sim', 'command wall (s)', 'goal',
                      'collision'),
                     [(g['wall_s'], g['sim_s'], g['ratio'], g['command_wall_s'],
                       g['reached_goal'], g['collision'])])
    return out


def _large_map_route(rows: list) -> list[str]:
    return table(('variant', 'obstacle delay (s)', 'goal', 'collision', 'min clearance (m)',
                  'map clearance (m)', 'time to goal (s)', 'reverse fraction', 'replans'),
                 ((r['variant'], r['obstacle_delay_s'], r['reached_goal'],
                   r['obstacle_collision'], r['min_obstacle_clearance_m'],
                   r['map_clearance_m'], r['time_to_goal_s'], r['reverse_fraction'],
                   r['replans']) for r in rows))


def _nodes_bench(d: dict) -> list[str]:
    out = ['Message vs CDR codecs of the reference trajectory (ms):', '']
    codec = d['codecs']
    cols = list(next(iter(codec.values())))
    out += table(['horizon'] + cols, ([k] + [v[c] for c in cols] for k, v in codec.items()))
    for key, value in d.items():
        if key.endswith('_node') or key.endswith('_no_sim_time'):
            out += [f'{key}:', ''] + table(('quantity', 'value'), scalars(value))
    return out


def _obstacle_count(d: dict) -> list[str]:
    cols = ('obstacles', 'horizon', 'solves', 'median_ms', 'p90_ms', 'max_ms', 'budget_ms',
            'over_budget', 'time_limited', 'reached_goal', 'collision')
    return table(cols, ([r.get(c) for c in cols] for r in d['rows']))


def _parking_grid(d: dict) -> list[str]:
    out = [f'{fmt(d["parked"])} of {fmt(d["cells"])} cells parked; time limit '
           f'{fmt(d["time_limit_s"])} s, settle {fmt(d["settle_s"])} s; tolerances: '
           + '; '.join(f'{k}: {fmt(v)}' for k, v in d['tolerances'].items()) + '.', '',
           "The bench's own table:", '', '```']
    return out + list(d['table']) + ['```', '']


def _planner_bench(d: dict) -> list[str]:
    out = [f'Wall-time budget {fmt(d["time_budget_s"])} s per plan; the paper\'s table (ms by '
           f'horizon): {fmt(d["paper_table_ms"])}.', '']
    rows = []
    for cell in d['results']:
        for name, s in cell['solvers'].items():
            rows.append((cell['scenario'], cell['horizon'], name, s['median_ms'], s['p90_ms'],
                         s['max_ms'], s.get('ratio_median_to_ipopt_ms'),
                         s.get('ratio_p90_to_ipopt_ms_median'), s['median_iterations'],
                         f'{s["reached_count"]}/{s["repeats"]}', s['min_clearance_m'],
                         s.get('over_budget')))
    return out + table(('scenario', 'N', 'solver', 'median (ms)', 'p90 (ms)', 'max (ms)',
                        'median / IPOPT-MS', 'p90 / IPOPT-MS median', 'median iterations',
                        'goal', 'min clearance (m)', 'over budget'), rows)


def _planner_bench_unseen(d: dict) -> list[str]:
    """The per-scenario table, then the per-(kind, N) cells against issue #20's targets."""
    out = _planner_bench(d)
    cells = d.get('summary', [])
    if not cells:
        return out
    rows = [(c['kind'], c['horizon'], c['solver'], c['instances'], c['median_ms'], c['p90_ms'],
             c['ipopt_ms_median_ms'], c['ratio_median'], c['ratio_p90'],
             'yes' if c['reached_goal'] else 'no', 'yes' if c['ipopt_ms_reached_goal'] else 'no',
             c['min_clearance_m']) for c in cells]
    return out + ['', 'Pooled per kind and N (targets: median ≤ 0.02 ×, p90 ≤ 0.1 × the IPOPT-MS '
                  'median):', ''] + table(
        ('kind', 'N', 'solver', 'instances', 'median (ms)', 'p90 (ms)', 'IPOPT-MS median (ms)',
         'median / IPOPT-MS', 'p90 / IPOPT-MS median', 'goal (ours)', 'goal (IPOPT-MS)',
         'min clearance (m)'), rows)


def _ppq_bench(d: dict) -> list[str]:
    out = [f'Map {d["map"]}, grid {d["grid"]} ({fmt(d["cells"])} cells, free '
           f'{fmt(d["free_fraction"])}), {fmt(d["repeats"])} repeats; max relative difference '
           f'{fmt(d["max_rel_diff"])}; slowest rival / PPQ at least '
           f'{fmt(d["min_ratio_rival_over_ppq"])}.', '']
    cols = [k for k in d['cases'][0]]
    return out + table(cols, ([c.get(k) for k in cols] for c in d['cases']))


def _scenario_sweep(d: dict) -> list[str]:
    out = [f'{fmt(d["success"])}/{fmt(d["runs_total"])} runs reach the goal, '
           f'{fmt(d["collisions"])} collide; overrides {fmt(d["overrides"]) or "none"}.', '']
    rows = []
    for name in dict.fromkeys(r['scenario'] for r in d['runs']):
        runs = [r for r in d['runs'] if r['scenario'] == name]
        times = [r['time_to_goal_s'] for r in runs if r['time_to_goal_s'] is not None]
        rows.append((name, len(runs), sum(r['success'] for r in runs),
                     sum(r['collision'] for r in runs), min(r['min_clearance_m'] for r in runs),
                     median(times) if times else None,
                     max(r['final_position_error_m'] for r in runs)))
    return out + table(('scenario', 'runs', 'goal', 'collisions', 'min clearance (m)',
                        'median time to goal (s)', 'max final position error (m)'), rows)


def _torque_ripple(d: dict) -> list[str]:
    out = ['Variants: ' + '; '.join(f'{k}: {fmt(v) or "shipped config"}'
                                    for k, v in d['variants'].items()) + '.', '']
    rows = []
    for name, s in d['scenarios'].items():
        for variant in d['variants']:
            v = s[variant]
            rows.append((name, variant, v['rms_dtau'], v['rms_dtau_replan'], v['saturated'],
                         v['goal_reached'], v['collision'], v['time_to_goal_s'],
                         v['tracking_rms_m']))
        rows.append((name, 'shipped / paper', s['ratio_rms_dtau'], None, None, None, None,
                     None, None))
    return out + table(('scenario', 'variant', 'RMS Δτ (N·m)', 'RMS Δτ at re-plans',
                        'saturated', 'goal', 'collision', 'time to goal (s)',
                        'tracking RMS (m)'), rows)


FORMATTERS: dict[str, Callable[[Any], list[str]]] = {
    'bag_bench': _bag_bench,
    'controller': _controller,
    'graph_bench': _graph_bench,
    'graph_bench_planner_capped': _graph_bench,
    'large_map': _large_map,
    'large_map_route': _large_map_route,
    'nodes_bench': _nodes_bench,
    'obstacle_count': _obstacle_count,
    'parking_grid': _parking_grid,
    'planner_bench': _planner_bench,
    'planner_bench_n15_50': _planner_bench,
    'planner_bench_unseen': _planner_bench_unseen,
    'ppq_bench': _ppq_bench,
    'scenario_sweep': _scenario_sweep,
    'torque_ripple': _torque_ripple,
}


def producer(name: str, data: Any, bench_dir: Path) -> str:
    """The recorded command, else the bench script that writes a file of that name."""
    if isinstance(data, dict) and data.get('command'):
        return f'`{data["command"]}`'
    others = [p for p in sorted(bench_dir.glob('*.py')) if p.name != Path(__file__).name]
    scripts = [p.name for p in others if name in p.read_text()]
    # else the script whose name prefixes the file's (graph_bench_planner_capped.json)
    scripts = scripts or [p.name for p in others if Path(name).stem.startswith(p.stem + '_')]
    if scripts:
        return ', '.join(f'`bench/{s}`' for s in scripts) + ' (command line not recorded)'
    return 'not recorded'


def section(path: Path, bench_dir: Path) -> list[str]:
    """The Markdown section of one results file."""
    data = json.loads(path.read_text())
    out = [f'## {path.stem}', '', f'File `bench/results/{path.name}`; produced by '
           f'{producer(path.name, data, bench_dir)}.']
    if isinstance(data, dict):
        for key in _STAMP_KEYS:
            if key in data:
                out[-1] += f' Recorded {fmt(data[key])}.'
        machine = data.get('machine') or data.get('host')
        if machine:
            out[-1] += f' Machine: {fmt(machine)}.'
        if 'load_average' in data:
            out[-1] += f' Load average at start: {fmt(data["load_average"])}.'
    out.append('')
    return out + FORMATTERS.get(path.stem, generic)(data)


def render(results: Path, date: str, bench_dir: Path | None = None) -> str:
    """The whole document."""
    bench_dir = bench_dir or results.parent
    files = sorted(results.glob('*.json'))
    out = ['# Benchmarks', '',
           f'{DATE_PREFIX}{date} by `./dev python bench/benchmarks_doc.py` from '
           '`bench/results/*.json`; do not edit by hand (a unit test compares it with the '
           'results). The results files record no run date unless a section says so; their '
           'history is in git. Timings come from the shared machine named in each section and '
           'are noisy; what the numbers mean and the reasoning behind them are in the topic '
           'docs (planner.md, controller.md, system.md, global_planner.md, bags.md, model.md).',
           '']
    out += [f'* [{p.stem}](#{p.stem})' for p in files] + ['']
    for path in files:
        out += section(path, bench_dir)
    while out and out[-1] == '':
        out.pop()
    return '\n'.join(out) + '\n'


def committed_date(doc: Path) -> str | None:
    """The generation date written in an existing document, or None."""
    if not doc.is_file():
        return None
    for line in doc.read_text().splitlines():
        if line.startswith(DATE_PREFIX):
            return line[len(DATE_PREFIX):].split()[0]
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--results', type=Path, default=RESULTS)
    ap.add_argument('--out', type=Path, default=OUT)
    ap.add_argument('--date', default=dt.date.today().isoformat(),
                    help='generation date written into the document (default: today)')
    args = ap.parse_args(argv)
    args.out.write_text(render(args.results, args.date))
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
