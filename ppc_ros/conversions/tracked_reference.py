"""The reference sample the controller tracked ↔ ``nav_msgs/Odometry`` (``/controller/reference``).

One message per control step that tracks a fresh plan: ``header.stamp`` = t_k of the state
the command answers, ``header.frame_id`` = ``odom``, ``child_frame_id`` = the base frame;
pose = Xr = (x_r, y_r) (m) and θ_r (rad) as a yaw quaternion; twist (in the base frame)
linear.x = v_r (m/s), angular.z = ω_r (rad/s), the rest zero. Covariances are zero (unused).
Written with the struct codec of :func:`ppc_ros.conversions.state.odometry_cdr`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ppc_ros.conversions.state import odometry_cdr, odometry_cdr_to_arrays

__all__ = ['reference_cdr', 'reference_cdr_to_arrays']


def reference_cdr(t_ns: int, ref_pose: NDArray[np.float64], ref_velocity: NDArray[np.float64],
                  child_frame_id: str = 'base_link') -> bytes:
    """Serialised Odometry of the sample (Xr (3,), Ω_r = (v_r, ω_r) (2,)) tracked at t_ns."""
    return odometry_cdr(t_ns, ref_pose, (float(ref_velocity[0]), 0.0, float(ref_velocity[1])),
                        'odom', child_frame_id)


def reference_cdr_to_arrays(
    data: bytes, child_frame_id: str = 'base_link'
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Serialised ``/controller/reference`` → (t_ns, Xr (3,), Ω_r (2,)).

    Raises:
        InputError: as :func:`ppc_ros.conversions.state.odometry_cdr_to_arrays`.

    """
    t_ns, pose, twist = odometry_cdr_to_arrays(data, 'odom', child_frame_id)
    return t_ns, pose, twist[[0, 2]]
