"""The run summary of SPEC §6, computed from time series (the ONE metrics module).

Both sides call :func:`compute_summary`: the in-process simulation with the arrays it
already holds, and the bag tools with a :class:`RunSeries` built from a recording
(``ppc_ros.bags.series``). No ROS import.

Details: docs/system.md, "Code notes".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError
from ppc_ros.geometry import wrap_angles

SUMMARY_KEYS = (
    'scenario',
    'reached_goal',
    'collision',
    'min_clearance_m',
    'time_to_goal_s',
    'final_position_error_m',
    'final_heading_error_rad',
    'tracking_error_m',
    'planner_solve_ms',
    'torque_saturation_fraction',
    'sim_time_s',
    'wall_time_s',
    'bag',
)


def _empty(cols: int | None = None) -> NDArray[np.float64]:
    return np.zeros((0,) if cols is None else (0, cols))


@dataclass
class RunSeries:
    """Time series of one run (NumPy arrays, SI units, sim time in s).

    Attributes:
        t: (K,) plant sample times (s), increasing.
        pose: (K, 3) true plant pose x, y (m), θ (rad) at ``t``.
        twist: (K, 3) body twist vx, vy (m/s), ωz (rad/s) at ``t``.
        ref_pose: (K, 3) reference pose being tracked at ``t`` (NaN rows where none).
        robot_radius: robot disc radius (m).
        goal: (3,) goal pose or None.
        obstacle_t: (J,) obstacle snapshot times (s), increasing.
        obstacles: (J, M, 5) x, y, vx, vy, radius per snapshot (NaN rows pad absent ones).
        torque_t: (L,) torque sample times (s).
        torque: (L, 2) applied wheel torques τR, τL (N·m).
        solve_t: (P,) planner solve times' stamps (s).
        solve_time_s: (P,) planner solve durations (s).
        tau_max: torque limit (N·m).
        scenario: scenario name or None.
        wall_time_s: wall time of the run (s) or None.
        bag: bag path or None.

    """

    t: NDArray[np.float64]
    pose: NDArray[np.float64]
    twist: NDArray[np.float64]
    ref_pose: NDArray[np.float64]
    robot_radius: float
    goal: NDArray[np.float64] | None = None
    obstacle_t: NDArray[np.float64] = field(default_factory=_empty)
    obstacles: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 5)))
    torque_t: NDArray[np.float64] = field(default_factory=_empty)
    torque: NDArray[np.float64] = field(default_factory=lambda: _empty(2))
    solve_t: NDArray[np.float64] = field(default_factory=_empty)
    solve_time_s: NDArray[np.float64] = field(default_factory=_empty)
    tau_max: float = 10.0
    scenario: str | None = None
    wall_time_s: float | None = None
    bag: str | None = None

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        k = self.t.shape[0]
        for name, cols in (('pose', 3), ('twist', 3), ('ref_pose', 3)):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (k, cols):
                raise InputError(f'RunSeries.{name}: expected shape ({k}, {cols}), got {arr.shape}')
            setattr(self, name, arr)
        if k and np.any(np.diff(self.t) < 0):
            raise InputError('RunSeries.t: must be non-decreasing')
        if not (self.robot_radius >= 0 and math.isfinite(self.robot_radius)):
            raise InputError(f'RunSeries.robot_radius: must be >= 0 m, got {self.robot_radius!r}')
        if self.goal is not None:
            self.goal = np.asarray(self.goal, dtype=float).reshape(-1)
            if self.goal.shape != (3,):
                raise InputError(f'RunSeries.goal: expected shape (3,), got {self.goal.shape}')
        self.obstacle_t = np.asarray(self.obstacle_t, dtype=float).reshape(-1)
        obs = np.asarray(self.obstacles, dtype=float)
        if obs.size == 0:
            obs = obs.reshape(self.obstacle_t.shape[0], 0, 5)
        if obs.ndim != 3 or obs.shape[0] != self.obstacle_t.shape[0] or obs.shape[2] != 5:
            raise InputError(
                f'RunSeries.obstacles: expected shape ({self.obstacle_t.shape[0]}, M, 5), '
                f'got {obs.shape}'
            )
        self.obstacles = obs
        self.torque_t = np.asarray(self.torque_t, dtype=float).reshape(-1)
        self.torque = np.asarray(self.torque, dtype=float).reshape(-1, 2)
        if self.torque.shape[0] != self.torque_t.shape[0]:
            raise InputError(
                f'RunSeries.torque: expected {self.torque_t.shape[0]} rows, got '
                f'{self.torque.shape[0]}'
            )
        self.solve_t = np.asarray(self.solve_t, dtype=float).reshape(-1)
        self.solve_time_s = np.asarray(self.solve_time_s, dtype=float).reshape(-1)


def clearances(series: RunSeries) -> NDArray[np.float64]:
    """(K, M) clearance c_kh (m) at every plant sample; NaN where no obstacle is known."""
    k, m = series.t.shape[0], series.obstacles.shape[1]
    out = np.full((k, m), np.nan)
    if k == 0 or m == 0 or series.obstacle_t.shape[0] == 0:
        return out
    idx = np.searchsorted(series.obstacle_t, series.t, side='right') - 1
    ok = idx >= 0
    snap = series.obstacles[idx[ok]]  # (K', M, 5)
    dt = (series.t[ok] - series.obstacle_t[idx[ok]])[:, None]
    ox = snap[:, :, 0] + snap[:, :, 2] * dt
    oy = snap[:, :, 1] + snap[:, :, 3] * dt
    px = series.pose[ok, 0][:, None]
    py = series.pose[ok, 1][:, None]
    out[ok] = np.hypot(px - ox, py - oy) - (series.robot_radius + snap[:, :, 4])
    return out


def tracking_errors(series: RunSeries) -> NDArray[np.float64]:
    """(K', 3) errors actual − reference: x, y (m), θ (rad, wrapped), where a reference exists."""
    ok = ~np.isnan(series.ref_pose).any(axis=1)
    err = series.pose[ok] - series.ref_pose[ok]
    err[:, 2] = wrap_angles(err[:, 2])
    return err


def goal_time(
    series: RunSeries,
    position_tolerance: float = 0.05,
    heading_tolerance: float = 0.05,
    parked_speed: float = 0.05,
    parked_yaw_rate: float = 0.05,
) -> float | None:
    """First sample time (s) at the goal within tolerances and parked; None if never."""
    if series.goal is None or series.t.shape[0] == 0:
        return None
    dpos = np.hypot(series.pose[:, 0] - series.goal[0], series.pose[:, 1] - series.goal[1])
    dth = np.abs(wrap_angles(series.pose[:, 2] - series.goal[2]))
    parked = (np.abs(series.twist[:, 0]) <= parked_speed) & (
        np.abs(series.twist[:, 2]) <= parked_yaw_rate
    )
    hit = np.flatnonzero((dpos <= position_tolerance) & (dth <= heading_tolerance) & parked)
    return float(series.t[hit[0]]) if hit.size else None


def _stats(values: NDArray[np.float64], spec: dict[str, Any]) -> dict[str, float | None]:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {k: None for k in spec}
    return {k: float(f(values)) for k, f in spec.items()}


def compute_summary(
    series: RunSeries,
    *,
    position_tolerance: float = 0.05,
    heading_tolerance: float = 0.05,
    parked_speed: float = 0.05,
    parked_yaw_rate: float = 0.05,
) -> dict[str, Any]:
    """The SPEC §6 summary dict (keys :data:`SUMMARY_KEYS`, JSON-serialisable).

    Args:
        series: the run's time series.
        position_tolerance: goal position tolerance (m).
        heading_tolerance: goal heading tolerance (rad).
        parked_speed: |v_x| at or below which the robot counts as parked (m/s).
        parked_yaw_rate: |ω_z| at or below which the robot counts as parked (rad/s).

    Returns:
        dict with ``scenario``, ``reached_goal``, ``collision``, ``min_clearance_m``,
        ``time_to_goal_s``, ``final_position_error_m``, ``final_heading_error_rad``,
        ``tracking_error_m`` {rms, p95, max}, ``planner_solve_ms`` {median, p90, max},
        ``torque_saturation_fraction``, ``sim_time_s``, ``wall_time_s``, ``bag``; values
        that cannot be computed (no goal, no obstacle, no sample) are None.

    """
    for name, value in (
        ('position_tolerance', position_tolerance),
        ('heading_tolerance', heading_tolerance),
        ('parked_speed', parked_speed),
        ('parked_yaw_rate', parked_yaw_rate),
    ):
        if not (value > 0 and math.isfinite(value)):
            raise InputError(f'compute_summary: {name} must be > 0, got {value!r}')
    k = series.t.shape[0]
    clr = clearances(series)
    min_clearance = float(np.nanmin(clr)) if np.isfinite(clr).any() else None
    t_goal = goal_time(
        series, position_tolerance, heading_tolerance, parked_speed, parked_yaw_rate
    )
    final_pos = final_head = None
    if series.goal is not None and k:
        final_pos = float(np.hypot(*(series.pose[-1, :2] - series.goal[:2])))
        final_head = float(abs(wrap_angles(series.pose[-1, 2] - series.goal[2])))
    err = tracking_errors(series)
    err_norm = np.hypot(err[:, 0], err[:, 1])
    tracking = _stats(
        err_norm,
        {
            'rms': lambda v: np.sqrt(np.mean(v**2)),
            'p95': lambda v: np.percentile(v, 95),
            'max': np.max,
        },
    )
    solve = _stats(
        series.solve_time_s * 1e3,
        {'median': np.median, 'p90': lambda v: np.percentile(v, 90), 'max': np.max},
    )
    sat = None
    known = series.torque[np.isfinite(series.torque).all(axis=1)]  # NaN: no wheel torques
    if known.shape[0]:
        peak = np.max(np.abs(known), axis=1)
        sat = float(np.mean(peak >= series.tau_max * (1.0 - 1e-9)))
    return {
        'scenario': series.scenario,
        'reached_goal': t_goal is not None,
        'collision': bool(min_clearance is not None and min_clearance < 0.0),
        'min_clearance_m': min_clearance,
        'time_to_goal_s': None if t_goal is None else t_goal - float(series.t[0]),
        'final_position_error_m': final_pos,
        'final_heading_error_rad': final_head,
        'tracking_error_m': tracking,
        'planner_solve_ms': solve,
        'torque_saturation_fraction': sat,
        'sim_time_s': float(series.t[-1] - series.t[0]) if k else 0.0,
        'wall_time_s': series.wall_time_s,
        'bag': series.bag,
    }
