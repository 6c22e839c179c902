"""The plant's deadman policy: what the base does when no valid torque command is fresh (no ROS).

``brake`` (the default) drives the wheel-derived velocity Ω = (v, ω) to zero with the
wheel torques

    τ = B⁻¹ M (−Ω / T_b),      scaled by min(1, tau_max / max|τ_i|),

M = diag(m_e, I_e) the plant's effective inertia, B⁻¹ = (r/2)[[1, 1/b], [1, −1/b]] and T_b
the brake time constant (s): Ω decays like exp(−t/T_b) once below the torque limit, at the
largest deceleration the limit allows before (scaled together, so the curvature v/ω is kept
and the base stops on the arc it is on). ``coast`` applies zero torque (the base rolls on).
"""

from __future__ import annotations

import math

from ppc_ros.errors import ConfigError
from ppc_ros.model import VehicleParams

__all__ = ['DEADMAN_POLICIES', 'brake_torque', 'deadman_torque']

DEADMAN_POLICIES = ('brake', 'coast')


def brake_torque(params: VehicleParams, wheel_velocity, time_constant: float
                 ) -> tuple[float, float]:
    """Wheel torques (τR, τL) (N·m) that brake Ω = (v, ω) (m/s, rad/s) to rest (see module)."""
    if not (time_constant > 0.0 and math.isfinite(time_constant)):
        raise ConfigError(f'deadman brake time constant: must be a finite number > 0 s, got '
                          f'{time_constant!r}')
    v, w = float(wheel_velocity[0]), float(wheel_velocity[1])
    force = -params.effective_mass * v / time_constant
    torque = -params.effective_inertia * w / time_constant
    tau_r = 0.5 * params.r * (force + torque / params.b)
    tau_l = 0.5 * params.r * (force - torque / params.b)
    peak = max(abs(tau_r), abs(tau_l))
    if peak > params.tau_max:
        scale = params.tau_max / peak
        tau_r *= scale
        tau_l *= scale
    return tau_r, tau_l


def deadman_torque(policy: str, params: VehicleParams, wheel_velocity, time_constant: float
                   ) -> tuple[float, float]:
    """The deadman's wheel torques under ``policy`` ('brake' or 'coast')."""
    if policy == 'coast':
        return 0.0, 0.0
    if policy == 'brake':
        return brake_torque(params, wheel_velocity, time_constant)
    raise ConfigError(f'deadman policy: expected one of {DEADMAN_POLICIES}, got {policy!r}')
