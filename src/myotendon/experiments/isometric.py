"""The isometric protocol: the MTU held at a grid of lengths, activated until settled."""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike

from myotendon.mtu import equilibrium, formulation_code
from myotendon.params import MusclesLike
from myotendon.simulate import simulate
from myotendon.experiments.common import (
    THRESHOLDS, _muscle_column, _muscle_set, _number, _replicate, _values, static_force_norm,
    static_mtu_length,
)
from myotendon.experiments.result import ExperimentResult

log = logging.getLogger(__name__)


DEFAULT_ACTIVATIONS = (0.25, 0.5, 1.0)
DEFAULT_LENGTHS = tuple(round(0.5 + 0.05 * i, 10) for i in range(23))
"""Fibre lengths of the isometric grid [l_opt]: the plateau, both limbs and the passive range."""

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
