"""OCP kernels against a slow, obvious NumPy transcription and central finite differences.

The reference below is written from SPEC §3 directly: rollout by cumulative sums, the adjoint
by reverse cumulative sums, penalty terms as max(0, g + y/c)² over whole arrays.
"""

import math

import numpy as np
import pytest

from ppc_ros.model import VehicleParams
from ppc_ros.planning import PlannerSettings
from ppc_ros.planning import ocp_kernels as ok
from ppc_ros.planning.ocp_solve import next_penalty
from ppc_ros.planning.planner import NmpcPlanner


def reference_rollout(x0, u, dt):
    a = u.reshape(-1, 2)
    v = x0[3] + dt * np.concatenate([[0.0], np.cumsum(a[:, 0])])
    w = x0[4] + dt * np.concatenate([[0.0], np.cumsum(a[:, 1])])
    th = x0[2] + dt * np.concatenate([[0.0], np.cumsum(w[:-1])])
    x = x0[0] + dt * np.concatenate([[0.0], np.cumsum(v[:-1] * np.cos(th[:-1]))])
    y = x0[1] + dt * np.concatenate([[0.0], np.cumsum(v[:-1] * np.sin(th[:-1]))])
    return x, y, th, v, w


def reference_cost_grad(u, prob):
    """J(u) and ∇J(u): vectorised rollout (cumsum) and adjoint (reverse cumsum)."""
    s, x0, goal, obs_pred, obs_r, c, ymul = (prob[k] for k in
                                             ('s', 'x0', 'goal', 'pred', 'r', 'c', 'y'))
    n, dt = s.horizon, s.dt
    a = u.reshape(n, 2)
    x, y, th, v, w = reference_rollout(x0, u, dt)
    qx = np.r_[np.full(n, s.q_pose[0]), s.q_terminal_pose[0]]
    qy = np.r_[np.full(n, s.q_pose[1]), s.q_terminal_pose[1]]
    qt = np.r_[np.full(n, s.q_pose[2]), s.q_terminal_pose[2]]
    qv = np.r_[np.full(n, s.q_velocity[0]), s.q_terminal_velocity[0]]
    qw = np.r_[np.full(n, s.q_velocity[1]), s.q_terminal_velocity[1]]
    ex, ey, et = x - goal[0], y - goal[1], th - goal[2]
    # heading weight × w = σ²/(σ² + d²), d the distance to the goal
    sig2 = s.heading_weight_radius ** 2
    fade = sig2 / (sig2 + ex**2 + ey**2) if sig2 > 0 else np.ones(n + 1)
    heading = 2 * qt * (1 - np.cos(et))
    J = np.sum(qx * ex**2 + qy * ey**2 + fade * heading + qv * v**2 + qw * w**2)
    J += np.sum(s.r_accel[0] * a[:, 0] ** 2 + s.r_accel[1] * a[:, 1] ** 2)
    dfade = -2 * fade**2 / sig2 if sig2 > 0 else np.zeros(n + 1)  # ∂w/∂(d²)·2
    gx = 2 * qx * ex + heading * dfade * ex
    gy = 2 * qy * ey + heading * dfade * ey
    gt = 2 * qt * fade * np.sin(et)
    gv, gw = 2 * qv * v, 2 * qw * w

    def alm(g, yv, first=1):  # penalty and dP/dg, from stage `first` on
        e = np.maximum(0.0, g + yv / c)
        e[:first] = 0.0
        return 0.5 * c * e**2, c * e

    k = np.arange(n + 1)
    # relaxation by what braking cannot avoid: braking rollout |v_k| = max(|v_0| − k dt a, 0)
    vb = np.sign(x0[3]) * np.maximum(abs(x0[3]) - k * dt * s.a_v_max, 0.0)
    wb = np.sign(x0[4]) * np.maximum(abs(x0[4]) - k * dt * s.a_omega_max, 0.0)
    thb = x0[2] + dt * np.r_[0.0, np.cumsum(wb[:-1])]
    xb = x0[0] + dt * np.r_[0.0, np.cumsum(vb[:-1] * np.cos(thb[:-1]))]
    yb = x0[1] + dt * np.r_[0.0, np.cumsum(vb[:-1] * np.sin(thb[:-1]))]
    margin = s.clearance_margin
    v_lim = np.maximum(s.v_max, abs(x0[3]) - k * dt * s.a_v_max)
    w_lim = np.maximum(s.omega_max, abs(x0[4]) - k * dt * s.a_omega_max)
    p, d = alm(np.abs(v) - v_lim, ymul['v'])
    J += p.sum()
    gv = gv + d * np.sign(v)
    p, d = alm(np.abs(w) - w_lim, ymul['w'])
    J += p.sum()
    gw = gw + d * np.sign(w)
    tau = s.clearance_closing_time
    for h in range(obs_pred.shape[0]):
        dx, dy = x - obs_pred[h, :, 0], y - obs_pred[h, :, 1]
        dist = np.sqrt(dx**2 + dy**2 + 1e-12)
        e = max(0.0, s.robot_radius + obs_r[h, 2] + margin
                - math.hypot(xb[2] - obs_pred[h, 2, 0], yb[2] - obs_pred[h, 2, 1]))
        e = np.maximum(0.0, e - (k - 2) * dt * 0.5 * s.v_max)  # shrinks from stage 2 on
        # closing-speed margin τ·max(0, ċ), ċ = −u·(v(cos θ, sin θ) − ȯ), ȯ by differences
        ov = np.diff(obs_pred[h], axis=0) / dt
        ov = np.vstack([ov, ov[-1:]])
        ux, uy = dx / dist, dy / dist
        wx, wy = v * np.cos(th) - ov[:, 0], v * np.sin(th) - ov[:, 1]
        closing = -(ux * wx + uy * wy)
        # Huber-smoothed τ·max(0, ċ): ċ²/(2ε) below ε, ċ − ε/2 above
        eps = ok.CLOSING_SMOOTHING
        mc = tau * np.where(closing <= 0, 0.0,
                            np.where(closing < eps, closing**2 / (2 * eps), closing - eps / 2))
        on = tau * np.clip(closing / eps, 0.0, 1.0)
        # terminal stage: + s²/(2 a_v,max), the braking distance to stop closing
        sm = mc / tau
        mc[-1] += sm[-1] ** 2 / (2 * s.a_v_max)
        on[-1] += sm[-1] / s.a_v_max * np.clip(closing[-1] / eps, 0.0, 1.0)
        p, d = alm(s.robot_radius + obs_r[h] + margin + mc - e - dist, ymul['obs'][h], first=2)
        J += p.sum()
        # ∂ċ/∂p from u = (p − o)/‖p − o‖, ∂ċ/∂θ, ∂ċ/∂v
        cx = -((1 - ux**2) * wx - ux * uy * wy) / dist
        cy = -(-ux * uy * wx + (1 - uy**2) * wy) / dist
        ct = v * (ux * np.sin(th) - uy * np.cos(th))
        cv = -(ux * np.cos(th) + uy * np.sin(th))
        gx, gy = gx + d * (on * cx - ux), gy + d * (on * cy - uy)
        gt, gv = gt + d * on * ct, gv + d * on * cv
    xmin, xmax, ymin, ymax = s.workspace
    rr = s.robot_radius
    for g, gb, sign, target in ((xmin + rr - x, xmin + rr - xb, -1, 'x'),
                                (x - xmax + rr, xb - xmax + rr, 1, 'x'),
                                (ymin + rr - y, ymin + rr - yb, -1, 'y'),
                                (y - ymax + rr, yb - ymax + rr, 1, 'y')):
        p, d = alm(g - np.maximum(gb, 0.0), np.zeros(n + 1), first=2)
        J += p.sum()
        if target == 'x':
            gx = gx + sign * d
        else:
            gy = gy + sign * d
    # wheel torques in acceleration units 2τ/(r m_e), stages 0..N−1, from M ν̇ + H1 ν = B τ:
    # F = m_e a_v − m d ω², T = I_e a_ω + m d ω v, τ_R,L = (r/2)(F ± T/b)
    ga = np.zeros((n, 2))
    if s.torque_limit > 0.0:
        p_ = VehicleParams()
        me, md, ie, b, r = p_.effective_mass, p_.m * p_.d, p_.effective_inertia, p_.b, p_.r
        force = me * a[:, 0] - md * w[:-1] ** 2
        torque = ie * a[:, 1] + md * w[:-1] * v[:-1]
        scale = 2.0 / (r * me)
        lim = scale * s.torque_limit
        for side, yt in ((1.0, ymul['tau'][0]), (-1.0, ymul['tau'][1])):
            tw = scale * 0.5 * r * (force + side * torque / b)
            p, d = alm(np.abs(tw) - lim, yt, first=0)
            J += p.sum()
            d = d * np.sign(tw) * scale * 0.5 * r
            ga[:, 0] += d * me
            ga[:, 1] += d * side * ie / b
            gv = gv + np.r_[d * side * md * w[:-1] / b, 0.0]
            gw = gw + np.r_[d * (-2.0 * md * w[:-1] + side * md * v[:-1] / b), 0.0]
    # adjoint, stage by stage as reverse cumulative sums (λ_k for k = 1..N)
    lx = np.cumsum(gx[::-1])[::-1]
    ly = np.cumsum(gy[::-1])[::-1]
    lx_next, ly_next = np.r_[lx[1:], 0.0], np.r_[ly[1:], 0.0]
    lt = np.cumsum((gt + dt * v * (ly_next * np.cos(th) - lx_next * np.sin(th)))[::-1])[::-1]
    lv = np.cumsum((gv + dt * (lx_next * np.cos(th) + ly_next * np.sin(th)))[::-1])[::-1]
    lt_next = np.r_[lt[1:], 0.0]
    lw = np.cumsum((gw + dt * lt_next)[::-1])[::-1]
    grad = np.empty((n, 2))
    grad[:, 0] = 2 * s.r_accel[0] * a[:, 0] + dt * lv[1:] + ga[:, 0]
    grad[:, 1] = 2 * s.r_accel[1] * a[:, 1] + dt * lw[1:] + ga[:, 1]
    return J, grad.ravel()


