"""The CMA-ES driver: ask, evaluate, tell, log, checkpoint; one generation at a time.

CMA-ES is the ``cma`` package's (Hansen's reference implementation), searching the
normalised coordinates of :mod:`myotendon.optimize.parameters` inside the bounds with its
``BoundTransform``. The driver adds what a long run needs:

- **Seeded and self-contained.** cma samples through its ``randn`` option; the driver gives
  it a ``numpy.random.RandomState`` of its own, seeded with ``seed``, instead of NumPy's global
  generator. The generator lives inside the CMA-ES object, so it is pickled with it, nothing
  else in the process (an in-process evaluation, a library) can shift the search, and the
  caller's global random state is left alone. The same seed gives the same candidates,
  generation by generation, whatever executor, number of workers or order of completion.
- **Failures are values.** A candidate whose evaluation fails (exception, non-finite value,
  over its time limit, a simulation that diverged) is told to CMA-ES with ``penalty`` and is
  logged with its reason; the run goes on.
- **Never lose a run.** After every generation the logs grow by its rows and the checkpoint
  (the pickled CMA-ES object, the random state, the best so far, the logs' sizes) is replaced
  atomically (:mod:`myotendon.optimize.checkpoint`). A run killed at any moment resumes from
  the last finished generation, cuts the logs back to it, and then follows exactly the search
  of a run that was never interrupted.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError, bad
from myotendon.files import atomic_write
from myotendon.optimize import checkpoint
from myotendon.optimize.evaluation import Evaluation
from myotendon.optimize.executors import Executor
from myotendon.optimize.logs import (
    GENERATION_COLUMNS,
    GENERATION_UNITS,
    AppendLog,
    toml_value,
)
from myotendon.optimize.parameters import ParameterSpace

__all__ = ["Generation", "OptimizeResult", "Settings", "run"]

log = logging.getLogger("myotendon.optimize")

MANAGED_CMA_OPTIONS = frozenset({"seed", "popsize", "bounds", "verbose", "verb_disp",
                                 "verb_log", "verb_filenameprefix", "verb_append",
                                 "verb_time", "maxiter", "maxfevals", "timeout",
                                 "BoundaryHandler"})
"""cma options the driver sets itself (from :class:`Settings`) or that would break
reproducibility (``timeout``) or write files of cma's own (``verb_*``)."""


@dataclass(frozen=True)
class Settings:
    """How CMA-ES runs.

    Attributes
    ----------
    seed : int
        Seed of CMA-ES's sampling (>= 1; cma reads 0 as "seed from the clock").
    popsize : int, optional
        Candidates per generation (cma's default ``4 + 3 ln n`` when ``None``).
    sigma : float
        Initial step size, in units of each parameter's ``scale``.
    generations : int
        Generations to run (a resumed run may raise it to go on).
    max_evaluations : int, optional
        Stop after the generation that reaches this many evaluations.
    penalty : float
        The value a failed evaluation is given; it should exceed every value a successful
        evaluation can have.
    time_limit : float, optional
        Wall time one evaluation may take [s]; ``None``: no limit.
    cma_options : mapping
        Further options of ``cma.CMAEvolutionStrategy`` (``tolfun``, ``CMA_diagonal``, ...),
        except :data:`MANAGED_CMA_OPTIONS`.
    """

    seed: int = 1
    popsize: int | None = None
    sigma: float = 1.0
    generations: int = 100
    max_evaluations: int | None = None
    penalty: float = 1e10
    time_limit: float | None = None
    cma_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _integer("seed", self.seed, 1)
        if self.popsize is not None:
            _integer("popsize", self.popsize, 2)
        _integer("generations", self.generations, 1)
        if self.max_evaluations is not None:
            _integer("max_evaluations", self.max_evaluations, 1)
        if not (isinstance(self.sigma, (int, float)) and math.isfinite(self.sigma)
                and self.sigma > 0):
            raise bad("sigma", "finite and > 0 (in units of each parameter's scale)", self.sigma)
        if not (isinstance(self.penalty, (int, float)) and math.isfinite(self.penalty)):
            raise bad("penalty", "a finite number", self.penalty)
        if self.time_limit is not None and not (
                isinstance(self.time_limit, (int, float)) and math.isfinite(self.time_limit)
                and self.time_limit > 0):
            raise bad("time_limit", "finite and > 0 [s], or absent", self.time_limit)
        check_cma_options(self.cma_options)

    def search_key(self) -> dict[str, Any]:
        """What fixes the search (budget and time limit excluded): for checkpoints."""
        return {"seed": self.seed, "popsize": self.popsize, "sigma": float(self.sigma),
                "penalty": float(self.penalty), "cma_options": dict(self.cma_options)}


