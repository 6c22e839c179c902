"""Cost layer (inflation + wall-distance field), disc clearance, and the shipped campus map."""

import math

import numpy as np
import pytest

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.global_planning import ppq_dijkstra
from ppc_ros.global_planning.costmap import (
    CostLayer,
    disc_clearance,
    layered_cost,
    wall_distance,
)
from ppc_ros.global_planning.grid import FREE, OCCUPIED, UNKNOWN, OccupancyMap, load_map
from ppc_ros.global_planning.path import descend
from ppc_ros.resources import config_path


def _grid(occ, res=1.0, origin=(0.0, 0.0)):
    return OccupancyMap(np.asarray(occ, dtype=np.int8), res, origin)


def test_cost_is_one_plus_weighted_exponential_of_wall_distance():
    occ = np.zeros((30, 40), dtype=np.int8)
    occ[:, 0] = OCCUPIED  # a wall along column 0
    grid = _grid(occ, res=0.5)
    layer = CostLayer(robot_radius=0.3, margin=0.2, wall_weight=9.0, wall_decay=5.0)
    cost = layered_cost(grid, layer)
    d = 0.5 * np.arange(40)  # distance of column c's centre to the wall's centres (m)
    expected = 1.0 + 9.0 * np.exp(-d / 5.0)
    expected[d <= 0.5 + 1e-12] = math.inf  # the wall itself and the inflation band (0.5 m)
    np.testing.assert_allclose(cost[7], expected, rtol=1e-12)
    assert np.all(np.diff(cost[7, 2:]) < 0)  # cheaper farther from the wall
    assert np.all(cost[np.isfinite(cost)] >= 1.0)


def test_inflation_radius_counts_centre_to_centre_and_zero_weight_is_binary():
    occ = np.zeros((21, 21), dtype=np.int8)
    occ[10, 10] = OCCUPIED
    cost = layered_cost(_grid(occ), CostLayer(robot_radius=1.0, margin=1.0, wall_weight=0.0))
    rr, cc = np.mgrid[0:21, 0:21]
    inside = np.hypot(rr - 10, cc - 10) <= 2.0
    assert np.all(np.isinf(cost[inside]))
    assert np.all(cost[~inside] == 1.0)


def test_unknown_cells_take_unknown_cost_and_do_not_inflate():
    occ = np.full((5, 5), FREE, dtype=np.int8)
    occ[2, 2] = UNKNOWN
    cost = layered_cost(_grid(occ), CostLayer(unknown_cost=7.0, wall_weight=9.0))
    assert cost[2, 2] == 7.0
    assert np.all(np.delete(cost.ravel(), 12) == 1.0)  # no wall: d = inf, cost 1
    assert np.isinf(wall_distance(_grid(occ))).all()


def test_path_keeps_to_the_middle_of_a_corridor():
    occ = np.zeros((21, 80), dtype=np.int8)
    occ[0, :] = occ[20, :] = OCCUPIED  # corridor walls at rows 0 and 20, middle row 10
    cost = layered_cost(_grid(occ), CostLayer())
    dist = ppq_dijkstra(cost, [(10, 79)])
    cells = descend(dist, cost, (3, 0))  # start near the lower wall
    assert np.all(cells[15:-1, 0] == 10)  # after the first steps it runs along the middle
    binary = layered_cost(_grid(occ), CostLayer(wall_weight=0.0))
    dist_b = ppq_dijkstra(binary, [(10, 79)])
    assert descend(dist_b, binary, (3, 0))[:, 0].min() < 10  # the binary grid does not


@pytest.mark.parametrize('field, value', [
    ('robot_radius', -0.1), ('margin', math.nan), ('wall_weight', 2000.0),
    ('wall_decay', 0.0), ('wall_decay', True), ('unknown_cost', 0.5), ('margin', '1'),
])
def test_cost_layer_rejects_values_naming_field_value_and_range(field, value):
    with pytest.raises(ConfigError, match=field) as err:
        CostLayer(**{field: value})
    assert repr(value) in str(err.value)
    if field != 'unknown_cost':
        assert '[' in str(err.value) or '(' in str(err.value)


def test_cost_layer_from_dict_rejects_unknown_keys():
    assert CostLayer.from_dict({'margin': 1}).inflation_radius == pytest.approx(1.3)
    with pytest.raises(ConfigError, match='radius_m'):
        CostLayer.from_dict({'radius_m': 1.0})


def test_disc_clearance_against_squares():
    occ = np.zeros((10, 10), dtype=np.int8)
    occ[5, 5] = OCCUPIED  # the square [5, 6] x [5, 6] m
    grid = _grid(occ)
    pts = np.array([[3.0, 5.5],   # 2 m west of the square's west edge
                    [7.0, 7.0],   # 1 m beyond its north-east corner on both axes
                    [5.5, 5.5],   # at its centre: 0.5 m deep
                    [5.5, 4.8]])  # 0.2 m south of its south edge
    gap = disc_clearance(grid, pts, radius=0.3, reach=5.0)
    np.testing.assert_allclose(gap, [1.7, math.sqrt(2.0) - 0.3, -0.8, -0.1], atol=1e-12)
    far = disc_clearance(grid, [[0.5, 0.5]], radius=0.3, reach=1.0)
    assert far[0] == 1.0  # nothing within radius + reach: the reach (a lower bound)
    with pytest.raises(InputError, match='xy'):
        disc_clearance(grid, [[0.0, math.nan]], 0.3)


def test_disc_clearance_in_chunks_equals_one_by_one():
    rng = np.random.default_rng(3)
    occ = np.where(rng.random((40, 40)) < 0.05, OCCUPIED, FREE).astype(np.int8)
    grid = _grid(occ, res=0.25, origin=(-3.0, 2.0))
    pts = rng.uniform([-3.0, 2.0], [7.0, 12.0], size=(3000, 2))
    all_at_once = disc_clearance(grid, pts, 0.3, reach=2.0)
    single = np.array([disc_clearance(grid, p[None], 0.3, reach=2.0)[0] for p in pts[:50]])
    np.testing.assert_array_equal(all_at_once[:50], single)


def test_shipped_campus_map_is_the_papers_size_and_has_structure():
    grid = load_map(config_path('maps/campus.yaml'))
    assert grid.shape == (600, 1350) and grid.resolution == 1.0 and grid.origin == (0.0, 0.0)
    occ = grid.occupancy == OCCUPIED
    assert occ[:2].all() and occ[-2:].all() and occ[:, :2].all() and occ[:, -2:].all()
    assert 0.1 < occ.mean() < 0.3
    # the avenues (y = 300 ± 7 m) are open from one street to the next
    assert not occ[294:307, 420:590].any()
    # every passable cell is reachable from the avenue (courtyards have gates)
    cost = layered_cost(grid, CostLayer())
    d = ppq_dijkstra(cost, [(300, 414)])
    assert np.isfinite(d).sum() == np.isfinite(cost).sum()


def test_campus_map_is_reproduced_by_its_generator():
    import importlib.util

    path = config_path('maps/make_campus.py')
    spec = importlib.util.spec_from_file_location('make_campus', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    occ = mod.campus(mod.SEED)
    shipped = load_map(config_path('maps/campus.yaml')).occupancy == OCCUPIED
    np.testing.assert_array_equal(occ, shipped)
