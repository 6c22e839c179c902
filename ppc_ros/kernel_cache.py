"""numba's on-disk kernel cache, kept in step with the package's sources.

numba keys a cached kernel on its own file only: a kernel that inlines a kernel or freezes
a constant from another module keeps the old code after that module changes (a pull, an
edit), and runs then give other numbers than a clean install. :func:`ensure_fresh` (run
when ``ppc_ros`` is imported, before any kernel compiles) compares a digest of every
package source with the one stored beside the cache and, when they differ, deletes every
cached kernel of the package (in its ``__pycache__`` directories and under
``NUMBA_CACHE_DIR``); the kernels then compile once more and are cached again.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP = PACKAGE / '__pycache__' / 'ppc_kernel_sources.sha256'


def sources_digest(package: Path = PACKAGE) -> str:
    """SHA-256 over every ``.py`` file of the package (relative path and contents)."""
    h = hashlib.sha256()
    for path in sorted(package.rglob('*.py')):
        h.update(str(path.relative_to(package)).encode())
        h.update(b'\0')
        h.update(path.read_bytes())
    return h.hexdigest()


def cached_kernels(package: Path = PACKAGE) -> list[Path]:
    """The package's numba cache files (``*.nbi`` index, ``*.nbc`` code)."""
    roots = [package]
    cache_dir = os.environ.get('NUMBA_CACHE_DIR')
    if cache_dir:
        roots += [p for p in Path(cache_dir).rglob(package.name) if p.is_dir()]
    return [f for root in roots for pattern in ('*.nbi', '*.nbc') for f in root.rglob(pattern)]


def ensure_fresh(package: Path = PACKAGE, stamp: Path = STAMP) -> bool:
    """Delete the cached kernels when the sources changed since they were cached.

    Returns True when it deleted (or found nothing to keep). A read-only install, where
    neither the stamp nor the cache can be written, is left as it is.
    """
    digest = sources_digest(package)
    with contextlib.suppress(OSError):
        if stamp.read_text() == digest:
            return False
    for f in cached_kernels(package):
        with contextlib.suppress(OSError):
            f.unlink()
    with contextlib.suppress(OSError):
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    return True
