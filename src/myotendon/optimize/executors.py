"""Where evaluations run: in this process, in a pool of local worker processes, or on Ray.

Every executor has one method, ``evaluate(candidates) -> list[Evaluation]``, returning the
evaluations in the order of the candidates whatever order they finish in, so the search does
not depend on the number of workers or their speed. Each worker builds the objective once
(``prepare()``, see :mod:`myotendon.optimize.evaluation`) and then takes one candidate at a
time, so the time an evaluation takes is known and a limit can be enforced: a worker over its
``time_limit`` is killed and replaced, and its candidate fails with the reason. A worker that
dies (a crash inside a compiled library) is replaced the same way.

:class:`LocalPool` starts its workers with the ``spawn`` method: a fresh interpreter per
worker, which is what Numba's threading layers, MuJoCo and Ray are safe with (``fork`` copies
the parent's threads' locks in whatever state they were in). Workers ignore Ctrl-C (the driver
handles it) and exit when the driver goes away, even after a ``kill -9``.

:class:`InProcess` evaluates in the driver's own process, one after another (no time limit);
:class:`~myotendon.optimize.ray_pool.RayPool` is the Ray executor.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any

from myotendon.errors import MyotendonError, bad
from myotendon.optimize.evaluation import Evaluation, evaluate, failed

__all__ = ["Executor", "InProcess", "LocalPool", "SetupError", "default_workers"]

START_TIMEOUT = 900.0
"""Time a worker may take to start and prepare the objective [s] (a cold Numba cache compiles
the coupled loop, about a minute on a slow machine)."""


class SetupError(MyotendonError):
    """The objective could not be prepared in a worker: the set-up is wrong, not a candidate."""


class Executor:
    """The interface of every executor (see the module docstring)."""

    workers: int = 1
    name: str = "executor"

    def evaluate(self, candidates: Sequence[dict[str, float]]) -> list[Evaluation]:
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers (idempotent)."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def prepare(objective: Any) -> None:
    """Call the objective's ``prepare()`` if it has one."""
    fn = getattr(objective, "prepare", None)
    if callable(fn):
        fn()


class InProcess(Executor):
    """Evaluate in this process, one candidate after another; no time limit."""

    name = "in-process"

    def __init__(self, objective: Callable[[dict[str, float]], Any]):
        self.objective = objective
        self.workers = 1
        try:
            prepare(objective)
        except Exception as e:
            raise SetupError(f"preparing the objective failed: {type(e).__name__}: {e}") from e

    def evaluate(self, candidates: Sequence[dict[str, float]]) -> list[Evaluation]:
        return [evaluate(self.objective, dict(c)) for c in candidates]


# --- the local pool -----------------------------------------------------------------------------


