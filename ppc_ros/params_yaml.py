"""The one reader and writer of the package's YAML files (no ROS imports).

* :func:`load_yaml`: any YAML file (scenarios too), a key repeated in one mapping rejected.
* :func:`load_parameters`: a ROS 2 parameter file, ``node: ros__parameters: {...}``.
* :func:`update_parameters`: set some parameters of one node in place, keeping every other
  byte of the file (comments, order, spacing): values are spliced at the positions PyYAML's
  composer reports, then the result is re-read and checked.
* :func:`dump_parameters`: a whole parameter file as text (generated files).

Errors are :class:`~ppc_ros.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ppc_ros.errors import ConfigError

PARAMETERS_KEY = 'ros__parameters'

# libyaml's safe loader when PyYAML has it: much faster than the pure-Python scanner
# (docs/scenarios.md, "Code notes")
_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


class UniqueKeyLoader(_SAFE_LOADER):
    """Safe loader that rejects a key repeated in one mapping (PyYAML keeps the last one)."""

    def construct_mapping(self, node, deep=False):
        """The mapping of ``node``; ConfigError at the first repeated key (with its line)."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise ConfigError(f'line {key_node.start_mark.line + 1}: duplicate key {key!r}')
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str, source: str | Path) -> Any:
    """Parse YAML ``text`` with :class:`UniqueKeyLoader`; errors name ``source``."""
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)
    except ConfigError as exc:
        raise ConfigError(f'{source}: {exc}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{source}: not valid YAML: {exc}') from None


def load_yaml(path: str | Path) -> Any:
    """Read and parse the YAML file ``path`` (see :func:`parse_yaml`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror or exc})') from None
    return parse_yaml(text, path)


def parameters_from_document(data: Any, source: str | Path) -> dict[str, dict[str, Any]]:
    """``{node: {name: value}}`` of a parsed parameter file, its shape checked.

    The document is a mapping of node names, each a mapping with the one key
    ``ros__parameters`` holding a mapping (empty file: no nodes; empty section: no values).
    """
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: expected a mapping of node names, got '
                          f'{type(data).__name__}')
    out = {}
    for node, section in data.items():
        if not isinstance(section, dict) or set(section) != {PARAMETERS_KEY}:
            raise ConfigError(f'{source}: {node}: expected "{PARAMETERS_KEY}:" as its only '
                              f'key, got {section!r}')
        params = section[PARAMETERS_KEY]
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise ConfigError(f'{source}: {node}.{PARAMETERS_KEY}: expected a mapping, got '
                              f'{type(params).__name__}')
        out[str(node)] = dict(params)
    return out


_CACHE: dict[tuple[str, int, int], dict[str, dict[str, Any]]] = {}


def load_parameters(path: str | Path) -> dict[str, dict[str, Any]]:
    """``{node: {name: value}}`` of the parameter file ``path`` (fresh dicts per call).

    Parsed once per (path, mtime, size), so an edited file is read again.
    """
    path = Path(path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror or exc})') from None
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    cached = _CACHE.get(key)
    if cached is None:
        cached = parameters_from_document(load_yaml(path), path)
        _CACHE[key] = cached
    return {node: dict(params) for node, params in cached.items()}


def node_parameters(path: str | Path, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in the parameter file ``path``."""
    params = load_parameters(path)
    if node not in params:
        raise ConfigError(f'{path}: no "{node}: {PARAMETERS_KEY}:" section (nodes: '
                          f'{", ".join(params) or "none"})')
    return params[node]


