"""Algorithm modules must not import ROS: they run and are tested without DDS."""

import subprocess
import sys

import pytest

ALGORITHM_MODULES = [
    'ppc_ros.model',
    'sim_node.plant',
    'sim_node.obstacles',
]


@pytest.mark.parametrize('module', ALGORITHM_MODULES)
def test_module_does_not_import_rclpy(module):
    code = (
        f'import sys, importlib; importlib.import_module({module!r}); '
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'rosidl_runtime_py', 'builtin_interfaces', 'std_msgs', 'geometry_msgs', "
        "'nav_msgs', 'sensor_msgs', 'trajectory_msgs', 'rosbags', 'mcap')); "
        'print(bad); sys.exit(1 if bad else 0)'
    )
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f'{module} imports ROS/bag modules: {proc.stdout}{proc.stderr}'
