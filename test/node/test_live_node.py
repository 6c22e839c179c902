"""Live node over the Foxglove WebSocket protocol, with a real client (``test/live_client.py``).

The node runs as its own process; this test publishes one message of each live topic on DDS
(repeatedly: the node's subscriptions are best effort) while a WebSocket client speaking
``foxglove.sdk.v1`` reads ``serverInfo`` and ``advertise``, subscribes to every channel and
decodes what arrives on each: protobuf through the channel's own schema, JSON as JSON.
"""

from __future__ import annotations

import math
import socket
import types

import numpy as np
import pytest

pytest.importorskip('foxglove')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from harness import NodeProcess, RosTestNode  # noqa: E402
from live_client import LiveClient  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry, Path  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

from ppc_ros.conversions.diagnostics import OK, diagnostic_array  # noqa: E402
from ppc_ros.conversions.global_plan import occupancy_grid_msg, path_msg  # noqa: E402
from ppc_ros.conversions.obstacles import obstacles_to_pointcloud  # noqa: E402
from ppc_ros.conversions.state import odometry_cdr  # noqa: E402
from ppc_ros.conversions.trajectory import plan_to_trajectory_cdr  # noqa: E402
from ppc_ros.conversions.wrench import body_wrench_cdr, wheel_torque_cdr  # noqa: E402
from ppc_ros.geometry import quaternion_to_yaw  # noqa: E402
from ppc_ros.live.view import CHANNELS  # noqa: E402
from ppc_ros.model import VehicleParams  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

T_NS = 1_500_000_000  # a step that is a multiple of the divider (k = 150)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _messages():
    plan = types.SimpleNamespace(
        times=np.array([0.0, 0.1, 0.2]),
        states=np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0.05, 0.1]]),
        velocities=np.array([[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]]),
        accelerations=np.zeros((2, 2)))
    occ = np.zeros((4, 5), dtype=np.int8)
    occ[1, 2] = 100
    return {
        '/odom': (Odometry, odometry_cdr(T_NS, np.array([1.0, 2.0, 0.5]),
                                         np.array([0.4, 0.01, 0.2]))),
        '/wheel_torque': (WrenchStamped, wheel_torque_cdr(T_NS, np.array([3.0, -2.0]),
                                                          VehicleParams())),
        '/disturbance': (WrenchStamped, body_wrench_cdr(T_NS, np.array([0.5, -0.25]))),
        '/disturbance_estimate': (WrenchStamped, body_wrench_cdr(T_NS, np.array([0.4, -0.2]))),
        '/obstacles': (PointCloud2, obstacles_to_pointcloud(
            T_NS, np.array([[3.0, 1.0, -0.4, 0.0, 0.2]]), np.array([4], dtype=np.uint32))),
        '/reference_trajectory': (MultiDOFJointTrajectory, plan_to_trajectory_cdr(T_NS, plan)),
        '/global_plan': (Path, path_msg(T_NS, np.array([[0.0, 0.0], [2.0, 1.0], [4.0, 1.0]]),
                                        np.zeros(3), frame_id='odom')),
        '/map': (OccupancyGrid, occupancy_grid_msg(T_NS, occ, 0.5, (-1.0, -1.0), 'odom')),
        '/diagnostics': (DiagnosticArray, diagnostic_array(T_NS, 'planner', OK, 'converged', {
            'solve_time_ms': 1.25, 'iterations': 17, 'residual': 1e-4, 'status': 'converged',
            'solver_status': 'converged'})),
    }


@pytest.fixture
def live_node(ros_env):
    port = free_port()
    proc = NodeProcess('ppc_ros.nodes.live_node', {
        'port': port, 'per_step_topics': 'true', 'robot_radius': 0.3,
        'prediction_horizon': 1.0}, ros_env, sim_time=False)
    ros = RosTestNode('live_test_publisher')
    try:
        yield proc, ros, port
    finally:
        ros.close()
        assert proc.stop() == 0, proc.log()


