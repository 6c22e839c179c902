"""The core takes and returns seconds: no nanosecond names in its APIs (AST, nothing run).

Nanoseconds belong to message stamps, so to the ROS-facing side (:data:`NS_SIDE`: the
conversions, nodes, bags and commands). Every other module has no parameter, public
function or method, or class field whose name ends in ``_ns`` (or is ``ns``), except the
modules of :data:`EXEMPT`, each with its reason.
"""

from __future__ import annotations

import ast

from import_graph import ROOT, modules

NS_SIDE = ('ppc_ros.conversions', 'ppc_ros.nodes', 'sim_node', 'ppc_ros.tools', 'ppc_ros.bags')
EXEMPT = {
    'ppc_ros.geometry': 'ns_to_seconds / seconds_to_ns: the one conversion both sides use',
    'ppc_ros.live': "Foxglove's log times and timestamps are integer ns: the view is the "
                    'Foxglove adapter, fed the message stamps ppc_ros.conversions.live reads',
}


def _under(module: str, entries) -> bool:
    return any(module == e or module.startswith(e + '.') for e in entries)


def ns_names(source: str) -> list[tuple[int, str]]:
    """(line, what) of every nanosecond name in the API of ``source``."""
    out = []

    def is_ns(name: str) -> bool:
        return name == 'ns' or name.endswith('_ns')

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            for arg in (*a.posonlyargs, *a.args, a.vararg, *a.kwonlyargs, a.kwarg):
                if arg is not None and is_ns(arg.arg):
                    out.append((node.lineno, f'{node.name}({arg.arg})'))
            if is_ns(node.name) and not node.name.startswith('_'):
                out.append((node.lineno, f'{node.name}()'))
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if (isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)
                        and is_ns(item.target.id)):
                    out.append((item.lineno, f'{node.name}.{item.target.id}'))
    return out


CORE = sorted(m for m in modules() if not _under(m, NS_SIDE) and not _under(m, EXEMPT))


def test_the_core_has_no_nanosecond_names():
    found = [f'{modules()[m].relative_to(ROOT)}:{line}: {what}' for m in CORE
             for line, what in ns_names(modules()[m].read_text(encoding='utf-8'))]
    assert not found, 'nanoseconds in core APIs (take and return seconds):\n' + '\n'.join(found)


def test_the_checked_modules_include_the_time_users():
    assert {'ppc_ros.planning_supervisor', 'ppc_ros.tracking_supervisor', 'ppc_ros.sim',
            'ppc_ros.global_planning.mission', 'ppc_ros.planning.planner',
            'ppc_ros.planning.clock', 'ppc_ros.control.reference'} <= set(CORE)


def test_every_exemption_is_needed():
    for entry in EXEMPT:
        inside = [m for m in modules() if _under(m, (entry,))]
        assert any(ns_names(modules()[m].read_text(encoding='utf-8')) for m in inside), entry


def test_the_scan_sees_parameters_functions_and_fields():
    source = ('def f(t_ns, *, dt): pass\n'
              'def stamp_ns(): pass\n'
              'def _private_ns(): pass\n'
              'class D:\n'
              '    t_ns: int\n'
              '    t: float\n'
              '    def m(self, ns=0): pass\n')
    assert ns_names(source) == [(1, 'f(t_ns)'), (2, 'stamp_ns()'), (5, 'D.t_ns'),
                                (7, 'm(ns)')]
