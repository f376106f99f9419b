"""Standalone simulation: prescribed muscle-tendon length and excitation in, trajectories out.

>>> import numpy as np
>>> from myotendon import simulate
>>> from myotendon.presets import geyer_herr_2010
>>> vas = geyer_herr_2010().select(["VAS"])
>>> tr = simulate(vas, duration=0.2, dt=0.001, l_mtu=0.31, u=lambda t: np.where(t >= 0.05, 1.0, 0.01))
>>> tr.t.shape, tr.f_se.shape
((201,), (201, 1))
>>> bool(tr.f_se[-1, 0] > 0.9 * 6000)
True
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.checks import column, count, positive
from myotendon.errors import ParameterError, bad, warn_physical
from myotendon.integrate import METHODS, SPECS, step_muscles
from myotendon.meter import METER_RESULTS, NoMeter, meter_rows, new_meter_state
from myotendon.meter import meter as meter_stage  # simulate() has an argument named meter
from myotendon.mtu import (
    EXPLICIT_A_MIN,
    equilibrium,
    forces_array,
    formulation_code,
    velocities,
)
from myotendon.params import MuscleSet, MusclesLike, as_muscle_set
from myotendon.trajectory import FIELDS, Trajectory

Signal = Union[float, ArrayLike, Callable[[float], ArrayLike]]
"""A scalar, an ``(n,)`` array, an ``(n_steps + 1, n)`` array sampled at the step times, or a
callable ``t -> (n,)``."""

CHUNK_ELEMENTS = 1 << 21
"""Muscle-steps per compiled call: bounds the memory of inputs evaluated from callables."""


@kernel
def run_chunk(p, form, method, l_mtu_in, u_in, a, l_ce, v_ce, n_steps, k0, every,
              rec_a, rec_l_ce, rec_v_ce, history, meter_kind, acc):
    """Advance all muscles ``n_steps`` steps in place and record every ``every``-th state.

    ``method`` is a kind of :data:`myotendon.integrate.SPECS` (it carries ``dt``), so this loop
    is compiled for that method alone.

    ``l_mtu_in`` has 1 row (held) or ``n_steps + 1`` rows (the step times of this chunk);
    ``u_in`` has 1 row or at least ``n_steps`` rows, row ``k`` held over step ``k``. ``k0`` is
    the global index of the chunk's first step. ``history`` is the method's memory of the past
    (see :func:`myotendon.integrate.advance`), updated in place. ``meter_kind`` and ``acc``
    are a meter of :mod:`myotendon.meter` and its accumulator (``NoMeter()`` for none), given
    the state at each step before it is advanced. Returns the number of rows recorded.
    """
    n = a.shape[0]
    const_l = l_mtu_in.shape[0] == 1
    const_u = u_in.shape[0] == 1
    # held inputs: one row view for the whole chunk (a view per step costs a refcount pair)
    u_row = u_in[0]
    l_row = l_mtu_in[0]
    row = 0
    countdown = every - (k0 % every)
    for k in range(n_steps):
        if const_u and const_l:
            u_k, l0, l1 = u_row, l_row, l_row
        else:
            u_k = u_row if const_u else u_in[k]
            l0 = l_row if const_l else l_mtu_in[k]
            l1 = l_row if const_l else l_mtu_in[k + 1]
        meter_stage(meter_kind, p, form, u_k, a, l0, l_ce, v_ce, acc, k0 + k)
        step_muscles(method, p, form, u_k, l0, l1, a, l_ce, v_ce, history)
        countdown -= 1
        if countdown == 0:
            countdown = every
            for i in range(n):
                rec_a[row, i] = a[i]
                rec_l_ce[row, i] = l_ce[i]
                rec_v_ce[row, i] = v_ce[i]
            row += 1
    return row


class InputSignal:
    """An input (see :data:`Signal`) resolved to rows at the step times: ``rows(k_start,
    k_stop)`` -> an ``(m, n)`` array, ``m == 1`` for a held value; ``at(k)`` -> ``(n,)``.

    Shared by :func:`simulate` and :mod:`myotendon.mujoco`, so both read inputs the same way.
    ``check(name, rows)`` validates (and may clamp) every block of rows it produces.

    >>> sig = InputSignal("u", lambda t: 2.0 * t, 1, n_steps=4, dt=0.25, check=check_excitation)
    >>> sig.rows(0, 5)[:, 0].tolist()
    [0.0, 0.5, 1.0, 1.0, 1.0]
    """

    def __init__(self, name: str, value: Signal, n: int, n_steps: int, dt: float,
                 check: Callable[[str, NDArray[np.float64]], NDArray[np.float64]],
                 offset: int = 0):
        # a callable is evaluated at t = (offset + k) dt: a run continued from step `offset`
        # asks for the same times as one that never stopped
        self.name, self.n, self.dt, self.check, self.offset = name, n, dt, check, offset
        self.func = value if callable(value) else None
        self.const: NDArray[np.float64] | None = None
        self.table: NDArray[np.float64] | None = None
        if self.func is not None:
            return
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise bad(name, "a number, an array or a callable t -> (n,)", value) from None
        # writable copies: Numba compiles read-only arrays into separate, slower specialisations
        if arr.ndim <= 1:
            arr = np.broadcast_to(arr, (n,)) if arr.ndim == 0 or arr.shape == (n,) else arr
            if arr.shape != (n,):
                raise ParameterError(f"{name} must have shape ({n},) or ({n_steps + 1}, {n}), got {arr.shape}")
            self.const = check(name, np.array(arr, dtype=np.float64)[None, :])
        elif arr.shape == (n_steps + 1, n):
            self.table = check(name, np.array(arr, dtype=np.float64))
        else:
            raise ParameterError(
                f"{name} must be a scalar or have shape ({n},) or ({n_steps + 1}, {n}) "
                f"(n_steps + 1 = {n_steps + 1} step times, {n} muscles), got shape {arr.shape}"
            )

    def rows(self, k_start: int, k_stop: int) -> NDArray[np.float64]:
        if self.const is not None:
            return self.const
        if self.table is not None:
            return self.table[k_start:k_stop]
        out = np.empty((k_stop - k_start, self.n))
        for r, k in enumerate(range(k_start, k_stop)):
            t = (k + self.offset) * self.dt
            try:
                out[r] = np.broadcast_to(np.asarray(self.func(t), dtype=np.float64), (self.n,))
            except (TypeError, ValueError) as e:
                raise ParameterError(f"{self.name}(t={t!r}) must give a number or shape ({self.n},): {e}") from None
        t0, t1 = (k_start + self.offset) * self.dt, (k_stop - 1 + self.offset) * self.dt
        return self.check(f"{self.name}(t={t0!r}..{t1!r})", out)

    def at(self, k: int) -> NDArray[np.float64]:
        return self.rows(k, k + 1)[0]


def check_length(name: str, arr: NDArray[np.float64]) -> NDArray[np.float64]:
    """MTU lengths must be finite and positive [m]."""
    bad_mask = ~np.isfinite(arr) | (arr <= 0.0)
    if bad_mask.any():
        raise bad(name, "finite and > 0 [m]", arr[bad_mask].flat[0].item())
    return arr


def check_excitation(name: str, arr: NDArray[np.float64]) -> NDArray[np.float64]:
    """Excitations must be finite; they are clamped to [0, 1] (docs/model.md §3)."""
    if not np.all(np.isfinite(arr)):
        raise bad(name, "finite (it is clamped to [0, 1])", arr[~np.isfinite(arr)].flat[0].item())
    return np.clip(arr, 0.0, 1.0)


def n_steps_for(duration: float, dt: float) -> int:
    """Number of steps of a run: ``ceil(duration / dt)``, at least 1.

    The one rule for a duration that is not a whole number of steps, in every simulation of the
    package (:func:`simulate`, the coupled MuJoCo runs, the command line): the run takes whole
    steps of ``dt`` and ends at ``n dt``, the first step time at or after ``duration`` (a
    duration within 1e-9 relative, and within a thousandth of a step, of a whole number of
    steps counts as that number: rounding, never a step dropped from a long run). So
    ``duration = 0.0155`` at ``dt = 0.01`` runs 2 steps, to 0.02 s; the result's
    ``meta["duration"]`` is ``n dt``.

    >>> n_steps_for(0.0155, 0.01), n_steps_for(0.3, 0.1), n_steps_for(1e-6, 0.01)
    (2, 3, 1)
    >>> n_steps_for(3600.0, 1e-9)
    3600000000000
    """
    ratio = duration / dt
    whole = round(ratio)
    n = whole if abs(ratio - whole) <= min(1e-9 * ratio, 1e-3) else math.ceil(ratio)
    return max(1, n)


def recorded_steps(n_steps: int, every: int) -> NDArray[np.int64]:
    """The steps a run records with ``every``: 0, every, 2 every, ... and always the last.

    >>> recorded_steps(10, 4).tolist(), recorded_steps(8, 4).tolist()
    ([0, 4, 8, 10], [0, 4, 8])
    """
    steps = np.arange(0, n_steps + 1, every)
    return steps if steps[-1] == n_steps else np.append(steps, n_steps)


# --- memory: estimated before anything is allocated ------------------------------------------

MEMORY_MAX = 2 * 1024**3
"""Largest memory [bytes] a run may ask for up front (2 GiB): :func:`simulate`'s recorded
arrays, plus whatever a caller adds (the command line's interpolated CSV inputs). Above it,
:func:`check_memory` raises naming the size and the options that shrink it."""


def check_memory(n_steps: int, n_muscles: int, n_fields: int, every: int, *, extra: int = 0,
                 extra_what: str = "", every_name: str = "every",
                 record_name: str | None = "record") -> int:
    """Bytes a run records (``n_steps // every + 1`` rows, plus the last step, of ``n_fields`` float64 per muscle,
    plus the step index and time of each row) plus ``extra``; returns them, or raises
    :class:`~myotendon.errors.ParameterError` above :data:`MEMORY_MAX` with the size and the
    options that shrink it (``every_name``, ``record_name``: how the caller spells them).

    >>> check_memory(1000, 1, 9, 1)
    88088
    >>> check_memory(10**8, 1, 9, 1)
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: the run would need 8.2 GiB of memory (100000001 recorded steps x 1 muscle(s) x 9 field(s) x 8 bytes, plus times), more than MEMORY_MAX = 2 GiB: record every k-th step only (every >= 5), fewer fields (record=[...], 9 now), or take fewer steps (a larger dt or a shorter duration)
    """
    n_rec = n_steps // every + 1 + (n_steps % every != 0)  # and the last step always
    per_row = 8 * (n_muscles * n_fields + 2)
    total = n_rec * per_row + extra
    if total <= MEMORY_MAX:
        return total
    what = f"{n_rec} recorded steps x {n_muscles} muscle(s) x {n_fields} field(s) x 8 bytes, plus times"
    if extra:
        what += f"; {_bytes_text(extra)} for {extra_what}"
    advice = []
    rows = (MEMORY_MAX - extra) // per_row
    if rows >= 1 and n_steps // rows + 1 > every:
        advice.append(f"record every k-th step only ({every_name} >= {n_steps // rows + 1})")
    if record_name is not None and n_fields > 1:
        advice.append(f"fewer fields ({record_name}=[...], {n_fields} now)")
    advice.append("take fewer steps (a larger dt or a shorter duration)")
    raise ParameterError(f"the run would need {_bytes_text(total)} of memory ({what}), more than "
                         f"MEMORY_MAX = {_bytes_text(MEMORY_MAX)}: {', '.join(advice[:-1])}"
                         f"{', or ' if len(advice) > 1 else ''}{advice[-1]}")


def _bytes_text(n: int) -> str:
    for unit, size in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} bytes"


def simulate(
    muscles: MusclesLike,
    duration: float,
    dt: float,
    l_mtu: Signal,
    u: Signal,
    method: str = "implicit",
    formulation: str = "gh2010",
    a0: ArrayLike | None = None,
    l_ce0: ArrayLike | None = None,
    *,
    record: Iterable[str] | None = None,
    every: int = 1,
    progress: bool = False,
    meter: Any = None,
) -> Trajectory:
    """Simulate muscles under prescribed MTU length ``l_mtu`` [m] and excitation ``u``.

    Each of ``l_mtu`` and ``u`` is a scalar, an ``(n,)`` array (held), an ``(n_steps + 1, n)``
    array at the step times ``k dt`` (``u`` held over each step, ``l_mtu`` linear between
    samples) or a callable ``t -> (n,)``; ``u`` is clamped to [0, 1]. ``n_steps =
    ceil(duration / dt)``. The initial state defaults to ``a = u(0)`` and the static equilibrium
    at ``l_mtu(0)`` (docs/model.md §5). ``method`` is one of ``"implicit"`` (default), ``"euler"``,
    ``"rk4"``, ``"bdf2"``, ``"reference"`` (docs/model.md §4); ``formulation`` ``"gh2010"`` or ``"geyer2003"``.

    ``record`` limits the stored fields (default: all of :data:`~myotendon.trajectory.FIELDS`);
    ``every`` stores every k-th step only, and always the first and the last
    (:func:`recorded_steps`). ``progress`` shows a bar. ``meter`` integrates a quantity along
    the run at every step, whatever is recorded: metabolic energy with
    ``meter=myotendon.energy.energy_meter("wang2012", muscles, dt)``, read back as
    ``trajectory.energy`` (an :class:`~myotendon.energy.EnergyResult`).
    The records are allocated up front; a run whose records would take more than
    :data:`MEMORY_MAX` (2 GiB) raises :class:`~myotendon.errors.ParameterError` before it starts,
    naming the size and how ``record`` and ``every`` shrink it.
    Returns a :class:`~myotendon.trajectory.Trajectory`.
    """
    ms = as_muscle_set(muscles)
    n = len(ms)
    duration, dt = positive("duration", duration), positive("dt", dt)
    if method not in METHODS:
        raise bad("method", f"one of {sorted(METHODS)}", method)
    form = formulation_code(formulation)
    fields = _fields(record)
    every = count("every", every)
    n_steps = n_steps_for(duration, dt)
    l_sig = InputSignal("l_mtu", l_mtu, n, n_steps, dt, check_length)
    u_sig = InputSignal("u", u, n, n_steps, dt, check_excitation)

    u_start = u_sig.at(0)
    a = u_start.copy() if a0 is None else column("a0", a0, n, low=0.0, high=1.0).copy()
    l_start = l_sig.at(0)
    if l_ce0 is None:
        l_ce = equilibrium(ms, l_start, a, formulation=formulation).copy()
    else:
        l_ce = column("l_ce0", l_ce0, n, low=0.0, low_ok=False).copy()
    # the explicit methods take the velocity from the state (docs/model.md §4); the implicit ones use it
    # as a Newton guess and BDF2's history, and a balanced start is at rest
    implicit_start = l_ce0 is None and method in ("implicit", "bdf2")
    v_ce = np.zeros(n) if implicit_start else velocities(ms.packed, form, l_start, l_ce, a)

    check_memory(n_steps, n, len(fields), every)  # before allocating: a typo in dt asks for TiB
    rec_steps = recorded_steps(n_steps, every)
    n_rec = len(rec_steps)
    out = {f: np.empty((n_rec, n)) for f in fields}
    state = {"a": a[None, :], "l_ce": l_ce[None, :], "v_ce": v_ce[None, :]}
    _store(ms, form, out, 0, state, l_start[None, :], u_start[None, :])

    meta = {"method": method, "formulation": formulation, "dt": dt, "n_steps": n_steps,
            "every": every, "duration": n_steps * dt}
    meter_kind = NoMeter() if meter is None else meter
    acc = new_meter_state(meter_rows(meter_kind), n)
    if meter is not None:
        if method == "reference":
            raise ParameterError("method='reference' takes no meter (it is SciPy's adaptive "
                                 "integrator); integrate its trajectory afterwards instead")
        if getattr(meter, "dt", dt) != dt:
            raise ParameterError(f"the meter was made for dt={meter.dt!r} s, the run has dt={dt!r} s")
    if method == "reference":
        from myotendon.reference import integrate_reference

        states = integrate_reference(ms, form, dt, n_steps, l_sig, u_sig, a, l_ce, rec_steps)
        for r0 in range(1, n_rec, 4096):
            ks = rec_steps[r0:r0 + 4096]
            part = {key: val[r0 - 1:r0 - 1 + len(ks)] for key, val in states.items()}
            _store(ms, form, out, r0, part, _rows_at(l_sig, ks), _rows_at(u_sig, ks))
        return _check_outputs(ms, Trajectory(t=rec_steps * dt, names=ms.names, data=out, meta=meta))

    spec = SPECS[method]
    explicit = spec.explicit
    warned = explicit and a.min() < EXPLICIT_A_MIN and _warn_low_activation(method, float(a.min()))
    kind = spec.kind(ms.packed, dt)
    history = spec.history(dt, l_ce, v_ce)
    chunk = max(1, CHUNK_ELEMENTS // n)
    chunk = max(every, chunk - chunk % every)
    bar = progress_bar(progress, n_steps)
    row = 1
    for k0 in range(0, n_steps, chunk):
        k1 = min(n_steps, k0 + chunk)
        m = k1 - k0
        n_rec_chunk = (k1 // every) - (k0 // every)
        rec = {key: np.empty((n_rec_chunk, n)) for key in ("a", "l_ce", "v_ce")}
        l_rows = l_sig.rows(k0, k1 + 1)
        u_rows = u_sig.rows(k0, k1)
        if explicit and not warned and u_rows.min() < EXPLICIT_A_MIN:
            warned = _warn_low_activation(method, float(u_rows.min()))
        got = run_chunk(ms.packed, form, kind, l_rows, u_rows, a, l_ce, v_ce, m, k0, every,
                        rec["a"], rec["l_ce"], rec["v_ce"], history, meter_kind, acc)
        assert got == n_rec_chunk
        _check_finite(ms, a, l_ce, v_ce, k1 * dt)
        if got:
            ks = rec_steps[row:row + got]
            _store(ms, form, out, row, rec, _pick(l_sig, l_rows, k0, ks), _pick(u_sig, u_rows, k0, ks))
            row += got
        if bar is not None:
            bar.update(m)
    if bar is not None:
        bar.close()
    if row < n_rec:  # the final step, when n_steps is not a multiple of every
        ks = rec_steps[row:]
        _store(ms, form, out, row, {"a": a[None, :], "l_ce": l_ce[None, :], "v_ce": v_ce[None, :]},
               _rows_at(l_sig, ks), _rows_at(u_sig, ks))
    energy = None
    if meter is not None:
        _meter_now(meter_kind, ms.packed, form, u_sig.at(n_steps), a, l_sig.at(n_steps), l_ce, v_ce,
                   acc, n_steps)
        energy = METER_RESULTS[type(meter_kind)](meter_kind, acc, ms.names, None)
    return _check_outputs(ms, Trajectory(t=rec_steps * dt, names=ms.names, data=out, meta=meta,
                                         energy=energy))


@kernel
def _meter_now(kind, p, form, u, a, l_mtu, l_ce, v_ce, acc, k):
    meter_stage(kind, p, form, u, a, l_mtu, l_ce, v_ce, acc, k)


def _check_finite(ms: MuscleSet, a, l_ce, v_ce, t: float) -> None:
    """A safety net, never expected to fire inside the documented domain (docs/model.md §5): a
    non-finite state stops the run with the muscle, the time and the value named."""
    for name, arr in (("a", a), ("l_ce", l_ce), ("v_ce", v_ce)):
        bad_at = np.flatnonzero(~np.isfinite(arr))
        if bad_at.size:
            j = int(bad_at[0])
            raise FloatingPointError(
                f"muscle {ms.names[j]!r}: {name} became {float(arr[j])!r} by t={t!r} s; "
                "inputs outside the documented domain? (method='implicit' is stable at any dt)")


TENDON_FORCE_WARN = 9.0
"""Tendon force [F_max] above which :func:`simulate` warns (a
:class:`~myotendon.errors.PhysicalRangeWarning`): ``f_SE = 9`` at a tendon strain of
``3 eps_ref``, well past where any real tendon tears (an MTU length beyond the muscle's reach)."""


def _check_outputs(ms: MuscleSet, tr: Trajectory) -> Trajectory:
    """The recorded forces: a non-finite one stops the run (FloatingPointError naming the muscle,
    the field, the time and the value); a tendon force above :data:`TENDON_FORCE_WARN` F_max
    (from ``f_se``, else from ``l_mtu`` and ``l_ce`` when recorded) warns, per muscle."""
    for name in ("f_ce", "f_pe", "f_be", "f_se"):
        arr = tr.data.get(name)
        if arr is None or arr.size == 0 or (np.isfinite(arr.max()) and np.isfinite(arr.min())):
            continue
        r, j = (int(x) for x in np.argwhere(~np.isfinite(arr))[0])
        raise FloatingPointError(
            f"muscle {ms.names[j]!r}: {name} is {float(arr[r, j])!r} N at t={float(tr.t[r])!r} s; forces "
            f"must be finite (parameters far outside any muscle's range? F_max = {float(ms.f_max[j])!r} N)")
    if "f_se" in tr.data:
        f_norm = tr.data["f_se"] / ms.f_max
    elif "l_mtu" in tr.data and "l_ce" in tr.data:
        strain = (tr.data["l_mtu"] - tr.data["l_ce"] - ms.l_slack) / ms.l_slack
        f_norm = np.square(np.maximum(strain, 0.0) / ms.eps_ref)
    else:
        return tr
    if f_norm.size == 0:
        return tr
    peaks = f_norm.max(axis=0)
    over = [j for j in range(len(ms)) if peaks[j] > TENDON_FORCE_WARN]
    if over:
        parts = []
        for j in over[:3]:
            r = int(np.argmax(f_norm[:, j]))
            where = f"l_mtu = {float(tr.data['l_mtu'][r, j]):.4g} m, " if "l_mtu" in tr.data else ""
            parts.append(f"{ms.names[j]!r} {float(peaks[j]):.3g} F_max at t={float(tr.t[r]):.4g} s ({where}"
                         f"l_opt + l_slack = {float(ms.l_opt[j] + ms.l_slack[j]):.4g} m)")
        more = f"; and {len(over) - 3} more muscle(s)" if len(over) > 3 else ""
        warn_physical(f"tendon force above {TENDON_FORCE_WARN:g} F_max (a tendon strain above 3 eps_ref, "
                      f"beyond any real tendon): muscle {'; muscle '.join(parts)}{more}; is l_mtu in "
                      "the muscle's reach?")
    return tr


def _warn_low_activation(method: str, value: float) -> bool:
    warnings.warn(
        f"method {method!r} with activation or excitation {value!r} < {EXPLICIT_A_MIN:g}: the "
        "explicit force-velocity relation is singular at a = 0 and the fibre may overshoot; "
        "use method='implicit' (exact at a = 0)", RuntimeWarning, stacklevel=3)
    return True


def _pick(sig: InputSignal, rows: NDArray[np.float64], k0: int,
          ks: NDArray[np.int64]) -> NDArray[np.float64]:
    """The signal at steps ``ks`` from the chunk's ``rows`` (which start at step ``k0``), so a
    callable is not evaluated twice; steps past the rows are evaluated."""
    if rows.shape[0] == 1 and sig.func is None and sig.table is None:
        return np.broadcast_to(rows, (len(ks), sig.n))
    idx = ks - k0
    inside = idx < rows.shape[0]
    if inside.all():
        return rows[idx]
    out = np.empty((len(ks), sig.n))
    out[inside] = rows[idx[inside]]
    out[~inside] = _rows_at(sig, ks[~inside])
    return out


def _rows_at(sig: InputSignal, ks: NDArray[np.int64]) -> NDArray[np.float64]:
    if sig.const is not None:
        return np.broadcast_to(sig.const, (len(ks), sig.n))
    if sig.table is not None:
        return sig.table[ks]
    return np.vstack([sig.at(int(k)) for k in ks]) if len(ks) else np.empty((0, sig.n))


def _store(ms: MuscleSet, form: int, out: dict, row: int, state: dict, l_rows, u_rows) -> None:
    r = len(state["a"])
    if r == 0:
        return
    l_rows = np.ascontiguousarray(np.broadcast_to(l_rows, (r, len(ms))))
    src = {"u": u_rows, "l_mtu": l_rows, **state}
    if any(f.startswith("f_") for f in out):
        f = forces_array(ms.packed, form, l_rows, state["l_ce"], state["v_ce"], state["a"])
        src.update(f_ce=f[0], f_pe=f[1], f_be=f[2], f_se=f[3])
    for name, arr in out.items():
        arr[row:row + r] = src[name]


def _fields(record: Iterable[str] | None) -> tuple[str, ...]:
    if record is None:
        return FIELDS
    if isinstance(record, str):
        record = [record]
    chosen = list(record)
    unknown = [f for f in chosen if f not in FIELDS]
    if unknown or not chosen:
        raise bad("record", f"a non-empty list of fields from {list(FIELDS)}", chosen)
    return tuple(f for f in FIELDS if f in chosen)


def progress_bar(progress: bool, total: int):
    """A tqdm bar over ``total`` steps on stderr, or ``None`` when ``progress`` is off."""
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulating", leave=False, mininterval=0.5)
