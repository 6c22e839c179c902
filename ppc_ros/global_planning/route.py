"""Route coupling: the global path turned into the NMPC planner's moving goal (issue 19).

The global path P (K, 2) m is a polyline with arc length s ∈ [0, S]. At every planning
tick the robot's progress s* along P (monotone) gives the goal P(s* + lookahead), or the
destination itself on the last stretch; leaving the corridor, a cheaper destination or a
static obstacle on the path triggers a re-plan.

The lookahead should exceed the distance the horizon reaches, N·dt·v_max (1.9 s · 1.5 m/s
≈ 2.9 m with N = 19, dt = 0.1 s): a goal within reach makes the NMPC slow down to stop on
it, a goal much farther lets it cut corners. :class:`GlobalRoute` holds the cost-to-go
fields (one PPQ-Dijkstra per destination) and re-plans by descending them;
:class:`RouteFollower` is the per-tick part and needs no map.
The steps in detail: docs/global_planner.md, "Code notes".
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning.costmap import CostLayer
from ppc_ros.global_planning.grid import OccupancyMap
from ppc_ros.global_planning.path import descend, nearest_reachable, world_path
from ppc_ros.global_planning.ppq import ppq_dijkstra
from ppc_ros.settings import build, check, setting

NO_REPLAN = ''
LEFT_CORRIDOR = 'left_corridor'
CHEAPER_DESTINATION = 'cheaper_destination'
BLOCKED = 'blocked'


@dataclass(frozen=True)
class RouteSettings:
    """Settings of the route coupling (module docstring); each field declared once below."""

    lookahead: float = setting(4.0, 'L, arc length from the progress point on the path to the '
                               'moving goal', unit='m', low=0.1, high=100.0, runtime=False)
    corridor: float = setting(2.5, 'half-width of the corridor round the path; farther: '
                              're-plan', unit='m', low=0.1, high=100.0, runtime=False)
    switch_margin: float = setting(1.0, 'a destination cheaper by more than this (cost-to-go) '
                                   'is switched to', unit='m*cost', low=0.0, high=1.0e6,
                                   runtime=False)
    heading_window: float = setting(1.5, "half-length of the chord giving the path's heading "
                                    "at the goal (0: the segment's)", unit='m', low=0.0,
                                    high=50.0, runtime=False)
    block_range: float = setting(15.0, 'arc length ahead checked for blocking obstacles (0: '
                                 'never)', unit='m', low=0.0, high=1000.0, runtime=False)
    block_clearance: float = setting(1.0, 'an obstacle within its radius + this of the path '
                                     'blocks it', unit='m', low=0.0, high=100.0, runtime=False)
    block_speed: float = setting(0.05, 'obstacles at most this fast count as static',
                                 unit='m/s', low=0.0, high=10.0, runtime=False)

    def __post_init__(self) -> None:
        check(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> RouteSettings:
        """Build from a mapping; unknown keys raise ConfigError naming them."""
        return build(cls, values)


# --- polyline geometry ---------------------------------------------------------------------


def _check_path(path: ArrayLike) -> NDArray[np.float64]:
    xy = np.asarray(path, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 1 or not np.all(np.isfinite(xy)):
        raise InputError(f'path: expected a finite (K, 2) array, K >= 1, got shape {xy.shape}')
    return xy


def arc_length(path: ArrayLike) -> NDArray[np.float64]:
    """Cumulative arc length s (K,) m of a polyline (K, 2); s[0] = 0."""
    xy = _check_path(path)
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def point_at(path: NDArray[np.float64], s_cum: NDArray[np.float64], s: float
             ) -> NDArray[np.float64]:
    """P(s) (2,) m, s clamped to [0, S]."""
    if len(path) == 1:
        return path[0].copy()
    s = min(max(float(s), 0.0), float(s_cum[-1]))
    i = int(np.searchsorted(s_cum, s, side='right')) - 1
    i = min(max(i, 0), len(path) - 2)
    seg = s_cum[i + 1] - s_cum[i]
    f = 0.0 if seg <= 0.0 else (s - s_cum[i]) / seg
    return path[i] + f * (path[i + 1] - path[i])


def heading_at(path: NDArray[np.float64], s_cum: NDArray[np.float64], s: float,
               window: float) -> float:
    """Path heading (rad) at s: direction of P(s + h) − P(s − h), h = ``window``.

    With ``window`` 0 (or a degenerate chord) the heading of the segment containing s.
    """
    if len(path) < 2:
        return 0.0
    if window > 0.0:
        d = point_at(path, s_cum, s + window) - point_at(path, s_cum, s - window)
        if math.hypot(d[0], d[1]) > 1e-9:
            return math.atan2(d[1], d[0])
    i = int(np.searchsorted(s_cum, min(max(s, 0.0), s_cum[-1]), side='right')) - 1
    i = min(max(i, 0), len(path) - 2)
    while i > 0 and s_cum[i + 1] - s_cum[i] <= 0.0:
        i -= 1
    d = path[i + 1] - path[i]
    return math.atan2(d[1], d[0])


def project(path: NDArray[np.float64], s_cum: NDArray[np.float64], point: ArrayLike,
            s_min: float = 0.0, s_max: float = math.inf) -> tuple[float, float]:
    """(s*, e): arc length of the nearest point of the path to ``point`` and its distance.

    Only the part of the path with s ∈ [s_min, s_max] is searched (s_min ≤ s_max).
    """
    p = np.asarray(point, dtype=np.float64)[:2]
    if len(path) == 1:
        return 0.0, float(math.hypot(*(p - path[0])))
    s_lo = min(max(s_min, 0.0), s_cum[-1])
    s_hi = min(max(s_max, s_lo), s_cum[-1])
    i0 = min(max(int(np.searchsorted(s_cum, s_lo, side='right')) - 1, 0), len(path) - 2)
    i1 = min(int(np.searchsorted(s_cum, s_hi, side='left')), len(path) - 1)
    i1 = max(i1, i0 + 1)
    a = path[i0:i1]
    b = path[i0 + 1 : i1 + 1]
    ab = b - a
    len2 = np.einsum('ij,ij->i', ab, ab)
    f = np.where(len2 > 0.0, np.einsum('ij,ij->i', p - a, ab) / np.where(len2 > 0, len2, 1.0),
                 0.0)
    s_seg = s_cum[i0:i1] + np.clip(f, 0.0, 1.0) * np.sqrt(len2)
    s_seg = np.clip(s_seg, s_lo, s_hi)  # the window may cut the first / last segment
    qx = np.interp(s_seg, s_cum, path[:, 0])
    qy = np.interp(s_seg, s_cum, path[:, 1])
    dist = np.hypot(qx - p[0], qy - p[1])
    best = int(np.argmin(dist))
    return float(s_seg[best]), float(dist[best])


# --- the per-tick follower -------------------------------------------------------------------


@dataclass(frozen=True)
class RouteStep:
    """One tick of :class:`RouteFollower`.

    Attributes:
        goal: the NMPC's goal [x, y, θ] (m, m, rad).
        progress: s*, arc length of the robot's progress point (m).
        cross_track: e, the robot's distance to the path near s* (m).
        final: the goal is the destination pose (the last stretch of the path).
        replan: '' or the re-plan trigger (``left_corridor``; ``cheaper_destination`` is
            decided by :class:`GlobalRoute`).

    """

    goal: NDArray[np.float64]
    progress: float
    cross_track: float
    final: bool
    replan: str = NO_REPLAN


class RouteFollower:
    """Moving goal along one global path to one destination pose (module docstring, 1–3).

    Args:
        path: (K, 2) m, from (near) the robot to the destination.
        destination: the destination pose [x, y, θ]; the goal on the last stretch.
        settings: lookahead, corridor, heading window.

    """

    def __init__(self, path: ArrayLike, destination: ArrayLike,
                 settings: RouteSettings | None = None) -> None:
        self.path = _check_path(path).copy()
        self.s_cum = arc_length(self.path)
        dest = np.asarray(destination, dtype=np.float64).reshape(-1)
        if dest.shape != (3,) or not np.all(np.isfinite(dest)):
            raise InputError(f'destination: expected finite [x, y, theta], got {dest.tolist()}')
        self.destination = dest
        self.settings = settings or RouteSettings()
        self.progress = 0.0
        self.final = False

    @property
    def length(self) -> float:
        """S, the path's length (m)."""
        return float(self.s_cum[-1])

    def step(self, pose: ArrayLike) -> RouteStep:
        """Advance the progress point to the robot at ``pose`` and return the goal."""
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
        if p.shape[0] < 2 or not np.all(np.isfinite(p[:2])):
            raise InputError(f'pose: expected finite [x, y, ...], got {p.tolist()}')
        st = self.settings
        s, e = project(self.path, self.s_cum, p[:2], self.progress,
                       self.progress + st.lookahead + st.corridor)
        self.progress = max(self.progress, s)
        if self.progress + st.lookahead >= self.length:
            self.final = True
        replan = LEFT_CORRIDOR if e > st.corridor else NO_REPLAN
        if self.final:
            return RouteStep(self.destination.copy(), self.progress, e, True, replan)
        s_goal = self.progress + st.lookahead
        xy = point_at(self.path, self.s_cum, s_goal)
        th = heading_at(self.path, self.s_cum, s_goal, st.heading_window)
        return RouteStep(np.array([xy[0], xy[1], th]), self.progress, e, False, replan)


