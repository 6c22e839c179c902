"""ppc-graph end to end: lockstep equality with ppc-sim, isolation, clean shutdown.

Each test starts the whole graph (five node processes) through the ppc-graph command, so
these are slow; they check wiring, determinism and process hygiene, not the algorithms.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SMALL_SCENARIOS = [
    'paper_linear', 'paper_nonlinear', 'paper_static', 'crossing_traffic', 'forced_reverse',
]



def _graph_cmd(*args):
    return [sys.executable, '-m', 'ppc_ros.tools.graph', *args]


def _run(tmp_path, *args, timeout=600):
    proc = subprocess.run(_graph_cmd('--bag-dir', str(tmp_path), *args), capture_output=True,
                          text=True, timeout=timeout)
    return proc


def _log_dir(stderr: str) -> Path:
    m = re.search(r'logs in (\S+)', stderr)
    assert m, stderr
    return Path(m.group(1))


def _domain(stderr: str) -> int:
    m = re.search(r'ROS_DOMAIN_ID=(\d+)', stderr)
    assert m, stderr
    return int(m.group(1))


def _processes_mentioning(text: str) -> list[int]:
    pids = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f'/proc/{entry}/cmdline', 'rb') as fh:
                cmd = fh.read().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if text in cmd:
            pids.append(int(entry))
    return pids


def _domain_shm_files(domain: int) -> list[str]:
    lo = 7400 + 250 * domain
    out = []
    for name in os.listdir('/dev/shm'):
        if 'fastrtps_port' in name:
            digits = ''.join(ch for ch in name.split('port', 1)[1] if ch.isdigit())
            if digits and lo <= int(digits) < lo + 250:
                out.append(name)
    return out


def _bag_path(summary: dict) -> Path:
    assert summary['bag'], summary
    return Path(summary['bag'])


def test_lockstep_graph_equals_the_in_process_loop(tmp_path):
    from ppc_ros.bags.series import load_bag_data
    from ppc_ros.sim import simulate

    seconds = 6.0
    proc = _run(tmp_path, '--scenario', 'paper_linear', '--lockstep', '--json',
                '--set', f'time_limit_s={seconds}')
    assert proc.returncode in (0, 1), proc.stderr
    summary = json.loads(proc.stdout)
    data = load_bag_data(_bag_path(summary))
    sim = simulate('paper_linear', {'time_limit_s': seconds})
    k = np.rint(data.odom_t * 100).astype(int)
    keep = k < sim.arrays['pose'].shape[0]
    assert keep.sum() >= 0.9 * sim.arrays['pose'].shape[0]  # the bag holds the whole run
    graph_pose = data.pose[keep]
    sim_pose = sim.arrays['pose'][k[keep]]
    # positions cross the wire as float64: identical; headings come back through the
    # quaternion (one rounding), identical up to that rounding
    assert np.abs(graph_pose[:, :2] - sim_pose[:, :2]).max() <= 1e-9
    assert np.array_equal(graph_pose[:, :2], sim_pose[:, :2])
    assert np.abs(graph_pose[:, 2] - sim_pose[:, 2]).max() <= 1e-12
    # and the commands: /wheel_torque stamped t_k equals the loop's command at t_k
    kt = np.rint(data.torque_cmd_t * 100).astype(int)
    kt_keep = kt < sim.steps
    np.testing.assert_allclose(data.torque_cmd[kt_keep], sim.arrays['torque_cmd'][kt[kt_keep]],
                               rtol=0, atol=1e-12)
    # /controller/reference: the reference the loop tracked, at the same steps, same values
    # (the steps it is published on are checked exactly in test_controller_node; here the
    # recorder's subscription may match the controller a few steps after the loop started)
    kr = np.rint(data.reference_t * 100).astype(int)
    in_sim = kr < sim.steps
    sim_ref = sim.arrays['ref_pose']
    tracked = np.flatnonzero(~np.isnan(sim_ref[:, 0]))
    common = kr[in_sim]
    assert np.isin(common, tracked).all()  # never a reference on a step the loop did not track
    assert common.shape[0] >= 0.9 * tracked.shape[0]
    graph_ref = data.reference_pose[in_sim]
    assert np.array_equal(graph_ref[:, :2], sim_ref[common, :2])
    assert np.abs(graph_ref[:, 2] - sim_ref[common, 2]).max() <= 1e-12
    assert np.array_equal(data.reference_velocity[in_sim], sim.arrays['ref_velocity'][common])
    # the summary from the bag is the in-process summary (up to timing keys)
    for key in ('reached_goal', 'collision', 'time_to_goal_s', 'sim_time_s'):
        assert summary[key] == sim.summary[key], key
    assert summary['min_clearance_m'] == pytest.approx(sim.summary['min_clearance_m'], abs=1e-9)
    # the delivery budget: the loop's topics every step, the viewer-only ones every 5th step
    # (recorded in the bag's metadata)
    assert data.custom['ppc_ros.publish_dividers'] == \
        '/cmd_vel:5,/disturbance:5,/disturbance_estimate:5'
    steps = np.unique(k)  # (t_0 is re-published until the loop starts)
    assert np.array_equal(steps, np.arange(steps[0], steps[-1] + 1))
    for t in (data.dist_t, data.dist_est_t):
        kd = np.rint(t * 100).astype(int)
        assert kd.shape[0] >= 0.9 * steps.shape[0] / 5 and np.all(kd % 5 == 0)


@pytest.fixture(scope='module', params=SMALL_SCENARIOS)
def lockstep_run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    proc = _run(tmp, '--scenario', request.param, '--lockstep', '--json', timeout=900)
    return request.param, proc, json.loads(proc.stdout)


def test_shipped_scenario_in_lockstep_graph_has_no_collision(lockstep_run):
    name, proc, summary = lockstep_run
    assert not summary['collision'] and summary['min_clearance_m'] >= 0.0, (name, summary)
    assert (_bag_path(summary) / 'metadata.yaml').is_file()


def test_shipped_scenario_in_lockstep_graph_reaches_goal(lockstep_run):
    name, proc, summary = lockstep_run
    assert summary['reached_goal'], (name, summary)
    assert proc.returncode == 0


def test_two_runs_at_once_do_not_interfere(tmp_path):
    args = ['--scenario', 'paper_static', '--lockstep', '--json', '--set', 'time_limit_s=3']
    a = subprocess.Popen(_graph_cmd('--bag-dir', str(tmp_path / 'a'), *args),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen(_graph_cmd('--bag-dir', str(tmp_path / 'b'), *args),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out_a, err_a = a.communicate(timeout=600)
    out_b, err_b = b.communicate(timeout=600)
    assert _domain(err_a) != _domain(err_b)
    sa, sb = json.loads(out_a), json.loads(out_b)
    from ppc_ros.bags.series import load_bag_data

    da, db = load_bag_data(_bag_path(sa)), load_bag_data(_bag_path(sb))
    # each run saw only its own graph: one goal, one plant's odometry, same trajectory
    for d in (da, db):
        assert np.all(np.diff(d.odom_t) >= 0)
        assert np.unique(np.rint(d.odom_t * 100)).shape[0] >= 300
    n = min(da.odom_t.shape[0], db.odom_t.shape[0])
    ka = {int(k): i for i, k in enumerate(np.rint(da.odom_t * 100))}
    common = [(ka[int(k)], j) for j, k in enumerate(np.rint(db.odom_t[:n] * 100))
              if int(k) in ka]
    ia, ib = np.array(common).T
    assert np.array_equal(da.pose[ia], db.pose[ib])
    assert sa['sim_time_s'] == sb['sim_time_s']


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_graph_until_up(tmp_path, *args: str) -> tuple[subprocess.Popen, str]:
    """Start a paper_linear ppc-graph; return it and its stderr up to 'graph up'.

    Real time at rate 1: the run lasts ~15 s of wall time on any machine, so a signal or a
    kill sent after 'graph up' always lands in a running loop (lockstep may end in ~1 s).
    """
    # SIGINT as at a terminal, also when the test run itself ignores it (a background job)
    proc = subprocess.Popen(_graph_cmd('--bag-dir', str(tmp_path), '--scenario', 'paper_linear',
                                       '--realtime', '--rate', '1', *args),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)  # noqa: PLW1509 - no threads here
    lines = []
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if 'graph up' in line:
            break
    return proc, ''.join(lines)


def test_sigint_stops_every_process_and_cleans_up(tmp_path):
    proc, text = _start_graph_until_up(tmp_path)
    assert 'graph up' in text, text
    log_dir = _log_dir(text)
    domain = _domain(text)
    assert _processes_mentioning(str(log_dir))  # the nodes are running
    time.sleep(1.0)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 20.0
    assert proc.returncode == 130, err
    assert not _processes_mentioning(str(log_dir))
    assert not _domain_shm_files(domain)


def test_a_dying_node_stops_the_run(tmp_path):
    proc, text = _start_graph_until_up(tmp_path, '--no-respawn')
    log_dir = _log_dir(text)
    planner = [p for p in _processes_mentioning(str(log_dir))
               if 'planner_node' in open(f'/proc/{p}/cmdline', 'rb').read().decode(errors='ignore')]
    assert planner
    os.kill(planner[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert 'planner' in err
    assert not _processes_mentioning(str(log_dir))
