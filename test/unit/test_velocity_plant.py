"""Velocity-base plant (unicycle with slip) against independent truth: closed forms, solve_ivp."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ppc_ros.errors import ConfigError, InputError
from ppc_ros.model import VehicleParams
from ppc_ros.plant.disturbance import ConstantDisturbance, PaperDisturbance, PwlDisturbance
from ppc_ros.plant.plant import NO_DISTURBANCE
from ppc_ros.plant.velocity_plant import (
    VelocityBaseSettings,
    VelocityPlant,
    torque_limited_accelerations,
)

TS = 0.01
B_HALF = 0.76
V_REF = 0.45


def smootherstep(x):
    x = min(max(x, 0.0), 1.0)
    return x**3 * (6 * x**2 - 15 * x + 10)


def body_from_wheels(v, w, eta1p, eta2p):
    """ν with ν + η(ν) = Ω under motion scaling (M3, M5), by a slow fixed-point-free search."""
    from scipy.optimize import brentq

    def g(n1):
        return math.copysign(smootherstep(abs(n1) / V_REF), n1)

    n1 = v if eta1p == 0.0 else brentq(lambda n: n + g(n) * eta1p - v,
                                       v - abs(eta1p) - 1e-12, v + abs(eta1p) + 1e-12,
                                       xtol=1e-15)
    n2 = w if eta2p == 0.0 else brentq(
        lambda n: n + smootherstep(math.hypot(n1, B_HALF * n) / V_REF) * eta2p - w,
        w - abs(eta2p) - 1e-12, w + abs(eta2p) + 1e-12, xtol=1e-15)
    return n1, n2, g(n1)


def reference_rhs(t, s, cmd, settings, a=0.03, w_s=0.2):
    """docs/model.md "Velocity base" written out: paper profile, motion scaling."""
    x, y, th, v, w = s
    uv = np.clip(cmd[0], -settings.v_max, settings.v_max)
    uw = np.clip(cmd[1], -settings.omega_max, settings.omega_max)
    n1, n2, g = body_from_wheels(v, w, a * math.sin(w_s * t), a)
    mu = g * a
    k = settings.bandwidth
    return [math.cos(th) * n1 - math.sin(th) * mu, math.sin(th) * n1 + math.cos(th) * mu, n2,
            settings.accel_v_max * math.tanh(k * (uv - v) / settings.accel_v_max),
            settings.accel_omega_max * math.tanh(k * (uw - w) / settings.accel_omega_max)]


def test_default_acceleration_limits_are_the_wheel_torque_limits():
    a_v, a_w = torque_limited_accelerations(VehicleParams())
    p = VehicleParams()
    assert a_v == pytest.approx(2 * 10.0 / (0.29 * p.effective_mass))
    assert a_v == pytest.approx(1.30, abs=0.01)
    assert a_w == pytest.approx(1.57, abs=0.01)
    s = VelocityBaseSettings()
    assert (s.accel_v_max, s.accel_omega_max) == (a_v, a_w)


@pytest.mark.parametrize('cmd', [(0.4, 0.3), (-0.3, -0.5), (0.0, 0.8)])
def test_steady_state_wheel_velocity_equals_the_command(cmd):
    plant = VelocityPlant(disturbance=NO_DISTURBANCE)
    for _ in range(300):
        s = plant.step(cmd, TS)
    np.testing.assert_allclose(s.wheel_velocity, cmd, atol=1e-9)
    np.testing.assert_allclose(s.body_twist, [cmd[0], 0.0, cmd[1]], atol=1e-9)
    assert not s.saturated
    assert np.isnan(s.applied_torque).all() and np.isnan(s.lumped_disturbance).all()


def test_commands_beyond_the_speed_limits_are_clipped_and_flagged():
    settings = VelocityBaseSettings(v_max=0.5, omega_max=0.4)
    plant = VelocityPlant(settings, disturbance=NO_DISTURBANCE)
    for _ in range(300):
        s = plant.step((2.0, -3.0), TS)
    np.testing.assert_allclose(s.wheel_velocity, (0.5, -0.4), atol=1e-9)
    assert s.saturated


def test_acceleration_limit_holds_on_a_large_step_and_is_nearly_reached():
    settings = VelocityBaseSettings()
    plant = VelocityPlant(settings, disturbance=NO_DISTURBANCE)
    prev = plant.state.wheel_velocity.copy()
    rates = []
    for _ in range(200):
        s = plant.step((1.0, -1.5), TS)
        rates.append((s.wheel_velocity - prev) / TS)
        prev = s.wheel_velocity.copy()
    rates = np.abs(np.array(rates))
    assert rates[:, 0].max() <= settings.accel_v_max
    assert rates[:, 1].max() <= settings.accel_omega_max
    # far from the target the loop saturates: the rate is within 1 % of the limit
    assert rates[0, 0] > 0.99 * settings.accel_v_max
    assert rates[0, 1] > 0.99 * settings.accel_omega_max


def test_small_errors_decay_at_the_loop_bandwidth():
    settings = VelocityBaseSettings(bandwidth=8.0)
    plant = VelocityPlant(settings, disturbance=NO_DISTURBANCE)
    plant.reset(velocity=(0.3, 0.0))
    for _ in range(25):  # 0.25 s toward 0.31: the error 0.01 decays like exp(−k t)
        s = plant.step((0.31, 0.0), TS)
    err = 0.31 - s.wheel_velocity[0]
    assert err == pytest.approx(0.01 * math.exp(-8.0 * 0.25), rel=1e-3)


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_slip_and_skid_follow_the_direction_of_travel(sign):
    """Motion-scaled slip (M5): forward and reverse slide to opposite sides."""
    plant = VelocityPlant(disturbance=ConstantDisturbance(eta1=0.02, eta2=0.0, mu=0.03))
    for _ in range(300):
        s = plant.step((sign * 0.6, 0.0), TS)
    eta1, _, mu = s.slip
    assert mu == pytest.approx(sign * 0.03, abs=1e-12)
    assert eta1 == pytest.approx(sign * 0.02, abs=1e-12)
    # the body moves η1 slower than the wheels report, and drifts sideways at μ
    assert s.body_twist[0] == pytest.approx(sign * (0.6 - 0.02), abs=1e-9)
    assert s.body_twist[1] == pytest.approx(sign * 0.03, abs=1e-12)


def test_a_parked_base_does_not_slide():
    plant = VelocityPlant(disturbance=PaperDisturbance())
    for _ in range(500):
        s = plant.step((0.0, 0.0), TS)
    np.testing.assert_array_equal(s.pose, [0.0, 0.0, 0.0])


def test_slip_is_the_skid_slip_plant_profile_at_the_same_body_velocity():
    """Same disturbance kernels: the applied slip equals Disturbance.applied at the body ν."""
    d = PaperDisturbance()
    plant = VelocityPlant(disturbance=d)
    for k in range(200):
        s = plant.step((0.3 + 0.2 * math.sin(0.05 * k), 0.4), TS)
    eta1, eta2, mu = d.applied(s.t, (s.body_twist[0], s.body_twist[2]), B_HALF)
    np.testing.assert_allclose(s.slip, (eta1, eta2, mu), atol=1e-15)
    np.testing.assert_allclose(s.wheel_velocity, (s.body_twist[0] + eta1, s.body_twist[2] + eta2),
                               atol=1e-12)


def test_integrator_agrees_with_solve_ivp_on_the_written_out_model():
    settings = VelocityBaseSettings()
    plant = VelocityPlant(settings, disturbance=PaperDisturbance())
    rng = np.random.default_rng(3)
    cmds = rng.uniform([-0.8, -1.2], [0.8, 1.2], size=(10, 2))
    s0 = [0.0, 0.0, 0.0, 0.0, 0.0]
    t0 = 0.0
    for cmd in cmds:  # each command held 0.5 s
        for _ in range(50):
            state = plant.step(cmd, TS)
        sol = solve_ivp(reference_rhs, (t0, t0 + 0.5), s0, args=(cmd, settings), rtol=1e-11,
                        atol=1e-12, method='DOP853')
        s0 = sol.y[:, -1]
        t0 += 0.5
    np.testing.assert_allclose(plant.state_vector()[1:], s0, atol=2e-8)
    assert state.t == pytest.approx(5.0)


@pytest.mark.parametrize('disturbance', [PaperDisturbance(), PwlDisturbance(
    times=(0.0, 1.234, 2.5, 4.0), eta1=(0.0, 0.03, -0.02, 0.0), eta2=(0.02, 0.0, 0.03, 0.0),
    mu=(0.0, 0.03, 0.03, 0.0), period=5.0)])
def test_halving_the_internal_step_changes_a_20s_trajectory_by_less_than_a_nanometre(
        disturbance):
    rng = np.random.default_rng(7)
    cmds = np.repeat(rng.uniform([-0.8, -1.2], [0.8, 1.2], size=(20, 2)), 100, axis=0)
    ends = []
    for substep in (0.0025, 0.00125):
        plant = VelocityPlant(disturbance=disturbance, max_substep=substep)
        for cmd in cmds:
            s = plant.step(cmd, TS)
        ends.append(np.array(s.pose))
    assert np.hypot(*(ends[0][:2] - ends[1][:2])) < 1e-9
    assert abs(ends[0][2] - ends[1][2]) < 1e-9


@pytest.mark.parametrize('cmd', [(math.nan, 0.0), (0.0, math.inf), (1.0,), 'ab'])
def test_bad_commands_are_rejected_and_leave_the_state_unchanged(cmd):
    plant = VelocityPlant()
    plant.step((0.3, 0.1), TS)
    before = plant.state_vector()
    with pytest.raises(InputError):
        plant.step(cmd, TS)
    np.testing.assert_array_equal(plant.state_vector(), before)


@pytest.mark.parametrize('field, value', [('v_max', 0.0), ('accel_v_max', -1.0),
                                          ('bandwidth', math.nan), ('omega_max', True)])
def test_bad_settings_name_the_field(field, value):
    with pytest.raises(ConfigError, match=f'VelocityBaseSettings.{field}'):
        VelocityBaseSettings(**{field: value})
    with pytest.raises(ConfigError, match='unknown key'):
        VelocityBaseSettings.from_dict({'vmax': 1.0})
