"""The shipped node parameter files (``config/<node>.yaml``): the nodes' base layer, read once.

The nodes load these files before any user file or ``-p`` override (``ppc-tune`` writes its
gains there); the in-process loop (``ppc_ros.sim.build``) and ``ppc-bag plot`` start from the
same values. Files are read with :func:`ppc_ros.params_yaml.load_parameters`.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ppc_ros.params_yaml import load_parameters
from ppc_ros.resources import config_path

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
    params = load_parameters(path)
    out: dict[str, Any] = {}
    for key, value in params.get(node, {}).items():
        if key in names:
            if isinstance(value, list):
                value = tuple(value) if value else None
            out[key] = value
    return out
