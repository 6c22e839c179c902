"""NMPC planner (SPEC §3, §9): owns settings, the preallocated workspace and the warm start.

One ``plan()`` is one call of the compiled :func:`ppc_ros.planning.ocp_solve.solve_ocp`
(obstacle prediction, penalty outer loop around PANOC, rollout) — a few near the goal when
the parking escape runs (:meth:`NmpcPlanner._park`); this class packs the inputs, shifts the
warm start and wraps the outcome in a :class:`Plan`.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import InputError
from ppc_ros.finite import all_finite
from ppc_ros.geometry import wrap_angle
from ppc_ros.model import VehicleParams
from ppc_ros.planning import ocp_kernels as ok
from ppc_ros.planning import panoc_kernels as pk
from ppc_ros.planning.braking import braking_plan
from ppc_ros.planning.detour import detour_waypoint, segment_clear, static_discs
from ppc_ros.planning.ocp_solve import solve_ocp
from ppc_ros.planning.packing import copy_obstacles, set_start
from ppc_ros.planning.plan import Plan, PlanStatus
from ppc_ros.planning.settings import PlannerSettings

_STATUS = {pk.CONVERGED: PlanStatus.CONVERGED, pk.MAX_ITERATIONS: PlanStatus.MAX_ITERATIONS,
           pk.TIME_LIMIT: PlanStatus.TIME_LIMIT, ok.INFEASIBLE: PlanStatus.INFEASIBLE}
_INITIAL_OBSTACLE_CAPACITY = 20
_PLAN_RESERVE_S = 0.002  # for the fallback candidates and packing the Plan
_RESET_VIOLATION_FACTOR = 100.0
# parking escape (NmpcPlanner._park): a plan stalls when its last stage keeps more than this
# share of the start's position (or, parked in position, heading) error; a turn candidate
# must be this much cheaper; the staging pose is dropped within this share of L of it or
# after this long (s)
_PROGRESS = 0.8
_CHEAPER = 0.01
_STAGING_REACH = 0.1
_STAGING_TIMEOUT_S = 10.0
# detour (NmpcPlanner._detour_plan): a plan from rest stalls far from the goal when its last
# stage stays this close (m, rad) to its start; a waypoint counts as reached within this
# share of detour_lookahead and is dropped after this long (s)
_DETOUR_STALL_DISTANCE = 0.02
_DETOUR_STALL_HEADING = 0.05
_DETOUR_REACH = 0.3
_DETOUR_TIMEOUT_S = 10.0


def _goal_moved(goal: NDArray[np.float64], ref: NDArray[np.float64], limit: float) -> bool:
    """True when ``goal`` is more than ``limit`` (m, and rad for the heading) from ``ref``."""
    return (math.hypot(goal[0] - ref[0], goal[1] - ref[1]) > limit
            or abs(wrap_angle(goal[2] - ref[2])) > limit)


def _shift_rows(a: NDArray[np.float64], shift: int) -> None:
    """Shift rows up by ``shift`` in place, repeating the last row into the freed tail."""
    n = a.shape[0]
    a[:n - shift] = a[shift:].copy()
    a[n - shift:] = a[n - shift - 1]


def _as_vector(name: str, value: ArrayLike, length: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (length,) or not all_finite(arr):
        raise InputError(f'{name}: expected {length} finite numbers, got {value!r}')
    return arr


class NmpcPlanner:
    """Plans (a_v, a_ω) over N stages for the reference robot; warm-started between calls.

    Details: docs/planner.md, "Code notes".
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
        self._scratch_states = np.zeros((n + 1, 5))
        self._out = np.zeros(ok.N_OUT)
        self._u = np.zeros(nu)
        self._warm_u = np.zeros(nu)
        self._allocate_obstacles(_INITIAL_OBSTACLE_CAPACITY)
        self._use_turn_rate = s.obstacle_model == 'constant_turn_rate'
        self._cold_penalty = s.penalty_cold_start or s.penalty_initial
        self._restart_penalty = s.penalty_restart or s.penalty_initial
        # the fallback candidate the last plan published (None: it published the solve)
        self._fallback_u: NDArray[np.float64] | None = None
        # solves the parking escape's candidates; built here, not inside a plan's deadline
        self._aux: NmpcPlanner | None = (
            NmpcPlanner(replace(s, park_staging_distance=0.0, detour_lookahead=0.0))
            if s.park_staging_distance > 0.0 else None)
        # the kernel's deadline keeps 2 ms (at most a fifth of the budget) for the fallback
        # candidates and packing the Plan, counted from the start of plan()
        self._budget_s = max(s.time_budget_s * 0.8, s.time_budget_s - _PLAN_RESERVE_S)
        self._load_kernels()
        self.reset()

    def _load_kernels(self) -> None:
        """Compile (or load from the numba cache) every kernel a plan can call.

        numba compiles a kernel at its first call: without this the first plan compiled the
        solver inside its deadline, so a cold cache ended it on wall time and the run
        differed from one with a warm cache (docs/planner.md, start-up). The kernels run on
        the zeroed workspace (no obstacles, u = 0, one iteration); what they leave in the
        workspace is cleared by :meth:`reset`, which the constructor calls next.
        """
        s = self.settings
        solve_ocp(self._u, self._lo, self._hi, self._data, self._work, self._vec, self._mem_s,
                  self._mem_y, self._mem_rho, self._mem_alpha, self._obstacles, 0,
                  self._use_turn_rate, s.tolerance, 1, 0.0, self._cold_penalty,
                  s.penalty_max, s.penalty_growth, s.multiplier_max, 1,
                  s.constraint_tolerance, self._states, self._out,
                  s.direction == 'gauss_newton')
        states = np.empty_like(self._states)
        ok.violations(self._u, self._data, states)
        ok.max_violation(self._u, self._data, states)
        ok.ocp_cost_no_penalty(self._u, self._data)
        ok.rollout(self._u, self._data, states)
        ok.shift_multipliers(self._data, 0)
        ok.pursuit_guess(self._data, self._u)
        copy_obstacles(np.zeros((0, 5)), self._obstacles)
        set_start(np.zeros_like(self._data), np.zeros(3), np.zeros(2), np.zeros(3))
        if self.settings.detour_lookahead > 0.0:
            # the grid route's PPQ-Dijkstra kernel, whose first call is slow
            detour_waypoint((0.0, 0.0), (0.5, 0.0), np.zeros((0, 3)), 0.1, 0.2)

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
        d[ok.D_SPREAD] = s.prediction_spread
        d[ok.D_SPREAD_MAX] = s.prediction_spread_max
        ok.set_torque_limit(d, s.torque_limit, VehicleParams())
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
        # parking escape (park_staging_distance): the staging pose aimed at, or None
        self._staging: NDArray[np.float64] | None = None
        self._staging_goal = np.zeros(3)
        self._staging_t0 = 0.0
        # detour around static obstacles (detour_lookahead): the waypoint aimed at, or None
        self._detour: NDArray[np.float64] | None = None
        self._detour_goal = np.zeros(3)
        self._detour_t0 = 0.0

    def _initial_guess(self, t: float, goal: NDArray[np.float64]) -> None:
        s = self.settings
        n = self._n
        moved = not self._has_warm or _goal_moved(goal, self._goal_prev, s.goal_reset_distance)
        shift = round((t - self._t_prev) / s.dt) if not moved else 0
        if moved or shift < 0 or shift >= n or not all_finite(self._u):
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
            base = ok._multiplier_base(self._n, count)
            self._data[base:base + 8 * self._n + count * self._n] = 0.0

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
        collection inside a plan can overrun its budget (docs/planner.md, "Code notes").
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
        deadline = time.monotonic() + self._budget_s
        pose = _as_vector('pose', pose, 3)
        velocity = _as_vector('velocity', velocity, 2)
        goal = _as_vector('goal', goal, 3)
        t = float(t)
        if not math.isfinite(t):
            raise InputError(f't: expected a finite time, got {t!r}')
        if self.settings.detour_lookahead > 0.0:
            return self._detour_plan(t, pose, velocity, goal, obstacles, start, deadline)
        return self._goal_plan(t, pose, velocity, goal, obstacles, start, deadline)

    def _goal_plan(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64],
                   goal: NDArray[np.float64], obstacles: ArrayLike | None, start: float,
                   deadline: float) -> Plan:
        """The plan towards the goal, with the parking escape unless it is off."""
        if self.settings.park_staging_distance == 0.0:
            return self._solve(t, pose, velocity, goal, obstacles, start, deadline)
        return self._park(t, pose, velocity, goal, obstacles, start, deadline)

    def _detour_plan(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64],
                     goal: NDArray[np.float64], obstacles: ArrayLike | None, start: float,
                     deadline: float) -> Plan:
        """Plan towards the goal, or towards a detour waypoint around static obstacles.

        A plan from rest (|v|, |ω| ≤ park_rest_speed) farther than park_radius from the
        goal stalls when its last stage stays within ``_DETOUR_STALL_DISTANCE`` and
        ``_DETOUR_STALL_HEADING`` of its start. If then the straight segment to the goal
        passes a static obstacle closer than robot_radius + clearance_margin (a wait for a
        moving obstacle is no stall), the planner aims at the point detour_lookahead along
        a grid route around the static obstacles (:func:`detour.detour_waypoint`). A reached
        waypoint (within ``_DETOUR_REACH``·detour_lookahead) is followed by the next one
        until the segment to the goal is clear; the detour ends when the goal moves, after
        ``_DETOUR_TIMEOUT_S`` on one waypoint, or when the plan towards it stalls too.
        """
        s = self.settings
        discs = static_discs(obstacles)
        clearance = s.robot_radius + s.clearance_margin
        see = s.robot_radius + 0.5 * s.clearance_margin
        target = self._detour
        if target is not None:
            real = self._detour_goal
            if (_goal_moved(goal, real, s.goal_reset_distance)
                    or not 0.0 <= t - self._detour_t0 <= _DETOUR_TIMEOUT_S):
                target = None
            elif math.hypot(pose[0] - target[0], pose[1] - target[1]) \
                    <= _DETOUR_REACH * s.detour_lookahead:
                target = None if segment_clear(pose[:2], goal[:2], discs, see) \
                    else detour_waypoint(pose, goal, discs, clearance, s.detour_lookahead,
                                         s.workspace, s.robot_radius, see)
                self._detour_t0 = t
            self._detour = target
        if target is not None:
            plan = self._solve(t, pose, velocity, target, obstacles, start, deadline)
            if not self._stalled_far(pose, velocity, target, plan, 0.0):
                return plan
            self._detour = None
        plan = self._goal_plan(t, pose, velocity, goal, obstacles, start, deadline)
        if not self._stalled_far(pose, velocity, goal, plan, s.park_radius) \
                or segment_clear(pose[:2], goal[:2], discs, see):
            return plan
        target = detour_waypoint(pose, goal, discs, clearance, s.detour_lookahead,
                                 s.workspace, s.robot_radius, see)
        if target is None:
            return plan
        self._detour, self._detour_goal, self._detour_t0 = target, goal.copy(), t
        plan = self._solve(t, pose, velocity, target, obstacles, start, deadline)
        return replace(plan, solve_time_s=time.perf_counter() - start)

    def _stalled_far(self, pose: NDArray[np.float64], velocity: NDArray[np.float64],
                     goal: NDArray[np.float64], plan: Plan, radius: float) -> bool:
        """True when a plan from rest farther than ``radius`` from ``goal`` does not move."""
        s = self.settings
        if plan.status == PlanStatus.FALLBACK or abs(velocity[0]) > s.park_rest_speed \
                or abs(velocity[1]) > s.park_rest_speed \
                or math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= radius:
            return False
        end = plan.states[-1]
        return (math.hypot(end[0] - pose[0], end[1] - pose[1]) <= _DETOUR_STALL_DISTANCE
                and abs(wrap_angle(end[2] - pose[2]))
                <= _DETOUR_STALL_HEADING)

    def _solve(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64],
               goal: NDArray[np.float64], obstacles: ArrayLike | None, start: float,
               deadline: float, seed: NDArray[np.float64] | None = None) -> Plan:
        """One solve towards ``goal``; ``seed``: a cold start from that input sequence."""
        s = self.settings
        count = self._load_obstacles(obstacles)
        d = self._data
        set_start(d, pose, velocity, goal)
        if seed is None:
            self._initial_guess(t, goal)
        else:
            self._u[:] = seed
            self._penalty_next = self._cold_penalty
            self._multiplier_count = None
            self._fallback_u = None
            self._fallback_run = 0
        self._load_multipliers(count)
        self._warm_u[:] = self._u
        solve_ocp(self._u, self._lo, self._hi, d, self._work, self._vec, self._mem_s,
                  self._mem_y, self._mem_rho, self._mem_alpha, self._obstacles, count,
                  self._use_turn_rate, s.tolerance, s.max_iterations,
                  deadline, self._penalty_next, s.penalty_max,
                  s.penalty_growth, s.multiplier_max, s.max_outer_iterations,
                  s.constraint_tolerance, self._states, self._out,
                  s.direction == 'gauss_newton')
        out = self._out
        code = int(out[ok.O_STATUS])
        self._goal_prev = goal
        self._t_prev = t
        if code == pk.NOT_FINITE or not all_finite(self._states):
            self.reset()
            fallback = braking_plan(t, pose, velocity, s)
            return Plan(times=fallback.times, states=fallback.states,
                        velocities=fallback.velocities, accelerations=fallback.accelerations,
                        status=PlanStatus.FALLBACK, iterations=int(out[ok.O_ITERATIONS]),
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
                            status=PlanStatus.FALLBACK, iterations=int(out[ok.O_ITERATIONS]),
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

    def _park(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64],
              goal: NDArray[np.float64], obstacles: ArrayLike | None, start: float,
              deadline: float) -> Plan:
        """Plan towards the goal, or towards the staging pose while a parking escape runs.

        The staging pose is dropped when the goal moves, the start state comes within
        ``_STAGING_REACH``·L of it, the robot stalls there, or after ``_STAGING_TIMEOUT_S``.
        A plan towards the goal that stalls (:meth:`_stalled`) starts :meth:`_escape`.
        """
        s = self.settings
        staging = self._staging
        if staging is not None:
            real = self._staging_goal
            if (_goal_moved(goal, real, s.goal_reset_distance)
                    or not 0.0 <= t - self._staging_t0 <= _STAGING_TIMEOUT_S
                    or math.hypot(pose[0] - staging[0], pose[1] - staging[1])
                    <= _STAGING_REACH * s.park_staging_distance):
                self._staging = staging = None
        if staging is not None:
            plan = self._solve(t, pose, velocity, staging, obstacles, start, deadline)
            if not self._stalled(pose, velocity, staging, plan):
                return plan
            self._staging = None
        plan = self._solve(t, pose, velocity, goal, obstacles, start, deadline)
        stall = self._stalled(pose, velocity, goal, plan)
        if not stall:
            return plan
        plan = self._escape(t, pose, velocity, goal, obstacles, start, deadline, plan,
                            stall == 'position')
        return replace(plan, solve_time_s=time.perf_counter() - start)

    def _stalled(self, pose: NDArray[np.float64], velocity: NDArray[np.float64],
                 goal: NDArray[np.float64], plan: Plan) -> str:
        """'position', 'heading' or '': how a plan from rest near ``goal`` fails to park.

        'position': the start is within park_radius but farther than park_tolerance from
        the goal and the plan's last stage keeps more than ``_PROGRESS`` of that distance;
        'heading': within park_tolerance, the heading error exceeds park_heading_tolerance
        and the last stage keeps more than ``_PROGRESS`` of it. Never for a start in motion
        (faster than park_rest_speed) or a fallback plan (obstacles decide there).
        """
        s = self.settings
        if plan.status == PlanStatus.FALLBACK or abs(velocity[0]) > s.park_rest_speed \
                or abs(velocity[1]) > s.park_rest_speed:
            return ''
        end = plan.states[-1]
        d0 = math.hypot(pose[0] - goal[0], pose[1] - goal[1])
        if d0 > s.park_radius:
            return ''
        if d0 > s.park_tolerance:
            d_n = math.hypot(end[0] - goal[0], end[1] - goal[1])
            return 'position' if d_n > _PROGRESS * d0 else ''
        e0 = abs(wrap_angle(pose[2] - goal[2]))
        if e0 > s.park_heading_tolerance:
            e_n = abs(wrap_angle(end[2] - goal[2]))
            return 'heading' if e_n > _PROGRESS * e0 else ''
        return ''

    def _escape(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64],
                goal: NDArray[np.float64], obstacles: ArrayLike | None, start: float,
                deadline: float, plan: Plan, detour: bool) -> Plan:
        """Leave the parking saddle: a turn in place, else (``detour``) over a staging pose.

        First the same problem from two cold guesses, a turn at the a_ω limit either way
        (a heading error near π is a saddle of 2(1 − cos e)); the cheapest plan that
        violates no constraint is kept if it beats ``plan`` by 1 %. Otherwise the
        staging poses goal ∓ L·(cos θ_g, sin θ_g) (L = park_staging_distance; skipped
        outside the workspace or on an obstacle): on the way there and back the lateral
        offset is a first-order effect of the motion. The cheaper feasible solve picks the
        pose, which the following plans aim at until :meth:`_park` drops it.
        """
        s = self.settings
        aux = self._aux
        n = self._n
        half = n // 2
        best, best_u = plan, None
        for sign in (1.0, -1.0):
            seed = np.zeros((n, 2))
            seed[:half, 1] = sign * s.a_omega_max
            seed[half:2 * half, 1] = -sign * s.a_omega_max
            cand = aux._solve(t, pose, velocity, goal, obstacles, start, deadline,
                              seed.reshape(-1))
            if cand.status != PlanStatus.FALLBACK and cand.max_violation <= s.constraint_tolerance \
                    and cand.cost < best.cost * (1.0 - _CHEAPER):
                best, best_u = cand, aux._u.copy()
        if best_u is not None:
            self._u[:] = best_u  # the next plan warm-starts from it
            self._multiplier_count = None
            return best
        if not detour:
            return plan
        options = []
        cos_g, sin_g = math.cos(goal[2]), math.sin(goal[2])
        for sign in (-1.0, 1.0):
            L = sign * s.park_staging_distance
            target = np.array([goal[0] + L * cos_g, goal[1] + L * sin_g, goal[2]])
            if not self._target_free(target, obstacles):
                continue
            aux.reset()
            cand = aux._solve(t, pose, velocity, target, obstacles, start, deadline)
            if cand.status != PlanStatus.FALLBACK and cand.max_violation <= s.constraint_tolerance:
                options.append((cand.cost, sign, target))
        if not options:
            return plan
        _, _, target = min(options, key=lambda o: o[0])
        self._staging, self._staging_goal, self._staging_t0 = target, goal.copy(), t
        return self._solve(t, pose, velocity, target, obstacles, start, deadline)

    def _target_free(self, target: NDArray[np.float64], obstacles: ArrayLike | None) -> bool:
        """True when the robot disc at ``target`` is in the workspace and off every obstacle."""
        s = self.settings
        r = s.robot_radius
        if s.workspace is not None:
            x0, x1, y0, y1 = s.workspace
            if not (x0 + r <= target[0] <= x1 - r and y0 + r <= target[1] <= y1 - r):
                return False
        if obstacles is None:
            return True
        arr = np.asarray(obstacles, dtype=np.float64).reshape(-1, np.shape(obstacles)[-1]) \
            if np.size(obstacles) else np.zeros((0, 5))
        gap = np.hypot(arr[:, 0] - target[0], arr[:, 1] - target[1]) \
            - (r + arr[:, 4] + s.clearance_margin)
        return bool(np.all(gap >= 0.0))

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
        # roll out into scratch space: ``_states`` holds the solve's rollout, published when
        # no candidate wins
        for u in self._candidates(velocity):
            g = float(ok.max_violation(u, self._data, self._scratch_states))
            if g < best_violation:
                best, best_violation = u, g
        return None if best is None else (best, best_violation)

    def _load_obstacles(self, obstacles: ArrayLike | None) -> int:
        if obstacles is None:
            return 0
        arr = np.ascontiguousarray(obstacles, dtype=np.float64)
        if arr.size == 0:
            return 0
        valid = arr.ndim == 2 and arr.shape[1] in (5, 6)
        m = arr.shape[0]
        if valid and m > self._obstacle_capacity:
            self._allocate_obstacles(max(m, 2 * self._obstacle_capacity))
        if not valid or not copy_obstacles(arr, self._obstacles):
            raise InputError(f'obstacles: expected a finite (M, 5) or (M, 6) array with radius '
                             f'>= 0, got shape {arr.shape}')
        return m
