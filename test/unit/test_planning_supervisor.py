"""PlanningSupervisor: goal/odometry/obstacle handling and the braking fallback.

The NMPC is replaced by a recording stub so each rule is checked in isolation; truth for
the braking plan is its definition (velocities reach rest monotonically within the
acceleration box) and for obstacle propagation the constant-velocity closed form.
"""

import math
from dataclasses import asdict

import numpy as np
import pytest

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.planning import PlannerSettings
from ppc_ros.planning.plan import Plan
from ppc_ros.planning_supervisor import (
    NO_GOAL,
    NO_ODOMETRY,
    PlanningPolicy,
    PlanningSupervisor,
    goal_in_workspace,
)

SETTINGS = PlannerSettings(horizon=10, workspace=(-1.0, 5.0, -1.0, 5.0))


class StubPlanner:
    def __init__(self, status='converged', violation=0.0, nan=False, speed=0.0):
        self.calls = []
        self.resets = 0
        self.status, self.violation, self.nan, self.speed = status, violation, nan, speed

    def reset(self):
        self.resets += 1

    def plan(self, t, pose, velocity, goal, obstacles):
        self.calls.append((t, np.array(pose), np.array(velocity), np.array(goal),
                           np.array(obstacles)))
        n = SETTINGS.horizon
        states = np.tile(pose, (n + 1, 1))
        # straight at `speed` along the start heading (Euler stages of the reference robot)
        k = 0.1 * self.speed * np.arange(n + 1)
        states[:, 0] += k * math.cos(pose[2])
        states[:, 1] += k * math.sin(pose[2])
        velocities = np.zeros((n + 1, 2))
        velocities[:, 0] = self.speed
        if self.nan:
            states[3, 0] = math.nan
        return Plan(t + 0.1 * np.arange(n + 1), states, velocities,
                    np.zeros((n, 2)), self.status, 12, 1e-4, 3.0, self.violation, 0.002)


def make(policy=None, **stub):
    planner = StubPlanner(**stub)
    sup = PlanningSupervisor(planner, SETTINGS, policy or PlanningPolicy(odom_timeout=0.2,
                                                                         max_violation=0.05))
    return sup, planner


def assert_braking(plan, v0):
    assert plan.status == 'fallback'
    v = np.abs(plan.velocities)
    assert np.all(np.diff(v, axis=0) <= 1e-12), 'speeds must not grow while braking'
    np.testing.assert_allclose(plan.velocities[-1], 0.0, atol=1e-12)
    assert np.all(np.abs(plan.accelerations[:, 0]) <= SETTINGS.a_v_max + 1e-12)
    assert np.all(np.abs(plan.accelerations[:, 1]) <= SETTINGS.a_omega_max + 1e-12)
    np.testing.assert_array_equal(plan.velocities[0], v0)


def test_no_odometry_gives_no_plan():
    sup, planner = make()
    d = sup.plan(0)
    assert d.plan is None and d.fallback_reason == NO_ODOMETRY and not planner.calls


def test_no_goal_brakes_and_holds():
    sup, planner = make()
    sup.set_odometry(0, [0, 0, 0], [0.3, 0.1])
    d = sup.plan(0)
    assert d.fallback_reason == NO_GOAL and not planner.calls and d.solved is None
    assert_braking(d.plan, [0.3, 0.1])


