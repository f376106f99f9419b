"""Reflex controllers: excitation from the muscles' own sensed state (Geyer & Herr 2010).

:class:`LengthFeedback` runs inside the compiled loop (the control stage of
:mod:`myotendon.mujoco.stages`), with its sensor delay in a :class:`~myotendon.control.delay.DelayLine`.

>>> from myotendon.control.reflex import LengthFeedback
>>> ctrl = LengthFeedback(gain=2.0, l_ref=1.0, u0=0.05, delay=0.01)
>>> ctrl.period is None
True
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.control.delay import DelayLine, delay_put_get, delay_steps, new_delay_line
from myotendon.errors import bad
from myotendon.mujoco.controllers import CompiledController, ControlContext
from myotendon.mujoco.stages import CONTROLLERS
from myotendon.params import P_L_OPT

__all__ = ["LengthFeedback", "LengthFeedbackLaw"]


class LengthFeedbackLaw(NamedTuple):
    """:class:`LengthFeedback` as the compiled loop runs it: per muscle ``gain``, ``l_ref``
    [l_opt], ``u0``; ``period`` in steps (the output is sampled every ``period`` steps and held);
    ``line`` the delay line of ``l_ce / l_opt``; ``held`` the output being held."""

    gain: NDArray[np.float64]
    l_ref: NDArray[np.float64]
    u0: NDArray[np.float64]
    period: int
    line: DelayLine
    held: NDArray[np.float64]


class LengthFeedback(CompiledController):
    """A stretch reflex: ``u = u0 + gain * max(0, L(t - delay) - l_ref)`` per muscle, with
    ``L = l_ce / l_opt``.

    The length-feedback part of Geyer & Herr (2010)'s reflexes: a muscle stretched beyond
    ``l_ref`` (in ``l_opt``) is excited in proportion, after the transport ``delay`` [s] of its
    sensor (a whole number of steps; 0 by default), which stiffens a joint against
    perturbations. ``gain``, ``l_ref`` and ``u0`` may be scalars or ``(n_muscles,)`` arrays.
    ``period`` [s] samples the output every ``period`` and holds it in between (``None``: every
    step). The output is clamped to [0, 1].
    """

    def __init__(self, gain: ArrayLike = 2.0, l_ref: ArrayLike = 1.0, u0: ArrayLike = 0.0,
                 period: float | None = None, delay: float = 0.0):
        self.gain = np.asarray(gain, dtype=np.float64)
        self.l_ref = np.asarray(l_ref, dtype=np.float64)
        self.u0 = np.asarray(u0, dtype=np.float64)
        for name in ("gain", "l_ref", "u0"):
            value = getattr(self, name)
            if not np.all(np.isfinite(value)):
                raise bad(name, "finite", value.tolist())
        if np.any(self.gain < 0):
            raise bad("gain", ">= 0", self.gain.tolist())
        if period is not None and not (math.isfinite(period) and period > 0):
            raise bad("period", "finite and > 0 [s], or None", period)
        self.period = period
        self.delay = float(delay)
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise bad("delay", "finite and >= 0 [s]", delay)

    def kind(self, context: ControlContext) -> LengthFeedbackLaw:
        n = len(context.muscles)
        dt = context.dt
        period = 1 if self.period is None else max(1, round(self.period / dt))
        lag = delay_steps("delay", self.delay, dt)
        return LengthFeedbackLaw(
            np.broadcast_to(self.gain, (n,)).copy(), np.broadcast_to(self.l_ref, (n,)).copy(),
            np.broadcast_to(self.u0, (n,)).copy(), period,
            new_delay_line(lag, n, np.ones(n)), np.zeros(n))

    def prime(self, kind: LengthFeedbackLaw, state, context: ControlContext) -> None:
        kind.line.buffer[:] = state.l_ce / context.muscles.l_opt  # the past at rest, as now


def _length_feedback(ctrl, k, engine, muscles, state):
    clamped = 0
    sample = k % ctrl.period == 0
    for i in range(state.u.shape[0]):
        length = delay_put_get(ctrl.line, k, i, state.l_ce[i] / muscles.p[P_L_OPT, i])
        if sample:
            u = ctrl.u0[i] + ctrl.gain[i] * max(length - ctrl.l_ref[i], 0.0)
            if u < 0.0 or u > 1.0:
                clamped += 1
            ctrl.held[i] = min(max(u, 0.0), 1.0)
        state.u[i] = ctrl.held[i]
    return clamped


CONTROLLERS[LengthFeedbackLaw] = _length_feedback
