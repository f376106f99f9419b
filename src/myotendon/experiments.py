r"""Classic muscle physiology protocols on the muscle-tendon unit (MTU).

Each protocol is a function that simulates one or more muscles and returns an
:class:`ExperimentResult`: named tables of 1-D columns (one row per point, a ``muscle`` column
naming the muscle, units in :data:`COLUMNS`) and a ``summary`` dict of measured figures beside
the analytic ones they should match.

- :func:`isometric`: the MTU held at a grid of lengths, activated from rest until settled;
  compared with ``a f_L + f_PE``.
- :func:`isotonic`: quick release from isometric at ``l_opt`` to a clamped tendon force; the
  fibre velocity measured by finite differences; compared with ``f_V``.
- :func:`isokinetic`: constant-speed MTU ramps after isometric pre-activation; compared with
  ``f_V`` where the fibre passes ``l_opt``.
- :func:`twitch` and :func:`tetanus`: a short pulse or sustained excitation from rest; rise and
  relaxation times compared with the activation time constants.

"Analytic" always means the model's own static or force-velocity relation evaluated with the
kernels of :mod:`myotendon.curves` / :mod:`myotendon.mtu` at the *measured* state, never a
quantity the simulation reports about itself. In the default ``"gh2010"`` formulation the
parallel element is scaled by ``f_V`` (docs/model.md §1), so the fibre side of the balance is
``F_max [f_V(v) (a f_L(l) + f_PE(l)) - f_BE(l)]``; in ``"geyer2003"`` it is
``F_max [a f_V(v) f_L(l) + f_PE(l)]``. At ``v = 0`` both are ``F_max (a f_L + f_PE)`` (the buffer
is off above ``1 - w``).

>>> from myotendon.presets import geyer_herr_2010
>>> r = isometric(geyer_herr_2010().select(["VAS"]), activations=[1.0], lengths=[0.8, 1.0, 1.2])
>>> r.summary["max_abs_error_pct"] < 0.5
True
>>> sorted(r.tables), r.tables["points"]["force"].shape
(['points'], (3,))
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon import curves
from myotendon._jit import kernel
from myotendon.checks import count
from myotendon.errors import ParameterError, bad
from myotendon.files import write_table_csv
from myotendon.mtu import (
    equilibrium,
    forces_array,
    formulation_code,
    v_ce_explicit,
)
from myotendon.params import MuscleSet, MusclesLike, as_muscle_set
from myotendon.simulate import n_steps_for, simulate

log = logging.getLogger(__name__)

COLUMNS: dict[str, tuple[str, str]] = {
    "muscle": ("", "muscle name"),
    "time": ("s", "time since the protocol's event (release, ramp start, excitation onset)"),
    "u": ("1", "excitation"),
    "a": ("1", "activation"),
    "l_mtu": ("m", "muscle-tendon length"),
    "l_ce": ("m", "fibre length"),
    "l_ce_norm": ("1", "fibre length / l_opt"),
    "v_ce": ("m/s", "fibre velocity, lengthening positive"),
    "v_norm": ("1", "fibre velocity / (v_max l_opt), lengthening positive"),
    "speed_norm": ("1", "MTU ramp speed / (v_max l_opt), lengthening positive"),
    "load": ("N", "clamped tendon force"),
    "load_norm": ("1", "clamped tendon force / F_max"),
    "force": ("N", "tendon force (= muscle force)"),
    "force_norm": ("1", "tendon force / F_max"),
    "force_active": ("N", "contractile-element force F_CE"),
    "force_passive": ("N", "parallel-elastic force F_PE"),
    "force_analytic": ("N", "the model's relation at the measured state (see the module docstring)"),
    "error_norm": ("1", "(measured - analytic) / F_max"),
    "settle_time": ("s", "time after which the force changed slower than tol F_max/s"),
}
"""Every column an experiment table may hold: name -> (unit, description)."""

DEFAULT_ACTIVATIONS = (0.25, 0.5, 1.0)
DEFAULT_LENGTHS = tuple(round(0.5 + 0.05 * i, 10) for i in range(23))
"""Fibre lengths of the isometric grid [l_opt]: the plateau, both limbs and the passive range."""
DEFAULT_LOADS = tuple(round(0.05 * i, 10) for i in range(29))
"""Clamped loads of the quick-release series [F_max]: 0 to 1.4 in steps of 0.05."""
DEFAULT_SPEEDS = (-0.5, -0.25, -0.1, 0.1, 0.25, 0.5)
"""MTU ramp speeds [v_max l_opt]; negative shortens."""

THRESHOLDS = {"isometric": 0.005, "isotonic_shortening": 0.01, "isotonic_lengthening": 0.02}
"""Accuracy required by issue #3, in units of F_max."""


# --- the result object ----------------------------------------------------------------------


