"""Vehicle model shared by the plant, the planner and the controller (paper §II, eqs. 1–2).

Frames and signs (REP-103/105): world frame ``odom`` with x forward, y left, θ counter-
clockwise; body frame ``base_link`` at the midpoint of the driven axle, x forward.

Kinematics (eq. 1):  Ẋ = S(X)(Ω − η) + ρ(X, μ), S(X) = [[cos θ, 0], [sin θ, 0], [0, 1]].

Dynamics (eq. 2) in body-frame form, derived in ``docs/model.md`` (eqs. M1–M4 there, with
the reduction of the paper's H2 ρ̇ + H3 ρ to h_skid and every assumption):

    M ν̇ + H1(θ̇) ν + h_skid = B (sat(τ) − τd),     ν = Ω − η, θ̇ = ν2,
    M = diag(m_e, I_e),  H1 = [[0, −m d θ̇], [m d θ̇, 0]],
    h_skid = [−m_s μ θ̇,  m d μ̇]ᵀ   (the body-frame form of H2 ρ̇ + H3 ρ).

Details: docs/model.md, "Code notes".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ppc_ros.settings import check, setting

__all__ = [
    'VehicleParams',
    'rotation_s',
    'skid_rho',
    'inertia_matrix',
    'coriolis_h1',
    'input_matrix',
    'input_matrix_inverse',
    'wheel_rates_to_velocity',
    'velocity_to_wheel_rates',
    'wheel_torques_to_wrench',
    'wrench_to_wheel_torques',
    'wheel_velocity_through_wire',
    'wheel_torques_through_wire',
]


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the UGV (paper §IV values as defaults; SI units).

    Each field is declared once below (the plant node's ``vehicle.*`` and ``tau_max``
    parameters are generated from it); construction raises ``ConfigError`` naming the field.
    """

    b: float = setting(0.76, 'half track width, axle midpoint to wheel contact', unit='m',
                       low=0.0, high=1e6, low_open=True, runtime=False)
    r: float = setting(0.29, 'wheel radius', unit='m', low=0.0, high=1e6, low_open=True,
                       runtime=False)
    d: float = setting(0.59, 'distance the body centre of mass lies ahead of the driven axle',
                       unit='m', low=0.0, high=1e6, runtime=False)
    m: float = setting(49.0, 'body mass without the wheels', unit='kg', low=0.0, high=1e6,
                       low_open=True, runtime=False)
    m_w: float = setting(1.9, 'mass of one wheel', unit='kg', low=0.0, high=1e6, low_open=True,
                         runtime=False)
    J_c: float = setting(14.0, 'body yaw inertia about its centre of mass', unit='kg*m^2',
                         low=0.0, high=1e6, low_open=True, runtime=False)
    J: float = setting(0.008, 'spin inertia of one wheel about its axle', unit='kg*m^2',
                       low=0.0, high=1e6, low_open=True, runtime=False)
    J_m: float = setting(0.0034, 'inertia of one wheel about the vertical axis', unit='kg*m^2',
                         low=0.0, high=1e6, low_open=True, runtime=False)
    tau_max: float = setting(10.0, 'per-wheel torque saturation |tau| <= tau_max', unit='N*m',
                             low=0.0, high=1e6, low_open=True, runtime=False)

    def __post_init__(self) -> None:
        check(self)

    @property
    def translating_mass(self) -> float:
        """m_s = m + 2 m_w (kg): mass that translates with the body."""
        return self.m + 2.0 * self.m_w

    @property
    def effective_mass(self) -> float:
        """m_e = m + 2 m_w + 2 J / r² (kg): longitudinal inertia seen by the wheels."""
        return self.translating_mass + 2.0 * self.J / self.r**2

    @property
    def axle_inertia(self) -> float:
        """I_a = J_c + m d² + 2 m_w b² + 2 J_m (kg·m²): yaw inertia about the axle midpoint."""
        return self.J_c + self.m * self.d**2 + 2.0 * self.m_w * self.b**2 + 2.0 * self.J_m

    @property
    def effective_inertia(self) -> float:
        """I_e = I_a + 2 J b² / r² (kg·m²): yaw inertia seen by the wheels."""
        return self.axle_inertia + 2.0 * self.J * self.b**2 / self.r**2

    @property
    def first_moment(self) -> float:
        """m d (kg·m): first mass moment of the body about the axle, the H1 coefficient."""
        return self.m * self.d


