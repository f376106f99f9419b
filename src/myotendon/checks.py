"""Input checks at the package's boundary: one place for the messages of the common cases.

>>> column("l_mtu", 0.3, 2)
array([0.3, 0.3])
>>> positive("dt", 0.0)
Traceback (most recent call last):
    ...
myotendon.errors.ParameterError: dt must be finite and > 0 [s], got 0.0
"""

from __future__ import annotations

import math
import unicodedata

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.errors import ParameterError, bad


def column(name: str, value: ArrayLike, n: int, *, low: float = -math.inf, low_ok: bool = True,
           high: float = math.inf) -> NDArray[np.float64]:
    """``value`` as a float64 array of shape ``(n,)`` (a scalar is broadcast), checked finite
    and inside ``[low, high]`` (``(low, high]`` with ``low_ok=False``)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise bad(name, "a number or an array of numbers", value) from None
    if arr.ndim == 0:
        arr = np.full(n, arr)
    if arr.shape != (n,):
        raise ParameterError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise bad(name, "finite", arr[~np.isfinite(arr)][0].item())
    below = arr < low if low_ok else arr <= low
    if np.any(below | (arr > high)):
        op = "[" if low_ok else "("
        raise bad(name, f"in {op}{low:g}, {high:g}]", arr[below | (arr > high)][0].item())
    return arr


def positive(name: str, value: float) -> float:
    """``value`` as a float, checked finite and > 0 (a time in seconds)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise bad(name, "a number > 0 [s]", value) from None
    if not (math.isfinite(v) and v > 0.0):
        raise bad(name, "finite and > 0 [s]", value)
    return v


def count(name: str, value: object, low: int = 1) -> int:
    """``value`` as an ``int``, checked ``>= low`` (a step stride such as ``every``)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise bad(name, f"an integer >= {low}", value)
    return int(value)


NAME_RULE = ("a non-empty string without commas, quotes, tabs, newlines or other control "
             "characters, and without leading or trailing spaces")
"""What a name that heads a CSV or ``.sto`` column (a muscle, joint or dof) must be."""

_NAMED_CHARACTERS = {",": "a comma", '"': "a double quote", "'": "a single quote",
                     "\t": "a tab", "\n": "a newline", "\r": "a carriage return"}


def name_problem(value: object) -> str:
    """Why ``value`` cannot head a CSV or ``.sto`` column, or ``""`` when it can (see
    :data:`NAME_RULE`): commas, quotes and line or tab characters would split it, control
    characters and leading or trailing spaces would not survive a spreadsheet.

    >>> name_problem("VAS"), name_problem("VAS,SOL"), name_problem(" VAS")
    ('', 'it contains a comma', 'it has leading or trailing spaces')
    """
    if not isinstance(value, str):
        return f"it is a {type(value).__name__}, not a string"
    if not value:
        return "it is empty"
    for ch in value:
        if ch in _NAMED_CHARACTERS:
            return f"it contains {_NAMED_CHARACTERS[ch]}"
        if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Zl", "Zp"):
            return f"it contains the control character U+{ord(ch):04X}"
    if value != value.strip():
        return "it has leading or trailing spaces"
    return ""


def name(kind: str, value: object) -> str:
    """``value`` checked as a name that heads CSV and ``.sto`` columns (:data:`NAME_RULE`).

    >>> name("muscle name", "VAS\\n")
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: muscle name must be a non-empty string without commas, quotes, tabs, newlines or other control characters, and without leading or trailing spaces, got 'VAS\\n' (it contains a newline)
    """
    problem = name_problem(value)
    if problem:
        raise ParameterError(f"{kind} must be {NAME_RULE}, got {value!r} ({problem})")
    return value  # type: ignore[return-value]
