"""Torque law (eq. 33), saturation and anti-windup, settings validation.

The whole controller step kernel is held against a slow NumPy transcription.
"""

import math

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.control.dynamic import torque_command
from ppc_ros.control.eso import eso_gains
from ppc_ros.errors import ConfigError, InputError
from ppc_ros.model import VehicleParams, inertia_matrix, input_matrix


class NumpyController:
    """Obvious transcription of docs/controller.md (matrices from ppc_ros.model)."""

    def __init__(self, s: ControllerSettings, nominal: VehicleParams):
        self.s = s
        self.m0 = inertia_matrix(nominal) @ np.diag([s.nominal_mass_scale,
                                                     s.nominal_inertia_scale])
        self.b0 = input_matrix(nominal)
        self.l1, self.l2 = eso_gains(s.eso_bandwidth, s.control_period)
        self.y_hat = None
        self.z_hat = np.zeros(2)
        self.u_prev = np.zeros(2)
        self.uc_hat = None
        self.w_hat = np.zeros(2)
        self.duc_prev = np.zeros(2)
        self.prev_pose = None
        self.mu_hat = 0.0
        self.lever = 0.0

    def skid(self, pose, e2, vr, wr):
        """docs/controller.md §2b: μ̂ from the pose, crab e3* and lever e1* (before update)."""
        s = self.s
        ts = s.control_period
        if self.prev_pose is not None:
            dth = math.atan2(math.sin(pose[2] - self.prev_pose[2]),
                             math.cos(pose[2] - self.prev_pose[2]))
            thm = self.prev_pose[2] + 0.5 * dth
            d = pose[:2] - self.prev_pose[:2]
            meas = (-math.sin(thm) * d[0] + math.cos(thm) * d[1]) / ts
            self.mu_hat += (1.0 - math.exp(-s.skid_observer_bandwidth * ts)) * (meas - self.mu_hat)
        self.prev_pose = np.array(pose, dtype=float)
        if s.skid_observer_bandwidth == 0.0:
            return 0.0, 0.0
        eps = s.skid_crab_speed
        demand = self.mu_hat + wr * self.lever
        s3 = float(np.clip(demand * vr / (vr**2 + eps**2), -0.5, 0.5))
        r = demand - vr * s3
        g = eps**2 / (vr**2 + eps**2)
        q = wr**2 / (wr**2 + 0.05**2)
        lever = self.lever
        new = lever + ts * (-s.skid_lever_gain * g * wr * (r - s.skid_lever_cross_gain * e2)
                            - s.skid_lever_leak * (1.0 - g * q) * lever)
        self.lever = float(np.clip(new, -0.3, 0.3))
        return lever, math.asin(s3)

    def observe(self, y_hat, z_hat, u, y):
        pred = y_hat + self.s.control_period * (u + z_hat)
        innov = y - pred
        return pred + self.l1 * innov, z_hat + self.l2 * innov

    def step(self, pose, omega, ref, vel, acc):
        s = self.s
        th = pose[2]
        rot = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
        e12 = rot @ (ref[:2] - pose[:2])
        e3 = math.atan2(math.sin(ref[2] - th), math.cos(ref[2] - th))
        vr, wr = vel
        e1s, e3s = self.skid(pose, e12[1], vr, wr)
        e12 = e12 - np.array([e1s, 0.0])
        e3 = math.atan2(math.sin(e3 - e3s), math.cos(e3 - e3s))
        e = np.array([e12[0], e12[1], e3])
        g = s.k_theta * abs(vr) + s.k_theta_rest
        uc = np.array([vr * math.cos(e3) + s.k_x * e[0],
                       wr + s.k_y * vr * e[1] + g * math.sin(e3)])
        v, w = omega
        de = np.array([w * e[1] - v + vr * math.cos(e3), -w * e[0] + vr * math.sin(e3),
                       wr - w])
        duc = np.array([
            acc[0] * math.cos(e3) - vr * math.sin(e3) * de[2] + s.k_x * de[0],
            acc[1] + s.k_y * (acc[0] * e[1] + vr * de[1])
            + s.k_theta * np.sign(vr) * acc[0] * math.sin(e3) + g * math.cos(e3) * de[2],
        ])
        if self.y_hat is None:
            self.y_hat = np.array(omega, dtype=float)
            self.uc_hat = uc.copy()
        else:
            self.y_hat, self.z_hat = self.observe(self.y_hat, self.z_hat, self.u_prev, omega)
            self.uc_hat, self.w_hat = self.observe(self.uc_hat, self.w_hat,
                                                   0.5 * (self.duc_prev + duc), uc)
        self.duc_prev = duc
        delta = omega - uc
        acc_cmd = -np.array([s.k_v, s.k_omega]) * delta + duc
        if s.use_eso:
            acc_cmd = acc_cmd + self.w_hat - self.z_hat
        tau = np.linalg.solve(self.b0, self.m0 @ acc_cmd)
        tau_sat = np.clip(tau, -s.tau_max, s.tau_max)
        self.u_prev = np.linalg.solve(self.m0, self.b0 @ tau_sat)
        return (tau_sat, uc, self.m0 @ self.z_hat, delta, bool(np.any(tau != tau_sat)),
                self.mu_hat, (e1s, e3s))


