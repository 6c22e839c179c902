"""Struct CDR codecs of the per-step topics against rclpy's (de)serialisation.

Independent truth: ``rclpy.serialization`` (the C type support rmw_fastrtps publishes
with). Bytes are compared through it (padding bytes of rclpy's output are not zeroed, so
raw byte equality holds only outside the padding), values bit for bit. Big-endian buffers
come from a slow field-by-field writer in this file that rclpy reads back in both byte
orders; the decoders of ``ppc_ros.conversions.cdr`` must then agree with rclpy on both.
"""

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ppc_ros.conversions import cdr
from ppc_ros.conversions.state import (
    joint_state_cdr,
    joint_state_cdr_to_arrays,
    joint_state_msg,
    joint_state_to_arrays,
    odometry_cdr,
    odometry_cdr_to_arrays,
    odometry_msg,
    odometry_to_arrays,
    plant_state_cdr,
    plant_state_cdr_to_arrays,
    plant_state_msg,
    plant_state_to_arrays,
)
from ppc_ros.conversions.time import clock_cdr, clock_msg
from ppc_ros.conversions.trajectory import cmd_vel_msg
from ppc_ros.conversions.wrench import (
    body_wrench_cdr,
    body_wrench_from_cdr,
    body_wrench_msg,
    twist_cdr,
    wheel_torque_cdr,
    wheel_torque_msg,
    wheel_torques_from_cdr,
    wheel_torques_from_msg,
)
from ppc_ros.errors import InputError
from ppc_ros.model import VehicleParams

RNG = np.random.default_rng(7)
STAMPS = [0, 10_000_000, 1_234_567_891, 3_999_999_999_999]


def _same_bits(a, b) -> bool:
    return np.array_equal(np.asarray(a).view(np.uint64), np.asarray(b).view(np.uint64))


@pytest.mark.parametrize('t_ns', STAMPS)
@pytest.mark.parametrize('frames', [('odom', 'base_link'), ('map', 'b'), ('', 'robot_1/base')])
def test_odometry_codec_matches_rclpy(t_ns, frames):
    for _ in range(20):
        pose = RNG.normal(size=3) * [10.0, 10.0, 4.0]
        twist = RNG.normal(size=3)
        data = odometry_cdr(t_ns, pose, twist, *frames)
        msg = odometry_msg(t_ns, pose, twist, *frames)
        assert deserialize_message(data, Odometry) == msg
        assert len(data) == len(serialize_message(msg))
        mine = odometry_cdr_to_arrays(serialize_message(msg), *frames)
        ref = odometry_to_arrays(msg, *frames)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])


@pytest.mark.parametrize('t_ns', STAMPS)
def test_joint_state_codec_matches_rclpy(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.101, b=0.26)
    for _ in range(20):
        wv, tq = RNG.normal(size=2), RNG.normal(size=2) * 5
        data = joint_state_cdr(t_ns, wv, tq, params)
        msg = joint_state_msg(t_ns, wv, tq, params)
        assert deserialize_message(data, JointState) == msg
        mine = joint_state_cdr_to_arrays(serialize_message(msg), nominal)
        ref = joint_state_to_arrays(msg, nominal)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])


def test_joint_state_reader_finds_joints_by_name_and_checks_lengths():
    params = VehicleParams()
    msg = JointState(name=['arm', 'left_wheel_joint', 'right_wheel_joint'],
                     position=[0.1, 0.2, 0.3], velocity=[9.0, 2.0, 4.0], effort=[])
    msg.header.stamp.sec = 3
    t_ns, omega, effort = joint_state_cdr_to_arrays(serialize_message(msg), params)
    assert t_ns == 3_000_000_000 and effort is None
    ref = joint_state_to_arrays(msg, params)[1]
    assert _same_bits(omega, ref)
    for bad in (JointState(name=['right_wheel_joint'], velocity=[1.0]),
                JointState(name=['right_wheel_joint', 'left_wheel_joint'], velocity=[1.0]),
                JointState(name=['right_wheel_joint', 'left_wheel_joint'],
                           velocity=[1.0, math.nan])):
        with pytest.raises(InputError, match='joint_states'):
            joint_state_cdr_to_arrays(serialize_message(bad), params)


