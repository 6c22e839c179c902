"""The planner's result: a reference trajectory plus the solve's outcome (data, not errors)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

STATUSES = ('converged', 'max_iterations', 'time_limit', 'infeasible', 'fallback')


@dataclass(frozen=True)
class Plan:
    """A planned reference trajectory of the pure-rolling reference robot (frame ``odom``).

    Attributes:
        times: stage times t + k·dt, k = 0..N (s).
        states: poses (x, y, θ) at the stage times (m, m, rad), (N+1, 3).
        velocities: (v, ω) at the stage times (m/s, rad/s), (N+1, 2).
        accelerations: (a_v, a_ω) held over each stage (m/s², rad/s²), (N, 2), inside the box.
        status: 'converged', 'max_iterations', 'time_limit', 'infeasible' or 'fallback'.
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
    status: str
    iterations: int
    residual: float
    cost: float
    max_violation: float
    solve_time_s: float
    penalty: float = 0.0
    outer_iterations: int = 0

    @property
    def horizon(self) -> int:
        """N, the number of stages."""
        return int(self.accelerations.shape[0])

    @property
    def converged(self) -> bool:
        """True when the solve met both the residual and the constraint tolerance."""
        return self.status == 'converged'
