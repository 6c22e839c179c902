"""Compiled kernels of the planner's optimal control problem (SPEC §3, paper eqs. 7–10).

Reference robot (pure rolling), Euler step dt, state s = (x, y, θ, v, ω), input a = (a_v, a_ω):

    x⁺ = x + dt·v·cos θ,  y⁺ = y + dt·v·sin θ,  θ⁺ = θ + dt·ω,  v⁺ = v + dt·a_v,  ω⁺ = ω + dt·a_ω.

Cost over the decision u = (a_0, …, a_{N−1}) ∈ R^{2N} (a_k interleaved as u[2k], u[2k+1]):

    J(u) = Σ_{k=0}^{N−1} [ℓ(s_k; Q, Q̄) + a_kᵀ R a_k] + ℓ(s_N; Q_N, Q̄_N) + P_c(u),
    ℓ(s; Q, Q̄) = q_x (x − x_g)² + q_y (y − y_g)² + q_θ·2(1 − cos(θ − θ_g)) + q_v v² + q_ω ω²,

P_c the ALM terms of the constraints: |v|, |ω| limits, obstacle clearance (with the closing
margin), workspace walls and the wheel torques (:func:`_torque_terms`).
Details: docs/planner.md, "Code notes".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ppc_ros.geometry import wrap_angle_jit

INFEASIBLE = 4  # solve status after PANOC's (panoc_kernels) ones, see ocp_solve.solve_ocp

# ``data`` layout.
D_N, D_DT = 0, 1
D_X0 = 2  # x, y, θ, v, ω (5)
D_GOAL = 7  # x_g, y_g, θ_g (3)
D_Q = 10  # q_x, q_y, q_θ (3)
D_QV = 13  # q_v, q_ω (2)
D_R = 15  # r_v, r_ω (2)
D_QN = 17  # terminal q_x, q_y, q_θ (3)
D_QNV = 20  # terminal q_v, q_ω (2)
D_VMAX, D_WMAX, D_RADIUS = 22, 23, 24
D_HAS_WS = 25
D_WS = 26  # x_min, x_max, y_min, y_max (4)
D_PENALTY = 30
D_M = 31
D_AMAX = 32  # a_v_max, a_ω_max (2)
D_GCS = 34  # cos θ_g, sin θ_g (2), see set_goal
D_MARGIN = 36  # clearance margin (m) added to every obstacle's radius
D_CLOSING = 37  # closing-speed time τ (s): margin τ·max(0, closing speed)
D_HEADING_RADIUS = 38  # σ (m): heading weight × σ²/(σ² + d²), d the distance to the goal
D_SPREAD = 39  # κ: prediction spread factor (see _obstacle_radius)
D_SPREAD_MAX = 40  # cap of the prediction spread (m)
D_TORQUE = 41  # a_τ = 2τ_lim/(r·m_e) (m/s², 0 = off), then c1, c2, c3 of _wheel_accels (3)
D_HEADER = 45
# then M·(N+1)·2 predicted obstacle centres [(h·(N+1) + k)·2 + {0, 1}], then M radii,
# then M spread coefficients c_h (m/s²), then the ALM multipliers (see _multiplier_base).

# ``out`` entries of solve_ocp.
O_STATUS, O_ITERATIONS, O_RESIDUAL, O_COST, O_VIOLATION, O_PENALTY, O_OUTER = range(7)
N_OUT = 7

_DIST_EPS = 1e-12
CLOSING_SMOOTHING = 0.05  # m/s, ε of the smoothed closing-speed margin
SCREEN_BLOCK = 8  # stages per block of the obstacle screen (see screen_obstacles)
_SCREEN_SLACK = 1e-9  # relative and absolute (m) slack on the screen's bound: covers rounding


@njit(cache=True)
def set_goal(data, goal):
    """Write the goal (x_g, y_g, θ_g) and cos θ_g, sin θ_g into ``data``."""
    for i in range(3):
        data[D_GOAL + i] = goal[i]
    data[D_GCS] = math.cos(goal[2])
    data[D_GCS + 1] = math.sin(goal[2])


def work_size(horizon: int) -> int:
    """Length of ``work``: states (N+1)·5, cos/sin (N+1)·2, u = D·z (2N), then more.

    The Gauss–Newton direction's stage Hessians (N+1)·25, stage gradients (N+1)·5, feedback
    gains N·10 and feedforward terms N·2.
    """
    return 37 * (horizon + 1) + 14 * horizon


def data_size(horizon: int, max_obstacles: int) -> int:
    """Length of the ``data`` vector for N stages and up to M obstacles."""
    nb = _screen_blocks(horizon)
    return D_HEADER + max_obstacles * (horizon + 1) * 2 + 2 * max_obstacles \
        + 8 * horizon + max_obstacles * horizon + 4 * (horizon + 1) + max_obstacles \
        + 2 * horizon + 1 + nb * (1 + max_obstacles) + 3 * max_obstacles \
        + 4 * max_obstacles * nb


def set_torque_limit(data, limit: float, params) -> None:
    """Write the wheel-torque constraint of :func:`_wheel_accels` into ``data``.

    ``limit`` τ_lim (N·m, 0 = off) on each wheel of the vehicle ``params``
    (:class:`ppc_ros.model.VehicleParams`): a_τ = 2τ_lim/(r·m_e), c1 = m·d/m_e (m),
    c2 = I_e/(b·m_e) (m), c3 = m·d/(b·m_e).
    """
    me = params.effective_mass
    data[D_TORQUE] = 2.0 * limit / (params.r * me)
    data[D_TORQUE + 1] = params.first_moment / me
    data[D_TORQUE + 2] = params.effective_inertia / (params.b * me)
    data[D_TORQUE + 3] = params.first_moment / (params.b * me)


@njit(cache=True)
def _multiplier_base(n, m):
    """Index of the first ALM multiplier in ``data``.

    |v| and |ω| limits (N each), the four walls per stage (4N, stage-major), N per obstacle,
    then the wheel torques (N right, N left; see _torque_base).
    """
    return D_HEADER + m * (n + 1) * 2 + 2 * m


@njit(cache=True)
def _torque_base(n, m):
    """Index of the right wheel's torque multiplier of stage 0 (stage k: + k, left: + N + k)."""
    return _multiplier_base(n, m) + 6 * n + m * n