@dataclass(frozen=True)
class ExperimentResult:
    """What an experiment measured.

    Attributes
    ----------
    name : str
        The protocol (``"isometric"``, ...).
    muscles : tuple of str
        The muscles, in order.
    tables : dict
        Table name -> column name -> 1-D array; all columns of a table have one length (one row
        per point or sample) and are named in :data:`COLUMNS` (units there, SI).
    summary : dict
        Measured figures, the analytic values they are compared with, and per-muscle values
        under ``"per_muscle"`` (muscle -> flat dict of numbers). JSON-ready (NaN -> None).
    meta : dict
        The protocol's settings.
    params : MuscleSet or None
        The parameters of the muscles (for plots of the analytic curves).
    """

    name: str
    muscles: tuple[str, ...]
    tables: dict[str, dict[str, NDArray[Any]]]
    summary: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    params: MuscleSet | None = None

    def __post_init__(self) -> None:
        for tname, cols in self.tables.items():
            lengths = {len(c) for c in cols.values()}
            if len(lengths) > 1:
                raise ParameterError(f"table {tname!r} columns must have one length, got {sorted(lengths)}")
            unknown = [c for c in cols if c not in COLUMNS]
            if unknown:
                raise ParameterError(f"table {tname!r} has columns not in COLUMNS: {unknown}")

    def select(self, table: str, **where: object) -> dict[str, NDArray[Any]]:
        """Rows of a table whose columns equal the given values (floats compared to 1e-9).

        >>> r = ExperimentResult("x", ("A",), {"t": {"muscle": np.array(["A", "B"]),
        ...                                         "a": np.array([0.5, 1.0])}}, {})
        >>> r.select("t", muscle="B")["a"].tolist()
        [1.0]
        """
        cols = self.tables[table]
        mask = np.ones(len(next(iter(cols.values()))), dtype=bool)
        for key, value in where.items():
            col = cols[key]
            if col.dtype.kind in "US":
                mask &= col == value
            else:
                mask &= np.abs(col - float(value)) <= 1e-9 * max(1.0, abs(float(value)))
        return {k: v[mask] for k, v in cols.items()}

    def units(self, table: str) -> dict[str, str]:
        """Unit of each column of a table."""
        return {c: COLUMNS[c][0] for c in self.tables[table]}

    def to_csv(self, directory: str | Path, stem: str | None = None) -> list[Path]:
        """Write each table as ``<stem>_<table>.csv`` in ``directory``, its title and units in
        ``<stem>_<table>.json`` beside it (see :func:`myotendon.files.write_table_csv`);
        returns the paths, each CSV followed by its JSON file."""
        stem = self.name if stem is None else stem
        paths: list[Path] = []
        for tname, cols in self.tables.items():
            path = Path(directory) / f"{stem}_{tname}.csv"
            paths += write_table_csv(path, cols, self.units(tname), title=f"{self.name} {tname}")
        return paths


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


# --- isometric --------------------------------------------------------------------------------


