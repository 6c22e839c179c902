"""ppc_ros.finite.all_finite against NumPy's np.all(np.isfinite(a))."""

import numpy as np
import pytest

from ppc_ros.finite import all_finite


@pytest.mark.parametrize('shape', [(0,), (1,), (5,), (3, 4), (2, 3, 2), ()])
def test_all_finite_matches_numpy_on_every_shape(shape):
    rng = np.random.default_rng(3)
    a = rng.normal(size=shape)
    assert all_finite(a) is True
    if a.size:
        for bad in (np.nan, np.inf, -np.inf):
            b = a.copy()
            b.reshape(-1)[-1] = bad  # the last entry: the loop has to get there
            assert all_finite(b) is False
            assert all_finite(b) == bool(np.all(np.isfinite(b)))


def test_all_finite_on_views_and_extremes():
    a = np.arange(20.0).reshape(4, 5)
    a[1, 1] = np.nan
    assert all_finite(a[:, 0]) is True  # strided column
    assert all_finite(a[:, 1]) is False
    assert all_finite(a.T) is False  # Fortran order
    big = np.array([np.finfo(float).max, -np.finfo(float).max, 5e-324])
    assert all_finite(big) is True  # large values are finite (a sum would overflow)
