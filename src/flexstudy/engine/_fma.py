"""``fma(a, b, c) = a * b + c`` with one rounding for floats (LLVM's ``llvm.fma.f64``), for the kernels.

The kernels (:mod:`flexstudy.engine.kernels`) are compiled without fast-math flags, so LLVM fuses no
multiply-add on its own (where it would, it was seen to decide differently for the code Numba
compiles in-process and the same code loaded from its cache).  The hot sums (the matrix product,
the affine pieces at the nodes) call this function instead: the fusion is then written in the
source, in the same places for every kernel, and the results stay a function of the source.
Complex arguments get the plain ``a * b + c`` (two roundings).
"""

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload
from llvmlite import ir


@intrinsic
def _fma_f64(typingctx, a, b, c):
    if not all(isinstance(x, types.Float) for x in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d, d]), "llvm.fma.f64")
        vals = [context.cast(builder, v, t, types.float64) for v, t in zip(args, signature.args)]
        return builder.call(fn, vals)

    return sig, codegen


def fma(a, b, c):
    """a * b + c, fused (one rounding) for real floats; plain Python outside compiled code."""
    return a * b + c


@overload(fma, inline="always")
def _fma_overload(a, b, c):
    if all(isinstance(x, types.Float) for x in (a, b, c)):
        return lambda a, b, c: _fma_f64(a, b, c)
    return lambda a, b, c: a * b + c
