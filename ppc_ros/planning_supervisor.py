"""What the planner plans from, and what it publishes when no good plan exists (no ROS).

The planner node and the in-process loop both run this each planning tick t_k: staleness of
the odometry, the start state (the last plan sampled at t_k while the robot stays near it,
else the odometry), the goal check, the obstacles moved to t_k, then the solve with a cold
start after ``solver_reset_after`` unconverged plans and a braking plan for a non-finite one.

Every outcome is a :class:`PlanDecision` with the reason, never an exception. Times are
seconds; stamps are kept as whole nanoseconds (``seconds_to_ns``), so "latest obstacles with
stamp ≤ t" and the gaps between stamps are the nodes' integer arithmetic (exact for times
below 10^6 s, where float seconds hold every nanosecond).

Details: docs/planner.md, "Code notes".
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros import planning_supervisor_kernels as _kernels
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.errors import InputError
from ppc_ros.finite import all_finite
from ppc_ros.geometry import ns_to_seconds, seconds_to_ns, wrap_angle
from ppc_ros.planning import PlanStatus, braking_plan
from ppc_ros.settings import build, check, setting

# Reasons (diagnostics ``fallback_reason``); '' = the NMPC plan was used.
NO_ODOMETRY = 'no odometry'
NO_GOAL = 'no goal'

# A braking reference slower than this is at rest (m/s, rad/s): the hold takes the
# odometry's cross-track offset over (PlanningSupervisor._brake).
_REST_SPEED = 1e-3
_REST_YAW_RATE = 1e-3
# Obstacle turn-rate estimate (PlanningSupervisor.turn_rates): slower obstacles (m/s) and
# message gaps longer than this (s) give 0; the estimate is bounded (rad/s).
_TURN_RATE_MIN_SPEED = 0.02
_TURN_RATE_MAX_GAP_S = 0.5
_TURN_RATE_MAX = 2.0


@dataclass(frozen=True)
class PlanningPolicy:
    """When the planner supervisor distrusts its inputs or the solver.

    Field names are the planner node's parameter names (and the scenario's ``planning`` keys);
    each is declared once below (docs/reference.md shows the generated table).
    """

    odom_timeout: float = setting(0.2, 'odometry older than this at the planning time is '
                                  'stale: brake (sim time)', unit='s', low=1e-3, high=10.0)
    max_violation: float = setting(0.05, 'a published plan violating its constraints by more '
                                   'gets a warning in /diagnostics', unit='m', low=0.0,
                                   high=10.0)
    obstacle_history: int = setting(16, 'obstacle messages kept to pick the latest with stamp '
                                    '<= t_k', low=1, high=1000, runtime=False)
    reanchor_distance: float = setting(0.1, 'plan from the last plan while odometry is within '
                                       'this of it, else from odometry (0: always odometry)',
                                       unit='m', low=0.0, high=10.0)
    reanchor_heading: float = setting(0.3, 'the same for the heading', unit='rad', low=0.0,
                                      high=3.2)
    solver_reset_after: int = setting(5, 'consecutive unconverged plans after which the next '
                                      'plan starts cold (0: never)', low=0, high=1000)

    def __post_init__(self) -> None:
        check(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> PlanningPolicy:
        """From planner node parameter names (``odom_timeout``, ``max_violation``, ...).

        Raises:
            ConfigError: an unknown name (listing the known ones) or a bad value.

        """
        return build(cls, values)


@dataclass(frozen=True)
class PlanDecision:
    """The outcome of one planning tick.

    Attributes:
        t: plan time (s) = the stamp to publish.
        plan: the Plan to publish (NMPC or braking), None when no odometry was ever received.
        fallback_reason: '' when the NMPC plan is used, else why braking was published.
        solved: the NMPC Plan of this tick (its solve time, iterations, residual ...) or
            None when the solver did not run.
        obstacles: (M, 5) obstacles the plan used, at t_k.
        warning: '' or why the published NMPC plan is not a good one (infeasible, or a
            constraint violation above the policy's ``max_violation``).
        start: what the plan started from: 'reference' (the last published plan at t_k),
            'odometry', or '' when no plan was made.

    """

    t: float
    plan: Any
    fallback_reason: str
    solved: Any
    obstacles: NDArray[np.float64]
    warning: str = ''
    start: str = ''


def moved_obstacles(obstacles: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """(M, ≥ 5) obstacles [x, y, vx, vy, radius, ...] moved ``dt_s`` (s) at constant velocity."""
    out = obstacles.copy()
    out[:, 0:2] += dt_s * obstacles[:, 2:4]
    return out


def goal_in_workspace(goal: ArrayLike, workspace: Any, margin: float = 0.0) -> bool:
    """True when the robot disc at goal (x, y) lies in Ψ (or Ψ is None).

    Ψ = [xmin, xmax] × [ymin, ymax] (m); the disc of radius ``margin`` (the robot radius)
    must fit: xmin + margin ≤ x ≤ xmax − margin, likewise y.
    """
    if workspace is None:
        return True
    xmin, xmax, ymin, ymax = (float(v) for v in workspace)
    g = np.asarray(goal, dtype=np.float64)
    return bool(xmin + margin <= g[0] <= xmax - margin and ymin + margin <= g[1] <= ymax - margin)


class PlanningSupervisor:
    """Holds the planner's inputs and turns a planning tick into a :class:`PlanDecision`.

    Args:
        planner: an ``NmpcPlanner`` (``plan``/``reset``/``settings``).
        settings: its ``PlannerSettings`` (limits for the braking plan, workspace Ψ).
        policy: staleness and acceptance thresholds.

    """

    def __init__(self, planner: Any, settings: Any, policy: PlanningPolicy | None = None) -> None:
        self.planner = planner
        self.settings = settings
        self.policy = policy or PlanningPolicy()
        self.goal: NDArray[np.float64] | None = None
        self.goal_reason = NO_GOAL
        self._odom: tuple[int, NDArray[np.float64], NDArray[np.float64]] | None = None
        self._obstacles: deque[tuple[int, NDArray[np.float64]]] = deque(
            maxlen=int(self.policy.obstacle_history)
        )
        self._reference: ReferenceTrajectory | None = None  # the last published plan
        self._unconverged = 0  # consecutive NMPC plans that did not converge

    # --- inputs --------------------------------------------------------------------------
    def set_goal(self, goal: ArrayLike) -> str:
        """Set the goal [x, y, θ]; return '' if accepted, else the reason it was rejected.

        A rejected goal also clears the current one: the vehicle brakes and holds rather
        than keep driving to a goal the user replaced.
        """
        g = np.asarray(goal, dtype=np.float64).reshape(-1)
        if g.shape != (3,) or not all_finite(g):
            reason = f'goal rejected: expected 3 finite values, got {g.tolist()}'
        elif not goal_in_workspace(g, self.settings.workspace, self.settings.robot_radius):
            reason = (f'goal rejected: ({g[0]:.3f}, {g[1]:.3f}) outside workspace '
                      f'{tuple(float(v) for v in self.settings.workspace)} (robot radius '
                      f'{self.settings.robot_radius} m)')
        else:
            self.goal = g.copy()
            self.goal_reason = ''
            return ''
        self.goal = None
        self.goal_reason = reason
        self.planner.reset()
        return reason

    def set_odometry(self, t: float, pose: ArrayLike, velocity: ArrayLike) -> None:
        """Latest state: pose [x, y, θ] (odom) and velocity [v, ω] (m/s, rad/s) at t (s)."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        velocity = np.asarray(velocity, dtype=np.float64).reshape(2)
        if not (all_finite(pose) and all_finite(velocity)):
            raise InputError(f'odometry: non-finite pose {pose} or velocity {velocity}')
        self._odom = (seconds_to_ns(t), pose, velocity)

    @property
    def odometry_pose(self) -> NDArray[np.float64] | None:
        """Pose [x, y, θ] of the latest odometry, None before the first."""
        return None if self._odom is None else self._odom[1]

    def set_obstacles(self, t: float, obstacles: ArrayLike) -> None:
        """Obstacles (M, 5) [x, y, vx, vy, radius] observed at t (s; kept in stamp order)."""
        arr = np.array(obstacles, dtype=np.float64)  # a copy: callers reuse their buffers
        if arr.size == 0:
            arr = np.zeros((0, 5))
        if arr.ndim != 2 or arr.shape[1] != 5 or not all_finite(arr):
            raise InputError(f'obstacles: expected a finite (M, 5) array, got shape {arr.shape}')
        t_ns = seconds_to_ns(t)
        while self._obstacles and self._obstacles[-1][0] >= t_ns:
            self._obstacles.pop()
        self._obstacles.append((t_ns, arr))

    def obstacles_at(self, t: float) -> NDArray[np.float64]:
        """Latest obstacles with stamp ≤ t moved to t (s) at constant velocity; (0, 5) if none."""
        t_ns = seconds_to_ns(t)
        for stamp, arr in reversed(self._obstacles):
            if stamp <= t_ns:
                if stamp == t_ns or arr.shape[0] == 0:
                    return arr
                return moved_obstacles(arr, ns_to_seconds(t_ns - stamp))
        return np.zeros((0, 5))

    def turn_rates(self, t: float) -> NDArray[np.float64]:
        """Turn rate ω_h (rad/s) of each obstacle row of :meth:`obstacles_at` at t (s).

        ω = wrap(φ_a − φ_b)/(t_a − t_b), φ = atan2(vy, vx), from the latest message a with
        stamp ≤ t and the one before it, b, when both have the same rows (count and
        radii), t_a − t_b ≤ ``_TURN_RATE_MAX_GAP_S`` and both speeds exceed
        ``_TURN_RATE_MIN_SPEED``; else 0. Clipped to ±``_TURN_RATE_MAX``.
        """
        t_ns = seconds_to_ns(t)
        newer = None
        for stamp, arr in reversed(self._obstacles):
            if stamp > t_ns:
                continue
            if newer is None:
                newer = (stamp, arr)
                continue
            t_a, a = newer
            out = np.zeros(a.shape[0])
            gap = ns_to_seconds(t_a - stamp)
            if arr.shape == a.shape and a.shape[0] and 0.0 < gap <= _TURN_RATE_MAX_GAP_S:
                _kernels.turn_rates(a, arr, gap, _TURN_RATE_MIN_SPEED, _TURN_RATE_MAX, out)
            return out
        return np.zeros(0 if newer is None else newer[1].shape[0])

    # --- one tick ------------------------------------------------------------------------
    def _brake(self, t: float, pose, velocity, reason: str, solved, obs) -> PlanDecision:
        """Braking plan from :meth:`start_state` (stitched to the last plan when close).

        Braking from the odometry state at every tick re-anchored the hold 10 times a second
        on the pose the slip had moved the robot to (and on the slip's wheel speed), and the
        controller chased each new anchor: a limit cycle of ±10 N·m while holding. From the
        last plan, a robot at rest gets the same stationary reference every tick. Once that
        plan is at rest (|v| < ``_REST_SPEED``, |ω| < ``_REST_YAW_RATE``) the cross-track
        offset of the odometry from it is taken over: a base at rest cannot correct it, and
        a lateral skid would otherwise grow it to a re-anchor jump (while moving, the
        reference stays continuous instead).
        """
        self.planner.reset()
        start_pose, start_velocity, start = self.start_state(t, pose, velocity)
        if (start == 'reference' and abs(float(start_velocity[0])) < _REST_SPEED
                and abs(float(start_velocity[1])) < _REST_YAW_RATE):
            nx, ny = -math.sin(float(start_pose[2])), math.cos(float(start_pose[2]))
            lateral = (nx * (float(pose[0]) - float(start_pose[0]))
                       + ny * (float(pose[1]) - float(start_pose[1])))
            start_pose = start_pose.copy()
            start_pose[0] += lateral * nx
            start_pose[1] += lateral * ny
        plan = braking_plan(t, start_pose, start_velocity, self.settings)
        self._reference = ReferenceTrajectory.from_plan(plan)
        return PlanDecision(t, plan, reason, solved, obs, start=start)

    def brake(self, t: float, reason: str) -> PlanDecision:
        """A braking plan at t (s) from the latest odometry, whatever the goal.

        For the planner node's deactivation; the plan is None without odometry.
        """
        obs = self.obstacles_at(t)
        if self._odom is None:
            return PlanDecision(t, None, NO_ODOMETRY, None, obs)
        _, pose, velocity = self._odom
        return self._brake(t, pose, velocity, reason, None, obs)

    def start_state(self, t: float, pose: NDArray[np.float64], velocity: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
        """(pose, velocity, 'reference' | 'odometry') the plan at t (s) starts from.

        The last published plan sampled at t when the odometry pose is closer than
        ``reanchor_distance`` and ``reanchor_heading`` to it, else the odometry state. The
        sampled heading is expressed within π of the odometry heading (same branch).
        """
        ref = self._reference
        if ref is None or t < ref.t0:
            return pose, velocity, 'odometry'
        r_pose, r_vel, _ = ref.sample(t)
        dheading = wrap_angle(float(r_pose[2]) - float(pose[2]))
        distance = math.hypot(float(r_pose[0]) - float(pose[0]),
                              float(r_pose[1]) - float(pose[1]))
        if not (distance < self.policy.reanchor_distance
                and abs(dheading) < self.policy.reanchor_heading):
            return pose, velocity, 'odometry'
        r_pose[2] = float(pose[2]) + dheading
        return r_pose, r_vel, 'reference'

    def plan(self, t: float) -> PlanDecision:
        """Plan at t (s): the NMPC plan, or a braking plan with the reason.

        The plan time is t; the initial state is :meth:`start_state` of the latest
        odometry (pose and velocity, not propagated), for braking plans too.
        """
        obs = self.obstacles_at(t)
        if self._odom is None:
            return PlanDecision(t, None, NO_ODOMETRY, None, obs)
        t_odom, pose, velocity = self._odom
        age = ns_to_seconds(seconds_to_ns(t) - t_odom)
        if age > self.policy.odom_timeout:
            return self._brake(t, pose, velocity, f'odometry stale ({age:.3f} s old)', None, obs)
        if self.goal is None:
            return self._brake(t, pose, velocity, self.goal_reason, None, obs)
        start_pose, start_velocity, start = self.start_state(t, pose, velocity)
        reset_after = self.policy.solver_reset_after
        if reset_after and self._unconverged >= reset_after:
            self.planner.reset()
            self._unconverged = 0
        obs_in = obs
        if obs.shape[0] and (getattr(self.settings, 'obstacle_model', '') == 'constant_turn_rate'
                             or getattr(self.settings, 'prediction_spread', 0.0) > 0.0):
            obs_in = np.empty((obs.shape[0], 6))  # [x, y, vx, vy, r, ω]
            obs_in[:, :5] = obs
            obs_in[:, 5] = self.turn_rates(t)
        try:
            plan = self.planner.plan(t, start_pose, start_velocity, self.goal, obs_in)
        except InputError as exc:
            return self._brake(t, pose, velocity, f'planner input rejected: {exc}', None, obs)
        status = str(plan.status)
        finite = all(all_finite(np.asarray(a, dtype=np.float64))
                     for a in (plan.states, plan.velocities, plan.accelerations))
        if not finite:
            return self._brake(t, pose, velocity, 'plan has non-finite values', plan, obs)
        # An infeasible or violating plan is still published: the planner already returned
        # the least-violating of its solve, the shifted previous plan and its brake/flee
        # manoeuvres (braking included), evaluated on the predicted obstacles. An
        # obstacle-blind braking plan instead was measured to stop a robot that had to flee
        # in front of the obstacle chasing it (forced_reverse collided).
        warning = ''
        if status == PlanStatus.INFEASIBLE:
            warning = (f'planner infeasible: least-violating plan published (violation '
                       f'{float(plan.max_violation):.4f})')
        elif float(plan.max_violation) > self.policy.max_violation:
            warning = (f'constraint violation {float(plan.max_violation):.4f} > '
                       f'{self.policy.max_violation}: least-violating plan published')
        self._reference = ReferenceTrajectory.from_plan(plan)
        self._unconverged = 0 if status == PlanStatus.CONVERGED else self._unconverged + 1
        return PlanDecision(t, plan, '', plan, obs, warning, start)
