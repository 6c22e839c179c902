"""Lateral-skid compensation of the controller (docs/controller.md §2b).

The skid measurement against the closed-form arc, the lever's fixed point against its
closed form, the crab offset against arcsin(μ/v_r), and μ̂ against the plant's μ.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.control import kernels as k
from ppc_ros.control.closed_loop import run_tracking
from ppc_ros.control.trajectories import reference_profile
from ppc_ros.plant.plant import Plant


def arc_pose(pose, v, mu, w, t):
    """Exact pose after t s at constant body velocity (v forward, μ left, ω yaw)."""
    x, y, th = pose
    th1 = th + w * t
    if abs(w) < 1e-12:
        return (x + t * (v * math.cos(th) - mu * math.sin(th)),
                y + t * (v * math.sin(th) + mu * math.cos(th)), th1)
    # ∫ (v cos θ − μ sin θ, v sin θ + μ cos θ) dθ / ω
    dx = (v * (math.sin(th1) - math.sin(th)) + mu * (math.cos(th1) - math.cos(th))) / w
    dy = (-v * (math.cos(th1) - math.cos(th)) + mu * (math.sin(th1) - math.sin(th))) / w
    return x + dx, y + dy, th1


@pytest.mark.parametrize(('v', 'mu', 'w'), [(0.4, 0.03, 0.0), (0.0, 0.03, 0.5),
                                            (-0.3, -0.02, 0.8), (0.2, 0.05, -3.0)])
def test_skid_measurement_is_mu_times_sinc(v, mu, w):
    ts = 0.01
    p0 = (1.0, -2.0, 3.1)  # near ±π, so the heading wraps within the step
    p1 = arc_pose(p0, v, mu, w, ts)
    p1 = (p1[0], p1[1], math.atan2(math.sin(p1[2]), math.cos(p1[2])))
    half = 0.5 * w * ts
    sinc = math.sin(half) / half if half else 1.0
    assert k.skid_measurement(*p0, *p1, ts) == pytest.approx(mu * sinc, rel=1e-10, abs=1e-13)


def test_crab_offset_is_arcsin_mu_over_v_at_speed():
    mu, eps = 0.03, 0.1
    for vr in (0.3, -0.3, 0.45):
        e3s, r = k.skid_offsets(mu, 0.0, vr, 0.0, eps)
        s3 = mu * vr / (vr * vr + eps * eps)
        assert e3s == pytest.approx(math.asin(s3), rel=1e-14)
        assert abs(e3s - math.asin(mu / vr)) <= 0.012          # the regularisation
        assert r == pytest.approx(mu * eps**2 / (vr**2 + eps**2), rel=1e-12)
    assert k.skid_offsets(mu, 0.0, 0.0, 0.0, eps) == (0.0, mu)  # at rest nothing holds it
    assert k.skid_offsets(10.0, 0.0, 0.1, 0.0, eps)[0] == pytest.approx(math.asin(0.5))


@pytest.mark.parametrize(('wr', 'e2'), [(0.5, 0.0), (0.2, 0.01), (-0.4, -0.02)])
def test_lever_converges_to_its_closed_form_fixed_point(wr, e2):
    mu, gamma, beta, eps, k_l, ts = 0.03, 5.0, 0.5, 0.1, 0.5, 0.01
    lever = 0.0
    for _ in range(20000):
        e3s, r = k.skid_offsets(mu, lever, 0.0, wr, eps)
        assert e3s == 0.0
        lever = k.lever_update(lever, r, e2, 0.0, wr, gamma, beta, eps, k_l, ts)
    # fixed point of ė1* = −γ ω (μ + ω e1* − k_l e2) − β (1 − q) e1*  (g = 1 at v_r = 0)
    q = wr**2 / (wr**2 + k.LEVER_RATE_MIN**2)
    expected = -gamma * wr * (mu - k_l * e2) / (gamma * wr**2 + beta * (1.0 - q))
    assert lever == pytest.approx(expected, rel=1e-9)
    if abs(wr) >= 0.4:  # the leak's share β(1 − q)/(γω²) is < 1 % there
        assert abs(lever - (k_l * e2 - mu) / wr) <= 0.01 * abs(expected)


def test_lever_leaks_away_when_moving_or_not_turning_and_is_bounded():
    for vr, wr in ((0.4, 0.3), (0.0, 0.0)):
        lever = 0.2
        for _ in range(1000):   # 10 s
            lever = k.lever_update(lever, 0.0, 0.0, vr, wr, 5.0, 0.5, 0.1, 0.5, 0.01)
        assert abs(lever) < 0.2 * math.exp(-0.5 * 10.0 * 0.9)
    assert k.lever_update(0.0, 100.0, 0.0, 0.0, 1.0, 1e3, 0.0, 0.1, 0.0, 0.01) == -k.LEVER_MAX


def test_skid_estimate_follows_the_plants_mu_in_closed_loop():
    s = ControllerSettings(skid_observer_bandwidth=5.0)
    ref = reference_profile('figure_eight')
    ctl = TrackingController(s)
    plant = Plant()
    times = 0.01 * np.arange(2000)
    rp, rv, ra = ref.sample_many(times)
    st = plant.reset(pose=rp[0], velocity=rv[0], t=0.0)
    est, mu = [], []
    for i in range(times.size):
        out = ctl.step(st.pose, st.wheel_velocity, rp[i], rv[i], ra[i])
        est.append(out.skid_estimate)
        mu.append(st.slip[2])
        st = plant.step(out.torque, 0.01)
    est, mu = np.array(est), np.array(mu)
    # paper profile, motion-scaled: μ grows with the speed ramp to S(0.3/0.45)·0.03 ≈ 0.0235
    # m/s at the figure-eight's 0.3 m/s (t ≥ 3 s); the first-order estimate (ω_μ = 5 rad/s)
    # lags a ramping μ by ≈ μ̇/ω_μ, then settles (measured 1.1e-5 m/s after 6 s)
    assert np.all(np.abs(mu[500:] - 0.0236) < 5e-4)
    assert np.max(np.abs(est[200:] - mu[200:])) <= 5e-3
    assert np.max(np.abs(est[600:] - mu[600:])) <= 2e-5, np.max(np.abs(est[600:] - mu[600:]))


def test_compensation_is_off_by_default_and_off_means_off():
    # off in ControllerSettings, on in the shipped node config: the planner plans from its
    # last plan, so the crab offset is not demanded anew at every re-plan (docs/controller.md)
    config = Path(__file__).resolve().parents[2] / 'config' / 'controller.yaml'
    assert ControllerSettings.from_yaml(config).skid_observer_bandwidth == 5.0
    ref = reference_profile('circle')
    s = ControllerSettings()
    assert s.skid_observer_bandwidth == 0.0
    run = run_tracking(ref, s)
    other = run_tracking(ref, s.replace(skid_lever_gain=50.0, skid_lever_cross_gain=3.0,
                                        skid_crab_speed=0.5, skid_lever_leak=0.0))
    np.testing.assert_array_equal(run.torque, other.torque)
    assert np.all(run.skid_estimate == 0.0) and np.all(run.skid_offset == 0.0)
    on = run_tracking(ref, s.replace(skid_observer_bandwidth=5.0))
    assert np.max(np.abs(on.torque - run.torque)) > 0.1
