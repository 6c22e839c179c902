"""How ppc-graph starts a node: its command line, environment and parameters file."""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import dump_parameters
from ppc_ros.tools.graph.layout import NODES


def child_env(domain_id: int, log_dir: Path) -> dict[str, str]:
    """Environment of every child: our domain, localhost discovery, logs in the run dir.

    Discovery stays on this host unless the user set ROS_AUTOMATIC_DISCOVERY_RANGE.
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # unless the user chose
    env['ROS_LOG_DIR'] = str(log_dir / 'ros')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def write_params_file(path: Path, params: Mapping[str, Mapping[str, Any]]) -> None:
    """``{node: {param: value}}`` → a ``--params-file`` YAML (``node: ros__parameters:``)."""
    path.write_text(dump_parameters(params, sort_keys=True), encoding='utf-8')


# ``--executor single`` runs a node module as ``__main__`` with ``run_node``'s executor
# default replaced by the SingleThreadedExecutor (for comparisons, docs/system.md); the
# default ``events`` starts ``python -m <module>`` as is.
_LAUNCH_SINGLE = (
    'import runpy, sys\n'
    'from ppc_ros.nodes import common\n'
    "common.run_node.__defaults__ = (None, 'single')\n"
    'module = sys.argv[1]\n'
    'sys.argv = [module] + sys.argv[2:]\n'
    "runpy.run_module(module, run_name='__main__', alter_sys=True)\n"
)
EXECUTORS = ('events', 'single')


def node_command(node: str, params_file: Path, sim_time: bool,
                 executor: str = 'events') -> list[str]:
    """``python -m <module> --ros-args --params-file <file> [-p use_sim_time:=true]``.

    With ``executor='single'`` the module runs through ``_LAUNCH_SINGLE`` instead.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f'executor must be one of {", ".join(EXECUTORS)}, got {executor!r}')
    if executor == 'single':
        argv = [sys.executable, '-c', _LAUNCH_SINGLE, NODES[node]]
    else:
        argv = [sys.executable, '-m', NODES[node]]
    argv += ['--ros-args', '--params-file', str(params_file)]
    if sim_time:
        argv += ['-p', 'use_sim_time:=true']
    return argv


# Lockstep controller and planner read no clock (every time is a message stamp; the
# planner's ticks come from its own /clock subscription): without use_sim_time their time
# sources do not subscribe to /clock, two deliveries fewer per /clock.
_NO_SIM_TIME_IN_LOCKSTEP = ('controller', 'planner')


def uses_sim_time(node: str, mode: str) -> bool:
    """Whether ``node`` runs with ``use_sim_time`` in ``mode``.

    The plant is the clock; the live view reads only message stamps.
    """
    if node in ('plant', 'live'):
        return False
    return not (mode == 'lockstep' and node in _NO_SIM_TIME_IN_LOCKSTEP)
