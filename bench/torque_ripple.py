"""Torque ripple of the closed loop on the shipped scenarios (in-process loop, ``ppc_ros.sim``).

Usage::

    .venv/bin/python bench/torque_ripple.py [--scenarios a,b] [--output FILE.json]

For every ``config/scenarios/*.yaml`` it runs ``ppc_ros.sim.simulate`` twice: ``paper`` (the
law as in the paper: ``feedforward_time_constant`` 0, command observer at the ESO's
bandwidth) and ``shipped`` (``config/controller.yaml``), and reports from the controller's
torque command τ_k (N·m, both wheels):

* ``rms_dtau``: RMS over k and wheels of τ_k − τ_{k−1} (N·m), the whole run;
* ``rms_dtau_unsat``: the same over the steps where neither τ_{k−1} nor τ_k is at the limit;
* ``rms_dtau_replan``: the same over the steps at a planning tick (k mod plan_every = 0);
* ``saturated``: share of steps with a wheel at ±tau_max;
* the summary's tracking error (rms, p95), goal reached, collision, min clearance.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ppc_ros.sim import StopReason, simulate

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    'paper': {'controller.feedforward_time_constant': 0.0,
              'controller.command_observer_bandwidth': 0.0},
    'shipped': {},
}


def ripple(torque: np.ndarray, tau_max: float, plan_every: int) -> dict:
    """Ripple metrics of a (K, 2) torque command series (N·m)."""
    d = np.diff(torque, axis=0)
    at_limit = np.any(np.abs(torque) >= tau_max * (1.0 - 1e-9), axis=1)
    unsat = ~(at_limit[1:] | at_limit[:-1])
    replan = (np.arange(1, torque.shape[0]) % plan_every) == 0

    def rms(rows):
        return float(np.sqrt(np.mean(d[rows] ** 2))) if np.any(rows) else float('nan')

    return {'rms_dtau': rms(np.ones(d.shape[0], dtype=bool)), 'rms_dtau_unsat': rms(unsat),
            'rms_dtau_replan': rms(replan), 'saturated': float(np.mean(at_limit))}


def run(name: str, overrides: dict) -> dict:
    """One scenario run → metrics row."""
    result = simulate(name, overrides)
    s = result.summary
    row = ripple(result.arrays['torque_cmd'], float(result.series.tau_max), 10)
    row.update({
        'stop_reason': result.stop_reason,
        'goal_reached': bool(s.get('goal_reached', result.stop_reason == StopReason.GOAL)),
        'collision': bool(s['collision']),
        'min_clearance_m': float(s['min_clearance_m']),
        'time_to_goal_s': s.get('time_to_goal_s'),
        'tracking_rms_m': float(s['tracking_error_m']['rms']),
        'tracking_p95_m': float(s['tracking_error_m']['p95']),
    })
    return row


def main() -> int:
    """Run the table; print it and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenarios', default='', help='comma-separated names (default: all shipped)')
    ap.add_argument('--output', default=str(ROOT / 'bench' / 'results' / 'torque_ripple.json'))
    args = ap.parse_args()
    names = ([n for n in args.scenarios.split(',') if n] or
             sorted(p.stem for p in (ROOT / 'config' / 'scenarios').glob('*.yaml')))
    rows: dict = {}
    head = (f'{"scenario":17s} {"variant":8s} {"rms dτ":>7s} {"unsat":>7s} {"replan":>7s} '
            f'{"sat %":>6s} {"trk rms":>8s} {"trk p95":>8s} {"goal":>5s} {"coll":>5s} '
            f'{"clear m":>8s}')
    print(head)
    for name in names:
        rows[name] = {}
        for variant, overrides in VARIANTS.items():
            r = run(name, overrides)
            rows[name][variant] = r
            print(f'{name:17s} {variant:8s} {r["rms_dtau"]:7.3f} {r["rms_dtau_unsat"]:7.3f} '
                  f'{r["rms_dtau_replan"]:7.3f} {100 * r["saturated"]:6.1f} '
                  f'{r["tracking_rms_m"]:8.4f} {r["tracking_p95_m"]:8.4f} '
                  f'{str(r["goal_reached"]):>5s} {str(r["collision"]):>5s} '
                  f'{r["min_clearance_m"]:8.3f}', flush=True)
        p, s = rows[name]['paper'], rows[name]['shipped']
        rows[name]['ratio_rms_dtau'] = s['rms_dtau'] / p['rms_dtau']
        rows[name]['ratio_rms_dtau_unsat'] = s['rms_dtau_unsat'] / p['rms_dtau_unsat']
        print(f'{"":17s} {"ratio":8s} {rows[name]["ratio_rms_dtau"]:7.2f} '
              f'{rows[name]["ratio_rms_dtau_unsat"]:7.2f}')
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({'variants': VARIANTS, 'scenarios': rows}, indent=2) + '\n')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
