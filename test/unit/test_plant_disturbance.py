"""Disturbance profiles: kernel against literal transcriptions, rates against differences."""

import math

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.plant.disturbance import (
    SCALINGS,
    ConstantDisturbance,
    NoDisturbance,
    PaperDisturbance,
    PwlDisturbance,
    disturbance_from_spec,
    parameter_defaults,
    parameters_to_spec,
    spec_to_parameters,
)

TIMES = np.linspace(0.0, 95.0, 977)


def test_paper_profile_is_spec_section_2():
    d = PaperDisturbance()
    for t in TIMES:
        expected = (0.03 * math.sin(0.2 * t), 0.03, 0.03,
                    0.02 * math.cos(0.4 * t), 0.02 * math.sin(0.4 * t))
        np.testing.assert_allclose(d.eval(t), expected, rtol=0, atol=1e-17)
        np.testing.assert_allclose(d.rates(t), (0.006 * math.cos(0.2 * t), 0.0, 0.0),
                                   rtol=0, atol=1e-17)


def _pwl_reference(t, times, values, period):
    s = t - period * math.floor(t / period) if period > 0 else t
    return np.interp(s, times, values)  # holds the end values outside, like the profile


@pytest.mark.parametrize('period', [0.0, 47.0])
def test_pwl_profile_matches_numpy_interp_and_its_rates_match_differences(period):
    spec = dict(times=[1.0, 6.0, 20.0, 33.5], eta1=[0.0, 0.04, -0.01, 0.02],
                eta2=[0.01, 0.0, 0.03, 0.0], mu=[-0.02, 0.02, 0.0, 0.05], period=period)
    d = PwlDisturbance(**spec)
    h = 1e-6
    for t in TIMES:
        got = d.eval(t)
        for j, key in enumerate(('eta1', 'eta2', 'mu')):
            ref = _pwl_reference(t, spec['times'], spec[key], period)
            assert got[j] == pytest.approx(ref, abs=1e-15)
            slope = (_pwl_reference(t + h, spec['times'], spec[key], period) - ref) / h
            assert d.rates(t)[j] == pytest.approx(slope, abs=1e-8)
        assert got[3] == 0.02 * math.cos(0.4 * t) and got[4] == 0.02 * math.sin(0.4 * t)


def test_constant_and_none_profiles():
    c = ConstantDisturbance(eta1=0.1, eta2=-0.2, mu=0.3, tau_d_r=0.4, tau_d_l=-0.5)
    assert c.eval(12.3) == (0.1, -0.2, 0.3, 0.4, -0.5) and c.rates(1.0) == (0.0, 0.0, 0.0)
    assert NoDisturbance().eval(5.0) == (0.0,) * 5


@pytest.mark.parametrize('dist', [
    PaperDisturbance(slip_amplitude=0.05), PwlDisturbance(), ConstantDisturbance(mu=0.01),
    NoDisturbance(), PaperDisturbance(scaling='constant'),
    PwlDisturbance(reference_speed=0.3, scaling='motion'),
    ConstantDisturbance(eta2=0.02, scaling='constant', reference_speed=1.5),
])
def test_spec_round_trips_through_dict_and_node_parameters(dist):
    assert disturbance_from_spec(dist.spec()) == dist
    flat = spec_to_parameters(dist.spec())
    assert set(flat) <= set(parameter_defaults())
    values = dict(parameter_defaults())
    values.update(flat)
    assert disturbance_from_spec(parameters_to_spec(values)) == dist


def test_missing_spec_or_profile_is_the_paper_profile():
    assert disturbance_from_spec(None) == PaperDisturbance()
    assert disturbance_from_spec({'slip_amplitude': 0.01}) == PaperDisturbance(slip_amplitude=0.01)


def test_motion_scaling_at_the_reference_speed_is_the_default_of_every_profile():
    for dist in (PaperDisturbance(), PwlDisturbance(), ConstantDisturbance(), NoDisturbance(),
                 disturbance_from_spec({'profile': 'pwl'})):
        assert dist.scaling == 'motion' and dist.reference_speed == 0.45
    defaults = parameter_defaults()
    assert defaults['disturbance.scaling'] == 'motion'
    assert defaults['disturbance.reference_speed'] == 0.45
    assert set(SCALINGS) == {'motion', 'constant'}


def test_scaling_keys_reach_the_node_parameters_and_back():
    flat = spec_to_parameters({'profile': 'pwl', 'scaling': 'constant',
                               'reference_speed': 0.2})
    assert flat['disturbance.scaling'] == 'constant'
    assert flat['disturbance.reference_speed'] == 0.2
    values = dict(parameter_defaults())
    values.update(flat)
    spec = parameters_to_spec(values)
    assert spec['scaling'] == 'constant' and spec['reference_speed'] == 0.2
    assert disturbance_from_spec(spec) == PwlDisturbance(scaling='constant',
                                                         reference_speed=0.2)


