"""The numba cache is dropped when any package source changes (ppc_ros.kernel_cache)."""

from ppc_ros import kernel_cache
from ppc_ros.kernel_cache import ensure_fresh, sources_digest


def _package(tmp_path):
    pkg = tmp_path / 'pkg'
    (pkg / 'sub' / '__pycache__').mkdir(parents=True)
    (pkg / 'a.py').write_text('X = 1\n')
    (pkg / 'sub' / 'kernels.py').write_text('import numba\n')
    cached = [pkg / 'sub' / '__pycache__' / 'kernels.f-3.py311.nbi',
              pkg / 'sub' / '__pycache__' / 'kernels.f-3.py311.1.nbc']
    return pkg, pkg / '__pycache__' / 'stamp', cached


def _cache(files):
    for f in files:
        f.write_bytes(b'cached')


def test_unchanged_sources_keep_the_cache_and_any_change_drops_it(tmp_path, monkeypatch):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    pkg, stamp, cached = _package(tmp_path)
    assert ensure_fresh(pkg, stamp)  # no stamp yet: whatever is cached cannot be trusted
    _cache(cached)
    assert not ensure_fresh(pkg, stamp)
    assert all(f.exists() for f in cached)
    (pkg / 'a.py').write_text('X = 2\n')  # a module without numba: its constants may be frozen
    assert ensure_fresh(pkg, stamp)
    assert not any(f.exists() for f in cached)
    assert stamp.read_text() == sources_digest(pkg)


def test_numba_cache_dir_is_cleaned_too(tmp_path, monkeypatch):
    pkg, stamp, _ = _package(tmp_path)
    elsewhere = tmp_path / 'cache' / 'work' / 'pkg' / 'sub'
    elsewhere.mkdir(parents=True)
    other = elsewhere / 'kernels.g-9.py311.nbi'
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path / 'cache'))
    ensure_fresh(pkg, stamp)
    other.write_bytes(b'cached')
    (pkg / 'sub' / 'kernels.py').write_text('import numba  # edited\n')
    assert ensure_fresh(pkg, stamp)
    assert not other.exists()


def test_the_package_stamp_matches_its_sources_after_import():
    # importing ppc_ros ran ensure_fresh: the stamp (where writable) is the current digest
    if kernel_cache.STAMP.exists():
        assert kernel_cache.STAMP.read_text() == sources_digest()


def test_no_kernel_lets_llvm_fuse_multiply_adds():
    """No kernel asks for FMA contraction (fastmath 'contract', 'fast' or True).

    A contracted kernel's numbers depend on whether its callees were compiled in the same
    process (inlined, fused) or loaded from the cache (not inlined): the lockstep graph and
    the in-process loop then disagree (docs/planner.md, "Start-up and the numba cache").
    """
    import ast

    from ppc_ros.planning import panoc_kernels

    assert 'contract' not in panoc_kernels._FASTMATH and 'fast' not in panoc_kernels._FASTMATH
    bad = []
    for path in sorted(kernel_cache.PACKAGE.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.keyword) and node.arg == 'fastmath':
                value = node.value
                ok = isinstance(value, ast.Name) and value.id == '_FASTMATH'
                ok = ok or (isinstance(value, ast.Constant) and value.value is False)
                if not ok:
                    bad.append(f'{path.relative_to(kernel_cache.PACKAGE)}:{node.lineno}')
    assert not bad, f'fastmath other than panoc_kernels._FASTMATH: {bad}'
