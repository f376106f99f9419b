r"""Error-controlled coupled runs and their tight reference (docs/model.md §9).

:func:`simulate_coupled` runs :mod:`myotendon.mujoco.adaptive`'s third-order (``"ars443"``),
fourth-order (``"ark436"``) or fifth-order (``"ark548"``) method
(``MusculoskeletalModel.simulate(..., method="ars443", rtol=..., atol=...)`` calls it);
:func:`coupled_reference` solves the same continuous system with SciPy (``DOP853`` or
``Radau`` at ``rtol`` 1e-13), for tests and benchmarks.

The continuous problem both solve: the excitation is piecewise constant, each value held over
an interval of the excitation grid ``dt`` (as the fixed-step loop holds it over a step); the
body starts at ``qpos0``, ``qvel0`` and every muscle in static equilibrium at activation ``a0``
(default the excitation at ``t = 0``), as :meth:`Simulator.reset` starts them.

>>> import myotendon.mujoco as mm
>>> model = mm.load_builtin("hanging_mass")
>>> res = model.simulate(0.2, 0.3, method="ars443", rtol=1e-8, atol=1e-10)
>>> ref = coupled_reference(model, 0.2, 0.3, t_eval=[0.2])
>>> bool(abs(res.qpos[-1, 0] - ref.qpos[-1, 0]) < 1e-7)
True
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.checks import column, positive
from myotendon.errors import ParameterError, SimulationFailedWarning, bad
from myotendon.mtu import equilibrium, forces_array, formulation_code, tension, velocities
from myotendon.mujoco import adaptive as ad
from myotendon.mujoco._capi import timer_off
from myotendon.mujoco.result import SimulationResult
from myotendon.mujoco.stages import RUNNING
from myotendon.params import P_TAU, P_TAU_DEACT
from myotendon.trajectory import Trajectory

__all__ = ["COUPLED_METHODS", "Excitation", "coupled_reference", "piecewise_excitation",
           "simulate_coupled"]

COUPLED_METHODS = ad.SCHEMES
"""Names of the error-controlled coupled methods (``simulate(method=...)``)."""

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-8


@dataclass(frozen=True)
class Excitation:
    """A piecewise-constant excitation: ``rows[s]`` (clamped to [0, 1]) held on
    ``[breaks[s], breaks[s + 1])``, the last to the end of the run."""

    breaks: NDArray[np.float64]
    rows: NDArray[np.float64]

    def at(self, t: float) -> NDArray[np.float64]:
        """The excitation held at time ``t`` [s]."""
        s = int(np.searchsorted(self.breaks, t, side="right")) - 1
        return self.rows[max(s, 0)]


def piecewise_excitation(excitation: Any, n: int, duration: float, dt: float) -> Excitation:
    """The excitation of a run as an :class:`Excitation`: a scalar or ``(n,)`` array (held), an
    ``(n_rows, n)`` table (row ``k`` held from ``k dt``), a callable ``t -> (n,)`` (asked at
    every ``k dt``, held over each interval), or an :class:`Excitation`. Only the times where the
    value changes become breaks (the events of the error-controlled method).

    >>> e = piecewise_excitation(lambda t: [0.8 if t >= 0.25 else 0.05], 1, 0.5, 0.001)
    >>> e.breaks.tolist(), e.rows[:, 0].tolist()
    ([0.0, 0.25], [0.05, 0.8])
    """
    if isinstance(excitation, Excitation):
        return excitation
    if isinstance(excitation, (int, float)):  # held from the start (the common case, quick)
        u = float(excitation)
        if not np.isfinite(u):
            raise bad("excitation", "finite", "a non-finite value")
        return Excitation(breaks=np.zeros(1), rows=np.full((1, n), min(max(u, 0.0), 1.0)))
    if callable(excitation):
        k = np.arange(int(np.ceil(duration / dt - 1e-9)) + 1)
        rows = np.array([np.broadcast_to(np.asarray(excitation(float(i * dt)), dtype=float), (n,))
                         for i in k])
    else:
        arr = np.asarray(excitation, dtype=np.float64)
        if arr.ndim <= 1:
            rows = np.broadcast_to(arr, (n,))[None, :].copy()
        elif arr.ndim == 2 and arr.shape[1] == n:
            rows = arr
        else:
            raise bad("excitation", f"a scalar, an ({n},) array, an (n_rows, {n}) table or a "
                      f"callable", f"an array of shape {arr.shape}")
    if not np.all(np.isfinite(rows)):
        raise bad("excitation", "finite", "a non-finite value")
    rows = np.clip(rows, 0.0, 1.0)
    change = np.concatenate([[True], np.any(rows[1:] != rows[:-1], axis=1)])
    idx = np.flatnonzero(change)
    return Excitation(breaks=idx * float(dt), rows=np.ascontiguousarray(rows[idx]))


def _check_scope(model: Any) -> None:
    m = model.mj_model
    if m.nq != m.nv:
        names = [model.joint_names[j] for j in range(m.njnt) if int(m.jnt_type[j]) in (0, 1)]
        raise ParameterError(f"{model.source}: the error-controlled coupled method integrates "
                             f"hinge and slide joints; free and ball joints ({names}) need the "
                             f"fixed-step loop (method='implicit')")
    if m.nu != model.n_muscles:
        raise ParameterError(f"{model.source}: has {m.nu - model.n_muscles} actuators besides "
                             f"the muscles'; the error-controlled method drives the muscles' only")


def _start_pose(model: Any, excitation: Excitation, qpos0: ArrayLike | None,
                qvel0: ArrayLike | None, key: str | None, a0: ArrayLike | None):
    """The run's first ``(q, v, a)``, validated."""
    m = model.mj_model
    n = model.n_muscles
    if key is not None:
        kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key)
        if kid < 0:
            raise bad("key", "a keyframe of the model", key)
        q = m.key_qpos[kid].copy()
        v = m.key_qvel[kid].copy()
    else:
        q = m.qpos0.copy() if qpos0 is None else column("qpos0", qpos0, m.nq).copy()
        v = np.zeros(m.nv) if qvel0 is None else column("qvel0", qvel0, m.nv).copy()
    a = excitation.rows[0].copy() if a0 is None else column("a0", a0, n, low=0.0,
                                                            high=1.0).copy()
    return q, v, a


