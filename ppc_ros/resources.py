"""Locate the package's shared files (``config/``, scenarios, maps) on every kind of install.

Order: the ament index (colcon install: ``share/ppc_ros``), the source tree (editable
install or a checkout), then ``<sys.prefix>/share/ppc_ros`` (pip wheel install).
"""

from __future__ import annotations

import sys
from functools import lru_cache
from pathlib import Path

PACKAGE = 'ppc_ros'


@lru_cache(maxsize=1)
def share_dir() -> Path:
    """Return the directory that holds ``config/`` for this installation."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            path = Path(get_package_share_directory(PACKAGE))
            if (path / 'config').is_dir():
                return path
        except (PackageNotFoundError, OSError):
            # OSError: AMENT_PREFIX_PATH unset (pip install, no workspace sourced)
            pass
    except ImportError:
        pass
    source = Path(__file__).resolve().parents[1]
    if (source / 'config').is_dir() and (source / 'package.xml').is_file():
        return source
    installed = Path(sys.prefix) / 'share' / PACKAGE
    if (installed / 'config').is_dir():
        return installed
    raise FileNotFoundError(
        f'cannot find the {PACKAGE} share directory (looked in the ament index, {source} '
        f'and {installed})'
    )


def config_path(name: str) -> Path:
    """Path of ``config/<name>`` (e.g. ``plant.yaml``)."""
    return share_dir() / 'config' / name


def scenario_dir() -> Path:
    """Directory of the shipped scenarios (``config/scenarios``)."""
    return share_dir() / 'config' / 'scenarios'
