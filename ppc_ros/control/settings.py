"""Settings of the tracking controller (EPKC + dynamic controller + ESO), frozen and validated.

Field names are the ``controller`` node's parameter names in ``config/controller.yaml``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import node_parameters
from ppc_ros.settings import build, check, setting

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

    Each field is declared once below (default, range, unit, meaning, run-time flag); the
    controller node's parameters and the table in docs/reference.md are generated from it.
    """

    k_x: float = setting(3.0, 'EPKC along-track gain k̂x, eq. 21', unit='1/s', low=0.0,
                         high=100.0, low_open=True)
    k_y: float = setting(20.0, 'EPKC cross-track gain k̂y (multiplies v_r e2), eq. 21',
                         unit='rad/m^2', low=0.0, high=1000.0)
    k_theta: float = setting(4.0, 'EPKC heading gain k̂θ (multiplies |v_r| sin e3), eq. 21',
                             unit='rad/m', low=0.0, high=100.0)
    k_theta_rest: float = setting(1.0, 'heading gain kθ0 still active at v_r = 0 (not in the '
                                  'paper)', unit='1/s', low=0.0, high=100.0)
    k_v: float = setting(10.0, 'velocity-loop gain K for v, eq. 33', unit='1/s', low=0.0,
                         high=100.0, low_open=True)
    k_omega: float = setting(10.0, 'velocity-loop gain K for ω, eq. 33', unit='1/s', low=0.0,
                             high=100.0, low_open=True)
    eso_bandwidth: float = setting(40.0, 'observer bandwidth ω_o; discrete poles at '
                                   'exp(−ω_o Ts)', unit='rad/s', low=0.0, high=1000.0,
                                   low_open=True)
    use_eso: bool = setting(True, "cancel the ESO's disturbance estimate (false: estimated and "
                            'reported only)')
    control_period: float = setting(0.01, 'Ts, the period step is called with', unit='s',
                                    low=1e-4, high=1.0, runtime=False)
    tau_max: float = setting(10.0, 'per-wheel torque saturation', unit='N*m', low=0.0,
                             high=1000.0, low_open=True)
    nominal_mass_scale: float = setting(1.0, 'M0[0] = scale · m_e(nominal) (model error on '
                                        'purpose, if ≠ 1)', low=0.1, high=10.0)
    nominal_inertia_scale: float = setting(1.0, 'M0[1] = scale · I_e(nominal)', low=0.1,
                                           high=10.0)
    skid_observer_bandwidth: float = setting(0.0, 'ω_μ of the lateral-skid estimate μ̂; 0 = '
                                             'compensation off', unit='rad/s', low=0.0,
                                             high=1000.0)
    skid_lever_gain: float = setting(5.0, 'γ of the along-track lever that holds the skid at '
                                     'v_r ≈ 0; 0 = off', unit='s', low=0.0, high=1000.0)
    skid_crab_speed: float = setting(0.1, 'ε_v, regularisation of the crab feed-forward at '
                                     'v_r → 0', unit='m/s', low=0.0, high=10.0, low_open=True)
    skid_lever_leak: float = setting(1.0, 'β, decay of the lever where it is not needed',
                                     unit='1/s', low=0.0, high=100.0)
    skid_lever_cross_gain: float = setting(0.5, 'k_l, cross-track feedback through the lever '
                                           'at v_r ≈ 0', unit='1/s', low=0.0, high=100.0)
    feedforward_time_constant: float = setting(0.0, 'T_f, low-pass on the feed-forward '
                                               'acceleration; 0 = off', unit='s', low=0.0,
                                               high=10.0)
    command_observer_bandwidth: float = setting(0.0, 'bandwidth of the command observer ŵ; 0 '
                                                '= eso_bandwidth', unit='rad/s', low=0.0,
                                                high=1000.0)
    output: str = setting('torque', 'torque (torque law + ESO) or cmd_vel (EPKC (v_c, ω_c) '
                          'alone; velocity base)', choices=OUTPUTS, runtime=False)

    def __post_init__(self) -> None:
        check(self)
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
    def from_dict(cls, d: Mapping[str, Any]) -> ControllerSettings:
        """Build from a dict; unknown keys raise :class:`ConfigError` naming them."""
        return build(cls, d)

    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = 'controller') -> ControllerSettings:
        """Read the controller-law keys from ``<node_name>: ros__parameters:`` of a params file.

        Keys that are not settings fields (node parameters such as timeouts) are ignored
        here; the node declares and validates those.
        """
        params = node_parameters(path, node_name)
        names = set(cls.field_names())
        return cls.from_dict({k: v for k, v in params.items() if k in names})
