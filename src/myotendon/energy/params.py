"""Metabolic parameters of a set of muscles, as one validated struct of arrays.

One entry per muscle, in the order of the :class:`~myotendon.params.MuscleSet` they belong to
(muscle on the last axis, as everywhere in the package). The compiled rate kernels receive the
packed ``float64`` array :attr:`MetabolicParams.packed`, shape ``(N_METABOLIC, n_muscles)``, rows
named by the ``M_*`` indices below, and never check again.

Muscle mass (docs/energy.md §1), as OpenSim's probes and SCONE compute it::

    m = (F_max / sigma) * rho * l_opt        [kg]

with the specific tension ``sigma`` [Pa] and the density ``rho`` [kg/m^3]; a muscle whose mass is
given uses that mass instead (OpenSim's ``use_provided_muscle_mass``).

>>> from myotendon.presets import geyer_herr_2010
>>> mp = MetabolicParams.for_muscles(geyer_herr_2010())
>>> [round(float(m), 2) for m in mp.mass]
[0.68, 0.2, 0.32, 2.03, 1.27, 0.7, 0.93]
>>> mp.slow_twitch.tolist()
[0.81, 0.7, 0.54, 0.5, 0.44, 0.5, 0.5]
>>> MetabolicParams.for_muscles(geyer_herr_2010().select(["SOL"]), slow_twitch=1.5)
Traceback (most recent call last):
    ...
myotendon.errors.ParameterError: muscle 'SOL': slow_twitch must be in [0, 1] [1], got 1.5
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.errors import ParameterError
from myotendon.params import MuscleSet, MusclesLike, as_muscle_set, unknown_muscle_message

# Rows of the packed array.
M_MASS, M_SLOW, M_ACT_SLOW, M_ACT_FAST, M_MAINT_SLOW, M_MAINT_FAST = 0, 1, 2, 3, 4, 5
N_METABOLIC = 6

SPECIFIC_TENSION = 0.25e6
"""Specific tension of mammalian muscle [Pa] (OpenSim's and SCONE's default)."""
DENSITY = 1059.7
"""Density of mammalian muscle [kg/m^3] (OpenSim's and SCONE's default)."""
SLOW_TWITCH = 0.5
"""Slow-twitch fibre fraction of a muscle not in :data:`WANG2012_SLOW_TWITCH` (OpenSim's default)."""

WANG2012_SLOW_TWITCH: dict[str, float] = {
    "SOL": 0.81, "TA": 0.70, "GAS": 0.54, "VAS": 0.50, "HAM": 0.44, "RF": 0.423,
    "GLU": 0.50, "HFL": 0.50,
}
"""Slow-twitch fibre fractions of the leg muscles as Wang et al. (2012) use them, by muscle name."""

BHARGAVA2004_CONSTANTS = {"activation_slow": 40.0, "activation_fast": 133.0,
                          "maintenance_slow": 74.0, "maintenance_fast": 111.0}
"""Heat-rate constants [W/kg] of Bhargava et al. (2004), Table 1 (OpenSim's defaults; Wang 2012
uses the same numbers)."""

Value = Union[float, ArrayLike, Mapping[str, float], None]
"""A per-muscle value: one number for all, one per muscle (a sequence), or ``{name: value}``
(muscles not named keep the default)."""

_FIELDS = {
    # name: (unit, low, high, low_open, doc)
    "specific_tension": ("Pa", 0.0, math.inf, True, "specific tension sigma"),
    "density": ("kg/m^3", 0.0, math.inf, True, "muscle density rho"),
    "slow_twitch": ("1", 0.0, 1.0, False, "slow-twitch fibre fraction"),
    "mass": ("kg", 0.0, math.inf, True, "muscle mass"),
    "activation_slow": ("W/kg", 0.0, math.inf, False, "activation heat constant, slow twitch"),
    "activation_fast": ("W/kg", 0.0, math.inf, False, "activation heat constant, fast twitch"),
    "maintenance_slow": ("W/kg", 0.0, math.inf, False, "maintenance heat constant, slow twitch"),
    "maintenance_fast": ("W/kg", 0.0, math.inf, False, "maintenance heat constant, fast twitch"),
}


def muscle_mass(f_max: ArrayLike, l_opt: ArrayLike, specific_tension: ArrayLike = SPECIFIC_TENSION,
                density: ArrayLike = DENSITY) -> NDArray[np.float64]:
    """Muscle mass [kg] ``(F_max / sigma) rho l_opt`` from ``F_max`` [N], ``l_opt`` [m], the
    specific tension ``sigma`` [Pa] and the density ``rho`` [kg/m^3] (OpenSim's
    ``MetabolicMuscleParameter::setMuscleMass``; SCONE's ``Muscle::GetMass``).

    >>> round(float(muscle_mass(4000.0, 0.04)), 4)   # SOL of Geyer & Herr 2010
    0.6782
    """
    return (np.asarray(f_max, dtype=np.float64) / specific_tension) * density * np.asarray(l_opt, dtype=np.float64)


def _range_text(name: str) -> str:
    unit, low, high, low_open, _ = _FIELDS[name]
    close = ")" if math.isinf(high) else "]"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{close} [{unit}]"


def _resolve(name: str, value: Value, names: tuple[str, ...], default: NDArray[np.float64]) -> NDArray[np.float64]:
    """A per-muscle column from a number, a sequence or a ``{name: value}`` mapping."""
    n = len(names)
    out = default.copy()
    if value is None:
        return out
    if isinstance(value, Mapping):
        for key, v in value.items():
            if key not in names:
                raise ParameterError(f"{name}: {unknown_muscle_message(key, names)}")
            out[names.index(key)] = _number(name, v, key)
        return out
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        return np.full(n, float(value))
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, a sequence of {n} numbers or a "
                             f"{{muscle: number}} mapping, got {value!r}") from None
    if arr.shape != (n,):
        raise ParameterError(f"{name} must be a number or have shape ({n},) (one per muscle: "
                             f"{', '.join(names)}), got shape {arr.shape}")
    return arr.copy()


