"""NmpcPlanner / PlannerSettings / Plan / braking_plan behaviour."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.planning import NmpcPlanner, PlannerSettings, braking_plan
from ppc_ros.planning import ocp_kernels as ok
from ppc_ros.planning import planner as planner_module

OBSTACLES = np.array([[1.2, 1.6, 0.0, 0.0, 0.2], [2.0, 3.0, 0.0, 0.0, 0.2]])
WORKSPACE = (-0.5, 3.5, -0.5, 4.5)


@pytest.mark.parametrize('field, value', [
    ('horizon', 0), ('horizon', 2.5), ('dt', 0.0), ('dt', -0.1), ('v_max', 0.0),
    ('a_omega_max', math.inf), ('q_pose', (1.0, -1.0, 0.0)), ('r_accel', (1.0,)),
    ('lbfgs_memory', 0), ('time_budget_s', 0.0), ('penalty_growth', 1.0),
    ('penalty_max', 1.0), ('workspace', (0.0, 0.5, 0.0, 5.0)), ('obstacle_model', 'magic'),
    ('robot_radius', -0.1), ('tolerance', 0.0), ('penalty_cold_start', 50.0),
    ('penalty_cold_start', 1e9), ('penalty_cold_start', -1.0), ('direction', 'newton'),
    ('penalty_restart', -1.0), ('penalty_restart', 1e9), ('penalty_restart', math.nan),
])
def test_settings_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        PlannerSettings(**{field: value})


def test_settings_defaults_and_from_dict():
    s = PlannerSettings()
    assert s.q_pose == (6.0, 11.0, 0.02) and s.q_velocity == (0.02, 0.02)
    assert s.r_accel == (0.04, 0.04) and s.horizon == 19 and s.dt == 0.1
    assert s.v_max == 0.45 and s.omega_max == pytest.approx(math.pi / 4)
    assert s.a_v_max == 3.0 and s.a_omega_max == pytest.approx(math.pi / 4)
    assert PlannerSettings.from_dict({'horizon': 14}).horizon == 14
    with pytest.raises(ConfigError, match='bogus'):
        PlannerSettings.from_dict({'bogus': 1})


def test_plan_shapes_times_and_box():
    s = PlannerSettings(horizon=15, workspace=WORKSPACE)
    plan = NmpcPlanner(s).plan(2.0, [0, 0, 0], [0, 0], [3, 4, 0], OBSTACLES)
    assert plan.times.shape == (16,) and plan.states.shape == (16, 3)
    assert plan.velocities.shape == (16, 2) and plan.accelerations.shape == (15, 2)
    np.testing.assert_allclose(plan.times, 2.0 + 0.1 * np.arange(16))
    assert np.all(np.abs(plan.accelerations[:, 0]) <= s.a_v_max)
    assert np.all(np.abs(plan.accelerations[:, 1]) <= s.a_omega_max)
    # the plan is the Euler rollout of its own accelerations
    np.testing.assert_allclose(np.diff(plan.velocities, axis=0), 0.1 * plan.accelerations,
                               atol=1e-12)
    np.testing.assert_allclose(np.diff(plan.states[:, 0]),
                               0.1 * plan.velocities[:-1, 0] * np.cos(plan.states[:-1, 2]),
                               atol=1e-12)


def clearance(plan, obstacles, radius):
    t = plan.times - plan.times[0]
    worst = np.inf
    for o in obstacles:
        ox, oy = o[0] + o[2] * t, o[1] + o[3] * t
        d = np.hypot(plan.states[:, 0] - ox, plan.states[:, 1] - oy) - radius - o[4]
        worst = min(worst, d[1:].min())
    return worst


def test_closed_loop_box_always_and_constraints_when_converged():
    s = PlannerSettings(horizon=19, workspace=WORKSPACE)
    planner = NmpcPlanner(s)
    moving = np.array([[3.5, 1.5, -0.4, 0.0, 0.2],
                       [4.0, 0.0, 0.35 * math.cos(math.radians(135)),
                        0.35 * math.sin(math.radians(135)), 0.2]])
    pose, vel, dt = np.zeros(3), np.zeros(2), 0.1
    converged = 0
    for k in range(60):
        obs = moving.copy()
        obs[:, 0:2] += obs[:, 2:4] * k * dt
        plan = planner.plan(k * dt, pose, vel, [3, 4, 0], obs)
        assert np.all(np.abs(plan.accelerations) <= [s.a_v_max, s.a_omega_max])
        if plan.status == 'converged':
            converged += 1
            assert plan.max_violation <= 1e-3
            assert np.all(np.abs(plan.velocities[1:, 0]) <= s.v_max + 1e-3)
            assert np.all(np.abs(plan.velocities[1:, 1]) <= s.omega_max + 1e-3)
            assert clearance(plan, obs, s.robot_radius) >= -1e-3
        a = plan.accelerations[0]
        pose = pose + dt * np.array([vel[0] * math.cos(pose[2]), vel[0] * math.sin(pose[2]),
                                     vel[1]])
        vel = vel + dt * a
    assert converged >= 20


def test_reverses_when_goal_is_behind():
    s = PlannerSettings(horizon=30, max_iterations=5000, time_budget_s=1.0)
    plan = NmpcPlanner(s).plan(0.0, [0, 0, 0], [0, 0], [-0.5, 0, 0], None)
    assert plan.velocities[:, 0].min() < -0.1  # drives backwards instead of turning round
    assert plan.states[-1, 0] < -0.3


def test_time_budget_is_honoured():
    s = PlannerSettings(horizon=150, tolerance=1e-12, max_iterations=10**6,
                        time_budget_s=0.02)
    planner = NmpcPlanner(s)
    planner.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], OBSTACLES)  # load/compile
    planner.reset()
    plan = planner.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], OBSTACLES)
    # out of time; a candidate violating less than the unfinished solve may replace it
    assert plan.status in ('time_limit', 'fallback')
    assert plan.solve_time_s < 0.02 + 0.03


def test_penalty_stays_bounded_through_infeasible_solves_and_recovers():
    """The compounding-penalty failure: infeasible solves must not poison later ones."""
    s = PlannerSettings(horizon=19, penalty_max=1e6, max_outer_iterations=8)
    planner = NmpcPlanner(s)
    # an obstacle running into the robot at 3 m/s: no plan can avoid it
    for k in range(5):
        ram = np.array([[2.0 - 0.3 * k, 0.0, -3.0, 0.0, 0.5]])
        plan = planner.plan(0.1 * k, [0, 0, 0], [0, 0], [3, 4, 0], ram)
        assert plan.status in ('infeasible', 'max_iterations', 'time_limit', 'fallback')
        assert plan.max_violation > 1e-3
        assert plan.penalty <= s.penalty_max
        assert np.all(np.abs(plan.accelerations) <= [s.a_v_max, s.a_omega_max])
    free = planner.plan(0.5, [0, 0, 0], [0, 0], [3, 4, 0], None)
    assert free.penalty <= s.penalty_max
    assert free.iterations > 0 and free.status == 'converged'
    assert free.max_violation <= 1e-3
    assert free.states[-1, 1] > 0.2  # a fresh plan towards the goal, not a stale one
    assert free.solve_time_s < s.time_budget_s + 0.03


def test_start_inside_a_margin_or_past_a_wall_is_feasible_and_gets_no_worse():
    """What braking cannot avoid is allowed (the OCP stays feasible), no more than that."""
    s = PlannerSettings(horizon=19, workspace=WORKSPACE)
    # static obstacle 0.01 m inside the clearance margin, robot at rest facing it
    r_need = s.robot_radius + 0.2 + s.clearance_margin
    obstacle = np.array([[0.0 + r_need - 0.01, 0.0, 0.0, 0.0, 0.2]])
    plan = NmpcPlanner(s).plan(0.0, [0, 0, 0], [0, 0], [-0.2, 0.0, 0.0], obstacle)
    assert plan.status == 'converged'
    dist = np.hypot(plan.states[:, 0] - obstacle[0, 0], plan.states[:, 1])
    assert dist.min() >= r_need - 0.01 - s.constraint_tolerance
    # pushed 5 mm past the x_min wall (by skid): allowed to stay, not to go further
    x0 = WORKSPACE[0] + s.robot_radius - 0.005
    plan = NmpcPlanner(s).plan(0.0, [x0, 1.0, math.pi], [0.1, 0.0], [1.0, 1.0, 0.0], None)
    assert plan.status == 'converged'
    assert plan.states[2:, 0].min() >= x0 - 0.1 * 0.1 * 1.0 - s.constraint_tolerance


def test_warm_start_and_goal_change():
    s = PlannerSettings(horizon=19)
    planner = NmpcPlanner(s)
    first = planner.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], None)
    again = planner.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], None)
    assert again.iterations <= first.iterations
    # the same plan: the same cost, the same first half (the stages the robot follows; the
    # last ones lie in directions where the cost is nearly flat and may move more)
    assert again.cost == pytest.approx(first.cost, rel=1e-5)
    np.testing.assert_allclose(again.accelerations[:10], first.accelerations[:10], atol=0.05)
    other = planner.plan(0.1, [0, 0, 0], [0, 0], [-3, -4, 0], None)
    assert other.states[-1, 1] < 0.0  # re-initialised towards the new goal
    planner.reset()
    assert planner.plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], None).iterations == \
        NmpcPlanner(s).plan(0.0, [0, 0, 0], [0, 0], [3, 4, 0], None).iterations


def test_inputs_are_validated_and_many_obstacles_grow_the_workspace():
    planner = NmpcPlanner(PlannerSettings(horizon=10))
    with pytest.raises(InputError, match='pose'):
        planner.plan(0.0, [0, np.nan, 0], [0, 0], [1, 1, 0], None)
    with pytest.raises(InputError, match='obstacles'):
        planner.plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0], np.zeros((3, 4)))
    rng = np.random.default_rng(0)
    many = np.c_[rng.uniform(5, 9, (45, 2)), np.zeros((45, 2)), np.full(45, 0.1)]
    plan = planner.plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0], many)
    assert plan.status == 'converged'
    assert planner._obstacle_capacity >= 45


def test_braking_plan_stops_within_limits():
    s = PlannerSettings(horizon=20)
    plan = braking_plan(1.0, [1, 2, 0.5], [0.45, -0.7], s)
    assert plan.status == 'fallback'
    assert np.all(np.abs(plan.accelerations) <= np.array([s.a_v_max, s.a_omega_max]) + 1e-12)
    assert plan.velocities[-1, 0] == 0.0 and plan.velocities[-1, 1] == 0.0
    assert np.all(np.diff(np.abs(plan.velocities), axis=0) <= 1e-12)
    # fastest braking: |v| falls by a_max·dt per stage until 0
    np.testing.assert_allclose(np.abs(plan.velocities[:, 1]),
                               np.maximum(0.7 - 0.1 * s.a_omega_max * np.arange(21), 0.0))
    np.testing.assert_allclose(np.diff(plan.velocities, axis=0), 0.1 * plan.accelerations)
    np.testing.assert_allclose(np.diff(plan.states[:, 0]),
                               0.1 * plan.velocities[:-1, 0] * np.cos(plan.states[:-1, 2]))
    np.testing.assert_allclose(np.diff(plan.states[:, 2]), 0.1 * plan.velocities[:-1, 1])


@pytest.mark.parametrize('horizon, tolerance', [(15, 1e-4), (15, None), (50, None)])
def test_optimum_matches_casadi_ipopt(horizon, tolerance):
    """Same instance, same initial guess: PANOC+ALM cost within 0.1 % of IPOPT's (or lower)."""
    pytest.importorskip('casadi')
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from bench.casadi_ocp import IpoptPlanner

    extra = {} if tolerance is None else {'tolerance': tolerance}  # None: the default
    s = PlannerSettings(horizon=horizon, workspace=WORKSPACE, max_iterations=100000,
                        time_budget_s=10.0, cold_start='zero', **extra)
    pose, vel, goal = [0.5, 0.5, 0.9], [0.3, 0.1], [3, 4, 0]
    ours = NmpcPlanner(s).plan(0.0, pose, vel, goal, OBSTACLES)
    for multiple_shooting in (False, True):
        ref = IpoptPlanner(s, max_obstacles=2, multiple_shooting=multiple_shooting)
        res = ref.plan(0.0, pose, vel, goal, OBSTACLES)
        assert res.success
        assert ours.max_violation <= s.constraint_tolerance
        assert ours.cost <= res.cost * 1.001
        assert ours.cost >= res.cost * 0.99  # the same local optimum, not a different one


