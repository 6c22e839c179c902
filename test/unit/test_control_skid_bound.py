"""The skid spread bound (ppc_ros.control.skid_bound).

Held against closed forms, an independent least-squares transcription, and the controller
it bounds.
"""

from pathlib import Path

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings
from ppc_ros.control.closed_loop import run_tracking
from ppc_ros.control.skid_bound import skid_spread_bound
from ppc_ros.control.trajectories import profile_velocity, reference_profile
from ppc_ros.plant.disturbance import PaperDisturbance

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'controller.yaml'
SIGMA = np.array([0.01, 0.013, 0.009])
MU = 0.03


def lstsq_bound(vr, wr, mu, sigma, dt, rho):
    """Eliminate the dynamics: E = G·(E0, u) + h, then plain weighted least squares."""
    n = vr.size
    nz = 3 + 2 * (n - 1) + 3           # E0, u, mean
    lin = np.zeros((n, 3, nz))
    aff = np.zeros((n, 3))
    lin[0, :, :3] = np.eye(3)
    for k in range(n - 1):
        a = np.array([[1.0, dt * wr[k], 0.0], [-dt * wr[k], 1.0, dt * vr[k]], [0, 0, 1.0]])
        lin[k + 1] = a @ lin[k]
        lin[k + 1, 0, 3 + 2 * k] -= dt
        lin[k + 1, 2, 4 + 2 * k] -= dt
        aff[k + 1] = a @ aff[k] + np.array([0.0, -dt * mu, 0.0])
    rows, rhs = [], []
    for k in range(n):
        for i in range(3):
            r = lin[k, i].copy()
            r[nz - 3 + i] -= 1.0
            rows.append(r / sigma[i] / np.sqrt(n))
            rhs.append(-aff[k, i] / sigma[i] / np.sqrt(n))
    for j in range(2 * (n - 1) + 3):   # the inputs and the means
        r = np.zeros(nz)
        r[3 + j] = np.sqrt(rho * dt)
        rows.append(r)
        rhs.append(0.0)
    z = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    err = np.einsum('kij,j->ki', lin, z) + aff
    return err, z[-3:]


def test_matches_an_independent_least_squares_transcription():
    rng = np.random.default_rng(3)
    vr = rng.uniform(-0.4, 0.4, 40)
    wr = rng.uniform(-0.5, 0.5, 40)
    b = skid_spread_bound(vr, wr, MU, SIGMA, dt=0.05, input_weight=1e-3)
    err, mean = lstsq_bound(vr, wr, MU, SIGMA, 0.05, 1e-3)
    np.testing.assert_allclose(b.error, err, atol=1e-9)
    np.testing.assert_allclose(b.mean, mean, atol=1e-9)


def test_constant_speed_needs_only_the_crab_angle():
    n = 600
    b = skid_spread_bound(np.full(n, 0.4), np.zeros(n), MU)
    assert b.normalized <= 1e-8
    assert b.mean[2] == pytest.approx(MU / 0.4, rel=1e-6)   # v E3 = μ (first order)


def test_turning_in_place_forces_the_along_track_offset():
    n = 600
    free = skid_spread_bound(np.zeros(n), np.full(n, 0.5), MU)
    assert free.normalized <= 1e-8
    assert free.mean[0] == pytest.approx(-MU / 0.5, rel=1e-6)  # ω E1 = −μ
    pinned = skid_spread_bound(np.zeros(n), np.full(n, 0.5), MU, pinned_mean=(0.0, None, None))
    assert abs(pinned.mean[0]) <= 1e-12
    assert pinned.normalized > 3.0                              # some axis must miss


@pytest.mark.parametrize('name', ['turn_in_place', 'reversing'])
def test_the_controller_does_not_beat_its_bound(name):
    ref = reference_profile(name)
    settings = ControllerSettings.from_yaml(CONFIG)
    # the bound is for a constant skid μ: the paper's literal model, not the motion-scaled one
    run = run_tracking(ref, settings.replace(skid_observer_bandwidth=5.0),
                       disturbance=PaperDisturbance(scaling='constant'))
    k0 = 500
    achieved = np.sum(run.error_ref[k0:].std(axis=0) ** 2 / SIGMA**2)
    v, w, _, _ = profile_velocity(name, run.times[k0:])
    bound = skid_spread_bound(v, w, MU)
    assert bound.normalized <= achieved, (bound.normalized, achieved)
