"""Fallback plan: brake to rest within the acceleration limits (no optimisation)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ppc_ros.planning.plan import Plan, PlanStatus
from ppc_ros.planning.settings import PlannerSettings


def braking_plan(t: float, pose: ArrayLike, velocity: ArrayLike,
                 settings: PlannerSettings | None = None) -> Plan:
    """Decelerate (v, ω) to zero as fast as the box allows, on the planner's Euler model.

    a_k = −sign(Ω_k)·min(a_max, |Ω_k|/dt) per component, so each velocity reaches exactly 0
    and stays there; pose rolled out with x⁺ = x + dt·v cos θ, y⁺ = y + dt·v sin θ,
    θ⁺ = θ + dt·ω. Status FALLBACK; residual, cost and max_violation are NaN (not
    evaluated: obstacles are not considered).
    """
    s = settings or PlannerSettings()
    n = s.horizon
    dt = s.dt
    pose = np.asarray(pose, dtype=float).reshape(3)
    vel0 = np.asarray(velocity, dtype=float).reshape(2)
    limits = np.array([s.a_v_max, s.a_omega_max])
    k = np.arange(n + 1)[:, None]
    # |Ω_k| = max(|Ω_0| − k·dt·a_max, 0): exact Euler steps of a_k = −sign(Ω_k)·min(a_max, |Ω_k|/dt)
    vel = np.sign(vel0) * np.maximum(np.abs(vel0) - k * dt * limits, 0.0)
    acc = np.diff(vel, axis=0) / dt
    th = pose[2] + dt * np.concatenate([[0.0], np.cumsum(vel[:-1, 1])])
    x = pose[0] + dt * np.concatenate([[0.0], np.cumsum(vel[:-1, 0] * np.cos(th[:-1]))])
    y = pose[1] + dt * np.concatenate([[0.0], np.cumsum(vel[:-1, 0] * np.sin(th[:-1]))])
    return Plan(times=t + dt * np.arange(n + 1), states=np.column_stack([x, y, th]),
                velocities=vel, accelerations=acc, status=PlanStatus.FALLBACK, iterations=0,
                residual=math.nan, cost=math.nan, max_violation=math.nan, solve_time_s=0.0)
