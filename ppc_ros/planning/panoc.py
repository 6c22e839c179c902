"""General box-constrained PANOC: the Python side (workspace, result object).

``PanocSolver(cost, cost_grad, n)`` compiles :func:`ppc_ros.planning.panoc_kernels.make_panoc`
for two numba functions ``cost(u, data, work) -> float`` and
``cost_grad(u, data, work, grad_out) -> float``, allocates the workspace once and solves
min f(u) s.t. lower ≤ u ≤ upper, with L-BFGS or a given Newton-type ``direction`` (see
``make_panoc``). The planner uses the same kernel through :mod:`ppc_ros.planning.ocp_solve`
(with its ALM outer loop compiled around it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.planning import panoc_kernels as pk
from ppc_ros.planning.plan import PlanStatus

_KERNELS: dict = {}  # one compiled solver per (cost, cost_grad, cache) in this process
STATUS_NAMES = {pk.CONVERGED: PlanStatus.CONVERGED, pk.MAX_ITERATIONS: PlanStatus.MAX_ITERATIONS,
                pk.TIME_LIMIT: PlanStatus.TIME_LIMIT, pk.NOT_FINITE: PlanStatus.NOT_FINITE}


@dataclass(frozen=True)
class PanocResult:
    """Outcome of one PANOC solve.

    Attributes:
        u: the last forward-backward point Π(u − γ∇f(u)) (inside the box).
        status: PlanStatus CONVERGED, MAX_ITERATIONS, TIME_LIMIT or NOT_FINITE.
        iterations: PANOC iterations.
        residual: ‖R_γ(u)‖∞ = ‖u − T_γ(u)‖∞/γ at the last iterate.
        cost: f(u).
        solve_time_s: wall time of the solve (s).
    """

    u: NDArray[np.float64]
    status: PlanStatus
    iterations: int
    residual: float
    cost: float
    solve_time_s: float


class PanocSolver:
    """PANOC for min f(u) s.t. lower ≤ u ≤ upper with a preallocated workspace."""

    def __init__(self, cost, cost_grad, n: int, *, memory: int = 10, tolerance: float = 1e-6,
                 max_iterations: int = 1000, time_budget_s: float | None = None,
                 cache: bool = False, direction=None) -> None:
        if n < 1 or memory < 1 or max_iterations < 1 or tolerance <= 0.0:
            raise ConfigError(f'PanocSolver: need n, memory, max_iterations >= 1 and '
                              f'tolerance > 0, got n={n}, memory={memory}, '
                              f'max_iterations={max_iterations}, tolerance={tolerance}')
        if time_budget_s is not None and not time_budget_s > 0.0:
            raise ConfigError(f'time_budget_s: expected > 0 or None, got {time_budget_s!r}')
        key = (cost, cost_grad, cache, direction)
        if key not in _KERNELS:
            _KERNELS[key] = pk.make_panoc(cost, cost_grad, cache=cache, direction=direction)
        self._kernel = _KERNELS[key]
        self.n = n
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.time_budget_s = time_budget_s
        self._vec = np.zeros((pk.N_VEC, n))
        self._mem_s = np.zeros((memory, n))
        self._mem_y = np.zeros((memory, n))
        self._mem_rho = np.zeros(memory)
        self._mem_alpha = np.zeros(memory)
        self._info = np.zeros(pk.N_INFO)

    def solve(self, u0: ArrayLike, lower: ArrayLike, upper: ArrayLike,
              data: ArrayLike | None = None, work: ArrayLike | None = None) -> PanocResult:
        """Minimise from ``u0``; ``data``/``work`` are handed to the cost functions as is."""
        u = np.array(u0, dtype=np.float64).reshape(-1)
        lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), u.shape).copy()
        hi = np.broadcast_to(np.asarray(upper, dtype=np.float64), u.shape).copy()
        if u.shape[0] != self.n or np.any(lo > hi):
            raise InputError(f'PanocSolver.solve: expected u0 of length {self.n} and '
                             f'lower <= upper, got length {u.shape[0]}')
        data = np.zeros(1) if data is None else np.ascontiguousarray(data, dtype=np.float64)
        work = np.zeros(1) if work is None else np.ascontiguousarray(work, dtype=np.float64)
        self._info[pk.INFO_DAMPING] = 0.0  # each solve starts at pk.DAMPING_START
        t0 = time.perf_counter()
        deadline = 0.0 if self.time_budget_s is None else time.monotonic() + self.time_budget_s
        status = self._kernel(u, lo, hi, data, work, self._vec, self._mem_s, self._mem_y,
                              self._mem_rho, self._mem_alpha, self.tolerance,
                              self.max_iterations, deadline, self._info)
        elapsed = time.perf_counter() - t0
        return PanocResult(u=u, status=STATUS_NAMES[int(status)],
                           iterations=int(self._info[pk.INFO_ITERATIONS]),
                           residual=float(self._info[pk.INFO_RESIDUAL]),
                           cost=float(self._info[pk.INFO_COST]), solve_time_s=elapsed)
