"""Declare a frozen settings dataclass as ROS parameters and rebuild it from their values.

The settings class stays the single source of truth: its fields give the parameter names,
its defaults the defaults, its one-line ``Attributes:`` docstring entries the descriptions,
and its constructor the validation (a :class:`~ppc_ros.errors.ConfigError` names the field,
value and range). Vectors become double-array parameters; an ``Optional`` vector field (such as
the planner's workspace) is an empty array when None.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Mapping
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.nodes.common import ParamSpec

_ATTR_LINE = re.compile(r'^\s*(\w+):\s*(.*)$')


def docstring_attributes(cls: type) -> dict[str, str]:
    """``name: description`` of the class docstring's ``Attributes:`` entries, one line each.

    Only an entry's first line is taken: a parameter description is one line (unit and
    range in it), never prose; test/unit/test_docstrings.py keeps the entries of the node
    settings classes to one line, so nothing is cut.
    """
    lines = (cls.__doc__ or '').splitlines()
    out: dict[str, str] = {}
    try:
        i = next(k for k, line in enumerate(lines) if line.strip() == 'Attributes:') + 1
    except StopIteration:
        return out
    indent = None
    for line in lines[i:]:
        if not line.strip():
            continue
        ind = len(line) - len(line.lstrip())
        if indent is None:
            indent = ind
        if ind < indent:
            break
        m = _ATTR_LINE.match(line)
        if ind == indent and m:
            out[m.group(1)] = ' '.join(m.group(2).split())
    return out


def _param_default(value: Any) -> Any:
    if value is None:
        return []
    if isinstance(value, (bool, int, float, str)):
        return value
    try:
        return [float(v) for v in value]
    except TypeError:
        raise ConfigError(f'cannot declare {value!r} as a ROS parameter') from None


def settings_param_specs(
    cls: type,
    ranges: Mapping[str, tuple[float | None, float | None]] | None = None,
    read_only: Iterable[str] = (),
    units: Mapping[str, str] | None = None,
) -> list[ParamSpec]:
    """One :class:`ParamSpec` per field of the settings dataclass ``cls``.

    Args:
        cls: the settings class (instantiable with no arguments).
        ranges: numeric (low, high) per field for the descriptor (rclpy enforces them).
        read_only: fields that cannot change at run time (structure, memory sizes).
        units: unit per field (shown in the descriptor and ``--help``).

    """
    ranges = ranges or {}
    units = units or {}
    ro = set(read_only)
    defaults = cls()
    docs = docstring_attributes(cls)
    specs = []
    for f in dataclasses.fields(cls):
        low, high = ranges.get(f.name, (None, None))
        default = _param_default(getattr(defaults, f.name))
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            low = high = None
        specs.append(
            ParamSpec(
                name=f.name,
                default=default,
                description=docs.get(f.name, f'{cls.__name__}.{f.name}'),
                unit=units.get(f.name, ''),
                low=low,
                high=high,
                read_only=f.name in ro,
            )
        )
    return specs


def settings_from_values(cls: type, values: Mapping[str, Any]) -> Any:
    """Build ``cls`` from parameter values (arrays → tuples, [] → None for optional fields).

    Raises:
        ConfigError: the settings class rejected a value (message names the field).

    """
    defaults = cls()
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in values:
            continue
        v = values[f.name]
        d = getattr(defaults, f.name)
        if isinstance(v, (list, tuple)) or (hasattr(v, 'tolist') and not isinstance(v, str)):
            v = [float(x) for x in v]
            v = None if (len(v) == 0 and (d is None or 'None' in str(f.type))) else tuple(v)
        elif isinstance(d, float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        kwargs[f.name] = v
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'{cls.__name__}: {exc}') from None


def with_default_params_file(argv: list[str], node_name: str) -> list[str]:
    """Put the shipped ``config/<node_name>.yaml`` first among the ``--params-file`` layers.

    ROS applies parameter files in order and ``-p`` overrides after them, so the shipped
    file (e.g. the gains ``ppc-tune`` wrote) is the base every user file or override refines.
    Nothing changes when the file cannot be found (an install without the share directory).
    """
    from ppc_ros.resources import config_path

    try:
        path = config_path(f'{node_name}.yaml')
    except OSError:  # FileNotFoundError, or the ament index without AMENT_PREFIX_PATH
        return list(argv)
    if not path.is_file():
        return list(argv)
    argv = list(argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args') + 1
        return argv[:i] + ['--params-file', str(path)] + argv[i:]
    return argv + ['--ros-args', '--params-file', str(path)]


def declare_all(node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """``common.declare_parameters``, plus optional vectors (default ``[]``, value None).

    rclpy types a ``[]`` default as a byte array, so an optional vector (the planner's
    workspace, None by default) is declared as an unset DOUBLE_ARRAY instead: its value is
    None until a params file or ``-p name:=[...]`` gives one.

    Raises:
        ParameterError: an override is out of range, of the wrong type or not a choice.

    """
    from rclpy.exceptions import (
        InvalidParameterTypeException,
        InvalidParameterValueException,
        ParameterUninitializedException,
    )
    from rclpy.parameter import Parameter

    from ppc_ros.nodes.common import ParameterError, declare_parameters, descriptor_for

    specs = list(specs)
    values = declare_parameters(node, [s for s in specs if s.default != []])
    for spec in specs:
        if spec.default != []:
            continue
        if node.has_parameter(spec.name):  # configured again: the current value
            try:
                value = node.get_parameter(spec.name).value
            except ParameterUninitializedException:  # declared without a value
                value = None
            values[spec.name] = None if value is None else list(value)
            continue
        try:
            param = node.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                           descriptor_for(spec))
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ParameterError(f'parameter {spec.name!r}: {exc}') from None
        values[spec.name] = None if param.value is None else list(param.value)
    return values