@njit(cache=True)
def _relax_base(n, m):
    """Index of the first relaxation in ``data``: 4 per stage (walls), then 1 per obstacle."""
    return _torque_base(n, m) + 2 * n


@njit(cache=True)
def _obstacle_radius(k, h, m, data):
    """Radius of obstacle h at stage k (m): r_h + min(c_h·t_k², spread cap), t_k = k·dt.

    c_h = κ·|ω_h|·|v_h|/2 bounds how far an obstacle turning at ω_h drifts from its
    constant-velocity prediction, |o(t) − (p + v t)| ≤ |ω||v| t²/2 (see predict_obstacles).
    """
    rad = D_HEADER + m * (int(data[D_N]) + 1) * 2
    t = k * data[D_DT]
    return data[rad + h] + min(data[rad + m + h] * t * t, data[D_SPREAD_MAX])


@njit(cache=True)
def _scale_base(n, m):
    """Index of the preconditioner D (2N, interleaved like u) in ``data``."""
    return _relax_base(n, m) + 4 * (n + 1) + m


@njit(cache=True)
def _screen_blocks(n):
    """Blocks of SCREEN_BLOCK stages that cover the clearance stages 2..N (0 for N < 2)."""
    return (n - 2) // SCREEN_BLOCK + 1 if n >= 2 else 0


@njit(cache=True)
def _screen_base(n, m):
    """Index of the obstacle screen in ``data`` (after the preconditioner).

    Layout: on/off flag; per block the count of listed obstacles, then per block M slots
    for their indices; per obstacle (r_robot + max_k r_h(k) + m_c, max_k ‖ȯ_h‖₁, max_k y_h,k);
    per obstacle and block the box (x_min, x_max, y_min, y_max) of its predicted centres.
    """
    return _scale_base(n, m) + 2 * n


@njit(cache=True)
def set_screening(data):
    """Fill the plan's bounds of the obstacle screen (see screen_obstacles) and switch it on.

    Depends on the predicted obstacles and the ALM multipliers: call again after either
    changes; ``predict_obstacles`` switches the screen off.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    nb = _screen_blocks(n)
    sb = _screen_base(n, m)
    ob = sb + 1 + nb * (1 + m)
    bx = ob + 3 * m
    stride = (n + 1) * 2
    yb = _multiplier_base(n, m) + 6 * n
    dt = data[D_DT]
    for h in range(m):
        data[ob + 3 * h] = data[D_RADIUS] + _obstacle_radius(n, h, m, data) + data[D_MARGIN]
        od = 0.0
        ym = 0.0
        for k in range(2, n + 1):
            j = D_HEADER + h * stride + k * 2
            od = max(od, (abs(data[j] - data[j - 2]) + abs(data[j + 1] - data[j - 1])) / dt)
            ym = max(ym, data[yb + h * n + k - 1])
        data[ob + 3 * h + 1] = od
        data[ob + 3 * h + 2] = ym
        for b in range(nb):
            k0 = 2 + b * SCREEN_BLOCK
            j = D_HEADER + h * stride + k0 * 2
            x0 = x1 = data[j]
            y0 = y1 = data[j + 1]
            for k in range(k0 + 1, min(n, k0 + SCREEN_BLOCK - 1) + 1):
                j = D_HEADER + h * stride + k * 2
                x0 = min(x0, data[j])
                x1 = max(x1, data[j])
                y0 = min(y0, data[j + 1])
                y1 = max(y1, data[j + 1])
            i = bx + 4 * (h * nb + b)
            data[i] = x0
            data[i + 1] = x1
            data[i + 2] = y0
            data[i + 3] = y1
    data[sb] = 1.0


@njit(cache=True)
def screen_obstacles(states, data, penalty):
    """List per block of stages the obstacles whose clearance term can be active (exact).

    For the rollout ``states`` (N+1, 5): obstacle h is left out of a block when the gap
    between the box of the block's stage positions and the box of h's predicted centres
    exceeds every stage's quick-exit reach in :func:`_state_terms`, bounded by
    r_robot + max r_h + m_c + max y_h/c + τ·s (+ s²/(2a) in the last block),
    s = max_block |v_k| + max ‖ȯ_h‖₁: those terms are skipped there anyway, so the cost,
    gradient and Gauss–Newton model are unchanged; O(N + M·N/SCREEN_BLOCK). No-op while
    the screen is off (:func:`set_screening`), without penalty or without obstacles.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    sb = _screen_base(n, m)
    if data[sb] <= 0.0 or penalty <= 0.0 or m == 0:
        return
    nb = _screen_blocks(n)
    ob = sb + 1 + nb * (1 + m)
    bx = ob + 3 * m
    inv_c = 1.0 / penalty
    tau = data[D_CLOSING]
    inv_a = 1.0 / data[D_AMAX]
    for b in range(nb):
        k0 = 2 + b * SCREEN_BLOCK
        k1 = min(n, k0 + SCREEN_BLOCK - 1)
        rx0 = rx1 = states[k0, 0]
        ry0 = ry1 = states[k0, 1]
        vm = abs(states[k0, 3])
        for k in range(k0 + 1, k1 + 1):
            rx0 = min(rx0, states[k, 0])
            rx1 = max(rx1, states[k, 0])
            ry0 = min(ry0, states[k, 1])
            ry1 = max(ry1, states[k, 1])
            vm = max(vm, abs(states[k, 3]))
        count = 0
        for h in range(m):
            reach = data[ob + 3 * h] + data[ob + 3 * h + 2] * inv_c
            if tau > 0.0:
                sp = vm + data[ob + 3 * h + 1]
                reach += tau * sp
                if k1 == n:
                    reach += 0.5 * sp * sp * inv_a
            if reach <= 0.0:
                continue
            i = bx + 4 * (h * nb + b)
            gx = max(data[i] - rx1, rx0 - data[i + 1], 0.0)
            gy = max(data[i + 2] - ry1, ry0 - data[i + 3], 0.0)
            reach = reach * (1.0 + _SCREEN_SLACK) + _SCREEN_SLACK
            if gx * gx + gy * gy > reach * reach:
                continue
            data[sb + 1 + nb + b * m + count] = h
            count += 1
        data[sb + 1 + b] = count


