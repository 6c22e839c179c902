"""Path descent on the cost-to-go, map loading (YAML + PGM), inflation, world ↔ grid."""

import math

import numpy as np
import pytest
import yaml

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning import ppq_dijkstra
from ppc_ros.global_planning.grid import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OccupancyMap,
    cost_grid,
    load_map,
    read_pgm,
    write_pgm,
)
from ppc_ros.global_planning.path import (
    descend,
    nearest_reachable,
    path_headings,
    path_length,
    world_path,
)
from ppc_ros.resources import config_path


def _random_cost(seed, h=40, w=60):
    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, 10.0, (h, w))
    cost[rng.random((h, w)) < 0.25] = np.inf
    cost[0, 0] = cost[h - 1, w - 1] = cost[0, w - 1] = 1.0
    return cost


@pytest.mark.parametrize('seed', range(5))
def test_descent_is_monotone_reaches_a_goal_and_stays_passable(seed):
    cost = _random_cost(seed)
    goals = [(39, 59), (0, 59)]
    d = ppq_dijkstra(cost, goals)
    starts = np.argwhere(np.isfinite(d) & (d > 0))[:: 37]
    assert len(starts) > 5
    for s in starts:
        cells = descend(d, cost, tuple(s))
        vals = d[cells[:, 0], cells[:, 1]]
        assert np.all(np.diff(vals) < 0)
        assert tuple(cells[-1]) in goals and vals[-1] == 0.0
        assert np.isfinite(cost[cells[:, 0], cells[:, 1]]).all()
        steps = np.abs(np.diff(cells, axis=0))
        assert steps.max() == 1 and (steps.sum(axis=1) >= 1).all()
        # the path's summed edge weights equal the cost-to-go (it is a shortest path)
        w = np.hypot(*np.diff(cells, axis=0).T) * 0.5 * (
            cost[cells[:-1, 0], cells[:-1, 1]] + cost[cells[1:, 0], cells[1:, 1]])
        assert w.sum() == pytest.approx(d[tuple(s)], rel=1e-12)


def test_descent_picks_the_cheaper_destination():
    cost = np.ones((10, 50))
    d = ppq_dijkstra(cost, [(5, 0), (5, 49)])
    assert tuple(descend(d, cost, (5, 40))[-1]) == (5, 49)
    assert tuple(descend(d, cost, (5, 9))[-1]) == (5, 0)


def test_descent_from_unreachable_or_off_grid_raises():
    cost = np.ones((5, 5))
    cost[:, 2] = np.inf
    d = ppq_dijkstra(cost, [(0, 0)])
    with pytest.raises(InputError, match='no destination'):
        descend(d, cost, (0, 4))
    with pytest.raises(InputError, match='outside'):
        descend(d, cost, (9, 0))


def test_nearest_reachable_snaps_out_of_the_inflation_band():
    cost = np.ones((9, 9))
    cost[:, 3:6] = np.inf  # a wall three cells wide, goal on its left
    d = ppq_dijkstra(cost, [(4, 0)])
    assert nearest_reachable(d, (4, 1), 2.0) == (4, 1)
    assert nearest_reachable(d, (4, 3), 1.0) == (4, 2)
    assert nearest_reachable(d, (4, 4), 1.5) is None  # the right side is cut off, left is 2
    assert nearest_reachable(d, (4, 4), 2.0) == (4, 2)
    assert nearest_reachable(d, (20, 20), 3.0) is None


def test_pgm_round_trip_with_comment(tmp_path):
    px = np.arange(12, dtype=np.uint8).reshape(3, 4) * 20
    write_pgm(tmp_path / 'a.pgm', px)
    np.testing.assert_array_equal(read_pgm(tmp_path / 'a.pgm'), px)
    raw = (tmp_path / 'a.pgm').read_bytes().replace(b'P5\n', b'P5\n# made by hand\n', 1)
    (tmp_path / 'b.pgm').write_bytes(raw)
    np.testing.assert_array_equal(read_pgm(tmp_path / 'b.pgm'), px)
    (tmp_path / 'c.pgm').write_bytes(raw[:-3])
    with pytest.raises(ConfigError, match='pixel bytes'):
        read_pgm(tmp_path / 'c.pgm')
    (tmp_path / 'd.pgm').write_bytes(b'P2\n1 1\n255\n0')
    with pytest.raises(ConfigError, match='P5'):
        read_pgm(tmp_path / 'd.pgm')


