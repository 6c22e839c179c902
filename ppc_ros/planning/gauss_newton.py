"""Gauss–Newton direction of the planner's OCP for PANOC, by a Riccati recursion (O(N)).

PANOC (:mod:`ppc_ros.planning.panoc_kernels`) accepts a Newton-type direction in place of
L-BFGS. For the single-shooting OCP of :mod:`ppc_ros.planning.ocp_kernels` the Gauss–Newton
Hessian of J + ALM penalty has the structure of a linear-quadratic control problem along
the current rollout (stage Hessians W_k w.r.t. the state, 2R on the inputs, the Euler
dynamics linearised), so the damped Newton step is one backward Riccati sweep and one
forward rollout of the resulting linear policy: O(N), about two cost-and-gradient calls.

Why: at the stiff penalties of active clearance constraints the curvature c·∇g∇gᵀ spans
decades that ten L-BFGS pairs do not capture; the Levenberg–Marquardt Gauss–Newton
direction needs far fewer PANOC iterations (docs/planner.md, "Code notes").
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ppc_ros.planning.ocp_kernels import (
    D_DT,
    D_M,
    D_N,
    D_PENALTY,
    D_R,
    _rollout_cs,
    _scale_base,
    _state_terms,
    _torque_terms,
    _unscale,
    screen_obstacles,
)


@njit(cache=True)
def _one_clipped(kff, gain, qux, k, clipped, delta, qu_free, h_cross, h_free):
    """Stage k's policy with input ``clipped`` fixed at du = delta and the other one free.

    du_free = −(q_u,free + H_uu,free·clipped·delta + Q_ux,free·dx) / H_uu,free·free.
    """
    free = 1 - clipped
    kff[k, clipped] = delta
    kff[k, free] = -(qu_free + h_cross * delta) / h_free
    for j in range(5):
        gain[k, clipped, j] = 0.0
        gain[k, free, j] = -qux[free, j] / h_free


@njit(cache=True)
def gauss_newton_direction(z, g, r, lo, hi, gamma, damping, data, work, d):
    """Levenberg–Marquardt Gauss–Newton direction d (z units) by a Riccati recursion, O(N).

    d minimises the model ½ dzᵀ(D H D + damping·I) dz + ∇_z f ᵀ dz with the components that
    the projection clips (z_i − γ g_i outside [lo_i, hi_i]) fixed at dz_i = −r_i (semismooth
    Newton on the fixed-point residual). H = 2R + Σ_k S_kᵀ W_k S_k: W_k the Gauss–Newton
    Hessian of the stage terms w.r.t. s_k (:func:`_state_terms`; the wheel-torque terms of
    :func:`_torque_terms` in (v_k, ω_k, a_k) add to W_k, Q_ux and Q_uu), S_k = ∂s_k/∂u
    through the Euler dynamics linearised along the rollout, s_{k+1} = A_k s_k + B a_k with
    A_k = I + dt·(∂/∂θ, ∂/∂v of (v cos θ, v sin θ), ∂θ⁺/∂ω) and B = dt on (v, ω). The LQ
    problem is solved backwards (value V_k, v_k; policy du_k = kff_k + K_k dx_k) and rolled
    forwards from dx_0 = 0; ``damping`` on z is damping/D_i² on u.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    dt = data[D_DT]
    penalty = data[D_PENALTY]
    sb = _scale_base(n, m)
    ub = 7 * (n + 1)
    u = work[ub: ub + 2 * n]
    _unscale(z, data, u)
    states = work[: 5 * (n + 1)].reshape((n + 1, 5))
    cs = work[5 * (n + 1): 7 * (n + 1)].reshape((n + 1, 2))
    _rollout_cs(u, data, states, cs)
    screen_obstacles(states, data, penalty)
    o = ub + 2 * n
    hw = work[o: o + 25 * (n + 1)].reshape((n + 1, 5, 5))
    o += 25 * (n + 1)
    qs = work[o: o + 5 * (n + 1)].reshape((n + 1, 5))
    o += 5 * (n + 1)
    gain = work[o: o + 10 * n].reshape((n, 2, 5))
    o += 10 * n
    kff = work[o: o + 2 * n].reshape((n, 2))
    for k in range(1, n + 1):
        hk = hw[k]
        for i in range(5):
            for j in range(5):
                hk[i, j] = 0.0
        _, q0, q1, q2, q3, q4 = _state_terms(k, n, states[k, 0], states[k, 1], cs[k, 0],
                                             cs[k, 1], states[k, 3], states[k, 4], data,
                                             penalty, hk)
        qs[k, 0] = q0
        qs[k, 1] = q1
        qs[k, 2] = q2
        qs[k, 3] = q3
        qs[k, 4] = q4
    vm = np.empty((5, 5))
    va = np.empty((5, 5))
    qxx = np.empty((5, 5))
    vv = np.empty(5)
    qx = np.empty(5)
    qux = np.empty((2, 5))
    tq = np.empty((4, 4))  # torque terms' Gauss–Newton Hessian in (v_k, ω_k, a_v,k, a_ω,k)
    for i in range(5):
        vv[i] = qs[n, i]
        for j in range(5):
            vm[i, j] = hw[n, i, j]
    r2v = 2.0 * data[D_R]
    r2w = 2.0 * data[D_R + 1]
    for k in range(n - 1, -1, -1):
        vk = states[k, 3]
        e02 = -dt * vk * cs[k, 1]
        e03 = dt * cs[k, 0]
        e12 = dt * vk * cs[k, 0]
        e13 = dt * cs[k, 1]
        # V·A (A = I + E, E sparse)
        for i in range(5):
            va[i, 0] = vm[i, 0]
            va[i, 1] = vm[i, 1]
            va[i, 2] = vm[i, 2] + vm[i, 0] * e02 + vm[i, 1] * e12
            va[i, 3] = vm[i, 3] + vm[i, 0] * e03 + vm[i, 1] * e13
            va[i, 4] = vm[i, 4] + vm[i, 2] * dt
        for j in range(5):
            qux[0, j] = dt * va[3, j]
            qux[1, j] = dt * va[4, j]
        # Q_uu = 2R + damping/D² + BᵀVB, q_u = 2R a_k + Bᵀv
        d0 = data[sb + 2 * k]
        d1 = data[sb + 2 * k + 1]
        h00 = r2v + damping / (d0 * d0) + dt * dt * vm[3, 3]
        h01 = dt * dt * vm[3, 4]
        h11 = r2w + damping / (d1 * d1) + dt * dt * vm[4, 4]
        qu0 = r2v * u[2 * k] + dt * vv[3]
        qu1 = r2w * u[2 * k + 1] + dt * vv[4]
        tq[:, :] = 0.0
        _, tv, tw, ta, tb = _torque_terms(k, n, vk, states[k, 4], u[2 * k], u[2 * k + 1],
                                          data, penalty, tq)
        if tq[2, 2] > 0.0:  # a wheel's term is active (∂τ̃/∂a_v = 1)
            h00 += tq[2, 2]
            h01 += tq[2, 3]
            h11 += tq[3, 3]
            qu0 += ta
            qu1 += tb
            for i in range(2):
                qux[i, 3] += tq[2 + i, 0]
                qux[i, 4] += tq[2 + i, 1]
            if k > 0:  # stage k's state terms enter V_k below (s_0 is fixed)
                qs[k, 3] += tv
                qs[k, 4] += tw
                for i in range(2):
                    for j in range(2):
                        hw[k, 3 + i, 3 + j] += tq[i, j]
        i0 = 2 * k
        i1 = i0 + 1
        t0 = z[i0] - gamma * g[i0]
        t1 = z[i1] - gamma * g[i1]
        fix0 = t0 <= lo[i0] or t0 >= hi[i0]
        fix1 = t1 <= lo[i1] or t1 >= hi[i1]
        if fix0 and fix1:
            kff[k, 0] = -r[i0] * d0
            kff[k, 1] = -r[i1] * d1
            for j in range(5):
                gain[k, 0, j] = 0.0
                gain[k, 1, j] = 0.0
        elif fix0:
            _one_clipped(kff, gain, qux, k, 0, -r[i0] * d0, qu1, h01, h11)
        elif fix1:
            _one_clipped(kff, gain, qux, k, 1, -r[i1] * d1, qu0, h01, h00)
        else:
            det = h00 * h11 - h01 * h01
            i00 = h11 / det
            i01 = -h01 / det
            i11 = h00 / det
            kff[k, 0] = -(i00 * qu0 + i01 * qu1)
            kff[k, 1] = -(i01 * qu0 + i11 * qu1)
            for j in range(5):
                gain[k, 0, j] = -(i00 * qux[0, j] + i01 * qux[1, j])
                gain[k, 1, j] = -(i01 * qux[0, j] + i11 * qux[1, j])
        if k == 0:
            break
        # Q_xx = W_k + AᵀVA, q_x = q_k + Aᵀv
        for j in range(5):
            qxx[0, j] = va[0, j]
            qxx[1, j] = va[1, j]
            qxx[2, j] = va[2, j] + e02 * va[0, j] + e12 * va[1, j]
            qxx[3, j] = va[3, j] + e03 * va[0, j] + e13 * va[1, j]
            qxx[4, j] = va[4, j] + dt * va[2, j]
        qx[0] = vv[0]
        qx[1] = vv[1]
        qx[2] = vv[2] + e02 * vv[0] + e12 * vv[1]
        qx[3] = vv[3] + e03 * vv[0] + e13 * vv[1]
        qx[4] = vv[4] + dt * vv[2]
        # V_k = Q_xx + KᵀQ_uu K + KᵀQ_ux + Q_uxᵀK, v_k = q_x + KᵀQ_uu kff + Kᵀq_u + Q_uxᵀkff
        k0 = kff[k, 0]
        k1 = kff[k, 1]
        hk0 = h00 * k0 + h01 * k1
        hk1 = h01 * k0 + h11 * k1
        for i in range(5):
            a0 = gain[k, 0, i]
            a1 = gain[k, 1, i]
            vv[i] = qs[k, i] + qx[i] + a0 * (hk0 + qu0) + a1 * (hk1 + qu1) \
                + qux[0, i] * k0 + qux[1, i] * k1
        for i in range(5):
            a0 = gain[k, 0, i]
            a1 = gain[k, 1, i]
            for j in range(i, 5):
                b0 = gain[k, 0, j]
                b1 = gain[k, 1, j]
                val = hw[k, i, j] + 0.5 * (qxx[i, j] + qxx[j, i]) \
                    + a0 * (h00 * b0 + h01 * b1) + a1 * (h01 * b0 + h11 * b1) \
                    + a0 * qux[0, j] + a1 * qux[1, j] + qux[0, i] * b0 + qux[1, i] * b1
                vm[i, j] = val
                vm[j, i] = val
    x0 = 0.0
    x1 = 0.0
    x2 = 0.0
    x3 = 0.0
    x4 = 0.0
    for k in range(n):
        du0 = kff[k, 0] + gain[k, 0, 0] * x0 + gain[k, 0, 1] * x1 + gain[k, 0, 2] * x2 \
            + gain[k, 0, 3] * x3 + gain[k, 0, 4] * x4
        du1 = kff[k, 1] + gain[k, 1, 0] * x0 + gain[k, 1, 1] * x1 + gain[k, 1, 2] * x2 \
            + gain[k, 1, 3] * x3 + gain[k, 1, 4] * x4
        d[2 * k] = du0 / data[sb + 2 * k]
        d[2 * k + 1] = du1 / data[sb + 2 * k + 1]
        vk = states[k, 3]
        x0, x1, x2, x3, x4 = (x0 - dt * vk * cs[k, 1] * x2 + dt * cs[k, 0] * x3,
                              x1 + dt * vk * cs[k, 0] * x2 + dt * cs[k, 1] * x3,
                              x2 + dt * x4, x3 + dt * du0, x4 + dt * du1)
