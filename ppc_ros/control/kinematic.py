"""EP-tuned kinematic controller, EPKC (paper eqs. 18–21), as plain functions.

Body-frame pose error (eq. 18), e = R(θ)(Xr − X):

    e1 =  cos θ (x_r − x) + sin θ (y_r − y)      along the robot's heading (m)
    e2 = −sin θ (x_r − x) + cos θ (y_r − y)      to the robot's left (m)
    e3 = wrap(θ_r − θ)                           (rad)

Velocity command (eq. 21, with the two departures documented in docs/controller.md):

    v_c = v_r cos e3 + k̂x e1
    ω_c = ω_r + k̂y v_r e2 + (k̂θ |v_r| + kθ0) sin e3

The per-step controller calls the compiled kernel directly; these wrappers are for analysis
and tests.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control import kernels

__all__ = ['body_frame_error', 'epkc_command']


def body_frame_error(pose: ArrayLike, ref_pose: ArrayLike) -> NDArray[np.float64]:
    """Eq. 18: e = R(θ)(Xr − X) (m, m, rad), heading error wrapped to [−π, π)."""
    x, y, th = (float(a) for a in pose)
    xr, yr, thr = (float(a) for a in ref_pose)
    return np.array(kernels.body_error(x, y, th, xr, yr, thr))


def epkc_command(
    pose: ArrayLike,
    ref_pose: ArrayLike,
    ref_velocity: ArrayLike,
    ref_accel: ArrayLike,
    wheel_velocity: ArrayLike,
    gains: ArrayLike,
    k_theta_rest: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eq. 21 command û_c (m/s, rad/s), its time derivative, and the error e.

    ``gains`` = (k̂x, k̂y, k̂θ); the derivative is taken along the error dynamics of eq. 19
    at the measured wheel-derived velocity Ω and the reference acceleration.
    Returns (û_c (2,), dû_c/dt (2,), e (3,)).
    """
    e = body_frame_error(pose, ref_pose)
    vr, wr = (float(a) for a in ref_velocity)
    av, aw = (float(a) for a in ref_accel)
    v, w = (float(a) for a in wheel_velocity)
    kx, ky, kth = (float(g) for g in gains)
    vc, wc, dvc, dwc = kernels.epkc(e[0], e[1], e[2], vr, wr, av, aw, v, w, kx, ky, kth,
                                    float(k_theta_rest))
    return np.array([vc, wc]), np.array([dvc, dwc]), e
