"""The Gauss–Newton direction of the OCP against a dense solve and finite differences.

Truth here is independent of the Riccati recursion: state sensitivities by central
differences of the rollout, the dense Gauss–Newton Hessian H = 2R + Σ S_kᵀ W_k S_k solved
with numpy, and the stage Hessians W_k held against finite differences of the stage cost
and of the constraints.
"""

import math

import numpy as np
import pytest
from test_ocp_kernels import make_problem

from ppc_ros.model import VehicleParams
from ppc_ros.planning import PlannerSettings
from ppc_ros.planning import ocp_kernels as ok
from ppc_ros.planning.gauss_newton import gauss_newton_direction
from ppc_ros.planning.planner import NmpcPlanner

N = 15


def stage_hessian(k, state, data, penalty):
    hess = np.zeros((5, 5))
    x, y, th, v, w = state
    ok._state_terms(k, N, x, y, math.cos(th), math.sin(th), v, w, data, penalty, hess)
    return hess


def torque_hessian(k, state, u, data, penalty):
    hess = np.zeros((4, 4))
    ok._torque_terms(k, N, state[3], state[4], u[2 * k], u[2 * k + 1], data, penalty, hess)
    return hess


def dense_model(u, data):
    """D·H·D and the scaled gradient D·∇J, H the Gauss–Newton Hessian in u."""
    n2 = u.size
    states = np.empty((N + 1, 5))
    ok.rollout(u, data, states)
    sens = np.empty((N + 1, 5, n2))
    h = 1e-6
    for i in range(n2):
        e = np.zeros(n2)
        e[i] = h
        up, um = np.empty_like(states), np.empty_like(states)
        ok.rollout(u + e, data, up)
        ok.rollout(u - e, data, um)
        sens[:, :, i] = (up - um) / (2 * h)
    hess = np.diag(np.tile(2.0 * data[ok.D_R:ok.D_R + 2], N))
    for k in range(1, N + 1):
        hess += sens[k].T @ stage_hessian(k, states[k], data, data[ok.D_PENALTY]) @ sens[k]
    for k in range(N):  # wheel torques: Gauss–Newton Hessian in (v_k, ω_k, a_k)
        jac = np.zeros((4, n2))
        jac[0:2] = sens[k, 3:5]
        jac[2, 2 * k] = jac[3, 2 * k + 1] = 1.0
        hess += jac.T @ torque_hessian(k, states[k], u, data, data[ok.D_PENALTY]) @ jac
    dsc = data[ok._scale_base(N, 2):ok._scale_base(N, 2) + n2]
    grad = np.empty(n2)
    ok.ocp_cost_grad(u, data, np.zeros(ok.work_size(N)), grad)
    return dsc[:, None] * hess * dsc[None, :], dsc * grad, dsc


def active_instance(seed, torque=0.0):
    data, _, u = make_problem(n=N, seed=seed, penalty=300.0, torque=torque)
    u[0:6:2] = 2.0  # over v_max early: speed penalties active, obstacles close
    ok.set_scaling(data)
    states = np.empty((N + 1, 5))
    assert ok.max_violation(u, data, states) > 0.05
    return data, u


@pytest.mark.parametrize('seed, torque', [(0, 0.0), (3, 0.0), (0, 6.0), (3, 9.0)])
@pytest.mark.parametrize('damping', [0.0, 5.0])
def test_direction_solves_the_dense_gauss_newton_system(seed, torque, damping):
    data, u = active_instance(seed, torque)
    hz, gz, dsc = dense_model(u, data)
    z = u / dsc
    lo = np.tile([-3.0, -math.pi / 4], N) / dsc
    hi = -lo
    assert np.all((z > lo) & (z < hi))
    gamma = 1e-12  # no component clipped
    r = z - np.clip(z - gamma * gz, lo, hi)
    d = np.empty_like(z)
    gauss_newton_direction(z, gz, r, lo, hi, gamma, damping, data, np.zeros(ok.work_size(N)), d)
    expected = -np.linalg.solve(hz + damping * np.eye(z.size), gz)
    np.testing.assert_allclose(d, expected, rtol=1e-5, atol=1e-7 * np.abs(expected).max())
    assert d @ gz < 0.0  # a descent direction
    if torque:  # the torque terms are active and change the direction
        off = data.copy()
        ok.set_torque_limit(off, 0.0, VehicleParams())
        d_off = np.empty_like(z)
        gauss_newton_direction(z, gz, r, lo, hi, gamma, damping, off,
                               np.zeros(ok.work_size(N)), d_off)
        assert np.abs(d - d_off).max() > 0.1 * np.abs(d).max()


