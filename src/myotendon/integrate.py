r"""Time integration of the muscle state ``(a, l_ce)`` (docs/model.md §4).

Methods, chosen by name (:data:`METHODS`):

``"euler"``
    The classic explicit Euler: the velocity from the current state, then
    ``l_ce += v_ce dt`` and ``a += da/dt dt``. Cheap and faithful; unstable at large ``dt`` or low
    activation.
``"rk4"``
    Classic fourth-order Runge-Kutta on ``(a, l_ce)``; ``u`` is held over the step and ``l_mtu``
    is linear in time across it.
``"implicit"`` (default)
    Backward Euler on ``l_ce``: the force balance holds at the end of the step with
    ``v = (l_ce_new - l_ce) / dt``; the activation takes its exact update. Solved by safeguarded
    Newton (:func:`myotendon.mtu.solve_balance`); stable for any ``dt``, exact at ``a = 0``.
``"bdf2"``
    Second-order backward differentiation on ``l_ce``: the balance at the end of the step with
    ``v = (3 l_ce_new - 4 l_ce + l_ce_prev) / (2 dt)``, which is the implicit step's equation with
    ``l_ce`` replaced by ``(4 l_ce - l_ce_prev) / 3`` and ``dt`` by ``2 dt / 3``, so it uses the same
    bracketed Newton solve and keeps its ``a = 0`` limit; exact activation. The history before the
    first step is ``l_ce - v_ce dt``. A-stable; second order where the solution is smooth.
``"reference"``
    SciPy's Radau with tight tolerances on the explicit right-hand side, for validation only
    (see :mod:`myotendon.simulate`).

The ``advance_*`` kernels move every muscle one step, in place on the state arrays ``a``,
``l_ce``, ``v_ce`` (shape ``(n_muscles,)``); ``v_ce`` is always the velocity at the current time,
which the next step of each method reuses (the explicit methods' first stage, the implicit
method's Newton guess). Their loop bodies call only kernels that return one number: that
keeps LLVM's inlining whole, and on this machine it made the Euler loop as fast as plain C
(tuple-returning step functions cost about 40 % more).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import NOALIAS, kernel, seam
from myotendon.activation import activation_decay, activation_rate, activation_step
from myotendon.mtu import (
    GEYER2003,
    GH2010,
    L_CE_MIN_NORM,
    STEP_Q_TOL,
    STEP_R_TOL,
    _MAX_IT,
    _X_TOL,
    balance_residual,
    newton_iteration,
    newton_start,
    solve_balance,
    taut_length,
    v_ce_explicit,
)
from myotendon.params import P_L_OPT, P_TAU, P_TAU_DEACT, P_V_MAX

EULER, RK4, IMPLICIT, REFERENCE, BDF2 = 0, 1, 2, 3, 4
METHODS: dict[str, int] = {
    "euler": EULER, "rk4": RK4, "implicit": IMPLICIT, "bdf2": BDF2, "reference": REFERENCE,
}
"""Method name -> the code the kernels take."""


@kernel
def _floor(p, i, l_ce):
    return max(l_ce, L_CE_MIN_NORM * p[P_L_OPT, i])


@kernel
def _unit(a):
    # explicit activation updates overshoot [0, 1] once dt > tau; a stays in its domain
    return min(max(a, 0.0), 1.0)


@kernel(inline="always")
def advance_euler(p, form, dt, u, l_mtu_new, a, l_ce, v_ce):
    """One explicit Euler step of every muscle: velocity first, then update."""
    for i in range(a.shape[0]):
        a_new = _unit(a[i] + dt * activation_rate(u[i], a[i], p[P_TAU, i], p[P_TAU_DEACT, i]))
        l_new = _floor(p, i, l_ce[i] + dt * v_ce[i])
        a[i] = a_new
        l_ce[i] = l_new
        v_ce[i] = v_ce_explicit(p, i, form, a_new, l_mtu_new[i], l_new)


@kernel(inline="always")
def advance_rk4(p, form, dt, u, l_mtu, l_mtu_new, a, l_ce, v_ce):
    """One classic RK4 step of every muscle on ``(a, l_ce)``; ``v_ce`` is stage 1.

    ``u`` is held over the step and ``l_mtu`` is linear in time across it.
    """
    h = 0.5 * dt
    for i in range(a.shape[0]):
        tau = p[P_TAU, i]
        tau_d = p[P_TAU_DEACT, i]
        l_mid = 0.5 * (l_mtu[i] + l_mtu_new[i])
        a1 = a[i]
        l1 = l_ce[i]
        ka1 = activation_rate(u[i], a1, tau, tau_d)
        kl1 = v_ce[i]
        a2 = a1 + h * ka1
        ka2 = activation_rate(u[i], a2, tau, tau_d)
        kl2 = v_ce_explicit(p, i, form, a2, l_mid, _floor(p, i, l1 + h * kl1))
        a3 = a1 + h * ka2
        ka3 = activation_rate(u[i], a3, tau, tau_d)
        kl3 = v_ce_explicit(p, i, form, a3, l_mid, _floor(p, i, l1 + h * kl2))
        a4 = a1 + dt * ka3
        ka4 = activation_rate(u[i], a4, tau, tau_d)
        kl4 = v_ce_explicit(p, i, form, a4, l_mtu_new[i], _floor(p, i, l1 + dt * kl3))
        a_new = _unit(a1 + dt / 6.0 * (ka1 + 2.0 * ka2 + 2.0 * ka3 + ka4))
        l_new = _floor(p, i, l1 + dt / 6.0 * (kl1 + 2.0 * kl2 + 2.0 * kl3 + kl4))
        a[i] = a_new
        l_ce[i] = l_new
        v_ce[i] = v_ce_explicit(p, i, form, a_new, l_mtu_new[i], l_new)


@kernel(inline="always")
def implicit_bracket(p, i, form, dt, a_new, l_ce, l_mtu_new):
    """Bracket of the backward-Euler fibre length (docs/model.md §4, §5): ``(lo, hi, inv_h, closed)``.

    The bracket is ``[l_ce - v_max l_opt dt, l_taut]``: at its low end the fibre shortens at
    ``v_max`` and ``f_V = 0``, so ``R >= 0``; ``l_taut`` is the length at which the tendon is slack
    and the buffer off, so ``R <= 0`` (``gh2010``). ``geyer2003`` clamps ``v_norm`` to ``[-1, 1]``
    as its explicit relation does. ``closed`` is ``-1`` or ``1`` where the answer is ``lo`` or
    ``hi`` itself, docs/model.md §5's ``a = 0`` limits (shortening at ``v_max`` while slack, or just taut),
    and 0 where Newton must find it; ``inv_h = 1 / (v_max l_opt dt)``.
    """
    if form == GH2010:
        return _bracket_gh2010(p, i, dt, a_new, l_ce, l_mtu_new)
    return _bracket_geyer2003(p, i, dt, a_new, l_ce, l_mtu_new)


@kernel(inline="always")
def _step_length(p, i, dt):
    """``v_max l_opt dt`` [m]: how far muscle ``i``'s fibre shortens over a step at ``v_max``."""
    return p[P_V_MAX, i] * p[P_L_OPT, i] * dt


