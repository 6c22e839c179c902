"""Base of the package's status enums (no ROS imports)."""

from __future__ import annotations

from enum import Enum


class PlainStrEnum(str, Enum):
    """A ``str`` Enum whose members are their plain values wherever text is made.

    ``str()``, ``format()``, f-strings and ``json.dumps`` give ``'converged'``, never
    ``'PlanStatus.CONVERGED'``, and a member equals its value (``== 'converged'``), so
    diagnostics, bags and JSON summaries keep the strings they had.
    """

    __str__ = str.__str__
    __format__ = str.__format__
