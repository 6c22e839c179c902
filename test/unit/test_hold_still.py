"""A holding or deadman-braked robot is quiet (issue 17 item 3) and the feed-forward is smooth."""

import math

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings, TrackingController
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.errors import ConfigError
from ppc_ros.model import VehicleParams
from ppc_ros.planning import NmpcPlanner
from ppc_ros.planning_supervisor import NO_GOAL, PlanningSupervisor
from ppc_ros.plant.deadman import brake_torque, deadman_torque
from ppc_ros.plant.plant import NO_DISTURBANCE, Plant
from ppc_ros.sim import TS_NS, build, wire_torque, wire_wheel_velocity, wire_yaw
from ppc_ros.tracking_supervisor import TrackingSupervisor, reference_through_wire

PARKED_TORQUE_STD = 0.5  # N·m, issue 17 item 3


# the literal paper model: constant slip and skid act at rest too (the hardest case; the
# planner's per-tick re-anchored brake swung the torques with std 4-5 N·m here)
CONSTANT_SLIP = {'disturbance': {'profile': 'paper', 'scaling': 'constant'}}


def holding_loop(scenario: str, seconds: float, velocity=(0.0, 0.0), overrides=None):
    """The in-process loop of ppc_ros.sim without a goal: the planner holds every tick."""
    c = build(scenario, overrides)
    plant = Plant(c.plant_params, c.disturbance)
    state = plant.reset(pose=tuple(float(v) for v in c.scenario.start), velocity=velocity)
    planning = PlanningSupervisor(NmpcPlanner(c.planner_settings), c.planner_settings,
                                  c.planning_policy)
    tracking = TrackingSupervisor(TrackingController(c.controller_settings, nominal=c.nominal))
    n = int(round(seconds * 1e9 / TS_NS))
    tau = np.zeros((n, 2))
    reasons = set()
    for k in range(n):
        t = k * TS_NS * 1e-9
        pose, wv, tw = state.pose, state.wheel_velocity, state.body_twist
        if k % 10 == 0:
            planning.set_odometry(t, (pose[0], pose[1], wire_yaw(pose[2])), (tw[0], tw[2]))
            decision = planning.plan(t)
            reasons.add(decision.fallback_reason)
            tracking.set_reference(reference_through_wire(decision.plan, t))
        wv_in = wire_wheel_velocity(c.plant_params, c.nominal, float(wv[0]), float(wv[1]))
        out = tracking.step(t, pose, wv_in)
        tau[k] = out.torque
        state = plant.step(wire_torque(c.nominal, c.plant_params, *map(float, out.torque)),
                           TS_NS * 1e-9)
    return tau, reasons, c.controller_settings.tau_max


@pytest.mark.parametrize('velocity', [(0.0, 0.0), (0.3, 0.2)])
def test_holding_without_goal_is_quiet(velocity):
    tau, reasons, tau_max = holding_loop('paper_static', 8.0, velocity, CONSTANT_SLIP)
    assert reasons == {NO_GOAL}
    parked = tau[200:]  # after 2 s: braked to rest from 0.3 m/s within the limits
    std = parked.std(axis=0)
    assert np.all(std <= PARKED_TORQUE_STD), std
    assert np.all(np.abs(parked) < tau_max), 'saturated while holding'


def test_parked_at_the_goal_is_quiet():
    # ppc-sim past the goal: the NMPC keeps planning for the parked robot (no obstacle near)
    from ppc_ros.sim import simulate

    result = simulate('paper_static', {'sim.stop_at_goal': False, 'time_limit_s': 25.0})
    t_goal = result.summary['time_to_goal_s']
    assert t_goal is not None and t_goal < 20.0
    k0 = int(round((t_goal + 1.0) * 100))
    parked = result.arrays['torque_cmd'][k0:]
    assert parked.shape[0] >= 300
    assert np.all(parked.std(axis=0) <= PARKED_TORQUE_STD), parked.std(axis=0)
    assert np.all(np.abs(parked) < result.series.tau_max)


def test_brake_reference_is_stitched_to_the_last_plan():
    c = build('paper_static')
    sup = PlanningSupervisor(NmpcPlanner(c.planner_settings), c.planner_settings,
                             c.planning_policy)
    sup.set_odometry(0, (0.0, 0.0, 0.0), (0.0, 0.0))
    first = sup.plan(0)
    assert first.fallback_reason == NO_GOAL and first.start == 'odometry'
    # the robot slid 1 cm forward and 2 cm sideways: the hold keeps its along-track anchor
    # and heading and takes the sideways offset over
    sup.set_odometry(0.1, (0.01, 0.02, 0.001), (0.0, 0.0))
    second = sup.plan(0.1)
    assert second.start == 'reference'
    assert second.plan.states[0].tolist() == pytest.approx([0.0, 0.02, 0.0], abs=1e-12)
    assert np.all(second.plan.velocities == 0.0)


