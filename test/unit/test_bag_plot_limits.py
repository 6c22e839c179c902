"""``accelerations.png`` draws the acceleration box the run used, never a fixed number."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.figure import Figure

from ppc_ros.bags.plot import LIMIT_KEYS, acceleration_limits, draw_accelerations
from ppc_ros.bags.series import BagData, Plan
from ppc_ros.control.reference import ReferenceTrajectory

ROOT = Path(__file__).resolve().parents[2]


def _data(custom: dict, a_peak: tuple[float, float] = (0.4, 0.3)) -> BagData:
    plans = []
    for j in range(5):
        t0 = 0.1 * j
        n = 4
        acc = np.tile(np.asarray(a_peak) * (-1) ** j, (n - 1, 1))
        plans.append(Plan(round(t0 * 1e9), ReferenceTrajectory(
            t0, t0 + 0.1 * np.arange(n), np.zeros((n, 3)), np.zeros((n, 2)), acc)))
    return BagData(path=Path('mem'), custom=custom, plans=plans)


def _limit_lines(data: BagData) -> tuple[list[set[float]], list[str]]:
    fig = Figure()
    draw_accelerations(fig, data)
    levels, labels = [], []
    for ax in fig.axes:
        flat = {float(line.get_ydata()[0]) for line in ax.get_lines()
                if len(line.get_ydata()) == 2 and line.get_ydata()[0] == line.get_ydata()[1]
                and line.get_linestyle() == '--'}
        levels.append(flat)
        labels += ax.get_legend_handles_labels()[1]
    return levels, labels


def test_recorded_limits_are_drawn():
    data = _data({LIMIT_KEYS[0]: '0.8', LIMIT_KEYS[1]: '0.5', 'ppc_ros.scenario': 'paper_linear'})
    assert acceleration_limits(data) == ((0.8, 0.5), 'recorded')
    levels, labels = _limit_lines(data)
    assert levels == [{0.8, -0.8}, {0.5, -0.5}]
    assert any('0.8 m/s² limit (recorded)' in lab for lab in labels)


def test_scenario_limits_are_the_shipped_planner_config():
    # independent truth: config/planner.yaml (paper_linear's planner section sets no limit)
    cfg = yaml.safe_load((ROOT / 'config' / 'planner.yaml').read_text())
    params = cfg['planner']['ros__parameters']
    sc = yaml.safe_load((ROOT / 'config' / 'scenarios' / 'paper_linear.yaml').read_text())
    assert 'a_v_max' not in sc.get('planner', {})
    want = (float(params['a_v_max']), float(params['a_omega_max']))
    assert want[0] != 3.0  # the number the plot used to hard-code
    data = _data({'ppc_ros.scenario': 'paper_linear'})
    limits, source = acceleration_limits(data)
    assert limits == pytest.approx(want, rel=0, abs=0)
    assert 'paper_linear' in source
    levels, _ = _limit_lines(data)
    assert levels == [{want[0], -want[0]}, {want[1], -want[1]}]


@pytest.mark.parametrize('custom, reason', [
    ({}, 'not recorded'),
    ({'ppc_ros.scenario': 'no_such_scenario'}, 'no_such_scenario not found'),
    ({LIMIT_KEYS[0]: '0.2', LIMIT_KEYS[1]: '0.2'}, 'plans exceed'),  # plans reach 0.4, 0.3
])
def test_unknown_limits_draw_no_line_and_say_why(custom, reason):
    data = _data(custom)
    limits, source = acceleration_limits(data)
    assert limits is None and reason in source
    levels, labels = _limit_lines(data)
    assert levels == [set(), set()]
    assert any('no limit line' in lab and reason in lab for lab in labels)