@njit(cache=True)
def _initial_state(data):
    """(x, y, θ, v, ω) of stage 0 from ``data``."""
    return data[D_X0], data[D_X0 + 1], data[D_X0 + 2], data[D_X0 + 3], data[D_X0 + 4]


@njit(cache=True)
def set_scaling(data):
    """Diagonal preconditioner u = D·z from the Gauss–Newton diagonal of J (O(N)).

    A change of a_k moves v_j (j > k) by dt and the position by ≈ dt²·(j − k − 1); a change
    of a_ω,k moves ω_j by dt, θ_j by ≈ dt²·(j − k − 1) and the position by
    ≈ v̂·dt³·(j − k − 1)(j − k)/2 (v̂ = max(|v_0|, v_max/2)). With L = N − k − 1 stages after
    stage k + 1 … N − 1 and q̂ = (q_x + q_y)/2,

        H_v,k = 2 r_v + 2dt²(q_v·L + q_v,N) + 2dt⁴(q̂·Σ_{i<L} i² + q̂_N·L²),
        H_ω,k = 2 r_ω + 2dt²(q_ω·L + q_ω,N) + 2dt⁴(q_θ·Σ i² + q_θ,N·L²)
                + 2 v̂² dt⁶ (q̂·Σ_{i<L} (i(i+1)/2)² + q̂_N·(L(L+1)/2)²),

    and D = 1/√H per component. The box on u is the box on z divided by D.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    dt = data[D_DT]
    dt2 = dt * dt
    dt4 = dt2 * dt2
    base = _scale_base(n, m)
    qp = 0.5 * (data[D_Q] + data[D_Q + 1])
    qpn = 0.5 * (data[D_QN] + data[D_QN + 1])
    vh = max(abs(data[D_X0 + 3]), 0.5 * data[D_VMAX])
    s2 = 0.0  # Σ_{i<L} i²
    s4 = 0.0  # Σ_{i<L} (i(i+1)/2)²
    for k in range(n - 1, -1, -1):
        big_l = n - k - 1
        if big_l > 0:
            i = big_l - 1
            s2 += i * i
            s4 += (0.5 * i * (i + 1)) ** 2
        tl = 0.5 * big_l * (big_l + 1)
        hv = 2.0 * data[D_R] + 2.0 * dt2 * (data[D_QV] * big_l + data[D_QNV]) \
            + 2.0 * dt4 * (qp * s2 + qpn * big_l * big_l)
        hw = 2.0 * data[D_R + 1] + 2.0 * dt2 * (data[D_QV + 1] * big_l + data[D_QNV + 1]) \
            + 2.0 * dt4 * (data[D_Q + 2] * s2 + data[D_QN + 2] * big_l * big_l) \
            + 2.0 * vh * vh * dt4 * dt2 * (qp * s4 + qpn * tl * tl)
        data[base + 2 * k] = 1.0 / math.sqrt(max(hv, 1e-12))
        data[base + 2 * k + 1] = 1.0 / math.sqrt(max(hw, 1e-12))


@njit(cache=True)
def _unscale(z, data, u):
    """u = D·z."""
    n = int(data[D_N])
    base = _scale_base(n, int(data[D_M]))
    for i in range(2 * n):
        u[i] = data[base + i] * z[i]


@njit(cache=True)
def ocp_cost_z(z, data, work):
    """J(D·z) (the preconditioned cost PANOC minimises)."""
    n = int(data[D_N])
    u = work[7 * (n + 1): 7 * (n + 1) + 2 * n]
    _unscale(z, data, u)
    return _cost(u, data, data[D_PENALTY], work)


@njit(cache=True)
def ocp_cost_grad_z(z, data, work, grad):
    """J(D·z) and its gradient D·∇J(D·z)."""
    n = int(data[D_N])
    u = work[7 * (n + 1): 7 * (n + 1) + 2 * n]
    _unscale(z, data, u)
    f = ocp_cost_grad(u, data, work, grad)
    base = _scale_base(n, int(data[D_M]))
    for i in range(2 * n):
        grad[i] *= data[base + i]
    return f


@njit(cache=True)
def _closing_margin(k, n, j, dx, dy, dist, cth, sth, v, data):
    """τ·s(ċ) (+ s(ċ)²/(2·a_v,max) at k = N) and its gradient (x, y, θ, v); s = Huber max(0, ·).

    ċ is the speed the robot closes on obstacle h.

    ċ = −u·(v(cos θ, sin θ) − ȯ_h(t_k)), u = (p − o_h)/‖p − o_h‖, ȯ_h by a finite difference
    of the predicted centres (index j of o_h(t_k) in ``data``).
    """
    tau = data[D_CLOSING]
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    dt = data[D_DT]
    if k < n:
        ovx = (data[j + 2] - data[j]) / dt
        ovy = (data[j + 3] - data[j + 1]) / dt
    else:
        ovx = (data[j] - data[j - 2]) / dt
        ovy = (data[j + 1] - data[j - 1]) / dt
    ux = dx / dist
    uy = dy / dist
    wx = v * cth - ovx
    wy = v * sth - ovy
    closing = -(ux * wx + uy * wy)
    if closing <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    # Huber-smoothed max(0, ċ): ċ²/(2ε) below ε, ċ − ε/2 above (C¹: a kink inside an active
    # penalty makes the gradient jump, which PANOC's Lipschitz estimate reads as L → ∞)
    eps = CLOSING_SMOOTHING
    if closing < eps:
        value = 0.5 * closing * closing / eps
        slope = closing / eps
    else:
        value = closing - 0.5 * eps
        slope = 1.0
    margin = tau * value
    ts = tau * slope
    if k == n:
        # terminal stage: also the distance braking at a_v,max needs to stop closing,
        # s²/(2a): a plan must end where the robot can still escape (recursive feasibility)
        inv_a = 1.0 / data[D_AMAX]
        margin += 0.5 * value * value * inv_a
        ts += value * inv_a * slope
    cx = -((1.0 - ux * ux) * wx - ux * uy * wy) / dist
    cy = -(-ux * uy * wx + (1.0 - uy * uy) * wy) / dist
    ct = v * (ux * sth - uy * cth)
    cv = -(ux * cth + uy * sth)
    return margin, ts * cx, ts * cy, ts * ct, ts * cv


@njit(cache=True)
def _obstacle_relaxation(e, k, data):
    """Relaxation of an obstacle's clearance at stage k ≥ 2: max(0, e − (k − 2)·dt·v_max/2).

    It shrinks along the horizon, so a plan starting inside an obstacle's margin must leave
    it (at v_max/2) instead of staying at the braking depth — a constant relaxation would
    ratchet the robot towards the obstacle tick after tick.
    """
    return max(0.0, e - (k - 2) * data[D_DT] * 0.5 * data[D_VMAX])


@njit(cache=True)
def set_relaxation(data):
    """Relax the position constraints by what braking cannot avoid (keeps the OCP feasible).

    Braking rollout from the initial state: |v_k| = max(|v_0| − k·dt·a_v,max, 0) (ω alike),
    Euler poses p_k^b. Walls: e_{k,w} = max(0, g_w(p_k^b)) per stage k (a robot pushed past
    a wall by skid may stay there, not go further). Obstacles: e_h = max(0, g_h(p_2^b)) at
    stage 2, the first stage an input reaches, shrinking by dt·v_max/2 per later stage (from
    inside an obstacle's margin the plan must leave it; see _obstacle_relaxation). Stage 1 is
    fixed by the
    initial state; with e = 0 (the usual case) the constraints are the plain ones.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    dt = data[D_DT]
    rr = data[D_RADIUS]
    base = _relax_base(n, m)
    x, y, th, v, om = _initial_state(data)
    stride = (n + 1) * 2
    for k in range(n + 1):
        if data[D_HAS_WS] > 0.0:
            data[base + 4 * k] = max(0.0, data[D_WS] + rr - x)
            data[base + 4 * k + 1] = max(0.0, x - data[D_WS + 1] + rr)
            data[base + 4 * k + 2] = max(0.0, data[D_WS + 2] + rr - y)
            data[base + 4 * k + 3] = max(0.0, y - data[D_WS + 3] + rr)
        else:
            for w in range(4):
                data[base + 4 * k + w] = 0.0
        if k == 2 or (k == n and n < 2):
            for h in range(m):
                j = D_HEADER + h * stride + min(k, n) * 2
                dist = math.sqrt((x - data[j]) ** 2 + (y - data[j + 1]) ** 2 + _DIST_EPS)
                data[base + 4 * (n + 1) + h] = max(0.0, rr + _obstacle_radius(min(k, n), h, m,
                                                                              data)
                                                   + data[D_MARGIN] - dist)
        x, y, th = x + dt * v * math.cos(th), y + dt * v * math.sin(th), th + dt * om
        sv = 1.0 if v > 0.0 else -1.0
        v = sv * max(abs(v) - dt * data[D_AMAX], 0.0)
        sw = 1.0 if om > 0.0 else -1.0
        om = sw * max(abs(om) - dt * data[D_AMAX + 1], 0.0)


@njit(cache=True)
def predict_obstacles(obstacles, count, data, use_turn_rate):
    """Write predicted obstacle centres o_h(k·dt), k = 0..N, and radii into ``data``.

    ``obstacles`` rows are (x, y, vx, vy, radius, turn_rate); constant velocity
    o(t) = p + v t, or with ``use_turn_rate`` and |ω| > 1e-9 a constant turn rate:
    the velocity vector rotates at ω, o(t) = p + (1/ω)·[sin ωt, cos ωt − 1; 1 − cos ωt, sin ωt]·v.
    """
    n = int(data[D_N])
    dt = data[D_DT]
    data[D_M] = count
    data[_screen_base(n, count)] = 0.0
    base = D_HEADER
    rad = D_HEADER + count * (n + 1) * 2
    for h in range(count):
        px = obstacles[h, 0]
        py = obstacles[h, 1]
        vx = obstacles[h, 2]
        vy = obstacles[h, 3]
        w = obstacles[h, 5] if use_turn_rate else 0.0
        for k in range(n + 1):
            t = k * dt
            if abs(w) > 1e-9:
                s = math.sin(w * t)
                c = math.cos(w * t)
                ox = px + (s * vx + (c - 1.0) * vy) / w
                oy = py + ((1.0 - c) * vx + s * vy) / w
            else:
                ox = px + vx * t
                oy = py + vy * t
            j = base + (h * (n + 1) + k) * 2
            data[j] = ox
            data[j + 1] = oy
        data[rad + h] = obstacles[h, 4]
        data[rad + count + h] = 0.5 * data[D_SPREAD] * abs(obstacles[h, 5]) \
            * math.sqrt(vx * vx + vy * vy)


@njit(cache=True)
def _speed_limit(k, data, i):
    """Velocity limit at stage k: max(v_max, |v_0| − k·dt·a_max) (i = 0: v, 1: ω).

    Above the limit at the start the robot cannot be back inside before braking at the
    acceleration limit, so the constraint follows that envelope down to the limit
    (the problem stays feasible; from a state within the limits it is the plain limit).
    """
    return max(data[D_VMAX + i], abs(data[D_X0 + 3 + i]) - k * data[D_DT] * data[D_AMAX + i])


@njit(cache=True)
def _alm_term(g, y, c, inv_c):
    """(c/2)·max(0, g + y/c)² and its derivative w.r.t. g (0, 0 when inactive); inv_c = 1/c."""
    e = g + y * inv_c
    if e > 0.0:
        return 0.5 * c * e * e, c * e
    return 0.0, 0.0


@njit(cache=True)
def _add_outer(hess, c, a0, a1, a2, a3):
    """hess[:4, :4] += c·a aᵀ, a = (a0, a1, a2, a3)."""
    a = (a0, a1, a2, a3)
    for i in range(4):
        ci = c * a[i]
        for j in range(4):
            hess[i, j] += ci * a[j]


@njit(cache=True)
def _wheel_accels(v, om, av, aw, data):
    """Wheel torques of stage k in acceleration units, 2τ/(r·m_e) = (τ̃_R, τ̃_L) (m/s²).

    From the plant's dynamics (docs/model.md, M2) without disturbances, F = m_e a_v − m d ω²,
    T = I_e a_ω + m d ω v, τ_R,L = (r/2)(F ± T/b):
    τ̃_R,L = a_v − c1 ω² ± (c2 a_ω + c3 ω v) (c1..c3 from set_torque_limit).
    """
    common = av - data[D_TORQUE + 1] * om * om
    diff = data[D_TORQUE + 2] * aw + data[D_TORQUE + 3] * om * v
    return common + diff, common - diff


@njit(cache=True)
def _torque_terms(k, n, v, om, av, aw, data, penalty, hess):
    """ALM terms of |τ̃_R,L| ≤ a_τ at stage k < N and their gradient (v, ω, a_v, a_ω).

    g = |τ̃| − a_τ per wheel (:func:`_wheel_accels`), off when a_τ = 0 or without penalty.
    With a (4, 4) ``hess`` (None: none) also adds c·∇τ̃ ∇τ̃ᵀ of every active wheel to it.
    """
    lim = data[D_TORQUE]
    if lim <= 0.0 or penalty <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    inv_c = 1.0 / penalty
    tb = _torque_base(n, int(data[D_M])) + k
    c1 = data[D_TORQUE + 1]
    c2 = data[D_TORQUE + 2]
    c3 = data[D_TORQUE + 3]
    tr, tl = _wheel_accels(v, om, av, aw, data)
    total = 0.0
    gv = 0.0
    gw = 0.0
    ga = 0.0
    gb = 0.0
    for w in range(2):
        side = 1.0 if w == 0 else -1.0
        tw = tr if w == 0 else tl
        p, dp = _alm_term(abs(tw) - lim, data[tb + w * n], penalty, inv_c)
        if dp > 0.0:
            total += p
            # ∇τ̃ w.r.t. (v, ω, a_v, a_ω)
            d0 = side * c3 * om
            d1 = -2.0 * c1 * om + side * c3 * v
            d3 = side * c2
            f = dp if tw > 0.0 else -dp
            gv += f * d0
            gw += f * d1
            ga += f
            gb += f * d3
            if hess is not None:
                _add_outer(hess, penalty, d0, d1, 1.0, d3)
    return total, gv, gw, ga, gb


@njit(cache=True)
def _state_terms(k, n, x, y, cth, sth, v, om, data, penalty, hess):
    """ℓ(s_k) + ALM terms at s_k and the gradient (x, y, θ, v, ω); terminal ℓ when k = n.

    With a (5, 5) ``hess`` (None: none; numba compiles each case on its own) also adds to it
    the Gauss–Newton Hessian of the terms w.r.t. s_k: diag(2q_x, 2q_y,
    2q_θ·w·max(cos(θ − θ_g), 0), 2q_v, 2q_ω) (the fading weight's cross terms left out)
    plus c·∇g ∇gᵀ for every active ALM term.
    """
    if k < n:
        qo = D_Q
        qvo = D_QV
    else:
        qo = D_QN
        qvo = D_QNV
    ex = x - data[D_GOAL]
    ey = y - data[D_GOAL + 1]
    # cos/sin of θ − θ_g from those of θ and θ_g (no extra trigonometric calls)
    ce = cth * data[D_GCS] + sth * data[D_GCS + 1]
    se = sth * data[D_GCS] - cth * data[D_GCS + 1]
    qx = data[qo]
    qy = data[qo + 1]
    qt = data[qo + 2]
    qv = data[qvo]
    qw = data[qvo + 1]
    gx = 2.0 * qx * ex
    gy = 2.0 * qy * ey
    # heading weight fading with the distance d to the goal, w = σ²/(σ² + d²): the heading
    # counts at the goal (the robot turns in place there), hardly on the way
    sig2 = data[D_HEADING_RADIUS] * data[D_HEADING_RADIUS]
    heading = 2.0 * qt * (1.0 - ce)
    gt = 2.0 * qt * se
    w = 1.0
    if sig2 > 0.0:
        den = 1.0 / (sig2 + ex * ex + ey * ey)
        w = sig2 * den
        gx -= 2.0 * heading * w * den * ex  # ∂w/∂e = −2·w·den·e
        gy -= 2.0 * heading * w * den * ey
        gt *= w
        heading *= w
    c = qx * ex * ex + qy * ey * ey + heading + qv * v * v + qw * om * om
    if hess is not None:
        hess[0, 0] += 2.0 * qx
        hess[1, 1] += 2.0 * qy
        hess[2, 2] += 2.0 * qt * max(ce, 0.0) * w
        hess[3, 3] += 2.0 * qv
        hess[4, 4] += 2.0 * qw
    gv = 2.0 * qv * v
    gw = 2.0 * qw * om
    if k >= 1 and penalty > 0.0:
        inv_c = 1.0 / penalty
        m = int(data[D_M])
        yb = _multiplier_base(n, m)
        sv = 1.0 if v > 0.0 else -1.0
        p, dp = _alm_term(abs(v) - _speed_limit(k, data, 0), data[yb + k - 1], penalty, inv_c)
        c += p
        gv += dp * sv
        if hess is not None and dp > 0.0:
            hess[3, 3] += penalty
        sw = 1.0 if om > 0.0 else -1.0
        p, dp = _alm_term(abs(om) - _speed_limit(k, data, 1), data[yb + n + k - 1], penalty,
                          inv_c)
        c += p
        gw += dp * sw
        if hess is not None and dp > 0.0:
            hess[4, 4] += penalty
        rr = data[D_RADIUS]
        stride = (n + 1) * 2
        yo = yb + 6 * n + k - 1
        eb = _relax_base(n, m)
        eo = eb + 4 * (n + 1)
        tau = data[D_CLOSING]
        jo = 2 if k < n else -2  # neighbour centre for the obstacle velocity (see below)
        # the obstacles screen_obstacles listed for this stage's block (all when it is off)
        sc = _screen_base(n, m)
        screened = data[sc] > 0.0
        blk = (k - 2) // SCREEN_BLOCK
        listed = sc + 1 + _screen_blocks(n) + blk * m
        count = (int(data[sc + 1 + blk]) if screened else m) if k >= 2 else 0
        for i in range(count):
            h = int(data[listed + i]) if screened else i
            j = D_HEADER + h * stride + k * 2
            dx = x - data[j]
            dy = y - data[j + 1]
            dist2 = dx * dx + dy * dy + _DIST_EPS
            # quick exit for a far obstacle: the term is inactive when the clearance plus the
            # largest possible closing margin, τ·s (+ s²/(2a) at stage N) with s = |v| + |ȯ|
            # ≥ ċ, plus y/c stays below the distance (the relaxation only lowers g)
            r_h = _obstacle_radius(k, h, m, data)
            reach = rr + r_h + data[D_MARGIN] + data[yo + h * n] * inv_c
            if tau > 0.0:
                sp = abs(v) + (abs(data[j + jo] - data[j]) + abs(data[j + jo + 1] - data[j + 1])) \
                    / data[D_DT]
                reach += tau * sp
                if k == n:
                    reach += 0.5 * sp * sp / data[D_AMAX]
            if reach <= 0.0 or dist2 > reach * reach:
                continue
            dist = math.sqrt(dist2)
            mc, mx, my, mt, mv = _closing_margin(k, n, j, dx, dy, dist, cth, sth, v, data)
            p, dp = _alm_term(rr + r_h + data[D_MARGIN] + mc
                              - _obstacle_relaxation(data[eo + h], k, data) - dist,
                              data[yo + h * n], penalty, inv_c)
            if dp > 0.0:
                c += p
                ax = mx - dx / dist
                ay = my - dy / dist
                gx += dp * ax
                gy += dp * ay
                gt += dp * mt
                gv += dp * mv
                if hess is not None:
                    _add_outer(hess, penalty, ax, ay, mt, mv)
        if data[D_HAS_WS] > 0.0 and k >= 2:
            yw = yb + 2 * n + 4 * (k - 1)
            ew = eb + 4 * k
            p, dp = _alm_term(data[D_WS] + rr - x - data[ew], data[yw], penalty, inv_c)
            c += p
            gx -= dp
            if hess is not None and dp > 0.0:
                hess[0, 0] += penalty
            p, dp = _alm_term(x - data[D_WS + 1] + rr - data[ew + 1], data[yw + 1], penalty,
                              inv_c)
            c += p
            gx += dp
            if hess is not None and dp > 0.0:
                hess[0, 0] += penalty
            p, dp = _alm_term(data[D_WS + 2] + rr - y - data[ew + 2], data[yw + 2], penalty,
                              inv_c)
            c += p
            gy -= dp
            if hess is not None and dp > 0.0:
                hess[1, 1] += penalty
            p, dp = _alm_term(y - data[D_WS + 3] + rr - data[ew + 3], data[yw + 3], penalty,
                              inv_c)
            c += p
            gy += dp
            if hess is not None and dp > 0.0:
                hess[1, 1] += penalty
    return c, gx, gy, gt, gv, gw


@njit(cache=True)
def _cost(u, data, penalty, work):
    """J(u) with the penalty at weight ``penalty``; the rollout goes to work[:7(N+1)]."""
    n = int(data[D_N])
    states = work[: 5 * (n + 1)].reshape((n + 1, 5))
    cs = work[5 * (n + 1): 7 * (n + 1)].reshape((n + 1, 2))
    _rollout_cs(u, data, states, cs)
    screen_obstacles(states, data, penalty)
    rv = data[D_R]
    rw = data[D_R + 1]
    total = 0.0
    for k in range(n):
        c, _, _, _, _, _ = _state_terms(k, n, states[k, 0], states[k, 1], cs[k, 0], cs[k, 1],
                                        states[k, 3], states[k, 4], data, penalty, None)
        av = u[2 * k]
        aw = u[2 * k + 1]
        ct, _, _, _, _ = _torque_terms(k, n, states[k, 3], states[k, 4], av, aw, data,
                                       penalty, None)
        total += c + ct + rv * av * av + rw * aw * aw
    c, _, _, _, _, _ = _state_terms(n, n, states[n, 0], states[n, 1], cs[n, 0], cs[n, 1],
                                    states[n, 3], states[n, 4], data, penalty, None)
    return total + c


@njit(cache=True)
def ocp_cost_no_penalty(u, data):
    """J(u) of eq. 9 without the penalty terms."""
    return _cost(u, data, 0.0, np.empty(7 * (int(data[D_N]) + 1)))


@njit(cache=True)
def ocp_cost(u, data, work):
    """J(u) including the penalty at weight data[D_PENALTY]; ``work`` ≥ 7(N+1) floats."""
    return _cost(u, data, data[D_PENALTY], work)


@njit(cache=True)
def _rollout_cs(u, data, states, cs):
    """Euler rollout into ``states`` (N+1, 5) and cos θ_k, sin θ_k into ``cs`` (N+1, 2)."""
    n = int(data[D_N])
    dt = data[D_DT]
    for i in range(5):
        states[0, i] = data[D_X0 + i]
    for k in range(n):
        x, y, th, v, om = states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4]
        c = math.cos(th)
        s = math.sin(th)
        cs[k, 0] = c
        cs[k, 1] = s
        states[k + 1, 0] = x + dt * v * c
        states[k + 1, 1] = y + dt * v * s
        states[k + 1, 2] = th + dt * om
        states[k + 1, 3] = v + dt * u[2 * k]
        states[k + 1, 4] = om + dt * u[2 * k + 1]
    cs[n, 0] = math.cos(states[n, 2])
    cs[n, 1] = math.sin(states[n, 2])


