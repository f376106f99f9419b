"""The package's exceptions.

``ParameterError`` is a ``ValueError``, so callers that catch ``ValueError`` catch bad parameters
and bad inputs too. Messages follow one template: ``<name> must be <constraint>, got <value>``.
"""

from __future__ import annotations


class MyotendonError(Exception):
    """Root of the package's exceptions."""


class ParameterError(MyotendonError, ValueError):
    """A parameter or an input is outside its domain; the message names it, its value and range."""


class EquilibriumError(MyotendonError, ValueError):
    """The static force balance has no solution for the given length and activation."""


class SimulationError(MyotendonError):
    """A simulation failed (diverged, or the engine warned); raised by ``raise_for_status()``."""


class SimulationFailedWarning(RuntimeWarning):
    """A simulation stopped early because it diverged; its result says when and why."""


def bad(name: str, constraint: str, value: object) -> ParameterError:
    """Build the standard message: ``bad("l_opt", "> 0", -1)`` -> ``l_opt must be > 0, got -1``."""
    return ParameterError(f"{name} must be {constraint}, got {value!r}")