def isometric(
    muscles: MusclesLike | None = None,
    activations: ArrayLike = DEFAULT_ACTIVATIONS,
    lengths: ArrayLike = DEFAULT_LENGTHS,
    *,
    dt: float = 1e-3,
    tol: float = 1e-4,
    max_duration: float = 3.0,
    formulation: str = "gh2010",
) -> ExperimentResult:
    r"""Isometric force-length sweep: total, active and passive force against fibre length.

    For each muscle, activation ``a`` and target fibre length ``x`` (in ``l_opt``), the MTU is
    held at the length where the static balance would put the fibre at ``x``
    (:func:`static_mtu_length`), starts at rest (``a = 0``, static equilibrium) and is excited
    with ``u = a`` from ``t = 0``. The implicit method (docs/model.md §4) runs until the tendon force
    changes slower than ``tol * F_max`` per second over 10 steps (or for ``max_duration`` s). The
    settled force is compared with :math:`F_{max} (a f_L(l) + f_{PE}(l))` at the *settled*
    fibre length ``l`` (minus ``f_BE`` in ``gh2010``, zero above ``1 - w``).

    Parameters
    ----------
    muscles : MuscleSet, MuscleParams or list, optional
        Default: the Geyer-Herr 2010 presets.
    activations : sequence of float in (0, 1]
    lengths : sequence of float in (1 - w, 2], l_opt
    dt : float
        Step [s]. ``tol``: settling threshold [F_max/s]; the fibre approaches its equilibrium
        with a time constant of up to ~0.15 s (SOL: compliant tendon, slow fibre), so the force
        left to settle is below about ``0.15 s * tol * F_max``. ``max_duration`` [s].
    formulation : {"gh2010", "geyer2003"}

    Returns
    -------
    ExperimentResult
        Table ``points`` (muscle, a, l_mtu, l_ce, l_ce_norm, force, force_active, force_passive,
        force_analytic, error_norm, settle_time); summary ``max_abs_error_pct`` (% of F_max),
        ``threshold_pct`` (0.5), ``passed``, ``all_settled``, ``settle_time_max`` [s].

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = isometric(geyer_herr_2010().select(["SOL"]), activations=[0.5], lengths=[1.0])
    >>> round(float(r.tables["points"]["force"][0]))   # F_max a f_L(1) = 4000 * 0.5 [N]
    2000
    """
    ms = _muscle_set(muscles)
    formulation_code(formulation)  # unknown names fail before any work
    acts = _values("activations", activations, 0.0, 1.0, low_open=True)
    x_min = float(np.max(1.0 - ms.w))
    xs = _values("lengths", lengths, x_min, 2.0, low_open=True, unit="l_opt")
    dt = _number("dt", dt, 0.0, 0.1, unit="s")
    tol = _number("tol", tol, 0.0, 1.0, unit="F_max/s")
    max_duration = _number("max_duration", max_duration, 0.0, 100.0, unit="s")

    n, na, nx = len(ms), len(acts), len(xs)
    k = na * nx
    rep = _replicate(ms, k)
    a_col = np.tile(np.repeat(acts, nx), n)            # (m,) muscle-major, then a, then x
    x_col = np.tile(xs, n * na)
    f_max = rep.f_max
    l_mtu = static_mtu_length(rep, x_col, a_col, formulation)

    # from rest: a = 0 and its static equilibrium, then excitation u = a held
    a = np.zeros(len(rep))
    l_ce = equilibrium(rep, l_mtu, a, formulation=formulation)
    chunk = max(20, round(0.05 / dt))
    settle = np.zeros(len(rep))
    t_now, settled = 0.0, False
    fields = ("a", "l_ce", "v_ce", "f_ce", "f_pe", "f_be", "f_se")
    while not settled and t_now < max_duration - 0.5 * dt:
        tr = simulate(rep, chunk * dt, dt, l_mtu, a_col, method="implicit", formulation=formulation,
                      a0=a, l_ce0=l_ce, record=fields)
        rate = np.abs(np.diff(tr.f_se, axis=0)) / (f_max * dt)   # (chunk, m) [F_max/s]
        moving = rate >= tol
        for j in np.flatnonzero(moving.any(axis=0)):
            settle[j] = t_now + (np.flatnonzero(moving[:, j])[-1] + 1) * dt
        settled = not moving[-10:].any()
        t_now += chunk * dt
        a, l_ce = tr.a[-1].copy(), tr.l_ce[-1].copy()
    if not settled:
        log.warning("isometric: not settled to %g F_max/s after %g s", tol, t_now)

    last = {f: tr.data[f][-1] for f in fields}
    analytic = f_max * static_force_norm(rep, last["l_ce"] / rep.l_opt, a_col, formulation)
    error = (last["f_se"] - analytic) / f_max
    points = {
        "muscle": _muscle_column(ms.names, k), "a": a_col, "l_mtu": l_mtu, "l_ce": last["l_ce"],
        "l_ce_norm": last["l_ce"] / rep.l_opt, "force": last["f_se"], "force_active": last["f_ce"],
        "force_passive": last["f_pe"], "force_analytic": analytic, "error_norm": error,
        "settle_time": settle,
    }
    per = {}
    for i, name in enumerate(ms.names):
        sl = slice(i * k, (i + 1) * k)
        per[name] = {"max_abs_error_pct": float(np.max(np.abs(error[sl]))) * 100.0,
                     "settle_time_max_s": float(np.max(settle[sl])),
                     "f_max_N": float(ms.f_max[i])}
    max_err = float(np.max(np.abs(error)))
    summary = {
        "description": "settled isometric force vs F_max (a f_L + f_PE) at the settled fibre length",
        "max_abs_error_pct": max_err * 100.0, "threshold_pct": THRESHOLDS["isometric"] * 100.0,
        "passed": bool(max_err <= THRESHOLDS["isometric"]), "all_settled": bool(settled),
        "settle_time_max_s": float(np.max(settle)), "per_muscle": per,
    }
    meta = {"activations": acts.tolist(), "lengths_l_opt": xs.tolist(), "dt": dt, "tol": tol,
            "formulation": formulation, "method": "implicit", "simulated_s": t_now}
    return ExperimentResult("isometric", ms.names, {"points": points}, summary, meta, ms)


# --- isotonic (quick release) ----------------------------------------------------------------


@kernel
def force_clamp(p, form, a, l_see, l_ce0, dt, n_steps, out):
    """Fibre length [m] under a clamped tendon force: RK4 on ``dl_ce/dt = v_ce``.

    With the tendon force held, the tendon length ``l_see[j]`` [m] is fixed, so
    ``l_mtu = l_ce + l_see`` and the fibre velocity follows from the force balance
    (:func:`myotendon.mtu.v_ce_explicit`, docs/model.md §1). Column ``j`` of the packed parameters ``p``
    runs from ``l_ce0[j]`` at activation ``a[j]``; ``out`` (``(n_steps + 1, m)``) receives
    ``l_ce`` at every step.
    """
    m = l_ce0.shape[0]
    h = 0.5 * dt
    for j in range(m):
        x = l_ce0[j]
        s = l_see[j]
        aj = a[j]
        out[0, j] = x
        for k in range(n_steps):
            k1 = v_ce_explicit(p, j, form, aj, x + s, x)
            x2 = x + h * k1
            k2 = v_ce_explicit(p, j, form, aj, x2 + s, x2)
            x3 = x + h * k2
            k3 = v_ce_explicit(p, j, form, aj, x3 + s, x3)
            x4 = x + dt * k3
            k4 = v_ce_explicit(p, j, form, aj, x4 + s, x4)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            out[k + 1, j] = x