def test_clipped_components_go_to_the_bound_and_the_rest_solve_the_reduced_system():
    data, u = active_instance(1)
    hz, gz, dsc = dense_model(u, data)
    z = u / dsc
    lo = np.tile([-3.0, -math.pi / 4], N) / dsc
    hi = -lo
    gamma = 0.5 * np.median(np.minimum(z - lo, hi - z) / np.maximum(np.abs(gz), 1e-12))
    t = z - gamma * gz
    active = (t <= lo) | (t >= hi)
    assert 0 < active.sum() < z.size
    r = z - np.clip(t, lo, hi)
    d = np.empty_like(z)
    damping = 1.0
    gauss_newton_direction(z, gz, r, lo, hi, gamma, damping, data, np.zeros(ok.work_size(N)), d)
    free = ~active
    np.testing.assert_allclose(d[active], -r[active], rtol=1e-12)
    a = hz[np.ix_(free, free)] + damping * np.eye(free.sum())
    expected = np.linalg.solve(a, -gz[free] - hz[np.ix_(free, active)] @ d[active])
    np.testing.assert_allclose(d[free], expected, rtol=1e-5,
                               atol=1e-7 * np.abs(expected).max())


@pytest.mark.parametrize('component', [0, 1])
def test_one_clipped_input_of_a_stage_couples_to_the_free_one(component):
    """One input of the most coupled stage clips, by a large step.

    The other input of that stage must take the 2×2 block's cross term into account.
    """
    data, u = active_instance(2)
    hz, gz, dsc = dense_model(u, data)
    z = u / dsc
    cross = np.abs(hz[0::2, 1::2].diagonal()) / np.sqrt(hz[0::2, 0::2].diagonal()
                                                       * hz[1::2, 1::2].diagonal())
    i = 2 * int(np.argmax(cross[:-1])) + component
    assert cross.max() > 0.01
    gamma = 1.0
    lo, hi = np.full(z.size, -1e9), np.full(z.size, 1e9)
    # the bound halfway along the forward-backward step of component i
    if gz[i] > 0.0:
        lo[i] = z[i] - 0.5 * gamma * gz[i]
    else:
        hi[i] = z[i] - 0.5 * gamma * gz[i]
    t = z - gamma * gz
    r = z - np.clip(t, lo, hi)
    active = (t <= lo) | (t >= hi)
    assert np.flatnonzero(active).tolist() == [i]
    d = np.empty_like(z)
    gauss_newton_direction(z, gz, r, lo, hi, gamma, 1.0, data, np.zeros(ok.work_size(N)), d)
    free = ~active
    a = hz[np.ix_(free, free)] + np.eye(free.sum())
    expected = np.linalg.solve(a, -gz[free] - hz[np.ix_(free, active)] @ d[active])
    assert d[i] == pytest.approx(-r[i], rel=1e-12)
    np.testing.assert_allclose(d[free], expected, rtol=1e-6,
                               atol=1e-9 * np.abs(expected).max())


