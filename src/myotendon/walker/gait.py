"""A walk's result, its gait events and metrics, and its tables.

:class:`WalkResult` holds the recorded run as arrays with names and units: Geyer's joint
angles, the ground forces per leg, the contact states, the reflex law's signals and the muscle
states. :func:`gait_metrics` finds the gait events (a leg's touchdown: one of its contact
points enters the ground) and measures the steady gait between them; :func:`cycle` resamples a
signal over the gait cycle (one stride, touchdown to touchdown of the left leg, 0-100 %).

>>> import numpy as np
>>> td = touchdowns(np.array([0, 0, 1, 1, 0, 0, 1, 1], dtype=bool))
>>> td.tolist()
[2, 6]
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon.energy import EnergyResult, state_rates
from myotendon.files import write_csv, write_sto
from myotendon.io import write_json
from myotendon.mujoco.ground import NONE, U_FX, U_FZ, U_STATE, U_STRIDE
from myotendon.walker.model import G, LEGS, M_BODY, MUSCLES, POINTS, WalkerModel, geyer_angles

__all__ = ["HUMAN_COT", "METRIC_UNITS", "WalkResult", "cycle", "gait_metrics",
           "limit_torques", "muscle_power", "touchdowns"]

BW = M_BODY * G
"""Body weight [N]."""

SKIP_STRIDES = 3
"""Strides of each leg left out of the metrics at the start (Geyer's start is a transient)."""

METRIC_UNITS = {
    "speed": "m/s", "step_length": "m", "stride_time": "s", "cadence": "steps/min",
    "stance_fraction": "1", "double_support_fraction": "1", "trunk_lean_mean": "deg",
    "trunk_lean_sd": "deg", "peak_vertical_grf": "body weights",
    "peak_vertical_grf_max": "body weights", "distance": "m", "time": "s", "strides": "1",
    "cost_of_transport": "J/(kg m)", "cost_of_transport_run": "J/(kg m)",
    "metabolic_power": "W/kg", "effort": "1", "limit_torque_mean": "N m",
    "limit_torque_max": "N m",
}
"""The unit of each gait metric. Over the steady strides: ``speed`` ... ``trunk_lean_sd``,
``peak_vertical_grf*``, ``cost_of_transport`` (gross: the muscles' metered energy plus the basal
rate, per body mass and distance) and ``metabolic_power`` (gross, per body mass); over the whole
run: ``distance``, ``time``, ``cost_of_transport_run`` (Geyer's start included), ``effort``
(the mean over time and muscles of the activation squared), ``limit_torque_mean`` (the mean
over time of the soft limits' summed absolute torques) and ``limit_torque_max`` (their largest
torque at one joint)."""

HUMAN_COT = (3.3, 3.5)
"""Gross metabolic cost of transport [J/(kg m)] of human walking near 1.3 m/s, for comparison
(docs/walker.md §10)."""


@dataclasses.dataclass
class WalkResult:
    """A walk, recorded every ``every`` steps.

    ``t`` [s] (n,); ``qpos``, ``qvel`` MuJoCo's (n, 9); ``angles`` Geyer's (n, 2 legs, 3:
    ankle phi12, knee phi23, hip phi34) [rad]; ``lean`` the trunk's (n,) [rad]; ``grf`` the
    ground force on each leg (n, 2, 2: horizontal, vertical) [N]; ``contact`` each contact point
    in the ground (n, 4: heel_l, ball_l, heel_r, ball_r); ``points`` their positions (n, 4, 2:
    x, z) [m]; ``signals`` the reflex law's (n, 2, 4: stance, DS, leg load, take-off lean);
    ``muscles`` per field (``u``, ``a``, ``l_ce``, ``v_ce``, ``l_mtu``, ``f_se``) (n, 14);
    ``status``, ``message``, ``success``, ``t_end`` as every run's; ``metrics`` the gait
    metrics (:data:`METRIC_UNITS`); ``meta`` how it was made; ``energy`` the metabolic energy
    metered in the loop over the whole walk (``None`` without an energy model) and
    ``muscle_energy`` each muscle's metered energy since the start at every row [J] (n, 14),
    0 rows without one; ``limits`` the soft limits' torques [N m] (n, 2 legs, 3: ankle, knee,
    hip; positive where they increase Geyer's angle), from the recorded state.
    """

    t: NDArray[np.float64]
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    angles: NDArray[np.float64]
    lean: NDArray[np.float64]
    grf: NDArray[np.float64]
    contact: NDArray[np.bool_]
    points: NDArray[np.float64]
    signals: NDArray[np.float64]
    muscles: dict[str, NDArray[np.float64]]
    names: tuple[str, ...]
    status: int
    status_name: str
    message: str
    success: bool
    t_end: float
    fell: bool
    metrics: dict[str, Any]
    meta: dict[str, Any]
    energy: EnergyResult | None = None
    muscle_energy: NDArray[np.float64] = dataclasses.field(
        default_factory=lambda: np.zeros((0, 14)))
    limits: NDArray[np.float64] = dataclasses.field(
        default_factory=lambda: np.zeros((0, 2, 3)))

    @property
    def body_mass(self) -> float:
        """The walker's mass [kg]."""
        return M_BODY

    def metric(self, name: str) -> float:
        """One metric of :data:`METRIC_UNITS` as a float (``nan`` where it is undefined): what an
        objective reads.

        >>> from myotendon.walker import walk
        >>> res = walk(duration=0.1, figures=False)
        >>> res.metric("time"), bool(np.isnan(res.metric("speed")))
        (0.1, True)
        """
        if name not in METRIC_UNITS:
            raise KeyError(f"no metric {name!r}; known: {sorted(METRIC_UNITS)}")
        v = self.metrics.get(name)
        return float("nan") if v is None else float(v)

    def leg_contact(self, leg: int) -> NDArray[np.bool_]:
        """Whether leg ``leg`` (0 left, 1 right) has a point in the ground, per row."""
        return self.contact[:, 2 * leg] | self.contact[:, 2 * leg + 1]

    def save(self, folder: str | os.PathLike[str]) -> list[Path]:
        """Write ``walk.csv`` (and ``walk.sto``, OpenSim's format) with the joint angles, ground
        forces, contact and reflex signals, muscle excitations and states, and ``metrics.json``;
        returns the paths."""
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        labels, table, units = self.table()
        written = write_csv(out / "walk.csv", labels, table,
                            meta={"units": units, **{k: v for k, v in self.meta.items()},
                                  "status": self.status, "message": self.message})
        write_sto(out / "walk.sto", labels, table, name="myotendon walk")
        write_json(out / "metrics.json", {"metrics": self.metrics, "units": METRIC_UNITS,
                                          "status": self.status_name, "message": self.message,
                                          "meta": self.meta})
        return [*written, out / "walk.sto", out / "metrics.json"]

    def table(self) -> tuple[list[str], NDArray[np.float64], dict[str, str]]:
        """The CSV's columns: labels, the (n, columns) table and a unit per label."""
        cols: list[tuple[str, NDArray, str]] = [("time", self.t, "s"),
                                               ("hip_x", self.qpos[:, 0], "m"),
                                               ("hip_z", self.qpos[:, 1], "m"),
                                               ("trunk_lean", self.lean, "rad")]
        for li, leg in enumerate(LEGS):
            for ji, joint in enumerate(("ankle", "knee", "hip")):
                cols.append((f"{joint}_{leg}", self.angles[:, li, ji], "rad (Geyer's angle)"))
        for li, leg in enumerate(LEGS):
            cols.append((f"grf_x_{leg}", self.grf[:, li, 0], "N"))
            cols.append((f"grf_z_{leg}", self.grf[:, li, 1], "N"))
        for pi, name in enumerate(POINTS):
            cols.append((f"contact_{name}", self.contact[:, pi].astype(float), "1"))
        for li, leg in enumerate(LEGS):
            for si, sig in enumerate(("stance", "DS", "leg_load", "theta_TO")):
                unit = {"leg_load": "m_HAT g", "theta_TO": "rad"}.get(sig, "1")
                cols.append((f"{sig}_{leg}", self.signals[:, li, si], unit))
        for li, leg in enumerate(LEGS):
            for ji, joint in enumerate(("ankle", "knee", "hip")):
                cols.append((f"limit_torque_{joint}_{leg}", self.limits[:, li, ji], "N m"))
        munits = {"u": "1", "a": "1", "l_ce": "m", "v_ce": "m/s", "l_mtu": "m", "f_se": "N"}
        for field, unit in munits.items():
            for i, name in enumerate(self.names):
                cols.append((f"{name}.{field}", self.muscles[field][:, i], unit))
        if len(self.muscle_energy):
            for i, name in enumerate(self.names):
                cols.append((f"{name}.energy", self.muscle_energy[:, i], "J"))
        labels = [c[0] for c in cols]
        return labels, np.column_stack([c[1] for c in cols]), {c[0]: c[2] for c in cols}


def touchdowns(contact: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Rows where ``contact`` turns on (not at the first row)."""
    c = np.asarray(contact, dtype=bool)
    return np.flatnonzero(c[1:] & ~c[:-1]) + 1


def liftoffs(contact: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Rows where ``contact`` turns off."""
    c = np.asarray(contact, dtype=bool)
    return np.flatnonzero(~c[1:] & c[:-1]) + 1


def strides(res: WalkResult, leg: int = 0, skip: int = SKIP_STRIDES) -> list[tuple[int, int]]:
    """``(start, end)`` rows of the steady strides of ``leg``: touchdown to next touchdown,
    the first ``skip`` left out."""
    td = touchdowns(res.leg_contact(leg))
    pairs = list(zip(td[:-1], td[1:]))
    return pairs[skip:]


def cycle(res: WalkResult, signal: NDArray[np.float64], leg: int = 0,
          n: int = 101) -> NDArray[np.float64]:
    """``signal`` (rows first) resampled over each steady stride of ``leg``: shape
    ``(n_strides, n, ...)`` at 0..100 % of the gait cycle."""
    out = []
    pct = np.linspace(0.0, 1.0, n)
    for a, b in strides(res, leg):
        t = res.t[a:b + 1]
        s = (t - t[0]) / (t[-1] - t[0])
        flat = signal[a:b + 1].reshape(b + 1 - a, -1)
        out.append(np.stack([np.interp(pct, s, flat[:, j]) for j in range(flat.shape[1])], -1)
                   .reshape((n, *signal.shape[1:])))
    return np.array(out).reshape((len(out), n, *signal.shape[1:]))


def gait_metrics(res: WalkResult) -> dict[str, Any]:
    """The gait metrics of :data:`METRIC_UNITS` over the steady strides (``nan`` where the walk
    has too few of them); ``distance`` and ``time`` are the whole run's."""
    nan = float("nan")
    m: dict[str, Any] = {k: nan for k in METRIC_UNITS}
    m["distance"] = float(res.qpos[-1, 0] - res.qpos[0, 0])
    m["time"] = float(res.t_end)
    m["effort"] = float(np.mean(res.muscles["a"] ** 2)) if len(res.t) else nan
    torque = np.abs(res.limits).sum(axis=(1, 2)) if len(res.limits) else np.zeros(0)
    m["limit_torque_mean"] = float(torque.mean()) if len(torque) else nan
    m["limit_torque_max"] = float(np.abs(res.limits).max()) if len(res.limits) else nan
    if res.energy is not None and m["distance"] > 0:
        m["cost_of_transport_run"] = res.energy.cost_of_transport(m["distance"], M_BODY)
    both = [strides(res, leg) for leg in range(2)]
    m["strides"] = int(min(len(s) for s in both))
    if m["strides"] < 2:
        return m
    first, last = min(s[0][0] for s in both), max(s[-1][1] for s in both)
    dt = res.t[last] - res.t[first]
    m["speed"] = float((res.qpos[last, 0] - res.qpos[first, 0]) / dt)
    stride_t, stance, ds, peaks = [], [], [], []
    for leg in range(2):
        c = res.leg_contact(leg)
        c_other = res.leg_contact(1 - leg)
        for a, b in both[leg]:
            stride_t.append(res.t[b] - res.t[a])
            stance.append(np.mean(c[a:b]))
            ds.append(np.mean(c[a:b] & c_other[a:b]))
            peaks.append(res.grf[a:b, leg, 1].max() / BW)
    m["stride_time"] = float(np.mean(stride_t))
    m["cadence"] = float(2 * 60.0 / np.mean(stride_t))
    m["stance_fraction"] = float(np.mean(stance))
    m["double_support_fraction"] = float(np.mean(ds))
    m["peak_vertical_grf"] = float(np.mean(peaks))
    m["peak_vertical_grf_max"] = float(np.max(peaks))
    # step length: the touching-down heel ahead of the other leg's heel
    steps = []
    for leg in range(2):
        for a, _ in both[leg]:
            steps.append(res.points[a, 2 * leg, 0] - res.points[a, 2 * (1 - leg), 0])
    m["step_length"] = float(np.mean(steps))
    if res.energy is not None and len(res.muscle_energy):
        e = float(np.sum(res.muscle_energy[last] - res.muscle_energy[first]))
        e += res.energy.basal * dt
        m["metabolic_power"] = float(e / (M_BODY * dt))
        m["cost_of_transport"] = float(e / (M_BODY * (res.qpos[last, 0] - res.qpos[first, 0])))
    sel = slice(first, last + 1)
    m["trunk_lean_mean"] = float(np.degrees(res.lean[sel]).mean())
    m["trunk_lean_sd"] = float(np.degrees(res.lean[sel]).std())
    return m


def limit_torques(model: WalkerModel, qpos: NDArray[np.float64],
                  qvel: NDArray[np.float64]) -> NDArray[np.float64]:
    """The soft limits' torques [N m] at recorded states, (n, 2 legs, 3: ankle, knee, hip),
    positive where they increase Geyer's angle: ``k dphi (1 + dphi_dot / w_max)`` toward the
    allowed range past a limit, while that factor is positive (``docs/walker.md`` §4; the
    explicit law at the state, where the run solves it implicitly over each step)."""
    from myotendon.walker.model import ANGLE_MAP

    lim = model.limits()
    out = np.zeros((len(qpos), 2, 3))
    for j in range(len(lim["qpos"])):
        q, v = qpos[:, lim["qpos"][j]], qvel[:, lim["dof"][j]]
        over, under = q - lim["upper"][j], lim["lower"][j] - q
        k, w = lim["k"][j], lim["w"][j]
        tau = np.where((over > 0) & (1 + v / w > 0), -k * over * (1 + v / w), 0.0)
        tau += np.where((under > 0) & (1 - v / w > 0), k * under * (1 - v / w), 0.0)
        leg, joint = divmod(j, 3)
        out[:, leg, joint] = tau * ANGLE_MAP[("ankle", "knee", "hip")[joint]].sign
    return out


def muscle_power(res: WalkResult, model: Any = None) -> dict[str, NDArray[np.float64]]:
    """Metabolic rates [W] of every muscle at each recorded row, per term and ``"total"`` (n,
    14), after the fact from the recorded states (:func:`myotendon.energy.state_rates`), by
    ``model`` (default: the one the walk metered, else Wang 2012) with the walker's parameters
    (:meth:`~myotendon.walker.model.WalkerModel.metabolic_params`): the rates the loop's meter
    integrates."""
    walker = WalkerModel()
    if model is None:
        model = res.energy.options if res.energy is not None else "wang2012"
    mus = res.muscles
    return state_rates(model, walker.muscles, walker.metabolic_params(), u=mus["u"],
                       a=mus["a"], l_mtu=mus["l_mtu"], l_ce=mus["l_ce"], v_ce=mus["v_ce"])


def point_positions(model: WalkerModel, qpos: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positions (x, z) [m] of the contact points at each row of ``qpos``: (n, 4, 2)."""
    m = model.mj_model
    d = mujoco.MjData(m)
    ids = [model.sites[p] for p in POINTS]
    out = np.empty((len(qpos), len(POINTS), 2))
    for r, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[r] = d.site_xpos[ids][:, [0, 2]]
    return out


def from_record(model: WalkerModel, rec, dt: float, muscles: dict[str, NDArray],
                status: dict[str, Any], meta: dict[str, Any], out_adr: int,
                energy: EnergyResult | None = None) -> WalkResult:
    """A :class:`WalkResult` from a simulator's record (``rec``) and status."""
    ud = rec.userdata
    n = len(rec.step)
    n_mus = rec.a.shape[1]
    grf = np.zeros((n, 2, 2))
    contact = np.zeros((n, len(POINTS)), dtype=bool)
    for p, name in enumerate(POINTS):
        leg = LEGS.index(name[-1])
        grf[:, leg, 0] += ud[:, U_STRIDE * p + U_FX]
        grf[:, leg, 1] += ud[:, U_STRIDE * p + U_FZ]
        contact[:, p] = ud[:, U_STRIDE * p + U_STATE] != NONE
    angles = np.array([[geyer_angles(q, leg) for leg in LEGS] for q in rec.qpos]).reshape(n, 2, 3)
    signals = ud[:, out_adr:out_adr + 8].reshape(n, 2, 4)
    fell = status["status"] == 1
    res = WalkResult(
        t=rec.step * dt, qpos=rec.qpos, qvel=rec.qvel, angles=angles, lean=rec.qpos[:, 2].copy(),
        grf=grf, contact=contact, points=point_positions(model, rec.qpos), signals=signals,
        muscles=muscles, names=model.names, status=status["status"],
        status_name=status["status_name"], message=status["message"],
        success=status["success"], t_end=status["t_end"], fell=fell, metrics={}, meta=meta,
        energy=energy, muscle_energy=rec.energy if energy is not None else np.zeros((0, n_mus)),
        limits=limit_torques(model, rec.qpos, rec.qvel))
    res.metrics = gait_metrics(res)
    res.metrics["fall"] = status["message"].split(": ", 1)[-1].removeprefix("fall: ") if fell else None
    return res


MUSCLE_ORDER = MUSCLES