def test_cold_start_setting_is_validated_and_both_guesses_solve():
    with pytest.raises(ConfigError, match='cold_start'):
        PlannerSettings(cold_start='random')
    for guess in ('pursuit', 'zero'):
        s = PlannerSettings(horizon=15, workspace=WORKSPACE, cold_start=guess,
                            time_budget_s=10.0)
        plan = NmpcPlanner(s).plan(0.0, [0.5, 0.5, 0.9], [0.0, 0.0], [3, 4, 0], OBSTACLES)
        assert plan.status == 'converged' and plan.max_violation <= s.constraint_tolerance


def test_cold_start_penalty_starts_a_plan_without_warm_start_and_only_that_one():
    s = PlannerSettings(horizon=15, workspace=WORKSPACE, penalty_initial=100.0,
                        penalty_cold_start=1e6, time_budget_s=10.0)
    planner = NmpcPlanner(s)
    first = planner.plan(0.0, [0.5, 0.5, 0.9], [0.0, 0.0], [3, 4, 0], OBSTACLES)
    assert first.status == 'converged' and first.penalty >= 1e6
    # the warm start after it begins relaxed, at c_prev / growth (floor penalty_initial)
    assert planner._penalty_next == pytest.approx(first.penalty / s.penalty_growth)
    planner.reset()  # and a cold start again begins at the cold-start value
    assert planner._penalty_next == 1e6
    # 0: a cold start begins at penalty_initial
    same = NmpcPlanner(PlannerSettings(horizon=15, workspace=WORKSPACE, penalty_initial=100.0,
                                       penalty_cold_start=0.0, time_budget_s=10.0))
    assert same._penalty_next == 100.0
    assert same.plan(0.0, [0.5, 0.5, 0.9], [0.0, 0.0], [3, 4, 0], OBSTACLES).penalty < 1e6