# --- the global part: cost-to-go fields and re-planning --------------------------------------


def cheapest(costs: Sequence[float]) -> int:
    """Index of the smallest finite cost-to-go (the first on ties); −1 if none is finite."""
    arr = np.asarray(costs, dtype=np.float64)
    if arr.size == 0 or not np.isfinite(arr).any():
        return -1
    return int(np.argmin(np.where(np.isfinite(arr), arr, np.inf)))


def cheaper_destination(costs: Sequence[float], current: int, margin: float) -> int:
    """The destination to switch to, or −1: the cheapest, if it beats ``current`` by > margin.

    ``costs`` are the destinations' cost-to-go at the robot's cell; an unreachable current
    destination (inf) is beaten by any reachable one.
    """
    best = cheapest(costs)
    if best < 0 or best == current:
        return -1
    cur = float(costs[current]) if 0 <= current < len(costs) else math.inf
    return best if cur - float(costs[best]) > margin else -1


@dataclass(frozen=True)
class RoutePlan:
    """A global plan: path (K, 2) m from the robot to ``destination`` (index)."""

    path: NDArray[np.float64]
    destination: int
    cost_to_go: float  # m·cost, at the start cell
    reason: str  # 'start', or the re-plan trigger


class GlobalRoute:
    """Cost-to-go fields of every destination, the current plan and its follower.

    Args:
        grid: the occupancy map.
        cost: its cost grid (H, W) (e.g. :func:`~ppc_ros.global_planning.costmap.layered_cost`).
        destinations: (G, 3) poses [x, y, θ] in the map frame.
        settings: route settings.
        snap_cells: a robot on an impassable cell (inside the inflation band) plans from the
            nearest reachable cell within this many cells.
        layer: the cost layer ``cost`` was built with; a blocking obstacle drawn into the
            cost grid is inflated by its inflation radius (None: not inflated).

    Raises:
        ConfigError: a destination off the map or on an impassable cell, naming its index.

    """

    def __init__(self, grid: OccupancyMap, cost: NDArray[np.float64], destinations: ArrayLike,
                 settings: RouteSettings | None = None, snap_cells: float = 3.0,
                 layer: CostLayer | None = None) -> None:
        dest = np.asarray(destinations, dtype=np.float64)
        if dest.ndim != 2 or dest.shape[1] != 3 or len(dest) == 0 \
                or not np.all(np.isfinite(dest)):
            raise ConfigError(f'destinations: expected a finite (G, 3) array of poses, got '
                              f'shape {dest.shape}')
        if cost.shape != grid.shape:
            raise ConfigError(f'cost: shape {cost.shape} differs from the map {grid.shape}')
        cells = []
        for i, (x, y, _) in enumerate(dest):
            rc = grid.world_to_cell(x, y)
            if not grid.contains(*rc):
                raise ConfigError(f'destinations[{i}] = ({x:g}, {y:g}) m: off the map '
                                  f'{grid.source or "(in memory)"}')
            if not math.isfinite(cost[rc]):
                raise ConfigError(f'destinations[{i}] = ({x:g}, {y:g}) m: in an obstacle or '
                                  'within the inflation radius of one')
            cells.append(rc)
        self.grid = grid
        self.cost = cost
        self.layer = layer
        self.destinations = dest
        self.goal_cells = tuple(cells)
        self.settings = settings or RouteSettings()
        self.snap_cells = float(snap_cells)
        self.fields: list[NDArray[np.float64]] = [np.empty(0)] * len(cells)
        self.stale: set[int] = set()  # fields older than the cost grid: lower bounds only
        self.solve_time_s = 0.0
        self._solve(range(len(cells)))
        self.plan: RoutePlan | None = None
        self.follower: RouteFollower | None = None
        self.replans = 0
        self.drawn: list[tuple[float, float, float]] = []  # obstacles drawn into the map

    def _solve(self, indices) -> None:
        """PPQ-Dijkstra of the destinations ``indices``, one field each (comparable costs)."""
        t0 = time.perf_counter()
        for i in indices:
            rc = self.goal_cells[i]
            self.fields[i] = (ppq_dijkstra(self.cost, [rc]) if math.isfinite(self.cost[rc])
                              else np.full(self.cost.shape, math.inf))
            self.stale.discard(i)
        self.solve_time_s = time.perf_counter() - t0

    def _fresh_cheapest(self, cell: tuple[int, int]) -> int:
        """The cheapest destination from ``cell``, re-solving stale candidates first.

        A stale field is a lower bound (drawing obstacles only raises costs), so a stale
        destination that looks cheapest is re-solved and the choice repeated.
        """
        while True:
            best = cheapest([f[cell] for f in self.fields])
            if best not in self.stale:
                return best
            self._solve([best])

    def costs_at(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Cost-to-go (G,) m·cost of each destination from the cell of ``xy`` (inf: none)."""
        cell = self._cell(xy)
        if cell is None:
            return np.full(len(self.fields), math.inf)
        return np.array([f[cell] for f in self.fields]) * self.grid.resolution

    def _cell(self, xy: ArrayLike) -> tuple[int, int] | None:
        x, y = (float(v) for v in np.asarray(xy, dtype=np.float64)[:2])
        rc = self.grid.world_to_cell(x, y)
        if not self.grid.contains(*rc):
            return None
        if len(self.stale) == len(self.fields):
            self._solve(range(len(self.fields)))
        best = None
        for i, f in enumerate(self.fields):  # the nearest cell with a finite cost-to-go
            if i in self.stale:  # in a fresh field (a stale one may pass a drawn obstacle)
                continue
            snap = nearest_reachable(f, rc, self.snap_cells)
            if snap is not None and (best is None or math.dist(snap, rc) < math.dist(best, rc)):
                best = snap
        return best

    def replan(self, xy: ArrayLike, reason: str = 'start') -> RoutePlan:
        """Plan from ``xy`` to the cheapest destination and restart the follower there.

        Raises:
            InputError: ``xy`` off the map or no destination reachable from it.

        """
        p = np.asarray(xy, dtype=np.float64)[:2]
        cell = self._cell(p)
        if cell is None:
            raise InputError(f'robot at ({p[0]:.3f}, {p[1]:.3f}) m: off the map or no '
                             'destination is reachable from there')
        best = self._fresh_cheapest(cell)
        costs = np.array([f[cell] for f in self.fields])
        if best < 0:
            raise InputError(f'robot at ({p[0]:.3f}, {p[1]:.3f}) m: no destination is '
                             'reachable from there')
        cells = descend(self.fields[best], self.cost, cell)
        path = world_path(self.grid, cells, start_xy=(float(p[0]), float(p[1])),
                          goal_xy=tuple(self.destinations[best, :2]))
        self.plan = RoutePlan(path, best, float(costs[best]) * self.grid.resolution, reason)
        self.follower = RouteFollower(path, self.destinations[best], self.settings)
        if reason != 'start':
            self.replans += 1
        return self.plan

    def blocking(self, obstacles: ArrayLike) -> list[tuple[float, float, float]]:
        """Static obstacles (x, y, radius) near the path ahead that are not yet drawn.

        ``obstacles`` (M, 5) [x, y, vx, vy, radius]; "near" and "ahead" as in the module
        docstring (``block_speed``, ``block_clearance``, ``block_range``).
        """
        st = self.settings
        f = self.follower
        obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 5)
        if st.block_range <= 0.0 or f is None or len(obs) == 0:
            return []
        out = []
        for x, y, vx, vy, r in obs:
            if math.hypot(vx, vy) > st.block_speed:
                continue
            if any(math.hypot(x - dx, y - dy) < 0.5 * self.grid.resolution
                   for dx, dy, _ in self.drawn):
                continue
            _, e = project(f.path, f.s_cum, (x, y), f.progress, f.progress + st.block_range)
            if e <= r + st.block_clearance:
                out.append((float(x), float(y), float(r)))
        return out

    def draw(self, discs: Sequence[tuple[float, float, float]]) -> None:
        """Draw obstacle discs (x, y, radius) m into the cost grid and re-solve the fields.

        Every cell whose centre is within radius + ``block_clearance`` + the layer's
        inflation radius (0 without a layer) of the disc's centre becomes impassable, so
        the new path is no longer "near" the obstacle; the layer's wall term is not
        extended round it (a 5 m wall term swung the path metres aside on open ground).
        The current destination's field is re-solved at once, the others are marked stale
        (lower bounds) and re-solved when one of them could become the cheapest.
        """
        res = self.grid.resolution
        h, w = self.grid.shape
        inflate = self.layer.inflation_radius if self.layer is not None else 0.0
        cost = self.cost.copy()
        for x, y, r in discs:
            reach = r + self.settings.block_clearance + inflate
            k = int(math.ceil(reach / res)) + 1
            r0, c0 = self.grid.world_to_cell(x, y)
            rows = np.arange(max(0, r0 - k), min(h, r0 + k + 1))
            cols = np.arange(max(0, c0 - k), min(w, c0 + k + 1))
            self.drawn.append((float(x), float(y), float(r)))
            if len(rows) == 0 or len(cols) == 0:
                continue
            cx, cy = self.grid.cell_to_world(rows[:, None], cols[None, :])
            block = np.hypot(cx - x, cy - y) <= max(reach, 0.5 * res)
            sub = cost[np.ix_(rows, cols)]
            sub[block] = math.inf
            cost[np.ix_(rows, cols)] = sub
        self.cost = cost
        # the current destination's field now; the others when they could be chosen
        current = self.plan.destination if self.plan is not None else None
        self.stale.update(i for i in range(len(self.fields)) if i != current)
        self._solve([] if current is None else [current])

    def step(self, pose: ArrayLike, obstacles: ArrayLike | None = None) -> RouteStep:
        """The NMPC goal at ``pose``; re-plans first when a trigger fires (module doc, 3).

        ``obstacles`` (M, 5) [x, y, vx, vy, radius] are the ones the robot sees (None:
        no blocking test). The returned step's ``replan`` names the trigger that caused a
        re-plan this tick.
        """
        if self.follower is None or self.plan is None:
            self.replan(pose)
        out = self.follower.step(pose)
        reason = out.replan
        if obstacles is not None:
            discs = self.blocking(obstacles)
            if discs:
                self.draw(discs)
                reason = BLOCKED
        if not reason and not out.final:
            switch = cheaper_destination(self.costs_at(pose), self.plan.destination,
                                         self.settings.switch_margin)
            while switch in self.stale:  # a lower bound: solve it, then decide again
                self._solve([switch])
                switch = cheaper_destination(self.costs_at(pose), self.plan.destination,
                                             self.settings.switch_margin)
            if switch >= 0:
                reason = CHEAPER_DESTINATION
        if reason:
            self.replan(pose, reason)
            out = self.follower.step(pose)
            out = RouteStep(out.goal, out.progress, out.cross_track, out.final, reason)
        return out