def isotonic(
    muscles: MusclesLike | None = None,
    loads: ArrayLike = DEFAULT_LOADS,
    *,
    a: float = 1.0,
    hold: float = 0.05,
    duration: float = 0.01,
    window: tuple[float, float] = (0.002, 0.006),
    dt: float = 5e-5,
    formulation: str = "gh2010",
) -> ExperimentResult:
    r"""Quick release to a series of loads: the force-velocity relation, measured.

    1. Isometric pre-activation: the MTU is held at ``l_opt + tendon_length(a)`` (the length at
       which the static balance puts the fibre at ``l_opt``), fully activated (``a``, held by
       ``u = a``) from its static equilibrium, for ``hold`` s (implicit method, 1 ms steps;
       :func:`isometric` shows the settling from rest, which takes up to ~1.5 s for SOL).
    2. Release at ``t = 0``: the tendon force is clamped at ``load * F_max``. The tendon length
       is then fixed (``l_slack (1 + eps_ref sqrt(load))``), ``l_mtu = l_ce + l_see`` and the
       fibre moves at the velocity the force balance gives (:func:`force_clamp`, RK4 with step
       ``dt``) for ``duration`` s.
    3. Measurement: ``v = (l_ce(t2) - l_ce(t1)) / (t2 - t1)`` over ``window = (t1, t2)`` after
       the release (the massless model has no inertial transient; the window starts after it
       would have ended), and the fibre length at the window's middle ``l``.

    The load is compared with the analytic fibre-side force at the measured state,
    :math:`F_{max} [f_V(v)(a f_L(l) + f_{PE}(l)) - f_{BE}(l)]` in ``gh2010`` (PE scaled by
    ``f_V``) or :math:`F_{max} [a f_V(v) f_L(l) + f_{PE}(l)]` in ``geyer2003``, computed by
    :func:`myotendon.mtu.forces`. Loads up to ``F_max`` shorten the fibre; above it they
    lengthen it.

    Returns
    -------
    ExperimentResult
        Tables ``points`` (muscle, load, load_norm, v_ce, v_norm, l_ce_norm, force_analytic,
        error_norm) and ``traces`` (muscle, load_norm, time, l_ce, l_ce_norm, l_mtu, force,
        force_norm; ``time < 0`` is the isometric hold). Summary: ``max_abs_error_pct``
        separately for shortening (loads <= 1) and lengthening (loads > 1), with the
        thresholds 1 % and 2 % of F_max and ``passed``.

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = isotonic(geyer_herr_2010().select(["VAS"]), loads=[0.0, 0.5, 1.2])
    >>> [round(float(v), 3) for v in r.tables["points"]["v_norm"]]
    [-1.0, -0.143, 0.017]
    >>> r.summary["passed"]
    True
    """
    ms = _muscle_set(muscles)
    form = formulation_code(formulation)
    load_n = _values("loads", loads, 0.0, float(np.min(ms.n)) - 0.05, unit="F_max")
    a = _number("a", a, 0.0, 1.0)
    hold = _number("hold", hold, 0.0, 10.0, unit="s")
    dt = _number("dt", dt, 0.0, 1e-3, unit="s")
    duration = _number("duration", duration, 0.0, 1.0, unit="s")
    t1, t2 = (float(w) for w in window)
    if not (0.0 <= t1 < t2 <= duration):
        raise bad("window", f"(t1, t2) with 0 <= t1 < t2 <= duration = {duration:g} s", window)

    # 1. isometric pre-activation at l_opt
    n, nl = len(ms), len(load_n)
    l_iso = ms.l_opt + tendon_length(ms, a)
    pre = simulate(ms, hold, 1e-3, l_iso, a, a0=np.full(n, a), formulation=formulation,
                   record=("a", "l_ce", "f_se"))
    a_rel, l_rel = pre.a[-1], pre.l_ce[-1]

    # 2. release: clamp the tendon force at each load (columns muscle-major)
    rep = _replicate(ms, nl)
    load_col = np.tile(load_n, n)
    l_see = tendon_length(rep, load_col)
    a_col = np.repeat(a_rel, nl)
    n_steps = n_steps_for(duration, dt)
    l_ce = np.empty((n_steps + 1, len(rep)))
    force_clamp(rep.packed, form, a_col, l_see, np.repeat(l_rel, nl), dt, n_steps, l_ce)
    t = np.arange(n_steps + 1) * dt

    # 3. finite-difference velocity over the window, fibre length at its middle
    k1, k2 = round(t1 / dt), round(t2 / dt)
    k2 += (k2 - k1) % 2
    km = (k1 + k2) // 2
    v_meas = (l_ce[k2] - l_ce[k1]) / ((k2 - k1) * dt)
    l_mid = l_ce[km]
    analytic = _analytic_force(rep, form, l_mid, v_meas, a_col)
    error = (load_col * rep.f_max - analytic) / rep.f_max

    points = {
        "muscle": _muscle_column(ms.names, nl), "load": load_col * rep.f_max, "load_norm": load_col,
        "v_ce": v_meas, "v_norm": v_meas / (rep.v_max * rep.l_opt), "l_ce_norm": l_mid / rep.l_opt,
        "force_analytic": analytic, "error_norm": error,
    }
    # traces: the end of the hold (t < 0), then the clamp, thinned to ~100 samples
    n_pre = min(len(pre.t), 21)
    step = max(1, n_steps // 100)
    ks = np.arange(0, n_steps + 1, step)
    t_tr = np.concatenate([pre.t[-n_pre:] - pre.t[-1], t[ks]])
    rows = len(t_tr)
    tr_l_ce = np.vstack([np.repeat(pre.l_ce[-n_pre:], nl, axis=1), l_ce[ks]])
    tr_force = np.vstack([np.repeat(pre.f_se[-n_pre:], nl, axis=1),
                          np.broadcast_to(load_col * rep.f_max, (len(ks), len(rep)))])
    tr_l_mtu = np.vstack([np.broadcast_to(np.repeat(l_iso, nl), (n_pre, len(rep))), l_ce[ks] + l_see])
    traces = {
        "muscle": _muscle_column(ms.names, nl * rows).reshape(n, nl, rows).reshape(-1),
        "load_norm": np.repeat(load_col, rows), "time": np.tile(t_tr, len(rep)),
        "l_ce": tr_l_ce.T.reshape(-1), "l_ce_norm": (tr_l_ce / rep.l_opt).T.reshape(-1),
        "l_mtu": tr_l_mtu.T.reshape(-1), "force": tr_force.T.reshape(-1),
        "force_norm": (tr_force / rep.f_max).T.reshape(-1),
    }

    shorten = load_col <= 1.0

    def worst(mask: NDArray[np.bool_]) -> float:
        return float(np.max(np.abs(error[mask]))) if mask.any() else 0.0

    per = {}
    for i, name in enumerate(ms.names):
        own = np.zeros(len(rep), dtype=bool)
        own[i * nl:(i + 1) * nl] = True
        per[name] = {"shortening_max_error_pct": worst(own & shorten) * 100.0,
                     "lengthening_max_error_pct": worst(own & ~shorten) * 100.0,
                     "v_norm_at_zero_load": _finite_or_none(float(points["v_norm"][own][np.argmin(load_n)]))}
    e_s, e_l = worst(shorten), worst(~shorten)
    summary = {
        "description": "clamped load vs the analytic fibre force F_max f_V(v)(a f_L + f_PE) (gh2010) "
                       "at the measured velocity and fibre length",
        "shortening_max_error_pct": e_s * 100.0, "lengthening_max_error_pct": e_l * 100.0,
        "shortening_threshold_pct": THRESHOLDS["isotonic_shortening"] * 100.0,
        "lengthening_threshold_pct": THRESHOLDS["isotonic_lengthening"] * 100.0,
        "passed": bool(e_s <= THRESHOLDS["isotonic_shortening"] and e_l <= THRESHOLDS["isotonic_lengthening"]),
        "release_l_ce_norm_max_deviation": float(np.max(np.abs(l_rel / ms.l_opt - 1.0))),
        "per_muscle": per,
    }
    meta = {"loads_f_max": load_n.tolist(), "a": a, "hold_s": hold, "duration_s": duration,
            "window_s": [k1 * dt, k2 * dt], "dt": dt, "formulation": formulation, "method": "rk4 force clamp"}
    return ExperimentResult("isotonic", ms.names, {"points": points, "traces": traces}, summary, meta, ms)


# --- isokinetic -------------------------------------------------------------------------------


def isokinetic(
    muscles: MusclesLike | None = None,
    speeds: ArrayLike = DEFAULT_SPEEDS,
    *,
    excursion: float = 0.4,
    a: float = 1.0,
    hold: float = 0.05,
    after: float = 0.1,
    dt: float = 5e-4,
    every: int = 4,
    formulation: str = "gh2010",
) -> ExperimentResult:
    r"""Constant-speed MTU ramps, shortening and lengthening, from isometric pre-activation.

    Each muscle starts excited (``u = a``) in static equilibrium with the fibre at
    ``1 + excursion/2`` l_opt for shortening ramps and ``1 - excursion/2`` for lengthening ones,
    is held for ``hold`` s, moved at ``speed * v_max * l_opt`` [m/s] through ``excursion * l_opt``
    and held again for ``after`` s (implicit method, step ``dt``). Time 0 is the ramp start.

    The fibre passes ``l_opt`` during each ramp; there the measured fibre velocity (the step's
    finite difference) and tendon force give one force-velocity point, compared with the
    analytic fibre force :math:`F_{max} [f_V(v)(a f_L + f_{PE}) - f_{BE}]` at that state.

    Returns
    -------
    ExperimentResult
        Tables ``traces`` (muscle, speed_norm, time, l_mtu, l_ce, l_ce_norm, v_ce, v_norm, force,
        force_norm; every ``every``-th step) and ``points`` (muscle, speed_norm, time, v_ce,
        v_norm, force, force_norm, force_analytic, error_norm, at the ``l_opt`` crossing).
        Summary: ``max_abs_error_pct`` at the crossings, per-muscle peak forces.

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = isokinetic(geyer_herr_2010().select(["VAS"]), speeds=[-0.25, 0.25])
    >>> p = r.tables["points"]
    >>> bool(p["force_norm"][0] < 0.5 < 1.3 < p["force_norm"][1])
    True
    """
    ms = _muscle_set(muscles)
    form = formulation_code(formulation)
    sp = _values("speeds", speeds, -1.0, 1.0, unit="v_max l_opt")
    if np.any(sp == 0.0):
        raise bad("speeds", "non-zero (in [-1, 1] v_max l_opt)", 0.0)
    excursion = _number("excursion", excursion, 0.0, 0.9, unit="l_opt")
    a = _number("a", a, 0.0, 1.0)
    hold = _number("hold", hold, 0.0, 10.0, low_open=False, unit="s")
    after = _number("after", after, 0.0, 10.0, low_open=False, unit="s")
    dt = _number("dt", dt, 0.0, 0.01, unit="s")
    every = count("every", every)

    n, ns = len(ms), len(sp)
    rep = _replicate(ms, ns)
    s_col = np.tile(sp, n)
    x0 = np.where(s_col < 0.0, 1.0 + 0.5 * excursion, 1.0 - 0.5 * excursion)
    l_mtu0 = static_mtu_length(rep, x0, a, formulation)
    speed = s_col * rep.v_max * rep.l_opt                        # m/s
    t_ramp = excursion * rep.l_opt / np.abs(speed)               # s
    duration = hold + float(np.max(t_ramp)) + after
    n_steps = n_steps_for(duration, dt)
    t = np.arange(n_steps + 1) * dt
    l_mtu = l_mtu0 + speed * np.clip(t[:, None] - hold, 0.0, t_ramp)
    tr = simulate(rep, duration, dt, l_mtu, a, a0=np.full(len(rep), a), formulation=formulation,
                  record=("l_mtu", "l_ce", "v_ce", "f_se"))
    time = tr.t - hold

    # force-velocity point where the fibre passes l_opt during the ramp
    pts = {k: np.full(len(rep), math.nan) for k in ("time", "v_ce", "force")}
    k_start = round(hold / dt)
    for j in range(len(rep)):
        d = tr.l_ce[k_start:, j] / rep.l_opt[j] - 1.0
        flips = np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1]))
        if flips.size == 0:
            continue
        k = k_start + int(flips[0])
        frac = -d[k - k_start] / (d[k - k_start + 1] - d[k - k_start])
        pts["time"][j] = time[k] + frac * dt
        pts["v_ce"][j] = (tr.l_ce[k + 1, j] - tr.l_ce[k, j]) / dt
        pts["force"][j] = tr.f_se[k, j] + frac * (tr.f_se[k + 1, j] - tr.f_se[k, j])
    found = np.isfinite(pts["time"])
    analytic = np.full(len(rep), math.nan)
    if found.any():
        sub = MuscleSet([rep[int(j)] for j in np.flatnonzero(found)])
        analytic[found] = _analytic_force(sub, form, sub.l_opt, pts["v_ce"][found], np.full(len(sub), a))
    error = (pts["force"] - analytic) / rep.f_max
    keep = found
    points = {
        "muscle": _muscle_column(ms.names, ns)[keep], "speed_norm": s_col[keep], "time": pts["time"][keep],
        "v_ce": pts["v_ce"][keep], "v_norm": (pts["v_ce"] / (rep.v_max * rep.l_opt))[keep],
        "force": pts["force"][keep], "force_norm": (pts["force"] / rep.f_max)[keep],
        "force_analytic": analytic[keep], "error_norm": error[keep],
    }
    rows = np.arange(0, len(tr.t), every)
    nr = len(rows)

    def long(arr: NDArray[np.float64]) -> NDArray[np.float64]:
        return arr[rows].T.reshape(-1)

    traces = {
        "muscle": _muscle_column(ms.names, ns * nr), "speed_norm": np.repeat(s_col, nr),
        "time": np.tile(time[rows], len(rep)), "l_mtu": long(tr.l_mtu), "l_ce": long(tr.l_ce),
        "l_ce_norm": long(tr.l_ce / rep.l_opt), "v_ce": long(tr.v_ce),
        "v_norm": long(tr.v_ce / (rep.v_max * rep.l_opt)), "force": long(tr.f_se),
        "force_norm": long(tr.f_se / rep.f_max),
    }
    per = {}
    for i, name in enumerate(ms.names):
        sl = slice(i * ns, (i + 1) * ns)
        f_norm = tr.f_se[k_start:, sl] / ms.f_max[i]
        lengthen, shorten = s_col[sl] > 0, s_col[sl] < 0
        per[name] = {
            "peak_force_norm_lengthening": float(f_norm[:, lengthen].max()) if lengthen.any() else None,
            "min_force_norm_shortening": float(f_norm[:, shorten].min()) if shorten.any() else None,
            "crossings": int(found[sl].sum()),
        }
    max_err = float(np.max(np.abs(error[found]))) if found.any() else math.nan
    summary = {
        "description": "tendon force where the fibre passes l_opt vs F_max f_V(v) at the measured velocity",
        "max_abs_error_pct": _finite_or_none(max_err * 100.0), "crossings": int(found.sum()),
        "ramps": len(rep), "per_muscle": per,
    }
    meta = {"speeds_v_max_l_opt": sp.tolist(), "excursion_l_opt": excursion, "a": a, "hold_s": hold,
            "after_s": after, "dt": dt, "every": every, "formulation": formulation, "method": "implicit"}
    return ExperimentResult("isokinetic", ms.names, {"traces": traces, "points": points}, summary, meta, ms)