def test_odometry_reader_rejects_like_the_message_reader():
    good = serialize_message(odometry_msg(5, np.zeros(3), np.zeros(3)))
    with pytest.raises(InputError, match='frame_id'):
        odometry_cdr_to_arrays(good, 'map')
    with pytest.raises(InputError, match='child_frame_id'):
        odometry_cdr_to_arrays(good, 'odom', 'other')
    msg = odometry_msg(5, np.zeros(3), np.zeros(3))
    msg.pose.pose.position.x = math.inf
    with pytest.raises(InputError, match='finite'):
        odometry_cdr_to_arrays(serialize_message(msg))
    msg = odometry_msg(5, np.zeros(3), np.zeros(3))
    msg.pose.pose.orientation.w = 0.0
    with pytest.raises(InputError, match='zero quaternion'):
        odometry_cdr_to_arrays(serialize_message(msg))
    for cut in (3, 10, 30, len(good) - 8):
        with pytest.raises(InputError):
            odometry_cdr_to_arrays(good[:cut])


@pytest.mark.parametrize('t_ns', STAMPS)
def test_wrench_codecs_match_rclpy(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.099)
    for _ in range(20):
        tau, w = RNG.normal(size=2) * 5, RNG.normal(size=2)
        data = wheel_torque_cdr(t_ns, tau, nominal)
        msg = wheel_torque_msg(t_ns, tau, nominal)
        assert deserialize_message(data, WrenchStamped) == msg
        mine = wheel_torques_from_cdr(serialize_message(msg), params)
        ref = wheel_torques_from_msg(msg, params)
        assert mine[0] == ref[0] == t_ns and _same_bits(mine[1], ref[1])
        assert deserialize_message(body_wrench_cdr(t_ns, w, 'b'), WrenchStamped) == \
            body_wrench_msg(t_ns, w, 'b')
        assert _same_bits(body_wrench_from_cdr(body_wrench_cdr(t_ns, w))[1], w)
    bad = wheel_torque_msg(t_ns, np.ones(2), params)
    bad.wrench.force.y = math.nan
    with pytest.raises(InputError, match='finite'):
        wheel_torques_from_cdr(serialize_message(bad), params)
    with pytest.raises(InputError, match='frame_id'):
        wheel_torques_from_cdr(serialize_message(bad), params, 'odom')


def test_clock_and_twist_codecs_match_rclpy():
    for t_ns in STAMPS:
        assert clock_cdr(t_ns) == serialize_message(clock_msg(t_ns))
        assert deserialize_message(clock_cdr(t_ns), Clock) == clock_msg(t_ns)
    v, w = RNG.normal(size=2)
    assert twist_cdr(v, w) == serialize_message(cmd_vel_msg(v, w))
    assert deserialize_message(twist_cdr(v, w), Twist) == cmd_vel_msg(v, w)


def _nan_equal(a, b) -> bool:
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                          equal_nan=True)


@pytest.mark.parametrize('t_ns', STAMPS)
def test_plant_state_codec_matches_rclpy_and_carries_odom_and_joint_states(t_ns):
    params = VehicleParams()
    nominal = VehicleParams(r=0.101, b=0.26)
    for _ in range(20):
        pose, twist = RNG.normal(size=3) * 5, RNG.normal(size=3)
        wv, tq = RNG.normal(size=2), RNG.normal(size=2) * 5
        data = plant_state_cdr(t_ns, pose, twist, wv, tq, params)
        msg = plant_state_msg(t_ns, pose, twist, wv, tq, params)
        got = deserialize_message(data, JointState)
        assert got.header == msg.header and list(got.name) == list(msg.name)
        for field in ('position', 'velocity', 'effort'):
            assert _nan_equal(getattr(got, field), getattr(msg, field)), field
        mine = plant_state_cdr_to_arrays(serialize_message(msg), nominal)
        ref = plant_state_to_arrays(msg, nominal)
        assert mine[0] == ref[0] == t_ns
        assert _same_bits(mine[1], ref[1]) and _same_bits(mine[2], ref[2])
        # the heading as is (no quaternion); Ω exactly as /joint_states delivers it
        assert _same_bits(mine[1], pose)
        js = joint_state_cdr_to_arrays(joint_state_cdr(t_ns, wv, tq, params), nominal)
        assert _same_bits(mine[2], js[1])
        # the /odom twist and /joint_states efforts are in it too
        assert _same_bits(np.asarray(got.velocity)[:3], twist)
        assert _same_bits(np.asarray(got.effort)[3:], tq)


def test_plant_state_reader_rejects_missing_joints_and_nan():
    params = VehicleParams()
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.name = ['base_x', 'base_y', 'yaw', 'right_wheel_joint', 'left_wheel_joint']
    with pytest.raises(InputError, match="'base_yaw' missing"):
        plant_state_cdr_to_arrays(serialize_message(msg), params)
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.position[1] = math.nan
    with pytest.raises(InputError, match='finite'):
        plant_state_cdr_to_arrays(serialize_message(msg), params)
    msg = plant_state_msg(0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2), params)
    msg.velocity = [0.0, 0.0]
    with pytest.raises(InputError, match='one per name'):
        plant_state_cdr_to_arrays(serialize_message(msg), params)


