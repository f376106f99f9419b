"""How close the converted muscles are to MuJoCo's (docs/interop.md §2).

For each converted muscle, :func:`conversion_fidelity` sweeps the muscle-tendon length over
MuJoCo's actuator ``lengthrange`` (which MuJoCo computes as the range of the tendon's length
over the joints' ranges, so the sweep covers the joint range) and compares, in static
equilibrium (``v = 0``):

- **active**: the tension at full activation, ours (fibre in equilibrium with the compliant
  tendon, docs/model.md §5) beside MuJoCo's ``-(gain + bias)`` at ``act = 1``;
- **passive**: the tension at zero activation, ours beside MuJoCo's ``-bias``.

Differences are in units of each muscle's ``F_max`` (RMS and max over the sweep).

>>> from myotendon.interop import convert, mujoco_example
>>> fid = conversion_fidelity(convert(mujoco_example()), n=21)
>>> fid.names, fid.active_ours.shape
(('BIC', 'TRI', 'BRA', 'ANC'), (21, 4))
>>> bool(fid.rms_active[0] < 0.2)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon.checks import count
from myotendon.errors import EquilibriumError
from myotendon.interop.mjmuscles import Conversion
from myotendon.mtu import equilibrium, mtu_forces

__all__ = ["Fidelity", "conversion_fidelity", "mujoco_tension"]


def mujoco_tension(prm: NDArray[np.float64], lengthrange: NDArray[np.float64], acc0: float,
                   l_mtu: float, act: float) -> float:
    """Tension [N] of a MuJoCo muscle at rest (``v = 0``): ``-(gain * act + bias)``, from
    MuJoCo's own ``mju_muscleGain`` and ``mju_muscleBias``."""
    gain = mujoco.mju_muscleGain(l_mtu, 0.0, lengthrange, acc0, prm)
    bias = mujoco.mju_muscleBias(l_mtu, lengthrange, acc0, prm)
    return -(gain * act + bias)


@dataclass(frozen=True)
class Fidelity:
    """Converted muscles beside MuJoCo's over their length ranges.

    ``l_mtu`` ``(n, n_muscles)`` [m]; ``active_*``, ``passive_*`` tensions [N] of ours and
    MuJoCo's at full and zero activation (NaN where our balance has no solution, counted in
    ``no_solution``); ``f_max`` [N]; ``rms_*``, ``max_*``: absolute differences in F_max.
    """

    names: tuple[str, ...]
    l_mtu: NDArray[np.float64]
    active_ours: NDArray[np.float64]
    active_mujoco: NDArray[np.float64]
    passive_ours: NDArray[np.float64]
    passive_mujoco: NDArray[np.float64]
    f_max: NDArray[np.float64]
    fallback: tuple[bool, ...]
    no_solution: NDArray[np.int64]

    def _diff(self, ours, theirs):
        return np.abs(ours - theirs) / self.f_max

    @property
    def rms_active(self) -> NDArray[np.float64]:
        return np.sqrt(np.nanmean(self._diff(self.active_ours, self.active_mujoco) ** 2, axis=0))

    @property
    def max_active(self) -> NDArray[np.float64]:
        return np.nanmax(self._diff(self.active_ours, self.active_mujoco), axis=0)

    @property
    def rms_passive(self) -> NDArray[np.float64]:
        return np.sqrt(np.nanmean(self._diff(self.passive_ours, self.passive_mujoco) ** 2,
                                  axis=0))

    @property
    def max_passive(self) -> NDArray[np.float64]:
        return np.nanmax(self._diff(self.passive_ours, self.passive_mujoco), axis=0)

    def table(self) -> dict[str, NDArray]:
        """Per-muscle columns (for :func:`myotendon.files.write_table_csv`)."""
        return {"muscle": np.array(self.names), "f_max_N": self.f_max,
                "fallback": np.array(self.fallback),
                "rms_active_fmax": self.rms_active, "max_active_fmax": self.max_active,
                "rms_passive_fmax": self.rms_passive, "max_passive_fmax": self.max_passive,
                "points_without_equilibrium": self.no_solution}


def _ours(muscles, l_mtu: NDArray[np.float64], a: float) -> tuple[NDArray, int]:
    try:
        l_ce = equilibrium(muscles, l_mtu, a)
    except EquilibriumError:
        return np.nan, 1
    return float(mtu_forces(muscles, l_mtu, l_ce, 0.0, a)["f_se"][0]), 0


def conversion_fidelity(conv: Conversion, n: int = 61) -> Fidelity:
    """Compare every converted muscle of ``conv`` with its MuJoCo muscle on ``n`` lengths
    spread evenly over the MuJoCo actuator's length range (see the module docstring)."""
    n = count("n", n)
    table = conv.table()
    m = conv.mj_model
    k = len(conv.muscles)
    lengths = np.empty((n, k))
    out = {key: np.empty((n, k)) for key in ("ao", "am", "po", "pm")}
    none = np.zeros(k, dtype=np.int64)
    for j, c in enumerate(conv.muscles):
        i = c.actuator_id
        prm = np.array(m.actuator_gainprm[i, :9], dtype=np.float64)
        lr = np.array(m.actuator_lengthrange[i], dtype=np.float64)
        acc0 = float(m.actuator_acc0[i])
        one = table.muscles.select([c.name])
        lengths[:, j] = np.linspace(lr[0], lr[1], n)
        for r, l in enumerate(lengths[:, j]):
            out["am"][r, j] = mujoco_tension(prm, lr, acc0, l, 1.0)
            out["pm"][r, j] = mujoco_tension(prm, lr, acc0, l, 0.0)
            out["ao"][r, j], f1 = _ours(one, np.array([l]), 1.0)
            out["po"][r, j], f0 = _ours(one, np.array([l]), 0.0)
            none[j] += f1 + f0
    return Fidelity(tuple(c.name for c in conv.muscles), lengths, out["ao"], out["am"],
                    out["po"], out["pm"], table.muscles.f_max.copy(),
                    tuple(c.fallback for c in conv.muscles), none)
