"""Plant against independent truth: closed forms, scipy's solve_ivp, quadrature, energy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ppc_ros.errors import InputError
from ppc_ros.geometry import wrap_angle
from ppc_ros.model import VehicleParams, coriolis_h1, inertia_matrix, input_matrix
from ppc_ros.plant.disturbance import ConstantDisturbance, PaperDisturbance, PwlDisturbance
from ppc_ros.plant.plant import NO_DISTURBANCE, Plant

# Paper §IV values, written out here so the test does not trust model.py's properties.
B_HALF, R, D, M_BODY, M_W, J_C, J_W, J_M = 0.76, 0.29, 0.59, 49.0, 1.9, 14.0, 0.008, 0.0034
M_S = M_BODY + 2 * M_W
M_E = M_S + 2 * J_W / R**2
I_E = J_C + M_BODY * D**2 + 2 * M_W * B_HALF**2 + 2 * J_M + 2 * J_W * B_HALF**2 / R**2
TS = 0.01


V_REF = 0.45  # m/s, the default reference speed of the motion scaling


def paper_profile(t):
    """SPEC §2 literally: [η1, η2, μ] = 0.03·[sin 0.2t, 1, 1], τd = 0.02·[cos 0.4t, sin 0.4t]."""
    eta = np.array([0.03 * math.sin(0.2 * t), 0.03])
    mu, mu_dot = 0.03, 0.0
    tau_d = np.array([0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t)])
    return eta, mu, mu_dot, tau_d


def no_profile(t):
    return np.zeros(2), 0.0, 0.0, np.zeros(2)


PAPER_PARAMS = VehicleParams()


def smootherstep(x):
    """S(x) = 6x⁵ − 15x⁴ + 10x³ clipped to [0, 1], and dS/dx."""
    x = min(max(x, 0.0), 1.0)
    return x**3 * (6 * x**2 - 15 * x + 10), 30 * x**2 * (x - 1) ** 2


def motion_scales(n1, n2, v_ref=V_REF):
    """docs/model.md (M5): g(ν1) = sign(ν1) S(|ν1|/v_ref), s = S(√(ν1² + b²ν2²)/v_ref)."""
    g, dg = smootherstep(abs(n1) / v_ref)
    return math.copysign(g, n1), dg / v_ref, smootherstep(math.hypot(n1, B_HALF * n2) / v_ref)[0]


def reference_rhs(t, s, tau, profile, p=PAPER_PARAMS, scaled=True):
    """Slow, obvious transcription of docs/model.md (M1–M2, M5) with model.py's matrices.

    ``scaled``: the default motion scaling, μ = g(ν1) μp, μ̇ = g' ν̇1 μp + g μ̇p, so ν̇1
    (which does not involve μ̇) is solved first; else the paper's constant model.
    """
    x, y, th, n1, n2 = s
    _, mu_p, mu_p_dot, tau_d = profile(t)
    g, dg, _ = motion_scales(n1, n2) if scaled else (1.0, 0.0, 1.0)
    mu = g * mu_p
    nu = np.array([n1, n2])
    tau_sat = np.clip(tau, -p.tau_max, p.tau_max)
    rhs = input_matrix(p) @ (tau_sat - tau_d) - coriolis_h1(p, n2) @ nu
    rhs[0] += M_S * mu * n2
    m = inertia_matrix(p)
    n1_dot = rhs[0] / m[0, 0]
    mu_dot = dg * n1_dot * mu_p + g * mu_p_dot
    n2_dot = (rhs[1] - M_BODY * D * mu_dot) / m[1, 1]
    xdot = np.array([[math.cos(th), 0.0], [math.sin(th), 0.0], [0.0, 1.0]]) @ nu
    xdot += mu * np.array([-math.sin(th), math.cos(th), 0.0])
    return np.concatenate([xdot, [n1_dot, n2_dot]])


def random_torques(seed, n, high=12.0):
    return np.random.default_rng(seed).uniform(-high, high, size=(n, 2))


def run(plant, torques, dt=TS):
    return [plant.step(tau, dt) for tau in torques]


def test_effective_mass_and_inertia_match_the_documented_formulas():
    p = VehicleParams()
    assert p.effective_mass == pytest.approx(M_E, rel=1e-15)
    assert p.effective_inertia == pytest.approx(I_E, rel=1e-15)


@pytest.mark.parametrize('tau', [3.0, -7.5, 25.0])
def test_equal_torques_from_rest_drive_a_straight_line_at_the_closed_form_speed(tau):
    plant = Plant(disturbance=NO_DISTURBANCE)
    plant.reset(pose=(1.0, 2.0, 0.0))
    applied = max(-10.0, min(10.0, tau))
    accel = 2.0 * applied / (R * M_E)  # m_e v̇ = (τR + τL)/r
    for k in range(1, 501):
        s = plant.step((tau, tau), TS)
        t = k * TS
        assert s.wheel_velocity[0] == pytest.approx(accel * t, rel=1e-12, abs=1e-15)
        assert s.pose[0] - 1.0 == pytest.approx(0.5 * accel * t * t, rel=1e-12, abs=1e-15)
        assert s.pose[1] == 2.0 and s.pose[2] == 0.0 and s.wheel_velocity[1] == 0.0
    assert s.t == pytest.approx(5.0, abs=1e-12)


def _solve_ivp_reference(x0, torques, profile, scaled=True):
    s, out = np.asarray(x0, float), []
    for k, tau in enumerate(torques):
        sol = solve_ivp(reference_rhs, (k * TS, (k + 1) * TS), s, method='DOP853',
                        rtol=1e-11, atol=1e-13, args=(tau, profile, PAPER_PARAMS, scaled))
        s = sol.y[:, -1]
        out.append(s)
    return np.array(out)


PWL = dict(times=(0.0, 3.01, 7.5337, 12.0), eta1=(0.0, 0.05, -0.02, 0.0),
           eta2=(0.0, 0.02, 0.0, 0.0), mu=(0.04, 0.0, 0.04, 0.04), period=12.3)


def pwl_profile(t):
    """The PWL table read literally: np.interp of t mod period, slope of the segment."""
    s = t % PWL['period']
    k = np.searchsorted(PWL['times'], s, side='right') - 1
    vals, slopes = [], []
    for key in ('eta1', 'eta2', 'mu'):
        v = PWL[key]
        vals.append(np.interp(s, PWL['times'], v))
        slopes.append(0.0 if k >= len(v) - 1 else
                      (v[k + 1] - v[k]) / (PWL['times'][k + 1] - PWL['times'][k]))
    tau_d = np.array([0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t)])
    return np.array(vals[:2]), vals[2], slopes[2], tau_d


def _pwl_knots(t0, t1):
    base = PWL['period'] * math.floor(t0 / PWL['period'])
    knots = [base + k for k in (*PWL['times'], PWL['period'])]
    knots += [k + PWL['period'] for k in knots]
    return sorted(k for k in knots if t0 < k < t1)


def test_integrator_agrees_with_solve_ivp_on_a_pwl_profile_with_off_grid_knots():
    torques = random_torques(8, 1500)
    plant = Plant(disturbance=PwlDisturbance(**PWL))
    s, ref = np.zeros(5), []
    for k, tau in enumerate(torques):
        edges = [k * TS, *_pwl_knots(k * TS, (k + 1) * TS), (k + 1) * TS]
        for a, b in zip(edges, edges[1:], strict=False):  # solve_ivp never crosses a knot
            s = solve_ivp(reference_rhs, (a, b), s, method='DOP853', rtol=1e-11,
                          atol=1e-13, args=(tau, pwl_profile)).y[:, -1]
        ref.append(s)
    ref = np.array(ref)
    pose = np.array([st.pose for st in run(plant, torques)])
    assert np.max(np.abs(pose[:, :2] - ref[:, :2])) < 1e-8
    assert np.ptp(ref[:, 0]) + np.ptp(ref[:, 1]) > 0.5


def _applied_eta(t, n1, n2, scaled):
    g, _, s = motion_scales(n1, n2) if scaled else (1.0, 0.0, 1.0)
    eta_p = paper_profile(t)[0]
    return np.array([g * eta_p[0], s * eta_p[1]])


@pytest.mark.slow
@pytest.mark.parametrize('scaling', ['motion', 'constant'])
def test_integrator_agrees_with_solve_ivp_over_30s_of_random_torques_with_paper_disturbances(
        scaling):
    scaled = scaling == 'motion'
    torques = random_torques(1, 3000)
    plant = Plant(disturbance=PaperDisturbance(scaling=scaling))
    start = plant.reset(pose=(0.5, -0.2, 0.3), velocity=(0.1, 0.05))
    nu0 = start.body_twist[[0, 2]]
    if not scaled:
        np.testing.assert_array_equal(nu0, [0.1 - 0.0, 0.05 - 0.03])
    ref = _solve_ivp_reference([0.5, -0.2, 0.3, *nu0], torques, paper_profile, scaled)
    states = run(plant, torques)
    pose = np.array([s.pose for s in states])
    omega = np.array([s.wheel_velocity for s in states])
    eta = np.array([_applied_eta((k + 1) * TS, *ref[k, 3:], scaled)
                    for k in range(len(torques))])
    assert np.max(np.abs(pose[:, :2] - ref[:, :2])) < 1e-8  # m
    heading_err = [wrap_angle(a - b) for a, b in zip(pose[:, 2], ref[:, 2], strict=True)]
    assert np.max(np.abs(heading_err)) < 1e-9  # rad
    assert np.max(np.abs(omega - (ref[:, 3:] + eta))) < 1e-9  # m/s, rad/s
    # the run is not trivial: it moves metres and turns
    assert np.ptp(ref[:, 0]) + np.ptp(ref[:, 1]) > 1.0 and np.ptp(ref[:, 2]) > 0.5


# The PWL case has knots off the step grid and a period wrap: the kernel splits sub-steps
# there, so RK4 keeps its order despite the jumps of μ̇.
@pytest.mark.parametrize('disturbance', [PaperDisturbance(scaling='constant'),
                                         PwlDisturbance(**PWL, scaling='constant')])
def test_halving_the_internal_step_changes_a_30s_trajectory_by_less_than_1mm(disturbance):
    torques = random_torques(2, 3000, high=10.0)
    coarse, fine = (Plant(disturbance=disturbance, max_substep=h) for h in (0.0025, 0.00125))
    a, b = run(coarse, torques), run(fine, torques)
    err = max(np.hypot(*(sa.pose[:2] - sb.pose[:2])) for sa, sb in zip(a, b, strict=True))
    assert err < 1e-3
    # and RK4 at 2.5 ms is far better than required (measured ≈3e-12 m)
    assert err < 1e-9


# Wheel-speed targets (v m/s, ω rad/s) held for the given time: start, stop, reverse through
# v_ref, turn in place, stand still.
SPEED_PLAN = [(1.0, 0.0, 0.0), (4.0, 0.6, 0.0), (3.0, 0.0, 0.0), (4.0, -0.5, 0.1),
              (2.0, 0.0, 0.0), (3.0, 0.0, 0.8), (3.0, 0.3, -0.3), (3.0, -0.2, 0.0),
              (4.0, 0.5, 0.4), (3.0, 0.0, 0.0)]


def start_stop_reverse_torques(disturbance):
    """Torques of a wheel-speed P loop over SPEED_PLAN (30 s), recorded on a fine plant."""
    plant = Plant(disturbance=disturbance, max_substep=TS / 16)
    k_v, k_w = 60.0, 20.0
    out = []
    for duration, v, w in SPEED_PLAN:
        for _ in range(int(round(duration / TS))):
            om = plant.state.wheel_velocity
            force, torque = k_v * (v - om[0]), k_w * (w - om[1])
            tau = (R / 2) * np.array([force + torque / B_HALF, force - torque / B_HALF])
            out.append(tau)
            plant.step(tau, TS)
    return np.array(out)


@pytest.mark.parametrize('disturbance', [PaperDisturbance(), PwlDisturbance(**PWL)])
def test_halving_the_step_with_motion_scaling_changes_30s_of_starts_stops_reversing_lt_1mm(
        disturbance):
    torques = start_stop_reverse_torques(disturbance)
    coarse, fine = (Plant(disturbance=disturbance, max_substep=h) for h in (0.0025, 0.00125))
    a, b = run(coarse, torques), run(fine, torques)
    err = max(np.hypot(*(sa.pose[:2] - sb.pose[:2])) for sa, sb in zip(a, b, strict=True))
    assert err < 1e-3
    assert err < 1e-6  # measured ≈ 1e-8 m (the scaling is C², not C∞, at |ν1| = v_ref)
    # the run crosses rest and v_ref both ways and turns in place
    v = np.array([s.body_twist[0] for s in a])
    g = np.array([s.slip[2] / disturbance.eval(s.t)[2] for s in a
                  if disturbance.eval(s.t)[2] != 0.0])
    assert v.max() > V_REF and v.min() < -V_REF
    assert np.count_nonzero(np.diff(np.sign(v[np.abs(v) > 1e-3])))
    assert g.max() == 1.0 and g.min() == -1.0 and np.any(np.abs(g) < 1e-6)


def test_saturation_holds_per_wheel_and_is_flagged():
    plant = Plant()
    rng = np.random.default_rng(3)
    for tau in rng.uniform(-40, 40, size=(500, 2)):
        s = plant.step(tau, TS)
        assert np.all(np.abs(s.applied_torque) <= 10.0)
        np.testing.assert_array_equal(s.applied_torque, np.clip(tau, -10, 10))
        assert s.saturated == bool(np.any(np.abs(tau) > 10.0))


def _fine_samples(plant, torques, sub=10):
    """Step each control period in ``sub`` equal pieces; return per-period sample lists."""
    periods = []
    for tau in torques:
        samples = [plant.state]
        samples += [plant.step(tau, TS / sub) for _ in range(sub)]
        periods.append(samples)
    return periods


def _simpson(values, h):
    v = np.asarray(values)
    return h / 3.0 * (v[0] + v[-1] + 4.0 * v[1:-1:2].sum(axis=0) + 2.0 * v[2:-1:2].sum(axis=0))


def test_slip_and_skid_explain_the_gap_between_displacement_and_integrated_wheel_velocity():
    plant = Plant(disturbance=PaperDisturbance())
    torques = np.repeat(random_torques(4, 40, high=8.0), 50, axis=0)  # 20 s, 0.5 s holds
    start = plant.state.pose.copy()
    wheel_int = np.zeros(3)
    slip_int = np.zeros(3)
    h = TS / 10
    for samples in _fine_samples(plant, torques):
        th = np.array([s.pose[2] for s in samples])
        om = np.array([s.wheel_velocity for s in samples])
        eta = np.array([s.slip[:2] for s in samples])
        mu = np.array([s.slip[2] for s in samples])
        s_om = np.column_stack([np.cos(th) * om[:, 0], np.sin(th) * om[:, 0], om[:, 1]])
        s_eta = np.column_stack([np.cos(th) * eta[:, 0], np.sin(th) * eta[:, 0], eta[:, 1]])
        rho = np.column_stack([-mu * np.sin(th), mu * np.cos(th), np.zeros_like(mu)])
        wheel_int += _simpson(s_om, h)
        slip_int += _simpson(-s_eta + rho, h)
    disp = plant.state.pose - start
    disp[2] = plant.state_vector()[3] - start[2]  # unwrapped heading change
    assert np.max(np.abs(disp - wheel_int - slip_int)) < 1e-9
    assert np.linalg.norm(slip_int[:2]) > 0.3  # the slip terms are large here


@pytest.mark.parametrize('disturbance, closes', [(NO_DISTURBANCE, True),
                                                  (PaperDisturbance(), False)])
def test_energy_bookkeeping_closes_without_disturbance(disturbance, closes):
    plant = Plant(disturbance=disturbance)
    torques = random_torques(5, 1000, high=10.0)
    p = VehicleParams()
    work = 0.0
    for samples in _fine_samples(plant, torques):
        tau = samples[-1].applied_torque
        force, torque = input_matrix(p) @ tau
        power = [force * s.body_twist[0] + torque * s.body_twist[2] for s in samples]
        work += _simpson(power, TS / 10)
    nu = plant.state.body_twist[[0, 2]]
    kinetic = 0.5 * M_E * nu[0] ** 2 + 0.5 * I_E * nu[1] ** 2
    gap = abs(kinetic - work)
    assert kinetic > 1.0  # J, a real exchange of energy
    if closes:
        assert gap < 1e-9 * max(1.0, abs(work))
    else:
        assert gap > 1e-3


def test_lumped_disturbance_matches_finite_difference_of_wheel_velocity():
    p = VehicleParams()
    plant = Plant(disturbance=PaperDisturbance())
    run(plant, random_torques(6, 300, high=9.0))
    tau = np.array([4.0, -2.0])
    h = 1e-4
    before = plant.step(tau, h)
    mid = plant.step(tau, h)
    after = plant.step(tau, h)
    omega_dot = (after.wheel_velocity - before.wheel_velocity) / (2 * h)
    expected = inertia_matrix(p) @ omega_dot - input_matrix(p) @ mid.applied_torque
    np.testing.assert_allclose(mid.lumped_disturbance, expected, rtol=0, atol=1e-5)
    assert np.linalg.norm(mid.lumped_disturbance) > 0.05


def test_lumped_disturbance_is_minus_b_tau_d_for_constant_torque_disturbance_at_rest():
    plant = Plant(disturbance=ConstantDisturbance(tau_d_r=0.5, tau_d_l=-0.25))
    s = plant.state
    np.testing.assert_allclose(s.lumped_disturbance,
                               [-(0.25) / R, -B_HALF * 0.75 / R], rtol=1e-14)


def test_reset_sets_wheel_velocity_and_body_velocity_is_omega_minus_eta():
    plant = Plant(disturbance=PaperDisturbance(scaling='constant'))
    s = plant.reset(pose=(1.0, 2.0, 3.0), velocity=(0.4, -0.1), t=2.0)
    np.testing.assert_array_equal(s.wheel_velocity, [0.4, -0.1])
    np.testing.assert_allclose(s.body_twist, [0.4 - 0.03 * math.sin(0.4), 0.03, -0.13],
                               rtol=1e-14)
    assert s.t == 2.0 and s.pose.tolist() == [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(s.applied_torque, [0.0, 0.0])


@pytest.mark.parametrize('velocity', [(0.4, -0.1), (-0.2, 0.3), (0.0, 0.7), (0.0, 0.0),
                                      (1.5, -2.0)])
def test_reset_with_motion_scaling_solves_omega_equals_nu_plus_scaled_eta(velocity):
    # Under motion scaling η depends on ν, so reset solves ν + η(t, ν) = Ω (bisection):
    # the reported wheel velocity is the requested one to rounding, not bit for bit.
    plant = Plant(disturbance=PaperDisturbance())
    s = plant.reset(velocity=velocity, t=2.0)
    np.testing.assert_allclose(s.wheel_velocity, velocity, rtol=0, atol=1e-15)
    n1, n2 = s.body_twist[[0, 2]]
    g, _, sy = motion_scales(n1, n2)
    np.testing.assert_allclose(s.slip, [g * 0.03 * math.sin(0.4), sy * 0.03, g * 0.03],
                               rtol=1e-12, atol=1e-18)
    if velocity == (0.0, 0.0):
        assert s.body_twist.tolist() == [0.0, 0.0, 0.0]  # exactly at rest


def test_a_parked_robot_without_torque_stays_put_under_motion_scaling():
    # slip and skid vanish at rest: with τd off nothing moves at all
    plant = Plant(disturbance=PaperDisturbance(torque_amplitude=0.0))
    plant.reset(pose=(1.0, -2.0, 0.5))
    for _ in range(3000):
        s = plant.step((0.0, 0.0), TS)
    assert s.pose.tolist() == [1.0, -2.0, 0.5]
    assert s.slip.tolist() == [0.0, 0.0, 0.0] and s.wheel_velocity.tolist() == [0.0, 0.0]
    # the paper's constant model slides and spins the same robot (0.03 m/s, 0.03 rad/s)
    plant = Plant(disturbance=PaperDisturbance(torque_amplitude=0.0, scaling='constant'))
    plant.reset(pose=(1.0, -2.0, 0.5))
    for _ in range(3000):
        s = plant.step((0.0, 0.0), TS)
    assert np.hypot(s.pose[0] - 1.0, s.pose[1] + 2.0) > 0.5 and abs(s.pose[2] - 0.5) > 0.5


def test_with_torque_disturbance_a_parked_robot_moves_only_as_tau_d_alone_moves_it():
    # τd is a wheel torque and is not scaled; slip and skid add (almost) nothing at rest
    torques = np.zeros((3000, 2))
    full = run(Plant(disturbance=PaperDisturbance()), torques)
    tau_d_only = run(Plant(disturbance=PaperDisturbance(slip_amplitude=0.0)), torques)
    gap = max(np.hypot(*(a.pose[:2] - b.pose[:2])) for a, b in zip(full, tau_d_only,
                                                                   strict=True))
    assert gap < 1e-4  # m over 30 s (measured ≈ 1.4e-5 m: the skid at mm/s is ~1e-7 m/s)
    assert np.hypot(*full[-1].pose[:2]) > 0.05  # τd alone does roll it (zero torque)


@pytest.mark.parametrize('v', [0.45, 0.6, 2.0])
def test_at_or_above_the_reference_speed_the_full_profile_acts(v):
    plant = Plant(disturbance=PaperDisturbance())
    for t in (0.0, 3.7, 11.0):
        for sign in (1.0, -1.0):
            s = plant.reset(velocity=(sign * v + 0.03 * sign * math.sin(0.2 * t), 0.0), t=t)
            assert abs(s.body_twist[0]) >= V_REF
            eta1, eta2, mu, *_ = plant.disturbance.eval(t)
            np.testing.assert_array_equal(s.slip, [sign * eta1, eta2, sign * mu])


def test_between_rest_and_the_reference_speed_the_scale_is_the_smootherstep():
    plant = Plant(disturbance=PaperDisturbance())
    for v in np.linspace(-0.44, 0.44, 23):
        s = plant.reset(velocity=(v, 0.0), t=1.0)
        n1, n2 = s.body_twist[[0, 2]]
        g, _, sy = motion_scales(n1, n2)
        assert s.slip[2] == pytest.approx(0.03 * g, rel=1e-13, abs=1e-18)
        assert s.slip[1] == pytest.approx(0.03 * sy, rel=1e-13, abs=1e-18)
        assert abs(s.slip[2]) < 0.03 or v == 0.0
        assert np.sign(s.slip[2]) == np.sign(n1)


def _drive_straight(disturbance, v, steps=500):
    """Hold wheel speed (v, 0) with a P loop from speed v at t = 2 s; yield the states."""
    plant = Plant(disturbance=disturbance)
    plant.reset(velocity=(v, 0.0), t=2.0)
    for _ in range(steps):
        om = plant.state.wheel_velocity
        force, torque = 80.0 * (v - om[0]), -30.0 * om[1]
        yield plant.step((R / 2) * np.array([force + torque / B_HALF,
                                             force - torque / B_HALF]), TS)


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_lateral_skid_and_longitudinal_slip_follow_the_direction_of_travel(sign):
    for s in _drive_straight(PaperDisturbance(torque_amplitude=0.0), sign * 0.5):
        # the body slides to its left going forward and to its right reversing
        assert np.sign(s.slip[2]) == sign and np.sign(s.body_twist[1]) == sign
        assert abs(s.body_twist[0]) > V_REF and abs(s.slip[2]) == 0.03
        assert s.slip[0] == pytest.approx(sign * 0.03 * math.sin(0.2 * s.t), abs=1e-17)
        assert s.slip[1] == 0.03  # the yaw slip is unsigned: full at 0.5 m/s either way
    # the paper's constant model slides the reversing robot to its left too
    for s in _drive_straight(PaperDisturbance(scaling='constant'), sign * 0.5, steps=50):
        assert s.body_twist[1] == 0.03 and s.slip[0] == 0.03 * math.sin(0.2 * s.t)


@pytest.mark.parametrize('w', [0.0, 0.3, 0.6, 1.0])
def test_yaw_slip_scales_with_the_wheel_contact_speed_and_acts_turning_in_place(w):
    plant = Plant(disturbance=PaperDisturbance())
    s = plant.reset(velocity=(0.0, w), t=1.0)
    n2 = s.body_twist[2]
    assert s.body_twist[0] == 0.0 and s.slip[0] == 0.0 and s.slip[2] == 0.0
    expected = 0.03 * smootherstep(B_HALF * abs(n2) / V_REF)[0]
    assert s.slip[1] == pytest.approx(expected, rel=1e-13, abs=1e-18)
    if B_HALF * abs(n2) >= V_REF:
        assert s.slip[1] == 0.03
    if w == 0.0:
        assert s.slip[1] == 0.0


def test_applied_slip_of_the_profile_is_what_the_plant_publishes():
    dist = PaperDisturbance()
    plant = Plant(disturbance=dist)
    for s in run(plant, random_torques(9, 300, high=6.0)):
        np.testing.assert_array_equal(
            s.slip, dist.applied(s.t, s.body_twist[[0, 2]], B_HALF))


def _old_rhs(t, th, n1, n2, tr, tl, m_e, i_e, m_s, md):
    mu, tdr, tdl, mu_dot = 0.03, 0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t), 0.0
    wr, wl = tr - tdr, tl - tdl
    force, torque = (wr + wl) / R, B_HALF * (wr - wl) / R
    c, s = math.cos(th), math.sin(th)
    return (c * n1 - s * mu, s * n1 + c * mu, n2,
            (force + md * n2 * n2 + m_s * mu * n2) / m_e,
            (torque - md * n2 * n1 - md * mu_dot) / i_e)


def _old_constant_model_step(x, tr, tl, t0, t_end, m_e, i_e, m_s, md):
    """The kernel before the motion scaling, transcribed: paper profile, 4 RK4 sub-steps."""
    h = (t_end - t0) / 4
    for i in range(4):
        ta = t0 + i * h
        tb = t_end if i == 3 else t0 + (i + 1) * h
        hh = tb - ta
        tm = ta + 0.5 * hh
        a = _old_rhs(ta, x[2], x[3], x[4], tr, tl, m_e, i_e, m_s, md)
        b = _old_rhs(tm, x[2] + 0.5 * hh * a[2], x[3] + 0.5 * hh * a[3],
                     x[4] + 0.5 * hh * a[4], tr, tl, m_e, i_e, m_s, md)
        c = _old_rhs(tm, x[2] + 0.5 * hh * b[2], x[3] + 0.5 * hh * b[3],
                     x[4] + 0.5 * hh * b[4], tr, tl, m_e, i_e, m_s, md)
        d = _old_rhs(tb, x[2] + hh * c[2], x[3] + hh * c[3], x[4] + hh * c[4], tr, tl,
                     m_e, i_e, m_s, md)
        w = hh / 6.0
        for j in range(5):
            x[j] = x[j] + w * (a[j] + 2.0 * b[j] + 2.0 * c[j] + d[j])
    return x


def test_constant_scaling_reproduces_the_old_model_bit_for_bit():
    p = VehicleParams()
    plant = Plant(disturbance=PaperDisturbance(scaling='constant'))
    plant.reset(pose=(0.5, -0.2, 0.3), velocity=(0.1, 0.05))
    x, t = plant.state_vector()[1:], 0.0
    consts = (p.effective_mass, p.effective_inertia, p.translating_mass, p.first_moment)
    for k, tau in enumerate(random_torques(10, 400)):
        s = plant.step(tau, TS)
        tr, tl = np.clip(tau, -10.0, 10.0)
        x = _old_constant_model_step(x.copy(), tr, tl, t, (k + 1) * TS, *consts)
        t = (k + 1) * TS
        assert plant.state_vector()[1:].tolist() == x.tolist()
        eta1, mu = 0.03 * math.sin(0.2 * t), 0.03
        assert s.slip.tolist() == [eta1, 0.03, mu]
        assert s.wheel_velocity.tolist() == [x[3] + eta1, x[4] + 0.03]
        tdr, tdl = 0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t)
        assert s.lumped_disturbance.tolist() == [
            p.effective_mass * (0.03 * 0.2 * math.cos(0.2 * t)) - (tdr + tdl) / R
            + p.first_moment * x[4] * x[4] + p.translating_mass * mu * x[4],
            p.effective_inertia * 0.0 - B_HALF * (tdr - tdl) / R
            - p.first_moment * x[4] * x[3] - p.first_moment * 0.0,
        ]


def test_lumped_disturbance_includes_the_rate_of_the_motion_scaling():
    # in 0 < |ν1| < v_ref the scale changes with ν̇, and Ω̇ = ν̇ + η̇ must include it
    p = VehicleParams()
    plant = Plant(disturbance=PaperDisturbance(slip_amplitude=0.3))
    plant.reset(velocity=(0.2, 0.3), t=4.0)
    tau = np.array([6.0, 2.0])
    h = 1e-4
    before = plant.step(tau, h)
    mid = plant.step(tau, h)
    after = plant.step(tau, h)
    assert 0.05 < mid.body_twist[0] < V_REF
    omega_dot = (after.wheel_velocity - before.wheel_velocity) / (2 * h)
    expected = inertia_matrix(p) @ omega_dot - input_matrix(p) @ mid.applied_torque
    np.testing.assert_allclose(mid.lumped_disturbance, expected, rtol=0, atol=1e-5)
    # the scaling's own rate is a large part of it here
    t = mid.t
    n1, n2 = mid.body_twist[[0, 2]]
    g, _, sy = motion_scales(n1, n2)
    profile_rate_only = M_E * g * 0.3 * 0.2 * math.cos(0.2 * t)
    assert abs(mid.lumped_disturbance[0] - (
        profile_rate_only - (mid.disturbance_torque.sum()) / R
        + M_BODY * D * n2**2 + M_S * mid.slip[2] * n2)) > 0.1


def test_heading_is_wrapped_like_geometry_wrap_angle():
    plant = Plant(disturbance=NO_DISTURBANCE)
    plant.reset(velocity=(0.0, 2.0))
    for _ in range(800):
        s = plant.step((10.0, -10.0), TS)
        assert s.pose[2] == wrap_angle(plant.state_vector()[3])
    assert plant.state_vector()[3] > 2 * math.pi


def test_time_is_t0_plus_k_dt():
    plant = Plant()
    plant.reset(t=1.0)
    for _ in range(1000):
        s = plant.step((0.0, 0.0), TS)
    assert s.t == 1.0 + 1000 * TS


@pytest.mark.parametrize('tau', [(math.nan, 0.0), (0.0, math.inf), (1.0,), (1.0, 2.0, 3.0),
                                 np.zeros((2, 1)), 'ab', None, ('a', 1.0)])
def test_bad_torque_commands_are_rejected_and_leave_the_state_unchanged(tau):
    plant = Plant()
    plant.step((1.0, 1.0), TS)
    before = plant.state_vector()
    with pytest.raises(InputError, match='torque command'):
        plant.step(tau, TS)
    np.testing.assert_array_equal(plant.state_vector(), before)
    assert np.all(np.isfinite(plant.step((1.0, 1.0), TS).pose))


@pytest.mark.parametrize('dt', [0.0, -0.01, math.nan, math.inf])
def test_bad_dt_is_rejected(dt):
    with pytest.raises(InputError, match='dt'):
        Plant().step((0.0, 0.0), dt)


def test_state_arrays_are_read_only_and_independent_between_steps():
    plant = Plant()
    a = plant.step((1.0, 1.0), TS)
    b = plant.step((1.0, 1.0), TS)
    assert a.pose[0] != b.pose[0] or a.wheel_velocity[0] != b.wheel_velocity[0]
    with pytest.raises(ValueError):
        a.pose[0] = 1.0
