"""Every public exception the package defines is a ``PpcError`` (one tree to catch).

Warnings are not errors and stay ``Warning`` subclasses.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import ppc_ros
import sim_node
from ppc_ros.errors import PpcError


def _modules():
    for pkg in (ppc_ros, sim_node):
        yield pkg.__name__
        for info in pkgutil.walk_packages(pkg.__path__, prefix=pkg.__name__ + '.'):
            yield info.name


def test_every_public_exception_is_a_ppc_error():
    found, outside = [], []
    for name in _modules():
        module = importlib.import_module(name)
        for cls_name, cls in inspect.getmembers(module, inspect.isclass):
            if (cls.__module__ == name and issubclass(cls, BaseException)
                    and not issubclass(cls, Warning) and not cls_name.startswith('_')):
                found.append(f'{name}.{cls_name}')
                if not issubclass(cls, PpcError):
                    outside.append(f'{name}.{cls_name}')
    assert 'ppc_ros.nodes.common.ParameterError' in found
    assert not outside, f'exceptions outside the PpcError tree: {outside}'
