r"""Normalized element curves of the Geyer-Herr muscle model (docs/model.md §2).

Every curve is written once, as a scalar compiled kernel (``f_l``, ``f_v``, ...) that the
integration kernels call, with its derivative beside it for the Newton solvers. The public
functions (:func:`force_length`, :func:`force_velocity`, ...) are NumPy-broadcasting ufuncs built
from those same kernels, with the shape constants as keyword arguments.

A curve scaled by a width or reference constant (``w``, ``eps_ref``, ``eps_pe``, ``eps_be``) is
written in a kernel whose name ends in ``_r`` and that takes the constant's reciprocal
(``f_l_r(l, 1 / w, c)``): the muscles' packed parameters hold those reciprocals
(:mod:`myotendon.params`), so the inner loops multiply instead of dividing. The kernel without
``_r`` takes the constant itself and calls it with ``1.0 / constant``, so a multiplication by the
correctly rounded reciprocal stands where the equation divides: the result may differ from the
division in the last bit or two.

All quantities here are dimensionless: lengths in units of ``l_opt``, velocities in units of
``v_max * l_opt`` (``-1`` is the maximum shortening speed, lengthening positive), forces in units
of ``F_max``.

References
----------
Geyer H, Seyfarth A, Blickhan R (2003). Positive force feedback in bouncing gaits?
Proc R Soc B 270:2173-2183. https://doi.org/10.1098/rspb.2003.2454
Geyer H, Herr H (2010). A muscle-reflex model that encodes principles of legged mechanics
produces human walking dynamics and muscle activities. IEEE TNSRE 18:263-273.
https://doi.org/10.1109/TNSRE.2010.2047592

Examples
--------
>>> from myotendon.curves import force_length, force_velocity, force_velocity_inverse
>>> float(force_length(1.0)), round(float(force_length(1.56)), 12)
(1.0, 0.05)
>>> float(force_velocity(-1.0)), float(force_velocity(1.0))
(0.0, 1.5)
>>> round(float(force_velocity_inverse(0.5)), 6)
-0.142857
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel, ufunc
from myotendon._math import exp

# Shape constants (docs/model.md §2); each is overridable per muscle in ``MuscleParams``.
W = 0.56
"""Width of the force-length bell, in l_opt."""
C = math.log(0.05)
"""Force-length exponent factor, ``ln(0.05)`` so that ``f_L(1 ± w) = 0.05``."""
N = 1.5
"""Eccentric force enhancement: ``f_V`` at the lengthening speed ``v_max``."""
K = 5.0
"""Curvature constant of the force-velocity relation."""
EPS_REF = 0.04
"""Tendon reference strain, ``f_SE(eps_ref) = 1``."""
EPS_PE = W
"""Parallel-element reference stretch, in l_opt (GH2010: ``eps_pe = w``)."""
EPS_BE = W / 2.0
"""Buffer-element reference compression, in l_opt (GH2010: ``eps_be = w / 2``)."""

ECC = 7.56
"""Aubert's factor in the eccentric branch of ``f_V`` (GSB2003)."""
EXT_SLOPE = 100.0
"""Slope of the linear extension of ``f_V`` beyond ``v_norm = 1`` (Geyer's simulation model)."""


# --- scalar kernels: the single definition of every curve --------------------------------------


@kernel
def f_l_r(l_ce_norm: float, inv_w: float, c: float) -> float:
    r"""Force-length relation, GSB2003 eq. 2: :math:`f_L = \exp(c |(l - 1)/w|^3)`, from
    ``inv_w = 1 / w`` (width ``w`` in l_opt).

    ``l_ce_norm`` in l_opt; returns the dimensionless active force capacity, ``f_L(1) = 1`` and
    ``f_L(1 ± w) = exp(c)``. ``c`` is stored as ``ln 0.05``, not 0.05.
    """
    x = abs((l_ce_norm - 1.0) * inv_w)
    return exp(c * x * x * x)


@kernel
def f_l(l_ce_norm: float, w: float, c: float) -> float:
    """Force-length relation :func:`f_l_r` from the width ``w`` [l_opt] itself."""
    return f_l_r(l_ce_norm, 1.0 / w, c)


@kernel
def dlog_f_l_r(l_ce_norm: float, inv_w: float, c: float) -> float:
    """Logarithmic derivative ``f_L' / f_L = 3 c x |x| / w`` [1/l_opt] with ``x = (l - 1)/w``
    (no ``exp``), from ``inv_w = 1 / w``."""
    x = (l_ce_norm - 1.0) * inv_w
    return 3.0 * c * x * abs(x) * inv_w


@kernel
def dlog_f_l(l_ce_norm: float, w: float, c: float) -> float:
    """:func:`dlog_f_l_r` from the width ``w`` [l_opt] itself."""
    return dlog_f_l_r(l_ce_norm, 1.0 / w, c)


