"""Every node's parameters for one graph run, from the Components ``ppc-sim`` builds.

All algorithm settings are written out in full, so the nodes run with exactly the
in-process loop's values whatever their shipped defaults (:func:`node_parameters`).
"""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ppc_ros.settings import plain_value
from ppc_ros.sim import TS_NS
from ppc_ros.tools.graph.budget import DeliveryBudget
from ppc_ros.tools.graph.layout import BEFORE_PLANT, MISSION_BEFORE_PLANT, has_mission

# Lockstep waits (wall time) of the nodes: long, so a loaded host slows a run down instead of
# making it take a different path; the watcher's stall timeout is longer still.
LOCKSTEP_WAIT_S = 20.0


def settings_values(settings: Any) -> dict[str, Any]:
    """A settings dataclass → ROS parameter values (vectors → float lists, None → [])."""
    return {f.name: plain_value(getattr(settings, f.name)) for f in fields(settings)}


def _plant_parameters(c, mode: str, rate: float,
                      budget: DeliveryBudget | None = None) -> dict[str, Any]:
    """The plant node's parameters: start state, true vehicle, disturbance, pacing.

    ``/clock`` is published only on obstacle and planning ticks (``clock_divider`` = the
    gcd of both periods in steps): every node takes its time from message stamps
    (docs/lockstep.md), the obstacle publisher needs the clock only at its own period and a
    lockstep planner plans at the ticks it sees on ``/clock``, so a per-step ``/clock``
    would cost ~6 deliveries per step (every ``use_sim_time`` node's time source) for
    nothing. ``/disturbance`` goes out
    every ``budget.viewer_divider`` steps; ``/diagnostics`` (the watcher's progress feed)
    at the obstacle period.
    """
    budget = budget or DeliveryBudget()
    from ppc_ros.plant.disturbance import spec_to_parameters

    sc = c.scenario
    p = c.plant_params
    v0, w0 = sc.plant.get('initial_velocity', (0.0, 0.0))
    out: dict[str, Any] = {
        'mode': mode,
        'base': c.options.base,
        'rate': float(rate),
        'control_period': TS_NS * 1e-9,
        'substeps': 4,  # Plant's default max_substep = Ts / 4, as ppc_ros.sim uses
        'initial_x': float(sc.start[0]),
        'initial_y': float(sc.start[1]),
        'initial_theta': float(sc.start[2]),
        'initial_v': float(v0),
        'initial_omega': float(w0),
        'tau_max': p.tau_max,
        'clock_divider': math.gcd(c.options.obstacle_every, c.options.plan_every),
        'disturbance_divider': budget.viewer_divider,
        'lockstep_timeout': LOCKSTEP_WAIT_S,
        # the t_0 state again every 0.1 s until the controller, released once the recorder
        # has the plant's topics, answers (it may have to match the plant first)
        'startup_republish_period': 0.1,
        'wait_for_command': mode == 'realtime',
    }
    if budget.watch == 'diagnostics':
        out['diagnostics_period'] = c.options.obstacle_every * TS_NS * 1e-9
    for name in ('b', 'r', 'd', 'm', 'm_w', 'J_c', 'J', 'J_m'):
        out[f'vehicle.{name}'] = getattr(p, name)
    out.update({f'velocity_base.{k}': v for k, v in c.velocity_base.to_dict().items()})
    out.update(spec_to_parameters(dict(sc.disturbance)))
    return out


def _obstacle_parameters(c) -> dict[str, Any]:
    """The obstacle node's parameters: scenario file, rate, readers to match before t = 0."""
    readers = (MISSION_BEFORE_PLANT if has_mission(c.scenario) else BEFORE_PLANT)['/obstacles'][1]
    return {'scenario': str(c.scenario.path), 'rate': c.options.obstacle_rate_hz,
            'wait_for_subscribers': readers}


def _controller_parameters(c, mode: str, budget: DeliveryBudget | None = None
                           ) -> dict[str, Any]:
    """The controller node's parameters: watchdogs, publish dividers, ControllerSettings.

    A velocity base's controller (``output: cmd_vel``) takes the pose and twist of ``/odom``
    (what a robot's base provides); the torque controller takes ``/plant_state``.
    """
    from ppc_ros.tracking_supervisor import SupervisorSettings

    budget = budget or DeliveryBudget()
    sup = SupervisorSettings()  # what ppc_ros.sim's TrackingSupervisor uses
    return {
        'mode': mode,
        'hold': True,  # released by ppc-graph once every node matched the plant
        'state_input': 'odom' if c.options.base == 'velocity' else 'plant_state',
        'planner_period': 1.0 / c.options.planner_rate_hz,
        'reference_wait_timeout': LOCKSTEP_WAIT_S,
        **settings_values(sup),
        'cmd_vel_divider': budget.viewer_divider,
        'disturbance_estimate_divider': budget.viewer_divider,
        **settings_values(c.controller_settings),
    }


