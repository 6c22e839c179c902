"""Reference trajectories the controller tracks: a plan's stages, sampled at any time.

Between stages the sample follows the planner's Euler model (SPEC §3): on [t_k, t_{k+1})

    Ω_r(t) = Ω_k + (t − t_k) a_k,     X_r(t) = X_k + (t − t_k) S(X_k) Ω_k,

so at t_{k+1} the pose reaches the Euler successor of stage k (= X_{k+1} for a plan of the
Euler model). Before the first stage the first stage is held; after the last stage the last
pose and velocity are held with zero acceleration.
"""

from __future__ import annotations

import bisect
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import InputError
from ppc_ros.finite import all_finite

__all__ = ['ReferenceTrajectory', 'stop_reference']


def _array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    a = np.array(value, dtype=np.float64)
    if a.shape != shape:
        raise InputError(f'ReferenceTrajectory.{name}: expected shape {shape}, got {a.shape}')
    if not all_finite(a):
        raise InputError(f'ReferenceTrajectory.{name}: contains NaN/inf')
    return a


class ReferenceTrajectory:
    """A reference (pose, velocity, acceleration) over time, from N+1 stages.

    Args:
        t0: time the reference was made (s; the plan stamp), used by :meth:`age`.
        times: absolute stage times t_0 < … < t_N (s), shape (N+1,).
        states: stage poses X_k = (x, y, θ) in ``odom``, shape (N+1, 3).
        velocities: stage velocities Ω_k = (v, ω), shape (N+1, 2).
        accelerations: stage accelerations a_k = (a_v, a_ω) on [t_k, t_{k+1}), shape (N, 2).

    Raises:
        InputError: wrong shapes, non-finite values, or times not strictly increasing.

    """

    def __init__(
        self,
        t0: float,
        times: ArrayLike,
        states: ArrayLike,
        velocities: ArrayLike,
        accelerations: ArrayLike,
    ) -> None:
        times_a = np.array(times, dtype=np.float64).reshape(-1)
        n1 = times_a.shape[0]
        if n1 < 1:
            raise InputError('ReferenceTrajectory.times: needs at least one stage')
        self.times = _array('times', times_a, (n1,))
        times_list = self.times.tolist()
        if n1 > 1 and not all(a < b for a, b in zip(times_list[:-1], times_list[1:], strict=True)):
            raise InputError('ReferenceTrajectory.times: must be strictly increasing')
        self.states = _array('states', states, (n1, 3))
        self.velocities = _array('velocities', velocities, (n1, 2))
        acc = np.array(accelerations, dtype=np.float64)
        if acc.size == 0 and n1 == 1:
            acc = np.zeros((0, 2))
        self.accelerations = _array('accelerations', acc, (n1 - 1, 2))
        if not math.isfinite(float(t0)):
            raise InputError(f'ReferenceTrajectory.t0: must be finite, got {t0!r}')
        self.t0 = float(t0)
        # rows as Python floats for sample(): the same IEEE operations, without NumPy scalars
        self._times_list = times_list
        self._states_list = self.states.tolist()
        self._velocities_list = self.velocities.tolist()
        self._acc_list = self.accelerations.tolist()
        for a in (self.times, self.states, self.velocities, self.accelerations):
            a.setflags(write=False)

    @classmethod
    def from_plan(cls, plan: Any) -> ReferenceTrajectory:
        """From a planner ``Plan`` (times absolute; t0 = plan.times[0])."""
        times = np.asarray(plan.times, dtype=np.float64)
        return cls(float(times[0]), times, plan.states, plan.velocities, plan.accelerations)

    @property
    def end_time(self) -> float:
        """Time of the last stage (s)."""
        return self._times_list[-1]

    def age(self, t: float) -> float:
        """t − t0 (s): how old the reference is at time t."""
        return t - self.t0

    def sample(
        self, t: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(pose (3,), velocity (2,), acceleration (2,)) at time t (s)."""
        times = self._times_list
        if t <= times[0]:
            acc = self.accelerations[0] if len(times) > 1 else (0.0, 0.0)
            return self.states[0].copy(), self.velocities[0].copy(), np.array(acc, dtype=float)
        k = bisect.bisect_right(times, t) - 1
        if k >= len(times) - 1:
            return self.states[-1].copy(), self.velocities[-1].copy(), np.zeros(2)
        h = t - times[k]
        x, y, th = self._states_list[k]
        v, w = self._velocities_list[k]
        av, aw = self._acc_list[k]
        out = np.array([x + h * v * math.cos(th), y + h * v * math.sin(th), th + h * w,
                        v + h * av, w + h * aw, av, aw])
        return out[0:3], out[3:5], out[5:7]

    def sample_many(
        self, t: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Vectorised :meth:`sample`: (poses (T, 3), velocities (T, 2), accelerations (T, 2))."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        n = self.times.shape[0]
        if n == 1:
            acc = np.zeros((t.shape[0], 2))
            return (np.tile(self.states[0], (t.shape[0], 1)),
                    np.tile(self.velocities[0], (t.shape[0], 1)), acc)
        k = np.clip(np.searchsorted(self.times, t, side='right') - 1, 0, n - 2)
        h = np.clip(t - self.times[k], 0.0, None)
        x, v = self.states[k], self.velocities[k]
        acc = self.accelerations[k].copy()
        pose = np.column_stack([
            x[:, 0] + h * v[:, 0] * np.cos(x[:, 2]),
            x[:, 1] + h * v[:, 0] * np.sin(x[:, 2]),
            x[:, 2] + h * v[:, 1],
        ])
        vel = v + h[:, None] * acc
        after = t >= self.times[-1]
        pose[after] = self.states[-1]
        vel[after] = self.velocities[-1]
        acc[after] = 0.0
        return pose, vel, acc


def stop_reference(
    pose: ArrayLike,
    velocity: ArrayLike,
    a_v_max: float,
    a_omega_max: float,
    t: float,
    dt: float = 0.01,
) -> ReferenceTrajectory:
    """A reference that brakes from (pose, velocity) to rest at time t, within the limits.

    Both channels decelerate linearly and reach zero together at
    T = max(|v|/a_v_max, |ω|/a_ω_max), so the curvature v/ω stays constant and the robot
    brakes along the arc it is on; stages every ``dt`` follow the Euler model of
    :class:`ReferenceTrajectory`, and the final pose is held after T.
    """
    x = _array('pose', pose, (3,))
    vel = _array('velocity', velocity, (2,))
    if not (a_v_max > 0.0 and a_omega_max > 0.0 and dt > 0.0):
        raise InputError(f'stop_reference: a_v_max={a_v_max!r}, a_omega_max={a_omega_max!r}, '
                         f'dt={dt!r} must all be > 0')
    t_stop = max(abs(vel[0]) / a_v_max, abs(vel[1]) / a_omega_max)
    steps = max(1, math.ceil(t_stop / dt - 1e-9)) if t_stop > 0.0 else 0
    if steps == 0:
        return ReferenceTrajectory(t, [t], x[None, :], vel[None, :], np.zeros((0, 2)))
    step_dt = t_stop / steps
    acc = -vel / t_stop
    times = t + step_dt * np.arange(steps + 1)
    states = np.empty((steps + 1, 3))
    vels = vel[None, :] + (step_dt * np.arange(steps + 1))[:, None] * acc[None, :]
    vels[-1] = 0.0
    states[0] = x
    for k in range(steps):
        th = states[k, 2]
        states[k + 1] = states[k] + step_dt * np.array(
            [vels[k, 0] * math.cos(th), vels[k, 0] * math.sin(th), vels[k, 1]])
    return ReferenceTrajectory(t, times, states, vels, np.tile(acc, (steps, 1)))
