"""ppc-graph --base velocity: lockstep equality with ppc-sim; the default scenario in real time.

The velocity base's loop is /odom → controller (output cmd_vel) → /cmd_vel → plant
(base velocity); these tests check that wiring and the acceptance criterion, not the math.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def _run(tmp_path, *args, mode='--lockstep', timeout=900):
    cmd = [sys.executable, '-m', 'ppc_ros.tools.graph', '--bag-dir', str(tmp_path),
           '--base', 'velocity', mode, '--json', *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_velocity_base_lockstep_graph_equals_the_in_process_loop(tmp_path):
    from ppc_ros.bags.series import load_bag_data
    from ppc_ros.sim import simulate

    seconds = 6.0
    proc = _run(tmp_path, '--scenario', 'paper_linear', '--set', f'time_limit_s={seconds}')
    assert proc.returncode in (0, 1), proc.stderr
    summary = json.loads(proc.stdout)
    data = load_bag_data(Path(summary['bag']))
    sim = simulate('paper_linear', {'time_limit_s': seconds, 'sim.base': 'velocity'})
    k = np.rint(data.odom_t * 100).astype(int)
    keep = k < sim.arrays['pose'].shape[0]
    assert keep.sum() >= 0.9 * sim.arrays['pose'].shape[0]
    graph_pose = data.pose[keep]
    sim_pose = sim.arrays['pose'][k[keep]]
    assert np.array_equal(graph_pose[:, :2], sim_pose[:, :2])
    assert np.abs(graph_pose[:, 2] - sim_pose[:, 2]).max() <= 1e-12
    # the commands: the j-th /cmd_vel answers the j-th state, equal to the loop's û_c
    kc = np.rint(data.cmd_vel_t * 100).astype(int)
    ok = kc < sim.steps
    assert ok.sum() >= 0.9 * sim.steps
    assert np.array_equal(data.cmd_vel[ok], sim.arrays['cmd_velocity'][kc[ok]])
    assert data.torque_cmd.shape[0] == 0  # no /wheel_torque on a velocity base
    for key in ('reached_goal', 'collision', 'time_to_goal_s', 'sim_time_s'):
        assert summary[key] == sim.summary[key], key
    assert summary['min_clearance_m'] == pytest.approx(sim.summary['min_clearance_m'], abs=1e-9)
    # the summary keeps its shape; no wheel torques, so no saturation figure
    assert set(summary) == set(sim.summary)
    assert summary['torque_saturation_fraction'] is None
    assert sim.summary['torque_saturation_fraction'] is None
    assert data.custom['ppc_ros.publish_dividers'] == '/cmd_vel:1'


def test_velocity_base_realtime_graph_reaches_the_goal_of_the_default_scenario(tmp_path):
    # real time at rate 1: the plant steps on its wall-clock timer and takes the latest
    # /cmd_vel (the lockstep run of the whole scenario equals ppc-sim, tested above and in
    # test/unit/test_sim_velocity_base.py)
    proc = _run(tmp_path, '--scenario', 'paper_linear', mode='--realtime')
    summary = json.loads(proc.stdout)
    assert summary['reached_goal'] and not summary['collision'], summary
    assert summary['min_clearance_m'] >= 0.0
    assert proc.returncode == 0, proc.stderr
