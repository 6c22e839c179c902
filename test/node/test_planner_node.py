"""``planner`` node: topics and types, rate on sim time, fallbacks, lockstep ticks, signals.

The node runs as a subprocess (``python -m ppc_ros.nodes.planner_node``) with sim time; this
test publishes /clock, /odom, /goal_pose and /obstacles and reads /reference_trajectory,
/plan and /diagnostics. Every wait is bounded.
"""

import math
import signal

import numpy as np
import pytest
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from harness import NodeProcess, RosTestNode
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ppc_ros.conversions.diagnostics import parse_diagnostics
from ppc_ros.conversions.global_plan import path_msg
from ppc_ros.conversions.obstacles import obstacles_to_pointcloud
from ppc_ros.conversions.state import odometry_msg
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.conversions.trajectory import goal_msg, trajectory_msg_to_arrays

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TS = 10_000_000  # ns, plant step
TICK = 100_000_000  # ns, planner period at 10 Hz
OBSTACLES = np.array([[2.0, 1.0, -0.2, 0.0, 0.2]])
WORKSPACE = '[-1.0,6.0,-1.0,6.0]'


def make_test_node(name):
    tn = RosTestNode(name)
    for topic, typ in (('/clock', Clock), ('/odom', Odometry), ('/goal_pose', PoseStamped),
                       ('/obstacles', PointCloud2)):
        tn.publisher(topic, typ)
    # the planner's route subscription is transient local (a latched route)
    tn.pubs['/global_plan'] = tn.node.create_publisher(Path, '/global_plan', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    tn.collect('/reference_trajectory', MultiDOFJointTrajectory)
    tn.collect('/plan', Path)
    tn.collect('/diagnostics', DiagnosticArray)
    return tn


def odom(t_ns, pose=(0.0, 0.0, 0.0), v=0.0):
    return odometry_msg(t_ns, np.array(pose, dtype=float), np.array([v, 0.0, 0.0]))


def diag_values(tn):
    return [d['values'] for m in tn.received['/diagnostics'] for d in parse_diagnostics(m)
            if d['name'] == 'planner']


class Driver:
    """Steps sim time: /clock then /odom every 10 ms, /obstacles every 100 ms."""

    def __init__(self, tn):
        self.tn = tn
        self.k = 0
        self.pose = (0.0, 0.0, 0.0)
        self.v = 0.0

    def step(self, n, odom_on=True, obstacles_on=True, nan_odom=False, wall_per_step=0.004,
             wait_plans=False):
        traj = self.tn.received['/reference_trajectory']
        for _ in range(n):
            t = self.k * TS
            n_plans = len(traj)
            self.tn.clock(t)
            if odom_on:
                msg = odom(t, self.pose, self.v)
                if nan_odom:
                    msg.pose.pose.position.x = math.nan
                self.tn.publish('/odom', msg)
            if obstacles_on and t % TICK == 0:
                self.tn.publish('/obstacles', obstacles_to_pointcloud(
                    t, OBSTACLES, np.array([1], dtype=np.uint32)))
            if wait_plans and t % TICK == 0:
                # paced by the node (no wall-time assumption): its timer fires at this tick
                self.tn.wait_until(lambda n=n_plans: len(traj) > n, 10.0, f'plan at {t}')
            self.tn.spin_for(wall_per_step)
            self.k += 1


@pytest.fixture(scope='module')
def realtime(ros_env):
    proc = NodeProcess('ppc_ros.nodes.planner_node', {'workspace': WORKSPACE}, ros_env)
    tn = make_test_node('planner_rt_test')
    try:
        tn.wait_for_node(proc, ['/odom', '/goal_pose', '/obstacles', '/global_plan'],
                         ['/reference_trajectory', '/plan', '/diagnostics'])
        yield proc, tn, Driver(tn)
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)


