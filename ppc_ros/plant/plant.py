"""The skid-slip plant of SPEC §2/§9: kinematics, dynamics, saturation, RK4 (no ROS imports).

State (docs/model.md): pose X = [x, y, θ] in ``odom`` and the body velocity ν = Ω − η.
Equations (body-frame form of paper eqs. 1–2, derived in docs/model.md)::

    Ẋ = S(θ) ν + ρ(θ, μ)
    M ν̇ + H1(θ̇) ν + h_skid = B (sat(τ) − τd),      h_skid = [−m_s μ θ̇,  m d μ̇]ᵀ
    Ω = ν + η                                          (what the wheel encoders report)
    η1 = g(ν1) η1p(t),  μ = g(ν1) μp(t),  η2 = s(ν) η2p(t)   (motion scaling, M5)

g and s are 1 under ``scaling: constant`` (the paper's model); μ̇ = g'(ν1) ν̇1 μp + g μ̇p.

Details: docs/model.md, "Code notes".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.model import VehicleParams
from ppc_ros.plant import plant_kernels as _k
from ppc_ros.plant.disturbance import Disturbance, NoDisturbance, PaperDisturbance

__all__ = ['Plant', 'PlantState', 'NO_DISTURBANCE', 'SteppedPlant']

#: Turns slip, skid and τd off: ``Plant(disturbance=NO_DISTURBANCE)``.
NO_DISTURBANCE = NoDisturbance()


@dataclass(frozen=True, slots=True)
class PlantState:
    """The plant's output at one instant: read-only views of one (OUT_SIZE,) buffer.

    Attributes:
        values: the read-only buffer, in ``plant_kernels.OUT_*`` order. The properties are
            views of it made at each access, so a step builds one object, not nine.

    """

    values: NDArray[np.float64]

    @property
    def t(self) -> float:
        """Sim time (s)."""
        return float(self.values[_k.OUT_T])

    @property
    def pose(self) -> NDArray[np.float64]:
        """(3,) x, y (m), θ (rad, wrapped to [−π, π)) in ``odom``."""
        return self.values[_k.OUT_POSE:_k.OUT_POSE + 3]

    @property
    def wheel_velocity(self) -> NDArray[np.float64]:
        """(2,) Ω = (v, ω) (m/s, rad/s) as the wheel encoders report it."""
        return self.values[_k.OUT_OMEGA:_k.OUT_OMEGA + 2]

    @property
    def body_twist(self) -> NDArray[np.float64]:
        """(3,) true body motion (v − η1, μ, ω − η2) (m/s, m/s, rad/s) in base_link."""
        return self.values[_k.OUT_TWIST:_k.OUT_TWIST + 3]

    @property
    def applied_torque(self) -> NDArray[np.float64]:
        """(2,) saturated (τR, τL) (N·m) of the step that ended at ``t``."""
        return self.values[_k.OUT_TAU:_k.OUT_TAU + 2]

    @property
    def disturbance_torque(self) -> NDArray[np.float64]:
        """(2,) τd = (τdR, τdL) (N·m) at ``t``."""
        return self.values[_k.OUT_TAU_D:_k.OUT_TAU_D + 2]

    @property
    def lumped_disturbance(self) -> NDArray[np.float64]:
        """(2,) M·Ω̇ − B·sat(τ) (N, N·m) at ``t``, the plant's true M."""
        return self.values[_k.OUT_LUMPED:_k.OUT_LUMPED + 2]

    @property
    def slip(self) -> NDArray[np.float64]:
        """(3,) applied (η1, η2, μ) (m/s, rad/s, m/s) at ``t``, scaled per ``scaling``."""
        return self.values[_k.OUT_SLIP:_k.OUT_SLIP + 3]

    @property
    def saturated(self) -> bool:
        """A commanded wheel torque of the step exceeded ``tau_max``."""
        return bool(self.values[_k.OUT_SATURATED] != 0.0)


def _state_from_buffer(buf: NDArray[np.float64]) -> PlantState:
    buf.setflags(write=False)
    return PlantState(buf)


def _finite_pair(name: str, value: Sequence[float] | NDArray) -> tuple[float, float]:
    if isinstance(value, np.ndarray):
        if value.shape != (2,):
            raise InputError(f'{name}: expected shape (2,), got {value.shape}')
    elif isinstance(value, (str, bytes)) or not hasattr(value, '__len__') or len(value) != 2:
        raise InputError(f'{name}: expected 2 numbers, got {value!r}')
    try:
        a, b = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        raise InputError(f'{name}: expected 2 numbers, got {value!r}') from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InputError(f'{name}: must be finite, got ({a!r}, {b!r})')
    return a, b


