"""Controller benchmark: compute time per step and the closed-loop tracking tables.

Usage::

    .venv/bin/python bench/controller_bench.py [--quick] [--output bench/results/controller.json]

Part 1 times ``TrackingController.step`` (inputs → ``ControlOutput``, median of many calls on
inputs recorded from a real run; target ≤ 30 µs), the bare kernel, ``ReferenceTrajectory
.sample``, ``Plant.step`` and one whole in-process loop step (real-time factor = Ts / step).
Part 2 runs plant + controller on every reference profile under the paper's disturbance,
with the tuned gains of ``config/controller.yaml``, the skid compensation off and the default
rest gain k_theta_rest (``tuned``, the EPKC of the paper), the untuned default gains, and the
shipped settings (``skid``: lateral-skid compensation on, ``skid_observer_bandwidth`` 5,
``k_theta_rest`` 5), ESO on and off, and prints
the tracking-error std (reference frame: along-track, cross-track, heading) over the
evaluation window (after 5 s; straight: 5–16 s, the constant-speed part) and over the whole
run, the window mean, the world-frame std, velocity-error RMS, ESO error against the plant's
lumped disturbance, the skid estimate's error, torque peak, and the ESO-off/on ratios, side
by side. Part 3 computes, per reference and window, the least-squares bound of
:mod:`ppc_ros.control.skid_bound` (the smallest J = Σ std_i²/σ_i² any controller can reach
under the skid; J > 3 means some axis must miss) for the motion-scaled skid μ(t) the plant
applies on the reference's motion, with the means free and with the along-track mean held
at 0, and for the paper's constant μ = 0.03, next to the J the ``tuned`` and ``skid``
variants reach.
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
from ppc_ros.control.skid_bound import skid_spread_bound
from ppc_ros.control.trajectories import PROFILES, profile_velocity, reference_profile
from ppc_ros.model import VehicleParams
from ppc_ros.plant.disturbance import PaperDisturbance
from ppc_ros.plant.plant import Plant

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


def tracking_table(variants: dict[str, ControllerSettings]) -> list[dict]:
    rows = []
    for name in PROFILES:
        ref = reference_profile(name)
        start, end = WINDOWS.get(name, DEFAULT_WINDOW)
        for label, s in variants.items():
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
                    'mean_ref_window': win['error_ref']['mean'],
                    'std_ref_full': full['error_ref']['std'],
                    'rms_ref_window': win['error_ref']['rms'],
                    'std_world_window': win['error_world']['std'],
                    'velocity_error_rms': win['velocity_error']['rms'],
                    'eso_rms_error': win['eso_rms_error'],
                    'lumped_rms': win['lumped_rms'],
                    'skid_rms_error': win['skid_rms_error'],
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


def skid_series(times, v, w, disturbance=None, params: VehicleParams | None = None):
    """Lateral skid μ(t_k) (m/s) the plant applies to a robot moving at (v_k, ω_k) at t_k.

    The plant's motion scaling (``ppc_ros.plant.disturbance``, M5: μ = g(ν1)·μp, zero at rest,
    signed with travel) evaluated on the reference's motion, so the bound stays a property
    of the reference, not of a controller; ``disturbance`` defaults to the paper profile
    the tracking runs use.
    """
    dist = PaperDisturbance() if disturbance is None else disturbance
    b = (VehicleParams() if params is None else params).b
    return np.array([dist.applied(t, (vk, wk), b)[2] for t, vk, wk in zip(times, v, w,
                                                                         strict=True)])


def bound_table(variants: dict[str, ControllerSettings], mu_constant: float = 0.03) -> list[dict]:
    """The skid spread bound per reference window next to what each variant reaches.

    The bound uses the motion-scaled μ(t) of :func:`skid_series` (what the runs' plant
    applies); ``bound_constant_mu_J`` is the same bound under the paper's literal constant
    μ = ``mu_constant`` (``scaling: constant``).
    """
    sigma = np.array(TARGET_STD)
    rows = []
    for name in PROFILES:
        start, end = WINDOWS.get(name, DEFAULT_WINDOW)
        achieved = {}
        for label, settings in variants.items():
            run = run_tracking(reference_profile(name), settings)
            win = tracking_stats(run, start, end)
            std = np.array(win['error_ref']['std'])
            achieved[label] = float(np.sum(std**2 / sigma**2))
        k0, k1 = (int(round(t / run.period)) for t in win['window_s'])
        times = run.times[k0:k1]
        v, w, _, _ = profile_velocity(name, times)
        mu = skid_series(times, v, w)[:-1]  # μ held over each sample step
        free = skid_spread_bound(v, w, mu, sigma)
        pinned = skid_spread_bound(v, w, mu, sigma, pinned_mean=(0.0, None, None))
        const = skid_spread_bound(v, w, mu_constant, sigma)
        rows.append({
            'reference': name, 'window_s': win['window_s'], 'achieved_J': achieved,
            'mu_mean': float(np.mean(mu)), 'mu_abs_max': float(np.max(np.abs(mu))),
            'bound_free_J': free.normalized, 'bound_free_std': free.std.tolist(),
            'bound_free_mean': free.mean.tolist(),
            'bound_along_mean0_J': pinned.normalized,
            'bound_along_mean0_std': pinned.std.tolist(),
            'bound_constant_mu_J': const.normalized,
        })
    return rows


def _fmt(v, scale=(100.0, 100.0, 1.0), digits=3) -> str:
    return ' '.join(f'{x * s:.{digits}f}' for x, s in zip(v, scale, strict=False))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer timing calls')
    ap.add_argument('--output', type=Path, default=ROOT / 'bench/results/controller.json')
    args = ap.parse_args(argv)
    skid = ControllerSettings.from_yaml(ROOT / 'config/controller.yaml')  # shipped
    # the paper's EPKC: compensation off, the ControllerSettings rest gain
    tuned = skid.replace(skid_observer_bandwidth=0.0,
                         k_theta_rest=ControllerSettings().k_theta_rest)
    untuned = tuned.with_gains(ControllerSettings().gains)
    n = 5000 if args.quick else 40000
    run_tracking(reference_profile('straight'), tuned)  # compile/load the kernels first
    t = timing(skid, n)
    print('== compute time per step (median) ==')
    for key in ('controller_step_us_median', 'kernel_only_us_median',
                'reference_sample_us_median', 'plant_step_us_median', 'closed_loop_step_us'):
        print(f'{key:30s} {t[key]:8.2f} µs')
    print(f'{"closed_loop_realtime_factor":30s} {t["closed_loop_realtime_factor"]:8.0f} ×')
    print(f'controller step / 30 µs target = {t["controller_step_us_median"] / 30.0:.2f}')
    rows = tracking_table({'tuned': tuned, 'untuned': untuned, 'skid': skid})
    print('\n== tracking error std, reference frame (x cm, y cm, θ rad); '
          'target 1.0 1.3 0.009 ==')
    print('(tuned = shipped gains, skid compensation off; skid = shipped, compensation on)')
    print(f'{"reference":14s} {"gains":8s} eso  {"window std":22s} {"window mean":22s} '
          f'{"full-run std":22s} {"world std (win)":22s} {"vel-err rms":16s} '
          f'{"ESO err (N,Nm)":16s} τmax  off/on rms')
    for r in rows:
        ratio = r.get('eso_off_over_on_rms_ref')
        print(f'{r["reference"]:14s} {r["gains"]:8s} {"on " if r["eso"] else "off"}  '
              f'{_fmt(r["std_ref_window"]):22s} {_fmt(r["mean_ref_window"]):22s} '
              f'{_fmt(r["std_ref_full"]):22s} '
              f'{_fmt(r["std_world_window"]):22s} '
              f'{_fmt(r["velocity_error_rms"], (1, 1), 4):16s} '
              f'{_fmt(r["eso_rms_error"], (1, 1), 3):16s} {r["torque_max_abs"]:5.2f} '
              f'{_fmt(ratio, (1, 1, 1), 2) if ratio else ""}')
    skid_err = max(r['skid_rms_error'] for r in rows if r['gains'] == 'skid')
    print(f'skid estimate μ̂ − μ RMS over the windows (skid): ≤ {skid_err:.2e} m/s')
    bounds = bound_table({'tuned': tuned, 'skid': skid})
    print('\n== skid spread bound J = Σ std_i²/σ_i² (J > 3: some axis must miss); μ(t) as the '
          'plant applies it on the reference motion ==')
    print(f'{"reference":14s} {"mean μ":>8s} {"J tuned":>9s} {"J skid":>8s} {"bound J":>9s} '
          f'{"bound std":22s} {"bound mean":22s} {"bound J, along mean 0":>22s} '
          f'{"bound J, μ 0.03":>16s}')
    for b in bounds:
        a = b['achieved_J']
        print(f'{b["reference"]:14s} {b["mu_mean"]:8.4f} {a["tuned"]:9.3f} {a["skid"]:8.3f} '
              f'{b["bound_free_J"]:9.3f} '
              f'{_fmt(b["bound_free_std"]):22s} {_fmt(b["bound_free_mean"]):22s} '
              f'{b["bound_along_mean0_J"]:22.3f} {b["bound_constant_mu_J"]:16.3f}')
    result = {
        'command': 'bench/controller_bench.py' + (' --quick' if args.quick else ''),
        'machine': platform.platform(), 'python': platform.python_version(),
        'tuned_gains': list(tuned.gains), 'untuned_gains': list(untuned.gains),
        'variants': {'tuned': 'config/controller.yaml with skid_observer_bandwidth 0 and the '
                              'default k_theta_rest',
                     'untuned': 'tuned with the default k_x, k_y, k_theta',
                     'skid': 'config/controller.yaml (skid_observer_bandwidth '
                             f'{skid.skid_observer_bandwidth})'},
        'settings': skid.to_dict(), 'timing': t, 'target_std': TARGET_STD,
        'tracking': rows, 'skid_bound': bounds,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=1) + '\n')
    print(f'\nwrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
