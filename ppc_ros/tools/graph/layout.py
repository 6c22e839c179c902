"""The graph's layout: its nodes in start order and the endpoints each start phase waits for.

Endpoint counts are (minimum publishers, minimum subscribers) per topic, not counting
ppc-graph's own probe; a velocity base and a mission change them (:func:`topic_expectations`,
:data:`MISSION_BEFORE_PLANT`).
"""

from __future__ import annotations

# node name -> module started with ``python -m``; order = start order.
NODES: dict[str, str] = {
    'recorder': 'ppc_ros.nodes.recorder_node',
    'live': 'ppc_ros.nodes.live_node',  # only with --live (Foxglove WebSocket server)
    'obstacles': 'sim_node.obstacle_node',
    'global_planner': 'ppc_ros.nodes.global_planner_node',  # only for a mission (map + dests)
    'planner': 'ppc_ros.nodes.planner_node',
    'controller': 'ppc_ros.nodes.controller_node',
    'plant': 'sim_node.plant_node',
}
# Lifecycle nodes (ppc_ros.nodes.lifecycle): started with autostart false, then configured and
# activated by ppc-graph (or, with --external-lifecycle, by another manager).
MANAGED = frozenset({'obstacles', 'global_planner', 'planner', 'controller', 'plant'})

# topic -> (minimum publishers, minimum subscribers), not counting this script's own probe.
# Before the plant starts: every other node is up and subscribed (the recorder subscribes to
# every topic, so it is in each subscriber count).
BEFORE_PLANT: dict[str, tuple[int, int]] = {
    '/plant_state': (0, 2),  # -> controller (its one state input per step), recorder
    '/odom': (0, 2),  # -> planner, recorder
    '/joint_states': (0, 1),  # -> recorder
    '/clock': (0, 3),  # -> obstacles, planner, recorder (+ every use_sim_time time source)
    '/obstacles': (1, 2),  # obstacles -> planner, recorder
    '/reference_trajectory': (1, 2),  # planner -> controller, recorder
    '/wheel_torque': (1, 1),  # controller -> recorder (the plant comes next)
    '/controller/reference': (1, 1),  # controller -> recorder
    '/goal_pose': (0, 2),  # (us) -> planner, recorder
}
# After the plant started: its publishers and its command subscription.
WITH_PLANT: dict[str, tuple[int, int]] = {
    '/plant_state': (1, 2),
    '/odom': (1, 2),
    '/joint_states': (1, 1),
    '/clock': (1, 3),
    '/wheel_torque': (1, 2),  # controller -> plant, recorder
}
# A velocity base (``--base velocity``): the controller takes /odom and sends /cmd_vel.
VELOCITY_BEFORE_PLANT: dict[str, tuple[int, int]] = {
    **{t: n for t, n in BEFORE_PLANT.items() if t != '/wheel_torque'},
    '/plant_state': (0, 1),  # -> recorder
    '/odom': (0, 3),  # -> controller, planner, recorder
    '/cmd_vel': (1, 1),  # controller -> recorder (the plant comes next)
}
VELOCITY_WITH_PLANT: dict[str, tuple[int, int]] = {
    **{t: n for t, n in WITH_PLANT.items() if t != '/wheel_torque'},
    '/plant_state': (1, 1),
    '/odom': (1, 3),
    '/cmd_vel': (1, 2),  # controller -> plant, recorder
}


def topic_expectations(base: str) -> tuple[dict, dict]:
    """(before the plant, with the plant) endpoint counts for ``sim.base`` = ``base``."""
    if base == 'velocity':
        return VELOCITY_BEFORE_PLANT, VELOCITY_WITH_PLANT
    return BEFORE_PLANT, WITH_PLANT


# A mission's global planner: its route reaches the planner and the recorder before the plant.
MISSION_BEFORE_PLANT: dict[str, tuple[int, int]] = {
    '/global_plan': (1, 2),  # global_planner -> planner, recorder
    '/map': (1, 1),  # global_planner -> recorder
    '/obstacles': (1, 3),  # obstacles -> planner, global_planner, recorder
}


def has_mission(scenario) -> bool:
    """A scenario with a map and destinations runs the global planner (docs/global_planner.md)."""
    return scenario.map is not None and len(scenario.destinations) > 0


def graph_nodes(scenario, live: bool = False) -> list[str]:
    """The nodes of ``scenario``'s graph, in start order (``live``: with the live view)."""
    return [n for n in NODES if (n != 'global_planner' or has_mission(scenario))
            and (n != 'live' or live)]


# The plant's per-step topics the bag must hold before the lockstep loop starts.
PLANT_TOPICS = ('/plant_state', '/odom', '/joint_states', '/clock')
STATUS_TOPIC = '/recorder/status'  # the recorder's DiagnosticArray: messages per topic
