"""Wall time per simulated second: in-process loop (ppc-sim) vs lockstep graph (ppc-graph).

Both run the same scenario (default: the paper's dynamic four-obstacle case) for the same
sim time in one invocation, side by side. The graph run records a bag (as ppc-graph always
does); from it, from the graph's subscriber counts and from /proc the script also reports
the per-step delivery budget: messages per topic per step, receivers per topic, deliveries
(messages × receivers) per step, and CPU ms per node per step. The lockstep graph runs once
per ``--variants`` entry (delivery budgets, ``ppc_ros.tools.graph.budget.DeliveryBudget``),
so the levers are compared in one run:

* ``full``: every topic every step, the watcher on /odom (the budget before issue #5);
* ``dividers``: /cmd_vel, /disturbance, /disturbance_estimate every 5th step;
* ``lean``: dividers + the watcher on the plant's /diagnostics (ppc-graph's default);
* ``lean_nice``: lean + the recorder at nice 10.

Speeds are those of the steady loop: from the first state after t_0 the watcher sees to the
end of the run (``GraphRun.loop_wall_s``; the start-up handshake of the resumed controller,
0.2-3 s here, is reported apart as ``speed_incl_startup_handshake``). The planner's solve
time (from the bag's planner diagnostics) is reported per step too, with the speed the
graph would reach without it (loop wall − Σ solves of the plans in the loop; solves sit on
the critical path in lockstep). ``/plant_state`` is not recorded: it counts with /odom's
messages per step. ``--realtime S`` adds a real-time run of S seconds at rate 1.0 (default
budget) and reports the controller deadline misses.

Usage::

    python bench/graph_bench.py [--scenario paper_linear] [--sim-seconds 20] [--realtime 60]
        [--variants full,dividers,lean,lean_nice] [--executors events,single]

Targets (issue #5): in-process ≥ 100× real time; lockstep graph ≥ 8× on 2 cores with
recording on; no controller deadline miss in 60 s of real time at rate 1.0.
Writes ``bench/results/graph_bench.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

VARIANTS = {  # name -> DeliveryBudget keyword arguments
    'full': {'viewer_divider': 1, 'watch': 'odom'},
    'dividers': {'viewer_divider': 5, 'watch': 'odom'},
    'lean': {'viewer_divider': 5, 'watch': 'diagnostics'},
    'lean_nice': {'viewer_divider': 5, 'watch': 'diagnostics', 'recorder_nice': 10},
    'lean_pin': {'viewer_divider': 5, 'watch': 'diagnostics', 'pin_loop': True},
    'lean_nice_pin': {'viewer_divider': 5, 'watch': 'diagnostics', 'recorder_nice': 10,
                      'pin_loop': True},
}


UNRECORDED_WITH_ODOM = ('/plant_state',)


def _overrides(seconds: float, planner_iterations: int) -> dict:
    out = {'time_limit_s': seconds, 'sim.stop_at_goal': False, 'sim.stop_on_collision': False}
    if planner_iterations > 0:  # the loop's own cost: every plan one PANOC iteration
        out['planner.max_iterations'] = planner_iterations
        out['planner.max_outer_iterations'] = 1
    return out


def run_sim(scenario: str, seconds: float, planner_iterations: int = 0) -> dict:
    from ppc_ros.sim import simulate

    overrides = _overrides(seconds, planner_iterations)
    simulate(scenario, {'time_limit_s': 0.5})  # numba cache load / compile, not timed
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    result = simulate(scenario, overrides)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    sim_t = result.summary['sim_time_s']
    solve = result.summary['planner_solve_ms']
    n_plans = sum(1 for d in result.plans if getattr(d.solved, 'solve_time_s', None) is not None)
    solve_total = sum(float(d.solved.solve_time_s) for d in result.plans
                      if getattr(d.solved, 'solve_time_s', None) is not None)
    return {
        'sim_time_s': sim_t,
        'wall_time_s': wall,
        'cpu_time_s': cpu,
        'wall_per_sim_s': wall / sim_t,
        'speed_vs_real_time': sim_t / wall,
        'steps': result.steps,
        'us_per_step': 1e6 * wall / max(result.steps, 1),
        'planner_share_of_wall': solve_total / wall,
        'planner_solves': n_plans,
        'planner_solve_ms': solve,
        'stop_reason': result.stop_reason,
    }


def run_graph_once(scenario: str, seconds: float, mode: str, rate: float, bag_root: Path,
                   executor: str = 'events', variant: str = 'lean',
                   planner_iterations: int = 0, domain_id: int | None = None) -> dict:
    from ppc_ros.bags.reader import bag_summary
    from ppc_ros.bags.series import load_bag_data
    from ppc_ros.tools.graph.budget import DeliveryBudget
    from ppc_ros.tools.graph.run import run_graph

    overrides = _overrides(seconds, planner_iterations)
    budget = DeliveryBudget(**VARIANTS[variant])
    summary, info = run_graph(scenario, overrides, mode=mode, rate=rate, bag_root=bag_root,
                              executor=executor, budget=budget,
                              domain_id=domain_id)
    steps = max(int(round(info.sim_time_s / 0.01)), 1)  # the watched window (CPU, wall)
    meta = bag_summary(info.bag)
    # the bag also holds the steps the plant made while the watcher stopped the run
    bag_steps = max(meta.topics['/odom'].count if '/odom' in meta.topics else steps, 1)
    per_step = {name: t.count / bag_steps for name, t in sorted(meta.topics.items())}
    subs = info.subscribers or {}
    # /plant_state (the controller's one state input) is not recorded: the plant publishes
    # it at every step together with /odom, so it has /odom's count
    for name in UNRECORDED_WITH_ODOM:
        if subs.get(name) and '/odom' in per_step:
            per_step[name] = per_step['/odom']
    # the recorder subscribes to every recorded topic; the counts were taken with every
    # node up
    receivers = {name: subs.get(name, 0) for name in per_step}
    deliveries = {name: per_step[name] * receivers[name] for name in per_step}
    cpu_ms = {name: 1e3 * s / steps for name, s in sorted((info.cpu_s or {}).items())}
    diag = load_bag_data(info.bag, topics=['/diagnostics'])
    solve_s = float(diag.solve_time_s.sum())
    # the steady loop (first state after t_0 seen → end): its speed, and without the solves
    # of the plans inside it (they sit on the critical path in lockstep)
    in_loop = diag.solve_t * 1e9 >= info.loop_t0_ns
    loop_solve_s = float(diag.solve_time_s[in_loop].sum())
    loop_wall = max(info.loop_wall_s, 1e-9)
    out = {
        'mode': mode,
        'executor': executor,
        'variant': variant,
        'budget': VARIANTS[variant],
        'rate': rate,
        'sim_time_s': info.sim_time_s,
        'wall_time_s': info.loop_wall_s,
        'wall_per_sim_s': loop_wall / max(info.loop_sim_s, 1e-9),
        'speed_vs_real_time': info.loop_sim_s / loop_wall,
        'steps': steps,
        'us_per_step': 1e6 * loop_wall / max(info.loop_sim_s / 0.01, 1),
        'messages_per_step': per_step,
        'deliveries_recorded_per_step': sum(per_step.values()),
        'receivers': receivers,
        'deliveries_per_step': deliveries,
        'deliveries_per_step_total': sum(deliveries.values()),
        'cpu_ms_per_step': cpu_ms,
        'cpu_ms_per_step_total': sum(cpu_ms.values()),
        'planner_solve_ms_per_step': 1e3 * solve_s / steps,
        'cpu_ms_per_step_without_solves': sum(cpu_ms.values()) - 1e3 * solve_s / steps,
        'speed_without_solves': info.loop_sim_s / max(loop_wall - loop_solve_s, 1e-9),
        'run_wall_s_incl_startup_handshake': info.run_wall_s,
        'speed_incl_startup_handshake': info.sim_time_s / max(info.run_wall_s, 1e-9),
        'loop_sim_s': info.loop_sim_s,
        'loop_wall_s': info.loop_wall_s,
        'bag': str(info.bag),
        'summary': summary,
    }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='paper_linear')
    parser.add_argument('--sim-seconds', type=float, default=20.0)
    parser.add_argument('--realtime', type=float, default=0.0,
                        help='also run --realtime at rate 1.0 for this many seconds')
    parser.add_argument('--executors', default='events,single',
                        help='node executors to compare in lockstep (comma separated); '
                        'the variants run with the first, the others with the lean budget')
    parser.add_argument('--variants', default=','.join(VARIANTS),
                        help='delivery budgets to compare in lockstep (comma separated, of '
                        f'{", ".join(VARIANTS)})')
    parser.add_argument('--repeat', type=int, default=1,
                        help='run the lockstep list this many times (interleaved), ppc-sim '
                        'max(5, this) times; the median run of each is reported, every '
                        'speed is listed')
    parser.add_argument('--planner-iterations', type=int, default=0,
                        help='cap every plan at this many PANOC iterations (0 = as '
                        "configured); 1 isolates the graph's own cost from the planner")
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID of every graph run (default: a free one)')
    parser.add_argument('--bag-dir', default='/tmp/ppc_graph_bench_bags')
    parser.add_argument('--out', default=str(HERE / 'results' / 'graph_bench.json'))
    args = parser.parse_args()

    results = {
        'scenario': args.scenario,
        'host': {'cpus': os.cpu_count(), 'machine': platform.machine(),
                 'python': platform.python_version(),
                 'load_avg_at_start': os.getloadavg()},
        'targets': {'in_process_speed': 100.0, 'lockstep_graph_speed': 8.0,
                    'realtime_deadline_misses': 0},
        'planner_iterations': args.planner_iterations or 'as configured',
    }
    # the in-process loop (≈ 0.2 s a run) runs max(5, repeat) times; the median run is
    # reported (single runs on this shared machine varied by ±5 %), every speed is listed
    sims = [run_sim(args.scenario, args.sim_seconds, args.planner_iterations)
            for _ in range(max(5, args.repeat))]
    sims.sort(key=lambda r: r['speed_vs_real_time'])
    sim = dict(sims[len(sims) // 2])
    sim['speeds_vs_real_time'] = [r['speed_vs_real_time'] for r in sims]
    results['in_process'] = sim
    print(f'ppc-sim:             {sim["speed_vs_real_time"]:7.1f}x real time '
          f'({sim["us_per_step"]:.0f} us/step, planner {100 * sim["planner_share_of_wall"]:.0f}%'
          f' of it; runs: {", ".join(f"{v:.1f}" for v in sim["speeds_vs_real_time"])})',
          flush=True)
    executors = [e for e in args.executors.split(',') if e]
    runs = [(executors[0], v) for v in args.variants.split(',') if v]
    runs += [(e, 'lean') for e in executors[1:]]
    done: dict[str, list] = {}
    for executor, variant in runs * max(args.repeat, 1):
        graph = run_graph_once(args.scenario, args.sim_seconds, 'lockstep', 1.0,
                               Path(args.bag_dir), executor, variant, args.planner_iterations,
                               args.domain_id)
        key = f'lockstep_graph_{executor}_{variant}'
        done.setdefault(key, []).append(graph)
        print(f'ppc-graph --lockstep ({executor}, {variant}): '
              f'{graph["speed_vs_real_time"]:6.1f}x real time '
              f'({graph["us_per_step"]:.0f} us/step, '
              f'{graph["deliveries_per_step_total"]:.2f} deliveries/step, '
              f'{graph["cpu_ms_per_step_total"]:.2f} CPU ms/step, of which planner solves '
              f'{graph["planner_solve_ms_per_step"]:.2f}; without solves '
              f'{graph["speed_without_solves"]:.1f}x)', flush=True)
        print('  deliveries per step:', ', '.join(
            f'{k} {graph["messages_per_step"][k]:.2f}x{graph["receivers"][k]}'
            for k, v in graph['deliveries_per_step'].items() if v))
        print('  CPU ms per step:    ', ', '.join(f'{k} {v:.3f}' for k, v in
                                                   graph['cpu_ms_per_step'].items()))
    for key, graphs in done.items():
        graphs.sort(key=lambda g: g['speed_vs_real_time'])
        results[key] = graphs[len(graphs) // 2]
        results[key + '_speeds'] = [g['speed_vs_real_time'] for g in graphs]
        results[key + '_speeds_without_solves'] = [g['speed_without_solves'] for g in graphs]
        results[f'ratio_in_process_over_{key}'] = (
            sim['speed_vs_real_time'] / results[key]['speed_vs_real_time'])
    if args.realtime > 0:
        rt = run_graph_once(args.scenario, args.realtime, 'realtime', 1.0, Path(args.bag_dir),
                            planner_iterations=args.planner_iterations,
                            domain_id=args.domain_id)
        results['realtime_graph'] = rt
        dl = rt['summary'].get('controller_deadlines') or {}
        print(f'ppc-graph --realtime: {rt["speed_vs_real_time"]:.3f}x, controller deadline '
              f'misses {dl.get("deadline_misses")} of {dl.get("steps_measured")} steps, '
              f'latency {dl.get("latency_ms")}', flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2, default=str) + '\n')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
