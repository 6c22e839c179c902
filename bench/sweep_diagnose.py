"""Diagnose the collisions of a scenario sweep: what the robot, the plan and the planner did.

Usage::

    .venv/bin/python bench/sweep_diagnose.py bench/results/scenario_sweep_wide.json
        [--set section.key=value ...] [--jobs J] [--out /tmp/diagnosis.json]

Re-runs every colliding run of a ``bench/scenario_sweep.py`` result (same overrides unless
``--set`` is given) and reports at the contact (the loop stops at the first sample with a
negative clearance): time, obstacle (index, id, motion type, speed), the robot's body speed
and yaw rate, the reference (plan sampled at the tick) and the tracking error to it, the
reference's own clearance to the true obstacle (``ref_clear``: < 0 means the PLAN itself
violated the clearance; ≥ 0 means the robot deviated from a clear plan), the smallest
reference clearance over the last second, the last plans' status / fallback / start, and
the last NMPC plan's stage clearance to the obstacle as the planner predicted it
(constant velocity from the tick's obstacle state) and as it truly moved.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
from pathlib import Path

import numpy as np

from ppc_ros.planning import PlanStatus
from ppc_ros.scenario import load_scenario
from ppc_ros.sim import simulate
from ppc_ros.tools.sim_cli import parse_set


def _clearance(px, py, ob, robot_radius):
    return math.hypot(px - ob[0], py - ob[1]) - ob[4] - robot_radius


def diagnose(task: tuple[str, float, float, dict]) -> dict:
    """Re-run one colliding sweep run and describe its contact (see the module doc)."""
    name, dx, dy, overrides = task
    sc = load_scenario(name)
    start = [float(sc.start[0]) + dx, float(sc.start[1]) + dy, float(sc.start[2])]
    res = simulate(name, {**overrides, 'start': start})
    a = res.arrays
    rr = float(sc.robot_radius)
    k = len(a['t']) - 1
    t_c = a['t'][k]
    pose, obs = a['pose'][k], a['obstacles'][k]
    clear = np.hypot(obs[:, 0] - pose[0], obs[:, 1] - pose[1]) - obs[:, 4] - rr
    j = int(np.argmin(clear))
    spec = sc.obstacles[j]
    # the reference is recorded by the tracking step, which the contact sample does not run:
    # compare at the step before (10 ms earlier)
    kr = max(0, k - 1)
    ref, pose_r, obs_r = a['ref_pose'][kr], a['pose'][kr], a['obstacles'][kr]
    track_err = float(math.hypot(pose_r[0] - ref[0], pose_r[1] - ref[1]))
    ref_clear = _clearance(ref[0], ref[1], obs_r[j], rr)
    # towards the obstacle: how much of the tracking error points into it
    u = np.array([obs_r[j, 0] - pose_r[0], obs_r[j, 1] - pose_r[1]])
    u /= max(np.linalg.norm(u), 1e-12)
    err_into = float(np.dot(pose_r[:2] - ref[:2], u))
    # reference clearance over the last second
    k0 = max(0, k - 100)
    rc = np.hypot(a['ref_pose'][k0:k + 1, 0] - a['obstacles'][k0:k + 1, j, 0],
                  a['ref_pose'][k0:k + 1, 1] - a['obstacles'][k0:k + 1, j, 1]) \
        - a['obstacles'][k0:k + 1, j, 4] - rr
    rob = np.hypot(a['pose'][k0:k + 1, 0] - a['obstacles'][k0:k + 1, j, 0],
                   a['pose'][k0:k + 1, 1] - a['obstacles'][k0:k + 1, j, 1]) \
        - a['obstacles'][k0:k + 1, j, 4] - rr
    # planner decisions over the last 2 s
    recent = [d for d in res.plans if d.t >= t_c - 2.0]
    ticks = []
    for d in recent:
        sol = d.solved
        first = None
        if d.plan is not None:  # the published plan's stage-1..3 clearance, predicted
            ob0 = d.obstacles[j]
            st = d.plan.states[1:4]
            tau = d.plan.times[1:4] - d.t
            first = float(np.min(np.hypot(st[:, 0] - ob0[0] - ob0[2] * tau,
                                          st[:, 1] - ob0[1] - ob0[3] * tau) - ob0[4] - rr))
        ticks.append({'t': round(d.t, 2),
                      'status': None if sol is None else sol.status,
                      'viol': None if sol is None else float(sol.max_violation),
                      'fallback': d.fallback_reason, 'start': d.start,
                      'warning': d.warning,
                      'published_stage1_3_clear_mm': None if first is None
                      else round(first * 1e3, 1)})
    last = next((d for d in reversed(res.plans) if d.plan is not None), None)
    plan_pred = plan_true = None
    plan_info = {}
    if last is not None:
        p = last.plan
        t0 = last.t
        ob0 = last.obstacles[j]
        pred, true = [], []
        for i, ts in enumerate(p.times):
            x, y = p.states[i, 0], p.states[i, 1]
            tau = ts - t0
            pred.append(math.hypot(x - (ob0[0] + ob0[2] * tau), y - (ob0[1] + ob0[3] * tau))
                        - ob0[4] - rr)
            kk = int(round(ts / 0.01))
            if kk <= k:
                tob = a['obstacles'][kk, j]
            else:  # past the contact: extrapolate the last true state
                tob = a['obstacles'][k, j].copy()
                tob[:2] += tob[2:4] * (ts - t_c)
            true.append(_clearance(x, y, tob, rr))
        plan_pred, plan_true = float(min(pred)), float(min(true))
        plan_info = {'t_plan': round(t0, 2), 'status': p.status,
                     'argmin_stage_pred': int(np.argmin(pred)),
                     'stage_clear_pred_mm': [round(c * 1e3, 1) for c in pred[:8]],
                     'v_stages': [round(float(v), 3) for v in p.velocities[:6, 0]]}
    twist = a['body_twist'][k]
    first_bad = next((x['t'] for x in ticks if x['status'] != PlanStatus.CONVERGED), None)
    sat = float(np.mean(np.abs(a['torque'][k0:k + 1]) >= 0.99 * float(res.series.tau_max)))
    return {'scenario': name, 'offset_m': [dx, dy], 't_contact_s': round(float(t_c), 2),
            'clearance_mm': round(float(clear[j]) * 1e3, 2), 'obstacle_index': j,
            'obstacle_id': spec.get('id'), 'motion': spec['motion']['type'],
            'obstacle_speed': round(float(math.hypot(obs[j, 2], obs[j, 3])), 3),
            'v': round(float(twist[0]), 3), 'omega': round(float(twist[2]), 3),
            'reversing': bool(twist[0] < -0.01),
            'ref_v': round(float(a['ref_velocity'][k, 0]), 3),
            'track_err_mm': round(track_err * 1e3, 1),
            'err_into_obstacle_mm': round(err_into * 1e3, 1),
            'ref_clear_mm': round(ref_clear * 1e3, 1),
            'ref_clear_min_1s_mm': round(float(np.nanmin(rc)) * 1e3, 1),
            'robot_clear_1s_ago_mm': round(float(rob[0]) * 1e3, 1),
            'torque_sat_share_1s': round(sat, 2),
            'last_plan': plan_info,
            'plan_min_clear_pred_mm': None if plan_pred is None else round(plan_pred * 1e3, 1),
            'plan_min_clear_true_mm': None if plan_true is None else round(plan_true * 1e3, 1),
            'first_unconverged_in_2s': first_bad,
            'ticks_2s': ticks}


def main(argv: list[str] | None = None) -> int:
    """Diagnose every collision of a sweep result; prints a line per run, writes JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('sweep', type=Path, help='a bench/scenario_sweep.py JSON result')
    ap.add_argument('--set', action='append', default=None, metavar='KEY=VALUE')
    ap.add_argument('--jobs', type=int, default=1)
    ap.add_argument('--out', type=Path, default=Path('/tmp/sweep_diagnosis.json'))
    args = ap.parse_args(argv)
    data = json.loads(args.sweep.read_text())
    overrides = data.get('overrides', {}) if args.set is None else parse_set(args.set)
    tasks = [(r['scenario'], r['offset_m'][0], r['offset_m'][1], overrides)
             for r in data['runs'] if r['collision']]
    if args.jobs > 1:
        with multiprocessing.get_context('spawn').Pool(args.jobs) as pool:
            out = pool.map(diagnose, tasks)
    else:
        out = [diagnose(t) for t in tasks]
    for d in out:
        ticks = d['ticks_2s']
        bad = [f"{x['t']:.1f}:{x['status']}{'/FB ' + x['fallback'] if x['fallback'] else ''}"
               f"{'/W' if x['warning'] else ''}{'/odom' if x['start'] == 'odometry' else ''}"
               for x in ticks if x['status'] != PlanStatus.CONVERGED or x['fallback']
               or x['warning'] or x['start'] == 'odometry']
        print(f"{d['scenario']:16s} ({d['offset_m'][0]:+.3f},{d['offset_m'][1]:+.3f}) "
              f"t {d['t_contact_s']:6.2f} ob {d['obstacle_id']} ({d['motion']}, "
              f"{d['obstacle_speed']:.2f} m/s) clr {d['clearance_mm']:+.2f} mm  v {d['v']:+.3f} "
              f"w {d['omega']:+.3f} ref_v {d['ref_v']:+.3f}  track {d['track_err_mm']:.1f} mm "
              f"(into {d['err_into_obstacle_mm']:+.1f})  ref_clr {d['ref_clear_mm']:+.1f} "
              f"(min 1s {d['ref_clear_min_1s_mm']:+.1f})  plan pred/true "
              f"{d['plan_min_clear_pred_mm']}/{d['plan_min_clear_true_mm']} mm "
              f"(stages {d['last_plan'].get('stage_clear_pred_mm', [])[:4]})  sat "
              f"{d['torque_sat_share_1s']:.2f}  {' '.join(bad[-6:])}")
    args.out.write_text(json.dumps(out, indent=1) + '\n')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
