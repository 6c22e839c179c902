"""The fast CDR field readers agree with rosbags' full deserialization on every fixture message."""

from __future__ import annotations

from pathlib import Path

import pytest

from ppc_ros.bags import cdr
from ppc_ros.bags.reader import read_messages
from ppc_ros.bags.writer import jazzy_typestore

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'


def _pairs(topic):
    store = jazzy_typestore()
    msgtype = _type(topic)
    for _, raw, _ in read_messages(FIXTURE, topics=[topic], raw=True):
        yield raw, store.deserialize_cdr(raw, msgtype)


def _type(topic):
    from ppc_ros.bags.reader import bag_summary

    return bag_summary(FIXTURE).topics[topic].msgtype


def _ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


def test_odometry():
    for raw, msg in _pairs('/odom'):
        t, pose, twist = cdr.odometry(raw)
        p, tw = msg.pose.pose, msg.twist.twist
        assert t == _ns(msg.header.stamp)
        assert pose == (p.position.x, p.position.y, p.position.z, p.orientation.x,
                        p.orientation.y, p.orientation.z, p.orientation.w)
        assert twist == (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y,
                         tw.angular.z)


def test_joint_state_wrench_twist():
    for raw, msg in _pairs('/joint_states'):
        t, names, pos, vel, eff = cdr.joint_state(raw)
        assert (t, names) == (_ns(msg.header.stamp), list(msg.name))
        assert (list(pos), list(vel), list(eff)) == (
            msg.position.tolist(), msg.velocity.tolist(), msg.effort.tolist())
    for raw, msg in _pairs('/wheel_torque'):
        assert cdr.wrench_stamped(raw) == (_ns(msg.header.stamp), msg.wrench.force.x,
                                           msg.wrench.torque.z)
    for raw, msg in _pairs('/cmd_vel'):
        assert cdr.twist(raw) == (msg.linear.x, msg.angular.z)


def test_trajectory_and_diagnostics():
    store = jazzy_typestore()
    for raw, msg in _pairs('/reference_trajectory'):
        # little endian (one frombuffer), and big endian (point by point)
        big = store.serialize_cdr(msg, 'trajectory_msgs/msg/MultiDOFJointTrajectory',
                                  little_endian=False)
        for buf in (raw, big):
            t, offsets, tf, tw, ac = cdr.trajectory(buf)
            assert t == _ns(msg.header.stamp) and offsets.shape == (len(msg.points),)
            for k, pt in enumerate(msg.points):
                tr, q = pt.transforms[0].translation, pt.transforms[0].rotation
                v, a = pt.velocities[0], pt.accelerations[0]
                assert offsets[k] == _ns(pt.time_from_start)
                assert tuple(tf[k]) == (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w)
                assert tuple(tw[k]) == (v.linear.x, v.linear.y, v.linear.z, v.angular.x,
                                        v.angular.y, v.angular.z)
                assert tuple(ac[k]) == (a.linear.x, a.linear.y, a.linear.z, a.angular.x,
                                        a.angular.y, a.angular.z)
    # a point without its acceleration is a message the controller rejects
    msg.points[1].accelerations = []
    for le in (True, False):
        bad = store.serialize_cdr(msg, 'trajectory_msgs/msg/MultiDOFJointTrajectory',
                                  little_endian=le)
        with pytest.raises(ValueError, match='exactly one'):
            cdr.trajectory(bad)
    for raw, msg in _pairs('/diagnostics'):
        t, statuses = cdr.diagnostics(raw)
        assert t == _ns(msg.header.stamp)
        assert statuses == [(s.level, s.name, {kv.key: kv.value for kv in s.values})
                            for s in msg.status]


def test_big_endian_and_short_buffers():
    store = jazzy_typestore()
    raw, msg = next(_pairs('/odom'))
    big = store.serialize_cdr(msg, 'nav_msgs/msg/Odometry', little_endian=False)
    assert cdr.odometry(big) == cdr.odometry(raw)
    with pytest.raises(ValueError, match='shorter than its header'):
        cdr.odometry(b'\x00')


def test_batch_equals_per_message_parsing_across_layouts():
    store = jazzy_typestore()
    msgs = [msg for _, msg in _pairs('/odom')][:50]
    raws = []
    for k, msg in enumerate(msgs):
        # three layouts: equal length but other child frame bytes, and a longer frame id
        msg.child_frame_id = ('base_link', 'base_linq', 'base_link_2')[k % 3]
        raws.append(bytes(store.serialize_cdr(msg, 'nav_msgs/msg/Odometry')))
    t, (pose, twist), groups = cdr.batch(raws, cdr.odometry)
    for k, raw in enumerate(raws):
        t1, p1, tw1 = cdr.odometry(raw)
        assert t[k] == t1 and tuple(pose[k]) == p1 and tuple(twist[k]) == tw1
    assert sum(idx.shape[0] for idx, _ in groups) == len(raws)
    js = [raw for raw, _ in _pairs('/joint_states')]
    t, (_, vel, eff), groups = cdr.batch(js, cdr.joint_state)
    assert len(groups) == 1 and groups[0][1][1] == ['right_wheel_joint', 'left_wheel_joint']
    for k, raw in enumerate(js):
        _, _, _, v1, e1 = cdr.joint_state(raw)
        assert tuple(vel[k]) == v1 and tuple(eff[k]) == e1
