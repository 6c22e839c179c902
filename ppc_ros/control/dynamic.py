"""Dynamic (torque) controller, paper eqs. 24–33 as designed here (docs/controller.md).

Design model on the wheel-derived velocity Ω (nominal M0, B0 from ``VehicleParams``):

    Ω̇ = M0⁻¹ B0 sat(τ) + z,      δ = Ω − û_c,

and the control law (eq. 33 without the garbled terms):

    τ = B0⁻¹ M0 (−K δ − ẑ + dû_c/dt),   then sat(τ) per wheel at ±τ_max,

so that δ̇ = −K δ + (z − ẑ) while unsaturated. Anti-windup: the ESO is driven by the applied
(saturated) torque, so ẑ never integrates the saturation deficit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control import kernels
from ppc_ros.model import VehicleParams

__all__ = ['nominal_inertia', 'torque_command']


def nominal_inertia(
    nominal: VehicleParams, mass_scale: float = 1.0, inertia_scale: float = 1.0
) -> tuple[float, float]:
    """Diagonal of M0 = diag(scale_m · m_e, scale_I · I_e) (kg, kg·m²)."""
    return mass_scale * nominal.effective_mass, inertia_scale * nominal.effective_inertia


def torque_command(
    cmd_velocity: ArrayLike,
    cmd_accel: ArrayLike,
    wheel_velocity: ArrayLike,
    z_hat: ArrayLike,
    gains: ArrayLike,
    nominal: VehicleParams,
    tau_max: float,
    use_eso: bool = True,
    mass_scale: float = 1.0,
    inertia_scale: float = 1.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Saturated wheel torques (τR, τL) (N·m), the applied wrench B0·sat(τ), saturated flag.

    ``gains`` = (K_v, K_ω) (1/s); ``z_hat`` the ESO estimate (m/s², rad/s²).
    """
    vc, wc = (float(a) for a in cmd_velocity)
    dvc, dwc = (float(a) for a in cmd_accel)
    v, w = (float(a) for a in wheel_velocity)
    zv, zw = (float(a) for a in z_hat)
    kv, kw = (float(g) for g in gains)
    m0, i0 = nominal_inertia(nominal, mass_scale, inertia_scale)
    tr, tl, fa, ta, _, _, sat = kernels.torque_law(
        vc, wc, dvc, dwc, v, w, zv, zw, bool(use_eso), kv, kw, m0, i0, nominal.b, nominal.r,
        float(tau_max))
    return np.array([tr, tl]), np.array([fa, ta]), bool(sat)
