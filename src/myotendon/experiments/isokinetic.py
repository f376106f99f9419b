"""The isokinetic protocol: constant-speed MTU ramps after isometric pre-activation."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.checks import count
from myotendon.errors import bad
from myotendon.mtu import formulation_code
from myotendon.params import MuscleSet, MusclesLike
from myotendon.simulate import n_steps_for, simulate
from myotendon.experiments.common import (
    _analytic_force, _finite_or_none, _muscle_column, _muscle_set, _number, _replicate,
    _values, static_mtu_length,
)
from myotendon.experiments.result import ExperimentResult


DEFAULT_SPEEDS = (-0.5, -0.25, -0.1, 0.1, 0.25, 0.5)
"""MTU ramp speeds [v_max l_opt]; negative shortens."""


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
