"""Scenario files (SPEC §7): load, validate and normalise ``config/scenarios/*.yaml``.

The schema is documented in ``docs/scenarios.md``. Every check raises
:class:`ppc_ros.errors.ConfigError` naming the file, the key path (``obstacles[2].motion.speed``)
and the bad value. Angles carry their unit in the key name (``theta_deg`` / ``theta_rad``,
``heading_deg`` / ``heading_rad``); everything else is SI (m, s, m/s). After validation
angles are stored in radians only, so the normalised specs are valid input again
(validation is idempotent).

Frames: poses, workspace and obstacle motions are in the world frame ``odom`` (REP-105),
θ counter-clockwise from +x. Time ``t`` (s) in the obstacle motions is sim time since the
scenario started (the plant starts at t = 0).

No ROS imports: the in-process simulation, the planner and the nodes all use this module.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import load_yaml
from ppc_ros.resources import scenario_dir

__all__ = [
    'DEFAULT_GOAL_TOLERANCE',
    'DEFAULT_ROBOT_RADIUS',
    'DISTURBANCE_PROFILES',
    'MOTION_TYPES',
    'Scenario',
    'initial_obstacle_position',
    'list_scenarios',
    'load_scenario',
    'scenario_path',
    'validate_obstacles',
    'validate_scenario_dict',
]

DEFAULT_ROBOT_RADIUS = 0.3
DEFAULT_GOAL_TOLERANCE = {'position_m': 0.05, 'heading_rad': 0.05}  # issue #5 defaults
DISTURBANCE_PROFILES = ('paper', 'pwl', 'constant', 'none')
MOTION_TYPES = ('static', 'linear', 'arc', 'weave', 'spline')
_UINT32_MAX = 2**32 - 1

_TOP_REQUIRED = ('start', 'obstacles', 'time_limit_s')  # and goal unless destinations
_TOP_OPTIONAL = (
    'goal',
    'destinations',
    'map',
    'name',
    'description',
    'robot_radius',
    'disturbance',
    'planner',
    'planning',
    'controller',
    'plant',
    'workspace',
    'goal_tolerance',
    'route',
    'cost_layer',
)

# motion type -> (required keys, optional keys); angles are written as base name + unit suffix.
_MOTION_KEYS = {
    'static': (('position',), ()),
    'linear': (('start', 'heading', 'speed'), ()),
    'arc': (('center', 'radius', 'speed', 'start_angle'), ('direction',)),
    'weave': (('start', 'heading', 'speed', 'amplitude', 'wavelength'), ()),
    'spline': (('waypoints', 'speed'), ('loop',)),
}
_ANGLE_KEYS = ('heading', 'start_angle')


# --------------------------------------------------------------------------------------------
# primitive checks (each raises ConfigError('<path>: <reason>, got <value>'))


def _fail(path: str, reason: str, value: Any) -> ConfigError:
    return ConfigError(f'{path}: {reason}, got {value!r}')


def _mapping(value: Any, path: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise _fail(path, 'expected a mapping', value)
    for key in value:
        if not isinstance(key, str):
            raise _fail(path, 'keys must be strings', key)
    return value


def _check_keys(d: Mapping, path: str, required: Sequence[str], optional: Sequence[str]) -> None:
    allowed = set(required) | set(optional)
    unknown = sorted(k for k in d if k not in allowed)
    if unknown:
        raise ConfigError(
            f'{path}: unknown key(s) {", ".join(unknown)} (allowed: {", ".join(sorted(allowed))})'
        )
    missing = [k for k in required if k not in d]
    if missing:
        raise ConfigError(f'{path}: missing required key(s) {", ".join(missing)}')


def _number(
    value: Any,
    path: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> float:
    """A finite real number in [low, high] (or (low, high] with ``low_open``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, 'expected a number', value)
    x = float(value)
    if not math.isfinite(x):
        raise _fail(path, 'must be finite', value)
    if low is not None and (x <= low if low_open else x < low):
        raise _fail(path, f'must be {">" if low_open else ">="} {low:g}', value)
    if high is not None and x > high:
        raise _fail(path, f'must be <= {high:g}', value)
    return x


