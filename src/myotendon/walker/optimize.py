"""The ``walker`` problem of :mod:`myotendon.optimize`: reflex gains of the GH2010 walker.

A candidate sets some of the reflex gains (:data:`myotendon.control.gh2010.GAIN_NAMES`, the
others keep the base set's values) and the initial forward ``speed``; the walker walks for
``duration`` seconds or until it falls, and these objective terms measure the walk (all are
minimised):

====================  =========  ==============================================================
term                  unit       what it is
====================  =========  ==============================================================
time_lost             s          ``duration - t_end``: 0 for a walk that lasted, the time it fell
                                 short otherwise
speed_error           m/s        ``|speed - target_speed|``, the speed over the steady strides
                                 (the whole run's distance per time when there are too few)
cost_of_transport     J/(kg m)   the walk's gross cost of transport as metered in the loop
                                 (``energy_model``, basal included; :func:`cost_of_transport`)
effort                1          mean over time and muscles of the cubed activation
lean_sd               deg        standard deviation of the trunk lean over the steady strides
peak_grf              BW         mean over strides of each stride's peak vertical ground force
dt_gap                1          with ``convergence_dt`` > 0: the walk again at that step, and
                                 the larger relative difference of speed and step length
                                 (:func:`dt_gap`; its fall counts in ``time_lost``); else 0
====================  =========  ==============================================================

Settings beyond the walk's own (``gains``, ``ground``, ``dt``, ``speed``, ``duration``,
``pushes``, ``energy_model``, ``record_every``): ``target_speed`` [m/s]; ``gain_noise`` and
``noise_seed``, every gain scaled by its own random factor in ``1 +- gain_noise``
(:func:`perturb_gains`), a noise draw as a sub-scenario; ``convergence_dt`` [s], above.

A fall is a result, not a failure: it costs ``time_lost`` (weight it high). A run that diverges
fails with the simulation's message. Distance alone is exploited by leaning forward and running
(a prototype reached 24 degrees at 1.9 m/s), and a fixed horizon is overfitted (a fall just after
it): the shipped scenarios weight a speed target and the cost of transport, and score each
candidate over several horizons, pushes, starts, steps and noise draws (``walker_2006``,
``walker_tuned``; ``docs/optimize.md``).

The kind registers itself with :mod:`myotendon.optimize` through the package's entry point
(``myotendon.problems``: ``walker``), so the optimiser never imports the walker.

>>> from pathlib import Path
>>> problem = WALKER.build({**WALKER.settings, "duration": 1.0}, Path("."))
>>> problem.parameter_names()[:3]
['S0', 'S0_VAS', 'G_VAS']
>>> outcome = problem.evaluate({"G_SOL": 1.2})
>>> outcome.failure, round(outcome.terms["time_lost"], 3)
('', 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from myotendon.control.gh2010 import GAIN_NAMES, GAIN_SETS, load_gains
from myotendon.errors import ParameterError
from myotendon.files import atomic_path
from myotendon.optimize.problems import Outcome, ProblemKind, Term, suggest

__all__ = ["COT_NO_WALK", "GAP_NO_GAIT", "MIN_DISTANCE", "WALKER", "WalkerProblem",
           "cost_of_transport", "dt_gap", "perturb_gains"]

MIN_DISTANCE = 0.5
"""Distance [m] below which a walk has no meaningful cost of transport."""

GAP_NO_GAIT = 1.0
"""The :func:`dt_gap` of a walk without steady strides at either step (a 100 % difference)."""

COT_NO_WALK = 100.0
"""Cost of transport [J/(kg m)] given to a walk that did not get :data:`MIN_DISTANCE` forward
(about 30 times a human's)."""

TERMS = (
    Term("time_lost", "s", "duration - t_end (0 when the walk lasted)"),
    Term("speed_error", "m/s", "|walking speed - target_speed|"),
    Term("cost_of_transport", "J/(kg m)", "gross metabolic energy per body mass and distance"),
    Term("effort", "1", "mean cubed activation over time and muscles"),
    Term("lean_sd", "deg", "standard deviation of the trunk lean over the steady strides"),
    Term("peak_grf", "BW", "mean per-stride peak vertical ground force"),
    Term("dt_gap", "1", "relative speed/step-length difference to the walk at convergence_dt"),
)

SETTINGS: dict[str, Any] = {
    "gains": "2006", "ground": "geyer", "dt": 0.001, "speed": 1.3, "duration": 10.0,
    "target_speed": 1.3, "pushes": [], "energy_model": "wang2012", "record_every": 0.005,
    "gain_noise": 0.0, "noise_seed": 1, "convergence_dt": 0.0,
}


def _number(where: str, value: Any, low: float = -math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{where} must be a finite number, got {value!r}")
    if value < low:
        raise ParameterError(f"{where} must be >= {low:g}, got {value!r}")
    return float(value)


class WalkerProblem:
    """The ``walker`` problem with fixed settings (see the module docstring)."""

    def __init__(self, settings: Mapping[str, Any], base: Path):
        s = dict(settings)
        gains = s["gains"]
        if isinstance(gains, str) and gains not in GAIN_SETS:
            gains = str(base / gains)
        self.base_gains = load_gains(gains)
        self.gains_source = s["gains"]
        self.ground = s["ground"]
        self.dt = _number("settings.dt", s["dt"], 0.0)
        self.speed = _number("settings.speed", s["speed"])
        self.duration = _number("settings.duration", s["duration"], 0.0)
        self.target_speed = _number("settings.target_speed", s["target_speed"], 0.0)
        self.record_every = _number("settings.record_every", s["record_every"], 0.0)
        self.pushes = [tuple(_number(f"settings.pushes[{i}]", v) for v in p)
                       for i, p in enumerate(_push_list(s["pushes"]))]
        self.gain_noise = _number("settings.gain_noise", s["gain_noise"], 0.0)
        self.noise_seed = int(_number("settings.noise_seed", s["noise_seed"], 0.0))
        self.convergence_dt = _number("settings.convergence_dt", s["convergence_dt"], 0.0)
        from myotendon.energy import model

        self.energy_model = model(s["energy_model"])
        self._names = [*GAIN_NAMES, "speed"]

    def parameter_names(self) -> list[str]:
        return list(self._names)

    def terms(self) -> Sequence[Term]:
        return TERMS

    def gains(self, params: Mapping[str, float]) -> dict[str, float]:
        """The whole gain set of a candidate: the base set with the candidate's gains."""
        unknown = [k for k in params if k not in self._names]
        if unknown:
            raise ParameterError(f"{unknown[0]!r} is not a parameter of the walker problem"
                                 f"{suggest(unknown[0], self._names)}")
        return {**self.base_gains, **{k: float(v) for k, v in params.items() if k != "speed"}}

    def walk(self, params: Mapping[str, float], dt: float | None = None):
        """The walk of a candidate (a :class:`~myotendon.walker.gait.WalkResult`), at the
        settings' step or at ``dt``."""
        from myotendon.walker.run import walk

        gains = self.gains(params)
        if self.gain_noise > 0:
            gains = perturb_gains(gains, self.gain_noise, self.noise_seed)
        return walk(self.duration, gains={"gains": gains}, ground=self.ground,
                    dt=self.dt if dt is None else dt,
                    speed=float(params.get("speed", self.speed)), pushes=self.pushes,
                    record_every=self.record_every, energy=self.energy_model, figures=False)

    def evaluate(self, params: Mapping[str, float]) -> Outcome:
        res = self.walk(params)
        if res.status < 0:
            return Outcome({}, failure=res.message)
        m = res.metrics
        distance = float(m["distance"])
        speed = m["speed"] if np.isfinite(m["speed"]) else distance / max(res.t_end, 1e-9)
        terms = {
            "time_lost": max(0.0, self.duration - float(res.t_end)),
            "speed_error": abs(float(speed) - self.target_speed),
            "cost_of_transport": cost_of_transport(res),
            "effort": float(np.mean(res.muscles["a"] ** 3)),
            "lean_sd": float(m["trunk_lean_sd"]) if np.isfinite(m["trunk_lean_sd"])
            else float(np.degrees(np.std(res.lean))),
            "peak_grf": float(m["peak_vertical_grf"]) if np.isfinite(m["peak_vertical_grf"])
            else float(res.grf[:, :, 1].max() / _body_weight()),
            "dt_gap": 0.0,
        }
        info = {"t_end": float(res.t_end), "distance": distance, "speed": float(speed)}
        if self.convergence_dt > 0:
            fine = self.walk(params, dt=self.convergence_dt)
            if fine.status < 0:
                return Outcome({}, failure=f"at dt = {self.convergence_dt:g} s: {fine.message}")
            terms["dt_gap"] = dt_gap(res, fine)
            terms["time_lost"] += max(0.0, self.duration - float(fine.t_end))
        return Outcome(terms, info=info)


def cost_of_transport(res) -> float:
    """The cost of transport [J/(kg m)] an objective reads: the walk's gross cost over its
    steady strides as metered in the loop (``res.metric("cost_of_transport")``), over the
    whole walk where it has too few strides, :data:`COT_NO_WALK` where it did not get
    :data:`MIN_DISTANCE` forward."""
    if res.metric("distance") < MIN_DISTANCE:
        return COT_NO_WALK
    for name in ("cost_of_transport", "cost_of_transport_run"):
        value = res.metric(name)
        if np.isfinite(value):
            return value
    return COT_NO_WALK


def dt_gap(coarse, fine) -> float:
    """How far a walk is from converged in the step: the larger relative difference of walking
    speed and step length between a walk and the same walk at a finer step, both over their
    steady strides; :data:`GAP_NO_GAIT` where either has too few strides.

    ``|x_coarse - x_fine| / |x_fine|`` for ``x`` in (speed, step length) [1]."""
    gaps = []
    for name in ("speed", "step_length"):
        a, b = coarse.metric(name), fine.metric(name)
        if not (np.isfinite(a) and np.isfinite(b)) or b == 0:
            return GAP_NO_GAIT
        gaps.append(abs(a - b) / abs(b))
    return float(max(gaps))


def perturb_gains(gains: Mapping[str, float], amplitude: float, seed: int) -> dict[str, float]:
    """Every gain multiplied by its own factor ``1 + e``, ``e`` drawn uniformly from
    ``[-amplitude, amplitude]`` by NumPy's generator seeded with ``seed`` (one draw per gain,
    in the order of :data:`~myotendon.control.gh2010.GAIN_NAMES`): the noise draws of the
    robustness check (``docs/walker.md`` §13).

    >>> g = perturb_gains({n: 1.0 for n in GAIN_NAMES}, 0.05, seed=3)
    >>> all(0.95 <= v <= 1.05 for v in g.values()), g == perturb_gains(g, 0.0, seed=3)
    (True, True)
    """
    amplitude = _number("gain noise amplitude", amplitude, 0.0)
    if amplitude >= 1.0:
        raise ParameterError(f"gain noise amplitude must be < 1, got {amplitude!r}")
    e = np.random.default_rng(int(seed)).uniform(-amplitude, amplitude, len(GAIN_NAMES))
    return {name: float(gains[name]) * (1.0 + float(e[i])) for i, name in enumerate(GAIN_NAMES)}


def _body_weight() -> float:
    from myotendon.walker.gait import BW

    return BW


def _push_list(value: Any) -> list[Sequence[Any]]:
    if not isinstance(value, (list, tuple)) or not all(
            isinstance(p, (list, tuple)) and len(p) == 3 for p in value):
        raise ParameterError(f"settings.pushes must be a list of [force N, start s, duration s], "
                             f"got {value!r}")
    return list(value)


def _export(problem: WalkerProblem, params: Mapping[str, float], directory: Path) -> list[Path]:
    """``best_gains.toml``: the best candidate's whole gain set, a file ``myotendon walk
    --gains`` reads."""
    gains = problem.gains(params)
    lines = ["# Reflex gains found by myotendon optimize (problem walker), every gain given.",
             f"# Initial speed of the best walk: {float(params.get('speed', problem.speed))!r} m/s",
             "", "[gains]"] + [f"{name} = {gains[name]!r}" for name in GAIN_NAMES]
    path = Path(directory) / "best_gains.toml"
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [path]


def _figures(problem: WalkerProblem, params: Mapping[str, float], directory: Path) -> list[Path]:
    """The gait figures (``docs/walker.md`` §9) of the best candidate's walk in the first
    sub-scenario, for the run's report."""
    from myotendon.walker.figures import save_gait_figures

    return save_gait_figures(problem.walk(params), directory, animation=False)


WALKER = ProblemKind(
    name="walker",
    description="The GH2010 reflex walker: reflex gains and start speed, scored by its walk.",
    settings=SETTINGS,
    build=lambda settings, base: WalkerProblem(settings, base),
    doc=__doc__ or "",
    export=_export,
    figures=_figures,
)
"""The problem kind (registered through the ``myotendon.problems`` entry point)."""