@njit(cache=True)
def rollout(u, data, states):
    """Euler rollout of the reference robot into ``states`` (N+1, 5) = (x, y, θ, v, ω)."""
    n = int(data[D_N])
    dt = data[D_DT]
    for i in range(5):
        states[0, i] = data[D_X0 + i]
    for k in range(n):
        x, y, th, v, om = states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4]
        states[k + 1, 0] = x + dt * v * math.cos(th)
        states[k + 1, 1] = y + dt * v * math.sin(th)
        states[k + 1, 2] = th + dt * om
        states[k + 1, 3] = v + dt * u[2 * k]
        states[k + 1, 4] = om + dt * u[2 * k + 1]


@njit(cache=True)
def ocp_cost_grad(u, data, work, grad):
    """J(u) and ∇J(u) by the adjoint recursion; ``work`` holds ≥ work_size(N) floats."""
    n = int(data[D_N])
    dt = data[D_DT]
    penalty = data[D_PENALTY]
    rv = data[D_R]
    rw = data[D_R + 1]
    states = work[: 5 * (n + 1)].reshape((n + 1, 5))
    cs = work[5 * (n + 1): 7 * (n + 1)].reshape((n + 1, 2))
    _rollout_cs(u, data, states, cs)
    screen_obstacles(states, data, penalty)
    c, lx, ly, lt, lv, lw = _state_terms(n, n, states[n, 0], states[n, 1], cs[n, 0], cs[n, 1],
                                         states[n, 3], states[n, 4], data, penalty, None)
    total = c
    for k in range(n - 1, -1, -1):
        av = u[2 * k]
        aw = u[2 * k + 1]
        v = states[k, 3]
        om = states[k, 4]
        cq, qv, qw, qa, qb = _torque_terms(k, n, v, om, av, aw, data, penalty, None)
        grad[2 * k] = 2.0 * rv * av + dt * lv + qa
        grad[2 * k + 1] = 2.0 * rw * aw + dt * lw + qb
        ct = cs[k, 0]
        st = cs[k, 1]
        c, gx, gy, gt, gv, gw = _state_terms(k, n, states[k, 0], states[k, 1], ct, st, v,
                                             om, data, penalty, None)
        gv += qv
        gw += qw
        total += c + cq + rv * av * av + rw * aw * aw
        lx, ly, lt, lv, lw = (gx + lx, gy + ly, gt + lt + dt * v * (ly * ct - lx * st),
                              gv + lv + dt * (lx * ct + ly * st), gw + lw + dt * lt)
    return total