def test_plan_after_a_published_fallback_restarts_from_it(monkeypatch):
    """The robot follows the fallback: the next solve starts from it, soft, without multipliers.

    After the 1st, 2nd, 4th, 8th, ... fallback in a row; after the others it continues the
    unfinished solve (unshifted, same penalty), so a solve needing many budgets gets them.
    """
    s = PlannerSettings(horizon=19, max_iterations=1, penalty_restart=5e3)
    planner = NmpcPlanner(s)
    # on the straight line to the goal: the pursuit guess runs through it, braking does not
    block = np.array([[1.0, 0.0, 0.0, 0.0, 0.3]])
    first = planner.plan(0.0, [0, 0, 0], [0.3, 0.0], [3, 0, 0], block)
    assert first.status == 'fallback' and first.max_violation <= s.constraint_tolerance
    calls = []
    solve = planner_module.solve_ocp

    def spy(u, lo, hi, data, *args):
        count = args[7]
        base = ok._multiplier_base(s.horizon, count)
        # every multiplier series: speeds, walls, obstacles, wheel torques
        calls.append((u.copy(), args[12], data[base:base + 8 * s.horizon
                                              + count * s.horizon].copy()))
        return solve(u, lo, hi, data, *args)

    monkeypatch.setattr(planner_module, 'solve_ocp', spy)
    state = (first.states[1], first.velocities[1], [3, 0, 0], block)
    planner.plan(0.1, *state)
    guess, penalty, multipliers = calls[-1]
    shifted = np.vstack([first.accelerations[1:], first.accelerations[-1:]])
    np.testing.assert_array_equal(guess, shifted.reshape(-1))
    assert penalty == 5e3
    assert not multipliers.any()
    # the rule on the count of fallbacks in a row (what a run of failed solves leaves)
    for run, restarts in ((2, True), (3, False), (4, True), (5, False), (8, True)):
        planner._fallback_u, planner._fallback_run = first.accelerations.reshape(-1), run
        planner._t_prev, planner._goal_prev = 0.0, np.array([3.0, 0.0, 0.0])
        unfinished, c_prev = planner._u.copy(), planner._penalty_next
        planner.plan(0.1, *state)
        guess, penalty, _ = calls[-1]
        if restarts:
            np.testing.assert_array_equal(guess, shifted.reshape(-1))
            assert penalty == 5e3
        else:
            np.testing.assert_array_equal(guess, unfinished)
            assert penalty == c_prev
    # 0 = penalty_initial
    assert NmpcPlanner(PlannerSettings(penalty_restart=0.0))._restart_penalty == 1e5


