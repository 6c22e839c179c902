"""Planner settings: a frozen, validated dataclass (SI units, radians; SPEC §3 defaults)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from ppc_ros.errors import ConfigError

OBSTACLE_MODELS = ('constant_velocity', 'constant_turn_rate')
COLD_STARTS = ('pursuit', 'zero')
DIRECTIONS = ('gauss_newton', 'lbfgs')


def _vector(name: str, value: Any, length: int) -> tuple[float, ...]:
    try:
        vec = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}: expected {length} numbers, got {value!r}') from None
    if len(vec) != length:
        raise ConfigError(f'{name}: expected {length} numbers, got {len(vec)} ({value!r})')
    if not all(math.isfinite(x) and x >= 0.0 for x in vec):
        raise ConfigError(f'{name}: every weight must be finite and >= 0, got {value!r}')
    return vec


@dataclass(frozen=True)
class PlannerSettings:
    """NMPC planner settings (paper §III-A/B, SPEC §3; the reasoning per field: docs/planner.md).

    Attributes:
        horizon: N, number of stages (≥ 1; paper 14 static, 19 dynamic).
        dt: planner Euler step (s, > 0); the horizon spans N·dt seconds.
        q_pose: Q = (q_x, q_y, q_θ) on the pose error; heading term q_θ·2(1 − cos(θ − θ_g)).
        q_velocity: Q̄ = (q_v, q_ω) on the velocity (s²/m², s²/rad²).
        r_accel: R = (r_v, r_ω) on the acceleration (s⁴/m², s⁴/rad²).
        q_terminal_pose: Q_N on the terminal pose error (same units as q_pose).
        q_terminal_velocity: Q̄_N on the terminal velocity (parks the robot at the goal).
        v_max: |v| limit (m/s, > 0).
        omega_max: |ω| limit (rad/s, > 0).
        a_v_max: |a_v| limit (m/s², > 0), enforced exactly by projection.
        a_omega_max: |a_ω| limit (rad/s², > 0), enforced exactly by projection.
        robot_radius: robot disc radius for clearance and workspace (m, ≥ 0).
        clearance_margin: extra distance the stage positions keep from every obstacle (m, ≥ 0).
        clearance_closing_time: τ: clearance grows by τ·max(0, closing speed) (s, ≥ 0; 0 = off).
        heading_weight_radius: σ: heading weights × σ²/(σ² + d²), d to the goal (m, ≥ 0; 0 = off).
        workspace: (x_min, x_max, y_min, y_max) the robot disc must stay in (m), or None.
        tolerance: PANOC stop on ‖R_γ‖∞ = ‖u − T_γ(u)‖∞/γ (gradient units, > 0).
        max_iterations: cap on PANOC iterations per plan, summed over outer iterations (≥ 1).
        time_budget_s: wall-time budget of one plan (s, > 0).
        lbfgs_memory: L-BFGS memory length (≥ 1; used with direction 'lbfgs').
        direction: PANOC direction: 'gauss_newton' (Riccati, default) or 'lbfgs'.
        constraint_tolerance: accepted violation of the penalised constraints (m, m/s, rad/s; > 0).
        penalty_initial: ALM penalty c a warm start relaxes to, and after an infeasible plan (> 0).
        penalty_cold_start: c of a plan without warm start (0 = penalty_initial; ≤ penalty_max).
        penalty_restart: c of a plan restarted from the published fallback (0 = penalty_initial).
        penalty_growth: factor on c after an outer iteration that did not quarter the ALM criterion.
        penalty_max: bound on c (≥ penalty_initial).
        multiplier_max: bound on every ALM multiplier (> 0).
        max_outer_iterations: cap on ALM outer iterations per plan (≥ 1; then ``infeasible``).
        obstacle_model: 'constant_velocity' or 'constant_turn_rate' (sixth obstacle column, rad/s).
        prediction_spread: κ: turning obstacles grow by min(κ·|ω||v|·t²/2, cap) (≥ 0; 0 = off).
        prediction_spread_max: cap of that growth (m, ≥ 0).
        goal_reset_distance: a goal move beyond this (m, or rad of heading) drops the warm start.
        cold_start: guess without warm start: 'pursuit' (drive to the goal, then turn) or 'zero'.
        fallback_speed_violation: an unfinished plan this far over a speed limit is replaced (> 0).
        fallback_violation: an unfinished plan violating by more is replaced by a fallback (> 0).
        detour_lookahead: grid-route detour round static obstacles for a stalled plan (m; 0 = off).
        park_staging_distance: L of the parking escape's staging poses goal ∓ L (m, ≥ 0; 0 = off).
        park_radius: the parking escape acts within this distance of the goal (m, > 0).
        park_tolerance: start position error up to which a stalled plan is accepted (m, > 0).
        park_heading_tolerance: the same for the heading error (rad, > 0; turn in place only).
        park_rest_speed: |v| (m/s) and |ω| (rad/s) at or below which the start is at rest (> 0).
    """

    horizon: int = 19
    dt: float = 0.1
    q_pose: tuple[float, float, float] = (6.0, 11.0, 0.02)
    q_velocity: tuple[float, float] = (0.02, 0.02)
    r_accel: tuple[float, float] = (0.04, 0.04)
    q_terminal_pose: tuple[float, float, float] = (60.0, 110.0, 20.0)
    q_terminal_velocity: tuple[float, float] = (1.0, 1.0)
    v_max: float = 0.45
    omega_max: float = math.radians(45.0)
    a_v_max: float = 3.0
    a_omega_max: float = math.radians(45.0)
    robot_radius: float = 0.3
    clearance_margin: float = 0.03
    clearance_closing_time: float = 0.15
    heading_weight_radius: float = 0.1
    workspace: tuple[float, float, float, float] | None = None
    tolerance: float = 0.3
    max_iterations: int = 5000
    time_budget_s: float = 0.05
    lbfgs_memory: int = 10
    direction: str = 'gauss_newton'
    constraint_tolerance: float = 1e-3
    penalty_initial: float = 1e5
    penalty_cold_start: float = 1e6
    penalty_restart: float = 1e4
    penalty_growth: float = 10.0
    penalty_max: float = 1e8
    multiplier_max: float = 1e8
    max_outer_iterations: int = 10
    obstacle_model: str = 'constant_velocity'
    prediction_spread: float = 0.0
    prediction_spread_max: float = 0.3
    goal_reset_distance: float = 1e-3
    cold_start: str = 'pursuit'
    fallback_violation: float = 1e-3
    fallback_speed_violation: float = 0.05
    detour_lookahead: float = 0.0
    park_staging_distance: float = 0.3
    park_radius: float = 0.5
    park_tolerance: float = 0.015
    park_heading_tolerance: float = 0.01
    park_rest_speed: float = 0.05

    def __post_init__(self) -> None:
        def setf(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        for name in ('horizon', 'max_iterations', 'lbfgs_memory', 'max_outer_iterations'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f'{name}: expected an integer >= 1, got {value!r}')
        for name in ('dt', 'v_max', 'omega_max', 'a_v_max', 'a_omega_max', 'tolerance',
                     'time_budget_s', 'constraint_tolerance', 'penalty_initial',
                     'multiplier_max', 'goal_reset_distance', 'fallback_violation',
                     'fallback_speed_violation', 'park_radius', 'park_tolerance',
                     'park_heading_tolerance', 'park_rest_speed'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value <= 0.0:
                raise ConfigError(f'{name}: expected a finite number > 0, got {value!r}')
            setf(name, float(value))
        value = self.robot_radius
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
            raise ConfigError(f'robot_radius: expected a finite number >= 0, got {value!r}')
        setf('robot_radius', float(value))
        for name in ('clearance_margin', 'clearance_closing_time', 'heading_weight_radius',
                     'park_staging_distance', 'detour_lookahead', 'prediction_spread',
                     'prediction_spread_max'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value < 0.0:
                raise ConfigError(f'{name}: expected a finite number >= 0, got {value!r}')
            setf(name, float(value))
        if not (isinstance(self.penalty_growth, (int, float)) and self.penalty_growth > 1.0
                and math.isfinite(self.penalty_growth)):
            raise ConfigError(f'penalty_growth: expected a number > 1, got '
                              f'{self.penalty_growth!r}')
        setf('penalty_growth', float(self.penalty_growth))
        if not (isinstance(self.penalty_max, (int, float)) and math.isfinite(self.penalty_max)
                and self.penalty_max >= self.penalty_initial):
            raise ConfigError(f'penalty_max: expected a finite number >= penalty_initial '
                              f'({self.penalty_initial}), got {self.penalty_max!r}')
        setf('penalty_max', float(self.penalty_max))
        value = self.penalty_cold_start
        if not isinstance(value, (int, float)) or isinstance(value, bool) \
                or not math.isfinite(value) \
                or not (value == 0.0 or self.penalty_initial <= value <= self.penalty_max):
            raise ConfigError(f'penalty_cold_start: expected 0 or a number in [penalty_initial, '
                              f'penalty_max] = [{self.penalty_initial}, {self.penalty_max}], '
                              f'got {value!r}')
        setf('penalty_cold_start', float(value))
        value = self.penalty_restart
        if not isinstance(value, (int, float)) or isinstance(value, bool) \
                or not math.isfinite(value) or not 0.0 <= value <= self.penalty_max:
            raise ConfigError(f'penalty_restart: expected 0 or a number in (0, penalty_max] = '
                              f'(0, {self.penalty_max}], got {value!r}')
        setf('penalty_restart', float(value))
        setf('q_pose', _vector('q_pose', self.q_pose, 3))
        setf('q_velocity', _vector('q_velocity', self.q_velocity, 2))
        setf('r_accel', _vector('r_accel', self.r_accel, 2))
        setf('q_terminal_pose', _vector('q_terminal_pose', self.q_terminal_pose, 3))
        setf('q_terminal_velocity', _vector('q_terminal_velocity',
                                            self.q_terminal_velocity, 2))
        if self.workspace is not None:
            try:
                ws = tuple(float(x) for x in self.workspace)
            except (TypeError, ValueError):
                raise ConfigError(f'workspace: expected (x_min, x_max, y_min, y_max) or None, '
                                  f'got {self.workspace!r}') from None
            if len(ws) != 4 or not all(math.isfinite(x) for x in ws):
                raise ConfigError(f'workspace: expected 4 finite numbers, got {self.workspace!r}')
            if ws[1] - ws[0] <= 2 * self.robot_radius or ws[3] - ws[2] <= 2 * self.robot_radius:
                raise ConfigError(f'workspace: x_max − x_min and y_max − y_min must exceed '
                                  f'2·robot_radius ({2 * self.robot_radius} m), got {ws}')
            setf('workspace', ws)
        if self.direction not in DIRECTIONS:
            raise ConfigError(f'direction: expected one of {DIRECTIONS}, got '
                              f'{self.direction!r}')
        if self.cold_start not in COLD_STARTS:
            raise ConfigError(f'cold_start: expected one of {COLD_STARTS}, got '
                              f'{self.cold_start!r}')
        if self.obstacle_model not in OBSTACLE_MODELS:
            raise ConfigError(f'obstacle_model: expected one of {OBSTACLE_MODELS}, got '
                              f'{self.obstacle_model!r}')

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> PlannerSettings:
        """Build from a mapping of field overrides; unknown keys raise ConfigError naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f'PlannerSettings: unknown keys {unknown}; known: {sorted(known)}')
        return cls(**dict(values))