def _integer(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise bad(name, f"an integer >= {low}", value)


def check_cma_options(options: Mapping[str, Any]) -> None:
    """Refuse unknown cma options (with the nearest name) and those the driver manages."""
    import difflib

    import cma

    known = set(cma.CMAOptions())
    for key in options:
        if key in MANAGED_CMA_OPTIONS:
            raise ParameterError(f"cma option {key!r} is set by the optimiser itself; use the "
                                 f"scenario's own setting (seed, popsize, generations, ...)")
        if key not in known:
            near = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.6)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ParameterError(f"{key!r} is not an option of cma.CMAEvolutionStrategy{hint}")


@dataclass(frozen=True)
class Generation:
    """One generation's summary (a row of ``generations.csv``)."""

    generation: int
    evaluations: int
    f_best: float
    f_median: float
    f_best_so_far: float
    sigma: float
    failures: int
    seconds: float
    evaluations_per_s: float

    def row(self) -> list[Any]:
        return [getattr(self, c) for c in GENERATION_COLUMNS]


@dataclass(frozen=True)
class OptimizeResult:
    """The outcome of :func:`run`: the best parameters (``best``, ``{name: value}``), their
    value ``f_best`` and the generation that found them, the number of ``generations`` and
    ``evaluations`` done, why it stopped (``stop``), the folder (``out``) and the rows of
    this session's generations (``records``; the whole log: :func:`read_history`)."""

    best: dict[str, float]
    f_best: float
    best_generation: int
    generations: int
    evaluations: int
    stop: str
    out: Path
    records: tuple[Generation, ...]
    resumed_from: int = 0


