"""The in-process loop on a velocity base (``run_scenario(..., base='velocity')``).

Acceptance: every shipped scenario reaches the goal without collision with the controller's
``cmd_vel`` output driving the unicycle-with-slip plant. The other tests check the wiring:
what the controller is fed, what reaches the plant, the settings layers and their errors.
"""

import numpy as np
import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.scenario import list_scenarios
from ppc_ros.sim import build, run_scenario, simulate, wire_yaw

SUMMARY_KEYS = {
    'scenario', 'reached_goal', 'collision', 'min_clearance_m', 'time_to_goal_s',
    'final_position_error_m', 'final_heading_error_rad', 'tracking_error_m',
    'planner_solve_ms', 'torque_saturation_fraction', 'sim_time_s', 'wall_time_s', 'bag',
}


@pytest.fixture(scope='module', params=list_scenarios())
def velocity_run(request):
    return request.param, run_scenario(request.param, base='velocity')


@pytest.mark.slow
def test_shipped_scenario_on_a_velocity_base_reaches_the_goal_without_collision(velocity_run):
    name, summary = velocity_run
    assert set(summary) - {'route'} == SUMMARY_KEYS
    assert summary['reached_goal'], (name, summary)
    assert not summary['collision'] and summary['min_clearance_m'] >= 0.0, (name, summary)
    assert summary['torque_saturation_fraction'] is None  # no wheel torques on this base


@pytest.fixture(scope='module')
def short_run():
    return simulate('paper_linear', {'time_limit_s': 3.0, 'sim.base': 'velocity'})


def test_the_plant_gets_the_controllers_command_and_reports_no_torque(short_run):
    a = short_run.arrays
    assert np.isnan(a['torque']).all()  # applied torque: none on a velocity base
    assert not a['torque_cmd'].any() and not a['disturbance_estimate'].any()
    # Ω of the next step moves toward the command (the base loop), never past it
    v, cmd = a['wheel_velocity'][:, 0], a['cmd_velocity'][:, 0]
    step = np.diff(v)
    assert np.all(np.abs(step) <= 1.31 * 0.01)  # within the acceleration limit
    moving = np.abs(cmd[:-1] - v[:-1]) > 1e-6
    assert np.all(np.sign(step[moving]) == np.sign(cmd[:-1] - v[:-1])[moving])


def test_the_controller_is_fed_the_odom_pose_and_twist():
    """Rerun the first steps by hand: the supervisor sees /odom's pose and (vx, ωz)."""
    from ppc_ros.control import TrackingController
    from ppc_ros.tracking_supervisor import TrackingSupervisor, reference_through_wire

    sim = simulate('paper_linear', {'time_limit_s': 0.3, 'sim.base': 'velocity'})
    c = build('paper_linear', {'sim.base': 'velocity'})
    assert c.controller_settings.output == 'cmd_vel'
    sup = TrackingSupervisor(TrackingController(c.controller_settings, c.nominal))
    a = sim.arrays
    for k in range(a['pose'].shape[0] - 1):
        if k % 10 == 0:
            d = sim.plans[k // 10]
            sup.set_reference(reference_through_wire(d.plan, k * 10_000_000 * 1e-9))
        pose = a['pose'][k]
        out = sup.step(k * 10_000_000 * 1e-9, (pose[0], pose[1], wire_yaw(pose[2])),
                       (a['body_twist'][k, 0], a['body_twist'][k, 2]))
        assert np.array_equal(out.cmd_velocity, a['cmd_velocity'][k]), k


def test_velocity_base_limits_come_from_the_scenario_plant_section():
    c = build('paper_linear', {'sim.base': 'velocity',
                               'plant.velocity_base': {'v_max': 0.7, 'bandwidth': 20.0}})
    assert (c.velocity_base.v_max, c.velocity_base.bandwidth) == (0.7, 20.0)
    with pytest.raises(ConfigError, match='velocity_base.*vmax'):
        build('paper_linear', {'sim.base': 'velocity', 'plant.velocity_base': {'vmax': 1.0}})


def test_bad_base_and_mismatched_output_are_rejected_by_name():
    with pytest.raises(ConfigError, match='sim.base'):
        build('paper_linear', {'sim.base': 'wheels'})
    with pytest.raises(ConfigError, match='controller.output'):
        build('paper_linear', {'controller.output': 'cmd_vel'})  # on the torque base
    with pytest.raises(ConfigError, match='ControllerSettings.output'):
        build('paper_linear', {'controller.output': 'twist'})


def test_torque_base_is_the_default_and_unchanged():
    c = build('paper_linear')
    assert c.options.base == 'torque' and c.controller_settings.output == 'torque'
    s = simulate('paper_linear', {'time_limit_s': 1.0})
    assert np.isfinite(s.arrays['torque']).all()
    assert s.summary['torque_saturation_fraction'] is not None
