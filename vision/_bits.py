"""Bit tricks for the kernels that read an index image eight pixels at a time, as one 64-bit
word (``vision.index_image.as_words``): LLVM's count-trailing-zeros, count-leading-zeros and
population count, which numba has no public function for, as numba intrinsics."""

from __future__ import annotations

from typing import Any

import numba
from llvmlite import ir
from numba.extending import intrinsic


def _lowest_bit_typed(typingctx: Any, value: Any) -> Any:
    """``lowest_bit``'s typing and code: a uint64 in, LLVM's ``cttz`` of it out."""
    if value != numba.types.uint64:
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))

    return numba.types.uint64(numba.types.uint64), codegen


#: The index of the lowest set bit of a non-zero uint64, in compiled code (one instruction on
#: x86-64 and ARMv8; numba has no public function for it).
lowest_bit: Any = intrinsic(_lowest_bit_typed)


def _highest_bit_typed(typingctx: Any, value: Any) -> Any:
    """``highest_bit``'s typing and code: a uint64 in, 63 less LLVM's ``ctlz`` of it out."""
    if value != numba.types.uint64:
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        zeros = builder.ctlz(args[0], ir.Constant(ir.IntType(1), 1))
        return builder.sub(ir.Constant(ir.IntType(64), 63), zeros)

    return numba.types.uint64(numba.types.uint64), codegen


#: The index of the highest set bit of a non-zero uint64, in compiled code.
highest_bit: Any = intrinsic(_highest_bit_typed)


def _bit_count_typed(typingctx: Any, value: Any) -> Any:
    """``bit_count``'s typing and code: a uint64 in, LLVM's ``ctpop`` of it out."""
    if value != numba.types.uint64:
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ctpop(args[0])

    return numba.types.uint64(numba.types.uint64), codegen


#: How many bits of a uint64 are set, in compiled code (one instruction where the CPU has
#: it, a few otherwise).
bit_count: Any = intrinsic(_bit_count_typed)
