"""Every class of ``ppc_ros`` and ``sim_node`` is defined at module level (AST, nothing run).

A class made inside a function is a new type on every call, cannot be imported, tested or
pickled by name and hides its state in a closure. There is no exception (the live view's
Foxglove listener, the last one, is a module-level class of the listener protocol).
"""

from __future__ import annotations

import ast

from import_graph import ROOT, modules


def nested_classes(source: str) -> list[tuple[int, str]]:
    """(line, ``function.Class``) of every class defined inside a function of ``source``."""
    out = []

    def walk(node: ast.AST, function: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef) and function is not None:
                out.append((child.lineno, f'{function}.{child.name}'))
            inner = (child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                     else function)
            walk(child, inner)

    walk(ast.parse(source), None)
    return out


def test_no_class_is_defined_inside_a_function():
    found = []
    for path in modules().values():
        for line, where in nested_classes(path.read_text(encoding='utf-8')):
            found.append(f'{path.relative_to(ROOT)}:{line}: class {where}')
    assert not found, 'classes defined inside functions (move them to module level):\n' + \
        '\n'.join(found)


def test_the_scan_sees_methods_and_nested_functions():
    source = ('class Top:\n'
              '    def method(self):\n'
              '        class InMethod: pass\n'
              'def outer():\n'
              '    def inner():\n'
              '        class Deep: pass\n'
              '    if True:\n'
              '        class InBranch: pass\n')
    assert nested_classes(source) == [(3, 'method.InMethod'), (6, 'inner.Deep'),
                                      (8, 'outer.InBranch')]
