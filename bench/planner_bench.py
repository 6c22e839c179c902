"""Planner benchmark (paper Fig. 7a / Table I): PANOC vs CasADi+IPOPT SS/MS in one closed loop.

The reference robot (kinematic, pure rolling, Euler at the planner dt) is driven by each
solver's own first planned acceleration, warm-started every step, through the shipped
scenarios' obstacles; every solver gets the same problem (PlannerSettings, constraint
tolerance). Our planner runs twice (``PANOC_VARIANTS``): as shipped (``panoc``, Gauss–Newton)
and with PANOC's L-BFGS direction (``panoc_lbfgs``). Per solver and N: median/p90/max solve ms,
iterations, status counts, goal reached, min clearance, final error, ratio to IPOPT-MS,
solves over the time budget. Beside the shipped scenarios, ``--random-moving K`` and
``--random-static K`` add K instances each that ppc_ros.stress draws from seeds
``--random-seed`` … (random start, goal and obstacle set in a 5 m × 5 m area, no workspace;
nothing was tuned on them); :func:`summary` pools every instance of a kind (moving: any
obstacle moves) per N into one cell and checks issue #20's targets.
PANOC's solves stop at a wall-time budget, which makes its closed loop differ run to run,
and IPOPT-MS's solve times vary between runs too (N = 15: median 5.8–8.6 ms in four runs);
both run ``--repeats`` times (default 3) and a row pools them (see :func:`pooled`).

    .venv/bin/python bench/planner_bench.py                       # full default (minutes)
    .venv/bin/python bench/planner_bench.py --horizons 15 50 --scenarios paper_linear
    .venv/bin/python bench/planner_bench.py --startup             # compile / cache timing
    .venv/bin/python bench/planner_bench.py --random-moving 4 --random-static 4 \
        --solvers panoc ipopt_ms                                      # unseen instances

IPOPT single shooting is slow at N ≥ 50 (0.2–2 s per solve); ``--ipopt-steps`` caps its
closed-loop steps per N (default 15:300, 50:100, 100:20, 150:10) so the default run stays a
few minutes. PANOC and IPOPT multiple shooting, the reference of the ratios, always run the
whole scenario (``--max-steps``). Results go to ``bench/results/planner_bench.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ppc_ros.geometry import wrap_angle  # noqa: E402
from ppc_ros.obstacles import load_obstacles, obstacle_array  # noqa: E402
from ppc_ros.planning import NmpcPlanner, PlannerSettings  # noqa: E402
from ppc_ros.scenario import load_scenario  # noqa: E402
from ppc_ros.stress import StressSettings, generate_scenario, scenario_yaml  # noqa: E402

PAPER_TABLE_MS = {15: 1.2, 50: 6.12, 100: 7.80, 150: 8.22}
# our planner: the defaults (Gauss–Newton), and PANOC's L-BFGS direction with the ALM start
# it was tuned with (docs/planner.md); --planner overrides both
PANOC_VARIANTS = {'panoc': {},
                  'panoc_lbfgs': {'direction': 'lbfgs', 'penalty_initial': 100.0,
                                  'penalty_cold_start': 0.0, 'penalty_restart': 0.0}}
DEFAULT_IPOPT_STEPS = {15: 300, 50: 100, 100: 20, 150: 10}
# issue #20: per (kind, N) cell, median ≤ 0.02 × and p90 ≤ 0.1 × the IPOPT-MS median
TARGET_MEDIAN, TARGET_P90 = 0.02, 0.1
RANDOM_AREA = (0.0, 5.0, 0.0, 5.0)


def obstacle_kind(scenario) -> str:
    """'moving' when any obstacle moves, else 'static'."""
    moving = any(ob['motion']['type'] != 'static' for ob in scenario.obstacles)
    return 'moving' if moving else 'static'


def bench_scenarios(args, tmp: Path) -> list[tuple[str, object]]:
    """(label, scenario): the shipped ones by name, then the random instances (YAML in tmp)."""
    out = [(name, load_scenario(ROOT / 'config' / 'scenarios' / f'{name}.yaml'))
           for name in args.scenarios]
    seed = args.random_seed
    for kind, count in (('moving', args.random_moving), ('static', args.random_static)):
        settings = StressSettings(area=RANDOM_AREA, workspace_probability=0.0,
                                  static_only_probability=1.0 if kind == 'static' else 0.0)
        for _ in range(count):
            data = generate_scenario(seed, settings)
            path = tmp / f'random-{kind}-{seed}.yaml'
            path.write_text(scenario_yaml({**data, 'name': path.stem}))
            out.append((path.stem, load_scenario(path)))
            seed += 1
    return out


def closed_loop(solver, scenario, max_steps: int, dt: float) -> dict:
    """Drive the kinematic reference robot with the solver's first acceleration each step."""
    obstacles = load_obstacles(scenario.obstacles)
    goal = np.asarray(scenario.goal, dtype=float)
    pose = np.asarray(scenario.start, dtype=float).copy()
    vel = np.zeros(2)
    tol = scenario.goal_tolerance
    times, cpu, iters, statuses = [], [], [], {}
    min_clear = math.inf
    reached = False
    steps = 0
    for k in range(max_steps):
        t = k * dt
        obs = obstacle_array(obstacles, t)
        cpu0 = time.thread_time()
        res = solver.plan(t, pose, vel, goal, obs)
        cpu.append(time.thread_time() - cpu0)
        times.append(res.solve_time_s)
        iters.append(res.iterations)
        statuses[res.status] = statuses.get(res.status, 0) + 1
        a = np.asarray(res.accelerations[0], dtype=float)
        pose = pose + dt * np.array([vel[0] * math.cos(pose[2]), vel[0] * math.sin(pose[2]),
                                     vel[1]])
        vel = vel + dt * a
        steps = k + 1
        obs = obstacle_array(obstacles, t + dt)
        if len(obs):
            clear = np.hypot(obs[:, 0] - pose[0], obs[:, 1] - pose[1]) - obs[:, 4] \
                - scenario.robot_radius
            min_clear = min(min_clear, float(clear.min()))
        err = float(np.hypot(*(pose[:2] - goal[:2])))
        herr = abs(wrap_angle(pose[2] - goal[2]))
        if err <= tol['position_m'] and herr <= tol['heading_rad'] and abs(vel[0]) < 0.05:
            reached = True
            break
    ms = np.array(times) * 1e3
    warm = without_cold_solve(ms)
    return {'steps': steps, 'reached_goal': reached, 'min_clearance_m': min_clear,
            'final_position_error_m': err, 'final_heading_error_rad': herr,
            'first_solve_ms': float(ms[0]), 'median_ms': float(np.median(warm)),
            'p90_ms': float(np.percentile(warm, 90)), 'max_ms': float(warm.max()),
            'median_iterations': float(np.median(iters)), 'status_counts': statuses,
            'iterations': [int(x) for x in iters],
            'solve_ms': [round(float(x), 4) for x in ms],
            'solve_cpu_ms': [round(float(x) * 1e3, 4) for x in cpu]}


