"""The large-map mission on the lockstep graph (issue #19): global planner + NMPC + the rest.

``ppc-graph --scenario large_map --lockstep`` starts the six nodes (plant, obstacles,
global_planner, planner, controller, recorder); the planner follows the global planner's
``/global_plan`` with the in-process loop's route follower. Checked: a destination is reached
without collision (obstacles and the map's walls), the route reached the destination the
in-process loop chooses, and the bag holds the map and the route.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_large_map_mission_reaches_a_destination_on_the_lockstep_graph(tmp_path):
    from ppc_ros.bags.reader import bag_summary, read_messages
    from ppc_ros.conversions.global_plan import path_to_arrays

    proc = subprocess.run(
        [sys.executable, '-m', 'ppc_ros.tools.graph', '--scenario', 'large_map', '--lockstep',
         '--json', '--bag-dir', str(tmp_path)], capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'route received' in proc.stderr
    summary = json.loads(proc.stdout)
    assert summary['reached_goal'] is True and summary['collision'] is False, summary
    assert summary['min_clearance_m'] > 0.0
    # ppc-sim drives the same mission to destination 0 (test/unit/test_large_map.py)
    assert summary['route']['destination'] == 0
    assert summary['route']['map_clearance_m'] > 0.0
    bag = Path(summary['bag'])
    info = bag_summary(bag)
    assert info.topics['/map'].count >= 1
    assert info.topics['/global_plan'].count >= 1
    _, route, _ = next(iter(read_messages(bag, ['/global_plan'])))
    _, xy, headings = path_to_arrays(route)
    assert tuple(xy[0]) == pytest.approx((414.0, 220.0), abs=1e-6)  # from the start
    assert tuple(xy[-1]) == pytest.approx((475.0, 300.0), abs=1e-6)  # to destination 0
    assert headings[-1] == pytest.approx(0.0, abs=1e-9)  # its heading
