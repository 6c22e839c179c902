"""Planner settings: a frozen, validated dataclass (SI units, radians; SPEC §3 defaults)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.settings import build, check, setting

OBSTACLE_MODELS = ('constant_velocity', 'constant_turn_rate')
COLD_STARTS = ('pursuit', 'zero')
DIRECTIONS = ('gauss_newton', 'lbfgs')


@dataclass(frozen=True)
class PlannerSettings:
    """NMPC planner settings (paper §III-A/B, SPEC §3; the reasoning per field: docs/planner.md).

    Every field is declared once below (default, range, unit, meaning, run-time flag); the
    planner node's parameters and the table in docs/reference.md are generated from it.
    """

    horizon: int = setting(19, 'N, number of stages (paper 14 static, 19 dynamic); the horizon '
                           'spans N·dt', low=1, high=500, runtime=False)
    dt: float = setting(0.1, 'planner Euler step', unit='s', low=1e-3, high=2.0)
    q_pose: tuple[float, float, float] = setting(
        (6.0, 11.0, 0.02), 'Q = (q_x, q_y, q_θ) on the pose error; heading term '
        'q_θ·2(1 − cos(θ − θ_g))', low=0.0, length=3)
    q_velocity: tuple[float, float] = setting(
        (0.02, 0.02), 'Q̄ = (q_v, q_ω) on the velocity', unit='s^2/m^2, s^2/rad^2', low=0.0,
        length=2)
    r_accel: tuple[float, float] = setting(
        (0.04, 0.04), 'R = (r_v, r_ω) on the acceleration', unit='s^4/m^2, s^4/rad^2', low=0.0,
        length=2)
    q_terminal_pose: tuple[float, float, float] = setting(
        (60.0, 110.0, 20.0), 'Q_N on the terminal pose error (units of q_pose)', low=0.0,
        length=3)
    q_terminal_velocity: tuple[float, float] = setting(
        (1.0, 1.0), 'Q̄_N on the terminal velocity (parks the robot at the goal)', low=0.0,
        length=2)
    v_max: float = setting(0.45, '|v| limit (ALM)', unit='m/s', low=1e-3, high=20.0)
    omega_max: float = setting(math.radians(45.0), '|ω| limit (ALM)', unit='rad/s', low=1e-3,
                               high=20.0)
    a_v_max: float = setting(3.0, '|a_v| limit, enforced exactly by projection', unit='m/s^2',
                             low=1e-3, high=100.0)
    a_omega_max: float = setting(math.radians(45.0), '|a_ω| limit, enforced exactly by '
                                 'projection', unit='rad/s^2', low=1e-3, high=100.0)
    torque_limit: float = setting(0.0, 'per-wheel torque a plan may demand of the nominal '
                                  'vehicle (a_v, a_ω and v, ω together, ALM); 0 = off',
                                  unit='N*m', low=0.0, high=1e6)
    robot_radius: float = setting(0.3, 'robot disc radius for clearance and workspace',
                                  unit='m', low=0.0, high=10.0)
    clearance_margin: float = setting(0.03, 'extra distance the stage positions keep from '
                                      'every obstacle', unit='m', low=0.0, high=1.0)
    clearance_closing_time: float = setting(0.15, 'τ: clearance grows by τ·max(0, closing '
                                            'speed); 0 = off', unit='s', low=0.0, high=2.0)
    heading_weight_radius: float = setting(0.1, 'σ: heading weights × σ²/(σ² + d²), d to the '
                                           'goal; 0 = off', unit='m', low=0.0, high=10.0)
    workspace: tuple[float, float, float, float] | None = setting(
        None, '(x_min, x_max, y_min, y_max) the robot disc must stay in; empty/None = none',
        unit='m', length=4, optional=True)
    tolerance: float = setting(0.3, 'PANOC stop on ‖R_γ‖∞ = ‖u − T_γ(u)‖∞/γ (gradient units)',
                               low=1e-12, high=1e3)
    max_iterations: int = setting(5000, 'cap on PANOC iterations per plan, summed over outer '
                                  'iterations', low=1, high=1_000_000)
    time_budget_s: float = setting(0.05, 'wall-time budget of one plan', unit='s', low=1e-4,
                                   high=10.0)
    lbfgs_memory: int = setting(10, "L-BFGS memory length (direction 'lbfgs')", low=1,
                                high=100, runtime=False)
    direction: str = setting('gauss_newton', 'PANOC direction: gauss_newton (Riccati) or lbfgs',
                             choices=DIRECTIONS)
    constraint_tolerance: float = setting(1e-3, 'accepted violation of the penalised '
                                          'constraints', unit='m, m/s, rad/s', low=1e-9,
                                          high=1.0)
    penalty_initial: float = setting(1e5, 'ALM penalty c a warm start relaxes to, and after an '
                                     'infeasible plan', low=1e-9, high=1e12)
    penalty_cold_start: float = setting(1e6, 'c of a plan without warm start (0 = '
                                        'penalty_initial; ≤ penalty_max)', low=0.0, high=1e15)
    penalty_restart: float = setting(1e4, 'c of a plan restarted from the published fallback '
                                     '(0 = penalty_initial)', low=0.0, high=1e15)
    penalty_growth: float = setting(10.0, 'factor on c after an outer iteration that did not '
                                    'quarter the ALM criterion', low=1.0, high=1e6,
                                    low_open=True)
    penalty_max: float = setting(1e8, 'bound on c (≥ penalty_initial)', low=1e-9, high=1e15)
    multiplier_max: float = setting(1e8, 'bound on every ALM multiplier', low=1e-9, high=1e15)
    max_outer_iterations: int = setting(10, 'cap on ALM outer iterations per plan (then '
                                        'infeasible)', low=1, high=1000)
    obstacle_model: str = setting('constant_velocity', 'obstacle prediction (constant_turn_rate '
                                  'reads a sixth obstacle column, rad/s)',
                                  choices=OBSTACLE_MODELS)
    prediction_spread: float = setting(0.0, 'κ: turning obstacles grow by min(κ·|ω||v|·t²/2, '
                                       'prediction_spread_max); 0 = off', low=0.0, high=10.0)
    prediction_spread_max: float = setting(0.3, 'cap of that growth', unit='m', low=0.0,
                                           high=2.0)
    goal_reset_distance: float = setting(1e-3, 'a goal move beyond this (or rad of heading) '
                                         'drops the warm start', unit='m', low=1e-9, high=100.0)
    cold_start: str = setting('pursuit', 'guess without warm start: pursuit (drive to the goal, '
                              'then turn) or zero', choices=COLD_STARTS)
    fallback_violation: float = setting(1e-3, 'an unfinished plan violating clearance or '
                                        'workspace by more is replaced by a fallback',
                                        unit='m', low=1e-9, high=1.0)
    fallback_speed_violation: float = setting(0.05, 'an unfinished plan this far over a speed '
                                              'limit is replaced', unit='m/s, rad/s', low=1e-9,
                                              high=10.0)
    detour_lookahead: float = setting(0.0, 'grid-route detour round static obstacles for a '
                                      'stalled plan; 0 = off', unit='m', low=0.0, high=10.0)
    park_staging_distance: float = setting(0.3, "L of the parking escape's staging poses goal "
                                           '∓ L; 0 = off', unit='m', low=0.0, high=10.0)
    park_radius: float = setting(0.5, 'the parking escape acts within this distance of the '
                                 'goal', unit='m', low=1e-6, high=100.0)
    park_tolerance: float = setting(0.015, 'start position error up to which a stalled plan is '
                                    'accepted', unit='m', low=1e-6, high=1.0)
    park_heading_tolerance: float = setting(0.01, 'the same for the heading error (turn in '
                                            'place only)', unit='rad', low=1e-6, high=3.2)
    park_rest_speed: float = setting(0.05, '|v| and |ω| at or below which the start is at '
                                     'rest', unit='m/s, rad/s', low=1e-6, high=10.0)

    def __post_init__(self) -> None:
        check(self)
        if self.penalty_max < self.penalty_initial:
            raise ConfigError(f'PlannerSettings.penalty_max: expected a number >= '
                              f'penalty_initial ({self.penalty_initial}), got '
                              f'{self.penalty_max!r}')
        if not (self.penalty_cold_start == 0.0
                or self.penalty_initial <= self.penalty_cold_start <= self.penalty_max):
            raise ConfigError(f'PlannerSettings.penalty_cold_start: expected 0 or a number in '
                              f'[penalty_initial, penalty_max] = [{self.penalty_initial}, '
                              f'{self.penalty_max}], got {self.penalty_cold_start!r}')
        if self.penalty_restart > self.penalty_max:
            raise ConfigError(f'PlannerSettings.penalty_restart: expected 0 or a number in '
                              f'(0, penalty_max] = (0, {self.penalty_max}], got '
                              f'{self.penalty_restart!r}')
        ws = self.workspace
        if ws is not None and (ws[1] - ws[0] <= 2 * self.robot_radius
                               or ws[3] - ws[2] <= 2 * self.robot_radius):
            raise ConfigError(f'PlannerSettings.workspace: x_max − x_min and y_max − y_min must '
                              f'exceed 2·robot_radius ({2 * self.robot_radius} m), got {ws}')

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> PlannerSettings:
        """Build from a mapping of field overrides; unknown keys raise ConfigError naming them."""
        return build(cls, values)
