"""TrackingSupervisor: which reference is tracked and the watchdogs.

Truth: a second TrackingController fed by hand with what the supervisor should have chosen
(the plan's sample, or ``stop_reference`` at the pose where the plan went stale) must give
identical torques; the stop reference itself is checked against its closed form.
"""

import subprocess
import sys

import numpy as np
import pytest

from ppc_ros.control import TrackingController
from ppc_ros.control.reference import ReferenceTrajectory, stop_reference
from ppc_ros.errors import ConfigError
from ppc_ros.tracking_supervisor import (
    FOLLOWING_STALE,
    NO_REFERENCE,
    REFERENCE_STALE,
    STATE_STALE,
    TRACKING,
    SupervisorSettings,
    TrackingSupervisor,
)

LIMITS = (3.0, np.radians(45.0))


def straight_plan(t0, v=0.3, n=20, dt=0.1):
    times = t0 + dt * np.arange(n + 1)
    states = np.column_stack([v * (times - t0), np.zeros(n + 1), np.zeros(n + 1)])
    vel = np.tile([v, 0.0], (n + 1, 1))
    return ReferenceTrajectory(t0, times, states, vel, np.zeros((n, 2)))


def test_no_ros_imports():
    code = ('import sys, ppc_ros.tracking_supervisor, ppc_ros.planning_supervisor; '
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'geometry_msgs', "
            "'nav_msgs', 'trajectory_msgs', 'builtin_interfaces')]; sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, '-c', code], timeout=120).returncode == 0


def test_tracks_a_fresh_plan_exactly_like_the_controller():
    sup = TrackingSupervisor(TrackingController())
    ref_ctrl = TrackingController()
    plan = straight_plan(1.0)
    assert sup.set_reference(plan)
    pose, omega = np.array([0.01, -0.02, 0.05]), np.array([0.2, 0.01])
    for k in range(5):
        t = 1.0 + 0.01 * k
        out = sup.step(t, pose, omega)
        want = ref_ctrl.step(pose, omega, *plan.sample(t))
        assert out.watchdog == TRACKING
        np.testing.assert_array_equal(out.torque, want.torque)
        np.testing.assert_array_equal(out.cmd_velocity, want.cmd_velocity)
        assert out.reference_age_s == pytest.approx(t - 1.0)


def test_no_reference_tracks_a_stop_at_the_current_pose():
    sup = TrackingSupervisor(TrackingController())
    pose, omega = np.array([1.0, 2.0, 0.3]), np.array([0.4, 0.2])
    out = sup.step(0.0, pose, omega)
    assert out.watchdog == NO_REFERENCE
    stop = stop_reference(pose, omega, *LIMITS, 0.0)
    want = TrackingController().step(pose, omega, *stop.sample(0.0))
    np.testing.assert_array_equal(out.torque, want.torque)
    # closed form of the stop: decelerate to rest together at T = max(|v|/a_v, |w|/a_w)
    t_stop = max(0.4 / LIMITS[0], 0.2 / LIMITS[1])
    _, vel, _ = stop.sample(t_stop + 1.0)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    _, vel, acc = stop.sample(0.5 * t_stop)
    np.testing.assert_allclose(vel, 0.5 * omega, rtol=1e-9)
    assert abs(acc[0]) <= LIMITS[0] + 1e-12 and abs(acc[1]) <= LIMITS[1] + 1e-12


def test_stale_reference_switches_to_a_stop_made_once_then_recovers():
    sup = TrackingSupervisor(TrackingController(), SupervisorSettings(
        reference_timeout=0.3, follow_stale_plan=False))
    check = TrackingController()
    plan = straight_plan(0.0)
    sup.set_reference(plan)
    pose, omega = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.0])
    out = sup.step(0.3, pose, omega)
    check.step(pose, omega, *plan.sample(0.3))
    assert out.watchdog == TRACKING
    pose1 = np.array([0.1, 0.0, 0.0])
    out = sup.step(0.31, pose1, omega)
    stop = stop_reference(pose1, omega, *LIMITS, 0.31)
    want = check.step(pose1, omega, *stop.sample(0.31))
    assert out.watchdog == REFERENCE_STALE
    np.testing.assert_array_equal(out.torque, want.torque)
    # the stop is anchored where the plan went stale, not re-made at every step
    pose2 = np.array([0.2, 0.01, 0.0])
    out = sup.step(0.32, pose2, omega)
    want = check.step(pose2, omega, *stop.sample(0.32))
    np.testing.assert_array_equal(out.torque, want.torque)
    # an older plan is refused, a newer one is tracked
    assert not sup.set_reference(straight_plan(-1.0))
    new = straight_plan(0.33)
    assert sup.set_reference(new)
    out = sup.step(0.33, pose2, omega)
    want = check.step(pose2, omega, *new.sample(0.33))
    assert out.watchdog == TRACKING
    np.testing.assert_array_equal(out.torque, want.torque)


