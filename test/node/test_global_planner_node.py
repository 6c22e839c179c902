"""The ``global_planner`` node as a subprocess: /map, /global_plan, diagnostics, params, exits."""

import math
import signal
import subprocess
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from harness import NodeProcess, RosTestNode
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ppc_ros.conversions.diagnostics import parse_diagnostics
from ppc_ros.conversions.global_plan import occupancy_grid_to_arrays, path_to_arrays
from ppc_ros.conversions.state import odometry_msg
from ppc_ros.global_planning import ppq_dijkstra
from ppc_ros.global_planning.costmap import CostLayer, layered_cost
from ppc_ros.global_planning.grid import load_map
from ppc_ros.resources import config_path

pytestmark = pytest.mark.ros

MODULE = 'ppc_ros.nodes.global_planner_node'
DESTS = np.array([[34.0, 8.0], [34.0, -8.0], [22.0, 8.0]])  # config/global_planner.yaml
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _odom(x, y, t_ns):
    return odometry_msg(t_ns, np.array([x, y, 0.0]), np.zeros(3))


def _cheapest(grid, cost, xy):
    """Index of the destination with the least cost-to-go from xy, by one run per destination."""
    cell = grid.world_to_cell(*xy)
    d = [ppq_dijkstra(cost, [grid.world_to_cell(*p)])[cell] for p in DESTS]
    return int(np.argmin(d)), min(d)


def _check_plan(msg, grid, cost, start_xy, heading=0.0):
    _, xy, th = path_to_arrays(msg)
    assert msg.header.frame_id == 'map'
    np.testing.assert_allclose(xy[0], start_xy, atol=1e-12)
    goal, d_min = _cheapest(grid, cost, start_xy)
    np.testing.assert_allclose(xy[-1], DESTS[goal], atol=1e-12)
    cells = np.array([grid.world_to_cell(x, y) for x, y in xy[1:]])
    assert np.isfinite(cost[cells[:, 0], cells[:, 1]]).all()
    assert np.isfinite(th).all() and th[-1] == pytest.approx(heading, abs=1e-9)
    return goal, d_min


def test_help_without_dds():
    out = subprocess.run([sys.executable, '-m', MODULE, '--help'], capture_output=True,
                         text=True, timeout=60, env={'PATH': '/usr/bin:/bin'})
    assert out.returncode == 0, out.stderr
    for name in ('map', 'destinations', 'destination_headings', 'cost_layer.margin',
                 'route.corridor', 'route_period', 'frame_id'):
        assert f'  {name} (' in out.stdout


