"""Compiled kernels of the velocity-base plant (numba, no ROS): unicycle with slip, RK4 step.

The slip/skid profile and its motion scaling are the skid-slip plant's own kernels
(:mod:`ppc_ros.plant.plant_kernels`: ``disturbance_at``, ``body_velocity``, ``speed_scale``,
``yaw_scale``), so both plants apply the same η1, η2, μ at the same (t, ν).

Arrays passed in:

* ``limits`` (6,): ``[a_v, a_ω, v_max, ω_max, k, b]`` (m/s², rad/s², m/s, rad/s, 1/s, m):
  acceleration and speed limits, the base's velocity-loop bandwidth and the half track b
  (the yaw scale of M5 uses it).
* disturbance ``kind``, ``coef``, ``pwl_t``, ``pwl_v`` as for :mod:`ppc_ros.plant.plant_kernels`.
* ``state`` (6,): ``[t, x, y, θ, v, ω]`` (s, m, m, rad (unwrapped), m/s, rad/s), updated in
  place; (v, ω) = Ω is the wheel-derived velocity the base's own loop regulates.
* ``out``: ``plant_kernels.OUT_SIZE`` floats in the skid-slip plant's ``OUT_*`` layout.
"""

from __future__ import annotations

import math

from numba import njit

from ppc_ros.geometry import wrap_angle_jit
from ppc_ros.plant import plant_kernels as _pk

LIMITS_SIZE = 6
STATE_SIZE = 6



@njit(cache=True)
def track_rate(u, v, a_max, k):
    """Base velocity loop: v̇ = a_max·tanh(k (u − v)/a_max).

    Rate k (1/s) for small errors, |v̇| < a_max always; smooth, so RK4 keeps its order.
    """
    return a_max * math.tanh(k * (u - v) / a_max)


@njit(cache=True)
def _rhs(t, th, v, w, uv, uw, limits, kind, coef, pwl_t, pwl_v):
    """(ẋ, ẏ, θ̇, v̇, ω̇) of the unicycle with slip (docs/model.md, "Velocity base").

    ν = (ν1, ν2) solves ν + η(t, ν) = Ω (M3 inverted, :func:`plant_kernels.body_velocity`),
    μ = g(ν1) μp(t); Ẋ = S(θ)ν + ρ(θ, μ) (M1); Ω̇ = the base loop toward the command.
    """
    n1, n2 = _pk.body_velocity(t, v, w, limits[5], kind, coef, pwl_t, pwl_v)
    _, _, mup, _, _, _, _, _ = _pk.disturbance_at(t, kind, coef, pwl_t, pwl_v)
    g, _ = _pk.speed_scale(n1, coef)
    mu = g * mup
    c = math.cos(th)
    s = math.sin(th)
    return (
        c * n1 - s * mu,
        s * n1 + c * mu,
        n2,
        track_rate(uv, v, limits[0], limits[4]),
        track_rate(uw, w, limits[1], limits[4]),
    )


@njit(cache=True)
def _rk4(ta, tb, ea, eb, x, y, th, v, w, uv, uw, limits, kind, coef, pwl_t, pwl_v):
    """One classical RK4 step from ta to tb (profile at ``ea``/``eb`` for the end stages)."""
    h = tb - ta
    tm = ta + 0.5 * h
    a0, a1, a2, a3, a4 = _rhs(ea, th, v, w, uv, uw, limits, kind, coef, pwl_t, pwl_v)
    b0, b1, b2, b3, b4 = _rhs(tm, th + 0.5 * h * a2, v + 0.5 * h * a3, w + 0.5 * h * a4,
                              uv, uw, limits, kind, coef, pwl_t, pwl_v)
    c0, c1, c2, c3, c4 = _rhs(tm, th + 0.5 * h * b2, v + 0.5 * h * b3, w + 0.5 * h * b4,
                              uv, uw, limits, kind, coef, pwl_t, pwl_v)
    d0, d1, d2, d3, d4 = _rhs(eb, th + h * c2, v + h * c3, w + h * c4,
                              uv, uw, limits, kind, coef, pwl_t, pwl_v)
    q = h / 6.0
    return (
        x + q * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        y + q * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        th + q * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        v + q * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
        w + q * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
    )


