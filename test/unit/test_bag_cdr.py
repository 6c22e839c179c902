"""The CDR decoders agree with rosbags' full deserialization on every fixture message.

Truth: rosbags (an independent pure-Python CDR implementation), which also serializes each
message big endian, so both byte orders of every decoder are checked on the same values.
"""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.bags.reader import read_messages
from ppc_ros.conversions import cdr
from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import InputError

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'
ROOT = Path(__file__).resolve().parents[2]


def _pairs(topic, limit=None):
    """(little-endian raw, big-endian raw, rosbags message) of the fixture's ``topic``."""
    store = jazzy_typestore()
    msgtype = _type(topic)
    for k, (_, raw, _) in enumerate(read_messages(FIXTURE, topics=[topic], raw=True)):
        if limit is not None and k >= limit:
            return
        msg = store.deserialize_cdr(raw, msgtype)
        big = bytes(store.serialize_cdr(msg, msgtype, little_endian=False))
        assert big[:2] == b'\x00\x00' and raw[:2] == b'\x00\x01'
        yield raw, big, msg


def _type(topic):
    from ppc_ros.bags.reader import bag_summary

    return bag_summary(FIXTURE).topics[topic].msgtype


def _ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


def _vec(*vs):
    return tuple(c for v in vs for c in (v.x, v.y, v.z))


def test_odometry_both_byte_orders():
    n = 0
    for raw, big, msg in _pairs('/odom'):
        p, tw = msg.pose.pose, msg.twist.twist
        want = (_ns(msg.header.stamp), msg.header.frame_id, msg.child_frame_id,
                (*_vec(p.position), p.orientation.x, p.orientation.y, p.orientation.z,
                 p.orientation.w), _vec(tw.linear, tw.angular))
        assert cdr.odometry(raw) == want
        assert cdr.odometry(big) == want
        assert cdr.header_stamp_ns(raw) == cdr.header_stamp_ns(big) == want[0]
        n += 1
    assert n > 100


def test_joint_state_wrench_twist_both_byte_orders():
    for raw, big, msg in _pairs('/joint_states'):
        want = (_ns(msg.header.stamp), msg.header.frame_id, list(msg.name),
                tuple(msg.position.tolist()), tuple(msg.velocity.tolist()),
                tuple(msg.effort.tolist()))
        assert cdr.joint_state(raw) == cdr.joint_state(big) == want
    for topic in ('/wheel_torque', '/disturbance', '/disturbance_estimate'):
        for raw, big, msg in _pairs(topic):
            want = (_ns(msg.header.stamp), msg.header.frame_id,
                    _vec(msg.wrench.force, msg.wrench.torque))
            assert cdr.wrench_stamped(raw) == cdr.wrench_stamped(big) == want
    for raw, big, msg in _pairs('/cmd_vel'):
        assert cdr.twist(raw) == cdr.twist(big) == _vec(msg.linear, msg.angular)


def test_trajectory_and_diagnostics_both_byte_orders():
    store = jazzy_typestore()
    for raw, big, msg in _pairs('/reference_trajectory'):
        for buf in (raw, big):
            t, frame, names, offsets, tf, tw, ac = cdr.trajectory(buf)
            assert (t, frame, names) == (_ns(msg.header.stamp), msg.header.frame_id,
                                         list(msg.joint_names))
            assert offsets.shape == (len(msg.points),) and tf.dtype == np.float64
            for k, pt in enumerate(msg.points):
                tr, q = pt.transforms[0].translation, pt.transforms[0].rotation
                v, a = pt.velocities[0], pt.accelerations[0]
                assert offsets[k] == _ns(pt.time_from_start)
                assert tuple(tf[k]) == (*_vec(tr), q.x, q.y, q.z, q.w)
                assert tuple(tw[k]) == _vec(v.linear, v.angular)
                assert tuple(ac[k]) == _vec(a.linear, a.angular)
    # a point without its acceleration is a message the controller rejects, in both orders
    msg.points[1].accelerations = []
    for le in (True, False):
        bad = store.serialize_cdr(msg, 'trajectory_msgs/msg/MultiDOFJointTrajectory',
                                  little_endian=le)
        with pytest.raises(InputError, match='point 1 needs exactly one .* got 1, 1, 0'):
            cdr.trajectory(bad)
    for raw, big, msg in _pairs('/diagnostics'):
        want = (_ns(msg.header.stamp), msg.header.frame_id,
                [(s.level, s.name, {kv.key: kv.value for kv in s.values}) for s in msg.status])
        assert cdr.diagnostics(raw) == cdr.diagnostics(big) == want


