"""An atomic counter for numba's parallel loops: the threads of kernel_lanes.fly_lanes take their flights from it.

numba has no atomic operations for the CPU target; :func:`fetch_add` is LLVM's ``atomicrmw add`` (sequentially
consistent) on one int64 entry of an array, generated inline where it is called (compiled and cached with its
caller).
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def fetch_add(typingctx, counter, index, value):
    """Atomically ``counter[index] += value``; returns the value before the addition. ``counter``: a C-contiguous
    1-d int64 array; ``index``, ``value``: integers (no bounds check on ``index``)."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64 and counter.ndim == 1
            and counter.layout == "C" and isinstance(index, types.Integer) and isinstance(value, types.Integer)):
        return None
    sig = types.int64(counter, index, value)

    def codegen(context, builder, signature, args):
        arr, idx, val = args
        ary = context.make_array(signature.args[0])(context, builder, arr)
        idx = context.cast(builder, idx, signature.args[1], types.intp)
        val = context.cast(builder, val, signature.args[2], types.int64)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [idx])
        return builder.atomic_rmw("add", ptr, val, "seq_cst")

    return sig, codegen