def test_a_client_decodes_every_channel(live_node):
    proc, ros, port = live_node
    msgs = _messages()
    for topic, (cls, _) in msgs.items():
        if topic in ('/map', '/global_plan'):
            ros.pubs[topic] = ros.node.create_publisher(cls, topic, LATCHED)
        else:
            ros.publisher(topic, cls)
    ros.wait_for_node(proc, list(msgs), [], timeout=60)
    client = LiveClient(f'ws://127.0.0.1:{port}', timeout_s=30)
    try:
        assert client.server_info['name'] == 'ppc_ros'
        assert 'time' in client.server_info['capabilities']
        assert set(client.channels) == set(CHANNELS)
        for topic, (kind, _) in CHANNELS.items():
            ch = client.channels[topic]
            if kind == 'json':
                assert ch['encoding'] == 'json'
            else:
                assert (ch['encoding'], ch['schemaName']) == ('protobuf', f'foxglove.{kind}')
        client.subscribe(CHANNELS)
        got: dict[str, list] = {}
        for _ in range(100):  # best effort: publish again until every channel has a message
            for topic, (_, msg) in msgs.items():
                ros.publish(topic, msg)
            ros.spin_for(0.1)
            for topic, items in client.receive(lambda o: False, timeout_s=0.2).items():
                got.setdefault(topic, []).extend(items)
            if set(got) == set(CHANNELS):
                break
        assert set(got) == set(CHANNELS), (sorted(set(CHANNELS) - set(got)), proc.log())
        assert client.times and max(client.times) == T_NS  # the server's time = sim time
    finally:
        client.close()
    for topic, items in got.items():
        assert items[0][0] == T_NS, topic  # log time = the message stamp
    m = {topic: items[0][1] for topic, items in got.items()}
    tf = m['/live/tf']
    assert (tf.parent_frame_id, tf.child_frame_id) == ('odom', 'base_link')
    assert (tf.translation.x, tf.translation.y) == (1.0, 2.0)
    q = tf.rotation
    assert quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(0.5, abs=1e-12)
    assert m['/live/robot'].entities[0].cylinders[0].size.x == pytest.approx(0.6)
    (ob,) = m['/live/obstacles'].entities
    assert ob.id == 'obstacle/4' and ob.cylinders[0].pose.position.x == 3.0
    assert ob.lines[0].points[-1].x == pytest.approx(3.0 - 0.4 * 1.0)  # 1 s track
    plan = [(p.x, p.y) for p in m['/live/plan'].entities[0].lines[0].points]
    assert plan == [(0.0, 0.0), (0.1, 0.0), (0.2, 0.05)]
    route = [(p.x, p.y) for p in m['/live/global_plan'].entities[0].lines[0].points]
    assert route == [(0.0, 0.0), (2.0, 1.0), (4.0, 1.0)]
    grid = m['/live/map']
    assert (grid.column_count, grid.cell_size.x) == (5, 0.5)
    assert np.frombuffer(grid.data, np.int8).reshape(4, 5)[1, 2] == 100
    assert m['/live/velocity'] == {'t': 1.5, 'vx': 0.4, 'vy': 0.01, 'wz': 0.2}
    assert m['/live/torque']['right'] == pytest.approx(3.0, abs=1e-12)
    assert m['/live/torque']['left'] == pytest.approx(-2.0, abs=1e-12)
    assert m['/live/disturbance'] == {'t': 1.5, 'force': 0.5, 'torque': -0.25}
    assert m['/live/disturbance_estimate'] == {'t': 1.5, 'force': 0.4, 'torque': -0.2}
    assert m['/live/planner']['solve_time_ms'] == 1.25 and m['/live/planner']['iterations'] == 17
    (status,) = m['/live/diagnostics']['statuses']
    assert status['name'] == 'planner' and math.isclose(float(status['values']['residual']), 1e-4)


def test_a_malformed_message_is_skipped_and_the_node_lives_on(live_node):
    proc, ros, port = live_node
    ros.publisher('/odom', Odometry)
    ros.wait_for_node(proc, ['/odom'], [], timeout=60)
    client = LiveClient(f'ws://127.0.0.1:{port}', timeout_s=30)
    try:
        client.subscribe(['/live/tf'])
        good = odometry_cdr(T_NS, np.array([1.0, 2.0, 0.5]), np.zeros(3))
        got = []
        for _ in range(100):
            ros.publish('/odom', good[:40])  # truncated
            ros.publish('/odom', good)
            ros.spin_for(0.1)
            got += client.receive(lambda o: False, timeout_s=0.2).get('/live/tf', [])
            if got and 'malformed message skipped' in proc.log():
                break
        assert got and proc.alive()
        assert 'malformed message skipped' in proc.log()
    finally:
        client.close()
