"""The isotonic quick-release protocol: the force-velocity curve from clamped loads."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.errors import bad
from myotendon.mtu import formulation_code, v_ce_explicit
from myotendon.params import MusclesLike
from myotendon.simulate import n_steps_for, simulate
from myotendon.experiments.common import (
    THRESHOLDS, _analytic_force, _finite_or_none, _muscle_column, _muscle_set, _number,
    _replicate, _values, tendon_length,
)
from myotendon.experiments.result import ExperimentResult


DEFAULT_LOADS = tuple(round(0.05 * i, 10) for i in range(29))
"""Clamped loads of the quick-release series [F_max]: 0 to 1.4 in steps of 0.05."""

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
