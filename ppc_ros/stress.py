"""Random feasible scenarios for ``ppc-stress`` (docs/stress.md; no ROS imports).

:func:`generate_scenario` draws one scenario in the documented schema (docs/scenarios.md)
from a seed: start and goal anywhere in an area with random headings, 1–8 obstacles with
``static`` / ``linear`` / ``arc`` / ``weave`` / ``spline`` motions placed across the route,
one of the ``paper`` / ``pwl`` / ``constant`` / ``none`` disturbance profiles and the paper's
horizon (N = 14 static-only, 19 with moving obstacles). The same seed and settings give the
same mapping (and YAML text, :func:`scenario_yaml`).

Details: docs/stress.md, "Code notes".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numba
import numpy as np
import yaml
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError
from ppc_ros.geometry import wrap_angle
from ppc_ros.settings import check, setting

__all__ = [
    'GENERATOR_VERSION',
    'ROBOT_V_MAX',
    'Feasibility',
    'StressSettings',
    'check_feasibility',
    'generate_scenario',
    'motion_max_speed',
    'scenario_yaml',
]

GENERATOR_VERSION = 1
"""Bumped whenever a seed would draw a different scenario."""

ROBOT_V_MAX = 0.45  # m/s, the planner's |v| limit (config/planner.yaml)
ROBOT_RADIUS = 0.3  # m, the scenario default
PAPER_HORIZONS = (14, 19)  # static-only, dynamic (paper §IV)
DISTURBANCES = ('paper', 'pwl', 'constant', 'none')
MOTIONS = ('static', 'linear', 'arc', 'weave', 'spline')

_WITNESS_DT = 0.1  # s, time step of the witness search
_CHECK_DT = 0.05  # s, time step of the start/goal clearance checks
_SETTLE_S = 10.0  # s left after the witness's final turn to park


@dataclass(frozen=True)
class StressSettings:
    """What :func:`generate_scenario` draws from (messages name the fields as they are).

    Each field is declared once (:mod:`ppc_ros.settings`); the table of docs/stress.md is
    generated from the declarations.
    """

    area: tuple[float, float, float, float] = setting(
        (0.0, 8.0, 0.0, 8.0), '(x_min, x_max, y_min, y_max) the start and goal positions lie in',
        unit='m', length=4)
    min_obstacles: int = setting(1, 'least obstacle count', low=1, high=20)
    max_obstacles: int = setting(8, 'largest obstacle count (>= min_obstacles)', low=1, high=20)
    horizons: tuple[int, ...] = setting((), "planner horizons to draw from; empty: the paper's "
                                        '(14 static-only, 19 dynamic)', low=1, high=200,
                                        length=0, integer=True)
    min_distance: float = setting(0.5, 'least start-goal distance', unit='m', low=0.0,
                                  low_open=True)
    static_only_probability: float = setting(0.2, 'share of scenarios with static obstacles '
                                             'only', low=0.0, high=1.0)
    workspace_probability: float = setting(0.25, 'share of scenarios with a workspace (the area '
                                           'grown by workspace_pad)', low=0.0, high=1.0)
    workspace_pad: float = setting(1.0, 'workspace margin around the area (at least the robot '
                                   'radius)', unit='m', low=ROBOT_RADIUS)
    obstacle_speed_max: float = setting(0.36, "fastest obstacle's peak speed (below the robot's "
                                        'v_max)', unit='m/s', low=0.0, high=ROBOT_V_MAX,
                                        low_open=True, high_open=True)
    margin: float = setting(0.1, 'clearance beyond r_robot + r_obstacle of the start/goal checks '
                            'and the witness', unit='m', low=0.0, low_open=True)
    start_clear_s: float = setting(6.0, 'time the start disc stays clear of every obstacle',
                                   unit='s', low=0.0)
    witness_speed: float = setting(0.3, "the witness's |v| limit; a multiple of witness_accel "
                                   '* 0.1 s', unit='m/s', low=0.0, high=ROBOT_V_MAX,
                                   low_open=True)
    witness_accel: float = setting(1.0, "the witness's |a| limit", unit='m/s^2', low=0.0,
                                   low_open=True)
    witness_yaw_rate: float = setting(0.6, "the witness's |omega| limit", unit='rad/s', low=0.0,
                                      low_open=True)

    @staticmethod
    def label(name: str) -> str:
        """How messages name a field: by its name alone."""
        return name

    def __post_init__(self) -> None:
        check(self, label=self.label)
        area = self.area
        if area[1] <= area[0] or area[3] <= area[2]:
            raise ConfigError(f'area: need x_max > x_min and y_max > y_min, got {area!r}')
        if self.max_obstacles < self.min_obstacles:
            raise ConfigError(f'max_obstacles: must be >= min_obstacles = '
                              f'{self.min_obstacles}, got {self.max_obstacles!r}')
        levels = self.witness_speed / (self.witness_accel * _WITNESS_DT)
        if abs(levels - round(levels)) > 1e-9 or round(levels) < 1:
            raise ConfigError(f'witness_speed: must be a positive multiple of witness_accel·'
                              f'{_WITNESS_DT:g} s = {self.witness_accel * _WITNESS_DT:g}, '
                              f'got {self.witness_speed!r}')

    def to_dict(self) -> dict[str, Any]:
        """Plain-type dict (JSON/YAML friendly)."""
        d = asdict(self)
        d['area'] = list(self.area)
        d['horizons'] = list(self.horizons)
        return d


# --------------------------------------------------------------------------------------------
# helpers


def _r(x: float, nd: int = 3) -> float:
    """Round for the YAML (and use the rounded value in every check)."""
    return float(round(float(x), nd))


def motion_max_speed(motion: Mapping[str, Any]) -> float:
    """Largest |v| (m/s) of an obstacle motion spec (validated or as written).

    ``weave``: |v| = s·√(1 + (2πA/λ)²) at the crossings of its centre line; ``spline``: the
    peak of |v| of the ``ppc_ros.obstacles`` model, sampled every 5 mm of arc length (its
    arc-length parameterisation is not exact between sharp waypoints: |v| can exceed s);
    ``linear``, ``arc``: ``speed``; ``static``: 0.
    """
    kind = motion['type']
    if kind == 'static':
        return 0.0
    s = float(motion['speed'])
    if kind == 'weave':
        k = 2.0 * math.pi * float(motion['amplitude']) / float(motion['wavelength'])
        return s * math.sqrt(1.0 + k * k)
    if kind == 'spline' and s > 0.0:
        key = repr(motion)
        peak = _PEAK_CACHE.get(key)
        if peak is None:
            model = _obstacle_models([{'id': 0, 'radius': 1.0, 'motion': dict(motion)}])[0]
            times = np.arange(0.0, model.length / s + 1e-9, 0.005 / s)
            peak = float(max(math.hypot(*model.state(float(t))[2:4]) for t in times))
            if len(_PEAK_CACHE) > 4096:
                _PEAK_CACHE.clear()
            _PEAK_CACHE[key] = peak
        return peak
    return s


def _deg(motion: dict, key: str, value: float) -> None:
    motion[f'{key}_deg'] = _r(math.degrees(wrap_angle(value)), 2)


# --------------------------------------------------------------------------------------------
# drawing


def _draw_obstacle(rng: np.random.Generator, kind: str, oid: int, route: dict,
                   s: StressSettings) -> dict:
    """One obstacle spec that crosses the route near a random point at a plausible time."""
    p0, u_route, length = route['p0'], route['u'], route['length']
    n_route = np.array([-u_route[1], u_route[0]])
    frac = float(rng.uniform(0.15, 0.85))
    cross = p0 + frac * length * u_route + float(rng.normal(0.0, 0.35)) * n_route
    # when a robot at the witness speed passes there, spread ±60 %
    t_cross = (route['t_turn'] + frac * length / s.witness_speed) * float(rng.uniform(0.4, 1.6))
    radius = _r(rng.uniform(0.15, 0.35), 2)
    speed = float(rng.uniform(0.05, s.obstacle_speed_max))
    motion: dict[str, Any] = {'type': kind}
    if kind == 'static':
        off = float(rng.normal(0.0, 0.5))
        motion['position'] = [_r(cross[0] + off * n_route[0]), _r(cross[1] + off * n_route[1])]
    elif kind in ('linear', 'weave'):
        route_heading = math.atan2(u_route[1], u_route[0])
        heading = route_heading + float(rng.choice([-1.0, 1.0])) * float(
            rng.uniform(math.radians(30.0), math.radians(150.0)))
        if kind == 'weave':
            amplitude = _r(rng.uniform(0.1, 0.5), 2)
            wavelength = _r(rng.uniform(1.0, 3.0), 2)
            k = 2.0 * math.pi * amplitude / wavelength
            speed = speed / math.sqrt(1.0 + k * k)  # |v| max = the drawn speed
            motion.update(amplitude=amplitude, wavelength=wavelength)
        speed = math.floor(speed * 1000.0) / 1000.0
        u = np.array([math.cos(heading), math.sin(heading)])
        start = cross - speed * t_cross * u
        motion['start'] = [_r(start[0]), _r(start[1])]
        _deg(motion, 'heading', heading)
        motion['speed'] = speed
        # key order as documented
        order = ['type', 'start', 'heading_deg', 'speed', 'amplitude', 'wavelength']
        motion = {k: motion[k] for k in order if k in motion}
    elif kind == 'arc':
        circle = float(rng.uniform(0.6, 2.0))
        alpha = float(rng.uniform(-math.pi, math.pi))
        center = cross + circle * np.array([math.cos(alpha), math.sin(alpha)])
        motion['center'] = [_r(center[0]), _r(center[1])]
        motion['radius'] = _r(circle, 2)
        motion['speed'] = math.floor(speed * 1000.0) / 1000.0
        _deg(motion, 'start_angle', float(rng.uniform(-math.pi, math.pi)))
        motion['direction'] = str(rng.choice(['ccw', 'cw']))
    else:  # spline
        loop = bool(rng.random() < 0.5)
        n_pts = int(rng.integers(3, 6))
        pts: list[list[float]] = []
        while len(pts) < n_pts:
            q = cross + rng.uniform(-1.5, 1.5, size=2)
            q = [_r(q[0]), _r(q[1])]
            if all(math.dist(q, p) >= 0.4 for p in pts):
                pts.append(q)
        c = np.mean(pts, axis=0)
        if loop:  # a star-shaped ring: waypoints by angle about their centroid
            key = [math.atan2(q[1] - c[1], q[0] - c[0]) for q in pts]
        else:  # a meander: waypoints by progress along a random direction
            a = float(rng.uniform(-math.pi, math.pi))
            key = [q[0] * math.cos(a) + q[1] * math.sin(a) for q in pts]
        motion['waypoints'] = [q for _, q in sorted(zip(key, pts, strict=True))]
        motion['speed'] = math.floor(speed * 1000.0) / 1000.0
        motion['loop'] = loop
        peak = motion_max_speed(motion)
        if peak > 0.98 * s.obstacle_speed_max:  # |v| > speed where the spline bends hard
            motion['speed'] = math.floor(
                motion['speed'] * 0.98 * s.obstacle_speed_max / peak * 1000.0) / 1000.0
    return {'id': oid, 'radius': radius, 'motion': motion}


def _draw_disturbance(rng: np.random.Generator) -> dict:
    """One profile, magnitudes within the paper's (|η1|, |η2|, |μ| ≤ 0.03, |τd| ≤ 0.02)."""
    profile = str(rng.choice(DISTURBANCES))
    if profile == 'paper':
        return {'profile': 'paper', 'slip_amplitude': _r(rng.uniform(0.01, 0.03)),
                'slip_frequency': _r(rng.uniform(0.1, 0.4)),
                'torque_amplitude': _r(rng.uniform(0.0, 0.02)),
                'torque_frequency': _r(rng.uniform(0.2, 0.6))}
    if profile == 'pwl':
        period = _r(rng.uniform(20.0, 60.0), 1)
        times = [0.0, *sorted(_r(t, 1) for t in rng.uniform(0.5, period - 0.5, size=3)),
                 period]
        if len(set(times)) < len(times):
            return {'profile': 'pwl'}  # the documented defaults
        vals = {k: [_r(v) for v in rng.uniform(-0.03, 0.03, size=4)] for k in
                ('eta1', 'eta2', 'mu')}
        for k in vals:
            vals[k].append(vals[k][0])  # periodic: the cycle closes
        return {'profile': 'pwl', 'times': times, **vals, 'period': period}
    if profile == 'constant':
        return {'profile': 'constant', 'eta1': _r(rng.uniform(-0.03, 0.03)),
                'eta2': _r(rng.uniform(-0.03, 0.03)), 'mu': _r(rng.uniform(-0.03, 0.03)),
                'tau_d_r': _r(rng.uniform(-0.02, 0.02)),
                'tau_d_l': _r(rng.uniform(-0.02, 0.02))}
    return {'profile': 'none'}


