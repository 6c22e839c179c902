"""Closed loop plant + controller (no planner) tracking pure-rolling references.

Errors are reference − actual in the *reference robot's* frame (along-track x, cross-track
y, heading θ; ``TrackingRun.error_ref``). Targets: the paper's Fig. 4d std, x ≤ 1 cm,
y ≤ 1.3 cm, θ ≤ 0.009 rad, evaluated after the 5 s start from rest (straight: 5–16 s, its
constant-speed part), with the shipped gains and the skid compensation off (``tuned``, the
paper's EPKC) and with the shipped settings (``skid``: compensation on). The plant's default
skid scales with motion (docs/model.md, M5); under the paper's constant skid
(``scaling: constant``) turning in place meets them with the skid lever, at the
along-track offset μ/ω_r the skid forces on any controller that holds the heading, and the
reversing segment cannot (docs/controller.md §8: the crab angle flips sign at v_r = 0), and
what is checked there instead.
"""

from pathlib import Path

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings
from ppc_ros.control.closed_loop import run_tracking, tracking_stats
from ppc_ros.control.trajectories import reference_profile
from ppc_ros.model import VehicleParams
from ppc_ros.plant.disturbance import ConstantDisturbance, PaperDisturbance

TARGET = np.array([0.01, 0.013, 0.009])
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'controller.yaml'
WINDOW = {'straight': (5.0, 16.0), 'circle': (5.0, None), 'figure_eight': (5.0, None)}
NO_SKID = ConstantDisturbance(eta1=0.03, eta2=0.03, mu=0.0, tau_d_r=0.02, tau_d_l=-0.02)
#: The paper's literal model: its skid acts at rest too (the default scales it with speed).
PAPER_CONSTANT = PaperDisturbance(scaling='constant')


@pytest.fixture(scope='module')
def skid():
    """The shipped settings: lateral-skid compensation on (docs/controller.md §2b)."""
    shipped = ControllerSettings.from_yaml(CONFIG)
    assert shipped.skid_observer_bandwidth == 5.0
    return shipped


@pytest.fixture(scope='module')
def tuned(skid):
    """The paper's EPKC + ESO: shipped gains, skid compensation off, default rest gain."""
    return skid.replace(skid_observer_bandwidth=0.0,
                        k_theta_rest=ControllerSettings().k_theta_rest)


def check_torques(run, tau_max=10.0):
    assert not run.diverged
    assert np.max(np.abs(run.torque)) <= tau_max + 1e-12
    assert np.max(np.abs(run.applied_torque)) <= tau_max + 1e-12


@pytest.mark.parametrize('compensated', [False, True])
@pytest.mark.parametrize('name', sorted(WINDOW))
def test_tracking_meets_paper_std_under_paper_disturbance(tuned, skid, name, compensated):
    run = run_tracking(reference_profile(name), skid if compensated else tuned)
    check_torques(run)
    win = tracking_stats(run, *WINDOW[name])
    std = np.array(win['error_ref']['std'])
    assert np.all(std <= TARGET), std
    # paper: "most position errors within 2 cm"
    assert np.all(np.array(win['error_ref']['max_abs'][:2]) <= 0.02)
    full = tracking_stats(run)
    # over the whole run, start from rest (and the straight's stop) included, the position
    # error std still meets the target; the skid drift at v_r -> 0 bounds the peak
    assert np.all(np.array(full['error_ref']['std'][:2]) <= TARGET[:2])
    assert np.max(np.abs(run.error_ref[:, :2])) <= 0.06


@pytest.mark.parametrize('name', sorted(WINDOW))
def test_eso_off_is_measurably_worse(tuned, name):
    ref = reference_profile(name)
    on = tracking_stats(run_tracking(ref, tuned), *WINDOW[name])
    off_run = run_tracking(ref, tuned.replace(use_eso=False))
    check_torques(off_run)
    off = tracking_stats(off_run, *WINDOW[name])
    pose_ratio = off['error_ref']['rms'][0] / on['error_ref']['rms'][0]
    vel_ratio = np.array(off['velocity_error']['rms']) / np.array(on['velocity_error']['rms'])
    assert pose_ratio >= 1.4, pose_ratio          # measured 1.7-2.0 (along-track RMS)
    assert np.all(vel_ratio >= 20.0), vel_ratio   # measured ~25-9000 (velocity error RMS)


@pytest.mark.parametrize('name', ['straight', 'circle', 'figure_eight', 'reversing',
                                  'turn_in_place'])
def test_eso_estimate_follows_true_lumped_disturbance(tuned, name):
    run = run_tracking(reference_profile(name), tuned)
    st = tracking_stats(run, 1.0)
    err = np.array(st['eso_rms_error'])
    truth = np.array(st['lumped_rms'])
    # measured: ≤ 2 % of the truth RMS on circle/figure-eight/turning, ≤ 0.04 N(·m) abs.
    assert np.all(err <= 0.03 * truth + 0.05), (err, truth)


