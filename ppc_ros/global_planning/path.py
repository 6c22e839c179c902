"""Paths out of a cost-to-go grid: descent to a goal, and grid ↔ map-frame conversion.

From a start cell u the descent moves to the neighbour v minimising D(v) + w(u, v), with
w(u, v) = s·(cost[u] + cost[v])/2 the edge weight of :func:`ppq_dijkstra`. When D is the
exact cost-to-go that minimum equals D(u), so D strictly decreases by w(u, v) > 0 at every
step, the descent never enters an impassable cell (D = inf there) and it ends on a goal
(D = 0) after a shortest path; the goal it reaches is the cheapest destination.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError
from ppc_ros.global_planning.grid import OccupancyMap
from ppc_ros.global_planning.ppq_kernels import D_COL, D_ROW, STEP


def descend(
    dist: NDArray[np.float64], cost: NDArray[np.float64], start: tuple[int, int]
) -> NDArray[np.int64]:
    """Cells (K, 2) of (row, col) from ``start`` to a goal (D = 0), both included.

    Raises:
        InputError: shapes differ, ``start`` off the grid, or D(start) = inf (no goal is
            reachable from there).

    """
    if dist.shape != cost.shape or dist.ndim != 2:
        raise InputError(f'dist {dist.shape} and cost {cost.shape}: expected one (H, W) shape')
    h, w = dist.shape
    r, c = int(start[0]), int(start[1])
    if not (0 <= r < h and 0 <= c < w):
        raise InputError(f'start ({r}, {c}): outside the {h}x{w} grid')
    if not math.isfinite(dist[r, c]):
        raise InputError(f'start ({r}, {c}): no destination is reachable from this cell')
    cells = [(r, c)]
    for _ in range(h * w):
        if dist[r, c] == 0.0:
            return np.array(cells, dtype=np.int64)
        best = math.inf
        br = bc = -1
        for j in range(8):
            rr = r + int(D_ROW[j])
            cc = c + int(D_COL[j])
            if not (0 <= rr < h and 0 <= cc < w) or dist[rr, cc] == math.inf:
                continue
            val = dist[rr, cc] + STEP[j] * (0.5 * (cost[r, c] + cost[rr, cc]))
            if val < best or (val == best and dist[rr, cc] < dist[br, bc]):
                best, br, bc = val, rr, cc
        if br < 0 or not dist[br, bc] < dist[r, c]:
            raise InputError(f'dist: not a cost-to-go of cost (no descent from ({r}, {c}))')
        r, c = br, bc
        cells.append((r, c))
    raise InputError('dist: descent did not reach a goal')


def nearest_reachable(
    dist: NDArray[np.float64], cell: tuple[int, int], max_cells: float
) -> tuple[int, int] | None:
    """The cell with finite D closest (Euclidean, in cells) to ``cell`` within ``max_cells``.

    ``cell`` itself when D is finite there; None when no such cell exists. Lets a robot that
    stands inside the inflation band (D = inf) start from the nearest cell it can leave by.
    Ties go to the smaller D.
    """
    h, w = dist.shape
    r, c = int(cell[0]), int(cell[1])
    if 0 <= r < h and 0 <= c < w and math.isfinite(dist[r, c]):
        return r, c
    k = int(math.floor(max_cells))
    r0, r1 = max(0, r - k), min(h, r + k + 1)
    c0, c1 = max(0, c - k), min(w, c + k + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    win = dist[r0:r1, c0:c1]
    rr, cc = np.mgrid[r0:r1, c0:c1]
    sep = np.hypot(rr - r, cc - c)
    ok = np.isfinite(win) & (sep <= max_cells)
    if not ok.any():
        return None
    order = np.lexsort((np.where(ok, win, np.inf).ravel(), np.where(ok, sep, np.inf).ravel()))
    i = order[0]
    return int(rr.ravel()[i]), int(cc.ravel()[i])


def path_length(xy: NDArray[np.float64]) -> float:
    """Sum of segment lengths of a polyline (N, 2) (m)."""
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


def world_path(
    grid: OccupancyMap,
    cells: NDArray[np.int64],
    start_xy: tuple[float, float] | None = None,
    goal_xy: tuple[float, float] | None = None,
) -> NDArray[np.float64]:
    """Map-frame polyline (N, 2) m through the centres of ``cells``.

    ``start_xy``/``goal_xy`` replace the first/last cell centre by the exact start pose and
    destination (both lie in those cells), so the path begins at the robot and ends on the
    destination.
    """
    x, y = grid.cell_to_world(cells[:, 0], cells[:, 1])
    xy = np.column_stack([x, y])
    if start_xy is not None:
        xy[0] = start_xy
    if goal_xy is not None:
        xy[-1] = goal_xy
    return xy


def path_headings(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Heading (rad) at each vertex: direction of the next segment (last: of the previous)."""
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return np.zeros(len(xy))
    d = np.diff(xy, axis=0)
    th = np.arctan2(d[:, 1], d[:, 0])
    return np.append(th, th[-1])
