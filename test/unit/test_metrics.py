"""ppc_ros.metrics against closed-form answers; the bag path against the fixture's generator."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.errors import InputError
from ppc_ros.metrics import SUMMARY_KEYS, RunSeries, clearances, compute_summary, goal_time

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'


def _line_run(n=1001, t_end=10.0, speed=0.5, **kw) -> RunSeries:
    """Robot along +x at constant speed, reference identical (zero tracking error)."""
    t = np.linspace(0.0, t_end, n)
    pose = np.stack([speed * t, np.zeros(n), np.zeros(n)], axis=1)
    twist = np.tile([speed, 0.0, 0.0], (n, 1))
    return RunSeries(t=t, pose=pose, twist=twist, ref_pose=pose.copy(), robot_radius=0.3, **kw)


def test_summary_has_exactly_the_spec_keys():
    s = compute_summary(_line_run())
    assert tuple(s) == SUMMARY_KEYS
    assert set(s['tracking_error_m']) == {'rms', 'p95', 'max'}
    assert set(s['planner_solve_ms']) == {'median', 'p90', 'max'}


def test_static_obstacle_clearance_closed_form():
    obs = np.array([[[5.0, 1.0, 0.0, 0.0, 0.2]]])
    s = compute_summary(_line_run(obstacle_t=[0.0], obstacles=obs))
    # closest approach at x = 5 (t = 10 s is sampled): 1.0 − (0.3 + 0.2)
    assert s['min_clearance_m'] == pytest.approx(0.5, abs=1e-12)
    assert s['collision'] is False
    obs[0, 0, 1] = 0.4
    s = compute_summary(_line_run(obstacle_t=[0.0], obstacles=obs))
    assert s['min_clearance_m'] == pytest.approx(-0.1, abs=1e-12)
    assert s['collision'] is True


def test_moving_obstacle_is_propagated_from_its_snapshot():
    # one snapshot at t=0: obstacle at (10, 2) moving (−1, 0) m/s; robot at 0.5 t on the x axis
    obs = np.array([[[10.0, 2.0, -1.0, 0.0, 0.2]]])
    run = _line_run(obstacle_t=[0.0], obstacles=obs)
    c = clearances(run)[:, 0]
    expect = np.hypot(0.5 * run.t - (10.0 - run.t), 2.0) - 0.5
    np.testing.assert_allclose(c, expect, atol=1e-12)
    # closest approach 2 − 0.5 at t = 20/3 s, between samples
    assert compute_summary(run)['min_clearance_m'] == pytest.approx(1.5, abs=1e-4)


def test_clearance_before_first_snapshot_is_ignored():
    obs = np.array([[[0.0, 0.0, 0.0, 0.0, 0.2]]])  # on the start, but only known from t=6 s
    run = _line_run(obstacle_t=[6.0], obstacles=obs)
    c = clearances(run)[:, 0]
    assert np.isnan(c[run.t < 6.0]).all()
    assert compute_summary(run)['min_clearance_m'] == pytest.approx(3.0 - 0.5, abs=1e-9)


def test_tracking_error_constant_offset_and_sine_rms():
    run = _line_run()
    run.ref_pose[:, 0] -= 0.03
    run.ref_pose[:, 1] += 0.04
    s = compute_summary(run)['tracking_error_m']
    for key in ('rms', 'p95', 'max'):
        assert s[key] == pytest.approx(0.05, abs=1e-12)
    run = _line_run(n=100001)
    run.ref_pose[:, 1] += 0.02 * np.sin(2 * np.pi * run.t)  # 10 full periods
    s = compute_summary(run)['tracking_error_m']
    assert s['rms'] == pytest.approx(0.02 / math.sqrt(2), rel=1e-4)
    assert s['max'] == pytest.approx(0.02, rel=1e-6)
    # p95 of |A sin| over full periods: A·sin(0.95·π/2)
    assert s['p95'] == pytest.approx(0.02 * math.sin(0.95 * math.pi / 2), rel=1e-3)


def test_rows_without_reference_are_left_out():
    run = _line_run()
    run.ref_pose[:500] = np.nan
    run.ref_pose[500:, 0] -= 0.01
    s = compute_summary(run)['tracking_error_m']
    assert s['rms'] == pytest.approx(0.01) and s['max'] == pytest.approx(0.01)


def test_time_to_goal_needs_tolerance_and_parking():
    t = np.linspace(0.0, 2.0, 201)
    x = np.minimum(t, 1.0)  # 1 m/s until x = 1 at t = 1 s, then parked
    pose = np.stack([x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    twist = np.stack([np.where(t < 1.0, 1.0, 0.0), np.zeros_like(t), np.zeros_like(t)], axis=1)
    run = RunSeries(t=t, pose=pose, twist=twist, ref_pose=pose, robot_radius=0.3,
                    goal=[1.0, 0.0, 0.0])
    # within 5 cm from t = 0.95 s, but moving at 1 m/s until t = 1 s
    assert goal_time(run) == pytest.approx(1.0)
    s = compute_summary(run)
    assert s['reached_goal'] is True and s['time_to_goal_s'] == pytest.approx(1.0)
    assert s['final_position_error_m'] == 0.0
    # a heading 0.1 rad off never counts
    run.goal = np.array([1.0, 0.0, 0.1])
    s = compute_summary(run)
    assert s['reached_goal'] is False and s['time_to_goal_s'] is None
    assert s['final_heading_error_rad'] == pytest.approx(0.1)


def test_heading_error_wraps_across_pi():
    run = _line_run(speed=0.0, goal=[0.0, 0.0, math.pi])
    run.pose[:, 2] = -math.pi + 0.01
    s = compute_summary(run)
    assert s['final_heading_error_rad'] == pytest.approx(0.01, abs=1e-12)
    assert s['reached_goal'] is True and s['time_to_goal_s'] == 0.0


def test_torque_saturation_fraction_and_solve_stats():
    tau = np.zeros((100, 2))
    tau[:20, 0] = 10.0
    tau[20:25, 1] = -10.0
    tau[25:30, 0] = 9.99  # close to, but not at, the limit
    run = _line_run(torque_t=np.arange(100) * 0.01, torque=tau,
                    solve_t=[0, 1, 2, 3, 4], solve_time_s=[1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    s = compute_summary(run)
    assert s['torque_saturation_fraction'] == pytest.approx(0.25)
    assert s['planner_solve_ms']['median'] == pytest.approx(3.0)
    assert s['planner_solve_ms']['p90'] == pytest.approx(4.6)
    assert s['planner_solve_ms']['max'] == pytest.approx(5.0)


def test_missing_data_gives_none_not_errors():
    s = compute_summary(_line_run())
    assert s['min_clearance_m'] is None and s['collision'] is False
    assert s['reached_goal'] is False and s['final_position_error_m'] is None
    assert s['planner_solve_ms'] == {'median': None, 'p90': None, 'max': None}
    assert s['torque_saturation_fraction'] is None


def test_shapes_and_settings_are_validated():
    run = _line_run()
    with pytest.raises(InputError, match='pose'):
        RunSeries(t=run.t, pose=run.pose[:, :2], twist=run.twist, ref_pose=run.ref_pose,
                  robot_radius=0.3)
    with pytest.raises(InputError, match='goal'):
        RunSeries(t=run.t, pose=run.pose, twist=run.twist, ref_pose=run.ref_pose,
                  robot_radius=0.3, goal=[1.0, 2.0])
    with pytest.raises(InputError, match='position_tolerance'):
        compute_summary(run, position_tolerance=0.0)


def test_metrics_module_imports_no_ros():
    code = ("import sys, ppc_ros.metrics; bad = sorted(m for m in sys.modules if m.split('.')[0] "
            "in ('rclpy', 'rosbags', 'mcap', 'nav_msgs', 'geometry_msgs')); print(bad); "
            "sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _fixture_generator():
    path = FIXTURE.parent / 'make_fixture.py'
    spec = importlib.util.spec_from_file_location('make_fixture', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bag_summary_equals_summary_of_the_generators_arrays():
    """Bag → messages → series → metrics equals metrics of the generator's own arrays."""
    from ppc_ros.bags.series import summary_from_bag

    gen = _fixture_generator()
    t = np.arange(601) * 0.01
    pose = np.array([gen.actual_pose(x) for x in t])
    ref = np.array([gen.reference(x)[0] for x in t])
    twist = np.zeros((601, 3))
    obs = np.array([gen.obstacles(x) for x in t[::10]])
    tau = np.array([gen.torques(x, gen.reference(x)[2]) for x in t])
    for k, x in enumerate(t):
        vel = gen.reference(x)[1]
        twist[k] = (0.0, 0.0, 0.0) if x >= gen.T_MOVE else (vel[0] - 0.003, 0.002 * (vel[0] > 0),
                                                            vel[1])
    run = RunSeries(t=t, pose=pose, twist=twist, ref_pose=ref, robot_radius=gen.ROBOT_RADIUS,
                    goal=gen.GOAL, obstacle_t=t[::10], obstacles=obs, torque_t=t, torque=tau)
    direct = compute_summary(run)
    from_bag = summary_from_bag(FIXTURE)
    for key in ('reached_goal', 'collision', 'time_to_goal_s', 'torque_saturation_fraction',
                'sim_time_s'):
        assert from_bag[key] == direct[key], key
    for key in ('min_clearance_m', 'final_position_error_m', 'final_heading_error_rad'):
        assert from_bag[key] == pytest.approx(direct[key], abs=1e-9), key
    # the bag's reference is the 10 Hz plan sampled with the planner's Euler model, the
    # generator's is exact: they agree to a few mm
    for key in ('rms', 'max'):
        assert from_bag['tracking_error_m'][key] == pytest.approx(
            direct['tracking_error_m'][key], abs=3e-3)
    assert from_bag['scenario'] == 'synthetic_fixture'
    assert from_bag['bag'] == str(FIXTURE)


def test_bag_with_tracked_reference_takes_it_and_decodes_no_plan(tmp_path, monkeypatch):
    """A bag holding /controller/reference: the metrics use that sample, not the plans."""
    from ppc_ros.bags import series

    gen = _fixture_generator()
    bag = gen.make_bag(tmp_path / 'tracked', tracked_reference=True)
    legacy = series.summary_from_bag(FIXTURE)

    def no_plans(raw):
        raise AssertionError('a /reference_trajectory message was decoded')

    monkeypatch.setattr(series, 'plan_from_cdr', no_plans)
    from_bag = series.summary_from_bag(bag)
    t = np.arange(601) * 0.01
    err = np.array([np.hypot(*(gen.actual_pose(x)[:2] - gen.reference(x)[0][:2])) for x in t])
    # the recorded sample is the generator's exact reference: equal to rounding
    assert from_bag['tracking_error_m']['max'] == pytest.approx(err.max(), abs=1e-9)
    assert from_bag['tracking_error_m']['rms'] == pytest.approx(np.sqrt(np.mean(err**2)),
                                                                abs=1e-9)
    for key in ('reached_goal', 'time_to_goal_s', 'min_clearance_m', 'final_position_error_m'):
        assert from_bag[key] == legacy[key], key
