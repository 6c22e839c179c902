"""builtin_interfaces/Time and rosgraph_msgs/Clock ↔ integer nanoseconds."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock

from ppc_ros.conversions.cdr import ENCAP_LE, stamp_bytes

_NS = 1_000_000_000


def ns_to_stamp(t_ns: int) -> Time:
    """Integer nanoseconds (≥ 0) → builtin_interfaces/Time."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // _NS, nanosec=t_ns % _NS)


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time → integer nanoseconds (exact)."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def clock_msg(t_ns: int) -> Clock:
    """rosgraph_msgs/Clock at ``t_ns``."""
    return Clock(clock=ns_to_stamp(t_ns))


def clock_cdr(t_ns: int) -> bytes:
    """Serialised rosgraph_msgs/Clock at ``t_ns`` (the bytes of ``clock_msg``)."""
    return ENCAP_LE + stamp_bytes(t_ns)
