"""ppc_ros.model: parameter validation, matrices, wheel ↔ body conversions."""

import math

import numpy as np
import pytest

from ppc_ros.model import (
    VehicleParams,
    coriolis_h1,
    inertia_matrix,
    input_matrix,
    input_matrix_inverse,
    rotation_s,
    skid_rho,
    velocity_to_wheel_rates,
    wheel_rates_to_velocity,
    wheel_torques_to_wrench,
    wrench_to_wheel_torques,
)


def test_paper_values_are_the_defaults():
    p = VehicleParams()
    assert (p.b, p.r, p.d, p.m, p.m_w, p.J_c, p.J, p.J_m, p.tau_max) == (
        0.76, 0.29, 0.59, 49.0, 1.9, 14.0, 0.008, 0.0034, 10.0)


@pytest.mark.parametrize('name, value', [('m', 0.0), ('r', -0.1), ('J_c', math.inf),
                                         ('b', math.nan), ('d', -0.01), ('m_w', '2'),
                                         ('tau_max', True), ('J', 0.0)])
def test_invalid_parameters_are_rejected_naming_the_field(name, value):
    with pytest.raises(ValueError, match=f'VehicleParams.{name}'):
        VehicleParams(**{name: value})


def test_d_may_be_zero():
    assert VehicleParams(d=0).first_moment == 0.0


def test_wheel_speed_body_velocity_round_trip_and_geometry():
    p = VehicleParams()
    # a pure spin: wheels at ±1 rad/s → v = 0, ω = r/b
    assert wheel_rates_to_velocity(p, 1.0, -1.0) == pytest.approx((0.0, p.r / p.b))
    rng = np.random.default_rng(0)
    for v, w in rng.normal(size=(100, 2)):
        back = wheel_rates_to_velocity(p, *velocity_to_wheel_rates(p, v, w))
        assert back == pytest.approx((v, w), rel=1e-14, abs=1e-15)


def test_input_matrix_inverse_and_wrench_round_trip():
    p = VehicleParams()
    np.testing.assert_allclose(input_matrix(p) @ input_matrix_inverse(p), np.eye(2),
                               atol=1e-15)
    # equal wheel torques push, opposite ones turn (right wheel forward → +z yaw)
    assert wheel_torques_to_wrench(p, 1.0, 1.0) == pytest.approx((2 / p.r, 0.0))
    f, t = wheel_torques_to_wrench(p, 1.0, -1.0)
    assert f == 0.0 and t == pytest.approx(2 * p.b / p.r)
    for tr, tl in np.random.default_rng(1).uniform(-10, 10, size=(100, 2)):
        f, t = wheel_torques_to_wrench(p, tr, tl)
        np.testing.assert_allclose(input_matrix(p) @ [tr, tl], [f, t], rtol=1e-14)
        assert wrench_to_wheel_torques(p, f, t) == pytest.approx((tr, tl), abs=1e-13)


def test_kinematic_matrices_and_skew_symmetric_coriolis():
    th = 0.7
    np.testing.assert_allclose(rotation_s(th) @ [2.0, 0.5],
                               [2 * math.cos(th), 2 * math.sin(th), 0.5])
    rho = skid_rho(th, 0.1)
    # the skid is perpendicular to the heading, in the plane
    assert rho[0] * math.cos(th) + rho[1] * math.sin(th) == pytest.approx(0.0, abs=1e-17)
    assert math.hypot(rho[0], rho[1]) == pytest.approx(0.1) and rho[2] == 0.0
    p = VehicleParams()
    h1 = coriolis_h1(p, 0.3)
    np.testing.assert_array_equal(h1, -h1.T)
    assert h1[1, 0] == pytest.approx(p.m * p.d * 0.3)
    m = inertia_matrix(p)
    assert m[0, 1] == 0.0 and m[0, 0] == p.effective_mass and m[1, 1] == p.effective_inertia
