"""Compiled kernel of the pseudo-priority-queue (PPQ) Dijkstra (numba, preallocated arrays).

The queue is a ring of ``n_buckets`` buckets. A node with label d sits in the bucket of
absolute index ⌊d / Δ⌋ (Δ = ``width``), slot ``⌊d / Δ⌋ mod n_buckets``; inside a bucket the
nodes are not ordered by label: they form a doubly linked list (``nxt``/``prv``) taken
first-in first-out, so insertion, removal and a move to another bucket (when a label
improves) are O(1). Every queued label lies in
[kΔ, (k + 1)Δ + w_max) while bucket k is processed, so ``n_buckets = ⌊w_max / Δ⌋ + 2`` slots
never alias.

Details: docs/global_planner.md, "Code notes".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SQRT2 = math.sqrt(2.0)

# 8-neighbourhood: (drow, dcol, step length in cells)
D_ROW = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
D_COL = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)
STEP = np.array([SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2])


@njit(cache=True)
def _unlink(node, nxt, prv, head, tail, slot):
    p = prv[node]
    n = nxt[node]
    if p >= 0:
        nxt[p] = n
    else:
        head[slot] = n
    if n >= 0:
        prv[n] = p
    else:
        tail[slot] = p


@njit(cache=True)
def _append(node, slot, nxt, prv, head, tail):
    t = tail[slot]
    prv[node] = t
    nxt[node] = -1
    if t >= 0:
        nxt[t] = node
    else:
        head[slot] = node
    tail[slot] = node


@njit(cache=True)
def ppq_kernel(cost, goals, width, n_buckets, dist, nxt, prv, bucket, head, tail, d_row,
               d_col, step):
    """Fill ``dist`` (H·W,) with the cost-to-go to the nearest goal; return pops done.

    Args:
        cost: (H, W) float64, finite ≥ 1 or inf (impassable); validated by the caller.
        goals: (G, 2) int64 (row, col) on passable cells.
        width: bucket width Δ (> 0, same unit as the costs).
        n_buckets: ring size, ⌊w_max / Δ⌋ + 2 with w_max the largest finite edge weight.
        dist: (H·W,) float64 output (row-major).
        nxt, prv, bucket: (H·W,) int64 workspace (linked lists; absolute bucket or −1).
        head, tail: (n_buckets,) int64 workspace (first/last node of each bucket).
        d_row, d_col, step: the 8-neighbourhood offsets and step lengths.

    Edge weight between neighbours u, v: step · (cost[u] + cost[v]) / 2.

    """
    h, w = cost.shape
    n = h * w
    for i in range(n):
        dist[i] = np.inf
        nxt[i] = -1
        prv[i] = -1
        bucket[i] = -1
    for i in range(n_buckets):
        head[i] = -1
        tail[i] = -1
    queued = 0
    for g in range(goals.shape[0]):
        node = goals[g, 0] * w + goals[g, 1]
        if bucket[node] < 0:
            dist[node] = 0.0
            bucket[node] = 0
            _append(node, 0, nxt, prv, head, tail)
            queued += 1
    k = 0
    pops = 0
    while queued > 0:
        slot = k % n_buckets
        while head[slot] >= 0:  # process the bucket until it is empty
            u = head[slot]
            _unlink(u, nxt, prv, head, tail, slot)
            bucket[u] = -1
            queued -= 1
            pops += 1
            du = dist[u]
            r = u // w
            c = u - r * w
            cu = cost[r, c]
            for j in range(8):
                rr = r + d_row[j]
                cc = c + d_col[j]
                if rr < 0 or rr >= h or cc < 0 or cc >= w:
                    continue
                cv = cost[rr, cc]
                if cv == np.inf:
                    continue
                nd = du + step[j] * (0.5 * (cu + cv))
                v = rr * w + cc
                if nd < dist[v]:
                    dist[v] = nd
                    b = np.int64(math.floor(nd / width))
                    if bucket[v] >= 0:
                        if bucket[v] == b:
                            continue
                        _unlink(v, nxt, prv, head, tail, bucket[v] % n_buckets)
                    else:
                        queued += 1
                    bucket[v] = b
                    _append(v, b % n_buckets, nxt, prv, head, tail)
        k += 1
    return pops
