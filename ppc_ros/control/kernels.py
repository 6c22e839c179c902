"""Compiled per-step kernels of the tracking controller (numba, no Python objects inside).

Everything here works on scalars and preallocated float64 arrays; the Python classes in
``kinematic.py``, ``eso.py`` and ``controller.py`` own the settings and the workspace and hand
them over. Equations and frames are documented in ``docs/controller.md``; the paper's equation
numbers are given at each function.

Details: docs/controller.md, "Code notes".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ppc_ros.finite import all_finite_flat
from ppc_ros.geometry import wrap_angle_jit

PARAM_SIZE = 23
STATE_SIZE = 20
OUT_SIZE = 17

#: Bound on sin e3* of the crab feed-forward (30°).
CRAB_SIN_MAX = 0.5
#: Bound on the along-track lever offset |e1*| (m).
LEVER_MAX = 0.3
#: Turn rate (rad/s) below which the lever leaks (q = ω_r²/(ω_r² + LEVER_RATE_MIN²)).
LEVER_RATE_MIN = 0.05

STATUS_OK = 0
STATUS_NON_FINITE = 1


@njit(cache=True)
def body_error(x, y, theta, xr, yr, thr):
    """Eq. 18: e = R(θ)(Xr − X) in the robot's body frame (m, m, rad; e3 wrapped)."""
    c = math.cos(theta)
    s = math.sin(theta)
    dx = xr - x
    dy = yr - y
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle_jit(thr - theta)


@njit(cache=True)
def epkc(e1, e2, e3, vr, wr, av, aw, v, w, kx, ky, kth, kth0):
    """EPKC law (eqs. 20–21) with the reversing/rest fixes of docs/controller.md, and dû_c/dt.

    v_c = v_r cos e3 + k_x e1
    ω_c = ω_r + k_y v_r e2 + (k_θ |v_r| + k_θ0) sin e3

    The derivative uses the error dynamics of eq. 19 evaluated at the wheel-derived velocity
    Ω = (v, ω): ė1 = ω e2 − v + v_r cos e3, ė2 = −ω e1 + v_r sin e3, ė3 = ω_r − ω, and the
    reference acceleration (a_v, a_ω).

    Returns (v_c, ω_c, v̇_c, ω̇_c).
    """
    c3 = math.cos(e3)
    s3 = math.sin(e3)
    avr = abs(vr)
    sgn = 1.0 if vr > 0.0 else (-1.0 if vr < 0.0 else 0.0)
    gain_th = kth * avr + kth0
    vc = vr * c3 + kx * e1
    wc = wr + ky * vr * e2 + gain_th * s3
    de1 = w * e2 - v + vr * c3
    de2 = -w * e1 + vr * s3
    de3 = wr - w
    dvc = av * c3 - vr * s3 * de3 + kx * de1
    dwc = aw + ky * (av * e2 + vr * de2) + kth * sgn * av * s3 + gain_th * c3 * de3
    return vc, wc, dvc, dwc


@njit(cache=True)
def eso_gains(bandwidth, ts):
    """Discrete current-estimator ESO gains with both poles at p = exp(−ω_o Ts).

    Model per channel (ZOH, z constant over a period): Ω_{k+1} = Ω_k + Ts(b u_k + z_k),
    z_{k+1} = z_k. Correction x̂ = x̄ + L(y − Ω̄) gives the error matrix A − L C A with
    characteristic polynomial λ² − (2 − l1 − l2 Ts)λ + (1 − l1); matching (λ − p)² yields
    l1 = 1 − p², l2 = (1 − p)²/Ts. For ω_o Ts → 0 these tend to the continuous
    bandwidth gains L1 Ts = 2ω_o Ts, L2 Ts = ω_o² Ts. Stable (|p| < 1) for every ω_o > 0.

    Returns (l1, l2).
    """
    p = math.exp(-bandwidth * ts)
    return 1.0 - p * p, (1.0 - p) * (1.0 - p) / ts


@njit(cache=True)
def eso_update(omega_hat, z_hat, u_prev, y, ts, l1, l2):
    """One predict–correct step of the 2nd-order linear ESO of one channel (eqs. 31–32).

    Prediction Ω̄ = Ω̂ + Ts(u_prev + ẑ), z̄ = ẑ with u_prev = M0⁻¹B0 sat(τ) of the period
    just ended (anti-windup: the applied, saturated input); correction with the new
    measurement y = Ω_k. Returns (Ω̂_k, ẑ_k).
    """
    pred = omega_hat + ts * (u_prev + z_hat)
    innov = y - pred
    return pred + l1 * innov, z_hat + l2 * innov