def test_unfinished_plan_that_no_candidate_beats_is_published_as_solved(monkeypatch):
    """Evaluating the fallback candidates must not overwrite the solve's own rollout.

    The published plan's states are the rollout of its accelerations even when every
    candidate was worse (the candidates' rollouts once leaked into the published states).
    """
    s = PlannerSettings(horizon=19, max_iterations=1)
    planner = NmpcPlanner(s)
    block = np.array([[1.0, 0.0, 0.0, 0.0, 0.3]])
    n = s.horizon
    # the only candidate drives into the obstacle at full speed: worse than the solve
    ram = np.tile([s.a_v_max, 0.0], n)
    evaluated = []

    def candidates(velocity):
        evaluated.append(True)
        return [ram.copy()]

    monkeypatch.setattr(planner, '_candidates', candidates)
    plan = planner.plan(0.0, [0, 0, 0], [0.3, 0.0], [3, 0, 0], block)
    assert evaluated, 'the unfinished solve must have looked at the candidates'
    assert plan.status != 'fallback'
    data = planner._data.copy()
    data[ok.D_X0:ok.D_X0 + 5] = [0.0, 0.0, 0.0, 0.3, 0.0]
    states = np.empty((n + 1, 5))
    ok.rollout(plan.accelerations.reshape(-1).copy(), data, states)
    np.testing.assert_allclose(plan.states, states[:, :3], atol=1e-12)
    np.testing.assert_allclose(plan.velocities, states[:, 3:], atol=1e-12)


