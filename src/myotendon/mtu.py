r"""One muscle-tendon unit: element forces, the fibre velocity and the static equilibrium (docs/model.md §1, §5).

The compiled kernels take the packed parameter array ``p`` (shape ``(N_PARAMS, n_muscles)``, see
:mod:`myotendon.params`) and a muscle index ``i``; they never raise, and report failure as a
status code. The public functions below them validate once, broadcast over muscles and raise.

Formulations (docs/model.md §1), chosen by name:

``"gh2010"`` (default): :math:`F_{SE} = F_{CE} + F_{PE} - F_{BE}` with the parallel element scaled
by :math:`f_V` and a buffer element, so the balance solved for the velocity is
:math:`f_{SE} + f_{BE} = f_V(v)\,(a f_L + f_{PE})`.

``"geyer2003"`` (Geyer, Seyfarth & Blickhan 2003): :math:`F_{SE} = F_{CE} + F_{max} f_{PE}`, no
buffer, :math:`v = f_V^{-1}((f_{SE} - f_{PE}) / (a f_L))` with the argument clamped to ``[0, N]``.

>>> from myotendon.presets import geyer_herr_2010
>>> from myotendon.mtu import equilibrium, mtu_forces
>>> vas = geyer_herr_2010().select(["VAS"])
>>> l_ce = equilibrium(vas, l_mtu=0.31, a=1.0)
>>> f = mtu_forces(vas, l_mtu=0.31, l_ce=l_ce, v_ce=0.0, a=1.0)
>>> bool(abs(f["f_se"][0] - (f["f_ce"][0] + f["f_pe"][0] - f["f_be"][0])) < 1e-6)
True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.checks import column
from myotendon.curves import (
    df_be_r,
    df_pe_r,
    df_se_r,
    df_v,
    dlog_f_l_r,
    f_be,
    f_be_r,
    f_l,
    f_l_r,
    f_pe,
    f_pe_r,
    f_se,
    f_se_r,
    f_v,
    f_v_inv,
)
from myotendon.errors import EquilibriumError, bad
from myotendon.params import (
    P_C,
    P_EPS_BE,
    P_EPS_PE,
    P_EPS_REF,
    P_F_MAX,
    P_INV_EPS_BE,
    P_INV_EPS_PE,
    P_INV_EPS_REF,
    P_INV_L_OPT,
    P_INV_L_SLACK,
    P_INV_W,
    P_K,
    P_L_OPT,
    P_L_SLACK,
    P_N,
    P_V_MAX,
    P_W,
    MusclesLike,
    as_muscle_set,
)

GH2010, GEYER2003 = 0, 1
FORMULATIONS: dict[str, int] = {"gh2010": GH2010, "geyer2003": GEYER2003}
"""Formulation name -> the code the kernels take."""

DEN_MIN = 1e-12
"""Numerical floor (not physics) on the force-velocity denominator of the explicit relation.

