"""The seam of quantities integrated along a run (metabolic energy), shared by every loop.

A *meter* integrates rates of the muscle state over time inside a compiled loop: at each step
``k`` the loop calls :func:`meter` with the state at ``t_k`` (and the excitation held over the
coming step), and the meter adds the trapezoid from the last step it saw to this one into its
accumulator (:class:`MeterState`). It is called once per step: a step it saw already is skipped,
so a run continued from its final state does not count that state twice. A loop without a
meter passes :class:`NoMeter`, which compiles to nothing.

The muscle core knows only the seam. Kinds of meter live in the rooms above (the metabolic
models of :mod:`myotendon.energy`) and register two things here: the compiled rule in
:data:`METERS` and a function in :data:`METER_RESULTS` that turns an accumulator into the
result a user reads.

>>> acc = new_meter_state(0, 3)
>>> acc.energy.shape, int(acc.metered[0])
((0, 3), -1)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import seam

__all__ = ["METERS", "METER_RESULTS", "MeterState", "NoMeter", "meter", "meter_rows",
           "new_meter_state"]


class NoMeter(NamedTuple):
    """Nothing is integrated."""


class MeterState(NamedTuple):
    """A meter's accumulator: ``energy`` (rows of the meter's quantities, one column per
    muscle) integrated since the start, ``rate`` the integrands at the last metered step, and
    ``metered[0]`` that step's index (``-1`` before the first)."""

    energy: NDArray[np.float64]
    rate: NDArray[np.float64]
    metered: NDArray[np.int64]


METERS: dict[type, Any] = {}
"""Meter kind -> its compiled rule, with :func:`meter`'s parameters."""

METER_RESULTS: dict[type, Any] = {}
"""Meter kind -> ``f(kind, acc, names, body_mass)``, the result a user reads."""

METER_ROWS: dict[type, int] = {NoMeter: 0}
"""Meter kind -> the number of rows of its accumulator."""


def meter_rows(kind: Any) -> int:
    """Rows of ``kind``'s accumulator (0 for :class:`NoMeter`)."""
    try:
        return METER_ROWS[type(kind)]
    except KeyError:
        raise TypeError(f"{type(kind).__name__} is not a meter kind; known: "
                        f"{sorted(c.__name__ for c in METER_ROWS)}") from None


def new_meter_state(rows: int, n_muscles: int) -> MeterState:
    """An empty accumulator of ``rows`` quantities for ``n_muscles`` muscles."""
    return MeterState(np.zeros((rows, n_muscles)), np.zeros((rows, n_muscles)),
                      np.full(1, -1, dtype=np.int64))


@seam(METERS, "meter")
def meter(kind, p, form, u, a, l_mtu, l_ce, v_ce, acc, k):
    """Meter stage at step ``k``: muscles' packed parameters ``p``, formulation code ``form``,
    excitation ``u``, activation ``a``, length ``l_mtu`` [m] the state was solved at, fibre
    length ``l_ce`` [m] and velocity ``v_ce`` [m/s]; ``acc`` the :class:`MeterState`.
    Compiled code only."""
    raise TypeError("meter runs inside compiled code")


def _no_meter(kind, p, form, u, a, l_mtu, l_ce, v_ce, acc, k):
    pass


METERS[NoMeter] = _no_meter
