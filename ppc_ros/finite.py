"""The finiteness test of input validation: no entry is NaN or ±inf (no ROS imports).

``np.all(np.isfinite(a))`` takes a few µs on the small arrays of a control or planning step
(a ufunc, a temporary and a reduction); :func:`all_finite` is one compiled loop over the
entries that stops at the first bad one, :func:`all_finite_flat` the loop itself, which the
controller's kernels call on their inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ['all_finite', 'all_finite_flat']


@njit(cache=True)
def all_finite_flat(flat) -> bool:
    """True when every entry of the 1-D array ``flat`` is finite (compiled; kernels call it)."""
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return False
    return True


def all_finite(a: NDArray[np.float64]) -> bool:
    """True when every entry of the float64 array ``a`` (any shape, may be empty) is finite."""
    return all_finite_flat(np.ascontiguousarray(a).reshape(-1))