@kernel(inline="always")
def _inv_h(p, i, dt):
    """``1 / (v_max l_opt dt)`` [1/m]: the factor that turns a length change over the step into
    ``v_norm`` (docs/model.md §4)."""
    return 1.0 / _step_length(p, i, dt)


@kernel(inline="always")
def _bracket_gh2010(p, i, dt, a_new, l_ce, l_mtu_new):
    """:func:`implicit_bracket` for ``gh2010``."""
    l_opt = p[P_L_OPT, i]
    vl = _step_length(p, i, dt)
    hi = taut_length(p, i, GH2010, l_mtu_new)
    lo = l_ce - vl
    closed = -1 if hi <= lo else (1 if (a_new == 0.0) & (hi <= l_opt) else 0)
    return lo, hi, 1.0 / vl, closed


@kernel(inline="always")
def _bracket_geyer2003(p, i, dt, a_new, l_ce, l_mtu_new):
    """:func:`implicit_bracket` for ``geyer2003``."""
    vl = _step_length(p, i, dt)
    inv_h = 1.0 / vl
    lo = l_ce - vl
    hi = l_ce + vl
    r_lo, _ = balance_residual(p, i, GEYER2003, l_mtu_new, a_new, lo, l_ce, inv_h)
    r_hi, _ = balance_residual(p, i, GEYER2003, l_mtu_new, a_new, hi, l_ce, inv_h)
    closed = -1 if r_lo <= 0.0 else (1 if r_hi > 0.0 else 0)
    return lo, hi, inv_h, closed