def _vector(value: Any, path: str, n: int) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != n:
        raise _fail(path, f'expected a list of {n} numbers', value)
    return tuple(_number(v, f'{path}[{i}]') for i, v in enumerate(value))


def _bool(value: Any, path: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(path, 'expected true or false', value)
    return value


def _angle_keys(d: Mapping, base: str) -> set[str]:
    return {f'{base}_deg', f'{base}_rad'} & set(d)


def _angle(d: Mapping, base: str, path: str) -> float:
    """Read ``<base>_deg`` or ``<base>_rad`` (exactly one) and return radians."""
    present = _angle_keys(d, base)
    if len(present) != 1:
        raise ConfigError(
            f'{path}: give exactly one of {base}_deg, {base}_rad, got '
            f'{", ".join(sorted(present)) or "neither"}'
        )
    key = present.pop()
    x = _number(d[key], f'{path}.{key}')
    return math.radians(x) if key.endswith('_deg') else x


def _expand_angles(keys: Sequence[str]) -> list[str]:
    out = []
    for k in keys:
        out += [f'{k}_deg', f'{k}_rad'] if k in _ANGLE_KEYS or k == 'theta' else [k]
    return out


def _check_finite_tree(value: Any, path: str) -> None:
    """Every number anywhere in a nested mapping/list is finite; keys are strings."""
    if isinstance(value, Mapping):
        for k, v in _mapping(value, path).items():
            _check_finite_tree(v, f'{path}.{k}')
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite_tree(v, f'{path}[{i}]')
    elif isinstance(value, float) and not math.isfinite(value):
        raise _fail(path, 'must be finite', value)
    elif value is not None and not isinstance(value, (bool, int, float, str)):
        raise _fail(path, 'expected a number, string, bool, list or mapping', value)


# --------------------------------------------------------------------------------------------
# obstacles


def _validate_motion(m: Any, path: str) -> dict:
    m = _mapping(m, path)
    kind = m.get('type')
    if kind not in MOTION_TYPES:
        raise _fail(f'{path}.type', f'expected one of {", ".join(MOTION_TYPES)}', kind)
    required, optional = _MOTION_KEYS[kind]
    req_plain = [k for k in required if k not in _ANGLE_KEYS]
    angles = [k for k in required if k in _ANGLE_KEYS]
    _check_keys(m, path, ['type', *req_plain], [*optional, *_expand_angles(angles)])
    out: dict[str, Any] = {'type': kind}
    for base in angles:
        out[f'{base}_rad'] = _angle(m, base, path)
    if kind == 'static':
        out['position'] = _vector(m['position'], f'{path}.position', 2)
    elif kind in ('linear', 'weave'):
        out['start'] = _vector(m['start'], f'{path}.start', 2)
        out['speed'] = _number(m['speed'], f'{path}.speed', low=0.0)
        if kind == 'weave':
            out['amplitude'] = _number(m['amplitude'], f'{path}.amplitude', low=0.0)
            out['wavelength'] = _number(
                m['wavelength'], f'{path}.wavelength', low=0.0, low_open=True
            )
    elif kind == 'arc':
        out['center'] = _vector(m['center'], f'{path}.center', 2)
        out['radius'] = _number(m['radius'], f'{path}.radius', low=0.0, low_open=True)
        out['speed'] = _number(m['speed'], f'{path}.speed', low=0.0)
        direction = m.get('direction', 'ccw')
        if direction not in ('ccw', 'cw'):
            raise _fail(f'{path}.direction', 'expected ccw or cw', direction)
        out['direction'] = direction
    else:  # spline
        out['speed'] = _number(m['speed'], f'{path}.speed', low=0.0)
        out['loop'] = _bool(m.get('loop', False), f'{path}.loop')
        wps = m['waypoints']
        wpath = f'{path}.waypoints'
        if isinstance(wps, (str, bytes)) or not isinstance(wps, Sequence):
            raise _fail(wpath, 'expected a list of [x, y] points', wps)
        pts = [_vector(p, f'{wpath}[{i}]', 2) for i, p in enumerate(wps)]
        if out['loop'] and len(pts) > 1 and pts[0] == pts[-1]:
            pts = pts[:-1]  # a closing repeat of the first point is implied by loop
        need = 3 if out['loop'] else 2
        if len(pts) < need:
            raise _fail(wpath, f'needs at least {need} distinct points', wps)
        ring = pts + pts[:1] if out['loop'] else pts
        for i in range(len(ring) - 1):
            if math.dist(ring[i], ring[i + 1]) < 1e-6:
                raise _fail(f'{wpath}[{i + 1}]', 'repeats the previous waypoint', wps)
        out['waypoints'] = tuple(pts)
    return out


def validate_obstacles(specs: Any, path: str = 'obstacles') -> list[dict]:
    """Validate and normalise a list of obstacle specs (see ``docs/scenarios.md``).

    Each spec is ``{id: uint32, radius: m > 0, motion: {type: ..., ...}}``; ids are unique.
    Returns new dicts with floats, tuples and radians (``heading_rad``, ``start_angle_rad``).

    Raises:
        ConfigError: naming the key path (``obstacles[2].motion.speed``) and the value.

    """
    if isinstance(specs, (str, bytes, Mapping)) or not isinstance(specs, Sequence):
        raise _fail(path, 'expected a list of obstacles', specs)
    out = []
    seen: dict[int, int] = {}
    for i, spec in enumerate(specs):
        p = f'{path}[{i}]'
        spec = _mapping(spec, p)
        _check_keys(spec, p, ('id', 'radius', 'motion'), ())
        oid = spec['id']
        if isinstance(oid, bool) or not isinstance(oid, int) or not 0 <= oid <= _UINT32_MAX:
            raise _fail(f'{p}.id', f'expected an integer in [0, {_UINT32_MAX}]', oid)
        if oid in seen:
            raise _fail(f'{p}.id', f'duplicates the id of {path}[{seen[oid]}]', oid)
        seen[oid] = i
        out.append(
            {
                'id': int(oid),
                'radius': _number(spec['radius'], f'{p}.radius', low=0.0, low_open=True),
                'motion': _validate_motion(spec['motion'], f'{p}.motion'),
            }
        )
    return out


# --------------------------------------------------------------------------------------------
# the other blocks


def _pose(value: Any, path: str) -> NDArray[np.float64]:
    d = _mapping(value, path)
    _check_keys(d, path, ('x', 'y'), ('theta_deg', 'theta_rad'))
    theta = _angle(d, 'theta', path) if _angle_keys(d, 'theta') else 0.0
    arr = np.array([_number(d['x'], f'{path}.x'), _number(d['y'], f'{path}.y'), theta])
    arr.setflags(write=False)
    return arr


def _workspace(value: Any, path: str) -> tuple[float, float, float, float] | None:
    if value is None:
        return None
    d = _mapping(value, path)
    keys = ('x_min', 'x_max', 'y_min', 'y_max')
    _check_keys(d, path, keys, ())
    ws = tuple(_number(d[k], f'{path}.{k}') for k in keys)
    if ws[1] <= ws[0]:
        raise _fail(f'{path}.x_max', f'must be > x_min = {ws[0]:g}', d['x_max'])
    if ws[3] <= ws[2]:
        raise _fail(f'{path}.y_max', f'must be > y_min = {ws[2]:g}', d['y_max'])
    return ws  # type: ignore[return-value]


def _goal_tolerance(value: Any, path: str) -> dict[str, float]:
    if value is None:
        return dict(DEFAULT_GOAL_TOLERANCE)
    d = _mapping(value, path)
    _check_keys(d, path, (), ('position_m', 'heading_deg', 'heading_rad'))
    out = dict(DEFAULT_GOAL_TOLERANCE)
    if 'position_m' in d:
        out['position_m'] = _number(d['position_m'], f'{path}.position_m', 0.0, low_open=True)
    if _angle_keys(d, 'heading'):
        out['heading_rad'] = _angle(d, 'heading', path)
        if not 0.0 < out['heading_rad'] <= math.pi:
            key = _angle_keys(d, 'heading').pop()
            raise _fail(f'{path}.{key}', 'must be in (0, 180 deg]', d[key])
    return out


def _disturbance(value: Any, path: str) -> dict:
    """Structural check, then ``ppc_ros.plant.disturbance.disturbance_from_spec``."""
    if value is None:
        return {'profile': 'paper'}
    d = dict(_mapping(value, path))
    profile = d.get('profile')
    if profile not in DISTURBANCE_PROFILES:
        allowed = ', '.join(DISTURBANCE_PROFILES)
        raise _fail(f'{path}.profile', f'expected one of {allowed}', profile)
    _check_finite_tree(d, path)
    from ppc_ros.plant.disturbance import disturbance_from_spec

    try:
        disturbance_from_spec(dict(d))
    except ValueError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(path) else f'{path}: {text}') from None
    return d


