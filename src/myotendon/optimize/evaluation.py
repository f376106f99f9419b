"""One evaluation of one candidate: what an objective returns, and the wrapper that makes any
failure a logged reason instead of an exception.

An objective is a picklable callable ``objective(params) -> float | Score`` taking the
candidate as ``{name: value}``. It may also have

- ``terms``: the names of the objective terms its :class:`Score` carries (columns of the log);
- ``prepare()``: called once in each worker before its first evaluation (load models, compile,
  warm caches); it runs outside the time limit, and an exception there stops the run, since it
  means the set-up is wrong, not the candidate.

:func:`evaluate` runs one evaluation and never raises: an exception, a non-finite value or a
:class:`Score` whose ``failure`` is set (a simulation whose status says it diverged) becomes an
:class:`Evaluation` with ``failure`` set to the reason; the driver gives it the penalty.

>>> evaluate(lambda p: p["x"] ** 2, {"x": 3.0}).value
9.0
>>> evaluate(lambda p: 1.0 / p["x"], {"x": 0.0}).failure
'ZeroDivisionError: float division by zero'
>>> evaluate(lambda p: float("nan"), {"x": 0.0}).failure
'the objective is not finite: nan'
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Evaluation", "Score", "evaluate", "failed", "one_line"]


@dataclass(frozen=True)
class Score:
    """An objective's answer: the ``value`` to minimise, the ``terms`` it was made of (logged,
    not used by the search) and ``failure``, a reason when the evaluation failed (the value is
    then ignored and the candidate gets the penalty)."""

    value: float
    terms: Mapping[str, float] = field(default_factory=dict)
    failure: str = ""


@dataclass(frozen=True)
class Evaluation:
    """What the driver records for one candidate: the ``value`` (``nan`` when it failed),
    the ``terms``, ``failure`` ("" when it succeeded) and the wall time ``seconds`` it took."""

    value: float
    terms: Mapping[str, float]
    failure: str
    seconds: float

    @property
    def ok(self) -> bool:
        return not self.failure


def one_line(text: object, limit: int = 300) -> str:
    """``text`` on one line without the characters a CSV cell cannot hold (commas, quotes, tabs,
    control characters), at most ``limit`` characters.

    >>> one_line('diverged at t = 0.1 s: "x", reduce dt\\n')
    'diverged at t = 0.1 s: x; reduce dt'
    """
    s = " ".join(str(text).split())
    s = s.replace(",", ";").replace('"', "").replace("'", "")
    s = "".join(ch if ch.isprintable() else " " for ch in s).strip()
    return s if len(s) <= limit else s[: limit - 3] + "..."


def failed(reason: str, seconds: float = 0.0) -> Evaluation:
    """A failed evaluation with its reason."""
    return Evaluation(math.nan, {}, one_line(reason) or "failed", seconds)


def evaluate(objective: Callable[[dict[str, float]], Any], params: dict[str, float]
             ) -> Evaluation:
    """Run ``objective(params)`` and return its :class:`Evaluation`; never raises (except
    ``KeyboardInterrupt`` and ``SystemExit``)."""
    t0 = time.perf_counter()
    try:
        out = objective(params)
    except Exception as e:  # every failure of a candidate is a logged reason, never a stop
        return failed(f"{type(e).__name__}: {e}", time.perf_counter() - t0)
    seconds = time.perf_counter() - t0
    score = out if isinstance(out, Score) else None
    if score is not None and score.failure:
        return Evaluation(math.nan, dict(score.terms), one_line(score.failure), seconds)
    value = score.value if score is not None else out
    try:
        value = float(value)
    except (TypeError, ValueError):
        return failed(f"the objective must return a number or a Score, got "
                      f"{type(out).__name__}", seconds)
    if not math.isfinite(value):
        return failed(f"the objective is not finite: {value!r}", seconds)
    terms = {} if score is None else {k: float(v) for k, v in score.terms.items()}
    return Evaluation(value, terms, "", seconds)