@njit(cache=True)
def eso_run(omega_hat, z_hat, u_prev, y, ts, l1, l2):
    """Vector form of :func:`eso_update` over channels, in place on ``omega_hat``/``z_hat``."""
    for i in range(omega_hat.shape[0]):
        omega_hat[i], z_hat[i] = eso_update(omega_hat[i], z_hat[i], u_prev[i], y[i], ts, l1, l2)


@njit(cache=True)
def torque_law(vc, wc, dvc, dwc, v, w, zv, zw, use_eso, kv, kw, m0, i0, b0, r0, tau_max):
    """Eq. 33 (as designed): τ = B0⁻¹M0(−K δ − ẑ + dû_c/dt), saturated per wheel.

    δ = Ω − û_c; B0⁻¹ = (r0/2)[[1, 1/b0], [1, −1/b0]].
    Returns (τR, τL, F_applied, T_applied, δ_v, δ_ω, saturated) with the applied body wrench
    B0·sat(τ) (N, N·m).
    """
    dv = v - vc
    dw = w - wc
    acc_v = -kv * dv + dvc
    acc_w = -kw * dw + dwc
    if use_eso:
        acc_v -= zv
        acc_w -= zw
    force = m0 * acc_v
    torque = i0 * acc_w
    tr = 0.5 * r0 * (force + torque / b0)
    tl = 0.5 * r0 * (force - torque / b0)
    sat = False
    if tr > tau_max:
        tr = tau_max
        sat = True
    elif tr < -tau_max:
        tr = -tau_max
        sat = True
    if tl > tau_max:
        tl = tau_max
        sat = True
    elif tl < -tau_max:
        tl = -tau_max
        sat = True
    fa = (tr + tl) / r0
    ta = b0 * (tr - tl) / r0
    return tr, tl, fa, ta, dv, dw, sat


@njit(cache=True)
def skid_measurement(x0, y0, th0, x1, y1, th1, ts):
    """Lateral body velocity over one period from two poses (m/s).

    μ_meas = h⊥(θ_m)·(p1 − p0)/Ts with the midpoint heading θ_m = θ0 + wrap(θ1 − θ0)/2 and
    h⊥(θ) = (−sin θ, cos θ). For constant (v, μ, ω) over the period it equals
    μ·sinc(ωTs/2) exactly (the forward motion projects to zero), i.e. μ to 1e-6 at
    ω = 0.5 rad/s, Ts = 0.01 s.
    """
    thm = th0 + 0.5 * wrap_angle_jit(th1 - th0)
    return (-math.sin(thm) * (x1 - x0) + math.cos(thm) * (y1 - y0)) / ts


@njit(cache=True)
def skid_offsets(mu_hat, lever, vr, wr, eps_v):
    """Equilibrium the EPKC is shifted to against a lateral skid μ̂ (docs/controller.md §2b).

    With the skid the cross-track error obeys ė2 = −ω e1 + v_r sin e3 − μ: it can be held
    by a heading (crab) offset when moving, or by an along-track offset e1 (the lever) when
    rotating. Given the lever e1*, the crab takes what is left, regularised at v_r → 0:

        s3 = sat((μ̂ + ω_r e1*) v_r / (v_r² + ε_v²), ±CRAB_SIN_MAX),   e3* = asin s3,
        r  = μ̂ + ω_r e1* − v_r s3        (the part neither offset holds, m/s).

    Returns (e3*, r).
    """
    s3 = (mu_hat + wr * lever) * vr / (vr * vr + eps_v * eps_v)
    if s3 > CRAB_SIN_MAX:
        s3 = CRAB_SIN_MAX
    elif s3 < -CRAB_SIN_MAX:
        s3 = -CRAB_SIN_MAX
    return math.asin(s3), mu_hat + wr * lever - vr * s3


