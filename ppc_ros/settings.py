"""One declaration per settings field: default, range, unit, meaning, run-time flag (no ROS).

A frozen settings dataclass declares each field with :func:`setting`; its ``__post_init__``
calls :func:`check` (the one validator) and its ``from_dict`` calls :func:`build`. The node
parameter descriptors and ``--help`` (``ppc_ros.nodes.settings_params``) and the parameter
tables of docs/reference.md (``ppc_ros.tools.settings_doc``) are generated from
:func:`declarations`, so names, defaults, ranges and units are written once.

Kinds follow the default: bool, int, float, str (with ``choices``) or a vector (tuple of
floats, or of ints with ``integer``; ``length`` entries, each in the range; ``optional``: None
allowed). :func:`help_lines` gives a CLI's ``--help`` lines of a class's fields.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ppc_ros.errors import ConfigError, check_known_keys

_KEY = 'ppc_ros.setting'
MAX_DOC = 120  # characters of a description (one descriptor line)


@dataclass(frozen=True)
class Setting:
    """What :func:`setting` records about a field (see the module docstring).

    Attributes:
        doc: one-line meaning (no unit, no range: those are shown beside it).
        unit: SI unit or ''.
        low, high: range bounds (None = unbounded); closed unless ``low_open``/``high_open``.
        low_open, high_open: the bound itself is excluded.
        choices: allowed values of a str field.
        length: entries of a vector field (None: not a vector; 0: any number of entries).
        optional: a vector field may be None.
        integer: the entries of a vector field are integers.
        finite: NaN and ±inf are rejected (a float field whose range reaches inf sets False).
        runtime: the value may change at run time (else the parameter is read-only).

    """

    doc: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None
    optional: bool = False
    finite: bool = True
    runtime: bool = True
    integer: bool = False

    def range_text(self) -> str:
        """The declared range as text (:func:`range_text`)."""
        return range_text(self.low, self.high, self.low_open, self.high_open, self.choices)


def range_text(low: float | None, high: float | None, low_open: bool = False,
               high_open: bool = False, choices: tuple[str, ...] = ()) -> str:
    """``[low, high]`` (``(`` / ``)`` for an open bound), ``{a, b}`` or '' (unbounded)."""
    if choices:
        return '{' + ', '.join(choices) + '}'
    if low is None and high is None:
        return ''
    lo = '-inf' if low is None else number_text(low)
    hi = 'inf' if high is None else number_text(high)
    return f'{"(" if low_open or low is None else "["}{lo}, {hi}' \
           f'{")" if high_open or high is None else "]"}'


def number_text(x: float) -> str:
    """``x`` in at most 6 significant digits: 0.001, 1e-09 → 1e-9, 1e+06 → 1e6, 3.0 → 3."""
    if math.isinf(x):
        return 'inf' if x > 0 else '-inf'
    return re.sub(r'e([+-])0*(\d)', lambda m: 'e' + m.group(1).replace('+', '') + m.group(2),
                  f'{x:.6g}')


def setting(default: Any, doc: str, *, unit: str = '', low: float | None = None,
            high: float | None = None, low_open: bool = False, high_open: bool = False,
            choices: tuple[str, ...] = (), length: int | None = None, optional: bool = False,
            finite: bool = True, runtime: bool = True, integer: bool = False,
            kw_only: bool = False) -> Any:
    """A ``dataclasses.field`` carrying its :class:`Setting` (arguments as its attributes).

    ``kw_only`` is passed to ``dataclasses.field`` (fields of a base class before defaults).
    """
    if '\n' in doc or not doc.strip() or len(doc) > MAX_DOC:
        raise ValueError(f'setting doc must be one line of at most {MAX_DOC} chars: {doc!r}')
    meta = Setting(doc, unit, low, high, low_open, high_open, tuple(choices), length, optional,
                   finite, runtime, integer)
    return dataclasses.field(default=default, metadata={_KEY: meta}, kw_only=kw_only)


def declarations(cls: type) -> list[tuple[str, Any, Setting]]:
    """``(name, default, Setting)`` of every declared field of ``cls``, in field order."""
    return [(f.name, f.default, f.metadata[_KEY]) for f in dataclasses.fields(cls)
            if _KEY in f.metadata]


def kind_of(default: Any, meta: Setting) -> str:
    """'bool', 'int', 'float', 'str' or 'vector' (what the default and declaration say)."""
    if meta.length is not None:
        return 'vector'
    for kind in (bool, int, float, str):
        if isinstance(default, kind):
            return kind.__name__
    raise TypeError(f'no setting kind for default {default!r}')


def _is_number(value: Any, kinds: str) -> bool:
    """A Python int (``kinds`` has 'i') or float ('f') or a NumPy scalar of those kinds."""
    if isinstance(value, bool):
        return False
    if hasattr(value, 'dtype') and getattr(value, 'shape', None) == ():
        return value.dtype.kind in kinds
    return isinstance(value, int) or ('f' in kinds and isinstance(value, float))


def _in_range(value: float, meta: Setting) -> bool:
    if meta.low is not None and (value <= meta.low if meta.low_open else value < meta.low):
        return False
    return meta.high is None or (value < meta.high if meta.high_open else value <= meta.high)


def _number(label: str, value: Any, meta: Setting, integer: bool) -> float | int:
    ok = _is_number(value, 'iuf')
    if ok and integer and not _is_number(value, 'iu'):
        ok = math.isfinite(float(value)) and float(value).is_integer()  # 5.0 from a YAML file
    if ok:
        x = float(value)
        # an integer is compared exactly: float(2**63 - 1) rounds up past a bound of 2**63 - 1
        ok = not math.isnan(x) and (math.isfinite(x) or not meta.finite) \
            and _in_range(int(value) if integer else x, meta)
    if not ok:
        what = 'an integer' if integer else 'a number'
        rng = meta.range_text()  # only here: its text costs more than the checks
        expected = f'{what} in {rng}' if rng else what
        raise ConfigError(f'{label}: expected {expected}, got {value!r}')
    return int(value) if integer else float(value)


def coerce(label: str, default: Any, meta: Setting, value: Any) -> Any:
    """``value`` checked against the declaration and normalised (int → float, list → tuple).

    Raises:
        ConfigError: naming ``label``: a bool for a number, NaN (or ±inf where not allowed),
            out of range, not a choice, or a vector of the wrong length.

    """
    kind = kind_of(default, meta)
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ConfigError(f'{label}: expected true or false, got {value!r}')
        return value
    if kind == 'str':
        if not isinstance(value, str) or (meta.choices and value not in meta.choices):
            want = f'one of {", ".join(meta.choices)}' if meta.choices else 'a string'
            raise ConfigError(f'{label}: expected {want}, got {value!r}')
        return value
    if kind in ('int', 'float'):
        return _number(label, value, meta, kind == 'int')
    if value is None and meta.optional:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__') \
            or (meta.length and len(value) != meta.length):
        what = 'integers' if meta.integer else 'numbers'
        want = f'{meta.length} {what}' if meta.length else f'a list of {what}'
        raise ConfigError(f'{label}: expected {want}, got {value!r}')
    return tuple(_number(f'{label}[{i}]', v, meta, meta.integer) for i, v in enumerate(value))


def plain_value(value: Any) -> Any:
    """A settings value as a parameter / YAML value (vectors → float lists, None → [])."""
    if value is None:
        return []
    if isinstance(value, (bool, int, float, str)):
        return value
    return [float(v) for v in value]


def help_line(name: str, type_name: str, default: Any, unit: str, rng: str, doc: str,
              note: str = '') -> str:
    """One ``--help`` line: ``  name (type, default V unit range)note: doc``."""
    unit = f' {unit}' if unit else ''
    rng = f' {rng}' if rng else ''
    return f'  {name} ({type_name}, default {default!r}{unit}{rng}){note}: {doc}'


def help_lines(cls: type, prefix: str = '', shipped: Mapping[str, Any] | None = None
               ) -> list[str]:
    """A :func:`help_line` per declared field of ``cls``, named ``prefix + field``.

    ``shipped``: values a shipped config file sets; one that differs from the default is
    shown as ``(shipped V)``.
    """
    lines = []
    for name, default, meta in declarations(cls):
        value = plain_value(default)
        note = ''
        if shipped is not None and name in shipped and plain_value(shipped[name]) != value:
            note = f' (shipped {plain_value(shipped[name])!r})'
        lines.append(help_line(prefix + name, kind_of(default, meta), value, meta.unit,
                               meta.range_text(), meta.doc, note))
    return lines


def check(obj: Any, label: Callable[[str], str] | None = None) -> None:
    """Validate and normalise every declared field of a frozen dataclass, in place.

    Call it first in ``__post_init__``; cross-field rules follow it there. Messages name
    ``<Class>.<field>``, or ``label(field)`` (a class whose users know other names).
    """
    for name, default, meta in declarations(type(obj)):
        text = label(name) if label else f'{type(obj).__name__}.{name}'
        value = coerce(text, default, meta, getattr(obj, name))
        object.__setattr__(obj, name, value)


def build(cls: type, values: Mapping[str, Any]) -> Any:
    """``cls(**values)``; unknown keys raise :class:`ConfigError` naming them and ``cls``."""
    check_known_keys(cls.__name__, values, [f.name for f in dataclasses.fields(cls) if f.init])
    return cls(**dict(values))