@kernel
def implicit_l_ce(p, i, form, dt, a_new, l_ce, v_guess, l_mtu_new):
    """Backward-Euler fibre length [m] at the end of a step (docs/model.md §4, §5), on the bracket of
    :func:`implicit_bracket`; ``v_guess`` [m/s] starts Newton."""
    lo, hi, inv_h, closed = implicit_bracket(p, i, form, dt, a_new, l_ce, l_mtu_new)
    if closed != 0:
        return _floor(p, i, lo if closed < 0 else hi)
    x, _, _ = solve_balance(p, i, form, l_mtu_new, a_new, l_ce, inv_h, lo, hi, l_ce + v_guess * dt,
                            STEP_R_TOL, STEP_Q_TOL)
    return _floor(p, i, x)


@kernel(inline="always")
def _open_iteration(p, i, form, l_mtu, a, l_ce_old, inv_h, x_tol, done, result, x, lo, hi, dx_old):
    """:func:`myotendon.mtu.newton_iteration` at the implicit step's tolerance for a muscle of
    the SIMD pass; one already ``done`` keeps its ``result`` (the others' are computed anyway;
    its iterate goes on, unused)."""
    ok, res, x, lo, hi, dx_old = newton_iteration(
        p, i, form, l_mtu, a, l_ce_old, inv_h, STEP_R_TOL, x_tol, STEP_Q_TOL * p[P_L_OPT, i], x,
        lo, hi, dx_old)
    return done | ok, result if done else res, x, lo, hi, dx_old


@kernel(inline="always")
def _commit(p, i, dt, done, result, a_new, l_old, v_old, v_back, v_back2, a, l_ce, v_ce,
            history_0, history_6, open_):
    """The end of a SIMD pass for muscle ``i``: a ``done`` muscle takes its new length and
    velocity; an open one keeps its state for the next pass (its activation is already new)."""
    l_new = _floor(p, i, result)
    open_[i] = 0.0 if done else 1.0
    a[i] = a_new
    l_ce[i] = l_new if done else l_old
    v_ce[i] = (l_new - l_old) / dt if done else v_old
    history_0[i] = v_old if done else v_back
    history_6[i] = v_back if done else v_back2


@kernel(inline="always")
def _store_iterate(x_s, lo_s, hi_s, dx_s, i, x, lo, hi, dx_old):
    """Muscle ``i``'s Newton iterate, bracket and last step, kept for the next pass."""
    x_s[i] = x
    lo_s[i] = lo
    hi_s[i] = hi
    dx_s[i] = dx_old


@kernel(inline="always")
def _first_iteration(p, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s, lo_s,
                     hi_s, dx_s, history_6, i):
    """The first SIMD pass of :func:`advance_implicit` for muscle ``i`` (``gh2010``): the new
    activation and one Newton iteration; an open muscle leaves its iterate, bracket and last
    step in ``x_s``, ``lo_s``, ``hi_s``, ``dx_s`` for the next."""
    a_new = activation_step(u[i], a[i], decay, i)
    l_old = l_ce[i]
    v_old = v_ce[i]
    v_back = history_0[i]
    v_back2 = history_6[i]
    l_mtu_i = l_mtu_new[i]
    lo, hi, inv_h, closed = _bracket_gh2010(p, i, dt, a_new, l_old, l_mtu_i)
    x_tol = _X_TOL * p[P_L_OPT, i]
    x, dx_old = newton_start(lo, hi, l_old + velocity_guess(v_old, v_back, v_back2) * dt)
    done = closed != 0
    result = lo if closed < 0 else hi
    done, result, x, lo, hi, dx_old = _open_iteration(
        p, i, GH2010, l_mtu_i, a_new, l_old, inv_h, x_tol, done, result, x, lo, hi, dx_old)
    _store_iterate(x_s, lo_s, hi_s, dx_s, i, x, lo, hi, dx_old)
    _commit(p, i, dt, done, result, a_new, l_old, v_old, v_back, v_back2, a, l_ce, v_ce,
            history_0, history_6, open_)