def make_problem(n=15, seed=0, penalty=50.0, spread=0.0, torque=0.0):
    """Two obstacles, a workspace and random multipliers; torque: τ_lim (N·m), 0 = off."""
    rng = np.random.default_rng(seed)
    s = PlannerSettings(horizon=n, workspace=(-0.5, 2.0, -0.5, 3.0), prediction_spread=spread,
                        prediction_spread_max=0.12, torque_limit=torque)
    planner = NmpcPlanner(s)
    x0 = np.array([0.3, 0.2, 0.4, 0.44, 0.75])
    goal = np.array([3.0, 4.0, 2.5])
    # turn rates (sixth column) only widen the obstacles through the prediction spread
    obstacles = np.array([[0.7, 0.5, -0.1, 0.05, 0.2, 0.9], [1.0, 0.1, 0.0, 0.2, 0.3, -1.6]])
    data = planner._data.copy()
    data[ok.D_X0:ok.D_X0 + 5] = x0
    ok.set_goal(data, goal)
    buf = np.zeros((20, 6))
    buf[:2] = obstacles
    ok.predict_obstacles(buf, 2, data, False)
    ok.set_relaxation(data)
    data[ok.D_PENALTY] = penalty
    m = 2
    base = ok._multiplier_base(n, m)
    yv = rng.uniform(0, 2, n)
    yw = rng.uniform(0, 2, n)
    yo = rng.uniform(0, 2, (m, n))
    data[base:base + n] = yv
    data[base + n:base + 2 * n] = yw
    data[base + 6 * n:base + 6 * n + m * n] = yo.ravel()
    t = s.dt * np.arange(n + 1)
    pred = obstacles[:, None, 0:2] + obstacles[:, None, 2:4] * t[None, :, None]
    z = np.zeros((1,))
    # radius at stage k: r + min(κ|ω||v| t²/2, cap)
    growth = 0.5 * spread * np.abs(obstacles[:, 5]) * np.hypot(obstacles[:, 2], obstacles[:, 3])
    radius = obstacles[:, 4, None] + np.minimum(growth[:, None] * t[None, :] ** 2,
                                                s.prediction_spread_max)
    prob = {'s': s, 'x0': x0, 'goal': goal, 'pred': pred, 'r': radius, 'c': penalty,
            'y': {'v': np.r_[z, yv], 'w': np.r_[z, yw],
                  'obs': np.hstack([np.zeros((m, 1)), yo])}}
    u = rng.uniform(-1, 1, 2 * n) * np.tile([s.a_v_max, s.a_omega_max], n)
    yt = rng.uniform(0, 2, (2, n))  # right, left wheel torques (drawn last: same u as before)
    data[ok._torque_base(n, m):ok._torque_base(n, m) + 2 * n] = yt.ravel()
    prob['y']['tau'] = yt
    return data, prob, u