def node_parameters(c, mode: str, rate: float, bag: Path,
                    budget: DeliveryBudget | None = None,
                    live_port: int | None = None) -> dict[str, dict[str, Any]]:
    """Every node's parameters for this run, from the same Components ``ppc-sim`` builds.

    All algorithm settings are written out in full (not only the scenario's overrides), so
    the nodes run with exactly the in-process loop's values whatever their shipped defaults.
    ``live_port``: also the live view's, serving on that port.
    """
    sc, opts = c.scenario, c.options
    budget = budget or DeliveryBudget()
    period = 1.0 / opts.obstacle_rate_hz
    planner = {
        'mode': mode,
        **settings_values(c.planning_policy),
        'rate': opts.planner_rate_hz,
        'control_period': TS_NS * 1e-9,
        'obstacle_period': period if mode == 'lockstep' else 0.0,
        'obstacle_wait_timeout': LOCKSTEP_WAIT_S,
        # the mission's goal: a respawned planner resumes it without a new /goal_pose (a
        # route mission's goal comes from the latched /global_plan instead)
        'goal': [] if has_mission(sc) else [float(v) for v in sc.goal],
        **settings_values(c.planner_settings),
    }
    recorder = {
        'output': str(bag),
        'scenario': str(sc.name),
        'robot_radius': float(sc.robot_radius),
        'goal_position_tolerance': float(sc.goal_tolerance['position_m']),
        'goal_heading_tolerance': float(sc.goal_tolerance['heading_rad']),
        'planner_a_v_max': float(c.planner_settings.a_v_max),
        'planner_a_omega_max': float(c.planner_settings.a_omega_max),
        'publish_dividers': ','.join(f'{t}:{n}' for t, n in
                                     budget.dividers(opts.base).items()),
        # every graph topic is subscribed at start-up (types known) and every publisher
        # here is reliable and volatile: discovery only watches for others (each pass
        # queries the graph for all 16 topics)
        'discovery_period': 1.0,
    }
    out = {
        'planner': planner,
        'recorder': recorder,
        'obstacles': _obstacle_parameters(c),
        'plant': _plant_parameters(c, mode, rate, budget),
        'controller': _controller_parameters(c, mode, budget),
    }
    if live_port is not None:
        out['live'] = _live_parameters(c, live_port, budget)
    if has_mission(sc):
        out['global_planner'] = _global_planner_parameters(c)
        planner.update({f'route.{k}': v for k, v in _route_settings(c).items()
                        if k in ('lookahead', 'corridor', 'heading_window')})
    if not planner['goal']:
        del planner['goal']  # an empty list is not a typed parameter value
    return out


def _live_parameters(c, port: int, budget: DeliveryBudget) -> dict[str, Any]:
    """The live view of the run: its robot radius, the planner's horizon, the viewer rate.

    Only topics at <= 20 Hz are taken (``per_step_topics`` false): the robot's state and
    torques come from the plant's and controller's /diagnostics, so the live view adds no
    delivery to the loop's per-step topics.
    """
    ps = c.planner_settings
    return {
        'port': int(port),
        'robot_radius': float(c.scenario.robot_radius),
        'prediction_horizon': float(ps.horizon * ps.dt),
        'stage_period': float(ps.dt),
        'divider': budget.viewer_divider,
        'control_period': TS_NS * 1e-9,
        'per_step_topics': False,
    }


def _route_settings(c) -> dict[str, float]:
    """The route settings the in-process mission uses (``ppc_ros.sim._mission``)."""
    from dataclasses import asdict

    from ppc_ros.global_planning.route import RouteSettings

    return asdict(RouteSettings.from_dict(dict(c.scenario.route or {})))


def _global_planner_parameters(c) -> dict[str, Any]:
    """The global planner of a mission: the in-process loop's map, cost layer and route."""
    from dataclasses import asdict

    from ppc_ros.global_planning.costmap import CostLayer

    sc = c.scenario
    layer = asdict(CostLayer.from_dict({'robot_radius': float(sc.robot_radius),
                                        **dict(sc.cost_layer or {})}))
    dest = np.array([np.asarray(d, dtype=float) for d in sc.destinations])
    return {
        'map': str(sc.map),
        'destinations': [float(v) for v in dest[:, :2].reshape(-1)],
        'destination_headings': [float(v) for v in dest[:, 2]],
        'robot_radius': layer['robot_radius'],
        **{f'cost_layer.{k}': layer[k] for k in ('margin', 'wall_weight', 'wall_decay')},
        **{f'route.{k}': v for k, v in _route_settings(c).items()},
        'route_period': 1.0 / c.options.planner_rate_hz,
        'frame_id': 'odom',
    }
