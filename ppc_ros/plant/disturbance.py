"""Slip, skid and torque-disturbance profiles of the plant (SPEC §2; no ROS imports).

The plant applies the profile scaled by the body motion ν = (ν1, ν2) (docs/model.md, M5):

    scaling: motion (default)   η1 = g(ν1)·η1p,  μ = g(ν1)·μp,  η2 = s(ν)·η2p,
                                g = sign(ν1)·S(|ν1|/v_ref),  s = S(√(ν1² + b²ν2²)/v_ref),
                                S the smootherstep on [0, 1] (1 above): zero at rest, the
                                full profile at or above v_ref, skid signed with travel.
    scaling: constant           [η1, η2, μ] = profile(t): the paper's literal model.
    reference_speed             v_ref (m/s, > 0, default 0.45).

τd is never scaled. ``scaling`` and ``reference_speed`` are accepted by every profile.

Details: docs/model.md, "Code notes".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.plant import plant_kernels as _k

__all__ = [
    'Disturbance',
    'NoDisturbance',
    'PaperDisturbance',
    'PwlDisturbance',
    'ConstantDisturbance',
    'PROFILES',
    'SCALINGS',
    'disturbance_from_spec',
    'spec_to_parameters',
    'parameters_to_spec',
]

PARAM_PREFIX = 'disturbance'

#: Slip/skid scalings: name → the kernel's ``SCALING_*`` code.
SCALINGS: dict[str, int] = {'motion': _k.SCALING_MOTION, 'constant': _k.SCALING_CONSTANT}
#: Keys every profile accepts (the scaling of slip and skid with motion).
COMMON_KEYS = ('scaling', 'reference_speed')


def _number(cls_name: str, key: str, value: Any, low: float = -math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f'disturbance.{cls_name}.{key}: expected a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or value < low:
        rng = f'>= {low}' if low > -math.inf else 'finite'
        raise ConfigError(f'disturbance.{cls_name}.{key}: must be {rng}, got {value!r}')
    return value


def _vector(cls_name: str, key: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        raise ConfigError(f'disturbance.{cls_name}.{key}: expected a list of numbers, '
                          f'got {value!r}')
    return tuple(_number(cls_name, f'{key}[{i}]', v) for i, v in enumerate(value))


@dataclass(frozen=True)
class Disturbance:
    """Base of the profiles: holds the kernel's arrays; ``eval``/``rates`` call the kernel.

    Attributes:
        scaling: ``motion`` (default: slip and skid scale with the body motion, M5) or
            ``constant`` (the profile acts as is, at any speed: the paper's model).
        reference_speed: v_ref (m/s, > 0) at and above which the full profile acts.

    """

    profile: ClassVar[str] = ''
    kind: ClassVar[int] = _k.KIND_NONE
    scaling: str = field(default='motion', kw_only=True)
    reference_speed: float = field(default=0.45, kw_only=True)
    _coef: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _pwl_t: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _pwl_v: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.scaling, str) or self.scaling not in SCALINGS:
            raise ConfigError(
                f'disturbance.scaling: {self.scaling!r} is not one of {", ".join(SCALINGS)}'
            )
        v_ref = self.reference_speed
        if isinstance(v_ref, bool) or not isinstance(v_ref, (int, float, np.floating,
                                                             np.integer)):
            raise ConfigError(f'disturbance.reference_speed: expected a number of m/s, '
                              f'got {v_ref!r}')
        if not (math.isfinite(v_ref) and v_ref > 0.0):
            raise ConfigError(f'disturbance.reference_speed: must be finite and > 0 m/s, '
                              f'got {v_ref!r}')
        object.__setattr__(self, 'reference_speed', float(v_ref))
        coef, pwl_t, pwl_v = self._arrays()
        coef[_k.COEF_SCALING] = SCALINGS[self.scaling]
        coef[_k.COEF_VREF] = self.reference_speed
        for name, arr in (('_coef', coef), ('_pwl_t', pwl_t), ('_pwl_v', pwl_v)):
            arr = np.ascontiguousarray(arr, dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        return np.zeros(_k.COEF_SIZE), np.zeros(1), np.zeros((1, 3))

    def kernel_arrays(self) -> tuple[int, NDArray, NDArray, NDArray]:
        """``(kind, coef (8,), pwl_t (K,), pwl_v (K, 3))`` for the compiled kernels."""
        return self.kind, self._coef, self._pwl_t, self._pwl_v

    def eval(self, t: float) -> tuple[float, float, float, float, float]:
        """Unscaled profile (η1p, η2p, μp, τdR, τdL) at t (s): m/s, rad/s, m/s, N·m, N·m.

        This is what the plant applies under ``scaling: constant`` (or at speed ≥ v_ref);
        :meth:`applied` gives the scaled values at a body velocity.
        """
        return _k.disturbance_at(float(t), self.kind, self._coef, self._pwl_t, self._pwl_v)[:5]

    def rates(self, t: float) -> tuple[float, float, float]:
        """Profile rates (η̇1p, η̇2p, μ̇p) at t (s): m/s², rad/s², m/s².

        Right derivative at PWL knots; without the motion scaling's own rate.
        """
        return _k.disturbance_at(float(t), self.kind, self._coef, self._pwl_t, self._pwl_v)[5:]

    def applied(self, t: float, body_velocity: tuple[float, float],
                half_track: float) -> tuple[float, float, float]:
        """Applied (η1, η2, μ) (m/s, rad/s, m/s): the profile scaled as the plant does (M5).

        At time t (s), body velocity ν = (ν1, ν2) (m/s, rad/s) and half track b (m).
        """
        n1, n2 = (float(v) for v in body_velocity)
        return _k.applied_slip(float(t), n1, n2, float(half_track), self.kind, self._coef,
                               self._pwl_t, self._pwl_v)

    def spec(self) -> dict[str, Any]:
        """The spec dict that rebuilds this profile with :func:`disturbance_from_spec`."""
        out: dict[str, Any] = {'profile': self.profile}
        for f in fields(self):
            if f.init:
                value = getattr(self, f.name)
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


def _own_keys(cls: type[Disturbance]) -> list[str]:
    """The profile's own keys (without :data:`COMMON_KEYS`)."""
    return [f.name for f in fields(cls) if f.init and f.name not in COMMON_KEYS]


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    """No slip, no skid, no torque disturbance."""

    profile: ClassVar[str] = 'none'
    kind: ClassVar[int] = _k.KIND_NONE


@dataclass(frozen=True)
class PaperDisturbance(Disturbance):
    """Paper §IV: [η1, η2, μ] = a·[sin(w t), 1, 1], τd = c·[cos(q t), sin(q t)].

    Attributes:
        slip_amplitude: a (m/s for η1 and μ, rad/s for η2).
        slip_frequency: w (rad/s).
        torque_amplitude: c (N·m).
        torque_frequency: q (rad/s).

    """

    profile: ClassVar[str] = 'paper'
    kind: ClassVar[int] = _k.KIND_PAPER
    slip_amplitude: float = 0.03
    slip_frequency: float = 0.2
    torque_amplitude: float = 0.02
    torque_frequency: float = 0.4

    def __post_init__(self) -> None:
        for name in _own_keys(type(self)):
            object.__setattr__(self, name, _number('paper', name, getattr(self, name)))
        super().__post_init__()

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        coef = np.zeros(_k.COEF_SIZE)
        coef[:4] = (self.slip_amplitude, self.slip_frequency, self.torque_amplitude,
                    self.torque_frequency)
        return coef, np.zeros(1), np.zeros((1, 3))


@dataclass(frozen=True)
class PwlDisturbance(Disturbance):
    """Piecewise-linear (η1, η2, μ) between knots; τd = c·[cos(q t), sin(q t)].

    Attributes:
        times: knot times (s), strictly increasing, ≥ 0, at least two.
        eta1, eta2, mu: knot values (m/s, rad/s, m/s), one per knot.
        period: repeat period (s); 0 holds the last knot value after ``times[-1]``.
        torque_amplitude: c (N·m).
        torque_frequency: q (rad/s).

    """

    profile: ClassVar[str] = 'pwl'
    kind: ClassVar[int] = _k.KIND_PWL
    times: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0, 40.0)
    eta1: tuple[float, ...] = (0.0, 0.03, 0.0, -0.03, 0.0)
    eta2: tuple[float, ...] = (0.03, 0.0, -0.03, 0.0, 0.03)
    mu: tuple[float, ...] = (0.0, 0.03, 0.03, 0.0, 0.0)
    period: float = 40.0
    torque_amplitude: float = 0.02
    torque_frequency: float = 0.4

    def __post_init__(self) -> None:
        times = _vector('pwl', 'times', self.times)
        if len(times) < 2:
            raise ConfigError(f'disturbance.pwl.times: need at least 2 knots, got {len(times)}')
        if times[0] < 0.0:
            raise ConfigError(f'disturbance.pwl.times: must be >= 0 s, got {times[0]!r}')
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise ConfigError(
                    f'disturbance.pwl.times: must be strictly increasing, got '
                    f'{times[i - 1]!r} then {times[i]!r} at index {i}'
                )
        object.__setattr__(self, 'times', times)
        for key in ('eta1', 'eta2', 'mu'):
            values = _vector('pwl', key, getattr(self, key))
            if len(values) != len(times):
                raise ConfigError(
                    f'disturbance.pwl.{key}: expected {len(times)} values (one per knot in '
                    f'times), got {len(values)}'
                )
            object.__setattr__(self, key, values)
        period = _number('pwl', 'period', self.period, low=0.0)
        if period > 0.0 and times[-1] > period:
            raise ConfigError(
                f'disturbance.pwl.period: must be 0 or >= times[-1] = {times[-1]!r}, '
                f'got {period!r}'
            )
        object.__setattr__(self, 'period', period)
        for key in ('torque_amplitude', 'torque_frequency'):
            object.__setattr__(self, key, _number('pwl', key, getattr(self, key)))
        super().__post_init__()

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        coef = np.zeros(_k.COEF_SIZE)
        coef[2:5] = (self.torque_amplitude, self.torque_frequency, self.period)
        pwl_v = np.column_stack([self.eta1, self.eta2, self.mu])
        return coef, np.array(self.times), pwl_v


