"""The velocity-base plant: a unicycle with slip that tracks (v, ω) commands (no ROS imports).

For robots whose base takes ``geometry_msgs/Twist`` and runs its own wheel-velocity loop
(docs/model.md, "Velocity base"). State [x, y, θ, v, ω] with Ω = (v, ω) the wheel-derived
velocity the base regulates::

    u = clip(u_c, ±(v_max, ω_max))                    (speed limits, command held per step)
    Ω̇ = a_max ∘ tanh(k (u − Ω) / a_max)               (rate k, |Ω̇| < (a_v, a_ω))
    ν + η(t, ν) = Ω,   μ = g(ν1) μp(t)                 (the skid-slip plant's M3, M5)
    Ẋ = S(θ) ν + ρ(θ, μ)                               (M1)

integrated with classical RK4 over ``ceil(dt / max_substep)`` sub-steps by
:func:`ppc_ros.plant.velocity_plant_kernels.velocity_plant_step`. The output is the skid-slip
plant's :class:`~ppc_ros.plant.plant.PlantState` (applied torque and lumped disturbance NaN: a
velocity base has none).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.model import VehicleParams
from ppc_ros.plant import velocity_plant_kernels as _k
from ppc_ros.plant.disturbance import Disturbance, PaperDisturbance
from ppc_ros.plant.plant import PlantState, SteppedPlant, _finite_pair
from ppc_ros.settings import build, check, setting

__all__ = ['VelocityBaseSettings', 'VelocityPlant', 'torque_limited_accelerations']


def torque_limited_accelerations(params: VehicleParams) -> tuple[float, float]:
    """(a_v, a_ω) the wheel-torque limit allows alone (m/s², rad/s²).

    a_v = 2 τ_max / (r m_e) (both wheels forward), a_ω = 2 b τ_max / (r I_e) (opposed):
    1.30 m/s² and 1.57 rad/s² for the paper's vehicle.
    """
    return (2.0 * params.tau_max / (params.r * params.effective_mass),
            2.0 * params.b * params.tau_max / (params.r * params.effective_inertia))


_A_V, _A_OMEGA = torque_limited_accelerations(VehicleParams())


@dataclass(frozen=True)
class VelocityBaseSettings:
    """Limits and loop of a velocity-controlled base (the plant node's ``velocity_base.*``).

    Each field is declared once below. The defaults: the paper vehicle's torque-limited
    accelerations, speed limits above the planner's (headroom for the controller's feedback,
    docs/model.md) and the torque controller's velocity-loop gain (time constant 0.1 s).
    """

    accel_v_max: float = setting(_A_V, '|dv/dt| limit (default: the torque-limited 2 tau_max '
                                 '/ (r m_e))', unit='m/s^2', low=0.0, high=1e6, low_open=True,
                                 runtime=False)
    accel_omega_max: float = setting(_A_OMEGA, '|domega/dt| limit (default: the torque-limited '
                                     '2 b tau_max / (r I_e))', unit='rad/s^2', low=0.0,
                                     high=1e6, low_open=True, runtime=False)
    v_max: float = setting(1.0, '|v| command limit', unit='m/s', low=0.0, high=1e6,
                           low_open=True, runtime=False)
    omega_max: float = setting(0.5 * math.pi, '|omega| command limit', unit='rad/s', low=0.0,
                               high=1e6, low_open=True, runtime=False)
    bandwidth: float = setting(10.0, 'rate of the velocity loop for small errors', unit='1/s',
                               low=0.0, high=1e6, low_open=True, runtime=False)

    def __post_init__(self) -> None:
        check(self)

    def to_dict(self) -> dict[str, float]:
        """Plain dict of every field."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> VelocityBaseSettings:
        """Build from a mapping; unknown keys raise :class:`ConfigError` naming them."""
        return build(cls, d or {})


class VelocityPlant(SteppedPlant):
    """Unicycle-with-slip plant of a velocity-controlled base (module docstring).

    Args:
        settings: limits and loop bandwidth (defaults: :class:`VelocityBaseSettings`).
        disturbance: slip/skid profile (τd is not used); ``None`` = the paper's profile
            with the default motion scaling, as :class:`~ppc_ros.plant.plant.Plant`.
        params: vehicle geometry; only the half track b enters (M5's yaw scale).
        max_substep: longest RK4 sub-step (s); default 4 per 0.01 s.

    """

    def __init__(
        self,
        settings: VelocityBaseSettings | None = None,
        disturbance: Disturbance | None = None,
        params: VehicleParams | None = None,
        max_substep: float = 0.0025,
    ) -> None:
        self.settings = VelocityBaseSettings() if settings is None else settings
        if not isinstance(self.settings, VelocityBaseSettings):
            raise ConfigError(f'VelocityPlant.settings: expected VelocityBaseSettings, got '
                              f'{settings!r}')
        self.params = VehicleParams() if params is None else params
        self.disturbance = PaperDisturbance() if disturbance is None else disturbance
        if not isinstance(self.disturbance, Disturbance):
            raise ConfigError(f'VelocityPlant.disturbance: expected a Disturbance, got '
                              f'{disturbance!r}')
        s = self.settings
        limits = np.array([s.accel_v_max, s.accel_omega_max, s.v_max, s.omega_max,
                           s.bandwidth, self.params.b])
        self._setup('VelocityPlant', max_substep, limits, _k.velocity_plant_step)
        self._state = self.reset()

    def reset(
        self,
        pose: Sequence[float] = (0.0, 0.0, 0.0),
        velocity: Sequence[float] = (0.0, 0.0),
        t: float = 0.0,
    ) -> PlantState:
        """Set pose (x, y, θ), wheel-derived velocity Ω = (v, ω) and time t; return the state.

        Raises:
            InputError: a value is not finite or has the wrong length.

        """
        t0, x, y, th, v, w = self._reset_values(pose, velocity, t)
        self._x[:] = (t0, x, y, th, v, w)
        return self._advance(0.0, 0.0, t0, 0)

    def step(self, command: Sequence[float] | NDArray, dt: float) -> PlantState:
        """Track the command (v, ω) (m/s, rad/s; clipped to the speed limits) for ``dt`` s.

        Raises:
            InputError: ``command`` is not 2 finite numbers or ``dt`` is not a positive
                finite number; the plant state is left unchanged.

        """
        cmd_v, cmd_w = _finite_pair('velocity command', command)
        return self._advance(cmd_v, cmd_w, self._step_end(dt), self._n_sub)