def _overrides(value: Any, path: str, module: str, cls: str) -> dict:
    """Settings overrides: finite values, then ``<cls>.from_dict`` when it can be imported."""
    if value is None:
        return {}
    d = dict(_mapping(value, path))
    _check_finite_tree(d, path)
    try:
        settings_cls = getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError):
        return d
    try:
        settings_cls.from_dict(dict(d))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'{path}: {exc}') from None
    return d


def _plant(value: Any, path: str) -> dict:
    """The plant section: initial velocity, vehicle parameters, velocity-base limits.

    ``{initial_velocity: [v m/s, ω rad/s], params: {VehicleParams field: value},
    velocity_base: {VelocityBaseSettings field: value}}`` (the last for ``sim.base: velocity``).
    """
    if value is None:
        return {}
    d = _mapping(value, path)
    _check_keys(d, path, (), ('initial_velocity', 'params', 'velocity_base'))
    out: dict[str, Any] = {}
    if 'initial_velocity' in d:
        out['initial_velocity'] = _vector(d['initial_velocity'], f'{path}.initial_velocity', 2)
    if 'params' in d:
        from ppc_ros.model import VehicleParams

        params = dict(_mapping(d['params'], f'{path}.params'))
        try:
            VehicleParams(**params)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f'{path}.params: {exc}') from None
        out['params'] = params
    if 'velocity_base' in d:
        from ppc_ros.plant.velocity_plant import VelocityBaseSettings

        base = dict(_mapping(d['velocity_base'], f'{path}.velocity_base'))
        try:
            VelocityBaseSettings.from_dict(base)
        except ValueError as exc:
            raise ConfigError(f'{path}.velocity_base: {exc}') from None
        out['velocity_base'] = base
    return out


