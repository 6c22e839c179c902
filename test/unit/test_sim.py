"""The in-process closed loop (ppc_ros.sim) and its command line (ppc-sim).

Acceptance: every shipped small scenario reaches the goal without collision. The other
tests check the loop's event ordering against docs/lockstep.md, the override rules, the
message round trips against the conversions and the exit codes.
"""

import json
import math
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.geometry import seconds_to_ns
from ppc_ros.sim import (
    TS_NS,
    SimOptions,
    apply_overrides,
    normalize_overrides,
    run_scenario,
    simulate,
    wire_torque,
    wire_wheel_velocity,
    wire_yaw,
)
from ppc_ros.tools.sim_cli import parse_set

SMALL_SCENARIOS = [
    'paper_linear', 'paper_nonlinear', 'paper_static', 'crossing_traffic', 'forced_reverse',
]
SUMMARY_KEYS = {
    'scenario', 'reached_goal', 'collision', 'min_clearance_m', 'time_to_goal_s',
    'final_position_error_m', 'final_heading_error_rad', 'tracking_error_m',
    'planner_solve_ms', 'torque_saturation_fraction', 'sim_time_s', 'wall_time_s', 'bag',
}



@pytest.fixture(scope='module')
def short_run():
    return simulate('paper_linear', {'time_limit_s': 3.0})


@pytest.fixture(scope='module', params=SMALL_SCENARIOS)
def shipped_run(request):
    return request.param, run_scenario(request.param)


@pytest.mark.slow
def test_shipped_scenario_runs_without_collision(shipped_run):
    name, summary = shipped_run
    assert set(summary) == SUMMARY_KEYS
    assert not summary['collision'], (name, summary)
    assert summary['min_clearance_m'] >= 0.0, (name, summary)


@pytest.mark.slow
def test_shipped_scenario_reaches_goal(shipped_run):
    name, summary = shipped_run
    assert summary['reached_goal'], (name, summary)
    assert summary['time_to_goal_s'] <= summary['sim_time_s'] + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize('name', ['paper_linear', 'paper_nonlinear', 'paper_static'])
def test_paper_scenarios_park_at_the_goal_without_skid(name):
    # the planner parks when nothing pushes the body sideways at rest
    summary = run_scenario(name, disturbance={'profile': 'none'})
    assert summary['reached_goal'] and not summary['collision'], summary
    assert summary['final_position_error_m'] <= 0.05, summary


def test_event_ordering_matches_the_lockstep_contract(short_run):
    r = short_run
    t = r.arrays['t']
    assert np.array_equal(t, np.arange(t.shape[0]) * TS_NS * 1e-9)
    # one planning tick every plan_every steps, stamped t_k (k % 10 == 0 for 10 Hz)
    stamps = [d.t for d in r.plans]
    assert stamps == [k * TS_NS * 1e-9 for k in range(0, r.steps, 10)]
    # obstacles at 10 Hz: each plan used the obstacle states at exactly t_k
    from ppc_ros.obstacles import load_obstacles, obstacle_array
    from ppc_ros.scenario import load_scenario

    obs = load_obstacles(load_scenario('paper_linear').obstacles)
    for d in r.plans[:5]:
        assert np.array_equal(d.obstacles, obstacle_array(obs, d.t))


def test_obstacle_snapshots_between_planning_ticks_are_propagated():
    # obstacles at 5 Hz, planner at 10 Hz: every other plan uses a snapshot 0.1 s old,
    # moved at its velocity (the planning supervisor's rule, same as the planner node)
    r = simulate('paper_linear', {'time_limit_s': 0.5, 'sim.obstacle_rate_hz': 5.0})
    from ppc_ros.obstacles import load_obstacles, obstacle_array
    from ppc_ros.scenario import load_scenario

    obs = load_obstacles(load_scenario('paper_linear').obstacles)
    d = r.plans[1]  # t = 0.1 s, latest snapshot at 0.0 s
    snap = obstacle_array(obs, 0.0)
    expected = snap.copy()
    expected[:, :2] += 0.1 * snap[:, 2:4]
    np.testing.assert_allclose(d.obstacles, expected, rtol=0, atol=1e-15)


