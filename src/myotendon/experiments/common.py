"""What the protocols share: argument checks, the static relations they compare with, and
small table helpers."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon import curves
from myotendon.errors import bad
from myotendon.mtu import forces_array, formulation_code
from myotendon.params import MuscleSet, MusclesLike, as_muscle_set


THRESHOLDS = {"isometric": 0.005, "isotonic_shortening": 0.01, "isotonic_lengthening": 0.02}
"""Accuracy required by issue #3, in units of F_max."""


# --- helpers --------------------------------------------------------------------------------


def _muscle_set(muscles: MusclesLike | None) -> MuscleSet:
    if muscles is None:
        from myotendon.presets import geyer_herr_2010

        return geyer_herr_2010()
    return as_muscle_set(muscles)


def _values(name: str, values: ArrayLike, low: float, high: float, *, low_open: bool = False,
            unit: str = "") -> NDArray[np.float64]:
    """A non-empty 1-D float array, each value finite and inside ``[low, high]``."""
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=np.float64))
    except (TypeError, ValueError):
        raise bad(name, "a list of numbers", values) from None
    text = f"{'(' if low_open else '['}{low:g}, {high:g}]{' ' + unit if unit else ''}"
    if arr.ndim != 1 or arr.size == 0:
        raise bad(name, f"a non-empty list of numbers in {text}", values)
    out = ~np.isfinite(arr) | (arr > high) | ((arr <= low) if low_open else (arr < low))
    if out.any():
        raise bad(name, f"in {text}", arr[out][0].item())
    return arr


def _number(name: str, value: float, low: float, high: float, *, low_open: bool = True,
            unit: str = "") -> float:
    return float(_values(name, [value], low, high, low_open=low_open, unit=unit)[0])


def _replicate(ms: MuscleSet, k: int) -> MuscleSet:
    """Each muscle ``k`` times, muscle-major (column ``i k + j``), renamed ``NAME#j``."""
    return MuscleSet([m.replace(name=f"{m.name}#{j}") for m in ms for j in range(k)])


def tendon_length(ms: MuscleSet, f_norm: ArrayLike) -> NDArray[np.float64]:
    """Tendon length [m] that carries the force ``f_norm * F_max``: ``l_slack (1 + eps)`` with
    the strain ``eps`` of :func:`myotendon.curves.tendon_strain` (``eps_ref sqrt(f_norm)``, 0 for
    ``f_norm <= 0``); ``f_norm`` broadcasts against the muscles (last axis).

    >>> from myotendon.presets import geyer_herr_2010
    >>> vas = geyer_herr_2010().select(["VAS"])
    >>> round(float(curves.tendon_force(tendon_length(vas, 0.49)[0] / 0.23 - 1.0)), 12)
    0.49
    """
    # f_norm <= 0 gives strain 0 either way; clamping first keeps negative inputs away from
    # the kernel's sqrt, which some broadcast loops evaluate speculatively (a spurious warning)
    f = np.maximum(np.asarray(f_norm, dtype=np.float64), 0.0)
    return ms.l_slack * (1.0 + curves.tendon_strain(f, eps_ref=ms.eps_ref))


def static_force_norm(ms: MuscleSet, l_ce_norm: ArrayLike, a: ArrayLike,
                      formulation: str = "gh2010") -> NDArray[np.float64]:
    """The static (``v = 0``) fibre-side force / F_max: ``a f_L + f_PE - f_BE`` (``gh2010``) or
    ``a f_L + f_PE`` (``geyer2003``), the element forces of :func:`myotendon.mtu.forces` at
    ``v_ce = 0`` (where ``f_V = 1``); muscles on the last axis, the other axes broadcast.

    >>> from myotendon.presets import geyer_herr_2010
    >>> float(static_force_norm(geyer_herr_2010().select(["VAS"]), 1.0, 0.5)[0])
    0.5
    """
    l_ce = np.asarray(l_ce_norm, dtype=np.float64) * ms.l_opt
    return _analytic_force(ms, formulation_code(formulation), l_ce, 0.0, a) / ms.f_max


def static_mtu_length(ms: MuscleSet, l_ce_norm: ArrayLike, a: ArrayLike,
                      formulation: str = "gh2010") -> NDArray[np.float64]:
    """MTU length [m] at which the static balance puts the fibre at ``l_ce_norm`` (in l_opt)
    under activation ``a``: ``l_ce + tendon_length(static_force_norm)``."""
    x = np.asarray(l_ce_norm, dtype=np.float64)
    return x * ms.l_opt + tendon_length(ms, static_force_norm(ms, x, a, formulation))


def _analytic_force(ms: MuscleSet, form: int, l_ce, v_ce, a) -> NDArray[np.float64]:
    """Fibre-side force [N] at the state: ``F_CE + F_PE - F_BE`` of :func:`myotendon.mtu.forces`;
    ``l_ce`` [m], ``v_ce`` [m/s] and ``a`` broadcast together, muscles on the last axis."""
    n = len(ms)
    shape = np.broadcast_shapes(np.shape(l_ce), np.shape(v_ce), np.shape(a), (n,))
    l_ce, v_ce, a = (np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=np.float64), shape))
                     .reshape(-1, n) for x in (l_ce, v_ce, a))
    l_mtu = l_ce + ms.l_slack  # only F_SE depends on it, and F_SE is not used here
    f = forces_array(ms.packed, form, l_mtu, l_ce, v_ce, a)
    return (f[0] + f[1] - f[2]).reshape(shape)


def _crossing(t: NDArray, y: NDArray, level: float, start: int, rising: bool) -> float:
    """First time at or after sample ``start`` at which ``y`` reaches ``level`` (linear
    interpolation between samples); NaN if it never does."""
    seg = y[start:]
    hit = np.flatnonzero(seg >= level if rising else seg <= level)
    if hit.size == 0:
        return math.nan
    k = start + int(hit[0])
    if k == start:
        return float(t[k])
    y0, y1 = y[k - 1], y[k]
    frac = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _finite_or_none(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _muscle_column(names: Sequence[str], repeat: int) -> NDArray[np.str_]:
    return np.repeat(np.array(names, dtype=str), repeat)
