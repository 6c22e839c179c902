"""Recorded messages → NumPy time series (:class:`BagData`) and the metrics' :class:`RunSeries`.

Reads rosbags messages (the bag side's representation; ``ppc_ros.conversions`` handles the
rclpy side) with the same value conversions the graph uses: headings through
``geometry.quaternion_to_yaw``, wheel rates through ``model.wheel_rates_to_velocity``,
wrenches through ``model.wrench_to_wheel_torques``, stamps as integer ns.

The tracked reference at each odom stamp t is the ``/controller/reference`` stamped t (the
sample the controller tracked; NaN at stamps without one: no fresh plan). Bags recorded
before the controller published it (no such topic) rebuild it exactly as the controller
holds and samples it (``tracking_supervisor``, the class the controller node and the
in-process loop both run).

Details: docs/bags.md, "Code notes".
"""

from __future__ import annotations

import math
import struct
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ppc_ros.bags.reader import bag_summary, newest_messages, read_messages
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.conversions import cdr
from ppc_ros.conversions.reference import reference_from_wire
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.geometry import quaternion_to_yaw
from ppc_ros.metrics import RunSeries
from ppc_ros.model import VehicleParams, wheel_rates_to_velocity, wrench_to_wheel_torques
from ppc_ros.tracking_supervisor import SupervisorSettings

DEFAULT_ROBOT_RADIUS = 0.3

