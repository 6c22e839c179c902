"""Cost layer of the global planner: inflation by the robot's size and a wall-distance field.

With d(u) the distance (m) from cell u's centre to the nearest occupied cell centre
(Euclidean distance transform of the occupancy grid, ``inf`` on a map without walls):

    cost(u) = inf                              if u is occupied or d(u) ≤ r + margin
    cost(u) = unknown_cost                     if u is unknown
    cost(u) = 1 + wall_weight · exp(−d(u) / wall_decay)   otherwise

so the cheapest route keeps to the middle of roads and passages (a cell at the wall costs up
to 1 + wall_weight, one ``wall_decay`` away 1 + wall_weight/e) while the robot disc of radius
r keeps ``margin`` from every obstacle cell centre. ``wall_weight = 0`` gives the binary
grid of :func:`~ppc_ros.global_planning.grid.cost_grid`.

Details: docs/global_planner.md, "Code notes".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.errors import InputError
from ppc_ros.global_planning.grid import OCCUPIED, UNKNOWN, OccupancyMap
from ppc_ros.settings import build, check, setting


@dataclass(frozen=True)
class CostLayer:
    """Settings of :func:`layered_cost` (module docstring); each field declared once below."""

    robot_radius: float = setting(0.3, "r, robot disc radius of the cost layer's inflation",
                                  unit='m', low=0.0, high=100.0, runtime=False)
    margin: float = setting(0.5, 'cells whose centre is within robot_radius + this of an '
                            'occupied cell centre are impassable', unit='m', low=0.0,
                            high=100.0, runtime=False)
    wall_weight: float = setting(9.0, 'peak extra cost next to a wall (cost = 1 + '
                                 'w*exp(-d/decay)); 0: a binary grid', low=0.0, high=1.0e3,
                                 runtime=False)
    wall_decay: float = setting(5.0, 'λ, decay length of the wall term', unit='m', low=0.0,
                                high=1.0e3, low_open=True, runtime=False)
    unknown_cost: float = setting(math.inf, 'cost of an unknown cell (inf: impassable)',
                                  low=1.0, finite=False, runtime=False)

    def __post_init__(self) -> None:
        check(self)

    @property
    def inflation_radius(self) -> float:
        """r + margin (m): cells whose centre is this close to an obstacle centre are inf."""
        return self.robot_radius + self.margin

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> CostLayer:
        """Build from a mapping; unknown keys raise ConfigError naming them."""
        return build(cls, values)


def wall_distance(grid: OccupancyMap) -> NDArray[np.float64]:
    """d (H, W): distance (m) from each cell centre to the nearest occupied cell centre.

    0 on occupied cells; ``inf`` everywhere when the map has no occupied cell.
    """
    blocked = grid.occupancy == OCCUPIED
    if not blocked.any():
        return np.full(grid.shape, math.inf)
    from scipy.ndimage import distance_transform_edt  # here: keeps it out of node start-up

    return distance_transform_edt(~blocked) * grid.resolution


def layered_cost(grid: OccupancyMap, layer: CostLayer | None = None) -> NDArray[np.float64]:
    """Traversal cost (H, W) for :func:`~ppc_ros.global_planning.ppq_dijkstra` (module doc).

    Every finite value is ≥ 1; occupied cells and cells within ``layer.inflation_radius``
    (m, centre to centre, with a 1e-9-cell allowance so a radius of exactly k cells counts)
    of one are ``inf``; unknown cells cost ``layer.unknown_cost``.
    """
    layer = layer or CostLayer()
    d = wall_distance(grid)
    with np.errstate(over='ignore'):
        cost = 1.0 + layer.wall_weight * np.exp(-d / layer.wall_decay)
    cost[grid.occupancy == UNKNOWN] = layer.unknown_cost
    cost[d <= layer.inflation_radius + 1e-9 * grid.resolution] = math.inf
    return cost


def disc_clearance(grid: OccupancyMap, xy: ArrayLike, radius: float,
                   reach: float = 3.0) -> NDArray[np.float64]:
    """Gap (K,) m between discs of ``radius`` at ``xy`` (K, 2) and the occupied cells.

    Occupied cells are squares of edge ``resolution``; the gap is negative on overlap.

    Cells farther than ``radius + reach`` (m) from the centre are not looked at: where none
    is that close the value is ``reach`` (a lower bound). Points off the map are measured
    against the cells on it.

    Raises:
        InputError: ``xy`` not (K, 2) finite, or a negative / NaN ``radius`` or ``reach``.

    """
    pts = np.asarray(xy, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InputError(f'xy: expected a finite (K, 2) array, got shape {pts.shape}')
    if not (radius >= 0.0 and reach >= 0.0 and math.isfinite(radius + reach)):
        raise InputError(f'radius {radius!r} and reach {reach!r}: expected finite values >= 0')
    res = grid.resolution
    k = int(math.ceil((radius + reach) / res)) + 1
    chunk = max(1, 250_000 // (2 * k + 1) ** 2)  # bounds the (chunk, 2k+1, 2k+1) work arrays
    out = np.empty(len(pts))
    for i in range(0, len(pts), chunk):
        out[i : i + chunk] = _clearance_chunk(grid, pts[i : i + chunk], radius, reach, k)
    return out


def _clearance_chunk(grid: OccupancyMap, pts: NDArray[np.float64], radius: float,
                     reach: float, k: int) -> NDArray[np.float64]:
    res = grid.resolution
    h, w = grid.shape
    col = np.floor((pts[:, 0] - grid.origin[0]) / res).astype(np.int64)
    row = np.floor((pts[:, 1] - grid.origin[1]) / res).astype(np.int64)
    offs = np.arange(-k, k + 1)
    rr = row[:, None, None] + offs[None, :, None]
    cc = col[:, None, None] + offs[None, None, :]
    rr, cc = np.broadcast_arrays(rr, cc)
    inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    occ = np.zeros(rr.shape, dtype=bool)
    occ[inside] = grid.occupancy[rr[inside], cc[inside]] == OCCUPIED
    cx = grid.origin[0] + (cc + 0.5) * res
    cy = grid.origin[1] + (rr + 0.5) * res
    gx = np.maximum(np.abs(pts[:, 0, None, None] - cx) - 0.5 * res, 0.0)
    gy = np.maximum(np.abs(pts[:, 1, None, None] - cy) - 0.5 * res, 0.0)
    gap = np.where(occ, np.hypot(gx, gy), math.inf).reshape(len(pts), -1).min(axis=1)
    out = np.minimum(gap - radius, reach)
    # a centre inside an occupied square: minus its depth (distance to the nearest edge)
    cell_occ = np.zeros(len(pts), dtype=bool)
    on = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    cell_occ[on] = grid.occupancy[row[on], col[on]] == OCCUPIED
    if cell_occ.any():
        fx = (pts[:, 0] - grid.origin[0]) / res - col
        fy = (pts[:, 1] - grid.origin[1]) / res - row
        depth = np.minimum(np.minimum(fx, 1.0 - fx), np.minimum(fy, 1.0 - fy)) * res
        out[cell_occ] = -depth[cell_occ] - radius
    return out