def test_stale_plan_is_followed_to_its_end_then_a_stop_from_its_last_stage():
    """The contingency (docs/system.md): the last plan is obstacle-aware over its horizon."""
    sup = TrackingSupervisor(TrackingController())  # follow_stale_plan by default
    check = TrackingController()
    plan = straight_plan(0.0, n=20)  # last stage at t = 2.0 s, x = 0.6 m, v = 0.3 m/s
    sup.set_reference(plan)
    omega = np.array([0.3, 0.0])
    stop = stop_reference(plan.states[-1], plan.velocities[-1], *LIMITS, plan.end_time)
    for k in range(0, 260):  # 2.6 s: fresh, stale and followed, then the stop
        t = 0.01 * k
        pose = np.array([0.3 * t, 0.002, 0.0])
        out = sup.step(t, pose, omega)
        if t <= 0.3:
            assert out.watchdog == TRACKING
            want = check.step(pose, omega, *plan.sample(t))
        elif t <= plan.end_time:
            assert out.watchdog == FOLLOWING_STALE, t
            want = check.step(pose, omega, *plan.sample(t))
        else:
            assert out.watchdog == REFERENCE_STALE, t
            want = check.step(pose, omega, *stop.sample(t))
        np.testing.assert_array_equal(out.torque, want.torque)
    # the stop brakes along the plan, from where it ended, to rest
    p_end, v_end, _ = stop.sample(plan.end_time + 1.0)
    np.testing.assert_allclose(v_end, 0.0, atol=1e-12)
    assert p_end[0] > plan.states[-1, 0]
    # a fresh plan ends the contingency
    assert sup.set_reference(straight_plan(2.6))
    assert sup.step(2.6, np.array([0.78, 0.0, 0.0]), omega).watchdog == TRACKING


def test_hold_gives_zero_torque_and_resets_the_controller():
    sup = TrackingSupervisor(TrackingController())
    plan = straight_plan(0.0)
    sup.set_reference(plan)
    pose, omega = np.array([0.0, 0.05, 0.0]), np.array([0.1, 0.0])
    for k in range(20):
        sup.step(0.01 * k, pose, omega + 0.01 * k)
    out = sup.hold(0.2)
    assert out.watchdog == STATE_STALE
    np.testing.assert_array_equal(out.torque, [0.0, 0.0])
    out = sup.step(0.21, pose, omega)
    want = TrackingController().step(pose, omega, *plan.sample(0.21))  # fresh observer
    np.testing.assert_array_equal(out.torque, want.torque)


def test_settings_validation_names_the_field():
    with pytest.raises(ConfigError, match='reference_timeout'):
        SupervisorSettings(reference_timeout=0.0)
    with pytest.raises(ConfigError, match='brake_accel_v'):
        SupervisorSettings(brake_accel_v=float('nan'))
    with pytest.raises(ConfigError, match='follow_stale_plan'):
        SupervisorSettings(follow_stale_plan=1)
