"""Test-run environment (SPEC §10): localhost-only DDS, a per-run domain id, a temp log dir.

Set before any test imports rclpy, so every participant a test starts (in process or in a
child process, which inherits the environment) stays on this host and away from other runs.
"""

import os
import random
import tempfile

import pytest

from ppc_ros.tools.procs import claim_domain_id

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# Each test process (the pytest-xdist controller and every worker) claims its own domain id
# with the same host-wide lock files ppc-graph uses, so the graphs the tests start (which
# claim their own free id), the workers of one run and concurrent test runs never share one.
# PPC_TEST_DOMAIN_ID pins it in a run without workers (`-n 0`); workers ignore it, since
# they would all share the pinned id. Nothing here is written back to PPC_TEST_DOMAIN_ID:
# the workers inherit this process's environment.
_pinned = None if os.environ.get('PYTEST_XDIST_WORKER') else os.environ.get('PPC_TEST_DOMAIN_ID')
_DOMAIN = claim_domain_id(int(_pinned) if _pinned else None,
                          rng=random.Random(os.getpid()))
os.environ['ROS_DOMAIN_ID'] = str(_DOMAIN.domain_id)
_LOG_DIR = tempfile.mkdtemp(prefix='ppc_ros_test_log_')
os.environ['ROS_LOG_DIR'] = _LOG_DIR
os.environ.setdefault('PYTHONUNBUFFERED', '1')


@pytest.fixture(scope='session')
def ros_env() -> dict:
    """Environment for child processes that start rclpy."""
    return dict(os.environ)


def pytest_sessionfinish(session, exitstatus):
    """Give the run's domain id back."""
    _DOMAIN.release()
