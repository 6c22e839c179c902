"""The large-map figures of ``ppc-bag plot`` (paper Fig. 6), from a bag with ``/map``.

* ``map_route.png`` — the whole recorded map (walls), the cost-to-go field to the route's
  destination, every recorded ``/global_plan`` (the first solid, re-plans dashed), the
  robot's path, the start and the destination.
* ``avoidance.png`` — a zoom on the closest obstacle encounter: the walls, the robot's path
  and the obstacles' tracks ±``window_s`` round it, robot and obstacle discs at a few
  instants and the plan the robot followed at the closest approach.

The cost-to-go is recomputed from the recorded map — cost layer
(:mod:`ppc_ros.global_planning.costmap`, default settings, the bag's robot radius) and
PPQ-Dijkstra from the destination, the last pose of the last route — so the figure needs
nothing but the bag. The velocity and tracking-error views of Fig. 6 are the common
``velocities.png`` and ``tracking_error.png``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Circle
from numpy.typing import NDArray

from ppc_ros.bags.reader import bag_summary, read_messages
from ppc_ros.bags.series import BagData
from ppc_ros.errors import BagError
from ppc_ros.global_planning.costmap import CostLayer, layered_cost
from ppc_ros.global_planning.grid import OCCUPIED, OccupancyMap
from ppc_ros.global_planning.ppq import ppq_dijkstra
from ppc_ros.metrics import clearances

ROBOT_COLOR = 'tab:blue'
_WALLS = ListedColormap([(0, 0, 0, 0), (0.15, 0.15, 0.15, 1.0)])  # free clear, walls dark


@dataclass
class MissionData:
    """The recorded map and routes of a bag.

    Attributes:
        grid: the last ``/map``.
        routes: every ``/global_plan`` as (stamp s, (K, 2) path m, heading of the last pose).

    """

    grid: OccupancyMap
    routes: list[tuple[float, NDArray[np.float64], float]] = field(default_factory=list)

    @property
    def destination(self) -> NDArray[np.float64] | None:
        """[x, y, θ] of the last route's end, or None without a route."""
        if not self.routes:
            return None
        _, xy, th = self.routes[-1]
        return np.array([xy[-1, 0], xy[-1, 1], th])


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def load_mission(path) -> MissionData | None:
    """The bag's ``/map`` and ``/global_plan`` messages, or None when it has no map.

    Raises:
        BagError: a ``/map`` whose data does not match its size.

    """
    summary = bag_summary(path)
    if '/map' not in summary.topics:
        return None
    grid = None
    routes = []
    for topic, msg, _ in read_messages(summary.path, ['/map', '/global_plan']):
        if topic == '/map':
            h, w = int(msg.info.height), int(msg.info.width)
            data = np.asarray(msg.data, dtype=np.int8)
            if data.size != h * w or not msg.info.resolution > 0:
                raise BagError(f'{summary.path}: /map has {data.size} cells for {h}x{w} at '
                               f'resolution {msg.info.resolution}')
            origin = msg.info.origin.position
            grid = OccupancyMap(data.reshape(h, w), float(msg.info.resolution),
                                (float(origin.x), float(origin.y)), str(summary.path))
        elif msg.poses:
            xy = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses])
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            routes.append((t, xy, _yaw(msg.poses[-1].pose.orientation)))
    if grid is None:
        return None
    routes.sort(key=lambda r: r[0])
    return MissionData(grid, routes)


def cost_to_go(mission: MissionData, robot_radius: float) -> NDArray[np.float64] | None:
    """(H, W) cost-to-go (m·cost) to the destination on the recorded map, None if unknown."""
    dest = mission.destination
    if dest is None:
        return None
    grid = mission.grid
    cell = grid.world_to_cell(float(dest[0]), float(dest[1]))
    if not grid.contains(*cell):
        return None
    cost = layered_cost(grid, CostLayer(robot_radius=robot_radius))
    if not math.isfinite(cost[cell]):
        return None
    return ppq_dijkstra(cost, [cell]) * grid.resolution


def _extent(grid: OccupancyMap) -> tuple[float, float, float, float]:
    h, w = grid.shape
    x0, y0 = grid.origin
    return (x0, x0 + w * grid.resolution, y0, y0 + h * grid.resolution)


def _walls(ax, grid: OccupancyMap) -> None:
    ax.imshow((grid.occupancy == OCCUPIED).astype(float), origin='lower', cmap=_WALLS,
              extent=_extent(grid), interpolation='nearest', vmin=0, vmax=1)


def _map_panel(ax, data: BagData, mission: MissionData, field_, legend: bool):
    """Cost-to-go field, walls, routes, robot path, start and destination on ``ax``."""
    im = None
    if field_ is not None:
        im = ax.imshow(np.ma.masked_invalid(field_), origin='lower',
                       extent=_extent(mission.grid), cmap='viridis', interpolation='nearest')
    _walls(ax, mission.grid)
    for k, (_, xy, _) in enumerate(mission.routes):
        ax.plot(xy[:, 0], xy[:, 1], color='white' if k == 0 else 'tab:orange',
                lw=1.5 if k == 0 else 1.0, ls='-' if k == 0 else '--',
                label='route' if k == 0 else ('re-plans' if k == 1 else None))
    if data.pose.shape[0]:
        ax.plot(data.pose[:, 0], data.pose[:, 1], color='tab:red', lw=1.2, label='robot')
        ax.plot(*data.pose[0, :2], 'ws', mec='k', label='start')
    dest = mission.destination
    if dest is not None:
        ax.plot(dest[0], dest[1], marker='*', color='gold', mec='k', ms=14, ls='',
                label='destination')
    ax.set_aspect('equal', adjustable='box')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    if legend:
        ax.legend(loc='upper right', fontsize=8)
    return im


