r"""An ``exp`` and a ``sin``/``cos`` pair that LLVM can vectorize, for the hot loops.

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

:func:`sin_cos` is the same idea for the lever paths' sines and cosines (one of each per link and
step, through two calls into the C library each): ``x = n pi/2 + r`` with ``n = round(2 x / pi)``
and ``pi/2`` in three parts (fdlibm's ``pio2_1`` and ``pio2_2``, 33 bits each, so that their
products with ``n`` are exact for ``|n| < 2^20``, and ``pio2_2t``), then fdlibm's polynomial kernels ``__kernel_sin`` and
``__kernel_cos`` on ``|r| <= pi/4`` (the cosine with fdlibm's split of ``1 - x^2/2`` that keeps
it within an ulp), and the quadrant ``n mod 4`` by selects. Valid for ``|x| <=``
:data:`SIN_COS_X_MAX`; :func:`sin_cos_any` takes the C library beyond it.

Accuracy: within 2 ulp of the C library's ``sin`` and ``cos`` over the whole range and within
1 ulp over ``|x| <= 100`` (tested in ``tests/test_math.py``); ``sin_cos(0) == (0, 1)``.

References
----------
Sun Microsystems (1993). fdlibm ``k_sin.c``, ``k_cos.c``, ``e_rem_pio2.c`` (the polynomials and
the constants ``pio2_1``, ``pio2_2``, ``pio2_2t``).

>>> s, c = sin_cos(1.0)
>>> abs(s - math.sin(1.0)) <= 2 * math.ulp(s), abs(c - math.cos(1.0)) <= 2 * math.ulp(c)
(True, True)
"""

from __future__ import annotations

import numpy as np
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


SIN_COS_X_MAX = 823549.6
"""Largest ``|x|`` [rad] :func:`sin_cos` takes: ``2^19 pi/2``, so ``|n| < 2^20``."""
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
"""First 33 bits of ``pi/2`` (fdlibm ``pio2_1``)."""
_PIO2_2 = 6.07710050630396597660e-11
"""The next 33 bits of ``pi/2`` (fdlibm ``pio2_2``)."""
_PIO2_2T = 2.02226624879595063154e-21
"""``pi/2 - _PIO2_1 - _PIO2_2`` (fdlibm ``pio2_2t``)."""
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_K1, _K2, _K3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_K4, _K5, _K6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_ROUND_2_20 = 1572864.0 * 2.0 ** 20
"""``1.5 * 2^40``: adding and subtracting it rounds a number below 2^39 to a multiple of 2^-12."""


@kernel(inline="always")
def sin_cos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` to within 2 ulp for ``|x| <=`` :data:`SIN_COS_X_MAX`, vectorizable (see
    the module docstring for the method); beyond that range the result is meaningless, use
    :func:`sin_cos_any`. NaN gives NaN."""
    n = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_2T
    z = r * r
    # fdlibm __kernel_sin(r, 0, 0)
    v = z * r
    ps = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    s = r + v * (_S1 + z * ps)
    # fdlibm __kernel_cos(r, 0): 1 - z/2 split as (1 - qx) - (z/2 - qx - z pc) for |r| >= 0.3,
    # with qx ~ |r|/4 cut to a multiple of 2^-12, so that both differences are exact
    pc = z * (_K1 + z * (_K2 + z * (_K3 + z * (_K4 + z * (_K5 + z * _K6)))))
    qx = 0.0 if z < 0.09 else (0.28125 if z > 0.6103515625 else
                               (0.25 * abs(r) + _ROUND_2_20) - _ROUND_2_20)
    c = (1.0 - qx) - ((0.5 * z - qx) - z * pc)
    q = n - 4.0 * ((n * 0.25 + _ROUND) - _ROUND)  # n mod 4 in {-2, -1, 0, 1, 2}
    q = q + 4.0 if q < 0.0 else q
    swap = (q == 1.0) | (q == 3.0)
    sin_x = c if swap else s
    cos_x = s if swap else c
    sin_x = -sin_x if q >= 2.0 else sin_x
    cos_x = -cos_x if (q == 1.0) | (q == 2.0) else cos_x
    return sin_x, cos_x


@kernel(inline="always")
def sin_cos_any(x: float) -> tuple[float, float]:
    """:func:`sin_cos` for any ``x``: the C library's ``sin`` and ``cos`` where ``|x| >``
    :data:`SIN_COS_X_MAX` (``inf`` gives NaN)."""
    if abs(x) <= SIN_COS_X_MAX:
        return sin_cos(x)
    return np.sin(x), np.cos(x)