def test_eso_keeps_targets_with_a_wrong_nominal_model(tuned):
    """M0 30 % light and B0 from a 5 % wrong geometry: the ESO absorbs the model error."""
    nominal = VehicleParams(m=40.0, b=0.8, r=0.3)
    s = tuned.replace(nominal_inertia_scale=0.8)
    for name in ('circle', 'figure_eight'):
        run = run_tracking(reference_profile(name), s, nominal=nominal)
        check_torques(run)
        std = np.array(tracking_stats(run, *WINDOW[name])['error_ref']['std'])
        assert np.all(std <= TARGET), (name, std)


@pytest.mark.parametrize('name', ['reversing', 'turn_in_place'])
def test_reversing_and_turning_in_place_meet_targets_without_lateral_skid(tuned, name):
    run = run_tracking(reference_profile(name), tuned, disturbance=NO_SKID)
    check_torques(run)
    std = np.array(tracking_stats(run)['error_ref']['std'])
    assert np.all(std <= TARGET), std


def test_turn_in_place_meets_std_at_the_offset_the_skid_forces(tuned, skid):
    """Turning in place under the skid, the lever holds the forced offset steady.

    Holding θ = θ_r at v_r = 0, the lateral position b obeys ḃ = μ − ω_r a (a: along the
    heading), so mean(a) = μ/ω_r (6 cm at 0.5 rad/s) for every controller. Only the
    paper's constant skid acts at v = 0, so this runs the ``constant`` scaling.
    """
    ref = reference_profile('turn_in_place')
    run = run_tracking(ref, skid, disturbance=PAPER_CONSTANT)
    check_torques(run)
    win = tracking_stats(run, 5.0)
    std = np.array(win['error_ref']['std'])
    assert np.all(std <= TARGET), std                        # measured 0.43, 0.34 cm, 5e-5
    mean = np.array(win['error_ref']['mean'])
    assert mean[0] == pytest.approx(-0.03 / 0.5, abs=0.005), mean   # measured −6.3 cm
    assert abs(mean[1]) <= 0.01, mean                          # measured −0.2 cm
    plain = run_tracking(ref, tuned, disturbance=PAPER_CONSTANT)
    plain_std = np.array(tracking_stats(plain, 5.0)['error_ref']['std'])
    assert plain_std[1] >= 4.0 * TARGET[1], plain_std         # measured 7.5 cm


def test_reversing_under_paper_disturbance_stays_bounded_and_skid_compensation_helps(tuned,
                                                                                    skid):
    # the paper's constant skid, which keeps pushing left through v_r = 0 (the crab flip)
    ref = reference_profile('reversing')
    run = run_tracking(ref, skid, disturbance=PAPER_CONSTANT)
    check_torques(run)
    assert np.max(np.hypot(run.error_ref[:, 0], run.error_ref[:, 1])) <= 0.08
    # heading: the crab angle arcsin(μ/v_r) needed against the 3 cm/s skid flips sign
    # through v_r = 0 (±0.1 rad at 0.3 m/s); it stays well short of a lost heading
    assert np.max(np.abs(run.error_ref[:, 2])) <= 0.4
    std = np.array(tracking_stats(run, 5.0)['error_ref']['std'])
    plain = run_tracking(ref, tuned, disturbance=PAPER_CONSTANT)
    check_torques(plain)
    assert np.max(np.hypot(plain.error_ref[:, 0], plain.error_ref[:, 1])) <= 0.12
    plain_std = np.array(tracking_stats(plain, 5.0)['error_ref']['std'])
    assert std[1] <= 0.7 * plain_std[1], (std, plain_std)   # measured 1.5 vs 2.4 cm
    # the heading spread is the crab flip either way (measured 0.140 vs 0.148 rad)
    assert std[2] <= 1.1 * plain_std[2], (std, plain_std)


@pytest.mark.parametrize('compensated', [False, True])
def test_reversing_under_the_motion_scaled_skid_meets_the_position_targets(tuned, skid,
                                                                           compensated):
    # the default plant: the skid follows the direction of travel and vanishes at rest, so
    # no crab flip; the crab angle μ/|v_r| still varies with the speed (0 at rest, ≤ 0.08
    # rad), and holding the reference heading costs a heading spread (measured 0.028 rad
    # tuned, 0.030 rad skid: above Fig. 4d's 0.009 rad; the skid bound allows ≈ 3e-4 rad)
    run = run_tracking(reference_profile('reversing'), skid if compensated else tuned)
    check_torques(run)
    std = np.array(tracking_stats(run, 5.0)['error_ref']['std'])
    assert np.all(std[:2] <= TARGET[:2]), std   # measured 0.07, 0.95 cm / 0.10, 0.28 cm
    assert std[2] <= 0.04, std


def test_turn_in_place_heading_needs_the_rest_gain(tuned):
    ref = reference_profile('turn_in_place')
    run = run_tracking(ref, tuned)
    check_torques(run)
    assert tracking_stats(run)['error_ref']['std'][2] <= TARGET[2]
    drift = run_tracking(ref, tuned.replace(k_theta_rest=0.0))
    # without kθ0 the yaw slip η2 = 0.03 rad/s integrates into the heading unopposed
    assert abs(drift.error_ref[-1, 2]) >= 0.3
