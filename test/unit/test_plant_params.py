"""config/plant.yaml against the plant node's declared parameters (no DDS)."""

import math

import pytest
import yaml

from ppc_ros.plant.disturbance import PaperDisturbance, PwlDisturbance, spec_to_parameters
from ppc_ros.resources import config_path
from sim_node.plant_node import SPECS, vehicle_from_values

SPEC_BY_NAME = {s.name: s for s in SPECS}


def _flatten(d, prefix=''):
    out = {}
    for k, v in d.items():
        name = f'{prefix}{k}'
        if isinstance(v, dict):
            out.update(_flatten(v, name + '.'))
        else:
            out[name] = v
    return out


def test_shipped_yaml_declares_every_parameter_with_its_default_and_in_range():
    doc = yaml.safe_load(config_path('plant.yaml').read_text())
    values = _flatten(doc['plant']['ros__parameters'])
    assert set(values) == set(SPEC_BY_NAME)
    for name, value in values.items():
        spec = SPEC_BY_NAME[name]
        assert type(value) is type(spec.default), name
        assert value == spec.default, name
        if spec.low is not None:
            assert spec.low <= value <= spec.high, name
        if spec.choices:
            assert value in spec.choices, name
    vehicle_from_values(values)


@pytest.mark.parametrize('dist', [PaperDisturbance(slip_amplitude=0.01),
                                  PwlDisturbance(times=(0.0, 5.0), eta1=(0.0, 0.01),
                                                 eta2=(0.0, 0.0), mu=(0.01, 0.0), period=0.0)])
def test_disturbance_specs_map_onto_declared_parameters_of_the_right_type(dist):
    for name, value in spec_to_parameters(dist.spec()).items():
        spec = SPEC_BY_NAME[name]
        assert type(value) is type(spec.default), name
        if spec.low is not None and isinstance(value, float):
            assert spec.low <= value <= spec.high and math.isfinite(value)
