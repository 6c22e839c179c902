"""Controller benchmark: compute time per step and the closed-loop tracking tables.

Usage::

    .venv/bin/python bench/controller_bench.py [--quick] [--output bench/results/controller.json]

Part 1 times ``TrackingController.step`` (inputs → ``ControlOutput``, median of many calls on
inputs recorded from a real run; target ≤ 30 µs), the bare kernel, ``ReferenceTrajectory
.sample``, ``Plant.step`` and one whole in-process loop step (real-time factor = Ts / step).
Part 2 runs plant + controller on every reference profile under the paper's disturbance,
with the tuned gains of ``config/controller.yaml`` and the untuned defaults, ESO on and off,
and prints the tracking-error std (reference frame: along-track, cross-track, heading) over
the evaluation window (after 5 s; straight: 5–16 s, the constant-speed part) and over the
whole run, plus the world-frame std, velocity-error RMS, ESO error against the plant's lumped
disturbance, torque peak, and the ESO-off/on ratios, side by side.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from ppc_ros.control import ControllerSettings, TrackingController, kernels
from ppc_ros.control.closed_loop import run_tracking, tracking_stats
from ppc_ros.control.trajectories import PROFILES, reference_profile
from sim_node.plant import Plant

ROOT = Path(__file__).resolve().parents[1]
TARGET_STD = (0.01, 0.013, 0.009)  # paper Fig. 4d: x (m), y (m), θ (rad)
WINDOWS = {'straight': (5.0, 16.0)}
DEFAULT_WINDOW = (5.0, None)


def _median_us(fn, n: int, repeats: int = 5) -> float:
    per = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(n)
        per.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(per)


def timing(settings: ControllerSettings, n: int) -> dict:
    ref = reference_profile('figure_eight')
    run = run_tracking(ref, settings)
    k = run.times.shape[0]
    inputs = [(run.pose[i].copy(), run.wheel_velocity[i].copy(), run.ref_pose[i].copy(),
               run.ref_velocity[i].copy(), ref.accelerations[min(i, k - 2)].copy())
              for i in range(k)]
    ctl = TrackingController(settings)

    def step_loop(m):
        for i in range(m):
            ctl.step(*inputs[i % k])

    p, st, out = ctl._params, ctl._state, ctl._out  # the workspace, to time the bare kernel

    def kernel_loop(m):
        for i in range(m):
            a = inputs[i % k]
            kernels.controller_step(a[0], a[1], a[2], a[3], a[4], p, st, out)

    ts = ref.times

    def sample_loop(m):
        for i in range(m):
            ref.sample(ts[i % k])

    plant = Plant()

    def plant_loop(m):
        plant.reset()
        for _ in range(m):
            plant.step((1.0, 0.9), 0.01)

    def loop_run(m):
        run_tracking(ref, settings)

    step_us = _median_us(step_loop, n)
    loop_total = _median_us(loop_run, 1, repeats=3) * 1.0  # µs per run
    loop_step_us = loop_total / k
    return {
        'controller_step_us_median': step_us,
        'kernel_only_us_median': _median_us(kernel_loop, n),
        'reference_sample_us_median': _median_us(sample_loop, n),
        'plant_step_us_median': _median_us(plant_loop, n),
        'closed_loop_step_us': loop_step_us,
        'closed_loop_realtime_factor': 0.01 / (loop_step_us * 1e-6),
        'target_controller_step_us': 30.0,
        'calls': n,
    }


def tracking_table(tuned: ControllerSettings, untuned: ControllerSettings) -> list[dict]:
    rows = []
    for name in PROFILES:
        ref = reference_profile(name)
        start, end = WINDOWS.get(name, DEFAULT_WINDOW)
        for label, s in (('tuned', tuned), ('untuned', untuned)):
            per = {}
            for eso in (True, False):
                run = run_tracking(ref, s.replace(use_eso=eso))
                win = tracking_stats(run, start, end)
                full = tracking_stats(run)
                per[eso] = win
                rows.append({
                    'reference': name, 'gains': label, 'eso': eso,
                    'window_s': win['window_s'],
                    'std_ref_window': win['error_ref']['std'],
                    'std_ref_full': full['error_ref']['std'],
                    'rms_ref_window': win['error_ref']['rms'],
                    'std_world_window': win['error_world']['std'],
                    'velocity_error_rms': win['velocity_error']['rms'],
                    'eso_rms_error': win['eso_rms_error'],
                    'lumped_rms': win['lumped_rms'],
                    'torque_max_abs': full['torque_max_abs'],
                    'saturation_fraction': full['saturation_fraction'],
                    'meets_target_window': bool(np.all(
                        np.array(win['error_ref']['std']) <= TARGET_STD)),
                    'diverged': run.diverged,
                })
            rows[-2]['eso_off_over_on_rms_ref'] = (
                np.array(per[False]['error_ref']['rms'])
                / np.array(per[True]['error_ref']['rms'])).tolist()
            rows[-2]['eso_off_over_on_velocity_rms'] = (
                np.array(per[False]['velocity_error']['rms'])
                / np.array(per[True]['velocity_error']['rms'])).tolist()
    return rows


def _fmt(v, scale=(100.0, 100.0, 1.0), digits=3) -> str:
    return ' '.join(f'{x * s:.{digits}f}' for x, s in zip(v, scale, strict=False))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer timing calls')
    ap.add_argument('--output', type=Path, default=ROOT / 'bench/results/controller.json')
    args = ap.parse_args(argv)
    tuned = ControllerSettings.from_yaml(ROOT / 'config/controller.yaml')
    untuned = tuned.with_gains(ControllerSettings().gains)
    n = 5000 if args.quick else 40000
    run_tracking(reference_profile('straight'), tuned)  # compile/load the kernels first
    t = timing(tuned, n)
    print('== compute time per step (median) ==')
    for key in ('controller_step_us_median', 'kernel_only_us_median',
                'reference_sample_us_median', 'plant_step_us_median', 'closed_loop_step_us'):
        print(f'{key:30s} {t[key]:8.2f} µs')
    print(f'{"closed_loop_realtime_factor":30s} {t["closed_loop_realtime_factor"]:8.0f} ×')
    print(f'controller step / 30 µs target = {t["controller_step_us_median"] / 30.0:.2f}')
    rows = tracking_table(tuned, untuned)
    print('\n== tracking error std, reference frame (x cm, y cm, θ rad); '
          'target 1.0 1.3 0.009 ==')
    print(f'{"reference":14s} {"gains":8s} eso  {"window std":22s} {"full-run std":22s} '
          f'{"world std (win)":22s} {"vel-err rms":16s} {"ESO err (N,Nm)":16s} τmax  off/on rms')
    for r in rows:
        ratio = r.get('eso_off_over_on_rms_ref')
        print(f'{r["reference"]:14s} {r["gains"]:8s} {"on " if r["eso"] else "off"}  '
              f'{_fmt(r["std_ref_window"]):22s} {_fmt(r["std_ref_full"]):22s} '
              f'{_fmt(r["std_world_window"]):22s} '
              f'{_fmt(r["velocity_error_rms"], (1, 1), 4):16s} '
              f'{_fmt(r["eso_rms_error"], (1, 1), 3):16s} {r["torque_max_abs"]:5.2f} '
              f'{_fmt(ratio, (1, 1, 1), 2) if ratio else ""}')
    result = {
        'command': 'bench/controller_bench.py' + (' --quick' if args.quick else ''),
        'machine': platform.platform(), 'python': platform.python_version(),
        'tuned_gains': list(tuned.gains), 'untuned_gains': list(untuned.gains),
        'settings': tuned.to_dict(), 'timing': t, 'target_std': TARGET_STD,
        'tracking': rows,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=1) + '\n')
    print(f'\nwrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
