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
    if last >= 0:
        meter_muscles(kind.model, kind.mp, p, form, u, a, l_mtu, l_ce, v_ce, acc.energy,
                      acc.rate, 0.5 * (k - last) * kind.dt)
    else:
        first_rates(kind.model, kind.mp, p, form, u, a, l_mtu, l_ce, v_ce, acc.rate)
    acc.metered[0] = k


# The two loops below are functions of their own, called by every loop that meters (never
# inlined into it): over flat arrays with no two sharing memory (NOALIAS), LLVM vectorizes the
# loop over muscles -- with the accumulators and parameters as structure fields, the pairs of
# arrays it would have to check for overlap at run time were too many, and it stayed scalar --
# and the compiled step around the call is the same code whether it meters or not. The rows
# are written out: a loop over the rows of the tuple would index it at run time.


@kernel(_nrt=False, **NOALIAS)
def meter_muscles(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, energy, rate, h):
    """Every muscle's rates by ``model`` at a state into ``rate`` (``(N_ROWS, n)``), and the
    trapezoid ``h (rate_last + rate_now)`` added to ``energy``: ``h`` [s] is half the time
    since the rates in ``rate`` were taken."""
    for i in range(a.shape[0]):
        r0, r1, r2, r3, r4 = state_rate_terms(model, mp, p, form, i, u[i], a[i], l_mtu[i],
                                              l_ce[i], v_ce[i])
        energy[0, i] += h * (rate[0, i] + r0)
        energy[1, i] += h * (rate[1, i] + r1)
        energy[2, i] += h * (rate[2, i] + r2)
        energy[3, i] += h * (rate[3, i] + r3)
        energy[4, i] += h * (rate[4, i] + r4)
        rate[0, i] = r0
        rate[1, i] = r1
        rate[2, i] = r2
        rate[3, i] = r3
        rate[4, i] = r4


@kernel(_nrt=False, **NOALIAS)
def first_rates(model, mp, p, form, u, a, l_mtu, l_ce, v_ce, rate):
    """The rates of :func:`meter_muscles` into ``rate``, nothing integrated (the first step)."""
    for i in range(a.shape[0]):
        r0, r1, r2, r3, r4 = state_rate_terms(model, mp, p, form, i, u[i], a[i], l_mtu[i],
                                              l_ce[i], v_ce[i])
        rate[0, i] = r0
        rate[1, i] = r1
        rate[2, i] = r2
        rate[3, i] = r3
        rate[4, i] = r4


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