@njit(cache=True)
def lever_update(lever, residual, e2, vr, wr, gamma, beta, eps_v, k_l, ts):
    """Explicit-Euler step of the along-track lever e1* (m), clipped to ±LEVER_MAX.

        ė1* = −γ g ω_r (r − k_l e2) − β (1 − g q) e1*,
        g = ε_v²/(v_r² + ε_v²),   q = ω_r²/(ω_r² + LEVER_RATE_MIN²).

    The first term is gradient descent on g (r − k_l e2)²/2 (∂r/∂e1* = ω_r at v_r = 0): the
    lever grows only while the reference turns slowly (g ≈ 1 near v_r = 0; at speed the
    crab holds the skid and r is only its regularisation deficit), towards
    e1* = (k_l e2 − μ̂)/ω_r at v_r = 0 (rate γω_r²), which makes ė2 = −ω e1 − μ ≈ −k_l e2.
    The leak β acts where the lever is not the right tool (g q ≈ 0: moving, or not
    turning), so no offset outlives a turn in place.
    """
    gate = eps_v * eps_v / (vr * vr + eps_v * eps_v)
    turning = wr * wr / (wr * wr + LEVER_RATE_MIN * LEVER_RATE_MIN)
    lever = lever + ts * (-gamma * gate * wr * (residual - k_l * e2)
                          - beta * (1.0 - gate * turning) * lever)
    if lever > LEVER_MAX:
        return LEVER_MAX
    if lever < -LEVER_MAX:
        return -LEVER_MAX
    return lever


@njit(cache=True)
def skid_update(pose, e2, e3, vr, wr, params, state):
    """Skid observer and lever of one period; returns (e1*, e3*, e3 − e3* wrapped).

    μ̂ += a_μ (μ_meas − μ̂) from the previous and this pose (:func:`skid_measurement`);
    the offsets of :func:`skid_offsets` and the lever step of :func:`lever_update`. With
    a_μ = 0 the offsets are zero and e3 is returned as is. Reads the initialised flag
    state[6] (first step: μ̂ = e1* = 0) but does not set it.
    """
    ts = params[7]
    if state[6] == 0.0:
        state[16] = 0.0
        state[17] = 0.0
    else:
        meas = skid_measurement(state[13], state[14], state[15], pose[0], pose[1], pose[2], ts)
        state[16] += params[15] * (meas - state[16])
    state[13] = pose[0]
    state[14] = pose[1]
    state[15] = pose[2]
    lever = state[17]
    e3s = 0.0
    e3c = e3
    if params[15] > 0.0:
        e3s, residual = skid_offsets(state[16], lever, vr, wr, params[17])
        state[17] = lever_update(lever, residual, e2, vr, wr, params[16], params[18],
                                 params[17], params[19], ts)
        e3c = wrap_angle_jit(e3 - e3s)
    return lever, e3s, e3c


