"""Test/tuning references from the pure-rolling reference robot Ẋr = S(Xr)Ωr (SPEC §3).

Profiles (``PROFILES``):
    straight       v ramps to 0.4 m/s in 3 s, holds, ramps down; 20 s.
    turn_in_place  v = 0, ω ramps to 0.5 rad/s in 2 s, holds, ramps down; 16 s.
    circle         v = 0.3 m/s, ω = 0.3 rad/s (radius 1 m) after a 3 s ramp; 25 s.
    figure_eight   v = 0.3 m/s, ω = 0.504 sin(2πt/30) rad/s (curvature ∝ sin of arc
                   length; the heading swing 2.405 rad = first zero of J0 closes the
                   lobes into an ∞), 3 s speed ramp; 30 s.
    reversing      v = 0.3 sin(2πt/20) m/s (forward, then backwards through v = 0),
                   ω = 0.2 sin(πt/20) rad/s; 20 s.

Details: docs/controller.md, "Code notes".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.errors import ConfigError

__all__ = ['PROFILES', 'profile_velocity', 'reference_profile']

Profile = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], ...]]


def _ramp(t: NDArray[np.float64], t_up: float, t_end: float, t_down: float):
    """Smoothstep up on [0, t_up], 1, smoothstep down on [t_end − t_down, t_end]; (s, ṡ)."""
    s = np.ones_like(t)
    ds = np.zeros_like(t)
    u = np.clip(t / t_up, 0.0, 1.0)
    up = t < t_up
    s[up] = (u * u * (3.0 - 2.0 * u))[up]
    ds[up] = (6.0 * u * (1.0 - u) / t_up)[up]
    if t_down > 0.0:
        d = np.clip((t_end - t) / t_down, 0.0, 1.0)
        down = t > t_end - t_down
        s[down] = (d * d * (3.0 - 2.0 * d))[down]
        ds[down] = (-6.0 * d * (1.0 - d) / t_down)[down]
    return s, ds


def _straight(t):
    s, ds = _ramp(t, 3.0, 20.0, 3.0)
    z = np.zeros_like(t)
    return 0.4 * s, z, 0.4 * ds, z


def _turn_in_place(t):
    s, ds = _ramp(t, 2.0, 16.0, 2.0)
    z = np.zeros_like(t)
    return z, 0.5 * s, z, 0.5 * ds


def _circle(t):
    s, ds = _ramp(t, 3.0, 25.0, 0.0)
    return 0.3 * s, 0.3 * s, 0.3 * ds, 0.3 * ds


_EIGHT_PERIOD = 30.0
_EIGHT_OMEGA = 2.405 * 2.0 * math.pi / _EIGHT_PERIOD


def _figure_eight(t):
    s, ds = _ramp(t, 3.0, _EIGHT_PERIOD, 0.0)
    c = 2.0 * math.pi / _EIGHT_PERIOD
    w = _EIGHT_OMEGA * np.sin(c * t)
    return 0.3 * s, w, 0.3 * ds, _EIGHT_OMEGA * c * np.cos(c * t)


def _reversing(t):
    c = 2.0 * math.pi / 20.0
    return (0.3 * np.sin(c * t), 0.2 * np.sin(0.5 * c * t),
            0.3 * c * np.cos(c * t), 0.1 * c * np.cos(0.5 * c * t))


PROFILES: dict[str, tuple[Profile, float]] = {
    'straight': (_straight, 20.0),
    'turn_in_place': (_turn_in_place, 16.0),
    'circle': (_circle, 25.0),
    'figure_eight': (_figure_eight, _EIGHT_PERIOD),
    'reversing': (_reversing, 20.0),
}


def profile_velocity(name: str, t) -> tuple[NDArray[np.float64], ...]:
    """Closed-form (v_r, ω_r, a_v, a_ω) of a profile at times t (s)."""
    if name not in PROFILES:
        raise ConfigError(f'reference profile: unknown name {name!r}; known: {sorted(PROFILES)}')
    return PROFILES[name][0](np.atleast_1d(np.asarray(t, dtype=np.float64)))


@functools.lru_cache(maxsize=32)
def reference_profile(
    name: str, dt: float = 0.01, substeps: int = 10, t0: float = 0.0
) -> ReferenceTrajectory:
    """The named pure-rolling reference as stages every ``dt`` s, starting at time ``t0``.

    Cached: the returned trajectory is immutable (read-only arrays), so it is shared.
    """
    if name not in PROFILES:
        raise ConfigError(f'reference profile: unknown name {name!r}; known: {sorted(PROFILES)}')
    if not (dt > 0.0 and substeps >= 1):
        raise ConfigError(f'reference profile: dt={dt!r} must be > 0, substeps={substeps!r} >= 1')
    fn, duration = PROFILES[name]
    n = int(round(duration / dt))
    h = dt / substeps
    fine = h * np.arange(n * substeps + 1)
    v_f, w_f, _, _ = fn(fine)
    v_mid, w_mid, _, _ = fn(fine[:-1] + 0.5 * h)
    pose = np.zeros(3)
    states = np.empty((n + 1, 3))
    states[0] = pose
    for i in range(n * substeps):
        th = pose[2]
        v0, w0, vm, wm, v1 = v_f[i], w_f[i], v_mid[i], w_mid[i], v_f[i + 1]
        k1 = (v0 * math.cos(th), v0 * math.sin(th), w0)
        th2 = th + 0.5 * h * k1[2]
        k2 = (vm * math.cos(th2), vm * math.sin(th2), wm)
        th3 = th + 0.5 * h * k2[2]
        k3 = (vm * math.cos(th3), vm * math.sin(th3), wm)
        th4 = th + h * k3[2]
        k4 = (v1 * math.cos(th4), v1 * math.sin(th4), w_f[i + 1])
        pose = pose + (h / 6.0) * (np.array(k1) + 2.0 * np.array(k2) + 2.0 * np.array(k3)
                                   + np.array(k4))
        if (i + 1) % substeps == 0:
            states[(i + 1) // substeps] = pose
    times = dt * np.arange(n + 1)
    v, w, av, aw = fn(times)
    return ReferenceTrajectory(t0, t0 + times, states, np.column_stack([v, w]),
                               np.column_stack([av, aw])[:-1])
