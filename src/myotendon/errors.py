"""The package's exceptions and its warning.

``ParameterError`` is a ``ValueError``, so callers that catch ``ValueError`` catch bad parameters
and bad inputs too. Messages follow one template: ``<name> must be <constraint>, got <value>``.
``PhysicalRangeWarning`` flags a value that is legal but far outside the range of any real muscle
(see :data:`myotendon.params.PHYSICAL_RANGES` and :func:`myotendon.simulate.simulate`); silence it
with ``warnings.simplefilter("ignore", PhysicalRangeWarning)``, or make it an error with
``"error"``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import warnings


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


class PhysicalRangeWarning(UserWarning):
    """A value is legal but far outside the range of any real muscle (a number typed in the wrong
    unit, an MTU length far beyond the muscle's reach); the message names it, its value and the
    range it is outside of."""


_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep


def warn_physical(message: str) -> None:
    """Issue a :class:`PhysicalRangeWarning` pointing at the first caller outside the package (the
    line that made the muscle or ran the simulation, not the package's own)."""
    level, frame = 2, sys._getframe(1)
    while frame is not None and (
            frame.f_code.co_filename.startswith(_PACKAGE)
            or frame.f_code.co_filename == dataclasses.__file__
            or (frame.f_code.co_filename == "<string>" and frame.f_code.co_name == "__init__")):
        level += 1
        frame = frame.f_back
    warnings.warn(message, PhysicalRangeWarning, stacklevel=level)


def bad(name: str, constraint: str, value: object) -> ParameterError:
    """Build the standard message: ``bad("l_opt", "> 0", -1)`` -> ``l_opt must be > 0, got -1``."""
    return ParameterError(f"{name} must be {constraint}, got {value!r}")


class ConversionWarning(UserWarning):
    """A model's muscles were converted (``myotendon.interop``) with a fallback or a clipped
    value for some of them; the message names them, and the conversion's report says why."""
