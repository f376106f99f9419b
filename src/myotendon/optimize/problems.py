"""The registry of problem kinds: what a scenario file may optimise.

A **problem kind** (:class:`ProblemKind`) has a name, the fixed settings a scenario may give
(with their defaults), and ``build(settings) -> Problem``. A **problem** is one configured
model: it lists the names of its free parameters and of its objective terms, and evaluates a
candidate (``{name: value}`` for some of its parameters; the others keep their settings'
values) to an :class:`Outcome`, the raw value of every term and, when the simulation says it
failed, why. Weights, sub-scenarios, penalties and the search are the scenario's and the
driver's business (:mod:`myotendon.optimize.scenario`), never the problem's.

A kind joins the registry in one of three ways, none of which edits this package:

1. ``register(kind)`` from the module that defines it (and that module imported before use);
2. an entry point in the group ``myotendon.problems`` of the defining package's
   ``pyproject.toml`` (``walker = "myotendon.walker.optimize:PROBLEM"``), found when a
   scenario names it;
3. a scenario's ``problem = "package.module:NAME"``, imported by path.

>>> kind = get("hold")
>>> sorted(kind.settings)[:4]
['delay', 'dt', 'duration', 'gain']
>>> get("hodl")
Traceback (most recent call last):
    ...
myotendon.errors.ParameterError: problem 'hodl' is not a known problem kind (known: hold); did you mean 'hold'?
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from myotendon.errors import ParameterError

__all__ = ["ENTRY_POINT_GROUP", "PROBLEMS", "Outcome", "Problem", "ProblemKind", "Term", "get",
           "register", "suggest"]

ENTRY_POINT_GROUP = "myotendon.problems"
"""Entry-point group through which other packages (and rooms of this one above optimize/)
register problem kinds."""


@dataclass(frozen=True)
class Term:
    """An objective term a problem computes: its ``name``, ``unit`` and what it measures."""

    name: str
    unit: str
    doc: str


@dataclass(frozen=True)
class Outcome:
    """A problem's answer for one candidate: ``terms`` (name -> value, in the term's unit),
    ``failure`` (a reason when the simulation failed, e.g. it diverged; "" otherwise) and
    ``info``, further numbers worth logging (not used by the search)."""

    terms: Mapping[str, float]
    failure: str = ""
    info: Mapping[str, float] = field(default_factory=dict)


@runtime_checkable
class Problem(Protocol):
    """One configured model to optimise (see the module docstring)."""

    def parameter_names(self) -> Sequence[str]:
        """Every name a scenario may make free."""

    def terms(self) -> Sequence[Term]:
        """The objective terms :meth:`evaluate` computes."""

    def evaluate(self, params: Mapping[str, float]) -> Outcome:
        """Simulate with ``params`` (a subset of :meth:`parameter_names`) and measure."""


@dataclass(frozen=True)
class ProblemKind:
    """A kind of problem: ``name``, one-line ``description``, ``settings`` (name -> default;
    a default of ``None`` means "required" or "decided by the model", as the kind's ``doc``
    says), ``build(settings, base) -> Problem`` (``base`` is the folder relative paths in the
    settings are read from) and optional ``figures(problem, params, directory) -> [paths]``
    (figures of the best candidate for the report) and ``export(problem, params, directory) ->
    [paths]`` (files another command reads, such as a gain file)."""

    name: str
    description: str
    settings: Mapping[str, Any]
    build: Callable[[Mapping[str, Any], Path], Problem]
    doc: str = ""
    figures: Callable[[Problem, Mapping[str, float], Path], list[Path]] | None = None
    export: Callable[[Problem, Mapping[str, float], Path], list[Path]] | None = None


PROBLEMS: dict[str, ProblemKind] = {}
"""Registered problem kinds by name."""


def register(kind: ProblemKind) -> ProblemKind:
    """Add ``kind`` to :data:`PROBLEMS` (replacing one of the same name); returns it."""
    if not isinstance(kind, ProblemKind):
        raise ParameterError(f"register() takes a ProblemKind, got {type(kind).__name__}")
    PROBLEMS[kind.name] = kind
    return kind


def suggest(name: str, known: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the nearest of ``known`` (difflib), or ``""``.

    >>> suggest("gian", ["gain", "u0"])
    "; did you mean 'gain'?"
    """
    near = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f"; did you mean {near[0]!r}?" if near else ""


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def _as_kind(obj: Any, where: str) -> ProblemKind:
    if not isinstance(obj, ProblemKind):
        raise ParameterError(f"{where} is a {type(obj).__name__}, not a ProblemKind")
    return obj


def get(name: str) -> ProblemKind:
    """The problem kind called ``name``: registered, or an entry point of
    :data:`ENTRY_POINT_GROUP`, or ``"module:attribute"``; else a
    :class:`~myotendon.errors.ParameterError` with the known names and the nearest."""
    _builtins()
    if not isinstance(name, str) or not name:
        raise ParameterError(f"problem must be the name of a problem kind, got {name!r}")
    if name in PROBLEMS:
        return PROBLEMS[name]
    eps = _entry_points()
    if name in eps:
        try:
            kind = _as_kind(eps[name].load(), f"entry point {name!r} ({eps[name].value})")
        except ImportError as e:
            raise ParameterError(f"problem {name!r}: its module cannot be imported: {e}") from None
        return register(kind) if kind.name == name else kind
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise ParameterError(f"problem {name!r} cannot be imported: {e}") from None
        return _as_kind(obj, f"problem {name!r}")
    known = sorted(set(PROBLEMS) | set(eps))
    raise ParameterError(f"problem {name!r} is not a known problem kind (known: "
                         f"{', '.join(known)}){suggest(name, known)}")


def _builtins() -> None:
    """Register the kinds this package ships (imported here, so that a registry lookup is
    all a caller needs)."""
    if "hold" not in PROBLEMS:
        importlib.import_module("myotendon.optimize.hold")
