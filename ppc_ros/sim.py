"""In-process closed loop: plant + obstacles + planner + controller in one process, no DDS.

Same event order as the DDS graph (docs/lockstep.md), t_k = k·Ts in integer ns. Step k:

1. obstacle tick (``t_k`` a multiple of the obstacle period): the obstacle states at ``t_k``
   become the planner's obstacle input (what ``/obstacles`` stamped ``t_k`` carries);
2. planning tick (``k % plan_every == 0``): the planning supervisor (the same class the
   planner node runs) plans from the plant state at ``t_k`` as ``/odom`` delivers it;
3. the tracking supervisor (the same class the controller node runs) computes the wheel
   torques from ``/plant_state`` at ``t_k`` and the latest reference;
4. the plant integrates the torques (as ``/wheel_torque`` delivers them) over
   ``[t_k, t_{k+1})``.

With ``wire=True`` (default) values take the messages' round trips, so this loop and
``ppc-graph --lockstep`` give identical numbers (docs/system.md, "Code notes").
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import partial
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.geometry import quaternion_to_yaw, wrap_angle, yaw_to_quaternion
from ppc_ros.model import (
    VehicleParams,
    velocity_to_wheel_rates,
    wheel_rates_to_velocity,
    wheel_torques_to_wrench,
    wrench_to_wheel_torques,
)
from ppc_ros.settings import check, setting
from ppc_ros.str_enum import PlainStrEnum

__all__ = [
    'TS_NS',
    'SimOptions',
    'SimResult',
    'StopReason',
    'apply_overrides',
    'simulate',
    'run_scenario',
    'wire_yaw',
    'wire_wheel_velocity',
    'wire_torque',
]

TS_NS = 10_000_000
"""Control period Ts = 0.01 s in integer nanoseconds (the plant's step)."""

BASES = ('torque', 'velocity')
"""What the plant takes: wheel torques, or a velocity command (``sim.base``)."""

class StopReason(PlainStrEnum):
    """Why a closed-loop run (``simulate``, ``ppc-graph``'s watcher) ended."""

    GOAL = 'goal'
    COLLISION = 'collision'
    TIME_LIMIT = 'time_limit'

DETERMINISTIC_BUDGET_S = 10.0
"""Planner wall-time budget (s) of deterministic runs: far above any solve's duration."""

# Override keys: ``section.field`` for the dict-valued scenario sections and the loop's own
# options, plain names for the scenario's scalar fields.
_SECTIONS = ('planner', 'planning', 'controller', 'plant', 'disturbance', 'goal_tolerance',
             'sim')
_SCALARS = ('time_limit_s', 'robot_radius', 'start', 'goal', 'workspace')


@dataclass(frozen=True)
class SimOptions:
    """Options of the loop itself (override as ``sim.<name>=value``; messages name them so).

    Each field is declared once (:mod:`ppc_ros.settings`); ``ppc-sim --help`` and the table
    of docs/reference.md are generated from the declarations.
    """

    planner_rate_hz: float = setting(10.0, 'planning ticks per second of sim time; must divide '
                                     'the 100 Hz control rate', unit='Hz', low=0.0, high=100.0,
                                     low_open=True)
    obstacle_rate_hz: float = setting(10.0, 'obstacle publications per second of sim time; must '
                                      'divide the 100 Hz control rate', unit='Hz', low=0.0,
                                      high=100.0, low_open=True)
    wire: bool = setting(True, 'pass every value through the message round trips the graph '
                         'applies')
    stop_at_goal: bool = setting(True, 'end the run once the goal is reached and the vehicle '
                                 'parked')
    stop_on_collision: bool = setting(True, 'end the run at the first collision')
    deterministic: bool = setting(True, f'planner wall-time budget raised to '
                                  f'{DETERMINISTIC_BUDGET_S:g} s, so no solve ends on wall time '
                                  '(the only wall-clock input of a run)')
    base: str = setting('torque', 'what the plant takes: wheel torques (skid-slip plant) or a '
                        'velocity command (unicycle with slip)', choices=BASES)

    @staticmethod
    def label(name: str) -> str:
        """How messages name a field: ``sim.<name>``, as ``--set`` takes it."""
        return f'sim.{name}'

    def __post_init__(self) -> None:
        check(self, label=self.label)
        for name in ('planner_rate_hz', 'obstacle_rate_hz'):
            steps = 1e9 / (TS_NS * getattr(self, name))
            if abs(steps - round(steps)) > 1e-9:
                raise ConfigError(
                    f'sim.{name}: must divide the 100 Hz control rate (e.g. 100, 50, 20, 10, '
                    f'5 Hz), got {getattr(self, name)!r}'
                )

    @property
    def plan_every(self) -> int:
        """Control steps between planning ticks, round(planner_period / Ts)."""
        return int(round(1e9 / (TS_NS * self.planner_rate_hz)))

    @property
    def obstacle_every(self) -> int:
        """Control steps between obstacle publications."""
        return int(round(1e9 / (TS_NS * self.obstacle_rate_hz)))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SimOptions:
        """Build from a mapping; unknown keys raise ConfigError naming them."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(
                f'unknown sim option(s) {", ".join("sim." + u for u in unknown)}; '
                f'known: {", ".join(sorted(names))}'
            )
        return cls(**dict(d))


# --- the message round trips (pure; the conversions apply the same functions) --------------


def wire_yaw(theta: float) -> float:
    """Heading as it arrives through a quaternion: quaternion_to_yaw(yaw_to_quaternion(θ))."""
    return quaternion_to_yaw(*yaw_to_quaternion(theta))


def wire_wheel_velocity(
    sender: VehicleParams, receiver: VehicleParams, v: float, omega: float
) -> tuple[float, float]:
    """Ω = (v, ω) as it arrives through ``/joint_states``.

    The plant publishes wheel rates (rad/s) from its true geometry (``sender``); the
    controller turns them back into Ω with its nominal geometry (``receiver``).
    """
    return wheel_rates_to_velocity(receiver, *velocity_to_wheel_rates(sender, v, omega))


def wire_torque(
    sender: VehicleParams, receiver: VehicleParams, tau_r: float, tau_l: float
) -> tuple[float, float]:
    """Wheel torques (N·m) as they arrive through ``/wheel_torque`` (body F, T).

    The controller builds the wrench with its nominal geometry (``sender``); the plant turns
    it back into wheel torques with its true geometry (``receiver``).
    """
    return wrench_to_wheel_torques(receiver, *wheel_torques_to_wrench(sender, tau_r, tau_l))


# --- overrides ---------------------------------------------------------------------------


def normalize_overrides(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Group ``section.field`` / ``section={...}`` / scalar overrides by section.

    Raises:
        ConfigError: a key is neither a known section field nor a known scalar.

    """
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        if '.' in key:
            section, name = key.split('.', 1)
            if section not in _SECTIONS or not name:
                raise ConfigError(
                    f'unknown override {key!r}: sections are {", ".join(_SECTIONS)}, '
                    f'scalars are {", ".join(_SCALARS)}'
                )
            out.setdefault(section, {})[name] = value
        elif key in _SECTIONS:
            if not isinstance(value, Mapping):
                raise ConfigError(f'override {key!r}: expected a mapping, got {value!r}')
            out.setdefault(key, {}).update(value)
        elif key in _SCALARS:
            out[key] = value
        else:
            raise ConfigError(
                f'unknown override {key!r}: sections are {", ".join(_SECTIONS)} '
                f'(as section.field), scalars are {", ".join(_SCALARS)}'
            )
    return out


def apply_overrides(scenario, overrides: Mapping[str, Any]):
    """Return ``(scenario', SimOptions)`` with the overrides merged into the scenario.

    Section values are merged key by key into the scenario's dicts; each algorithm's
    ``from_dict`` then rejects unknown field names when the run is built.
    """
    grouped = normalize_overrides(overrides)
    sim_opts = SimOptions.from_dict(grouped.pop('sim', {}))
    changes: dict[str, Any] = {}
    for section in _SECTIONS:  # 'sim' was popped above
        if section in grouped:
            changes[section] = {**dict(getattr(scenario, section) or {}), **grouped[section]}
    for name in _SCALARS:
        if name in grouped:
            value = grouped[name]
            if name in ('start', 'goal') or (name == 'workspace' and value is not None):
                value = np.asarray(value, dtype=float)
            changes[name] = value
    if changes:
        scenario = replace(scenario, **changes)
    return scenario, sim_opts


# --- the run -----------------------------------------------------------------------------


@dataclass
class SimResult:
    """What :func:`simulate` returns.

    Attributes:
        summary: SPEC §6 summary dict (``ppc_ros.metrics.compute_summary``).
        series: the run as ``ppc_ros.metrics.RunSeries``.
        arrays: every per-step array (row k at t_k): ``t`` (s), ``pose``, ``wheel_velocity``,
            ``body_twist``, ``ref_pose``, ``ref_velocity``, ``torque_cmd`` (controller output),
            ``torque`` (the plant's applied torque reported at t_k, i.e. over [t_{k−1}, t_k),
            as ``/joint_states`` effort carries it), ``cmd_velocity``, ``disturbance``
            (plant's lumped disturbance), ``disturbance_estimate`` (ESO), ``obstacles``
            (true states, (K, M, 5)).
        steps: control steps simulated.
        plans: the planning supervisor's decisions, one per planning tick.
        stop_reason: a :class:`StopReason`.

    """

    summary: dict
    series: Any
    arrays: dict
    steps: int
    plans: list = field(default_factory=list)
    stop_reason: StopReason = StopReason.TIME_LIMIT


def _load(scenario):
    from ppc_ros.scenario import Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario
    return load_scenario(scenario)


# "Parked" thresholds on the body twist (ppc_ros.metrics' definition; passed to it explicitly).
_PARKED_SPEED = 0.05  # m/s, |v_x| (above the slip η1 ≤ 0.03 m/s; ppc_ros.metrics)
_PARKED_YAW_RATE = 0.05  # rad/s, |ω_z|


def _at_goal_parked(x, y, th, vx, wz, gx, gy, gth, tol_p, tol_h, parked_v, parked_w) -> bool:
    """Scalar form of ``metrics.goal_time``'s test at one sample (true pose, body twist)."""
    dx = x - gx
    dy = y - gy
    if dx * dx + dy * dy > tol_p * tol_p:
        return False
    dth = wrap_angle(th - gth)
    return abs(dth) <= tol_h and abs(vx) <= parked_v and abs(wz) <= parked_w


def _collides(rows, x: float, y: float, radii2: list[float]) -> bool:
    """Whether the robot at (x, y) overlaps an obstacle row (x, y, ...): d² − (r + R)² < 0."""
    for row, r2 in zip(rows, radii2, strict=True):
        dx = row[0] - x
        dy = row[1] - y
        if dx * dx + dy * dy - r2 < 0.0:
            return True
    return False


def to_run_series(sc, series: Mapping[str, NDArray], plans: list, tau_max: float,
                  wall_time_s: float | None = None, bag: str | None = None):
    """The loop's arrays → ``ppc_ros.metrics.RunSeries`` (obstacles exact at every step)."""
    from ppc_ros.metrics import RunSeries

    t = series['t']
    solve_t, solve_s = [], []
    for decision in plans:
        dt = getattr(decision.solved, 'solve_time_s', None)
        if dt is not None:
            solve_t.append(decision.t)
            solve_s.append(float(dt))
    return RunSeries(
        t=t,
        pose=series['pose'],
        twist=series['body_twist'],
        ref_pose=series['ref_pose'],
        robot_radius=float(sc.robot_radius),
        goal=np.asarray(sc.goal, dtype=float),
        obstacle_t=t,
        obstacles=series['obstacles'],
        torque_t=t,
        torque=series['torque'],
        solve_t=np.asarray(solve_t),
        solve_time_s=np.asarray(solve_s),
        tau_max=tau_max,
        scenario=sc.name,
        wall_time_s=wall_time_s,
        bag=bag,
    )


def summarise(sc, run_series) -> dict:
    """SPEC §6 summary of a RunSeries with the scenario's goal tolerances."""
    from ppc_ros.metrics import compute_summary

    return compute_summary(
        run_series,
        position_tolerance=float(sc.goal_tolerance['position_m']),
        heading_tolerance=float(sc.goal_tolerance['heading_rad']),
        parked_speed=_PARKED_SPEED,
        parked_yaw_rate=_PARKED_YAW_RATE,
    )


def _arrays(log: Mapping[str, NDArray], t: NDArray, obstacles: NDArray, n: int
            ) -> dict[str, NDArray]:
    """SimResult.arrays: the loop's log (``control.plant_loop``) cut to the run's ``n`` rows."""
    names = {'pose': 'pose', 'wheel_velocity': 'wheel_velocity', 'body_twist': 'body_twist',
             'ref_pose': 'ref_pose', 'ref_velocity': 'ref_velocity',
             'torque_cmd': 'torque_cmd', 'torque': 'applied_torque',
             'cmd_velocity': 'cmd_velocity', 'disturbance': 'lumped_disturbance',
             'disturbance_estimate': 'disturbance_estimate'}
    out = {'t': t[:n]}
    out.update((name, log[row][:n]) for name, row in names.items())
    out['obstacles'] = obstacles[:n]
    return out


@dataclass
class Components:
    """The algorithm objects of one run, built from a scenario (also used by ``ppc-graph``).

    Attributes:
        scenario: the scenario with the overrides applied.
        options: the loop's options.
        plant_params: the plant's true vehicle parameters.
        nominal: the controller's nominal parameters (VehicleParams defaults).
        planner_settings: ``PlannerSettings`` (scenario robot radius and workspace included).
        planning_policy: the planning supervisor's ``PlanningPolicy`` (the shipped
            ``planner.yaml`` values, then the scenario's ``planning`` section).
        controller_settings: ``ControllerSettings``.
        disturbance: the plant's slip/skid/τd profile.
        obstacles: obstacle models.
        velocity_base: the velocity-base plant's limits (scenario ``plant.velocity_base``;
            used with ``options.base == 'velocity'``).

    """

    scenario: Any
    options: SimOptions
    plant_params: VehicleParams
    nominal: VehicleParams
    planner_settings: Any
    planning_policy: Any
    controller_settings: Any
    disturbance: Any
    obstacles: list
    velocity_base: Any


def build(scenario, overrides: Mapping[str, Any] | None = None) -> Components:
    """Load the scenario, apply overrides and validate every algorithm's settings.

    Raises:
        ConfigError: naming the first bad key or value.

    """
    from ppc_ros.control import ControllerSettings
    from ppc_ros.obstacles import load_obstacles
    from ppc_ros.planning import PlannerSettings
    from ppc_ros.planning_supervisor import PlanningPolicy
    from ppc_ros.plant.disturbance import disturbance_from_spec
    from ppc_ros.plant.velocity_plant import VelocityBaseSettings
    from ppc_ros.shipped_config import shipped_settings

    sc, opts = apply_overrides(_load(scenario), overrides or {})
    try:
        plant_params = VehicleParams(**dict(sc.plant.get('params', {})))
    except TypeError as exc:
        raise ConfigError(f'plant.params: {exc}') from None
    planner_dict = shipped_settings('planner', PlannerSettings)
    planner_dict.update({'robot_radius': float(sc.robot_radius), 'workspace': sc.workspace})
    planner_dict.update(sc.planner)
    if opts.deterministic:
        planner_dict['time_budget_s'] = DETERMINISTIC_BUDGET_S
    controller_dict = shipped_settings('controller', ControllerSettings)
    if opts.base == 'velocity':
        controller_dict.update(velocity_base_controller_settings())
    controller_dict.update(sc.controller)
    try:
        planner_settings = PlannerSettings.from_dict(planner_dict)
    except ValueError as exc:
        raise ConfigError(f'planner: {exc}') from None
    policy_dict = shipped_settings('planner', PlanningPolicy)
    policy_dict.update(sc.planning)
    try:
        planning_policy = PlanningPolicy.from_dict(policy_dict)
    except ValueError as exc:
        raise ConfigError(f'planning: {exc}') from None
    try:
        controller_settings = ControllerSettings.from_dict(controller_dict)
    except ValueError as exc:
        raise ConfigError(f'controller: {exc}') from None
    want = 'cmd_vel' if opts.base == 'velocity' else 'torque'
    if controller_settings.output != want:
        raise ConfigError(f'controller.output: {controller_settings.output!r} does not fit '
                          f'sim.base {opts.base!r} (needs {want!r})')
    tol = dict(sc.goal_tolerance)
    unknown = sorted(set(tol) - {'position_m', 'heading_rad'})
    if unknown:
        raise ConfigError(f'unknown goal_tolerance key(s) {", ".join(unknown)}; '
                          'known: heading_rad, position_m')
    plant_keys = sorted(set(sc.plant) - {'initial_velocity', 'params', 'velocity_base'})
    if plant_keys:
        raise ConfigError(f'unknown plant key(s) {", ".join(plant_keys)}; '
                          'known: initial_velocity, params, velocity_base')
    try:
        velocity_base = VelocityBaseSettings.from_dict(sc.plant.get('velocity_base'))
    except ValueError as exc:
        raise ConfigError(f'plant.velocity_base: {exc}') from None
    try:
        disturbance = disturbance_from_spec(dict(sc.disturbance))
    except ValueError as exc:
        raise ConfigError(f'disturbance: {exc}') from None
    return Components(
        scenario=sc,
        options=opts,
        plant_params=plant_params,
        nominal=VehicleParams(),
        planner_settings=planner_settings,
        planning_policy=planning_policy,
        controller_settings=controller_settings,
        disturbance=disturbance,
        obstacles=load_obstacles(sc.obstacles),
        velocity_base=velocity_base,
    )


def velocity_base_controller_settings() -> dict[str, Any]:
    """The controller settings a velocity base layers over ``config/controller.yaml``.

    ``output: cmd_vel``, then the fields set in the shipped ``config/controller_velocity.yaml``.
    """
    from ppc_ros.control import ControllerSettings
    from ppc_ros.shipped_config import shipped_settings

    return {'output': 'cmd_vel', **shipped_settings('controller_velocity', ControllerSettings,
                                                    node='controller')}


def simulate(scenario, overrides: Mapping[str, Any] | None = None) -> SimResult:
    """Run the closed loop on ``scenario`` (name, YAML path or Scenario) with ``overrides``.

    Returns:
        SimResult with the SPEC §6 summary and the recorded series.

    Raises:
        ConfigError: unknown scenario, unknown override key or a value out of range.

    """
    from ppc_ros.control import TrackingController
    from ppc_ros.control.plant_loop import PlantLoop
    from ppc_ros.planning import NmpcPlanner
    from ppc_ros.planning_supervisor import PlanningSupervisor
    from ppc_ros.plant.plant import Plant
    from ppc_ros.plant.velocity_plant import VelocityPlant
    from ppc_ros.tracking_supervisor import (
        TRACKING,
        TrackingSupervisor,
        reference_through_wire,
    )

    c = build(scenario, overrides)
    sc, opts = c.scenario, c.options
    wall0 = time.perf_counter()

    velocity_base = opts.base == 'velocity'
    plant = (VelocityPlant(c.velocity_base, c.disturbance, c.plant_params) if velocity_base
             else Plant(c.plant_params, c.disturbance))
    v0, w0 = sc.plant.get('initial_velocity', (0.0, 0.0))
    plant.reset(pose=tuple(float(v) for v in sc.start), velocity=(v0, w0), t=0.0)
    planning = PlanningSupervisor(NmpcPlanner(c.planner_settings), c.planner_settings,
                                  c.planning_policy)
    tracking = TrackingSupervisor(TrackingController(c.controller_settings, nominal=c.nominal))
    goal = np.asarray(sc.goal, dtype=np.float64)
    wire = opts.wire
    mission = _mission(sc)  # global route when the scenario has a map and destinations
    if mission is not None:
        goal = mission.destination_pose
    planning.set_goal((goal[0], goal[1], wire_yaw(goal[2])) if wire else goal)

    n_max = int(math.ceil(float(sc.time_limit_s) * 1e9 / TS_NS)) + 1
    obstacles = c.obstacles
    m = len(obstacles)
    p_true, p_nom = c.plant_params, c.nominal
    loop = PlantLoop(plant, TS_NS * 1e-9, n_max, velocity_command=velocity_base,
                     torque_wire=(partial(wire_torque, p_nom, p_true)
                                  if wire and not velocity_base else None))
    obstacle_log: list[tuple] = []  # per step M rows (x, y, vx, vy, r), one after another
    plan_every, obs_every = opts.plan_every, opts.obstacle_every
    tol_p = float(sc.goal_tolerance['position_m'])
    tol_h = float(sc.goal_tolerance['heading_rad'])
    radii2 = ((np.array([ob.radius for ob in obstacles]) + float(sc.robot_radius)) ** 2).tolist()
    gx, gy, gth = float(goal[0]), float(goal[1]), float(goal[2])
    parked_v, parked_w = _PARKED_SPEED, _PARKED_YAW_RATE
    stop_on_collision = bool(m) and opts.stop_on_collision
    plans: list = []
    k = 0
    stop_reason = StopReason.TIME_LIMIT
    while True:
        t = k * TS_NS * 1e-9  # (integer ns) * 1e-9, as a stamp converts
        state = loop.observe()
        _, px, py, pth, v, w, vx, _, wz = state.values[:9].tolist()
        rows = [ob.state(t) for ob in obstacles]  # what /obstacles stamped t_k carries
        obstacle_log.extend(rows)
        # Stop checks at t_k on the true state (the graph's watcher sees the same).
        if stop_on_collision and _collides(rows, px, py, radii2):
            stop_reason = StopReason.COLLISION
            break
        if opts.stop_at_goal and _at_goal_parked(px, py, pth, vx, wz, gx, gy, gth, tol_p,
                                                 tol_h, parked_v, parked_w):
            stop_reason = StopReason.GOAL
            break
        if k == n_max - 1:
            break
        if wire:
            pose_in = (px, py, wire_yaw(pth))  # /odom
            wv_in = wire_wheel_velocity(p_true, p_nom, v, w)
        else:
            pose_in, wv_in = state.pose, state.wheel_velocity
        if k % obs_every == 0:
            planning.set_obstacles(t, rows)  # the supervisor copies it
        if k % plan_every == 0:
            planning.set_odometry(t, pose_in, (vx, wz))
            if mission is not None:  # the route's moving goal; the stop test's destination
                g = mission.goal(t, pose_in, planning.obstacles_at(t))
                planning.set_goal((g[0], g[1], wire_yaw(g[2])) if wire else g)
                gx, gy, gth = (float(v) for v in mission.destination_pose)
            decision = planning.plan(t)
            plans.append(decision)
            if decision.plan is not None:
                tracking.set_reference(reference_through_wire(decision.plan, t))
        if velocity_base:  # /odom: pose (heading through the quaternion) and (vx, ωz)
            out = tracking.step(t, pose_in, (vx, wz))
        else:
            out = tracking.step(t, state.pose, wv_in)  # /plant_state: pose as is
        if out.watchdog == TRACKING:  # the reference of a fresh plan (/controller/reference)
            loop.actuate(out.control, out.ref_pose, out.ref_velocity)
        else:
            loop.actuate(out.control)
        k += 1
    n = k + 1
    ob_a = np.fromiter(chain.from_iterable(obstacle_log), dtype=np.float64,
                       count=n * m * 5).reshape(n, m, 5)
    arrays = _arrays(loop.log, np.arange(n, dtype=np.int64) * TS_NS * 1e-9, ob_a, n)
    wall = time.perf_counter() - wall0
    if mission is not None:  # judged against the destination the route went to
        sc = replace(sc, goal=mission.destination_pose)
    run_series = to_run_series(sc, arrays, plans, p_true.tau_max, wall)
    summary = summarise(sc, run_series)
    if mission is not None:
        summary['route'] = mission.report(arrays['pose'])
        summary['collision'] = bool(summary['collision']
                                    or summary['route']['map_clearance_m'] < 0.0)
    return SimResult(summary=summary, series=run_series, arrays=arrays, steps=k, plans=plans,
                     stop_reason=stop_reason)


def _mission(sc):
    """The scenario's global mission (``ppc_ros.global_planning.mission``), or None.

    Route and cost-layer settings: the scenario's ``route`` / ``cost_layer`` sections over
    their defaults.
    """
    if sc.map is None or not sc.destinations:
        return None
    from ppc_ros.global_planning.mission import Mission

    return Mission.from_scenario(sc, sc.route, sc.cost_layer)


def run_scenario(scenario, return_series: bool = False, base: str | None = None,
                 **overrides: Any):
    """Run ``scenario`` (shipped name, YAML path or Scenario) in-process; SPEC §9.

    Overrides are ``section={field: value}`` (``planner={'horizon': 30}``), dotted keys
    (``**{'planner.horizon': 30}``) or scalars (``time_limit_s=60``). ``base`` is
    ``sim.base`` (``'torque'``, the default, or ``'velocity'``).

    Returns:
        the SPEC §6 summary dict, or ``(summary, series)`` with ``return_series=True``.

    """
    if base is not None:
        overrides = {**overrides, 'sim.base': base}
    result = simulate(scenario, overrides)
    if return_series:
        return result.summary, result.series
    return result.summary
