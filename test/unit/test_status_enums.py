"""Status enums (PlanStatus, StopReason): plain strings in every text form.

And every comparison of a status in the package uses the members, not raw strings.
"""

import ast
import json
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.errors import InputError
from ppc_ros.planning import Plan, PlanStatus
from ppc_ros.planning.panoc import STATUS_NAMES
from ppc_ros.sim import StopReason, simulate

ROOT = Path(__file__).resolve().parents[2]
ENUMS = (PlanStatus, StopReason)


@pytest.mark.parametrize('member', [m for e in ENUMS for m in e], ids=str)
def test_member_is_its_plain_value_in_every_text_form(member):
    value = member.value
    assert member == value and value == member and hash(member) == hash(value)
    assert str(member) == value and type(str(member)) is str
    assert f'{member}' == value and f'{member:>12}' == f'{value:>12}'
    assert '%s' % member == value  # noqa: UP031 (the old formatting path)
    assert '{}'.format(member) == value  # noqa: UP032
    assert json.dumps(member) == json.dumps(value)
    assert json.dumps({member: [member]}) == json.dumps({value: [value]})
    assert type(member)(value) is member
    assert {value: 1}[member] == 1


def test_values_are_the_strings_the_outputs_always_had():
    assert [s.value for s in PlanStatus] == ['converged', 'max_iterations', 'time_limit',
                                             'infeasible', 'fallback', 'not_finite']
    assert [s.value for s in StopReason] == ['goal', 'collision', 'time_limit']
    assert set(STATUS_NAMES.values()) == {PlanStatus.CONVERGED, PlanStatus.MAX_ITERATIONS,
                                          PlanStatus.TIME_LIMIT, PlanStatus.NOT_FINITE}


def _plan(status):
    z = np.zeros((3, 3))
    return Plan(times=np.arange(3.0), states=z, velocities=z[:, :2],
                accelerations=np.zeros((2, 2)), status=status, iterations=0,
                residual=0.0, cost=0.0, max_violation=0.0, solve_time_s=0.0)


def test_plan_takes_a_string_or_a_member_and_rejects_others():
    assert _plan('converged').status is PlanStatus.CONVERGED
    assert _plan(PlanStatus.FALLBACK).status is PlanStatus.FALLBACK
    assert _plan('converged').converged and not _plan('max_iterations').converged
    for bad in ('bogus', 'not_finite', 3):
        with pytest.raises(InputError, match=r'Plan\.status: expected one of .*got'):
            _plan(bad)


def test_simulate_reports_a_stop_reason_member_that_serialises_plainly():
    r = simulate('paper_static', {'time_limit_s': 0.2})
    assert r.stop_reason is StopReason.TIME_LIMIT
    assert json.dumps({'stop_reason': r.stop_reason}) == '{"stop_reason": "time_limit"}'
    assert {p.plan.status for p in r.plans if p.plan is not None} <= set(PlanStatus)
    assert all(type(p.plan.status) is PlanStatus for p in r.plans if p.plan is not None)


def _raw_status_comparisons(path: Path) -> list[str]:
    values = {m.value for e in ENUMS for m in e}
    names = ('status', 'reason', 'verdict')
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Compare):
            continue
        sides = [node.left, *node.comparators]
        literal = [s for s in sides if isinstance(s, ast.Constant) and s.value in values]
        literal += [e for s in sides if isinstance(s, (ast.Tuple, ast.List, ast.Set))
                    for e in s.elts if isinstance(e, ast.Constant) and e.value in values]
        if literal and any(n in ast.unparse(s).lower() for s in sides for n in names):
            found.append(f'{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}')
    return found


def test_no_status_is_compared_as_a_raw_string():
    found = []
    for pkg in ('ppc_ros', 'sim_node', 'bench'):
        for path in sorted((ROOT / pkg).rglob('*.py')):
            found += _raw_status_comparisons(path)
    assert not found, 'compare with the PlanStatus / StopReason member:\n' + '\n'.join(found)
