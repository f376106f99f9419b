"""The explicit-Euler muscle step as a plain Python loop (the seed's style), for kernel.py.

Per step, per muscle, on scalar Python floats with the :mod:`math` module only: no NumPy in the
loop and no Numba. The math is that of :func:`myotendon.integrate.advance_euler` with the
``gh2010`` formulation (docs/model.md §1-§4) and of ``euler_ref.c`` beside this file, written out the way
the seed's walkthrough reads: the velocity from the current state first, then
``l_ce += v_ce dt`` and ``a += (u - a) / tau dt`` (seed eqs. 6-7).

Parameters are one tuple per muscle in the row order of :data:`myotendon.params.PARAM_NAMES`
(``f_max, l_opt, l_slack, v_max, w, c, n, k, eps_ref, eps_pe, eps_be, tau, tau_deact``); the
state is three lists of floats, updated in place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Params = tuple[float, ...]
"""One muscle's parameters, in the packed row order (13 floats)."""

DEN_MIN = 1e-12
"""Floor on ``a f_L + f_PE`` (as :data:`myotendon.mtu.DEN_MIN`)."""
L_CE_MIN_NORM = 1e-9
"""Floor on ``l_ce / l_opt`` (as :data:`myotendon.mtu.L_CE_MIN_NORM`)."""


def f_l(x: float, w: float, c: float) -> float:
    """Force-length relation ``exp(c |(x - 1)/w|^3)``, ``x = l_ce / l_opt``."""
    y = abs((x - 1.0) / w)
    return math.exp(c * y * y * y)


def f_v_inv(y: float, n: float, k: float) -> float:
    """Inverse force-velocity relation: normalized velocity (in ``v_max l_opt``) at ``f_V = y``."""
    if y <= 1.0:
        if y <= 0.0:
            return -1.0
        return (y - 1.0) / (1.0 + k * y)
    if y <= n:
        return (y - 1.0) / (n - 1.0 - 7.56 * k * (y - n))
    return 1.0 + (y - n) / 100.0


def v_ce(p: Params, a: float, l_mtu: float, l_ce: float) -> float:
    """Fibre velocity [m/s]: ``v_max l_opt f_V^-1((f_SE + f_BE) / (a f_L + f_PE))`` (gh2010)."""
    _, l_opt, l_slack, v_max, w, c, n, k, eps_ref, eps_pe, eps_be, _, _ = p
    x = l_ce / l_opt
    fl = f_l(x, w, c)
    fpe = fbe = fse = 0.0
    if x > 1.0:
        d = (x - 1.0) / eps_pe
        fpe = d * d
    b = x - (1.0 - w)
    if b < 0.0:
        b /= eps_be
        fbe = b * b
    eps = (l_mtu - l_ce - l_slack) / l_slack
    if eps > 0.0:
        e = eps / eps_ref
        fse = e * e
    den = max(a * fl + fpe, DEN_MIN)
    return v_max * l_opt * f_v_inv((fse + fbe) / den, n, k)


def euler_run(params: Sequence[Params], dt: float, l_mtu: Sequence[float], u: Sequence[float],
              a: list[float], l_ce: list[float], v: list[float], n_steps: int) -> None:
    """Advance every muscle ``n_steps`` explicit-Euler steps of ``dt`` [s] at held ``l_mtu``, ``u``.

    ``a``, ``l_ce`` [m] and ``v`` [m/s] (the velocity at the current time) are updated in place.

    >>> p = (6000.0, 0.08, 0.23, 12.0, 0.56, math.log(0.05), 1.5, 5.0, 0.04, 0.56, 0.28, 0.01, 0.01)
    >>> a, l_ce, v = [0.01], [0.08], [0.0]
    >>> euler_run([p], 1e-4, [0.31], [1.0], a, l_ce, v, 100)
    >>> round(a[0], 4), v[0] < 0.0
    (0.6376, True)
    """
    for _ in range(n_steps):
        for i, p in enumerate(params):
            tau = p[11] if u[i] >= a[i] else p[12]
            a_new = min(max(a[i] + dt * (u[i] - a[i]) / tau, 0.0), 1.0)
            l_new = max(l_ce[i] + dt * v[i], L_CE_MIN_NORM * p[1])
            a[i] = a_new
            l_ce[i] = l_new
            v[i] = v_ce(p, a_new, l_mtu[i], l_new)