def without_cold_solve(solve_ms):
    """The solve times of a run without its first (cold) solve; the one solve of a 1-step run."""
    return np.asarray(solve_ms[1:] if len(solve_ms) > 1 else solve_ms)


def pooled(runs: list[dict]) -> dict:
    """One table row from R closed loops of the same solver on the same scenario.

    PANOC's closed loop is chaotic: its solves stop at a wall-time budget, so every run
    differs (paper_linear N = 150: 187–307 steps, 46–167 fallback plans over five runs of
    the same code). The solve times of all runs are pooled (each run's first, cold solve
    left out, as in a single run), the statuses summed, and the outcomes are the worst
    over the runs: goal reached only if every run reached it, the smallest clearance, the
    largest final error. ``steps`` is the shortest run (the first-K comparison needs K
    steps in every run).
    """
    warm = np.concatenate([without_cold_solve(r['solve_ms']) for r in runs])
    iters = np.concatenate([np.asarray(r['iterations']) for r in runs])
    statuses: dict[str, int] = {}
    for r in runs:
        for key, count in r['status_counts'].items():
            statuses[key] = statuses.get(key, 0) + count
    return {'repeats': len(runs), 'steps': min(r['steps'] for r in runs),
            'steps_per_run': [r['steps'] for r in runs],
            'reached_goal': all(r['reached_goal'] for r in runs),
            'reached_count': sum(bool(r['reached_goal']) for r in runs),
            'min_clearance_m': min(r['min_clearance_m'] for r in runs),
            'final_position_error_m': max(r['final_position_error_m'] for r in runs),
            'final_heading_error_rad': max(r['final_heading_error_rad'] for r in runs),
            'first_solve_ms': float(np.median([r['first_solve_ms'] for r in runs])),
            'median_ms': float(np.median(warm)), 'p90_ms': float(np.percentile(warm, 90)),
            'max_ms': float(warm.max()), 'median_iterations': float(np.median(iters)),
            'status_counts': statuses,
            'runs': [{k: r[k] for k in ('steps', 'reached_goal', 'median_ms', 'p90_ms',
                                        'min_clearance_m', 'status_counts')} for r in runs],
            'solve_ms_runs': [r['solve_ms'] for r in runs],
            'solve_cpu_ms_runs': [r['solve_cpu_ms'] for r in runs]}


