"""The shipped node parameter files (``config/<node>.yaml``): the nodes' base layer, read once.

The nodes load these files before any user file or ``-p`` override (``ppc-tune`` writes its
gains there); the in-process loop (``ppc_ros.sim.build``) and ``ppc-bag plot`` start from the
same values. Files are parsed with the scenarios' safe loader.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import yaml

from ppc_ros.resources import config_path
from ppc_ros.scenario import SAFE_LOADER

__all__ = ['shipped_parameters', 'shipped_settings']


def shipped_settings(file: str, cls: type, node: str | None = None) -> dict[str, Any]:
    """Fields of ``cls`` set in the shipped ``config/<file>.yaml`` (the nodes' base layer).

    Lists become tuples; an empty list is None (how a node declares an unset optional
    vector). ``node`` is the file's node key (default: ``file``).
    """
    return shipped_parameters(file, {f.name for f in fields(cls)}, node)


def shipped_parameters(file: str, names, node: str | None = None) -> dict[str, Any]:
    """The parameters ``names`` set in the shipped ``config/<file>.yaml`` (see above)."""
    node = file if node is None else node
    try:
        path = config_path(f'{file}.yaml')
    except (FileNotFoundError, OSError):
        return {}
    if not path.is_file():
        return {}
    params = _node_parameters_file(path)
    out: dict[str, Any] = {}
    for key, value in params.get(node, {}).items():
        if key in names:
            if isinstance(value, list):
                value = tuple(value) if value else None
            out[key] = value
    return out


_PARAMETER_FILES: dict[tuple[str, int, int], dict[str, dict[str, Any]]] = {}


def _node_parameters_file(path) -> dict[str, dict[str, Any]]:
    """``{node: ros__parameters}`` of a parameter file, parsed once per file version.

    Keyed by (path, mtime, size), so an edited file is read again; libyaml's loader when
    PyYAML has it (docs/scenarios.md, "Code notes").
    """
    stat = path.stat()
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    cached = _PARAMETER_FILES.get(key)
    if cached is None:
        data = yaml.load(path.read_text(encoding='utf-8'), Loader=SAFE_LOADER) or {}
        cached = {name: dict((section or {}).get('ros__parameters') or {})
                  for name, section in data.items() if isinstance(section, dict)}
        _PARAMETER_FILES[key] = cached
    return {name: dict(params) for name, params in cached.items()}
