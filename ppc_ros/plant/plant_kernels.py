"""Compiled kernels of the plant (numba, no ROS): disturbance profiles and the RK4 step.

The kernels never see a dataclass: :class:`ppc_ros.plant.plant.Plant` and
:mod:`ppc_ros.plant.disturbance` own the settings and hand arrays and scalars in.

Arrays passed in:

* ``phys`` (7,): ``[m_e, I_e, m_s, m d, b, r, tau_max]`` (kg, kg·m², kg, kg·m, m, m, N·m).
* disturbance ``kind`` (int, one of the ``KIND_*`` constants), ``coef`` (8,), ``pwl_t``
  (K,), ``pwl_v`` (K, 3) — layout in :func:`disturbance_at`; ``coef[COEF_SCALING]`` is the
  slip scaling (``SCALING_*``) and ``coef[COEF_VREF]`` its reference speed v_ref (m/s), see
  :func:`speed_scale` and :func:`yaw_scale`.
* ``state`` (6,): ``[t, x, y, θ, ν1, ν2]`` (s, m, m, rad (unwrapped), m/s, rad/s), updated
  in place; ν = Ω − η is the body velocity.
* ``out`` (OUT_SIZE,): the published quantities, indices ``OUT_*``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ppc_ros.geometry import wrap_angle_jit

KIND_NONE = 0
KIND_PAPER = 1
KIND_PWL = 2
KIND_CONSTANT = 3

COEF_SIZE = 8
COEF_SCALING = 6  # coef slot of the slip scaling mode
COEF_VREF = 7  # coef slot of the reference speed v_ref (m/s)
SCALING_CONSTANT = 0  # [η1, η2, μ] = profile(t): the paper's literal model
SCALING_MOTION = 1  # profile(t) scaled by the body motion (docs/model.md, M5)
STATE_SIZE = 6
OUT_T = 0
OUT_POSE = 1  # x, y, θ wrapped to [−π, π)
OUT_OMEGA = 4  # Ω = ν + η (wheel-derived v, ω)
OUT_TWIST = 6  # vx = ν1, vy = μ, ωz = ν2 (base_link)
OUT_TAU = 9  # applied (saturated) τR, τL
OUT_TAU_D = 11  # τdR, τdL
OUT_LUMPED = 13  # lumped body wrench F, T
OUT_SLIP = 15  # η1, η2, μ
OUT_SATURATED = 18  # 1.0 if a commanded wheel torque exceeded tau_max
OUT_SIZE = 19


#: A stage at a PWL knot is evaluated this far (s) inside its sub-step, so it sees the
#: slope of that side whatever the rounding of t mod period (value error ≤ slope·1e-8).
KNOT_OFFSET = 1e-8


@njit(cache=True)
def disturbance_at(t, kind, coef, pwl_t, pwl_v):
    """Disturbance at time t (s).

    Returns ``(η1, η2, μ, τdR, τdL, η̇1, η̇2, μ̇)`` in m/s, rad/s, m/s, N·m, N·m, m/s²,
    rad/s², m/s². At a PWL knot the rates are the right derivative.

    ``coef`` layout per kind:

    * KIND_PAPER: ``[a, w, c, q, ...]``: η1 = a sin(w t), η2 = μ = a,
      τdR = c cos(q t), τdL = c sin(q t)  (paper §IV: a = 0.03, w = 0.2, c = 0.02, q = 0.4).
    * KIND_PWL: ``[_, _, c, q, P, ...]``: (η1, η2, μ) linear between the knots
      ``pwl_t`` / rows of ``pwl_v``, held outside them, repeated with period P when P > 0;
      τd as for KIND_PAPER.
    * KIND_CONSTANT: ``[η1, η2, μ, τdR, τdL, ...]``.
    * KIND_NONE: all zero.
    """
    if kind == KIND_PAPER or kind == KIND_PWL:
        c = coef[2]
        q = coef[3]
        tdr = c * math.cos(q * t)
        tdl = c * math.sin(q * t)
        if kind == KIND_PAPER:
            a = coef[0]
            w = coef[1]
            return (a * math.sin(w * t), a, a, tdr, tdl, a * w * math.cos(w * t), 0.0, 0.0)
        period = coef[4]
        s = t
        if period > 0.0:
            s = t - period * math.floor(t / period)
        n = pwl_t.shape[0]
        if s < pwl_t[0]:
            return (pwl_v[0, 0], pwl_v[0, 1], pwl_v[0, 2], tdr, tdl, 0.0, 0.0, 0.0)
        if s >= pwl_t[n - 1]:
            return (
                pwl_v[n - 1, 0], pwl_v[n - 1, 1], pwl_v[n - 1, 2], tdr, tdl, 0.0, 0.0, 0.0,
            )
        i = np.searchsorted(pwl_t, s, side='right') - 1
        span = pwl_t[i + 1] - pwl_t[i]
        ds = s - pwl_t[i]
        k0 = (pwl_v[i + 1, 0] - pwl_v[i, 0]) / span
        k1 = (pwl_v[i + 1, 1] - pwl_v[i, 1]) / span
        k2 = (pwl_v[i + 1, 2] - pwl_v[i, 2]) / span
        return (
            pwl_v[i, 0] + k0 * ds, pwl_v[i, 1] + k1 * ds, pwl_v[i, 2] + k2 * ds,
            tdr, tdl, k0, k1, k2,
        )
    if kind == KIND_CONSTANT:
        return (coef[0], coef[1], coef[2], coef[3], coef[4], 0.0, 0.0, 0.0)
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True)
def next_knot(t, kind, coef, pwl_t):
    """First time > t (s) where a PWL profile's slope may jump (knot or period wrap); inf else."""
    if kind != KIND_PWL:
        return math.inf
    period = coef[4]
    base = 0.0
    s = t
    if period > 0.0:
        base = period * math.floor(t / period)
        s = t - base
    i = np.searchsorted(pwl_t, s, side='right')
    if i < pwl_t.shape[0]:
        return base + pwl_t[i]
    if period > 0.0:
        return base + period
    return math.inf