def test_stage_hessian_is_exact_for_the_cost_and_gauss_newton_for_each_active_term():
    s = PlannerSettings(horizon=N, workspace=(-0.5, 2.0, -0.5, 3.0), heading_weight_radius=0.0)
    planner = NmpcPlanner(s)
    data = planner._data.copy()
    data[ok.D_X0:ok.D_X0 + 5] = [0.3, 0.2, 0.4, 0.44, 0.75]
    ok.set_goal(data, np.array([1.0, 1.5, 0.9]))
    buf = np.zeros((20, 6))
    buf[:2] = [[0.7, 0.5, -0.1, 0.05, 0.2, 0.0], [1.0, 0.1, 0.0, 0.2, 0.3, 0.0]]
    ok.predict_obstacles(buf, 2, data, False)
    ok.set_relaxation(data)
    m = 2
    base = ok._multiplier_base(N, m)
    data[base:base + 6 * N + m * N] = 0.5
    k = 4
    # at the x_min wall, too fast in v and ω, inside obstacle 0's margin
    pred = data[ok.D_HEADER + k * 2:ok.D_HEADER + k * 2 + 2]
    state = np.array([pred[0] + 0.3, pred[1] + 0.2, 0.3, 0.6, -1.0])
    data[ok.D_WS] = state[0] - 0.2  # x_min + r − x > 0: the wall term is active
    c = 400.0

    def cost(st, penalty):
        x, y, th, v, w = st
        return ok._state_terms(k, N, x, y, math.cos(th), math.sin(th), v, w, data, penalty,
                               None)[0]

    def fd_hessian(f):
        h = 1e-4
        out = np.empty((5, 5))
        for i in range(5):
            for j in range(5):
                ei, ej = np.eye(5)[i] * h, np.eye(5)[j] * h
                out[i, j] = (f(state + ei + ej) - f(state + ei - ej) - f(state - ei + ej)
                             + f(state - ei - ej)) / (4 * h * h)
        return out

    # without penalty the stage cost is quadratic in x, y, v, ω and 2q_θ(1 − cos e) in θ
    np.testing.assert_allclose(stage_hessian(k, state, data, 0.0),
                               fd_hessian(lambda st: cost(st, 0.0)), atol=1e-5)
    # each active ALM term adds c·∇g ∇gᵀ (∇g by differences of the constraint itself)
    expected = stage_hessian(k, state, data, 0.0)
    terms = 0
    for j in range(6 + m):
        g, iy = ok._constraint(k, N, m, j, *state, data)
        if g + data[iy] / c <= 0.0:
            continue
        terms += 1
        grad = np.empty(5)
        for i in range(5):
            e = np.eye(5)[i] * 1e-7
            grad[i] = (ok._constraint(k, N, m, j, *(state + e), data)[0]
                       - ok._constraint(k, N, m, j, *(state - e), data)[0]) / 2e-7
        expected += c * np.outer(grad, grad)
    assert terms >= 4  # |v|, |ω|, the wall and the obstacle
    np.testing.assert_allclose(stage_hessian(k, state, data, c), expected, rtol=1e-6,
                               atol=1e-6 * c)


def test_torque_hessian_is_gauss_newton_of_each_active_wheel():
    """The torque terms' Hessian is c·∇τ̃ ∇τ̃ᵀ per active wheel, their gradient the ALM's.

    ∇τ̃ by central differences of the wheel torque itself.
    """
    data, _, _ = make_problem(n=N, seed=1, torque=5.0)
    c = 250.0
    lim = data[ok.D_TORQUE]
    counts = []
    for point in ([0.4, 0.7, 1.2, 0.6], [0.3, 0.4, -0.9, 0.1], [0.2, 0.1, 0.1, -0.05]):
        k = 3
        hess = np.zeros((4, 4))
        p, *grad = ok._torque_terms(k, N, *point, data, c, hess)
        expected = np.zeros((4, 4))
        fd_grad = np.zeros(4)
        active = 0
        for side in (0, 1):
            def wheel(q, side=side):
                return ok._wheel_accels(*q, data)[side]
            jac = np.empty(4)
            for i in range(4):
                e = np.eye(4)[i] * 1e-7
                jac[i] = (wheel(np.add(point, e)) - wheel(np.subtract(point, e))) / 2e-7
            y = data[ok._torque_base(N, 2) + side * N + k]
            excess = abs(wheel(point)) - lim + y / c
            if excess > 0.0:
                active += 1
                expected += c * np.outer(jac, jac)
                fd_grad += c * excess * np.sign(wheel(point)) * jac
        np.testing.assert_allclose(hess, expected, rtol=1e-6, atol=1e-6 * c)
        np.testing.assert_allclose(grad, fd_grad, rtol=1e-6, atol=1e-6)
        assert (p > 0.0) == (active > 0)
        counts.append(active)
    # one wheel over the limit, both (braking), none: no term, no curvature
    assert counts == [1, 2, 0]
