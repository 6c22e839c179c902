"""Algorithm modules must not import ROS: they run and are tested without DDS.

Every module of ``ppc_ros`` and ``sim_node`` is held to it except the ROS-facing ones in
:data:`ROS_FACING`: the nodes, the message conversions, ``ppc-bag play`` (the one bag module
that publishes) and ppc-graph's DDS side (probe, waits, run, CLI). Read from each module's
AST (``import_graph``), so imports inside functions count too. A ROS-free module

* imports no ROS package anywhere;
* imports no ROS-facing module anywhere, except the command dispatchers (:data:`DISPATCHERS`),
  which load the command a user asked for from inside a function.

The exemption is kept tight: every ROS-facing entry holds a module that does use ROS. And
one interpreter imports every ROS-free module and must end with no ROS package loaded.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from import_graph import ROOT, edges_of, modules

ROS_FACING = (
    'ppc_ros.nodes', 'sim_node', 'ppc_ros.bags.play',
    'ppc_ros.tools.graph.probe', 'ppc_ros.tools.graph.wait', 'ppc_ros.tools.graph.run',
    'ppc_ros.tools.graph.cli', 'ppc_ros.tools.graph.__main__', 'ppc_ros.tools.lifecycle_manager',
    'ppc_ros.conversions.diagnostics', 'ppc_ros.conversions.global_plan',
    'ppc_ros.conversions.live', 'ppc_ros.conversions.obstacles', 'ppc_ros.conversions.ros_types',
    'ppc_ros.conversions.tracked_reference', 'ppc_ros.conversions.state',
    'ppc_ros.conversions.time',
    'ppc_ros.conversions.trajectory', 'ppc_ros.conversions.wrench',
)
# ROS-facing without a static import of ROS: what they load is named at run time
RUNTIME_ROS = {'ppc_ros.conversions.ros_types': 'imports rclpy message classes by type name'}
DISPATCHERS = ('ppc_ros.entry', 'ppc_ros.bags.cli')
REQUIRED = ['ppc_ros.model', 'ppc_ros.plant.plant', 'ppc_ros.obstacles', 'ppc_ros.bags.series',
            'ppc_ros.bags.plot', 'ppc_ros.bags.cli', 'ppc_ros.conversions.cdr', 'ppc_ros.live.view']
ROS_PACKAGES = ('rclpy', 'rosidl_runtime_py', 'rpyutils', 'builtin_interfaces', 'std_msgs',
                'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'trajectory_msgs',
                'visualization_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'rcl_interfaces',
                'lifecycle_msgs')


def _facing(module: str) -> bool:
    return any(module == e or module.startswith(e + '.') for e in ROS_FACING)


def _ros(edge) -> bool:
    return edge.target.split('.')[0] in ROS_PACKAGES


MODULES = sorted(m for m in modules() if not _facing(m))


def test_required_modules_are_checked():
    assert set(REQUIRED) <= set(MODULES)


@pytest.mark.parametrize('module', MODULES)
def test_module_does_not_import_ros(module):
    bad = [f'{e.where()}: {e.statement}' for e in edges_of(module) if _ros(e)]
    assert not bad, f'{module} imports ROS:\n' + '\n'.join(bad)
    bad = [f'{e.where()}: {e.statement}' for e in edges_of(module) if _facing(e.target)
           and not (module in DISPATCHERS and e.lazy)]
    assert not bad, f'{module} imports a ROS-facing module:\n' + '\n'.join(bad)


@pytest.mark.parametrize('entry', ROS_FACING)
def test_every_exemption_is_needed(entry):
    inside = [m for m in modules() if m == entry or m.startswith(entry + '.')]
    uses = [m for m in inside if m in RUNTIME_ROS or any(_ros(e) for e in edges_of(m))
            or any(_facing(e.target) and not e.lazy and e.target not in inside
                   for e in edges_of(m))]
    assert uses, f'{entry} is exempt but none of its modules imports ROS: check it instead'


def test_the_ros_free_modules_load_no_ros_package():
    code = (
        'import sys, importlib\n'
        f'for name in {MODULES!r}:\n'
        '    importlib.import_module(name)\n'
        f'bad = sorted(m for m in sys.modules if m.split(".")[0] in {ROS_PACKAGES!r})\n'
        'print(bad); sys.exit(1 if bad else 0)\n'
    )
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=240, cwd=ROOT)
    assert proc.returncode == 0, f'importing the ROS-free modules loads ROS: {proc.stdout}' \
                                 f'{proc.stderr[-2000:]}'
