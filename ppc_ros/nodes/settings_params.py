"""Declare a settings dataclass as ROS parameters and rebuild it from their values.

The settings class stays the single source of truth: every field is declared with
:func:`ppc_ros.settings.setting` (default, range, unit, one-line meaning, run-time flag) and
the parameter descriptors and ``--help`` lines are generated from those declarations here;
its constructor is the validation (a :class:`~ppc_ros.errors.ConfigError` names the field,
value and range). Vectors become double-array parameters; an optional vector (the planner's
workspace) is an empty array when None.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from ppc_ros.nodes.common import ParamSpec
from ppc_ros.settings import coerce, declarations, kind_of, plain_value


def settings_param_specs(cls: type, prefix: str = '',
                         only: Iterable[str] | None = None) -> list[ParamSpec]:
    """One :class:`ParamSpec` per declared field of ``cls`` (or of ``only``), named prefix+field.

    Name, default, description, unit, range, choices and read-only (not ``runtime``) all
    come from the field's declaration.
    """
    keep = None if only is None else set(only)
    specs = []
    for name, default, meta in declarations(cls):
        if keep is not None and name not in keep:
            continue
        numeric = kind_of(default, meta) in ('int', 'float')
        specs.append(ParamSpec(
            name=prefix + name,
            default=plain_value(default),
            description=meta.doc,
            unit=meta.unit,
            low=meta.low if numeric else None,
            high=meta.high if numeric else None,
            read_only=not meta.runtime,
            choices=meta.choices,
            low_open=numeric and meta.low_open,
            high_open=numeric and meta.high_open,
        ))
    return specs


def settings_from_values(cls: type, values: Mapping[str, Any], prefix: str = '') -> Any:
    """Build ``cls`` from parameter values keyed prefix+field; absent fields keep defaults.

    Arrays become tuples and an empty array None for an optional vector; each value is
    checked against its declaration first, so a bad one is named as its parameter.

    Raises:
        ConfigError: ``parameter '<name>': ...`` or the class's cross-field rule.

    """
    kwargs = {}
    for name, default, meta in declarations(cls):
        if prefix + name not in values:
            continue
        v = values[prefix + name]
        if meta.length is not None and v is not None and not isinstance(v, str) \
                and hasattr(v, '__len__'):
            v = None if len(v) == 0 and meta.optional else tuple(v)
        kwargs[name] = coerce(f'parameter {prefix + name!r}', default, meta, v)
    return cls(**kwargs)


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
