"""``ppc-graph --live``: a Foxglove client sees the run, and the run's numbers do not change.

Two lockstep runs of paper_linear, one after the other, the second with ``--live``; a real WebSocket
client (``test/live_client.py``) connects to the live run, subscribes to every channel and
reads until the server closes at the end of the run.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip('foxglove')
from live_client import LiveClient  # noqa: E402

from ppc_ros.live.view import CHANNELS  # noqa: E402

pytestmark = [pytest.mark.graph, pytest.mark.slow]

# what a lockstep run fixes; planner_solve_ms and wall_time_s are wall-clock measurements
DETERMINED = ('reached_goal', 'collision', 'min_clearance_m', 'time_to_goal_s',
              'final_position_error_m', 'final_heading_error_rad', 'tracking_error_m',
              'torque_saturation_fraction', 'sim_time_s')
SECONDS = 6.0


def _graph(tmp_path, *extra):
    return subprocess.Popen(
        [sys.executable, '-m', 'ppc_ros.tools.graph', '--bag-dir', str(tmp_path),
         '--scenario', 'paper_linear', '--lockstep', '--json', '--set',
         f'time_limit_s={SECONDS}', *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_live_view_serves_the_run_and_changes_none_of_its_numbers(tmp_path):
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    # one after the other: two graphs at once on a 2-core machine once delayed DDS matching
    # enough for a planner to miss the first /obstacles (docs/system.md), which is not what
    # this test is about
    plain = _graph(tmp_path / 'plain')
    live = None
    try:
        out_plain, err_plain = plain.communicate(timeout=600)
        live = _graph(tmp_path / 'live', '--live', '--port', str(port))
        client = LiveClient(f'ws://127.0.0.1:{port}', timeout_s=300, server=live)
        client.subscribe(CHANNELS)
        got = client.receive(lambda o: False, timeout_s=600)  # until the server closes
        client.close()
        out_live, err_live = live.communicate(timeout=300)
    finally:
        for proc in (plain, live):
            if proc is not None and proc.poll() is None:
                proc.kill()
    assert live.returncode in (0, 1), err_live
    assert plain.returncode in (0, 1), err_plain
    s_live, s_plain = json.loads(out_live), json.loads(out_plain)
    for key in DETERMINED:
        assert s_live[key] == s_plain[key], key

    from ppc_ros.bags.series import load_bag_data

    d_live, d_plain = load_bag_data(s_live['bag']), load_bag_data(s_plain['bag'])
    n = min(d_live.pose.shape[0], d_plain.pose.shape[0])
    assert n > 500
    assert np.array_equal(d_live.pose[:n], d_plain.pose[:n])

    # the client saw the run: every channel but the mission's map and route had data
    missing = set(CHANNELS) - set(got) - {'/live/map', '/live/global_plan'}
    assert not missing, (missing, err_live)
    # the robot it drew is the plant's pose at each shown stamp (from the plant's
    # /diagnostics at the obstacle period; the loop's per-step topics are not subscribed)
    k_bag = {int(k): i for i, k in enumerate(np.rint(d_live.odom_t * 100))}
    shown = [(int(round(t / 1e7)), m.translation.x, m.translation.y)
             for t, m in got['/live/tf']]
    assert len(shown) >= 0.5 * SECONDS * 10  # ~10 Hz of sim time
    assert max(k for k, _, _ in shown) >= 0.9 * SECONDS * 100
    for k, x, y in shown:
        assert (x, y) == tuple(d_live.pose[k_bag[k], :2]), k
    assert got['/live/obstacles'][-1][1].entities
    assert len(got['/live/plan'][-1][1].entities[0].lines[0].points) == 20  # N = 19 stages