def test_runs_are_deterministic(short_run):
    again = simulate('paper_linear', {'time_limit_s': 3.0})
    assert np.array_equal(again.arrays['pose'], short_run.arrays['pose'])
    assert np.array_equal(again.arrays['torque'], short_run.arrays['torque'])


def test_summary_is_the_metrics_of_the_series(short_run):
    from ppc_ros.metrics import clearances

    s = short_run.summary
    assert s['scenario'] == 'paper_linear'
    assert s['sim_time_s'] == pytest.approx(short_run.steps * 0.01)
    assert s['bag'] is None
    clr = clearances(short_run.series)
    # independent: distance to the obstacles' exact states at every step
    a = short_run.arrays
    d = np.hypot(a['pose'][:, None, 0] - a['obstacles'][:, :, 0],
                 a['pose'][:, None, 1] - a['obstacles'][:, :, 1])
    direct = d - (0.3 + a['obstacles'][:, :, 4])
    np.testing.assert_allclose(clr, direct, atol=1e-12)
    assert s['min_clearance_m'] == pytest.approx(direct.min(), abs=1e-12)


def test_reference_is_the_plan_sampled_at_each_step(short_run):
    a = short_run.arrays
    # on planning ticks the reference is the plan's first stage: the state the planner saw
    for d in short_run.plans[1:5]:
        k = seconds_to_ns(d.t) // TS_NS
        if d.plan is not None and not d.fallback_reason:
            np.testing.assert_allclose(a['ref_pose'][k, :2], d.plan.states[0, :2], atol=1e-12)


def test_wire_round_trips_match_the_conversions():
    from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion
    from ppc_ros.model import (
        VehicleParams,
        velocity_to_wheel_rates,
        wheel_rates_to_velocity,
        wheel_torques_to_wrench,
        wrench_to_wheel_torques,
    )

    p = VehicleParams()
    q = VehicleParams(b=0.7, r=0.3)
    rng = np.random.default_rng(3)
    for theta, v, w, tr, tl in rng.uniform(-4, 4, size=(200, 5)):
        assert wire_yaw(theta) == quaternion_to_yaw(*yaw_to_quaternion(theta))
        assert abs(math.remainder(wire_yaw(theta) - theta, 2 * math.pi)) < 1e-14
        assert wire_wheel_velocity(p, q, v, w) == wheel_rates_to_velocity(
            q, *velocity_to_wheel_rates(p, v, w))
        assert wire_torque(p, q, tr, tl) == wrench_to_wheel_torques(
            q, *wheel_torques_to_wrench(p, tr, tl))
        np.testing.assert_allclose(wire_torque(p, p, tr, tl), (tr, tl), atol=1e-13)


def test_wire_round_trip_changes_only_rounding_but_changes_bits():
    # Without the round trips the run differs from the graph's in the last bits, amplified
    # by the iterative planner (measured 1e-4 m, then 1.3e-3 m in 2 s once the PANOC kernel
    # reassociated its sums), which is why the loop applies them by default; the bound only
    # says the difference stays far below the 5 cm clearance margin.
    a = simulate('paper_static', {'time_limit_s': 2.0})
    b = simulate('paper_static', {'time_limit_s': 2.0, 'sim.wire': False})
    assert a.steps == b.steps
    diff = np.abs(a.arrays['pose'] - b.arrays['pose']).max()
    assert 0.0 < diff < 1e-2