def scenario_settings(scenario, horizon: int, extra: dict | None = None) -> PlannerSettings:
    """PlannerSettings of the scenario at horizon N (dt 0.1 s), plus ``extra`` overrides."""
    overrides = {k: v for k, v in (scenario.planner or {}).items() if k != 'horizon'}
    return PlannerSettings.from_dict({**overrides, 'horizon': horizon, 'dt': 0.1,
                                      'robot_radius': scenario.robot_radius,
                                      'workspace': scenario.workspace, **(extra or {})})


def variant_settings(settings: PlannerSettings, name: str, args) -> PlannerSettings:
    """``settings`` with PANOC variant ``name``'s values, then the --planner overrides."""
    return dataclasses.replace(settings, **{**PANOC_VARIANTS[name], **args.planner})


def run(args) -> dict:
    """The benchmark table: one closed loop per (scenario, N, solver)."""
    # unmeasured closed loops first: in one run the first cell's PANOC solves took 1.7× the
    # CPU time of the same solves (same iterations) in a later process (0.22 vs 0.13 ms)
    with tempfile.TemporaryDirectory() as tmp:
        scenarios = bench_scenarios(args, Path(tmp))
    warm_scenario = scenarios[0][1]
    warm_settings = scenario_settings(warm_scenario, args.horizons[0], args.planner)
    variants = [name for name in PANOC_VARIANTS if name in args.solvers]
    for _, name in itertools.product(range(args.warmup), variants):
        closed_loop(NmpcPlanner(variant_settings(warm_settings, name, args)), warm_scenario,
                    args.max_steps, warm_settings.dt)
    results = []
    for name, scenario in scenarios:
        for n in args.horizons:
            settings = scenario_settings(scenario, n, args.planner)
            row = {'scenario': name, 'kind': obstacle_kind(scenario), 'horizon': n,
                   'solvers': {}}
            for solver_name in args.solvers:
                runs = []
                if solver_name in PANOC_VARIANTS:
                    panoc_settings = variant_settings(settings, solver_name, args)
                    for _ in range(args.repeats):
                        solver = NmpcPlanner(panoc_settings)
                        # load the numba cache before the loop, as the node does at start-up
                        solver.plan(0.0, scenario.start, (0.0, 0.0), scenario.goal, None)
                        solver.reset()
                        runs.append(closed_loop(solver, scenario, args.max_steps, settings.dt))
                else:
                    # IPOPT's closed loop is the same every run (no wall-time budget here),
                    # its solve times are not: IPOPT-MS, the reference of every ratio, runs
                    # --repeats times too; single shooting (seconds per solve) once, capped
                    from bench.casadi_ocp import IpoptPlanner
                    multiple_shooting = solver_name == 'ipopt_ms'
                    steps = args.max_steps if multiple_shooting else \
                        min(args.max_steps, args.ipopt_steps.get(n, args.max_steps))
                    for _ in range(args.repeats if multiple_shooting else 1):
                        solver = IpoptPlanner(settings,
                                              max_obstacles=max(1, len(scenario.obstacles)),
                                              multiple_shooting=multiple_shooting)
                        runs.append(closed_loop(solver, scenario, steps, settings.dt))
                out = pooled(runs)
                if solver_name in PANOC_VARIANTS:
                    # wall time over the budget, and how much of it was CPU (thread) time:
                    # the rest is the OS descheduling the process on the shared machine
                    budget_ms = settings.time_budget_s * 1e3
                    pairs = zip(itertools.chain.from_iterable(out['solve_ms_runs']),
                                itertools.chain.from_iterable(out['solve_cpu_ms_runs']),
                                strict=True)
                    over = [(w, c) for w, c in pairs if w > budget_ms]
                    out['over_budget'] = len(over)
                    out['over_budget_cpu'] = int(sum(c > budget_ms for _, c in over))
                    out['max_overrun_wall_ms'] = max((w - budget_ms for w, _ in over),
                                                     default=0.0)
                    out['max_overrun_cpu_ms'] = max((c - budget_ms for _, c in over),
                                                    default=0.0)
                row['solvers'][solver_name] = out
                print(f'{name:20s} N={n:3d} {solver_name:9s} steps={out["steps_per_run"]} '
                      f'median={out["median_ms"]:8.3f} ms p90={out["p90_ms"]:8.3f} ms '
                      f'reached={out["reached_count"]}/{out["repeats"]} '
                      f'clear={out["min_clearance_m"]:+.4f} '
                      f'{out["status_counts"]}', flush=True)
            # IPOPT-SS is capped: compare every solver over the same first K steps too
            # (steps 1..K−1 of every run, pooled)
            k_same = min(o['steps'] for o in row['solvers'].values())
            for out in row['solvers'].values():
                first = np.concatenate([without_cold_solve(ms[:k_same])
                                        for ms in out['solve_ms_runs']])
                out['same_steps'] = k_same
                out['median_ms_same_steps'] = float(np.median(first))
                out['p90_ms_same_steps'] = float(np.percentile(first, 90))
            ms_ref = row['solvers'].get('ipopt_ms')
            if ms_ref:
                for out in row['solvers'].values():
                    out['ratio_median_to_ipopt_ms'] = out['median_ms'] / ms_ref['median_ms']
                    out['ratio_p90_to_ipopt_ms_median'] = out['p90_ms'] / ms_ref['median_ms']
                    out['ratio_same_steps_median_to_ipopt_ms'] = \
                        out['median_ms_same_steps'] / ms_ref['median_ms_same_steps']
                    out['ratio_same_steps_p90_to_ipopt_ms_median'] = \
                        out['p90_ms_same_steps'] / ms_ref['median_ms_same_steps']
            results.append(row)
    return {'command': ' '.join([Path(sys.executable).name] + sys.argv),
            'machine': os.uname().nodename, 'time_budget_s': PlannerSettings().time_budget_s,
            'paper_table_ms': PAPER_TABLE_MS, 'results': results}


