"""Generate the tiny synthetic bag fixture ``test/bags/tiny`` (and longer ones for benchmarks).

Run: ``.venv/bin/python test/bags/make_fixture.py [OUT_DIR] [--duration S]``
(default ``test/bags/tiny``, 6 s). Deterministic: same arguments, same message bytes.

Timeline of the default fixture (sim time, stamps from 0; log times = 1.7e9 s epoch + stamp
+ 0.2 ms "transport latency"):

* 0.00 s   /goal_pose (1.2, 0.6, 0) in ``odom``; the robot starts at rest at (0, 0, 0).
* 0–5 s    the reference follows p(s) = (1.2 s, 0.6(3s² − 2s³)), s(t) a quintic smoothstep
           over 5 s, heading along the path (0 at both ends); the "plant" tracks it with
           an error e(t) = 0.01 m·sin(2πt/2.5)·(1 − s) across the path, so the tracking error
           is ≤ 1 cm and vanishes at the goal.
* 0.8–1.2 s wheel torques are saturated at ±10 N·m (≈7 % of the 100 Hz torque samples).
* 5–6 s    parked at the goal (v = ω = 0): reached at t = 5.00 s.
* obstacles: id 1 moves linearly from (2.0, 1.4) at (−0.2, 0) m/s, id 2 is static at
  (0.6, 1.2), both radius 0.2 m; robot radius 0.3 m (custom_data).

Rates: 100 Hz /clock, /odom, /joint_states, /wheel_torque, /cmd_vel, /disturbance,
/disturbance_estimate; 10 Hz /reference_trajectory (16 stages, dt 0.1 s), /plan,
/obstacles, /obstacle_markers, /diagnostics (planner: solve_time_ms, iterations, status);
/goal_pose once. With ``--tracked-reference`` also /controller/reference at 100 Hz (the
reference sample tracked at each step, as today's recorder keeps it); the default fixture
leaves it out, so it stands for bags recorded before that topic existed.
"""

from __future__ import annotations

import argparse
import math
import shutil
import struct
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ppc_ros.bags.writer import BagWriter, default_qos  # noqa: E402
from ppc_ros.conversions.tracked_reference import reference_cdr  # noqa: E402
from ppc_ros.conversions.typestore import jazzy_typestore  # noqa: E402
from ppc_ros.geometry import yaw_to_quaternion  # noqa: E402
from ppc_ros.model import (  # noqa: E402
    VehicleParams,
    velocity_to_wheel_rates,
    wheel_torques_to_wrench,
)

EPOCH_NS = 1_700_000_000 * 10**9
LATENCY_NS = 200_000
TS_NS = 10_000_000
GOAL = (1.2, 0.6, 0.0)
ROBOT_RADIUS = 0.3
T_MOVE = 5.0

TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/odom': 'nav_msgs/msg/Odometry',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/wheel_torque': 'geometry_msgs/msg/WrenchStamped',
    '/cmd_vel': 'geometry_msgs/msg/Twist',
    '/disturbance': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    '/reference_trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/plan': 'nav_msgs/msg/Path',
    '/obstacles': 'sensor_msgs/msg/PointCloud2',
    '/obstacle_markers': 'visualization_msgs/msg/MarkerArray',
    '/goal_pose': 'geometry_msgs/msg/PoseStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


def default_msg(typename: str):
    """A rosbags message of ``typename`` with every field zero/empty (built from fielddefs)."""
    store = jazzy_typestore()
    _, fields = store.fielddefs[typename]
    kwargs = {}
    for name, (kind, spec) in fields:
        kwargs[name] = _default_value(kind, spec)
    return store.types[typename](**kwargs)


_NP = {
    'float64': np.float64, 'float32': np.float32, 'uint8': np.uint8, 'int8': np.int8,
    'uint16': np.uint16, 'int16': np.int16, 'uint32': np.uint32, 'int32': np.int32,
    'uint64': np.uint64, 'int64': np.int64,
}


def _default_value(kind, spec):
    kind = int(kind)
    if kind == 1:  # BASE
        base = spec[0]
        if base == 'string':
            return ''
        if base == 'bool':
            return False
        if base in ('float32', 'float64'):
            return 0.0
        return 0
    if kind == 2:  # NAME
        return default_msg(spec)
    inner_kind, inner_spec = spec[0]
    if int(inner_kind) == 1 and inner_spec[0] in _NP:
        n = spec[1] if kind == 3 else 0
        return np.zeros(n, dtype=_NP[inner_spec[0]])
    if kind == 3:
        return [_default_value(inner_kind, inner_spec) for _ in range(spec[1])]
    return []


