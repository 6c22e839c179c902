"""Fast readers of the few fields the analysis needs, straight from serialized CDR bytes.

rosbags deserializes a whole message into dataclasses (≈0.4 ms for a 16-stage
MultiDOFJointTrajectory here); the analysis of a 10-minute bag needs only poses, twists,
stamps and a few values, so these functions walk the XCDR1 little/big-endian layout with
``struct`` and return tuples. Tests hold each against rosbags' full deserialization.

Layout rules (ROS 2 / Fast DDS CDR): a 4-byte encapsulation header (byte 1: 0 = big, 1 =
little endian), then fields aligned to their size relative to the end of that header;
strings are uint32 length (including the NUL) + bytes; sequences are uint32 count +
elements.
"""

from __future__ import annotations

import struct

import numpy as np
from numpy.typing import NDArray

_NS = 1_000_000_000


class Cursor:
    """Read position in one CDR buffer."""

    __slots__ = ('buf', 'pos', 'e', 'fixed', 'reads')

    def __init__(self, buf: bytes | memoryview, record: bool = False) -> None:
        self.buf = buf
        if len(buf) < 4:
            raise ValueError(f'CDR buffer of {len(buf)} bytes is shorter than its header')
        self.e = '<' if buf[1] == 1 else '>'
        self.pos = 4
        # with ``record``: byte ranges that fix the layout (lengths, counts, string bytes)
        # and the (position, count) of every float64 read, for :func:`batch`
        self.fixed: list[tuple[int, int]] | None = [] if record else None
        self.reads: list[tuple[int, int]] | None = [] if record else None

    def length(self) -> int:
        """A uint32 string length or sequence count (part of the layout)."""
        self.align(4)
        if self.fixed is not None:
            self.fixed.append((self.pos, 4))
        (v,) = struct.unpack_from(self.e + 'I', self.buf, self.pos)
        self.pos += 4
        return v

    def align(self, n: int) -> None:
        """Skip padding to a multiple of ``n`` (relative to the end of the header)."""
        self.pos += -(self.pos - 4) % n

    def u32(self) -> int:
        """uint32."""
        self.align(4)
        (v,) = struct.unpack_from(self.e + 'I', self.buf, self.pos)
        self.pos += 4
        return v

    def i32(self) -> int:
        """int32."""
        self.align(4)
        (v,) = struct.unpack_from(self.e + 'i', self.buf, self.pos)
        self.pos += 4
        return v

    def u8(self) -> int:
        """uint8/byte."""
        v = self.buf[self.pos]
        self.pos += 1
        return v

    def f64(self, n: int) -> tuple[float, ...]:
        """n float64 values (no alignment padding precedes zero values)."""
        if n == 0:
            if self.reads is not None:
                self.reads.append((self.pos, 0))
            return ()
        self.align(8)
        if self.reads is not None:
            self.reads.append((self.pos, n))
        v = struct.unpack_from(f'{self.e}{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return v

    def string(self) -> str:
        """A string (uint32 length including the NUL, then bytes)."""
        n = self.length()
        if self.fixed is not None:
            self.fixed.append((self.pos, n))
        s = bytes(self.buf[self.pos : self.pos + n - 1]).decode()
        self.pos += n
        return s

    def skip_string(self) -> None:
        """Skip a string."""
        n = self.length()
        if self.fixed is not None:
            self.fixed.append((self.pos, n))
        self.pos += n

    def stamp_ns(self) -> int:
        """builtin_interfaces/Time → ns."""
        sec = self.i32()
        nsec = self.u32()
        return sec * _NS + nsec

    def header_ns(self) -> int:
        """std_msgs/Header → its stamp (ns); frame_id skipped."""
        t = self.stamp_ns()
        self.skip_string()
        return t


def odometry(buf, c: Cursor | None = None) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """nav_msgs/Odometry → (stamp ns, pose (x, y, z, qx, qy, qz, qw), twist (v_xyz, ω_xyz))."""
    c = c or Cursor(buf)
    t = c.header_ns()
    c.skip_string()  # child_frame_id
    pose = c.f64(7)
    c.pos += 36 * 8
    twist = c.f64(6)
    return t, pose, twist


def wrench_stamped(buf, c: Cursor | None = None) -> tuple[int, float, float]:
    """geometry_msgs/WrenchStamped → (stamp ns, force.x, torque.z)."""
    c = c or Cursor(buf)
    t = c.header_ns()
    w = c.f64(6)
    return t, w[0], w[5]


def twist(buf) -> tuple[float, float]:
    """geometry_msgs/Twist → (linear.x, angular.z)."""
    w = Cursor(buf).f64(6)
    return w[0], w[5]


def _f64_seq(c: Cursor) -> tuple[float, ...]:
    return c.f64(c.length())


def joint_state(buf, c: Cursor | None = None) -> tuple[int, list[str], tuple, tuple, tuple]:
    """sensor_msgs/JointState → (stamp ns, names, position, velocity, effort)."""
    c = c or Cursor(buf)
    t = c.header_ns()
    names = [c.string() for _ in range(c.length())]
    return t, names, _f64_seq(c), _f64_seq(c), _f64_seq(c)


# One MultiDOFJointTrajectoryPoint with one transform, velocity and acceleration, starting
# 8-aligned (little endian): count, pad, 7 float64 (translation xyz, rotation xyzw), count,
# pad, twist (6), count, pad, twist (6), time_from_start (int32 sec, uint32 nanosec). A point
# that starts at 4 mod 8 has no pad after its first count (180 bytes); either way the next
# point starts 8-aligned.
_POINT = np.dtype([
    ('n_tr', '<u4'), ('pad0', '<u4'), ('tr', '<f8', (7,)),
    ('n_vel', '<u4'), ('pad1', '<u4'), ('vel', '<f8', (6,)),
    ('n_acc', '<u4'), ('pad2', '<u4'), ('acc', '<f8', (6,)),
    ('sec', '<i4'), ('nsec', '<u4'),
])
assert _POINT.itemsize == 184


def trajectory(buf) -> tuple[int, NDArray[np.int64], NDArray, NDArray, NDArray]:
    """trajectory_msgs/MultiDOFJointTrajectory → (stamp ns, offsets, transforms, twists, accels).

    Arrays over the n points: ``time_from_start`` (n,) int64 ns, transform (n, 7)
    (tx, ty, tz, qx, qy, qz, qw), velocity twist (n, 6), acceleration twist (n, 6).
    Little-endian messages are read in one ``np.frombuffer``; others point by point.

    Raises:
        ValueError: a point without exactly one transform, velocity and acceleration.

    """
    c = Cursor(buf)
    t = c.header_ns()
    for _ in range(c.u32()):  # joint_names
        c.skip_string()
    n = c.u32()
    if c.e == '<' and n:
        body = bytes(buf[c.pos:])
        if (c.pos - 4) % 8 == 4:
            body = body[:4] + b'\0\0\0\0' + body[4:]
        if len(body) >= n * _POINT.itemsize:
            pts = np.frombuffer(body, dtype=_POINT, count=n)
            if np.all(pts['n_tr'] == 1) and np.all(pts['n_vel'] == 1) and \
                    np.all(pts['n_acc'] == 1):
                offsets = pts['sec'].astype(np.int64) * _NS + pts['nsec'].astype(np.int64)
                return t, offsets, pts['tr'].copy(), pts['vel'].copy(), pts['acc'].copy()
    offsets = np.empty(n, dtype=np.int64)
    arrays = (np.empty((n, 7)), np.empty((n, 6)), np.empty((n, 6)))
    for k in range(n):
        for arr, size in zip(arrays, (7, 6, 6), strict=True):
            count = c.u32()
            if count != 1:
                raise ValueError(f'trajectory point {k} has {count} entries of a field '
                                 'that needs exactly one')
            arr[k] = c.f64(size)
        offsets[k] = c.stamp_ns()
    return (t, offsets, *arrays)


def diagnostics(buf) -> tuple[int, list[tuple[int, str, dict[str, str]]]]:
    """diagnostic_msgs/DiagnosticArray → (stamp ns, [(level, name, {key: value})])."""
    c = Cursor(buf)
    t = c.header_ns()
    out = []
    for _ in range(c.u32()):
        level = c.u8()
        name = c.string()
        c.skip_string()  # message
        c.skip_string()  # hardware_id
        values = {}
        for _ in range(c.u32()):
            key = c.string()
            values[key] = c.string()
        out.append((level, name, values))
    return t, out


def batch(raws: list, parse) -> tuple[np.ndarray, list[np.ndarray], list[tuple]]:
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
        c = Cursor(raws[idx[0]], record=True)
        result = parse(raws[idx[0]], c)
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
                c1 = Cursor(raws[i], record=True)
                groups.append((np.array([i]), parse(raws[i], c1)))
                stamps[i] = struct.unpack_from(c1.e + 'i', raws[i], 4)[0] * _NS + \
                    struct.unpack_from(c1.e + 'I', raws[i], 8)[0]
                for col, (p, k) in zip(columns, c1.reads, strict=False):
                    k = min(k, col.shape[1])
                    col[i, :k] = struct.unpack_from(f'{c1.e}{k}d', raws[i], p)
            continue
        groups.append((idx, result))
        order = '<' if c.e == '<' else '>'
        sec = arr[:, 4:8].copy().view(order + 'i4')[:, 0].astype(np.int64)
        nsec = arr[:, 8:12].copy().view(order + 'u4')[:, 0].astype(np.int64)
        stamps[idx] = sec * _NS + nsec
        for col, (p, k) in zip(columns, c.reads, strict=True):
            col[idx] = arr[:, p : p + 8 * k].copy().view(order + 'f8')
    return stamps, columns or [], groups
