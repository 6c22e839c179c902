"""General box-constrained PANOC against closed forms and scipy."""

import numpy as np
import pytest
from numba import njit
from scipy.optimize import minimize

from ppc_ros.planning.panoc import PanocSolver


@njit
def qp_cost(u, data, work):
    n = u.shape[0]
    H = data[:n * n].reshape((n, n))
    c = data[n * n:n * n + n]
    return 0.5 * u @ (H @ u) + c @ u


@njit
def qp_cost_grad(u, data, work, g):
    n = u.shape[0]
    H = data[:n * n].reshape((n, n))
    c = data[n * n:n * n + n]
    g[:] = H @ u + c
    return 0.5 * u @ (H @ u) + c @ u


@njit
def rosen_cost(u, data, work):
    s = 0.0
    for i in range(u.shape[0] - 1):
        s += 100.0 * (u[i + 1] - u[i] ** 2) ** 2 + (1.0 - u[i]) ** 2
    return s


@njit
def rosen_cost_grad(u, data, work, g):
    g[:] = 0.0
    s = 0.0
    for i in range(u.shape[0] - 1):
        a = u[i + 1] - u[i] ** 2
        s += 100.0 * a * a + (1.0 - u[i]) ** 2
        g[i] += -400.0 * a * u[i] - 2.0 * (1.0 - u[i])
        g[i + 1] += 200.0 * a
    return s


def random_qp(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.1 * np.eye(n)
    c = rng.normal(size=n) * 5.0
    return H, c


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_unconstrained_qp_matches_closed_form(seed):
    n = 12
    H, c = random_qp(n, seed)
    solver = PanocSolver(qp_cost, qp_cost_grad, n, tolerance=1e-9, max_iterations=5000)
    res = solver.solve(np.zeros(n), -np.inf, np.inf, np.concatenate([H.ravel(), c]))
    u_star = np.linalg.solve(H, -c)
    assert res.status == 'converged'
    np.testing.assert_allclose(res.u, u_star, atol=1e-6 * max(1.0, np.abs(u_star).max()))
    assert res.cost == pytest.approx(0.5 * c @ u_star, rel=1e-9)
    assert res.residual <= 1e-9


@njit
def qp_newton_direction(u, g, r, lo, hi, gamma, damping, data, work, d):
    """Semismooth Newton on the QP.

    d_i = −r_i where the projection clips, else (H + damping·I)_FF d_F = −g_F − H_FA d_A.
    """
    n = u.shape[0]
    H = data[:n * n].reshape((n, n))
    active = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        t = u[i] - gamma * g[i]
        active[i] = t <= lo[i] or t >= hi[i]
        if active[i]:
            d[i] = -r[i]
    free = np.where(~active)[0]
    if free.size:
        A = H[free][:, free] + damping * np.eye(free.size)
        rhs = -g[free]
        for j in range(n):
            if active[j]:
                rhs -= H[free, j] * d[j]
        d[free] = np.linalg.solve(A, rhs)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_box_qp_matches_scipy(seed):
    n = 20
    H, c = random_qp(n, seed)
    solver = PanocSolver(qp_cost, qp_cost_grad, n, tolerance=1e-9, max_iterations=5000)
    res = solver.solve(np.zeros(n), -1.0, 1.0, np.concatenate([H.ravel(), c]))
    ref = minimize(lambda u: 0.5 * u @ H @ u + c @ u, np.zeros(n), jac=lambda u: H @ u + c,
                   bounds=[(-1, 1)] * n, method='L-BFGS-B',
                   options={'ftol': 1e-15, 'gtol': 1e-12, 'maxiter': 10000})
    assert res.status == 'converged'
    assert np.any(np.abs(res.u) == 1.0)  # the box is active
    assert np.all(np.abs(res.u) <= 1.0)
    np.testing.assert_allclose(res.u, ref.x, atol=1e-6)
    assert res.cost <= ref.fun + 1e-9 * abs(ref.fun)
    # the same problem with a Newton-type direction: same answer, a handful of iterations
    newton = PanocSolver(qp_cost, qp_cost_grad, n, tolerance=1e-9, max_iterations=5000,
                         direction=qp_newton_direction)
    res_n = newton.solve(np.zeros(n), -1.0, 1.0, np.concatenate([H.ravel(), c]))
    assert res_n.status == 'converged'
    np.testing.assert_allclose(res_n.u, ref.x, atol=1e-6)
    assert res_n.iterations <= 25 < res.iterations


def test_box_rosenbrock_matches_scipy_lbfgsb():
    n = 10
    lo = np.full(n, -0.5)
    hi = np.r_[np.full(n - 3, 2.0), np.full(3, 0.7)]  # optimum at 1 cut off by the box
    solver = PanocSolver(rosen_cost, rosen_cost_grad, n, tolerance=1e-9, max_iterations=20000)
    res = solver.solve(np.zeros(n), lo, hi)

    def fg(u):
        g = np.zeros(n)
        return rosen_cost_grad(u, np.zeros(1), np.zeros(1), g), g

    ref = minimize(fg, np.zeros(n), jac=True, bounds=list(zip(lo, hi, strict=True)),
                   method='L-BFGS-B', options={'ftol': 1e-15, 'gtol': 1e-12, 'maxiter': 20000})
    assert res.status == 'converged'
    np.testing.assert_allclose(res.u, ref.x, atol=1e-5)
    assert res.cost == pytest.approx(ref.fun, rel=1e-7, abs=1e-10)
    assert np.all(res.u >= lo) and np.all(res.u <= hi)


def test_iteration_cap_and_time_budget_are_reported():
    n = 200
    solver = PanocSolver(rosen_cost, rosen_cost_grad, n, tolerance=1e-14, max_iterations=3)
    res = solver.solve(np.full(n, -0.4), -1.0, 2.0)
    assert res.status == 'max_iterations' and res.iterations == 3
    m = 400
    H, c = random_qp(m, 5)
    solver = PanocSolver(qp_cost, qp_cost_grad, m, tolerance=1e-300, max_iterations=10**9,
                         time_budget_s=0.01)
    solver.solve(np.zeros(m), -1.0, 1.0, np.concatenate([H.ravel(), c]))  # compile first
    res = solver.solve(np.zeros(m), -1.0, 1.0, np.concatenate([H.ravel(), c]))
    assert res.status == 'time_limit' and res.iterations > 0
    assert res.solve_time_s < 0.01 + 0.05  # at most one iteration past the deadline


def test_non_finite_cost_is_a_status_not_an_exception():
    n = 4
    H = np.eye(n)
    c = np.array([np.nan, 0.0, 0.0, 0.0])
    solver = PanocSolver(qp_cost, qp_cost_grad, n)
    res = solver.solve(np.zeros(n), -1.0, 1.0, np.concatenate([H.ravel(), c]))
    assert res.status == 'not_finite'
