"""Our arrays → Foxglove messages (``foxglove.messages``) and JSON plot samples; no ROS.

Every function is pure: arrays in SI units (m, rad, s, N·m) and integer-ns stamps in, one
Foxglove message or JSON-ready dict out. Frames are REP-105 names (``odom`` world, ``base_link``
body); the scene lies in the z = 0 plane (2-D vehicle), shapes get a small height so that a
3-D view shows them. Colours are RGBA in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CylinderPrimitive,
    FrameTransform,
    Grid,
    LinePrimitive,
    LinePrimitiveLineType,
    PackedElementField,
    PackedElementFieldNumericType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    Timestamp,
    Vector2,
    Vector3,
)
from numpy.typing import ArrayLike

from ppc_ros.geometry import yaw_to_quaternion

__all__ = [
    'CIRCLE_POINTS',
    'footprint_scene',
    'map_grid',
    'obstacle_scene',
    'path_scene',
    'robot_transform',
    'solver_sample',
    'diagnostics_sample',
    'timestamp',
    'torque_sample',
    'twist_sample',
    'velocity_sample',
    'wrench_sample',
]

_NS = 1_000_000_000
CIRCLE_POINTS = 32  # vertices of a drawn circle (LINE_LOOP)
ROBOT_COLOR = (0.1, 0.45, 0.9, 0.5)
OBSTACLE_COLOR = (0.85, 0.15, 0.1, 0.6)
TRACK_COLOR = (0.85, 0.15, 0.1, 1.0)
PLAN_COLOR = (0.1, 0.75, 0.2, 1.0)
GLOBAL_PATH_COLOR = (0.6, 0.3, 0.8, 1.0)
SHAPE_HEIGHT = 0.2  # m, height of robot and obstacle cylinders
LINE_Z = 0.02  # m, paths drawn just above the ground and the map


def timestamp(t_ns: int) -> Timestamp:
    """Foxglove Timestamp of integer nanoseconds ``t_ns`` ≥ 0."""
    t_ns = int(t_ns)
    return Timestamp(sec=t_ns // _NS, nsec=t_ns % _NS)


def _color(rgba: Sequence[float]) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> Pose:
    qx, qy, qz, qw = yaw_to_quaternion(float(yaw))
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)),
                orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _circle(x: float, y: float, radius: float, z: float = LINE_Z) -> list[Point3]:
    a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS, endpoint=False)
    return [Point3(x=float(x + radius * math.cos(v)), y=float(y + radius * math.sin(v)),
                   z=float(z)) for v in a]


def _line(points: Sequence[Point3], rgba: Sequence[float], loop: bool = False,
          thickness: float = 0.03) -> LinePrimitive:
    kind = LinePrimitiveLineType.LineLoop if loop else LinePrimitiveLineType.LineStrip
    return LinePrimitive(type=kind, pose=_pose(), thickness=thickness, points=list(points),
                         color=_color(rgba))


def _replace_all(t_ns: int, entities: list[SceneEntity]) -> SceneUpdate:
    """A SceneUpdate that deletes every entity of its topic, then adds ``entities``."""
    return SceneUpdate(
        deletions=[SceneEntityDeletion(timestamp=timestamp(t_ns),
                                       type=SceneEntityDeletionType.All)],
        entities=entities)


def robot_transform(t_ns: int, pose: ArrayLike, parent: str = 'odom',
                    child: str = 'base_link') -> FrameTransform:
    """Transform ``parent`` → ``child`` of the planar pose (x, y, θ) (m, m, rad) at ``t_ns``."""
    x, y, th = (float(v) for v in np.asarray(pose, dtype=float)[:3])
    qx, qy, qz, qw = yaw_to_quaternion(th)
    return FrameTransform(timestamp=timestamp(t_ns), parent_frame_id=parent,
                          child_frame_id=child, translation=Vector3(x=x, y=y, z=0.0),
                          rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def footprint_scene(t_ns: int, radius: float, frame: str = 'base_link') -> SceneUpdate:
    """The robot in its own frame, frame-locked (it moves with ``frame``'s transform).

    The disc of ``radius`` (m) the planner keeps clear, its outline and a heading arrow (+x).
    """
    r = float(radius)
    entity = SceneEntity(
        timestamp=timestamp(t_ns), frame_id=frame, id='robot', frame_locked=True,
        cylinders=[CylinderPrimitive(pose=_pose(z=SHAPE_HEIGHT / 2),
                                     size=Vector3(x=2 * r, y=2 * r, z=SHAPE_HEIGHT),
                                     bottom_scale=1.0, top_scale=1.0,
                                     color=_color(ROBOT_COLOR))],
        lines=[_line(_circle(0.0, 0.0, r, SHAPE_HEIGHT + LINE_Z), ROBOT_COLOR[:3] + (1.0,),
                     loop=True)],
        arrows=[ArrowPrimitive(pose=_pose(z=SHAPE_HEIGHT + LINE_Z), shaft_length=0.8 * r,
                               shaft_diameter=0.05, head_length=0.4 * r, head_diameter=0.12,
                               color=_color(ROBOT_COLOR[:3] + (1.0,)))])
    return SceneUpdate(entities=[entity])


def obstacle_scene(t_ns: int, obstacles: ArrayLike, ids: ArrayLike, horizon_s: float,
                   stage_s: float = 0.1, frame: str = 'odom') -> SceneUpdate:
    """Obstacle discs and their predicted tracks at ``t_ns``, replacing the previous ones.

    ``obstacles`` (M, ≥ 5) [x, y, vx, vy, radius] (m, m/s). The track is the planner's
    constant-velocity prediction p + v·s at the stages s = 0, ``stage_s``, … ``horizon_s``
    (the plan's N·dt), ending in the disc outline at the horizon. Entity ids: ``obstacle/<id>``.
    """
    obs = np.asarray(obstacles, dtype=float).reshape(-1, np.shape(obstacles)[-1] if
                                                     np.size(obstacles) else 5)
    s = np.append(np.arange(0.0, float(horizon_s), float(stage_s)), float(horizon_s))
    stamp = timestamp(t_ns)
    entities = []
    for (x, y, vx, vy, r), k in zip(obs[:, :5].tolist(), np.asarray(ids).tolist(), strict=True):
        track = [Point3(x=x + vx * v, y=y + vy * v, z=LINE_Z) for v in s.tolist()]
        end = (x + vx * s[-1], y + vy * s[-1])
        entities.append(SceneEntity(
            timestamp=stamp, frame_id=frame, id=f'obstacle/{int(k)}',
            cylinders=[CylinderPrimitive(pose=_pose(x, y, SHAPE_HEIGHT / 2),
                                         size=Vector3(x=2 * r, y=2 * r, z=SHAPE_HEIGHT),
                                         bottom_scale=1.0, top_scale=1.0,
                                         color=_color(OBSTACLE_COLOR))],
            lines=[_line(track, TRACK_COLOR),
                   _line(_circle(*end, r), TRACK_COLOR, loop=True, thickness=0.015)]))
    return _replace_all(t_ns, entities)


def path_scene(t_ns: int, xy: ArrayLike, entity_id: str, rgba: Sequence[float] = PLAN_COLOR,
               frame: str = 'odom') -> SceneUpdate:
    """A polyline through ``xy`` (n, ≥ 2) m in ``frame`` (a plan or a route), replacing the last."""
    pts = np.asarray(xy, dtype=float).reshape(-1, np.shape(xy)[-1] if np.size(xy) else 2)
    line = _line([Point3(x=x, y=y, z=LINE_Z) for x, y in pts[:, :2].tolist()], rgba)
    entity = SceneEntity(timestamp=timestamp(t_ns), frame_id=frame, id=entity_id,
                         lines=[line] if pts.shape[0] >= 2 else [])
    return _replace_all(t_ns, [entity])


def map_grid(t_ns: int, occupancy: ArrayLike, resolution: float, origin: Sequence[float],
             frame: str = 'odom') -> Grid:
    """Occupancy grid (H, W) int8 → Foxglove Grid with one int8 field ``occupancy``.

    Cells 0 free, 100 occupied, −1 unknown, row 0 = lowest y (``OccupancyMap``'s layout), of
    ``resolution`` m; the grid's corner cell (0, 0) at ``origin`` (x, y) m.
    """
    occ = np.ascontiguousarray(occupancy, dtype=np.int8)
    if occ.ndim != 2:
        raise ValueError(f'occupancy: expected (H, W), got shape {occ.shape}')
    h, w = occ.shape
    res = float(resolution)
    return Grid(timestamp=timestamp(t_ns), frame_id=frame,
                pose=_pose(float(origin[0]), float(origin[1])), column_count=int(w),
                cell_size=Vector2(x=res, y=res), row_stride=int(w), cell_stride=1,
                fields=[PackedElementField(name='occupancy', offset=0,
                                           type=PackedElementFieldNumericType.Int8)],
                data=occ.tobytes())


# --- JSON plot samples: "t" is the sim time (s) of the sample --------------------------------

def velocity_sample(t_ns: int, twist: ArrayLike) -> dict[str, float]:
    """Body twist (vx, vy, ωz) (m/s, m/s, rad/s) → ``{t, vx, vy, wz}``."""
    vx, vy, wz = (float(v) for v in np.asarray(twist, dtype=float)[:3])
    return {'t': int(t_ns) / _NS, 'vx': vx, 'vy': vy, 'wz': wz}


def twist_sample(t_ns: int, v: float, omega: float) -> dict[str, float]:
    """Commanded (v, ω) (m/s, rad/s) → ``{t, v, omega}``."""
    return {'t': int(t_ns) / _NS, 'v': float(v), 'omega': float(omega)}


def torque_sample(t_ns: int, torques: ArrayLike) -> dict[str, float]:
    """Wheel torques (τR, τL) (N·m) → ``{t, right, left}``."""
    right, left = (float(v) for v in np.asarray(torques, dtype=float)[:2])
    return {'t': int(t_ns) / _NS, 'right': right, 'left': left}


def wrench_sample(t_ns: int, wrench: ArrayLike) -> dict[str, float]:
    """Body force and yaw torque (F, T) (N, N·m) → ``{t, force, torque}``."""
    f, tq = (float(v) for v in np.asarray(wrench, dtype=float)[:2])
    return {'t': int(t_ns) / _NS, 'force': f, 'torque': tq}


def _number(text: str | None) -> float | None:
    try:
        v = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def solver_sample(t_ns: int, values: Mapping[str, str]) -> dict[str, Any]:
    """The planner's diagnostic values → ``{t, solve_time_ms, iterations, residual, ...}``.

    Also ``status`` and ``solver_status``; ``solve_time_ms`` is None when no solve ran
    (braking or holding).
    """
    solved = values.get('solver_status', '') != 'not run'
    iterations = _number(values.get('iterations'))
    return {
        't': int(t_ns) / _NS,
        'solve_time_ms': _number(values.get('solve_time_ms')) if solved else None,
        'iterations': int(iterations) if iterations is not None else None,
        'residual': _number(values.get('residual')),
        'status': str(values.get('status', '')),
        'solver_status': str(values.get('solver_status', '')),
    }


def diagnostics_sample(t_ns: int, statuses: Sequence[tuple[int, str, Mapping[str, str]]]
                       ) -> dict[str, Any]:
    """A DiagnosticArray's (level, name, {key: value}) statuses → ``{t, statuses: [...]}``.

    Each status is ``{name, level, values}`` (level 0 OK, 1 WARN, 2 ERROR, 3 STALE).
    """
    return {'t': int(t_ns) / _NS,
            'statuses': [{'name': str(name), 'level': int(level), 'values': dict(values)}
                         for level, name, values in statuses]}
