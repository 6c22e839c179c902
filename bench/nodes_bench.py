"""CPU cost of the planner and controller nodes per plant step, and of the trajectory codecs.

1. ``/reference_trajectory`` codecs, same run, side by side: message objects + rclpy
   (de)serialisation vs the NumPy CDR codec of ``ppc_ros.conversions.trajectory``.
2. The controller node in lockstep (EventsExecutor, sim time): this script publishes /clock,
   /odom, /joint_states for each step k (and a plan every 10th step) and waits for the
   /wheel_torque stamped t_k; the node's CPU time (``/proc/<pid>/stat``) over the run is
   divided by the steps.
3. The planner node in lockstep: /clock and /odom every step (/clock a raw subscription,
   the planning trigger; /odom taken from a TapNode only at ticks, no executor event), a
   plan every 10th; CPU per step, and the same minus the solver's own time (diagnostics
   ``solve_time_ms``) = the node's overhead.

2 and 3 run twice, with ``use_sim_time`` true and false (lockstep nodes read no clock, so
without sim time their time sources do not subscribe to /clock). ``messages_in_per_step``
counts the messages that reach a Python callback.

Run: ``ROS_DOMAIN_ID=<id> .venv/bin/python bench/nodes_bench.py [--steps 1000]``;
writes ``bench/results/nodes_bench.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test' / 'node'))

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_LOG_DIR', '/tmp/ppc_ros_bench_log')

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from harness import NodeProcess, RosTestNode  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

from ppc_ros.conversions.diagnostics import parse_diagnostics  # noqa: E402
from ppc_ros.conversions.state import joint_state_msg, odometry_msg  # noqa: E402
from ppc_ros.conversions.time import stamp_to_ns  # noqa: E402
from ppc_ros.conversions.trajectory import (  # noqa: E402
    goal_msg,
    plan_to_trajectory_cdr,
    plan_to_trajectory_msg,
    trajectory_cdr_to_arrays,
    trajectory_msg_to_arrays,
)
from ppc_ros.model import VehicleParams  # noqa: E402
from ppc_ros.planning import PlannerSettings, braking_plan  # noqa: E402

TS = 10_000_000
_TICK = os.sysconf('SC_CLK_TCK')


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process (s)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def bench_codecs(n_calls: int) -> dict:
    out = {}
    for horizon in (19, 50):
        plan = braking_plan(1.0, [0.0, 0.0, 0.3], [0.4, 0.2], PlannerSettings(horizon=horizon))
        data = plan_to_trajectory_cdr(10**9, plan)
        msg_enc = per_call(lambda p=plan: serialize_message(plan_to_trajectory_msg(10**9, p)),
                           n_calls)
        cdr_enc = per_call(lambda p=plan: plan_to_trajectory_cdr(10**9, p), n_calls)
        msg_dec = per_call(lambda d=data: trajectory_msg_to_arrays(
            deserialize_message(d, MultiDOFJointTrajectory)), n_calls)
        cdr_dec = per_call(lambda d=data: trajectory_cdr_to_arrays(d), n_calls)
        out[f'N{horizon}'] = {
            'message_encode_ms': 1e3 * msg_enc, 'cdr_encode_ms': 1e3 * cdr_enc,
            'message_decode_ms': 1e3 * msg_dec, 'cdr_decode_ms': 1e3 * cdr_dec,
            'encode_speedup': msg_enc / cdr_enc, 'decode_speedup': msg_dec / cdr_dec,
        }
    return out


def bench_controller(env: dict, steps: int, sim_time: bool) -> dict:
    proc = NodeProcess('ppc_ros.nodes.controller_node', {'mode': 'lockstep'}, env, sim_time)
    tn = RosTestNode('bench_controller')
    for topic, typ in (('/clock', Clock), ('/odom', Odometry), ('/joint_states', JointState),
                       ('/reference_trajectory', MultiDOFJointTrajectory)):
        tn.publisher(topic, typ)
    torques = tn.collect('/wheel_torque', WrenchStamped)
    params = VehicleParams()
    settings = PlannerSettings()
    try:
        tn.wait_for_node(proc, ['/odom', '/joint_states', '/reference_trajectory'],
                         ['/wheel_torque'])
        tn.spin_for(0.5)
        c0 = w0 = None
        for k in range(steps):
            if k == 50:  # after start-up transients
                c0, w0 = cpu_s(proc.proc.pid), time.perf_counter()
            t = k * TS
            pose = np.array([0.003 * k, 0.0, 0.0])
            tn.clock(t)
            if k % 10 == 0:
                plan = braking_plan(t * 1e-9, pose, [0.3, 0.0], settings)
                tn.publish('/reference_trajectory', plan_to_trajectory_cdr(t, plan))
            tn.publish('/odom', odometry_msg(t, pose, np.array([0.3, 0.0, 0.0])))
            tn.publish('/joint_states', joint_state_msg(t, np.array([0.3, 0.0]), np.zeros(2),
                                                        params))
            n = len(torques)
            tn.wait_until(lambda n=n: len(torques) > n, 5.0, f'torque {k}')
        c1, w1 = cpu_s(proc.proc.pid), time.perf_counter()
        assert [stamp_to_ns(m.header.stamp) for m in torques[-5:]] == \
            [(steps - 5 + i) * TS for i in range(5)]
        n = steps - 50
        return {'steps': n, 'cpu_ms_per_step': 1e3 * (c1 - c0) / n,
                'wall_ms_per_step_round_trip': 1e3 * (w1 - w0) / n,
                # in: odom, joint_states, a plan every 10th step, /clock with sim time;
                # out: wheel_torque, cmd_vel, disturbance_estimate, diagnostics at 10 Hz
                'messages_in_per_step': 2.1 + (1.0 if sim_time else 0.0),
                'messages_out_per_step': 3.1}
    finally:
        tn.close()
        proc.stop(signal.SIGINT)


def bench_planner(env: dict, steps: int, sim_time: bool) -> dict:
    proc = NodeProcess('ppc_ros.nodes.planner_node',
                       {'mode': 'lockstep', 'obstacle_period': 0.0}, env, sim_time)
    tn = RosTestNode('bench_planner')
    for topic, typ in (('/clock', Clock), ('/odom', Odometry), ('/goal_pose', PoseStamped)):
        tn.publisher(topic, typ)
    traj = tn.collect('/reference_trajectory', MultiDOFJointTrajectory, raw=True)
    diags = tn.collect('/diagnostics', DiagnosticArray)
    try:
        tn.wait_for_node(proc, ['/odom', '/goal_pose'], ['/reference_trajectory'])
        tn.publish('/goal_pose', goal_msg(0, (3.0, 4.0, 0.0)))
        tn.spin_for(0.5)
        c0 = w0 = None
        d0 = 0
        for k in range(steps):
            if k == 50:
                c0, w0, d0 = cpu_s(proc.proc.pid), time.perf_counter(), len(diags)
            t = k * TS
            tn.clock(t)
            tn.publish('/odom', odometry_msg(t, np.array([0.0, 0.0, 0.0]), np.zeros(3)))
            if k % 10 == 0:
                n = len(traj)
                tn.wait_until(lambda n=n: len(traj) > n, 5.0, f'plan {k}')
            else:
                tn.spin_for(0.0005)
        tn.spin_for(0.3)
        c1, w1 = cpu_s(proc.proc.pid), time.perf_counter()
        solve = [float(d['values']['solve_time_ms']) for m in diags[d0:]
                 for d in parse_diagnostics(m) if 'solve_time_ms' in d['values']]
        n = steps - 50
        cpu_ms = 1e3 * (c1 - c0)
        return {'steps': n, 'plans': len(solve), 'cpu_ms_per_step': cpu_ms / n,
                'messages_in_per_step': 1.0 + (1.0 if sim_time else 0.0),  # /clock (+ time source)
                'solve_ms_median': float(np.median(solve)) if solve else None,
                'overhead_cpu_ms_per_step': (cpu_ms - sum(solve)) / n,
                'wall_s': w1 - w0}
    finally:
        tn.close()
        proc.stop(signal.SIGINT)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=1000)
    ap.add_argument('--calls', type=int, default=2000)
    args = ap.parse_args()
    env = dict(os.environ)
    result = {
        'machine': {'python': platform.python_version(), 'cpus': os.cpu_count()},
        'codecs': bench_codecs(args.calls),
        'controller_node': bench_controller(env, args.steps, sim_time=True),
        'controller_node_no_sim_time': bench_controller(env, args.steps, sim_time=False),
        'planner_node': bench_planner(env, args.steps, sim_time=True),
        'planner_node_no_sim_time': bench_planner(env, args.steps, sim_time=False),
    }
    print(json.dumps(result, indent=2))
    out = ROOT / 'bench' / 'results' / 'nodes_bench.json'
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
