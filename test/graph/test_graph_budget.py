"""ppc-graph's delivery budget (no DDS): validation, the nodes' parameters, child limits."""

import os
import sys
import time

import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.sim import build
from ppc_ros.tools.graph.budget import DeliveryBudget
from ppc_ros.tools.graph.params import node_parameters
from ppc_ros.tools.procs import ProcessGroup


@pytest.mark.parametrize('kwargs, field', [
    ({'viewer_divider': 0}, 'viewer_divider'),
    ({'viewer_divider': 2.5}, 'viewer_divider'),  # 2.0 is 2, as in every settings class
    ({'viewer_divider': True}, 'viewer_divider'),
    ({'pin_loop': 1}, 'pin_loop'),
    ({'watch': 'clock'}, 'watch'),
    ({'recorder_nice': -1}, 'recorder_nice'),
    ({'recorder_nice': 20}, 'recorder_nice'),
])
def test_budget_rejects_bad_values(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        DeliveryBudget(**kwargs)


def test_budget_sets_the_dividers_and_the_watch_feed(tmp_path):
    c = build('paper_linear', {})
    lean = node_parameters(c, 'lockstep', 1.0, tmp_path / 'bag')
    assert lean['controller']['cmd_vel_divider'] == 5
    assert lean['controller']['disturbance_estimate_divider'] == 5
    assert lean['plant']['disturbance_divider'] == 5
    # the loop's own topics stay at full rate; the controller takes the one /plant_state
    assert 'odom_divider' not in lean['plant'] and 'joint_states_divider' not in lean['plant']
    assert lean['controller']['state_input'] == 'plant_state'
    # the watcher reads the plant's diagnostics at the obstacle period
    assert lean['plant']['diagnostics_period'] == pytest.approx(
        c.options.obstacle_every * 0.01)
    assert lean['recorder']['publish_dividers'] == \
        '/cmd_vel:5,/disturbance:5,/disturbance_estimate:5'
    full = node_parameters(c, 'lockstep', 1.0, tmp_path / 'bag',
                           DeliveryBudget(viewer_divider=1, watch='odom'))
    assert full['controller']['cmd_vel_divider'] == 1
    assert 'diagnostics_period' not in full['plant']


def test_child_nice_and_cpus(tmp_path):
    cpus = sorted(os.sched_getaffinity(0))
    group = ProcessGroup(sigint_wait_s=0.5, sigterm_wait_s=0.5)
    before = os.getpriority(os.PRIO_PROCESS, 0)
    child = group.start('c', [sys.executable, '-c', 'import time; time.sleep(30)'],
                        os.environ, tmp_path / 'c.log', nice=7, cpus=cpus[:1])
    try:
        deadline = time.monotonic() + 10
        while os.getpriority(os.PRIO_PROCESS, child.pid) != before + 7:
            assert time.monotonic() < deadline, 'nice not applied'
            time.sleep(0.02)
        assert os.sched_getaffinity(child.pid) == set(cpus[:1])
        assert os.getpriority(os.PRIO_PROCESS, 0) == before  # ours unchanged
    finally:
        group.stop()


def test_cmd_vel_takes_the_stamps_of_the_wheel_torques_it_follows(tmp_path):
    import numpy as np

    from ppc_ros.bags.series import BagData, _cmd_vel_stamps, publish_dividers

    custom = {'ppc_ros.publish_dividers': '/cmd_vel:5,/disturbance:5,bad,/x:0'}
    assert publish_dividers(custom) == {'/cmd_vel': 5, '/disturbance': 5}
    data = BagData(path=tmp_path, custom=custom)
    data.torque_cmd_t = np.arange(3, 23) * 0.01  # steps 3..22
    # steps 5, 10, 15, 20 are the ones with k mod 5 = 0
    np.testing.assert_allclose(_cmd_vel_stamps(data, 4), [0.05, 0.10, 0.15, 0.20])
    assert _cmd_vel_stamps(data, 3) is None  # a lost message: cannot pair one to one
    data.custom = {}
    np.testing.assert_allclose(_cmd_vel_stamps(data, 20), data.torque_cmd_t)
