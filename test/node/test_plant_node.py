"""The ``plant`` node as a subprocess: topics, types, sim-time rates, lockstep, faults, exits."""

import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from harness import RosTestNode
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ppc_ros.conversions.diagnostics import parse_diagnostics
from ppc_ros.conversions.state import (
    joint_state_to_arrays,
    odometry_to_arrays,
    plant_state_to_arrays,
)
from ppc_ros.conversions.time import stamp_to_ns
from ppc_ros.conversions.wrench import body_wrench_from_msg, wheel_torque_msg
from ppc_ros.geometry import quaternion_to_yaw, yaw_to_quaternion
from ppc_ros.model import VehicleParams, wheel_torques_through_wire
from ppc_ros.plant.plant import Plant

pytestmark = pytest.mark.ros

TS_NS = 10_000_000
P = VehicleParams()
STARTUP = 120.0  # s (a cold numba cache compiles the kernel)


class PlantProcess:
    def __init__(self, env, *params):
        args = [sys.executable, '-m', 'sim_node.plant_node', '--ros-args']
        for p in params:
            args += ['-p', p]
        self.proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.output = ''

    def stop(self, sig):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.output, _ = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.output, _ = self.proc.communicate()
            pytest.fail(f'plant did not exit on {sig!r}:\n{self.output}')
        return self.proc.returncode


@pytest.fixture
def probe():
    node = RosTestNode('plant_probe')
    node.publisher('/wheel_torque', WrenchStamped)
    for topic, kind in (('/clock', Clock), ('/odom', Odometry), ('/joint_states', JointState),
                        ('/plant_state', JointState), ('/disturbance', WrenchStamped),
                        ('/diagnostics', DiagnosticArray)):
        node.collect(topic, kind)
    yield node
    node.close()


@pytest.fixture
def processes():
    started = []
    yield started
    for plant in started:  # a failed test must not leave a plant publishing
        if plant.proc.poll() is None:
            plant.proc.kill()
            plant.proc.communicate(timeout=20)


def _start(env, probe, processes, *params):
    plant = PlantProcess(env, *params)
    processes.append(plant)

    def ready():
        if plant.proc.poll() is not None:
            raise AssertionError(f'plant exited early:\n{plant.proc.communicate()[0]}')
        return (probe.node.count_subscribers('/wheel_torque') > 0
                and probe.node.count_publishers('/odom') > 0)
    probe.wait_until(ready, STARTUP, 'the plant node')
    return plant


def _command(probe, t_ns, tau):
    probe.publish('/wheel_torque', wheel_torque_msg(t_ns, tau, P))


def _stamps(msgs):
    return [stamp_to_ns(m.header.stamp) for m in msgs]