# --- twitch and tetanus -----------------------------------------------------------------------


def _stimulus_response(kind: str, ms: MuscleSet, width: float, u: float, duration: float,
                       onset: float, dt: float, l_mtu: ArrayLike | None, formulation: str,
                       every: int) -> ExperimentResult:
    """Shared by :func:`twitch` (``width`` = pulse) and :func:`tetanus` (``width`` = stimulus)."""
    formulation_code(formulation)  # unknown names fail before any work
    every = count("every", every)
    n = len(ms)
    u = _number("u", u, 0.0, 1.0)
    dt = _number("dt", dt, 0.0, 1e-3, unit="s")
    onset = _number("onset", onset, 0.0, 10.0, low_open=False, unit="s")
    k_on = round(onset / dt)
    k_off = k_on + max(1, round(width / dt))
    duration = _number("duration", duration, 0.0, 60.0, unit="s")
    n_steps = n_steps_for(duration, dt)
    if k_off + 2 > n_steps:
        raise bad("duration", f"> onset + {'pulse' if kind == 'twitch' else 'stimulus'} "
                  f"= {k_off * dt:g} s", duration)
    if l_mtu is None:
        l_mtu_arr = ms.l_opt + tendon_length(ms, u)
    else:
        l_mtu_arr = np.broadcast_to(np.asarray(l_mtu, dtype=np.float64), (n,)).copy()
    u_tab = np.zeros((n_steps + 1, n))
    u_tab[k_on:k_off] = u
    tr = simulate(ms, duration, dt, l_mtu_arr, u_tab, a0=np.zeros(n), formulation=formulation,
                  record=("u", "a", "l_ce", "f_se"))
    t = tr.t
    per: dict[str, dict[str, Any]] = {}
    for i, name in enumerate(ms.names):
        a_i, f_i = tr.a[:, i], tr.f_se[:, i]
        tau, tau_d = float(ms.tau[i]), float(ms.tau_deact[i])
        t_on, t_off = k_on * dt, k_off * dt
        a_off = float(a_i[k_off])
        row: dict[str, Any] = {"tau_s": tau, "tau_deact_s": tau_d}
        # activation: the exact first-order response, sampled at the steps
        if kind == "tetanus":
            row["a_rise_63_s"] = _crossing(t, a_i, (1.0 - math.exp(-1.0)) * u, k_on, True) - t_on
            row["a_rise_10_90_s"] = (_crossing(t, a_i, 0.9 * u, k_on, True)
                                     - _crossing(t, a_i, 0.1 * u, k_on, True))
        else:
            row["a_peak"] = a_off
            row["a_peak_analytic"] = u * (1.0 - math.exp(-(t_off - t_on) / tau))
        row["a_fall_37_s"] = _crossing(t, a_i, math.exp(-1.0) * a_off, k_off, False) - t_off
        row["a_fall_90_10_s"] = (_crossing(t, a_i, 0.1 * a_off, k_off, False)
                                 - _crossing(t, a_i, 0.9 * a_off, k_off, False))
        # force: rise from the passive baseline to the peak (twitch) or plateau (tetanus)
        f0 = float(f_i[k_on])
        k_pk = int(np.argmax(f_i)) if kind == "twitch" else k_off
        df = float(f_i[k_pk]) - f0
        rel = (f_i - f0) / df if df > 0 else np.zeros_like(f_i)
        row["force_peak_norm"] = float(f_i[k_pk] / ms.f_max[i])
        row["force_time_to_peak_s"] = float(t[k_pk] - t_on) if kind == "twitch" else None
        row["force_rise_10_90_s"] = (_crossing(t, rel, 0.9, k_on, True) - _crossing(t, rel, 0.1, k_on, True))
        row["force_fall_90_10_s"] = (_crossing(t, rel, 0.1, k_pk, False) - _crossing(t, rel, 0.9, k_pk, False))
        row["force_half_relaxation_s"] = _crossing(t, rel, 0.5, k_pk, False) - float(t[k_pk])
        per[name] = {key: (_finite_or_none(v) if isinstance(v, float) else v) for key, v in row.items()}

    def ratio(key: str, ref: str, scale: float = 1.0) -> float | None:
        vals = [per[m][key] / (scale * per[m][ref]) - 1.0 for m in ms.names if per[m][key] is not None]
        return float(max(vals, key=abs)) if vals else None

    summary: dict[str, Any] = {"per_muscle": per}
    if kind == "tetanus":
        summary["description"] = ("step excitation: activation 63 % rise time vs tau, 37 % fall time "
                                  "vs tau_deact; force rise and relaxation (10-90 %)")
        summary["a_rise_63_vs_tau_max_rel_dev"] = ratio("a_rise_63_s", "tau_s")
        summary["a_rise_10_90_vs_tau_ln9_max_rel_dev"] = ratio("a_rise_10_90_s", "tau_s", math.log(9.0))
    else:
        summary["description"] = ("short pulse: peak activation vs 1 - exp(-pulse/tau), activation "
                                   "37 % fall time vs tau_deact; force time to peak and relaxation")
        vals = [per[m]["a_peak"] / per[m]["a_peak_analytic"] - 1.0 for m in ms.names]
        summary["a_peak_max_rel_dev"] = float(max(vals, key=abs))
    summary["a_fall_37_vs_tau_deact_max_rel_dev"] = ratio("a_fall_37_s", "tau_deact_s")
    summary["a_fall_90_10_vs_tau_deact_ln9_max_rel_dev"] = ratio("a_fall_90_10_s", "tau_deact_s", math.log(9.0))

    rows = np.arange(0, len(t), every)

    def long(arr: NDArray[np.float64]) -> NDArray[np.float64]:
        return arr[rows].T.reshape(-1)

    traces = {
        "muscle": _muscle_column(ms.names, len(rows)), "time": np.tile(t[rows] - k_on * dt, n),
        "u": long(tr.u), "a": long(tr.a), "l_ce_norm": long(tr.l_ce / ms.l_opt),
        "force": long(tr.f_se), "force_norm": long(tr.f_se / ms.f_max),
    }
    meta = {("pulse_s" if kind == "twitch" else "stimulus_s"): (k_off - k_on) * dt, "u": u,
            "onset_s": k_on * dt, "duration_s": n_steps * dt, "dt": dt, "l_mtu_m": l_mtu_arr.tolist(),
            "formulation": formulation, "method": "implicit"}
    return ExperimentResult(kind, ms.names, {"traces": traces}, summary, meta, ms)


