"""The planner's result: a reference trajectory plus the solve's outcome (data, not errors)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError
from ppc_ros.str_enum import PlainStrEnum


class PlanStatus(PlainStrEnum):
    """Outcome of a plan or a PANOC solve (prints, compares and serialises as its value).

    ``not_finite`` is a PANOC outcome only: the planner turns it into a ``fallback`` plan.
    """

    CONVERGED = 'converged'
    MAX_ITERATIONS = 'max_iterations'
    TIME_LIMIT = 'time_limit'
    INFEASIBLE = 'infeasible'
    FALLBACK = 'fallback'
    NOT_FINITE = 'not_finite'


@dataclass(frozen=True)
class Plan:
    """A planned reference trajectory of the pure-rolling reference robot (frame ``odom``).

    Attributes:
        times: stage times t + k·dt, k = 0..N (s).
        states: poses (x, y, θ) at the stage times (m, m, rad), (N+1, 3).
        velocities: (v, ω) at the stage times (m/s, rad/s), (N+1, 2).
        accelerations: (a_v, a_ω) held over each stage (m/s², rad/s²), (N, 2), inside the box.
        status: a :class:`PlanStatus` but ``NOT_FINITE`` (strings converted, else InputError).
        iterations: PANOC iterations over all outer iterations.
        residual: last ‖R_γ‖∞ (NaN for a fallback).
        cost: J of eq. 9 without the penalty (NaN for a fallback).
        max_violation: largest violation over stages 1..N (m or m/s, rad/s; NaN: not evaluated).
        solve_time_s: wall time of the plan call (s).
        penalty: final penalty weight c (0 for a fallback).
        outer_iterations: penalty-method outer iterations (0 for a fallback).
    """

    times: NDArray[np.float64]
    states: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    status: PlanStatus
    iterations: int
    residual: float
    cost: float
    max_violation: float
    solve_time_s: float
    penalty: float = 0.0
    outer_iterations: int = 0

    def __post_init__(self) -> None:
        try:
            status = PlanStatus(self.status)
        except ValueError:
            status = None
        if status is None or status is PlanStatus.NOT_FINITE:
            raise InputError(f'Plan.status: expected one of '
                             f'{[s.value for s in PlanStatus if s is not PlanStatus.NOT_FINITE]}'
                             f', got {self.status!r}')
        object.__setattr__(self, 'status', status)

    @property
    def horizon(self) -> int:
        """N, the number of stages."""
        return int(self.accelerations.shape[0])

    @property
    def converged(self) -> bool:
        """True when the solve met both the residual and the constraint tolerance."""
        return self.status == PlanStatus.CONVERGED