def test_overrides_reach_the_algorithms():
    from ppc_ros.sim import build

    c = build('paper_linear', {'planner.horizon': 7, 'controller.use_eso': False,
                               'time_limit_s': 12.5, 'goal_tolerance.position_m': 0.2})
    assert c.planner_settings.horizon == 7
    assert c.controller_settings.use_eso is False
    assert c.scenario.time_limit_s == 12.5
    assert c.scenario.goal_tolerance['position_m'] == 0.2
    r = simulate('paper_linear', {'planner.horizon': 7, 'time_limit_s': 0.2})
    assert r.plans[0].solved.states.shape[0] == 8


def test_planning_policy_comes_from_the_planner_config_and_the_scenario():
    import yaml

    from ppc_ros.planning_supervisor import PlanningPolicy
    from ppc_ros.resources import config_path
    from ppc_ros.sim import build
    from ppc_ros.tools.graph.params import node_parameters

    shipped = yaml.safe_load(config_path('planner.yaml').read_text())['planner'][
        'ros__parameters']
    c = build('paper_linear')
    for key, value in asdict(c.planning_policy).items():
        assert value == shipped[key], key  # the node's base layer, also in-process
    c = build('paper_linear', {'planning.reanchor_distance': 0.0,
                               'planning.solver_reset_after': 2})
    assert c.planning_policy == PlanningPolicy(reanchor_distance=0.0, solver_reset_after=2,
                                               reanchor_heading=shipped['reanchor_heading'])
    params = node_parameters(c, 'lockstep', 1.0, Path('/tmp/unused-bag'))['planner']
    assert params['reanchor_distance'] == 0.0 and params['solver_reset_after'] == 2
    r = simulate('paper_linear', {'planning.reanchor_distance': 0.0, 'time_limit_s': 0.5})
    assert {d.start for d in r.plans} == {'odometry'}
    r = simulate('paper_linear', {'time_limit_s': 0.5})
    assert [d.start for d in r.plans[:3]] == ['odometry', 'reference', 'reference']


@pytest.mark.parametrize('key, fragment', [
    ('plannerx.horizon', 'plannerx.horizon'),
    ('nonsense', 'nonsense'),
    ('planner.horizonx', 'horizonx'),
    ('controller.k_q', 'k_q'),
    ('sim.speedup', 'sim.speedup'),
    ('goal_tolerance.meters', 'meters'),
    ('planning.reanchor', 'reanchor'),
])
def test_unknown_override_keys_are_rejected_by_name(key, fragment):
    with pytest.raises(ConfigError, match=fragment.replace('.', r'\.')):
        simulate('paper_linear', {key: 1})


def test_out_of_range_values_are_rejected():
    with pytest.raises(ConfigError, match='horizon'):
        simulate('paper_linear', {'planner.horizon': -3})
    with pytest.raises(ConfigError, match='planner_rate_hz'):
        SimOptions(planner_rate_hz=3.0)  # 1/3 s is not a multiple of Ts


@pytest.mark.parametrize(('options', 'message'), [
    ({'planner_rate_hz': 3.0}, r'sim\.planner_rate_hz: must divide the 100 Hz control rate'),
    ({'obstacle_rate_hz': 200.0}, r'sim\.obstacle_rate_hz: expected a number in \(0, 100\]'),
    ({'planner_rate_hz': 0.0}, r'sim\.planner_rate_hz: expected a number in \(0, 100\]'),
    ({'wire': 1}, r'sim\.wire: expected true or false, got 1'),
    ({'base': 'wheels'}, r"sim\.base: expected one of torque, velocity, got 'wheels'"),
])
def test_sim_options_messages_name_the_set_keys(options, message):
    with pytest.raises(ConfigError, match=message):
        SimOptions(**options)
    with pytest.raises(ConfigError, match=r'unknown sim option\(s\) sim\.speedup'):
        SimOptions.from_dict({'speedup': 2.0})
    assert SimOptions(planner_rate_hz=20).planner_rate_hz == 20.0
    assert SimOptions(planner_rate_hz=20).plan_every == 5


