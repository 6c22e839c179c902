"""The package's one CDR reader and its encoding primitives (no ROS import).

ROS 2 serialises a message as a 4-byte encapsulation header (``00 01 00 00`` = CDR little
endian, ``00 00 00 00`` = CDR big endian) followed by the fields in declaration order, each
aligned to its own size counted from the end of that header; a string is a uint32 length
(bytes + NUL), the bytes and the NUL; a sequence is a uint32 count and the elements.

:class:`Reader` walks one buffer in either byte order; one decoder per message type
(:func:`odometry`, :func:`joint_state`, :func:`wrench_stamped`, :func:`twist`,
:func:`trajectory`, :func:`diagnostics`, :func:`header_stamp_ns`) returns the fields as tuples
and arrays. The ``state``, ``wrench`` and ``trajectory`` codecs validate and convert those;
``ppc_ros.bags`` reads recorded messages with them and :func:`batch`. Encoders write little
endian (``ENCAP_LE``), the bytes ``rclpy.serialization`` gives. Malformed data raises
``InputError`` naming the message.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from ppc_ros.errors import InputError

ENCAP_LE = b'\x00\x01\x00\x00'
_NS = 1_000_000_000
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_STAMP_BE = struct.Struct('>iI')
_U32_BE = struct.Struct('>I')

# One MultiDOFJointTrajectoryPoint with one transform, velocity and acceleration, starting
# 8-aligned: count, pad, 7 float64 (translation xyz, rotation xyzw), count, pad, twist (6),
# count, pad, twist (6), time_from_start (int32 sec, uint32 nanosec). A point that starts at
# 4 mod 8 has no pad after its first count (180 bytes); either way the next one is 8-aligned.
TRAJECTORY_POINT = np.dtype([
    ('n_tr', '<u4'), ('pad0', '<u4'), ('tr', '<f8', (7,)),
    ('n_vel', '<u4'), ('pad1', '<u4'), ('vel', '<f8', (6,)),
    ('n_acc', '<u4'), ('pad2', '<u4'), ('acc', '<f8', (6,)),
    ('sec', '<i4'), ('nsec', '<u4'),
])
assert TRAJECTORY_POINT.itemsize == 184
_POINT_DTYPES = {'<': TRAJECTORY_POINT, '>': TRAJECTORY_POINT.newbyteorder('>')}

__all__ = [
    'ENCAP_LE',
    'TRAJECTORY_POINT',
    'Reader',
    'Source',
    'batch',
    'check_finite',
    'diagnostics',
    'header_stamp_ns',
    'joint_state',
    'odometry',
    'pad',
    'stamp_bytes',
    'string_bytes',
    'trajectory',
    'twist',
    'wrench_stamped',
]


# --- encoding (little endian) ------------------------------------------------------------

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


def check_finite(what: str, values) -> None:
    """Raise InputError naming ``what`` if any value is NaN or infinite."""
    for v in values:
        if not math.isfinite(v):
            raise InputError(f'{what}: must be finite, got {v!r}')


# --- reading (both byte orders) ----------------------------------------------------------

class Reader:
    """Read position in one CDR buffer, little or big endian (from the encapsulation header).

    ``pos`` indexes ``buf`` (the header included); alignment is counted from the end of the
    header. Data past the end, a zero string length or an unknown encapsulation raise
    InputError naming ``what``. With ``record``: ``fixed`` collects the byte ranges that fix
    the layout (lengths, counts, string bytes) and ``reads`` the (position, count) of every
    float64 read, for :func:`batch`.
    """

    __slots__ = ('buf', 'pos', 'e', 'what', 'fixed', 'reads', '_u32', '_stamp')

    def __init__(self, data: bytes | memoryview, what: str = 'CDR message',
                 record: bool = False) -> None:
        if len(data) < 4:
            raise InputError(f'{what}: {len(data)} bytes, shorter than the 4-byte CDR header')
        if data[0] != 0 or data[1] > 1:
            raise InputError(f'{what}: encapsulation {bytes(data[:2]).hex(" ")} is not plain '
                             'CDR (00 00 big endian, 00 01 little endian)')
        self.buf = data
        self.pos = 4
        self.what = what
        self.e = '<' if data[1] == 1 else '>'
        self._u32 = _U32 if data[1] == 1 else _U32_BE
        self._stamp = _STAMP if data[1] == 1 else _STAMP_BE
        self.fixed: list[tuple[int, int]] | None = [] if record else None
        self.reads: list[tuple[int, int]] | None = [] if record else None

    def _need(self, n: int) -> None:
        if self.pos + n > len(self.buf):
            raise InputError(f'{self.what}: truncated at byte {self.pos} ({len(self.buf)} '
                             f'bytes, {n} more needed)')

    def align(self, n: int) -> None:
        """Skip the padding to a multiple of ``n`` (counted from the end of the header)."""
        self.pos += -(self.pos - 4) % n

    def skip(self, n: int) -> None:
        """Skip ``n`` bytes that must be present."""
        self._need(n)
        self.pos += n

    def u8(self) -> int:
        """uint8 / byte."""
        self._need(1)
        v = self.buf[self.pos]
        self.pos += 1
        return v

    def u32(self) -> int:
        """uint32."""
        self.align(4)
        self._need(4)
        (v,) = self._u32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return v

    def length(self, item_bytes: int = 1) -> int:
        """A string length or sequence count (part of the layout): at most the bytes left."""
        self.align(4)
        if self.fixed is not None:
            self.fixed.append((self.pos, 4))
        n = self.u32()
        if n * item_bytes > len(self.buf) - self.pos:
            raise InputError(f'{self.what}: length {n} at byte {self.pos - 4} exceeds the '
                             f'data ({len(self.buf)} bytes)')
        return n

    def stamp_ns(self) -> int:
        """builtin_interfaces/Time (int32 sec, uint32 nanosec) → integer nanoseconds."""
        self.align(4)
        self._need(8)
        sec, nsec = self._stamp.unpack_from(self.buf, self.pos)
        self.pos += 8
        return sec * _NS + nsec

    def f64(self, n: int) -> tuple[float, ...]:
        """``n`` float64 (8-aligned first unless ``n`` is 0)."""
        if n == 0:
            if self.reads is not None:
                self.reads.append((self.pos, 0))
            return ()
        self.align(8)
        self._need(8 * n)
        if self.reads is not None:
            self.reads.append((self.pos, n))
        v = struct.unpack_from(f'{self.e}{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return v

    def f64_seq(self) -> tuple[float, ...]:
        """sequence<float64>."""
        return self.f64(self.length(8))

    def string(self) -> str:
        """A string (its NUL dropped; bytes that are not UTF-8 replaced)."""
        n = self.length()
        if n < 1:
            raise InputError(f'{self.what}: string length 0 at byte {self.pos - 4}')
        if self.fixed is not None:
            self.fixed.append((self.pos, n))
        s = bytes(self.buf[self.pos: self.pos + n - 1]).decode('utf-8', 'replace')
        self.pos += n
        return s

    def header(self) -> tuple[int, str]:
        """std_msgs/Header → (stamp ns, frame_id)."""
        return self.stamp_ns(), self.string()


Source = bytes | memoryview | Reader
"""What a decoder reads: serialised bytes, or a :class:`Reader` placed at a message start."""


def _reader(src: Source, what: str) -> Reader:
    return src if isinstance(src, Reader) else Reader(src, what)


def header_stamp_ns(data: bytes | memoryview) -> int:
    """Stamp (ns) of a message that starts with a Time (std_msgs/Header, rosgraph_msgs/Clock).

    Reads only the 8 bytes after the encapsulation header, so a raw subscription can decide
    whether it needs a message before decoding it.
    """
    if len(data) < 12:
        raise InputError(f'serialised message too short for a header ({len(data)} bytes)')
    return Reader(data, 'stamped message').stamp_ns()


def odometry(src: Source) -> tuple[int, str, str, tuple, tuple]:
    """nav_msgs/Odometry → (stamp ns, frame_id, child_frame_id, pose, twist).

    pose = (x, y, z, qx, qy, qz, qw), twist = (vx, vy, vz, ωx, ωy, ωz); covariances skipped.
    """
    r = _reader(src, 'odometry')
    t_ns, frame = r.header()
    child = r.string()
    pose = r.f64(7)
    r.skip(36 * 8)
    tw = r.f64(6)
    r.skip(36 * 8)
    return t_ns, frame, child, pose, tw


def joint_state(src: Source) -> tuple[int, str, list[str], tuple, tuple, tuple]:
    """sensor_msgs/JointState → (stamp ns, frame_id, names, position, velocity, effort)."""
    r = _reader(src, 'joint_state')
    t_ns, frame = r.header()
    names = [r.string() for _ in range(r.length(5))]
    return t_ns, frame, names, r.f64_seq(), r.f64_seq(), r.f64_seq()


def wrench_stamped(src: Source) -> tuple[int, str, tuple]:
    """geometry_msgs/WrenchStamped → (stamp ns, frame_id, (Fx, Fy, Fz, Tx, Ty, Tz))."""
    r = _reader(src, 'wrench')
    t_ns, frame = r.header()
    return t_ns, frame, r.f64(6)


def twist(src: Source) -> tuple[float, ...]:
    """geometry_msgs/Twist → (vx, vy, vz, ωx, ωy, ωz)."""
    return _reader(src, 'twist').f64(6)


def trajectory(
    src: Source,
) -> tuple[int, str, list[str], NDArray[np.int64], NDArray, NDArray, NDArray]:
    """trajectory_msgs/MultiDOFJointTrajectory → arrays over its n points.

    Returns (stamp ns, frame_id, joint_names, ``time_from_start`` (n,) int64 ns, transforms
    (n, 7) (tx, ty, tz, qx, qy, qz, qw), velocity twists (n, 6), acceleration twists (n, 6)).
    Read in one ``np.frombuffer`` (every point has one of each, so all points share a layout).

    Raises:
        InputError: truncated data, or a point without exactly one transform, velocity and
            acceleration (the one layout these arrays hold).

    """
    r = _reader(src, 'reference_trajectory')
    t_ns, frame = r.header()
    names = [r.string() for _ in range(r.length(5))]
    n = r.length(20)  # a point holds at least three counts and a Duration
    size = TRAJECTORY_POINT.itemsize
    body = bytes(r.buf[r.pos: r.pos + n * size])
    if n and (r.pos - 4) % 8 == 4:
        body = body[:4] + bytes(4) + body[4:]
    if len(body) >= n * size:
        pts = np.frombuffer(body, dtype=_POINT_DTYPES[r.e], count=n)
        if all((pts[count] == 1).all() for count in ('n_tr', 'n_vel', 'n_acc')):
            offsets = pts['sec'].astype(np.int64) * _NS + pts['nsec'].astype(np.int64)
            return (t_ns, frame, names, offsets, pts['tr'].astype(np.float64),
                    pts['vel'].astype(np.float64), pts['acc'].astype(np.float64))
    _raise_point_error(r, n)


def _raise_point_error(r: Reader, n: int) -> NoReturn:
    """Walk the points of a trajectory that is not n one-of-each points; raise at the first."""
    for k in range(n):
        counts = []
        for size in (7, 6, 6):
            counts.append(r.length(8 * size))
            r.f64(counts[-1] * size)
        r.stamp_ns()  # time_from_start
        if counts != [1, 1, 1]:
            raise InputError(f'{r.what}: point {k} needs exactly one transform, velocity and '
                             f'acceleration, got {", ".join(map(str, counts))}')
    raise InputError(f'{r.what}: {n} points do not have the one-of-each layout')


def diagnostics(
    src: Source,
) -> tuple[int, str, list[tuple[int, str, dict[str, str]]]]:
    """diagnostic_msgs/DiagnosticArray → (stamp ns, frame_id, [(level, name, {key: value})]).

    Each status's ``message`` and ``hardware_id`` are skipped.
    """
    r = _reader(src, 'diagnostics')
    t_ns, frame = r.header()
    out = []
    for _ in range(r.length(17)):
        level = r.u8()
        name = r.string()
        r.string()  # message
        r.string()  # hardware_id
        values = {}
        for _ in range(r.length(10)):
            key = r.string()
            values[key] = r.string()
        out.append((level, name, values))
    return t_ns, frame, out


def batch(
    raws: Sequence[bytes | memoryview], parse: Callable[[Reader], Any]
) -> tuple[NDArray[np.int64], list[NDArray[np.float64]], list[tuple[NDArray[np.intp], Any]]]:
    """Vectorised ``parse`` over many messages of one stamped type.

    Messages of equal length whose layout bytes (string lengths and contents, sequence
    counts) equal those of the group's first message share every field offset, so each
    float64 field is one strided NumPy view. Groups that differ fall back to ``parse`` per
    message.

    Args:
        raws: serialized messages (header stamp at byte 4).
        parse: one of :func:`odometry`, :func:`wrench_stamped`, :func:`joint_state`.

    Returns:
        (stamps ns (N,), one (N, n_k) float64 array per float64 read of ``parse`` (NaN
        where a message had fewer values), and per layout group ``(indices, result of
        parse on its first message)`` for the non-float fields such as joint names).

    """
    n = len(raws)
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    stamps = np.empty(n, dtype=np.int64)
    columns: list[np.ndarray] | None = None
    groups: list[tuple] = []
    for size in np.unique(lengths):
        idx = np.flatnonzero(lengths == size)
        c = Reader(raws[idx[0]], record=True)
        result = parse(c)
        if columns is None:
            columns = [np.full((n, k), np.nan) for _, k in c.reads]
        arr = np.frombuffer(b''.join([bytes(raws[i]) for i in idx]), dtype=np.uint8)
        arr = arr.reshape(idx.shape[0], int(size))
        same = all((arr[:, p : p + k] == arr[0, p : p + k]).all() for p, k in c.fixed)
        same = same and len(c.reads) == len(columns) and all(
            k == col.shape[1] for (_, k), col in zip(c.reads, columns, strict=True)
        )
        if not same:
            for i in idx:
                c1 = Reader(raws[i], record=True)
                groups.append((np.array([i]), parse(c1)))
                stamps[i] = header_stamp_ns(raws[i])
                for col, (p, k) in zip(columns, c1.reads, strict=False):
                    k = min(k, col.shape[1])
                    col[i, :k] = struct.unpack_from(f'{c1.e}{k}d', raws[i], p)
            continue
        groups.append((idx, result))
        sec = arr[:, 4:8].copy().view(c.e + 'i4')[:, 0].astype(np.int64)
        nsec = arr[:, 8:12].copy().view(c.e + 'u4')[:, 0].astype(np.int64)
        stamps[idx] = sec * _NS + nsec
        for col, (p, k) in zip(columns, c.reads, strict=True):
            col[idx] = arr[:, p : p + 8 * k].copy().view(c.e + 'f8')
    return stamps, columns or [], groups