def _number(name: str, v: object, muscle: str) -> float:
    if isinstance(v, bool):
        raise ParameterError(f"muscle {muscle!r}: {name} must be a number, got {v!r}")
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"muscle {muscle!r}: {name} must be a number, got {v!r}") from None


def _check(name: str, arr: NDArray[np.float64], names: tuple[str, ...]) -> None:
    _, low, high, low_open, _ = _FIELDS[name]
    bad = ~np.isfinite(arr) | (arr > high) | ((arr <= low) if low_open else (arr < low))
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"muscle {names[j]!r}: {name} must be {_range_text(name)}, got {float(arr[j])!r}")


@dataclass(frozen=True, eq=False)
class MetabolicParams:
    """Per-muscle metabolic parameters (arrays of shape ``(n_muscles,)``, SI units).

    Build it with :meth:`for_muscles`. ``mass`` is the mass the models use: computed from
    ``specific_tension`` and ``density`` (:func:`muscle_mass`) unless given (``mass_given``).
    """

    names: tuple[str, ...]
    specific_tension: NDArray[np.float64]
    density: NDArray[np.float64]
    slow_twitch: NDArray[np.float64]
    mass: NDArray[np.float64]
    mass_given: NDArray[np.bool_]
    activation_slow: NDArray[np.float64]
    activation_fast: NDArray[np.float64]
    maintenance_slow: NDArray[np.float64]
    maintenance_fast: NDArray[np.float64]
    packed: NDArray[np.float64]
    """The array the kernels take, ``(N_METABOLIC, n_muscles)``: never write to it."""

    @classmethod
    def for_muscles(
        cls,
        muscles: MusclesLike,
        *,
        slow_twitch: Value = None,
        specific_tension: Value = SPECIFIC_TENSION,
        density: Value = DENSITY,
        mass: Value = None,
        activation_slow: Value = BHARGAVA2004_CONSTANTS["activation_slow"],
        activation_fast: Value = BHARGAVA2004_CONSTANTS["activation_fast"],
        maintenance_slow: Value = BHARGAVA2004_CONSTANTS["maintenance_slow"],
        maintenance_fast: Value = BHARGAVA2004_CONSTANTS["maintenance_fast"],
    ) -> "MetabolicParams":
        """Parameters for ``muscles``; each argument is one number, one per muscle or a
        ``{name: value}`` mapping. ``slow_twitch`` defaults to :data:`WANG2012_SLOW_TWITCH` by
        muscle name (:data:`SLOW_TWITCH` for other names); ``mass`` [kg] overrides the computed
        mass of the muscles it names (a mapping) or of all. Errors name the muscle, the field,
        its value and the allowed range.

        >>> from myotendon.presets import geyer_herr_2010
        >>> mp = MetabolicParams.for_muscles(geyer_herr_2010().select(["VAS", "SOL"]), mass={"VAS": 2.0})
        >>> mp.mass.round(3).tolist(), mp.mass_given.tolist()
        ([2.0, 0.678], [True, False])
        """
        ms = as_muscle_set(muscles)
        names = ms.names
        n = len(names)
        default_slow = np.array([WANG2012_SLOW_TWITCH.get(m, SLOW_TWITCH) for m in names])
        cols = {
            "slow_twitch": _resolve("slow_twitch", slow_twitch, names, default_slow),
            "specific_tension": _resolve("specific_tension", specific_tension, names, np.full(n, SPECIFIC_TENSION)),
            "density": _resolve("density", density, names, np.full(n, DENSITY)),
        }
        for key, value in (("activation_slow", activation_slow), ("activation_fast", activation_fast),
                           ("maintenance_slow", maintenance_slow), ("maintenance_fast", maintenance_fast)):
            cols[key] = _resolve(key, value, names, np.full(n, BHARGAVA2004_CONSTANTS[key]))
        for key, arr in cols.items():
            _check(key, arr, names)
        computed = muscle_mass(ms.f_max, ms.l_opt, cols["specific_tension"], cols["density"])
        given = np.full(n, np.nan)
        given = _resolve("mass", mass, names, given)
        mass_given = np.isfinite(given)
        if mass is not None and not isinstance(mass, Mapping):
            mass_given[:] = True  # a number or a full column gives every mass (NaN is then refused)
        if mass_given.any():
            _check("mass", given[mass_given], tuple(m for m, g in zip(names, mass_given) if g))
        final_mass = np.where(mass_given, given, computed)
        _check("mass", final_mass, names)
        packed = np.empty((N_METABOLIC, n))
        packed[M_MASS] = final_mass
        packed[M_SLOW] = cols["slow_twitch"]
        packed[M_ACT_SLOW] = cols["activation_slow"]
        packed[M_ACT_FAST] = cols["activation_fast"]
        packed[M_MAINT_SLOW] = cols["maintenance_slow"]
        packed[M_MAINT_FAST] = cols["maintenance_fast"]
        return cls(names=names, mass=_ro(final_mass), mass_given=_ro(mass_given),
                   packed=packed, **{k: _ro(v) for k, v in cols.items()})

    def __len__(self) -> int:
        return len(self.names)

    def as_dict(self) -> dict[str, dict[str, float | bool]]:
        """``{muscle: {field: value}}``, JSON-ready."""
        fields = ("mass", "mass_given", "slow_twitch", "specific_tension", "density", "activation_slow",
                  "activation_fast", "maintenance_slow", "maintenance_fast")
        return {m: {f: (bool(getattr(self, f)[j]) if f == "mass_given" else float(getattr(self, f)[j]))
                    for f in fields} for j, m in enumerate(self.names)}


def _ro(arr: NDArray) -> NDArray:
    out = np.array(arr)
    out.setflags(write=False)
    return out


def field_ranges() -> dict[str, str]:
    """Allowed range of each per-muscle field as text."""
    return {k: _range_text(k) for k in _FIELDS}


def check_matches(mp: MetabolicParams, ms: MuscleSet) -> None:
    """Raise unless ``mp`` was made for the muscles of ``ms`` (same names, same order)."""
    if tuple(mp.names) != tuple(ms.names):
        raise ParameterError(f"metabolic parameters are for muscles {list(mp.names)}, but the run has "
                             f"{list(ms.names)}; build them with MetabolicParams.for_muscles(muscles)")