@njit(cache=True)
def speed_scale(n1, coef):
    """g(ν1) and dg/dν1 (s/m) that multiply η1 and μ (docs/model.md, M5).

    Motion scaling: g = sign(ν1)·S(|ν1|/v_ref) with the smootherstep
    S(x) = 6x⁵ − 15x⁴ + 10x³ on [0, 1], 1 above: odd, C², zero at rest, ±1 at or above
    v_ref. Constant scaling: g = 1, dg/dν1 = 0.
    """
    if coef[COEF_SCALING] != SCALING_MOTION:
        return 1.0, 0.0
    v_ref = coef[COEF_VREF]
    x = abs(n1) / v_ref
    if x >= 1.0:
        return (1.0 if n1 > 0.0 else -1.0), 0.0
    big_s = min(x * x * x * (10.0 + x * (-15.0 + 6.0 * x)), 1.0)  # ≤ 1 after rounding
    dg = 30.0 * x * x * (1.0 - x) * (1.0 - x) / v_ref
    return (big_s if n1 >= 0.0 else -big_s), dg


@njit(cache=True)
def yaw_scale(n1, n2, b, coef):
    """s(ν) and ∂s/∂ν1 (s/m), ∂s/∂ν2 (s) that multiply η2 (docs/model.md, M5).

    Motion scaling: s = S(w/v_ref) with w = √(ν1² + b²ν2²) (m/s), the RMS of the two wheels'
    contact speeds ν1 ± bν2 over the ground; unsigned, zero at rest, 1 at or above v_ref.
    Constant scaling: s = 1 and zero derivatives.
    """
    if coef[COEF_SCALING] != SCALING_MOTION:
        return 1.0, 0.0, 0.0
    v_ref = coef[COEF_VREF]
    x = math.sqrt(n1 * n1 + b * b * n2 * n2) / v_ref
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    big_s = min(x * x * x * (10.0 + x * (-15.0 + 6.0 * x)), 1.0)  # ≤ 1 after rounding
    k = 30.0 * x * (1.0 - x) * (1.0 - x) / (v_ref * v_ref)  # S'(x)·(dx/dw)/w
    return big_s, k * n1, k * b * b * n2


@njit(cache=True)
def applied_slip(t, n1, n2, b, kind, coef, pwl_t, pwl_v):
    """Applied (η1, η2, μ) (m/s, rad/s, m/s) at time t (s) and body velocity ν (M5)."""
    eta1p, eta2p, mup, _, _, _, _, _ = disturbance_at(t, kind, coef, pwl_t, pwl_v)
    g, _ = speed_scale(n1, coef)
    s, _, _ = yaw_scale(n1, n2, b, coef)
    return g * eta1p, s * eta2p, g * mup