@kernel(inline="always")
def _next_iteration(p, dt, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s, lo_s, hi_s, dx_s,
                    history_6, i):
    """One more Newton iteration of muscle ``i`` from the iterate, bracket and last step a pass
    left in ``x_s``, ``lo_s``, ``hi_s``, ``dx_s``, which it leaves there in turn; a muscle that
    is done (before or now) commits, like :func:`_commit`."""
    done = open_[i] == 0.0
    a_new = a[i]
    l_old = l_ce[i]
    v_old = v_ce[i]
    v_back = history_0[i]
    v_back2 = history_6[i]
    l_mtu_i = l_mtu_new[i]
    inv_h = _inv_h(p, i, dt)
    x_tol = _X_TOL * p[P_L_OPT, i]
    done_now, result, x, lo, hi, dx_old = _open_iteration(
        p, i, GH2010, l_mtu_i, a_new, l_old, inv_h, x_tol, False, 0.0, x_s[i], lo_s[i], hi_s[i],
        dx_s[i])
    _store_iterate(x_s, lo_s, hi_s, dx_s, i, x, lo, hi, dx_old)
    # a muscle done before writes back what it has: its length, velocity and history are final
    open_[i] = 0.0 if done | done_now else 1.0
    l_new = _floor(p, i, result)
    l_ce[i] = l_old if done else (l_new if done_now else l_old)
    v_ce[i] = v_old if done else ((l_new - l_old) / dt if done_now else v_old)
    history_0[i] = v_back if done else (v_old if done_now else v_back)
    history_6[i] = v_back2 if done else (v_back if done_now else v_back2)


# The SIMD passes are kernels of their own over 1-D arrays marked as not sharing memory
# (NOALIAS; the rows of ``history`` are separate arrays to them): with the iterates stored
# between the passes LLVM vectorizes the loops only so, since it would otherwise have to check
# every pair of arrays at run time, and gives up ("too many memory checks needed").


@kernel(inline="always")
def _open_span(open_, start, stop):
    """The first and last index in ``[start, stop)`` of a muscle left open (``open_[i] != 0``);
    ``(stop, -1)`` when none is."""
    # integer min and max: reductions the vectorizer takes
    first = stop
    last = -1
    for i in range(start, stop):
        is_open = open_[i] != 0.0
        first = min(first, i if is_open else stop)
        last = max(last, i if is_open else -1)
    return first, last


@kernel(_nrt=False, **NOALIAS)
def _simd_pass_1(p, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s, lo_s, hi_s,
                 dx_s, history_6):
    """:func:`_first_iteration` of every muscle; returns the span of those left open
    (:func:`_open_span`)."""
    n = a.shape[0]
    for i in range(n):
        _first_iteration(p, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s,
                         lo_s, hi_s, dx_s, history_6, i)
    return _open_span(open_, 0, n)


@kernel(_nrt=False, **NOALIAS)
def _simd_pass_2(p, dt, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s, lo_s, hi_s, dx_s,
                 history_6, start, stop):
    """:func:`_next_iteration` of the muscles ``start`` to ``stop - 1``; returns the span of
    those left open (:func:`_open_span`)."""
    for i in range(start, stop):
        # an unsigned index: a signed one that does not start at 0 might be negative, and
        # Numba's wrap-around of negative indices keeps the loop scalar
        _next_iteration(p, dt, l_mtu_new, a, l_ce, v_ce, history_0, open_, x_s, lo_s, hi_s,
                        dx_s, history_6, np.uint64(i))
    return _open_span(open_, start, stop)


@kernel(inline="always")
def _finish_open(p, dt, i, l_mtu_new, a_new, l_old, history):
    """The fibre length [m] of muscle ``i`` left open by the SIMD passes: Newton goes on from
    the iterate, bracket and last step they left in ``history[2:6]``, as
    :func:`myotendon.mtu.solve_balance` would (up to its iteration limit, then its last
    iterate)."""
    inv_h = _inv_h(p, i, dt)
    x_tol = _X_TOL * p[P_L_OPT, i]
    x, lo, hi, dx_old = history[2, i], history[3, i], history[4, i], history[5, i]
    result = x
    for _ in range(_MAX_IT):
        done, result, x, lo, hi, dx_old = _open_iteration(
            p, i, GH2010, l_mtu_new, a_new, l_old, inv_h, x_tol, False, 0.0, x, lo, hi, dx_old)
        if done:
            return _floor(p, i, result)
    return _floor(p, i, x)


