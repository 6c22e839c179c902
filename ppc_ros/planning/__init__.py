"""NMPC planner: the optimal control problem, PANOC and its numba kernels (SPEC §3, §9)."""

from ppc_ros.planning.braking import braking_plan
from ppc_ros.planning.plan import Plan, PlanStatus
from ppc_ros.planning.planner import NmpcPlanner
from ppc_ros.planning.settings import PlannerSettings

__all__ = ['NmpcPlanner', 'Plan', 'PlanStatus', 'PlannerSettings', 'braking_plan']