def _destinations(value: Any, path: str) -> tuple[NDArray[np.float64], ...]:
    if value is None:
        return ()
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence) or not value:
        raise _fail(path, 'expected a non-empty list of poses', value)
    return tuple(_pose(p, f'{path}[{i}]') for i, p in enumerate(value))


def _map(value: Any, path: str, scenario_file: Path) -> Path | None:
    """Map file: absolute, relative to the scenario file, or a name in ``config/maps``."""
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise _fail(path, 'expected a file name', value)
    candidates = [Path(value)] if Path(value).is_absolute() else [
        scenario_file.parent / value,
        scenario_dir().parent / 'maps' / value,
    ]
    for c in candidates:
        if c.is_file():
            return c
    raise _fail(path, f'no such map file (looked in {", ".join(map(str, candidates))})', value)


def _check_inside(pose: NDArray, ws: tuple | None, radius: float, path: str) -> None:
    if ws is None:
        return
    x, y = float(pose[0]), float(pose[1])
    if not (ws[0] + radius <= x <= ws[1] - radius and ws[2] + radius <= y <= ws[3] - radius):
        raise _fail(
            path,
            f'robot (radius {radius:g} m) must lie inside the workspace x in [{ws[0]:g}, '
            f'{ws[1]:g}], y in [{ws[2]:g}, {ws[3]:g}]',
            (x, y),
        )


