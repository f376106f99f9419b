"""Muscle parameters: one muscle (:class:`MuscleParams`) and a set of them as arrays (:class:`MuscleSet`).

Parameters are checked once, here, against the ranges of docs/model.md §7; the compiled kernels receive
a packed, read-only ``float64`` array of shape ``(N_PARAMS, n_muscles)`` (muscle on the last
axis, one row per parameter, rows named by the ``P_*`` indices below) and never check again.
After the :data:`PARAM_NAMES` rows come derived rows, each exactly ``1.0 / value`` of one of them
(``P_INV_L_OPT``, ...): the kernels multiply by these where the equations divide, since a
division costs several multiplications in the muscles' inner loops. They belong to the packing
alone; no field, dict or file shows them.

Examples
--------
>>> from myotendon.params import MuscleParams, MuscleSet
>>> vas = MuscleParams("VAS", f_max=6000.0, l_opt=0.08, l_slack=0.23, v_max=12.0)
>>> sol = MuscleParams("SOL", f_max=4000.0, l_opt=0.04, l_slack=0.26, v_max=6.0)
>>> muscles = MuscleSet([vas, sol])
>>> muscles.names, muscles["SOL"].v_max, len(muscles.select(["VAS"]))
(('VAS', 'SOL'), 6.0, 1)
>>> MuscleParams("X", f_max=-1.0, l_opt=0.1, l_slack=0.2, v_max=10.0)
Traceback (most recent call last):
    ...
myotendon.errors.ParameterError: muscle 'X': f_max must be in (0, inf) [N], got -1.0
"""

from __future__ import annotations

import contextvars
import dataclasses
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Union

import numpy as np
from numpy.typing import NDArray

from myotendon import curves
from myotendon.checks import name as check_name
from myotendon.errors import ParameterError, warn_physical

# Rows of the packed parameter array.
P_F_MAX, P_L_OPT, P_L_SLACK, P_V_MAX = 0, 1, 2, 3
P_W, P_C, P_N, P_K = 4, 5, 6, 7
P_EPS_REF, P_EPS_PE, P_EPS_BE = 8, 9, 10
P_TAU, P_TAU_DEACT = 11, 12
N_FIELDS = 13
"""Rows that hold the parameters themselves, in the order of :data:`PARAM_NAMES`."""
P_INV_L_OPT, P_INV_L_SLACK, P_INV_W = 13, 14, 15
P_INV_EPS_REF, P_INV_EPS_PE, P_INV_EPS_BE = 16, 17, 18
N_PARAMS = 19
"""Rows of the packed array: the parameters, then their derived reciprocals."""
RECIPROCAL_ROWS: tuple[tuple[int, int], ...] = (
    (P_INV_L_OPT, P_L_OPT), (P_INV_L_SLACK, P_L_SLACK), (P_INV_W, P_W),
    (P_INV_EPS_REF, P_EPS_REF), (P_INV_EPS_PE, P_EPS_PE), (P_INV_EPS_BE, P_EPS_BE),
)
"""``(derived row, parameter row)``: the derived row holds ``1.0 / parameter``."""

_INF = math.inf


