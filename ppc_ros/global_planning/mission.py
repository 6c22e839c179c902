"""A scenario's global mission: map + destinations → cost layer, route and moving goal.

Used by the in-process loop (:mod:`ppc_ros.sim`) when a scenario has ``map`` and
``destinations``: :meth:`Mission.from_scenario` loads the map, builds the cost layer
(:func:`~ppc_ros.global_planning.costmap.layered_cost`, robot radius from the scenario),
solves one PPQ-Dijkstra per destination and plans from the start; :meth:`Mission.goal`
is called at every planning tick and returns the NMPC's goal (:mod:`.route`), re-planning
when a trigger fires; :meth:`Mission.report` summarises the run against the map.
No ROS import.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning.costmap import CostLayer, disc_clearance, layered_cost
from ppc_ros.global_planning.grid import OccupancyMap, load_map
from ppc_ros.global_planning.path import path_length
from ppc_ros.global_planning.route import GlobalRoute, RouteSettings, RouteStep


class Mission:
    """The global route of one run and the record of its re-plans.

    Args:
        route: the :class:`GlobalRoute` (already holding the cost-to-go fields).
        start: the robot's start [x, y, ...] (m); the first plan starts there.
        robot_radius: for the map clearance of :meth:`report` (m).
        setup_time_s: wall time spent building the cost layer and the fields.

    Raises:
        ConfigError: a destination unreachable from the start (naming it), or none is.

    """

    def __init__(self, route: GlobalRoute, start: ArrayLike, robot_radius: float,
                 setup_time_s: float = 0.0) -> None:
        self.route = route
        self.robot_radius = float(robot_radius)
        self.setup_time_s = float(setup_time_s)
        xy = np.asarray(start, dtype=np.float64)[:2]
        costs = route.costs_at(xy)
        for i, c in enumerate(costs):
            if not math.isfinite(c):
                x, y = route.destinations[i, :2]
                raise ConfigError(f'destinations[{i}] = ({x:g}, {y:g}) m: not reachable from '
                                  f'the start ({xy[0]:g}, {xy[1]:g}) m on the map')
        try:
            first = route.replan(xy)
        except InputError as exc:
            raise ConfigError(f'start: {exc}') from None
        self.initial_destination = first.destination
        self.initial_path = first.path
        self.events: list[dict[str, Any]] = []
        self.last: RouteStep | None = None
        self.cross_track: list[float] = []  # e at every planning tick (m)

    @classmethod
    def from_scenario(cls, sc: Any, route: Mapping[str, Any] | None = None,
                      cost_layer: Mapping[str, Any] | None = None) -> Mission:
        """Build from a validated scenario (``map``, ``destinations``, ``robot_radius``).

        ``route`` overrides :class:`RouteSettings` fields, ``cost_layer`` the
        :class:`CostLayer` fields (its ``robot_radius`` defaults to the scenario's).

        Raises:
            ConfigError: bad map file, bad setting, destination off the map, in a wall or
                unreachable.

        """
        t0 = time.perf_counter()
        grid = load_map(sc.map)
        layer = CostLayer.from_dict({'robot_radius': float(sc.robot_radius),
                                     **dict(cost_layer or {})})
        settings = RouteSettings.from_dict(dict(route or {}))
        dest = np.array([np.asarray(d, dtype=np.float64) for d in sc.destinations])
        gr = GlobalRoute(grid, layered_cost(grid, layer), dest, settings,
                         snap_cells=layer.inflation_radius / grid.resolution + 1.5,
                         layer=layer)
        return cls(gr, sc.start, sc.robot_radius, time.perf_counter() - t0)

    @property
    def grid(self) -> OccupancyMap:
        """The occupancy map."""
        return self.route.grid

    @property
    def destination(self) -> int:
        """Index of the destination the current plan goes to."""
        return self.route.plan.destination

    @property
    def destination_pose(self) -> NDArray[np.float64]:
        """[x, y, θ] of the current destination."""
        return self.route.destinations[self.destination].copy()

    def goal(self, t: float, pose: ArrayLike,
             obstacles: ArrayLike | None = None) -> NDArray[np.float64]:
        """The NMPC goal [x, y, θ] at the planning tick t (s); a re-plan is recorded in ``events``.

        ``obstacles`` (M, 5) [x, y, vx, vy, radius]: what the planner sees at this tick
        (static ones blocking the path are drawn into the map, :mod:`.route`).
        """
        t0 = time.perf_counter()
        step = self.route.step(pose, obstacles)
        if step.replan:
            p = np.asarray(pose, dtype=np.float64)
            self.events.append({
                't_s': float(t), 'reason': step.replan,
                'x': float(p[0]), 'y': float(p[1]), 'destination': self.destination,
                'path_length_m': path_length(self.route.plan.path),
                'latency_ms': (time.perf_counter() - t0) * 1e3,
            })
        self.last = step
        self.cross_track.append(step.cross_track)
        return step.goal

    def report(self, poses: ArrayLike) -> dict[str, Any]:
        """Mission summary: destinations, path, re-plans and the map clearance of ``poses``.

        ``cross_track_m``: the robot's distance to the current path at the planning ticks.
        ``map_clearance_m`` is the smallest gap (m) between the robot disc and an occupied
        map cell over the run (negative: it drove into a wall the NMPC does not know; 10
        means no wall came within 10 m).
        """
        xy = np.asarray(poses, dtype=np.float64)[:, :2]
        clearance = disc_clearance(self.grid, xy, self.robot_radius, reach=10.0)
        e = np.asarray(self.cross_track) if self.cross_track else np.zeros(1)
        return {
            'destination': self.destination,
            'obstacles_drawn': len(self.route.drawn),
            'destination_pose': [float(v) for v in self.destination_pose],
            'initial_destination': self.initial_destination,
            'initial_path_length_m': path_length(self.initial_path),
            'replans': len(self.events),
            'replan_events': list(self.events),
            'map_clearance_m': float(clearance.min()) if len(clearance) else math.inf,
            'cross_track_m': {'median': float(np.median(e)),
                              'p95': float(np.percentile(e, 95)), 'max': float(e.max())},
            'setup_time_s': self.setup_time_s,
        }
