"""XCDR1 little-endian primitives shared by the NumPy/struct message codecs.

rmw_fastrtps serialises a ROS 2 message as a 4-byte encapsulation header (``00 01 00 00``
= CDR little endian) followed by the fields in declaration order, each aligned to its own
size counted from the end of that header; a string is a uint32 length (bytes + NUL), the
bytes and the NUL; a sequence is a uint32 count and the elements. The codecs in this
package (``state``, ``wrench``, ``time``, ``trajectory``) build and read the few message
layouts of the per-step loop with these helpers, so a node can publish bytes
(``publisher.publish(data)``) and take raw subscriptions (``raw=True``) without building or
deserialising message objects; each codec's bytes equal ``rclpy.serialization``'s
(``test/node/test_cdr_codecs.py``).
"""

from __future__ import annotations

import math
import struct

from ppc_ros.errors import InputError

ENCAP_LE = b'\x00\x01\x00\x00'
_NS = 1_000_000_000
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')

__all__ = [
    'ENCAP_LE',
    'Reader',
    'is_little_endian_cdr',
    'pad',
    'stamp_bytes',
    'string_bytes',
    'check_finite',
]


def pad(pos: int, align: int) -> int:
    """Padding bytes that bring offset ``pos`` (from the end of the header) to ``align``."""
    return (-pos) % align


def string_bytes(s: str) -> bytes:
    """A CDR string at a 4-aligned offset: uint32 length incl. NUL, UTF-8 bytes, NUL."""
    raw = s.encode('utf-8') + b'\x00'
    return _U32.pack(len(raw)) + raw


def stamp_bytes(t_ns: int) -> bytes:
    """builtin_interfaces/Time at integer nanoseconds ``t_ns`` ≥ 0: int32 sec, uint32 nsec."""
    t_ns = int(t_ns)
    return _STAMP.pack(t_ns // _NS, t_ns % _NS)


def is_little_endian_cdr(data: bytes) -> bool:
    """True for plain CDR little-endian data (what the codecs read without rclpy)."""
    return len(data) >= 4 and data[0] == 0 and data[1] == 1


def check_finite(what: str, values) -> None:
    """Raise InputError naming ``what`` if any value is NaN or infinite."""
    for v in values:
        if not math.isfinite(v):
            raise InputError(f'{what}: must be finite, got {v!r}')


class Reader:
    """Sequential reader of one CDR little-endian buffer (offsets from the header's end).

    Truncated data raises InputError (``what`` names the message in the text).
    """

    __slots__ = ('buf', 'pos', 'what')

    def __init__(self, data: bytes, what: str) -> None:
        if not is_little_endian_cdr(data):
            raise InputError(f'{what}: not CDR little-endian data')
        self.buf = memoryview(data)[4:]
        self.pos = 0
        self.what = what

    def _need(self, n: int) -> None:
        if self.pos + n > len(self.buf):
            raise InputError(f'{self.what}: truncated at byte {self.pos + 4} '
                             f'({len(self.buf) + 4} bytes)')

    def align(self, n: int) -> None:
        """Skip the padding to a multiple of ``n``."""
        self.pos += (-self.pos) % n

    def u32(self) -> int:
        """uint32 (a length or a count)."""
        self.align(4)
        self._need(4)
        (v,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return v

    def stamp_ns(self) -> int:
        """builtin_interfaces/Time → integer nanoseconds."""
        self.align(4)
        self._need(8)
        sec, nsec = _STAMP.unpack_from(self.buf, self.pos)
        self.pos += 8
        return sec * _NS + nsec

    def string(self) -> str:
        """A string (its NUL dropped)."""
        n = self.u32()
        if n < 1:
            raise InputError(f'{self.what}: string length 0 at byte {self.pos}')
        self._need(n)
        s = bytes(self.buf[self.pos: self.pos + n - 1]).decode('utf-8', 'replace')
        self.pos += n
        return s

    def skip(self, n: int) -> None:
        """Skip ``n`` bytes that must be present."""
        self._need(n)
        self.pos += n

    def f64(self, n: int) -> tuple[float, ...]:
        """``n`` float64 (8-aligned first unless ``n`` is 0)."""
        if n == 0:
            return ()
        self.align(8)
        self._need(8 * n)
        v = struct.unpack_from(f'<{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return v

    def f64_seq(self) -> tuple[float, ...]:
        """sequence<float64>."""
        n = self.u32()
        if n > (len(self.buf) - self.pos) // 8 + 1:
            raise InputError(f'{self.what}: sequence of {n} float64 exceeds the data')
        return self.f64(n)
