"""A monotonic wall clock readable from inside numba-compiled code (Linux).

numba's nopython mode has no ``time`` module. ``monotonic()`` reads an intrinsic that calls
``clock_gettime(CLOCK_MONOTONIC, …)`` from libc directly (≈20 ns per call), so a compiled
solver can honour a wall-time budget without leaving compiled code. It references the libc
symbol by name (resolved when the module is loaded), so functions that use it stay cacheable
with ``cache=True``. Its reading equals Python's ``time.monotonic()`` (s): the clock's integer
nanoseconds divided by 1e9, as CPython converts them.
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_CLOCK_MONOTONIC = 1  # Linux <time.h>


@intrinsic
def _clock_monotonic_ns(typingctx):
    """Compile-time intrinsic: int64 nanoseconds of CLOCK_MONOTONIC."""
    sig = types.int64()

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        i64 = ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])
        fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, 'clock_gettime')
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, _CLOCK_MONOTONIC), ts])
        zero = ir.Constant(i32, 0)
        sec = builder.load(builder.gep(ts, [zero, zero]))
        nsec = builder.load(builder.gep(ts, [zero, ir.Constant(i32, 1)]))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen


@njit(cache=True)
def monotonic() -> float:
    """Seconds of the monotonic clock (same epoch as ``time.monotonic()``)."""
    return _clock_monotonic_ns() / 1e9
