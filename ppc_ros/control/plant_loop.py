"""One plant + controller step with its per-step log, shared by the in-process loops (no ROS).

``ppc_ros.sim.simulate`` (planner, supervisor, obstacles around it) and
:func:`ppc_ros.control.closed_loop.run_tracking` (the tuner's fitness, a fixed reference)
run the same step k at t_k = k·Ts (docs/lockstep.md order):

1. :meth:`PlantLoop.observe`: log the plant state at t_k (row k) and hand it out;
2. the caller computes the command from that state and a reference sample;
3. :meth:`PlantLoop.actuate`: log the command and the reference it tracked (row k), then
   integrate the plant over [t_k, t_{k+1}) with it (slip, skid and τd inside the plant).

Rows of the log (:data:`STATE_ROWS`, :data:`COMMAND_ROWS`) are preallocated for the run's
longest length; reference rows stay NaN where the caller tracked none. State and command
rows are column views of one array each, filled per step by one copy of the plant's output
buffer and of the first six values of the ``ControlOutput`` (τ, û_c, M0·ẑ).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ppc_ros.plant import plant_kernels as _pk

__all__ = ['COMMAND_ROWS', 'STATE_ROWS', 'PlantLoop']

STATE_ROWS = {'pose': (_pk.OUT_POSE, 3), 'wheel_velocity': (_pk.OUT_OMEGA, 2),
              'body_twist': (_pk.OUT_TWIST, 3), 'applied_torque': (_pk.OUT_TAU, 2),
              'lumped_disturbance': (_pk.OUT_LUMPED, 2), 'slip': (_pk.OUT_SLIP, 3)}
"""Plant state at t_k (offset in the plant's output, width): pose (m, m, rad), Ω (m/s,
rad/s), body twist (m/s, m/s, rad/s), applied torque over [t_{k−1}, t_k) (N·m), lumped
disturbance (N, N·m), applied slip (η1, η2, μ) (m/s, rad/s, m/s)."""
COMMAND_ROWS = {'torque_cmd': 2, 'cmd_velocity': 2, 'disturbance_estimate': 2,
                'ref_pose': 3, 'ref_velocity': 2}
"""Command from the state at t_k: wheel torques (N·m), û_c (m/s, rad/s), ESO M0·ẑ (N, N·m),
and the reference sample it tracked, Xr (m, m, rad) and Ω_r (m/s, rad/s)."""


class PlantLoop:
    """A plant stepped at a fixed period by a controller's commands, logging every step.

    Args:
        plant: a ``ppc_ros.plant`` plant (``Plant`` or ``VelocityPlant``) already reset.
        period_s: control period Ts (s).
        steps: rows to allocate (the run's longest length).
        velocity_command: the plant takes the command û_c (a velocity base) instead of the
            wheel torques.
        torque_wire: (τR, τL) commanded → as the plant receives them (None: as computed).

    Attributes:
        log: name → (steps, n) array per row of :data:`STATE_ROWS`, :data:`COMMAND_ROWS`,
            plus ``saturated`` (steps,) bool.
        state: the plant state at t_k.
        k: the current step.

    """

    __slots__ = ('plant', 'period_s', 'log', 'state', 'k', '_command', '_wire', '_states',
                 '_commands', '_references', '_saturated')

    def __init__(self, plant, period_s: float, steps: int, velocity_command: bool = False,
                 torque_wire: Callable[[float, float], tuple[float, float]] | None = None
                 ) -> None:
        self.plant = plant
        self.period_s = float(period_s)
        self._states = np.zeros((steps, _pk.OUT_SIZE))
        # τ, û_c, M0·ẑ: the first 6 entries of ControlOutput.values, copied in one go
        self._commands = np.zeros((steps, 6))
        self._references = np.full((steps, 5), np.nan)  # Xr, Ω_r
        self._saturated = np.zeros(steps, dtype=bool)
        log: dict[str, NDArray] = {name: self._states[:, i:i + cols]
                                   for name, (i, cols) in STATE_ROWS.items()}
        log.update(torque_cmd=self._commands[:, 0:2], cmd_velocity=self._commands[:, 2:4],
                   disturbance_estimate=self._commands[:, 4:6],
                   ref_pose=self._references[:, 0:3], ref_velocity=self._references[:, 3:5],
                   saturated=self._saturated)
        self.log = log
        self.state = plant.state
        self.k = 0
        self._command = 'cmd_velocity' if velocity_command else 'torque'
        self._wire = torque_wire

    def observe(self):
        """Log the plant state at t_k in row k and return it (a ``PlantState``)."""
        s = self.state
        self._states[self.k] = s.values
        return s

    def actuate(self, control, ref_pose: NDArray | None = None,
                ref_velocity: NDArray | None = None):
        """Log the command ``control`` of row k's state, step the plant over [t_k, t_{k+1}).

        Args:
            control: the controller's output, a ``ppc_ros.control.ControlOutput`` (a
                ``TrackingStep``'s ``control``).
            ref_pose, ref_velocity: the reference sample tracked (None: the rows stay NaN).

        Returns:
            the plant state at t_{k+1} (now :attr:`state`; :attr:`k` is k + 1).

        """
        k = self.k
        values = control.values
        self._commands[k] = values[:6]
        if ref_pose is not None:
            refs = self._references[k]
            refs[:3] = ref_pose
            refs[3:] = ref_velocity
        self._saturated[k] = control.saturated
        if self._command == 'cmd_velocity':
            command = control.cmd_velocity
        elif self._wire is not None:
            command = self._wire(float(values[0]), float(values[1]))
        else:
            command = control.torque
        self.state = self.plant.step(command, self.period_s)
        self.k = k + 1
        return self.state