def _time_limit(length: float) -> float:
    """3 × distance / v_max + 20 s, rounded up to a whole second."""
    return float(math.ceil(3.0 * length / ROBOT_V_MAX + 20.0))


def _draw(rng: np.random.Generator, seed: int, s: StressSettings, attempt: int) -> dict:
    x0, x1, y0, y1 = s.area
    while True:
        start = [_r(rng.uniform(x0, x1)), _r(rng.uniform(y0, y1))]
        goal = [_r(rng.uniform(x0, x1)), _r(rng.uniform(y0, y1))]
        if math.dist(start, goal) >= s.min_distance:
            break
    th0 = _r(rng.uniform(-180.0, 180.0), 1)
    th1 = _r(rng.uniform(-180.0, 180.0), 1)
    p0, p1 = np.array(start), np.array(goal)
    length = float(np.linalg.norm(p1 - p0))
    u = (p1 - p0) / length
    turn = abs(wrap_angle(math.atan2(u[1], u[0]) - math.radians(th0))) / s.witness_yaw_rate
    route = {'p0': p0, 'u': u, 'length': length, 't_turn': turn}
    static_only = bool(rng.random() < s.static_only_probability)
    count = int(rng.integers(s.min_obstacles, s.max_obstacles + 1))
    kinds = ['static'] * count if static_only else [str(k) for k in rng.choice(MOTIONS, count)]
    if not static_only and all(k == 'static' for k in kinds):
        kinds[0] = str(rng.choice(MOTIONS[1:]))
    time_limit = _time_limit(length)
    obstacles = []
    for kind in kinds:
        for _ in range(40):  # redraw an obstacle that violates the start/goal clearance
            ob = _draw_obstacle(rng, kind, len(obstacles) + 1, route, s)
            if not _obstacle_problems(ob, start, goal, time_limit, s):
                obstacles.append(ob)
                break
    if not obstacles:  # every draw hit the start or goal disc: a far static one
        far = p0 - 3.0 * u
        obstacles.append({'id': 1, 'radius': 0.2,
                          'motion': {'type': 'static', 'position': [_r(far[0]), _r(far[1])]}})
    dynamic = any(ob['motion']['type'] != 'static' for ob in obstacles)
    if s.horizons:
        horizon = int(rng.choice(list(s.horizons)))
    else:
        horizon = PAPER_HORIZONS[1] if dynamic else PAPER_HORIZONS[0]
    data: dict[str, Any] = {
        'name': f'stress-{seed}',
        'description': (f'ppc-stress generator v{GENERATOR_VERSION}, seed {seed}, attempt '
                        f'{attempt}'),
        'start': {'x': start[0], 'y': start[1], 'theta_deg': th0},
        'goal': {'x': goal[0], 'y': goal[1], 'theta_deg': th1},
        'robot_radius': ROBOT_RADIUS,
        'time_limit_s': time_limit,
    }
    if rng.random() < s.workspace_probability:
        pad = s.workspace_pad
        data['workspace'] = {'x_min': _r(x0 - pad), 'x_max': _r(x1 + pad),
                             'y_min': _r(y0 - pad), 'y_max': _r(y1 + pad)}
    data['obstacles'] = obstacles
    data['disturbance'] = _draw_disturbance(rng)
    data['planner'] = {'horizon': horizon}
    return data