@njit(cache=True)
def velocity_plant_step(state, cmd_v, cmd_w, t_end, n_sub, limits, kind, coef, pwl_t, pwl_v,
                        out):
    """Clip the command (v, ω) to the speed limits, integrate ``n_sub`` RK4 sub-steps.

    The command is held over the step (zero-order hold). As in
    :func:`plant_kernels.plant_step`, a sub-step that contains a PWL knot is split there (η
    has a kink at a knot). ``state`` is updated in place and ``out`` filled; with
    ``n_sub = 0`` only ``out`` is filled (used by reset).
    """
    uv = min(max(cmd_v, -limits[2]), limits[2])
    uw = min(max(cmd_w, -limits[3]), limits[3])
    t0 = state[0]
    x = state[1]
    y = state[2]
    th = state[3]
    v = state[4]
    w = state[5]
    if n_sub > 0:
        h = (t_end - t0) / n_sub
        tol = 1e-13 * max(1.0, abs(t_end))
        knot = _pk.next_knot(t0 - tol, kind, coef, pwl_t)
        ea = t0
        if knot <= t0 + tol:
            ea = knot + _pk.KNOT_OFFSET
            knot = _pk.next_knot(knot + tol, kind, coef, pwl_t)
        for i in range(n_sub):
            ta = t0 + i * h
            tb = t_end if i == n_sub - 1 else t0 + (i + 1) * h
            while knot < tb - tol:
                x, y, th, v, w = _rk4(ta, knot, ea, knot - _pk.KNOT_OFFSET, x, y, th, v, w,
                                      uv, uw, limits, kind, coef, pwl_t, pwl_v)
                ta = knot
                ea = knot + _pk.KNOT_OFFSET
                knot = _pk.next_knot(knot + tol, kind, coef, pwl_t)
            eb = tb
            ea_next = tb
            if knot <= tb + tol:
                eb = knot - _pk.KNOT_OFFSET
                ea_next = knot + _pk.KNOT_OFFSET
                knot = _pk.next_knot(knot + tol, kind, coef, pwl_t)
            x, y, th, v, w = _rk4(ta, tb, ea, eb, x, y, th, v, w, uv, uw, limits, kind, coef,
                                  pwl_t, pwl_v)
            ea = ea_next
        state[0] = t_end
    state[1] = x
    state[2] = y
    state[3] = th
    state[4] = v
    state[5] = w
    clipped = uv != cmd_v or uw != cmd_w
    fill_output(state, clipped, limits, kind, coef, pwl_t, pwl_v, out)


@njit(cache=True)
def fill_output(state, clipped, limits, kind, coef, pwl_t, pwl_v, out):
    """Write ``state``'s published quantities into ``out`` (``plant_kernels.OUT_*``).

    Pose (θ wrapped to [−π, π)), Ω = (v, ω), body twist (ν1, μ, ν2) and the applied slip
    (η1, η2, μ) as the skid-slip plant reports them. A velocity base has no wheel torques:
    applied torque and lumped disturbance are NaN, τd is zero; the saturated flag reports
    a command clipped at the speed limits.
    """
    t = state[0]
    v = state[4]
    w = state[5]
    b = limits[5]
    n1, n2 = _pk.body_velocity(t, v, w, b, kind, coef, pwl_t, pwl_v)
    eta1p, eta2p, mup, _, _, _, _, _ = _pk.disturbance_at(t, kind, coef, pwl_t, pwl_v)
    g, _ = _pk.speed_scale(n1, coef)
    sy, _, _ = _pk.yaw_scale(n1, n2, b, coef)
    mu = g * mup
    nan = math.nan
    out[_pk.OUT_T] = t
    out[_pk.OUT_POSE] = state[1]
    out[_pk.OUT_POSE + 1] = state[2]
    out[_pk.OUT_POSE + 2] = wrap_angle_jit(state[3])
    out[_pk.OUT_OMEGA] = v
    out[_pk.OUT_OMEGA + 1] = w
    out[_pk.OUT_TWIST] = n1
    out[_pk.OUT_TWIST + 1] = mu
    out[_pk.OUT_TWIST + 2] = n2
    out[_pk.OUT_TAU] = nan
    out[_pk.OUT_TAU + 1] = nan
    out[_pk.OUT_TAU_D] = 0.0
    out[_pk.OUT_TAU_D + 1] = 0.0
    out[_pk.OUT_LUMPED] = nan
    out[_pk.OUT_LUMPED + 1] = nan
    out[_pk.OUT_SLIP] = g * eta1p
    out[_pk.OUT_SLIP + 1] = sy * eta2p
    out[_pk.OUT_SLIP + 2] = mu
    out[_pk.OUT_SATURATED] = 1.0 if clipped else 0.0
