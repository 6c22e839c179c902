"""ReferenceTrajectory sampling, stop_reference, and the pure-rolling profiles.

Sampling is checked against the Euler model between stages, the profiles against finite
differences and closed forms.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ppc_ros.control.reference import ReferenceTrajectory, stop_reference
from ppc_ros.control.trajectories import PROFILES, profile_velocity, reference_profile
from ppc_ros.errors import ConfigError, InputError


def euler_plan(n=5, dt=0.1):
    times = 2.0 + dt * np.arange(n + 1)
    acc = np.array([[0.5, -0.2]] * n)
    vel = np.zeros((n + 1, 2))
    vel[0] = (0.1, 0.3)
    states = np.zeros((n + 1, 3))
    states[0] = (1.0, -1.0, 0.4)
    for k in range(n):
        th = states[k, 2]
        states[k + 1] = states[k] + dt * np.array([vel[k, 0] * math.cos(th),
                                                   vel[k, 0] * math.sin(th), vel[k, 1]])
        vel[k + 1] = vel[k] + dt * acc[k]
    return SimpleNamespace(times=times, states=states, velocities=vel, accelerations=acc)


def test_sample_follows_euler_model_between_stages_and_holds_after_end():
    plan = euler_plan()
    ref = ReferenceTrajectory.from_plan(plan)
    assert ref.age(2.25) == pytest.approx(0.25)
    for k in range(5):
        pose, vel, acc = ref.sample(plan.times[k])
        np.testing.assert_allclose(pose, plan.states[k], atol=1e-14)
        np.testing.assert_allclose(vel, plan.velocities[k], atol=1e-14)
    t = plan.times[2] + 0.03
    pose, vel, acc = ref.sample(t)
    x = plan.states[2]
    v = plan.velocities[2]
    np.testing.assert_allclose(
        pose, x + 0.03 * np.array([v[0] * math.cos(x[2]), v[0] * math.sin(x[2]), v[1]]),
        atol=1e-14)
    np.testing.assert_allclose(vel, v + 0.03 * plan.accelerations[2], atol=1e-14)
    # continuity: the end of stage k's segment is stage k+1 (plan of the Euler model)
    pose, _, _ = ref.sample(plan.times[3] - 1e-12)
    np.testing.assert_allclose(pose, plan.states[3], atol=1e-9)
    pose, vel, acc = ref.sample(10.0)
    np.testing.assert_allclose(pose, plan.states[-1])
    np.testing.assert_allclose(vel, plan.velocities[-1])
    np.testing.assert_allclose(acc, 0.0)
    ts = np.linspace(1.5, 3.0, 37)
    many = ref.sample_many(ts)
    for i, t in enumerate(ts):
        one = ref.sample(t)
        for a, b in zip(one, many, strict=True):
            np.testing.assert_allclose(a, b[i], atol=1e-14)


def test_invalid_reference_rejected():
    plan = euler_plan()
    with pytest.raises(InputError, match='increasing'):
        ReferenceTrajectory(0, plan.times[::-1], plan.states, plan.velocities,
                            plan.accelerations)
    with pytest.raises(InputError, match='states'):
        ReferenceTrajectory(0, plan.times, plan.states[:, :2], plan.velocities,
                            plan.accelerations)
    bad = plan.states.copy()
    bad[1, 0] = math.nan
    with pytest.raises(InputError, match='NaN'):
        ReferenceTrajectory(0, plan.times, bad, plan.velocities, plan.accelerations)


@pytest.mark.parametrize('vel', [(0.4, 0.2), (-0.3, 0.5), (0.0, -0.6), (0.0, 0.0)])
def test_stop_reference_brakes_to_rest_within_limits_on_the_same_arc(vel):
    av, aw = 0.5, 0.7
    ref = stop_reference((1.0, 2.0, 0.3), vel, av, aw, t=5.0)
    assert ref.t0 == 5.0
    np.testing.assert_allclose(ref.velocities[-1], 0.0, atol=1e-15)
    if len(ref.times) > 1:
        dv = np.diff(ref.velocities, axis=0) / np.diff(ref.times)[:, None]
        assert np.all(np.abs(dv[:, 0]) <= av + 1e-9) and np.all(np.abs(dv[:, 1]) <= aw + 1e-9)
        t_stop = max(abs(vel[0]) / av, abs(vel[1]) / aw)
        assert ref.end_time - 5.0 == pytest.approx(t_stop)
        if vel[1] != 0.0:
            ratio = ref.velocities[:-1, 0] / ref.velocities[:-1, 1]
            np.testing.assert_allclose(ratio, vel[0] / vel[1])
    pose, v, _ = ref.sample(100.0)
    np.testing.assert_allclose(v, 0.0)


@pytest.mark.parametrize('name', sorted(PROFILES))
def test_profiles_are_pure_rolling_within_limits(name):
    ref = reference_profile(name)
    x, vel, dt = ref.states, ref.velocities, 0.01
    # central differences of the exact trajectory = S(X)Ω (error O(dt²))
    dx = (x[2:] - x[:-2]) / (2 * dt)
    th = x[1:-1, 2]
    np.testing.assert_allclose(dx[:, 0], vel[1:-1, 0] * np.cos(th), atol=2e-5)
    np.testing.assert_allclose(dx[:, 1], vel[1:-1, 0] * np.sin(th), atol=2e-5)
    np.testing.assert_allclose(dx[:, 2], vel[1:-1, 1], atol=2e-5)
    # closed-form accelerations = derivative of the closed-form velocities
    t = ref.times[1:-1]
    v_p = np.column_stack(profile_velocity(name, t + 1e-6)[:2])
    v_m = np.column_stack(profile_velocity(name, t - 1e-6)[:2])
    np.testing.assert_allclose((v_p - v_m) / 2e-6, ref.accelerations[1:], atol=1e-5)
    assert np.all(np.abs(vel[:, 0]) <= 0.45) and np.all(np.abs(vel[:, 1]) <= math.radians(45))
    assert np.all(np.abs(ref.accelerations[:, 0]) <= 3.0)
    assert np.all(np.abs(ref.accelerations[:, 1]) <= math.radians(45))


def test_circle_profile_lies_on_its_circle_after_the_ramp():
    ref = reference_profile('circle')
    k = ref.times >= 3.0
    x, th = ref.states[k], ref.states[k, 2]
    centre = x[:, :2] + 1.0 * np.column_stack([-np.sin(th), np.cos(th)])  # R = v/ω = 1 m
    np.testing.assert_allclose(centre, np.tile(centre[0], (centre.shape[0], 1)), atol=1e-9)


def test_unknown_profile_rejected():
    with pytest.raises(ConfigError, match='zigzag'):
        reference_profile('zigzag')
