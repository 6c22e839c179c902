"""diagnostic_msgs/DiagnosticArray ↔ plain dicts (every node reports through these)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ppc_ros.conversions.time import ns_to_stamp, stamp_to_ns

# DiagnosticStatus levels as ints (the message constants are one-byte ``bytes``).
OK = 0
WARN = 1
ERROR = 2
STALE = 3


def _format(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def diagnostic_array(
    t_ns: int,
    name: str,
    level: int,
    message: str,
    values: Mapping[str, Any],
    hardware_id: str = 'ppc_ros',
) -> DiagnosticArray:
    """One-status DiagnosticArray stamped ``t_ns``; values are written with ``repr``/``str``.

    Args:
        t_ns: stamp (ns, sim time).
        name: status name, e.g. ``'planner'``.
        level: ``OK``/``WARN``/``ERROR``/``STALE``.
        message: short human summary.
        values: key → value; floats keep full precision (``repr``).
        hardware_id: DiagnosticStatus.hardware_id.

    """
    status = DiagnosticStatus(
        level=bytes([int(level)]),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=_format(v)) for k, v in values.items()],
    )
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.status = [status]
    return msg


def parse_diagnostics(msg: DiagnosticArray) -> list[dict[str, Any]]:
    """DiagnosticArray → list of ``{'t_ns', 'name', 'level', 'message', 'values'}``.

    ``values`` maps key → str, as on the wire; callers convert the fields they know.
    """
    t_ns = stamp_to_ns(msg.header.stamp)
    out = []
    for status in msg.status:
        level = status.level
        level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
        out.append(
            {
                't_ns': t_ns,
                'name': status.name,
                'level': level,
                'message': status.message,
                'values': {kv.key: kv.value for kv in status.values},
            }
        )
    return out