@pytest.mark.parametrize('skid_bandwidth', [0.0, 20.0])
@pytest.mark.parametrize('use_eso', [True, False])
def test_controller_kernel_matches_numpy_transcription(use_eso, skid_bandwidth):
    s = ControllerSettings(k_x=2.5, k_y=30.0, k_theta=3.0, k_theta_rest=0.5, k_v=8.0,
                           k_omega=12.0, eso_bandwidth=35.0, use_eso=use_eso,
                           nominal_mass_scale=0.8, nominal_inertia_scale=1.3,
                           skid_observer_bandwidth=skid_bandwidth, skid_lever_gain=30.0,
                           skid_crab_speed=0.2, skid_lever_leak=0.7,
                           skid_lever_cross_gain=2.0)
    nominal = VehicleParams(m=45.0, b=0.7)
    ctl = TrackingController(s, nominal)
    ref_ctl = NumpyController(s, nominal)
    rng = np.random.default_rng(7)
    n_sat = 0
    n_lever = 0
    pose = np.zeros(3)
    for _ in range(300):
        # a random walk with lateral steps, so μ̂ and the lever are exercised
        pose = pose + rng.normal(0, [0.004, 0.004, 0.02])
        ref = pose + rng.normal(0, [0.05, 0.05, 0.1])
        if rng.uniform() < 0.1:
            ref = pose + rng.normal(0, 2.0, 3)  # large errors -> saturation
        omega = rng.uniform([-0.4, -0.6], [0.4, 0.6])
        vel = rng.uniform([-0.45, -0.7], [0.45, 0.7])
        acc = rng.uniform(-1, 1, 2)
        out = ctl.step(pose, omega, ref, vel, acc)
        tau, uc, dist, delta, sat, mu_hat, offset = ref_ctl.step(pose, omega, ref, vel, acc)
        np.testing.assert_allclose(out.torque, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out.cmd_velocity, uc, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.disturbance_estimate, dist, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(out.velocity_error, delta, atol=1e-12)
        assert out.saturated == sat
        assert out.skid_estimate == pytest.approx(mu_hat, rel=1e-12, abs=1e-14)
        np.testing.assert_allclose(out.skid_offset, offset, rtol=1e-12, atol=1e-14)
        n_sat += sat
        n_lever += abs(offset[0]) > 1e-3
    assert n_sat > 5
    assert n_lever > 50 if skid_bandwidth else n_lever == 0


def test_unsaturated_torque_realises_the_commanded_acceleration():
    p = VehicleParams()
    tau, wrench, sat = torque_command((0.3, 0.1), (0.2, -0.1), (0.25, 0.12), (0.05, -0.02),
                                      (10.0, 12.0), p, 10.0)
    assert not sat
    want = np.array([-10 * (0.25 - 0.3) + 0.2 - 0.05, -12 * (0.12 - 0.1) - 0.1 + 0.02])
    np.testing.assert_allclose(np.linalg.solve(inertia_matrix(p), input_matrix(p) @ tau), want,
                               atol=1e-12)
    np.testing.assert_allclose(wrench, input_matrix(p) @ tau, atol=1e-12)


def test_saturation_is_per_wheel():
    tau, _, sat = torque_command((2.0, 0.0), (0, 0), (0, 0), (0, 0), (10, 10), VehicleParams(),
                                 10.0)
    assert sat
    np.testing.assert_allclose(tau, [10.0, 10.0])


def test_anti_windup_estimate_stays_on_true_disturbance_under_saturation():
    """Design-model plant Ω̇ = M0⁻¹B sat(τ) + z held in saturation for a long time.

    The ESO, fed the applied torque, keeps ẑ = z instead of integrating the deficit.
    """
    p = VehicleParams()
    s = ControllerSettings()
    ctl = TrackingController(s, p)
    m0, b0 = inertia_matrix(p), input_matrix(p)
    z = np.array([0.4, -0.3])
    omega = np.zeros(2)
    for _ in range(400):
        # reference far ahead: EPKC asks for far more speed than the torque can give
        out = ctl.step((0, 0, 0), omega, (50.0, 0, 0), (0.45, 0.0), (0.0, 0.0))
        omega = omega + s.control_period * (np.linalg.solve(m0, b0 @ out.torque) + z)
    assert out.saturated
    np.testing.assert_allclose(out.disturbance_estimate, m0 @ z, rtol=1e-6)


def test_nan_input_raises_and_keeps_state():
    ctl = TrackingController()
    a = ctl.step((0, 0, 0), (0.1, 0), (0.01, 0, 0), (0.1, 0), (0, 0))
    with pytest.raises(InputError):
        ctl.step((0, math.nan, 0), (0.1, 0), (0.01, 0, 0), (0.1, 0), (0, 0))
    with pytest.raises(InputError):
        ctl.step((0, 0), (0.1, 0), (0.01, 0, 0), (0.1, 0), (0, 0))
    twin = TrackingController()
    twin.step((0, 0, 0), (0.1, 0), (0.01, 0, 0), (0.1, 0), (0, 0))
    b1 = ctl.step((0, 0, 0.01), (0.12, 0), (0.02, 0, 0), (0.1, 0), (0, 0))
    b2 = twin.step((0, 0, 0.01), (0.12, 0), (0.02, 0, 0), (0.1, 0), (0, 0))
    np.testing.assert_array_equal(b1.torque, b2.torque)
    assert a.torque.shape == (2,)


def test_settings_validation():
    with pytest.raises(ConfigError, match='k_x'):
        ControllerSettings(k_x=-1.0)
    with pytest.raises(ConfigError, match='eso_bandwidth'):
        ControllerSettings(eso_bandwidth=500.0)
    with pytest.raises(ConfigError, match='k_v'):
        ControllerSettings(k_v=150.0, control_period=0.01)
    with pytest.raises(ConfigError, match='use_eso'):
        ControllerSettings(use_eso=1)
    with pytest.raises(ConfigError, match='bogus'):
        ControllerSettings.from_dict({'bogus': 1.0})
    s = ControllerSettings.from_dict({'k_x': 2})
    assert s.k_x == 2.0 and isinstance(s.k_x, float)
    assert s.with_gains((1, 2, 3)).gains == (1.0, 2.0, 3.0)


def test_shipped_yaml_loads():
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / 'config' / 'controller.yaml'
    s = ControllerSettings.from_yaml(path)
    assert all(g > 0 for g in s.gains)
