"""Plant against independent truth: closed forms, scipy's solve_ivp, quadrature, energy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ppc_ros.errors import InputError
from ppc_ros.geometry import wrap_angle
from ppc_ros.model import VehicleParams, coriolis_h1, inertia_matrix, input_matrix
from sim_node.disturbance import ConstantDisturbance, PaperDisturbance, PwlDisturbance
from sim_node.plant import NO_DISTURBANCE, Plant

# Paper §IV values, written out here so the test does not trust model.py's properties.
B_HALF, R, D, M_BODY, M_W, J_C, J_W, J_M = 0.76, 0.29, 0.59, 49.0, 1.9, 14.0, 0.008, 0.0034
M_S = M_BODY + 2 * M_W
M_E = M_S + 2 * J_W / R**2
I_E = J_C + M_BODY * D**2 + 2 * M_W * B_HALF**2 + 2 * J_M + 2 * J_W * B_HALF**2 / R**2
TS = 0.01


def paper_profile(t):
    """SPEC §2 literally: [η1, η2, μ] = 0.03·[sin 0.2t, 1, 1], τd = 0.02·[cos 0.4t, sin 0.4t]."""
    eta = np.array([0.03 * math.sin(0.2 * t), 0.03])
    mu, mu_dot = 0.03, 0.0
    tau_d = np.array([0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t)])
    return eta, mu, mu_dot, tau_d


def no_profile(t):
    return np.zeros(2), 0.0, 0.0, np.zeros(2)


PAPER_PARAMS = VehicleParams()


def reference_rhs(t, s, tau, profile, p=PAPER_PARAMS):
    """Slow, obvious transcription of docs/model.md (M1–M2) with model.py's matrices."""
    x, y, th, n1, n2 = s
    eta, mu, mu_dot, tau_d = profile(t)
    nu = np.array([n1, n2])
    tau_sat = np.clip(tau, -p.tau_max, p.tau_max)
    h_skid = np.array([-M_S * mu * n2, M_BODY * D * mu_dot])
    rhs = input_matrix(p) @ (tau_sat - tau_d) - coriolis_h1(p, n2) @ nu - h_skid
    nu_dot = np.linalg.solve(inertia_matrix(p), rhs)
    xdot = np.array([[math.cos(th), 0.0], [math.sin(th), 0.0], [0.0, 1.0]]) @ nu
    xdot += mu * np.array([-math.sin(th), math.cos(th), 0.0])
    return np.concatenate([xdot, nu_dot])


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


def _solve_ivp_reference(x0, torques, profile):
    s, out = np.asarray(x0, float), []
    for k, tau in enumerate(torques):
        sol = solve_ivp(reference_rhs, (k * TS, (k + 1) * TS), s, method='DOP853',
                        rtol=1e-11, atol=1e-13, args=(tau, profile))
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


@pytest.mark.slow
def test_integrator_agrees_with_solve_ivp_over_30s_of_random_torques_with_paper_disturbances():
    torques = random_torques(1, 3000)
    plant = Plant(disturbance=PaperDisturbance())
    plant.reset(pose=(0.5, -0.2, 0.3), velocity=(0.1, 0.05))
    ref = _solve_ivp_reference(
        [0.5, -0.2, 0.3, 0.1 - 0.0, 0.05 - 0.03], torques, paper_profile,
    )
    states = run(plant, torques)
    pose = np.array([s.pose for s in states])
    omega = np.array([s.wheel_velocity for s in states])
    eta = np.array([paper_profile((k + 1) * TS)[0] for k in range(len(torques))])
    assert np.max(np.abs(pose[:, :2] - ref[:, :2])) < 1e-8  # m
    heading_err = [wrap_angle(a - b) for a, b in zip(pose[:, 2], ref[:, 2], strict=True)]
    assert np.max(np.abs(heading_err)) < 1e-9  # rad
    assert np.max(np.abs(omega - (ref[:, 3:] + eta))) < 1e-9  # m/s, rad/s
    # the run is not trivial: it moves metres and turns
    assert np.ptp(ref[:, 0]) + np.ptp(ref[:, 1]) > 1.0 and np.ptp(ref[:, 2]) > 0.5


# The PWL case has knots off the step grid and a period wrap: the kernel splits sub-steps
# there, so RK4 keeps its order despite the jumps of μ̇.
@pytest.mark.parametrize('disturbance', [PaperDisturbance(), PwlDisturbance(**PWL)])
def test_halving_the_internal_step_changes_a_30s_trajectory_by_less_than_1mm(disturbance):
    torques = random_torques(2, 3000, high=10.0)
    coarse, fine = (Plant(disturbance=disturbance, max_substep=h) for h in (0.0025, 0.00125))
    a, b = run(coarse, torques), run(fine, torques)
    err = max(np.hypot(*(sa.pose[:2] - sb.pose[:2])) for sa, sb in zip(a, b, strict=True))
    assert err < 1e-3
    # and RK4 at 2.5 ms is far better than required (measured ≈3e-12 m)
    assert err < 1e-9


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
    plant = Plant(disturbance=PaperDisturbance())
    s = plant.reset(pose=(1.0, 2.0, 3.0), velocity=(0.4, -0.1), t=2.0)
    np.testing.assert_array_equal(s.wheel_velocity, [0.4, -0.1])
    np.testing.assert_allclose(s.body_twist, [0.4 - 0.03 * math.sin(0.4), 0.03, -0.13],
                               rtol=1e-14)
    assert s.t == 2.0 and s.pose.tolist() == [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(s.applied_torque, [0.0, 0.0])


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