@njit(cache=True)
def _constraint(k, n, m, j, x, y, th, v, om, data):
    """Constraint j at stage k: g_j(s_k) (≤ 0 is feasible) and its multiplier index."""
    yb = _multiplier_base(n, m)
    rr = data[D_RADIUS]
    if j == 0:
        return abs(v) - _speed_limit(k, data, 0), yb + k - 1
    if j == 1:
        return abs(om) - _speed_limit(k, data, 1), yb + n + k - 1
    eb = _relax_base(n, m)
    if j < 6:
        w = j - 2
        yw = yb + 2 * n + 4 * (k - 1) + w
        e = data[eb + 4 * k + w]
        if w == 0:
            return data[D_WS] + rr - x - e, yw
        if w == 1:
            return x - data[D_WS + 1] + rr - e, yw
        if w == 2:
            return data[D_WS + 2] + rr - y - e, yw
        return y - data[D_WS + 3] + rr - e, yw
    h = j - 6
    stride = (n + 1) * 2
    i = D_HEADER + h * stride + k * 2
    dx = x - data[i]
    dy = y - data[i + 1]
    dist = math.sqrt(dx * dx + dy * dy + _DIST_EPS)
    mc, _, _, _, _ = _closing_margin(k, n, i, dx, dy, dist, math.cos(th), math.sin(th), v, data)
    return (rr + _obstacle_radius(k, h, m, data) + data[D_MARGIN] + mc
            - _obstacle_relaxation(data[eb + 4 * (n + 1) + h], k, data) - dist,
            yb + 6 * n + h * n + k - 1)


