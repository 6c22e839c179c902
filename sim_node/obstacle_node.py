"""``obstacles`` node: publishes a scenario's obstacle states at a fixed rate on sim time.

Publishes ``/obstacles`` (sensor_msgs/PointCloud2; fields x, y, vx, vy, radius FLOAT64 and id
UINT32, layout in :mod:`ppc_ros.conversions.obstacles`), ``/obstacle_markers``
(visualization_msgs/MarkerArray) and ``/diagnostics`` (once per second of node time).

Nothing here can be malformed at run time except the clock; a negative clock reading is
logged (throttled) and ignored. A bad ``scenario`` (unknown name, invalid file) fails the
configure transition with the loader's message (file, key path, value); with ``autostart``
(the default) the node then exits with code 2.

Details: docs/lockstep.md, "Code notes".
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from ppc_ros.conversions.diagnostics import OK, diagnostic_array
from ppc_ros.conversions.obstacles import obstacle_markers, obstacles_to_pointcloud
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.errors import ConfigError
from ppc_ros.geometry import ns_to_seconds
from ppc_ros.nodes.common import (
    ParameterError,
    ParamSpec,
    declare_parameters,
    parse_help,
    run_node,
)
from ppc_ros.nodes.lifecycle import ManagedNode
from ppc_ros.nodes.settings_params import with_default_params_file
from ppc_ros.obstacles import load_obstacles, obstacle_array, obstacle_ids
from ppc_ros.scenario import load_scenario

NAME = 'obstacles'
SUMMARY = (
    "Obstacle publisher: the scenario's obstacles as /obstacles (PointCloud2) and "
    '/obstacle_markers (MarkerArray) at `rate` on sim time (or wall time).'
)
SPECS = [
    ParamSpec('scenario', 'paper_linear', 'shipped scenario name (e.g. paper_linear) or path '
              'to a scenario YAML (docs/scenarios.md)', read_only=True),
    ParamSpec('rate', 20.0, 'publications per second of (sim) time; period 1/rate rounded to '
              'whole ns', 'Hz', 0.1, 1000.0, read_only=True),
    ParamSpec('frame_id', 'odom', 'frame of the obstacle states (world frame)', read_only=True),
    ParamSpec('clock_qos', 'reliable', 'reliability of the /clock subscription: reliable '
              '(lockstep: no crossing missed) or best_effort',
              choices=('reliable', 'best_effort'), read_only=True),
    ParamSpec('publish_markers', True, 'also publish /obstacle_markers'),
    ParamSpec('marker_horizon', 1.0, 'velocity arrow length = speed x this', 's', 0.0, 60.0),
    ParamSpec('wait_for_subscribers', 0, 'hold the first sim-time publication until /obstacles '
              'has matched this many subscriptions', '', 0, 1000, read_only=True),
    ParamSpec('subscriber_wait_timeout', 10.0, 'longest hold of the first publication (wall '
              'time); then it goes out with a warning', 's', 0.0, 600.0, read_only=True),
]
_NS = 1_000_000_000


class ObstacleNode(ManagedNode):
    """The ``obstacles`` node (see the module docstring); managed (docs/reference.md).

    On wall time, scenario time starts at the first activation.
    """

    def __init__(self) -> None:
        super().__init__(NAME)

    def configure(self) -> None:
        """Parameters, the scenario's obstacles, publishers, the /clock subscription or timer."""
        v = declare_parameters(self, SPECS)
        try:
            scenario = load_scenario(v['scenario'])
            self._obstacles = load_obstacles(scenario.obstacles)
        except ConfigError as exc:
            raise ParameterError(f"parameter 'scenario': {exc}") from None
        self._scenario = scenario.name
        self._ids = obstacle_ids(self._obstacles)
        self._states = np.empty((len(self._obstacles), 5))
        self._frame = v['frame_id']
        self._markers_on = bool(v['publish_markers'])
        self._marker_horizon = float(v['marker_horizon'])
        self._period_ns = int(round(_NS / v['rate']))
        self._diag_every = max(1, int(round(_NS / self._period_ns)))
        self._last_k: int | None = None
        self._published = 0
        self._jumps_back = 0
        self._wait_subscribers = int(v['wait_for_subscribers'])
        self._wait_timeout_s = float(v['subscriber_wait_timeout'])

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._cloud_pub = self.managed_publisher(PointCloud2, 'obstacles', reliable)
        self._marker_pub = self.managed_publisher(MarkerArray, 'obstacle_markers', reliable)
        self._diag_pub = self.managed_publisher(DiagnosticArray, 'diagnostics', reliable)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._t0_ns = 0  # wall time: set at the first activation
        if self._sim_time:
            # A lost reading would delay a publication to the next reading, and the lockstep
            # planner would wait for it, so reliable is the default.
            reliability = {
                'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT,
            }[v['clock_qos']]
            clock_qos = QoSProfile(depth=100, reliability=reliability)
            self.managed_subscription(Clock, 'clock', self._on_clock, clock_qos)
        else:
            self.managed_timer(self._period_ns * 1e-9, self._on_timer)
        self.managed_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'obstacles configured: scenario={scenario.name} ({len(self._obstacles)} obstacles) '
            f'rate={v["rate"]} Hz clock={"sim" if self._sim_time else "wall"}'
        )

    def activate(self) -> None:
        """Wall time: scenario time 0 is now unless something was published already."""
        if not self._sim_time and self._last_k is None:
            self._t0_ns = self.get_clock().now().nanoseconds

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Apply the run-time switches (read-only ones are rejected by rclpy itself)."""
        for p in params:
            if p.name == 'publish_markers':
                self._markers_on = bool(p.value)
            elif p.name == 'marker_horizon':
                self._marker_horizon = float(p.value)
        return SetParametersResult(successful=True)

    def _on_clock(self, msg: Clock) -> None:
        t_ns = stamp_to_ns(msg.clock)
        if t_ns < 0:
            self.get_logger().warning(
                f'/clock ignored: negative time {t_ns} ns', throttle_duration_sec=1.0
            )
            return
        self._tick(t_ns // self._period_ns)

    def _on_timer(self) -> None:
        elapsed = self.get_clock().now().nanoseconds - self._t0_ns
        self._tick(max(elapsed, 0) // self._period_ns)

    def _await_subscribers(self) -> None:
        """Hold the first cloud until ``wait_for_subscribers`` readers matched (bounded).

        Discovery matches endpoints pairwise: a reader matched after the first (t = 0) cloud
        would never get it, and a lockstep planner would plan its first tick without obstacles.
        """
        deadline = time.monotonic() + self._wait_timeout_s
        while self._cloud_pub.get_subscription_count() < self._wait_subscribers:
            if time.monotonic() >= deadline:
                self.get_logger().warning(
                    f'/obstacles: {self._cloud_pub.get_subscription_count()} of '
                    f'{self._wait_subscribers} subscriptions matched after '
                    f'{self._wait_timeout_s:g} s; publishing the first cloud anyway')
                return
            time.sleep(0.002)

    def _tick(self, k: int) -> None:
        """Publish the states at k·P unless that multiple was already published."""
        if self._last_k is not None:
            if k == self._last_k:
                return
            if k < self._last_k:
                self._jumps_back += 1
                self.get_logger().warning(
                    f'/clock ignored: went back to {k * self._period_ns} ns from '
                    f'{self._last_k * self._period_ns} ns (time never goes back)',
                    throttle_duration_sec=1.0)
                return
        if self._published == 0 and self._sim_time:
            self._await_subscribers()
        self._last_k = k
        scenario_ns = k * self._period_ns
        stamp_ns = self._t0_ns + scenario_ns
        arr = obstacle_array(self._obstacles, ns_to_seconds(scenario_ns), self._states)
        self._cloud_pub.publish(obstacles_to_pointcloud(stamp_ns, arr, self._ids, self._frame))
        if self._markers_on:
            self._marker_pub.publish(
                obstacle_markers(
                    stamp_ns, arr, self._ids, self._frame, horizon_s=self._marker_horizon
                )
            )
        if self._published % self._diag_every == 0:
            self._diag_pub.publish(
                diagnostic_array(
                    stamp_ns,
                    NAME,
                    OK,
                    f'{len(self._obstacles)} obstacles',
                    {
                        'scenario': self._scenario,
                        'obstacles': len(self._obstacles),
                        'period_ns': self._period_ns,
                        'published': self._published + 1,
                        'clock': 'sim' if self._sim_time else 'wall',
                        'clock_jumps_back': self._jumps_back,
                    },
                )
            )
        self._published += 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run ppc_ros obstacles`` / ``ppc-obstacles``."""
    argv = list(sys.argv if argv is None else argv)
    parse_help(argv, NAME, SUMMARY, SPECS)
    return run_node(ObstacleNode, with_default_params_file(argv, NAME))


if __name__ == '__main__':
    raise SystemExit(main())
