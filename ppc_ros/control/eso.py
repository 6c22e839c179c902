"""Linear extended state observer (paper eqs. 30–32), discrete, bandwidth-parameterised.

Per channel i ∈ {v, ω} of the wheel-derived velocity Ω the design model is

    Ω̇_i = u_i + z_i,     u = M0⁻¹ B0 sat(τ)  (m/s², rad/s²),

with z the lumped disturbance (torque disturbance τd, slip rate, skid coupling, Coriolis
H1, the error of the nominal model M0). The observer is the discrete *current* estimator of
the zero-order-hold model with both poles at p = exp(−ω_o Ts) (see :func:`eso_gains`), so
the estimation error of a constant z decays like (k + 1)·p^k, and it is stable for every
bandwidth (an Euler discretisation of the continuous gains L1 = 2ω_o, L2 = ω_o² puts its
double pole at 1 − ω_o Ts: oscillating beyond ω_o Ts = 1, unstable beyond 2).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control import kernels
from ppc_ros.errors import ConfigError, InputError

__all__ = ['eso_gains', 'eso_pole', 'ExtendedStateObserver']


def eso_pole(bandwidth: float, period: float) -> float:
    """Discrete observer pole p = exp(−ω_o Ts) (double pole; per-step error contraction)."""
    return math.exp(-bandwidth * period)


def eso_gains(bandwidth: float, period: float) -> tuple[float, float]:
    """Gains (l1, l2) = (1 − p², (1 − p)²/Ts) placing both poles at p = exp(−ω_o Ts)."""
    if not (bandwidth > 0.0 and math.isfinite(bandwidth)):
        raise ConfigError(f'eso bandwidth: must be > 0 rad/s, got {bandwidth!r}')
    if not (period > 0.0 and math.isfinite(period)):
        raise ConfigError(f'eso period: must be > 0 s, got {period!r}')
    return kernels.eso_gains(float(bandwidth), float(period))


class ExtendedStateObserver:
    """Multi-channel 2nd-order linear ESO over preallocated arrays (the controller's kernel).

    ``update(y, u_prev)`` takes the measurement y_k (n,) and the input u_{k−1} (n,) that was
    applied over the period just ended, and returns (ŷ_k, ẑ_k) (views of internal arrays;
    copy them to keep). The first update after ``reset`` initialises ŷ = y, ẑ = 0.
    """

    def __init__(self, bandwidth: float, period: float, channels: int = 2) -> None:
        self.bandwidth = float(bandwidth)
        self.period = float(period)
        self.l1, self.l2 = eso_gains(bandwidth, period)
        self.pole = eso_pole(bandwidth, period)
        self._y_hat = np.zeros(channels)
        self._z_hat = np.zeros(channels)
        self._initialised = False

    def reset(self) -> None:
        """Forget the estimates; the next update re-initialises from the measurement."""
        self._y_hat[:] = 0.0
        self._z_hat[:] = 0.0
        self._initialised = False

    def update(
        self, y: ArrayLike, u_prev: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One step; returns (ŷ_k, ẑ_k)."""
        y = np.asarray(y, dtype=np.float64)
        u_prev = np.asarray(u_prev, dtype=np.float64)
        n = self._y_hat.shape[0]
        if y.shape != (n,) or u_prev.shape != (n,):
            raise InputError(
                f'ESO: expected y and u of shape ({n},), got {y.shape}, {u_prev.shape}')
        if not self._initialised:
            self._y_hat[:] = y
            self._z_hat[:] = 0.0
            self._initialised = True
        else:
            kernels.eso_run(self._y_hat, self._z_hat, u_prev, y, self.period, self.l1, self.l2)
        return self._y_hat, self._z_hat
