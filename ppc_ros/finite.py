"""The finiteness test of input validation: no entry is NaN or ±inf (no ROS imports).

``np.all(np.isfinite(a))`` takes a few µs on the small arrays of a control or planning step
(a ufunc, a temporary and a reduction); :func:`all_finite` is one compiled loop over the
entries that stops at the first bad one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ['all_finite']


@njit(cache=True)
def _all_finite(flat) -> bool:
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return False
    return True


def all_finite(a: NDArray[np.float64]) -> bool:
    """True when every entry of the float64 array ``a`` (any shape, may be empty) is finite."""
    return _all_finite(np.ascontiguousarray(a).reshape(-1))