# --- both byte orders: a slow, obvious CDR writer checked by rclpy, then the one reader ----

_PRIMITIVES = {'boolean': '?', 'octet': 'B', 'uint8': 'B', 'int8': 'b', 'int16': 'h',
               'uint16': 'H', 'int32': 'i', 'uint32': 'I', 'int64': 'q', 'uint64': 'Q',
               'float': 'f', 'double': 'd'}


def _write_cdr(msg, little: bool) -> bytes:
    """Serialise an rclpy message field by field from its type description.

    Every primitive is aligned to its size counted from the end of the 4-byte header, a
    string is uint32 length (with the NUL) + bytes + NUL, a sequence uint32 count + items.
    """
    e = '<' if little else '>'
    out = bytearray(b'\x00\x01\x00\x00' if little else b'\x00\x00\x00\x00')

    def prim(code, v):
        size = struct.calcsize(code)
        while (len(out) - 4) % size:
            out.append(0)
        out.extend(struct.pack(e + code, v))

    def value(typ, v):
        if typ.startswith('sequence<'):
            prim('I', len(v))
            for x in v:
                value(typ[len('sequence<'):-1], x)
        elif typ.endswith(']'):
            for x in v:
                value(typ[:typ.index('[')], x)
        elif typ == 'string':
            raw = v.encode('utf-8') + b'\x00'
            prim('I', len(raw))
            out.extend(raw)
        elif typ in _PRIMITIVES:
            prim(_PRIMITIVES[typ], v[0] if isinstance(v, bytes) else v)
        else:
            message(v)

    def message(m):
        for name, typ in m.get_fields_and_field_types().items():
            value(typ, getattr(m, name))

    message(msg)
    return bytes(out)


def _samples(t_ns):
    """One message of each type the CDR decoders read, with non-trivial values."""
    from types import SimpleNamespace

    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from ppc_ros.conversions.diagnostics import diagnostic_array
    from ppc_ros.conversions.trajectory import plan_to_trajectory_msg

    params = VehicleParams()
    pose, twist = RNG.normal(size=3) * 5, RNG.normal(size=3)
    wv, tq = RNG.normal(size=2), RNG.normal(size=2) * 5
    n = 7
    plan = SimpleNamespace(times=1.5 + 0.1 * np.arange(n), states=RNG.normal(size=(n, 3)),
                           velocities=RNG.normal(size=(n, 2)),
                           accelerations=RNG.normal(size=(n - 1, 2)))
    diag = diagnostic_array(t_ns, 'planner', 1, 'slow', {'solve_time_ms': 1.25, 'k': 3})
    diag.header.frame_id = 'odom'
    return [
        (Odometry, odometry_msg(t_ns, pose, twist, 'map', 'robot/base')),
        (JointState, joint_state_msg(t_ns, wv, tq, params)),
        (JointState, plant_state_msg(t_ns, pose, twist, wv, tq, params)),
        (WrenchStamped, wheel_torque_msg(t_ns, tq, params)),
        (Twist, cmd_vel_msg(*twist[:2])),
        (MultiDOFJointTrajectory, plan_to_trajectory_msg(t_ns, plan, 'od')),
        (DiagnosticArray, diag),
        (Clock, clock_msg(t_ns)),
    ]


def _decoded_fields(msg):
    """What the matching decoder of ``ppc_ros.conversions.cdr`` returns, from the message."""
    def vec(*vs):
        return tuple(c for v in vs for c in (v.x, v.y, v.z))

    def stamp(s):
        return s.sec * 10**9 + s.nanosec

    if isinstance(msg, Clock):
        return cdr.header_stamp_ns, stamp(msg.clock)
    if isinstance(msg, Twist):
        return cdr.twist, vec(msg.linear, msg.angular)
    head = (stamp(msg.header.stamp), msg.header.frame_id)
    if isinstance(msg, Odometry):
        p, tw = msg.pose.pose, msg.twist.twist
        q = p.orientation
        return cdr.odometry, (*head, msg.child_frame_id, (*vec(p.position), q.x, q.y, q.z, q.w),
                              vec(tw.linear, tw.angular))
    if isinstance(msg, JointState):
        return cdr.joint_state, (*head, list(msg.name), tuple(msg.position),
                                 tuple(msg.velocity), tuple(msg.effort))
    if isinstance(msg, WrenchStamped):
        return cdr.wrench_stamped, (*head, vec(msg.wrench.force, msg.wrench.torque))
    if hasattr(msg, 'points'):
        def rows(get):
            return [get(p) for p in msg.points]
        return cdr.trajectory, (
            *head, list(msg.joint_names),
            rows(lambda p: stamp(p.time_from_start)),
            rows(lambda p: (*vec(p.transforms[0].translation), p.transforms[0].rotation.x,
                            p.transforms[0].rotation.y, p.transforms[0].rotation.z,
                            p.transforms[0].rotation.w)),
            rows(lambda p: vec(p.velocities[0].linear, p.velocities[0].angular)),
            rows(lambda p: vec(p.accelerations[0].linear, p.accelerations[0].angular)))
    return cdr.diagnostics, (*head, [(s.level[0], s.name, {kv.key: kv.value for kv in s.values})
                                     for s in msg.status])