def fingerprint(space: ParameterSpace, settings: Settings, objective_key: Any) -> str:
    """A digest of what fixes a search: parameters, seed and search settings, the objective."""
    doc = {"parameters": space.describe(), "search": settings.search_key(),
           "objective": objective_key}
    text = json.dumps(doc, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _new_es(space: ParameterSpace, settings: Settings):
    import cma

    sampler = np.random.RandomState(settings.seed)
    opts = {"seed": math.nan, "randn": sampler.randn, "bounds": list(space.bounds_internal()),
            "verbose": -9, "verb_disp": 0, "verb_log": 0, "maxiter": math.inf,
            **dict(settings.cma_options)}
    if settings.popsize is not None:
        opts["popsize"] = settings.popsize
    if len(space) == 1:
        # cma 4 fails ("not yet initialized") when it limits one coordinate's std to a third
        # of its bound range; in one dimension that limit is left off
        opts.setdefault("maxstd_boundrange", math.inf)
    with _quiet_cma():
        return cma.CMAEvolutionStrategy(np.zeros(len(space)), float(settings.sigma), opts)


@contextlib.contextmanager
def _quiet_cma() -> Iterator[None]:
    """cma warns through :mod:`warnings` about flat fitness and the like; those are logged as
    our own messages instead of printed as tracebacks-like lines."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        log.info("cma: %s", " ".join(str(w.message).split()))


def run(objective: Callable[[dict[str, float]], Any], space: ParameterSpace,
        settings: Settings, executor: Executor, out: str | Path, *,
        resume: bool = False, terms: Sequence[str] = (), objective_key: Any = None,
        meta: Mapping[str, Any] | None = None,
        on_generation: Callable[[Generation, "RunInfo"], None] | None = None,
        write_best: Callable[[dict[str, float], Path], None] | None = None,
        ) -> OptimizeResult:
    """Run (or resume) CMA-ES over ``space`` with ``executor`` evaluating ``objective``.

    ``out`` is the run's folder (see :mod:`myotendon.optimize.logs`); it must not hold a run
    unless ``resume`` is set. ``terms`` names the objective terms logged per evaluation;
    ``objective_key`` identifies the objective in the checkpoint's fingerprint (a resumed run
    must have the same); ``meta`` goes into the logs' sidecars; ``on_generation`` is called
    after each generation is saved (progress lines); ``write_best`` writes extra files for a
    new best (besides ``best.toml``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = fingerprint(space, settings, objective_key)
    term_cols = [f"term:{t}" for t in terms]
    eval_columns = (["generation", "candidate", "f", "failed", "seconds"]
                    + [f"param:{n}" for n in space.names] + term_cols + ["failure"])
    meta = dict(meta or {})
    common = {"parameters": space.describe(), "parameter_names": list(space.names),
              "seed": settings.seed, "popsize": settings.popsize, "sigma0": settings.sigma,
              "penalty": settings.penalty, **meta}
    units = {"generation": "", "candidate": "", "f": "objective", "failed": "", "seconds": "s",
             **{f"param:{p.name}": meta.get("units", {}).get(p.name, "")
                for p in space.parameters},
             **{c: meta.get("term_units", {}).get(c[5:], "") for c in term_cols},
             "failure": ""}
    gen_log = AppendLog(out / "generations.csv", GENERATION_COLUMNS,
                        {"title": "CMA-ES generations", "units": GENERATION_UNITS, **common})
    eval_log = AppendLog(out / "evaluations.csv", eval_columns,
                         {"title": "CMA-ES evaluations", "units": units, **common})
    state = checkpoint.load(out) if resume else None
    if state is None:
        if checkpoint.exists(out):
            raise ParameterError(f"{out} holds a run already ({checkpoint.path(out).name}); "
                                 f"resume it or choose another output folder")
        es = _new_es(space, settings)
        state = checkpoint.State(key=key, es=es, generation=0, evaluations=0,
                                 best=None, log_sizes={}, elapsed=0.0, stop="")
        state.log_sizes = {"generations": gen_log.create(), "evaluations": eval_log.create()}
        checkpoint.save(out, state)
        resumed_from = 0
    else:
        if state.key != key:
            raise ParameterError(
                f"{checkpoint.path(out)} was made by another search (parameters, seed, "
                f"popsize, sigma, penalty, cma options or objective differ); resume it with "
                f"the same scenario, or choose another output folder")
        gen_log.truncate(state.log_sizes["generations"])
        eval_log.truncate(state.log_sizes["evaluations"])
        resumed_from = state.generation
        log.info("resuming %s after generation %d (%d evaluations)", out, state.generation,
                 state.evaluations)
    info = RunInfo(settings=settings, executor=executor, out=out, started=time.monotonic(),
                   start_generation=state.generation, elapsed0=state.elapsed)
    records: list[Generation] = []
    es = state.es
    stop = state.stop or _budget_stop(state, settings)
    while not stop:
        t0 = time.monotonic()
        with _quiet_cma():
            z = es.ask()
        x = [space.from_internal(zi) for zi in z]
        evaluations = executor.evaluate([space.as_dict(xi) for xi in x])
        f = [e.value if e.ok else float(settings.penalty) for e in evaluations]
        with _quiet_cma():
            es.tell(z, f)
        gen = state.generation + 1
        seconds = time.monotonic() - t0
        state.best = _best(state.best, gen, state.evaluations, x, evaluations, space)
        record = _record(gen, state.evaluations + len(x), evaluations, f, state.best, es,
                         seconds)
        rows = [[gen, i, f[i], not e.ok, e.seconds, *x[i].tolist(),
                 *[e.terms.get(t, math.nan) for t in terms], e.failure]
                for i, e in enumerate(evaluations)]
        state.log_sizes = {"evaluations": eval_log.append(rows),
                           "generations": gen_log.append([record.row()])}
        if state.best is not None and state.best["generation"] == gen:
            _write_best(out, state.best, space, meta, write_best)
        state.generation, state.evaluations = gen, state.evaluations + len(x)
        state.elapsed += seconds
        state.es = es
        stop = _stop(es, state, settings)
        state.stop = stop if not stop.startswith("budget") else ""
        checkpoint.save(out, state)
        records.append(record)
        for e in evaluations:
            if not e.ok:
                log.info("generation %d: a candidate failed: %s", gen, e.failure)
        if on_generation is not None:
            on_generation(record, info)
    best = state.best
    return OptimizeResult(
        best=dict(best["params"]) if best else {}, f_best=best["f"] if best else math.nan,
        best_generation=best["generation"] if best else 0, generations=state.generation,
        evaluations=state.evaluations, stop=stop, out=out, records=tuple(records),
        resumed_from=resumed_from)


@dataclass
class RunInfo:
    """What a progress line needs besides the generation's row."""

    settings: Settings
    executor: Executor
    out: Path
    started: float
    start_generation: int
    elapsed0: float

    def seconds_left(self, record: Generation) -> float:
        done = record.generation - self.start_generation
        per_gen = (time.monotonic() - self.started) / max(done, 1)
        left = self.settings.generations - record.generation
        if self.settings.max_evaluations is not None and record.generation:
            per_eval = record.evaluations / record.generation
            left = min(left, math.ceil((self.settings.max_evaluations - record.evaluations)
                                       / per_eval))
        return max(left, 0) * per_gen


def progress_line(record: Generation, info: RunInfo) -> str:
    """One line per generation: best, median, sigma, evaluations per second, time left.

    >>> rec = Generation(3, 24, 0.5, 1.25, 0.4, 0.7, 1, 2.0, 12.0)
    >>> import dataclasses
    >>> progress_line(rec, RunInfo(Settings(generations=10), None, Path("."), 0.0, 0, 0.0))[:60]
    'gen 3/10  best 0.5  median 1.25  so far 0.4  sigma 0.7  fail'
    """
    left = info.seconds_left(record) if info.executor is not None else 0.0
    return (f"gen {record.generation}/{info.settings.generations}  best {record.f_best:.4g}  "
            f"median {record.f_median:.4g}  so far {record.f_best_so_far:.4g}  "
            f"sigma {record.sigma:.3g}  failed {record.failures}  "
            f"{record.evaluations_per_s:.3g} eval/s  left {_clock(left)}")


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def print_progress(record: Generation, info: RunInfo) -> None:
    """:func:`progress_line` on stderr."""
    print(progress_line(record, info), file=sys.stderr, flush=True)


def _best(best: dict | None, gen: int, n_before: int, x: Sequence[NDArray[np.float64]],
          evaluations: Sequence[Evaluation], space: ParameterSpace) -> dict | None:
    for i, e in enumerate(evaluations):
        if e.ok and (best is None or e.value < best["f"]):
            best = {"f": e.value, "generation": gen, "evaluation": n_before + i + 1,
                    "x": x[i].copy(), "params": space.as_dict(x[i]), "terms": dict(e.terms)}
    return best


def _record(gen: int, n_evals: int, evaluations: Sequence[Evaluation], f: Sequence[float],
            best: dict | None, es: Any, seconds: float) -> Generation:
    ok = [e.value for e in evaluations if e.ok]
    return Generation(
        generation=gen, evaluations=n_evals,
        f_best=min(ok) if ok else math.nan,
        f_median=float(np.median(f)),
        f_best_so_far=best["f"] if best else math.nan,
        sigma=float(es.sigma), failures=len(f) - len(ok), seconds=seconds,
        evaluations_per_s=len(f) / seconds if seconds > 0 else math.inf)


def _budget_stop(state: "checkpoint.State", settings: Settings) -> str:
    if state.generation >= settings.generations:
        return f"budget: {settings.generations} generations"
    if settings.max_evaluations is not None and state.evaluations >= settings.max_evaluations:
        return f"budget: {settings.max_evaluations} evaluations"
    return ""


def _stop(es: Any, state: "checkpoint.State", settings: Settings) -> str:
    reasons = {k: v for k, v in es.stop().items() if k not in ("maxiter", "maxfevals")}
    if reasons:
        return "cma: " + ", ".join(f"{k} = {v}" for k, v in reasons.items())
    return _budget_stop(state, settings)


def _write_best(out: Path, best: dict, space: ParameterSpace, meta: Mapping[str, Any],
                write_best: Callable[[dict[str, float], Path], None] | None) -> None:
    lines = ["# The best parameters found so far by myotendon's CMA-ES driver.",
             f"# scenario: {meta.get('scenario', '')}",
             f"# generation {best['generation']}, evaluation {best['evaluation']}, "
             f"f = {best['f']!r}", "", "[parameters]"]
    lines += [f"{_toml_key(n)} = {toml_value(v)}" for n, v in best["params"].items()]
    if best["terms"]:
        lines += ["", "[terms]"]
        lines += [f"{_toml_key(n)} = {toml_value(v)}" for n, v in best["terms"].items()]
    atomic_write(out / "best.toml", "\n".join(lines) + "\n")
    if write_best is not None:
        write_best(dict(best["params"]), out)


def _toml_key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else json.dumps(name)
