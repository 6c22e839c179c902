"""Settings of the tracking controller (EPKC + dynamic controller + ESO), frozen and validated.

Field names are the ``controller`` node's parameter names in ``config/controller.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import node_parameters

# (low, high, low_inclusive) per numeric field; high is inclusive.
PARAMETER_RANGES: dict[str, tuple[float, float, bool]] = {
    'k_x': (0.0, 100.0, False),
    'k_y': (0.0, 1000.0, True),
    'k_theta': (0.0, 100.0, True),
    'k_theta_rest': (0.0, 100.0, True),
    'k_v': (0.0, 100.0, False),
    'k_omega': (0.0, 100.0, False),
    'eso_bandwidth': (0.0, 1000.0, False),
    'control_period': (1e-4, 1.0, True),
    'tau_max': (0.0, 1000.0, False),
    'nominal_mass_scale': (0.1, 10.0, True),
    'nominal_inertia_scale': (0.1, 10.0, True),
    'skid_observer_bandwidth': (0.0, 1000.0, True),
    'skid_lever_gain': (0.0, 1000.0, True),
    'skid_crab_speed': (0.0, 10.0, False),
    'skid_lever_leak': (0.0, 100.0, True),
    'skid_lever_cross_gain': (0.0, 100.0, True),
    'feedforward_time_constant': (0.0, 10.0, True),
    'command_observer_bandwidth': (0.0, 1000.0, True),
}

# ω_o·Ts above this puts both observer poles below exp(−2) ≈ 0.14 per step: the observer
# then reacts within one or two samples and amplifies sampling effects more than it helps.
MAX_ESO_BANDWIDTH_TIMES_PERIOD = 2.0
# K·Ts ≥ 1 would overshoot a velocity error within one ZOH period (deadbeat or worse).
MAX_VELOCITY_GAIN_TIMES_PERIOD = 1.0

#: What the controller commands: ``torque`` (EPKC → torque law with ESO → wheel torques) or
#: ``cmd_vel`` (the EPKC's û_c = (v_c, ω_c) for a base that runs its own velocity loop).
OUTPUTS = ('torque', 'cmd_vel')


@dataclass(frozen=True)
class ControllerSettings:
    """Gains and limits of :class:`~ppc_ros.control.TrackingController` (docs/controller.md).

    Attributes:
        k_x: EPKC along-track gain k̂x (1/s), eq. 21.
        k_y: EPKC cross-track gain k̂y (rad/m²; multiplies v_r e2), eq. 21.
        k_theta: EPKC heading gain k̂θ (rad/m; multiplies |v_r| sin e3), eq. 21.
        k_theta_rest: heading gain kθ0 (1/s) still active at v_r = 0 (not in the paper).
        k_v: velocity-loop gain K for v (1/s), eq. 33.
        k_omega: velocity-loop gain K for ω (1/s), eq. 33.
        eso_bandwidth: observer bandwidth ω_o (rad/s); discrete poles at exp(−ω_o Ts).
        use_eso: cancel the ESO's disturbance estimate (False: estimated and reported only).
        control_period: Ts (s), the period ``step`` is called with.
        tau_max: per-wheel torque saturation (N·m).
        nominal_mass_scale: M0[0] = scale · m_e(nominal) (model error on purpose, if ≠ 1).
        nominal_inertia_scale: M0[1] = scale · I_e(nominal).
        skid_observer_bandwidth: ω_μ (rad/s) of the lateral-skid estimate μ̂; 0 = compensation off.
        skid_lever_gain: γ (s) of the along-track lever that holds the skid at v_r ≈ 0; 0 = off.
        skid_crab_speed: ε_v (m/s), regularisation of the crab feed-forward at v_r → 0.
        skid_lever_leak: β (1/s), decay of the lever where it is not needed.
        skid_lever_cross_gain: k_l (1/s), cross-track feedback through the lever at v_r ≈ 0.
        feedforward_time_constant: T_f (s), low-pass on the feed-forward acceleration; 0 = off.
        command_observer_bandwidth: bandwidth (rad/s) of the command observer ŵ; 0 = eso_bandwidth.
        output: 'torque' (torque law + ESO) or 'cmd_vel' (EPKC (v_c, ω_c) alone; velocity base).

    """

    k_x: float = 3.0
    k_y: float = 20.0
    k_theta: float = 4.0
    k_theta_rest: float = 1.0
    k_v: float = 10.0
    k_omega: float = 10.0
    eso_bandwidth: float = 40.0
    use_eso: bool = True
    control_period: float = 0.01
    tau_max: float = 10.0
    nominal_mass_scale: float = 1.0
    nominal_inertia_scale: float = 1.0
    skid_observer_bandwidth: float = 0.0
    skid_lever_gain: float = 5.0
    skid_crab_speed: float = 0.1
    skid_lever_leak: float = 1.0
    skid_lever_cross_gain: float = 0.5
    feedforward_time_constant: float = 0.0
    command_observer_bandwidth: float = 0.0
    output: str = 'torque'

    def __post_init__(self) -> None:
        if not isinstance(self.use_eso, bool):
            raise ConfigError(f'ControllerSettings.use_eso: expected a bool, got {self.use_eso!r}')
        if self.output not in OUTPUTS:
            raise ConfigError(f'ControllerSettings.output: expected one of '
                              f'{", ".join(OUTPUTS)}, got {self.output!r}')
        for name, (low, high, low_inclusive) in PARAMETER_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f'ControllerSettings.{name}: expected a number, got {value!r}')
            ok = math.isfinite(value) and value <= high
            ok = ok and (value >= low if low_inclusive else value > low)
            if not ok:
                bracket = '[' if low_inclusive else '('
                raise ConfigError(
                    f'ControllerSettings.{name}: {value!r} outside {bracket}{low}, {high}]')
            object.__setattr__(self, name, float(value))
        for name in ('eso_bandwidth', 'command_observer_bandwidth'):
            wts = getattr(self, name) * self.control_period
            if wts > MAX_ESO_BANDWIDTH_TIMES_PERIOD:
                raise ConfigError(
                    f'ControllerSettings.{name}: {getattr(self, name)!r} rad/s times '
                    f'control_period {self.control_period!r} s = {wts:.3g} exceeds '
                    f'{MAX_ESO_BANDWIDTH_TIMES_PERIOD}')
        for name in ('k_v', 'k_omega'):
            kts = getattr(self, name) * self.control_period
            if kts >= MAX_VELOCITY_GAIN_TIMES_PERIOD:
                raise ConfigError(
                    f'ControllerSettings.{name}: {getattr(self, name)!r} 1/s times '
                    f'control_period {self.control_period!r} s = {kts:.3g} must be < '
                    f'{MAX_VELOCITY_GAIN_TIMES_PERIOD}')

    @property
    def gains(self) -> tuple[float, float, float]:
        """The EP-tuned kinematic gains (k̂x, k̂y, k̂θ)."""
        return self.k_x, self.k_y, self.k_theta

    def with_gains(self, gains) -> ControllerSettings:
        """A copy with (k̂x, k̂y, k̂θ) replaced."""
        k_x, k_y, k_theta = (float(g) for g in gains)
        return self.replace(k_x=k_x, k_y=k_y, k_theta=k_theta)

    def replace(self, **changes: Any) -> ControllerSettings:
        """A validated copy with the given fields changed (unknown names rejected)."""
        return ControllerSettings.from_dict({**self.to_dict(), **changes})

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of every field."""
        return asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the settings fields (the controller-law keys of controller.yaml)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ControllerSettings:
        """Build from a dict; unknown keys raise :class:`ConfigError` naming them."""
        unknown = sorted(set(d) - set(cls.field_names()))
        if unknown:
            raise ConfigError(
                f'ControllerSettings: unknown key(s) {unknown}; allowed: {list(cls.field_names())}')
        return cls(**d)

    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = 'controller') -> ControllerSettings:
        """Read the controller-law keys from ``<node_name>: ros__parameters:`` of a params file.

        Keys that are not settings fields (node parameters such as timeouts) are ignored
        here; the node declares and validates those.
        """
        params = node_parameters(path, node_name)
        names = set(cls.field_names())
        return cls.from_dict({k: v for k, v in params.items() if k in names})