@pytest.mark.parametrize('seed, fast, spread, torque', [
    (0, False, 0.0, 0.0), (1, False, 0.0, 0.0), (2, True, 0.0, 0.0), (4, False, 3.0, 0.0),
    (5, False, 0.0, 6.0), (6, True, 0.0, 3.0), (2, True, 3.0, 8.0)])
def test_kernel_matches_numpy_reference(seed, fast, spread, torque):
    data, prob, u = make_problem(seed=seed, spread=spread, torque=torque)
    if spread:  # the spread is on and reaches its cap within the horizon
        assert np.ptp(prob['r'], axis=1).max() == pytest.approx(0.12)
    if fast:  # starting above the velocity limits: the braking envelope is active
        prob['x0'][3:5] = [0.9, -1.2]
        data[ok.D_X0 + 3:ok.D_X0 + 5] = [0.9, -1.2]
        ok.set_relaxation(data)
    work = np.zeros(ok.work_size(15))
    grad = np.zeros_like(u)
    f = ok.ocp_cost_grad(u, data, work, grad)
    f_ref, g_ref = reference_cost_grad(u, prob)
    assert f == pytest.approx(f_ref, rel=1e-12)
    np.testing.assert_allclose(grad, g_ref, rtol=1e-10, atol=1e-10 * np.abs(g_ref).max())
    assert ok.ocp_cost(u, data, work) == pytest.approx(f, rel=1e-13)
    # the instance has a relaxed obstacle (braking cannot leave its margin at stage 2)
    relax = data[ok._relax_base(15, 2):ok._relax_base(15, 2) + 4 * 16 + 2]
    assert relax[-2:].max() > 0.0
    # preconditioned cost: J(D·z) and D·∇J(D·z)
    ok.set_scaling(data)
    dsc = data[ok._scale_base(15, 2):ok._scale_base(15, 2) + 30]
    assert np.all(dsc > 0.0) and dsc.max() / dsc.min() > 5.0
    gz = np.zeros_like(u)
    fz = ok.ocp_cost_grad_z(u / dsc, data, work, gz)
    assert fz == pytest.approx(f_ref, rel=1e-12)
    np.testing.assert_allclose(gz, dsc * g_ref, rtol=1e-10, atol=1e-10 * np.abs(g_ref).max())
    assert ok.ocp_cost_z(u / dsc, data, work) == pytest.approx(f, rel=1e-12)