def _write_map(tmp_path, px, **meta):
    write_pgm(tmp_path / 'm.pgm', px)
    doc = {'image': 'm.pgm', 'resolution': 0.5, 'origin': [-2.0, 1.0, 0.0],
           'occupied_thresh': 0.65, 'free_thresh': 0.196, 'negate': 0}
    doc.update(meta)
    (tmp_path / 'm.yaml').write_text(yaml.safe_dump(doc))
    return tmp_path / 'm.yaml'


def test_load_map_thresholds_flip_and_frame(tmp_path):
    # top image row: black (occupied), middle: grey 128 (unknown either way), bottom: white
    px = np.array([[0, 0], [128, 128], [254, 254]], dtype=np.uint8)
    grid = load_map(_write_map(tmp_path, px))
    np.testing.assert_array_equal(grid.occupancy[:, 0], [FREE, UNKNOWN, OCCUPIED])
    assert grid.resolution == 0.5 and grid.origin == (-2.0, 1.0)
    assert grid.world_to_cell(-1.9, 1.1) == (0, 0)
    assert grid.world_to_cell(-1.4, 2.4) == (2, 1)
    x, y = grid.cell_to_world([2], [1])
    assert (x[0], y[0]) == (-1.25, 2.25)
    neg = load_map(_write_map(tmp_path, px, negate=1))
    np.testing.assert_array_equal(neg.occupancy[:, 0], [OCCUPIED, UNKNOWN, FREE])


@pytest.mark.parametrize(('meta', 'match'), [
    ({'resolution': 0.0}, 'resolution'),
    ({'origin': [0.0, 0.0]}, 'origin'),
    ({'origin': [0.0, 0.0, 0.3]}, 'yaw'),
    ({'free_thresh': 0.9}, 'free_thresh'),
    ({'image': 'nope.pgm'}, 'image'),
    ({'mode': 'scale'}, 'mode'),
])
def test_load_map_rejects_bad_yaml_naming_the_key(tmp_path, meta, match):
    with pytest.raises(ConfigError, match=match):
        load_map(_write_map(tmp_path, np.zeros((2, 2), np.uint8), **meta))


def test_inflation_blocks_cells_within_radius_only():
    occ = np.zeros((21, 21), np.int8)
    occ[10, 10] = OCCUPIED
    occ[0, 0] = UNKNOWN
    grid = OccupancyMap(occ, 0.1, (0.0, 0.0))
    cost = cost_grid(grid, inflation_radius=0.3, unknown_cost=5.0)
    r, c = np.mgrid[0:21, 0:21]
    within = np.hypot(r - 10, c - 10) * 0.1 <= 0.3 + 1e-12
    assert np.isinf(cost[within]).all()
    assert np.isfinite(cost[~within]).all()
    assert cost[0, 0] == 5.0
    assert np.isinf(cost_grid(grid)[10, 10]) and cost_grid(grid)[10, 11] == 1.0
    with pytest.raises(ConfigError, match='inflation_radius'):
        cost_grid(grid, -1.0)


def test_world_path_headings_and_length():
    grid = OccupancyMap(np.zeros((5, 5), np.int8), 1.0, (0.0, 0.0))
    cells = np.array([[0, 0], [1, 1], [1, 2]])
    xy = world_path(grid, cells, start_xy=(0.2, 0.3), goal_xy=(2.9, 1.5))
    np.testing.assert_allclose(xy, [[0.2, 0.3], [1.5, 1.5], [2.9, 1.5]])
    assert path_length(xy) == pytest.approx(math.hypot(1.3, 1.2) + 1.4)
    np.testing.assert_allclose(path_headings(xy), [math.atan2(1.2, 1.3), 0.0, 0.0])


def test_shipped_demo_map_loads_and_connects_its_destinations():
    grid = load_map(config_path('maps/demo.yaml'))
    assert grid.shape == (100, 200)
    assert (grid.occupancy == OCCUPIED).any() and (grid.occupancy == FREE).any()
    cost = cost_grid(grid, inflation_radius=0.6)
    corners = [grid.world_to_cell(-2.0, -8.0), grid.world_to_cell(34.0, 8.0)]
    d = ppq_dijkstra(cost, corners)
    assert d[corners[0]] == 0.0 and d[corners[1]] == 0.0
    single = ppq_dijkstra(cost, corners[:1])
    assert np.isfinite(single[corners[1]])  # one connected free space
