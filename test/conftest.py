"""Test-run environment (SPEC §10): localhost-only DDS, a per-run domain id, a temp log dir.

Set before any test imports rclpy, so every participant a test starts (in process or in a
child process, which inherits the environment) stays on this host and away from other runs.
"""

import os
import random
import tempfile

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if 'PPC_TEST_DOMAIN_ID' not in os.environ:
    # A per-run id (0..101 and 215..232 are the valid Fast DDS ids on Linux); seeded by pid so
    # concurrent runs on one machine are very unlikely to share one.
    os.environ['PPC_TEST_DOMAIN_ID'] = str(random.Random(os.getpid()).randint(1, 100))
os.environ['ROS_DOMAIN_ID'] = os.environ['PPC_TEST_DOMAIN_ID']
_LOG_DIR = tempfile.mkdtemp(prefix='ppc_ros_test_log_')
os.environ['ROS_LOG_DIR'] = _LOG_DIR
os.environ.setdefault('PYTHONUNBUFFERED', '1')


@pytest.fixture(scope='session')
def ros_env() -> dict:
    """Environment for child processes that start rclpy."""
    return dict(os.environ)