def test_realtime_plans_at_rate_on_sim_time(realtime):
    proc, tn, drv = realtime
    for _ in range(100):  # the clock runs, no odometry yet: 'no odometry' diagnostics
        drv.step(10, odom_on=False)
        if any(v['status'] == 'not run' for v in diag_values(tn)):
            break
    assert any(v['fallback_reason'] == 'no odometry' for v in diag_values(tn))
    tn.publish('/goal_pose', goal_msg(0, (3.0, 4.0, 0.0)))
    traj = tn.received['/reference_trajectory']
    for _ in range(100):  # until discovery has delivered odometry and a first plan came
        drv.step(10)
        if traj and diag_values(tn) and diag_values(tn)[-1]['fallback_reason'] == '':
            break
    traj.clear()
    tn.received['/plan'].clear()
    t_start = drv.k * TS
    drv.step(200, wait_plans=True)  # 2 s of sim time
    tn.spin_for(0.3)
    t_end = drv.k * TS
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in traj])
    # 10 Hz on sim time: ~20 plans in 2 s (timer ticks are sim-time multiples of 0.1 s)
    assert 17 <= len(stamps) <= 21, stamps
    assert np.all((stamps >= t_start - TICK) & (stamps <= t_end))
    assert np.all(stamps % TS == 0), 'plan time = the /odom stamp it planned from'
    assert np.median(np.diff(stamps)) == pytest.approx(TICK, abs=TS)
    a = trajectory_msg_to_arrays(traj[-1])
    assert a.states.shape == (20, 3)  # N = 19 stages
    # the robot here never moves: a plan starts from the last plan sampled at its stamp
    # (stitching) while that is closer than reanchor_distance 0.1 m / reanchor_heading
    # 0.3 rad to the odometry, else from the odometry (0, 0, 0)
    start = a.states[0]
    assert np.hypot(start[0], start[1]) < 0.1 and abs(start[2]) < 0.3, start
    diags = diag_values(tn)
    # every planner diagnostic (before odometry arrived too) carries the same keys
    assert len({tuple(sorted(v)) for v in diags}) == 1, [sorted(v) for v in diags]
    starts = [v['start'] for v in diags if v['status'] != 'not run']
    assert set(starts) <= {'reference', 'odometry'} and 'reference' in starts, starts
    assert np.all(np.diff(a.offsets_ns) == TICK)
    assert len(tn.received['/plan']) >= 15
    assert len(tn.received['/plan'][-1].poses) == 20
    vals = diag_values(tn)[-1]
    for key in ('solve_time_ms', 'iterations', 'residual', 'status', 'max_violation', 'cost',
                'horizon', 'fallback_reason', 'start'):
        assert key in vals
    assert vals['fallback_reason'] == ''
    assert vals['status'] in ('converged', 'max_iterations', 'time_limit')
    assert vals['horizon'] == '19'
    assert float(vals['solve_time_ms']) > 0.0


def test_malformed_inputs_are_logged_and_survived(realtime):
    proc, tn, drv = realtime
    drv.step(15, nan_odom=True)  # the planner reads the latest /odom at its ticks
    cloud = obstacles_to_pointcloud(0, OBSTACLES, np.array([1], dtype=np.uint32))
    cloud.fields = [f for f in cloud.fields if f.name != 'radius']
    tn.publish('/obstacles', cloud)
    bad_goal = goal_msg(0, (1.0, 1.0, 0.0))
    bad_goal.pose.position.y = math.inf
    tn.publish('/goal_pose', bad_goal)
    wrong_frame = goal_msg(0, (1.0, 1.0, 0.0), frame_id='map')
    tn.publish('/goal_pose', wrong_frame)
    # a negative /clock: rclpy's sim-time source cannot hold it (it used to end the node)
    tn.publish('/clock', Clock(clock=TimeMsg(sec=-1, nanosec=0)))
    tn.spin_for(0.3)
    traj = tn.received['/reference_trajectory']
    n0 = len(traj)
    drv.step(50)
    tn.spin_for(0.3)
    assert proc.alive()
    assert len(traj) >= n0 + 3, 'still planning after malformed input'
    log = proc.log()
    assert 'odom ignored' in log
    assert "obstacles ignored" in log and "'radius' missing" in log
    assert log.count('goal ignored') >= 2
    assert '/clock ignored' in log and 'sec=-1' in log
    assert diag_values(tn)[-1]['fallback_reason'] == '', 'the good goal is kept'


