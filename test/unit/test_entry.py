"""Entry points: every executable resolves, and a missing ROS install is one line, not a traceback.

The subprocess blocks ``rclpy`` (a meta-path finder raising ModuleNotFoundError) to stand
for a pip install without the ``ros`` extra and no sourced Jazzy.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ppc_ros.entry import EXECUTABLES, missing_dependency

ROOT = Path(__file__).resolve().parents[2]
BLOCKED = textwrap.dedent("""
    import sys
    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] == 'rclpy':
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    sys.meta_path.insert(0, Block())
    sys.argv = sys.argv[1:]
    import ppc_ros.entry as entry
    sys.exit(getattr(entry, sys.argv[0])())
""")


@pytest.mark.parametrize('name', sorted(EXECUTABLES))
def test_every_executable_resolves_to_a_main(name):
    module, _, func = EXECUTABLES[name].partition(':')
    assert callable(getattr(importlib.import_module(module), func))


@pytest.mark.parametrize('argv', [
    ['plant'], ['planner', '--ros-args', '-p', 'rate:=5.0'], ['global_planner'],
    ['graph', '--scenario', 'paper_linear'],
])
def test_without_rclpy_a_command_says_what_to_install(argv, tmp_path):
    proc = subprocess.run([sys.executable, '-c', BLOCKED, *argv], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f"{argv[0]}: needs the Python package 'rclpy'"), proc.stderr
    assert 'pip install "ppc_ros[ros]"' in last and '/opt/ros/jazzy/setup.bash' in last
    assert 'ROS_DOMAIN_ID' not in proc.stderr  # ppc-graph started nothing


def test_tools_that_need_no_ros_run_without_it(tmp_path):
    proc = subprocess.run([sys.executable, '-c', BLOCKED, 'bag', 'info',
                           str(ROOT / 'test' / 'bags' / 'tiny')], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert '/odom' in proc.stdout


def test_other_missing_modules_are_not_hidden():
    assert missing_dependency(ModuleNotFoundError('x', name='numpy')) is None
    assert 'ppc_ros[bags]' in missing_dependency(ModuleNotFoundError('x', name='matplotlib'))


NO_FOXGLOVE = BLOCKED.replace("== 'rclpy'", "== 'foxglove'")


@pytest.mark.parametrize('argv', [
    ['live'], ['bag', 'play', str(ROOT / 'test' / 'bags' / 'tiny'), '--live'],
])
def test_without_the_live_extra_the_live_view_says_what_to_install(argv, tmp_path):
    proc = subprocess.run([sys.executable, '-c', NO_FOXGLOVE, *argv], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last == (f"{argv[0]}: needs the Python package 'foxglove', which is not installed: "
                    'pip install "ppc_ros[live]"'), proc.stderr
