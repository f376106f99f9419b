"""The ``"reference"`` integrator: SciPy's Radau at tight tolerances (docs/model.md §4), for validation.

It integrates the explicit right-hand side ``(da/dt, v_ce)`` of all muscles together, piece by
piece between the step times where the held excitation changes, and evaluates the dense output
at the recorded step times. Slow by design; use it to measure the other methods' errors.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from myotendon._jit import kernel
from myotendon.activation import activation_rate
from myotendon.mtu import L_CE_MIN_NORM, v_ce_explicit
from myotendon.params import P_L_OPT, P_TAU, P_TAU_DEACT, MuscleSet

RTOL = 1e-11
ATOL_A = 1e-12
ATOL_L = 1e-13
"""Tolerances: relative, and absolute for activation and for fibre length [m]."""


@kernel
def _rhs(p, form, y, u, l_mtu):
    n = u.shape[0]
    dy = np.empty(2 * n)
    for i in range(n):
        a = min(max(y[i], 0.0), 1.0)
        dy[i] = activation_rate(u[i], a, p[P_TAU, i], p[P_TAU_DEACT, i])
        dy[n + i] = v_ce_explicit(p, i, form, a, l_mtu[i], max(y[n + i], L_CE_MIN_NORM * p[P_L_OPT, i]))
    return dy


def integrate_reference(ms: MuscleSet, form: int, dt: float, n_steps: int, l_sig, u_sig,
                        a0: NDArray[np.float64], l_ce0: NDArray[np.float64],
                        rec_steps: NDArray[np.int64]) -> dict[str, NDArray[np.float64]]:
    """States ``a``, ``l_ce``, ``v_ce`` at ``rec_steps[1:]``, each of shape ``(len - 1, n)``."""
    n = len(ms)
    p = ms.packed
    u_all = u_sig.rows(0, n_steps)
    u_all = np.broadcast_to(u_all, (n_steps, n)) if u_all.shape[0] == 1 else u_all
    l_func = _l_mtu_of_t(l_sig, n_steps, dt)
    # pieces of constant excitation: [k_start, k_stop) in steps
    change = np.flatnonzero(np.any(np.diff(u_all, axis=0) != 0.0, axis=1)) + 1
    bounds = np.concatenate([[0], change, [n_steps]])
    atol = np.concatenate([np.full(n, ATOL_A), np.full(n, ATOL_L)])
    y = np.concatenate([a0, l_ce0])
    want = rec_steps[1:]
    out_y = np.empty((len(want), 2 * n))
    for k_start, k_stop in zip(bounds[:-1], bounds[1:]):
        u = np.ascontiguousarray(u_all[k_start])
        sol = solve_ivp(lambda t, yy: _rhs(p, form, yy, u, l_func(t)), (k_start * dt, k_stop * dt), y,
                        method="Radau", rtol=RTOL, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t={sol.t[-1]!r}: {sol.message}")
        sel = (want > k_start) & (want <= k_stop)
        if sel.any():
            out_y[sel] = sol.sol(want[sel] * dt).T
        y = sol.y[:, -1]
    a = np.clip(out_y[:, :n], 0.0, 1.0)
    l_ce = out_y[:, n:]
    v = np.empty_like(l_ce)
    for r, k in enumerate(want):
        v[r] = _rhs(p, form, out_y[r], np.ascontiguousarray(u_all[min(k, n_steps - 1)]),
                    l_func(k * dt))[n:]
    return {"a": a, "l_ce": np.ascontiguousarray(l_ce), "v_ce": v}


def _l_mtu_of_t(l_sig, n_steps: int, dt: float):
    if l_sig.const is not None:
        c = np.array(l_sig.const[0])
        return lambda t: c
    if l_sig.table is not None:
        table = l_sig.table
        times = np.arange(n_steps + 1) * dt

        def interp(t: float) -> NDArray[np.float64]:
            k = min(max(int(t // dt), 0), n_steps - 1)
            s = (t - times[k]) / dt
            return table[k] + s * (table[k + 1] - table[k])

        return interp
    return lambda t: np.ascontiguousarray(np.broadcast_to(np.asarray(l_sig.func(t), float), (l_sig.n,)))
