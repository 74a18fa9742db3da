"""A numba intrinsic that asks the CPU to load a cache line ahead of use (private).

Kernels that stream a depth frame row by row call :func:`prefetch_row` on the next row
before they work on the current one: the row's loads then find it in cache instead of
waiting for memory.  On the bench frames of ``depthnav bench scan`` (each frame fresh from
memory, as a camera's frames arrive) the exact kernel's key loop went from 0.185 to
0.105 ms per 640x480 frame with it; the CPU's own prefetchers stop at every 4 KiB page, a
little more than three rows of a 640-pixel uint16 frame.  A prefetch is a hint: it never
faults and never changes a result.  Imported by the kernel modules only (it imports numba).
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["prefetch_line", "prefetch_row"]

#: bytes per cache line (x86-64 and the common ARM cores)
CACHE_LINE_BYTES = 64


@intrinsic
def prefetch_line(typingctx, row, index):
    """Hint: load the cache line holding ``row[index]`` (1-D array) for reading soon.

    Compiles to LLVM's ``llvm.prefetch`` (read, high locality, data cache): one
    instruction, no fault on any address, no effect on any value.
    """
    if not (isinstance(row, types.Array) and row.ndim == 1 and isinstance(index, types.Integer)):
        return None
    sig = types.void(row, index)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]],
                                       wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        # (address, rw = 0 read, locality = 3 keep in all levels, cache type = 1 data)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3),
                          ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


@njit(inline="always", nogil=True)
def prefetch_row(row):
    """Hint: load every cache line of the 1-D contiguous array ``row`` (one per 64 bytes)."""
    step = max(CACHE_LINE_BYTES // row.itemsize, 1)
    for j in range(0, row.shape[0], step):
        prefetch_line(row, j)
