"""Two bit operations numba does not offer, written as LLVM IR: a 64-pixel change mask and a trailing-zero count.

Data flow::

    uint8 row buffer, index x --change_mask64--> uint64: bit i set where
        row[x + i] != row[x + i - 1] (two unaligned 64-byte loads, one
        vector compare, the compare's lanes packed into the word)
    uint64 != 0 --trailing_zeros--> index of its lowest set bit

The compare and its packing are what ``vpcmpeqb`` and ``vpmovmskb`` do on
x86 (two of each for 64 bytes with AVX2, four with SSE2) and what LLVM
emits for its portable ``<64 x i1>`` to ``i64`` bitcast on other targets
(NEON included), so the kernel using them stays portable. The run finder
(``blobs._row_runs``) reads a row's classes 64 pixels per step this way:
a photograph's 320-pixel row has about 14 boundaries, so most steps find
one or two and cost a handful of instructions each.

Each function is also a plain Python function of the same meaning, which
numba calls when its JIT is disabled (the no-JIT coverage run), and which
the tests hold the compiled form to.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

__all__ = ["change_mask64", "trailing_zeros"]


def change_mask64(row: np.ndarray, x: int) -> np.uint64:
    """Bit ``i`` (0..63) set where ``row[x + i] != row[x + i - 1]``; reads ``row[x - 1 : x + 64]``.

    ``row`` is a C-contiguous uint8 array; ``x >= 1`` and ``x + 64 <=
    len(row)`` are the caller's to ensure (the compiled form does not
    check bounds).
    """
    mask = 0
    for i in range(64):
        if row[x + i] != row[x + i - 1]:
            mask |= 1 << i
    return np.uint64(mask)


def trailing_zeros(word: np.uint64) -> int:
    """The index of the lowest set bit of ``word`` (64 for 0)."""
    value = int(word)
    return (value & -value).bit_length() - 1 if value else 64


@intrinsic
def _change_mask64(typingctx: Any, row: Any, x: Any) -> Any:  # pragma: no cover - compiled
    if not (isinstance(row, types.Array) and row.dtype == types.uint8 and isinstance(x, types.Integer)):
        return None
    signature = types.uint64(row, x)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        array = context.make_array(sig.args[0])(context, builder, args[0])
        index = context.cast(builder, args[1], sig.args[1], types.intp)
        lanes = ir.VectorType(ir.IntType(8), 64)
        here = builder.gep(array.data, [index])
        before = builder.gep(here, [ir.Constant(index.type, -1)])
        a = builder.load(builder.bitcast(here, lanes.as_pointer()), align=1)
        b = builder.load(builder.bitcast(before, lanes.as_pointer()), align=1)
        return builder.bitcast(builder.icmp_unsigned("!=", a, b), ir.IntType(64))

    return signature, codegen


@intrinsic
def _trailing_zeros(typingctx: Any, word: Any) -> Any:  # pragma: no cover - compiled
    if not isinstance(word, types.Integer):
        return None
    signature = types.int64(types.uint64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        i64 = ir.IntType(64)
        fn = builder.module.declare_intrinsic("llvm.cttz", [i64], ir.FunctionType(i64, [i64, ir.IntType(1)]))
        return builder.call(fn, [args[0], ir.Constant(ir.IntType(1), 0)])

    return signature, codegen


@overload(change_mask64, inline="always")
def _change_mask64_impl(row: Any, x: Any) -> Any:  # pragma: no cover - compiled
    def impl(row: Any, x: Any) -> Any:
        return _change_mask64(row, x)

    return impl


@overload(trailing_zeros, inline="always")
def _trailing_zeros_impl(word: Any) -> Any:  # pragma: no cover - compiled
    def impl(word: Any) -> Any:
        return _trailing_zeros(word)

    return impl
