"""Obstacle motion models (SPEC §7): positions and exact velocities at any sim time t.

``state(t) -> (x, y, vx, vy, r)`` in ``odom`` (m, m/s, m), t in s since the scenario start;
velocities are the exact derivatives. p0 start, u = (cos ψ, sin ψ), n = (−sin ψ, cos ψ):

* ``static``:  p(t) = p0,  v = 0.
* ``linear``:  p(t) = p0 + s·t·u,  v = s·u  (also for t < 0).
* ``arc``:     φ(t) = φ0 + σ·(s/R)·t (σ = +1 ccw, −1 cw),  p = c + R(cos φ, sin φ),
  v = σ·s·(−sin φ, cos φ); constant speed s on a circle of radius R about c.
* ``weave``:   a = s·t (distance along the heading),  p = p0 + a·u + A·sin(k a)·n,
  v = s·u + A·k·s·cos(k a)·n with k = 2π/λ; ``s`` is the along-heading speed.
* ``spline``:  a C² cubic spline P(a) through the waypoints by arc length a, p = P(s·t).

Specs: :func:`ppc_ros.scenario.validate_obstacles` (docs/scenarios.md, "Code notes").
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

__all__ = [
    'ArcObstacle',
    'LinearObstacle',
    'Obstacle',
    'SplineObstacle',
    'StaticObstacle',
    'WeaveObstacle',
    'load_obstacles',
    'obstacle_array',
    'obstacle_from_spec',
    'obstacle_ids',
]

State = tuple[float, float, float, float, float]


class Obstacle(ABC):
    """A disc obstacle of radius ``radius`` (m) with integer ``id`` moving on a fixed model."""

    __slots__ = ('id', 'radius')

    def __init__(self, id: int, radius: float) -> None:
        if not (math.isfinite(radius) and radius > 0.0):
            raise ConfigError(f'obstacle {id}: radius must be a finite number > 0, got {radius!r}')
        self.id = int(id)
        self.radius = float(radius)

    @abstractmethod
    def state(self, t: float) -> State:
        """(x, y, vx, vy, r) at sim time t (s): m, m, m/s, m/s, m in ``odom``."""

    def __repr__(self) -> str:
        return f'{type(self).__name__}(id={self.id}, radius={self.radius})'


class StaticObstacle(Obstacle):
    """p(t) = p0, v = 0."""

    __slots__ = ('x', 'y')

    def __init__(self, id: int, radius: float, position: Sequence[float]) -> None:
        super().__init__(id, radius)
        self.x, self.y = float(position[0]), float(position[1])

    def state(self, t: float) -> State:
        """(x0, y0, 0, 0, r) for every t."""
        return self.x, self.y, 0.0, 0.0, self.radius


class LinearObstacle(Obstacle):
    """p(t) = p0 + s·t·(cos ψ, sin ψ) with heading ψ (rad) and speed s (m/s)."""

    __slots__ = ('x0', 'y0', 'vx', 'vy')

    def __init__(
        self, id: int, radius: float, start: Sequence[float], heading: float, speed: float
    ) -> None:
        super().__init__(id, radius)
        self.x0, self.y0 = float(start[0]), float(start[1])
        self.vx = speed * math.cos(heading)
        self.vy = speed * math.sin(heading)

    def state(self, t: float) -> State:
        """(x0 + vx·t, y0 + vy·t, vx, vy, r)."""
        return self.x0 + self.vx * t, self.y0 + self.vy * t, self.vx, self.vy, self.radius


class ArcObstacle(Obstacle):
    """Circle about c of radius R at speed s: φ = φ0 + σ(s/R)t, p = c + R(cos φ, sin φ)."""

    __slots__ = ('cx', 'cy', 'arc_radius', 'phi0', 'rate', 'sigma_speed')

    def __init__(
        self,
        id: int,
        radius: float,
        center: Sequence[float],
        arc_radius: float,
        speed: float,
        start_angle: float,
        direction: str = 'ccw',
    ) -> None:
        super().__init__(id, radius)
        if not arc_radius > 0.0:
            raise ConfigError(f'obstacle {id}: arc radius must be > 0, got {arc_radius!r}')
        sigma = {'ccw': 1.0, 'cw': -1.0}[direction]
        self.cx, self.cy = float(center[0]), float(center[1])
        self.arc_radius = float(arc_radius)
        self.phi0 = float(start_angle)
        self.rate = sigma * speed / arc_radius  # φ̇ (rad/s)
        self.sigma_speed = sigma * speed

    def state(self, t: float) -> State:
        """φ = φ0 + φ̇t: (c + R(cos φ, sin φ), σs(−sin φ, cos φ), r)."""
        phi = self.phi0 + self.rate * t
        c, s = math.cos(phi), math.sin(phi)
        R = self.arc_radius
        return (
            self.cx + R * c,
            self.cy + R * s,
            -self.sigma_speed * s,
            self.sigma_speed * c,
            self.radius,
        )


class WeaveObstacle(Obstacle):
    """Sinusoidal weave about a straight line: p = p0 + a·u + A sin(k a)·n, a = s·t."""

    __slots__ = ('x0', 'y0', 'ux', 'uy', 'speed', 'amplitude', 'k')

    def __init__(
        self,
        id: int,
        radius: float,
        start: Sequence[float],
        heading: float,
        speed: float,
        amplitude: float,
        wavelength: float,
    ) -> None:
        super().__init__(id, radius)
        if not wavelength > 0.0:
            raise ConfigError(f'obstacle {id}: wavelength must be > 0, got {wavelength!r}')
        self.x0, self.y0 = float(start[0]), float(start[1])
        self.ux, self.uy = math.cos(heading), math.sin(heading)
        self.speed = float(speed)
        self.amplitude = float(amplitude)
        self.k = 2.0 * math.pi / wavelength

    def state(self, t: float) -> State:
        """a = s·t: (p0 + a·u + A sin(ka)·n, s·u + A k s cos(ka)·n, r)."""
        a = self.speed * t
        ka = self.k * a
        lat = self.amplitude * math.sin(ka)
        dlat = self.amplitude * self.k * self.speed * math.cos(ka)
        ux, uy = self.ux, self.uy
        return (
            self.x0 + a * ux - lat * uy,
            self.y0 + a * uy + lat * ux,
            self.speed * ux - dlat * uy,
            self.speed * uy + dlat * ux,
            self.radius,
        )


# Gauss–Legendre rule used to integrate |c′(u)| for the arc length.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _arc_length_spline(points: NDArray[np.float64], loop: bool) -> CubicSpline:
    """Cubic spline through ``points`` re-parameterised by arc length (|P′| ≈ 1).

    Step 1: chord-length spline c(u). Step 2: arc length L(u) on a fine grid by 8-point
    Gauss–Legendre per sub-interval. Step 3: for samples a_i every ≤ 1 cm (and ≥ 32 per
    segment), solve L(u_i) = a_i by Newton from the table. Step 4: spline P through
    (a_i, c(u_i)) with unit end tangents (or periodic), so |P′(a)| − 1 is the interpolation
    error only, O(h⁴) in the sample spacing.
    """
    from scipy.interpolate import CubicSpline  # here: only spline obstacles pay its import

    pts = np.vstack([points, points[:1]]) if loop else points
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chord)])
    c = CubicSpline(u, pts, bc_type='periodic' if loop else 'not-a-knot')
    dc = c.derivative()

    sub = 64
    u_fine = np.concatenate([np.linspace(u[i], u[i + 1], sub + 1)[:-1] for i in range(len(chord))])
    u_fine = np.append(u_fine, u[-1])

    def integral(lo: NDArray, hi: NDArray) -> NDArray:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        nodes = mid[:, None] + half[:, None] * _GL_X[None, :]
        speed = np.linalg.norm(dc(nodes), axis=-1)
        return half * (speed @ _GL_W)

    speed_fine = np.linalg.norm(dc(u_fine), axis=-1)
    if speed_fine.min() < 1e-9 * max(1.0, float(u[-1])):
        raise ConfigError('spline waypoints produce a cusp (zero tangent); move the waypoints')
    s_fine = np.concatenate([[0.0], np.cumsum(integral(u_fine[:-1], u_fine[1:]))])
    total = float(s_fine[-1])

    n = max(int(math.ceil(total / 0.01)), 32 * len(chord), 4)
    a = np.linspace(0.0, total, n + 1)
    j = np.clip(np.searchsorted(s_fine, a, side='right') - 1, 0, len(u_fine) - 2)
    ui = np.interp(a, s_fine, u_fine)
    for _ in range(4):
        err = s_fine[j] + integral(u_fine[j], ui) - a
        ui = ui - err / np.linalg.norm(dc(ui), axis=-1)
    samples = c(ui)
    if loop:
        samples[-1] = samples[0]
        return CubicSpline(a, samples, bc_type='periodic')
    t0 = dc(u[0]) / np.linalg.norm(dc(u[0]))
    t1 = dc(u[-1]) / np.linalg.norm(dc(u[-1]))
    samples[0], samples[-1] = pts[0], pts[-1]
    return CubicSpline(a, samples, bc_type=((1, t0), (1, t1)))


class SplineObstacle(Obstacle):
    """Constant speed s along an arc-length-parameterised cubic spline through waypoints."""

    __slots__ = ('speed', 'loop', 'length', '_breaks', '_coef', '_first', '_last')

    def __init__(
        self,
        id: int,
        radius: float,
        waypoints: Sequence[Sequence[float]],
        speed: float,
        loop: bool = False,
    ) -> None:
        super().__init__(id, radius)
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < (3 if loop else 2):
            raise ConfigError(
                f'obstacle {id}: waypoints must be ≥ {3 if loop else 2} [x, y] points, '
                f'got shape {pts.shape}'
            )
        spline = _arc_length_spline(pts, bool(loop))
        self.speed = float(speed)
        self.loop = bool(loop)
        self.length = float(spline.x[-1])
        self._breaks = spline.x.tolist()
        # per segment (c3x, c2x, c1x, c0x, c3y, c2y, c1y, c0y): P = ((c3 h + c2) h + c1) h + c0
        cf = spline.c  # (4, segments, 2), highest power first
        self._coef = [
            tuple(cf[:, i, 0].tolist()) + tuple(cf[:, i, 1].tolist()) for i in range(cf.shape[1])
        ]
        p0, p1 = spline(0.0), spline(self.length)
        self._first = (float(p0[0]), float(p0[1]))
        self._last = (float(p1[0]), float(p1[1]))

    def state(self, t: float) -> State:
        """a = s·t (mod length with loop): (P(a), s·P′(a), r); held at the ends."""
        a = self.speed * t
        if self.loop:
            a %= self.length
        elif a <= 0.0:
            return self._first[0], self._first[1], 0.0, 0.0, self.radius
        elif a >= self.length:
            return self._last[0], self._last[1], 0.0, 0.0, self.radius
        seg = min(bisect_right(self._breaks, a) - 1, len(self._coef) - 1)
        h = a - self._breaks[seg]
        ax, bx, cx, dx, ay, by, cy, dy = self._coef[seg]
        s = self.speed
        return (
            ((ax * h + bx) * h + cx) * h + dx,
            ((ay * h + by) * h + cy) * h + dy,
            s * ((3.0 * ax * h + 2.0 * bx) * h + cx),
            s * ((3.0 * ay * h + 2.0 * by) * h + cy),
            self.radius,
        )


def obstacle_from_spec(spec: dict) -> Obstacle:
    """Build one obstacle from a *validated* spec (see :func:`load_obstacles`)."""
    m = spec['motion']
    oid, r = spec['id'], spec['radius']
    kind = m['type']
    if kind == 'static':
        return StaticObstacle(oid, r, m['position'])
    if kind == 'linear':
        return LinearObstacle(oid, r, m['start'], m['heading_rad'], m['speed'])
    if kind == 'arc':
        return ArcObstacle(
            oid, r, m['center'], m['radius'], m['speed'], m['start_angle_rad'], m['direction']
        )
    if kind == 'weave':
        return WeaveObstacle(
            oid, r, m['start'], m['heading_rad'], m['speed'], m['amplitude'], m['wavelength']
        )
    if kind == 'spline':
        return SplineObstacle(oid, r, m['waypoints'], m['speed'], m['loop'])
    raise ConfigError(f'obstacle {oid}: unknown motion type {kind!r}')


def load_obstacles(spec_list: Iterable[dict], path: str = 'obstacles') -> list[Obstacle]:
    """Build the motion models of *validated* obstacle specs.

    Args:
        spec_list: ``[{id, radius, motion: {type, ...}}, ...]`` as normalised by
            ``ppc_ros.scenario.validate_obstacles`` (``Scenario.obstacles``; radians keys).
        path: key path used in error messages.

    Raises:
        ConfigError: naming the key path (``obstacles[2].motion``): a model rejects its
            values, or the spec was not validated (a key of the normalised form is missing).

    """
    out = []
    for i, spec in enumerate(spec_list):
        try:
            out.append(obstacle_from_spec(spec))
        except ConfigError as exc:
            raise ConfigError(f'{path}[{i}].motion: {exc}') from None
        except (KeyError, TypeError) as exc:
            raise ConfigError(f'{path}[{i}]: not a validated obstacle spec ({exc!r}); '
                              'validate it with ppc_ros.scenario.validate_obstacles') from None
    return out


def obstacle_array(
    obstacles: Sequence[Obstacle], t: float, out: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """States of all obstacles at sim time t (s) as an (M, 5) array: x, y, vx, vy, r.

    Args:
        obstacles: the models (order = row order).
        t: sim time (s).
        out: optional preallocated (M, 5) float64 array to fill (no allocation).

    """
    if out is None:
        out = np.empty((len(obstacles), 5))
    for i, ob in enumerate(obstacles):
        out[i] = ob.state(t)
    return out


def obstacle_ids(obstacles: Sequence[Obstacle]) -> NDArray[np.uint32]:
    """Ids of the obstacles in row order, as the uint32 array the PointCloud2 carries."""
    return np.array([ob.id for ob in obstacles], dtype=np.uint32)