@kernel
def df_l(l_ce_norm: float, w: float, c: float) -> float:
    """Derivative of :func:`f_l` with respect to ``l_ce_norm``."""
    return f_l(l_ce_norm, w, c) * dlog_f_l(l_ce_norm, w, c)


@kernel
def f_v(v_norm: float, n: float, k: float) -> float:
    r"""Force-velocity relation, GSB2003 eq. 3 with GH2010's extension (docs/model.md §2).

    ``v_norm = v_ce / (v_max l_opt)``, lengthening positive. Shortening (``v < 0``):
    :math:`(1 + v)/(1 - K v)`, 0 at and beyond ``v = -1``. Lengthening (``0 <= v <= 1``):
    :math:`N + (N - 1)(v - 1)/(7.56 K v + 1)`, reaching ``N`` at ``v = 1``. Beyond ``v = 1``: the
    line :math:`N + 100 (v - 1)`. The slope jumps at ``v = 0`` (``1 + K`` against
    ``(N - 1)(1 + 7.56 K)``): that is the model.
    """
    # Clamps and one division with the operands of the branch that applies, not an if-chain
    # (the same numbers, up to where a fused multiply-add rounds): loops over muscles calling
    # this vectorize. At v = -1, (1 - 1)/... = 0.
    v = min(max(v_norm, -1.0), 1.0)
    shortening = v < 0.0
    num = 1.0 + v if shortening else (n - 1.0) * (v - 1.0)
    den = 1.0 - k * v if shortening else ECC * k * v + 1.0
    f = (0.0 if shortening else n) + num / den
    return f if v_norm <= 1.0 else n + EXT_SLOPE * (v_norm - 1.0)


@kernel
def df_v(v_norm: float, n: float, k: float) -> float:
    """Derivative of :func:`f_v` with respect to ``v_norm`` (the right derivative at 0)."""
    # branch-free like f_v
    v = min(max(v_norm, -1.0), 1.0)
    shortening = v < 0.0
    d = 1.0 - k * v if shortening else ECC * k * v + 1.0
    num = 1.0 + k if shortening else (n - 1.0) * (1.0 + ECC * k)
    slope = num / (d * d)
    return (slope if v_norm > -1.0 else 0.0) if v_norm <= 1.0 else EXT_SLOPE


@kernel
def f_v_inv(f_v_norm: float, n: float, k: float) -> float:
    r"""Inverse force-velocity relation (docs/model.md §2): the ``v_norm`` at which ``f_V = f_v_norm``.

    ``y <= 1``: :math:`(y - 1)/(1 + K y)` (``-1`` at ``y = 0``; arguments below 0 give ``-1``);
    ``1 < y <= N``: :math:`(y - 1)/(N - 1 - 7.56 K (y - N))`; ``y > N``: :math:`1 + (y - N)/100`.
    The closed eccentric form is never evaluated above ``N``, where it turns singular at
    ``N + (N - 1)/(7.56 K)``.
    """
    # Written with clamps and one choice of denominator instead of an if-chain (the same numbers,
    # up to fused multiply-add rounding): a loop over muscles that calls it then vectorizes.
    # Below 0 the clamp gives (0 - 1)/1 = -1.
    y = min(max(f_v_norm, 0.0), n)
    den = 1.0 + k * y if y <= 1.0 else n - 1.0 - ECC * k * (y - n)
    v = (y - 1.0) / den
    return v if f_v_norm <= n else 1.0 + (f_v_norm - n) / EXT_SLOPE


@kernel
def f_se_r(strain: float, inv_eps_ref: float) -> float:
    r"""Series-elastic (tendon) force, GSB2003 eq. 5: :math:`(\varepsilon/\varepsilon_{ref})^2`
    in F_max, from ``inv_eps_ref = 1 / eps_ref`` (dimensionless).

    ``strain = (l_see - l_slack) / l_slack``; 0 for a slack tendon (``strain <= 0``).
    """
    if strain <= 0.0:
        return 0.0
    x = strain * inv_eps_ref
    return x * x


@kernel
def f_se(strain: float, eps_ref: float) -> float:
    """Tendon force :func:`f_se_r` from the reference strain ``eps_ref`` itself."""
    return f_se_r(strain, 1.0 / eps_ref)


@kernel
def f_se_inv(f_se_norm: float, eps_ref: float) -> float:
    """Inverse of :func:`f_se` on its taut branch: the strain ``eps_ref sqrt(f)`` that carries
    the force ``f`` (F_max units); 0 for ``f <= 0`` (a tendon at slack length)."""
    # max() keeps sqrt off negative numbers even where the compiled loop evaluates it early
    return eps_ref * math.sqrt(max(f_se_norm, 0.0))


