r"""Activation dynamics: excitation ``u`` -> activation ``a`` (docs/model.md §3).

:math:`\dot a = (u - a)/\tau`, with ``tau = 0.01 s`` (``c_a = 1/tau = 100 /s``); an optional
separate deactivation time constant ``tau_deact`` applies while ``u < a``. ``u`` is clamped to
``[0, 1]`` at the boundary (see :func:`myotendon.simulate.simulate`), not here.

>>> from myotendon.activation import activation_rate, activation_exact
>>> activation_rate(1.0, 0.0, 0.01, 0.04)
100.0
>>> round(activation_exact(1.0, 0.0, 0.01, 0.01, 0.04), 6)   # one time constant
0.632121
"""

from __future__ import annotations

import math

import numpy as np

from myotendon._jit import kernel
from myotendon.params import P_TAU, P_TAU_DEACT


@kernel
def activation_rate(u: float, a: float, tau: float, tau_deact: float) -> float:
    """``da/dt = (u - a) / tau`` [1/s], with ``tau_deact`` in place of ``tau`` while ``u < a``."""
    t = tau if u >= a else tau_deact
    return (u - a) / t


@kernel
def activation_exact(u: float, a: float, dt: float, tau: float, tau_deact: float) -> float:
    """Exact activation after ``dt`` [s] with ``u`` held: ``u + (a - u) exp(-dt / tau)`` (docs/model.md §4).

    With ``u`` held, ``a`` moves monotonically toward ``u`` and never crosses it, so the one time
    constant chosen at the start holds for the whole step.
    """
    t = tau if u >= a else tau_deact
    return u + (a - u) * math.exp(-dt / t)


@kernel
def activation_decay(p, dt):
    """``exp(-dt / tau)`` and ``exp(-dt / tau_deact)`` per muscle, shape ``(2, n_muscles)``.

    The exact update's factors depend only on ``dt``: integrators compute them once per run
    instead of once per muscle-step (see :func:`activation_step`).
    """
    n = p.shape[1]
    out = np.empty((2, n))
    for i in range(n):
        out[0, i] = math.exp(-dt / p[P_TAU, i])
        out[1, i] = math.exp(-dt / p[P_TAU_DEACT, i])
    return out


@kernel
def activation_step(u: float, a: float, decay, i: int) -> float:
    """:func:`activation_exact` with the factors of :func:`activation_decay` for muscle ``i``."""
    e = decay[0, i] if u >= a else decay[1, i]
    return u + (a - u) * e