@dataclass(frozen=True)
class ConstantDisturbance(Disturbance):
    """Constant slip η = (eta1, eta2), skid mu and torque disturbance (tau_d_r, tau_d_l).

    Attributes:
        eta1: m/s.  eta2: rad/s.  mu: m/s.  tau_d_r, tau_d_l: N·m.

    """

    profile: ClassVar[str] = 'constant'
    kind: ClassVar[int] = _k.KIND_CONSTANT
    eta1: float = 0.0
    eta2: float = 0.0
    mu: float = 0.0
    tau_d_r: float = 0.0
    tau_d_l: float = 0.0

    def __post_init__(self) -> None:
        for name in _own_keys(type(self)):
            object.__setattr__(self, name, _number('constant', name, getattr(self, name)))
        super().__post_init__()

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        coef = np.zeros(_k.COEF_SIZE)
        coef[:5] = (self.eta1, self.eta2, self.mu, self.tau_d_r, self.tau_d_l)
        return coef, np.zeros(1), np.zeros((1, 3))


PROFILES: dict[str, type[Disturbance]] = {
    cls.profile: cls
    for cls in (PaperDisturbance, PwlDisturbance, ConstantDisturbance, NoDisturbance)
}


def _keys(cls: type[Disturbance]) -> list[str]:
    return [f.name for f in fields(cls) if f.init]


