"""``global_planner`` node: PPQ-Dijkstra on an occupancy map to the cheapest of several goals.

Loads a ``map_server`` map (YAML + PGM, :mod:`ppc_ros.global_planning.grid`), inflates its
obstacles by ``inflation_radius``, and computes once the cost-to-go D to the nearest of the
``destinations`` (:func:`ppc_ros.global_planning.ppq_dijkstra`, every destination a goal at
once). Each ``/odom`` pose is then planned by descending D from the robot's cell
(:mod:`ppc_ros.global_planning.path`), which ends at the cheapest destination.

Topics:

* ``/map`` (nav_msgs/OccupancyGrid, reliable, transient local): the map as loaded (not
  inflated), published at start-up and whenever ``map`` changes.
* ``/global_plan`` (nav_msgs/Path, reliable, transient local): robot position → cell centres
  → the chosen destination, stamped with the odometry stamp, in ``frame_id``. Published on
  the first odometry, after the robot has moved ``replan_distance`` from the last plan's
  start, and after ``map``, ``inflation_radius`` or ``destinations`` change.
* ``/odom`` (nav_msgs/Odometry, best effort, so it hears reliable publishers too): the pose.
  No tf is used: the ``odom_frame_id`` frame is taken to coincide with ``frame_id``
  (the simulator's world frame). A malformed message (NaN, wrong frame) is logged
  (throttled) and ignored. A robot inside the inflation band starts its plan from the
  nearest cell (within inflation_radius + 1.5 cells) from which a destination is reachable.
* ``/diagnostics``: solve time of the PPQ-Dijkstra, descent time, destination chosen, path
  length and cost; WARN when the robot is off the map or no destination is reachable.

A bad ``map``, an odd-length ``destinations`` list or a destination off the map or inside an
(inflated) obstacle stops the node at start-up with exit code 2 naming the parameter; the
same at run time is rejected by the parameter callback and the old plan stays.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from numpy.typing import NDArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ppc_ros.conversions.diagnostics import OK, WARN, diagnostic_array
from ppc_ros.conversions.global_plan import occupancy_grid_msg, path_msg
from ppc_ros.conversions.state import odometry_to_arrays
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning import ppq_dijkstra
from ppc_ros.global_planning.grid import OccupancyMap, cost_grid, load_map
from ppc_ros.global_planning.path import (
    descend,
    nearest_reachable,
    path_headings,
    path_length,
    world_path,
)
from ppc_ros.nodes.common import (
    ParameterError,
    ParamSpec,
    declare_parameters,
    parse_help,
    run_node,
)
from ppc_ros.nodes.settings_params import with_default_params_file

NAME = 'global_planner'
SUMMARY = (
    'Global planner: PPQ-Dijkstra cost-to-go on an occupancy map (/map) to the cheapest of '
    'several destinations; /global_plan (nav_msgs/Path) from the /odom pose.'
)
SPECS = [
    ParamSpec('map', 'demo', 'shipped map name (config/maps/<name>.yaml) or path to a '
              'map_server YAML (image, resolution, origin, occupied_thresh, free_thresh, '
              'negate)'),
    ParamSpec('destinations', [34.0, 8.0, 34.0, -8.0, 22.0, 8.0], 'destinations as a flat '
              'list x1, y1, x2, y2, ... in frame_id; the plan goes to the cheapest', 'm'),
    ParamSpec('inflation_radius', 0.5, 'cells whose centre is within this distance of an '
              'occupied cell centre are impassable', 'm', 0.0, 1000.0),
    ParamSpec('replan_distance', 0.5, 'replan when the robot is this far from the last '
              "plan's start (0: on every /odom)", 'm', 0.0, 1.0e6),
    ParamSpec('frame_id', 'map', 'frame of the map, the destinations and /global_plan',
              read_only=True),
    ParamSpec('odom_frame_id', 'odom', 'header.frame_id expected on /odom; taken to coincide '
              'with frame_id (no tf lookup)', read_only=True),
]
_DYNAMIC = ('map', 'destinations', 'inflation_radius')


def resolve_map(name: str) -> Path:
    """A shipped map name (``config/maps/<name>.yaml``) or a path to a map YAML."""
    if name and '/' not in name and not name.endswith(('.yaml', '.yml')):
        from ppc_ros.resources import config_path

        return config_path(f'maps/{name}.yaml')
    return Path(name)


@dataclass(frozen=True)
class Solution:
    """A loaded map, its cost grid and the cost-to-go to the destinations."""

    grid: OccupancyMap
    cost: NDArray[np.float64]
    dist: NDArray[np.float64]
    destinations: NDArray[np.float64]  # (G, 2) m
    goal_cells: tuple[tuple[int, int], ...]
    solve_time_s: float


def solve(map_name: str, destinations: Sequence[float], inflation_radius: float,
          grid: OccupancyMap | None = None) -> Solution:
    """Load (unless ``grid`` is given), inflate and run PPQ-Dijkstra from every destination.

    Raises:
        ConfigError: naming ``map``, ``destinations`` or ``inflation_radius``.

    """
    if grid is None:
        try:
            grid = load_map(resolve_map(map_name))
        except (ConfigError, OSError) as exc:
            raise ConfigError(f"parameter 'map': {exc}") from None
    flat = [float(v) for v in destinations]
    if len(flat) < 2 or len(flat) % 2:
        raise ConfigError(f"parameter 'destinations': expected x1, y1, x2, y2, ... (an even, "
                          f'non-zero count), got {len(flat)} values')
    dest = np.array(flat).reshape(-1, 2)
    cost = cost_grid(grid, inflation_radius)
    cells = []
    for i, (x, y) in enumerate(dest):
        rc = grid.world_to_cell(x, y)
        if not (math.isfinite(x) and math.isfinite(y)) or not grid.contains(*rc):
            raise ConfigError(f"parameter 'destinations': destination {i} ({x}, {y}) m is off "
                              f'the map {grid.source}')
        if not math.isfinite(cost[rc]):
            raise ConfigError(f"parameter 'destinations': destination {i} ({x}, {y}) m is in "
                              f'an obstacle or within inflation_radius={inflation_radius} m '
                              'of one')
        cells.append(rc)
    t0 = time.perf_counter()
    dist = ppq_dijkstra(cost, cells)
    return Solution(grid, cost, dist, dest, tuple(cells), time.perf_counter() - t0)


class GlobalPlannerNode(Node):
    """The ``global_planner`` node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NAME)
        v = declare_parameters(self, SPECS)
        self._frame = v['frame_id']
        self._odom_frame = v['odom_frame_id']
        self._replan_distance = float(v['replan_distance'])
        self._values = {k: v[k] for k in _DYNAMIC}
        try:
            self._sol = solve(v['map'], v['destinations'], v['inflation_radius'])
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._map_pub = self.create_publisher(OccupancyGrid, 'map', latched)
        self._plan_pub = self.create_publisher(PathMsg, 'global_plan', latched)
        self._diag_pub = self.create_publisher(
            DiagnosticArray, 'diagnostics',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(Odometry, 'odom', self._on_odom,
                                 QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._last_start: NDArray[np.float64] | None = None
        self._stale = True
        self._plans = 0
        self._bad_odom = 0
        self._newest_odom_ns = -1
        self._last_warn_diag = -math.inf
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._publish_map()
        h, w = self._sol.grid.shape
        self.get_logger().info(
            f'global_planner ready: map {self._sol.grid.source} ({w}x{h} cells at '
            f'{self._sol.grid.resolution} m), {len(self._sol.goal_cells)} destinations, '
            f'PPQ-Dijkstra {self._sol.solve_time_s * 1e3:.1f} ms'
        )

    def _publish_map(self) -> None:
        g = self._sol.grid
        self._map_pub.publish(occupancy_grid_msg(self.get_clock().now().nanoseconds,
                                                 g.occupancy, g.resolution, g.origin,
                                                 self._frame))

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Re-solve when the map, inflation or destinations change; reject what fails."""
        new = dict(self._values)
        replan_distance = self._replan_distance
        for p in params:
            if p.name in _DYNAMIC:
                new[p.name] = p.value
            elif p.name == 'replan_distance':
                replan_distance = float(p.value)
        if new == self._values:
            self._replan_distance = replan_distance
            return SetParametersResult(successful=True)
        map_changed = new['map'] != self._values['map']
        try:
            sol = solve(new['map'], new['destinations'], new['inflation_radius'],
                        grid=None if map_changed else self._sol.grid)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._sol = sol
        self._values = new
        self._replan_distance = replan_distance
        self._stale = True
        if map_changed:
            self._publish_map()
        self.get_logger().info(f'destinations/map changed: re-solved in '
                               f'{sol.solve_time_s * 1e3:.1f} ms')
        return SetParametersResult(successful=True)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            t_ns, pose, _ = odometry_to_arrays(msg, frame_id=self._odom_frame,
                                               child_frame_id=msg.child_frame_id)
        except InputError as exc:
            self._bad_odom += 1
            self.get_logger().warning(f'/odom ignored: {exc}', throttle_duration_sec=1.0)
            return
        if t_ns < self._newest_odom_ns:  # time never goes back (docs/robustness.md)
            self.get_logger().warning(
                f'/odom stamped {t_ns} ns is older than the newest ({self._newest_odom_ns} '
                'ns): ignored (time never goes back)', throttle_duration_sec=1.0)
            return
        self._newest_odom_ns = t_ns
        xy = pose[:2]
        if (not self._stale and self._last_start is not None
                and math.hypot(*(xy - self._last_start)) < self._replan_distance):
            return
        self._plan(t_ns, xy)

    def _plan(self, t_ns: int, xy: NDArray[np.float64]) -> None:
        sol = self._sol
        cell = sol.grid.world_to_cell(float(xy[0]), float(xy[1]))
        t0 = time.perf_counter()
        try:
            if not sol.grid.contains(*cell):
                raise InputError(f'robot at ({xy[0]:.3f}, {xy[1]:.3f}) m is off the map')
            # inside the inflation band D = inf: start from the nearest cell that has a way out
            snap = nearest_reachable(sol.dist, cell,
                                     self._values['inflation_radius'] / sol.grid.resolution + 1.5)
            if snap is None:
                raise InputError(f'no destination is reachable from ({xy[0]:.3f}, '
                                 f'{xy[1]:.3f}) m')
            cell = snap
            cells = descend(sol.dist, sol.cost, cell)
        except InputError as exc:
            self.get_logger().warning(f'no global plan: {exc}', throttle_duration_sec=1.0)
            now = time.monotonic()
            if now - self._last_warn_diag >= 1.0:
                self._last_warn_diag = now
                self._diag_pub.publish(diagnostic_array(
                    t_ns, NAME, WARN, f'no plan: {exc}',
                    {'solve_time_s': sol.solve_time_s, 'plans': self._plans,
                     'bad_odom': self._bad_odom}))
            return
        goal = sol.goal_cells.index(tuple(int(v) for v in cells[-1]))
        path_xy = world_path(sol.grid, cells, start_xy=tuple(xy),
                             goal_xy=tuple(sol.destinations[goal]))
        extract_s = time.perf_counter() - t0
        self._plan_pub.publish(path_msg(t_ns, path_xy, path_headings(path_xy), self._frame))
        self._last_start = np.array(xy, dtype=np.float64)
        self._stale = False
        self._plans += 1
        length = path_length(path_xy)
        self._diag_pub.publish(diagnostic_array(
            t_ns, NAME, OK, f'plan to destination {goal} ({length:.2f} m)',
            {
                'solve_time_s': sol.solve_time_s,
                'extract_time_s': extract_s,
                'destination': goal,
                'destination_x': float(sol.destinations[goal, 0]),
                'destination_y': float(sol.destinations[goal, 1]),
                'path_length_m': length,
                'cost_to_go': float(sol.dist[cell]) * sol.grid.resolution,
                'path_cells': len(cells),
                'grid': f'{sol.grid.shape[1]}x{sol.grid.shape[0]}',
                'plans': self._plans,
                'bad_odom': self._bad_odom,
            }))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run ppc_ros global_planner`` / ``ppc-global_planner``."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(GlobalPlannerNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
