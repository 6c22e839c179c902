"""NMPC planner: the optimal control problem, PANOC and its numba kernels (SPEC §3, §9)."""

from ppc_ros.planning.braking import braking_plan
from ppc_ros.planning.plan import STATUSES, Plan
from ppc_ros.planning.planner import NmpcPlanner
from ppc_ros.planning.settings import PlannerSettings

__all__ = ['NmpcPlanner', 'Plan', 'PlannerSettings', 'STATUSES', 'braking_plan']
