"""The Python API: :func:`optimize` a scenario, :func:`minimize` any objective function.

Both run CMA-ES (:mod:`myotendon.optimize.driver`) on an executor chosen by ``workers`` and
``ray``: a local pool of ``workers`` processes (default one per core), this process alone
(``workers=0``), or Ray (``ray="local"``, ``"auto"`` or a cluster address). They write the
run's folder ``out`` (logs, checkpoint, best parameters) and, with ``report=True``, the
convergence figure and ``index.html`` (:mod:`myotendon.optimize.report`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from myotendon.errors import ParameterError
from myotendon.optimize.driver import OptimizeResult, Settings, print_progress, run
from myotendon.optimize.executors import Executor, InProcess, LocalPool
from myotendon.optimize.parameters import Parameter, ParameterSpace
from myotendon.optimize.scenario import Scenario, load_scenario

__all__ = ["make_executor", "minimize", "optimize"]


def make_executor(objective: Any, *, workers: int | None = None, ray: str | None = None,
                  time_limit: float | None = None) -> Executor:
    """The executor for ``workers`` and ``ray`` (module docstring)."""
    if ray is not None:
        from myotendon.optimize.ray_pool import RayPool

        return RayPool(objective, ray, workers=workers, time_limit=time_limit)
    if workers == 0:
        return InProcess(objective)
    return LocalPool(objective, workers=workers, time_limit=time_limit)


def optimize(scenario: str | os.PathLike[str] | Scenario, out: str | os.PathLike[str], *,
             resume: bool = False, workers: int | None = None, ray: str | None = None,
             seed: int | None = None, generations: int | None = None,
             progress: bool | Callable = True, report: bool = True) -> OptimizeResult:
    """Optimise a scenario (a TOML file or a :class:`~myotendon.optimize.scenario.Scenario`).

    Parameters
    ----------
    scenario : path or Scenario
    out : path
        The run's folder. It must not hold a run unless ``resume``.
    resume : bool
        Continue the run in ``out`` from its last finished generation (a new run when ``out``
        holds none).
    workers : int, optional
        Worker processes (default: one per core; 0: evaluate in this process) or Ray actors.
    ray : str, optional
        ``"local"``, ``"auto"`` or a Ray cluster's address (:mod:`myotendon.optimize.ray_pool`).
    seed, generations : int, optional
        Replace the scenario's.
    progress : bool or callable
        Print one line per generation on stderr (or call ``progress(record, info)``).
    report : bool
        Write the convergence figure, the best candidate's figures and ``index.html``.

    Returns
    -------
    OptimizeResult

    >>> import tempfile
    >>> from myotendon.optimize.scenario import scenario_from_dict
    >>> sc = scenario_from_dict({"problem": "hold",
    ...     "settings": {"model": "hanging_mass", "target": {"lift": 0.02}, "duration": 0.1},
    ...     "parameters": {"u0": {"start": 0.1, "low": 0.0, "high": 1.0}},
    ...     "objective": {"terms": {"pose_error": 1.0}},
    ...     "optimizer": {"popsize": 4, "generations": 2}})
    >>> res = optimize(sc, tempfile.mkdtemp(), workers=0, progress=False, report=False)
    >>> res.generations, res.evaluations, sorted(res.best)
    (2, 8, ['u0'])
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    changes = {k: v for k, v in (("seed", seed), ("generations", generations)) if v is not None}
    if changes:
        try:
            sc = sc.with_optimizer(**changes)
        except ParameterError as e:
            raise ParameterError(f"{sc.source}: {e}") from None
    objective = sc.objective()
    kind = sc.kind
    meta = {"scenario": sc.source, "problem": sc.problem, "description": sc.description,
            "objective": {"terms": sc.weights, "aggregate": sc.aggregate},
            "subscenarios": [n for n, _ in sc.subscenarios],
            "term_units": {**sc.term_units,
                           **{t: "objective" for t in objective.terms if t.startswith("objective:")}}}
    with make_executor(objective, workers=workers, ray=ray,
                       time_limit=sc.optimizer.time_limit) as executor:
        result = run(objective, sc.parameters, sc.optimizer, executor, out, resume=resume,
                     terms=objective.terms, objective_key=sc.key(), meta=meta,
                     on_generation=_progress(progress))
    if report:
        from myotendon.optimize.report import write_report

        write_report(out, scenario=sc, result=result)
    return result


def minimize(objective: Callable[[dict[str, float]], Any],
             parameters: ParameterSpace | Iterable[Parameter], out: str | os.PathLike[str], *,
             settings: Settings | None = None, resume: bool = False, workers: int | None = None,
             ray: str | None = None, terms: Sequence[str] = (), progress: bool | Callable = True,
             report: bool = True, key: Any = None, **options: Any) -> OptimizeResult:
    """Minimise ``objective(params) -> float | Score`` over ``parameters`` with CMA-ES.

    ``objective`` must be picklable (a function defined at a module's top level, or an
    instance of such a class) unless ``workers=0``; ``settings`` (or keyword ``options``:
    ``seed``, ``popsize``, ``sigma``, ``generations``, ...) set the search; ``key`` identifies
    the objective for resuming (default: its qualified name). Other arguments as
    :func:`optimize`'s.

    >>> import tempfile
    >>> res = minimize(abs_x, [Parameter("x", 1.0, -2.0, 2.0)], tempfile.mkdtemp(), workers=0,
    ...                popsize=6, generations=30, progress=False, report=False)
    >>> abs(res.best["x"]) < 1e-3
    True
    """
    space = parameters if isinstance(parameters, ParameterSpace) else ParameterSpace(parameters)
    if settings is not None and options:
        raise ParameterError("give either settings or keyword options, not both")
    settings = settings or Settings(**options)
    terms = tuple(terms) or tuple(getattr(objective, "terms", ()))
    if key is None:
        key = f"{getattr(objective, '__module__', '')}.{getattr(objective, '__qualname__', type(objective).__qualname__)}"
    with make_executor(objective, workers=workers, ray=ray,
                       time_limit=settings.time_limit) as executor:
        result = run(objective, space, settings, executor, out, resume=resume, terms=terms,
                     objective_key=key, on_generation=_progress(progress))
    if report:
        from myotendon.optimize.report import write_report

        write_report(out, result=result)
    return result


def abs_x(params: Mapping[str, float]) -> float:
    """``|x|``: the objective of :func:`minimize`'s example."""
    return abs(params["x"])


def _progress(progress: bool | Callable) -> Callable | None:
    if callable(progress):
        return progress
    return print_progress if progress else None

