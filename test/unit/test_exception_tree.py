"""Every exception class defined in ppc_ros/ and sim_node/ is a ``PpcError`` (one tree).

An AST scan of every source file finds each ``class`` statement (private and nested ones
too); its bases are resolved in the imported module's namespace. Warnings are not errors
and stay ``Warning`` subclasses.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from ppc_ros.errors import PpcError

ROOT = Path(__file__).resolve().parents[2]


def _exception_classes():
    """(where, class name, resolved bases) of every class deriving from BaseException."""
    for pkg in ('ppc_ros', 'sim_node'):
        for path in sorted((ROOT / pkg).rglob('*.py')):
            rel = path.relative_to(ROOT)
            module = importlib.import_module('.'.join(rel.with_suffix('').parts)
                                             .removesuffix('.__init__'))
            for node in ast.walk(ast.parse(path.read_text())):
                if not isinstance(node, ast.ClassDef):
                    continue
                bases = [eval(ast.unparse(b), vars(module)) for b in node.bases]  # noqa: S307
                if any(isinstance(b, type) and issubclass(b, BaseException) for b in bases):
                    yield f'{rel}:{node.lineno}', node.name, bases


def test_every_exception_class_is_a_ppc_error():
    found, outside = [], []
    for where, name, bases in _exception_classes():
        if any(issubclass(b, Warning) for b in bases if isinstance(b, type)):
            continue
        found.append(name)
        if name != 'PpcError' and not any(
                isinstance(b, type) and issubclass(b, PpcError) for b in bases):
            outside.append(f'{where} {name}')
    assert {'PpcError', 'ConfigError', 'ParameterError', '_DamagedError',
            'GraphInterruptedError'} <= set(found)
    assert not outside, f'exceptions outside the PpcError tree: {outside}'


def test_ppc_error_is_the_root():
    assert PpcError.__bases__ == (Exception,)
