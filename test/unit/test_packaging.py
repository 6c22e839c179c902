"""The package installs the way ROS 2 users and pip users expect.

* ``colcon build`` (colcon from PyPI) in a temporary workspace produces an ament_python
  install: the ament index knows ``ppc_ros``, its share directory holds package.xml and the
  configs, and ``lib/ppc_ros/<exe>`` scripts start (``plant --help``).
* The pip install (this venv) has the same entry points with the ``ppc-`` prefix.
"""

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


from ppc_ros.entry import EXECUTABLES  # noqa: E402  (after ROOT)


def _copy_tree(dst: Path) -> None:
    """Copy what git tracks (plus untracked, unignored files) into ``dst``."""
    files = subprocess.run(
        ['git', 'ls-files', '-co', '--exclude-standard'],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            target = dst / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    colcon = Path(sys.executable).with_name('colcon')
    if not colcon.exists():
        pytest.fail('colcon is not installed in the test venv (colcon-common-extensions)')
    ws = tmp_path_factory.mktemp('colcon_ws')
    _copy_tree(ws / 'src' / 'ppc_ros')
    proc = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src', '--event-handlers', 'console_direct-'],
        cwd=ws, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / 'install'


def _install_env(install: Path) -> dict:
    env = dict(os.environ)
    prefix = install / 'ppc_ros'
    site = sysconfig.get_path('purelib', vars={'base': str(prefix)})
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        [str(prefix)] + [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    )
    env['PYTHONPATH'] = os.pathsep.join([site, env.get('PYTHONPATH', '')])
    return env


@pytest.mark.timeout(600)
def test_colcon_install_is_an_ament_package(colcon_install):
    env = _install_env(colcon_install)
    code = (
        'from ament_index_python.packages import get_package_share_directory as g, '
        'get_packages_with_prefixes as p; import os; d = g("ppc_ros"); '
        'print(d); assert "ppc_ros" in p(); '
        'assert os.path.isfile(os.path.join(d, "package.xml")); '
        'assert os.path.isdir(os.path.join(d, "config", "scenarios"))'
    )
    proc = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert Path(proc.stdout.strip()) == colcon_install / 'ppc_ros' / 'share' / 'ppc_ros'


@pytest.mark.timeout(600)
def test_colcon_scripts_land_in_lib_and_start(colcon_install):
    lib = colcon_install / 'ppc_ros' / 'lib' / 'ppc_ros'
    assert sorted(p.name for p in lib.iterdir()) == sorted(EXECUTABLES)
    env = _install_env(colcon_install)
    proc = subprocess.run([str(lib / 'plant'), '--help'], env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'usage: plant' in proc.stdout
    # the script ran the installed copy, not the source tree
    probe = subprocess.run(
        [sys.executable, '-c', 'import sim_node; print(sim_node.__file__)'],
        env=env, capture_output=True, text=True, timeout=60, cwd=colcon_install,
    )
    assert str(colcon_install) in probe.stdout, probe.stdout + probe.stderr


def test_pip_install_has_prefixed_scripts():
    bindir = Path(sys.executable).parent
    missing = [f'ppc-{name.replace("_", "-")}' for name in EXECUTABLES
               if not (bindir / f'ppc-{name.replace("_", "-")}').exists()]
    assert not missing, f'console scripts missing from {bindir}: {missing}'