def _stamp(msg, t_ns: int) -> None:
    msg.sec = t_ns // 10**9
    msg.nanosec = t_ns % 10**9


def _smoothstep(t: float) -> tuple[float, float, float]:
    """Quintic s(t) on [0, T_MOVE] with s, ṡ, s̈ (s'=s''=0 at both ends)."""
    u = min(max(t / T_MOVE, 0.0), 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / T_MOVE
    dds = (60 * u - 180 * u**2 + 120 * u**3) / T_MOVE**2
    if t >= T_MOVE:
        ds = dds = 0.0
    return s, ds, dds


def reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference pose (x, y, θ), velocity (v, ω) and acceleration (a_v, a_ω) at time t (s)."""
    s, _, _ = _smoothstep(t)
    x, y = 1.2 * s, 0.6 * (3 * s**2 - 2 * s**3)
    theta = math.atan2(0.6 * (6 * s - 6 * s**2), 1.2)
    vel = np.array(reference_velocity(t))
    acc = np.zeros(2)
    if 0.0 < t < T_MOVE:
        h = 1e-4  # central difference: the fixture needs plausible, not exact, accelerations
        acc = (np.array(reference_velocity(t + h)) - np.array(reference_velocity(t - h))) / (2 * h)
    return np.array([x, y, theta]), vel, acc


def reference_velocity(t: float) -> tuple[float, float]:
    """(v, ω) of the reference at t."""
    s, ds, _ = _smoothstep(t)
    xs, ys = 1.2, 0.6 * (6 * s - 6 * s**2)
    yss = 0.6 * (6 - 12 * s)
    speed_s = math.hypot(xs, ys)
    return speed_s * ds, (xs * yss) / speed_s**2 * ds


def actual_pose(t: float) -> np.ndarray:
    """The synthetic plant pose: reference plus a small lateral error that vanishes at s=1."""
    pose, _, _ = reference(t)
    s, _, _ = _smoothstep(t)
    e = 0.01 * math.sin(2 * math.pi * t / 2.5) * (1 - s)
    return np.array([pose[0] - e * math.sin(pose[2]), pose[1] + e * math.cos(pose[2]), pose[2]])


def obstacles(t: float) -> np.ndarray:
    """(M, 5) obstacle states x, y, vx, vy, r at t."""
    return np.array([[2.0 - 0.2 * t, 1.4, -0.2, 0.0, 0.2], [0.6, 1.2, 0.0, 0.0, 0.2]])


def torques(t: float, acc: np.ndarray) -> np.ndarray:
    """Commanded (saturated) wheel torques (τR, τL) at t."""
    tau = np.array([4.0 * acc[0] + 1.5 * acc[1], 4.0 * acc[0] - 1.5 * acc[1]]) * 3.0
    tau += 0.3 * math.sin(7.0 * t)
    if 0.8 <= t < 1.2:
        tau = np.array([12.0, -12.0])
    return np.clip(tau, -10.0, 10.0)


def _wrench(t_ns: int, force: float, torque: float):
    msg = default_msg('geometry_msgs/msg/WrenchStamped')
    _stamp(msg.header.stamp, t_ns)
    msg.header.frame_id = 'base_link'
    msg.wrench.force.x = float(force)
    msg.wrench.torque.z = float(torque)
    return msg


def _pose_msg(pose_msg, x: float, y: float, theta: float) -> None:
    qx, qy, qz, qw = yaw_to_quaternion(theta)
    pose_msg.position.x, pose_msg.position.y = float(x), float(y)
    pose_msg.orientation.x, pose_msg.orientation.y = qx, qy
    pose_msg.orientation.z, pose_msg.orientation.w = qz, qw


def _obstacle_cloud(t_ns: int, obs: np.ndarray, ids: list[int]):
    store = jazzy_typestore()
    field_cls = store.types['sensor_msgs/msg/PointField']
    msg = default_msg('sensor_msgs/msg/PointCloud2')
    _stamp(msg.header.stamp, t_ns)
    msg.header.frame_id = 'odom'
    names = ['x', 'y', 'vx', 'vy', 'radius']
    msg.fields = [field_cls(name=n, offset=8 * i, datatype=8, count=1) for i, n in enumerate(names)]
    msg.fields.append(field_cls(name='id', offset=40, datatype=6, count=1))
    msg.point_step = 44
    msg.height, msg.width = 1, len(obs)
    msg.row_step = msg.point_step * len(obs)
    buf = b''.join(struct.pack('<5dI', *row, i) for row, i in zip(obs, ids, strict=True))
    msg.data = np.frombuffer(buf, dtype=np.uint8).copy()
    msg.is_dense = True
    return msg


def _markers(t_ns: int, obs: np.ndarray, ids: list[int]):
    msg = default_msg('visualization_msgs/msg/MarkerArray')
    for row, i in zip(obs, ids, strict=True):
        m = default_msg('visualization_msgs/msg/Marker')
        _stamp(m.header.stamp, t_ns)
        m.header.frame_id = 'odom'
        m.ns, m.id, m.type, m.action = 'obstacles', int(i), 3, 0
        _pose_msg(m.pose, row[0], row[1], 0.0)
        m.scale.x = m.scale.y = 2 * row[4]
        m.scale.z = 0.5
        m.color.r, m.color.a = 1.0, 0.8
        msg.markers.append(m)
    return msg


def _reference_msgs(t: float, t_ns: int, horizon: int = 15, dt: float = 0.1):
    traj = default_msg('trajectory_msgs/msg/MultiDOFJointTrajectory')
    _stamp(traj.header.stamp, t_ns)
    traj.header.frame_id = 'odom'
    traj.joint_names = ['base_link']
    path = default_msg('nav_msgs/msg/Path')
    _stamp(path.header.stamp, t_ns)
    path.header.frame_id = 'odom'
    for k in range(horizon + 1):
        pose, vel, acc = reference(t + k * dt)
        pt = default_msg('trajectory_msgs/msg/MultiDOFJointTrajectoryPoint')
        tf = default_msg('geometry_msgs/msg/Transform')
        qx, qy, qz, qw = yaw_to_quaternion(pose[2])
        tf.translation.x, tf.translation.y = float(pose[0]), float(pose[1])
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = qx, qy, qz, qw
        tw = default_msg('geometry_msgs/msg/Twist')
        tw.linear.x, tw.angular.z = float(vel[0]), float(vel[1])
        ac = default_msg('geometry_msgs/msg/Twist')
        ac.linear.x, ac.angular.z = float(acc[0]), float(acc[1])
        pt.transforms, pt.velocities, pt.accelerations = [tf], [tw], [ac]
        off = round(k * dt * 1e9)
        pt.time_from_start.sec, pt.time_from_start.nanosec = off // 10**9, off % 10**9
        traj.points.append(pt)
        ps = default_msg('geometry_msgs/msg/PoseStamped')
        _stamp(ps.header.stamp, t_ns + off)
        ps.header.frame_id = 'odom'
        _pose_msg(ps.pose, *pose)
        path.poses.append(ps)
    return traj, path


def _diagnostics(t_ns: int, k: int):
    store = jazzy_typestore()
    kv = store.types['diagnostic_msgs/msg/KeyValue']
    msg = default_msg('diagnostic_msgs/msg/DiagnosticArray')
    _stamp(msg.header.stamp, t_ns)
    st = default_msg('diagnostic_msgs/msg/DiagnosticStatus')
    st.level, st.name, st.message, st.hardware_id = 0, 'planner', 'converged', 'ppc_ros'
    solve_ms = 1.0 + 0.5 * math.sin(0.7 * k) + 0.02 * (k % 7)
    st.values = [
        kv(key='solve_time_ms', value=repr(solve_ms)),
        kv(key='iterations', value=str(10 + k % 5)),
        kv(key='status', value='converged'),
    ]
    msg.status = [st]
    return msg


def make_bag(out: str | Path, duration_s: float = 6.0, overwrite: bool = True,
             tracked_reference: bool = False) -> Path:
    """Write the synthetic bag to ``out`` (a rosbag2 directory) and return its path."""
    out = Path(out)
    if out.exists() and overwrite:
        shutil.rmtree(out)
    store = jazzy_typestore()
    ser = store.serialize_cdr
    p = VehicleParams()
    custom = {
        'ppc_ros.scenario': 'synthetic_fixture',
        'ppc_ros.robot_radius': repr(ROBOT_RADIUS),
        'ppc_ros.goal_position_tolerance': '0.05',
        'ppc_ros.goal_heading_tolerance': '0.05',
    }
    ids = [1, 2]
    phi = np.zeros(2)
    topics = dict(TOPICS)
    if tracked_reference:
        topics['/controller/reference'] = 'nav_msgs/msg/Odometry'
    with BagWriter(out, custom_data=custom, flush_period_s=1e9) as bag:
        for topic, msgtype in topics.items():
            durability = 'transient_local' if topic == '/goal_pose' else 'volatile'
            bag.add_topic(topic, msgtype, [default_qos(durability=durability)])
        steps = int(round(duration_s / 0.01))
        for k in range(steps + 1):
            t_ns = k * TS_NS
            t = t_ns * 1e-9
            log = EPOCH_NS + t_ns + LATENCY_NS

            def put(topic, msg, log=log):
                data = msg if isinstance(msg, bytes) else bytes(ser(msg, topics[topic]))
                # DDS (Fast DDS) pads serialized payloads to a multiple of 4 bytes; so do we,
                # so the fixture holds the bytes a recording of rclpy publishers would.
                bag.write(topic, data + b'\0' * (-len(data) % 4), log)

            if k == 0:
                goal = default_msg('geometry_msgs/msg/PoseStamped')
                goal.header.frame_id = 'odom'
                _pose_msg(goal.pose, *GOAL)
                put('/goal_pose', goal)
            clock = default_msg('rosgraph_msgs/msg/Clock')
            _stamp(clock.clock, t_ns)
            put('/clock', clock)
            pose = actual_pose(t)
            _, vel, acc = reference(t)
            odom = default_msg('nav_msgs/msg/Odometry')
            _stamp(odom.header.stamp, t_ns)
            odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
            _pose_msg(odom.pose.pose, *pose)
            odom.twist.twist.linear.x = float(vel[0] - 0.003)
            odom.twist.twist.linear.y = 0.002 * float(vel[0] > 0)
            odom.twist.twist.angular.z = float(vel[1])
            if t >= T_MOVE:
                odom.twist.twist.linear.x = odom.twist.twist.linear.y = 0.0
            put('/odom', odom)
            if tracked_reference:
                ref_pose, _, _ = reference(t)
                put('/controller/reference', reference_cdr(t_ns, ref_pose, vel))
            tau = torques(t, acc)
            rates = np.array(velocity_to_wheel_rates(p, float(vel[0]), float(vel[1])))
            js = default_msg('sensor_msgs/msg/JointState')
            _stamp(js.header.stamp, t_ns)
            js.name = ['right_wheel_joint', 'left_wheel_joint']
            js.position = phi.copy()
            js.velocity = rates.astype(np.float64)
            js.effort = tau.astype(np.float64)
            phi += rates * 0.01
            put('/joint_states', js)
            put('/wheel_torque', _wrench(t_ns, *wheel_torques_to_wrench(p, *tau)))
            cmd = default_msg('geometry_msgs/msg/Twist')
            cmd.linear.x, cmd.angular.z = float(vel[0]), float(vel[1])
            put('/cmd_vel', cmd)
            f_true = 2.0 * math.sin(0.2 * t * 2 * math.pi)
            t_true = 0.5 * math.cos(0.4 * t * 2 * math.pi)
            put('/disturbance', _wrench(t_ns, f_true, t_true))
            lag = 0.05
            f_est = 2.0 * math.sin(0.2 * (t - lag) * 2 * math.pi) * (1 - math.exp(-t / 0.1))
            t_est = 0.5 * math.cos(0.4 * (t - lag) * 2 * math.pi) * (1 - math.exp(-t / 0.1))
            put('/disturbance_estimate', _wrench(t_ns, f_est, t_est))
            if k % 10 == 0:
                traj, path = _reference_msgs(t, t_ns)
                put('/reference_trajectory', traj)
                put('/plan', path)
                obs = obstacles(t)
                put('/obstacles', _obstacle_cloud(t_ns, obs, ids))
                put('/obstacle_markers', _markers(t_ns, obs, ids))
                put('/diagnostics', _diagnostics(t_ns, k // 10))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('out', nargs='?', default=str(Path(__file__).with_name('tiny')))
    ap.add_argument('--duration', type=float, default=6.0, help='seconds of sim time')
    ap.add_argument('--tracked-reference', action='store_true',
                    help='also record /controller/reference at 100 Hz')
    args = ap.parse_args(argv)
    path = make_bag(args.out, args.duration, tracked_reference=args.tracked_reference)
    print(path)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
