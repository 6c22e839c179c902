"""The one validator of ``ppc_ros.settings``: bool for a number, NaN, range, unknown keys."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from ppc_ros.errors import ConfigError, PpcError
from ppc_ros.settings import build, check, declarations, setting


@dataclass(frozen=True)
class Demo:
    gain: float = setting(1.0, 'a gain', unit='1/s', low=0.0, high=10.0, low_open=True)
    count: int = setting(3, 'a count', low=1, high=5, runtime=False)
    on: bool = setting(True, 'a switch')
    mode: str = setting('a', 'a choice', choices=('a', 'b'))
    weights: tuple[float, float] = setting((1.0, 2.0), 'two weights', low=0.0, length=2)
    box: tuple[float, float] | None = setting(None, 'an optional pair', length=2,
                                              optional=True)
    cost: float = setting(math.inf, 'may be inf', low=1.0, finite=False)

    def __post_init__(self) -> None:
        check(self)


def test_defaults_and_normalisation():
    d = Demo(gain=2, weights=[0, 1], box=np.array([1.0, 2.0]), count=np.int64(4))
    assert d.gain == 2.0 and isinstance(d.gain, float)
    assert d.weights == (0.0, 1.0) and d.box == (1.0, 2.0)
    assert d.count == 4 and type(d.count) is int
    assert Demo().cost == math.inf and Demo(gain=np.float64(0.5)).gain == 0.5
    assert Demo(count=3.0).count == 3 and type(Demo(count=3.0).count) is int


@pytest.mark.parametrize('field, value', [
    ('gain', True), ('gain', math.nan), ('gain', math.inf), ('gain', 0.0), ('gain', 10.5),
    ('gain', '1.0'), ('count', True), ('count', 3.5), ('count', 0), ('count', 6),
    ('on', 1), ('mode', 'c'), ('mode', 1), ('weights', (1.0,)), ('weights', (1.0, -1.0)),
    ('weights', (1.0, math.nan)), ('weights', 'ab'), ('box', None), ('cost', 0.5),
    ('cost', math.nan),
])
def test_rejects_with_the_class_field_and_value(field, value):
    if field == 'box':
        Demo(box=None)  # optional: None is fine
        field, value = 'weights', None
    with pytest.raises(ConfigError, match=rf'Demo\.{field}') as info:
        Demo(**{field: value})
    assert repr(value) in str(info.value) or field == 'weights'
    assert isinstance(info.value, PpcError) and isinstance(info.value, ValueError)


def test_the_bounds_are_as_declared():
    Demo(gain=10.0)
    Demo(count=1)
    Demo(count=5)
    with pytest.raises(ConfigError, match=r'Demo\.gain: expected a number in \(0, 10\]'):
        Demo(gain=0.0)


def test_build_rejects_unknown_keys_naming_them_and_the_class():
    assert build(Demo, {'gain': 3.0}).gain == 3.0
    with pytest.raises(ConfigError, match=r'Demo: unknown key\(s\) gian; known: .*gain'):
        build(Demo, {'gian': 3.0})


def test_declarations_keep_field_order_and_metadata():
    decl = declarations(Demo)
    assert [name for name, _, _ in decl] == ['gain', 'count', 'on', 'mode', 'weights', 'box',
                                             'cost']
    name, default, meta = decl[0]
    assert (default, meta.unit, meta.low, meta.high, meta.low_open) == (1.0, '1/s', 0.0,
                                                                          10.0, True)
    assert not decl[1][2].runtime and decl[0][2].range_text() == '(0, 10]'


def test_a_description_is_one_short_line():
    with pytest.raises(ValueError, match='one line'):
        setting(1.0, 'two\nlines')
    with pytest.raises(ValueError, match='one line'):
        setting(1.0, 'x' * 121)


@dataclass(frozen=True)
class Counts:
    sizes: tuple[int, ...] = setting((), 'any number of sizes', low=1, high=9, length=0,
                                     integer=True)

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class Seeded:
    seed: int = setting(0, 'a seed', low=0, high=2**63 - 1)

    def __post_init__(self) -> None:
        check(self)


def test_an_integer_vector_keeps_integers_and_names_the_bad_entry():
    c = Counts(sizes=[3, np.int64(4), 5.0])
    assert c.sizes == (3, 4, 5) and all(type(v) is int for v in c.sizes)
    assert Counts().sizes == ()
    for bad in ([1, 2.5], [1, 10], [0], [True], 'ab'):
        with pytest.raises(ConfigError, match=r'Counts\.sizes'):
            Counts(sizes=bad)
    with pytest.raises(ConfigError, match=r'Counts\.sizes\[1\]: expected an integer in \[1, 9\]'):
        Counts(sizes=(1, 2.5))


def test_an_integer_bound_is_exact_beyond_float_precision():
    # float(2**63 - 1) == 2**63: a float comparison would reject the bound itself
    assert Seeded(seed=2**63 - 1).seed == 2**63 - 1
    with pytest.raises(ConfigError, match=r'Seeded\.seed'):
        Seeded(seed=2**63)