def test_nmpc_plan_used_with_latest_state_and_obstacles_moved_to_t():
    sup, planner = make()
    assert sup.set_goal([3.0, 4.0, 0.0]) == ''
    sup.set_obstacles(0, [[1.0, 1.0, 0.5, -0.2, 0.2]])
    sup.set_obstacles(0.1, [[2.0, 2.0, 0.5, -0.2, 0.2]])
    sup.set_obstacles(0.3, [[9.0, 9.0, 0.0, 0.0, 0.2]])  # newer than t: not used
    sup.set_odometry(0.15, [0.1, 0.2, 0.3], [0.2, 0.0])
    d = sup.plan(0.2)
    assert d.fallback_reason == '' and d.plan is d.solved
    t, pose, vel, goal, obs = planner.calls[-1]
    assert t == pytest.approx(0.2)
    np.testing.assert_array_equal(pose, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(obs, [[2.0 + 0.1 * 0.5, 2.0 - 0.1 * 0.2, 0.5, -0.2, 0.2]],
                               rtol=0, atol=1e-15)
    # exact stamp: no propagation, same values
    np.testing.assert_array_equal(sup.obstacles_at(0.1), [[2.0, 2.0, 0.5, -0.2, 0.2]])
    np.testing.assert_array_equal(sup.obstacles_at(0.3), [[9.0, 9.0, 0.0, 0.0, 0.2]])


def test_obstacles_are_copied():
    sup, _ = make()
    buf = np.array([[1.0, 1.0, 0.0, 0.0, 0.2]])
    sup.set_obstacles(0, buf)
    buf[0, 0] = 99.0
    assert sup.obstacles_at(0)[0, 0] == 1.0


def test_goal_outside_workspace_rejected_and_brakes():
    sup, planner = make()
    sup.set_goal([3.0, 4.0, 0.0])
    reason = sup.set_goal([10.0, 0.0, 0.0])
    assert 'outside workspace' in reason
    sup.set_odometry(0, [0, 0, 0], [0.4, 0.0])
    d = sup.plan(0)
    assert d.fallback_reason == reason and not planner.calls and d.solved is None
    assert_braking(d.plan, [0.4, 0.0])
    # the robot disc must fit: 4.8 + 0.3 > 5.0
    assert not goal_in_workspace([4.8, 0.0], SETTINGS.workspace, SETTINGS.robot_radius)
    assert goal_in_workspace([4.7, 0.0], SETTINGS.workspace, SETTINGS.robot_radius)
    assert goal_in_workspace([1e9, 0.0], None)
    assert 'finite' in sup.set_goal([math.nan, 0.0, 0.0])


def test_brake_on_request_whatever_the_goal_and_none_without_odometry():
    """The planner node's deactivation: a braking plan from the latest state, goal or not."""
    sup, planner = make()
    assert sup.brake(0, 'deactivated').plan is None
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0, [1.0, 1.0, 0.0], [0.3, 0.1])
    d = sup.brake(0.05, 'deactivated')
    assert d.fallback_reason == 'deactivated' and d.t == 0.05 and not planner.calls
    assert_braking(d.plan, [0.3, 0.1])
    np.testing.assert_array_equal(d.plan.states[0], [1.0, 1.0, 0.0])
    assert sup.goal is not None  # the goal is kept for the next activation


def test_stale_odometry_brakes_from_the_last_state():
    sup, planner = make()
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0, [1.0, 1.0, 0.0], [0.3, 0.0])
    d = sup.plan(0.21)
    assert 'stale' in d.fallback_reason and not planner.calls and d.solved is None
    assert d.t == 0.21
    assert_braking(d.plan, [0.3, 0.0])
    assert sup.plan(0.2).fallback_reason == ''  # exactly at the timeout: fresh


def test_non_finite_solution_is_replaced_by_braking():
    sup, planner = make(nan=True)
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0, [0, 0, 0], [0.2, 0.1])
    resets = planner.resets
    d = sup.plan(0)
    assert 'non-finite' in d.fallback_reason
    assert d.solved is not None
    assert planner.resets == resets + 1  # warm start dropped
    assert_braking(d.plan, [0.2, 0.1])


@pytest.mark.parametrize('stub, word', [
    ({'status': 'infeasible'}, 'infeasible'),
    ({'violation': 0.2}, 'violation'),
])
def test_violating_solutions_are_published_with_a_warning(stub, word):
    # the planner's plan is already its least-violating candidate (braking included)
    sup, planner = make(**stub)
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0, [0, 0, 0], [0.2, 0.1])
    resets = planner.resets
    d = sup.plan(0)
    assert d.fallback_reason == '' and word in d.warning
    assert d.plan is d.solved and d.plan.status == stub.get('status', 'converged')
    assert planner.resets == resets  # the planner keeps its own warm start


def test_max_iterations_plan_is_still_used():
    sup, _ = make(status='max_iterations', violation=0.01)
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0, [0, 0, 0], [0.0, 0.0])
    assert sup.plan(0).fallback_reason == ''


def test_malformed_inputs_raise_input_error():
    sup, _ = make()
    with pytest.raises(InputError):
        sup.set_odometry(0, [0, math.nan, 0], [0, 0])
    with pytest.raises(InputError):
        sup.set_obstacles(0, np.zeros((2, 4)))
    with pytest.raises(ConfigError):
        PlanningPolicy(odom_timeout=0.0)


# --- start state: the last published plan at t_k unless the robot drifted from it ---------

def _two_ticks(odom_pose, policy=None, heading=0.0):
    sup, planner = make(policy, speed=0.4)
    assert sup.set_goal([3.0, 4.0, 0.0]) == ''
    sup.set_odometry(0, [1.0, 2.0, heading], [0.4, 0.0])
    first = sup.plan(0)
    sup.set_odometry(0.25, odom_pose, [0.35, 0.02])
    second = sup.plan(0.25)
    return first, second, planner.calls