def test_direction_setting_is_validated_and_both_directions_find_the_same_plan():
    plans = {}
    for direction in ('gauss_newton', 'lbfgs'):
        s = PlannerSettings(horizon=30, workspace=WORKSPACE, cold_start='zero', direction=direction,
                            time_budget_s=10.0, max_iterations=100000)
        plans[direction] = NmpcPlanner(s).plan(0.0, [0.5, 0.5, 0.9], [0.3, 0.1], [3, 4, 0],
                                               OBSTACLES)
        assert plans[direction].status == 'converged'
        assert plans[direction].max_violation <= s.constraint_tolerance
    gn, lbfgs = plans['gauss_newton'], plans['lbfgs']
    assert gn.cost == pytest.approx(lbfgs.cost, rel=1e-3)
    assert gn.iterations < lbfgs.iterations


def test_constructor_loads_the_kernels_only_some_plans_call():
    """A fresh process: after NmpcPlanner() every kernel a plan calls is compiled.

    Else the first plan compiles them inside its deadline (on a cold cache: over it).
    """
    code = ('import json\n'
            'import numpy as np\n'
            'from ppc_ros.planning import NmpcPlanner\n'
            'from ppc_ros.planning import ocp_kernels as ok\n'
            'from ppc_ros.planning import ocp_solve, packing\n'
            'names = ["violations", "max_violation", "ocp_cost_no_penalty", "rollout",\n'
            '         "shift_multipliers", "pursuit_guess"]\n'
            'def count():\n'
            '    return [len(getattr(ok, n).signatures) for n in names]'
            ' + [len(ocp_solve.solve_ocp.signatures), len(packing.copy_obstacles.signatures),'
            ' len(packing.set_start.signatures)]\n'
            'before = count()\n'
            'p = NmpcPlanner()\n'
            'built = count()\n'
            'p.plan(0.0, [0, 0, 0], [0.2, 0.1], [2, 1, 0], np.array([[1, 0.5, 0, 0, 0.2]]))\n'
            'print(json.dumps([before, built, count()]))\n')
    root = Path(__file__).resolve().parents[2]
    run = subprocess.run([sys.executable, '-c', code], cwd=root, capture_output=True,
                         text=True, timeout=600, check=True)
    before, built, planned = json.loads(run.stdout.strip().splitlines()[-1])
    assert before == [0] * 9
    assert all(count >= 1 for count in built)
    # the first plan compiles nothing: a cold numba cache cannot change its outcome
    assert planned == built