def _p(unit: str, low: float, high: float, doc: str, *, default=dataclasses.MISSING):
    meta = {"unit": unit, "low": low, "high": high, "doc": doc}
    if default is dataclasses.MISSING:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class MuscleParams:
    """Parameters of one Geyer-Herr muscle-tendon unit (docs/model.md §2, §3, §7). SI units.

    ``eps_pe``, ``eps_be`` and ``tau_deact`` default to ``w``, ``w / 2`` and ``tau`` (GH2010),
    resolved at construction, so the stored value is always a number.

    >>> MuscleParams("TA", 800.0, 0.06, 0.24, 12.0).eps_be
    0.28
    """

    name: str
    f_max: float = _p("N", 0.0, _INF, "maximum isometric force F_max")
    l_opt: float = _p("m", 0.0, _INF, "optimal fibre length l_opt")
    l_slack: float = _p("m", 0.0, _INF, "tendon slack length l_slack")
    v_max: float = _p("l_opt/s", 0.0, _INF, "maximum shortening speed v_max")
    w: float = _p("l_opt", 0.0, 1.0, "width of the force-length bell", default=curves.W)
    c: float = _p("1", -_INF, 0.0, "force-length exponent factor, ln(0.05)", default=curves.C)
    n: float = _p("1", 1.0, _INF, "eccentric force enhancement N", default=curves.N)
    k: float = _p("1", 0.0, _INF, "force-velocity curvature K", default=curves.K)
    eps_ref: float = _p("1", 0.0, _INF, "tendon reference strain", default=curves.EPS_REF)
    eps_pe: float | None = _p("l_opt", 0.0, _INF, "parallel-element reference stretch (w)", default=None)
    eps_be: float | None = _p("l_opt", 0.0, _INF, "buffer reference compression (w/2)", default=None)
    tau: float = _p("s", 0.0, _INF, "activation time constant", default=0.01)
    tau_deact: float | None = _p("s", 0.0, _INF, "deactivation time constant (tau)", default=None)
    _given: frozenset[str] = field(default=frozenset(), init=False, repr=False, compare=False)
    """Which of ``eps_pe``, ``eps_be``, ``tau_deact`` were given rather than derived."""

    def __post_init__(self) -> None:
        # the name heads CSV and .sto columns: no commas, quotes, tabs, newlines, ...
        check_name("muscle name", self.name)
        for f in _NUMERIC:
            value = getattr(self, f.name)
            if value is None and f.name in _DERIVED:
                continue
            try:
                # float("4000") would pass: text is not a number, whatever it spells
                if isinstance(value, (bool, str, bytes, np.str_, np.bytes_)):
                    raise TypeError
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"muscle {self.name!r}: {f.name} must be a number, got {value!r}"
                ) from None
            object.__setattr__(self, f.name, value)
        object.__setattr__(self, "_given", frozenset(n for n in _DERIVED if getattr(self, n) is not None))
        defaults = {"eps_pe": self.w, "eps_be": self.w / 2.0, "tau_deact": self.tau}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, float(value))
        for f in _NUMERIC:
            _check(self.name, f, getattr(self, f.name))
        _warn_physical(self, _WARN_FIELDS.get())

    def replace(self, **changes: float | str | None) -> "MuscleParams":
        """A copy with some fields changed (validated again). Derived defaults follow their
        source: ``eps_pe``, ``eps_be`` and ``tau_deact``, unless given, are derived again from
        the new ``w`` and ``tau``.

        >>> vas = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0)
        >>> vas.replace(f_max=5000.0).f_max, vas.replace(tau=0.02).tau_deact
        (5000.0, 0.02)
        """
        # warn only about what changes: an absurd value warned once, at the muscle's making
        token = _WARN_FIELDS.set(frozenset(changes))
        try:
            return dataclasses.replace(self, **{**self._derived_none(), **changes})
        finally:
            _WARN_FIELDS.reset(token)

    def as_dict(self, *, derived: bool = True) -> dict[str, float | str | None]:
        """Field name -> value, in declaration order; with ``derived=False`` the derived
        defaults that were not given are ``None`` (so the dict builds the same muscle again,
        and overriding ``w`` or ``tau`` in it moves them along)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        return out if derived else {**out, **self._derived_none()}

    def _derived_none(self) -> dict[str, None]:
        return {n: None for n in _DERIVED if n not in self._given}


_NUMERIC = tuple(f for f in dataclasses.fields(MuscleParams) if f.name not in ("name", "_given"))
_DERIVED = frozenset({"eps_pe", "eps_be", "tau_deact"})
"""Fields whose ``None`` means "derive from w or tau" (GH2010)."""
PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in _NUMERIC)
"""Numeric parameter names, in the row order of the packed array."""
PARAM_UNITS: dict[str, str] = {f.name: f.metadata["unit"] for f in _NUMERIC}
REQUIRED: tuple[str, ...] = ("f_max", "l_opt", "l_slack", "v_max")


def _range_text(meta: dict) -> str:
    return f"in ({meta['low']:g}, {meta['high']:g}) [{meta['unit']}]"


def _check(muscle: str, f: dataclasses.Field, value: float) -> None:
    m = f.metadata
    ok = math.isfinite(value) and m["low"] < value < m["high"]
    if not ok:
        raise ParameterError(f"muscle {muscle!r}: {f.name} must be {_range_text(m)}, got {value!r}")


PHYSICAL_RANGES: dict[str, tuple[float, float]] = {
    "f_max": (0.0, 1e5),       # N: a human quadriceps is under 1e4 N
    "l_opt": (1e-4, 1.0),      # m: fibres of 0.1 mm to 1 m
    "l_slack": (0.0, 2.0),     # m
    "v_max": (0.1, 50.0),      # l_opt/s: GH2010 takes 6-12
    "eps_ref": (0.0, 0.2),     # tendon strain at F_max: 0.04 in GH2010
    "tau": (0.0, 1.0),         # s: 0.01 in GH2010
    "tau_deact": (0.0, 1.0),   # s
}
"""Range of each parameter over real muscles, wide on purpose: a value outside it is legal but
is most likely typed in the wrong unit (``l_opt = 10``, metres for centimetres), and
constructing the muscle warns with :class:`~myotendon.errors.PhysicalRangeWarning` naming the
muscle, the field, its value and this range (a bound of 0 is no bound)."""

_WARN_FIELDS: contextvars.ContextVar[frozenset[str] | None] = contextvars.ContextVar(
    "myotendon_params_warn_fields", default=None)
"""Fields a new muscle warns about (``None``: all); :meth:`MuscleParams.replace` sets the ones it
changes, so copies of an absurd muscle do not warn again."""


def _warn_physical(m: "MuscleParams", only: frozenset[str] | None) -> None:
    for name, (low, high) in PHYSICAL_RANGES.items():
        if (only is not None and name not in only) or (name in _DERIVED and name not in m._given):
            continue
        value = getattr(m, name)
        if value > high or value < low:
            unit = "" if PARAM_UNITS[name] == "1" else f" {PARAM_UNITS[name]}"
            side = f"above {high:g}{unit}" if value > high else f"below {low:g}{unit}"
            span = f"up to {high:g}{unit}" if low == 0.0 else f"{low:g} to {high:g}{unit}"
            warn_physical(f"muscle {m.name!r}: {name} = {value!r}{unit} is {side}, outside the "
                          f"range of any real muscle ({span}); a value in the wrong unit?")


def param_ranges() -> dict[str, str]:
    """Allowed range of each numeric parameter as text, e.g. ``{'f_max': 'in (0, inf) [N]', ...}``."""
    return {f.name: _range_text(f.metadata) for f in _NUMERIC}


MusclesLike = Union["MuscleSet", MuscleParams, Sequence[MuscleParams]]


class MuscleSet:
    """An immutable set of muscles stored as one packed array (docs/model.md §7; DESIGN principle 1).

    ``array`` has shape ``(N_PARAMS, n_muscles)``; ``muscles["VAS"]`` gives one muscle's
    :class:`MuscleParams`, ``muscles.select([...])`` a smaller set, ``muscles.f_max`` (and every
    other field name) the column of that parameter, shape ``(n_muscles,)``.

    >>> from myotendon.presets import geyer_herr_2010
    >>> m = geyer_herr_2010()
    >>> m.names[:3], m.select(["VAS", "SOL"]).l_opt.tolist()
    (('SOL', 'TA', 'GAS'), [0.08, 0.04])
    """

    __slots__ = ("_muscles", "_index", "packed")

    def __init__(self, muscles: Iterable[MuscleParams]):
        items = tuple(muscles)
        if not items:
            raise ParameterError("a muscle set must hold at least one muscle, got none")
        for m in items:
            if not isinstance(m, MuscleParams):
                raise ParameterError(f"muscles must be MuscleParams, got {type(m).__name__}")
        index: dict[str, int] = {}
        for i, m in enumerate(items):
            if m.name in index:
                raise ParameterError(f"muscle names must be unique, got {m.name!r} twice")
            index[m.name] = i
        self._muscles = items
        self._index = index
        self.packed: NDArray[np.float64] = _pack(items)
        """The array the kernels take. It is writable only because Numba compiles slower code
        for read-only arrays (about 35 % in the Euler loop here): never write to it."""

    @property
    def array(self) -> NDArray[np.float64]:
        """Packed parameters, shape ``(N_PARAMS, n_muscles)``, as a read-only view: the
        :data:`PARAM_NAMES` rows, then the derived reciprocals (:data:`RECIPROCAL_ROWS`)."""
        view = self.packed.view()
        view.setflags(write=False)
        return view

    @property
    def names(self) -> tuple[str, ...]:
        """Muscle names, in order."""
        return tuple(m.name for m in self._muscles)

    def __len__(self) -> int:
        return len(self._muscles)

    def __iter__(self) -> Iterator[MuscleParams]:
        return iter(self._muscles)

    def __getitem__(self, key: str | int) -> MuscleParams:
        if isinstance(key, (int, np.integer)):
            return self._muscles[key]
        try:
            return self._muscles[self._index[key]]
        except KeyError:
            raise KeyError(unknown_muscle_message(key, self.names)) from None

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        if name in PARAM_NAMES:
            return self.array[PARAM_NAMES.index(name)]
        raise AttributeError(name)

    def __repr__(self) -> str:
        return f"MuscleSet({list(self.names)!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MuscleSet) and self._muscles == other._muscles

    def index(self, name: str) -> int:
        """Position of a muscle by name."""
        self[name]
        return self._index[name]

    def select(self, names: Iterable[str]) -> "MuscleSet":
        """The muscles named, in the order given."""
        return MuscleSet(self[n] for n in names)


def _pack(items: Sequence[MuscleParams]) -> NDArray[np.float64]:
    """The ``(N_PARAMS, n_muscles)`` array of :attr:`MuscleSet.packed`."""
    packed = np.empty((N_PARAMS, len(items)), dtype=np.float64)
    packed[:N_FIELDS] = [[getattr(m, name) for m in items] for name in PARAM_NAMES]
    for row, of in RECIPROCAL_ROWS:
        # each of these parameters is checked positive, so its reciprocal is positive, and finite
        # for any value above 1 / DBL_MAX (~5.6e-309 m or l_opt)
        packed[row] = 1.0 / packed[of]
    return packed


def unknown_muscle_message(name: object, known: Sequence[str]) -> str:
    """``unknown muscle 'VSA'; known: SOL, TA, ... (did you mean 'VAS'?)``."""
    import difflib

    text = f"unknown muscle {name!r}; known: {', '.join(known)}"
    folded = {k.casefold(): k for k in known}
    near = difflib.get_close_matches(str(name).casefold(), list(folded), n=1, cutoff=0.5)
    if near:
        text += f" (did you mean {folded[near[0]]!r}?)"
    return text


def match_muscle_name(name: str, known: Sequence[str]) -> str | None:
    """The muscle of ``known`` that ``name`` names: the exact match, else the one match that
    ignores case; ``None`` when there is none or more than one (``BIClong`` and ``biclong``
    both known: ``BICLONG`` names neither).

    >>> match_muscle_name("vas", ["SOL", "VAS"]), match_muscle_name("VSA", ["VAS"])
    ('VAS', None)
    """
    if name in known:
        return name
    folded = [k for k in known if k.casefold() == name.casefold()]
    return folded[0] if len(folded) == 1 else None


def as_muscle_set(muscles: MusclesLike) -> MuscleSet:
    """Accept a :class:`MuscleSet`, one :class:`MuscleParams` or a sequence of them."""
    if isinstance(muscles, MuscleSet):
        return muscles
    if isinstance(muscles, MuscleParams):
        return MuscleSet([muscles])
    if isinstance(muscles, (list, tuple)):
        return MuscleSet(muscles)
    raise ParameterError(
        f"muscles must be a MuscleSet, a MuscleParams or a list of them, got {type(muscles).__name__}"
    )