def summary(report: dict) -> list[dict]:
    """One cell per (kind, N, PANOC variant): every instance's warm solves pooled.

    ratio_median = pooled median / pooled IPOPT-MS median, ratio_p90 = pooled p90 / the same
    IPOPT-MS median; goal reached in every run of every instance; least clearance.
    """
    cells = []
    keys = sorted({(r['kind'], r['horizon']) for r in report['results']})
    for (kind, n), name in itertools.product(keys, PANOC_VARIANTS):
        rows = [r for r in report['results'] if (r['kind'], r['horizon']) == (kind, n)
                and name in r['solvers'] and 'ipopt_ms' in r['solvers']]
        if not rows:
            continue
        ours = np.concatenate([without_cold_solve(ms) for r in rows
                               for ms in r['solvers'][name]['solve_ms_runs']])
        ref = np.concatenate([without_cold_solve(ms) for r in rows
                              for ms in r['solvers']['ipopt_ms']['solve_ms_runs']])
        ref_median = float(np.median(ref))
        cells.append({
            'kind': kind, 'horizon': n, 'solver': name, 'instances': len(rows),
            'median_ms': float(np.median(ours)), 'p90_ms': float(np.percentile(ours, 90)),
            'ipopt_ms_median_ms': ref_median,
            'ratio_median': float(np.median(ours)) / ref_median,
            'ratio_p90': float(np.percentile(ours, 90)) / ref_median,
            'reached_goal': all(r['solvers'][name]['reached_goal'] for r in rows),
            'ipopt_ms_reached_goal': all(r['solvers']['ipopt_ms']['reached_goal'] for r in rows),
            'min_clearance_m': min(r['solvers'][name]['min_clearance_m'] for r in rows)})
    return cells