def _initial_state(model: Any, excitation: Excitation, qpos0: ArrayLike | None,
                   qvel0: ArrayLike | None, key: str | None, a0: ArrayLike | None,
                   formulation: str):
    q, v, a = _start_pose(model, excitation, qpos0, qvel0, key, a0)
    l_mtu = model.lengths(q)
    l_ce = equilibrium(model.muscles, l_mtu, a, formulation=formulation)
    return q, v, a, l_ce


def _t_eval(t_eval: ArrayLike | None, duration: float) -> NDArray[np.float64]:
    if t_eval is None:
        return np.empty(0)
    te = np.asarray(t_eval, dtype=np.float64).ravel()
    if te.size and (not (te[1:] > te[:-1]).all() or not te[0] >= 0
                    or not te[-1] <= duration * (1 + 1e-12)):
        raise bad("t_eval", f"increasing times in [0, {duration!r}]", "other values")
    return te


def simulate_coupled(model: Any, duration: float, excitation: Any, dt: float | None = None, *,
                     method: str = "ars443", rtol: float = DEFAULT_RTOL,
                     atol: float | ArrayLike = DEFAULT_ATOL, t_eval: ArrayLike | None = None,
                     h_fixed: float = 0.0, h_max: float = np.inf, formulation: str = "gh2010",
                     qpos0: ArrayLike | None = None, qvel0: ArrayLike | None = None,
                     key: str | None = None, a0: ArrayLike | None = None) -> SimulationResult:
    """Body and muscles integrated together by an error-controlled method: ``"ars443"`` (third
    order), ``"ark436"`` or ``"ark548"`` (fourth and fifth order; ARS(4,4,3) steps while a
    muscle's activation is below 0.01), docs/model.md §9.

    Parameters as :meth:`MusculoskeletalModel.simulate`'s, and:

    rtol, atol : float
        Relative and absolute tolerance of each step's error estimate; ``atol`` one number for
        every state component (m, rad, m/s, rad/s, activation, m of fibre) or four, for joint
        positions, joint velocities, activations and fibre lengths.
    t_eval : array_like, optional
        Times to record (steps end on them); default every accepted step.
    h_fixed : float
        A fixed step [s] without error control (convergence studies); 0 (default) adapts.
    h_max : float
        Largest step [s].

    The result's ``counters`` hold ``steps`` (accepted), ``rejected`` (error test),
    ``failed`` (non-finite or absurd stages, retried smaller), ``evaluations`` (forward
    dynamics) and ``newton_iterations`` (of the fibre stages, each one balance evaluation);
    ``meta['method']`` the method.

    >>> import myotendon.mujoco as mm
    >>> arm = mm.load_builtin("planar_arm")
    >>> res = simulate_coupled(arm, 0.1, 0.2, rtol=1e-5, atol=1e-7)
    >>> res.success, res.counters["failed"]
    (True, 0)
    """
    t_start = time.perf_counter()
    if method not in COUPLED_METHODS:
        raise bad("method", f"one of {list(COUPLED_METHODS)}", method)
    duration = positive("duration", duration)
    dt = float(model.mj_model.opt.timestep) if dt is None else positive("dt", dt)
    rtol = positive("rtol", rtol)
    atol_arr = np.broadcast_to(np.asarray(atol, dtype=np.float64), (4,)).copy() if np.ndim(
        atol) == 0 or np.size(atol) == 4 else None
    if atol_arr is None or not np.all(atol_arr > 0) or not np.all(np.isfinite(atol_arr)):
        raise bad("atol", "a positive number or four (q, v, a, l_ce)", atol)
    if not (h_fixed >= 0.0 and h_max > 0.0):
        raise bad("h_fixed/h_max", "h_fixed >= 0 and h_max > 0", (h_fixed, h_max))
    _check_scope(model)
    scheme = COUPLED_METHODS.index(method)
    n, m = model.n_muscles, model.mj_model
    exc = piecewise_excitation(excitation, n, duration, dt)
    form_name = formulation
    form = formulation_code(formulation)
    q, v, a = _start_pose(model, exc, qpos0, qvel0, key, a0)
    d, body = _data(model)
    width = max(m.nv, n)
    state = np.zeros((6, width))
    state[0, :m.nv], state[1, :m.nv], state[3, :n] = q, v, a
    ten_id, act_id, p = model.tendon_ids, model.actuator_ids, model.muscles.packed
    l_mtu0 = np.empty(n)
    # lengths, static equilibrium and the first rates in one compiled call (the set-up is
    # charged to every run, and short runs are many); a failure is explained by the checked
    # Python path
    start = ad.start_state(body, ten_id, act_id, p, form, state[0, :m.nv], state[1, :m.nv],
                           state[3, :n], state[4, :n], state[2, :m.nv], l_mtu0)
    if start == ad.START_NO_EQUILIBRIUM:
        equilibrium(model.muscles, model.lengths(q), a, formulation=formulation)
    if start != ad.START_OK:
        raise ParameterError("the initial state gives a non-finite or absurd tension")
    l_ce = state[4, :n].copy()
    te = _t_eval(t_eval, duration)
    record_steps = te.size == 0
    rows = max(16, te.size + 1) if not record_steps else 4096
    rec = _Record(rows, m.nv, n)
    rec.append0(0.0, q, v, a, l_ce, np.zeros(n), l_mtu0, exc.rows[0])
    k = np.zeros(ad.N_K, dtype=np.int64)
    k[ad.K_ROW] = 1
    t_h = np.array([0.0, min(1e-4, duration) if h_fixed == 0 else h_fixed, 0.0, 0.0])
    work = np.zeros((ad.N_WORK, width))
    # MuJoCo's profiling timer off while the method runs: it would read the clock twice per
    # stage of every evaluation, and the method never reads mjData.timer (_capi.timer_off)
    with timer_off():
        while True:
            ad.integrate_chunk(body, ten_id, act_id, p, form, scheme, exc.rows, exc.breaks, te,
                               record_steps, duration, rtol, atol_arr, float(h_fixed),
                               float(h_max), state, t_h, rec.t, rec.q, rec.v, rec.a, rec.l,
                               rec.vce, rec.lmtu, rec.u, k, work)
            if k[ad.K_STATUS] != RUNNING or t_h[0] >= duration:
                break
            rec.grow()
    return _result(model, rec, k, t_h[0], duration, exc, form, form_name, method, rtol,
                   atol_arr, h_fixed, dt, t_start)