@kernel
def df_se_r(strain: float, inv_eps_ref: float) -> float:
    """Derivative of :func:`f_se_r` with respect to the strain, from ``inv_eps_ref = 1 / eps_ref``."""
    if strain <= 0.0:
        return 0.0
    return 2.0 * strain * inv_eps_ref * inv_eps_ref


@kernel
def df_se(strain: float, eps_ref: float) -> float:
    """Derivative of :func:`f_se` with respect to the strain."""
    return df_se_r(strain, 1.0 / eps_ref)


@kernel
def f_pe_r(l_ce_norm: float, inv_eps_pe: float) -> float:
    r"""Parallel-elastic force shape, GH2010: :math:`((l - 1)/\varepsilon_{PE})^2` for ``l > 1``
    (``l`` in l_opt, F_max units), from ``inv_eps_pe = 1 / eps_pe`` [1/l_opt].

    The normalized form of docs/model.md §2. In the ``"gh2010"``
    formulation the element force is this times ``f_V`` (see :mod:`myotendon.mtu`).
    """
    if l_ce_norm <= 1.0:
        return 0.0
    x = (l_ce_norm - 1.0) * inv_eps_pe
    return x * x


@kernel
def f_pe(l_ce_norm: float, eps_pe: float) -> float:
    """Parallel-elastic force shape :func:`f_pe_r` from ``eps_pe`` [l_opt] itself."""
    return f_pe_r(l_ce_norm, 1.0 / eps_pe)


@kernel
def df_pe_r(l_ce_norm: float, inv_eps_pe: float) -> float:
    """Derivative of :func:`f_pe_r` with respect to ``l_ce_norm``, from ``inv_eps_pe = 1 / eps_pe``."""
    if l_ce_norm <= 1.0:
        return 0.0
    return 2.0 * (l_ce_norm - 1.0) * inv_eps_pe * inv_eps_pe


@kernel
def df_pe(l_ce_norm: float, eps_pe: float) -> float:
    """Derivative of :func:`f_pe` with respect to ``l_ce_norm``."""
    return df_pe_r(l_ce_norm, 1.0 / eps_pe)


@kernel
def f_be_r(l_ce_norm: float, w: float, inv_eps_be: float) -> float:
    r"""Buffer-elastic force, GH2010: :math:`((l - (1 - w))/\varepsilon_{BE})^2` for ``l < 1 - w``
    (``l``, ``w`` in l_opt, F_max units), from ``inv_eps_be = 1 / eps_be`` [1/l_opt].

    Resists the fibre's collapse below the force-length range; it grows quadratically to
    ``((1 - w)/eps_be)^2`` at zero length.
    """
    x = l_ce_norm - (1.0 - w)
    if x >= 0.0:
        return 0.0
    x = x * inv_eps_be
    return x * x


@kernel
def f_be(l_ce_norm: float, w: float, eps_be: float) -> float:
    """Buffer-elastic force :func:`f_be_r` from ``eps_be`` [l_opt] itself."""
    return f_be_r(l_ce_norm, w, 1.0 / eps_be)


@kernel
def df_be_r(l_ce_norm: float, w: float, inv_eps_be: float) -> float:
    """Derivative of :func:`f_be_r` with respect to ``l_ce_norm`` (non-positive), from
    ``inv_eps_be = 1 / eps_be``."""
    x = l_ce_norm - (1.0 - w)
    if x >= 0.0:
        return 0.0
    return 2.0 * x * inv_eps_be * inv_eps_be


@kernel
def df_be(l_ce_norm: float, w: float, eps_be: float) -> float:
    """Derivative of :func:`f_be` with respect to ``l_ce_norm`` (non-positive)."""
    return df_be_r(l_ce_norm, w, 1.0 / eps_be)


# --- broadcasting ufuncs over the same kernels -------------------------------------------------

# No signatures: each ufunc compiles (or loads from the cache) on its first call, so importing
# the package does not pay for eleven ufuncs it may never use.
_F3: list[str] = []
_F2: list[str] = []


@ufunc(_F3)
def _u_f_l(x, w, c):
    return f_l(x, w, c)


@ufunc(_F3)
def _u_df_l(x, w, c):
    return df_l(x, w, c)


@ufunc(_F3)
def _u_f_v(x, n, k):
    return f_v(x, n, k)


@ufunc(_F3)
def _u_df_v(x, n, k):
    return df_v(x, n, k)


@ufunc(_F3)
def _u_f_v_inv(x, n, k):
    return f_v_inv(x, n, k)


@ufunc(_F2)
def _u_f_se(x, e):
    return f_se(x, e)


@ufunc(_F2)
def _u_df_se(x, e):
    return df_se(x, e)


@ufunc(_F2)
def _u_f_se_inv(x, e):
    return f_se_inv(x, e)


@ufunc(_F2)
def _u_f_pe(x, e):
    return f_pe(x, e)