IMPLICIT_SIMD_PASSES = 3
"""Vector passes of one Newton iteration each in :func:`advance_implicit`, at most; the muscles
still open after them finish in scalar code."""

IMPLICIT_SIMD_MIN_MUSCLES = 4
"""Fewer muscles than this skip the SIMD passes of :func:`advance_implicit`: they fill no vector,
and the scalar solver, which stops as soon as a muscle converges, is faster for them."""

IMPLICIT_HISTORY_ROWS = 7
"""Rows of the implicit step's ``history``: the velocity one step back, scratch (rows 1-5), the
velocity two steps back."""


@kernel(inline="always")
def velocity_guess(v_ce, v_back, v_back2):
    """The fibre velocity [m/s] Newton starts the implicit step from: the quadratic through the
    velocities now, one and two steps back, extrapolated a step (``3 v - 3 v_1 + v_2``). In a
    6 s walk of the reflex walker 71 % of the muscle-steps are then done after one balance
    evaluation and 94 % after two, against about 40 % after one from the linear ``2 v - v_1``
    (docs/walker.md §12); it is only a guess, the bracket keeps every step safe."""
    return 3.0 * (v_ce - v_back) + v_back2


@kernel(inline="always")
def advance_implicit(p, form, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history):
    """One implicit step of every muscle: exact activation, then backward Euler on ``l_ce``.

    ``decay`` holds the activation factors of :func:`myotendon.activation.activation_decay` at
    this ``dt``. ``history[0]`` and ``history[6]`` [m/s] are the velocities one and two steps
    back: Newton starts from :func:`velocity_guess`. ``history[1:6]`` is scratch
    (:data:`IMPLICIT_HISTORY_ROWS`); a ``history`` of fewer rows takes the scalar path alone,
    from the linear guess.

    ``gh2010``: the first Newton iterations run for every muscle in loops LLVM vectorizes, with
    the :func:`myotendon.mtu.newton_iteration` that :func:`myotendon.mtu.solve_balance` runs
    (with its quadratic acceptance, :data:`myotendon.mtu.STEP_Q_TOL`): one in a first pass, then
    up to :data:`IMPLICIT_SIMD_PASSES` ``- 1`` more passes of one iteration each while a muscle is
    open, over the groups of four muscles from the first open one to the last (in a walk 71 % of
    the muscle-steps are done after one balance evaluation and 94 % after two). Each
    pass leaves an open muscle's iterate, bracket and last step in ``history[2:6]``, and the
    muscles still open after the passes (``history[1] = 1``) go on from there in scalar code
    (:func:`_finish_open`). Vector and scalar code of one iteration may round differently in
    the last bit (the fused multiply-adds LLVM forms differ), so a length agrees with
    :func:`implicit_l_ce`'s to the solve's tolerance, not always to the bit.
    ``geyer2003``, whose bracket takes two more balance evaluations, and sets of fewer than
    :data:`IMPLICIT_SIMD_MIN_MUSCLES` go through :func:`implicit_l_ce` alone, started from the
    same guess.
    """
    # a history of two rows (before the scratch grew) takes the scalar path: never a write past it
    if (form == GH2010 and a.shape[0] >= IMPLICIT_SIMD_MIN_MUSCLES
            and history.shape[0] >= IMPLICIT_HISTORY_ROWS):
        n = a.shape[0]
        first, last = _simd_pass_1(p, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history[0],
                                   history[1], history[2], history[3], history[4], history[5],
                                   history[6])
        for _ in range(IMPLICIT_SIMD_PASSES - 1):
            if last < 0:
                return
            # the groups of four from the first open muscle's to the last's: each muscle stays
            # in the lane (or the scalar remainder) it has in the first pass
            start = (first >> 2) << 2
            stop = min(n, ((last >> 2) + 1) << 2)
            first, last = _simd_pass_2(p, dt, l_mtu_new, a, l_ce, v_ce, history[0], history[1],
                                       history[2], history[3], history[4], history[5],
                                       history[6], start, stop)
        for i in range(first, last + 1):
            if history[1, i] != 0.0:
                l_new = _finish_open(p, dt, i, l_mtu_new[i], a[i], l_ce[i], history)
                history[6, i] = history[0, i]
                history[0, i] = v_ce[i]
                v_ce[i] = (l_new - l_ce[i]) / dt
                l_ce[i] = l_new
        return
    full = history.shape[0] >= IMPLICIT_HISTORY_ROWS
    for i in range(a.shape[0]):
        a_new = activation_step(u[i], a[i], decay, i)
        v_back = history[0, i]
        # a short history has no second velocity back: the guess is then linear
        v_back2 = history[6, i] if full else 2.0 * v_back - v_ce[i]
        v_guess = velocity_guess(v_ce[i], v_back, v_back2)
        l_new = implicit_l_ce(p, i, form, dt, a_new, l_ce[i], v_guess, l_mtu_new[i])
        if full:
            history[6, i] = v_back
        history[0, i] = v_ce[i]
        v_ce[i] = (l_new - l_ce[i]) / dt
        l_ce[i] = l_new
        a[i] = a_new


