"""``global_planner`` node: the global route to the cheapest destination, re-planned on triggers.

A thin adapter round :class:`ppc_ros.global_planning.route.GlobalRoute`, the object the
in-process loop runs (``ppc_ros.global_planning.mission``): the map (``map_server`` YAML +
PGM) with the cost layer of :mod:`ppc_ros.global_planning.costmap` (inflation by
``robot_radius`` + ``cost_layer.margin``, a wall-distance term), one PPQ-Dijkstra cost-to-go
field per destination, and the route's re-plan triggers (docs/global_planner.md): the robot
left the corridor round the path, another destination became cheaper, or a static obstacle
the map does not know blocks the path ahead (it is drawn into the cost grid).

Details: docs/reference.md, "Code notes".
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from numpy.typing import NDArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2

from ppc_ros.conversions.diagnostics import OK, WARN, diagnostic_array
from ppc_ros.conversions.global_plan import occupancy_grid_msg, path_msg
from ppc_ros.conversions.obstacles import pointcloud_to_obstacles
from ppc_ros.conversions.state import odometry_to_arrays
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning.costmap import CostLayer, layered_cost
from ppc_ros.global_planning.grid import load_map
from ppc_ros.global_planning.path import path_headings, path_length
from ppc_ros.global_planning.route import GlobalRoute, RouteSettings
from ppc_ros.nodes.common import KeyedWarnings, ParameterError, ParamSpec, parse_help, run_node
from ppc_ros.nodes.lifecycle import ManagedNode
from ppc_ros.nodes.settings_params import (
    declare_all,
    settings_from_values,
    settings_param_specs,
    with_default_params_file,
)
from ppc_ros.planning_supervisor import moved_obstacles

NAME = 'global_planner'
SUMMARY = (
    'Global planner: PPQ-Dijkstra cost-to-go on an occupancy map (/map) to the cheapest of '
    'several destinations; /global_plan (nav_msgs/Path) from /odom, re-planned when the robot '
    'leaves its corridor, a destination becomes cheaper or an obstacle blocks it.'
)
_LAYER_KEYS = ('margin', 'wall_weight', 'wall_decay')
SPECS = [
    ParamSpec('map', 'demo', 'shipped map name (config/maps/<name>.yaml) or path to a map_server '
              'YAML'),
    ParamSpec('destinations', [34.0, 8.0, 34.0, -8.0, 22.0, 8.0], 'destinations as a flat '
              'list x1, y1, x2, y2, ... in frame_id; the route goes to the cheapest', 'm'),
    ParamSpec('destination_headings', [], 'heading of each destination (the last pose of '
              '/global_plan, where the planner parks); empty: 0 for every one', 'rad'),
    *settings_param_specs(CostLayer, only=('robot_radius',)),
    *settings_param_specs(CostLayer, 'cost_layer.', _LAYER_KEYS),
    *settings_param_specs(RouteSettings, 'route.'),
    ParamSpec('route_period', 0.0, 'step the route on /odom stamps that are multiples of this '
              '(sim time); 0: every /odom', 's', 0.0, 10.0, read_only=True),
    ParamSpec('frame_id', 'map', 'frame of the map, the destinations and /global_plan',
              read_only=True),
    ParamSpec('odom_frame_id', 'odom', 'header.frame_id expected on /odom and /obstacles; '
              'taken to coincide with frame_id (no tf lookup)', read_only=True),
]
_DYNAMIC = ('map', 'destinations', 'destination_headings')


def resolve_map(name: str) -> Path:
    """A shipped map name (``config/maps/<name>.yaml``) or a path to a map YAML."""
    if name and '/' not in name and not name.endswith(('.yaml', '.yml')):
        from ppc_ros.resources import config_path

        return config_path(f'maps/{name}.yaml')
    return Path(name)


def destination_poses(destinations: Sequence[float],
                      headings: Sequence[float] | None) -> NDArray[np.float64]:
    """(G, 3) poses from the flat x, y list and the headings (None or empty: 0 each).

    Raises:
        ConfigError: naming ``destinations`` or ``destination_headings``.

    """
    flat = [float(v) for v in destinations]
    if len(flat) < 2 or len(flat) % 2:
        raise ConfigError(f"parameter 'destinations': expected x1, y1, x2, y2, ... (an even, "
                          f'non-zero count), got {len(flat)} values')
    xy = np.array(flat).reshape(-1, 2)
    th = np.zeros(len(xy)) if not headings else np.array([float(v) for v in headings])
    if th.shape != (len(xy),) or not np.all(np.isfinite(th)):
        raise ConfigError(f"parameter 'destination_headings': expected {len(xy)} finite "
                          f'values (one per destination) or none, got {len(th)}')
    return np.column_stack([xy, th])


def build_route(map_name: str, destinations: Sequence[float],
                headings: Sequence[float] | None, layer: CostLayer,
                settings: RouteSettings) -> GlobalRoute:
    """Load the map, build the cost layer and solve every destination's field.

    Raises:
        ConfigError: naming ``map`` or ``destinations`` (off the map, in a wall or its
            inflation band).

    """
    try:
        grid = load_map(resolve_map(map_name))
    except (ConfigError, OSError) as exc:
        raise ConfigError(f"parameter 'map': {exc}") from None
    poses = destination_poses(destinations, headings)
    try:
        return GlobalRoute(grid, layered_cost(grid, layer), poses, settings,
                           snap_cells=layer.inflation_radius / grid.resolution + 1.5,
                           layer=layer)
    except ConfigError as exc:
        raise ConfigError(f"parameter 'destinations': {exc}") from None


class GlobalPlannerNode(ManagedNode):
    """The ``global_planner`` node (see the module docstring); managed (docs/reference.md).

    Activation publishes the map (latched) and the route again at the next ``/odom``.
    """

    def __init__(self) -> None:
        super().__init__(NAME)

    def configure(self) -> None:
        """Parameters, map, cost layer and cost-to-go fields, publishers, subscriptions."""
        self._warn = KeyedWarnings(self.get_logger())
        v = declare_all(self, SPECS)
        self._frame = v['frame_id']
        self._odom_frame = v['odom_frame_id']
        self._period_ns = int(round(v['route_period'] * 1e9))
        self._values = {k: v[k] for k in _DYNAMIC}
        try:
            layer = settings_from_values(CostLayer, v, 'cost_layer.')
            self._layer = replace(layer, robot_radius=v['robot_radius'])
            self._settings = settings_from_values(RouteSettings, v, 'route.')
            self._route = build_route(v['map'], v['destinations'], v['destination_headings'],
                                      self._layer, self._settings)
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._map_pub = self.managed_publisher(OccupancyGrid, 'map', latched)
        self._plan_pub = self.managed_publisher(PathMsg, 'global_plan', latched)
        self._diag_pub = self.managed_publisher(
            DiagnosticArray, 'diagnostics',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.managed_subscription(Odometry, 'odom', self._on_odom,
                                  QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.managed_subscription(PointCloud2, 'obstacles', self._on_obstacles,
                                  QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
        self._obstacles: tuple[int, NDArray[np.float64]] | None = None
        self._published = None  # the RoutePlan last published
        self._plans = 0
        self._bad_input = 0
        self._newest_odom_ns = -1
        self._last_warn_diag = -math.inf
        self.managed_parameters_callback(self._on_set_parameters)
        h, w = self._route.grid.shape
        self.get_logger().info(
            f'global_planner configured: map {self._route.grid.source} ({w}x{h} cells at '
            f'{self._route.grid.resolution} m), {len(self._route.goal_cells)} destinations, '
            f'PPQ-Dijkstra {self._route.solve_time_s * 1e3:.1f} ms')

    def activate(self) -> None:
        """The map now; the route at the next /odom (even if unchanged)."""
        self._published = None
        self._publish_map()

    def _publish_map(self) -> None:
        g = self._route.grid
        self._map_pub.publish(occupancy_grid_msg(self.get_clock().now().nanoseconds,
                                                 g.occupancy, g.resolution, g.origin,
                                                 self._frame))

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Rebuild the route when the map or destinations change; reject what fails."""
        new = dict(self._values)
        for p in params:
            if p.name in _DYNAMIC:
                new[p.name] = p.value
        if new == self._values:
            return SetParametersResult(successful=True)
        try:
            route = build_route(new['map'], new['destinations'], new['destination_headings'],
                                self._layer, self._settings)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        map_changed = new['map'] != self._values['map']
        self._route, self._values, self._published = route, new, None
        if map_changed:
            self._publish_map()
        self.get_logger().info(f'destinations/map changed: re-solved in '
                               f'{route.solve_time_s * 1e3:.1f} ms')
        return SetParametersResult(successful=True)

    def _on_obstacles(self, msg: PointCloud2) -> None:
        try:
            t_ns, arr, _ = pointcloud_to_obstacles(msg, self._odom_frame)
        except InputError as exc:
            self._bad_input += 1
            self._warn('obstacles', f'/obstacles ignored: {exc}')
            return
        if self._obstacles is not None and t_ns < self._obstacles[0]:
            self._warn('obstacles_back', f'/obstacles stamped {t_ns} ns is older than the newest '
                       f'({self._obstacles[0]} ns): ignored (time never goes back)')
            return
        self._obstacles = (t_ns, arr)

    def _obstacles_at(self, t_ns: int) -> NDArray[np.float64] | None:
        """The latest cloud moved to ``t_ns`` at constant velocity (None: none yet)."""
        if self._obstacles is None:
            return None
        stamp, arr = self._obstacles
        return moved_obstacles(arr, max(0, t_ns - stamp) * 1e-9)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            t_ns, pose, _ = odometry_to_arrays(msg, frame_id=self._odom_frame,
                                               child_frame_id=msg.child_frame_id)
        except InputError as exc:
            self._bad_input += 1
            self._warn('odom', f'/odom ignored: {exc}')
            return
        if t_ns < self._newest_odom_ns:
            self._warn('odom_back', f'/odom stamped {t_ns} ns is older than the newest '
                       f'({self._newest_odom_ns} ns): ignored (time never goes back)')
            return
        self._newest_odom_ns = t_ns
        if self._period_ns and t_ns % self._period_ns and self._published is not None:
            return
        self._step(t_ns, pose)

    def _step(self, t_ns: int, pose: NDArray[np.float64]) -> None:
        route = self._route
        t0 = time.perf_counter()
        try:
            step = route.step(pose, self._obstacles_at(t_ns))
        except InputError as exc:
            self._warn('no_plan', f'no global plan: {exc}')
            now = time.monotonic()
            if now - self._last_warn_diag >= 1.0:
                self._last_warn_diag = now
                self._diag_pub.publish(diagnostic_array(
                    t_ns, NAME, WARN, f'no plan: {exc}',
                    {'plans': self._plans, 'replans': route.replans,
                     'bad_input': self._bad_input}))
            return
        plan = route.plan
        if plan is self._published:
            return
        step_s = time.perf_counter() - t0
        headings = path_headings(plan.path)
        headings[-1] = route.destinations[plan.destination, 2]
        self._plan_pub.publish(path_msg(t_ns, plan.path, headings, self._frame))
        self._published = plan
        self._plans += 1
        length = path_length(plan.path)
        self.get_logger().info(f'route to destination {plan.destination} ({length:.1f} m; '
                               f'{plan.reason})')
        self._diag_pub.publish(diagnostic_array(
            t_ns, NAME, OK, f'plan to destination {plan.destination} ({length:.2f} m)',
            {
                'reason': plan.reason,
                'solve_time_s': route.solve_time_s,
                'step_time_s': step_s,
                'destination': plan.destination,
                'destination_x': float(route.destinations[plan.destination, 0]),
                'destination_y': float(route.destinations[plan.destination, 1]),
                'path_length_m': length,
                'cost_to_go': plan.cost_to_go,
                'cross_track_m': step.cross_track,
                'obstacles_drawn': len(route.drawn),
                'grid': f'{route.grid.shape[1]}x{route.grid.shape[0]}',
                'plans': self._plans,
                'replans': route.replans,
                'bad_input': self._bad_input,
            }))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run ppc_ros global_planner`` / ``ppc-global_planner``."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(GlobalPlannerNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
