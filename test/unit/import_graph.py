"""The static import graph of ``ppc_ros`` and ``sim_node``, read from each module's AST.

Nothing is imported or run. An edge is one import statement: the module that holds it, its
line, the absolute name of the module it loads and the statement as written. Counted:

* ``import a.b`` and ``from a import b`` anywhere in the module (function bodies included;
  ``lazy`` marks those inside a function, which run only when it is called);
* relative imports, resolved against the importing module's package;
* ``from pkg import name`` loads the submodule ``pkg.name`` when there is one, else ``pkg``;
* ``importlib.import_module('a.b')`` / ``__import__('a.b')`` with a literal name; in a module
  that calls them with a computed name, every string literal naming a module of the tree
  (``'a.b'`` or ``'a.b:function'``) — how the scenario schema and the entry table name the
  modules they load; ``lazy`` unless such a call runs at import time.

``python test/unit/import_graph.py`` prints every edge between the tree's modules.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ('ppc_ros', 'sim_node')
_DYNAMIC = ('import_module', '__import__')


@dataclass(frozen=True)
class Edge:
    """One import statement: ``importer`` (module) at ``path:line`` loads ``target``."""

    importer: str
    path: str
    line: int
    target: str
    statement: str
    lazy: bool

    def where(self) -> str:
        """``ppc_ros/bags/plot.py:181``."""
        return f'{self.path}:{self.line}'


@cache
def modules(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Module name → file of every module of ``packages`` (``pkg.__init__`` is ``pkg``)."""
    out = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob('*.py')):
            parts = path.relative_to(root).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            out['.'.join(parts)] = path
    return out


def _is_dynamic_call(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    return (isinstance(f, ast.Name) and f.id in _DYNAMIC) or (
        isinstance(f, ast.Attribute) and f.attr in _DYNAMIC)


def _literal(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


class _Walker(ast.NodeVisitor):
    def __init__(self, name: str, path: Path, known: dict[str, Path], root: Path) -> None:
        self.name = name
        self.rel = str(path.relative_to(root))
        self.known = known
        self.package = name if path.name == '__init__.py' else name.rpartition('.')[0]
        self.depth = 0
        self.edges: list[Edge] = []
        self.computed = False  # a dynamic import with a computed name
        self.computed_at_import = False  # ... one that runs when the module is imported
        self.literals: list[tuple[int, str]] = []

    def _add(self, node: ast.AST, target: str, statement: str) -> None:
        self.edges.append(Edge(self.name, self.rel, node.lineno, target, statement,
                               self.depth > 0))

    def _scope(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self._scope(node)

    def visit_AsyncFunctionDef(self, node: ast.AsyncFunctionDef) -> None:
        self._scope(node)

    def visit_Lambda(self, node: ast.Lambda) -> None:
        self._scope(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(node, alias.name, f'import {alias.name}')

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.package.split('.')
            base = base[: len(base) - node.level + 1]
            module = '.'.join(base + ([node.module] if node.module else []))
        else:
            module = node.module or ''
        dots = '.' * node.level
        for alias in node.names:
            sub = f'{module}.{alias.name}'
            target = sub if sub in self.known else module
            self._add(node, target, f'from {dots}{node.module or ""} import {alias.name}')

    def visit_Call(self, node: ast.Call) -> None:
        if _is_dynamic_call(node) and node.args:
            name = _literal(node.args[0])
            if name is None:
                self.computed = True
                self.computed_at_import |= self.depth == 0
            else:
                self._add(node, name, f'{ast.unparse(node.func)}({name!r})')
        self.generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, str):
            self.literals.append((node.lineno, node.value))


@cache
def edges_of(name: str, root: Path = ROOT, packages: tuple[str, ...] = PACKAGES
             ) -> tuple[Edge, ...]:
    """Every import edge of module ``name`` (targets inside and outside the tree)."""
    known = modules(root, packages)
    path = known[name]
    walker = _Walker(name, path, known, root)
    walker.visit(ast.parse(path.read_text(encoding='utf-8'), str(path)))
    if walker.computed:
        for line, text in walker.literals:
            module = text.partition(':')[0]
            if module in known and module != name:
                walker.edges.append(Edge(name, walker.rel, line, module,
                                         f'dynamic import of {text!r}',
                                         not walker.computed_at_import))
    return tuple(walker.edges)


def all_edges(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> list[Edge]:
    """The edges of every module of the tree."""
    return [e for name in modules(root, packages) for e in edges_of(name, root, packages)]


def internal(edge: Edge, packages: tuple[str, ...] = PACKAGES) -> bool:
    """Whether the edge loads a module of the tree (not a third-party or stdlib one)."""
    return edge.target.split('.')[0] in packages


if __name__ == '__main__':
    for e in all_edges():
        if internal(e) and e.target != e.importer:
            lazy = ' (lazy)' if e.lazy else ''
            print(f'{e.where()}: {e.importer} -> {e.target}: {e.statement}{lazy}',
                  file=sys.stdout)