def initial_obstacle_position(spec: Mapping) -> tuple[float, float]:
    """Centre (x, y) in m at t = 0 of a *validated* obstacle spec, in closed form.

    The motion models of ``ppc_ros.obstacles`` start there: static/linear/weave at p0, arc
    at c + R(cos φ0, sin φ0), spline at its first waypoint (a = s·t = 0); a unit test checks
    this against every model's ``state(0)``. No spline is built, so loading stays cheap.
    """
    m = spec['motion']
    kind = m['type']
    if kind == 'static':
        return m['position']
    if kind in ('linear', 'weave'):
        return m['start']
    if kind == 'arc':
        phi = m['start_angle_rad']
        return (m['center'][0] + m['radius'] * math.cos(phi),
                m['center'][1] + m['radius'] * math.sin(phi))
    return m['waypoints'][0]  # spline


def _check_clear_of_obstacles(
    pose: NDArray, what: str, radius: float, obstacles: Sequence[dict], static_only: bool
) -> None:
    """The robot disc at ``pose`` must not overlap an obstacle disc at t = 0 (d < r + r_o).

    Touching (d = r + r_o) is allowed. ``static_only`` restricts the check to static
    obstacles (goals: a moving obstacle passing over the goal is legal).
    """
    x, y = float(pose[0]), float(pose[1])
    for i, spec in enumerate(obstacles):
        kind = spec['motion']['type']
        if static_only and kind != 'static':
            continue
        ox, oy = initial_obstacle_position(spec)
        dist = math.hypot(x - ox, y - oy)
        reach = radius + spec['radius']
        if dist < reach:
            label = 'static obstacle' if static_only else 'obstacle'
            when = '' if static_only else ' at t = 0'
            raise ConfigError(
                f'{what} ({x:g}, {y:g}) lies inside {label} {spec["id"]}{when} '
                f'(distance {dist:.3g} m < {reach:.3g} m = robot {radius:g} + obstacle '
                f'{spec["radius"]:g}; obstacles[{i}] is {kind}, centre ({ox:g}, {oy:g}))'
            )


