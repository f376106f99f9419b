"""How robust a gain set walks: the checks a tuned set must pass (``docs/walker.md`` §13).

Each check is a walk (or a few) of :func:`myotendon.walker.walk` and a verdict:

============  =============================================================================
check         what must hold
============  =============================================================================
long          walks :data:`LONG_WALK` s on Geyer's ground at the default step, at
              :data:`SPEED_RANGE` over its steady strides
variants      walks :data:`VARIANT_WALK` s in each of :data:`VARIANTS` (steps halved and
              coarsened, initial speeds -+0.2 m/s, MuJoCo's own contact as the ground)
noise         survives :data:`NOISE_DURATION` s in at least :data:`NOISE_PASS` of
              :data:`NOISE_DRAWS` draws of +-:data:`NOISE_AMPLITUDE` noise on every gain
              (:func:`~myotendon.walker.optimize.perturb_gains`, seeds from
              :data:`NOISE_SEED0`, none of the seeds the shipped scenario trains on)
push          survives a push of +-:data:`PUSH_FORCE` N for :data:`PUSH_DURATION` s on the
              trunk at :data:`PUSH_AT` s, walking on to :data:`PUSH_WALK` s
converged     walking speed and step length within :data:`CONVERGED` (relative) between
              ``dt`` and ``dt/2`` over the steady strides of a :data:`VARIANT_WALK` s walk
============  =============================================================================

>>> sorted(VARIANTS)
['dt_0.5ms', 'dt_2.5ms', 'ground_mujoco', 'start_1.1', 'start_1.5']
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from myotendon.control.gh2010 import load_gains
from myotendon.walker.optimize import dt_gap, perturb_gains

__all__ = ["CONVERGED", "LONG_WALK", "NOISE_AMPLITUDE", "NOISE_DRAWS", "NOISE_DURATION",
           "NOISE_PASS", "NOISE_SEED0", "PUSH_AT", "PUSH_DURATION", "PUSH_FORCE", "PUSH_WALK",
           "SPEED_RANGE", "VARIANTS", "VARIANT_WALK", "Check", "checks"]

LONG_WALK = 300.0
"""Duration [s] of the long walk."""
SPEED_RANGE = (1.1, 1.5)
"""Walking speeds [m/s] the long walk must keep."""
VARIANT_WALK = 60.0
"""Duration [s] of each variant's walk."""
VARIANTS: dict[str, dict[str, Any]] = {
    "dt_0.5ms": {"dt": 0.0005}, "dt_2.5ms": {"dt": 0.0025},
    "start_1.1": {"speed": 1.1}, "start_1.5": {"speed": 1.5},
    "ground_mujoco": {"ground": "mujoco"},
}
"""The variants of the default walk (dt 1 ms, start at 1.3 m/s, Geyer's ground). The step is
halved and coarsened to 2.5 ms: 2 ms does not divide the 5 ms delay. ``ground_mujoco`` walks on
MuJoCo's own contact (``docs/walker.md`` §5)."""
NOISE_DRAWS, NOISE_PASS, NOISE_AMPLITUDE, NOISE_DURATION, NOISE_SEED0 = 20, 0.9, 0.05, 30.0, 101
"""Noise check: draws, fraction that must survive, amplitude, duration [s], first seed."""
PUSH_FORCE, PUSH_DURATION, PUSH_AT, PUSH_WALK = 200.0, 0.1, 10.0, 30.0
"""Push check: force [N], duration [s], start [s], walk's duration [s]."""
CONVERGED = 0.01
"""Largest relative difference of speed and step length between ``dt`` and ``dt/2``."""


@dataclass(frozen=True)
class Check:
    """One check of a gain set: its ``name``, whether it ``passed``, and what was measured."""

    name: str
    passed: bool
    detail: str


def _walk(gains: dict[str, float], duration: float, **kw: Any):
    from myotendon.walker.run import walk

    return walk(duration, gains={"gains": gains}, figures=False, record_every=0.005
                if duration > 60 else 0.001, **kw)


def _describe(res) -> str:
    speed = res.metric("speed")
    text = f"{res.t_end:.5g} s, {speed:.4g} m/s" if np.isfinite(speed) else f"{res.t_end:.5g} s"
    return text + (f" (fell: {res.metrics['fall']})" if res.fell else "")


def long_walk(gains: dict[str, float]) -> Check:
    """The :data:`LONG_WALK` s walk at the default settings."""
    res = _walk(gains, LONG_WALK)
    lo, hi = SPEED_RANGE
    ok = res.success and not res.fell and lo <= res.metric("speed") <= hi
    return Check("long", ok, _describe(res))


def variants(gains: dict[str, float]) -> Iterator[Check]:
    """Each of :data:`VARIANTS` for :data:`VARIANT_WALK` s."""
    for name, kw in VARIANTS.items():
        res = _walk(gains, VARIANT_WALK, **kw)
        yield Check(f"variant {name}", res.success and not res.fell, _describe(res))


def noise(gains: dict[str, float]) -> Check:
    """:data:`NOISE_DRAWS` noise draws of :data:`NOISE_DURATION` s each."""
    fell = []
    for k in range(NOISE_DRAWS):
        res = _walk(perturb_gains(gains, NOISE_AMPLITUDE, NOISE_SEED0 + k), NOISE_DURATION)
        if res.fell or not res.success:
            fell.append(f"seed {NOISE_SEED0 + k} at {res.t_end:.3g} s")
    survived = NOISE_DRAWS - len(fell)
    return Check("noise", survived >= NOISE_PASS * NOISE_DRAWS,
                 f"{survived}/{NOISE_DRAWS} survive" + (f"; fell: {', '.join(fell)}" if fell
                                                        else ""))


def push(gains: dict[str, float], force: float) -> Check:
    """A push of ``force`` N for :data:`PUSH_DURATION` s at :data:`PUSH_AT` s."""
    res = _walk(gains, PUSH_WALK, pushes=[(force, PUSH_AT, PUSH_DURATION)])
    return Check(f"push {force:+g} N", res.success and not res.fell, _describe(res))


def converged(gains: dict[str, float]) -> Check:
    """Speed and step length at ``dt`` = 1 ms against 0.5 ms (:func:`dt_gap`)."""
    coarse, fine = _walk(gains, VARIANT_WALK), _walk(gains, VARIANT_WALK, dt=0.0005)
    gap = dt_gap(coarse, fine)
    return Check("converged", gap <= CONVERGED,
                 f"gap {100 * gap:.2g} % (speed {coarse.metric('speed'):.4g} vs "
                 f"{fine.metric('speed'):.4g} m/s, step {coarse.metric('step_length'):.4g} vs "
                 f"{fine.metric('step_length'):.4g} m)")


def checks(gains: Any = "tuned") -> list[Check]:
    """Every check of a gain set (a shipped name, a file or a dict of every gain)."""
    g = gains if isinstance(gains, dict) else load_gains(gains)
    return [long_walk(g), *variants(g), noise(g), push(g, PUSH_FORCE), push(g, -PUSH_FORCE),
            converged(g)]
