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

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.plant import plant_kernels as _k
from ppc_ros.settings import check, setting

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
    'parameter_groups',
]

PARAM_PREFIX = 'disturbance'

#: Slip/skid scalings: name → the kernel's ``SCALING_*`` code.
SCALINGS: dict[str, int] = {'motion': _k.SCALING_MOTION, 'constant': _k.SCALING_CONSTANT}
#: Keys every profile accepts (the scaling of slip and skid with motion).
COMMON_KEYS = ('scaling', 'reference_speed')


@dataclass(frozen=True)
class Disturbance:
    """Base of the profiles: holds the kernel's arrays; ``eval``/``rates`` call the kernel.

    Every setting is declared once (the plant node's ``disturbance.*`` parameters are
    generated from the declarations); errors name ``disturbance.<key>`` or
    ``disturbance.<profile>.<key>``, the names of the scenario spec and the parameters.
    """

    profile: ClassVar[str] = ''
    kind: ClassVar[int] = _k.KIND_NONE
    scaling: str = setting('motion', 'slip/skid scaling: motion = zero at rest, full at '
                           "reference_speed; constant = the paper's model",
                           choices=tuple(SCALINGS), runtime=False, kw_only=True)
    reference_speed: float = setting(0.45, 'motion scaling: body speed at and above which the '
                                     'full slip/skid profile acts', unit='m/s', low=0.0,
                                     high=100.0, low_open=True, runtime=False, kw_only=True)
    _coef: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _pwl_t: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _pwl_v: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check(self, self.label)
        self._check_profile()
        coef, pwl_t, pwl_v = self._arrays()
        coef[_k.COEF_SCALING] = SCALINGS[self.scaling]
        coef[_k.COEF_VREF] = self.reference_speed
        for name, arr in (('_coef', coef), ('_pwl_t', pwl_t), ('_pwl_v', pwl_v)):
            arr = np.ascontiguousarray(arr, dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def label(cls, key: str) -> str:
        """The public name of a key: ``disturbance.<key>`` or ``disturbance.<profile>.<key>``."""
        return f'{PARAM_PREFIX}.{key}' if key in COMMON_KEYS else \
            f'{PARAM_PREFIX}.{cls.profile}.{key}'

    def _check_profile(self) -> None:
        """Rules between the fields of a profile (none here)."""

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
    """Paper §IV: [η1, η2, μ] = a·[sin(w t), 1, 1], τd = c·[cos(q t), sin(q t)]."""

    profile: ClassVar[str] = 'paper'
    kind: ClassVar[int] = _k.KIND_PAPER
    slip_amplitude: float = setting(0.03, 'a in [eta1, eta2, mu] = a*[sin(w t), 1, 1] (rad/s for '
                                    'eta2)', unit='m/s', low=-10.0, high=10.0, runtime=False)
    slip_frequency: float = setting(0.2, 'w in eta1 = a*sin(w t)', unit='rad/s', low=-1e3,
                                    high=1e3, runtime=False)
    torque_amplitude: float = setting(0.02, 'c in tau_d = c*[cos(q t), sin(q t)]', unit='N*m',
                                      low=-1e3, high=1e3, runtime=False)
    torque_frequency: float = setting(0.4, 'q in tau_d = c*[cos(q t), sin(q t)]', unit='rad/s',
                                      low=-1e3, high=1e3, runtime=False)

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        coef = np.zeros(_k.COEF_SIZE)
        coef[:4] = (self.slip_amplitude, self.slip_frequency, self.torque_amplitude,
                    self.torque_frequency)
        return coef, np.zeros(1), np.zeros((1, 3))


@dataclass(frozen=True)
class PwlDisturbance(Disturbance):
    """Piecewise-linear (η1, η2, μ) between knots; τd = c·[cos(q t), sin(q t)].

    The table repeats with ``period``; 0 holds the last knot value after ``times[-1]``.
    """

    profile: ClassVar[str] = 'pwl'
    kind: ClassVar[int] = _k.KIND_PWL
    times: tuple[float, ...] = setting((0.0, 10.0, 20.0, 30.0, 40.0), 'knot times, strictly '
                                       'increasing, at least two', unit='s', low=0.0, length=0,
                                       runtime=False)
    eta1: tuple[float, ...] = setting((0.0, 0.03, 0.0, -0.03, 0.0), 'longitudinal slip '
                                      'velocity eta1, one value per knot', unit='m/s',
                                      low=-10.0, high=10.0, length=0, runtime=False)
    eta2: tuple[float, ...] = setting((0.03, 0.0, -0.03, 0.0, 0.03), 'yaw-rate slip eta2, one '
                                      'value per knot', unit='rad/s', low=-10.0, high=10.0,
                                      length=0, runtime=False)
    mu: tuple[float, ...] = setting((0.0, 0.03, 0.03, 0.0, 0.0), 'lateral skid velocity mu, '
                                    'one value per knot', unit='m/s', low=-10.0, high=10.0,
                                    length=0, runtime=False)
    period: float = setting(40.0, 'repeat the knot table with this period (0 or >= the last '
                            'knot); 0 = hold the last value', unit='s', low=0.0, high=1e7,
                            runtime=False)
    torque_amplitude: float = setting(0.02, 'c in tau_d = c*[cos(q t), sin(q t)]', unit='N*m',
                                      low=-1e3, high=1e3, runtime=False)
    torque_frequency: float = setting(0.4, 'q in tau_d = c*[cos(q t), sin(q t)]', unit='rad/s',
                                      low=-1e3, high=1e3, runtime=False)

    def _check_profile(self) -> None:
        times = self.times
        if len(times) < 2:
            raise ConfigError(f'disturbance.pwl.times: need at least 2 knots, got {len(times)}')
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise ConfigError(
                    f'disturbance.pwl.times: must be strictly increasing, got '
                    f'{times[i - 1]!r} then {times[i]!r} at index {i}'
                )
        for key in ('eta1', 'eta2', 'mu'):
            values = getattr(self, key)
            if len(values) != len(times):
                raise ConfigError(
                    f'disturbance.pwl.{key}: expected {len(times)} values (one per knot in '
                    f'times), got {len(values)}'
                )
        if self.period > 0.0 and times[-1] > self.period:
            raise ConfigError(
                f'disturbance.pwl.period: must be 0 or >= times[-1] = {times[-1]!r}, '
                f'got {self.period!r}'
            )

    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        coef = np.zeros(_k.COEF_SIZE)
        coef[2:5] = (self.torque_amplitude, self.torque_frequency, self.period)
        pwl_v = np.column_stack([self.eta1, self.eta2, self.mu])
        return coef, np.array(self.times), pwl_v


@dataclass(frozen=True)
class ConstantDisturbance(Disturbance):
    """Constant slip η = (eta1, eta2), skid mu and torque disturbance (tau_d_r, tau_d_l)."""

    profile: ClassVar[str] = 'constant'
    kind: ClassVar[int] = _k.KIND_CONSTANT
    eta1: float = setting(0.0, 'longitudinal slip velocity eta1', unit='m/s', low=-10.0,
                          high=10.0, runtime=False)
    eta2: float = setting(0.0, 'yaw-rate slip eta2', unit='rad/s', low=-10.0, high=10.0,
                          runtime=False)
    mu: float = setting(0.0, 'lateral skid velocity mu', unit='m/s', low=-10.0, high=10.0,
                        runtime=False)
    tau_d_r: float = setting(0.0, 'right-wheel torque disturbance', unit='N*m', low=-1e3,
                             high=1e3, runtime=False)
    tau_d_l: float = setting(0.0, 'left-wheel torque disturbance', unit='N*m', low=-1e3,
                             high=1e3, runtime=False)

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


def parameter_groups() -> list[tuple[type[Disturbance], str, tuple[str, ...]]]:
    """(class, parameter prefix, keys) of every ``disturbance.*`` parameter but ``profile``."""
    return [(Disturbance, f'{PARAM_PREFIX}.', COMMON_KEYS),
            *((cls, f'{PARAM_PREFIX}.{profile}.', tuple(_own_keys(cls)))
              for profile, cls in PROFILES.items() if _own_keys(cls))]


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