@ufunc(_F2)
def _u_df_pe(x, e):
    return df_pe(x, e)


@ufunc(_F3)
def _u_f_be(x, w, e):
    return f_be(x, w, e)


@ufunc(_F3)
def _u_df_be(x, w, e):
    return df_be(x, w, e)


def _call(uf, x: ArrayLike, *consts: float) -> NDArray[np.float64] | np.float64:
    """Apply a ufunc to ``x`` as float64 (so one compiled loop serves every input), a scalar
    for a scalar input."""
    out = uf(np.asarray(x, dtype=np.float64), *(np.asarray(c, dtype=np.float64) for c in consts))
    return out if np.ndim(out) else np.float64(out)


def force_length(l_ce_norm: ArrayLike, *, w: float = W, c: float = C) -> NDArray[np.float64]:
    """Force-length relation ``f_L`` (see :func:`f_l`), broadcasting over ``l_ce_norm``.

    >>> round(float(force_length(1.0 - 0.56)), 12)
    0.05
    """
    return _call(_u_f_l, l_ce_norm, w, c)


def force_length_derivative(l_ce_norm: ArrayLike, *, w: float = W, c: float = C):
    """``d f_L / d l_ce_norm`` (see :func:`df_l`)."""
    return _call(_u_df_l, l_ce_norm, w, c)


def force_velocity(v_norm: ArrayLike, *, n: float = N, k: float = K) -> NDArray[np.float64]:
    """Force-velocity relation ``f_V`` (see :func:`f_v`), broadcasting over ``v_norm``.

    >>> [round(float(y), 4) for y in force_velocity([0.05, 0.1, 0.2, 0.5])]
    [1.3356, 1.4059, 1.4533, 1.4874]
    """
    return _call(_u_f_v, v_norm, n, k)


def force_velocity_derivative(v_norm: ArrayLike, *, n: float = N, k: float = K):
    """``d f_V / d v_norm`` (see :func:`df_v`)."""
    return _call(_u_df_v, v_norm, n, k)


def force_velocity_inverse(f_v_norm: ArrayLike, *, n: float = N, k: float = K):
    """Inverse force-velocity relation ``f_V^-1`` (see :func:`f_v_inv`).

    >>> [round(float(v), 6) for v in force_velocity_inverse([0.0, 1.0, 1.1, 1.5])]
    [-1.0, 0.0, 0.006402, 1.0]
    """
    return _call(_u_f_v_inv, f_v_norm, n, k)


def tendon_force(strain: ArrayLike, *, eps_ref: float = EPS_REF) -> NDArray[np.float64]:
    """Tendon force ``f_SE`` from the strain (see :func:`f_se`).

    >>> float(tendon_force(0.04)), float(tendon_force(-0.01))
    (1.0, 0.0)
    """
    return _call(_u_f_se, strain, eps_ref)


def tendon_strain(f_se_norm: ArrayLike, *, eps_ref: float = EPS_REF) -> NDArray[np.float64]:
    """Tendon strain that carries a force (F_max units): the inverse of :func:`tendon_force`.

    >>> float(tendon_strain(1.0)), float(tendon_strain(0.0))
    (0.04, 0.0)
    """
    return _call(_u_f_se_inv, f_se_norm, eps_ref)


def tendon_force_derivative(strain: ArrayLike, *, eps_ref: float = EPS_REF):
    """``d f_SE / d strain`` (see :func:`df_se`)."""
    return _call(_u_df_se, strain, eps_ref)


def parallel_force(l_ce_norm: ArrayLike, *, eps_pe: float = EPS_PE) -> NDArray[np.float64]:
    """Parallel-elastic force shape ``f_PE`` (see :func:`f_pe`).

    >>> float(parallel_force(1.0)), round(float(parallel_force(1.56)), 12)
    (0.0, 1.0)
    """
    return _call(_u_f_pe, l_ce_norm, eps_pe)


def parallel_force_derivative(l_ce_norm: ArrayLike, *, eps_pe: float = EPS_PE):
    """``d f_PE / d l_ce_norm`` (see :func:`df_pe`)."""
    return _call(_u_df_pe, l_ce_norm, eps_pe)


def buffer_force(l_ce_norm: ArrayLike, *, w: float = W, eps_be: float = EPS_BE):
    """Buffer-elastic force ``f_BE`` (see :func:`f_be`).

    >>> float(buffer_force(0.44)), round(float(buffer_force(0.16)), 12)
    (0.0, 1.0)
    """
    return _call(_u_f_be, l_ce_norm, w, eps_be)


def buffer_force_derivative(l_ce_norm: ArrayLike, *, w: float = W, eps_be: float = EPS_BE):
    """``d f_BE / d l_ce_norm`` (see :func:`df_be`)."""
    return _call(_u_df_be, l_ce_norm, w, eps_be)
