"""Command-line options of settings fields: ``--help`` text and value check from the declaration.

A tool whose flag sets a field of a settings class (:mod:`ppc_ros.settings`) takes the flag's
help from the field's one-line doc, unit and range, and, where argparse should reject a bad
value with the flag's name, its ``type`` from the same declaration (the one validator).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.settings import Setting, coerce, declarations, kind_of


def _declaration(cls: type, name: str) -> tuple[Any, Setting]:
    for field, default, meta in declarations(cls):
        if field == name:
            return default, meta
    raise KeyError(f'{cls.__name__} declares no setting {name!r}')


def option_help(cls: type, name: str, default: str = '%(default)s') -> str:
    """``<doc> (default <default>[ <unit>][, range <range>])`` of field ``name`` of ``cls``.

    ``default`` is argparse's ``%(default)s`` (the flag's own default) unless the tool
    describes it; ``%`` of the doc is escaped for argparse.
    """
    _, meta = _declaration(cls, name)
    unit = f' {meta.unit}' if meta.unit else ''
    rng = meta.range_text()
    rng = f', range {rng}' if rng else ''
    return meta.doc.replace('%', '%%') + f' (default {default}{unit}{rng})'


def option_type(cls: type, name: str) -> Callable[[str], Any]:
    """An argparse ``type`` for a numeric field: text → number, checked by its declaration.

    A bad value makes argparse report ``argument --flag: expected ..., got ...`` (exit 2).
    """
    default, meta = _declaration(cls, name)
    kind = kind_of(default, meta)
    if kind not in ('int', 'float'):
        raise TypeError(f'{cls.__name__}.{name}: option_type is for int and float fields')
    parse = int if kind == 'int' else float

    def convert(text: str) -> Any:
        try:
            value = parse(text)
        except ValueError:
            value = text
        try:
            return coerce('', default, meta, value)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(': ')) from None

    convert.__name__ = kind
    return convert
