"""Which reference the controller tracks, and what it does when its inputs go stale (no ROS).

The controller node and the in-process loop (``ppc_ros.sim``) both run exactly this per
control step, so the DDS graph and the in-process loop compute the same numbers:

1. pose X = [x, y, θ] with θ = ``geometry.quaternion_to_yaw`` of the odometry quaternion,
   Ω = ``model.wheel_rates_to_velocity`` of the joint rates (the wheel-derived velocity);
2. :meth:`TrackingSupervisor.step` at t_k: pick the reference (the latest plan; once it is
   older than ``reference_timeout``, the contingency: the same plan to its last stage, then
   a stop from that stage — or, with ``follow_stale_plan`` off, a stop at the current pose),
   sample it at t_k, call ``TrackingController.step``;
3. when the state (odometry/joint states) is older than the node's timeout the node calls
   :meth:`TrackingSupervisor.hold` instead: zero torque, and the controller is reset before
   it runs again (its observer state no longer describes the vehicle).
Details: docs/controller.md, "Code notes".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control.controller import ControlOutput
from ppc_ros.control.kernels import OUT_SIZE
from ppc_ros.control.reference import ReferenceTrajectory, stop_reference
from ppc_ros.geometry import ns_to_seconds, quaternion_to_yaw, seconds_to_ns, yaw_to_quaternion
from ppc_ros.settings import check, setting

# Watchdog states (reported in diagnostics).
TRACKING = 'tracking'
NO_REFERENCE = 'no_reference'
REFERENCE_STALE = 'reference_stale'  # stopping: no fresh plan, the stale one is used up
FOLLOWING_STALE = 'following_stale'  # no fresh plan: the last one is followed to its end
STATE_STALE = 'state_stale'


def reference_through_wire(plan: Any, t: float) -> ReferenceTrajectory:
    """The ReferenceTrajectory the controller node builds from ``plan`` published at t (s).

    Same floating-point values as the message's encode → decode: θ_i becomes
    quaternion_to_yaw(yaw_to_quaternion(θ_i)), and stage i, at t_i, comes back at
    ns_to_seconds(seconds_to_ns(t) + seconds_to_ns(t_i − t_0)) (integer-ns stamp and
    offsets, ``ppc_ros.conversions.reference``).
    """
    states = np.array(plan.states, dtype=np.float64)
    states[:, 2] = [quaternion_to_yaw(*yaw_to_quaternion(th)) for th in states[:, 2].tolist()]
    t_ns = seconds_to_ns(t)
    stages = np.asarray(plan.times, dtype=np.float64).tolist()  # Python floats, as encoded
    times = np.array([ns_to_seconds(t_ns + seconds_to_ns(ti - stages[0])) for ti in stages])
    return ReferenceTrajectory(
        ns_to_seconds(t_ns),
        times,
        states,
        np.asarray(plan.velocities, dtype=np.float64),
        np.asarray(plan.accelerations, dtype=np.float64),
    )


@dataclass(frozen=True)
class SupervisorSettings:
    """Watchdog settings of the tracking supervisor (the controller node's parameters).

    Each field is declared once below; docs/system.md, "When plans stop coming", explains
    the contingency.
    """

    reference_timeout: float = setting(0.3, 'a plan older than this (sim time) is stale: the '
                                       'contingency (follow_stale_plan) takes over', unit='s',
                                       low=1e-3, high=60.0)
    brake_accel_v: float = setting(3.0, 'deceleration of the stop reference', unit='m/s^2',
                                   low=1e-3, high=100.0)
    brake_accel_omega: float = setting(math.radians(45.0), 'yaw deceleration of the stop '
                                       'reference', unit='rad/s^2', low=1e-3, high=100.0)
    follow_stale_plan: bool = setting(True, 'a stale plan is followed to its last stage, then '
                                      'a stop from there; false: a stop at the current pose')

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True, slots=True)
class TrackingStep:
    """One control step's result.

    Attributes:
        t: time of the step (s).
        control: the controller's output (a ``ControlOutput``; zeros in a hold); the
            properties ``torque``, ``cmd_velocity``, ``disturbance_estimate``,
            ``velocity_error`` and ``saturated`` are its values.
        watchdog: TRACKING / FOLLOWING_STALE / NO_REFERENCE / REFERENCE_STALE /
            STATE_STALE.
        reference_age_s: t − plan time of the tracked plan (s; inf without one).
        ref_pose: (3,) the reference sample tracked, Xr = (x, y, θ) (m, m, rad); None in a
            hold (no controller step).
        ref_velocity: (2,) its Ω_r = (v_r, ω_r) (m/s, rad/s); None in a hold.

    """

    t: float
    control: ControlOutput
    watchdog: str
    reference_age_s: float
    ref_pose: NDArray[np.float64] | None = None
    ref_velocity: NDArray[np.float64] | None = None

    @property
    def torque(self) -> NDArray[np.float64]:
        """(2,) saturated wheel torques (τR, τL) (N·m)."""
        return self.control.torque

    @property
    def cmd_velocity(self) -> NDArray[np.float64]:
        """(2,) EPKC command û_c (m/s, rad/s)."""
        return self.control.cmd_velocity

    @property
    def disturbance_estimate(self) -> NDArray[np.float64]:
        """(2,) ESO estimate as a body wrench (N, N·m)."""
        return self.control.disturbance_estimate

    @property
    def velocity_error(self) -> NDArray[np.float64]:
        """(2,) Ω − û_c (m/s, rad/s)."""
        return self.control.velocity_error

    @property
    def saturated(self) -> bool:
        """A wheel torque hit its limit."""
        return self.control.saturated


class TrackingSupervisor:
    """Chooses the reference, applies the watchdogs and runs the tracking controller.

    Args:
        controller: a ``ppc_ros.control.TrackingController`` (or anything with its
            ``step``/``reset``, whose step returns a ``ControlOutput``).
        settings: watchdog settings.

    """

    def __init__(self, controller: Any, settings: SupervisorSettings | None = None) -> None:
        self.controller = controller
        self.settings = settings or SupervisorSettings()
        self._reference: ReferenceTrajectory | None = None
        self._reference_t0 = -math.inf
        self._stop: ReferenceTrajectory | None = None
        self._needs_reset = False

    @property
    def reference(self) -> ReferenceTrajectory | None:
        """The latest plan received (None before the first)."""
        return self._reference

    def reset(self) -> None:
        """Forget the reference and the controller state."""
        self._reference = None
        self._reference_t0 = -math.inf
        self._stop = None
        self._needs_reset = False
        self.controller.reset()

    def set_reference(self, reference: ReferenceTrajectory) -> bool:
        """Take a new plan unless it is older than the one held; return whether it was taken."""
        t0 = float(reference.times[0])
        if t0 < self._reference_t0:
            return False
        self._reference = reference
        self._reference_t0 = t0
        return True

    def reference_age(self, t: float) -> float:
        """Age t − plan time of the latest plan (s); inf without one."""
        return math.inf if self._reference is None else t - self._reference_t0

    def step(self, t: float, pose: ArrayLike, wheel_velocity: ArrayLike) -> TrackingStep:
        """One control step at t (s) from pose [x, y, θ] and wheel-derived Ω = [v, ω].

        The plan is tracked while its age ≤ ``reference_timeout``. Then, until a fresh plan
        arrives: with ``follow_stale_plan`` the same plan up to its last stage, then a stop
        from that stage's pose and velocity; otherwise (or without any plan) a stop from the
        pose and Ω of the moment it went stale. Stops are ``stop_reference`` within the
        braking limits, made once.
        """
        pose = np.asarray(pose, dtype=np.float64)
        omega = np.asarray(wheel_velocity, dtype=np.float64)
        if self._needs_reset:
            self.controller.reset()
            self._needs_reset = False
        age = self.reference_age(t)
        s = self.settings
        plan = self._reference
        if age <= s.reference_timeout:
            self._stop = None
            ref = plan
            watchdog = TRACKING
        elif plan is not None and s.follow_stale_plan and t <= plan.end_time:
            ref = plan
            watchdog = FOLLOWING_STALE
        else:
            if self._stop is None:
                if plan is not None and s.follow_stale_plan:
                    end = plan.end_time  # stop from the plan's last stage, where it left off
                    self._stop = stop_reference(plan.states[-1], plan.velocities[-1],
                                                s.brake_accel_v, s.brake_accel_omega, end)
                else:
                    self._stop = stop_reference(pose, omega, s.brake_accel_v,
                                                s.brake_accel_omega, t)
            ref = self._stop
            watchdog = NO_REFERENCE if plan is None else REFERENCE_STALE
        ref_pose, ref_vel, ref_acc = ref.sample(t)
        out = self.controller.step(pose, omega, ref_pose, ref_vel, ref_acc)
        return TrackingStep(t, out, watchdog, age, ref_pose, ref_vel)

    def hold(self, t: float) -> TrackingStep:
        """State stale at t (s): zero torque; the controller is reset before its next step."""
        self._needs_reset = True
        self._stop = None
        return TrackingStep(t, ControlOutput(np.zeros(OUT_SIZE)), STATE_STALE,
                            self.reference_age(t))
