"""Bit tricks for the kernels that read an index image eight pixels at a time, as one 64-bit
word (``vision.index_image.as_words``): LLVM's count-trailing-zeros, count-leading-zeros and
population count, which numba has no public function for, as numba intrinsics, and the test of
which of a word's eight bytes hold anything."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba.extending import intrinsic

_TRUE = ir.Constant(ir.IntType(1), 1)  # (the zero-input-is-undefined flag: never given 0)


def _uint64_intrinsic(name: str, emit: Callable[[Any, Any], Any]) -> Any:
    """A numba intrinsic of one uint64 to one uint64, whose code ``emit(builder, value)``
    makes; ``name`` names its typing function (numba's templates are keyed by it)."""

    def typed(typingctx: Any, value: Any) -> Any:
        if value != numba.types.uint64:
            return None

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return emit(builder, args[0])

        return numba.types.uint64(numba.types.uint64), codegen

    typed.__name__ = typed.__qualname__ = name
    return intrinsic(typed)


#: The index of the lowest set bit of a non-zero uint64, in compiled code (one instruction on
#: x86-64 and ARMv8).
lowest_bit: Any = _uint64_intrinsic("lowest_bit", lambda b, v: b.cttz(v, _TRUE))

#: The index of the highest set bit of a non-zero uint64, in compiled code.
highest_bit: Any = _uint64_intrinsic(
    "highest_bit", lambda b, v: b.sub(ir.Constant(ir.IntType(64), 63), b.ctlz(v, _TRUE))
)

#: How many bits of a uint64 are set, in compiled code (one instruction where the CPU has
#: it, a few otherwise).
bit_count: Any = _uint64_intrinsic("bit_count", lambda b, v: b.ctpop(v))

#: Every bit of a uint64 (shifted, a mask of a word's first or last bytes or bits).
ALL_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
_LOW_7 = np.uint64(0x7F7F7F7F7F7F7F7F)  # each byte's low seven bits
_HIGH_1 = np.uint64(0x8080808080808080)  # each byte's high bit


@numba.njit(cache=True, inline="always")
def nonzero_bytes(word):
    """``word`` (a uint64) with each byte's high bit set where that byte is not zero and every
    other bit clear, without a branch: adding 0x7F to a byte's low seven bits carries into its
    high bit unless they are all zero, and the byte's own high bit is ORed in."""
    return (((word & _LOW_7) + _LOW_7) | word) & _HIGH_1
