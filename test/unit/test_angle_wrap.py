"""The one angle wrap (ppc_ros.geometry): [−π, π) in its scalar, compiled and vector forms.

Each case is checked against the closed-form answer and the three forms against each other,
bit for bit (the lockstep loops compare floats exactly).
"""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.geometry import TWO_PI, wrap_angle, wrap_angle_jit, wrap_angles

PI = math.pi
BELOW_MINUS_PI = math.nextafter(-PI, -math.inf)
BELOW_PI = math.nextafter(PI, -math.inf)

# (input, expected) with the expected value exact
BOUNDARY = [
    (0.0, 0.0),
    (-0.0, 0.0),  # the mod returns +0.0
    (PI, -PI),
    (-PI, -PI),
    (3.0 * PI, -PI),
    (-3.0 * PI, -PI),
    (TWO_PI, 0.0),
    (-TWO_PI, 0.0),
    (4.0 * PI, 0.0),
    (BELOW_MINUS_PI, -PI),  # (θ + π) mod 2π rounds up to 2π: the +π it gives maps to −π
    (BELOW_PI, -PI),  # θ + π rounds to 2π: the same point of the circle within ulp(π)
]


def _three(a: float) -> tuple[float, float, float]:
    return wrap_angle(a), wrap_angle_jit(a), float(wrap_angles(np.array([a]))[0])


@pytest.mark.parametrize(('angle', 'expected'), BOUNDARY)
def test_boundary_values_exact_in_all_three_forms(angle, expected):
    for got in _three(angle):
        assert got == expected
        assert math.copysign(1.0, got) == math.copysign(1.0, expected)


@pytest.mark.parametrize('angle', [1e6, -1e6, 1e17, -1e17, 123456.789, 7.0 * PI + 0.25])
def test_large_values_land_in_range_on_the_same_circle_point(angle):
    got = _three(angle)
    assert got[0] == got[1] == got[2]
    assert -PI <= got[0] < PI
    # the reduction is exact up to the rounding of θ + π (ulp(θ) for large θ)
    tol = 4.0 * math.ulp(abs(angle) + PI)
    assert abs(math.remainder(got[0] - angle, TWO_PI)) <= tol


@pytest.mark.parametrize('angle', [math.nan, math.inf, -math.inf])
def test_nan_and_inf_give_nan_in_all_three_forms(angle):
    assert math.isnan(wrap_angle(angle))
    assert math.isnan(wrap_angle_jit(angle))
    with np.errstate(invalid='ignore'):
        assert np.isnan(wrap_angles([angle])).all()


def test_forms_agree_bit_for_bit_and_stay_half_open():
    rng = np.random.default_rng(18)
    a = np.concatenate([
        rng.uniform(-10.0, 10.0, 2000),
        rng.uniform(-1e-6, 1e-6, 200),
        np.array([k * PI for k in range(-9, 10)]),
        np.array([math.nextafter(k * PI, d) for k in range(-9, 10) for d in (-9.0, 9.0)]),
    ])
    vec = wrap_angles(a)
    assert vec.dtype == np.float64 and vec.shape == a.shape
    assert np.all(vec >= -PI) and np.all(vec < PI)
    for x, v in zip(a, vec, strict=True):
        s = wrap_angle(float(x))
        assert s == wrap_angle_jit(float(x)) == v, x
        assert abs(math.remainder(s - float(x), TWO_PI)) < 1e-14 * max(1.0, abs(x))


def test_in_range_values_change_by_at_most_one_rounding():
    # θ ∈ [−π, π): r = (θ + π) − π, exact up to the rounding of θ + π
    for x in (-3.0, -1.0, -1e-9, 1e-9, 0.5, 3.0):
        assert abs(wrap_angle(x) - x) <= math.ulp(PI + abs(x))


def test_vector_form_keeps_shape_and_accepts_lists():
    a = [[0.0, 4.0], [-4.0, PI]]
    out = wrap_angles(a)
    assert out.shape == (2, 2)
    np.testing.assert_array_equal(out, [[0.0, 4.0 - TWO_PI], [TWO_PI - 4.0, -PI]])


def test_compiled_form_callable_from_another_kernel():
    from numba import njit

    @njit
    def heading_error(a, b):
        return wrap_angle_jit(a - b)

    assert heading_error(3.0, -3.0) == wrap_angle(6.0)


def test_no_other_angle_wrap_in_the_package():
    """Every wrap goes through ppc_ros.geometry: no remainder/atan2(sin, cos)/mod-2π elsewhere."""
    root = Path(__file__).resolve().parents[2]
    offenders = []
    for pkg in ('ppc_ros', 'sim_node'):
        for path in sorted((root / pkg).rglob('*.py')):
            if path.name == 'geometry.py' and path.parent.name == 'ppc_ros':
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                    name = node.func.attr
                    if name == 'remainder' or (
                            name in ('atan2', 'arctan2') and node.args
                            and isinstance(node.args[0], ast.Call)
                            and getattr(node.args[0].func, 'attr', '') == 'sin'):
                        offenders.append(f'{path.relative_to(root)}:{node.lineno}')
                if (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mod)
                        and 'pi' in ast.unparse(node.right).lower()):
                    offenders.append(f'{path.relative_to(root)}:{node.lineno}')
    assert not offenders, f'angle wraps outside ppc_ros.geometry: {offenders}'
