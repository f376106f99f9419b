"""Ray for real (issue #10): a private Ray runtime on the loopback address, 2 CPUs, runs a small
optimisation of the hold problem; its search equals the local pool's, generation by generation.
Skips with a message where Ray is not installed (``pip install 'myotendon[ray]'``)."""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'myotendon[ray]'")

from myotendon.optimize import optimize, read_history, scenario_from_dict  # noqa: E402
from myotendon.optimize.ray_pool import RayPool  # noqa: E402

SCENARIO = {
    "problem": "hold",
    "settings": {"model": "hanging_mass", "target": {"lift": 0.03}, "duration": 0.5,
                 "delay": 0.01},
    "parameters": {"gain": {"start": 1.0, "low": 0.0, "high": 10.0, "scale": 1.0},
                   "u0": {"start": 0.1, "low": 0.0, "high": 0.5, "scale": 0.05}},
    "objective": {"terms": {"pose_error": 1.0, "effort": 0.5}},
    "optimizer": {"seed": 9, "popsize": 6, "generations": 3, "time_limit": 120.0},
}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(address="local", include_dashboard=False, num_cpus=2,
             _node_ip_address="127.0.0.1", log_to_driver=False, configure_logging=False)
    try:
        yield
    finally:
        ray.shutdown()


def test_a_search_on_ray_equals_the_local_pools(local_ray, tmp_path):
    sc = scenario_from_dict(SCENARIO)
    optimize(sc, tmp_path / "pool", workers=2, progress=False, report=False)
    optimize(sc, tmp_path / "ray", ray="local", progress=False, report=False)
    pool, on_ray = read_history(tmp_path / "pool"), read_history(tmp_path / "ray")
    assert on_ray.x.shape == (18, 2)
    assert np.array_equal(on_ray.generation, pool.generation)
    assert np.array_equal(on_ray.x, pool.x) and np.array_equal(on_ray.f, pool.f)
    assert np.array_equal(on_ray.generations["sigma"], pool.generations["sigma"])
    assert not on_ray.failed.any()
    assert ray.is_initialized()  # a runtime it did not start is left running


def sleepy_or_dying(params):
    if params["x"] > 2.0:
        time.sleep(60.0)
    if params["x"] < -2.0:
        os._exit(3)
    return params["x"] ** 2


def test_ray_workers_over_the_time_limit_or_dead_are_replaced(local_ray):
    # the test module is not importable on Ray's workers: send its functions by value
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    pool = RayPool(sleepy_or_dying, "local", workers=2, time_limit=1.0)
    try:
        first = pool.evaluate([{"x": 1.0}, {"x": 3.0}, {"x": -3.0}, {"x": 0.5}])
        assert [e.value for e in (first[0], first[3])] == [1.0, 0.25]
        assert first[1].failure == "over the time limit of 1 s"
        assert first[2].failure.startswith("the Ray worker died during the evaluation")
        assert pool.restarts == 2
        again = pool.evaluate([{"x": 2.0}, {"x": -1.0}])
        assert [e.value for e in again] == [4.0, 1.0]
    finally:
        pool.close()
