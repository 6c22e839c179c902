"""NMPC planner (SPEC §3, §9): owns settings, the preallocated workspace and the warm start.

One ``plan()`` is one call of the compiled :func:`ppc_ros.planning.ocp_solve.solve_ocp`
(obstacle prediction, penalty outer loop around PANOC, rollout); this class only packs the
inputs, shifts the warm start and wraps the outcome in a :class:`Plan`.
"""

from __future__ import annotations

import gc
import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import InputError
from ppc_ros.planning import ocp_kernels as ok
from ppc_ros.planning import panoc_kernels as pk
from ppc_ros.planning.braking import braking_plan
from ppc_ros.planning.ocp_solve import solve_ocp
from ppc_ros.planning.plan import Plan
from ppc_ros.planning.settings import PlannerSettings

_STATUS = {pk.CONVERGED: 'converged', pk.MAX_ITERATIONS: 'max_iterations',
           pk.TIME_LIMIT: 'time_limit', ok.INFEASIBLE: 'infeasible'}
_INITIAL_OBSTACLE_CAPACITY = 20
_PLAN_RESERVE_NS = 2_000_000  # for the fallback candidates and packing the Plan
_RESET_VIOLATION_FACTOR = 100.0


def _shift_rows(a: NDArray[np.float64], shift: int) -> None:
    """Shift rows up by ``shift`` in place, repeating the last row into the freed tail."""
    n = a.shape[0]
    a[:n - shift] = a[shift:].copy()
    a[n - shift:] = a[n - shift - 1]


