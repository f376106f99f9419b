r"""An ``exp`` that LLVM can vectorize, for the hot loops over many muscles.

Numba lowers :func:`math.exp` to a call into the C library, one number at a time: the loop
vectorizer can only turn it into SIMD code through a vector maths library (Intel SVML), which the
llvmlite wheels on PyPI do not include. With one ``exp`` per muscle in the force-length relation,
that single call kept every loop over muscles scalar. :func:`exp` here is plain arithmetic
(branch-free, no table, no call), so a loop over muscles that uses it vectorizes as a whole.

Method (Cody & Waite 1980; the same scheme as fdlibm's ``e_exp.c``): write
``x = k ln 2 + r`` with integer ``k = round(x / ln 2)`` and ``|r| <= ln 2 / 2``, using ``ln 2``
split in two parts so that ``r`` is exact to about 2^-60; then ``exp(x) = 2^k exp(r)``, with
``exp(r)`` from its Taylor polynomial of degree 13 (truncation error below 6e-18 relative)
evaluated by Estrin's scheme, and ``2^k`` built from the bits of the exponent field. ``2^k`` is
applied as two factors, so ``k`` down to -1075 (subnormal results) and up to 1024 (overflow to
``inf``) come out right.

Accuracy: within 2 ulp of the C library's result over the normal range and within one step of
it in the subnormal range (tested against NumPy's and :func:`math.exp` in
``tests/test_math.py``); ``exp(0) == 1`` exactly; ``-inf`` -> 0, ``inf`` -> ``inf``, NaN -> NaN.

References
----------
Cody WJ, Waite W (1980). Software Manual for the Elementary Functions. Prentice-Hall.
Sun Microsystems (1993). fdlibm ``e_exp.c`` (the constants ``ln2_hi``, ``ln2_lo``).

>>> import math
>>> exp(0.0), exp(1.0) == math.exp(1.0), exp(-1000.0), exp(1000.0)
(1.0, True, 0.0, inf)
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from myotendon._jit import kernel

LOG2_E = 1.4426950408889634
"""``1 / ln 2``."""
LN2_HI = 6.93147180369123816490e-01
"""Leading bits of ``ln 2`` (fdlibm ``ln2_hi``: ``k LN2_HI`` is exact for ``|k| < 2^11``)."""
LN2_LO = 1.90821492927058770002e-10
"""``ln 2 - LN2_HI`` (fdlibm ``ln2_lo``)."""
X_MIN = -1080.0
"""Below this ``exp`` is 0 in double precision (the clamp keeps ``k`` in range)."""
X_MAX = 720.0
"""Above this ``exp`` is ``inf`` in double precision."""
_ROUND = 6755399441055744.0
"""``1.5 * 2^52``: adding and subtracting it rounds a double of magnitude below 2^51 to an integer."""

# 1/j! for j = 0..13, for the Horner evaluation of exp(r)
_INV_FACT = (
    1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5040.0,
    1.0 / 40320.0, 1.0 / 362880.0, 1.0 / 3628800.0, 1.0 / 39916800.0, 1.0 / 479001600.0,
    1.0 / 6227020800.0,
)
_C0, _C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8, _C9, _C10, _C11, _C12, _C13 = _INV_FACT


@intrinsic
def _pow2(typingctx, k):  # noqa: ARG001 (the typing context is Numba's calling convention)
    """``2.0 ** k`` for an integer-valued float ``k`` in [-1022, 1023], from its exponent bits."""
    if not isinstance(k, types.Float):
        return None
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):  # noqa: ARG001
        i64 = ir.IntType(64)
        biased = builder.add(builder.fptosi(args[0], i64), ir.Constant(i64, 1023))
        return builder.bitcast(builder.shl(biased, ir.Constant(i64, 52)), ir.DoubleType())

    return sig, codegen


@kernel(inline="always")
def exp(x: float) -> float:
    """``e ** x`` to within 2 ulp, vectorizable (see the module docstring for the method)."""
    xc = min(max(x, X_MIN), X_MAX)
    # round(x / ln 2) by the 1.5 * 2^52 trick: no float-int-float round trip on the critical path
    k = (xc * LOG2_E + _ROUND) - _ROUND
    r = (xc - k * LN2_HI) - k * LN2_LO
    # Estrin's scheme: the same polynomial as Horner's rule with a third of its dependency chain,
    # which matters where exp sits in a Newton iteration (latency) rather than a loop (throughput)
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    s0 = (_C0 + _C1 * r) + (_C2 + _C3 * r) * r2
    s1 = (_C4 + _C5 * r) + (_C6 + _C7 * r) * r2
    s2 = (_C8 + _C9 * r) + (_C10 + _C11 * r) * r2
    s3 = _C12 + _C13 * r
    p = (s0 + s1 * r4) + (s2 + s3 * r4) * r8
    k1 = float(int(k * 0.5))
    y = p * _pow2(k1) * _pow2(k - k1)
    return x if x != x else y