@pytest.mark.parametrize('seed, torque', [(0, 0.0), (3, 0.0), (0, 5.0), (3, 8.0)])
def test_gradient_matches_central_differences(seed, torque):
    data, prob, u = make_problem(seed=seed, penalty=200.0, torque=torque)
    u[0:6:2] = 2.0  # push v over v_max in the first stages
    work = np.zeros(ok.work_size(15))
    grad = np.zeros_like(u)
    ok.ocp_cost_grad(u, data, work, grad)
    # the instance must exercise the penalties it claims to test
    states = np.zeros((16, 5))
    assert ok.max_violation(u, data, states) > 0.05
    if torque:  # both wheels over the limit somewhere, and within it elsewhere
        tr, tl = np.array([ok._wheel_accels(*states[k, 3:5], *u[2 * k:2 * k + 2], data)
                           for k in range(15)]).T
        lim = data[ok.D_TORQUE]
        assert np.any(np.abs(tr) > lim) and np.any(np.abs(tl) > lim)
        assert np.any(np.abs(np.r_[tr, tl]) < lim - 0.05)
    x, y, _, v, w = reference_rollout(prob['x0'], u, 0.1)
    assert np.any(np.abs(v[1:]) > 0.45) and np.any(np.abs(w[1:]) > math.radians(45))
    clear = np.hypot(x[1:, None] - prob['pred'][:, 1:, 0].T, y[1:, None] - prob['pred'][:, 1:, 1].T)
    assert np.any(clear < 0.3 + prob['r'][:, 1:].T)
    h = 1e-6
    fd = np.empty_like(u)
    for i in range(u.size):
        e = np.zeros_like(u)
        e[i] = h
        fd[i] = (ok.ocp_cost(u + e, data, work) - ok.ocp_cost(u - e, data, work)) / (2 * h)
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6 * np.abs(grad).max())