def generate_scenario(seed: int, settings: StressSettings | None = None,
                      max_attempts: int = 200) -> dict:
    """The scenario mapping of ``seed`` (schema docs/scenarios.md), feasible by construction.

    Draws with ``numpy.random.default_rng(seed)`` until :func:`check_feasibility` passes;
    the description names the generator version, seed, attempt and witness.

    Raises:
        ConfigError: ``seed`` is not a non-negative integer.
        RuntimeError: no feasible draw in ``max_attempts`` (settings too tight).

    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f'seed: expected a non-negative integer, got {seed!r}')
    s = settings or StressSettings()
    rng = np.random.default_rng(int(seed))
    for attempt in range(1, max_attempts + 1):
        data = _draw(rng, int(seed), s, attempt)
        feas = check_feasibility(data, s)
        if feas.ok:
            w = feas.witness
            data['description'] += (f'; witness: {w["path"]} path, {w["length_m"]:.2f} m, '
                                    f'parked by {w["arrival_s"]:.1f} s')
            return data
    raise RuntimeError(f'seed {seed}: no feasible scenario in {max_attempts} draws')


def scenario_yaml(data: Mapping[str, Any]) -> str:
    """The YAML text of a scenario mapping (deterministic; lists in flow style)."""
    return yaml.safe_dump(dict(data), sort_keys=False, default_flow_style=None, width=100)


# --------------------------------------------------------------------------------------------
# feasibility


@dataclass
class Feasibility:
    """Result of :func:`check_feasibility`.

    Attributes:
        ok: every check passed.
        problems: what failed, one sentence each.
        max_obstacle_speed: fastest obstacle (m/s).
        start_clearance: least clearance (m, beyond r_robot + r_obstacle) at the start
            over [0, start_clear_s].
        goal_clearance: least clearance (m) at the goal over [0, time limit].
        witness: ``{'path', 'length_m', 'arrival_s'}`` of the witness found, or None.

    """

    ok: bool
    problems: list[str] = field(default_factory=list)
    max_obstacle_speed: float = 0.0
    start_clearance: float = math.inf
    goal_clearance: float = math.inf
    witness: dict | None = None


_MODEL_CACHE: dict[str, Any] = {}
_TRACK_CACHE: dict[tuple[int, float], NDArray] = {}
_PEAK_CACHE: dict[str, float] = {}


def _obstacle_models(specs: Sequence[dict]):
    """The ``ppc_ros.obstacles`` models of the specs, memoised by spec.

    A spline's set-up is the costly part, and the generator checks each obstacle several
    times; the models are pure functions of t, so sharing them is safe.
    """
    from ppc_ros.obstacles import load_obstacles
    from ppc_ros.scenario import validate_obstacles

    out = []
    for spec in specs:
        key = repr(spec)
        model = _MODEL_CACHE.get(key)
        if model is None:
            if len(_MODEL_CACHE) > 4096:
                _MODEL_CACHE.clear()
                _TRACK_CACHE.clear()
            model = _MODEL_CACHE[key] = load_obstacles(validate_obstacles([spec]))[0]
        out.append(model)
    return out


def _track(model, dt: float, n: int) -> NDArray:
    """(n, 2) positions of a (memoised) model at t = k·dt, k = 0 … n − 1, memoised."""
    key = (id(model), dt)
    have = _TRACK_CACHE.get(key)
    if have is None or len(have) < n:
        k0 = 0 if have is None else len(have)
        times = np.arange(0.0, n * dt - 0.5 * dt, dt)[k0:]  # the values np.arange gives
        tail = np.array([model.state(tk)[:2] for tk in times.tolist()]).reshape(-1, 2)
        have = tail if have is None else np.concatenate([have, tail])
        _TRACK_CACHE[key] = have
    return have[:n]


def _positions(models, dt: float, n: int) -> NDArray:
    """(n, M, 2) obstacle positions at t = k·dt."""
    if not models:
        return np.empty((n, 0, 2))
    return np.stack([_track(ob, dt, n) for ob in models], axis=1)


def _clearance(models, point, t0: float, t1: float, robot: float = ROBOT_RADIUS) -> float:
    """Least ‖p_obs − point‖ − r_obs − r_robot (m) over t = k·0.05 s ∈ [0, t1] (t0 = 0)."""
    if t1 < t0 or not models:
        return math.inf
    n = len(np.arange(t0, t1 + 0.5 * _CHECK_DT, _CHECK_DT))
    pos = _positions(models, _CHECK_DT, n)
    radii = np.array([ob.radius for ob in models])
    d = np.linalg.norm(pos - np.asarray(point, dtype=float)[None, None, :], axis=2)
    return float((d - radii[None, :] - robot).min())


def _obstacle_problems(spec: dict, start, goal, time_limit: float, s: StressSettings) -> list:
    """The per-obstacle checks (speed, start window, goal always) of one spec."""
    problems = []
    if motion_max_speed(spec['motion']) > s.obstacle_speed_max + 1e-9:
        problems.append('too fast')
    models = _obstacle_models([spec])
    if _clearance(models, start, 0.0, s.start_clear_s) < s.margin:
        problems.append('start')
    if _clearance(models, goal, 0.0, time_limit) < s.margin:
        problems.append('goal')
    return problems


def _candidate_paths(p0: NDArray, p1: NDArray, ds: float):
    """(name, points (n, 2), curvature (n,)): the straight line and quadratic Béziers."""
    length = float(np.linalg.norm(p1 - p0))
    n = max(int(round(length / ds)), 1)
    u = np.linspace(0.0, 1.0, n + 1)
    yield 'straight', p0 + u[:, None] * (p1 - p0)[None, :], np.zeros(n + 1)
    normal = np.array([-(p1 - p0)[1], (p1 - p0)[0]]) / length
    mid = 0.5 * (p0 + p1)
    for off in (0.8, -0.8, 1.6, -1.6, 2.6, -2.6):
        c = mid + off * normal
        fine = np.linspace(0.0, 1.0, 20 * (n + 1))
        b = ((1 - fine) ** 2)[:, None] * p0 + (2 * fine * (1 - fine))[:, None] * c + (
            fine ** 2)[:, None] * p1
        seg = np.linalg.norm(np.diff(b, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        m = max(int(round(arc[-1] / ds)), 1)
        target = np.linspace(0.0, arc[-1], m + 1)
        uu = np.interp(target, arc, fine)
        pts = ((1 - uu) ** 2)[:, None] * p0 + (2 * uu * (1 - uu))[:, None] * c + (
            uu ** 2)[:, None] * p1
        d1 = 2 * (1 - uu)[:, None] * (c - p0) + 2 * uu[:, None] * (p1 - c)
        d2 = 2 * (p1 - 2 * c + p0)
        cross = np.abs(d1[:, 0] * d2[1] - d1[:, 1] * d2[0])
        kappa = cross / np.maximum(np.linalg.norm(d1, axis=1), 1e-9) ** 3
        yield f'bezier{off:+.1f}', pts, kappa


@numba.njit(cache=True)
def _lattice(pts: NDArray, pos: NDArray, need2: NDArray, allowed: NDArray, levels: int,
             k0: int, k_end: int) -> int:
    """First step k ≤ k_end at which the path's end is reached at rest, or −1.

    State (speed level j, cell i): v = (j − levels)·dv, position i·ds with ds = dv·dt. From
    step k to k + 1 the level changes by at most one and the cell by the new level's
    shift; a state is kept if its speed is ``allowed`` there and the cell is clear of
    every obstacle (``pos[k + 1]``, ``need2`` = squared clearance radii, shape (M,)). The
    search starts at rest in cell 0 at step k0 and only visits the cells lo … hi the
    reachable set spans, widened by ``levels`` each step.
    """
    n = pts.shape[0]
    nl = 2 * levels + 1
    m = need2.shape[0]
    reach = np.zeros((nl, n), dtype=np.bool_)
    new = np.zeros((nl, n), dtype=np.bool_)
    clear = np.zeros(n, dtype=np.bool_)
    reach[levels, 0] = True
    lo = hi = 0
    for k in range(k0, k_end):
        nlo, nhi = max(lo - levels, 0), min(hi + levels, n - 1)
        for c in range(nlo, nhi + 1):
            ok = True
            for i in range(m):
                dx = pts[c, 0] - pos[k + 1, i, 0]
                dy = pts[c, 1] - pos[k + 1, i, 1]
                if not dx * dx + dy * dy >= need2[i]:
                    ok = False
                    break
            clear[c] = ok
        first = last = -1
        for c in range(nlo, nhi + 1):
            any_level = False
            for j in range(nl):
                src = c - (j - levels)
                v = False
                if clear[c] and allowed[j, c] and lo <= src <= hi:
                    v = (reach[j, src] or (j > 0 and reach[j - 1, src])
                         or (j < nl - 1 and reach[j + 1, src]))
                new[j, c] = v
                any_level = any_level or v
            if any_level:
                if first < 0:
                    first = c
                last = c
        if nhi == n - 1 and new[levels, n - 1]:
            return k + 1
        if first < 0:
            return -1
        reach, new = new, reach
        lo, hi = first, last
    return -1


def _witness(models, start, goal, deadline: float, workspace, s: StressSettings,
             robot: float = ROBOT_RADIUS):
    """Search a collision-free motion along each candidate path (docs/stress.md)."""
    dt = _WITNESS_DT
    dv = s.witness_accel * dt
    levels = int(round(s.witness_speed / dv))
    ds = dv * dt  # a cell per velocity level per step
    p0 = np.array(start[:2], dtype=float)
    p1 = np.array(goal[:2], dtype=float)
    radii = np.array([ob.radius for ob in models])
    need = radii + robot + s.margin
    times = np.arange(0.0, deadline + 1e-9, dt)
    if len(times) < 2:
        return None
    pos = _positions(models, dt, len(times))  # (K, M, 2)
    speeds = np.array([(j - levels) * dv for j in range(2 * levels + 1)])
    for name, pts, kappa in _candidate_paths(p0, p1, ds):
        if workspace is not None:
            x0, x1, y0, y1 = workspace
            r = robot
            if ((pts[:, 0] < x0 + r) | (pts[:, 0] > x1 - r) | (pts[:, 1] < y0 + r)
                    | (pts[:, 1] > y1 - r)).any():
                continue
        n = len(pts)
        d0 = pts[min(1, n - 1)] - pts[0]
        d1 = pts[-1] - pts[max(n - 2, 0)]
        turn0 = abs(wrap_angle(math.atan2(d0[1], d0[0]) - float(start[2]))) / s.witness_yaw_rate
        turn1 = abs(wrap_angle(float(goal[2]) - math.atan2(d1[1], d1[0]))) / s.witness_yaw_rate
        k_end = min(int(math.floor((deadline - turn1) / dt + 1e-9)), len(times) - 1)
        k0 = int(math.ceil(turn0 / dt - 1e-9))
        if k_end <= k0:
            continue
        need2 = np.ascontiguousarray(need * need)
        d0s = np.hypot(pos[: k0 + 1, :, 0] - pts[0, 0], pos[: k0 + 1, :, 1] - pts[0, 1])
        if (d0s < need[None, :]).any():
            continue  # the turn in place at the start is hit
        allowed = np.abs(speeds)[:, None] <= np.minimum(
            s.witness_speed, s.witness_yaw_rate / np.maximum(kappa, 1e-12))[None, :] + 1e-9
        hit = _lattice(np.ascontiguousarray(pts), pos, need2, allowed, levels, k0, k_end)
        if hit >= 0:
            arrival = hit * dt + turn1
            return {'path': name, 'length_m': float(ds * (len(pts) - 1)), 'arrival_s': arrival}
    return None


def check_feasibility(data: Mapping[str, Any], settings: StressSettings | None = None
                      ) -> Feasibility:
    """Check a scenario mapping against the generator's feasibility rules (docs/stress.md).

    The mapping is validated with ``ppc_ros.scenario.validate_scenario_dict`` first (a
    problem ``invalid: <message>`` when it fails). Checks: obstacle |v| ≤
    ``obstacle_speed_max``; start clearance over [0, start_clear_s] and goal clearance over
    [0, time_limit_s] ≥ ``margin``; a witness motion exists that parks by time_limit_s − 10 s.
    """
    from ppc_ros.scenario import validate_scenario_dict

    s = settings or StressSettings()
    try:
        sc = validate_scenario_dict(dict(data), str(data.get('name', 'stress')))
    except ConfigError as exc:
        return Feasibility(ok=False, problems=[f'invalid: {exc}'])
    models = _obstacle_models(data['obstacles'])
    out = Feasibility(ok=True)
    out.max_obstacle_speed = max((motion_max_speed(o['motion']) for o in data['obstacles']),
                                 default=0.0)
    if out.max_obstacle_speed > s.obstacle_speed_max + 1e-9:
        out.problems.append(f'an obstacle moves at {out.max_obstacle_speed:.3f} m/s > '
                            f'{s.obstacle_speed_max:g} m/s')
    robot = float(sc.robot_radius)
    out.start_clearance = _clearance(models, sc.start[:2], 0.0, s.start_clear_s, robot)
    if out.start_clearance < s.margin:
        out.problems.append(f'start clearance {out.start_clearance:.3f} m < {s.margin:g} m '
                            f'within {s.start_clear_s:g} s')
    out.goal_clearance = _clearance(models, sc.goal[:2], 0.0, float(sc.time_limit_s), robot)
    if out.goal_clearance < s.margin:
        out.problems.append(f'goal clearance {out.goal_clearance:.3f} m < {s.margin:g} m')
    if not out.problems:
        out.witness = _witness(models, sc.start, sc.goal, float(sc.time_limit_s) - _SETTLE_S,
                               sc.workspace, s, robot)
        if out.witness is None:
            out.problems.append('no witness motion along the candidate paths')
    out.ok = not out.problems
    return out
