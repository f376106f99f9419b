"""Scenario files: what to optimise, over which parameters, by which objective (TOML).

A scenario names a problem kind (:mod:`myotendon.optimize.problems`) and gives

- ``[settings]``: the problem's fixed settings (the model and how it runs);
- ``[parameters.<name>]``: each free parameter with ``start``, ``low``, ``high`` and
  optionally ``scale`` (:class:`~myotendon.optimize.parameters.Parameter`);
- ``[objective]``: ``aggregate = "mean"`` or ``"worst"`` over the sub-scenarios, and
  ``[objective.terms]``, the weight of each term; the objective of one sub-scenario is
  ``sum(weight * term)``;
- ``[[subscenario]]``: variants, each a ``name`` and settings that replace the scenario's
  (another start pose, a time step, a push); without any, the scenario is its one variant;
- ``[optimizer]``: ``seed``, ``popsize``, ``sigma``, ``generations``, ``max_evaluations``,
  ``penalty``, ``time_limit`` and ``[optimizer.cma]``, options passed on to cma
  (:class:`~myotendon.optimize.driver.Settings`).

Every name is checked when the file is read, against what the problem's model exposes (its
settings, parameters and terms), and an unknown one is refused with the nearest known name.
Relative paths in the settings are read from the scenario file's folder.

>>> sc = scenario_from_dict({"problem": "hold",
...     "settings": {"model": "hanging_mass", "target": {"lift": 0.02}, "duration": 0.2},
...     "parameters": {"u0": {"start": 0.1, "low": 0.0, "high": 1.0}},
...     "objective": {"terms": {"pose_error": 1.0, "effort": 0.1}}})
>>> sc.parameters.names, sc.subscenarios[0][0], sc.optimizer.seed
(('u0',), 'main', 1)
>>> scenario_from_dict({"problem": "hold", "parameters": {"gian": {"start": 1, "low": 0,
...     "high": 2}}, "objective": {"terms": {"effort": 1.0}}})
Traceback (most recent call last):
    ...
myotendon.errors.ParameterError: <scenario>: [parameters]: 'gian' is not a parameter of problem 'hold' (119 parameters: gain, l_ref, u0, gain.DELTant, ...); did you mean 'gain'?
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from myotendon.checks import name_problem
from myotendon.errors import ParameterError
from myotendon.optimize.driver import Settings
from myotendon.optimize.evaluation import Score
from myotendon.optimize.parameters import ParameterSpace
from myotendon.optimize.problems import Problem, ProblemKind, get, suggest
from myotendon.presets import check_keys, read_toml

__all__ = ["AGGREGATES", "Scenario", "ScenarioObjective", "load_scenario", "scenario_from_dict"]

AGGREGATES = ("mean", "worst")
"""How the sub-scenarios' objectives make the candidate's: their mean, or the largest."""

_TOP = ("problem", "description", "settings", "parameters", "objective", "subscenario",
        "optimizer")
_OPTIMIZER = ("seed", "popsize", "sigma", "generations", "max_evaluations", "penalty",
              "time_limit", "cma")


@dataclass(frozen=True)
class Scenario:
    """A checked scenario (see the module docstring). ``subscenarios`` is a tuple of
    ``(name, settings)``, the settings complete (defaults, the scenario's, the variant's);
    ``source`` names the file for messages and ``base`` is the folder relative paths are read
    from."""

    problem: str
    settings: dict[str, Any]
    parameters: ParameterSpace
    weights: dict[str, float]
    aggregate: str
    subscenarios: tuple[tuple[str, dict[str, Any]], ...]
    optimizer: Settings
    description: str = ""
    source: str = "<scenario>"
    base: Path = field(default_factory=Path)
    term_units: dict[str, str] = field(default_factory=dict)

    @property
    def kind(self) -> ProblemKind:
        return get(self.problem)

    def with_optimizer(self, **changes: Any) -> "Scenario":
        """A copy whose optimizer settings have ``changes`` (``seed=..``, ``generations=..``)."""
        return replace(self, optimizer=replace(self.optimizer, **changes))

    def key(self) -> dict[str, Any]:
        """What fixes the objective (for a checkpoint's fingerprint)."""
        return {"problem": self.problem, "weights": self.weights, "aggregate": self.aggregate,
                "subscenarios": [[n, _jsonable(s)] for n, s in self.subscenarios]}

    def objective(self) -> "ScenarioObjective":
        """The picklable objective of this scenario (evaluates a candidate on every
        sub-scenario)."""
        return ScenarioObjective(self.problem, self.subscenarios, self.weights, self.aggregate,
                                 str(self.base), tuple(self.parameters.names),
                                 self.parameters.as_dict(self.parameters.start))

    def build(self) -> list[Problem]:
        """The problem of every sub-scenario (as :meth:`ScenarioObjective.prepare` builds)."""
        return _build(self.kind, self.subscenarios, self.base, self.source)


def _jsonable(v: Any) -> Any:
    return json.loads(json.dumps(v, sort_keys=True, default=str))


def _build(kind: ProblemKind, subs: Sequence[tuple[str, Mapping[str, Any]]], base: Path,
           source: str) -> list[Problem]:
    problems = []
    for name, settings in subs:
        where = source if len(subs) == 1 else f"{source}: subscenario {name!r}"
        try:
            problems.append(kind.build(settings, base))
        except ParameterError as e:
            raise ParameterError(f"{where}: {e}") from None
    return problems


class ScenarioObjective:
    """A scenario's objective as the executors run it: picklable (plain data), it builds its
    problems in the process that evaluates (:meth:`prepare`, or at the first call).

    ``objective(params)`` evaluates the candidate on each sub-scenario, makes each
    sub-scenario's objective ``sum(weight * term)`` and aggregates them (mean or worst); a
    failure in any sub-scenario fails the candidate, naming it. Its :class:`Score` carries the
    terms (the mean over sub-scenarios) and, with more than one sub-scenario, each one's
    objective as ``objective:<name>`` (:attr:`terms` lists them).
    """

    def __init__(self, problem: str, subscenarios: Sequence[tuple[str, Mapping[str, Any]]],
                 weights: Mapping[str, float], aggregate: str, base: str,
                 names: Sequence[str], start: Mapping[str, float]):
        self.problem, self.subscenarios = problem, tuple(subscenarios)
        self.weights, self.aggregate, self.base = dict(weights), aggregate, base
        self.names, self.start = tuple(names), dict(start)
        self.terms = tuple(self.weights) + (tuple(f"objective:{n}" for n, _ in self.subscenarios)
                                            if len(self.subscenarios) > 1 else ())
        self._problems: list[Problem] | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_problems": None}

    def prepare(self, warm: bool = True) -> None:
        """Build the problems; with ``warm``, evaluate the start point once (loads compiled
        code, so the first timed evaluation is not the slowest)."""
        if self._problems is None:
            self._problems = _build(get(self.problem), self.subscenarios, Path(self.base),
                                    "scenario")
        if warm:
            self(self.start)

    def __call__(self, params: Mapping[str, float]) -> Score:
        if self._problems is None:
            self.prepare(warm=False)
        assert self._problems is not None
        per_sub, sums = [], dict.fromkeys(self.weights, 0.0)
        for (name, _), problem in zip(self.subscenarios, self._problems):
            outcome = problem.evaluate(params)
            label = f"subscenario {name!r}: " if len(self.subscenarios) > 1 else ""
            if outcome.failure:
                return Score(math.nan, failure=f"{label}{outcome.failure}")
            value = 0.0
            for term, weight in self.weights.items():
                t = outcome.terms.get(term, math.nan)
                if not math.isfinite(t):
                    return Score(math.nan, failure=f"{label}term {term} is {t!r}")
                value += weight * t
                sums[term] += t
            per_sub.append(value)
        total = (sum(per_sub) / len(per_sub) if self.aggregate == "mean" else max(per_sub))
        terms = {t: v / len(per_sub) for t, v in sums.items()}
        if len(per_sub) > 1:
            terms.update({f"objective:{n}": v for (n, _), v in zip(self.subscenarios, per_sub)})
        return Score(total, terms)


# --- reading and checking -------------------------------------------------------------------


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and check a scenario file (see the module docstring); errors name the file."""
    p = Path(path)
    doc = read_toml(p, kind="scenario file")
    return scenario_from_dict(doc, str(p), p.resolve().parent)


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ParameterError(f"{where} must be a table, got {value!r}")
    return dict(value)


def _names_message(kind: str, name: str, known: Sequence[str], problem: str) -> str:
    shown = ", ".join(known[:4]) + (", ..." if len(known) > 4 else "")
    return (f"{name!r} is not a {kind} of problem {problem!r} ({len(known)} {kind}s: {shown})"
            f"{suggest(name, known)}")


def scenario_from_dict(doc: Mapping[str, Any], source: str = "<scenario>",
                       base: str | os.PathLike[str] = ".") -> Scenario:
    """Check a parsed scenario document and build the :class:`Scenario` (module docstring)."""
    doc = _table(source, doc)
    check_keys(source, "top-level key(s)", doc, _TOP)
    if "problem" not in doc:
        raise ParameterError(f"{source}: needs problem = \"<kind>\" (the problem to optimise)")
    try:
        kind = get(doc["problem"])
    except ParameterError as e:
        raise ParameterError(f"{source}: {e}") from None
    settings = _table(f"{source}: [settings]", doc.get("settings", {}))
    check_keys(f"{source}: [settings]", "setting(s)", settings, kind.settings)
    merged = {**dict(kind.settings), **settings}

    subs_doc = doc.get("subscenario", [])
    if not isinstance(subs_doc, list):
        raise ParameterError(f"{source}: subscenario must be an array of tables "
                             f"([[subscenario]]), got {subs_doc!r}")
    subs: list[tuple[str, dict[str, Any]]] = []
    for k, entry in enumerate(subs_doc, start=1):
        entry = _table(f"{source}: subscenario #{k}", entry)
        name = entry.pop("name", None)
        problem = name_problem(name)
        if problem:
            raise ParameterError(f"{source}: subscenario #{k}: name must be a text without "
                                 f"commas, quotes or control characters, got {name!r} ({problem})")
        if name in [n for n, _ in subs]:
            raise ParameterError(f"{source}: subscenario name {name!r} appears twice")
        check_keys(f"{source}: subscenario {name!r}", "setting(s)", entry, kind.settings)
        subs.append((name, {**merged, **entry}))
    if not subs:
        subs = [("main", merged)]
    problems = _build(kind, subs, Path(base), source)

    space = ParameterSpace.from_table(_table(f"{source}: [parameters]",
                                             doc.get("parameters", {})), f"{source}: [parameters]")
    for (name, _), problem in zip(subs, problems):
        known = list(problem.parameter_names())
        for p in space.names:
            if p not in known:
                where = f"{source}: [parameters]" + (f" (subscenario {name!r})"
                                                     if len(subs) > 1 else "")
                raise ParameterError(f"{where}: {_names_message('parameter', p, known, kind.name)}")

    objective = _table(f"{source}: [objective]", doc.get("objective", {}))
    check_keys(f"{source}: [objective]", "key(s)", objective, ("aggregate", "terms"))
    aggregate = objective.get("aggregate", "mean")
    if aggregate not in AGGREGATES:
        raise ParameterError(f"{source}: [objective] aggregate must be one of "
                             f"{', '.join(AGGREGATES)}, got {aggregate!r}"
                             f"{suggest(str(aggregate), AGGREGATES)}")
    weights = _table(f"{source}: [objective.terms]", objective.get("terms", {}))
    if not weights:
        raise ParameterError(f"{source}: [objective.terms] must give at least one term's weight")
    terms = {t.name: t for t in problems[0].terms()}
    for term, weight in weights.items():
        if term not in terms:
            raise ParameterError(f"{source}: [objective.terms]: "
                                 f"{_names_message('term', term, list(terms), kind.name)}")
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (
                math.isfinite(weight) and weight != 0):
            raise ParameterError(f"{source}: [objective.terms] {term} must be a finite, "
                                 f"non-zero weight, got {weight!r}")
    weights = {t: float(w) for t, w in weights.items()}

    opt = _table(f"{source}: [optimizer]", doc.get("optimizer", {}))
    check_keys(f"{source}: [optimizer]", "key(s)", opt, _OPTIMIZER)
    cma = _table(f"{source}: [optimizer.cma]", opt.pop("cma", {}))
    try:
        optimizer = Settings(**opt, cma_options=cma)
    except ParameterError as e:
        raise ParameterError(f"{source}: [optimizer] {e}") from None
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ParameterError(f"{source}: description must be a text, got {description!r}")
    return Scenario(problem=doc["problem"], settings=merged, parameters=space, weights=weights,
                    aggregate=aggregate, subscenarios=tuple(subs), optimizer=optimizer,
                    description=description, source=source, base=Path(base),
                    term_units={t: terms[t].unit for t in weights})


def digest(text: str) -> str:
    """A short digest of a text (a scenario file's, for the report)."""
    return hashlib.sha256(text.encode()).hexdigest()[:12]