def test_constant_turn_rate_prediction_is_a_circle():
    data = np.zeros(ok.data_size(10, 1))
    data[ok.D_N] = 10
    data[ok.D_DT] = 0.1
    obs = np.array([[1.0, 2.0, 0.5, 0.0, 0.2, 0.8]])
    ok.predict_obstacles(obs, 1, data, True)
    pred = data[ok.D_HEADER:ok.D_HEADER + 22].reshape(11, 2)
    # speed 0.5, turn rate 0.8 → radius 0.625 about (1, 2 + 0.625)
    np.testing.assert_allclose(np.hypot(pred[:, 0] - 1.0, pred[:, 1] - 2.625), 0.625,
                               atol=1e-12)
    t = 0.1 * np.arange(11)
    np.testing.assert_allclose(pred[:, 0], 1.0 + 0.625 * np.sin(0.8 * t), atol=1e-12)
    ok.predict_obstacles(obs, 1, data, False)
    pred = data[ok.D_HEADER:ok.D_HEADER + 22].reshape(11, 2)
    np.testing.assert_allclose(pred[:, 0], 1.0 + 0.5 * t, atol=1e-12)
    np.testing.assert_allclose(pred[:, 1], 2.0, atol=1e-12)


@pytest.mark.parametrize('seed, torque', [(0, 0.0), (1, 0.0), (2, 0.0), (0, 9.0)])
def test_violations_split_speed_and_position(seed, torque):
    data, prob, u = make_problem(n=15, seed=seed, torque=torque)
    s = prob['s']
    states = np.empty((s.horizon + 1, 5))
    u = u * 3.0  # large accelerations: speed limits and clearance both violated
    speed, position = ok.violations(u, data, states)
    assert max(speed, position) == pytest.approx(ok.max_violation(u, data, states), abs=1e-15)
    x, y, th, v, w = reference_rollout(prob['x0'], u, s.dt)
    v_lim = np.maximum(s.v_max, abs(prob['x0'][3]) - np.arange(16) * s.dt * s.a_v_max)
    w_lim = np.maximum(s.omega_max, abs(prob['x0'][4]) - np.arange(16) * s.dt * s.a_omega_max)
    expected = max(0.0, float(np.max(np.abs(v[1:]) - v_lim[1:])),
                   float(np.max(np.abs(w[1:]) - w_lim[1:])))
    if torque:  # the wheel torques (m/s², stages 0..N−1) count as a speed-type limit
        a = u.reshape(-1, 2)
        p = VehicleParams()
        force = p.effective_mass * a[:, 0] - p.m * p.d * w[:-1] ** 2
        moment = p.effective_inertia * a[:, 1] + p.m * p.d * w[:-1] * v[:-1]
        tau = 0.5 * p.r * np.abs(np.r_[force + moment / p.b, force - moment / p.b])
        excess = float(np.max(tau) - torque) * 2.0 / (p.r * p.effective_mass)
        assert excess > expected  # the torque is the largest violation of this instance
        expected = excess
    assert speed == pytest.approx(expected, abs=1e-12)