def test_empty_obstacle_cloud_after_obstacles_is_used_and_logged(realtime):
    proc, tn, drv = realtime
    marker = 'empty cloud at t='
    drv.step(20)  # one obstacle in every cloud
    tn.spin_for(0.2)
    assert marker not in proc.log()
    t = drv.k * TS
    tn.publish('/obstacles', obstacles_to_pointcloud(
        t, np.zeros((0, 5)), np.zeros(0, dtype=np.uint32)))
    for _ in range(50):  # bounded: until a plan has used the empty cloud and the log says so
        drv.step(10, obstacles_on=False)
        vals = diag_values(tn)
        if marker in proc.log() and vals and vals[-1]['obstacles'] == '0':
            break
    log = proc.log()
    assert proc.alive()
    # legal "no obstacles": the plans drop the obstacle ...
    assert diag_values(tn)[-1]['obstacles'] == '0'
    # ... and a warning names the topic and the previous count, once (not per empty cloud)
    line = next(x for x in log.splitlines() if marker in x)
    assert 'WARN' in line and '/obstacles: empty cloud at t=' in line, line
    assert 'after 1 obstacle(s)' in line, line
    tn.publish('/obstacles', obstacles_to_pointcloud(
        drv.k * TS, np.zeros((0, 5)), np.zeros(0, dtype=np.uint32)))
    drv.step(10, obstacles_on=False)
    drv.step(20)  # obstacles are back
    tn.spin_for(0.2)
    assert proc.log().count(marker) == 1
    assert diag_values(tn)[-1]['obstacles'] == '1'


def test_a_clock_that_goes_back_is_ignored_and_logged(realtime):
    """Time never goes back: a /clock and an /odom 1 s in the past plan nothing older."""
    proc, tn, drv = realtime
    drv.step(20)
    traj = tn.received['/reference_trajectory']
    n0 = len(traj)
    k_now = drv.k
    t_back = drv.k * TS - 10 * TICK
    drv.k -= 10 * TICK // TS  # the clock and the odometry run again from 1 s ago ...
    for _ in range(9):  # ... bounded: until the node said so
        drv.step(10, wall_per_step=0.01)
        if 'never goes back' in proc.log():
            break
    drv.k = max(drv.k, k_now)
    assert proc.alive()
    assert 'never goes back' in proc.log()
    assert '/obstacles stamped' in proc.log()  # the clouds of the past were not taken
    drv.step(30)
    tn.spin_for(0.3)
    stamps = [stamp_to_ns(m.header.stamp) for m in traj[max(n0 - 1, 0):]]
    assert stamps and all(b > a for a, b in zip(stamps, stamps[1:], strict=False)), stamps
    assert min(stamps) >= t_back + 10 * TICK - TICK, stamps  # nothing planned in the past


def test_a_route_moves_the_goal_along_it_until_goal_pose_replaces_it(realtime):
    """/global_plan: the goal is the point route.lookahead (4 m) ahead along the route."""
    proc, tn, drv = realtime
    drv.pose, drv.v = (0.0, 0.0, 0.0), 0.0
    xy = np.column_stack([np.linspace(0.0, 5.0, 11), np.linspace(0.0, 5.0, 11)])
    headings = np.full(11, math.pi / 4)
    headings[-1] = math.pi / 2  # the destination's heading: the route's last pose
    wrong = path_msg(drv.k * TS, xy, headings, 'map')
    tn.publish('/global_plan', wrong)
    for _ in range(50):  # bounded: until the node said so
        drv.step(5)
        if "frame 'map', expected 'odom'" in proc.log():
            break
    assert "frame 'map', expected 'odom'" in proc.log()
    tn.publish('/global_plan', path_msg(drv.k * TS, xy, headings, 'odom'))

    def following():
        vals = diag_values(tn)
        return bool(vals) and vals[-1]['route'] == 'following'

    for _ in range(50):
        drv.step(5)
        if following():
            break
    vals = diag_values(tn)[-1]
    assert vals['route'] == 'following', vals
    goal = np.array(eval(vals['goal']))  # repr of a list of floats
    s = 4.0 / math.sqrt(2.0)  # 4 m along the diagonal from the robot at the origin
    assert np.allclose(goal, [s, s, math.pi / 4], atol=1e-6), goal
    assert float(vals['route_progress_m']) == pytest.approx(0.0, abs=1e-9)
    assert float(vals['route_cross_track_m']) == pytest.approx(0.0, abs=1e-9)
    assert vals['route_replan'] == ''
    # the robot near the end: the goal is the route's last pose, heading included
    drv.pose = (3.0, 3.0, math.pi / 4)
    for _ in range(50):
        drv.step(5)
        vals = diag_values(tn)[-1]
        if vals['route'] == 'final':
            break
    assert vals['route'] == 'final', vals
    assert np.allclose(eval(vals['goal']), [5.0, 5.0, math.pi / 2], atol=1e-9)
    # a goal from RViz's or Foxglove's goal tool replaces the route
    tn.publish('/goal_pose', goal_msg(0, (1.0, 2.0, 0.0)))
    for _ in range(50):
        drv.step(5)
        vals = diag_values(tn)[-1]
        if vals['route'] == '':
            break
    assert vals['route'] == '' and np.allclose(eval(vals['goal']), [1.0, 2.0, 0.0])
    assert '/goal_pose replaces the route' in proc.log()
    drv.pose = (0.0, 0.0, 0.0)
    # the route is latched: an empty one ends it for planners that start later
    tn.publish('/global_plan', path_msg(drv.k * TS, np.zeros((0, 2)), np.zeros(0), 'odom'))


