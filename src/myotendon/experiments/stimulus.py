"""Twitch and tetanus: a short pulse or a sustained excitation from rest."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.checks import count
from myotendon.errors import bad
from myotendon.mtu import formulation_code
from myotendon.params import MuscleSet, MusclesLike
from myotendon.simulate import n_steps_for, simulate
from myotendon.experiments.common import (
    _crossing, _finite_or_none, _muscle_column, _muscle_set, _number, tendon_length,
)
from myotendon.experiments.result import ExperimentResult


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