def test_help_prints_parameters_without_starting_dds():
    proc = subprocess.run([sys.executable, '-m', 'sim_node.plant_node', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for name in ('mode', 'rate', 'command_timeout', 'lockstep_timeout',
                 'disturbance.profile', 'disturbance.pwl.times', 'vehicle.m'):
        assert f'  {name} (' in proc.stdout


@pytest.mark.parametrize('params, name', [
    (['rate:=-1.0'], 'rate'),
    (['mode:=fast'], 'mode'),
    (['disturbance.profile:=pwl', 'disturbance.pwl.times:=[0.0,1.0,1.0,2.0,3.0]'],
     'disturbance.pwl.times'),
    (['mode:=lockstep', 'odom_divider:=2'], 'odom_divider'),
])
def test_bad_parameters_exit_2_naming_the_parameter(ros_env, params, name):
    args = [sys.executable, '-m', 'sim_node.plant_node', '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.run(args, env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert name in proc.stderr


def test_realtime_topics_rates_commands_faults_and_sigint(ros_env, probe, processes):
    # command_timeout 1 s (sim) = 0.5 s wall at rate 2: a loaded host can stall this process
    # for longer than the default 0.1 s between two valid commands
    plant = _start(ros_env, probe, processes, 'rate:=2.0', 'diagnostics_period:=0.5',
                   'command_timeout:=1.0', 'deadman:=coast', 'disturbance.scaling:=constant')
    rx = probe.received
    wall0 = time.monotonic()
    n0 = len(rx['/odom'])
    probe.wait_until(lambda: len(rx['/odom']) >= n0 + 100, 60, '100 /odom messages')
    # about the right rate: every step published, stamps k*Ts without gaps, and the sim
    # clock runs near rate x wall time (loose: the machine is shared)
    stamps = _stamps(rx['/odom'])
    gaps = [(a, b) for a, b in zip(stamps, stamps[1:], strict=False) if b - a != TS_NS]
    assert not gaps
    assert all(s % TS_NS == 0 for s in stamps)
    ratio = (stamps[-1] - stamps[n0]) * 1e-9 / (time.monotonic() - wall0)
    assert 0.3 < ratio < 2.5
    clocks = [stamp_to_ns(m.clock) for m in rx['/clock']]
    assert clocks[-1] >= stamps[-1] - 5 * TS_NS and clocks == sorted(clocks)
    odom = rx['/odom'][-1]
    assert odom.header.frame_id == 'odom' and odom.child_frame_id == 'base_link'
    _, _, twist = odometry_to_arrays(odom)
    assert twist[1] == pytest.approx(0.03)  # paper skid μ (constant scaling) in the twist
    _, _, effort = joint_state_to_arrays(rx['/joint_states'][-1], P)
    assert effort.tolist() == [0.0, 0.0]  # deadman: no command yet
    assert rx['/disturbance'][-1].header.frame_id == 'base_link'
    body_wrench_from_msg(rx['/disturbance'][-1])

    # a valid command stamped at the plant's time is applied ...
    def now():
        return stamp_to_ns(rx['/odom'][-1].header.stamp)

    def effort_is(tau):
        if not rx['/joint_states']:
            return False
        e = joint_state_to_arrays(rx['/joint_states'][-1], P)[2]
        return np.allclose(e, tau, atol=1e-12)
    end = time.monotonic() + 30
    while not effort_is([6.0, 4.0]):
        assert time.monotonic() < end, 'command never applied'
        _command(probe, now(), [6.0, 4.0])
        probe.spin_for(0.02)
    # ... and malformed ones are rejected while the last valid command stays applied
    bad = [WrenchStamped(), wheel_torque_msg(0, [math.nan, 1.0], P),
           wheel_torque_msg(0, [1.0, 1.0], P, frame_id='odom')]
    for _ in range(25):
        _command(probe, now(), [6.0, 4.0])
        for msg in bad:
            probe.publish('/wheel_torque', msg)
        probe.spin_for(0.02)
        assert effort_is([6.0, 4.0])
    assert plant.proc.poll() is None
    # deadman (coast): silence for > command_timeout (1 s sim) gives zero torque
    probe.wait_until(lambda: effort_is([0.0, 0.0]), 10, 'deadman zero torque')
    diags = [d for m in rx['/diagnostics'] for d in parse_diagnostics(m)]
    assert diags and diags[-1]['name'] == 'plant'
    assert int(diags[-1]['values']['commands_rejected']) >= 3
    assert set(diags[-1]['values']) >= {'tau_d_r', 'tau_d_l', 'eta1', 'eta2', 'mu'}
    # the diagnostics carry the true state of their stamp, equal to that step's /odom
    odom_at = {stamp_to_ns(m.header.stamp): m for m in rx['/odom']}
    matched = [d for d in diags if d['t_ns'] in odom_at]
    assert matched
    for d in matched:
        _, pose, twist = odometry_to_arrays(odom_at[d['t_ns']])
        got = [float(d['values'][k]) for k in ('x', 'y', 'theta', 'vx', 'vy', 'wz')]
        assert got[:2] == pose[:2].tolist() and got[3:] == twist.tolist()
        assert math.remainder(got[2] - pose[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert plant.stop(signal.SIGINT) == 0, plant.output
    assert 'rejected' in plant.output


def test_lockstep_waits_for_commands_and_matches_the_in_process_plant(ros_env, probe,
                                                                      processes):
    plant = _start(ros_env, probe, processes, 'mode:=lockstep', 'lockstep_timeout:=60.0',
                   'startup_republish_period:=0.2', 'initial_x:=1.0', 'initial_theta:=0.5')
    rx = probe.received
    probe.wait_until(lambda: len(rx['/odom']) > 0, 30, 'the t_0 state')
    probe.spin_for(1.5)
    assert set(_stamps(rx['/odom'])) == {0}  # re-published, never advanced
    assert {stamp_to_ns(m.clock) for m in rx['/clock']} == {0}

    ref = Plant(VehicleParams())
    ref.reset(pose=(1.0, 0.0, 0.5))
    rng = np.random.default_rng(7)
    for k in range(60):
        t_ns = k * TS_NS
        tau = rng.uniform(-12, 12, size=2)
        if k == 20:  # a stale and a future command do not move it
            _command(probe, t_ns - TS_NS, [9.0, 9.0])
            _command(probe, t_ns + TS_NS, [9.0, 9.0])
            probe.spin_for(0.3)
            assert max(_stamps(rx['/odom'])) == t_ns
        _command(probe, t_ns, tau)
        probe.wait_until(lambda t=t_ns: max(_stamps(rx['/odom']), default=-1) == t + TS_NS, 30,
                         f'the state stamped {t_ns + TS_NS}')
        expected = ref.step(np.array(wheel_torques_through_wire(P, *tau)), 0.01)
    last = rx['/odom'][-1]
    t, pose, twist = odometry_to_arrays(last)
    assert t == 60 * TS_NS
    # bit-identical to the in-process plant fed the same (wire-rounded) commands
    assert pose[:2].tolist() == expected.pose[:2].tolist()
    assert pose[2] == quaternion_to_yaw(*yaw_to_quaternion(expected.pose[2]))
    assert twist.tolist() == expected.body_twist.tolist()
    assert len(set(_stamps(rx['/odom'])[-60:])) == 60
    # /plant_state: the same state in one message (the heading as is), every step
    def stamped(topic, t):
        return [m for m in rx[topic] if stamp_to_ns(m.header.stamp) == t]

    probe.wait_until(lambda: stamped('/plant_state', 60 * TS_NS)
                     and stamped('/joint_states', 60 * TS_NS), 10, 'the last state')
    state = stamped('/plant_state', 60 * TS_NS)[-1]
    _, pose_s, omega_s = plant_state_to_arrays(state, P)
    assert pose_s.tolist() == expected.pose.tolist()
    js = stamped('/joint_states', 60 * TS_NS)[-1]
    assert omega_s.tolist() == joint_state_to_arrays(js, P)[1].tolist()
    assert list(state.velocity)[:3] == twist.tolist()
    assert set(range(1, 61)) <= {t // TS_NS for t in _stamps(rx['/plant_state'])}
    assert plant.stop(signal.SIGTERM) == 0, plant.output


def test_lockstep_timeout_steps_with_deadman_policy(ros_env, probe, processes):
    plant = _start(ros_env, probe, processes, 'mode:=lockstep', 'lockstep_timeout:=0.05',
                   'deadman:=coast')
    rx = probe.received
    probe.wait_until(lambda: len(rx['/odom']) > 0, 30, 'the t_0 state')
    _command(probe, 0, [5.0, 5.0])
    # 0.1 s sim of held command, then zero torque: needs > 10 timeouts
    probe.wait_until(lambda: max(_stamps(rx['/joint_states']), default=-1) >= 15 * TS_NS, 30,
                     'steps after lockstep timeouts')
    efforts = {stamp_to_ns(m.header.stamp): joint_state_to_arrays(m, P)[2].tolist()
               for m in rx['/joint_states']}
    assert efforts[TS_NS] == [5.0, 5.0] and efforts[10 * TS_NS] == [5.0, 5.0]
    assert efforts[12 * TS_NS] == [0.0, 0.0] and efforts[15 * TS_NS] == [0.0, 0.0]
    # run-time parameter changes: range, read-only and cross-parameter rules reject
    client = AsyncParameterClient(probe.node, 'plant')
    assert client.wait_for_services(timeout_sec=20)
    for param, ok, reason in ((Parameter('odom_divider', value=2), False, 'odom_divider'),
                              (Parameter('mode', value='realtime'), False, 'read-only'),
                              (Parameter('command_timeout', value=-1.0), False, 'range'),
                              (Parameter('command_timeout', value=0.5), True, '')):
        future = client.set_parameters([param])
        probe.wait_until(future.done, 20, f'set {param.name}')
        result = future.result().results[0]
        assert result.successful == ok and reason in result.reason, result
    assert plant.stop(signal.SIGINT) == 0, plant.output
    assert 'lockstep: no /wheel_torque' in plant.output


def _diag_values(rx):
    diags = [d for m in rx['/diagnostics'] for d in parse_diagnostics(m) if d['name'] == 'plant']
    return diags[-1]['values'] if diags else {}


def test_realtime_stale_commands_do_not_reset_the_deadman_and_big_ones_are_clipped(
        ros_env, probe, processes):
    # command_timeout 1 s sim = 0.5 s wall at rate 2 (a loaded host stalls processes)
    plant = _start(ros_env, probe, processes, 'rate:=2.0', 'diagnostics_period:=0.1',
                   'command_timeout:=1.0', 'disturbance.profile:=none')
    rx = probe.received
    probe.wait_until(lambda: len(rx['/odom']) > 150, 60, '1.5 s of sim time')

    def now():
        return stamp_to_ns(rx['/odom'][-1].header.stamp)

    def effort():
        return joint_state_to_arrays(rx['/joint_states'][-1], P)[2]

    # a replayed stream: stamps older than command_timeout are dropped, the deadman holds
    for _ in range(30):
        _command(probe, now() - 120 * TS_NS, [6.0, 6.0])
        probe.spin_for(0.02)
        assert np.allclose(effort(), 0.0)  # at rest, braking: no torque
    probe.wait_until(lambda: int(_diag_values(rx).get('commands_stale', 0)) >= 30, 20,
                     'the stale commands counted')
    assert _diag_values(rx)['deadman'] in (True, 'True', 'true')
    # a command beyond tau_max is clipped to it (and logged)
    end = time.monotonic() + 30
    while not np.allclose(effort(), [P.tau_max, P.tau_max], atol=1e-9):
        assert time.monotonic() < end, 'clipped command never applied'
        _command(probe, now(), [1e9, 1e9])
        probe.spin_for(0.02)
    probe.wait_until(lambda: int(_diag_values(rx).get('commands_clipped', 0)) >= 1, 20,
                     'the clipped command counted')
    assert plant.stop(signal.SIGINT) == 0, plant.output
    assert 'beyond tau_max' in plant.output and 'stale' in plant.output


def test_lockstep_deadman_brakes_the_plant_to_rest(ros_env, probe, processes):
    # the stated bound (docs/system.md): from 0.45 m/s, 0.5 rad/s the brake policy stops the
    # wheels (|v| < 1 mm/s, |omega| < 1 mrad/s) within 1 s of sim time after it fires
    plant = _start(ros_env, probe, processes, 'mode:=lockstep', 'lockstep_timeout:=0.02',
                   'command_timeout:=0.05', 'initial_v:=0.45', 'initial_omega:=0.5',
                   'disturbance.profile:=none')
    rx = probe.received
    probe.wait_until(lambda: len(rx['/odom']) > 0, 30, 'the t_0 state')
    end = time.monotonic() + 30
    while max(_stamps(rx['/joint_states']), default=-1) < TS_NS:  # starts the run
        assert time.monotonic() < end, 'the first step'
        _command(probe, 0, [0.0, 0.0])
        probe.spin_for(0.05)
    # then only stale commands: lockstep timeouts, the deadman
    fired = 6 * TS_NS  # the command stamped 0 is fresh through 0.05 s
    end = time.monotonic() + 120
    while max(_stamps(rx['/joint_states']), default=-1) < fired + 110 * TS_NS:
        assert time.monotonic() < end, '1.1 s of braked steps'
        _command(probe, 0, [9.0, 9.0])  # stale (stamp < plant time): must not apply
        probe.spin_for(0.02)
    rates = {stamp_to_ns(m.header.stamp): joint_state_to_arrays(m, P)
             for m in rx['/joint_states']}
    v, w = rates[fired + 100 * TS_NS][1]
    assert abs(v) < 1e-3 and abs(w) < 1e-3, (v, w)
    efforts = [np.abs(rates[t][2]).max() for t in sorted(rates) if t > fired]
    assert max(efforts) <= P.tau_max + 1e-9 and max(efforts) > 1.0  # it did brake
    assert not any(np.allclose(rates[t][2], [9.0, 9.0]) for t in rates)
    assert plant.stop(signal.SIGINT) == 0, plant.output
    assert 'deadman' in plant.output and 'brake' in plant.output


def test_realtime_wait_for_command_holds_t0_until_the_first_command(ros_env, probe,
                                                                   processes):
    """No uncommanded step: the t_0 state is re-published until a command stamped t_0 came."""
    plant = _start(ros_env, probe, processes, 'wait_for_command:=true',
                   'startup_republish_period:=0.05')
    rx = probe.received
    probe.wait_until(lambda: len(rx['/odom']) >= 5, 60, 'five re-published t_0 states')
    assert set(_stamps(rx['/odom'])) == {0}
    end = time.monotonic() + 30
    while not any(s > 0 for s in _stamps(rx['/odom'])):
        assert time.monotonic() < end, 'the plant never started'
        _command(probe, 0, [1.0, 1.0])
        probe.spin_for(0.05)
    stamps = sorted(set(_stamps(rx['/odom'])))
    assert stamps[:3] == [0, TS_NS, 2 * TS_NS], 'stepping from t_0 once commanded'
    assert plant.stop(signal.SIGINT) == 0
