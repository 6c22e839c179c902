"""What the planner plans from, and what it publishes when no good plan exists (no ROS).

The planner node and the in-process loop both run this each planning tick t_k:

* the latest odometry state (pose, body velocity [vx, ωz]) — older than
  ``odom_timeout_s`` means stale: brake from it;
* the goal — rejected (with the reason) when the robot disc there leaves the workspace Ψ;
  no goal: brake and hold;
* the latest obstacles with stamp t_o ≤ t_k, moved to t_k at constant velocity
  (x + vx·(t_k − t_o), y + vy·(t_k − t_o)), an (M, 5) array [x, y, vx, vy, radius];
* ``NmpcPlanner.plan``; a plan with non-finite values is replaced by ``braking_plan``
  (decelerate to rest within the acceleration limits) and the planner's warm start dropped.
  An ``infeasible`` plan, or one violating constraints by more than ``max_violation``, is
  published with a ``warning``: the planner returns the least-violating of its solve, its
  shifted previous plan and its brake/flee manoeuvres, so braking blindly cannot be safer.

Every outcome is a :class:`PlanDecision` with the reason, never an exception.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.geometry import ns_to_seconds
from ppc_ros.planning import braking_plan

# Reasons (diagnostics ``fallback_reason``); '' = the NMPC plan was used.
NO_ODOMETRY = 'no odometry'
NO_GOAL = 'no goal'


@dataclass(frozen=True)
class PlanningPolicy:
    """When the planner supervisor distrusts its inputs or the solver.

    Attributes:
        odom_timeout_s: odometry older than this at the planning time is stale (s, sim time).
        max_violation: constraint violation of a published plan above which the decision
            carries a warning (m for clearance / workspace, the planner's units).
        obstacle_history: obstacle messages kept to pick "latest with stamp ≤ t_k" (count).

    """

    odom_timeout_s: float = 0.2
    max_violation: float = 0.05
    obstacle_history: int = 16

    def __post_init__(self) -> None:
        if not (math.isfinite(self.odom_timeout_s) and self.odom_timeout_s > 0.0):
            raise ConfigError(f'PlanningPolicy.odom_timeout_s: must be > 0 s, got '
                              f'{self.odom_timeout_s!r}')
        if not (math.isfinite(self.max_violation) and self.max_violation >= 0.0):
            raise ConfigError(f'PlanningPolicy.max_violation: must be >= 0, got '
                              f'{self.max_violation!r}')
        if int(self.obstacle_history) < 1:
            raise ConfigError(f'PlanningPolicy.obstacle_history: must be >= 1, got '
                              f'{self.obstacle_history!r}')


@dataclass(frozen=True)
class PlanDecision:
    """The outcome of one planning tick.

    Attributes:
        t_ns: plan time (ns) = the stamp to publish.
        plan: the Plan to publish (NMPC or braking), None when no odometry was ever received.
        fallback_reason: '' when the NMPC plan is used, else why braking was published.
        solved: the NMPC Plan of this tick (its solve time, iterations, residual ...) or
            None when the solver did not run.
        obstacles: (M, 5) obstacles the plan used, at t_k.
        warning: '' or why the published NMPC plan is not a good one (infeasible, or a
            constraint violation above the policy's ``max_violation``).

    """

    t_ns: int
    plan: Any
    fallback_reason: str
    solved: Any
    obstacles: NDArray[np.float64]
    warning: str = ''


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

    # --- inputs --------------------------------------------------------------------------
    def set_goal(self, goal: ArrayLike) -> str:
        """Set the goal [x, y, θ]; return '' if accepted, else the reason it was rejected.

        A rejected goal also clears the current one: the vehicle brakes and holds rather
        than keep driving to a goal the user replaced.
        """
        g = np.asarray(goal, dtype=np.float64).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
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

    def set_odometry(self, t_ns: int, pose: ArrayLike, velocity: ArrayLike) -> None:
        """Latest state: pose [x, y, θ] (odom) and velocity [v, ω] (m/s, rad/s) at t_ns."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        velocity = np.asarray(velocity, dtype=np.float64).reshape(2)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(velocity))):
            raise InputError(f'odometry: non-finite pose {pose} or velocity {velocity}')
        self._odom = (int(t_ns), pose, velocity)

    @property
    def odometry_stamp_ns(self) -> int | None:
        """Stamp of the latest odometry (ns), None before the first."""
        return None if self._odom is None else self._odom[0]

    def set_obstacles(self, t_ns: int, obstacles: ArrayLike) -> None:
        """Obstacles (M, 5) [x, y, vx, vy, radius] observed at t_ns (kept in stamp order)."""
        arr = np.array(obstacles, dtype=np.float64)  # a copy: callers reuse their buffers
        if arr.size == 0:
            arr = np.zeros((0, 5))
        if arr.ndim != 2 or arr.shape[1] != 5 or not np.all(np.isfinite(arr)):
            raise InputError(f'obstacles: expected a finite (M, 5) array, got shape {arr.shape}')
        t_ns = int(t_ns)
        while self._obstacles and self._obstacles[-1][0] >= t_ns:
            self._obstacles.pop()
        self._obstacles.append((t_ns, arr))

    @property
    def latest_obstacle_stamp_ns(self) -> int | None:
        """Stamp of the newest obstacle message (ns), None before the first."""
        return self._obstacles[-1][0] if self._obstacles else None

    def obstacles_at(self, t_ns: int) -> NDArray[np.float64]:
        """Latest obstacles with stamp ≤ t_ns moved to t_ns at constant velocity; (0, 5) if none."""
        for stamp, arr in reversed(self._obstacles):
            if stamp <= t_ns:
                if stamp == t_ns or arr.shape[0] == 0:
                    return arr
                dt = ns_to_seconds(int(t_ns) - stamp)
                out = arr.copy()
                out[:, 0] += dt * arr[:, 2]
                out[:, 1] += dt * arr[:, 3]
                return out
        return np.zeros((0, 5))

    # --- one tick ------------------------------------------------------------------------
    def _brake(self, t_ns: int, pose, velocity, reason: str, solved, obs) -> PlanDecision:
        self.planner.reset()
        plan = braking_plan(ns_to_seconds(t_ns), pose, velocity, self.settings)
        return PlanDecision(t_ns, plan, reason, solved, obs)

    def plan(self, t_ns: int) -> PlanDecision:
        """Plan at t_ns (ns): the NMPC plan, or a braking plan with the reason.

        The plan time is t_ns; the initial state is the latest odometry (its pose and
        velocity, not propagated).
        """
        t_ns = int(t_ns)
        obs = self.obstacles_at(t_ns)
        if self._odom is None:
            return PlanDecision(t_ns, None, NO_ODOMETRY, None, obs)
        t_odom, pose, velocity = self._odom
        age = ns_to_seconds(t_ns - t_odom)
        if age > self.policy.odom_timeout_s:
            return self._brake(t_ns, pose, velocity, f'odometry stale ({age:.3f} s old)', None,
                               obs)
        if self.goal is None:
            return self._brake(t_ns, pose, velocity, self.goal_reason, None, obs)
        try:
            plan = self.planner.plan(ns_to_seconds(t_ns), pose, velocity, self.goal, obs)
        except InputError as exc:
            return self._brake(t_ns, pose, velocity, f'planner input rejected: {exc}', None,
                               obs)
        status = str(plan.status)
        finite = all(
            np.all(np.isfinite(np.asarray(a)))
            for a in (plan.states, plan.velocities, plan.accelerations)
        )
        if not finite:
            return self._brake(t_ns, pose, velocity, 'plan has non-finite values', plan, obs)
        # An infeasible or violating plan is still published: the planner already returned
        # the least-violating of its solve, the shifted previous plan and its brake/flee
        # manoeuvres (braking included), evaluated on the predicted obstacles. An
        # obstacle-blind braking plan instead was measured to stop a robot that had to flee
        # in front of the obstacle chasing it (forced_reverse collided).
        warning = ''
        if status == 'infeasible':
            warning = (f'planner infeasible: least-violating plan published (violation '
                       f'{float(plan.max_violation):.4f})')
        elif float(plan.max_violation) > self.policy.max_violation:
            warning = (f'constraint violation {float(plan.max_violation):.4f} > '
                       f'{self.policy.max_violation}: least-violating plan published')
        return PlanDecision(t_ns, plan, '', plan, obs, warning)
