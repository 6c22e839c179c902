"""Planar geometry helpers used on both sides of the wire (no ROS imports).

The DDS graph carries headings as quaternions; the in-process loop applies the very same
functions so both paths see identical floating-point values (SPEC §6 lockstep equality).
The package's one angle wrap lives here, in three forms built from one formula.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle (rad) to [−π, π): r = (θ + π) mod 2π − π (floor mod), +π → −π.

    ±π and every odd multiple of π map to −π, −0.0 to 0.0, NaN and ±inf to NaN. The last
    line catches the one rounding case of the mod (θ a hair below −π gives +π). The same
    body serves as ``wrap_angle_jit`` (compiled) and, on arrays, ``wrap_angles``.
    """
    r = (angle + math.pi) % TWO_PI - math.pi
    return r - TWO_PI * (r >= math.pi)


wrap_angle_jit = njit(cache=True)(wrap_angle)
"""``wrap_angle`` compiled (numba), to call from kernels. A kernel inlines it: after an edit
of ``wrap_angle``, delete the callers' ``__pycache__/*.nb[ic]``."""


def wrap_angles(angles: ArrayLike) -> NDArray[np.float64]:
    """``wrap_angle`` elementwise over an array of angles (rad) → float64 array in [−π, π)."""
    return wrap_angle(np.asarray(angles, dtype=np.float64))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Heading θ (rad, about +z) → unit quaternion (x, y, z, w) = (0, 0, sin θ/2, cos θ/2)."""
    half = 0.5 * yaw
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Unit quaternion (x, y, z, w) → heading about +z (rad, in (−π, π]).

    Uses the general yaw extraction, so a quaternion with small roll/pitch still gives the
    heading of its x axis projected on the ground plane.
    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def ns_to_seconds(t_ns: int) -> float:
    """Integer nanoseconds → float seconds (the one conversion every clock reading uses)."""
    return t_ns * 1e-9


def seconds_to_ns(t: float) -> int:
    """Float seconds → integer nanoseconds, rounded to the nearest nanosecond."""
    return int(round(t * 1e9))
