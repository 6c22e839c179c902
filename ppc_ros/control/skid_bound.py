"""Best tracking-error spread any controller can reach under a constant lateral skid.

A lower bound for the benchmark's tables (docs/controller.md §8), from the kinematics alone.
With the robot's body velocity (v_b forward, μ left, ω_b yaw) the reference-frame error
E = (along-track, cross-track, heading) of a pure-rolling reference (v_r, ω_r) obeys, to
first order about E = 0 (the μ·e3 products dropped),

    Ė1 =  ω_r E2 − u1,            u1 = v_b − v_r
    Ė2 = −ω_r E1 + v_r E3 − μ
    Ė3 = −u2,                      u2 = ω_b − ω_r

Details: docs/controller.md, "Code notes".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from numpy.typing import ArrayLike, NDArray

__all__ = ['SkidBound', 'skid_spread_bound']


@dataclass(frozen=True)
class SkidBound:
    """Result of :func:`skid_spread_bound`.

    Attributes:
        std: window std per axis (along m, cross m, heading rad) of the minimiser.
        mean: window mean per axis (m, m, rad) of the minimiser (pinned or optimal).
        normalized: J = Σ std_i²/σ_i² (> 3: some axis must miss its σ_i).
        error: the minimising error trajectory (N, 3).

    """

    std: NDArray[np.float64]
    mean: NDArray[np.float64]
    normalized: float
    error: NDArray[np.float64]


def skid_spread_bound(
    v_ref: ArrayLike,
    w_ref: ArrayLike,
    mu: float,
    sigma: ArrayLike = (0.01, 0.013, 0.009),
    dt: float = 0.01,
    pinned_mean: tuple[float | None, float | None, float | None] = (None, None, None),
    input_weight: float = 1e-6,
) -> SkidBound:
    """Minimum of J over the window sampled by ``v_ref``, ``w_ref`` (m/s, rad/s, every dt s).

    Args:
        v_ref, w_ref: reference velocities at the N window samples.
        mu: constant lateral skid (m/s).
        sigma: the per-axis targets σ (m, m, rad).
        dt: sample period (s).
        pinned_mean: per axis, None (mean free) or the value the mean is held at.
        input_weight: weight on Σ|u|²·dt (regularisation).

    """
    vr = np.asarray(v_ref, dtype=np.float64)
    wr = np.asarray(w_ref, dtype=np.float64)
    sig = np.asarray(sigma, dtype=np.float64)
    n = vr.shape[0]
    nx, nu = 3 * n, 2 * (n - 1)
    nv = nx + nu + 3
    k = np.arange(n - 1)
    # dynamics rows: x_{k+1} − A_k x_k − B u_k = c
    r0 = 3 * k
    rows = [r0, r0 + 1, r0 + 2,                      # +x_{k+1}
            r0, r0, r0 + 1, r0 + 1, r0 + 1, r0 + 2,  # −A_k x_k
            r0, r0 + 2]                              # −B u_k
    cols = [3 * (k + 1), 3 * (k + 1) + 1, 3 * (k + 1) + 2,
            3 * k, 3 * k + 1, 3 * k, 3 * k + 1, 3 * k + 2, 3 * k + 2,
            nx + 2 * k, nx + 2 * k + 1]
    one = np.ones(n - 1)
    vals = [one, one, one,
            -one, -dt * wr[:-1], dt * wr[:-1], -one, -dt * vr[:-1], -one,
            dt * one, dt * one]
    dyn = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(3 * (n - 1), nv))
    rhs_dyn = np.zeros(3 * (n - 1))
    rhs_dyn[1::3] = -dt * mu
    pins = [(i, float(m)) for i, m in enumerate(pinned_mean) if m is not None]
    pin = sp.csr_matrix((np.ones(len(pins)), (np.arange(len(pins)),
                                              [nx + nu + i for i, _ in pins])),
                        shape=(len(pins), nv))
    eq = sp.vstack([dyn, pin]).tocsr()
    rhs_eq = np.concatenate([rhs_dyn, [m for _, m in pins]])
    # objective (1/N) Σ_k Σ_i w_i (x_ki − m_i)² + input_weight·dt·(|u|² + |m|²), w_i = 1/σ_i²
    # (the |m|² share keeps a decoupled axis — heading at v_r ≡ 0 — from a null direction)
    w = 1.0 / sig**2 / n
    d = np.concatenate([np.tile(w, n), np.full(nu, input_weight * dt),
                        n * w + input_weight * dt])
    xi = np.arange(nx)
    mi = nx + nu + (xi % 3)
    off = sp.csr_matrix((-np.tile(w, n), (xi, mi)), shape=(nv, nv))
    hess = 2.0 * (sp.diags(d) + off + off.T)
    kkt = sp.bmat([[hess, eq.T], [eq, None]]).tocsc()
    sol = spl.spsolve(kkt, np.concatenate([np.zeros(nv), rhs_eq]))
    err = sol[:nx].reshape(n, 3)
    mean = sol[nx + nu:nx + nu + 3]
    std = np.sqrt(np.mean((err - mean) ** 2, axis=0))
    return SkidBound(std=std, mean=mean, normalized=float(np.sum(std**2 / sig**2)), error=err)
