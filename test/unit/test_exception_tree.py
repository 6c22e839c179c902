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
                bases = [_resolve(b, module) for b in node.bases]
                if any(isinstance(b, type) and issubclass(b, BaseException)
                       or isinstance(b, str) and b.endswith(('Error', 'Exception'))
                       for b in bases):
                    yield f'{rel}:{node.lineno}', node.name, bases


def _resolve(base: ast.expr, module):
    """The base class from the module's namespace, else (a function-level import) its text.

    A base known only as text counts as an exception when its name ends in Error or Exception.
    """
    try:
        return eval(ast.unparse(base), vars(module))  # noqa: S307
    except (NameError, AttributeError):
        return ast.unparse(base)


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
