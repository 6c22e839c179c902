"""The planner's whole solve as one compiled call: ALM outer loop around PANOC (SPEC §3).

:func:`solve_ocp` predicts the obstacles, sets the relaxations and the preconditioner, runs
the augmented-Lagrangian loop around PANOC — with the Gauss–Newton direction of
:mod:`ppc_ros.planning.gauss_newton` or with L-BFGS — and rolls the result out.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ppc_ros.planning.clock import monotonic
from ppc_ros.planning.gauss_newton import gauss_newton_direction
from ppc_ros.planning.ocp_kernels import (
    D_N,
    D_PENALTY,
    INFEASIBLE,
    O_COST,
    O_ITERATIONS,
    O_OUTER,
    O_PENALTY,
    O_RESIDUAL,
    O_STATUS,
    O_VIOLATION,
    _cost,
    _scale_base,
    _screen_base,
    constraint_update,
    ocp_cost_grad_z,
    ocp_cost_z,
    predict_obstacles,
    rollout,
    set_relaxation,
    set_scaling,
    set_screening,
)
from ppc_ros.planning.panoc_kernels import (
    CONVERGED,
    INFO_ITERATIONS,
    INFO_RESIDUAL,
    MAX_ITERATIONS,
    N_INFO,
    NOT_FINITE,
    TIME_LIMIT,
    make_panoc,
)

INNER_TOL_START = 10.0  # the first inner solve stops at this × tol ...
INNER_TOL_DECAY = 0.1  # ... and each later one at this × the previous (down to tol)
RELATIVE_TOL = 0.1  # a solve cuts the warm start's residual by this factor ...
RELATIVE_TOL_FLOOR = 0.1  # ... but never below this × tol

# one PANOC per direction; numba compiles both into solve_ocp, which picks one per call
_panoc_lbfgs = make_panoc(ocp_cost_z, ocp_cost_grad_z, cache=True)
_panoc_gauss_newton = make_panoc(ocp_cost_z, ocp_cost_grad_z, cache=True,
                                 direction=gauss_newton_direction)


@njit(cache=True)
def next_penalty(c, criterion, previous, violation_tol, growth, penalty_max):
    """ALM penalty for the next outer iteration.

    c·growth (at most ``penalty_max``) when the criterion max_j |max(g_j, −y_j/c)| neither
    fell below a quarter of its previous value nor below ``violation_tol``, else c.

    Not growing once the criterion is within the tolerance: only the inner solve is left to
    finish then, and a stiffer c slows it (docs/planner.md, "Code notes").
    """
    if criterion > 0.25 * previous and criterion > violation_tol:
        return min(c * growth, penalty_max)
    return c


@njit(cache=True)
def solve_ocp(u, lo, hi, data, work, vec, mem_s, mem_y, mem_rho, mem_alpha, obstacles,
              obstacle_count, use_turn_rate, tol, max_iterations, deadline, penalty_start,
              penalty_max, penalty_growth, multiplier_max, max_outer, violation_tol, states,
              out, gauss_newton):
    """The whole planner solve: obstacle prediction, ALM outer loop around PANOC, rollout.

    Details: docs/planner.md, "Code notes".
    """
    t0 = monotonic()
    predict_obstacles(obstacles, obstacle_count, data, use_turn_rate)
    set_relaxation(data)
    set_scaling(data)
    set_screening(data)
    n = int(data[D_N])
    sb = _scale_base(n, obstacle_count)
    nu = 2 * n
    z = np.empty(nu)
    zlo = np.empty(nu)
    zhi = np.empty(nu)
    for i in range(nu):
        dsc = data[sb + i]
        z[i] = u[i] / dsc
        zlo[i] = lo[i] / dsc
        zhi[i] = hi[i] / dsc
    info = np.zeros(N_INFO)
    c = min(max(penalty_start, 1e-12), penalty_max)
    # Relative stop: the solve also has to cut the warm start's stationarity residual
    # ‖z − Π(z − ∇)‖∞ tenfold (down to RELATIVE_TOL_FLOOR·tol). With the absolute ``tol``
    # alone a warm start near the goal, where every gradient is small, passed at once and
    # the robot stopped short (6.6 cm in paper_linear, N = 15).
    data[D_PENALTY] = c
    grad = np.empty(nu)
    ocp_cost_grad_z(z, data, work, grad)
    r0 = 0.0
    for i in range(nu):
        r0 = max(r0, abs(z[i] - min(zhi[i], max(zlo[i], z[i] - grad[i]))))
    tol = min(tol, max(RELATIVE_TOL_FLOOR * tol, RELATIVE_TOL * r0))
    iterations = 0
    status = MAX_ITERATIONS
    residual = math.inf
    violation = math.inf
    previous = math.inf
    inner_tol = INNER_TOL_START * tol
    outer = 0
    while True:
        outer += 1
        data[D_PENALTY] = c
        # the schedule reaches tol after log10(INNER_TOL_START) decays; compare with a
        # relative slack: 10·tol·0.1 rounds above tol for about a third of all tol, and with
        # a plain ``eps <= tol`` those solves ran one needless outer iteration
        final = inner_tol <= tol * (1.0 + 1e-9)
        eps = tol if final else inner_tol
        if gauss_newton:
            inner = _panoc_gauss_newton(z, zlo, zhi, data, work, vec, mem_s, mem_y, mem_rho,
                                        mem_alpha, eps, max_iterations - iterations, deadline,
                                        info)
        else:
            inner = _panoc_lbfgs(z, zlo, zhi, data, work, vec, mem_s, mem_y, mem_rho,
                                 mem_alpha, eps, max_iterations - iterations, deadline, info)
        iterations += int(info[INFO_ITERATIONS])
        residual = info[INFO_RESIDUAL]
        for i in range(nu):
            u[i] = min(hi[i], max(lo[i], data[sb + i] * z[i]))
        if inner == NOT_FINITE:
            status = NOT_FINITE
            break
        speed, position, criterion = constraint_update(u, data, states, c, multiplier_max,
                                                       True)
        violation = max(speed, position)
        set_screening(data)  # the multipliers changed
        if inner == CONVERGED and final and criterion <= violation_tol:
            status = CONVERGED
            break
        if inner == TIME_LIMIT or (deadline > 0.0 and monotonic()
                                   + (monotonic() - t0) / outer >= deadline):
            status = TIME_LIMIT
            break
        if iterations >= max_iterations:
            status = MAX_ITERATIONS
            break
        if outer >= max_outer:
            status = INFEASIBLE if violation > violation_tol else MAX_ITERATIONS
            break
        c = next_penalty(c, criterion, previous, violation_tol, penalty_growth, penalty_max)
        previous = criterion
        inner_tol *= INNER_TOL_DECAY
    rollout(u, data, states)
    data[_screen_base(n, obstacle_count)] = 0.0  # the screen holds for this solve only
    out[O_STATUS] = status
    out[O_ITERATIONS] = iterations
    out[O_RESIDUAL] = residual
    out[O_COST] = _cost(u, data, 0.0, work)
    out[O_VIOLATION] = violation if status != NOT_FINITE else math.inf
    out[O_PENALTY] = c
    out[O_OUTER] = outer
    return status
