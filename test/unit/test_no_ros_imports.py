"""Algorithm modules must not import ROS: they run and are tested without DDS.

Every module of ``ppc_ros`` and ``sim_node`` is checked except the ROS-facing layers: the
nodes (``ppc_ros/nodes``, ``*_node.py``), the message conversions, the bag tools that publish
(``ppc_ros/bags``) and the graph launcher. Each module is imported in a fresh interpreter.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROS_FACING = ('ppc_ros.nodes', 'ppc_ros.conversions', 'ppc_ros.bags', 'ppc_ros.tools.graph',
              'ppc_ros.tools.procs')
REQUIRED = ['ppc_ros.model', 'ppc_ros.plant.plant', 'ppc_ros.obstacles']
ROS_PACKAGES = ('rclpy', 'rosidl_runtime_py', 'rpyutils', 'builtin_interfaces', 'std_msgs',
                'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'trajectory_msgs',
                'visualization_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'rcl_interfaces')


def _algorithm_modules() -> list[str]:
    out = []
    for pkg in ('ppc_ros', 'sim_node'):
        for path in sorted((ROOT / pkg).rglob('*.py')):
            rel = path.relative_to(ROOT).with_suffix('')
            name = '.'.join(rel.parts)
            if name.endswith('.__init__'):
                name = name[: -len('.__init__')]
            if name.endswith('_node') or name.startswith(ROS_FACING):
                continue
            out.append(name)
    return out


MODULES = _algorithm_modules()


def test_required_modules_are_checked():
    assert set(REQUIRED) <= set(MODULES)


@pytest.mark.parametrize('module', MODULES)
def test_module_does_not_import_ros(module):
    code = (
        f'import sys, importlib; importlib.import_module({module!r}); '
        f'bad = sorted(m for m in sys.modules if m.split(".")[0] in {ROS_PACKAGES!r}); '
        'print(bad); sys.exit(1 if bad else 0)'
    )
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, f'{module} imports ROS: {proc.stdout}{proc.stderr}'
