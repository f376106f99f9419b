"""The CMA-ES driver and its executors (issue #10): bounds, seeds, the same search whatever the
executor, pool size or completion order, failures as penalties with reasons, the caller's
random state left alone.

The objectives here are module-level functions, so the spawned pool workers can import them.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

from myotendon.errors import ParameterError
from myotendon.optimize import Parameter, ParameterSpace, Score, Settings, read_history
from myotendon.optimize.driver import run
from myotendon.optimize.evaluation import evaluate, one_line
from myotendon.optimize.executors import InProcess, LocalPool, SetupError

SPACE = ParameterSpace([Parameter("a", 0.5, -1.0, 2.0, 0.5), Parameter("b", 0.0, -2.0, 2.0),
                        Parameter("c", 1.0, 0.0, 3.0, 1.0)])


def rosenbrock(p):
    x = [p["a"], p["b"], p["c"]]
    return sum(100.0 * (x[i + 1] - x[i] ** 2) ** 2 + (1.0 - x[i]) ** 2 for i in range(2))


def slow_when_b_high(p):
    """Later candidates are fast, early ones slow: completion order differs from the order."""
    time.sleep(0.02 if p["b"] > 0 else 0.0)
    return rosenbrock(p)


def failing(p):
    """Every kind of failure, chosen by the candidate's place in the box (seed 10's first
    generation has each)."""
    if p["a"] > 1.4:
        raise RuntimeError("a is too large, say")
    if p["b"] > 1.2:
        return float("nan")
    if p["b"] < -1.2:
        return Score(0.0, failure="the simulation diverged at t = 0.1 s")
    if p["c"] > 2.5:
        time.sleep(30.0)  # over the time limit: the worker is killed
    if p["c"] < 0.3:
        os._exit(3)  # the worker dies
    return rosenbrock(p)


def draws_from_global_rng(p):
    np.random.random(5)  # an evaluation that uses NumPy's global generator
    return rosenbrock(p)


def _run(objective, executor, out, settings, **kw):
    with executor as ex:
        return run(objective, SPACE, settings, ex, out, **kw)


# --- parameters and evaluations -------------------------------------------------------------


def test_parameter_checks_name_the_field_and_value():
    with pytest.raises(ParameterError, match=r"parameter 'g': low must be < high, got low = 1.0"):
        Parameter("g", 1.0, 1.0, 1.0)
    with pytest.raises(ParameterError, match=r"parameter 'g': scale must be > 0, got -1.0"):
        Parameter("g", 1.0, 0.0, 2.0, -1.0)
    with pytest.raises(ParameterError, match=r"parameter 'g': start must be finite, got nan"):
        Parameter("g", math.nan, 0.0, 2.0)
    with pytest.raises(ParameterError, match=r"unique, got 'g' twice"):
        ParameterSpace([Parameter("g", 1, 0, 2), Parameter("g", 1, 0, 2)])
    with pytest.raises(ParameterError, match=r"missing high"):
        ParameterSpace.from_table({"g": {"start": 1, "low": 0}})


def test_normalised_coordinates_round_trip_and_clip():
    z = SPACE.to_internal([1.0, 1.0, 2.0])
    assert SPACE.from_internal(z).tolist() == [1.0, 1.0, 2.0]
    assert SPACE.from_internal([100.0, -100.0, 0.0]).tolist() == [2.0, -2.0, 1.0]
    low, high = SPACE.bounds_internal()
    assert SPACE.from_internal(low).tolist() == SPACE.low.tolist()
    assert SPACE.from_internal(high).tolist() == SPACE.high.tolist()


def test_evaluate_turns_every_failure_into_a_reason():
    assert evaluate(failing, {"a": 1.5, "b": 0.0, "c": 1.0}).failure == (
        "RuntimeError: a is too large; say")
    assert evaluate(failing, {"a": 0.0, "b": 1.3, "c": 1.0}).failure == (
        "the objective is not finite: nan")
    assert evaluate(failing, {"a": 0.0, "b": -1.3, "c": 1.0}).failure == (
        "the simulation diverged at t = 0.1 s")
    ok = evaluate(rosenbrock, {"a": 1.0, "b": 1.0, "c": 1.0})
    assert ok.ok and ok.value == 0.0
    assert evaluate(lambda p: "x", {}).failure.startswith("the objective must return a number")
    assert one_line("a,\n\"b\"\tc") == "a; b c"


# --- the search -----------------------------------------------------------------------------


def test_same_seed_same_search_whatever_the_executor_and_pool_size(tmp_path):
    settings = Settings(seed=7, popsize=6, generations=4)
    runs = {
        "in-process": lambda: InProcess(slow_when_b_high),
        "pool of 1": lambda: LocalPool(slow_when_b_high, workers=1),
        "pool of 2": lambda: LocalPool(slow_when_b_high, workers=2),
    }
    histories = {}
    for name, make in runs.items():
        res = _run(slow_when_b_high, make(), tmp_path / name, settings)
        assert res.generations == 4 and res.evaluations == 24
        histories[name] = read_history(tmp_path / name)
    ref = histories["in-process"]
    assert ref.x.shape == (24, 3) and np.all(ref.generation == np.repeat([1, 2, 3, 4], 6))
    for name, h in histories.items():
        assert np.array_equal(h.x, ref.x), name
        assert np.array_equal(h.f, ref.f), name
        assert np.array_equal(h.generations["sigma"], ref.generations["sigma"]), name
    # inside the bounds, and the values the objective saw are the logged ones
    assert np.all(ref.x >= SPACE.low) and np.all(ref.x <= SPACE.high)
    assert [rosenbrock(SPACE.as_dict(x)) for x in ref.x] == ref.f.tolist()


def test_another_seed_another_search_and_the_search_improves(tmp_path):
    a = _run(rosenbrock, InProcess(rosenbrock), tmp_path / "a", Settings(seed=1, popsize=8,
                                                                          generations=40))
    b = _run(rosenbrock, InProcess(rosenbrock), tmp_path / "b", Settings(seed=2, popsize=8,
                                                                          generations=3))
    ha, hb = read_history(tmp_path / "a"), read_history(tmp_path / "b")
    assert not np.array_equal(ha.population(1)[0], hb.population(1)[0])
    start = rosenbrock(SPACE.as_dict(SPACE.start))
    assert a.f_best < 0.05 * start
    assert a.f_best == ha.f.min() == ha.generations["f_best_so_far"][-1]
    best_toml = (tmp_path / "a" / "best.toml").read_text()
    assert f"a = {a.best['a']!r}" in best_toml


def test_the_callers_random_state_is_left_alone_and_cannot_shift_the_search(tmp_path):
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    settings = Settings(seed=3, popsize=5, generations=3)
    _run(rosenbrock, InProcess(rosenbrock), tmp_path / "b", settings)
    assert np.array_equal(np.random.get_state()[1], before)  # cma's draws are the driver's own
    _run(draws_from_global_rng, InProcess(draws_from_global_rng), tmp_path / "a", settings)
    assert np.array_equal(read_history(tmp_path / "a").x, read_history(tmp_path / "b").x)


def test_failures_get_the_penalty_and_a_reason_and_never_stop_the_run(tmp_path):
    settings = Settings(seed=10, popsize=8, generations=2, penalty=1e6, time_limit=1.0,
                        sigma=2.0)
    with LocalPool(failing, workers=2, time_limit=1.0) as pool:
        res = run(failing, SPACE, settings, pool, tmp_path / "run")
        restarts = pool.restarts
    h = read_history(tmp_path / "run")
    assert res.generations == 2 and len(h.f) == 16
    for reason in ("RuntimeError: a is too large; say", "the objective is not finite: nan",
                   "the simulation diverged at t = 0.1 s", "over the time limit of 1 s",
                   "the worker process died during the evaluation (exit code 3)"):
        assert reason in h.failure, (reason, h.failure)
    assert np.all(h.f[h.failed] == 1e6) and np.all(h.f[~h.failed] < 1e6)
    assert np.array_equal(h.failed, np.array([bool(r) for r in h.failure]))
    assert restarts == sum(r.startswith(("over the time", "the worker process died"))
                           for r in h.failure)
    assert h.generations["failures"].sum() == h.failed.sum() < len(h.f)


def test_a_wrong_setup_stops_before_the_search(tmp_path):
    class Broken:
        def prepare(self):
            raise FileNotFoundError("model.xml")

        def __call__(self, p):
            return 0.0

    with pytest.raises(SetupError, match="preparing the objective failed: FileNotFoundError"):
        InProcess(Broken())


def test_a_folder_with_a_run_is_not_overwritten_and_resume_checks_the_search(tmp_path):
    settings = Settings(seed=5, popsize=4, generations=2)
    _run(rosenbrock, InProcess(rosenbrock), tmp_path, settings)
    with pytest.raises(ParameterError, match="holds a run already"):
        _run(rosenbrock, InProcess(rosenbrock), tmp_path, settings)
    with pytest.raises(ParameterError, match="was made by another search"):
        _run(rosenbrock, InProcess(rosenbrock), tmp_path, Settings(seed=6, popsize=4,
                                                                   generations=3), resume=True)
    more = _run(rosenbrock, InProcess(rosenbrock), tmp_path, Settings(seed=5, popsize=4,
                                                                      generations=3), resume=True)
    assert more.resumed_from == 2 and more.generations == 3


def test_settings_refuse_bad_values_and_unknown_cma_options():
    with pytest.raises(ParameterError, match=r"seed must be an integer >= 1, got 0"):
        Settings(seed=0)
    with pytest.raises(ParameterError, match=r"'tolfn' is not an option of "
                                             r"cma.CMAEvolutionStrategy; did you mean 'tolfun'"):
        Settings(cma_options={"tolfn": 1e-9})
    with pytest.raises(ParameterError, match=r"cma option 'popsize' is set by the optimiser"):
        Settings(cma_options={"popsize": 3})