def summary_table(cells: list[dict]) -> str:
    """Markdown table of :func:`summary` with ✓/✗ against issue #20's targets."""
    lines = [f'| kind | N | solver | instances | median ms | p90 ms | IPOPT-MS median ms | '
             f'median / MS ≤ {TARGET_MEDIAN} | p90 / MS ≤ {TARGET_P90} | goal (ours / MS) | '
             'min clear m |', '|---|---|---|---|---|---|---|---|---|---|---|']

    def mark(ok):
        return '✓' if ok else '✗'

    for c in cells:
        lines.append(
            f"| {c['kind']} | {c['horizon']} | {c['solver']} | {c['instances']} | "
            f"{c['median_ms']:.3f} | {c['p90_ms']:.3f} | {c['ipopt_ms_median_ms']:.3f} | "
            f"{mark(c['ratio_median'] <= TARGET_MEDIAN)} {c['ratio_median']:.4f} | "
            f"{mark(c['ratio_p90'] <= TARGET_P90)} {c['ratio_p90']:.4f} | "
            f"{mark(c['reached_goal'])} / {mark(c['ipopt_ms_reached_goal'])} | "
            f"{mark(c['min_clearance_m'] >= 0.0)} {c['min_clearance_m']:+.4f} |")
    return '\n'.join(lines)


def table(report: dict) -> str:
    """Markdown table of the report."""
    lines = ['| scenario | N | solver | median ms | p90 ms | max ms | iters | median/p90 ms, '
             'first K steps | median / IPOPT-MS median (all / first K) | p90 / IPOPT-MS '
             'median (all / first K) | goal (runs) | min clear m | max final err m | '
             'steps per run | over budget '
             '(wall / CPU) | statuses |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']

    def fmt(x):
        return '' if x is None else f'{x:.3f}'

    for row in report['results']:
        for name, o in row['solvers'].items():
            lines.append(
                f"| {row['scenario']} | {row['horizon']} | {name} | {o['median_ms']:.3f} | "
                f"{o['p90_ms']:.3f} | {o['max_ms']:.3f} | {o['median_iterations']:.0f} | "
                f"{o['median_ms_same_steps']:.3f} / {o['p90_ms_same_steps']:.3f} "
                f"(K={o['same_steps']}) | {fmt(o.get('ratio_median_to_ipopt_ms'))} / "
                f"{fmt(o.get('ratio_same_steps_median_to_ipopt_ms'))} | "
                f"{fmt(o.get('ratio_p90_to_ipopt_ms_median'))} / "
                f"{fmt(o.get('ratio_same_steps_p90_to_ipopt_ms_median'))} | "
                f"{o['reached_count']}/{o['repeats']} | {o['min_clearance_m']:+.4f} | "
                f"{o['final_position_error_m']:.4f} | {'/'.join(map(str, o['steps_per_run']))} | "
                f"{o.get('over_budget', '')} / {o.get('over_budget_cpu', '')} | "
                f"{o['status_counts']} |")
    return '\n'.join(lines)


def targets(report: dict) -> str:
    """Issue #3's targets per PANOC cell: met (✓) or not (✗), with the numbers.

    median ≤ 0.03 × IPOPT-MS median and p90 ≤ 0.2 × IPOPT-MS median (over all steps, and over
    the first K steps IPOPT also ran), goal reached, min clearance ≥ −1 mm, no solve over the
    time budget, median and p90 below the paper's Table I time at that N.
    """
    lines = ['| scenario | N | solver | median ≤ 0.03×MS (all / first K) | p90 ≤ 0.2×MS '
             '(all / first K) | goal | clear ≥ −1 mm | over budget = 0 | median, p90 < paper '
             '(ms) |',
             '|---|---|---|---|---|---|---|---|---|']

    def mark(ok):
        return '✓' if ok else '✗'

    for row, name in itertools.product(report['results'], PANOC_VARIANTS):
        o = row['solvers'].get(name)
        if o is None or 'ratio_median_to_ipopt_ms' not in o:
            continue
        paper = report['paper_table_ms'].get(row['horizon'], report['paper_table_ms'].get(
            str(row['horizon'])))
        rm, rmk = o['ratio_median_to_ipopt_ms'], o['ratio_same_steps_median_to_ipopt_ms']
        rp, rpk = o['ratio_p90_to_ipopt_ms_median'], o['ratio_same_steps_p90_to_ipopt_ms_median']
        lines.append(
            f"| {row['scenario']} | {row['horizon']} | {name} | {mark(rm <= 0.03)} {rm:.3f} / "
            f"{mark(rmk <= 0.03)} {rmk:.3f} | {mark(rp <= 0.2)} {rp:.3f} / {mark(rpk <= 0.2)} "
            f"{rpk:.3f} | {mark(o['reached_goal'])} | {mark(o['min_clearance_m'] >= -1e-3)} "
            f"{o['min_clearance_m'] * 1e3:+.1f} mm | {mark(o.get('over_budget', 1) == 0)} "
            f"{o.get('over_budget')} | {mark(o['median_ms'] < paper and o['p90_ms'] < paper)} "
            f"{o['median_ms']:.3f}, {o['p90_ms']:.3f} < {paper} |")
    return '\n'.join(lines)


