"""ament_python set-up for ppc_ros.

One list of entry points serves both installs:

* ``colcon build`` runs ``setup.py install|develop`` and ``setup.cfg`` puts the scripts in
  ``lib/ppc_ros``, where ``ros2 run ppc_ros <name>`` looks; there they keep their bare names.
* ``pip install`` builds a wheel and puts the scripts on ``PATH``; there every name gets the
  ``ppc-`` prefix so that generic names such as ``planner`` do not shadow other tools.
"""

import ast
import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'ppc_ros'

def _executables() -> dict:
    """``EXECUTABLES`` of ppc_ros/entry.py (name -> module:function), read, not imported."""
    tree = ast.parse((Path(__file__).parent / 'ppc_ros' / 'entry.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == 'EXECUTABLES':
            return ast.literal_eval(node.value)
    raise RuntimeError('ppc_ros/entry.py has no EXECUTABLES table')


# SPEC §5 nodes and §6 tools; each runs through ppc_ros.entry (one line for a missing dep)
EXECUTABLES = _executables()

_COLCON = any(arg in ('install', 'develop') for arg in sys.argv[1:])
_PREFIX = '' if _COLCON else 'ppc-'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['ppc_ros', 'ppc_ros.*', 'sim_node', 'sim_node.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + PACKAGE + '/config/maps', glob('config/maps/*')),
        ('share/' + PACKAGE + '/config/foxglove', glob('config/foxglove/*')),
    ],
    python_requires='>=3.10',
    # the bag libraries are pure Python and every tool records or reads bags; rclpy and the
    # message packages come from the ros extra or a Jazzy install
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'pyyaml', 'rosbags', 'mcap'],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy[fastrtps]',
            'ros-jazzy-common-interfaces',
            'ros-jazzy-ament-index-python',
        ],
        'bags': ['matplotlib', 'tqdm'],  # ppc-bag plot, progress bars
        'live': ['foxglove-sdk'],  # ppc-graph --live, ppc-bag play --live (Foxglove WebSocket)
        # benchmark baselines only (bench/ppq_bench.py), never needed by the package
        'bench': ['scikit-image'],
        'test': [
            'pytest', 'pytest-timeout', 'pytest-xdist', 'ruff', 'casadi',
            'colcon-common-extensions',
            'websockets', 'protobuf',  # the live view's protocol test: a real WebSocket client
        ],
    },
    zip_safe=False,
    maintainer='ppc_ros developers',
    maintainer_email='ppc-ros@example.com',
    description='Proximal planning and control of a skid-slipping UGV (Khan & Guivant 2022).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            f'{_PREFIX}{name.replace("_", "-") if _PREFIX else name} = ppc_ros.entry:{name}'
            for name in EXECUTABLES
        ],
    },
)
