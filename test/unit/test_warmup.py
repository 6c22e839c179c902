"""``ppc-warmup`` compiles (or loads) every kernel family without error."""

import pytest

from ppc_ros import stress
from ppc_ros.control import kernels as control_kernels
from ppc_ros.global_planning import ppq_kernels
from ppc_ros.tools import warmup


def test_warmup_compiles_the_loop_kernels_here_and_the_planner_in_a_child():
    assert warmup.main([]) == 0  # warm_up raises when the planner's process fails
    # this process compiled (or loaded) the controller's both outputs and the grid planner
    assert control_kernels.controller_step.signatures
    assert control_kernels.velocity_command_step.signatures
    assert ppq_kernels.ppq_kernel.signatures
    assert stress._lattice.signatures


def test_a_failing_planner_process_is_an_error(monkeypatch):
    monkeypatch.setattr(warmup, 'compile_planner', _fail)
    with pytest.raises(RuntimeError, match='compiling the planner failed'):
        warmup.warm_up()


def _fail() -> None:
    raise SystemExit(3)


def test_if_stale_compiles_only_when_nothing_is_cached(monkeypatch):
    calls = []
    monkeypatch.setattr(warmup, 'warm_up', lambda: calls.append(1) or 0.0)
    monkeypatch.setattr(warmup, 'cached_kernels', lambda: ['kernels.f-3.py311.nbi'])
    assert warmup.main(['--if-stale']) == 0 and calls == []
    monkeypatch.setattr(warmup, 'cached_kernels', lambda: [])
    assert warmup.main(['--if-stale']) == 0 and calls == [1]
    monkeypatch.setattr(warmup, 'cached_kernels', lambda: ['kernels.f-3.py311.nbi'])
    assert warmup.main([]) == 0 and calls == [1, 1]  # without the flag: always
