"""ament_python set-up for ppc_ros.

One list of entry points serves both installs:

* ``colcon build`` runs ``setup.py install|develop`` and ``setup.cfg`` puts the scripts in
  ``lib/ppc_ros``, where ``ros2 run ppc_ros <name>`` looks; there they keep their bare names.
* ``pip install`` builds a wheel and puts the scripts on ``PATH``; there every name gets the
  ``ppc-`` prefix so that generic names such as ``planner`` do not shadow other tools.
"""

import sys
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ppc_ros'

# executable name -> module:function (SPEC §5 nodes and §6 tools)
EXECUTABLES = {
    'plant': 'sim_node.plant_node:main',
    'obstacles': 'sim_node.obstacle_node:main',
    'planner': 'ppc_ros.nodes.planner_node:main',
    'controller': 'ppc_ros.nodes.controller_node:main',
    'recorder': 'ppc_ros.nodes.recorder_node:main',
    'global_planner': 'ppc_ros.nodes.global_planner_node:main',
    'graph': 'ppc_ros.tools.graph:main',
    'sim': 'ppc_ros.tools.sim_cli:main',
    'tune': 'ppc_ros.tools.tune:main',
    'stress': 'ppc_ros.tools.stress:main',
    'bag': 'ppc_ros.bags.cli:main',
}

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
    ],
    python_requires='>=3.10',
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'pyyaml'],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy[fastrtps]',
            'ros-jazzy-common-interfaces',
            'ros-jazzy-ament-index-python',
        ],
        'bags': ['rosbags', 'mcap', 'matplotlib', 'tqdm'],
        # benchmark baselines only (bench/ppq_bench.py), never needed by the package
        'bench': ['scikit-image'],
        'test': [
            'pytest', 'pytest-timeout', 'ruff', 'casadi', 'colcon-common-extensions',
        ],
    },
    zip_safe=False,
    maintainer='ppc_ros developers',
    maintainer_email='ppc-ros@example.com',
    description='Proximal planning and control of a skid-slipping UGV (Khan & Guivant 2022).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            f'{_PREFIX}{name.replace("_", "-") if _PREFIX else name} = {target}'
            for name, target in EXECUTABLES.items()
        ],
    },
)