def test_moving_brake_reference_stays_continuous():
    c = build('paper_static')
    sup = PlanningSupervisor(NmpcPlanner(c.planner_settings), c.planner_settings,
                             c.planning_policy)
    sup.set_odometry(0, (0.0, 0.0, 0.0), (0.3, 0.0))
    first = sup.plan(0)
    ref = ReferenceTrajectory.from_plan(first.plan)
    sup.set_odometry(0.1, (0.03, 0.02, 0.0), (0.2, 0.0))
    second = sup.plan(0.1)
    assert second.start == 'reference'  # stitched, no sideways jump while braking
    pose, vel, _ = ref.sample(0.1)
    assert second.plan.states[0].tolist() == pytest.approx(pose.tolist(), abs=1e-12)
    assert second.plan.velocities[0].tolist() == pytest.approx(vel.tolist(), abs=1e-12)


@pytest.mark.parametrize('velocity', [(0.45, 0.5), (0.45, 0.785), (-0.45, -0.785), (0.0, 0.3)])
def test_deadman_brake_stops_the_plant_within_the_stated_time(velocity):
    p = VehicleParams()
    plant = Plant(p, NO_DISTURBANCE)
    state = plant.reset(velocity=velocity)
    at_rest = None
    for k in range(150):
        tau = deadman_torque('brake', p, state.wheel_velocity, 0.02)
        assert max(abs(tau[0]), abs(tau[1])) <= p.tau_max * (1 + 1e-12)
        state = plant.step(tau, 0.01)
        if at_rest is None and np.all(np.abs(state.wheel_velocity) < 1e-3):
            at_rest = (k + 1) * 0.01
    # stated bound (docs/system.md): from any speed within the planner's limits (0.45 m/s,
    # 0.785 rad/s) at rest (|v| < 1 mm/s, |ω| < 1 mrad/s) within 1 s; it stays there
    assert at_rest is not None and at_rest <= 1.0
    assert np.all(np.abs(state.wheel_velocity) < 1e-3)
    coast = Plant(p, NO_DISTURBANCE)
    state = coast.reset(velocity=(0.45, 0.5))
    for _ in range(100):
        state = coast.step(deadman_torque('coast', p, state.wheel_velocity, 0.02), 0.01)
    assert abs(state.wheel_velocity[0]) > 0.1  # coasting rolls on


def test_brake_torque_keeps_the_curvature_and_rejects_bad_input():
    p = VehicleParams()
    tr, tl = brake_torque(p, (1.0, 1.0), 0.01)  # far beyond the limit: scaled together
    assert max(abs(tr), abs(tl)) == pytest.approx(p.tau_max)
    unscaled = brake_torque(p, (1e-4, 1e-4), 0.01)
    assert tr / tl == pytest.approx(unscaled[0] / unscaled[1])
    assert brake_torque(p, (0.0, 0.0), 0.05) == (0.0, 0.0)
    with pytest.raises(ConfigError, match='time constant'):
        brake_torque(p, (0.1, 0.0), 0.0)
    with pytest.raises(ConfigError, match='policy'):
        deadman_torque('roll', p, (0.1, 0.0), 0.05)


def _torque_jump(settings: ControllerSettings) -> float:
    """Largest step-to-step torque change tracking a reference whose acceleration steps."""
    times = np.arange(0.0, 2.01, 0.1)
    acc = np.where(np.arange(times.size - 1) % 2 == 0, 0.5, -0.5)[:, None] * [1.0, 0.5]
    vel = np.zeros((times.size, 2))
    vel[1:] = np.cumsum(acc * 0.1, axis=0) + [0.2, 0.0]
    vel[0] = [0.2, 0.0]
    states = np.zeros((times.size, 3))
    for k in range(times.size - 1):
        th = states[k, 2]
        states[k + 1] = states[k] + 0.1 * np.array([vel[k, 0] * math.cos(th),
                                                    vel[k, 0] * math.sin(th), vel[k, 1]])
    ref = ReferenceTrajectory(0.0, times, states, vel, acc)
    ctrl = TrackingController(settings)
    plant = Plant(VehicleParams(), NO_DISTURBANCE)
    state = plant.reset(velocity=(0.2, 0.0))
    taus = []
    for k in range(190):
        rp, rv, ra = ref.sample(k * 0.01)
        out = ctrl.step(state.pose, state.wheel_velocity, rp, rv, ra)
        taus.append(out.torque)
        state = plant.step(out.torque, 0.01)
    return float(np.abs(np.diff(np.array(taus)[20:], axis=0)).max())


def test_feedforward_smoothing_cuts_the_torque_step_at_an_acceleration_step():
    paper = ControllerSettings()
    assert paper.feedforward_time_constant == 0.0  # the paper's law by default
    smooth = paper.replace(feedforward_time_constant=0.1, command_observer_bandwidth=10.0)
    assert _torque_jump(smooth) < 0.5 * _torque_jump(paper)


@pytest.mark.parametrize('field, value', [('feedforward_time_constant', -0.1),
                                          ('command_observer_bandwidth', 500.0),
                                          ('feedforward_time_constant', True)])
def test_smoothing_settings_are_validated(field, value):
    with pytest.raises(ConfigError, match=field):
        ControllerSettings().replace(**{field: value})