def _data(model: Any) -> tuple[mujoco.MjData, ad.Body]:
    """The model's MjData for error-controlled runs and the method's view of it, made once
    (allocating one costs milliseconds, more than a short run) and reset for each run."""
    cached = getattr(model, "_coupled_data", None)
    m = model.mj_model
    if cached is None:
        d = mujoco.MjData(m)
        cached = (d, ad.Body(m._address, d._address, d.qpos, d.qvel, d.qacc, d.ctrl,
                             d.ten_length))
        model._coupled_data = cached
    else:
        mujoco.mj_resetData(m, cached[0])
    return cached


class _Record:
    def __init__(self, rows: int, nv: int, n: int):
        self.t = np.zeros(rows)
        self.q, self.v = np.zeros((rows, nv)), np.zeros((rows, nv))
        self.a, self.l, self.vce = (np.zeros((rows, n)) for _ in range(3))
        self.lmtu, self.u = np.zeros((rows, n)), np.zeros((rows, n))

    def append0(self, t, q, v, a, l, vce, lmtu, u) -> None:
        self.t[0], self.q[0], self.v[0], self.a[0], self.l[0] = t, q, v, a, l
        self.vce[0], self.lmtu[0], self.u[0] = vce, lmtu, u

    def grow(self) -> None:
        for name in ("t", "q", "v", "a", "l", "vce", "lmtu", "u"):
            arr = getattr(self, name)
            setattr(self, name, np.concatenate([arr, np.zeros_like(arr)]))

    def cut(self, rows: int) -> None:
        for name in ("t", "q", "v", "a", "l", "vce", "lmtu", "u"):
            setattr(self, name, getattr(self, name)[:rows])