@njit(cache=True)
def body_velocity(t, v, w, b, kind, coef, pwl_t, pwl_v):
    """Body velocity ν with ν + η(t, ν) = Ω = (v, w) (m/s, rad/s): the inverse of (M3).

    Constant scaling: ν = Ω − η(t). Motion scaling: ν1 solves ν1 + g(ν1)η1p = v, then ν2
    solves ν2 + s(ν1, ν2)η2p = w, each by bisection on [Ω − |ηp|, Ω + |ηp|], which
    brackets a root because |g|, s ≤ 1.
    """
    eta1p, eta2p, _, _, _, _, _, _ = disturbance_at(t, kind, coef, pwl_t, pwl_v)
    if coef[COEF_SCALING] != SCALING_MOTION:
        return v - eta1p, w - eta2p
    lo = v - abs(eta1p)
    hi = v + abs(eta1p)
    n1 = v
    for _ in range(200):
        n1 = 0.5 * (lo + hi)
        f = n1 + speed_scale(n1, coef)[0] * eta1p - v
        if f == 0.0 or n1 == lo or n1 == hi:
            break
        if f < 0.0:
            lo = n1
        else:
            hi = n1
    lo = w - abs(eta2p)
    hi = w + abs(eta2p)
    n2 = w
    for _ in range(200):
        n2 = 0.5 * (lo + hi)
        f = n2 + yaw_scale(n1, n2, b, coef)[0] * eta2p - w
        if f == 0.0 or n2 == lo or n2 == hi:
            break
        if f < 0.0:
            lo = n2
        else:
            hi = n2
    return n1, n2


@njit(cache=True)
def _rhs(t, th, n1, n2, tr, tl, phys, kind, coef, pwl_t, pwl_v):
    """Right-hand side of the plant ODE (docs/model.md, eqs. M1–M2, M5).

    Ẋ = S(θ)ν + ρ(θ, μ);   M ν̇ = B(τ − τd) − H1(ν2)ν − h_skid,
    h_skid = [−m_s μ ν2, m d μ̇],  μ = g(ν1)μp(t),  μ̇ = g'(ν1)ν̇1 μp + g μ̇p.
    ν̇1 does not involve μ̇, so it is computed first and ν̇2 after it (explicit).
    """
    _, _, mup, tdr, tdl, _, _, mup_dot = disturbance_at(t, kind, coef, pwl_t, pwl_v)
    g, dg = speed_scale(n1, coef)
    mu = g * mup
    m_e = phys[0]
    i_e = phys[1]
    m_s = phys[2]
    md = phys[3]
    b = phys[4]
    r = phys[5]
    wr = tr - tdr
    wl = tl - tdl
    force = (wr + wl) / r
    torque = b * (wr - wl) / r
    c = math.cos(th)
    s = math.sin(th)
    n1_dot = (force + md * n2 * n2 + m_s * mu * n2) / m_e
    mu_dot = dg * n1_dot * mup + g * mup_dot
    return (
        c * n1 - s * mu,
        s * n1 + c * mu,
        n2,
        n1_dot,
        (torque - md * n2 * n1 - md * mu_dot) / i_e,
    )


@njit(cache=True)
def _rk4(ta, tb, ea, eb, x, y, th, n1, n2, tr, tl, phys, kind, coef, pwl_t, pwl_v):
    """One classical RK4 step from ta to tb.

    The first stage evaluates the disturbance at ``ea``, the last at ``eb``: ta and tb, or
    just inside the step when it starts or ends at a PWL knot (see :data:`KNOT_OFFSET`).
    """
    h = tb - ta
    tm = ta + 0.5 * h
    a0, a1, a2, a3, a4 = _rhs(ea, th, n1, n2, tr, tl, phys, kind, coef, pwl_t, pwl_v)
    b0, b1, b2, b3, b4 = _rhs(
        tm, th + 0.5 * h * a2, n1 + 0.5 * h * a3, n2 + 0.5 * h * a4,
        tr, tl, phys, kind, coef, pwl_t, pwl_v,
    )
    c0, c1, c2, c3, c4 = _rhs(
        tm, th + 0.5 * h * b2, n1 + 0.5 * h * b3, n2 + 0.5 * h * b4,
        tr, tl, phys, kind, coef, pwl_t, pwl_v,
    )
    d0, d1, d2, d3, d4 = _rhs(
        eb, th + h * c2, n1 + h * c3, n2 + h * c4,
        tr, tl, phys, kind, coef, pwl_t, pwl_v,
    )
    w = h / 6.0
    return (
        x + w * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        y + w * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        th + w * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        n1 + w * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
        n2 + w * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
    )