@njit(cache=True)
def controller_step(pose, omega, ref_pose, ref_vel, ref_acc, params, state, out) -> int:
    """One control period: skid offsets → EPKC → ESO updates → torque law; fills ``out``.

    The skid observer (:func:`skid_measurement`, first-order smoothing a_μ) gives μ̂; the
    EPKC regulates e to the skid equilibrium (e1*, e2 = 0, e3*) of :func:`skid_offsets`
    instead of 0, i.e. it sees (e1 − e1*, e2, e3 − e3*); the lever e1* then steps by
    :func:`lever_update`. With a_μ = 0 (``skid_observer_bandwidth`` 0) μ̂ = e1* = e3* = 0
    and the EPKC sees e itself: bit for bit the plain EPKC.

    Inputs are float64 arrays: pose (3,) in ``odom``, Ω (2,) wheel-derived, reference pose
    (3,), velocity (2,), acceleration (2,). Returns STATUS_OK, or STATUS_NON_FINITE (and
    touches neither ``state`` nor ``out``) when an input is NaN/inf.

    Details: docs/controller.md, "Code notes".
    """
    if not (all_finite_flat(pose) and all_finite_flat(omega) and all_finite_flat(ref_pose)
            and all_finite_flat(ref_vel) and all_finite_flat(ref_acc)):
        return STATUS_NON_FINITE
    v = omega[0]
    w = omega[1]
    e1, e2, e3 = body_error(pose[0], pose[1], pose[2], ref_pose[0], ref_pose[1], ref_pose[2])
    ts = params[7]
    l1 = params[13]
    l2 = params[14]
    vr = ref_vel[0]
    wr = ref_vel[1]
    lever, e3s, e3c = skid_update(pose, e2, e3, vr, wr, params, state)
    av = ref_acc[0]
    aw = ref_acc[1]
    vc, wc, dvc, dwc = epkc(e1 - lever, e2, e3c, vr, wr, av, aw, v, w,
                            params[0], params[1], params[2], params[3])
    if state[6] == 0.0:
        state[18] = av
        state[19] = aw
    else:
        state[18] += params[20] * (av - state[18])
        state[19] += params[20] * (aw - state[19])
    # the law's feed-forward: the same derivative with the low-passed acceleration ā (the
    # derivative is affine in the acceleration); the command observer keeps the exact one
    _, _, dvc_ff, dwc_ff = epkc(e1 - lever, e2, e3c, vr, wr, state[18], state[19], v, w,
                                params[0], params[1], params[2], params[3])
    if state[6] == 0.0:
        state[0] = v
        state[1] = w
        state[2] = 0.0
        state[3] = 0.0
        state[7] = vc
        state[8] = wc
        state[9] = 0.0
        state[10] = 0.0
        state[6] = 1.0
    else:
        state[0], state[2] = eso_update(state[0], state[2], state[4], v, ts, l1, l2)
        state[1], state[3] = eso_update(state[1], state[3], state[5], w, ts, l1, l2)
        # command observer: û_c driven by the analytic derivative (trapezoid over the period)
        state[7], state[9] = eso_update(state[7], state[9], 0.5 * (state[11] + dvc), vc, ts,
                                        params[21], params[22])
        state[8], state[10] = eso_update(state[8], state[10], 0.5 * (state[12] + dwc), wc, ts,
                                         params[21], params[22])
    state[11] = dvc
    state[12] = dwc
    dvc = dvc_ff
    dwc = dwc_ff
    use_eso = params[6] != 0.0
    if use_eso:
        dvc += state[9]
        dwc += state[10]
    m0 = params[9]
    i0 = params[10]
    tr, tl, fa, ta, dv, dw, sat = torque_law(
        vc, wc, dvc, dwc, v, w, state[2], state[3], use_eso, params[4], params[5],
        m0, i0, params[11], params[12], params[8])
    state[4] = fa / m0
    state[5] = ta / i0
    out[0] = tr
    out[1] = tl
    out[2] = vc
    out[3] = wc
    out[4] = m0 * state[2]
    out[5] = i0 * state[3]
    out[6] = dv
    out[7] = dw
    out[8] = 1.0 if sat else 0.0
    out[9] = dvc
    out[10] = dwc
    out[11] = e1
    out[12] = e2
    out[13] = e3
    out[14] = state[16]
    out[15] = lever
    out[16] = e3s
    return STATUS_OK


@njit(cache=True)
def velocity_command_step(pose, omega, ref_pose, ref_vel, ref_acc, params, state, out) -> int:
    """One period of the kinematic controller alone (``output: cmd_vel``); fills ``out``.

    The same skid offsets (:func:`skid_update`) and EPKC (:func:`epkc`) as
    :func:`controller_step`, so û_c is the command that step computes from the same inputs;
    no ESO, command observer or torque law runs. ``out`` as :func:`controller_step`'s with
    τ = 0, M0·ẑ = 0, not saturated, and the analytic dû_c/dt in slots 9, 10. Returns
    STATUS_OK, or STATUS_NON_FINITE (touching neither ``state`` nor ``out``).
    """
    if not (all_finite_flat(pose) and all_finite_flat(omega) and all_finite_flat(ref_pose)
            and all_finite_flat(ref_vel) and all_finite_flat(ref_acc)):
        return STATUS_NON_FINITE
    e1, e2, e3 = body_error(pose[0], pose[1], pose[2], ref_pose[0], ref_pose[1], ref_pose[2])
    vr = ref_vel[0]
    wr = ref_vel[1]
    lever, e3s, e3c = skid_update(pose, e2, e3, vr, wr, params, state)
    state[6] = 1.0
    vc, wc, dvc, dwc = epkc(e1 - lever, e2, e3c, vr, wr, ref_acc[0], ref_acc[1], omega[0],
                            omega[1], params[0], params[1], params[2], params[3])
    out[0] = 0.0
    out[1] = 0.0
    out[2] = vc
    out[3] = wc
    out[4] = 0.0
    out[5] = 0.0
    out[6] = omega[0] - vc
    out[7] = omega[1] - wc
    out[8] = 0.0
    out[9] = dvc
    out[10] = dwc
    out[11] = e1
    out[12] = e2
    out[13] = e3
    out[14] = state[16]
    out[15] = lever
    out[16] = e3s
    return STATUS_OK


def new_workspace() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zeroed (params, state, out) arrays of the kernel's layout."""
    return np.zeros(PARAM_SIZE), np.zeros(STATE_SIZE), np.zeros(OUT_SIZE)