def _as_vector(name: str, value: ArrayLike, length: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (length,) or not ok.all_finite(arr):
        raise InputError(f'{name}: expected {length} finite numbers, got {value!r}')
    return arr


class NmpcPlanner:
    """Plans (a_v, a_ω) over N stages for the reference robot; warm-started between calls.

    Warm start: the previous solution shifted by round((t − t_prev)/dt) stages, its last
    stage repeated; dropped (cold start: ``cold_start`` guess, penalty
    ``penalty_cold_start``, by default 1e6, no multipliers) when the goal moves by more than
    ``goal_reset_distance``, time goes backwards, the shift is ≥ N, or after a non-finite
    solve. After a plan that published a fallback candidate the next solve restarts from
    that candidate, shifted like a warm start (the robot follows it), at ``penalty_restart``
    without multipliers: the unfinished iterate it replaced is typically stuck in an
    infeasible local minimum of the augmented Lagrangian. It does so after the 1st, 2nd,
    4th, 8th, ... fallback in a row; after the others the solve continues the unfinished
    iterate (unshifted, same penalty and multipliers), so a solve that needs many budgets
    still gets them. The ALM multipliers are otherwise warm-started like the inputs
    (shifted per stage; kept while the obstacle count is unchanged). The penalty restarts,
    bounded to [penalty_initial, penalty_max], at c_prev/growth after a plan that ended
    feasible (violation ≤ constraint_tolerance, converged or not) and at c_prev after one
    that ended within 100·constraint_tolerance of feasibility; after an ``infeasible`` plan
    or a larger violation penalty and multipliers restart from ``penalty_initial`` and 0, so
    neither can compound across failed solves.
    """

    def __init__(self, settings: PlannerSettings | None = None) -> None:
        self.settings = settings or PlannerSettings()
        s = self.settings
        n = s.horizon
        self._n = n
        nu = 2 * n
        self._lo = np.tile([-s.a_v_max, -s.a_omega_max], n)
        self._hi = np.tile([s.a_v_max, s.a_omega_max], n)
        self._work = np.zeros(ok.work_size(n))
        self._vec = np.zeros((pk.N_VEC, nu))
        self._mem_s = np.zeros((s.lbfgs_memory, nu))
        self._mem_y = np.zeros((s.lbfgs_memory, nu))
        self._mem_rho = np.zeros(s.lbfgs_memory)
        self._mem_alpha = np.zeros(s.lbfgs_memory)
        self._states = np.zeros((n + 1, 5))
        self._out = np.zeros(ok.N_OUT)
        self._u = np.zeros(nu)
        self._warm_u = np.zeros(nu)
        self._allocate_obstacles(_INITIAL_OBSTACLE_CAPACITY)
        self._use_turn_rate = s.obstacle_model == 'constant_turn_rate'
        self._cold_penalty = s.penalty_cold_start or s.penalty_initial
        self._restart_penalty = s.penalty_restart or s.penalty_initial
        # the fallback candidate the last plan published (None: it published the solve)
        self._fallback_u: NDArray[np.float64] | None = None
        # the kernel's deadline keeps 2 ms (at most a fifth of the budget) for the fallback
        # candidates and packing the Plan, counted from the start of plan()
        budget_ns = int(s.time_budget_s * 1e9)
        self._budget_ns = max(budget_ns * 4 // 5, budget_ns - _PLAN_RESERVE_NS)
        self._load_kernels()
        self.reset()

    def _load_kernels(self) -> None:
        """Compile (or load from the numba cache) the kernels that only some plans call.

        numba compiles a kernel at its first call. Without this the first plan that needed a
        fallback candidate compiled ``violations`` and ``max_violation`` inside plan():
        337 ms for one N = 15 plan of planner_bench, 287 ms over the 50 ms budget, with the
        cache cleared. The kernels run on the zeroed workspace (no obstacles, u = 0); the
        guess they leave in ``_u`` is cleared by :meth:`reset`, which the constructor calls next.
        """
        states = np.empty_like(self._states)
        ok.violations(self._u, self._data, states)
        ok.max_violation(self._u, self._data, states)
        ok.ocp_cost_no_penalty(self._u, self._data)
        ok.rollout(self._u, self._data, states)
        ok.shift_multipliers(self._data, 0)
        ok.pursuit_guess(self._data, self._u)

    def _allocate_obstacles(self, capacity: int) -> None:
        s = self.settings
        self._obstacle_capacity = capacity
        self._obstacles = np.zeros((capacity, 6))
        self._data = np.zeros(ok.data_size(self._n, capacity))
        d = self._data
        d[ok.D_N] = self._n
        d[ok.D_DT] = s.dt
        d[ok.D_Q:ok.D_Q + 3] = s.q_pose
        d[ok.D_QV:ok.D_QV + 2] = s.q_velocity
        d[ok.D_R:ok.D_R + 2] = s.r_accel
        d[ok.D_QN:ok.D_QN + 3] = s.q_terminal_pose
        d[ok.D_QNV:ok.D_QNV + 2] = s.q_terminal_velocity
        d[ok.D_VMAX] = s.v_max
        d[ok.D_WMAX] = s.omega_max
        d[ok.D_AMAX] = s.a_v_max
        d[ok.D_AMAX + 1] = s.a_omega_max
        d[ok.D_RADIUS] = s.robot_radius
        d[ok.D_MARGIN] = s.clearance_margin
        d[ok.D_CLOSING] = s.clearance_closing_time
        d[ok.D_HEADING_RADIUS] = s.heading_weight_radius
        if s.workspace is not None:
            d[ok.D_HAS_WS] = 1.0
            d[ok.D_WS:ok.D_WS + 4] = s.workspace

    def reset(self) -> None:
        """Drop the warm start: the next plan is a cold start (see the class docstring)."""
        self._has_warm = False
        self._fallback_u = None
        # fallback plans published in a row
        self._fallback_run = 0
        self._t_prev = 0.0
        self._goal_prev = np.full(3, np.nan)
        self._penalty_next = self._cold_penalty
        # obstacle count whose ALM multipliers ``_data`` holds (None: none to warm-start)
        self._multiplier_count: int | None = None
        self._u[:] = 0.0

    def _initial_guess(self, t: float, goal: NDArray[np.float64]) -> None:
        s = self.settings
        n = self._n
        moved = (not self._has_warm
                 or math.hypot(goal[0] - self._goal_prev[0], goal[1] - self._goal_prev[1])
                 > s.goal_reset_distance
                 or abs(math.remainder(goal[2] - self._goal_prev[2], 2 * math.pi))
                 > s.goal_reset_distance)
        shift = round((t - self._t_prev) / s.dt) if not moved else 0
        if moved or shift < 0 or shift >= n or not ok.all_finite(self._u):
            if s.cold_start == 'pursuit':
                ok.pursuit_guess(self._data, self._u)
            else:
                self._u[:] = 0.0
            self._penalty_next = self._cold_penalty
            self._multiplier_count = None
            self._fallback_run = 0  # a new problem: its first fallback restarts again
            return
        if self._fallback_u is not None:
            run = self._fallback_run
            if run & (run - 1) == 0:
                # the 1st, 2nd, 4th, 8th, ... fallback in a row: restart from it. The robot
                # follows it, and the unfinished iterate it replaced is typically stuck in an
                # infeasible local minimum (paper_linear N ≥ 100: always continued, 11–37
                # ticks at the budget in 12 of 28 closed loops)
                self._u[:] = self._fallback_u
                self._penalty_next = self._restart_penalty
                self._multiplier_count = None
                if shift > 0:
                    _shift_rows(self._u.reshape(n, 2), shift)
            # else continue the unfinished solve, unshifted (the robot followed the fallback,
            # not its first stages): between restarts ever longer, so a solve that needs
            # many budgets still gets them (restarted after every fallback, L-BFGS never left
            # the start of paper_static N = 100: 400 fallbacks in 400 ticks)
        elif shift > 0:
            _shift_rows(self._u.reshape(n, 2), shift)
            if self._multiplier_count is not None:
                # the multipliers stay in ``data`` between plans, in the last solve's layout
                ok.shift_multipliers(self._data, shift)

    def _load_multipliers(self, count: int) -> None:
        """Keep the warm multipliers in ``data`` if they belong to ``count`` obstacles, else 0."""
        if self._multiplier_count != count:
            base = ok.D_HEADER + count * (self._n + 1) * 2 + count
            self._data[base:base + 6 * self._n + count * self._n] = 0.0

    def _save_multipliers(self, count: int) -> None:
        """Mark the multipliers the solve left in ``data`` as the next warm start."""
        self._multiplier_count = count

    def plan(self, t: float, pose: ArrayLike, velocity: ArrayLike, goal: ArrayLike,
             obstacles: ArrayLike | None = None) -> Plan:
        """Solve the OCP from pose (x, y, θ) and velocity (v, ω) at time t (s) towards goal.

        ``obstacles`` is (M, 5) rows of x, y, vx, vy, radius (m, m/s) at time t, or (M, 6)
        with a turn rate (rad/s) used by obstacle_model 'constant_turn_rate'; None or M = 0
        for none. Raises InputError on malformed inputs (wrong shape, non-finite values);
        every solve outcome, including a non-finite one (→ a braking plan, status
        'fallback'), is returned as data.

        Python's cyclic garbage collector is paused for the call (and restored after): a full
        collection in a process with many objects takes 10–30 ms (33 ms measured with
        CasADi loaded), and one falling inside a plan ran it 11.6 ms past its 50 ms budget
        in planner_bench; it now runs after the plan instead.
        """
        collecting = gc.isenabled()
        gc.disable()
        try:
            return self._plan(t, pose, velocity, goal, obstacles)
        finally:
            if collecting:
                gc.enable()

    def _plan(self, t: float, pose: ArrayLike, velocity: ArrayLike, goal: ArrayLike,
              obstacles: ArrayLike | None) -> Plan:
        start = time.perf_counter()
        deadline_ns = time.monotonic_ns() + self._budget_ns
        s = self.settings
        pose = _as_vector('pose', pose, 3)
        velocity = _as_vector('velocity', velocity, 2)
        goal = _as_vector('goal', goal, 3)
        t = float(t)
        if not math.isfinite(t):
            raise InputError(f't: expected a finite time, got {t!r}')
        count = self._load_obstacles(obstacles)
        d = self._data
        d[ok.D_X0:ok.D_X0 + 3] = pose
        d[ok.D_X0 + 3:ok.D_X0 + 5] = velocity
        ok.set_goal(d, goal)
        self._initial_guess(t, goal)
        self._load_multipliers(count)
        self._warm_u[:] = self._u
        solve_ocp(self._u, self._lo, self._hi, d, self._work, self._vec, self._mem_s,
                  self._mem_y, self._mem_rho, self._mem_alpha, self._obstacles, count,
                  self._use_turn_rate, s.tolerance, s.max_iterations,
                  deadline_ns, self._penalty_next, s.penalty_max,
                  s.penalty_growth, s.multiplier_max, s.max_outer_iterations,
                  s.constraint_tolerance, self._states, self._out,
                  s.direction == 'gauss_newton')
        out = self._out
        code = int(out[ok.O_STATUS])
        self._goal_prev = goal
        self._t_prev = t
        if code == pk.NOT_FINITE or not ok.all_finite(self._states):
            self.reset()
            fallback = braking_plan(t, pose, velocity, s)
            return Plan(times=fallback.times, states=fallback.states,
                        velocities=fallback.velocities, accelerations=fallback.accelerations,
                        status='fallback', iterations=int(out[ok.O_ITERATIONS]),
                        residual=math.nan, cost=math.nan, max_violation=math.nan,
                        solve_time_s=time.perf_counter() - start)
        self._has_warm = True
        self._fallback_u = None
        penalty = float(out[ok.O_PENALTY])
        violation = float(out[ok.O_VIOLATION])
        if code != pk.CONVERGED and violation > s.fallback_violation \
                and self._needs_fallback():
            safer = self._safer_candidate(velocity, violation)
            if safer is not None:
                # publish the safer candidate; the next solve restarts from it or continues
                # this one (same penalty and multipliers; see _initial_guess)
                u_safe, self._fallback_u = safer[0], safer[0]
                self._fallback_run += 1
                states = np.empty_like(self._states)
                ok.rollout(u_safe, d, states)
                self._save_multipliers(count)
                self._penalty_next = min(max(penalty, s.penalty_initial), s.penalty_max)
                return Plan(times=t + s.dt * np.arange(self._n + 1),
                            states=states[:, :3].copy(), velocities=states[:, 3:].copy(),
                            accelerations=u_safe.reshape(self._n, 2).copy(),
                            status='fallback', iterations=int(out[ok.O_ITERATIONS]),
                            residual=float(out[ok.O_RESIDUAL]),
                            cost=float(ok.ocp_cost_no_penalty(u_safe, d)),
                            max_violation=safer[1], solve_time_s=time.perf_counter() - start,
                            penalty=0.0, outer_iterations=int(out[ok.O_OUTER]))
        self._fallback_run = 0
        if code == ok.INFEASIBLE or violation > _RESET_VIOLATION_FACTOR * s.constraint_tolerance:
            # far from feasible: multipliers and penalty say nothing useful about the next plan
            self._penalty_next = s.penalty_initial
            self._multiplier_count = None
        else:
            # feasible (converged, or unfinished only on the residual): relax the penalty for
            # the next problem — a stiff c is what kept unfinished solves from finishing
            # (c stuck at 1e7–1e8 for 120 ticks at N = 50); unfinished and infeasible:
            # continue the ALM at the same c
            relax = s.penalty_growth if violation <= s.constraint_tolerance else 1.0
            self._penalty_next = min(max(penalty / relax, s.penalty_initial), s.penalty_max)
            self._save_multipliers(count)
        states = self._states
        return Plan(times=t + s.dt * np.arange(self._n + 1), states=states[:, :3].copy(),
                    velocities=states[:, 3:].copy(),
                    accelerations=self._u.reshape(self._n, 2).copy(), status=_STATUS[code],
                    iterations=int(out[ok.O_ITERATIONS]), residual=float(out[ok.O_RESIDUAL]),
                    cost=float(out[ok.O_COST]), max_violation=float(out[ok.O_VIOLATION]),
                    solve_time_s=time.perf_counter() - start, penalty=penalty,
                    outer_iterations=int(out[ok.O_OUTER]))

    def _needs_fallback(self) -> bool:
        """True when the unfinished solve must be replaced by a safer candidate.

        That is when it violates a clearance or workspace constraint by more than
        ``fallback_violation`` or a speed limit by more than ``fallback_speed_violation``: a
        plan a few cm/s over v_max in its later stages is refined by the next plans, a
        fallback (braking, fleeing) is not (N = 150 cold start: 288 of 400 ticks published a
        fallback and the robot never left).
        """
        s = self.settings
        speed, position = ok.violations(self._u, self._data, np.empty_like(self._states))
        return position > s.fallback_violation or speed > s.fallback_speed_violation

    def _candidates(self, velocity: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Fallback input sequences: the warm start (previous plan shifted) and 9 manoeuvres.

        Every combination of v → {0, +v_max, −v_max} and ω → {0, +ω_max, −ω_max}, each
        reached at the acceleration limit and then held: braking (0, 0), fleeing forward or
        backward, straight or turning.
        """
        s = self.settings
        n, dt = self._n, s.dt
        out = [self._warm_u.copy()]
        steps = np.arange(n + 1)
        ramps = []
        for start, limit, a_max in ((float(velocity[0]), s.v_max, s.a_v_max),
                                    (float(velocity[1]), s.omega_max, s.a_omega_max)):
            per_target = []
            for target in (0.0, limit, -limit):
                # v_k = target + sign(v_0 − target)·max(|v_0 − target| − k·dt·a_max, 0)
                gap = start - target
                vel = target + math.copysign(1.0, gap) \
                    * np.maximum(abs(gap) - steps * dt * a_max, 0.0)
                per_target.append(np.clip(np.diff(vel) / dt, -a_max, a_max))
            ramps.append(per_target)
        for a_v in ramps[0]:
            for a_w in ramps[1]:
                out.append(np.column_stack([a_v, a_w]).reshape(-1))
        return out

    def _safer_candidate(self, velocity: NDArray[np.float64],
                         violation: float) -> tuple[NDArray[np.float64], float] | None:
        """The candidate with the least constraint violation if it beats the solve's.

        Evaluated on the same predicted obstacles, margin and workspace as the solve; the
        solve is kept unless a candidate violates less by more than constraint_tolerance.
        """
        best = None
        best_violation = violation - self.settings.constraint_tolerance
        for u in self._candidates(velocity):
            g = float(ok.max_violation(u, self._data, self._states))
            if g < best_violation:
                best, best_violation = u, g
        return None if best is None else (best, best_violation)

    def _load_obstacles(self, obstacles: ArrayLike | None) -> int:
        if obstacles is None:
            return 0
        arr = np.asarray(obstacles, dtype=np.float64)
        if arr.size == 0:
            return 0
        if arr.ndim != 2 or arr.shape[1] not in (5, 6) or not ok.all_finite(arr) \
                or np.any(arr[:, 4] < 0.0):
            raise InputError(f'obstacles: expected a finite (M, 5) or (M, 6) array with radius '
                             f'>= 0, got shape {arr.shape}')
        m = arr.shape[0]
        if m > self._obstacle_capacity:
            self._allocate_obstacles(max(m, 2 * self._obstacle_capacity))
        self._obstacles[:m, :arr.shape[1]] = arr
        if arr.shape[1] == 5:
            self._obstacles[:m, 5] = 0.0
        return m
