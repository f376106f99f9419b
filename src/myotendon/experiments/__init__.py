r"""Classic muscle physiology protocols on the muscle-tendon unit (MTU).

Each protocol is a function that simulates one or more muscles and returns an
:class:`ExperimentResult`: named tables of 1-D columns (one row per point, a ``muscle`` column
naming the muscle, units in :data:`COLUMNS`) and a ``summary`` dict of measured figures beside
the analytic ones they should match.

- :func:`isometric`: the MTU held at a grid of lengths, activated from rest until settled;
  compared with ``a f_L + f_PE``.
- :func:`isotonic`: quick release from isometric at ``l_opt`` to a clamped tendon force; the
  fibre velocity measured by finite differences; compared with ``f_V``.
- :func:`isokinetic`: constant-speed MTU ramps after isometric pre-activation; compared with
  ``f_V`` where the fibre passes ``l_opt``.
- :func:`twitch` and :func:`tetanus`: a short pulse or sustained excitation from rest; rise and
  relaxation times compared with the activation time constants.
- :func:`energy`: metabolic heat and work rates of each term against fibre velocity
  (:mod:`myotendon.energy`).

"Analytic" always means the model's own static or force-velocity relation evaluated with the
kernels of :mod:`myotendon.curves` / :mod:`myotendon.mtu` at the *measured* state, never a
quantity the simulation reports about itself. In the default ``"gh2010"`` formulation the
parallel element is scaled by ``f_V`` (docs/model.md §1), so the fibre side of the balance is
``F_max [f_V(v) (a f_L(l) + f_PE(l)) - f_BE(l)]``; in ``"geyer2003"`` it is
``F_max [a f_V(v) f_L(l) + f_PE(l)]``. At ``v = 0`` both are ``F_max (a f_L + f_PE)`` (the buffer
is off above ``1 - w``).

>>> from myotendon.presets import geyer_herr_2010
>>> from myotendon.experiments import isometric
>>> r = isometric(geyer_herr_2010().select(["VAS"]), activations=[1.0], lengths=[0.8, 1.0, 1.2])
>>> r.summary["max_abs_error_pct"] < 0.5
True
>>> sorted(r.tables), r.tables["points"]["force"].shape
(['points'], (3,))
"""

from __future__ import annotations

from collections.abc import Callable

from myotendon.experiments.common import (
    THRESHOLDS,
    static_force_norm,
    static_mtu_length,
    tendon_length,
)
from myotendon.experiments.energy import DEFAULT_VELOCITIES, energy
from myotendon.experiments.isokinetic import DEFAULT_SPEEDS, isokinetic
from myotendon.experiments.isometric import DEFAULT_ACTIVATIONS, DEFAULT_LENGTHS, isometric
from myotendon.experiments.isotonic import DEFAULT_LOADS, force_clamp, isotonic
from myotendon.experiments.result import COLUMNS, ExperimentResult
from myotendon.experiments.stimulus import tetanus, twitch

__all__ = [
    "COLUMNS", "DEFAULT_ACTIVATIONS", "DEFAULT_VELOCITIES", "DEFAULT_LENGTHS", "DEFAULT_LOADS", "DEFAULT_SPEEDS",
    "EXPERIMENTS", "ExperimentResult", "energy", "THRESHOLDS", "force_clamp", "isokinetic", "isometric",
    "isotonic", "static_force_norm", "static_mtu_length", "tendon_length", "tetanus", "twitch",
]

EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {
    "isometric": isometric, "isotonic": isotonic, "isokinetic": isokinetic,
    "twitch": twitch, "tetanus": tetanus, "energy": energy,
}
"""Experiment name -> function."""

