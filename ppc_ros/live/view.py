"""The live view: Foxglove channels of one run, fed with arrays, served over WebSocket; no ROS.

:class:`LiveView` owns a ``foxglove.Context`` with the channels of :data:`CHANNELS` and, when
asked, a Foxglove WebSocket server on it (protocol ``foxglove.sdk.v1``, capability ``time``:
the server's time is the run's sim time, so the app's plots and 3-D view follow sim time).
Its methods take what ``ppc_ros.conversions.live`` decodes and log the messages
``ppc_ros.live.scene`` builds, with log time = the message stamp (sim ns).

Per-step samples are logged every ``divider``-th step; the robot's state and torques come
from ``/odom``/``/wheel_torque`` once seen, else from the ``/diagnostics``; the footprint, map
and route are re-logged to each new subscriber; a message is built only for a channel with a
sink. The rules in full: docs/reference.md, "Live view".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ppc_ros.errors import ConfigError
from ppc_ros.live import scene
from ppc_ros.settings import check, setting

__all__ = ['CHANNELS', 'JSON_FIELDS', 'LiveSettings', 'LiveView']

# Foxglove channel → (schema: a foxglove.messages class name, or 'json'; what it shows)
CHANNELS: dict[str, tuple[str, str]] = {
    '/live/tf': ('FrameTransform', 'odom → base_link (robot pose)'),
    '/live/robot': ('SceneUpdate', 'robot footprint (collision disc, heading) in base_link'),
    '/live/obstacles': ('SceneUpdate', 'obstacle discs and predicted tracks'),
    '/live/plan': ('SceneUpdate', "the planner's path (/reference_trajectory)"),
    '/live/global_plan': ('SceneUpdate', 'the global route (/global_plan)'),
    '/live/map': ('Grid', 'occupancy map (/map)'),
    '/live/velocity': ('json', 'body twist vx, vy (m/s), wz (rad/s)'),
    '/live/torque': ('json', 'wheel torques right, left (N·m)'),
    '/live/disturbance': ('json', 'true lumped disturbance force (N), torque (N·m)'),
    '/live/disturbance_estimate': ('json', 'ESO estimate force (N), torque (N·m)'),
    '/live/planner': ('json', 'solve_time_ms, iterations, residual, status, solver_status'),
    '/live/diagnostics': ('json', 'every /diagnostics status: name, level, values'),
}
_NUMBER = {'type': ['number', 'null']}
JSON_FIELDS: dict[str, dict[str, Any]] = {
    '/live/velocity': {'t': _NUMBER, 'vx': _NUMBER, 'vy': _NUMBER, 'wz': _NUMBER},
    '/live/torque': {'t': _NUMBER, 'right': _NUMBER, 'left': _NUMBER},
    '/live/disturbance': {'t': _NUMBER, 'force': _NUMBER, 'torque': _NUMBER},
    '/live/disturbance_estimate': {'t': _NUMBER, 'force': _NUMBER, 'torque': _NUMBER},
    '/live/planner': {'t': _NUMBER, 'solve_time_ms': _NUMBER, 'iterations': _NUMBER,
                      'residual': _NUMBER, 'status': {'type': 'string'},
                      'solver_status': {'type': 'string'}},
    '/live/diagnostics': {'t': _NUMBER, 'statuses': {'type': 'array', 'items': {
        'type': 'object', 'properties': {'name': {'type': 'string'},
                                         'level': {'type': 'integer'},
                                         'values': {'type': 'object'}}}}},
}
_LATCHED = ('/live/robot', '/live/map', '/live/global_plan')


class _ResendLatched:
    """Server listener: a new subscriber of a latched channel gets it at the next flush.

    Implements ``foxglove.websocket.ServerListener`` (a Protocol, so no foxglove import
    here): the server calls ``on_subscribe``/``on_unsubscribe`` from its thread; its other
    callbacks need capabilities the view does not offer (only ``Capability.Time``).
    """

    def __init__(self, resend: set[str]) -> None:
        self._resend = resend

    def on_subscribe(self, client, channel) -> None:
        """Queue ``channel``'s latched message for :meth:`LiveView.flush`."""
        if channel.topic in _LATCHED:
            self._resend.add(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        """Nothing to undo."""


@dataclass(frozen=True)
class LiveSettings:
    """What the live view draws and where it serves (the ``live`` node's parameters).

    Each field is declared once (:mod:`ppc_ros.settings`); the node's parameters of the
    same names are generated from these declarations.
    """

    host: str = setting('127.0.0.1', 'address the WebSocket server binds (127.0.0.1: this host '
                        'only; 0.0.0.0: every interface)', runtime=False)
    port: int = setting(8765, 'TCP port of the WebSocket server (0 = any free port)', low=0,
                        high=65535, runtime=False)
    robot_radius: float = setting(0.3, "radius of the drawn footprint (the planner's collision "
                                  'disc)', unit='m', low=1e-3, high=100.0, runtime=False)
    prediction_horizon: float = setting(1.9, "length of the obstacles' predicted tracks (the "
                                        "planner's N*dt)", unit='s', low=0.0, high=600.0,
                                        runtime=False)
    stage_period: float = setting(0.1, "spacing of the track points (the planner's dt)",
                                  unit='s', low=1e-3, high=10.0, runtime=False)
    divider: int = setting(5, 'per-step samples are shown at stamps t_k with k mod divider = 0',
                           low=1, high=100000, runtime=False)
    control_period: float = setting(0.01, 'the plant step Ts that numbers the stamps', unit='s',
                                    low=1e-4, high=10.0, runtime=False)
    odom_frame: str = setting('odom', 'world frame of the robot transform', runtime=False)
    base_frame: str = setting('base_link', 'body frame of the robot transform', runtime=False)

    def __post_init__(self) -> None:
        check(self)
        for name in ('host', 'odom_frame', 'base_frame'):
            if not getattr(self, name):
                raise ConfigError(f'LiveSettings.{name}: expected a non-empty string, got \'\'')


class LiveView:
    """The run's Foxglove channels; ``serve=True`` also starts the WebSocket server.

    Raises:
        ConfigError: the server could not start (e.g. the port is taken); names host and port.

    """

    def __init__(self, settings: LiveSettings | None = None, serve: bool = True) -> None:
        import foxglove
        from foxglove import channels

        self.settings = settings or LiveSettings()
        self.context = foxglove.Context()
        typed = {'FrameTransform': channels.FrameTransformChannel,
                 'SceneUpdate': channels.SceneUpdateChannel, 'Grid': channels.GridChannel}
        self.channels: dict[str, Any] = {}
        for topic, (kind, _) in CHANNELS.items():
            if kind == 'json':
                schema = {'type': 'object', 'properties': JSON_FIELDS[topic]}
                self.channels[topic] = foxglove.Channel(topic, schema=schema,
                                                        context=self.context)
            else:
                self.channels[topic] = typed[kind](topic, context=self.context)
        self.now_ns = -1  # newest stamp logged (the server's time)
        self._sent_ns = -1
        self._ts_ns = int(round(self.settings.control_period * 1e9))
        self._odom_seen = False
        self._torque_seen = False
        self._latched: dict[str, tuple[Any, int]] = {}
        self._resend: set[str] = set()
        self.server = None
        if serve:
            self.server = self._start_server(foxglove)

    def _start_server(self, foxglove):
        from foxglove.websocket import Capability

        s = self.settings
        try:
            return foxglove.start_server(name='ppc_ros', host=s.host, port=s.port,
                                         capabilities=[Capability.Time],
                                         server_listener=_ResendLatched(self._resend),
                                         context=self.context)
        except RuntimeError as exc:
            raise ConfigError(f'live view: cannot serve on {s.host}:{s.port}: {exc}') from None

    @property
    def port(self) -> int | None:
        """The server's TCP port (None without a server)."""
        return None if self.server is None else int(self.server.port)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.server is not None:
            self.server.stop()
            self.server = None

    # --- logging ---------------------------------------------------------------------------

    def _log(self, topic: str, t_ns: int, build: Callable[[], Any]) -> None:
        """Log ``build()`` at ``t_ns`` if ``topic`` has a sink (else build nothing)."""
        self.now_ns = max(self.now_ns, int(t_ns))
        channel = self.channels[topic]
        if channel.has_sinks():
            channel.log(build(), log_time=int(t_ns))

    def _latch(self, topic: str, t_ns: int, build: Callable[[], Any]) -> None:
        """Build, keep (for later subscribers) and log."""
        msg = build()
        self._latched[topic] = (msg, int(t_ns))
        self._log(topic, t_ns, lambda: msg)

    def _on_viewer_step(self, t_ns: int) -> bool:
        return (int(t_ns) // self._ts_ns) % self.settings.divider == 0 \
            and int(t_ns) % self._ts_ns == 0

    def flush(self) -> None:
        """Log the latched messages again for new subscribers; send the server time."""
        while self._resend:
            topic = self._resend.pop()
            if topic in self._latched:
                msg, t_ns = self._latched[topic]
                self.channels[topic].log(msg, log_time=t_ns)
        if self.server is not None and self.now_ns > self._sent_ns:
            self.server.broadcast_time(self.now_ns)
            self._sent_ns = self.now_ns

    def _robot(self, t_ns: int, pose: ArrayLike, twist: ArrayLike) -> None:
        s = self.settings
        if '/live/robot' not in self._latched:
            self._latch('/live/robot', t_ns,
                        lambda: scene.footprint_scene(t_ns, s.robot_radius, s.base_frame))
        self._log('/live/tf', t_ns,
                  lambda: scene.robot_transform(t_ns, pose, s.odom_frame, s.base_frame))
        self._log('/live/velocity', t_ns, lambda: scene.velocity_sample(t_ns, twist))

    def odometry(self, t_ns: int, pose: ArrayLike, twist: ArrayLike) -> None:
        """``/odom``: pose (x, y, θ) in odom, body twist (vx, vy, ωz)."""
        self._odom_seen = True
        if self._on_viewer_step(t_ns):
            self._robot(t_ns, pose, twist)

    def wheel_torque(self, t_ns: int, torques: ArrayLike) -> None:
        """``/wheel_torque`` as wheel torques (τR, τL) (N·m)."""
        self._torque_seen = True
        if self._on_viewer_step(t_ns):
            self._log('/live/torque', t_ns, lambda: scene.torque_sample(t_ns, torques))

    def disturbance(self, t_ns: int, wrench: ArrayLike, estimate: bool = False) -> None:
        """``/disturbance`` (true) or ``/disturbance_estimate`` (ESO): body (F, T)."""
        if self._on_viewer_step(t_ns):
            topic = '/live/disturbance_estimate' if estimate else '/live/disturbance'
            self._log(topic, t_ns, lambda: scene.wrench_sample(t_ns, wrench))

    def obstacles(self, t_ns: int, obstacles: ArrayLike, ids: ArrayLike,
                  frame: str = 'odom') -> None:
        """``/obstacles``: (M, 5) [x, y, vx, vy, radius] and their ids."""
        s = self.settings
        self._log('/live/obstacles', t_ns, lambda: scene.obstacle_scene(
            t_ns, obstacles, ids, s.prediction_horizon, s.stage_period, frame))

    def plan(self, t_ns: int, states: ArrayLike, frame: str = 'odom') -> None:
        """``/reference_trajectory``: the plan's stage poses (n, 3)."""
        self._log('/live/plan', t_ns,
                  lambda: scene.path_scene(t_ns, states, 'plan', scene.PLAN_COLOR, frame))

    def global_plan(self, t_ns: int, xy: ArrayLike, frame: str = 'odom') -> None:
        """``/global_plan``: the route's vertices (n, 2)."""
        self._latch('/live/global_plan', t_ns, lambda: scene.path_scene(
            t_ns, xy, 'global_plan', scene.GLOBAL_PATH_COLOR, frame))

    def occupancy_map(self, t_ns: int, occupancy: ArrayLike, resolution: float,
                      origin: Sequence[float], frame: str = 'odom') -> None:
        """``/map``: (H, W) int8 occupancy, cell size (m), origin (x, y) (m)."""
        self._latch('/live/map', t_ns,
                    lambda: scene.map_grid(t_ns, occupancy, resolution, origin, frame))

    def diagnostics(self, t_ns: int,
                    statuses: Sequence[tuple[int, str, Mapping[str, str]]]) -> None:
        """``/diagnostics``: every status as JSON, and the planner's solve.

        Also the plant's state and the controller's torques while no ``/odom`` /
        ``/wheel_torque`` was seen.
        """
        self._log('/live/diagnostics', t_ns, lambda: scene.diagnostics_sample(t_ns, statuses))
        for _, name, values in statuses:
            if name == 'planner':
                self._log('/live/planner', t_ns,
                          lambda values=values: scene.solver_sample(t_ns, values))
            elif name == 'plant' and not self._odom_seen:
                state = _floats(values, ('x', 'y', 'theta', 'vx', 'vy', 'wz'))
                if state is not None:
                    self._robot(t_ns, state[:3], state[3:])
            elif name == 'controller' and not self._torque_seen:
                tau = _floats(values, ('torque_r', 'torque_l'))
                if tau is not None:
                    self._log('/live/torque', t_ns,
                              lambda tau=tau: scene.torque_sample(t_ns, tau))


def _floats(values: Mapping[str, str], keys: Sequence[str]) -> np.ndarray | None:
    """The values of ``keys`` as finite floats, or None if one is missing or not a number."""
    try:
        out = np.array([float(values[k]) for k in keys])
    except (KeyError, ValueError):
        return None
    return out if np.isfinite(out).all() else None
