"""``ppc-bag plot`` on a bag with ``/map`` and ``/global_plan``: the Fig. 6 views.

The bag is the small fixture plus a recorded map (a wall to the north of the path) and two
routes; the map, the routes and the cost-to-go come from the bag alone.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from ppc_ros.bags.mission_plot import closest_encounter, cost_to_go, load_mission
from ppc_ros.bags.plot import FIGURES, plot_bag
from ppc_ros.bags.reader import bag_summary, read_messages
from ppc_ros.bags.writer import BagWriter
from ppc_ros.conversions.global_plan import occupancy_grid_msg, path_msg
from ppc_ros.errors import BagError

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'
RES = 0.1
ORIGIN = (-1.0, -1.0)


def _grid() -> np.ndarray:
    occ = np.zeros((30, 40), dtype=np.int8)  # x in [-1, 3), y in [-1, 2)
    occ[25:27, 5:35] = 100  # a wall at y = 1.5 .. 1.7
    return occ


def _mission_bag(tmp_path: Path, occ: np.ndarray | None = None) -> Path:
    src = bag_summary(FIXTURE)
    path = tmp_path / 'mission'
    with BagWriter(path, custom_data={'ppc_ros.robot_radius': '0.3'}) as bag:
        for topic in ('/odom', '/obstacles', '/reference_trajectory', '/joint_states'):
            bag.add_topic(topic, src.topics[topic].msgtype)
        for topic, data, t in read_messages(FIXTURE, topics=['/odom', '/obstacles',
                                                             '/reference_trajectory',
                                                             '/joint_states'], raw=True):
            bag.write(topic, data, t)
        bag.add_topic('/map', 'nav_msgs/msg/OccupancyGrid')
        bag.add_topic('/global_plan', 'nav_msgs/msg/Path')
        grid = _grid() if occ is None else occ
        bag.write('/map', serialize_message(occupancy_grid_msg(0, grid, RES, ORIGIN, 'odom')), 1)
        first = np.array([[0.0, 0.0], [0.6, 0.3], [1.2, 0.6]])
        second = np.array([[0.6, 0.3], [1.0, 0.4], [1.5, 0.5]])
        for k, xy in enumerate((first, second)):
            heads = np.append(np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0])), 0.25)
            msg = path_msg(k * 500_000_000, xy, heads, 'odom')
            bag.write('/global_plan', serialize_message(msg), 2 + k)
    return path


def test_map_and_routes_are_read_from_the_bag(tmp_path):
    mission = load_mission(_mission_bag(tmp_path))
    assert mission is not None
    np.testing.assert_array_equal(mission.grid.occupancy, _grid())
    assert mission.grid.resolution == pytest.approx(RES) and mission.grid.origin == ORIGIN
    assert [t for t, _, _ in mission.routes] == [0.0, 0.5]
    np.testing.assert_allclose(mission.destination, [1.5, 0.5, 0.25])
    field = cost_to_go(mission, 0.3)
    cell = mission.grid.world_to_cell(1.5, 0.5)
    assert field[cell] == 0.0
    # one cell west of the destination costs at least one cell edge
    assert field[cell[0], cell[1] - 1] >= RES * (1 - 1e-12)
    assert np.isinf(field[26, 20])  # the wall


def test_no_map_is_no_mission():
    assert load_mission(FIXTURE) is None


def test_a_map_of_the_wrong_size_is_reported(tmp_path):
    src = bag_summary(FIXTURE)
    path = tmp_path / 'bad'
    with BagWriter(path) as bag:
        bag.add_topic('/odom', src.topics['/odom'].msgtype)
        bag.add_topic('/map', 'nav_msgs/msg/OccupancyGrid')
        msg = occupancy_grid_msg(0, _grid(), RES, ORIGIN, 'odom')
        msg.info.width = 41  # data no longer matches width x height
        bag.write('/map', serialize_message(msg), 1)
    with pytest.raises(BagError, match='/map has 1200 cells for 30x41'):
        load_mission(path)


def test_plot_writes_the_mission_figures_and_they_are_not_blank(tmp_path):
    import matplotlib.image as mpimg

    files = plot_bag(_mission_bag(tmp_path), tmp_path / 'plots')
    names = [p.stem for p in files]
    assert names == [*FIGURES, 'map_route', 'avoidance', 'report']
    for p in files[-3:]:  # the mission figures and the report
        img = mpimg.imread(p)[..., :3]
        assert np.mean(img.min(axis=2) < 0.9) > 0.02, f'{p.name} looks empty'


def test_the_closest_encounter_is_the_smallest_clearance():
    from ppc_ros.bags.series import load_bag_data
    from ppc_ros.metrics import clearances

    data = load_bag_data(FIXTURE)
    k = closest_encounter(data)
    clr = clearances(data.run_series())
    assert math.isclose(np.nanmin(clr[k]), np.nanmin(clr))
