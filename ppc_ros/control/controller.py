"""The tracking controller: EPKC → dynamic controller with ESO → saturated wheel torques.

One call of :meth:`TrackingController.step` per control period Ts (SPEC §4, paper Fig. 2).
The whole step runs in one compiled kernel (:func:`kernels.controller_step`) over a
preallocated workspace; this class owns the settings and the workspace. With
``output = 'cmd_vel'`` the step is the EPKC alone (:func:`kernels.velocity_command_step`):
the command û_c for a base with its own velocity loop, zero torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control import kernels
from ppc_ros.control.dynamic import nominal_inertia
from ppc_ros.control.eso import eso_gains
from ppc_ros.control.settings import ControllerSettings
from ppc_ros.errors import InputError
from ppc_ros.model import VehicleParams

__all__ = ['ControlOutput', 'TrackingController']

_F64 = np.float64
# shapes of step's inputs: pose, Ω, reference pose, Ω_r, reference acceleration
_SHAPES = ((3,), (2,), (3,), (2,), (2,))


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """Result of one control period: views of one fresh copy of the kernel's output.

    Attributes:
        values: (OUT_SIZE,) copy of ``kernels.controller_step``'s output, safe to keep; the
            properties are views of it made at each access.

    """

    values: NDArray[np.float64]

    @property
    def torque(self) -> NDArray[np.float64]:
        """Saturated wheel torques (τR, τL) (N·m) to apply over the next period."""
        return self.values[0:2]

    @property
    def cmd_velocity(self) -> NDArray[np.float64]:
        """EPKC command û_c = (v_c, ω_c) (m/s, rad/s)."""
        return self.values[2:4]

    @property
    def disturbance_estimate(self) -> NDArray[np.float64]:
        """M0·ẑ, the ESO's lumped disturbance as a body wrench (N, N·m).

        Comparable with ``PlantState.lumped_disturbance``.
        """
        return self.values[4:6]

    @property
    def velocity_error(self) -> NDArray[np.float64]:
        """δ = Ω − û_c (m/s, rad/s)."""
        return self.values[6:8]

    @property
    def saturated(self) -> bool:
        """True when at least one wheel torque was clipped at ±tau_max."""
        return bool(self.values[8])

    @property
    def cmd_accel(self) -> NDArray[np.float64]:
        """dû_c/dt, the feed-forward (m/s², rad/s²)."""
        return self.values[9:11]

    @property
    def pose_error(self) -> NDArray[np.float64]:
        """Body-frame pose error e = R(θ)(Xr − X) of eq. 18 (m, m, rad)."""
        return self.values[11:14]

    @property
    def skid_estimate(self) -> float:
        """μ̂, the lateral skid velocity estimated from the pose (m/s)."""
        return float(self.values[14])

    @property
    def skid_offset(self) -> NDArray[np.float64]:
        """(e1*, e3*), the equilibrium the EPKC regulates e to against the skid (m, rad).

        e2* = 0.
        """
        return self.values[15:17]


class TrackingController:
    """EPKC + dynamic controller + ESO (paper §III-C, III-D), or the EPKC alone (``cmd_vel``).

    Args:
        settings: gains and limits (defaults: :class:`ControllerSettings`).
        nominal: the controller's *nominal* vehicle model (M0, B0); it may differ from the
            plant's true parameters on purpose.

    """

    def __init__(
        self, settings: ControllerSettings | None = None, nominal: VehicleParams | None = None
    ) -> None:
        self.settings = settings if settings is not None else ControllerSettings()
        self.nominal = nominal if nominal is not None else VehicleParams()
        s = self.settings
        m0, i0 = nominal_inertia(self.nominal, s.nominal_mass_scale, s.nominal_inertia_scale)
        l1, l2 = eso_gains(s.eso_bandwidth, s.control_period)
        a_mu = -math.expm1(-s.skid_observer_bandwidth * s.control_period)
        a_ff = (-math.expm1(-s.control_period / s.feedforward_time_constant)
                if s.feedforward_time_constant > 0.0 else 1.0)
        l1c, l2c = eso_gains(s.command_observer_bandwidth or s.eso_bandwidth, s.control_period)
        self._params, self._state, self._out = kernels.new_workspace()
        self._params[:] = (
            s.k_x, s.k_y, s.k_theta, s.k_theta_rest, s.k_v, s.k_omega, float(s.use_eso),
            s.control_period, s.tau_max, m0, i0, self.nominal.b, self.nominal.r, l1, l2,
            a_mu, s.skid_lever_gain, s.skid_crab_speed, s.skid_lever_leak, s.skid_lever_cross_gain,
            a_ff, l1c, l2c,
        )
        self._kernel = (kernels.velocity_command_step if s.output == 'cmd_vel'
                        else kernels.controller_step)
        self.reset()

    @property
    def nominal_inertia(self) -> tuple[float, float]:
        """Diagonal of M0 (kg, kg·m²) used by the law and the ESO."""
        return float(self._params[9]), float(self._params[10])

    def reset(self) -> None:
        """Drop the observer state; the next step re-initialises Ω̂ = Ω, ẑ = 0."""
        self._state[:] = 0.0

    def step(
        self,
        pose: ArrayLike,
        wheel_velocity: ArrayLike,
        ref_pose: ArrayLike,
        ref_velocity: ArrayLike,
        ref_accel: ArrayLike,
    ) -> ControlOutput:
        """One control period.

        Args:
            pose: measured pose X = (x, y, θ) in ``odom`` (m, m, rad).
            wheel_velocity: encoder-derived Ω = (v, ω) (m/s, rad/s); with ``cmd_vel`` it
                enters only dû_c/dt and δ (reported), not the command.
            ref_pose: reference pose Xr at this instant.
            ref_velocity: reference Ω_r = (v_r, ω_r).
            ref_accel: reference acceleration (a_v, a_ω) (m/s², rad/s²).

        Raises:
            InputError: wrong shape or a NaN/inf entry (the state is left unchanged).

        """
        x = np.asarray(pose, dtype=_F64)
        omega = np.asarray(wheel_velocity, dtype=_F64)
        xr = np.asarray(ref_pose, dtype=_F64)
        omega_r = np.asarray(ref_velocity, dtype=_F64)
        acc_r = np.asarray(ref_accel, dtype=_F64)
        if (x.shape, omega.shape, xr.shape, omega_r.shape, acc_r.shape) != _SHAPES:
            for name, a, n in (('pose', x, 3), ('wheel_velocity', omega, 2),
                               ('ref_pose', xr, 3), ('ref_velocity', omega_r, 2),
                               ('ref_accel', acc_r, 2)):
                if a.shape != (n,):
                    raise InputError(f'TrackingController.step: {name} must have shape ({n},), '
                                     f'got {a.shape}')
        status = self._kernel(x, omega, xr, omega_r, acc_r, self._params, self._state, self._out)
        if status != kernels.STATUS_OK:
            raise InputError('TrackingController.step: non-finite input '
                             f'pose={pose!r} wheel_velocity={wheel_velocity!r} '
                             f'ref_pose={ref_pose!r} ref_velocity={ref_velocity!r} '
                             f'ref_accel={ref_accel!r}')
        return ControlOutput(self._out.copy())