def twitch(
    muscles: MusclesLike | None = None,
    *,
    pulse: float = 0.005,
    u: float = 1.0,
    duration: float = 0.15,
    onset: float = 0.01,
    dt: float = 1e-4,
    l_mtu: ArrayLike | None = None,
    every: int = 5,
    formulation: str = "gh2010",
) -> ExperimentResult:
    r"""Isometric twitch: an excitation pulse ``u`` for ``pulse`` s from rest.

    The MTU is held at ``l_mtu`` (default: the length at which full excitation ``u`` puts the
    fibre at ``l_opt`` in static equilibrium); the muscle starts at rest (``a = 0``) and
    ``u`` is on from ``onset`` for ``pulse`` s (implicit method, step ``dt``; time 0 in the
    traces is the onset). The activation follows :math:`\dot a = (u - a)/\tau` (docs/model.md §3): its
    peak is :math:`u (1 - e^{-T/\tau})` and it falls to :math:`e^{-1}` of it after
    ``tau_deact``; the force lags it (the fibre must shorten to stretch the tendon).

    The times are measured on every step (linear interpolation between steps); the ``traces``
    table keeps every ``every``-th step.

    Returns
    -------
    ExperimentResult
        Table ``traces`` (muscle, time, u, a, l_ce_norm, force, force_norm). Summary per
        muscle: ``a_peak`` and ``a_peak_analytic``, ``a_fall_37_s`` (≈ tau_deact),
        ``a_fall_90_10_s`` (≈ tau_deact ln 9), ``force_peak_norm``, ``force_time_to_peak_s``,
        ``force_rise_10_90_s``, ``force_fall_90_10_s``, ``force_half_relaxation_s``; overall the
        largest relative deviations from the analytic values.

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = twitch(geyer_herr_2010().select(["VAS"]))
    >>> round(r.summary["per_muscle"]["VAS"]["a_fall_37_s"], 4)
    0.01
    """
    ms = _muscle_set(muscles)
    pulse = _number("pulse", pulse, 0.0, 1.0, unit="s")
    return _stimulus_response("twitch", ms, pulse, u, duration, onset, dt, l_mtu, formulation, every)