def test_eval_is_the_unscaled_profile_and_applied_scales_it_with_the_body_velocity():
    motion, const = PaperDisturbance(), PaperDisturbance(scaling='constant')
    b = 0.76
    for t in TIMES[::50]:
        assert motion.eval(t) == const.eval(t)
        eta1, eta2, mu, *_ = const.eval(t)
        assert const.applied(t, (0.0, 0.0), b) == (eta1, eta2, mu)
        assert motion.applied(t, (0.0, 0.0), b) == (0.0, 0.0, 0.0)
        assert motion.applied(t, (0.45, 0.0), b) == (eta1, eta2, mu)
        assert motion.applied(t, (-0.6, 0.0), b) == (-eta1, eta2, -mu)
        assert motion.applied(t, (0.0, 0.46 / b), b) == (0.0, eta2, 0.0)
        # half way: S(1/2) = 1/2 for η1, μ; the RMS wheel speed √(ν1² + b²ν2²) for η2
        x = 0.225
        assert motion.applied(t, (x, 0.0), b) == pytest.approx((eta1 / 2, eta2 / 2, mu / 2),
                                                               rel=1e-14, abs=1e-18)
        got = motion.applied(t, (0.1, 0.2), b)[1]
        w = math.hypot(0.1, b * 0.2) / 0.45
        assert got == pytest.approx(eta2 * (6 * w**5 - 15 * w**4 + 10 * w**3), rel=1e-14)
    slow = PaperDisturbance(reference_speed=0.9)
    assert abs(slow.applied(1.0, (0.45, 0.0), b)[2]) == pytest.approx(0.015, rel=1e-14)


@pytest.mark.parametrize('spec, key', [
    ({'profile': 'sine'}, 'disturbance.profile'),
    ({'profile': 'paper', 'amplitude': 1.0}, 'disturbance.amplitude'),
    ({'profile': 'paper', 'slip_amplitude': math.nan}, 'paper.slip_amplitude'),
    ({'profile': 'paper', 'torque_frequency': 'fast'}, 'paper.torque_frequency'),
    ({'profile': 'pwl', 'times': [0.0, 1.0, 1.0], 'eta1': [0, 0, 0], 'eta2': [0, 0, 0],
      'mu': [0, 0, 0], 'period': 0.0}, 'pwl.times'),
    ({'profile': 'pwl', 'times': [0.0, 1.0], 'eta1': [0, 0, 0], 'eta2': [0, 0],
      'mu': [0, 0], 'period': 0.0}, 'pwl.eta1'),
    ({'profile': 'pwl', 'times': [-1.0, 1.0], 'eta1': [0, 0], 'eta2': [0, 0],
      'mu': [0, 0], 'period': 0.0}, 'pwl.times'),
    ({'profile': 'pwl', 'times': [0.0, 50.0], 'eta1': [0, 0], 'eta2': [0, 0],
      'mu': [0, 0], 'period': 10.0}, 'pwl.period'),
    ({'profile': 'pwl', 'mu': 0.03}, 'pwl.mu'),
    ({'profile': 'constant', 'mu': [1.0]}, 'constant.mu'),
    ({'profile': 'none', 'mu': 0.0}, 'disturbance.mu'),
    ('paper', 'disturbance'),
    ({'profile': 'paper', 'scaling': 'linear'}, 'disturbance.scaling'),
    ({'profile': 'pwl', 'scaling': True}, 'disturbance.scaling'),
    ({'profile': 'none', 'scaling': None}, 'disturbance.scaling'),
    ({'profile': 'paper', 'reference_speed': 0.0}, 'disturbance.reference_speed'),
    ({'profile': 'paper', 'reference_speed': -0.45}, 'disturbance.reference_speed'),
    ({'profile': 'constant', 'reference_speed': math.inf}, 'disturbance.reference_speed'),
    ({'profile': 'paper', 'reference_speed': math.nan}, 'disturbance.reference_speed'),
    ({'profile': 'paper', 'reference_speed': True}, 'disturbance.reference_speed'),
    ({'profile': 'paper', 'reference_speed': '0.45'}, 'disturbance.reference_speed'),
])
def test_bad_specs_raise_config_error_naming_the_key(spec, key):
    with pytest.raises(ConfigError, match=key.replace('.', r'\.')):
        disturbance_from_spec(spec)


def test_an_unknown_scaling_is_rejected_with_the_allowed_names():
    with pytest.raises(ConfigError,
                       match=r"scaling: expected one of motion, constant, got 'linear'"):
        disturbance_from_spec({'scaling': 'linear'})