@njit(cache=True)
def _alm_update(g, iy, data, penalty, multiplier_max, update):
    """|max(g, −y/c)| of multiplier y = data[iy] (max(g, 0) at c = 0).

    With ``update`` also y ← min(y_max, max(0, y + c·g)).
    """
    ym = data[iy]
    r = abs(max(g, -ym / penalty)) if penalty > 0.0 else max(g, 0.0)
    if update:
        data[iy] = min(multiplier_max, max(0.0, ym + penalty * g))
    return r


@njit(cache=True)
def constraint_update(u, data, states, penalty, multiplier_max, update):
    """Roll out u; return (speed violation, position violation, ALM criterion).

    Updates the multipliers if ``update``. Violations = max_{k,j} max(0, g_j(s_k)) over the
    |v|, |ω| limits (m/s, rad/s) and the wheel torques (m/s², :func:`_torque_terms`; stages
    0..N−1), and over the clearance and workspace constraints (m). ALM
    criterion = max_{k,j} |max(g_j, −y_j/c)|
    (= ‖y⁺ − y‖∞/c: primal feasibility and complementarity). Multiplier update
    y⁺ = min(y_max, max(0, y + c·g)).
    """
    n = int(data[D_N])
    m = int(data[D_M])
    rollout(u, data, states)
    speed = 0.0
    position = 0.0
    crit = 0.0
    has_ws = data[D_HAS_WS] > 0.0
    stride = (n + 1) * 2
    yo = _multiplier_base(n, m) + 6 * n
    tau = data[D_CLOSING]
    for k in range(1, n + 1):
        x = states[k, 0]
        y = states[k, 1]
        v = states[k, 3]
        om = states[k, 4]
        jo = 2 if k < n else -2
        for j in range(6 + m if k >= 2 else 2):
            if 2 <= j < 6 and not has_ws:
                continue
            if j >= 6:
                # far obstacle: g < −y/c ≤ 0 without the sqrt and the closing margin, when
                # the distance exceeds r + r_h + m_c + τ·s (+ s²/(2a) at N) + y/c with
                # s = |v| + ‖ȯ‖₁ (as in _state_terms): criterion y/c, multiplier → 0
                h = j - 6
                iy = yo + h * n + k - 1
                ym = data[iy]
                i = D_HEADER + h * stride + k * 2
                reach = data[D_RADIUS] + _obstacle_radius(k, h, m, data) + data[D_MARGIN]
                if tau > 0.0:
                    sp = abs(v) + (abs(data[i + jo] - data[i])
                                   + abs(data[i + jo + 1] - data[i + 1])) / data[D_DT]
                    reach += tau * sp
                    if k == n:
                        reach += 0.5 * sp * sp / data[D_AMAX]
                if penalty > 0.0:
                    reach += ym / penalty
                reach = reach * (1.0 + _SCREEN_SLACK) + _SCREEN_SLACK
                dx = x - data[i]
                dy = y - data[i + 1]
                if reach > 0.0 and dx * dx + dy * dy > reach * reach:
                    if penalty > 0.0:
                        crit = max(crit, abs(-ym / penalty))
                    if update:
                        data[iy] = min(multiplier_max, max(0.0, ym if penalty <= 0.0 else 0.0))
                    continue
            g, iy = _constraint(k, n, m, j, x, y, states[k, 2], v, om, data)
            if j < 2:
                speed = max(speed, g)
            else:
                position = max(position, g)
            crit = max(crit, _alm_update(g, iy, data, penalty, multiplier_max, update))
    lim = data[D_TORQUE]
    if lim > 0.0:
        tb = _torque_base(n, m)
        for k in range(n):
            tr, tl = _wheel_accels(states[k, 3], states[k, 4], u[2 * k], u[2 * k + 1], data)
            for w in range(2):
                g = abs(tr if w == 0 else tl) - lim
                speed = max(speed, g)
                crit = max(crit, _alm_update(g, tb + w * n + k, data, penalty, multiplier_max,
                                             update))
    return speed, position, crit


