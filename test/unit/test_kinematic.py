"""EPKC (eqs. 18–21) kernel against a slow NumPy transcription and finite differences."""

import math

import numpy as np
import pytest

from ppc_ros.control.kinematic import body_frame_error, epkc_command


def numpy_error(pose, ref):
    th = pose[2]
    rot = np.array([[math.cos(th), math.sin(th), 0.0], [-math.sin(th), math.cos(th), 0.0],
                    [0.0, 0.0, 1.0]])
    e = rot @ (np.asarray(ref) - np.asarray(pose))
    e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
    return e


def numpy_command(e, vr, wr, gains, k0):
    kx, ky, kth = gains
    return np.array([vr * math.cos(e[2]) + kx * e[0],
                     wr + ky * vr * e[1] + (kth * abs(vr) + k0) * math.sin(e[2])])


def test_error_and_command_match_numpy_transcription():
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = rng.uniform([-5, -5, -math.pi], [5, 5, math.pi])
        ref = pose + rng.normal(0, 0.3, 3)
        vr, wr = rng.uniform(-0.45, 0.45), rng.uniform(-0.8, 0.8)
        gains = rng.uniform(0.1, 20, 3)
        k0 = rng.uniform(0, 2)
        u, _, e = epkc_command(pose, ref, (vr, wr), (0.1, 0.2), (0.2, 0.1), gains, k0)
        np.testing.assert_allclose(e, numpy_error(pose, ref), atol=1e-12)
        np.testing.assert_allclose(u, numpy_command(e, vr, wr, gains, k0), atol=1e-12)


def test_heading_error_wraps():
    e = body_frame_error((0.0, 0.0, math.pi - 0.05), (0.0, 0.0, -math.pi + 0.05))
    assert e[2] == pytest.approx(0.1, abs=1e-12)


def test_zero_error_gives_feedforward_velocity():
    u, _, e = epkc_command((1, 2, 0.3), (1, 2, 0.3), (0.3, -0.2), (0, 0), (0.3, -0.2),
                           (3, 20, 4), 1.0)
    np.testing.assert_allclose(e, 0.0, atol=1e-15)
    np.testing.assert_allclose(u, [0.3, -0.2], atol=1e-15)


@pytest.mark.parametrize('vr0', [0.3, -0.25, 0.0])
def test_command_derivative_matches_finite_difference(vr0):
    """dû_c/dt along pure-rolling motion of robot (Ω) and reference (Ω_r, a_r)."""
    gains, k0 = (2.0, 15.0, 3.0), 0.7
    omega = np.array([0.25, 0.15])
    ar = np.array([0.2, -0.1])

    def state(t):
        # robot: constant Ω from pose (0.1, -0.05, 0.2); reference: constant a_r from rest
        # velocity (vr0, 0.3) at the origin. Exact arc integration for the robot, RK4 fine
        # for the reference.
        x0 = np.array([0.1, -0.05, 0.2])
        th = x0[2] + omega[1] * t
        robot = np.array([x0[0] + omega[0] / omega[1] * (math.sin(th) - math.sin(x0[2])),
                          x0[1] - omega[0] / omega[1] * (math.cos(th) - math.cos(x0[2])), th])
        n = 2000
        h = t / n
        xr = np.zeros(3)

        def f(tau, x):
            v = vr0 + ar[0] * tau
            return np.array([v * math.cos(x[2]), v * math.sin(x[2]), 0.3 + ar[1] * tau])

        for i in range(n):
            tau = i * h
            k1 = f(tau, xr)
            k2 = f(tau + h / 2, xr + h / 2 * k1)
            k3 = f(tau + h / 2, xr + h / 2 * k2)
            k4 = f(tau + h, xr + h * k3)
            xr = xr + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        vel = np.array([vr0 + ar[0] * t, 0.3 + ar[1] * t])
        return robot, xr, vel

    t, dt = 0.8, 1e-4
    cmds = []
    for tt in (t - dt, t + dt):
        robot, xr, vel = state(tt)
        u, _, _ = epkc_command(robot, xr, vel, ar, omega, gains, k0)
        cmds.append(u)
    robot, xr, vel = state(t)
    _, du, _ = epkc_command(robot, xr, vel, ar, omega, gains, k0)
    fd = (cmds[1] - cmds[0]) / (2 * dt)
    np.testing.assert_allclose(du, fd, atol=2e-5)