def _worker_main(conn: Any, objective: Any) -> None:
    """A pool worker: prepare, say ready, then answer ``(index, params)`` until told to stop
    (``None``) or the driver's end of the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        prepare(objective)
    except Exception as e:
        conn.send(("error", f"{type(e).__name__}: {e}\n{traceback.format_exc()}"))
        return
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        index, params = msg
        result = evaluate(objective, params)
        try:
            conn.send((index, result))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Slot:
    process: Any
    conn: Any
    state: str = "starting"  # starting, idle, busy
    since: float = 0.0
    index: int = -1


class LocalPool(Executor):
    """``workers`` processes on this machine (default: one per core), started with ``spawn``.

    Parameters
    ----------
    objective : picklable callable
        Sent to each worker once.
    workers : int, optional
        Number of worker processes (default :func:`default_workers`).
    time_limit : float, optional
        Wall time [s] one evaluation may take; a worker over it is killed and replaced, and the
        candidate fails ("over the time limit"). ``None``: no limit.
    """

    name = "local pool"

    def __init__(self, objective: Any, workers: int | None = None,
                 time_limit: float | None = None):
        n = default_workers() if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise bad("workers", "an integer >= 1", workers)
        if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
            raise bad("time_limit", "finite and > 0 [s], or None", time_limit)
        self.objective, self.workers, self.time_limit = objective, n, time_limit
        self._ctx = mp.get_context("spawn")
        self._slots: list[_Slot] = []
        self.restarts = 0
        try:
            self._slots = [self._start() for _ in range(n)]
            deadline = time.monotonic() + START_TIMEOUT
            for slot in self._slots:
                self._await_ready(slot, deadline)
        except BaseException:
            self.close()
            raise

    def _start(self) -> _Slot:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker_main, args=(child, self.objective),
                                 name="myotendon-optimize-worker", daemon=True)
        proc.start()
        child.close()
        return _Slot(proc, parent, "starting", time.monotonic())

    def _await_ready(self, slot: _Slot, deadline: float) -> None:
        if not slot.conn.poll(max(0.0, deadline - time.monotonic())):
            raise SetupError(f"a worker did not start within {START_TIMEOUT:g} s")
        self._ready(slot, self._recv(slot))

    def _recv(self, slot: _Slot) -> Any:
        try:
            return slot.conn.recv()
        except (EOFError, OSError):
            slot.process.join(1.0)
            return ("died", slot.process.exitcode)

    def _ready(self, slot: _Slot, msg: Any) -> None:
        kind, detail = msg
        if kind == "ready":
            slot.state = "idle"
            return
        if kind == "error":
            raise SetupError(f"preparing the objective in a worker failed: {detail}")
        raise SetupError(f"a worker died while starting (exit code {detail})")

    def _replace(self, slot: _Slot) -> None:
        self._kill(slot)
        new = self._start()
        slot.process, slot.conn, slot.state, slot.since = new.process, new.conn, "starting", new.since
        self.restarts += 1

    @staticmethod
    def _kill(slot: _Slot) -> None:
        if slot.process.is_alive():
            slot.process.kill()
        slot.process.join(5.0)
        slot.conn.close()

    def evaluate(self, candidates: Sequence[dict[str, float]]) -> list[Evaluation]:
        results: list[Evaluation | None] = [None] * len(candidates)
        queue = deque(range(len(candidates)))
        limit = self.time_limit
        while queue or any(s.state == "busy" for s in self._slots):
            for slot in self._slots:
                if slot.state == "idle" and queue:
                    i = queue.popleft()
                    slot.conn.send((i, dict(candidates[i])))
                    slot.state, slot.since, slot.index = "busy", time.monotonic(), i
            waiting = [s for s in self._slots if s.state in ("busy", "starting")]
            now = time.monotonic()
            ends = [s.since + (START_TIMEOUT if s.state == "starting" else limit)
                    for s in waiting if s.state == "starting" or limit is not None]
            timeout = max(0.0, min(ends) - now) if ends else None
            ready = wait([s.conn for s in waiting], timeout)
            for slot in waiting:
                if slot.conn in ready:
                    msg = self._recv(slot)
                    if slot.state == "starting":
                        if msg[0] == "died":
                            raise SetupError(f"a replacement worker died while starting (exit "
                                             f"code {msg[1]})")
                        self._ready(slot, msg)
                    elif msg[0] == "died":
                        results[slot.index] = failed(
                            f"the worker process died during the evaluation (exit code "
                            f"{msg[1]})", time.monotonic() - slot.since)
                        self._replace(slot)
                    else:
                        index, evaluation = msg
                        results[index] = evaluation
                        slot.state = "idle"
            now = time.monotonic()
            for slot in self._slots:
                if slot.state == "starting" and now - slot.since >= START_TIMEOUT:
                    raise SetupError(f"a replacement worker did not start within "
                                     f"{START_TIMEOUT:g} s")
                if (slot.state == "busy" and limit is not None and now - slot.since >= limit
                        and slot.conn not in ready):
                    results[slot.index] = failed(f"over the time limit of {limit:g} s",
                                                 now - slot.since)
                    self._replace(slot)
        assert all(r is not None for r in results)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        for slot in self._slots:
            try:
                if slot.process.is_alive() and slot.state != "busy":
                    slot.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for slot in self._slots:
            slot.process.join(2.0)
            self._kill(slot)
        self._slots = []

    def pids(self) -> list[int]:
        """Process ids of the workers (for tests and diagnostics)."""
        return [s.process.pid for s in self._slots]