def test_torque_limit_zero_leaves_the_cost_and_violations_unchanged():
    data, _, u = make_problem(seed=3)
    on = data.copy()
    ok.set_torque_limit(on, 4.0, VehicleParams())
    work = np.zeros(ok.work_size(15))
    g_off, g_on = np.zeros_like(u), np.zeros_like(u)
    f_off = ok.ocp_cost_grad(u, data, work, g_off)
    f_on = ok.ocp_cost_grad(u, on, work, g_on)
    assert f_on > f_off and np.abs(g_on - g_off).max() > 1.0
    ok.set_torque_limit(on, 0.0, VehicleParams())
    assert ok.ocp_cost_grad(u, on, work, g_on) == f_off
    np.testing.assert_array_equal(g_on, g_off)


@pytest.mark.parametrize('shift', [1, 3, 15])
def test_shift_multipliers_shifts_every_series_and_repeats_the_last_stage(shift):
    n, m = 15, 2
    data, _, _ = make_problem(n=n)
    base = ok._multiplier_base(n, m)
    size = 8 * n + m * n
    data[base:base + size] = np.random.default_rng(shift).uniform(0, 5, size)
    block = data[base:base + size].copy()
    # per-stage series: |v|, |ω| (N each), walls (N × 4, stage-major), obstacles (M × N),
    # wheel torques (2 × N)
    t0 = 6 * n + m * n
    series = [block[:n, None], block[n:2 * n, None], block[2 * n:6 * n].reshape(n, 4)] \
        + [block[6 * n + h * n:6 * n + (h + 1) * n, None] for h in range(m)] \
        + [block[t0:t0 + n, None], block[t0 + n:t0 + 2 * n, None]]
    expected = []
    for a in series:
        keep = a[min(shift, n - 1):]
        expected.append(np.vstack([keep, np.repeat(a[-1:], n - keep.shape[0], axis=0)]))
    ok.shift_multipliers(data, shift)
    out = data[base:base + size]
    got = [out[:n, None], out[n:2 * n, None], out[2 * n:6 * n].reshape(n, 4)] \
        + [out[6 * n + h * n:6 * n + (h + 1) * n, None] for h in range(m)] \
        + [out[t0:t0 + n, None], out[t0 + n:t0 + 2 * n, None]]
    for g, e in zip(got, expected, strict=True):
        np.testing.assert_array_equal(g, e)


@pytest.mark.parametrize(('criterion', 'previous', 'expected'), [
    (0.5, 1.0, 1000.0),      # fell by less than 4x and above the tolerance: grow
    (0.2, 1.0, 100.0),       # fell by more than 4x: keep
    (5e-4, 6e-4, 100.0),     # stalled, but already within the tolerance: keep
    (0.5, math.inf, 100.0),  # first outer iteration: nothing to compare with
])
def test_next_penalty_grows_only_when_the_criterion_stalls_above_tolerance(
        criterion, previous, expected):
    assert next_penalty(100.0, criterion, previous, 1e-3, 10.0, 1e8) == expected


def test_next_penalty_is_bounded():
    assert next_penalty(5e7, 1.0, 1.0, 1e-3, 10.0, 1e8) == 1e8


