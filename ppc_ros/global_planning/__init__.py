"""Global planning: PPQ-Dijkstra cost-to-go on an occupancy grid and path extraction.

No ROS import: the ``global_planner`` node (``ppc_ros.nodes.global_planner_node``) adapts
these to ``/map``, ``/odom`` and ``/global_plan``.
"""

from ppc_ros.global_planning.ppq import ppq_dijkstra

__all__ = ['ppq_dijkstra']
