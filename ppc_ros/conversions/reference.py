"""A reference trajectory's times as ``/reference_trajectory`` carries them; no ROS.

The message holds the plan time as its integer-ns header stamp t and each stage's time as an
integer-ns ``time_from_start`` offset o_i; stage i is at ns_to_seconds(t + o_i). The sums
stay integers until this boundary, so a stamp of any size keeps every nanosecond.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.geometry import ns_to_seconds, seconds_to_ns

__all__ = ['reference_from_wire', 'stage_offsets_ns']


def stage_offsets_ns(times: ArrayLike) -> NDArray[np.int64]:
    """Stage times (s, absolute) → ``time_from_start`` offsets seconds_to_ns(t_i − t_0) (ns)."""
    t = np.asarray(times, dtype=np.float64).tolist()  # Python floats: same IEEE arithmetic
    return np.array([seconds_to_ns(ti - t[0]) for ti in t], dtype=np.int64)


def reference_from_wire(
    t_ns: int,
    offsets_ns: ArrayLike,
    states: ArrayLike,
    velocities: ArrayLike,
    accelerations: ArrayLike,
) -> ReferenceTrajectory:
    """ReferenceTrajectory from what ``/reference_trajectory`` carries.

    Args:
        t_ns: header stamp = plan time (ns).
        offsets_ns: (n,) ``time_from_start`` (ns); stage i is at ns_to_seconds(t_ns + off_i).
        states: (n, 3) [x, y, θ] with θ already read through ``quaternion_to_yaw``.
        velocities: (n, 2) [v, ω]; accelerations: (n − 1, 2) [a_v, a_ω].

    """
    offs = np.asarray(offsets_ns, dtype=np.int64)
    t_ns = int(t_ns)
    times = np.array([ns_to_seconds(t_ns + o) for o in offs.tolist()])
    return ReferenceTrajectory(
        ns_to_seconds(t_ns),
        times,
        np.asarray(states, dtype=np.float64),
        np.asarray(velocities, dtype=np.float64),
        np.asarray(accelerations, dtype=np.float64),
    )