@njit(cache=True)
def plant_step(state, tau_r, tau_l, t_end, n_sub, phys, kind, coef, pwl_t, pwl_v, out):
    """Saturate (τR, τL), integrate ``n_sub`` RK4 sub-steps from ``state[0]`` to ``t_end``.

    The torque is held over the step (zero-order hold). A sub-step that contains a PWL
    knot is split there, so RK4 never straddles a jump of μ̇ (full order for every
    profile). ``state`` is updated in place and ``out`` filled; with ``n_sub = 0`` only
    ``out`` is filled (used by reset).
    """
    tmax = phys[6]
    tr = min(max(tau_r, -tmax), tmax)
    tl = min(max(tau_l, -tmax), tmax)
    t0 = state[0]
    x = state[1]
    y = state[2]
    th = state[3]
    n1 = state[4]
    n2 = state[5]
    if n_sub > 0:
        h = (t_end - t0) / n_sub
        tol = 1e-13 * max(1.0, abs(t_end))
        knot = next_knot(t0 - tol, kind, coef, pwl_t)
        ea = t0
        if knot <= t0 + tol:
            ea = knot + KNOT_OFFSET
            knot = next_knot(knot + tol, kind, coef, pwl_t)
        for i in range(n_sub):
            ta = t0 + i * h
            tb = t_end if i == n_sub - 1 else t0 + (i + 1) * h
            while knot < tb - tol:
                x, y, th, n1, n2 = _rk4(ta, knot, ea, knot - KNOT_OFFSET, x, y, th, n1, n2, tr,
                                        tl, phys, kind, coef, pwl_t, pwl_v)
                ta = knot
                ea = knot + KNOT_OFFSET
                knot = next_knot(knot + tol, kind, coef, pwl_t)
            eb = tb
            ea_next = tb
            if knot <= tb + tol:
                eb = knot - KNOT_OFFSET
                ea_next = knot + KNOT_OFFSET
                knot = next_knot(knot + tol, kind, coef, pwl_t)
            x, y, th, n1, n2 = _rk4(ta, tb, ea, eb, x, y, th, n1, n2, tr, tl, phys, kind,
                                    coef, pwl_t, pwl_v)
            ea = ea_next
        state[0] = t_end
    state[1] = x
    state[2] = y
    state[3] = th
    state[4] = n1
    state[5] = n2
    fill_output(state, tr, tl, abs(tau_r) > tmax or abs(tau_l) > tmax, phys, kind, coef,
                pwl_t, pwl_v, out)


@njit(cache=True)
def fill_output(state, tr, tl, saturated, phys, kind, coef, pwl_t, pwl_v, out):
    """Write the published quantities of ``state`` (applied torques tr, tl) into ``out``.

    Slip and skid are the applied (scaled, M5) values at the state's ν. Lumped disturbance
    (body wrench, N and N·m): M·Ω̇ − B·τ with Ω̇ = ν̇ + η̇, i.e.
    M η̇ − B τd − H1(ν2)ν − h_skid, with the total η̇ and μ̇ (which include g'(ν1)ν̇1 and
    ∇s·ν̇, so under motion scaling they depend on τ through ν̇).
    """
    t = state[0]
    th = state[3]
    n1 = state[4]
    n2 = state[5]
    eta1p, eta2p, mup, tdr, tdl, eta1p_dot, eta2p_dot, mup_dot = disturbance_at(
        t, kind, coef, pwl_t, pwl_v
    )
    m_e = phys[0]
    i_e = phys[1]
    m_s = phys[2]
    md = phys[3]
    b = phys[4]
    r = phys[5]
    g, dg = speed_scale(n1, coef)
    sy, ds1, ds2 = yaw_scale(n1, n2, b, coef)
    eta1 = g * eta1p
    eta2 = sy * eta2p
    mu = g * mup
    wr = tr - tdr
    wl = tl - tdl
    n1_dot = ((wr + wl) / r + md * n2 * n2 + m_s * mu * n2) / m_e
    mu_dot = dg * n1_dot * mup + g * mup_dot
    n2_dot = (b * (wr - wl) / r - md * n2 * n1 - md * mu_dot) / i_e
    eta1_dot = dg * n1_dot * eta1p + g * eta1p_dot
    eta2_dot = (ds1 * n1_dot + ds2 * n2_dot) * eta2p + sy * eta2p_dot
    out[OUT_T] = t
    out[OUT_POSE] = state[1]
    out[OUT_POSE + 1] = state[2]
    out[OUT_POSE + 2] = wrap_angle_jit(th)
    out[OUT_OMEGA] = n1 + eta1
    out[OUT_OMEGA + 1] = n2 + eta2
    out[OUT_TWIST] = n1
    out[OUT_TWIST + 1] = mu
    out[OUT_TWIST + 2] = n2
    out[OUT_TAU] = tr
    out[OUT_TAU + 1] = tl
    out[OUT_TAU_D] = tdr
    out[OUT_TAU_D + 1] = tdl
    out[OUT_LUMPED] = m_e * eta1_dot - (tdr + tdl) / r + md * n2 * n2 + m_s * mu * n2
    out[OUT_LUMPED + 1] = i_e * eta2_dot - b * (tdr - tdl) / r - md * n2 * n1 - md * mu_dot
    out[OUT_SLIP] = eta1
    out[OUT_SLIP + 1] = eta2
    out[OUT_SLIP + 2] = mu
    out[OUT_SATURATED] = 1.0 if saturated else 0.0
