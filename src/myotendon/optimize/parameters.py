"""The free parameters of an optimisation and the coordinates CMA-ES searches in.

Each :class:`Parameter` has a name, a start value, bounds ``[low, high]`` and a scale, all in
the parameter's own unit. CMA-ES searches the normalised coordinates

    z = (x - start) / scale,        x = start + scale * z,

so the search starts at ``z = 0`` and a step of ``sigma = 1`` is one ``scale`` in every
parameter, whatever their units (a reflex gain of order 1, a muscle force of order 1000 N).
The bounds, mapped the same way, go to cma's own bound handling (``BoundTransform``, which
maps every point it samples into the box smoothly, so the search never proposes a point
outside it); the values handed to an evaluation are clipped to ``[low, high]`` once more,
because ``start + scale * z`` can round one ulp past a bound.

>>> space = ParameterSpace([Parameter("gain", 2.0, 0.0, 10.0, 0.5)])
>>> space.to_internal([3.0]).tolist(), space.from_internal([2.0]).tolist()
([2.0], [3.0])
>>> space.bounds_internal()
([-4.0], [16.0])
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.errors import ParameterError

__all__ = ["Parameter", "ParameterSpace"]


@dataclass(frozen=True)
class Parameter:
    """One free parameter: its ``name``, ``start`` value, bounds ``low <= start <= high``
    (``low < high``) and ``scale`` > 0, the step CMA-ES takes at ``sigma = 1`` (default: a
    quarter of the range), all in the parameter's unit.

    >>> Parameter("u0", 0.05, 0.0, 1.0).scale
    0.25
    >>> Parameter("u0", 2.0, 0.0, 1.0)
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: parameter 'u0': start must be in [low, high] = [0, 1], got 2.0
    """

    name: str
    start: float
    low: float
    high: float
    scale: float | None = None

    def __post_init__(self) -> None:
        where = f"parameter {self.name!r}"
        for field in ("start", "low", "high") + (() if self.scale is None else ("scale",)):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                   np.integer)):
                raise ParameterError(f"{where}: {field} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"{where}: {field} must be finite, got {value!r}")
            object.__setattr__(self, field, float(value))
        if not self.low < self.high:
            raise ParameterError(f"{where}: low must be < high, got low = {self.low!r}, "
                                 f"high = {self.high!r}")
        if not self.low <= self.start <= self.high:
            raise ParameterError(f"{where}: start must be in [low, high] = [{self.low:g}, "
                                 f"{self.high:g}], got {self.start!r}")
        if self.scale is None:
            object.__setattr__(self, "scale", (self.high - self.low) / 4.0)
        elif not self.scale > 0.0:
            raise ParameterError(f"{where}: scale must be > 0, got {self.scale!r}")


class ParameterSpace:
    """An ordered set of :class:`Parameter` and the map to CMA-ES's coordinates (module
    docstring). Names are unique; ``names``, ``start``, ``low``, ``high``, ``scale`` are
    ``(n,)`` arrays (the names a tuple) in the given order."""

    def __init__(self, parameters: Iterable[Parameter]):
        self.parameters: tuple[Parameter, ...] = tuple(parameters)
        if not self.parameters:
            raise ParameterError("an optimisation needs at least one free parameter, got none")
        seen: set[str] = set()
        for p in self.parameters:
            if not isinstance(p, Parameter):
                raise ParameterError(f"parameters must be Parameter, got {type(p).__name__}")
            if p.name in seen:
                raise ParameterError(f"parameter names must be unique, got {p.name!r} twice")
            seen.add(p.name)
        self.names = tuple(p.name for p in self.parameters)
        self.start = np.array([p.start for p in self.parameters])
        self.low = np.array([p.low for p in self.parameters])
        self.high = np.array([p.high for p in self.parameters])
        self.scale = np.array([p.scale for p in self.parameters], dtype=np.float64)

    def __len__(self) -> int:
        return len(self.parameters)

    def to_internal(self, x: ArrayLike) -> NDArray[np.float64]:
        """Parameter values -> CMA-ES coordinates ``z``."""
        return (np.asarray(x, dtype=np.float64) - self.start) / self.scale

    def from_internal(self, z: ArrayLike) -> NDArray[np.float64]:
        """CMA-ES coordinates -> parameter values, clipped to the bounds."""
        x = self.start + self.scale * np.asarray(z, dtype=np.float64)
        return np.clip(x, self.low, self.high)

    def bounds_internal(self) -> tuple[list[float], list[float]]:
        """The bounds in CMA-ES coordinates, as cma's ``bounds`` option takes them."""
        return (self.to_internal(self.low).tolist(), self.to_internal(self.high).tolist())

    def as_dict(self, x: ArrayLike) -> dict[str, float]:
        """Parameter values as ``{name: value}`` (what an evaluation receives)."""
        return {n: float(v) for n, v in zip(self.names, np.asarray(x, dtype=np.float64))}

    def values(self, params: Mapping[str, float]) -> NDArray[np.float64]:
        """``{name: value}`` -> an ``(n,)`` array in this space's order."""
        return np.array([float(params[n]) for n in self.names])

    def describe(self) -> list[dict[str, float | str]]:
        """One dict per parameter (name, start, low, high, scale): for metadata files."""
        return [{"name": p.name, "start": p.start, "low": p.low, "high": p.high,
                 "scale": p.scale} for p in self.parameters]

    @classmethod
    def from_table(cls, table: Mapping[str, Mapping[str, float]], where: str = "parameters"
                   ) -> "ParameterSpace":
        """From ``{name: {start, low, high[, scale]}}`` (a scenario's ``[parameters]``)."""
        params = []
        for name, spec in table.items():
            if not isinstance(spec, Mapping):
                raise ParameterError(f"{where}: {name!r} must be a table with start, low, high "
                                     f"and optionally scale, got {spec!r}")
            unknown = sorted(set(spec) - {"start", "low", "high", "scale"})
            missing = [k for k in ("start", "low", "high") if k not in spec]
            if unknown or missing:
                text = "; ".join(([f"unknown field(s) {', '.join(unknown)}"] if unknown else [])
                                 + ([f"missing {', '.join(missing)}"] if missing else []))
                raise ParameterError(f"{where}: parameter {name!r}: {text} (fields: start, "
                                     f"low, high, scale)")
            params.append(Parameter(name, spec["start"], spec["low"], spec["high"],
                                    spec.get("scale")))
        return cls(params)