def test_plan_pauses_the_garbage_collector_and_restores_its_state(monkeypatch):
    import gc

    import ppc_ros.planning.planner as planner_module
    seen = []
    solve = planner_module.solve_ocp

    def spy(*args):
        seen.append(gc.isenabled())
        return solve(*args)

    monkeypatch.setattr(planner_module, 'solve_ocp', spy)
    planner = NmpcPlanner(PlannerSettings(horizon=15))
    seen.clear()  # the constructor's warm-up solves
    assert gc.isenabled()
    planner.plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0], None)
    assert seen == [False] and gc.isenabled()
    gc.disable()
    try:
        planner.plan(0.1, [0, 0, 0], [0, 0], [1, 1, 0], None)
        assert not gc.isenabled()  # a caller's choice is kept
    finally:
        gc.enable()
    with pytest.raises(InputError):
        planner.plan(0.2, [0, 0], [0, 0], [1, 1, 0], None)
    assert gc.isenabled()  # restored on errors too


def test_obstacle_packing_validates_and_fills_the_turn_rate_column():
    from ppc_ros.planning.packing import copy_obstacles
    dst = np.full((4, 6), 7.0)
    assert copy_obstacles(np.array([[1.0, 2.0, 0.1, 0.2, 0.3]]), dst)
    np.testing.assert_array_equal(dst[0], [1.0, 2.0, 0.1, 0.2, 0.3, 0.0])
    assert dst[1, 0] == 7.0  # rows past M untouched
    assert copy_obstacles(np.array([[1.0, 2.0, 0.1, 0.2, 0.3, -0.5]]), dst)
    assert dst[0, 5] == -0.5
    assert not copy_obstacles(np.array([[1.0, np.inf, 0.0, 0.0, 0.3]]), dst)
    assert not copy_obstacles(np.array([[1.0, 2.0, 0.0, 0.0, -0.1]]), dst)
    planner = NmpcPlanner(PlannerSettings(horizon=10))
    for bad in ([[1.0, 2.0, 0.0, 0.0, -0.1]], [[1.0, np.nan, 0.0, 0.0, 0.2]]):
        with pytest.raises(InputError, match='obstacles'):
            planner.plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0], np.array(bad))
    # a non-contiguous view plans like its copy
    wide = np.zeros((2, 10))
    wide[:, ::2] = [[0.6, 0.5, 0.0, 0.0, 0.2], [2.0, 1.0, 0.0, 0.1, 0.2]]
    a = NmpcPlanner(PlannerSettings(horizon=10)).plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0],
                                                      wide[:, ::2])
    b = NmpcPlanner(PlannerSettings(horizon=10)).plan(0.0, [0, 0, 0], [0, 0], [1, 1, 0],
                                                      wide[:, ::2].copy())
    np.testing.assert_array_equal(a.accelerations, b.accelerations)
