"""ESO (eqs. 30–32) on a noise-free linear system.

It converges to a constant disturbance at the designed rate p = exp(−ω_o Ts) (double
pole); the system is simulated with SciPy.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ppc_ros.control.eso import ExtendedStateObserver, eso_gains, eso_pole
from ppc_ros.errors import ConfigError, InputError

TS = 0.01


def simulate_truth(z, n, u_of_k, y0):
    """Ω̇ = u(t) + z with u held over each period (scipy, tight tolerances)."""
    ys = [np.array(y0, dtype=float)]
    for k in range(n):
        u = u_of_k(k)
        sol = solve_ivp(lambda t, y, u=u: u + z, (0, TS), ys[-1], rtol=1e-12, atol=1e-14)
        ys.append(sol.y[:, -1])
    return np.array(ys)


@pytest.mark.parametrize('bandwidth', [10.0, 40.0, 120.0])
def test_constant_disturbance_error_decays_as_double_pole(bandwidth):
    z = np.array([0.7, -1.3])
    n = int(30 / (bandwidth * TS)) + 20
    u_of_k = lambda k: np.array([math.sin(0.05 * k), 0.3 * math.cos(0.1 * k)])  # noqa: E731
    y = simulate_truth(z, n, u_of_k, [0.2, -0.1])
    eso = ExtendedStateObserver(bandwidth, TS)
    err = []
    for k in range(n + 1):
        _, z_hat = eso.update(y[k], u_of_k(k - 1) if k > 0 else np.zeros(2))
        err.append(z_hat - z)
    err = np.array(err)
    p = eso_pole(bandwidth, TS)
    # (k+1)-th error of a double pole: e_k = (a + b k) p^k, i.e. e_k / p^k is affine in k.
    ks = np.arange(1, int(15 / (bandwidth * TS)) + 1)
    for ch in range(2):
        scaled = err[ks, ch] / p**ks
        coef = np.polyfit(ks, scaled, 1)
        resid = scaled - np.polyval(coef, ks)
        assert np.max(np.abs(resid)) <= 1e-6 * np.max(np.abs(scaled))
    assert np.all(np.abs(err[-1]) < 1e-6 * np.max(np.abs(z)) + 1e-12)


def test_gains_place_both_poles_and_match_continuous_limit():
    for w in (5.0, 40.0, 150.0):
        l1, l2 = eso_gains(w, TS)
        a = np.array([[1.0, TS], [0.0, 1.0]])
        c = np.array([[1.0, 0.0]])
        lvec = np.array([[l1], [l2]])
        eig = np.linalg.eigvals(a - lvec @ c @ a)
        np.testing.assert_allclose(eig, [math.exp(-w * TS)] * 2, atol=1e-6)
    l1, l2 = eso_gains(1.0, 1e-4)
    assert l1 / 1e-4 == pytest.approx(2.0, rel=1e-3)
    assert l2 / 1e-4 == pytest.approx(1.0, rel=1e-3)


def test_euler_discretised_continuous_gains_would_be_unstable_where_ours_are_not():
    w = 250.0  # ω_o Ts = 2.5: the Euler form's double pole 1 − ω_o Ts = −1.5
    a = np.array([[1.0, TS], [0.0, 1.0]])
    c = np.array([[1.0, 0.0]])
    euler = a - np.array([[2 * w * TS], [w * w * TS]]) @ c
    assert np.max(np.abs(np.linalg.eigvals(euler))) > 1.0
    l1, l2 = eso_gains(w, TS)
    ours = a - np.array([[l1], [l2]]) @ c @ a
    assert np.max(np.abs(np.linalg.eigvals(ours))) < 1.0


def test_input_validation():
    with pytest.raises(ConfigError):
        eso_gains(0.0, TS)
    eso = ExtendedStateObserver(40.0, TS)
    with pytest.raises(InputError):
        eso.update([1.0, 2.0, 3.0], [0.0, 0.0])
