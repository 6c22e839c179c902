"""The shared plant + controller step (``ppc_ros.control.plant_loop.PlantLoop``).

Held against the obvious loop written out here (observe, controller, plant step), value for
value, and ``run_tracking`` (the tuner's loop) against that transcription.
"""

from __future__ import annotations

import numpy as np
import pytest

from ppc_ros.control import ControlOutput, TrackingController
from ppc_ros.control.closed_loop import run_tracking
from ppc_ros.control.kernels import OUT_SIZE
from ppc_ros.control.plant_loop import COMMAND_ROWS, STATE_ROWS, PlantLoop
from ppc_ros.control.trajectories import reference_profile
from ppc_ros.plant.disturbance import PaperDisturbance
from ppc_ros.plant.plant import Plant
from ppc_ros.plant.velocity_plant import VelocityPlant

TS = 0.01


def _command(tau, cmd=(0.3, 0.1), est=(1.0, -2.0), saturated=False):
    values = np.zeros(OUT_SIZE)
    values[0:2], values[2:4], values[4:6], values[8] = tau, cmd, est, float(saturated)
    return ControlOutput(values)


def test_observe_logs_the_state_and_actuate_steps_the_plant_with_the_command():
    a, b = Plant(disturbance=PaperDisturbance()), Plant(disturbance=PaperDisturbance())
    a.reset(pose=(1.0, 2.0, 0.5), velocity=(0.2, 0.1))
    b.reset(pose=(1.0, 2.0, 0.5), velocity=(0.2, 0.1))
    loop = PlantLoop(a, TS, 4)
    taus = [(0.5, 0.4), (-0.3, 0.9), (2.0, -1.0)]
    for k, tau in enumerate(taus):
        s = loop.observe()
        assert s is a.state
        ref = (np.array([k, 2.0 * k, 0.1]), np.array([0.5, -0.5])) if k != 1 else (None, None)
        out = _command(tau, saturated=k == 2)
        new = loop.actuate(out, *ref)
        want = b.step(tau, TS)
        assert loop.k == k + 1 and new is loop.state
        assert np.array_equal(new.pose, want.pose)
        assert np.array_equal(new.wheel_velocity, want.wheel_velocity)
    loop.observe()
    log = loop.log
    assert set(log) == {*STATE_ROWS, *COMMAND_ROWS, 'saturated'}
    assert np.array_equal(log['pose'][3], b.state.pose)
    assert np.array_equal(log['applied_torque'][3], b.state.applied_torque)
    assert np.array_equal(log['lumped_disturbance'][3], b.state.lumped_disturbance)
    assert np.array_equal(log['torque_cmd'][:3], np.array(taus))
    assert np.array_equal(log['disturbance_estimate'][:3], np.tile([1.0, -2.0], (3, 1)))
    assert log['saturated'].tolist() == [False, False, True, False]
    # the reference rows: NaN where the step tracked none (k = 1) and after the last command
    assert np.isnan(log['ref_pose'][[1, 3]]).all() and np.isnan(log['ref_velocity'][1]).all()
    assert np.array_equal(log['ref_pose'][2], [2.0, 4.0, 0.1])


def test_torque_wire_maps_what_the_plant_receives():
    a, b = Plant(), Plant()
    loop = PlantLoop(a, TS, 2, torque_wire=lambda r, left: (2.0 * r, left - 1.0))
    loop.observe()
    loop.actuate(_command((0.25, 0.75)))
    assert np.array_equal(loop.state.pose, b.step((0.5, -0.25), TS).pose)
    assert np.array_equal(loop.log['torque_cmd'][0], [0.25, 0.75])  # logged as commanded


def test_velocity_command_drives_a_velocity_base_with_the_twist_command():
    a, b = VelocityPlant(), VelocityPlant()
    loop = PlantLoop(a, TS, 2, velocity_command=True)
    loop.observe()
    loop.actuate(_command((9.0, 9.0), cmd=(0.4, -0.2)))
    assert np.array_equal(loop.state.pose, b.step((0.4, -0.2), TS).pose)
    assert not np.array_equal(loop.state.pose, VelocityPlant().step((9.0, 9.0), TS).pose)


@pytest.mark.parametrize('profile', ['circle', 'reversing'])
def test_run_tracking_is_the_transcribed_loop(profile):
    ref = reference_profile(profile)
    duration = 3.0
    run = run_tracking(ref, duration=duration)
    controller, plant = TrackingController(), Plant()
    n = int(round(duration / TS))
    times = float(ref.times[0]) + TS * np.arange(n)
    rp, rv, ra = ref.sample_many(times)
    state = plant.reset(pose=rp[0], velocity=rv[0], t=float(ref.times[0]))
    pose, torque = [], []
    for k in range(n):
        pose.append(state.pose.copy())
        out = controller.step(state.pose, state.wheel_velocity, rp[k], rv[k], ra[k])
        torque.append(out.torque)
        state = plant.step(out.torque, TS)
    assert not run.diverged and run.pose.shape == (n, 3)
    assert np.array_equal(run.pose, np.array(pose))
    assert np.array_equal(run.torque, np.array(torque))
    assert np.array_equal(run.ref_pose, rp)


def test_command_rows_are_the_control_output_fields_it_logged():
    controller, plant = TrackingController(), Plant(disturbance=PaperDisturbance())
    plant.reset(pose=(0.0, 0.0, 0.1), velocity=(0.2, 0.0))
    loop = PlantLoop(plant, TS, 4)
    outs = []
    for k in range(4):
        s = loop.observe()
        ref_pose = np.array([0.05 + 0.003 * k, 0.01, 0.1])
        out = controller.step(s.pose, s.wheel_velocity, ref_pose, np.array([0.3, 0.1]),
                              np.array([0.5, 0.0]))
        loop.actuate(out, ref_pose, np.array([0.3, 0.1]))
        outs.append(out)
    log = loop.log
    for name in ('torque', 'cmd_velocity', 'disturbance_estimate'):
        row = 'torque_cmd' if name == 'torque' else name
        assert np.array_equal(log[row], [getattr(o, name) for o in outs]), name
    assert np.any(log['disturbance_estimate'][1:] != 0.0)  # the ESO moved: not all zeros
    assert log['saturated'].tolist() == [o.saturated for o in outs]
    assert np.array_equal(log['ref_velocity'], np.tile([0.3, 0.1], (4, 1)))
