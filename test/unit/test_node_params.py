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
from ppc_ros.nodes.settings_params import (
    docstring_attributes,
    settings_from_values,
    with_default_params_file,
)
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
    ('planner', planner_node, PlannerSettings, planner_node._PLANNER_KEYS),
    ('controller', controller_node, ControllerSettings, controller_node._CONTROLLER_KEYS),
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
    ('controller_velocity', controller_node, ControllerSettings,
     controller_node._CONTROLLER_KEYS),
]


@pytest.mark.parametrize('file, module, cls, keys', FILES)
def test_params_file_keys_are_declared_typed_and_in_range(file, module, cls, keys):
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
    settings_from_values(cls, {k: values[k] for k in keys})  # raises ConfigError if invalid


@pytest.mark.parametrize('name, module, cls, keys', NODES)
def test_every_settings_field_is_a_described_parameter(name, module, cls, keys):
    specs = {s.name: s for s in module.SPECS}
    docs = docstring_attributes(cls)
    for field in cls.__dataclass_fields__:
        assert field in specs
        assert specs[field].description == docs[field] and docs[field]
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


@pytest.mark.parametrize('cls', [PlannerSettings, ControllerSettings])
def test_settings_attribute_entries_are_one_line(cls):
    """A continuation line would be dropped from the descriptor: there must be none."""
    lines = cls.__doc__.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == 'Attributes:') + 1
    entries = [line for line in lines[start:] if line.strip()]
    indent = len(entries[0]) - len(entries[0].lstrip())
    assert all(len(line) - len(line.lstrip()) == indent for line in entries), cls.__name__
    assert len(entries) == len(docstring_attributes(cls)) == len(cls.__dataclass_fields__)


def test_description_is_the_entry_first_line_only():
    class Demo:
        """Demo.

        Attributes:
            a: first line (m, > 0).
                a continuation that is not part of the description.
            b: other.
        """

    assert docstring_attributes(Demo) == {'a': 'first line (m, > 0).', 'b': 'other.'}
