"""The ``hold`` problem: muscles with length feedback hold a pose of a MuJoCo model.

Every muscle runs :class:`~myotendon.control.reflex.LengthFeedback`,
``u = u0 + gain * max(0, L(t - delay) - l_ref)`` with ``L = l_ce / l_opt``, from a start pose
(optionally moving), for ``duration`` seconds; the objective terms measure how well the
model holds a target pose and at what cost:

==============  ======  ===================================================================
term            unit    what it is
==============  ======  ===================================================================
pose_error      rad, m  RMS over time (from ``settle`` on) and over the target's joints of
                        ``q - q_target``
final_error     rad, m  RMS over the target's joints of ``q - q_target`` at the end
speed           rad/s   RMS over time (from ``settle`` on) and joints of the joint speeds
effort          1       mean over time and muscles of the cubed activation ``a**3``
                        (the effort measure of Ackermann & van den Bogert 2010, used by
                        Wang et al. 2012 for walking)
==============  ======  ===================================================================

Free parameters (the names :meth:`Hold.parameter_names` lists):

- ``gain``, ``l_ref``, ``u0``: the reflex's for every muscle, or ``gain.<muscle>`` (and so on)
  for one;
- ``<field>.<muscle>``: any muscle parameter of :class:`~myotendon.params.MuscleParams`
  (``f_max.BIClong``, ``l_slack.TRIlat``, ``tau.BRA``, ...) in its SI unit;
- ``start.<joint>``, ``start_velocity.<joint>``: the initial angle (rad) or position (m) and
  speed of a hinge or slide joint.

A candidate whose simulation diverges fails with the simulation's message. The two built-in
models (``planar_arm``, ``hanging_mass``) take 6-20 ms per simulated second here, so a whole
optimisation of this problem takes seconds to a minute: it is the package's cheap, real test of
the optimiser.

>>> from myotendon.optimize.problems import get
>>> problem = get("hold").build({**get("hold").settings, "model": "hanging_mass",
...                              "target": {"lift": 0.0}, "duration": 0.2}, Path("."))
>>> problem.parameter_names()[:4]
['gain', 'l_ref', 'u0', 'gain.lifter']
>>> outcome = problem.evaluate({"u0": 0.2, "gain": 2.0})
>>> sorted(outcome.terms), outcome.failure
(['effort', 'final_error', 'pose_error', 'speed'], '')
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from myotendon.errors import ParameterError
from myotendon.optimize.problems import Outcome, ProblemKind, Term, register, suggest

__all__ = ["HOLD", "Hold"]

REFLEX_FIELDS = ("gain", "l_ref", "u0")
"""The reflex's per-muscle fields (see :class:`~myotendon.control.reflex.LengthFeedback`)."""

TERMS = (
    Term("pose_error", "rad", "RMS of q - q_target over time (from settle) and target joints"),
    Term("final_error", "rad", "RMS of q - q_target over the target joints at the end"),
    Term("speed", "rad/s", "RMS of the joint speeds over time (from settle) and target joints"),
    Term("effort", "1", "mean over time and muscles of the cubed activation a**3"),
)

SETTINGS: dict[str, Any] = {
    "model": "planar_arm",
    "muscles": None,
    "duration": 1.0,
    "dt": None,
    "method": "implicit",
    "start": None,
    "start_velocity": {},
    "target": None,
    "settle": 0.0,
    "gain": 0.0,
    "l_ref": 1.0,
    "u0": 0.05,
    "delay": 0.0,
}
"""Settings of the ``hold`` problem and their defaults: ``model`` a built-in model's name or an
MJCF file (then ``muscles``, its muscle table); ``duration`` [s]; ``dt`` [s] (default the
model's step); ``method`` the muscle integrator; ``start`` a keyframe's name or ``{joint:
value}`` (default the model's ``qpos0``); ``start_velocity`` ``{joint: value}``; ``target``
``{joint: value}`` (default: the start pose); ``settle`` [s], the time from which errors
count; ``gain``, ``l_ref`` [l_opt], ``u0`` the reflex's values where no parameter sets them;
``delay`` [s], the reflex's sensor delay."""


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{where} must be a finite number, got {value!r}")
    return float(value)


