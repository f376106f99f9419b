"""The checkpoint of a run: ``state.pkl`` in its folder, replaced atomically after every
generation.

It holds the CMA-ES object (``cma.CMAEvolutionStrategy`` pickles whole: mean, covariance,
step size, evolution paths, counters, and the driver's random generator it samples from), the
number of generations and evaluations done, the best candidate so far, the sizes of the
log files at that point, the run's wall time and a fingerprint of what fixes the search (a
resumed run must have the same). It is written to a temporary file beside it and renamed over
the old one (:func:`myotendon.files.atomic_path`): a run killed while writing leaves the
previous checkpoint whole, so at most the generation in progress is lost.

A checkpoint is a pickle: load only those your own runs wrote (unpickling runs code).
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from myotendon.errors import ParameterError
from myotendon.files import atomic_path

__all__ = ["FORMAT", "State", "exists", "load", "path", "save"]

FORMAT = 2
"""Version of the checkpoint's layout."""

NAME = "state.pkl"


@dataclass
class State:
    """A run after its ``generation``-th generation (see the module docstring)."""

    key: str
    es: Any
    generation: int
    evaluations: int
    best: dict | None
    log_sizes: dict[str, int]
    elapsed: float
    stop: str


def path(directory: str | os.PathLike[str]) -> Path:
    return Path(directory) / NAME


def exists(directory: str | os.PathLike[str]) -> bool:
    return path(directory).is_file()


def save(directory: str | os.PathLike[str], state: State) -> None:
    """Replace the checkpoint atomically."""
    import cma

    doc = {"format": FORMAT, "cma": cma.__version__, "state": state}
    with atomic_path(path(directory)) as tmp:
        with open(tmp, "wb") as f:
            pickle.dump(doc, f, protocol=pickle.HIGHEST_PROTOCOL)
            f.flush()
            os.fsync(f.fileno())


def load(directory: str | os.PathLike[str]) -> State | None:
    """The checkpoint of the run in ``directory``, or ``None`` when there is none; leftovers
    of a checkpoint being written when the run was killed are deleted."""
    import cma

    d = Path(directory)
    for stem, suffix in (("state", ".pkl"), ("best", ".toml"), ("generations", ".json"),
                         ("evaluations", ".json"), ("generations", ".csv"),
                         ("evaluations", ".csv"), ("convergence", ".png"), ("index", ".html")):
        for leftover in d.glob(f".{stem}.*{suffix}"):  # temporary names of atomic writes
            leftover.unlink(missing_ok=True)
    p = path(d)
    if not p.is_file():
        return None
    try:
        with open(p, "rb") as f:
            doc = pickle.load(f)
    except Exception as e:
        raise ParameterError(f"{p}: cannot read the checkpoint: {type(e).__name__}: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ParameterError(f"{p}: not a checkpoint of this version (format {FORMAT})")
    if doc.get("cma") != cma.__version__:
        raise ParameterError(f"{p}: written with cma {doc.get('cma')}, this is cma "
                             f"{cma.__version__}; resume with the same version (the search "
                             f"would not continue exactly otherwise)")
    return doc["state"]