def _plain(value: Any) -> Any:
    """A parameter value as YAML-representable data (tuples become lists)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ConfigError(f'cannot write parameter value {value!r} ({type(value).__name__})')


def value_text(value: Any) -> str:
    """One parameter value as flow YAML (``8.41505448491715``, ``true``, ``[1.0, 2.0]``)."""
    text = yaml.safe_dump(_plain(value), default_flow_style=True, width=1 << 30)
    return text.removesuffix('\n...\n').removesuffix('\n')


def dump_parameters(params: Mapping[str, Mapping[str, Any]], note: str | None = None,
                    sort_keys: bool = False) -> str:
    """``{node: {name: value}}`` → parameter-file text (PyYAML block style).

    ``note`` becomes a ``# note`` line at the top of each node's parameters.
    """
    data = {node: {PARAMETERS_KEY: _plain(values)} for node, values in params.items()}
    text = yaml.safe_dump(data, sort_keys=sort_keys, default_flow_style=False)
    if note is None:
        return text
    head = f'  {PARAMETERS_KEY}:\n'
    return text.replace(head, f'{head}    # {note}\n')


def _mapping_entry(mapping: yaml.MappingNode, key: str):
    for key_node, value_node in mapping.value:
        if isinstance(key_node, yaml.ScalarNode) and key_node.value == key:
            return key_node, value_node
    return None


def update_parameters(path: str | Path, node: str, values: Mapping[str, Any],
                      note: tuple[str, str] | None = None) -> None:
    """Set ``values`` under ``node: ros__parameters:`` of ``path``, every other byte kept.

    An existing key gets its value replaced where it stands (its comment kept); a missing
    key is added before the first key of the section. ``note = (tag, text)`` writes a
    ``# tag: text`` line above the first written key and drops earlier ``# tag:`` lines of
    the section. A missing file is created (:func:`dump_parameters`).
    """
    path = Path(path)
    tag, note_text = note if note is not None else (None, None)
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(dump_parameters({node: values},
                                        None if tag is None else f'{tag}: {note_text}'),
                        encoding='utf-8')
        return
    text = path.read_text(encoding='utf-8')
    before = parameters_from_document(parse_yaml(text, path), path)
    if node not in before:
        raise ConfigError(f'{path}: no "{node}: {PARAMETERS_KEY}:" section to write into')
    section = _mapping_entry(yaml.compose(text, Loader=yaml.SafeLoader), node)[1]
    params_key, params = _mapping_entry(section, PARAMETERS_KEY)
    if not isinstance(params, yaml.MappingNode) or params.flow_style or not params.value:
        raise ConfigError(f'{path}: {node}.{PARAMETERS_KEY}: a non-empty block mapping is '
                          'needed to write in place')
    lines = text.splitlines(keepends=True)
    starts = [0]
    for ln in lines:
        starts.append(starts[-1] + len(ln))
    # edits as (start index, end index, replacement), applied from the end
    edits = []
    written_lines = []
    for key, value in values.items():
        entry = _mapping_entry(params, key)
        if entry is None:
            continue
        key_node, value_node = entry
        if isinstance(value_node, (yaml.MappingNode, yaml.SequenceNode)) \
                and not value_node.flow_style:
            raise ConfigError(f'{path}: {node}.{PARAMETERS_KEY}.{key}: a block collection '
                              'cannot be replaced in place')
        edits.append((value_node.start_mark.index, value_node.end_mark.index,
                      value_text(value)))
        written_lines.append(key_node.start_mark.line)
    first_key = params.value[0][0].start_mark
    indent = ' ' * first_key.column
    missing = [k for k in values if _mapping_entry(params, k) is None]
    insert_at = starts[first_key.line]
    block = ''.join(f'{indent}{k}: {value_text(values[k])}\n' for k in missing)
    note_line = f'{indent}# {tag}: {note_text}\n' if tag is not None else ''
    note_at = insert_at if missing else starts[min(written_lines, default=first_key.line)]
    if missing:
        edits.append((insert_at, insert_at, note_line + block))
    elif note_line:
        edits.append((note_at, note_at, note_line))
    if tag is not None:
        for i in range(params_key.start_mark.line + 1, min(params.end_mark.line + 1,
                                                            len(lines))):
            if lines[i].strip().startswith(f'# {tag}:'):
                edits.append((starts[i], starts[i + 1], ''))
    for start, end, new in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
        text = text[:start] + new + text[end:]
    after = parameters_from_document(parse_yaml(text, path), path)
    expected = {**before, node: {**before[node], **{k: _plain(v) for k, v in values.items()}}}
    if after != expected:  # a splice that changed more than asked: refuse to write
        raise ConfigError(f'{path}: writing {sorted(values)} into {node} would change other '
                          'values; file left unchanged')
    path.write_text(text, encoding='utf-8')
