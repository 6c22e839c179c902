"""Cost-to-go on an 8-connected grid by PPQ-Dijkstra (paper §IV-B, SPEC §9).

Graph: one node per cell (row, col) of ``cost`` (H, W); each cell is joined to its eight
neighbours, and moving between neighbours u, v costs

    w(u, v) = s · (cost[u] + cost[v]) / 2,   s = 1 (edge neighbour) or √2 (diagonal),

in cell units (multiply by the map resolution for metres). ``inf`` cells are impassable;
diagonal moves between two impassable edge neighbours are allowed (inflate the obstacles to
keep the robot clear of corners). The result D[r, c] is the least total cost from (r, c) to
the nearest goal (0 on the goals, ``inf`` where no goal can be reached); with several goals
the descent of D (:mod:`ppc_ros.global_planning.path`) picks the cheapest one.

The pseudo priority queue holds nodes in buckets of cost intervals [kΔ, (k+1)Δ), unordered
inside a bucket (:mod:`ppc_ros.global_planning.ppq_kernels`); it is exact for any Δ.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError
from ppc_ros.global_planning import ppq_kernels as kern


def _check_cost(cost) -> NDArray[np.float64]:
    arr = np.asarray(cost, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f'cost: expected a non-empty (H, W) array, got shape {arr.shape}')
    if np.isnan(arr).any():
        r, c = np.argwhere(np.isnan(arr))[0]
        raise InputError(f'cost: NaN at (row {r}, col {c})')
    bad = arr < 1.0
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise InputError(f'cost: every cell must be >= 1 or inf, got {arr[r, c]!r} at '
                         f'(row {r}, col {c})')
    return np.ascontiguousarray(arr)


def _check_goals(goals: Iterable, cost: NDArray[np.float64]) -> NDArray[np.int64]:
    try:
        g = np.asarray(list(goals), dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'goals: expected a list of (row, col), got {goals!r}') from None
    if g.ndim != 2 or g.shape[1] != 2 or g.shape[0] == 0:
        raise InputError(f'goals: expected a non-empty list of (row, col), got shape {g.shape}')
    if not np.all(np.isfinite(g)) or not np.all(g == np.round(g)):
        raise InputError(f'goals: rows and columns must be integers, got {g.tolist()}')
    gi = g.astype(np.int64)
    h, w = cost.shape
    for i, (r, c) in enumerate(gi):
        if not (0 <= r < h and 0 <= c < w):
            raise InputError(f'goals[{i}] = ({r}, {c}): outside the {h}x{w} grid')
        if cost[r, c] == np.inf:
            raise InputError(f'goals[{i}] = ({r}, {c}): on an impassable (inf) cell')
    return gi


def ppq_dijkstra(
    cost: NDArray[np.float64],
    goals: Iterable[tuple[int, int]],
    bucket_width: float | None = None,
) -> NDArray[np.float64]:
    """Cost-to-go D (H, W) to the nearest of ``goals`` (see the module docstring).

    Args:
        cost: (H, W) per-cell traversal cost, every cell ≥ 1 or ``inf`` (impassable).
        goals: (row, col) destinations on passable cells; all start at D = 0.
        bucket_width: Δ of the pseudo priority queue, in cost units. None: the smallest
            finite cell cost (no node is ever queued twice). Any Δ > 0 gives the same
            exact result; a wider Δ uses fewer buckets and re-inserts improved nodes.

    Returns:
        D (H, W) float64; ``inf`` where no goal is reachable.

    Raises:
        InputError: ``cost`` not 2-D, NaN or < 1; a goal out of the grid or on an inf cell;
            ``bucket_width`` not a positive finite number.

    """
    arr = _check_cost(cost)
    g = _check_goals(goals, arr)
    finite = arr[np.isfinite(arr)]
    c_min = float(finite.min())
    c_max = float(finite.max())
    if bucket_width is None:
        width = c_min
    else:
        width = float(bucket_width)
        if not (math.isfinite(width) and width > 0.0):
            raise InputError(f'bucket_width: must be a positive finite number, got '
                             f'{bucket_width!r}')
    w_max = kern.SQRT2 * c_max
    n_buckets = int(math.floor(w_max / width)) + 2
    n = arr.size
    dist = np.empty(n)
    nxt = np.empty(n, dtype=np.int64)
    prv = np.empty(n, dtype=np.int64)
    bucket = np.empty(n, dtype=np.int64)
    head = np.empty(n_buckets, dtype=np.int64)
    tail = np.empty(n_buckets, dtype=np.int64)
    kern.ppq_kernel(arr, g, width, n_buckets, dist, nxt, prv, bucket, head, tail, kern.D_ROW,
                    kern.D_COL, kern.STEP)
    return dist.reshape(arr.shape)
