"""The files of an optimisation run, in its output folder.

- ``generations.csv``: one row per generation (best, median, best so far, sigma, failures,
  evaluations per second);
- ``evaluations.csv``: one row per candidate (its generation and index, the value CMA-ES was
  told, whether it failed, the parameter values ``param:<name>``, the objective terms
  ``term:<name>``, the wall time and the failure's reason);
- each with its JSON sidecar (units, parameters, seed: :func:`myotendon.files.sidecar_path`);
- ``best.toml``: the best parameters so far;
- ``state.pkl``: the checkpoint (:mod:`myotendon.optimize.checkpoint`).

The CSVs follow the package's rule for tables (a header line, then one row per line, numbers
in the shortest form that reads back exactly). They grow by appending a generation's rows;
the checkpoint records their sizes, and a resumed run cuts them back to those sizes, so the
rows of a generation lost in a crash never stay in the log.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.files import atomic_write, read_table_csv, sidecar_path

__all__ = ["GENERATION_COLUMNS", "GENERATION_UNITS", "AppendLog", "History", "read_history",
           "toml_value"]

GENERATION_COLUMNS = ("generation", "evaluations", "f_best", "f_median", "f_best_so_far",
                      "sigma", "failures", "seconds", "evaluations_per_s")
GENERATION_UNITS = {"generation": "", "evaluations": "", "f_best": "objective",
                    "f_median": "objective", "f_best_so_far": "objective",
                    "sigma": "scale", "failures": "", "seconds": "s",
                    "evaluations_per_s": "1/s"}
"""Units of ``generations.csv``: objective values in the objective's unit (a weighted sum of
terms), ``sigma`` in units of each parameter's ``scale`` (CMA-ES's step size)."""


class AppendLog:
    """A CSV that grows a block of rows at a time; :meth:`append` returns its size in bytes
    after the block, :meth:`truncate` cuts it back to such a size."""

    def __init__(self, path: Path, columns: Sequence[str], meta: Mapping[str, Any]):
        self.path, self.columns, self.meta = Path(path), tuple(columns), dict(meta)

    def create(self) -> int:
        atomic_write(sidecar_path(self.path), json.dumps(self.meta, indent=2) + "\n")
        atomic_write(self.path, ",".join(self.columns) + "\n")
        return self.size()

    def size(self) -> int:
        return self.path.stat().st_size

    def truncate(self, size: int) -> None:
        if not self.path.is_file() or self.size() < size:
            raise ParameterError(f"{self.path}: shorter than the checkpoint says it was "
                                 f"({size} bytes); the run folder was changed")
        with open(self.path, "r+b") as f:
            f.truncate(size)

    def append(self, rows: Sequence[Sequence[Any]]) -> int:
        text = "".join(",".join(_cell(v) for v in row) + "\n" for row in rows)
        with open(self.path, "a", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        return self.size()


def _cell(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def toml_value(v: Any) -> str:
    """A number or text as a TOML value (numbers exact, ``nan``/``inf`` as TOML spells them).

    >>> toml_value(0.1), toml_value(float("inf")), toml_value('a "b"')
    ('0.1', 'inf', '"a \\\\"b\\\\""')
    """
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    x = float(v)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


@dataclass(frozen=True)
class History:
    """A run's log as arrays: per generation (``generations``, a dict of the columns of
    ``generations.csv``) and per candidate (``evaluations``: ``generation``, ``candidate``,
    ``f``, ``failed``, ``x`` of shape ``(n_evaluations, n_parameters)`` in ``names`` order,
    ``terms`` by name, ``failure`` reasons)."""

    names: tuple[str, ...]
    generations: dict[str, NDArray[np.float64]]
    generation: NDArray[np.int64]
    candidate: NDArray[np.int64]
    f: NDArray[np.float64]
    failed: NDArray[np.bool_]
    x: NDArray[np.float64]
    terms: dict[str, NDArray[np.float64]]
    failure: tuple[str, ...]
    meta: dict[str, Any]

    def population(self, generation: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The candidates ``(popsize, n)`` and their values ``(popsize,)`` of one generation."""
        rows = self.generation == generation
        return self.x[rows], self.f[rows]


def read_history(directory: str | os.PathLike[str]) -> History:
    """Read ``generations.csv`` and ``evaluations.csv`` of a run folder into a :class:`History`."""
    d = Path(directory)
    gens, _ = read_table_csv(d / "generations.csv")
    ev, meta = read_table_csv(d / "evaluations.csv")
    names = tuple(meta.get("parameter_names", [c[6:] for c in ev if c.startswith("param:")]))
    n = len(ev["generation"]) if "generation" in ev else 0
    x = (np.column_stack([np.asarray(ev[f"param:{p}"], dtype=np.float64) for p in names])
         if n else np.empty((0, len(names))))
    failure = ev.get("failure", np.array([""] * n))
    return History(
        names=names, generations={k: np.asarray(v) for k, v in gens.items()},
        generation=np.asarray(ev.get("generation", []), dtype=np.int64),
        candidate=np.asarray(ev.get("candidate", []), dtype=np.int64),
        f=np.asarray(ev.get("f", []), dtype=np.float64),
        failed=np.asarray(ev.get("failed", []), dtype=np.float64) > 0, x=x,
        terms={c[5:]: np.asarray(v, dtype=np.float64) for c, v in ev.items()
               if c.startswith("term:")},
        failure=tuple("" if (isinstance(s, float) and math.isnan(s)) else str(s)
                      for s in failure.tolist()),
        meta=meta)
