"""Planner/controller parameter tables and their shipped params files.

Every key of ``config/planner.yaml`` / ``config/controller.yaml`` must be a declared
parameter with the declared type (rclpy refuses an int for a double parameter), inside its
declared range, and the files must build valid settings; structural values are read-only.
Every node's parameter descriptors carry a one-line description (no prose, no measurement
log): ``ros2 param describe`` prints a line, the reasoning lives in docs/.
"""

from pathlib import Path

import pytest
import yaml
from test_docstrings import log_reason

from ppc_ros.control import ControllerSettings
from ppc_ros.nodes import controller_node, global_planner_node, planner_node, recorder_node
from ppc_ros.nodes.common import descriptor_for
from ppc_ros.nodes.settings_params import settings_from_values, with_default_params_file
from ppc_ros.planning import PlannerSettings
from ppc_ros.resources import config_path
from sim_node import obstacle_node, plant_node

ROOT = Path(__file__).resolve().parents[2]
MAX_DESCRIPTION = 120
ALL_SPECS = {
    'planner': planner_node.SPECS, 'controller': controller_node.SPECS,
    'global_planner': global_planner_node.SPECS, 'plant': plant_node.SPECS,
    'obstacles': obstacle_node.SPECS, 'recorder': recorder_node.PARAMS,
}
NODES = [
    ('planner', planner_node, PlannerSettings),
    ('controller', controller_node, ControllerSettings),
]


def _type_ok(default, value):
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, float)
    if isinstance(default, list):
        return isinstance(value, list) and all(isinstance(v, float) for v in value)
    return isinstance(value, type(default))


# (params file, its node, ...): the velocity-base layer is read over controller.yaml
FILES = [
    *NODES,
    ('controller_velocity', controller_node, ControllerSettings),
]


@pytest.mark.parametrize('file, module, cls', FILES)
def test_params_file_keys_are_declared_typed_and_in_range(file, module, cls):
    name = module.NAME
    doc = yaml.safe_load((ROOT / 'config' / f'{file}.yaml').read_text())
    params = doc[name]['ros__parameters']
    specs = {s.name: s for s in module.SPECS}
    for key, value in params.items():
        assert key in specs, f'{name}.yaml: {key!r} is not a declared parameter'
        spec = specs[key]
        assert _type_ok(spec.default, value), f'{name}.yaml: {key}={value!r} vs {spec.default!r}'
        if spec.low is not None:
            assert value >= spec.low, f'{key}={value} below {spec.low}'
        if spec.high is not None:
            assert value <= spec.high, f'{key}={value} above {spec.high}'
        if spec.choices:
            assert value in spec.choices
    values = {s.name: s.default for s in module.SPECS}
    values.update(params)
    settings_from_values(cls, values)  # raises ConfigError if invalid


@pytest.mark.parametrize('name, module, cls', NODES)
def test_every_settings_field_is_a_parameter_in_range(name, module, cls):
    specs = {s.name: s for s in module.SPECS}
    assert set(cls.__dataclass_fields__) <= set(specs)
    names = [s.name for s in module.SPECS]
    assert len(names) == len(set(names)), 'duplicate parameter'
    for spec in module.SPECS:
        if spec.low is not None and not isinstance(spec.default, list):
            assert spec.low <= spec.default <= spec.high, spec.name


def test_structural_parameters_are_read_only():
    specs = {s.name: s for s in planner_node.SPECS}
    for name in ('horizon', 'lbfgs_memory', 'mode', 'rate'):
        assert specs[name].read_only
    assert not specs['v_max'].read_only
    cspecs = {s.name: s for s in controller_node.SPECS}
    assert cspecs['mode'].read_only and not cspecs['k_x'].read_only


def test_settings_from_values_converts_arrays_and_optional_vectors():
    s = settings_from_values(PlannerSettings, {'q_pose': [1.0, 2.0, 3.0], 'workspace': None,
                                               'dt': 1})
    assert s.q_pose == (1.0, 2.0, 3.0) and s.workspace is None and s.dt == 1.0
    s = settings_from_values(PlannerSettings, {'workspace': [-1.0, 5.0, -1.0, 5.0]})
    assert s.workspace == (-1.0, 5.0, -1.0, 5.0)
    with pytest.raises(ValueError, match='horizon'):
        settings_from_values(PlannerSettings, {'horizon': 0})


def test_shipped_params_file_goes_first():
    path = str(config_path('planner.yaml'))
    out = with_default_params_file(['planner', '--ros-args', '-p', 'x:=1'], 'planner')
    assert out == ['planner', '--ros-args', '--params-file', path, '-p', 'x:=1']
    assert with_default_params_file(['planner'], 'planner') == \
        ['planner', '--ros-args', '--params-file', path]


@pytest.mark.parametrize('node', sorted(ALL_SPECS))
def test_every_descriptor_description_is_one_short_line(node):
    assert ALL_SPECS[node]
    for spec in ALL_SPECS[node]:
        text = descriptor_for(spec).description
        assert text.strip() and '\n' not in text, f'{node}.{spec.name}: {text!r}'
        assert len(text) <= MAX_DESCRIPTION, f'{node}.{spec.name}: {len(text)} chars: {text!r}'
        assert not log_reason(text), f'{node}.{spec.name}: {log_reason(text)}'
