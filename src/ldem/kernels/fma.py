"""Fused multiply-add, written out where the kernels use it (x86-64 FMA3 through llvm.fma).

The kernels do not let the compiler fuse multiplies and adds on its own (fast-math
"contract"): where it fuses depends on what a function is inlined into, so the readable step
and the compiled driver (ldem.kernels.driver), which inline the same kernels into different
code, could round differently. An explicit :func:`fma` rounds once, the same everywhere.
"""

from __future__ import annotations

import llvmlite.ir as ir
import numba as nb
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c [float64], rounded once."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        a_, b_, c_ = (context.cast(builder, v, t, types.float64) for v, t in zip(args, signature.args))
        return builder.call(fn, [a_, b_, c_])

    return sig, codegen


@nb.njit(cache=True, inline="always")
def dot3(a0, b0, a1, b1, a2, b2):
    """a0 b0 + a1 b1 + a2 b2 with two fused multiply-adds."""
    return fma(a0, b0, fma(a1, b1, a2 * b2))