# --------------------------------------------------------------------------------------------
# the scenario


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario (SI units, radians, world frame ``odom``).

    Immutable; compared and hashed by identity (its arrays and dicts have no total order).

    Attributes:
        name: scenario name (the file stem unless the file sets ``name``).
        path: the YAML file it came from.
        description: one-paragraph description.
        start: initial pose [x, y, θ] (m, m, rad), read-only array.
        goal: goal pose [x, y, θ] (m, m, rad), read-only array.
        robot_radius: robot disc radius for clearance (m).
        obstacles: validated obstacle specs for ``ppc_ros.obstacles.load_obstacles``.
        disturbance: spec for ``ppc_ros.plant.disturbance.disturbance_from_spec``.
        planner: PlannerSettings field overrides.
        planning: PlanningPolicy overrides by planner node parameter name (``odom_timeout``, ...).
        controller: ControllerSettings field overrides.
        plant: ``initial_velocity`` (v m/s, ω rad/s) and/or ``params`` (VehicleParams fields).
        time_limit_s: sim-time budget to reach the goal (s).
        workspace: (x_min, x_max, y_min, y_max) in m, or None for unbounded.
        goal_tolerance: ``{'position_m': m, 'heading_rad': rad}``.
        destinations: global planner's candidate goal poses (or empty); ``goal`` = the first.
        map: occupancy map file for the global planner, or None.
        route: RouteSettings field overrides of the mission's route (lookahead, corridor, ...).
        cost_layer: CostLayer field overrides of the mission's cost layer (margin, ...).

    """

    name: str
    path: Path
    description: str
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    robot_radius: float
    obstacles: list[dict]
    disturbance: dict
    planner: dict = field(default_factory=dict)
    planning: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    plant: dict = field(default_factory=dict)
    time_limit_s: float = 60.0
    workspace: tuple[float, float, float, float] | None = None
    goal_tolerance: dict = field(default_factory=lambda: dict(DEFAULT_GOAL_TOLERANCE))
    destinations: tuple[NDArray[np.float64], ...] = ()
    map: Path | None = None
    route: dict = field(default_factory=dict)
    cost_layer: dict = field(default_factory=dict)


def validate_scenario_dict(data: Any, name: str, path: Path | str = '<dict>') -> Scenario:
    """Validate a parsed scenario mapping; errors are prefixed with ``path``.

    Raises:
        ConfigError: ``"<path>: <key path>: <reason>, got <value>"``.

    """
    try:
        return _build(data, name, Path(path))
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None


def _build(data: Any, default_name: str, path: Path) -> Scenario:
    d = _mapping(data, '<top level>')
    _check_keys(d, '<top level>', _TOP_REQUIRED, _TOP_OPTIONAL)
    name = d.get('name', default_name)
    if not isinstance(name, str) or not name:
        raise _fail('name', 'expected a non-empty string', name)
    description = d.get('description', '')
    if not isinstance(description, str):
        raise _fail('description', 'expected a string', description)
    radius = _number(d.get('robot_radius', DEFAULT_ROBOT_RADIUS), 'robot_radius', 0.0, None, True)
    start = _pose(d['start'], 'start')
    destinations = _destinations(d.get('destinations'), 'destinations')
    if 'goal' not in d and not destinations:
        raise ConfigError('<top level>: missing required key(s) goal (or destinations)')
    goal = _pose(d['goal'], 'goal') if 'goal' in d else destinations[0]
    workspace = _workspace(d.get('workspace'), 'workspace')
    _check_inside(start, workspace, radius, 'start')
    _check_inside(goal, workspace, radius, 'goal')
    for i, dest in enumerate(destinations):
        _check_inside(dest, workspace, radius, f'destinations[{i}]')
    obstacles = validate_obstacles(d['obstacles'], 'obstacles')
    _check_clear_of_obstacles(start, 'start', radius, obstacles, static_only=False)
    if 'goal' in d:  # else the goal is destinations[0], checked below
        _check_clear_of_obstacles(goal, 'goal', radius, obstacles, static_only=True)
    for i, dest in enumerate(destinations):
        _check_clear_of_obstacles(dest, f'destinations[{i}]', radius, obstacles, True)
    return Scenario(
        name=name,
        path=path,
        description=description.strip(),
        start=start,
        goal=goal,
        robot_radius=radius,
        obstacles=obstacles,
        disturbance=_disturbance(d.get('disturbance'), 'disturbance'),
        planner=_overrides(d.get('planner'), 'planner', 'ppc_ros.planning', 'PlannerSettings'),
        planning=_overrides(d.get('planning'), 'planning', 'ppc_ros.planning_supervisor',
                            'PlanningPolicy'),
        controller=_overrides(
            d.get('controller'), 'controller', 'ppc_ros.control', 'ControllerSettings'
        ),
        plant=_plant(d.get('plant'), 'plant'),
        time_limit_s=_number(d['time_limit_s'], 'time_limit_s', 0.0, None, True),
        workspace=workspace,
        goal_tolerance=_goal_tolerance(d.get('goal_tolerance'), 'goal_tolerance'),
        destinations=destinations,
        map=_map(d.get('map'), 'map', path),
        route=_overrides(d.get('route'), 'route', 'ppc_ros.global_planning.route',
                         'RouteSettings'),
        cost_layer=_overrides(d.get('cost_layer'), 'cost_layer',
                              'ppc_ros.global_planning.costmap', 'CostLayer'),
    )


def scenario_path(name_or_path: str | Path) -> Path:
    """Resolve a shipped name (``paper_linear``) or a file path to the YAML file.

    Raises:
        ConfigError: the name is not shipped / the file does not exist.

    """
    text = str(name_or_path)
    looks_like_path = isinstance(name_or_path, Path) or '/' in text or text.endswith(
        ('.yaml', '.yml')
    )
    path = Path(text) if looks_like_path else scenario_dir() / f'{text}.yaml'
    if not path.is_file():
        if looks_like_path:
            raise ConfigError(f'scenario file {str(path)!r} does not exist')
        raise ConfigError(
            f'unknown scenario {text!r}; shipped: {", ".join(list_scenarios())} '
            '(or give a path to a .yaml file)'
        )
    return path


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by shipped name or YAML path (schema: docs/scenarios.md).

    Raises:
        ConfigError: naming the file, the key path and the value of the first problem.

    """
    path = scenario_path(name_or_path)
    return validate_scenario_dict(load_yaml(path), path.stem, path)


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios (``config/scenarios/*.yaml``), sorted."""
    return sorted(p.stem for p in scenario_dir().glob('*.yaml'))