@njit(cache=True)
def max_violation(u, data, states):
    """max over stages 1..N and constraints of max(0, g_j(s_k)) (m, m/s or rad/s)."""
    speed, position, _ = constraint_update(u, data, states, 0.0, 0.0, False)
    return max(speed, position)


@njit(cache=True)
def violations(u, data, states):
    """(speed, position) violations of u, stages 1..N: see :func:`constraint_update`."""
    speed, position, _ = constraint_update(u, data, states, 0.0, 0.0, False)
    return speed, position


@njit(cache=True)
def _shift_series(data, start, length, shift):
    """Shift data[start:start + length] down by ``shift``, repeating the last entry."""
    for k in range(length - shift):
        data[start + k] = data[start + k + shift]
    last = data[start + length - 1]
    for k in range(max(length - shift, 0), length):
        data[start + k] = last


@njit(cache=True)
def shift_multipliers(data, shift):
    """Shift every per-stage ALM multiplier series in ``data`` by ``shift`` stages (in place).

    The layout is the one of the last solve (N = data[D_N], M = data[D_M]): |v| and |ω|
    limits (N each), the four walls per stage (4N, stage-major), N per obstacle, then N per
    wheel torque; the freed tail repeats the last stage, as the warm-started inputs do.
    """
    n = int(data[D_N])
    m = int(data[D_M])
    yb = _multiplier_base(n, m)
    _shift_series(data, yb, n, shift)
    _shift_series(data, yb + n, n, shift)
    for k in range(n - shift):
        for w in range(4):
            data[yb + 2 * n + 4 * k + w] = data[yb + 2 * n + 4 * (k + shift) + w]
    for k in range(max(n - shift, 0), n):
        for w in range(4):
            data[yb + 2 * n + 4 * k + w] = data[yb + 2 * n + 4 * (n - 1) + w]
    for h in range(m):
        _shift_series(data, yb + 6 * n + h * n, n, shift)
    tb = _torque_base(n, m)
    _shift_series(data, tb, n, shift)
    _shift_series(data, tb + n, n, shift)