def test_goal_outside_workspace_brakes_and_says_so(realtime):
    proc, tn, drv = realtime
    drv.v = 0.3  # moving: the braking trajectory must bring it to rest
    tn.publish('/goal_pose', goal_msg(0, (10.0, 0.0, 0.0)))
    tn.received['/diagnostics'].clear()
    drv.step(40)
    tn.spin_for(0.3)
    vals = diag_values(tn)[-1]
    assert 'outside workspace' in vals['fallback_reason']
    assert vals['status'] == 'fallback'
    a = trajectory_msg_to_arrays(tn.received['/reference_trajectory'][-1])
    v = a.velocities[:, 0]
    # the braking plan starts where the controller is (stitched to the last plan at t, as
    # NMPC plans are) or from the odometry (0.3 m/s) when that is too far from it
    assert vals['start'] in ('reference', 'odometry')
    if vals['start'] == 'odometry':
        assert v[0] == pytest.approx(0.3)
    assert 0.0 <= v[0] <= 0.3 + 1e-9
    assert np.all(np.diff(v) <= 1e-12) and v[-1] == 0.0
    assert np.all(np.abs(a.accelerations[:, 0]) <= 3.0 + 1e-9)
    assert 'outside workspace' in proc.log()
    drv.v = 0.0
    tn.publish('/goal_pose', goal_msg(0, (3.0, 4.0, 0.0)))
    drv.step(20)
    tn.spin_for(0.2)
    assert diag_values(tn)[-1]['fallback_reason'] == ''


def test_stale_odometry_brakes(realtime):
    proc, tn, drv = realtime
    tn.received['/diagnostics'].clear()
    drv.step(50, odom_on=False)  # clock runs, odometry stops: stale after 0.2 s
    tn.spin_for(0.3)
    vals = diag_values(tn)
    assert any('odometry stale' in v['fallback_reason'] for v in vals)
    assert vals[-1]['status'] == 'fallback'
    drv.step(20)
    tn.spin_for(0.2)
    assert diag_values(tn)[-1]['fallback_reason'] == ''


def test_parameters_validated_at_run_time(realtime):
    proc, tn, drv = realtime
    ok, = tn.set_parameters('planner', {'v_max': 0.4})
    assert ok.successful
    bad, = tn.set_parameters('planner', {'workspace': [0.0, 0.2, 0.0, 5.0]})  # < 2 r wide
    assert not bad.successful and 'workspace' in bad.reason
    read_only, = tn.set_parameters('planner', {'horizon': 30})
    assert not read_only.successful
    drv.step(20)  # the new settings apply at the next tick
    tn.spin_for(0.2)
    assert proc.alive() and 'planner rebuilt' in proc.log()
    ok, = tn.set_parameters('planner', {'v_max': 0.45})
    assert ok.successful


def test_bad_start_parameter_exits_2_naming_it(ros_env):
    proc = NodeProcess('ppc_ros.nodes.planner_node', {'q_pose': '[1.0,2.0]'}, ros_env)
    try:
        proc.proc.wait(timeout=120)
    finally:
        code = proc.stop(signal.SIGKILL)
    assert code == 2 and 'q_pose' in proc.log()


def test_route_topic_on_its_own_plan_output_exits_2(ros_env):
    proc = NodeProcess('ppc_ros.nodes.planner_node', {'route_topic': '/plan'}, ros_env)
    try:
        proc.proc.wait(timeout=120)
    finally:
        code = proc.stop(signal.SIGKILL)
    assert code == 2 and "parameter 'route_topic': '/plan' is the planner's own output" \
        in proc.log()


