"""The Ray executor: the same one-candidate-per-worker scheme as the local pool, with Ray
actors for workers, on this machine or a cluster.

``address`` says where: ``"local"`` starts a private Ray runtime on this machine, bound to the
loopback address, and stops it at :meth:`RayPool.close`; ``"auto"`` connects to the cluster
Ray finds (``RAY_ADDRESS``, or the one ``ray start --head`` started on this machine); any other
text is a cluster address (``"ray://head.example:10001"``, ``"10.1.2.3:6379"``). When this
process already has Ray initialised, that runtime is used as it is.

Each worker is an actor holding one CPU; it prepares the objective once, then evaluates one
candidate at a time. An actor over the time limit is killed and replaced, and its candidate
fails; so does one whose node dies. The candidates' results come back in their order, so a
search on Ray equals the local pool's, generation by generation.

Ray is an optional dependency (``pip install myotendon[ray]``). The objective is sent to the
workers by Ray's pickling: on a cluster, every node needs this package (and the scenario's
files, at the same paths) installed, or a ``runtime_env`` given to ``ray.init`` beforehand.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from myotendon.errors import ParameterError
from myotendon.optimize.evaluation import Evaluation, evaluate, failed
from myotendon.optimize.executors import START_TIMEOUT, Executor, SetupError, prepare

__all__ = ["RayPool"]


def _ray():
    try:
        import ray
    except ImportError:
        raise ParameterError("Ray is not installed: pip install 'myotendon[ray]' (or run "
                             "without --ray, on the local process pool)") from None
    return ray


class _Worker:
    """The actor's class (made remote in :class:`RayPool`)."""

    def __init__(self, objective: Any):
        self.objective = objective

    def prepare(self) -> str:
        try:
            prepare(self.objective)
        except Exception as e:
            return f"{type(e).__name__}: {e}"
        return ""

    def evaluate(self, index: int, params: dict[str, float]) -> tuple[int, Evaluation]:
        return index, evaluate(self.objective, params)


class RayPool(Executor):
    """Evaluate on Ray actors (module docstring).

    Parameters
    ----------
    objective : picklable callable
    address : str
        ``"local"``, ``"auto"`` or a cluster address.
    workers : int, optional
        Number of actors; default the cluster's CPUs.
    time_limit : float, optional
        Wall time [s] one evaluation may take.
    """

    name = "ray"

    def __init__(self, objective: Any, address: str = "local", workers: int | None = None,
                 time_limit: float | None = None, *, num_cpus: int | None = None):
        ray = _ray()
        self._ray = ray
        self._owns = False
        if not ray.is_initialized():
            if address == "local":
                ray.init(address="local", include_dashboard=False, num_cpus=num_cpus,
                         _node_ip_address="127.0.0.1", log_to_driver=False,
                         configure_logging=False)
                self._owns = True
            else:
                ray.init(address=address, log_to_driver=False, configure_logging=False)
        self.address = address
        cpus = int(ray.cluster_resources().get("CPU", 1))
        n = cpus if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers, self.time_limit, self.objective = n, time_limit, objective
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_Worker)
        self._objective_ref = ray.put(objective)
        self.restarts = 0
        self._actors: list[Any] = []
        try:
            self._actors = [self._actor_class.remote(self._objective_ref) for _ in range(n)]
            errors = ray.get([a.prepare.remote() for a in self._actors], timeout=START_TIMEOUT)
        except BaseException:
            self.close()
            raise
        bad = [e for e in errors if e]
        if bad:
            self.close()
            raise SetupError(f"preparing the objective on a Ray worker failed: {bad[0]}")

    def _new_actor(self) -> tuple[Any, Any]:
        actor = self._actor_class.remote(self._objective_ref)
        return actor, actor.prepare.remote()

    def evaluate(self, candidates: Sequence[dict[str, float]]) -> list[Evaluation]:
        ray = self._ray
        results: list[Evaluation | None] = [None] * len(candidates)
        queue = deque(range(len(candidates)))
        idle = list(range(len(self._actors)))
        busy: dict[Any, tuple[int, int, float]] = {}      # ref -> (slot, index, since)
        starting: dict[Any, tuple[int, float]] = {}        # prepare ref -> (slot, since)
        limit = self.time_limit
        while queue or busy:
            while idle and queue:
                slot, i = idle.pop(0), queue.popleft()
                ref = self._actors[slot].evaluate.remote(i, dict(candidates[i]))
                busy[ref] = (slot, i, time.monotonic())
            now = time.monotonic()
            ends = [since + limit for _, _, since in busy.values()] if limit else []
            ends += [since + START_TIMEOUT for _, since in starting.values()]
            timeout = max(0.0, min(ends) - now) if ends else None
            refs = list(busy) + list(starting)
            ready, _ = ray.wait(refs, num_returns=1, timeout=timeout)
            for ref in ready:
                if ref in starting:
                    slot, _ = starting.pop(ref)
                    error = self._get(ref)
                    if error:
                        raise SetupError(f"a replacement Ray worker failed to prepare: {error}")
                    idle.append(slot)
                    continue
                slot, i, since = busy.pop(ref)
                try:
                    _, results[i] = ray.get(ref)
                    idle.append(slot)
                except Exception as e:  # the actor or its node died
                    results[i] = failed(f"the Ray worker died during the evaluation: "
                                        f"{type(e).__name__}: {e}", time.monotonic() - since)
                    self._replace(slot, starting)
            now = time.monotonic()
            for ref, (slot, i, since) in list(busy.items()):
                if limit is not None and now - since >= limit:
                    busy.pop(ref)
                    results[i] = failed(f"over the time limit of {limit:g} s", now - since)
                    self._replace(slot, starting)
            for ref, (slot, since) in starting.items():
                if now - since >= START_TIMEOUT:
                    raise SetupError(f"a replacement Ray worker did not start within "
                                     f"{START_TIMEOUT:g} s")
        # replacements still preparing become usable at the next generation
        for ref, (slot, _) in starting.items():
            error = self._get(ref)
            if error:
                raise SetupError(f"a replacement Ray worker failed to prepare: {error}")
        assert all(r is not None for r in results)
        return results  # type: ignore[return-value]

    def _get(self, ref: Any) -> str:
        try:
            return self._ray.get(ref)
        except Exception as e:
            return f"{type(e).__name__}: {e}"

    def _replace(self, slot: int, starting: dict[Any, tuple[int, float]]) -> None:
        self._ray.kill(self._actors[slot], no_restart=True)
        self._actors[slot], ref = self._new_actor()
        starting[ref] = (slot, time.monotonic())
        self.restarts += 1

    def close(self) -> None:
        ray = self._ray
        for actor in self._actors:
            try:
                ray.kill(actor, no_restart=True)
            except Exception:
                pass
        self._actors = []
        if self._owns and ray.is_initialized():
            ray.shutdown()
            self._owns = False


def ray_available() -> bool:
    """Whether Ray can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True