class Hold:
    """The ``hold`` problem on one model with fixed settings (see the module docstring)."""

    def __init__(self, settings: Mapping[str, Any], base: Path):
        from myotendon.mujoco import BUILTIN, load, load_builtin

        s = dict(settings)
        self.settings = s
        model = s["model"]
        if not isinstance(model, str) or not model:
            raise ParameterError(f"settings.model must be a built-in model ({', '.join(BUILTIN)}) "
                                 f"or an MJCF file, got {model!r}")
        if model in BUILTIN:
            if s["muscles"] is not None:
                raise ParameterError(f"settings.muscles: the built-in model {model!r} has its own "
                                     f"muscle table; give muscles only with an MJCF file")
            self.model = load_builtin(model)
        else:
            if not isinstance(s["muscles"], str):
                raise ParameterError(f"settings.muscles must name the muscle table (TOML) of the "
                                     f"MJCF file {model!r}{suggest(model, list(BUILTIN))}")
            self.model = load(base / model, muscles=base / s["muscles"])
        m = self.model
        self.duration = _number("settings.duration", s["duration"])
        if self.duration <= 0:
            raise ParameterError(f"settings.duration must be > 0 [s], got {self.duration!r}")
        self.dt = None if s["dt"] is None else _number("settings.dt", s["dt"])
        self.method = s["method"]
        self.settle = _number("settings.settle", s["settle"])
        if not 0.0 <= self.settle < self.duration:
            raise ParameterError(f"settings.settle must be in [0, duration) = [0, "
                                 f"{self.duration:g}) s, got {self.settle!r}")
        self.delay = _number("settings.delay", s["delay"])
        self.reflex = {f: _number(f"settings.{f}", s[f]) for f in REFLEX_FIELDS}
        self.joints = _one_dof_joints(m)
        self.qpos0, self.qvel0 = self._start(s["start"], s["start_velocity"])
        target = s["target"]
        if target is None:
            self.target = {n: float(self.qpos0[q]) for n, (q, _) in self.joints.items()}
        else:
            self.target = self._joint_values("settings.target", target)
        self.target_q = np.array([self.joints[n][0] for n in self.target], dtype=np.int64)
        self.target_v = np.array([self.joints[n][1] for n in self.target], dtype=np.int64)
        self.target_values = np.array(list(self.target.values()))
        self.muscle_fields = tuple(f.name for f in dataclasses.fields(m.muscles[0])
                                   if f.init and f.name != "name")
        self._names = (list(REFLEX_FIELDS)
                       + [f"{f}.{mu}" for f in REFLEX_FIELDS for mu in m.names]
                       + [f"{f}.{mu}" for f in self.muscle_fields for mu in m.names]
                       + [f"start.{j}" for j in self.joints]
                       + [f"start_velocity.{j}" for j in self.joints])

    # --- settings ----------------------------------------------------------------------------

    def _joint_values(self, where: str, values: Any) -> dict[str, float]:
        if not isinstance(values, Mapping):
            raise ParameterError(f"{where} must be a table of joint = value, got {values!r}")
        out = {}
        for name, value in values.items():
            if name not in self.joints:
                raise ParameterError(
                    f"{where}: {name!r} is not a hinge or slide joint of the model (joints: "
                    f"{', '.join(self.joints)}){suggest(name, list(self.joints))}")
            out[name] = _number(f"{where}.{name}", value)
        return out

    def _start(self, start: Any, velocity: Any) -> tuple[np.ndarray, np.ndarray]:
        import mujoco

        m = self.model.mj_model
        qpos, qvel = m.qpos0.copy(), np.zeros(m.nv)
        if isinstance(start, str):
            kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, start)
            if kid < 0:
                keys = [m.key(i).name for i in range(m.nkey)]
                raise ParameterError(f"settings.start: {start!r} is not a keyframe of the model "
                                     f"(keyframes: {', '.join(keys) or 'none'})"
                                     f"{suggest(start, keys)}")
            qpos, qvel = m.key_qpos[kid].copy(), m.key_qvel[kid].copy()
        elif start is not None:
            for name, value in self._joint_values("settings.start", start).items():
                qpos[self.joints[name][0]] = value
        for name, value in self._joint_values("settings.start_velocity", velocity).items():
            qvel[self.joints[name][1]] = value
        return qpos, qvel

    # --- the Problem interface ---------------------------------------------------------------

    def parameter_names(self) -> list[str]:
        return list(self._names)

    def terms(self) -> Sequence[Term]:
        return TERMS

    def _controller(self, params: Mapping[str, float]):
        from myotendon.control import LengthFeedback

        names = self.model.names
        values = {f: np.array([params.get(f"{f}.{mu}", params.get(f, self.reflex[f]))
                               for mu in names]) for f in REFLEX_FIELDS}
        return LengthFeedback(gain=values["gain"], l_ref=values["l_ref"], u0=values["u0"],
                              delay=self.delay)

    def _model_with(self, params: Mapping[str, float]):
        changes: dict[str, dict[str, float]] = {}
        for key, value in params.items():
            field, _, muscle = key.partition(".")
            if field in self.muscle_fields:
                changes.setdefault(muscle, {})[field] = value
        if not changes:
            return self.model
        from myotendon.mujoco.model import MusculoskeletalModel
        from myotendon.mujoco.table import MuscleTable
        from myotendon.params import MuscleSet

        m = self.model
        muscles = MuscleSet(p.replace(**changes[p.name]) if p.name in changes else p
                            for p in m.muscles)
        table = MuscleTable(muscles, m.tendons, (), m.table_source)
        return MusculoskeletalModel(m.mj_model, table, m.source)

    def simulate(self, params: Mapping[str, float]):
        """The run of a candidate (a :class:`~myotendon.mujoco.SimulationResult`)."""
        unknown = [k for k in params if k not in self._names]
        if unknown:
            raise ParameterError(f"{unknown[0]!r} is not a parameter of this problem"
                                 f"{suggest(unknown[0], self._names)}")
        qpos, qvel = self.qpos0.copy(), self.qvel0.copy()
        for key, value in params.items():
            kind, _, joint = key.partition(".")
            if kind == "start":
                qpos[self.joints[joint][0]] = value
            elif kind == "start_velocity":
                qvel[self.joints[joint][1]] = value
        model = self._model_with(params)
        with warnings.catch_warnings():
            # a diverged run is reported by its status; range warnings of muscles the search
            # proposes inside the scenario's bounds are the scenario's choice
            warnings.simplefilter("ignore")
            return model.simulate(self.duration, self._controller(params), self.dt,
                                  method=self.method, qpos0=qpos, qvel0=qvel,
                                  moment_arms=False)

    def evaluate(self, params: Mapping[str, float]) -> Outcome:
        res = self.simulate(params)
        if not res.success:
            return Outcome({}, failure=res.message)
        keep = res.t >= self.settle - 1e-12
        err = res.qpos[keep][:, self.target_q] - self.target_values
        final = res.qpos[-1, self.target_q] - self.target_values
        speed = res.qvel[keep][:, self.target_v]
        terms = {"pose_error": float(np.sqrt(np.mean(err ** 2))),
                 "final_error": float(np.sqrt(np.mean(final ** 2))),
                 "speed": float(np.sqrt(np.mean(speed ** 2))),
                 "effort": float(np.mean(res.muscles.a ** 3))}
        return Outcome(terms, info={"t_end": float(res.t_end)})