It keeps ``v_ce`` finite when ``a f_L + f_PE`` vanishes. The explicit methods stay accurate
down to ``a = 1e-6`` at dt = 0.1 ms (measured: tendon-force error below 2e-5 F_max against the
implicit method at 10 us, fibre at 0.5-0.9 l_opt); at ``a = 0`` with ``l_ce <= l_opt`` the
relation itself is singular and they overshoot the fibre by many ``l_opt`` in one step while
the tendon is slack (see :data:`EXPLICIT_A_MIN`). The implicit method does not use it (docs/model.md §5)."""

EXPLICIT_A_MIN = 1e-6
"""Smallest activation at which ``"euler"`` and ``"rk4"`` are documented safe; below it
:func:`myotendon.simulate.simulate` warns and points to ``"implicit"``."""

L_CE_MIN_NORM = 1e-9
"""Numerical floor on ``l_ce / l_opt``: fibre lengths are kept positive (docs/model.md §5)."""

EQ_OK, EQ_NO_ROOT, EQ_MAX_ITER = 0, 1, 2
EQ_MESSAGES = {
    EQ_OK: "converged",
    EQ_NO_ROOT: "no static equilibrium with a positive fibre length",
    EQ_MAX_ITER: "did not converge",
}

_MAX_IT = 100
EQ_R_TOL = 1e-13
"""Static-equilibrium residual accepted as converged, in units of F_max."""
STEP_R_TOL = 1e-10
"""Residual accepted in an implicit step, in units of F_max: four orders below the smallest
error the implicit method makes per step at dt = 0.1 ms, and one Newton iteration cheaper in
transients than the static tolerance. A held static equilibrium is kept to 1e-16."""
_X_TOL = 1e-10
"""Newton step [l_opt] after which the updated length is accepted. Newton converges
quadratically, so the length is then exact to ~1e-20 l_opt; where the root sits at the kink of
f_V at v = 0 it is linear there, and the residual left is below 1e-7 F_max at dt = 1 ms."""
STEP_Q_TOL = 1e-7
"""Newton step [l_opt] below which an implicit step takes the Newton point without evaluating
the balance there (:func:`newton_iteration`'s ``q_tol``), when the step stays on one side of
the kink of f_V at v = 0. There the balance is smooth (its other elements have a bounded second
derivative), Newton converges quadratically, and the point is within about
``|R''| / (2 |R'|) step^2`` of the root: over the 70,000 muscle-steps of a 6 s walk at most
1.6e-10 l_opt from the root the strict test (:data:`_X_TOL`) finds. It saves one balance
evaluation in most steps (docs/walker.md §12)."""
STEP_Q_SLOPE = 1.0
"""Least slope ``-R' l_opt`` [F_max per l_opt] at which :data:`STEP_Q_TOL` applies. Where the
balance is nearly flat (a resting muscle whose tendon is just taut: ``R'`` vanishes at a double
root) Newton is only linear and its step says little about the error; the strict tests decide
there."""


def formulation_code(formulation: str) -> int:
    """Code of a formulation name; unknown names raise with the list of known ones."""
    try:
        return FORMULATIONS[formulation]
    except (KeyError, TypeError):
        raise bad("formulation", f"one of {sorted(FORMULATIONS)}", formulation) from None


# --- kernels -----------------------------------------------------------------------------------


@kernel(inline="always")
def strain(p, i, l_mtu, l_ce):
    """Tendon strain ``(l_mtu - l_ce - l_slack) / l_slack`` (docs/model.md §1), dimensionless."""
    # the packed reciprocal, not a division: see myotendon.curves
    return (l_mtu - l_ce - p[P_L_SLACK, i]) * p[P_INV_L_SLACK, i]


@kernel(inline="always")
def tendon_force(p, i, l_mtu, l_ce):
    """Tendon force ``F_SE = F_max f_SE((l_mtu - l_ce - l_slack) / l_slack)`` [N] (docs/model.md §1), which
    is the muscle force ``F_M``; inlined into its caller (:func:`tension` is the same as a call)."""
    return p[P_F_MAX, i] * f_se_r(strain(p, i, l_mtu, l_ce), p[P_INV_EPS_REF, i])


@kernel
def tension(p, i, l_mtu, l_ce):
    """Tendon force ``F_SE = F_max f_SE((l_mtu - l_ce - l_slack) / l_slack)`` [N] (docs/model.md §1), which
    is the muscle force ``F_M``: :func:`tendon_force` as a call of its own."""
    return tendon_force(p, i, l_mtu, l_ce)


@kernel(inline="always")
def taut_length(p, i, form, l_mtu):
    """Longest fibre [m] at which the balance can still pull: beyond it the tendon is slack and
    (``gh2010``) the buffer is off, so ``R <= 0``. The upper end of every bracket (docs/model.md §5)."""
    # parameters first, before the branch (see v_ce_explicit)
    x_slack = l_mtu - p[P_L_SLACK, i]
    x_buffer = (1.0 - p[P_W, i]) * p[P_L_OPT, i]
    return max(x_slack, x_buffer) if form == GH2010 else x_slack


@kernel(inline="always")
def element_forces(p, i, form, l_mtu, l_ce, v_ce, a):
    """Element forces ``(F_CE, F_PE, F_BE, F_SE)`` in N from the state (docs/model.md §1).

    ``l_mtu``, ``l_ce`` in m, ``v_ce`` in m/s (lengthening positive), ``a`` in [0, 1]. Inlined
    into its caller, so that a loop over muscles that needs the forces (the energy meter)
    vectorizes; :func:`forces` is the same as a call of its own.
    """
    # parameters first, before the branch (see v_ce_explicit)
    f_max = p[P_F_MAX, i]
    l_opt = p[P_L_OPT, i]
    w, c, n, k = p[P_W, i], p[P_C, i], p[P_N, i], p[P_K, i]
    inv_w, inv_eps_pe, inv_eps_be = p[P_INV_W, i], p[P_INV_EPS_PE, i], p[P_INV_EPS_BE, i]
    x = l_ce * p[P_INV_L_OPT, i]
    v = v_ce / (p[P_V_MAX, i] * l_opt)
    f_t = tendon_force(p, i, l_mtu, l_ce)
    fv = f_v(v, n, k)
    f_ce = a * f_max * f_l_r(x, inv_w, c) * fv
    f_par = f_max * f_pe_r(x, inv_eps_pe)
    if form == GH2010:
        f_par *= fv
        f_buf = f_max * f_be_r(x, w, inv_eps_be)
    else:
        f_buf = 0.0
    return f_ce, f_par, f_buf, f_t


@kernel
def forces(p, i, form, l_mtu, l_ce, v_ce, a):
    """Element forces ``(F_CE, F_PE, F_BE, F_SE)`` in N from the state (docs/model.md §1):
    :func:`element_forces` as a call of its own.

    ``l_mtu``, ``l_ce`` in m, ``v_ce`` in m/s (lengthening positive), ``a`` in [0, 1].
    """
    return element_forces(p, i, form, l_mtu, l_ce, v_ce, a)


@kernel(inline="always")
def v_ce_explicit(p, i, form, a, l_mtu, l_ce):
    """Fibre velocity [m/s] from the inverse force-velocity relation (docs/model.md §1).

    ``gh2010``: ``v = v_max l_opt f_V^-1((f_SE + f_BE) / (a f_L + f_PE))``; ``geyer2003``:
    ``v = v_max l_opt f_V^-1(clamp((f_SE - f_PE) / (a f_L), 0, N))``. The denominator is floored
    at :data:`DEN_MIN` (a numerical guard; see there for the smallest safe ``a``).
    """
    # Every parameter is read first, before any branch or call of a kernel that is not inlined
    # (its error check is a branch too): Numba's reference to ``p`` in this inlined function then
    # starts and ends in one block, where its refcount pair is pruned early enough for a loop
    # over muscles calling this to vectorize; a pair left across a branch stays in the loop as
    # two opaque calls, and the loop stays scalar. The same rule holds for every kernel inlined
    # into a loop over muscles.
    eps = strain(p, i, l_mtu, l_ce)
    l_opt, w, n, k = p[P_L_OPT, i], p[P_W, i], p[P_N, i], p[P_K, i]
    c, eps_ref, eps_pe, eps_be = p[P_C, i], p[P_EPS_REF, i], p[P_EPS_PE, i], p[P_EPS_BE, i]
    v_scale = p[P_V_MAX, i] * l_opt
    x = l_ce / l_opt
    fse = f_se(eps, eps_ref)
    fpe = f_pe(x, eps_pe)
    fl = f_l(x, w, c)
    if form == GH2010:
        y = (fse + f_be(x, w, eps_be)) / max(a * fl + fpe, DEN_MIN)
    else:
        y = (fse - fpe) / max(a * fl, DEN_MIN)
        y = min(max(y, 0.0), n)
    return v_scale * f_v_inv(y, n, k)


@kernel(inline="always")
def balance_residual(p, i, form, l_mtu, a, l_ce, l_ce_old, inv_h):
    """Force balance ``R`` (units of F_max) at fibre length ``l_ce`` and its derivative [1/m].

    The fibre velocity is the backward difference ``v_norm = (l_ce - l_ce_old) * inv_h`` with
    ``inv_h = 1 / (dt v_max l_opt)`` (docs/model.md §4); ``inv_h = 0`` gives the static balance (``v = 0``).
    ``gh2010``: ``R = f_SE + f_BE - f_V (a f_L + f_PE)``; ``geyer2003``:
    ``R = f_SE - f_V a f_L - f_PE``. ``R`` falls as ``l_ce`` grows wherever the model is regular.
    """
    # parameters first, before any branch (see v_ce_explicit: it keeps loops vectorizable)
    # The packed reciprocals stand for every division by a parameter (see myotendon.curves):
    # this runs a few times per muscle and step, and a division costs several multiplications.
    eps = strain(p, i, l_mtu, l_ce)
    inv_l_opt, inv_l_slack, w, c = p[P_INV_L_OPT, i], p[P_INV_L_SLACK, i], p[P_W, i], p[P_C, i]
    n, k, inv_w, inv_eps_ref = p[P_N, i], p[P_K, i], p[P_INV_W, i], p[P_INV_EPS_REF, i]
    inv_eps_pe, inv_eps_be = p[P_INV_EPS_PE, i], p[P_INV_EPS_BE, i]
    x = l_ce * inv_l_opt
    v = (l_ce - l_ce_old) * inv_h
    fl = f_l_r(x, inv_w, c)
    dfl = fl * dlog_f_l_r(x, inv_w, c)
    fv = f_v(v, n, k)
    dfv = df_v(v, n, k) * inv_h
    fpe = f_pe_r(x, inv_eps_pe)
    dfpe = df_pe_r(x, inv_eps_pe)
    r = f_se_r(eps, inv_eps_ref)
    dr = -df_se_r(eps, inv_eps_ref) * inv_l_slack
    if form == GH2010:
        g = a * fl + fpe
        r += f_be_r(x, w, inv_eps_be) - fv * g
        dr += df_be_r(x, w, inv_eps_be) * inv_l_opt - dfv * g - fv * (a * dfl + dfpe) * inv_l_opt
    else:
        r -= fv * a * fl + fpe
        dr -= dfv * a * fl + (fv * a * dfl + dfpe) * inv_l_opt
    return r, dr


@kernel(inline="always")
def newton_start(lo, hi, x0):
    """First iterate and step bound of :func:`newton_iteration`: ``x0`` if strictly inside the
    bracket ``(lo, hi)``, else its middle; the previous step taken as the bracket's width."""
    x = x0 if lo < x0 < hi else 0.5 * (lo + hi)
    return x, hi - lo


@kernel(inline="always")
def newton_iteration(p, i, form, l_mtu, a, l_ce_old, inv_h, r_tol, x_tol, q_tol, x, lo, hi,
                     dx_old):
    """One safeguarded Newton iteration for ``R(l_ce) = 0`` on ``R(lo) > 0 >= R(hi)``.

    Returns ``(done, result, x, lo, hi, dx_old)``: the residual at ``x`` narrows the bracket;
    ``x`` is the answer when ``|R| <= r_tol`` with a Newton step below ``x_tol`` [m], ``hi`` when
    the bracket is narrower than ``x_tol``, the Newton point when its step is below ``x_tol``,
    or below ``q_tol`` [m] without crossing ``l_ce_old`` (the kink of f_V at v = 0, where
    Newton is only linear) where the slope ``-R' l_opt`` is at least :data:`STEP_Q_SLOPE`
    (``q_tol = 0`` turns this off, see :data:`STEP_Q_TOL`);
    otherwise the next iterate is the Newton point, or the bracket's middle where that leaves the
    bracket or shrinks it too slowly. Written with selects rather than early returns, so that a
    fixed number of iterations over many muscles vectorizes (:func:`myotendon.integrate.
    advance_implicit`) and :func:`solve_balance` runs the very same arithmetic.
    """
    r, dr = balance_residual(p, i, form, l_mtu, a, x, l_ce_old, inv_h)
    up = r > 0.0
    lo = x if up else lo
    hi = hi if up else x
    falling = dr < 0.0
    # a small residual alone is not enough where R is nearly flat (tiny a, slack tendon):
    # the Newton step it implies must be small too
    small_r = falling & (abs(r) <= r_tol) & (abs(r) <= -dr * x_tol)
    narrow = hi - lo <= x_tol
    x_newton = x - r / dr if falling else lo - 1.0
    step = abs(x_newton - x)
    newton_ok = (lo < x_newton) & (x_newton < hi) & (step <= 0.5 * dx_old)
    # a Newton step this small leaves a residual far below any r_tol's purpose
    small_step = newton_ok & (step <= x_tol)
    # quadratic convergence on a smooth branch: the Newton point is within ~C step^2 of the root
    quadratic = (newton_ok & (step <= q_tol) & ((x_newton - l_ce_old) * (x - l_ce_old) > 0.0)
                 & (-dr * p[P_L_OPT, i] >= STEP_Q_SLOPE))
    result = x if small_r else (hi if narrow else x_newton)
    x_next = x_newton if newton_ok else 0.5 * (lo + hi)
    return small_r | narrow | small_step | quadratic, result, x_next, lo, hi, abs(x_next - x)


@kernel
def solve_balance(p, i, form, l_mtu, a, l_ce_old, inv_h, lo, hi, x0, r_tol, q_tol):
    """Safeguarded Newton for ``R(l_ce) = 0`` on a bracket with ``R(lo) > 0 >= R(hi)``.

    Converged when ``|R| <= r_tol`` (F_max units) or the Newton step falls below ``_X_TOL``, or
    below ``q_tol`` [l_opt] on a smooth branch (see :func:`newton_iteration`, of which this runs
    up to ``_MAX_IT``; ``q_tol = 0`` for the strict tests alone).

    Newton steps that leave the bracket or shrink it too slowly are replaced by bisection, so
    it always converges; of several roots it finds the one at the lowest sign change when the
    residual is flat (``R = 0`` on an interval only happens at ``a = 0``, and there the lowest
    point is the limit of small ``a``, docs/model.md §5). Returns ``(l_ce, iterations, status)``.
    """
    x, dx_old = newton_start(lo, hi, x0)
    x_tol = _X_TOL * p[P_L_OPT, i]
    q_m = q_tol * p[P_L_OPT, i]
    for it in range(1, _MAX_IT + 1):
        done, result, x, lo, hi, dx_old = newton_iteration(
            p, i, form, l_mtu, a, l_ce_old, inv_h, r_tol, x_tol, q_m, x, lo, hi, dx_old)
        if done:
            return result, it, EQ_OK
    return x, _MAX_IT, EQ_MAX_ITER


@kernel
def equilibrium_kernel(p, i, form, l_mtu, a):
    """Static equilibrium fibre length [m] at ``v = 0`` (docs/model.md §5): ``(l_ce, iterations, status)``.

    The bracket runs from a vanishing fibre (where the buffer, or the stretched tendon in
    ``geyer2003``, makes ``R > 0``) to the length at which the tendon goes slack and the buffer
    is off (``R <= 0``). At ``a = 0`` with a slack, short fibre every length up to ``l_opt`` above
    that point balances; the limit of small ``a`` is the point itself, and that is returned.
    """
    l_opt = p[P_L_OPT, i]
    lo = L_CE_MIN_NORM * l_opt
    hi = taut_length(p, i, form, l_mtu)
    if hi <= lo:
        return lo, 0, EQ_NO_ROOT
    r_lo, _ = balance_residual(p, i, form, l_mtu, a, lo, lo, 0.0)
    if not r_lo > 0.0:
        return lo, 0, EQ_NO_ROOT
    r_hi, _ = balance_residual(p, i, form, l_mtu, a, hi, hi, 0.0)
    if r_hi == 0.0:
        return hi, 0, EQ_OK
    return solve_balance(p, i, form, l_mtu, a, 0.0, 0.0, lo, hi, min(max(l_opt, lo), hi), EQ_R_TOL,
                         0.0)


# --- public, validated, broadcasting -----------------------------------------------------------


def equilibrium(muscles: MusclesLike, l_mtu: ArrayLike, a: ArrayLike, *,
                formulation: str = "gh2010") -> NDArray[np.float64]:
    """Static equilibrium fibre lengths [m], shape ``(n_muscles,)`` (docs/model.md §5).

    ``l_mtu`` [m] and ``a`` may be scalars or arrays of shape ``(n_muscles,)``. The root is
    bracketed and the residual is below 1e-12 F_max; where there is none (e.g. ``geyer2003`` with
    a slack tendon), :class:`~myotendon.errors.EquilibriumError` names the muscle, never falling
    back to ``l_opt``. So it does where the balance puts the fibre beyond the end of the unit,
    ``l_ce > l_mtu`` (a unit far shorter than ``l_opt + l_slack``, whose slack tendon leaves the
    fibre where the buffer holds it): the force balance knows no tendon shorter than zero, so
    such an ``l_mtu`` is outside what the model describes.

    >>> from myotendon.presets import geyer_herr_2010
    >>> m = geyer_herr_2010().select(["VAS"])
    >>> bool(abs(equilibrium(m, 0.08 + 0.23, 0.01)[0] - 0.08) < 1e-3)
    True
    """
    ms = as_muscle_set(muscles)
    n = len(ms)
    form = formulation_code(formulation)
    l = column("l_mtu", l_mtu, n, low=0.0, low_ok=False)
    act = column("a", a, n, low=0.0, high=1.0)
    out, status = _equilibrium_all(ms.packed, form, l, act)
    failed = np.flatnonzero(status != EQ_OK)
    if failed.size:
        j = int(failed[0])
        hint = ""
        if form == GEYER2003 and l[j] <= ms.l_slack[j]:
            hint = (f"; l_mtu must be > l_slack = {float(ms.l_slack[j])!r} m in geyer2003, which has"
                    " no buffer element to hold a fibre whose tendon is slack (gh2010 has one)")
        raise EquilibriumError(
            f"muscle {ms.names[j]!r}: {EQ_MESSAGES[int(status[j])]} at l_mtu={float(l[j])!r} m, "
            f"a={float(act[j])!r} ({formulation}; l_slack={float(ms.l_slack[j])!r} m){hint}"
        )
    # the kernels solve the force balance alone, which has no notion of a tendon shorter than
    # zero: with a slack tendon the fibre sits where the buffer holds it, however short l_mtu is
    beyond = np.flatnonzero(out > l)
    if beyond.size:
        j = int(beyond[0])
        raise EquilibriumError(
            f"muscle {ms.names[j]!r}: no static equilibrium at l_mtu={float(l[j])!r} m, "
            f"a={float(act[j])!r} ({formulation}): the balanced fibre, l_ce = {float(out[j])!r} m, "
            f"would be longer than the whole muscle-tendon unit; l_mtu must be >= "
            f"{float(out[j])!r} m at this activation (l_opt + l_slack = "
            f"{float(ms.l_opt[j] + ms.l_slack[j]):.6g} m)"
        )
    return out


@kernel
def _equilibrium_all(p, form, l_mtu, a):
    n = l_mtu.shape[0]
    out = np.empty(n)
    status = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i], _, status[i] = equilibrium_kernel(p, i, form, l_mtu[i], a[i])
    return out, status


@kernel
def forces_array(p, form, l_mtu, l_ce, v_ce, a):
    """Element forces for 2-D state arrays ``(n_rows, n_muscles)``: shape ``(4, n_rows, n)`` [N],
    in the order of :data:`FORCE_NAMES`. Unchecked: inputs are float64 arrays of one shape."""
    shape = l_ce.shape
    out = np.empty((4,) + shape)
    n_rows, n = shape
    for r in range(n_rows):
        for i in range(n):
            f = forces(p, i, form, l_mtu[r, i], l_ce[r, i], v_ce[r, i], a[r, i])
            out[0, r, i], out[1, r, i], out[2, r, i], out[3, r, i] = f
    return out


FORCE_NAMES = ("f_ce", "f_pe", "f_be", "f_se")


def mtu_forces(muscles: MusclesLike, l_mtu: ArrayLike, l_ce: ArrayLike, v_ce: ArrayLike,
               a: ArrayLike, *, formulation: str = "gh2010") -> dict[str, NDArray[np.float64]]:
    """Element forces [N] of each muscle at a state: ``{"f_ce", "f_pe", "f_be", "f_se"}``.

    Inputs are scalars or ``(n_muscles,)`` arrays in SI units (``v_ce`` in m/s).

    >>> from myotendon.presets import geyer_herr_2010
    >>> m = geyer_herr_2010().select(["VAS"])
    >>> f = mtu_forces(m, l_mtu=0.08 + 0.23 * 1.04, l_ce=0.08, v_ce=0.0, a=1.0)
    >>> round(float(f["f_se"][0]), 6), float(f["f_ce"][0])
    (6000.0, 6000.0)
    """
    ms = as_muscle_set(muscles)
    n = len(ms)
    cols = [
        column("l_mtu", l_mtu, n, low=0.0, low_ok=False),
        column("l_ce", l_ce, n, low=0.0, low_ok=False),
        column("v_ce", v_ce, n),
        column("a", a, n, low=0.0, high=1.0),
    ]
    out = forces_array(ms.packed, formulation_code(formulation), *(c[None, :] for c in cols))
    return {name: out[j, 0] for j, name in enumerate(FORCE_NAMES)}


def fiber_velocity(muscles: MusclesLike, l_mtu: ArrayLike, l_ce: ArrayLike, a: ArrayLike, *,
                   formulation: str = "gh2010") -> NDArray[np.float64]:
    """Fibre velocity [m/s] from the inverse force-velocity relation (see :func:`v_ce_explicit`).

    >>> from myotendon.presets import geyer_herr_2010
    >>> m = geyer_herr_2010().select(["VAS"])
    >>> float(fiber_velocity(m, l_mtu=0.08 + 0.23, l_ce=0.08, a=1.0)[0])  # slack tendon
    -0.96
    """
    ms = as_muscle_set(muscles)
    n = len(ms)
    l = column("l_mtu", l_mtu, n, low=0.0, low_ok=False)
    lc = column("l_ce", l_ce, n, low=0.0, low_ok=False)
    act = column("a", a, n, low=0.0, high=1.0)
    return velocities(ms.packed, formulation_code(formulation), l, lc, act)


@kernel
def velocities(p, form, l_mtu, l_ce, a):
    """:func:`v_ce_explicit` of every muscle [m/s] for ``(n,)`` state arrays (unchecked)."""
    n = l_mtu.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = v_ce_explicit(p, i, form, a[i], l_mtu[i], l_ce[i])
    return out