class SteppedPlant:
    """What both plants share: the state buffer, reset's input checks and the step clock.

    A subclass sets ``disturbance``, calls :meth:`_setup` once with its step kernel, and
    builds reset and step on :meth:`_reset_values`, :meth:`_step_end` and :meth:`_advance`.
    """

    _x: NDArray[np.float64]
    _state: PlantState
    max_substep: float

    def _setup(self, name: str, max_substep: float, model: NDArray[np.float64], kernel) -> None:
        """Check ``max_substep``, keep the step kernel and its arrays, zero state and clock.

        ``max_substep`` (s) must be in (0, 1]; ``model`` is the kernel's parameter array.

        Raises:
            ConfigError: ``max_substep`` is out of range (named ``<name>.max_substep``).

        """
        if (isinstance(max_substep, bool) or not isinstance(max_substep, (int, float))
                or not (0.0 < max_substep <= 1.0)):
            raise ConfigError(f'{name}.max_substep: must be in (0, 1] s, got {max_substep!r}')
        self.max_substep = float(max_substep)
        self._model = model
        self._kernel = kernel
        self._kind, self._coef, self._pwl_t, self._pwl_v = self.disturbance.kernel_arrays()
        self._x = np.zeros(_k.STATE_SIZE)
        self._last_dt = -1.0
        self._n_sub = 1
        self._seg_t0 = 0.0
        self._seg_n = 0

    @property
    def state(self) -> PlantState:
        """The latest output (after the last ``reset`` or ``step``)."""
        return self._state

    @property
    def t(self) -> float:
        """Sim time (s)."""
        return float(self._x[0])

    def state_vector(self) -> NDArray[np.float64]:
        """Copy of the integrated state ``[t, x, y, θ (unwrapped), v or ν1, ω or ν2]``."""
        return self._x.copy()

    def _reset_values(self, pose, velocity, t) -> tuple[float, ...]:
        """(t0, x, y, θ, v, ω) of a reset, checked; restarts the step clock.

        Raises:
            InputError: a value is not finite or has the wrong length.

        """
        if isinstance(pose, np.ndarray) and pose.shape != (3,):
            raise InputError(f'reset pose: expected shape (3,), got {pose.shape}')
        if len(pose) != 3:
            raise InputError(f'reset pose: expected 3 numbers (x, y, θ), got {pose!r}')
        x, y = _finite_pair('reset pose', (pose[0], pose[1]))
        th, _ = _finite_pair('reset pose', (pose[2], 0.0))
        v, w = _finite_pair('reset velocity', velocity)
        t0, _ = _finite_pair('reset t', (t, 0.0))
        self._last_dt = -1.0
        return t0, x, y, th, v, w

    def _advance(self, u1: float, u2: float, t_end: float, n_sub: int) -> PlantState:
        """Run the step kernel on inputs (u1, u2) to ``t_end`` in ``n_sub`` RK4 sub-steps."""
        out = np.empty(_k.OUT_SIZE)
        self._kernel(self._x, u1, u2, t_end, n_sub, self._model, self._kind, self._coef,
                     self._pwl_t, self._pwl_v, out)
        self._state = _state_from_buffer(out)
        return self._state

    def _step_end(self, dt: float) -> float:
        """End time of the next step of ``dt`` s; sets the RK4 sub-step count.

        Time is t0 + n·dt over a run of equal steps, so k steps of 0.01 s end at k·0.01
        (rounded once), not at a sum of k rounded increments.

        Raises:
            InputError: ``dt`` is not a positive finite number (the state is unchanged).

        """
        if dt != self._last_dt:
            if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (
                0.0 < dt < math.inf
            ):
                raise InputError(f'step dt: must be a positive finite number of s, got {dt!r}')
            self._n_sub = max(1, math.ceil(dt / self.max_substep - 1e-9))
            self._last_dt = dt
            self._seg_t0 = float(self._x[0])
            self._seg_n = 0
        self._seg_n += 1
        return self._seg_t0 + self._seg_n * dt


class Plant(SteppedPlant):
    """Skid-slip UGV plant (SPEC §9).

    Args:
        params: the true vehicle parameters (the controller may use other nominal ones).
        disturbance: slip/skid/τd profile; ``None`` = the paper's profile with the default
            motion scaling, :data:`NO_DISTURBANCE` = none.
        max_substep: longest RK4 sub-step (s); a step of ``dt`` uses
            ``ceil(dt / max_substep)`` equal sub-steps (default 4 per 0.01 s).

    The integrated state lives in one preallocated array; a step allocates only the
    19-float buffer that the returned PlantState's read-only arrays view (step time:
    ``bench/plant_bench.py``).
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        disturbance: Disturbance | None = None,
        max_substep: float = 0.0025,
    ) -> None:
        self.params = VehicleParams() if params is None else params
        if not isinstance(self.params, VehicleParams):
            raise ConfigError(f'Plant.params: expected VehicleParams, got {params!r}')
        self.disturbance = PaperDisturbance() if disturbance is None else disturbance
        if not isinstance(self.disturbance, Disturbance):
            raise ConfigError(f'Plant.disturbance: expected a Disturbance, got {disturbance!r}')
        p = self.params
        phys = np.array([p.effective_mass, p.effective_inertia, p.translating_mass,
                         p.first_moment, p.b, p.r, p.tau_max])
        self._setup('Plant', max_substep, phys, _k.plant_step)
        self._state = self.reset()

    def reset(
        self,
        pose: Sequence[float] = (0.0, 0.0, 0.0),
        velocity: Sequence[float] = (0.0, 0.0),
        t: float = 0.0,
    ) -> PlantState:
        """Set pose (x, y, θ), wheel-derived velocity Ω = (v, ω) and time t; return the state.

        The body velocity starts at the ν with ν + η(t, ν) = Ω (ν = Ω − η(t) under constant
        scaling), so ``state.wheel_velocity`` equals ``velocity`` (to rounding).

        Raises:
            InputError: a value is not finite or has the wrong length.

        """
        t0, x, y, th, v, w = self._reset_values(pose, velocity, t)
        n1, n2 = _k.body_velocity(t0, v, w, self.params.b, self._kind, self._coef,
                                  self._pwl_t, self._pwl_v)
        self._x[:] = (t0, x, y, th, n1, n2)
        return self._advance(0.0, 0.0, t0, 0)

    def step(self, tau: Sequence[float] | NDArray, dt: float) -> PlantState:
        """Apply wheel torques ``tau`` = (τR, τL) (N·m, saturated inside) for ``dt`` s.

        Raises:
            InputError: ``tau`` is not 2 finite numbers or ``dt`` is not a positive finite
                number; the plant state is left unchanged.

        """
        tau_r, tau_l = _finite_pair('torque command', tau)
        return self._advance(tau_r, tau_l, self._step_end(dt), self._n_sub)
