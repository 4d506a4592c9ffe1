"""A vectorisable ``exp`` for the LME kernels (within 1.01 ulp of libm's on x <= 0).

numba calls libm's scalar ``exp`` (no SVML here), which LLVM cannot vectorise; in the
LME Newton loop that call was more than half of the time. :func:`exp_nonpositive`
is the textbook reduction ``exp(x) = 2^n exp(r)``, ``n = rint(x / ln 2)``,
``|r| <= ln(2)/2`` (Cody-Waite split of ln 2), the degree-13 Taylor polynomial of
``exp(r)`` (truncation below 5e-18 relative) and ``2^n`` built in the exponent bits,
all branch-free so that a loop of it vectorises. Arguments below -708 (where ``2^n``
would need a subnormal) give 0, NaN gives NaN; the LME kernels only pass ``f - max f <= 0``, and a
weight below 1e-307 next to the maximal one (weight 1) changes no sum.
``tests/basis/test_lean_kernel.py`` checks it against ``numpy.exp``.
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import intrinsic, njit

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 rounded to 32 bits: n * _LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
#: Below this argument the result is 0 (2^n would be subnormal).
EXP_MIN_ARG = -708.0


@intrinsic
def _bits_to_float(typingctx, bits):  # pragma: no cover - compiled
    """Reinterpret an int64 as a float64 (the LLVM bitcast numba has no function for)."""
    from llvmlite import ir
    from numba import types

    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@njit(cache=True, inline="always")
def exp_nonpositive(x):  # pragma: no cover - compiled
    """``exp(x)`` for ``x <= 0`` (also right up to x = 709), branch-free; 0 below -708."""
    xc = max(x, EXP_MIN_ARG)
    n = np.rint(xc * _LOG2E)
    r = (xc - n * _LN2_HI) - n * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    e = p * _bits_to_float((np.int64(n) + 1023) << 52)
    # select, not branch (vectorises); NaN stays NaN
    return e if x >= EXP_MIN_ARG else (0.0 if x < EXP_MIN_ARG else x)


@njit(cache=True)
def exp_array(x):  # pragma: no cover - compiled
    """:func:`exp_nonpositive` of every element of a 1D array (for the tests)."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = exp_nonpositive(x[i])
    return out