def tetanus(
    muscles: MusclesLike | None = None,
    *,
    stimulus: float = 0.6,
    u: float = 1.0,
    duration: float = 0.8,
    onset: float = 0.01,
    dt: float = 1e-4,
    l_mtu: ArrayLike | None = None,
    every: int = 5,
    formulation: str = "gh2010",
) -> ExperimentResult:
    r"""Isometric tetanus: sustained excitation ``u`` for ``stimulus`` s from rest, then off.

    Set-up as in :func:`twitch`. For a step of ``u`` the activation is
    :math:`u (1 - e^{-t/\tau})`, so it reaches 63.2 % after ``tau`` and rises from 10 to 90 %
    in ``tau ln 9``; after the stimulus it decays with ``tau_deact``. The summary compares these
    times, measured from the trajectory, with their analytic values, and gives the force's rise
    and relaxation times (slower: the fibre has to stretch the tendon, and it shortens at a
    finite speed).

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = tetanus(geyer_herr_2010().select(["VAS"]), stimulus=0.1, duration=0.2)
    >>> round(r.summary["per_muscle"]["VAS"]["a_rise_63_s"], 4)
    0.01
    """
    ms = _muscle_set(muscles)
    stimulus = _number("stimulus", stimulus, 0.0, 60.0, unit="s")
    return _stimulus_response("tetanus", ms, stimulus, u, duration, onset, dt, l_mtu, formulation, every)


EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {
    "isometric": isometric, "isotonic": isotonic, "isokinetic": isokinetic,
    "twitch": twitch, "tetanus": tetanus,
}
"""Experiment name -> function."""
