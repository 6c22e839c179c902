"""The package's layers, and every import of every module against them (AST, nothing run).

:data:`LAYERS` is the one definition of the layers; docs/system.md ("Layers") shows the same
table and a test holds it equal. A module belongs to the entry that names it or its
package (the longest one wins); it may import its own layer and the layers its row lists,
all of them earlier rows, so arrows run one way. Between the entries of one layer (units)
the imports form no cycle either. Function-level, relative and dynamic imports count
(``import_graph``).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import pytest
from import_graph import ROOT, Edge, all_edges, edges_of, internal, modules


@dataclass(frozen=True)
class Layer:
    """A row of the table: its name, its entries (modules or packages), what it may import."""

    name: str
    entries: tuple[str, ...]
    may_import: tuple[str, ...]


LAYERS = (
    Layer('core', (
        'ppc_ros.errors', 'ppc_ros.geometry', 'ppc_ros.resources', 'ppc_ros.model',
        'ppc_ros.plant', 'ppc_ros.obstacles', 'ppc_ros.planning', 'ppc_ros.control',
        'ppc_ros.global_planning', 'ppc_ros.metrics', 'ppc_ros.params_yaml', 'ppc_ros.str_enum',
        'ppc_ros.settings', 'ppc_ros.kernel_cache', 'ppc_ros.finite',
    ), ()),
    Layer('supervisors', ('ppc_ros.planning_supervisor', 'ppc_ros.planning_supervisor_kernels',
                          'ppc_ros.tracking_supervisor'), ('core',)),
    Layer('configuration', ('ppc_ros.scenario', 'ppc_ros.shipped_config', 'ppc_ros.stress'),
          ('core', 'supervisors')),
    Layer('conversions', ('ppc_ros.conversions',), ('core',)),
    Layer('live view', ('ppc_ros.live',), ('core',)),
    Layer('bags', ('ppc_ros.bags',), ('core', 'supervisors', 'configuration', 'conversions')),
    Layer('in-process loop', ('ppc_ros.sim',), ('core', 'supervisors', 'configuration')),
    Layer('ROS processes', ('ppc_ros.nodes', 'sim_node', 'ppc_ros.bags.play'),
          ('core', 'supervisors', 'configuration', 'conversions', 'live view', 'bags')),
    Layer('commands', ('ppc_ros.tools', 'ppc_ros.bags.cli', 'ppc_ros.entry'),
          ('core', 'supervisors', 'configuration', 'conversions', 'live view', 'bags',
           'in-process loop', 'ROS processes')),
)
ROOT_PACKAGE = 'ppc_ros'  # its __init__ belongs to no layer and must import nothing

_BY_NAME = {layer.name: layer for layer in LAYERS}
_ENTRY_LAYER = {entry: layer.name for layer in LAYERS for entry in layer.entries}


def unit_of(module: str) -> str | None:
    """The longest table entry that is ``module`` or one of its packages."""
    best = None
    for entry in _ENTRY_LAYER:
        if (module == entry or module.startswith(entry + '.')) and (
                best is None or len(entry) > len(best)):
            best = entry
    return best


def layer_of(module: str) -> str | None:
    """The layer of ``module`` (None: in no layer)."""
    unit = unit_of(module)
    return None if unit is None else _ENTRY_LAYER[unit]


def violations(edges) -> list[str]:
    """One line per edge whose target's layer its importer's layer may not import."""
    out = []
    for e in edges:
        if not internal(e) or e.target == ROOT_PACKAGE:
            continue
        src, dst = layer_of(e.importer), layer_of(e.target)
        if src is None or dst is None or dst == src or dst in _BY_NAME[src].may_import:
            continue
        allowed = ', '.join((src, *_BY_NAME[src].may_import))
        out.append(f'{e.where()}: {e.importer} ({src}) imports {e.target} ({dst}) with '
                   f'`{e.statement}`; {src} may import only {allowed}')
    return out


def unit_cycles(edges) -> list[str]:
    """Cycles between units (table entries): one line per strongly connected set."""
    graph: dict[str, dict[str, Edge]] = {}
    for e in edges:
        if not internal(e):
            continue
        a, b = unit_of(e.importer), unit_of(e.target)
        if a is not None and b is not None and a != b:
            graph.setdefault(a, {}).setdefault(b, e)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                out.append('cycle: ' + ' -> '.join(_shortest_cycle(graph, set(scc))))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _shortest_cycle(graph: dict[str, dict[str, Edge]], scc: set[str]) -> list[str]:
    """``a (file:line) -> b (file:line) -> ... -> a``: a shortest cycle through min(scc)."""
    start = min(scc)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph.get(v, {})):
                if w not in scc or w in parent:
                    continue
                parent[w] = v
                if w == start:
                    path = [start]
                    while len(path) == 1 or path[-1] != start:
                        path.append(parent[path[-1]])
                    path.reverse()
                    hops = [f'{a} ({graph[a][b].where()})' for a, b in pairwise(path)]
                    return [*hops, start]
                nxt.append(w)
        frontier = nxt
    return sorted(scc)


EDGES = all_edges()


def test_the_table_runs_one_way():
    seen: set[str] = set()
    for layer in LAYERS:
        assert set(layer.may_import) <= seen, f'{layer.name} may import a later layer'
        seen.add(layer.name)
    entries = [e for layer in LAYERS for e in layer.entries]
    assert len(entries) == len(set(entries))


def test_every_module_is_in_a_layer():
    missing = sorted(m for m in modules() if m != ROOT_PACKAGE and layer_of(m) is None)
    assert not missing, f'modules in no layer (add them to LAYERS): {missing}'
    # the package itself only checks the numba cache before any kernel loads
    assert [e.target for e in edges_of(ROOT_PACKAGE)] == ['ppc_ros.kernel_cache']


def test_every_entry_names_a_module():
    known = modules()
    dead = [e for e in _ENTRY_LAYER if not any(m == e or m.startswith(e + '.') for m in known)]
    assert not dead, f'table entries that match no module: {dead}'


def test_every_import_of_the_tree_exists():
    known = modules()
    broken = [f'{e.where()}: {e.statement} ({e.target})' for e in EDGES
              if internal(e) and e.target not in known]
    assert not broken, 'imports of modules that do not exist:\n' + '\n'.join(broken)


def test_no_import_crosses_the_layers_upward():
    bad = violations(EDGES)
    assert not bad, f'{len(bad)} disallowed import(s):\n' + '\n'.join(bad)


def test_no_cycle_between_units():
    bad = unit_cycles(EDGES)
    assert not bad, '\n'.join(bad)


def _edge(importer: str, target: str, line: int = 7) -> Edge:
    return Edge(importer, importer.replace('.', '/') + '.py', line, target,
                f'from {target} import x', True)


@pytest.mark.parametrize(('importer', 'target', 'where'), [
    ('ppc_ros.bags.plot', 'ppc_ros.sim', 'ppc_ros/bags/plot.py:7'),  # the crossings
    ('ppc_ros.control.closed_loop', 'sim_node.plant_node', 'ppc_ros/control/closed_loop.py:7'),
    ('ppc_ros.obstacles', 'ppc_ros.scenario', 'ppc_ros/obstacles.py:7'),
    ('ppc_ros.bags.series', 'ppc_ros.nodes.common', 'ppc_ros/bags/series.py:7'),
    ('ppc_ros.conversions.trajectory', 'ppc_ros.tracking_supervisor',
     'ppc_ros/conversions/trajectory.py:7'),
    ('ppc_ros.conversions.live', 'ppc_ros.bags.writer', 'ppc_ros/conversions/live.py:7'),
    ('ppc_ros.sim', 'ppc_ros.conversions.state', 'ppc_ros/sim.py:7'),
])
def test_the_check_reports_a_crossing_with_module_line_and_name(importer, target, where):
    (line,) = violations([_edge(importer, target)])
    assert line.startswith(where) and importer in line and target in line


def test_the_check_reports_a_cycle_inside_a_layer():
    (line,) = unit_cycles([_edge('ppc_ros.model', 'ppc_ros.planning.planner'),
                           _edge('ppc_ros.planning.settings', 'ppc_ros.model')])
    assert line == ('cycle: ppc_ros.model (ppc_ros/model.py:7) -> ppc_ros.planning '
                    '(ppc_ros/planning/settings.py:7) -> ppc_ros.model')


def test_the_walker_sees_function_level_relative_and_dynamic_imports(tmp_path):
    pkg = tmp_path / 'pkg'
    (pkg / 'sub').mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'sub' / '__init__.py').write_text('')
    (pkg / 'sub' / 'low.py').write_text('X = 1\n')
    (pkg / 'top.py').write_text('import importlib\n')
    (pkg / 'sub' / 'mod.py').write_text(
        'from . import low\n'
        'from ..top import name\n'
        'def f():\n'
        '    import pkg.top\n'
        '    importlib.import_module("pkg.sub.low")\n'
        'def g(module):\n'
        '    return importlib.import_module(module)\n'
        'TABLE = {"a": "pkg.top:main", "b": "not a module"}\n')
    got = {(e.line, e.target, e.lazy) for e in edges_of('pkg.sub.mod', tmp_path, ('pkg',))
           if internal(e, ('pkg',))}
    assert got == {(1, 'pkg.sub.low', False), (2, 'pkg.top', False), (4, 'pkg.top', True),
                   (5, 'pkg.sub.low', True), (8, 'pkg.top', True)}


def _docs_table() -> list[tuple[str, tuple[str, ...], tuple[str, ...]]]:
    text = (ROOT / 'docs' / 'system.md').read_text(encoding='utf-8')
    section = text.split('\n## Layers', 1)[1].split('\n## ', 1)[0]
    lines = section.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith('|'))
    end = next((i for i in range(first, len(lines)) if not lines[i].startswith('|')), len(lines))
    rows = lines[first + 2:end]  # the first table, below its header and rule

    def names(cell: str) -> tuple[str, ...]:
        cell = cell.strip()
        return () if cell in ('', '—') else tuple(c.strip().strip('`') for c in cell.split(','))

    out = []
    for row in rows:
        name, entries, may = (c.strip() for c in row.strip('|').split('|'))
        out.append((name, names(entries), names(may)))
    return out


def test_docs_show_the_same_table():
    want = [(layer.name, layer.entries, layer.may_import) for layer in LAYERS]
    assert _docs_table() == want


def test_sim_node_holds_only_node_executables():
    # the plant and obstacle models are in the core; sim_node keeps what the entry table runs
    from ppc_ros.entry import EXECUTABLES

    runs = {target.partition(':')[0] for target in EXECUTABLES.values()}
    left = sorted(m for m in modules() if m.startswith('sim_node.') and m not in runs)
    assert not left, f'sim_node modules that are not node executables: {left}'
