"""PPQ-Dijkstra against independent truth: scipy's Dijkstra, octile distance, a heap Dijkstra."""

import heapq
import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ppc_ros.errors import InputError
from ppc_ros.global_planning import ppq_dijkstra

OFFSETS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def _graph(cost):
    """The 8-connected graph of SPEC §9 as a sparse matrix (impassable cells isolated)."""
    h, w = cost.shape
    rows, cols, vals = [], [], []
    for r in range(h):
        for c in range(w):
            if not np.isfinite(cost[r, c]):
                continue
            for dr, dc in OFFSETS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w and np.isfinite(cost[rr, cc]):
                    step = math.sqrt(2.0) if dr and dc else 1.0
                    rows.append(r * w + c)
                    cols.append(rr * w + cc)
                    vals.append(step * (0.5 * (cost[r, c] + cost[rr, cc])))
    return coo_matrix((vals, (rows, cols)), shape=(h * w, h * w)).tocsr()


def _scipy_truth(cost, goals):
    h, w = cost.shape
    d = dijkstra(_graph(cost), directed=True, indices=[r * w + c for r, c in goals],
                 min_only=True)
    return d.reshape(h, w)


def _heap_dijkstra(cost, goals):
    """Slow, obvious transcription: binary-heap Dijkstra with lazy deletion."""
    h, w = cost.shape
    dist = np.full((h, w), np.inf)
    heap = []
    for r, c in goals:
        dist[r, c] = 0.0
        heap.append((0.0, r, c))
    heapq.heapify(heap)
    while heap:
        d, r, c = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for dr, dc in OFFSETS:
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and np.isfinite(cost[rr, cc]):
                step = math.sqrt(2.0) if dr and dc else 1.0
                nd = d + step * (0.5 * (cost[r, c] + cost[rr, cc]))
                if nd < dist[rr, cc]:
                    dist[rr, cc] = nd
                    heapq.heappush(heap, (nd, rr, cc))
    return dist


def _random_case(seed, h=37, w=53, n_goals=3, p_obstacle=0.25, c_max=20.0):
    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, c_max, size=(h, w))
    cost[rng.random((h, w)) < p_obstacle] = np.inf
    free = np.argwhere(np.isfinite(cost))
    goals = [tuple(int(v) for v in free[i])
             for i in rng.choice(len(free), n_goals, replace=False)]
    return cost, goals


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('width', [None, 0.3, 7.0, 100.0])
def test_equals_scipy_dijkstra_on_random_costs(seed, width):
    cost, goals = _random_case(seed)
    got = ppq_dijkstra(cost, goals, bucket_width=width)
    want = _scipy_truth(cost, goals)
    assert np.array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=0)
    assert np.isinf(got[~np.isfinite(cost)]).all()


def test_equals_heap_dijkstra_with_integer_costs_and_ties():
    rng = np.random.default_rng(11)
    cost = rng.integers(1, 4, size=(40, 40)).astype(float)
    cost[rng.random(cost.shape) < 0.2] = np.inf
    cost[0, 0] = cost[39, 39] = 1.0
    goals = [(0, 0), (39, 39)]
    np.testing.assert_allclose(ppq_dijkstra(cost, goals, 2.5), _heap_dijkstra(cost, goals),
                               rtol=1e-12, atol=0)


def test_uniform_cost_is_octile_distance_times_cost():
    h, w, c0 = 30, 45, 3.0
    cost = np.full((h, w), c0)
    goal = (7, 31)
    r, c = np.mgrid[0:h, 0:w]
    dr, dc = np.abs(r - goal[0]), np.abs(c - goal[1])
    octile = (np.maximum(dr, dc) - np.minimum(dr, dc)) + math.sqrt(2.0) * np.minimum(dr, dc)
    np.testing.assert_allclose(ppq_dijkstra(cost, [goal]), c0 * octile, rtol=1e-12, atol=1e-12)


def test_several_goals_give_the_minimum_over_single_goal_runs():
    cost, goals = _random_case(42, n_goals=4, p_obstacle=0.1)
    each = np.stack([ppq_dijkstra(cost, [g]) for g in goals])
    np.testing.assert_allclose(ppq_dijkstra(cost, goals), each.min(axis=0), rtol=1e-12)


def test_walled_off_region_is_inf():
    cost = np.ones((20, 20))
    cost[5:15, 5] = cost[5:15, 14] = np.inf
    cost[5, 5:15] = cost[14, 5:15] = np.inf
    d = ppq_dijkstra(cost, [(0, 0)])
    assert np.isinf(d[6:14, 6:14]).all()
    assert np.isfinite(d[0:5, :]).all()
    assert np.isinf(d[cost == np.inf]).all()


def test_goal_cell_is_zero_and_everything_else_positive():
    cost, goals = _random_case(3)
    d = ppq_dijkstra(cost, goals)
    for g in goals:
        assert d[g] == 0.0
    mask = np.ones(cost.shape, bool)
    mask[tuple(np.array(goals).T)] = False
    assert (d[mask] > 0).all()


@pytest.mark.parametrize(('cost', 'goals', 'match'), [
    (np.ones(5), [(0, 0)], 'cost'),
    (np.array([[1.0, np.nan]]), [(0, 0)], 'cost: NaN'),
    (np.array([[1.0, 0.5]]), [(0, 0)], 'cost: every cell'),
    (np.ones((3, 3)), [(3, 0)], r'goals\[0\]'),
    (np.ones((3, 3)), [(0, 0), (-1, 2)], r'goals\[1\]'),
    (np.array([[1.0, np.inf]]), [(0, 1)], 'impassable'),
    (np.ones((3, 3)), [], 'goals'),
    (np.ones((3, 3)), [(0.5, 1)], 'integers'),
])
def test_bad_inputs_are_rejected_naming_the_input(cost, goals, match):
    with pytest.raises(InputError, match=match):
        ppq_dijkstra(cost, goals)


@pytest.mark.parametrize('width', [0.0, -1.0, np.inf, np.nan])
def test_bad_bucket_width_rejected(width):
    with pytest.raises(InputError, match='bucket_width'):
        ppq_dijkstra(np.ones((3, 3)), [(0, 0)], bucket_width=width)