def test_help_lists_the_sim_and_planner_fields_from_their_declarations(capsys):
    from ppc_ros.planning.settings import PlannerSettings
    from ppc_ros.settings import declarations
    from ppc_ros.shipped_config import shipped_settings
    from ppc_ros.tools import sim_cli

    with pytest.raises(SystemExit) as exc:
        sim_cli.main(['--help'])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    for cls, prefix in ((SimOptions, 'sim.'), (PlannerSettings, 'planner.')):
        for name, _, meta in declarations(cls):
            line = next(x for x in lines if x.startswith(f'  {prefix}{name} ('))
            assert line.endswith(f': {meta.doc}') and meta.range_text() in line
    assert "sim.base (str, default 'torque' {torque, velocity})" in text
    assert 'sim.planner_rate_hz (float, default 10.0 Hz (0, 100])' in text
    shipped = shipped_settings('planner', PlannerSettings)
    assert shipped['a_v_max'] != PlannerSettings().a_v_max  # the shipped value is shown
    assert f'(shipped {shipped["a_v_max"]!r})' in next(
        x for x in lines if x.startswith('  planner.a_v_max ('))


def test_override_forms_are_equivalent():
    assert normalize_overrides({'planner.horizon': 5}) == normalize_overrides(
        {'planner': {'horizon': 5}})
    from ppc_ros.scenario import load_scenario

    sc, _ = apply_overrides(load_scenario('paper_linear'), {'goal': [1.0, 2.0, 0.5]})
    np.testing.assert_array_equal(sc.goal, [1.0, 2.0, 0.5])


def test_run_scenario_keyword_overrides_and_series():
    summary, series = run_scenario('paper_static', return_series=True, time_limit_s=1.0,
                                   planner={'horizon': 10})
    assert summary['sim_time_s'] == pytest.approx(1.0)
    assert series.t.shape[0] == 101


def test_parse_set_types():
    got = parse_set(['planner.horizon=30', 'controller.use_eso=false', 'time_limit_s=60.5',
                     'goal=[1, 2, 0]', 'sim.wire=true'])
    assert got == {'planner.horizon': 30, 'controller.use_eso': False, 'time_limit_s': 60.5,
                   'goal': [1, 2, 0], 'sim.wire': True}
    with pytest.raises(ConfigError, match='key=value'):
        parse_set(['horizon'])


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'ppc_ros.tools.sim_cli', *args],
                          capture_output=True, text=True, timeout=240)


def test_cli_json_and_exit_codes():
    failed = _cli('--scenario', 'paper_static', '--json', '--set', 'time_limit_s=1')
    assert failed.returncode == 1, failed.stderr  # goal not reached in 1 s
    summary = json.loads(failed.stdout)
    assert set(summary) == SUMMARY_KEYS
    assert summary['reached_goal'] is False and summary['sim_time_s'] == pytest.approx(1.0)
    bad = _cli('--scenario', 'paper_static', '--set', 'planner.nope=1')
    assert bad.returncode == 2 and 'nope' in bad.stderr
    missing = _cli('--scenario', 'no_such_scenario')
    assert missing.returncode == 2 and 'no_such_scenario' in missing.stderr
    text = _cli('--scenario', 'paper_static', '--set', 'time_limit_s=0.5')
    assert text.returncode == 1 and 'min_clearance_m' in text.stdout
    listed = _cli('--list')
    assert listed.returncode == 0
    assert set(SMALL_SCENARIOS) <= set(listed.stdout.split())


@pytest.mark.slow
def test_cli_exit_code_follows_the_summary():
    run = _cli('--scenario', 'paper_static', '--json', '--set', 'time_limit_s=5')
    summary = json.loads(run.stdout)
    assert run.returncode == (0 if summary['reached_goal'] and not summary['collision'] else 1)


@pytest.mark.slow
def test_cli_exit_code_zero_on_success():
    ok = _cli('--scenario', 'paper_static', '--json')
    summary = json.loads(ok.stdout)
    assert summary['reached_goal'] and not summary['collision'], summary
    assert ok.returncode == 0
