"""Metabolic energy integrated inside the simulation loops (the :mod:`myotendon.meter` seam).

:func:`energy_meter` makes the kind that a loop takes (``simulate(..., meter=...)`` for muscles
alone, ``energy=`` for the coupled MuJoCo loop and the walker). At every step it evaluates every
term's rate at the state of the step (the excitation being the one held over the coming step,
as a recorded row has it) and adds the trapezoid since the last step, so a run recorded at every
step gives the same energies as :func:`myotendon.energy.trajectory_energy` after the fact, and a
run recorded sparsely still counts every step.

>>> from myotendon import simulate
>>> from myotendon.presets import geyer_herr_2010
>>> sol = geyer_herr_2010().select(["SOL"])
>>> tr = simulate(sol, 0.2, 1e-3, 0.30, 1.0, every=50, meter=energy_meter("wang2012", sol, 1e-3))
>>> e = tr.energy
>>> e.duration, e.total_energy > 0
(0.2, True)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import NOALIAS, kernel
from myotendon.checks import positive
from myotendon.energy.params import MetabolicParams, check_matches
from myotendon.energy.rates import (
    N_ROWS,
    TERMS,
    Model,
    basal_rate,
    check_model,
    model,
    model_name,
    state_rate_terms,
)
from myotendon.energy.result import EnergyResult
from myotendon.meter import METER_RESULTS, METER_ROWS, METERS, MeterState
from myotendon.params import MusclesLike, as_muscle_set

__all__ = ["EnergyMeter", "energy_meter", "meter_result"]


class EnergyMeter(NamedTuple):
    """Metabolic energy by ``model`` (a kind of :mod:`myotendon.energy`) with per-muscle
    parameters ``mp`` (:attr:`MetabolicParams.packed`), at steps of ``dt`` [s]."""

    model: Any
    mp: NDArray[np.float64]
    dt: float


def energy_meter(m: Model | str, muscles: MusclesLike, dt: float,
                 params: MetabolicParams | None = None) -> EnergyMeter:
    """The meter of model ``m`` (``"wang2012"``, ``"bhargava2004"``, ``"umberger2010"`` or a
    kind with options) for ``muscles`` at steps of ``dt`` [s]; ``params`` default
    :meth:`MetabolicParams.for_muscles`."""
    kind = model(m) if isinstance(m, str) else check_model(m)
    ms = as_muscle_set(muscles)
    mp = MetabolicParams.for_muscles(ms) if params is None else params
    check_matches(mp, ms)
    return EnergyMeter(kind, mp.packed, positive("dt", dt))


def _energy_meter(kind, p, form, u, a, l_mtu, l_ce, v_ce, acc, k):
    last = acc.metered[0]
    if last == k:
        return
    e, q = acc.energy, acc.rate
    if last >= 0:
        meter_muscles(kind.model, kind.mp, p, form, u, a, l_mtu, l_ce, v_ce,
                      e[0], e[1], e[2], e[3], e[4], q[0], q[1], q[2], q[3], q[4],
                      0.5 * (k - last) * kind.dt)
    else:
        first_rates(kind.model, kind.mp, p, form, u, a, l_mtu, l_ce, v_ce,
                    q[0], q[1], q[2], q[3], q[4])
    acc.metered[0] = k


# How the meter's loop over muscles vectorizes. LLVM turns a loop into vector instructions only
# where it can show that the arrays written do not overlap those read, or check it at run time;
# with the accumulators and parameters as fields of the loop's structures the pairs to check
# were too many ("too many memory checks needed") and the loop stayed scalar. So the loops
# below are kernels of their own over flat arrays marked as not sharing memory (NOALIAS), with
# each row of the accumulators an array of its own (rows of one array would still need the
# check). The rows are written out, since a loop over the rows of the tuple would index it at
# run time. The muscles are taken four at a time (LLVM's vector width here), and the one to
# three left over by a loop that LLVM knows runs at most three times.


@kernel(inline="always")
def _meter_muscle(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, e0, e1, e2, e3, e4,
                  q0, q1, q2, q3, q4, i, h):
    r0, r1, r2, r3, r4 = state_rate_terms(model, mp, p, form, i, u[i], a[i], l_mtu[i], l_ce[i],
                                          v_ce[i])
    e0[i] += h * (q0[i] + r0)
    e1[i] += h * (q1[i] + r1)
    e2[i] += h * (q2[i] + r2)
    e3[i] += h * (q3[i] + r3)
    e4[i] += h * (q4[i] + r4)
    q0[i] = r0
    q1[i] = r1
    q2[i] = r2
    q3[i] = r3
    q4[i] = r4


@kernel(_nrt=False, **NOALIAS)
def meter_muscles(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, e0, e1, e2, e3, e4,
                  q0, q1, q2, q3, q4, h):
    """Every muscle's rates by ``model`` at a state into the rows ``q0`` .. ``q4`` of the
    accumulator's rates, and the trapezoid ``h (rate_last + rate_now)`` added to its energy
    rows ``e0`` .. ``e4``: ``h`` [s] is half the time since the rates in ``q`` were taken."""
    n = a.shape[0]
    whole = (n >> 2) << 2
    for i in range(whole):
        _meter_muscle(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, e0, e1, e2, e3, e4,
                      q0, q1, q2, q3, q4, i, h)
    # at most 3 left: LLVM then runs them as one group of four with the lanes past the end
    # masked off, in vector code too (an unsigned index: no test for a negative one)
    for j in range(n & 3):
        _meter_muscle(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, e0, e1, e2, e3, e4,
                      q0, q1, q2, q3, q4, np.uint64(whole + j), h)


@kernel(_nrt=False, **NOALIAS)
def first_rates(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, q0, q1, q2, q3, q4):
    """The rates of :func:`meter_muscles` into ``q0`` .. ``q4``, nothing integrated (the first
    step)."""
    for i in range(a.shape[0]):
        r0, r1, r2, r3, r4 = state_rate_terms(model, mp, p, form, i, u[i], a[i], l_mtu[i],
                                              l_ce[i], v_ce[i])
        q0[i] = r0
        q1[i] = r1
        q2[i] = r2
        q3[i] = r3
        q4[i] = r4


def meter_result(kind: EnergyMeter, acc: MeterState, names: tuple[str, ...],
                 body_mass: float | None = None) -> EnergyResult:
    """The :class:`EnergyResult` of an accumulator: energies per term and muscle since the
    start, the basal rate of ``body_mass`` [kg] (none without one) over the metered time. Its
    ``rates`` are empty and its ``t`` holds the start and the last metered time."""
    t_end = max(int(acc.metered[0]), 0) * kind.dt
    energy = {name: acc.energy[row].copy() for name, row in TERMS[type(kind.model)]}
    energy["total"] = acc.energy[N_ROWS - 1].copy()
    basal = 0.0 if body_mass is None else basal_rate(kind.model, body_mass)
    return EnergyResult(model_name(kind.model), kind.model, tuple(names), np.array([0.0, t_end]),
                        {}, energy, basal, None if body_mass is None else float(body_mass), t_end,
                        {"integrated": "in the loop, trapezoidal, every step"})


METERS[EnergyMeter] = _energy_meter
METER_RESULTS[EnergyMeter] = meter_result
METER_ROWS[EnergyMeter] = N_ROWS