def _result(model, rec, k, t_reached, duration, exc, form, form_name, method, rtol, atol,
            h_fixed, dt, t_start) -> SimulationResult:
    rec.cut(int(k[ad.K_ROW]))
    p = model.muscles.packed
    forces = forces_array(p, form, rec.lmtu, rec.l, rec.vce, rec.a)
    data = {"u": rec.u, "a": rec.a, "l_mtu": rec.lmtu, "l_ce": rec.l, "v_ce": rec.vce,
            "f_ce": forces[0], "f_pe": forces[1], "f_be": forces[2], "f_se": forces[3]}
    ok = int(k[ad.K_STATUS]) == RUNNING
    counters = {"steps": int(k[ad.K_ACCEPTED]), "rejected": int(k[ad.K_REJECTED]),
                "failed": int(k[ad.K_FAILED]), "evaluations": int(k[ad.K_EVALS]),
                "newton_iterations": int(k[ad.K_NEWTON]), "kink_cuts": int(k[ad.K_KINK]),
                "clamped_excitations": 0}
    message = (f"reached t = {duration:g} s in {counters['steps']} steps ({counters['rejected']} "
               f"rejected, {counters['failed']} failed)" if ok else
               f"diverged at t = {t_reached:.6g} s: a stage's state or tension stayed "
               f"non-finite or above 100 F_max down to a step of {ad.H_MIN:g} s")
    meta = {"model": model.source, "muscle_table": model.table_source, "method": method,
            "formulation": form_name, "rtol": rtol, "atol": atol.tolist(),
            "h_fixed": h_fixed, "excitation_dt": dt, "duration": duration,
            "excitation_breaks": int(exc.breaks.size),
            "wall_time_s": time.perf_counter() - t_start}
    muscles = Trajectory(t=rec.t, names=model.names, data=data,
                         meta={"method": method, "formulation": form_name, "dt": dt,
                               "n_steps": counters["steps"], "every": 1, "duration": duration})
    result = SimulationResult(
        t=rec.t, qpos=rec.q, qvel=rec.v, joint_names=model.joint_names,
        dof_names=model.dof_names, muscles=muscles, moment_arms=None, tendon_length=rec.lmtu,
        meta=meta, qpos_index=model._qpos_index(), qvel_index=model._qvel_index(),
        success=ok, status=0 if ok else int(k[ad.K_STATUS]), message=message,
        t_end=float(t_reached), counters=counters)
    if not ok:
        import warnings
        warnings.warn(message, SimulationFailedWarning, stacklevel=3)
    return result


# --- the reference ------------------------------------------------------------------------------