def test_short_truncated_and_foreign_buffers_raise_input_error():
    with pytest.raises(InputError, match='shorter than the 4-byte CDR header'):
        cdr.odometry(b'\x00')
    raw, big, _ = next(_pairs('/odom'))
    for enc in (b'\x00\x02', b'\x00\x03', b'\x01\x01', b'\x00\x07'):  # PL_CDR, XCDR2, junk
        with pytest.raises(InputError, match='not plain CDR'):
            cdr.odometry(enc + raw[2:])
    for buf in (raw, big):
        for cut in range(4, len(buf), 7):
            with pytest.raises(InputError, match='odometry'):
                cdr.odometry(buf[:cut])
    with pytest.raises(InputError, match='too short for a header'):
        cdr.header_stamp_ns(raw[:11])
    # a count larger than the data is refused before anything is allocated
    js, js_big, _ = next(_pairs('/joint_states'))
    pos = 4 + 8 + 4 + int.from_bytes(js[12:16], 'little')  # after the frame_id
    pos += -(pos - 4) % 4
    huge = js[:pos] + (2**31).to_bytes(4, 'little') + js[pos + 4:]
    with pytest.raises(InputError, match='exceeds the data'):
        cdr.joint_state(huge)
    huge_big = js_big[:pos] + (2**31).to_bytes(4, 'big') + js_big[pos + 4:]
    with pytest.raises(InputError, match='exceeds the data'):
        cdr.joint_state(huge_big)


def test_alignment_counts_from_the_end_of_the_header():
    # WrenchStamped with frame_id 'ab': stamp (8), length (4), 'ab\0' (3) = 15 bytes, one
    # pad byte, then the float64s at payload offset 16 = buffer byte 20; an alignment counted
    # from the buffer start would read them from byte 24.
    for e, head in (('<', b'\x00\x01\x00\x00'), ('>', b'\x00\x00\x00\x00')):
        body = struct.pack(e + 'iI', 7, 9) + struct.pack(e + 'I', 3) + b'ab\x00' + b'\xee'
        buf = head + body + struct.pack(e + '6d', 1, 2, 3, 4, 5, 6)
        assert cdr.wrench_stamped(buf) == (7 * 10**9 + 9, 'ab', (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))


@pytest.mark.parametrize('little_endian', [True, False])
def test_batch_equals_per_message_parsing_across_layouts(little_endian):
    store = jazzy_typestore()
    raws = []
    for k, (_, _, msg) in enumerate(_pairs('/odom', limit=50)):
        # three layouts: equal length but other child frame bytes, and a longer frame id
        msg.child_frame_id = ('base_link', 'base_linq', 'base_link_2')[k % 3]
        raws.append(bytes(store.serialize_cdr(msg, 'nav_msgs/msg/Odometry',
                                              little_endian=little_endian)))
    t, (pose, twist), groups = cdr.batch(raws, cdr.odometry)
    for k, raw in enumerate(raws):
        t1, _, _, p1, tw1 = cdr.odometry(raw)
        assert t[k] == t1 and tuple(pose[k]) == p1 and tuple(twist[k]) == tw1
    assert sum(idx.shape[0] for idx, _ in groups) == len(raws) and len(groups) > 1
    js = [raw if little_endian else big for raw, big, _ in _pairs('/joint_states')]
    t, (_, vel, eff), groups = cdr.batch(js, cdr.joint_state)
    assert len(groups) == 1 and groups[0][1][2] == ['right_wheel_joint', 'left_wheel_joint']
    for k, raw in enumerate(js):
        t1, _, _, _, v1, e1 = cdr.joint_state(raw)
        assert t[k] == t1 and tuple(vel[k]) == v1 and tuple(eff[k]) == e1


def test_reader_and_bag_series_import_no_ros():
    code = ('import sys, ppc_ros.conversions.cdr, ppc_ros.bags.series; '
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "std_msgs", "nav_msgs", "geometry_msgs", "rosidl_runtime_py")); '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
