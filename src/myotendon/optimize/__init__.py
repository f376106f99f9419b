"""CMA-ES optimisation of controllers and muscles, on this machine or a Ray cluster.

This room knows nothing of the models it tunes beyond an evaluation function: a candidate's
parameters in (``{name: value}``), a value (or a :class:`Score` of terms) out. On top of it,
scenario files (:mod:`~myotendon.optimize.scenario`) name a problem kind from the registry
(:mod:`~myotendon.optimize.problems`; the package ships ``hold``,
:mod:`~myotendon.optimize.hold`), its settings, the free parameters and the objective.

- :func:`optimize` runs a scenario, :func:`minimize` any picklable function;
- :mod:`~myotendon.optimize.driver`: CMA-ES from the ``cma`` package, bounded and seeded, with
  failures as penalties and a checkpoint after every generation;
- :mod:`~myotendon.optimize.executors`: a local process pool (default, one worker per core)
  or this process; :mod:`~myotendon.optimize.ray_pool`: Ray;
- :mod:`~myotendon.optimize.logs`, :mod:`~myotendon.optimize.checkpoint`,
  :mod:`~myotendon.optimize.report`: the run's folder.

>>> import tempfile
>>> from myotendon.optimize import Parameter, minimize
>>> from myotendon.optimize.api import abs_x
>>> res = minimize(abs_x, [Parameter("x", 1.0, -2.0, 2.0)], tempfile.mkdtemp(), workers=0,
...                popsize=6, generations=20, progress=False, report=False)
>>> res.generations, abs(res.best["x"]) < 0.05
(20, True)
"""

from __future__ import annotations

from myotendon.optimize.api import make_executor, minimize, optimize
from myotendon.optimize.driver import Generation, OptimizeResult, Settings
from myotendon.optimize.evaluation import Evaluation, Score
from myotendon.optimize.logs import History, read_history
from myotendon.optimize.parameters import Parameter, ParameterSpace
from myotendon.optimize.problems import (
    PROBLEMS,
    Outcome,
    Problem,
    ProblemKind,
    Term,
    register,
)
from myotendon.optimize.scenario import Scenario, load_scenario, scenario_from_dict

__all__ = ["PROBLEMS", "Evaluation", "Generation", "History", "OptimizeResult", "Outcome",
           "Parameter", "ParameterSpace", "Problem", "ProblemKind", "Scenario", "Score",
           "Settings", "Term", "load_scenario", "make_executor", "minimize", "optimize",
           "read_history", "register", "scenario_from_dict"]
