"""Fallback plan: brake to rest within the acceleration limits (no optimisation)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ppc_ros.planning.plan import Plan
from ppc_ros.planning.settings import PlannerSettings


def braking_plan(t: float, pose: ArrayLike, velocity: ArrayLike,
                 settings: PlannerSettings | None = None) -> Plan:
    """Decelerate (v, ω) to zero as fast as the box allows, on the planner's Euler model.

    a_k = −sign(Ω_k)·min(a_max, |Ω_k|/dt) per component, so each velocity reaches exactly 0
    and stays there; pose rolled out with x⁺ = x + dt·v cos θ, y⁺ = y + dt·v sin θ,
    θ⁺ = θ + dt·ω. Status 'fallback'; residual, cost and max_violation are NaN (not
    evaluated: obstacles are not considered).
    """
    s = settings or PlannerSettings()
    n = s.horizon
    dt = s.dt
    limits = np.array([s.a_v_max, s.a_omega_max])
    states = np.empty((n + 1, 3))
    vel = np.empty((n + 1, 2))
    acc = np.empty((n, 2))
    states[0] = np.asarray(pose, dtype=float).reshape(3)
    vel[0] = np.asarray(velocity, dtype=float).reshape(2)
    for k in range(n):
        acc[k] = -np.sign(vel[k]) * np.minimum(limits, np.abs(vel[k]) / dt)
        x, y, th = states[k]
        v, w = vel[k]
        states[k + 1] = (x + dt * v * math.cos(th), y + dt * v * math.sin(th), th + dt * w)
        vel[k + 1] = vel[k] + dt * acc[k]
        vel[k + 1][np.abs(vel[k + 1]) < 1e-12] = 0.0
    return Plan(times=t + dt * np.arange(n + 1), states=states, velocities=vel,
                accelerations=acc, status='fallback', iterations=0, residual=math.nan,
                cost=math.nan, max_violation=math.nan, solve_time_s=0.0)