def draw_map_route(fig, data: BagData, mission: MissionData) -> None:
    """The whole map (cost-to-go, routes, robot path) and a zoom on the driven part."""
    ax_map, ax_zoom = fig.subplots(1, 2, gridspec_kw={'width_ratios': [2, 1]})
    radius = float(data.custom.get('ppc_ros.robot_radius', 0.3))
    field_ = cost_to_go(mission, radius)
    im = _map_panel(ax_map, data, mission, field_, legend=True)
    x0, x1, y0, y1 = _extent(mission.grid)
    ax_map.set_xlim(x0, x1)
    ax_map.set_ylim(y0, y1)
    ax_map.set_title(f'Map, cost-to-go and global route ({len(mission.routes)} plans)')
    _map_panel(ax_zoom, data, mission, field_, legend=False)
    pts = [xy for _, xy, _ in mission.routes] + ([data.pose[:, :2]] if data.pose.shape[0]
                                                  else [])
    if pts:
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = max(5.0, 0.1 * float(np.max(hi - lo)))
        ax_zoom.set_xlim(lo[0] - pad, hi[0] + pad)
        ax_zoom.set_ylim(lo[1] - pad, hi[1] + pad)
    ax_zoom.set_title('The driven part')
    if im is not None:
        fig.colorbar(im, ax=[ax_map, ax_zoom], label='cost-to-go to the destination [m·cost]',
                     shrink=0.8)


def closest_encounter(data: BagData) -> int | None:
    """Odom index of the smallest obstacle clearance, None without obstacles."""
    clr = clearances(data.run_series())
    if clr.size == 0 or np.all(np.isnan(clr)):
        return None
    return int(np.nanargmin(np.nanmin(np.where(np.isnan(clr), np.inf, clr), axis=1)))


def draw_avoidance(fig, data: BagData, mission: MissionData, window_s: float = 6.0,
                   instants: int = 5) -> None:
    """A zoom on the closest obstacle encounter (see the module docstring)."""
    k = closest_encounter(data)
    ax = fig.add_subplot(1, 1, 1)
    if k is None:
        ax.text(0.5, 0.5, 'no data: obstacles', ha='center', va='center',
                transform=ax.transAxes)
        ax.set_axis_off()
        return
    radius = float(data.custom.get('ppc_ros.robot_radius', 0.3))
    t_c = data.odom_t[k]
    near = (data.odom_t >= t_c - window_s) & (data.odom_t <= t_c + window_s)
    _walls(ax, mission.grid)
    path = data.pose[near]
    ax.plot(path[:, 0], path[:, 1], color=ROBOT_COLOR, lw=2, label='robot')
    pts = [path[:, :2]]
    on = (data.obstacle_t >= t_c - window_s) & (data.obstacle_t <= t_c + window_s)
    for j in range(data.obstacles.shape[1]):
        track = data.obstacles[on, j, :2]
        if np.isnan(track).all():
            continue
        ax.plot(track[:, 0], track[:, 1], color='tab:red', ls=':', lw=1,
                label='obstacle tracks' if j == 0 else None)
    idx = np.flatnonzero(near)
    chosen = np.unique(np.append(idx[np.linspace(0, len(idx) - 1, instants).astype(int)], k))
    for n, i in enumerate(chosen):
        c = f'C{n % 10}'
        x, y, th = data.pose[i]
        ax.add_patch(Circle((x, y), radius, fill=False, color=c, lw=1.5))
        ax.plot([x, x + radius * math.cos(th)], [y, y + radius * math.sin(th)], color=c)
        ax.annotate(f't={data.odom_t[i]:.1f}s', (x, y), textcoords='offset points',
                    xytext=(4, 4), fontsize=8, color=c)
        j = int(np.searchsorted(data.obstacle_t, data.odom_t[i], side='right') - 1)
        if j >= 0:
            dt = data.odom_t[i] - data.obstacle_t[j]
            for ob in data.obstacles[j]:
                if np.isnan(ob).any():
                    continue
                centre = (ob[0] + ob[2] * dt, ob[1] + ob[3] * dt)
                if math.hypot(centre[0] - x, centre[1] - y) <= 4.0:
                    ax.add_patch(Circle(centre, ob[4], color=c, alpha=0.3))
                    pts.append(np.array([centre]))
    stamps = np.array([p.t for p in data.plans])
    if stamps.shape[0]:
        j = int(np.searchsorted(stamps, t_c, side='right') - 1)
        if j >= 0:
            st = data.plans[j].states
            ax.plot(st[:, 0], st[:, 1], color='k', ls='--', marker='.', ms=3,
                    label=f'plan at t={stamps[j]:.1f}s')
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - 1.0, allp.max(axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect('equal', adjustable='box')
    clr = np.nanmin(clearances(data.run_series())[k])
    ax.set_title(f'Closest encounter at t = {t_c:.1f} s (clearance {100 * clr:.1f} cm)')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
