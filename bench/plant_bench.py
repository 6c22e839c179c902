"""Wall time of one 0.01 s plant step with the paper's disturbances on (target ≤ 30 µs).

Times ``Plant.step`` (compiled RK4 kernel, 4 sub-steps, building the PlantState included)
call by call and reports the median, p90 and the batch mean, next to a plain NumPy RK4 of
the same ODE (the obvious implementation) as a ratio in the same run. Writes
``bench/results/plant.json``.

    .venv/bin/python bench/plant_bench.py [--steps 20000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from ppc_ros.model import VehicleParams
from sim_node.disturbance import PaperDisturbance
from sim_node.plant import Plant

TS = 0.01
TARGET_US = 30.0


def numpy_rk4_step(s, tau, t, p, dist, n_sub=4):
    """The same ODE, written the obvious way with NumPy arrays (for the ratio)."""
    m = np.diag([p.effective_mass, p.effective_inertia])
    b = np.array([[1.0, 1.0], [p.b, -p.b]]) / p.r
    tau = np.clip(tau, -p.tau_max, p.tau_max)

    def f(t, s):
        _, _, mu, tdr, tdl = dist.eval(t)
        mu_dot = dist.rates(t)[2]
        th, nu = s[2], s[3:]
        h1 = p.first_moment * nu[1] * np.array([[0.0, -1.0], [1.0, 0.0]])
        h_skid = np.array([-p.translating_mass * mu * nu[1], p.first_moment * mu_dot])
        nu_dot = np.linalg.solve(m, b @ (tau - np.array([tdr, tdl])) - h1 @ nu - h_skid)
        xdot = np.array([math.cos(th) * nu[0] - math.sin(th) * mu,
                         math.sin(th) * nu[0] + math.cos(th) * mu, nu[1]])
        return np.concatenate([xdot, nu_dot])

    h = TS / n_sub
    for i in range(n_sub):
        ti = t + i * h
        k1 = f(ti, s)
        k2 = f(ti + h / 2, s + h / 2 * k1)
        k3 = f(ti + h / 2, s + h / 2 * k2)
        k4 = f(ti + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=20000)
    ap.add_argument('--json', type=Path,
                    default=Path(__file__).resolve().parent / 'results' / 'plant.json')
    args = ap.parse_args()

    rng = np.random.default_rng(0)
    torques = rng.uniform(-12.0, 12.0, size=(args.steps, 2))
    plant = Plant(disturbance=PaperDisturbance())
    for tau in torques[:200]:  # compile and warm up
        plant.step(tau, TS)
    plant.reset()
    per_call = np.empty(args.steps)
    clock = time.perf_counter_ns
    for i, tau in enumerate(torques):
        t0 = clock()
        plant.step(tau, TS)
        per_call[i] = clock() - t0
    plant.reset()
    t0 = time.perf_counter()
    for tau in torques:
        plant.step(tau, TS)
    batch_us = (time.perf_counter() - t0) / args.steps * 1e6

    p, dist = VehicleParams(), PaperDisturbance()
    n_ref = min(2000, args.steps)
    s = np.zeros(5)
    t0 = time.perf_counter()
    for k in range(n_ref):
        s = numpy_rk4_step(s, torques[k], k * TS, p, dist)
    numpy_us = (time.perf_counter() - t0) / n_ref * 1e6

    median_us = float(np.median(per_call)) / 1e3
    result = {
        'benchmark': 'plant_step',
        'step_s': TS,
        'substeps': 4,
        'disturbance': 'paper',
        'steps': args.steps,
        'median_us': round(median_us, 3),
        'p90_us': round(float(np.percentile(per_call, 90)) / 1e3, 3),
        'batch_mean_us': round(batch_us, 3),
        'numpy_reference_us': round(numpy_us, 1),
        'speedup_vs_numpy': round(numpy_us / median_us, 1),
        'realtime_factor': round(TS * 1e6 / median_us, 0),
        'target_us': TARGET_US,
        'meets_target': median_us <= TARGET_US,
        'python': platform.python_version(),
        'machine': platform.machine(),
    }
    print(f'plant step (0.01 s, paper disturbances, RK4 x4): median {median_us:.2f} us, '
          f'p90 {result["p90_us"]:.2f} us, batch mean {batch_us:.2f} us '
          f'(target <= {TARGET_US:.0f} us: {"met" if result["meets_target"] else "MISSED"})')
    print(f'NumPy RK4 of the same ODE: {numpy_us:.1f} us/step '
          f'-> kernel is {result["speedup_vs_numpy"]}x faster; '
          f'{result["realtime_factor"]:.0f}x faster than real time')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + '\n')
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