@njit(cache=True)
def pursuit_guess(data, u):
    """Cold-start guess: drive the reference robot to the goal, then turn (obstacle-blind).

    Per stage, from the Euler state: farther than 5 cm from the goal, steer at
    ω* = clip(2 α) (α the bearing error to the goal, driving forward or backward, whichever
    needs the smaller turn) and drive at v* = ±min(v_max, d, √(2·a_v,max·d))·max(0, cos α)
    (d the distance, m; gains in 1/s); at the goal v* = 0, ω* = clip(2·(θ_g − θ)). The
    accelerations (v* − v)/dt, (ω* − ω)/dt are clipped to the box. O(N).
    """
    n = int(data[D_N])
    dt = data[D_DT]
    x, y, th, v, om = _initial_state(data)
    vmax = data[D_VMAX]
    wmax = data[D_WMAX]
    av_max = data[D_AMAX]
    aw_max = data[D_AMAX + 1]
    for k in range(n):
        ex = data[D_GOAL] - x
        ey = data[D_GOAL + 1] - y
        d = math.sqrt(ex * ex + ey * ey)
        if d > 0.05:
            alpha = wrap_angle_jit(math.atan2(ey, ex) - th)
            direction = 1.0
            if abs(alpha) > 0.5 * math.pi:
                direction = -1.0
                alpha = wrap_angle_jit(alpha - math.pi)
            w_star = min(wmax, max(-wmax, 2.0 * alpha))
            v_star = direction * min(vmax, d, math.sqrt(2.0 * av_max * d)) \
                * max(0.0, math.cos(alpha))
        else:
            v_star = 0.0
            w_star = min(wmax, max(-wmax, 2.0 * wrap_angle_jit(data[D_GOAL + 2] - th)))
        av = min(av_max, max(-av_max, (v_star - v) / dt))
        aw = min(aw_max, max(-aw_max, (w_star - om) / dt))
        u[2 * k] = av
        u[2 * k + 1] = aw
        x, y, th = x + dt * v * math.cos(th), y + dt * v * math.sin(th), th + dt * om
        v += dt * av
        om += dt * aw