@kernel(inline="always")
def advance_bdf2(p, form, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history):
    """One BDF2 step of every muscle; ``history[0]`` [m] is the fibre length one step back."""
    dt_eff = 2.0 * dt / 3.0
    for i in range(a.shape[0]):
        a_new = activation_step(u[i], a[i], decay, i)
        l_hat = (4.0 * l_ce[i] - history[0, i]) / 3.0
        l_new = implicit_l_ce(p, i, form, dt_eff, a_new, l_hat, v_ce[i], l_mtu_new[i])
        v_ce[i] = (l_new - l_hat) / dt_eff
        history[0, i] = l_ce[i]
        a[i] = a_new
        l_ce[i] = l_new


@kernel(inline="always")
def advance(p, form, method, dt, decay, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    """One step of every muscle by ``method`` (a code of :data:`METHODS`, not ``REFERENCE``).

    ``u`` is held over the step; ``l_mtu`` and ``l_mtu_new`` are the lengths [m] at its start
    and end; ``decay = activation_decay(p, dt)``. The state arrays are updated in place, and so
    is ``history``, the ``(rows, n)`` array of the past a method keeps (row 0, BDF2: the fibre
    length one step back; implicit: the velocity one step back, for its Newton guess; rows 1-5:
    the implicit step's scratch; unused by the explicit methods): start it with
    :func:`start_history`.

    >>> import numpy as np
    >>> from myotendon.presets import geyer_herr_2010
    >>> from myotendon.activation import activation_decay
    >>> from myotendon.mtu import equilibrium
    >>> ms = geyer_herr_2010()
    >>> l_mtu = ms.l_opt + ms.l_slack
    >>> a = np.full(7, 0.01); l_ce = equilibrium(ms, l_mtu, a); v_ce = np.zeros(7)
    >>> code = METHODS["implicit"]
    >>> decay, history = activation_decay(ms.packed, 1e-3), start_history(code, 1e-3, l_ce, v_ce)
    >>> advance(ms.packed, 0, code, 1e-3, decay, np.ones(7), l_mtu, l_mtu, a, l_ce, v_ce, history)
    >>> bool(np.all(a > 0.09)) and bool(np.all(v_ce < 0))
    True
    """
    if method == IMPLICIT:
        advance_implicit(p, form, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history)
    elif method == EULER:
        advance_euler(p, form, dt, u, l_mtu_new, a, l_ce, v_ce)
    elif method == RK4:
        advance_rk4(p, form, dt, u, l_mtu, l_mtu_new, a, l_ce, v_ce)
    elif method == BDF2:
        advance_bdf2(p, form, dt, decay, u, l_mtu_new, a, l_ce, v_ce, history)
    else:
        raise ValueError("advance: method must be EULER, RK4, IMPLICIT or BDF2")


def start_history(method: int, dt: float, l_ce: NDArray[np.float64],
                  v_ce: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ``history`` array :func:`advance` starts from, shape ``(2, n)``, for ``IMPLICIT``
    ``(IMPLICIT_HISTORY_ROWS, n)``: row 0 for BDF2 the fibre length one step back,
    ``l_ce - v_ce dt``, for the others the velocity one step back, taken equal to ``v_ce`` (a
    state at rest has been at rest); the implicit step's scratch below it."""
    history = np.zeros((IMPLICIT_HISTORY_ROWS if method == IMPLICIT else 2, np.shape(l_ce)[0]))
    history[0] = l_ce - v_ce * dt if method == BDF2 else v_ce
    if method == IMPLICIT:
        history[IMPLICIT_HISTORY_ROWS - 1] = v_ce
    return history


# --- methods as kinds: a time loop compiles only the method it runs ---------------------------


class Euler(NamedTuple):
    """Explicit Euler (see the module docstring): ``dt`` [s]."""

    dt: float


class Rk4(NamedTuple):
    """Classic RK4 on ``(a, l_ce)``: ``dt`` [s]."""

    dt: float


class Implicit(NamedTuple):
    """Backward Euler with exact activation: ``dt`` [s], ``decay`` the
    :func:`~myotendon.activation.activation_decay` factors at ``dt``."""

    dt: float
    decay: NDArray[np.float64]


class Bdf2(NamedTuple):
    """Second-order backward differentiation: ``dt`` [s], ``decay`` as :class:`Implicit`'s."""

    dt: float
    decay: NDArray[np.float64]


@dataclass(frozen=True)
class MethodSpec:
    """What a time loop needs to know of a method: how to build its kind and its history.

    ``history(dt, l_ce, v_ce)`` gives the method's memory of the past before the first step
    (the array :func:`step_muscles` updates); ``explicit`` methods are singular at ``a = 0``.

    >>> spec = SPECS["implicit"]
    >>> spec.history(1e-3, np.array([0.1]), np.array([0.0])).shape
    (7, 1)
    """

    name: str
    code: int
    explicit: bool
    build: Callable[[NDArray[np.float64], float], NamedTuple]
    history: Callable[[float, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]

    def kind(self, p: NDArray[np.float64], dt: float) -> NamedTuple:
        """The method's kind for parameters ``p`` at step ``dt`` [s]."""
        return self.build(p, dt)


def _no_history(dt: float, l_ce: NDArray[np.float64], v_ce: NDArray[np.float64]):
    return np.zeros((0, np.shape(l_ce)[0]))


def _implicit_history(dt: float, l_ce: NDArray[np.float64], v_ce: NDArray[np.float64]):
    return start_history(IMPLICIT, dt, l_ce, v_ce)


def _bdf2_history(dt: float, l_ce: NDArray[np.float64], v_ce: NDArray[np.float64]):
    return start_history(BDF2, dt, l_ce, v_ce)[:1].copy()


SPECS: dict[str, MethodSpec] = {
    "euler": MethodSpec("euler", EULER, True, lambda p, dt: Euler(float(dt)), _no_history),
    "rk4": MethodSpec("rk4", RK4, True, lambda p, dt: Rk4(float(dt)), _no_history),
    "implicit": MethodSpec("implicit", IMPLICIT, False,
                           lambda p, dt: Implicit(float(dt), activation_decay(p, dt)),
                           _implicit_history),
    "bdf2": MethodSpec("bdf2", BDF2, False,
                       lambda p, dt: Bdf2(float(dt), activation_decay(p, dt)), _bdf2_history),
}
"""The methods a time loop can step (SciPy's ``"reference"`` has no step function)."""


def _step_euler(method, p, form, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    advance_euler(p, form, method.dt, u, l_mtu_new, a, l_ce, v_ce)


def _step_rk4(method, p, form, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    advance_rk4(p, form, method.dt, u, l_mtu, l_mtu_new, a, l_ce, v_ce)


def _step_implicit(method, p, form, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    advance_implicit(p, form, method.dt, method.decay, u, l_mtu_new, a, l_ce, v_ce, history)


def _step_bdf2(method, p, form, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    advance_bdf2(p, form, method.dt, method.decay, u, l_mtu_new, a, l_ce, v_ce, history)


STEPS: dict[type, Callable] = {Euler: _step_euler, Rk4: _step_rk4, Implicit: _step_implicit,
                               Bdf2: _step_bdf2}
"""Kind -> implementation of :func:`step_muscles` (a new method registers here)."""


@seam(STEPS, "muscle method")
def step_muscles(method, p, form, u, l_mtu, l_mtu_new, a, l_ce, v_ce, history):
    """One step of every muscle by ``method``, a kind of :data:`SPECS` (compiled code only).

    The same step as :func:`advance`, chosen by the kind's type when the caller is compiled,
    so the caller contains that method alone. ``history`` starts as ``SPECS[name].history``.
    """
    raise TypeError("step_muscles runs inside compiled code; from Python use advance()")
