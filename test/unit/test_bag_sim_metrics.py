"""The metrics ``ppc-bag info`` computes from a recording equal the in-process loop's.

The in-process run (``ppc_ros.sim.simulate``) is written as the bag the graph's recorder
writes (``test/bags/sim_bag.py``: every message from the function its node publishes it
with); the bag side must then recover the reference the controller tracked at every step
(from ``/controller/reference``, or re-sampled from the plans in a bag without it) and the
SPEC §6 summary of the loop, to 1e-9 m.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.bags.info import info_dict
from ppc_ros.bags.series import METRIC_TOPICS, load_bag_data, sample_reference
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.tracking_supervisor import SupervisorSettings

BAGS = Path(__file__).resolve().parents[1] / 'bags'
SECONDS = 4.0
TOL = 1e-9  # m, rad


def _sim_bag_module():
    spec = importlib.util.spec_from_file_location('sim_bag', BAGS / 'sim_bag.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    from ppc_ros.sim import build, simulate

    overrides = {'time_limit_s': SECONDS}
    components = build('paper_linear', overrides)
    result = simulate('paper_linear', overrides)
    root = tmp_path_factory.mktemp('sim_bags')
    rec = _sim_bag_module().record_sim
    bag = rec(result, components, root / 'run')
    graph_like = rec(result, components, root / 'graph_like', repeat_first=14)
    old = rec(result, components, root / 'old', reference=False)
    no_plans = rec(result, components, root / 'no_plans', plans=False)
    return result, bag, graph_like, old, no_plans


@pytest.mark.parametrize('which', ['recorded', 'resampled'])
def test_bag_reference_is_the_reference_the_controller_tracked(run, which):
    result, bag, _, old, _ = run
    bag = bag if which == 'recorded' else old
    data = load_bag_data(bag, topics=METRIC_TOPICS)
    assert (data.reference_t.shape[0] > 0) == (which == 'recorded')
    ref, _ = data.reference_at(data.odom_t)
    sim_ref = result.arrays['ref_pose']
    assert ref.shape == sim_ref.shape
    # NaN exactly where the loop tracked no plan (its last sample: it stops before the
    # controller runs), and the same numbers elsewhere: the controller's sampler
    assert np.array_equal(np.isnan(ref), np.isnan(sim_ref))
    assert np.isnan(sim_ref[-1]).all()
    ok = ~np.isnan(sim_ref)
    assert ok.sum() == 3 * (sim_ref.shape[0] - 1)
    assert np.abs(ref[ok] - sim_ref[ok]).max() <= 1e-12
    # Ω_r too (export's v_ref, ω_ref columns)
    _, omega = data.reference_at(data.wheel_t)
    ok_v = ~np.isnan(result.arrays['ref_velocity'])
    assert np.array_equal(np.isnan(omega), ~ok_v)
    assert np.abs(omega[ok_v] - result.arrays['ref_velocity'][ok_v]).max() <= 1e-12
    # every topic loaded (plot, export) or only the metrics' (info): the same reference
    full = load_bag_data(bag)
    assert full.last_command_t == data.last_command_t == result.arrays['t'][-2]
    assert np.array_equal(full.reference_at(full.odom_t)[0], ref, equal_nan=True)


@pytest.mark.parametrize('which', ['bag', 'graph_like', 'old'])
def test_bag_summary_equals_the_in_process_summary(run, which):
    result, bag, graph_like, old, _ = run
    path = {'bag': bag, 'graph_like': graph_like, 'old': old}[which]
    got = info_dict(path)['metrics']
    want = result.summary
    for key in ('rms', 'p95', 'max'):
        assert want['tracking_error_m'][key] > 1e-4  # a real error, not a trivial zero
        assert got['tracking_error_m'][key] == pytest.approx(want['tracking_error_m'][key],
                                                             abs=TOL), key
    for key in ('min_clearance_m', 'final_position_error_m', 'final_heading_error_rad',
                'sim_time_s'):
        assert got[key] == pytest.approx(want[key], abs=TOL), key
    for key in ('scenario', 'reached_goal', 'collision', 'time_to_goal_s',
                'torque_saturation_fraction'):
        assert got[key] == want[key], key
    for key in ('median', 'p90', 'max'):  # ms through a repr'd diagnostics string
        assert got['planner_solve_ms'][key] == pytest.approx(want['planner_solve_ms'][key],
                                                             rel=1e-12), key


def test_tracking_error_comes_from_the_recorded_reference(run, tmp_path):
    result, _, _, _, no_plans = run
    # no plan in the bag: nothing to re-sample, the recorded reference alone gives the error
    data = load_bag_data(no_plans, topics=METRIC_TOPICS)
    assert data.plans == [] and data.reference_t.shape[0] > 0
    got = info_dict(no_plans)['metrics']['tracking_error_m']
    for key in ('rms', 'p95', 'max'):
        assert got[key] == pytest.approx(result.summary['tracking_error_m'][key], abs=TOL)
    # and a recorded reference 3 cm off in y moves the error by exactly that (the plans
    # that are in the bag are not used)
    from ppc_ros.sim import build

    shifted = dict(result.arrays)
    shifted['ref_pose'] = result.arrays['ref_pose'] + np.array([0.0, 0.03, 0.0])
    fake = type(result)(summary=result.summary, series=result.series, arrays=shifted,
                        steps=result.steps, plans=result.plans)
    bag = _sim_bag_module().record_sim(fake, build('paper_linear', {'time_limit_s': SECONDS}),
                                       tmp_path / 'shifted')
    d = load_bag_data(bag, topics=METRIC_TOPICS)
    assert d.plans  # the true plans are there ...
    err = d.run_series().pose[:, 1] - d.run_series().ref_pose[:, 1]
    want = result.arrays['pose'][:, 1] - shifted['ref_pose'][:, 1]
    ok = ~np.isnan(want)
    assert np.abs(err[ok] - want[ok]).max() <= 1e-12  # ... but the recorded reference counts
    assert np.abs(want[ok]).mean() > 0.02


def test_repeated_first_odom_is_kept_once(run):
    _, bag, graph_like, _, _ = run
    a = load_bag_data(bag, topics=METRIC_TOPICS)
    b = load_bag_data(graph_like, topics=METRIC_TOPICS)
    assert np.array_equal(a.odom_t, b.odom_t)
    assert np.array_equal(a.pose, b.pose)


def _ramp_plan(t0: float, n: int = 6, dt: float = 0.1) -> ReferenceTrajectory:
    """A curving plan of the Euler model with non-zero accelerations (stages every dt)."""
    times = t0 + dt * np.arange(n)
    acc = np.tile([0.5, -0.3], (n - 1, 1))
    vel = np.zeros((n, 2))
    vel[0] = (0.2, 0.4)
    states = np.zeros((n, 3))
    states[0] = (1.0, -0.5, 0.3)
    for k in range(n - 1):
        vel[k + 1] = vel[k] + dt * acc[k]
        th = states[k, 2]
        states[k + 1] = states[k] + dt * np.array(
            [vel[k, 0] * math.cos(th), vel[k, 0] * math.sin(th), vel[k, 1]])
    return ReferenceTrajectory(t0, times, states, vel, acc)


def test_sample_reference_is_the_controllers_sample_and_holds_the_newest_plan():
    from ppc_ros.bags.series import Plan

    plans = [Plan(0, _ramp_plan(0.0)), Plan(200_000_000, _ramp_plan(0.2))]
    # stage boundaries, in-between times, past the end of a plan, before the first plan
    t = np.concatenate([[-0.01], np.arange(0, 81) * 0.01, [0.25 + 1e-12]])
    pose, omega = sample_reference(plans, t, timeout_s=10.0)
    assert np.isnan(pose[0]).all() and np.isnan(omega[0]).all()
    for k in range(1, t.shape[0]):
        held = plans[1] if t[k] >= 0.2 else plans[0]
        p, w, _ = held.reference.sample(float(t[k]))
        assert np.array_equal(pose[k], p), t[k]
        assert np.array_equal(omega[k], w), t[k]


def test_stale_plan_tracks_no_plan():
    from ppc_ros.bags.series import Plan

    timeout = SupervisorSettings().reference_timeout
    plans = [Plan(0, _ramp_plan(0.0))]
    t = np.array([0.0, timeout, timeout + 0.01, 1.0])
    pose, _ = sample_reference(plans, t)
    assert np.isfinite(pose[:2]).all()  # the supervisor tracks a plan while age <= timeout
    assert np.isnan(pose[2:]).all()     # then a stop, not the plan