def test_first_plan_starts_from_odometry_then_from_the_published_plan():
    first, second, calls = _two_ticks([1.11, 2.01, 0.05])
    assert first.start == 'odometry'
    np.testing.assert_array_equal(calls[0][1], [1.0, 2.0, 0.0])
    assert second.start == 'reference'
    # the published plan at t = 0.25 s: stage 2 (x = 1.08) + 0.05 s · 0.4 m/s (Euler model)
    np.testing.assert_allclose(calls[1][1], [1.0 + 0.25 * 0.4, 2.0, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(calls[1][2], [0.4, 0.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize('odom', [[1.0 + 0.1 + 0.101, 2.0, 0.0], [1.1, 2.0 - 0.101, 0.0],
                                  [1.1, 2.0, 0.301], [1.1, 2.0, -0.301]])
def test_a_robot_beyond_the_reanchor_limits_re_anchors_on_odometry(odom):
    _, second, calls = _two_ticks(odom)
    assert second.start == 'odometry'
    np.testing.assert_array_equal(calls[1][1], odom)
    np.testing.assert_array_equal(calls[1][2], [0.35, 0.02])


def test_reanchor_zero_always_plans_from_odometry():
    policy = PlanningPolicy(reanchor_distance=0.0, reanchor_heading=0.0)
    _, second, calls = _two_ticks([1.1, 2.0, 0.0], policy)
    assert second.start == 'odometry'


def test_sampled_heading_is_on_the_odometry_branch():
    # plan heading 2π + 0.1 (unwrapped), odometry 0.12 (wrapped): the start is 0.1, not 2π + 0.1
    first, second, calls = _two_ticks([1.0 + 0.25 * 0.4 * math.cos(0.1),
                                       2.0 + 0.25 * 0.4 * math.sin(0.1), 0.12],
                                      heading=2 * math.pi + 0.1)
    assert second.start == 'reference'
    assert calls[1][1][2] == pytest.approx(0.1, abs=1e-12)


def test_after_braking_the_braking_plan_is_the_reference():
    sup, planner = make(speed=0.4)
    sup.set_odometry(0, [1.0, 2.0, 0.0], [0.4, 0.0])
    brake = sup.plan(0)  # no goal: brake
    assert brake.fallback_reason == NO_GOAL and brake.start == 'odometry'
    sup.set_goal([3.0, 4.0, 0.0])
    sup.set_odometry(0.1, [1.03, 2.0, 0.0], [0.3, 0.0])
    d = sup.plan(0.1)
    assert d.start == 'reference'
    np.testing.assert_allclose(planner.calls[-1][1], brake.plan.states[1], atol=1e-12)
    np.testing.assert_allclose(planner.calls[-1][2], brake.plan.velocities[1], atol=1e-12)


def test_policy_from_node_parameters():
    p = PlanningPolicy.from_dict({'odom_timeout': 0.3, 'reanchor_distance': 0.2})
    assert p.odom_timeout == 0.3 and p.reanchor_distance == 0.2
    assert PlanningPolicy.from_dict(asdict(p)) == p
    with pytest.raises(ConfigError, match='reanchor_distanse'):
        PlanningPolicy.from_dict({'reanchor_distanse': 0.2})
    with pytest.raises(ConfigError, match='reanchor_heading'):
        PlanningPolicy(reanchor_heading=-0.1)
    assert PlanningPolicy.from_dict({'solver_reset_after': 7.0}).solver_reset_after == 7
    with pytest.raises(ConfigError, match='solver_reset_after'):
        PlanningPolicy.from_dict({'solver_reset_after': 2.5})
    with pytest.raises(ConfigError, match='solver_reset_after'):
        PlanningPolicy(solver_reset_after=-1)


def test_solver_restarts_cold_after_consecutive_unconverged_plans():
    sup, planner = make(PlanningPolicy(solver_reset_after=3), status='max_iterations')
    sup.set_goal([3.0, 4.0, 0.0])
    resets = []
    for k in range(7):
        sup.set_odometry(k * 0.1, [1.0, 2.0, 0.0], [0.0, 0.0])
        sup.plan(k * 0.1)
        resets.append(planner.resets)
    # plans 0-2 unconverged -> reset before plan 3; plans 3-5 -> reset before plan 6
    assert resets == [0, 0, 0, 1, 1, 1, 2]
    sup, planner = make(PlanningPolicy(solver_reset_after=0), status='max_iterations')
    sup.set_goal([3.0, 4.0, 0.0])
    for k in range(7):
        sup.set_odometry(k * 0.1, [1.0, 2.0, 0.0], [0.0, 0.0])
        sup.plan(k * 0.1)
    assert planner.resets == 0


def test_converged_plans_never_restart_the_solver():
    sup, planner = make(PlanningPolicy(solver_reset_after=1))
    sup.set_goal([3.0, 4.0, 0.0])
    for k in range(5):
        sup.set_odometry(k * 0.1, [1.0, 2.0, 0.0], [0.0, 0.0])
        sup.plan(k * 0.1)
    assert planner.resets == 0


def _circle_row(t, omega=0.4, speed=0.3, radius=0.2):
    """An obstacle on a circle at turn rate omega (rad/s): [x, y, vx, vy, r] at t (s)."""
    phi = 0.7 + omega * t
    rc = speed / omega
    return [rc * math.sin(phi), -rc * math.cos(phi), speed * math.cos(phi),
            speed * math.sin(phi), radius]


def test_turn_rates_from_the_last_two_messages():
    sup, _ = make()
    sup.set_obstacles(0, [_circle_row(0.0), _circle_row(0.0, omega=-0.9), [1, 1, 0, 0, 0.3]])
    sup.set_obstacles(0.1, [_circle_row(0.1), _circle_row(0.1, omega=-0.9),
                                    [1, 1, 0, 0, 0.3]])
    np.testing.assert_allclose(sup.turn_rates(0.15), [0.4, -0.9, 0.0], atol=1e-12)
    # only one message at or before t, a changed row set or a slow obstacle: no turn rate
    np.testing.assert_array_equal(sup.turn_rates(0.05), [0.0, 0.0, 0.0])
    sup.set_obstacles(0.2, [_circle_row(0.2, radius=0.25), _circle_row(0.2, omega=-0.9),
                                    [1, 1, 0, 0, 0.3]])
    np.testing.assert_array_equal(sup.turn_rates(0.2), [0.0, 0.0, 0.0])


def test_turn_rate_column_reaches_the_planner_only_when_a_setting_uses_it():
    for model, spread, columns in (('constant_velocity', 0.0, 5), ('constant_turn_rate', 0.0, 6),
                                   ('constant_velocity', 1.0, 6)):
        planner = StubPlanner()
        settings = PlannerSettings(horizon=10, obstacle_model=model, prediction_spread=spread)
        sup = PlanningSupervisor(planner, settings, PlanningPolicy())
        sup.set_goal([3.0, 4.0, 0.0])
        sup.set_obstacles(0, [_circle_row(0.0)])
        sup.set_obstacles(0.1, [_circle_row(0.1)])
        sup.set_odometry(0.1, [0.0, 0.0, 0.0], [0.0, 0.0])
        d = sup.plan(0.1)
        obs = planner.calls[-1][4]
        assert obs.shape == (1, columns) and d.obstacles.shape == (1, 5)
        if columns == 6:
            assert obs[0, 5] == pytest.approx(0.4, abs=1e-12)


def _turn_rates_numpy(a, b, gap, min_speed, max_rate):
    """The turn-rate estimate written with NumPy array operations (the kernel's reference)."""
    out = np.zeros(a.shape[0])
    if not np.array_equal(a[:, 4], b[:, 4]):
        return out
    turn = np.arctan2(b[:, 2] * a[:, 3] - b[:, 3] * a[:, 2],
                      b[:, 2] * a[:, 2] + b[:, 3] * a[:, 3]) / gap
    moving = (np.hypot(a[:, 2], a[:, 3]) > min_speed) & (np.hypot(b[:, 2], b[:, 3]) > min_speed)
    out[moving] = np.clip(turn[moving], -max_rate, max_rate)
    return out


def test_turn_rate_kernel_is_bit_equal_to_the_numpy_transcription():
    from ppc_ros.planning_supervisor_kernels import turn_rates

    rng = np.random.default_rng(7)
    for _ in range(200):
        m = int(rng.integers(1, 8))
        a = rng.normal(size=(m, 5))
        b = a + 0.05 * rng.normal(size=(m, 5))
        b[:, 4] = a[:, 4]
        a[rng.random(m) < 0.2, 2:4] *= 1e-3  # some slow obstacles
        if rng.random() < 0.1:
            b[0, 4] += 0.1  # a changed row set
        gap = float(rng.uniform(0.01, 0.5))
        out = np.zeros(m)
        turn_rates(a, b, gap, 0.02, 1.5, out)
        np.testing.assert_array_equal(out, _turn_rates_numpy(a, b, gap, 0.02, 1.5))