def _one_dof_joints(model) -> dict[str, tuple[int, int]]:
    """Hinge and slide joints: name -> (qpos index, qvel index)."""
    import mujoco

    m = model.mj_model
    one = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return {name: (int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]))
            for j, name in enumerate(model.joint_names) if int(m.jnt_type[j]) in one}


def _figures(problem: Hold, params: Mapping[str, float], directory: Path) -> list[Path]:
    """The best candidate's run: joint angles against the target, and activations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from myotendon.files import atomic_path

    res = problem.simulate(params)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.4), layout="constrained")
    for k, (name, value) in enumerate(problem.target.items()):
        color = f"C{k}"
        q = res.joint(name)["qpos"]
        ax1.plot(res.t, q, color=color, label=name)
        ax1.axhline(value, color=color, ls="--", lw=1.0, label=f"{name} target")
    if problem.settle > 0:
        ax1.axvspan(0, problem.settle, color="0.9", label="settling (not scored)")
    ax1.set(xlabel="time [s]", ylabel="joint position [rad or m]",
            title="Best candidate: pose")
    ax1.legend(loc="best", fontsize=7)
    for i, name in enumerate(res.names):
        ax2.plot(res.t, res.muscles.a[:, i], label=name)
    ax2.set(xlabel="time [s]", ylabel="activation a [-]", title="Best candidate: activations",
            ylim=(0, None))
    ax2.legend(loc="best", fontsize=7, ncol=2)
    path = Path(directory) / "best_run.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)
    return [path]


HOLD = register(ProblemKind(
    name="hold",
    description="muscles with length feedback hold a pose of a MuJoCo model",
    settings=SETTINGS,
    build=lambda settings, base: Hold(settings, base),
    doc=__doc__ or "",
    figures=_figures,
))
"""The ``hold`` problem kind."""