def screened_problem(n, seed):
    """A planner data vector with 12 moving obstacles, some beside the rollout, most far."""
    rng = np.random.default_rng(seed)
    s = PlannerSettings(horizon=n, clearance_closing_time=1.0, a_v_max=1.0)
    planner = NmpcPlanner(s)
    data = planner._data.copy()
    data[ok.D_X0:ok.D_X0 + 5] = [0.0, 0.0, 0.6, 0.4, 0.2]
    ok.set_goal(data, np.array([4.0, 3.0, 0.0]))
    m = 12
    buf = np.zeros((20, 6))
    buf[:m, 0:2] = rng.uniform(-4.0, 6.0, (m, 2))
    buf[:3, 0:2] = [[0.5, 0.5], [1.2, 0.6], [0.3, 1.0]]  # where the rollout goes
    buf[:m, 2:4] = rng.uniform(-0.3, 0.3, (m, 2))
    buf[:m, 4] = 0.2
    ok.predict_obstacles(buf, m, data, False)
    ok.set_relaxation(data)
    ok.set_scaling(data)
    base = ok._multiplier_base(n, m)
    data[base + 6 * n:base + 6 * n + m * n] = rng.uniform(0.0, 50.0, m * n)
    data[ok.D_PENALTY] = 1e4
    u = rng.uniform(-0.5, 0.5, 2 * n)
    return data, u, m


@pytest.mark.parametrize('n, seed', [(19, 0), (50, 1), (9, 2), (2, 3)])
def test_obstacle_screen_leaves_cost_gradient_and_gauss_newton_step_unchanged(n, seed):
    from ppc_ros.planning.gauss_newton import gauss_newton_direction
    data, u, m = screened_problem(n, seed)
    work = np.zeros(ok.work_size(n))

    def evaluate(d):
        grad = np.zeros(2 * n)
        f = ok.ocp_cost_grad(u, d, work, grad)
        fc = ok.ocp_cost(u, d, work)
        z = u / d[ok._scale_base(n, m):ok._scale_base(n, m) + 2 * n]
        gz = np.zeros(2 * n)
        ok.ocp_cost_grad_z(z, d, work, gz)
        step = np.zeros(2 * n)
        big = np.full(2 * n, 1e9)
        gauss_newton_direction(z, gz, np.zeros(2 * n), -big, big, 1e-6, 1e-3, d, work, step)
        return f, fc, grad, step

    plain = evaluate(data.copy())
    screened = data.copy()
    ok.set_screening(screened)
    result = evaluate(screened)
    assert result[0] == plain[0] and result[1] == plain[1]  # bit for bit
    np.testing.assert_array_equal(result[2], plain[2])
    np.testing.assert_array_equal(result[3], plain[3])
    # the instance exercises the screen: near obstacles listed, far ones left out
    sb = ok._screen_base(n, m)
    counts = screened[sb + 1:sb + 1 + ok._screen_blocks(n)]
    assert counts.min() < m and counts.max() > 0
    # the penalised terms are active somewhere, or the comparison would be vacuous
    assert ok.max_violation(u, data, np.zeros((n + 1, 5))) > 0.0
    # predict_obstacles switches the screen off again
    ok.predict_obstacles(np.zeros((20, 6)), m, screened, False)
    assert screened[sb] == 0.0


@pytest.mark.parametrize('penalty, update', [(1e4, True), (1e4, False), (0.0, False)])
def test_constraint_update_skips_far_obstacles_exactly(penalty, update):
    """Every constraint evaluated one by one (``_constraint``) gives the same result."""
    n = 19
    data, u, m = screened_problem(n, 4)
    states = np.zeros((n + 1, 5))
    ok.rollout(u, data, states)
    expected = data.copy()
    speed = position = crit = 0.0
    far = 0
    for k in range(1, n + 1):
        for j in range(6 + m if k >= 2 else 2):
            if 2 <= j < 6:
                continue  # no workspace
            g, iy = ok._constraint(k, n, m, j, *states[k], data)
            far += j >= 6 and g < -0.5
            if j < 2:
                speed = max(speed, g)
            else:
                position = max(position, g)
            ym = expected[iy]
            crit = max(crit, abs(max(g, -ym / penalty)) if penalty > 0.0 else max(g, 0.0))
            if update:
                expected[iy] = min(1e8, max(0.0, ym + penalty * g))
    assert far > 50  # most obstacle terms are far from the rollout
    got = ok.constraint_update(u, data, states, penalty, 1e8, update)
    assert got == (speed, position, crit)
    np.testing.assert_array_equal(data, expected)