def test_goal_parameter_is_planned_to_without_a_goal_message(ros_env):
    """A (re)started planner resumes the goal of its ``goal`` parameter (ppc-graph sets it)."""
    proc = NodeProcess('ppc_ros.nodes.planner_node',
                       {'goal': '[3.0,4.0,0.0]', 'workspace': WORKSPACE}, ros_env)
    tn = make_test_node('planner_goal_param_test')
    try:
        tn.wait_for_node(proc, ['/odom', '/obstacles'], ['/reference_trajectory'])
        drv = Driver(tn)
        for _ in range(100):  # until a planning diagnostic without fallback (discovery)
            drv.step(10)
            if any(v['fallback_reason'] == '' and v['status'] != 'not run'
                   for v in diag_values(tn)):
                break
        vals = [v for v in diag_values(tn) if v['status'] != 'not run']
        assert vals and vals[-1]['fallback_reason'] == '', vals[-1:]
        assert vals[-1]['goal'] == '[3.0, 4.0, 0.0]'
    finally:
        tn.close()
        proc.stop(signal.SIGKILL)


def test_goal_parameter_outside_the_workspace_exits_2(ros_env):
    proc = NodeProcess('ppc_ros.nodes.planner_node',
                       {'goal': '[30.0,4.0,0.0]', 'workspace': WORKSPACE}, ros_env)
    try:
        proc.proc.wait(timeout=120)
    finally:
        code = proc.stop(signal.SIGKILL)
    assert code == 2 and "parameter 'goal'" in proc.log() and 'outside workspace' in proc.log()


def test_sigint_exits_zero(realtime):
    proc, tn, drv = realtime
    assert proc.stop(signal.SIGINT) == 0, proc.log()


def test_lockstep_plans_on_ticks_and_waits_for_obstacles(ros_env):
    proc = NodeProcess('ppc_ros.nodes.planner_node',
                       {'mode': 'lockstep', 'obstacle_wait_timeout': 1.0}, ros_env)
    tn = make_test_node('planner_ls_test')
    try:
        tn.wait_for_node(proc, ['/odom', '/goal_pose', '/obstacles'],
                         ['/reference_trajectory', '/diagnostics'])
        tn.wait_until(lambda: tn.node.count_subscribers('/obstacles') > 0, 10, 'obstacles')
        tn.publish('/goal_pose', goal_msg(0, (3.0, 4.0, 0.0)))
        tn.spin_for(0.2)
        traj = tn.received['/reference_trajectory']

        def stamps():
            return [stamp_to_ns(m.header.stamp) for m in traj]

        for k in range(25):
            t = k * TS
            tn.clock(t)
            if k in (0, 10):
                tn.publish('/obstacles', obstacles_to_pointcloud(
                    t, OBSTACLES, np.array([1], dtype=np.uint32)))
            # k = 20: no obstacle message for the tick; the planner waits, then plans
            tn.publish('/odom', odom(t))
            if k % 10 == 0:
                tn.wait_until(lambda t=t: t in stamps(), 5.0, f'plan stamped {t}')
            else:
                tn.spin_for(0.01)
        tn.spin_for(0.2)
        assert stamps() == [0, TICK, 2 * TICK]
        assert 'without the obstacle message due' in proc.log()  # k = 20: waited, then planned

        # the odometry of a tick arrives before its obstacles: the plan waits for them
        t = 30 * TS
        tn.clock(t)
        tn.publish('/odom', odom(t))
        tn.spin_for(0.4)
        assert t not in stamps(), 'planned before the obstacles of the tick arrived'
        tn.publish('/obstacles', obstacles_to_pointcloud(
            t, OBSTACLES, np.array([1], dtype=np.uint32)))
        tn.wait_until(lambda: t in stamps(), 5.0, 'plan after the obstacles arrived')
        tn.wait_until(lambda: any(stamp_to_ns(m.header.stamp) == t
                                  for m in tn.received['/diagnostics']), 5.0, 'diagnostics')
        assert diag_values(tn)[-1]['obstacles'] == '1'
        assert proc.stop(signal.SIGTERM) == 0, proc.log()
    finally:
        tn.close()
        if proc.alive():
            proc.stop(signal.SIGKILL)