def _canonical(value):
    """Arrays → lists and floats → their bits, so NaN compares equal to NaN."""
    if hasattr(value, 'tolist'):  # NumPy arrays and scalars, array.array
        return _canonical(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, float):
        return struct.pack('<d', value)
    return value


@pytest.mark.parametrize('t_ns', STAMPS)
def test_reference_writer_is_read_back_by_rclpy_in_both_byte_orders(t_ns):
    for msg_type, msg in _samples(t_ns):
        little, big = _write_cdr(msg, True), _write_cdr(msg, False)
        assert len(little) == len(big) == len(serialize_message(msg)), msg_type
        for data in (little, big):
            got = deserialize_message(data, msg_type)
            if isinstance(msg, JointState):  # NaN != NaN in message equality
                assert _canonical([got.header.stamp.sec, got.header.stamp.nanosec,
                                   got.header.frame_id, list(got.name), got.position,
                                   got.velocity, got.effort]) == \
                    _canonical([msg.header.stamp.sec, msg.header.stamp.nanosec,
                                msg.header.frame_id, list(msg.name), msg.position,
                                msg.velocity, msg.effort])
            else:
                assert got == msg, msg_type


@pytest.mark.parametrize('t_ns', STAMPS)
def test_decoders_agree_with_rclpy_in_both_byte_orders(t_ns):
    for msg_type, msg in _samples(t_ns):
        decode, want = _decoded_fields(msg)
        for data in (serialize_message(msg), _write_cdr(msg, False)):
            assert _canonical(decode(data)) == _canonical(want), (msg_type, data[:2])
            # the truth is what rclpy reads from the same bytes
            assert _canonical(_decoded_fields(deserialize_message(data, msg_type))[1]) == \
                _canonical(want)


@pytest.mark.parametrize('t_ns', STAMPS)
def test_array_readers_take_big_endian_messages(t_ns):
    from ppc_ros.conversions.trajectory import trajectory_cdr_to_arrays, trajectory_msg_to_arrays

    params = VehicleParams()
    for _, msg in _samples(t_ns):
        big = _write_cdr(msg, False)
        if isinstance(msg, Odometry):
            pairs = [(odometry_cdr_to_arrays(big, 'map', 'robot/base'),
                      odometry_to_arrays(msg, 'map', 'robot/base'))]
        elif isinstance(msg, JointState) and msg.header.frame_id == 'odom':
            pairs = [(plant_state_cdr_to_arrays(big, params), plant_state_to_arrays(msg, params))]
        elif isinstance(msg, JointState):
            pairs = [(joint_state_cdr_to_arrays(big, params), joint_state_to_arrays(msg, params))]
        elif isinstance(msg, WrenchStamped):
            pairs = [(wheel_torques_from_cdr(big, params), wheel_torques_from_msg(msg, params))]
        elif hasattr(msg, 'points'):
            a, b = trajectory_cdr_to_arrays(big), trajectory_msg_to_arrays(msg)
            pairs = [((a.t_ns, a.frame_id, a.offsets_ns, a.states, a.velocities,
                       a.accelerations),
                      (b.t_ns, b.frame_id, b.offsets_ns, b.states, b.velocities,
                       b.accelerations))]
        else:
            continue
        for mine, ref in pairs:
            assert _canonical(mine) == _canonical(ref), type(msg)


def test_big_endian_messages_are_rejected_like_little_endian_ones():
    params = VehicleParams()
    msg = wheel_torque_msg(5, np.ones(2), params)
    msg.wrench.force.y = math.nan
    with pytest.raises(InputError, match='finite'):
        wheel_torques_from_cdr(_write_cdr(msg, False), params)
    odom = _write_cdr(odometry_msg(5, np.zeros(3), np.zeros(3)), False)
    with pytest.raises(InputError, match='child_frame_id'):
        odometry_cdr_to_arrays(odom, 'odom', 'other')
    for cut in (3, 10, 30, len(odom) - 8):
        with pytest.raises(InputError):
            odometry_cdr_to_arrays(odom[:cut])