def rotation_s(theta: float) -> NDArray[np.float64]:
    """S(X) of eq. 1 (3×2): maps Ω = [v, ω] to Ẋ = [ẋ, ẏ, θ̇] in ``odom``."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])


def skid_rho(theta: float, mu: float) -> NDArray[np.float64]:
    """ρ(X, μ) = μ·[−sin θ, cos θ, 0]ᵀ of eq. 1 (m/s, ``odom``)."""
    return np.array([-mu * math.sin(theta), mu * math.cos(theta), 0.0])


def inertia_matrix(p: VehicleParams) -> NDArray[np.float64]:
    """M = diag(m_e, I_e) of eq. 2 (kg, kg·m²)."""
    return np.diag([p.effective_mass, p.effective_inertia])


def coriolis_h1(p: VehicleParams, theta_dot: float) -> NDArray[np.float64]:
    """H1 = [[0, −m d θ̇], [m d θ̇, 0]] of eq. 2 (skew-symmetric, so it does no work)."""
    k = p.first_moment * theta_dot
    return np.array([[0.0, -k], [k, 0.0]])


def input_matrix(p: VehicleParams) -> NDArray[np.float64]:
    """B = (1/r)·[[1, 1], [b, −b]]: wheel torques [τR, τL] → body [F (N), T (N·m)]."""
    return np.array([[1.0, 1.0], [p.b, -p.b]]) / p.r


def input_matrix_inverse(p: VehicleParams) -> NDArray[np.float64]:
    """B⁻¹ = (r/2)·[[1, 1/b], [1, −1/b]]: body [F, T] → wheel torques [τR, τL]."""
    return 0.5 * p.r * np.array([[1.0, 1.0 / p.b], [1.0, -1.0 / p.b]])


def wheel_rates_to_velocity(
    p: VehicleParams, phi_dot_r: float, phi_dot_l: float
) -> tuple[float, float]:
    """Wheel angular rates (rad/s) → Ω = (v, ω): v = r(φ̇R+φ̇L)/2, ω = r(φ̇R−φ̇L)/(2b)."""
    return (
        0.5 * p.r * (phi_dot_r + phi_dot_l),
        0.5 * p.r * (phi_dot_r - phi_dot_l) / p.b,
    )


def velocity_to_wheel_rates(p: VehicleParams, v: float, omega: float) -> tuple[float, float]:
    """Ω = (v, ω) → wheel angular rates (φ̇R, φ̇L) = ((v + bω)/r, (v − bω)/r) in rad/s."""
    return (v + p.b * omega) / p.r, (v - p.b * omega) / p.r


def wheel_torques_to_wrench(p: VehicleParams, tau_r: float, tau_l: float) -> tuple[float, float]:
    """[F, T] = B [τR, τL]: F = (τR+τL)/r (N), T = b(τR−τL)/r (N·m)."""
    return (tau_r + tau_l) / p.r, p.b * (tau_r - tau_l) / p.r


def wrench_to_wheel_torques(p: VehicleParams, force: float, torque: float) -> tuple[float, float]:
    """[τR, τL] = B⁻¹ [F, T] = (r/2)(F ± T/b) (N·m)."""
    return 0.5 * p.r * (force + torque / p.b), 0.5 * p.r * (force - torque / p.b)


def wheel_velocity_through_wire(p: VehicleParams, v: float, omega: float) -> tuple[float, float]:
    """Ω as a subscriber of ``/joint_states`` reads it: Ω → wheel rates → Ω.

    The in-process loop applies this so it sees the same floating-point values as the
    controller node (docs/lockstep.md).
    """
    return wheel_rates_to_velocity(p, *velocity_to_wheel_rates(p, v, omega))


def wheel_torques_through_wire(p: VehicleParams, tau_r: float, tau_l: float) -> tuple[float, float]:
    """(τR, τL) as the plant reads them from ``/wheel_torque``: B⁻¹ B τ (same rounding)."""
    return wrench_to_wheel_torques(p, *wheel_torques_to_wrench(p, tau_r, tau_l))