def test_map_plan_replan_params_and_sigint(ros_env):
    grid = load_map(config_path('maps/demo.yaml'))
    cost = layered_cost(grid, CostLayer())
    proc = NodeProcess(MODULE, {}, ros_env, sim_time=False)
    tn = RosTestNode('gp_probe')
    try:
        maps, plans, diags = [], [], []
        tn.node.create_subscription(OccupancyGrid, 'map', maps.append, LATCHED)
        tn.node.create_subscription(PathMsg, 'global_plan', plans.append, LATCHED)
        tn.node.create_subscription(DiagnosticArray, 'diagnostics', diags.append, 10)
        tn.publisher('/odom', Odometry)
        tn.wait_for_node(proc, ['/odom'], ['/map', '/global_plan'], timeout=120)
        tn.wait_until(lambda: maps, 20, '/map')
        _, occ, res, origin = occupancy_grid_to_arrays(maps[0])
        np.testing.assert_array_equal(occ, grid.occupancy)
        assert (res, origin) == (float(np.float32(grid.resolution)), grid.origin)  # float32 field

        tn.publish('/odom', _odom(0.0, 0.0, 1_000_000_000))
        tn.wait_until(lambda: plans, 20, 'first /global_plan')
        goal, d_min = _check_plan(plans[-1], grid, cost, (0.0, 0.0))
        assert plans[-1].header.stamp.sec == 1
        tn.wait_until(lambda: diags, 10, '/diagnostics')
        values = parse_diagnostics(diags[-1])[0]['values']
        assert int(values['destination']) == goal
        assert float(values['cost_to_go']) == pytest.approx(d_min * grid.resolution, rel=1e-12)
        assert float(values['solve_time_s']) > 0 and float(values['path_length_m']) > 0

        # malformed odometry is survived; a move inside the corridor does not re-plan, one
        # out of it does (to the destination now the cheapest)
        bad = _odom(0.0, 0.0, 2_000_000_000)
        bad.pose.pose.position.x = math.nan
        tn.publish('/odom', bad)
        tn.publish('/odom', _odom(0.1, 0.0, 2_100_000_000))
        tn.publish('/odom', _odom(31.0, -8.0, 2_200_000_000))
        tn.wait_until(lambda: len(plans) >= 2, 20, 're-plan after leaving the corridor')
        assert plans[1].header.stamp.nanosec == 200_000_000
        assert _check_plan(plans[1], grid, cost, (31.0, -8.0))[0] == 1
        tn.wait_until(lambda: any(parse_diagnostics(d)[0]['values'].get('reason') ==
                                  'left_corridor' for d in diags), 10, 'the trigger')
        assert proc.alive()
        assert 'ignored' in proc.log()

        # run-time destinations: rejected when inside an obstacle, applied otherwise
        res = tn.set_parameters('global_planner', {'destinations': [7.0, 0.0]})
        assert not res[0].successful and 'destinations' in res[0].reason
        res = tn.set_parameters('global_planner', {'destinations': [-2.0, -8.0],
                                                   'destination_headings': [1.5]})
        assert res[0].successful, res[0].reason
        tn.publish('/odom', _odom(31.0, -8.0, 3_000_000_000))
        tn.wait_until(lambda: len(plans) >= 3, 20, 'plan to the new destination')
        _, xy, th = path_to_arrays(plans[2])
        np.testing.assert_allclose(xy[-1], (-2.0, -8.0), atol=1e-12)
        assert th[-1] == pytest.approx(1.5, abs=1e-9)  # the destination's heading

        # inside the inflation band of building A: planned from the nearest cell with a way out
        assert np.isinf(cost[grid.world_to_cell(3.8, 0.0)])
        tn.publish('/odom', _odom(3.8, 0.0, 4_000_000_000))
        tn.wait_until(lambda: len(plans) >= 4, 20, 'plan from inside the inflation band')
        _, xy, _ = path_to_arrays(plans[3])
        np.testing.assert_allclose(xy[[0, -1]], [(3.8, 0.0), (-2.0, -8.0)], atol=1e-12)
        cells = np.array([grid.world_to_cell(x, y) for x, y in xy[2:]])
        assert np.isfinite(cost[cells[:, 0], cells[:, 1]]).all()

        # time never goes back: an older odometry far away plans nothing, a newer one does
        tn.publish('/odom', _odom(31.0, -8.0, 3_500_000_000))
        tn.publish('/odom', _odom(31.0, 8.0, 5_000_000_000))
        tn.wait_until(lambda: len(plans) >= 5, 20, 'plan from the newer odometry')
        assert plans[4].header.stamp.sec == 5 and len(plans) == 5
        assert 'older than the newest (4000000000 ns): ignored' in proc.log()
    finally:
        tn.close()
        code = proc.stop(signal.SIGINT)
    assert code == 0, proc.log()


def test_bad_destination_exits_2_and_sigterm_exits_0(ros_env):
    bad = NodeProcess(MODULE, {'destinations': '[7.0, 0.0, 1.0]'}, ros_env, sim_time=False)
    bad.proc.wait(timeout=60)
    assert bad.proc.returncode == 2
    assert 'destinations' in bad.log()
    bad.stop()
    proc = NodeProcess(MODULE, {'map': '/nonexistent/map.yaml'}, ros_env, sim_time=False)
    proc.proc.wait(timeout=60)
    assert proc.proc.returncode == 2 and "'map'" in proc.log()
    proc.stop()
    ok = NodeProcess(MODULE, {}, ros_env, sim_time=False)
    tn = RosTestNode('gp_probe2')
    try:
        tn.wait_for_node(ok, ['/odom'], ['/map'], timeout=120)
    finally:
        tn.close()
        code = ok.stop(signal.SIGTERM)
    assert code == 0, ok.log()
