"""In-process tracking loop: Plant.step + TrackingController.step at Ts, no planner, no ROS.

Step k (docs/lockstep.md order; the step :class:`~ppc_ros.control.plant_loop.PlantLoop` that
``ppc_ros.sim`` runs too): read the plant state at t_k, take the reference sample at t_k,
compute the torque, apply it over [t_k, t_k+1). The plant starts on the reference (pose and
velocity of its first stage). Used by the EP fitness (:mod:`ppc_ros.control.tuning`), the
tracking tests and ``bench/controller_bench.py``.

Error frames recorded per step (all e = reference − actual, heading wrapped):

* ``error_world``: Xr − X in ``odom`` (the paper's Fig. 4d x, y, θ).
* ``error_ref``: R(θr)ᵀ-rotated into the *reference robot's* frame: along-track,
  cross-track (left positive), heading — independent of where the path points.
* ``error_body``: e of eq. 18, in the actual robot's frame (what the EPKC sees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ppc_ros.control.controller import TrackingController
from ppc_ros.control.plant_loop import PlantLoop
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.control.settings import ControllerSettings
from ppc_ros.geometry import wrap_angles
from ppc_ros.model import VehicleParams

__all__ = ['TrackingRun', 'run_tracking', 'weighted_ise', 'tracking_stats']

#: A run stops (``diverged``) once the position error exceeds this (m).
DIVERGENCE_LIMIT_M = 5.0


@dataclass(frozen=True)
class TrackingRun:
    """Time series of one closed-loop tracking run (row k = control instant t_k).

    ``skid_estimate`` is the controller's μ̂ (m/s), ``skid_truth`` the plant's μ at t_k and
    ``skid_offset`` the (e1*, e3*) the EPKC regulated to (m, rad).
    """

    times: NDArray[np.float64]
    pose: NDArray[np.float64]
    ref_pose: NDArray[np.float64]
    wheel_velocity: NDArray[np.float64]
    ref_velocity: NDArray[np.float64]
    cmd_velocity: NDArray[np.float64]
    torque: NDArray[np.float64]
    applied_torque: NDArray[np.float64]
    disturbance_estimate: NDArray[np.float64]
    lumped_disturbance: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    error_world: NDArray[np.float64]
    error_ref: NDArray[np.float64]
    error_body: NDArray[np.float64]
    diverged: bool
    period: float
    skid_estimate: NDArray[np.float64]
    skid_offset: NDArray[np.float64]
    skid_truth: NDArray[np.float64]


def run_tracking(
    reference: ReferenceTrajectory,
    settings: ControllerSettings | None = None,
    nominal: VehicleParams | None = None,
    plant_params: VehicleParams | None = None,
    disturbance=None,
    duration: float | None = None,
    plant=None,
) -> TrackingRun:
    """Track ``reference`` from its first stage for ``duration`` s (default: to its end).

    Args:
        reference: the trajectory to track.
        settings: controller settings (default :class:`ControllerSettings`).
        nominal: the controller's nominal model (default ``VehicleParams()``).
        plant_params: the plant's true parameters (default ``VehicleParams()``).
        disturbance: plant disturbance (``None`` = the paper's profile; see
            ``ppc_ros.plant.plant.NO_DISTURBANCE``).
        duration: simulated time (s).
        plant: an existing ``ppc_ros.plant.plant.Plant`` to reuse (``plant_params`` and
            ``disturbance`` are then ignored); it is reset.

    """
    from ppc_ros.plant.plant import Plant

    controller = TrackingController(settings, nominal)
    ts = controller.settings.control_period
    if plant is None:
        plant = Plant(plant_params, disturbance)
    t0 = float(reference.times[0])
    if duration is None:
        duration = reference.end_time - t0
    n = max(1, int(round(duration / ts)))
    times = t0 + ts * np.arange(n)
    ref_pose, ref_vel, ref_acc = reference.sample_many(times)
    plant.reset(pose=ref_pose[0], velocity=ref_vel[0], t=t0)
    loop = PlantLoop(plant, ts, n)
    mu_hat = np.full(n, np.nan)
    offset = np.full((n, 2), np.nan)
    diverged = False
    limit2 = DIVERGENCE_LIMIT_M**2
    k_end = n
    log = loop.log
    for k in range(n):
        state = loop.observe()
        dx = ref_pose[k, 0] - state.pose[0]
        dy = ref_pose[k, 1] - state.pose[1]
        if not (dx * dx + dy * dy <= limit2):
            diverged = True
            k_end = k + 1
            log['cmd_velocity'][k] = np.nan
            log['disturbance_estimate'][k] = np.nan
            break
        out = controller.step(state.pose, state.wheel_velocity, ref_pose[k], ref_vel[k],
                              ref_acc[k])
        mu_hat[k] = out.skid_estimate
        offset[k] = out.skid_offset
        loop.actuate(out, ref_pose[k], ref_vel[k])

    sl = slice(0, k_end)
    pose, ref_p = log['pose'][sl], ref_pose[sl]
    d = ref_p - pose
    d[:, 2] = wrap_angles(d[:, 2])
    cr, sr = np.cos(ref_p[:, 2]), np.sin(ref_p[:, 2])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    error_ref = np.column_stack([cr * d[:, 0] + sr * d[:, 1], -sr * d[:, 0] + cr * d[:, 1],
                                 d[:, 2]])
    error_body = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                                  d[:, 2]])
    return TrackingRun(
        times=times[sl], pose=pose, ref_pose=ref_p, wheel_velocity=log['wheel_velocity'][sl],
        ref_velocity=ref_vel[sl], cmd_velocity=log['cmd_velocity'][sl],
        torque=log['torque_cmd'][sl], applied_torque=log['applied_torque'][sl],
        disturbance_estimate=log['disturbance_estimate'][sl],
        lumped_disturbance=log['lumped_disturbance'][sl], saturated=log['saturated'][sl],
        error_world=d, error_ref=error_ref, error_body=error_body,
        diverged=diverged, period=ts, skid_estimate=mu_hat[sl], skid_offset=offset[sl],
        skid_truth=log['slip'][sl, 2],  # the applied (motion-scaled) skid
    )


def weighted_ise(run: TrackingRun, weights=(1.0, 1.0, 1.0)) -> float:
    """Algorithm 2 fitness: Ts·Σ_k (W1 e1² + W2 e2² + W3 e3²) over eq.-18 body errors.

    A diverged run returns ``inf``.
    """
    if run.diverged:
        return math.inf
    w = np.asarray(weights, dtype=np.float64)
    return float(run.period * np.sum(run.error_body**2 @ w))


def tracking_stats(run: TrackingRun, start_s: float = 0.0, end_s: float | None = None) -> dict:
    """Summary numbers of a run over the window [start_s, end_s) (s from the run's start).

    Std/mean/max-abs of the pose errors in the reference and world frames and of the
    velocity error δ = Ω − û_c; torque peak and saturation fraction over the whole run;
    ``eso_rms_error`` and ``lumped_rms``: RMS of (M0·ẑ − lumped truth) and of the truth per
    channel (N, N·m); ``skid_rms_error``: RMS of μ̂ − μ (m/s).
    """
    n = run.times.shape[0]
    k0 = min(int(round(start_s / run.period)), max(0, n - 1))
    k1 = n if end_s is None else max(k0 + 1, min(n, int(round(end_s / run.period))))
    sl = slice(k0, k1)
    err_est = run.disturbance_estimate[sl] - run.lumped_disturbance[sl]

    def block(e):
        return {'std': e.std(axis=0).tolist(), 'mean': e.mean(axis=0).tolist(),
                'max_abs': np.abs(e).max(axis=0).tolist(),
                'rms': np.sqrt(np.mean(e**2, axis=0)).tolist()}

    return {
        'diverged': run.diverged,
        'window_s': [float(k0 * run.period), float(k1 * run.period)],
        'error_ref': block(run.error_ref[sl]),
        'error_world': block(run.error_world[sl]),
        'velocity_error': block(run.wheel_velocity[sl] - run.cmd_velocity[sl]),
        'torque_max_abs': float(np.abs(run.torque).max()),
        'applied_torque_max_abs': float(np.abs(run.applied_torque).max()),
        'saturation_fraction': float(run.saturated.mean()),
        'eso_rms_error': np.sqrt(np.mean(err_est**2, axis=0)).tolist(),
        'lumped_rms': np.sqrt(np.mean(run.lumped_disturbance[sl] ** 2, axis=0)).tolist(),
        'skid_rms_error': float(np.sqrt(np.mean((run.skid_estimate[sl]
                                                  - run.skid_truth[sl]) ** 2))),
    }
