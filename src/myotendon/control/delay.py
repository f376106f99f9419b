"""Delay lines: pure transport delays of sensor signals, exact in samples.

A :class:`DelayLine` keeps the last ``lag + 1`` samples of ``n`` signals in a ring buffer.
Writing the sample of step ``k`` and reading it back ``lag`` steps later gives the value of
step ``k - lag`` exactly: a delay ``tau`` [s] is exact at any step ``dt`` that divides it
(:func:`delay_steps` refuses the others). Writing step ``k`` twice writes the same slot and reads
the same old sample, so a controller asked twice for one step (at the end of a run and again
when it is continued) remembers it once.

>>> import numpy as np
>>> line = new_delay_line(lag=2, n=1, fill=np.array([0.0]))
>>> [float(delay_put_get(line, k, 0, float(k))) for k in range(5)]
[0.0, 0.0, 0.0, 1.0, 2.0]

:func:`delay_line_step` does the same for all of a line's signals at once, with the ring
buffer's two rows found once (one integer division) rather than per signal.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import kernel
from myotendon.errors import ParameterError

__all__ = ["DelayLine", "delay_line_step", "delay_put_get", "delay_steps", "new_delay_line"]


class DelayLine(NamedTuple):
    """Ring buffer of ``lag + 1`` samples (rows) of ``n`` signals: step ``k`` lives in row
    ``k % (lag + 1)``; ``lag`` is the delay in steps."""

    buffer: NDArray[np.float64]
    lag: int


def delay_steps(name: str, delay: float, dt: float) -> int:
    """``delay / dt`` as a whole number of steps; a delay ``dt`` does not divide is refused
    (its transport would not be exact), naming the delay and the step."""
    if not (math.isfinite(delay) and delay >= 0.0):
        raise ParameterError(f"{name} must be finite and >= 0 [s], got {delay!r}")
    steps = round(delay / dt)
    if abs(steps * dt - delay) > 1e-9 * max(delay, dt):
        raise ParameterError(f"{name} = {delay!r} s must be a whole number of steps dt = "
                             f"{dt!r} s (a pure delay is exact only then); pick a dt that "
                             f"divides it")
    return int(steps)


def new_delay_line(lag: int, n: int, fill: NDArray[np.float64]) -> DelayLine:
    """A delay line of ``lag`` steps for ``n`` signals, every sample equal to ``fill`` (the
    state at the start: the past is taken to have been at rest there)."""
    buffer = np.empty((lag + 1, n))
    buffer[:] = fill
    return DelayLine(buffer, int(lag))


@kernel(inline="always")
def delay_rows(line, k):
    """The rows of step ``k`` and of step ``k - lag`` in ``line``'s ring buffer."""
    slots = line.buffer.shape[0]
    put = k % slots
    # with lag + 1 slots, k - lag is k + 1 modulo slots: the row after put's, without a second
    # integer division
    get = put + 1
    return put, get if get < slots else 0


@kernel(inline="always")
def _put_get(line, put, get, j, value):
    old = line.buffer[get, j]  # another row than put's unless lag == 0
    line.buffer[put, j] = value
    return value if line.lag == 0 else old


@kernel(inline="always")
def delay_put_get(line, k, j, value):
    """Write signal ``j``'s sample of step ``k`` and return its sample of step ``k - lag``
    (samples before the start are the fill value)."""
    put, get = delay_rows(line, k)
    return _put_get(line, put, get, j, value)


@kernel(inline="always")
def delay_line_step(line, k, values, out):
    """:func:`delay_put_get` of every signal ``j`` of ``line``: ``values[j]`` written as step
    ``k``'s sample, ``out[j]`` the sample of step ``k - lag``."""
    put, get = delay_rows(line, k)
    for j in range(values.shape[0]):
        out[j] = _put_get(line, put, get, j, values[j])
