"""Wall time of one 0.01 s plant step with the paper's disturbances on (target ≤ 30 µs).

Times ``Plant.step`` (compiled RK4 kernel, 4 sub-steps, building the PlantState included)
call by call and reports the median, p90 and the batch mean, next to a plain NumPy RK4 of
the same ODE (the obvious implementation, with the plant's default motion scaling of slip
and skid, docs/model.md M5) as a ratio in the same run, and the largest pose difference
between the two over the reference's steps (they integrate the same equations). Writes
``bench/results/plant.json``.

With ``--node`` it also starts the ``plant`` node in lockstep mode (localhost DDS, the
``ROS_DOMAIN_ID`` of the environment) with a trivial responder that answers every ``/odom``
with a ``/wheel_torque`` of the same stamp, and reports lockstep steps per wall second
(``bench/results/plant_node.json``).

    .venv/bin/python bench/plant_bench.py [--steps 20000] [--json PATH] [--node]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from ppc_ros.geometry import wrap_angle
from ppc_ros.model import VehicleParams
from ppc_ros.plant.disturbance import PaperDisturbance
from ppc_ros.plant.plant import Plant

TS = 0.01
TARGET_US = 30.0


def _speed_scale(n1: float, dist) -> tuple[float, float]:
    """g(ν1) = sign(ν1)·S(|ν1|/v_ref) and dg/dν1 (S the smootherstep), or (1, 0) if constant."""
    if dist.scaling != 'motion':
        return 1.0, 0.0
    x = abs(n1) / dist.reference_speed
    if x >= 1.0:
        return math.copysign(1.0, n1), 0.0
    big_s = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
    return math.copysign(big_s, n1), 30.0 * x * x * (1.0 - x) ** 2 / dist.reference_speed


def numpy_rk4_step(s, tau, t, p, dist, n_sub=4):
    """The same ODE, written the obvious way with NumPy arrays (for the ratio).

    μ = g(ν1)·μp(t) and μ̇ = g'(ν1)·ν̇1·μp + g·μ̇p (M5); ν̇1 does not involve μ̇, so it is
    solved first.
    """
    m = np.diag([p.effective_mass, p.effective_inertia])
    b = np.array([[1.0, 1.0], [p.b, -p.b]]) / p.r
    tau = np.clip(tau, -p.tau_max, p.tau_max)

    def f(t, s):
        _, _, mup, tdr, tdl = dist.eval(t)
        mup_dot = dist.rates(t)[2]
        th, nu = s[2], s[3:]
        g, dg = _speed_scale(nu[0], dist)
        mu = g * mup
        h1 = p.first_moment * nu[1] * np.array([[0.0, -1.0], [1.0, 0.0]])
        rhs = b @ (tau - np.array([tdr, tdl])) - h1 @ nu
        n1_dot = (rhs[0] + p.translating_mass * mu * nu[1]) / m[0, 0]
        mu_dot = dg * n1_dot * mup + g * mup_dot
        n2_dot = (rhs[1] - p.first_moment * mu_dot) / m[1, 1]
        xdot = np.array([math.cos(th) * nu[0] - math.sin(th) * mu,
                         math.sin(th) * nu[0] + math.cos(th) * mu, nu[1]])
        return np.concatenate([xdot, [n1_dot, n2_dot]])

    h = TS / n_sub
    for i in range(n_sub):
        ti = t + i * h
        k1 = f(ti, s)
        k2 = f(ti + h / 2, s + h / 2 * k1)
        k3 = f(ti + h / 2, s + h / 2 * k2)
        k4 = f(ti + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def reference_difference(torques, p, dist) -> float:
    """Largest |pose difference| (m or rad) between ``Plant`` and :func:`numpy_rk4_step`."""
    plant = Plant(p, dist)
    st = plant.reset()  # at rest: Ω = 0, so ν = −η(0)
    s = np.array([*st.pose, st.body_twist[0], st.body_twist[2]], dtype=np.float64)
    worst = 0.0
    for k, tau in enumerate(torques):
        s = numpy_rk4_step(s, tau, k * TS, p, dist)
        d = np.asarray(plant.step(tau, TS).pose) - s[:3]
        d[2] = wrap_angle(d[2])
        worst = max(worst, float(np.max(np.abs(d))))
    return worst


def lockstep_node_rate(n_steps: int = 3000, timeout_s: float = 60.0) -> dict:
    """Steps/s of the lockstep plant node answered by an EventsExecutor responder."""
    import os
    import signal
    import subprocess
    import sys

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ppc_ros.conversions.time import stamp_to_ns
    from ppc_ros.conversions.wrench import wheel_torque_msg

    proc = subprocess.Popen([sys.executable, '-m', 'sim_node.plant_node', '--ros-args',
                             '-p', 'mode:=lockstep'], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('plant_bench_responder')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(WrenchStamped, '/wheel_torque', qos)
    p, last, stamps = VehicleParams(), [-1], []

    def on_odom(msg):
        t = stamp_to_ns(msg.header.stamp)
        if t > last[0]:
            last[0] = t
            stamps.append(time.monotonic())
            pub.publish(wheel_torque_msg(t, (1.0, 1.2), p))

    node.create_subscription(Odometry, '/odom', on_odom, qos)
    ex = EventsExecutor()
    ex.add_node(node)
    end = time.monotonic() + timeout_s
    try:
        while time.monotonic() < end and len(stamps) < n_steps:
            ex.spin_once(timeout_sec=0.05)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
        node.destroy_node()
        rclpy.try_shutdown()
    k = min(len(stamps) - 1, n_steps - 1000)
    if k < 100:
        raise RuntimeError(f'lockstep plant made only {len(stamps)} steps in {timeout_s} s')
    rate = k / (stamps[-1] - stamps[-1 - k])
    return {'benchmark': 'plant_node_lockstep', 'steps_measured': k,
            'steps_per_s': round(rate, 1), 'realtime_factor': round(rate * TS, 2)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=20000)
    ap.add_argument('--json', type=Path,
                    default=Path(__file__).resolve().parent / 'results' / 'plant.json')
    ap.add_argument('--node', action='store_true',
                    help='also measure the lockstep plant node over DDS')
    args = ap.parse_args()

    rng = np.random.default_rng(0)
    torques = rng.uniform(-12.0, 12.0, size=(args.steps, 2))
    plant = Plant(disturbance=PaperDisturbance())
    for tau in torques[:200]:  # compile and warm up
        plant.step(tau, TS)
    plant.reset()
    per_call = np.empty(args.steps)
    clock = time.perf_counter_ns
    for i, tau in enumerate(torques):
        t0 = clock()
        plant.step(tau, TS)
        per_call[i] = clock() - t0
    plant.reset()
    t0 = time.perf_counter()
    for tau in torques:
        plant.step(tau, TS)
    batch_us = (time.perf_counter() - t0) / args.steps * 1e6

    p, dist = VehicleParams(), PaperDisturbance()
    n_ref = min(2000, args.steps)
    s = np.zeros(5)
    t0 = time.perf_counter()
    for k in range(n_ref):
        s = numpy_rk4_step(s, torques[k], k * TS, p, dist)
    numpy_us = (time.perf_counter() - t0) / n_ref * 1e6
    ref_diff = reference_difference(torques[:n_ref], p, dist)

    median_us = float(np.median(per_call)) / 1e3
    result = {
        'benchmark': 'plant_step',
        'step_s': TS,
        'substeps': 4,
        'disturbance': 'paper',
        'steps': args.steps,
        'median_us': round(median_us, 3),
        'p90_us': round(float(np.percentile(per_call, 90)) / 1e3, 3),
        'batch_mean_us': round(batch_us, 3),
        'numpy_reference_us': round(numpy_us, 1),
        'numpy_reference_scaling': dist.scaling,
        'numpy_reference_max_pose_diff': ref_diff,
        'speedup_vs_numpy': round(numpy_us / median_us, 1),
        'realtime_factor': round(TS * 1e6 / median_us, 0),
        'target_us': TARGET_US,
        'meets_target': median_us <= TARGET_US,
        'python': platform.python_version(),
        'machine': platform.machine(),
    }
    print(f'plant step (0.01 s, paper disturbances, RK4 x4): median {median_us:.2f} us, '
          f'p90 {result["p90_us"]:.2f} us, batch mean {batch_us:.2f} us '
          f'(target <= {TARGET_US:.0f} us: {"met" if result["meets_target"] else "MISSED"})')
    print(f'NumPy RK4 of the same ODE: {numpy_us:.1f} us/step '
          f'-> kernel is {result["speedup_vs_numpy"]}x faster; '
          f'{result["realtime_factor"]:.0f}x faster than real time; largest pose difference '
          f'to the kernel over {n_ref} steps {ref_diff:.1e}')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + '\n')
    print(f'wrote {args.json}')
    if args.node:
        node = lockstep_node_rate()
        path = args.json.with_name('plant_node.json')
        path.write_text(json.dumps(node, indent=2) + '\n')
        print(f'lockstep plant node + trivial responder: {node["steps_per_s"]} steps/s '
              f'({node["realtime_factor"]}x real time); wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