def disturbance_from_spec(spec: Mapping[str, Any] | None) -> Disturbance:
    """Build a profile from a spec dict (schema in the module docstring).

    ``None`` or a dict without ``profile`` gives the paper profile.

    Raises:
        ConfigError: unknown profile or key, or a bad value; the message names the key.

    """
    if spec is None:
        return PaperDisturbance()
    if not isinstance(spec, Mapping):
        raise ConfigError(f'disturbance: expected a mapping, got {spec!r}')
    profile = spec.get('profile', 'paper')
    if profile not in PROFILES:
        raise ConfigError(
            f'disturbance.profile: {profile!r} is not one of {", ".join(PROFILES)}'
        )
    cls = PROFILES[profile]
    allowed = _keys(cls)
    kwargs = {}
    for key, value in spec.items():
        if key == 'profile':
            continue
        if key not in allowed:
            raise ConfigError(
                f'disturbance.{key}: unknown key for profile {profile!r} '
                f'(allowed: {", ".join(allowed) or "none"})'
            )
        kwargs[key] = value
    return cls(**kwargs)


def spec_to_parameters(spec: Mapping[str, Any] | None) -> dict[str, Any]:
    """Spec dict → plant-node parameter overrides.

    Keys are ``disturbance.profile``, ``disturbance.scaling``,
    ``disturbance.reference_speed`` and ``disturbance.<profile>.<key>``; the spec is
    validated first (ConfigError naming the key); lists become float lists.
    """
    dist = disturbance_from_spec(spec)
    out: dict[str, Any] = {
        f'{PARAM_PREFIX}.profile': dist.profile,
        f'{PARAM_PREFIX}.scaling': dist.scaling,
        f'{PARAM_PREFIX}.reference_speed': float(dist.reference_speed),
    }
    for key, value in dist.spec().items():
        if key not in ('profile', *COMMON_KEYS):
            out[f'{PARAM_PREFIX}.{dist.profile}.{key}'] = (
                [float(v) for v in value] if isinstance(value, list) else float(value)
            )
    return out


def parameter_defaults() -> dict[str, Any]:
    """Every ``disturbance.*`` node parameter with its default (profile = paper)."""
    base = NoDisturbance()
    out: dict[str, Any] = {
        f'{PARAM_PREFIX}.profile': 'paper',
        f'{PARAM_PREFIX}.scaling': base.scaling,
        f'{PARAM_PREFIX}.reference_speed': base.reference_speed,
    }
    for profile, cls in PROFILES.items():
        default = cls()
        for key in _own_keys(cls):
            value = getattr(default, key)
            out[f'{PARAM_PREFIX}.{profile}.{key}'] = (
                [float(v) for v in value] if isinstance(value, tuple) else float(value)
            )
    return out


def parameters_to_spec(values: Mapping[str, Any]) -> dict[str, Any]:
    """Node parameter values (flat names) → the spec of the selected profile.

    Only ``disturbance.<profile>.*`` keys of the selected profile are used, plus
    ``disturbance.scaling`` and ``disturbance.reference_speed`` when present.
    """
    profile = values.get(f'{PARAM_PREFIX}.profile', 'paper')
    spec: dict[str, Any] = {'profile': profile}
    for key in COMMON_KEYS:
        if f'{PARAM_PREFIX}.{key}' in values:
            spec[key] = values[f'{PARAM_PREFIX}.{key}']
    prefix = f'{PARAM_PREFIX}.{profile}.'
    for name, value in values.items():
        if name.startswith(prefix):
            spec[name[len(prefix):]] = list(value) if isinstance(value, (list, tuple)) else value
    return spec