def coupled_reference(model: Any, duration: float, excitation: Any, dt: float | None = None, *,
                      t_eval: ArrayLike | None = None, rtol: float = 1e-13,
                      atol: float = 1e-13, solver: str = "DOP853", formulation: str = "gh2010",
                      qpos0: ArrayLike | None = None, qvel0: ArrayLike | None = None,
                      a0: ArrayLike | None = None) -> SimulationResult:
    """The coupled continuous system solved by SciPy's ``solve_ivp`` (``DOP853`` or
    ``Radau``) on each interval of constant excitation, restarted at every change: a
    reference for tests and benchmarks (slow: MuJoCo and the muscles are called from Python).

    The fibre rate is the explicit force-velocity relation (:func:`myotendon.mtu.v_ce_explicit`),
    which is singular at ``a = 0`` with a fibre shorter than ``l_opt``: use it where every
    muscle keeps some activation (the excitation stays above about 0.01). Returns the states at
    ``t_eval`` (default: 0 and ``duration``) as a :class:`SimulationResult` (``qpos``,
    ``qvel``, ``muscles.a``, ``muscles.l_ce``).
    """
    from scipy.integrate import solve_ivp

    t0 = time.perf_counter()
    duration = positive("duration", duration)
    dt = float(model.mj_model.opt.timestep) if dt is None else positive("dt", dt)
    _check_scope(model)
    m, n = model.mj_model, model.n_muscles
    nv = m.nv
    exc = piecewise_excitation(excitation, n, duration, dt)
    form = formulation_code(formulation)
    q, v, a, l_ce = _initial_state(model, exc, qpos0, qvel0, None, a0, formulation)
    d = mujoco.MjData(m)
    p = model.muscles.packed
    ten_id, act_id = model.tendon_ids, model.actuator_ids
    tau, tau_d = p[P_TAU], p[P_TAU_DEACT]

    def rhs(_t, y, u):
        d.qpos[:] = y[:nv]
        d.qvel[:] = y[nv:2 * nv]
        a_ = y[2 * nv:2 * nv + n]
        l_ = y[2 * nv + n:]
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        l_mtu = d.ten_length[ten_id]
        a_c = np.clip(a_, 0.0, 1.0)
        for i in range(n):
            d.ctrl[act_id[i]] = -tension(p, i, l_mtu[i], l_[i])
        mujoco.mj_fwdActuation(m, d)
        mujoco.mj_fwdAcceleration(m, d)
        mujoco.mj_fwdConstraint(m, d)
        da = np.where(u >= a_, (u - a_) / tau, (u - a_) / tau_d)
        return np.concatenate([y[nv:2 * nv], d.qacc, da, velocities(p, form, l_mtu, l_, a_c)])

    te = np.array([0.0, duration]) if t_eval is None else _t_eval(t_eval, duration)
    y = np.concatenate([q, v, a, l_ce])
    out = np.full((te.size, y.size), np.nan)
    ends = np.concatenate([exc.breaks[1:][exc.breaks[1:] < duration], [duration]])
    t = 0.0
    evals = 0
    for s, t_next in enumerate(ends):
        u = exc.rows[s]
        inside = np.flatnonzero((te >= t) & (te <= t_next))
        if t_next > t:
            times = np.unique(np.concatenate([te[inside], [t_next]]))
            sol = solve_ivp(rhs, (t, t_next), y, method=solver, rtol=rtol, atol=atol,
                            t_eval=times, args=(u,))
            if sol.status != 0:
                raise RuntimeError(f"reference solve failed at t = {t:g} s: {sol.message}")
            out[inside] = sol.y.T[np.searchsorted(times, te[inside])]
            y = sol.y[:, -1]
            evals += sol.nfev
        else:
            out[inside] = y
        t = t_next
    qq, vv = out[:, :nv], out[:, nv:2 * nv]
    aa, ll = out[:, 2 * nv:2 * nv + n], out[:, 2 * nv + n:]
    data = {"a": aa, "l_ce": ll}
    muscles = Trajectory(t=te, names=model.names, data=data, meta={"method": "reference"})
    return SimulationResult(
        t=te, qpos=qq, qvel=vv, joint_names=model.joint_names, dof_names=model.dof_names,
        muscles=muscles, moment_arms=None, tendon_length=np.full_like(aa, np.nan),
        meta={"method": f"reference ({solver}, rtol {rtol:g}, atol {atol:g})",
              "evaluations": evals, "wall_time_s": time.perf_counter() - t0},
        qpos_index=model._qpos_index(), qvel_index=model._qvel_index(), t_end=duration)