# topic → expected type (SPEC §5 names)
TOPIC_TYPES = {
    '/odom': 'nav_msgs/msg/Odometry',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/wheel_torque': 'geometry_msgs/msg/WrenchStamped',
    '/cmd_vel': 'geometry_msgs/msg/Twist',
    '/disturbance': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    '/reference_trajectory': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/controller/reference': 'nav_msgs/msg/Odometry',
    '/obstacles': 'sensor_msgs/msg/PointCloud2',
    '/goal_pose': 'geometry_msgs/msg/PoseStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
METRIC_TOPICS = (
    '/odom', '/joint_states', '/reference_trajectory', '/controller/reference', '/obstacles',
    '/goal_pose', '/diagnostics',
)
WHEEL_JOINTS = ('right_wheel_joint', 'left_wheel_joint')
_NS = 1_000_000_000
# PointField datatype → numpy dtype
_PF = {1: 'i1', 2: 'u1', 3: 'i2', 4: 'u2', 5: 'i4', 6: 'u4', 7: 'f4', 8: 'f8'}


@dataclass(frozen=True)
class Plan:
    """One received /reference_trajectory as the controller node holds it.

    Attributes:
        t_ns: header stamp (ns) = plan time.
        reference: ``conversions.reference.reference_from_wire`` of the message's fields.

    """

    t_ns: int
    reference: ReferenceTrajectory

    @property
    def t(self) -> float:
        """Plan time (s), ``ns_to_seconds(t_ns)``."""
        return self.reference.t0

    @property
    def times(self) -> NDArray[np.float64]:
        """(n,) absolute stage times (s)."""
        return self.reference.times

    @property
    def states(self) -> NDArray[np.float64]:
        """(n, 3) stage poses x, y (m), θ (rad)."""
        return self.reference.states

    @property
    def velocities(self) -> NDArray[np.float64]:
        """(n, 2) stage velocities v (m/s), ω (rad/s)."""
        return self.reference.velocities

    @property
    def accelerations(self) -> NDArray[np.float64]:
        """(n − 1, 2) accelerations a_v (m/s²), a_ω (rad/s²) on each stage interval."""
        return self.reference.accelerations


@dataclass
class BagData:
    """Every series the plots, exports and metrics use (sim time s, SI units).

    Filled once by :func:`load_bag_data`, then read only: :meth:`reference_at` keeps the
    references it looked up on ``odom_t`` and ``wheel_t``. ``reference_t`` (s),
    ``reference_pose`` (K, 3) and ``reference_velocity`` (K, 2): ``/controller/reference``,
    one per stamp.
    """

    path: Path
    custom: dict[str, str] = field(default_factory=dict)
    odom_t: NDArray = field(default_factory=lambda: np.zeros(0))
    odom_log_ns: NDArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pose: NDArray = field(default_factory=lambda: np.zeros((0, 3)))
    twist: NDArray = field(default_factory=lambda: np.zeros((0, 3)))
    wheel_t: NDArray = field(default_factory=lambda: np.zeros(0))
    wheel_velocity: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    applied_torque: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    torque_cmd_t: NDArray = field(default_factory=lambda: np.zeros(0))
    torque_cmd: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    cmd_vel_t: NDArray = field(default_factory=lambda: np.zeros(0))
    cmd_vel: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    dist_t: NDArray = field(default_factory=lambda: np.zeros(0))
    dist: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    dist_est_t: NDArray = field(default_factory=lambda: np.zeros(0))
    dist_est: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    plans: list[Plan] = field(default_factory=list)
    reference_t: NDArray = field(default_factory=lambda: np.zeros(0))
    reference_pose: NDArray = field(default_factory=lambda: np.zeros((0, 3)))
    reference_velocity: NDArray = field(default_factory=lambda: np.zeros((0, 2)))
    obstacle_t: NDArray = field(default_factory=lambda: np.zeros(0))
    obstacles: NDArray = field(default_factory=lambda: np.zeros((0, 0, 5)))
    obstacle_ids: NDArray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    goal: NDArray | None = None
    solve_t: NDArray = field(default_factory=lambda: np.zeros(0))
    solve_time_s: NDArray = field(default_factory=lambda: np.zeros(0))
    last_command_t: float | None = None
    _reference_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def reference_at(self, t: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """(K, 3) reference pose and (K, 2) reference Ω tracked at times ``t`` (NaN if none).

        The module docstring's rules: the recorded sample of each stamp; without the topic,
        the held plan sampled like the controller, NaN where the controller tracked no plan
        (after ``last_command_t``, the last /wheel_torque stamp, when the bag has one).
        """
        # the figures ask several times for the odom and wheel time bases: sampled once
        key = next((name for name in ('odom_t', 'wheel_t') if t is getattr(self, name)), None)
        if key is None or key not in self._reference_cache:
            t = np.asarray(t, dtype=float)
            if self.reference_t.shape[0]:
                pose, omega = self._recorded_reference(t)
            else:
                pose, omega = sample_reference(self.plans, t)
            if self.last_command_t is not None and not self.reference_t.shape[0]:
                after = t > self.last_command_t
                pose[after] = np.nan
                omega[after] = np.nan
            if key is None:
                return pose, omega
            self._reference_cache[key] = (pose, omega)
        pose, omega = self._reference_cache[key]
        return pose.copy(), omega.copy()

    def _recorded_reference(self, t: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """``/controller/reference`` at the stamps ``t`` (s, matched in integer ns); NaN: none."""
        pose = np.full((t.shape[0], 3), np.nan)
        omega = np.full((t.shape[0], 2), np.nan)
        have = np.rint(self.reference_t * _NS).astype(np.int64)
        want = np.rint(t * _NS).astype(np.int64)
        idx = np.minimum(np.searchsorted(have, want), have.shape[0] - 1)
        hit = have[idx] == want
        pose[hit] = self.reference_pose[idx[hit]]
        omega[hit] = self.reference_velocity[idx[hit]]
        return pose, omega

    def run_series(self, robot_radius: float | None = None) -> RunSeries:
        """The metrics' input built from this recording."""
        ref, _ = self.reference_at(self.odom_t)
        if robot_radius is None:
            robot_radius = float(self.custom.get('ppc_ros.robot_radius', DEFAULT_ROBOT_RADIUS))
        wall = None
        if self.odom_log_ns.shape[0] > 1 and self.custom.get('ppc_ros.log_clock') != 'sim':
            wall = float(self.odom_log_ns[-1] - self.odom_log_ns[0]) / _NS
        return RunSeries(
            t=self.odom_t,
            pose=self.pose,
            twist=self.twist,
            ref_pose=ref,
            robot_radius=robot_radius,
            goal=self.goal,
            obstacle_t=self.obstacle_t,
            obstacles=self.obstacles,
            torque_t=self.wheel_t,
            torque=self.applied_torque,
            solve_t=self.solve_t,
            solve_time_s=self.solve_time_s,
            scenario=self.custom.get('ppc_ros.scenario'),
            wall_time_s=wall,
            bag=str(self.path),
        )


def _ns(stamp) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _yaw(q) -> float:
    return quaternion_to_yaw(q.x, q.y, q.z, q.w)


def parse_pointcloud(msg) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Obstacle PointCloud2 → ((M, 5) x, y, vx, vy, radius; (M,) ids), read by field offsets."""
    fields = {f.name: f for f in msg.fields}
    n = int(msg.width) * int(msg.height)
    if n == 0:
        return np.zeros((0, 5)), np.zeros(0, dtype=np.int64)
    order = '>' if msg.is_bigendian else '<'
    names, formats, offsets = [], [], []
    for name in ('x', 'y', 'vx', 'vy', 'radius', 'id'):
        f = fields.get(name)
        if f is None:
            if name == 'id':
                continue
            raise ValueError(f'PointCloud2 has no field {name!r}')
        names.append(name)
        formats.append(order + _PF[int(f.datatype)])
        offsets.append(int(f.offset))
    dt = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                   'itemsize': int(msg.point_step)})
    rec = np.frombuffer(np.asarray(msg.data, dtype=np.uint8).tobytes(), dtype=dt, count=n)
    arr = np.stack([rec[k].astype(float) for k in ('x', 'y', 'vx', 'vy', 'radius')], axis=1)
    ids = rec['id'].astype(np.int64) if 'id' in names else np.arange(n, dtype=np.int64)
    return arr, ids


def plan_from_cdr(raw) -> Plan:
    """Serialized /reference_trajectory → :class:`Plan`, as the controller node decodes it.

    Raises:
        ValueError: a message the controller rejects (see the module docstring).

    """
    t0, _, _, offsets, tf, tw, ac = cdr.trajectory(raw)
    n = offsets.shape[0]
    if n < 2:
        raise ValueError(f'reference_trajectory: need at least 2 points, got {n}')
    q = tf[:, 3:7]
    # what ReferenceTrajectory does not check itself (finite values, increasing times)
    if not (np.isfinite(ac[-1, [0, 5]]).all() and offsets[0] >= 0
            and np.abs(np.einsum('ij,ij->i', q, q) - 1.0).max() <= 1e-6):
        raise ValueError('reference_trajectory: non-finite last acceleration, negative '
                         'time_from_start or non-unit rotation quaternion')
    states = np.empty((n, 3))
    states[:, :2] = tf[:, :2]
    states[:, 2] = [quaternion_to_yaw(*row) for row in q.tolist()]
    return Plan(t0, reference_from_wire(t0, offsets, states, tw[:, [0, 5]], ac[: n - 1, [0, 5]]))


def sample_reference(
    plans: list[Plan], t: NDArray[np.float64], timeout_s: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Reference pose (K, 3) and Ω (K, 2) at times ``t`` from the plan the controller holds.

    The held plan is the newest-stamped one with stamp ≤ t (``plans`` sorted by stamp; of
    equal stamps the later received); it is sampled with ``ReferenceTrajectory.sample_many``.
    NaN before the first plan and where the held plan's age t − t_plan exceeds
    ``timeout_s`` (default: ``SupervisorSettings().reference_timeout``, where the
    controller switches to a stop).
    """
    if timeout_s is None:
        timeout_s = SupervisorSettings().reference_timeout
    t = np.asarray(t, dtype=float)
    pose = np.full((t.shape[0], 3), np.nan)
    omega = np.full((t.shape[0], 2), np.nan)
    if not plans or t.shape[0] == 0:
        return pose, omega
    stamps = np.array([p.t for p in plans])
    which = np.searchsorted(stamps, t, side='right') - 1
    held = which >= 0
    held[held] = t[held] - stamps[which[held]] <= timeout_s
    idx = np.flatnonzero(held)
    idx = idx[np.argsort(which[idx], kind='stable')]  # grouped by plan
    w = which[idx]
    cuts = np.flatnonzero(w[1:] != w[:-1]) + 1
    for sel in np.split(idx, cuts) if idx.shape[0] else ():
        pose[sel], omega[sel], _ = plans[which[sel[0]]].reference.sample_many(t[sel])
    return pose, omega


def _solve_time(values: dict[str, str]) -> float | None:
    if values.get('solver_status') == 'not run':  # braking/holding: no solve happened
        return None
    for key, scale in (('solve_time_ms', 1e-3), ('solve_time_s', 1.0)):
        if key in values:
            try:
                return float(values[key]) * scale
            except ValueError:
                return None
    return None


def _stack(rows: list, cols: int) -> NDArray[np.float64]:
    return np.asarray(rows, dtype=float).reshape(-1, cols)


def load_bag_data(
    path: str | Path, topics: Iterable[str] | None = None, params: VehicleParams | None = None
) -> BagData:
    """One pass over the bag collecting the series of ``topics`` (default: all known ones).

    Raises:
        BagError: not a bag, corrupt, or empty.

    """
    params = params or VehicleParams()
    summary = bag_summary(path)
    wanted = set(TOPIC_TYPES if topics is None else topics)
    present = {}
    for name, meta in summary.topics.items():
        if name in wanted and name in TOPIC_TYPES:
            if meta.msgtype != TOPIC_TYPES[name]:
                warnings.warn(
                    f'{summary.path}: topic {name} has type {meta.msgtype}, expected '
                    f'{TOPIC_TYPES[name]}; ignored for analysis',
                    stacklevel=2,
                )
                continue
            present[name] = meta.msgtype
    data = BagData(path=summary.path, custom=dict(summary.custom_data))
    odom_log = []
    cv_log, cv = [], []
    ob_t, ob, ob_id = [], [], []
    s_t, s_v = [], []
    bad: dict[str, int] = {}
    deserialize = jazzy_typestore().deserialize_cdr
    batched: dict[str, list] = {t: [] for t in ('/odom', '/joint_states', '/wheel_torque',
                                                '/disturbance', '/disturbance_estimate',
                                                '/controller/reference')}
    for topic, raw, log_ns in read_messages(summary.path, topics=list(present), raw=True):
        try:
            if topic in batched:
                batched[topic].append(raw)
                if topic == '/odom':
                    odom_log.append(log_ns)
            elif topic == '/cmd_vel':
                cv_log.append(log_ns)
                w = cdr.twist(raw)
                cv.append((w[0], w[5]))
            elif topic == '/reference_trajectory':
                data.plans.append(plan_from_cdr(raw))
            elif topic == '/diagnostics':
                t, _, statuses = cdr.diagnostics(raw)
                for _, name, values in statuses:
                    if 'planner' in name:
                        val = _solve_time(values)
                        if val is not None:
                            s_t.append(t)
                            s_v.append(val)
            else:
                msg = deserialize(raw, present[topic])
                if topic == '/obstacles':
                    arr, ids = parse_pointcloud(msg)
                    ob_t.append(_ns(msg.header.stamp))
                    ob.append(arr)
                    ob_id.append(ids)
                elif topic == '/goal_pose':
                    p = msg.pose
                    data.goal = np.array([p.position.x, p.position.y, _yaw(p.orientation)])
        except (ValueError, IndexError, AttributeError, KeyError, struct.error) as exc:
            bad[topic] = bad.get(topic, 0) + 1
            if bad[topic] == 1:
                warnings.warn(f'{summary.path}: malformed {topic} message skipped: {exc}',
                              stacklevel=2)
    sec = 1.0 / _NS
    _batched_series(data, batched, np.asarray(odom_log, dtype=np.int64), params)
    paired = _cmd_vel_stamps(data, len(cv))
    if paired is not None:
        data.cmd_vel_t = paired
        data.cmd_vel = _stack(cv, 2)
    elif cv_log and data.odom_log_ns.shape[0]:
        idx = np.searchsorted(data.odom_log_ns, np.asarray(cv_log), side='right') - 1
        keep = idx >= 0
        data.cmd_vel_t = data.odom_t[idx[keep]]
        data.cmd_vel = _stack(cv, 2)[keep]
    data.plans.sort(key=lambda p: p.t)
    if ob:
        m = max(a.shape[0] for a in ob)
        data.obstacles = np.full((len(ob), m, 5), np.nan)
        data.obstacle_ids = np.full((len(ob), m), -1, dtype=np.int64)
        for j, (a, ids) in enumerate(zip(ob, ob_id, strict=True)):
            data.obstacles[j, : a.shape[0]] = a
            data.obstacle_ids[j, : a.shape[0]] = ids
        data.obstacle_t = np.asarray(ob_t, dtype=np.int64) * sec
    data.solve_t = np.asarray(s_t, dtype=np.int64) * sec
    data.solve_time_s = np.asarray(s_v, dtype=float)
    if data.torque_cmd_t.shape[0]:
        data.last_command_t = float(data.torque_cmd_t.max())
    else:
        meta = summary.topics.get('/wheel_torque')
        if '/wheel_torque' not in present and meta and meta.msgtype == TOPIC_TYPES['/wheel_torque']:
            data.last_command_t = _last_stamp(summary, '/wheel_torque')
    return data


def _last_stamp(summary, topic: str) -> float | None:
    """Newest header stamp (s) of ``topic`` among its messages of the bag's last second."""
    stamps = [cdr.header_stamp_ns(raw) for raw, _ in newest_messages(summary, topic)]
    return max(stamps) * (1.0 / _NS) if stamps else None  # as every stamp here: ns · 1e-9


def publish_dividers(custom: dict[str, str]) -> dict[str, int]:
    """``ppc_ros.publish_dividers`` metadata (``'/topic:n,...'``) → topic → n (≥ 1)."""
    out = {}
    for item in custom.get('ppc_ros.publish_dividers', '').split(','):
        topic, _, n = item.partition(':')
        if topic and n.strip().isdigit() and int(n) >= 1:
            out[topic.strip()] = int(n)
    return out


def _cmd_vel_stamps(data: BagData, count: int) -> NDArray | None:
    """Stamps (s) of the ``count`` /cmd_vel messages from the /wheel_torque they follow.

    Without /wheel_torque (a velocity base: /cmd_vel is the command, one per /odom state),
    the j-th /cmd_vel gets the j-th /odom stamp when there is one state more or as many as
    commands (the plant stops before the controller answers its last state). None when
    they cannot be paired one to one (see the module docstring).
    """
    if count == 0:
        return None
    if data.torque_cmd_t.shape[0] == 0:
        n_odom = data.odom_t.shape[0]
        if publish_dividers(data.custom).get('/cmd_vel', 1) == 1 and count in (n_odom,
                                                                              n_odom - 1):
            return data.odom_t[:count].copy()
        return None
    if data.torque_cmd_t.shape[0] < 2:
        return None
    n = publish_dividers(data.custom).get('/cmd_vel', 1)
    t_ns = np.rint(data.torque_cmd_t * _NS).astype(np.int64)
    ts = int(np.median(np.diff(np.sort(t_ns))))
    if ts <= 0:
        return None
    eligible = t_ns[(t_ns // ts) % n == 0]
    if eligible.shape[0] != count:
        return None
    return eligible * (1.0 / _NS)


def _last_per_stamp(t_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """Indices sorting ``t_ns`` with one entry per stamp: the last received of equal stamps."""
    order = np.argsort(t_ns, kind='stable')
    ts = t_ns[order]
    return order[np.append(ts[1:] != ts[:-1], True)]


def _batched_series(data: BagData, raws: dict[str, list], odom_log: np.ndarray,
                    params: VehicleParams) -> None:
    """Fill the high-rate series from serialized messages with :func:`cdr.batch`."""
    sec = 1.0 / _NS
    if raws['/odom']:
        t, (p, tw), _ = cdr.batch(raws['/odom'], cdr.odometry)
        order = _last_per_stamp(t)
        yaw = [quaternion_to_yaw(*q) for q in p[:, 3:7].tolist()]
        data.odom_t = t[order] * sec
        data.odom_log_ns = odom_log[order]
        data.pose = np.column_stack([p[:, 0], p[:, 1], yaw])[order]
        data.twist = tw[:, [0, 1, 5]][order]
    if raws['/joint_states']:
        t, (_, vel, eff), groups = cdr.batch(raws['/joint_states'], cdr.joint_state)
        n = t.shape[0]
        right, left = np.zeros(n, dtype=np.int64), np.ones(n, dtype=np.int64)
        ok = np.ones(n, dtype=bool)
        for idx, (_, _, names, *_rest) in groups:
            if WHEEL_JOINTS[0] in names and WHEEL_JOINTS[1] in names:
                right[idx], left[idx] = names.index(WHEEL_JOINTS[0]), names.index(WHEEL_JOINTS[1])
            else:
                ok[idx] = False
        if not ok.all():
            warnings.warn(f'{data.path}: {int((~ok).sum())} /joint_states messages without '
                          f'{" and ".join(WHEEL_JOINTS)} skipped', stacklevel=3)
        rows = np.flatnonzero(ok)
        rows = rows[_last_per_stamp(t[rows])]
        data.wheel_t = t[rows] * sec
        v, w = wheel_rates_to_velocity(params, vel[rows, right[rows]], vel[rows, left[rows]])
        data.wheel_velocity = np.column_stack([v, w])
        if eff.shape[1]:
            data.applied_torque = np.column_stack([eff[rows, right[rows]],
                                                   eff[rows, left[rows]]])
        else:
            data.applied_torque = np.full((rows.shape[0], 2), np.nan)
    if raws['/wheel_torque']:
        t, (w,), _ = cdr.batch(raws['/wheel_torque'], cdr.wrench_stamped)
        data.torque_cmd_t = t * sec
        data.torque_cmd = np.column_stack(wrench_to_wheel_torques(params, w[:, 0], w[:, 5]))
    if raws['/controller/reference']:
        t, (p, tw), _ = cdr.batch(raws['/controller/reference'], cdr.odometry)
        order = _last_per_stamp(t)
        data.reference_t = t[order] * sec
        yaw = [quaternion_to_yaw(*q) for q in p[order, 3:7].tolist()]
        data.reference_pose = np.column_stack([p[order, 0], p[order, 1], yaw])
        data.reference_velocity = tw[order][:, [0, 5]]
    for topic, attr in (('/disturbance', 'dist'), ('/disturbance_estimate', 'dist_est')):
        if raws[topic]:
            t, (w,), _ = cdr.batch(raws[topic], cdr.wrench_stamped)
            setattr(data, attr + '_t', t * sec)
            setattr(data, attr, w[:, [0, 5]].copy())


def summary_from_bag(path: str | Path, **kwargs: Any) -> dict[str, Any]:
    """SPEC §6 summary of a recorded run (``metrics.compute_summary`` on the bag's series).

    Keyword arguments go to ``compute_summary``; tolerances default to the bag's
    ``custom_data`` (``ppc_ros.goal_position_tolerance``/``..._heading_tolerance``).
    """
    from ppc_ros.metrics import compute_summary

    robot_radius = kwargs.pop('robot_radius', None)
    topics = METRIC_TOPICS
    recorded = bag_summary(path).topics.get('/controller/reference')
    if (recorded is not None and recorded.count
            and recorded.msgtype == TOPIC_TYPES['/controller/reference']):
        # the tracked reference is in the bag: the plans it would be rebuilt from are not needed
        topics = tuple(t for t in METRIC_TOPICS if t != '/reference_trajectory')
    data = load_bag_data(path, topics=topics)
    for key, custom in (
        ('position_tolerance', 'ppc_ros.goal_position_tolerance'),
        ('heading_tolerance', 'ppc_ros.goal_heading_tolerance'),
    ):
        if kwargs.get(key) is None:
            kwargs.pop(key, None)
            if custom in data.custom:
                kwargs[key] = float(data.custom[custom])
    if not math.isfinite(float(robot_radius or 0.0)):
        robot_radius = None
    return compute_summary(data.run_series(robot_radius), **kwargs)