_STARTUP_CODE = (
    'import time; t0 = time.perf_counter()\n'
    'from ppc_ros.planning import NmpcPlanner\n'
    'p = NmpcPlanner(); p.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], [[1.5, 2, 0, 0, 0.2]])\n'
    'print(time.perf_counter() - t0)\n')


def startup() -> dict:
    """Time to first plan: cold numba cache, warm cache, and a read-only package copy."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / 'site'
        shutil.copytree(ROOT / 'ppc_ros', pkg / 'ppc_ros',
                        ignore=shutil.ignore_patterns('__pycache__'))
        for p in sorted(pkg.rglob('*'), reverse=True):
            p.chmod(0o555 if p.is_dir() else 0o444)
        (pkg).chmod(0o555)
        env = dict(os.environ, PYTHONPATH=str(pkg), NUMBA_CACHE_DIR=str(Path(tmp) / 'cache'),
                   PYTHONDONTWRITEBYTECODE='1')
        for label in ('read_only_cold_cache_s', 'read_only_warm_cache_s'):
            proc = subprocess.run([sys.executable, '-c', _STARTUP_CODE], env=env, cwd=tmp,
                                  capture_output=True, text=True, timeout=600, check=True)
            out[label] = float(proc.stdout.strip().splitlines()[-1])
        for p in sorted(pkg.rglob('*')):
            p.chmod(0o755 if p.is_dir() else 0o644)
        (pkg).chmod(0o755)
    return out


def main(argv=None) -> int:
    """Run the benchmark, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenarios', nargs='+', default=['paper_linear', 'paper_static'])
    parser.add_argument('--horizons', nargs='+', type=int, default=[15, 50, 100, 150])
    parser.add_argument('--solvers', nargs='+',
                        default=[*PANOC_VARIANTS, 'ipopt_ss', 'ipopt_ms'],
                        choices=[*PANOC_VARIANTS, 'ipopt_ss', 'ipopt_ms'])
    parser.add_argument('--max-steps', type=int, default=400)
    parser.add_argument('--repeats', type=int, default=3,
                        help='PANOC and IPOPT-MS closed loops per cell, pooled (IPOPT-SS: one)')
    parser.add_argument('--ipopt-steps', type=json.loads,
                        default=DEFAULT_IPOPT_STEPS,
                        help='JSON {"N": steps} cap for the IPOPT single-shooting closed loops')
    parser.add_argument('--warmup', type=int, default=1,
                        help='unmeasured PANOC closed loops (per variant) before the first cell')
    parser.add_argument('--planner', type=json.loads, default={},
                        help='JSON PlannerSettings overrides for every solver')
    parser.add_argument('--random-moving', type=int, default=0,
                        help='random instances with moving obstacles (ppc_ros.stress draws)')
    parser.add_argument('--random-static', type=int, default=0,
                        help='random instances with static obstacles only')
    parser.add_argument('--random-seed', type=int, default=5000,
                        help='first seed of the random instances (one seed per instance)')
    parser.add_argument('--startup', action='store_true', help='only measure start-up')
    parser.add_argument('--out', type=Path, default=ROOT / 'bench' / 'results'
                        / 'planner_bench.json')
    args = parser.parse_args(argv)
    args.ipopt_steps = {int(k): int(v) for k, v in args.ipopt_steps.items()}
    if args.startup:
        report = startup()
        print(json.dumps(report, indent=2))
        path = args.out.with_name('planner_startup.json')
    else:
        report = run(args)
        report['summary'] = summary(report)
        print(table(report))
        print()
        print(targets(report))
        print()
        print(summary_table(report['summary']))
        path = args.out
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + '\n')
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
