r"""Metabolic rates of muscles: the models chosen by kind, on state arrays (docs/energy.md).

A *model* is a ``NamedTuple`` of options -- :class:`Wang2012`, :class:`Bhargava2004`,
:class:`Umberger2010` -- built and checked by :func:`wang2012`, :func:`bhargava2004`,
:func:`umberger2010` (or :func:`model` by name). The compiled stub :func:`rate_terms` picks the
model's kernel by the class of its first argument when a loop is compiled
(:func:`myotendon._jit.seam`), so a loop compiles only the model it runs and a new model plugs
in by registering its kernel in :data:`MODELS`.

Every kernel returns five rates [W] per muscle, in the rows of :data:`ROWS`: activation heat,
maintenance heat, shortening (and lengthening) heat, mechanical work, and the muscle's total
(which includes the model's floors; see each model). Umberger's one activation-and-maintenance
term sits in the activation row. The basal rate belongs to the body and is separate
(:func:`basal_rate`).

The inputs of a muscle are what OpenSim's probes read from a muscle: excitation ``u``,
activation ``a``, fibre length ``l_ce`` [m], fibre velocity ``v_ce`` [m/s], active fibre force
``f_active`` [N], passive fibre force ``f_passive`` [N], tendon force ``f_tendon`` [N] (Wang's
shortening heat) and the active force-length factor ``f_l``. For our muscles
:func:`muscle_inputs` derives them from the state (docs/model.md §1): ``f_active = F_CE``
(``a f_L f_V F_max``), ``f_passive = F_PE - F_BE`` (the parallel element, net of the buffer),
``f_tendon = F_SE``, ``f_l = f_L(l_ce / l_opt)``.

>>> import numpy as np
>>> from myotendon.presets import geyer_herr_2010
>>> from myotendon.energy import MetabolicParams
>>> sol = geyer_herr_2010().select(["SOL"])
>>> r = rates(bhargava2004(), sol, MetabolicParams.for_muscles(sol), u=1.0, a=1.0,
...           l_ce=0.04, v_ce=0.0, f_active=4000.0, f_passive=0.0, f_l=1.0)
>>> # m (40 lam + 133 (1 - lam)) and m g(1) (74 lam + 111 (1 - lam)), m = 0.678 kg, lam = 0.81
>>> round(float(r["activation"][0]), 3), round(float(r["maintenance"][0]), 3)
(39.112, 54.955)
"""

from __future__ import annotations

import math
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel, seam
from myotendon.curves import f_l_r as _f_l_r
from myotendon.energy import bhargava2004 as _bh
from myotendon.energy import umberger2010 as _um
from myotendon.energy import wang2012 as _wa
from myotendon.energy.bhargava2004 import Bhargava2004, curve_slopes
from myotendon.energy.params import (
    M_ACT_FAST,
    M_ACT_SLOW,
    M_MAINT_FAST,
    M_MAINT_SLOW,
    M_MASS,
    M_SLOW,
    MetabolicParams,
    check_matches,
)
from myotendon.energy.umberger2010 import Umberger2010
from myotendon.energy.wang2012 import Wang2012
from myotendon.errors import ParameterError, bad
from myotendon.mtu import element_forces, formulation_code
from myotendon.params import (P_C, P_F_MAX, P_INV_L_OPT, P_INV_W, P_L_OPT, P_V_MAX, MusclesLike,
                              as_muscle_set)

Model = Union[Wang2012, Bhargava2004, Umberger2010]

R_ACTIVATION, R_MAINTENANCE, R_SHORTENING, R_WORK, R_TOTAL = 0, 1, 2, 3, 4
N_ROWS = 5
ROWS = ("activation", "maintenance", "shortening", "work", "total")
"""Row names of a kernel's rates (the order of the tuple it returns)."""

TERMS: dict[type, tuple[tuple[str, int], ...]] = {
    Wang2012: (("activation", 0), ("maintenance", 1), ("shortening", 2), ("work", 3)),
    Bhargava2004: (("activation", 0), ("maintenance", 1), ("shortening", 2), ("work", 3)),
    Umberger2010: (("activation_maintenance", 0), ("shortening", 2), ("work", 3)),
}
"""Each model's terms: (name, row)."""

NAMES: dict[str, type] = {"wang2012": Wang2012, "bhargava2004": Bhargava2004, "umberger2010": Umberger2010}
"""Model name -> kind."""


# --- the seam ----------------------------------------------------------------------------------

def _wang(model, mp, p, i, u, a, l_norm, v_ce, f_active, f_passive, f_tendon, f_l):
    return _wa.wang2012_rates(mp[M_MASS, i], mp[M_SLOW, i], mp[M_ACT_SLOW, i], mp[M_ACT_FAST, i],
                              mp[M_MAINT_SLOW, i], mp[M_MAINT_FAST, i], u, a, l_norm, v_ce,
                              f_active, f_tendon)


def _bhargava(model, mp, p, i, u, a, l_norm, v_ce, f_active, f_passive, f_tendon, f_l):
    return _bh.bhargava2004_rates(model, mp[M_MASS, i], mp[M_SLOW, i], mp[M_ACT_SLOW, i],
                                  mp[M_ACT_FAST, i], mp[M_MAINT_SLOW, i], mp[M_MAINT_FAST, i],
                                  p[P_F_MAX, i], u, a, l_norm, v_ce, f_active, f_passive, f_l)


def _umberger(model, mp, p, i, u, a, l_norm, v_ce, f_active, f_passive, f_tendon, f_l):
    return _um.umberger2010_rates(model, mp[M_MASS, i], mp[M_SLOW, i], p[P_L_OPT, i],
                                  p[P_V_MAX, i], u, a, l_norm, v_ce, f_active, f_l)


MODELS: dict[type, Any] = {Wang2012: _wang, Bhargava2004: _bhargava, Umberger2010: _umberger}
"""Model kind -> its kernel, with :func:`rate_terms`'s parameters."""


@seam(MODELS, "metabolic model")
def rate_terms(model, mp, p, i, u, a, l_norm, v_ce, f_active, f_passive, f_tendon, f_l):
    """Rates [W] of muscle ``i`` by ``model``: ``(activation, maintenance, shortening, work,
    total)``. ``mp`` is :attr:`MetabolicParams.packed`, ``p`` the muscles' packed parameters;
    the state as in the module docstring (``l_norm`` in l_opt). Compiled code only."""
    raise TypeError("rate_terms runs inside compiled code; use rates()")


@kernel(inline="always")
def muscle_inputs(p, i, form, l_mtu, l_ce, v_ce, a):
    """What the metabolic models read from muscle ``i`` of ours at a state (module docstring):
    ``(l_norm, f_active, f_passive, f_tendon, f_l)``, forces in N."""
    # the packed reciprocals, as in element_forces, so that the compiler shares x and f_L with it
    inv_l_opt, inv_w, c = p[P_INV_L_OPT, i], p[P_INV_W, i], p[P_C, i]
    f_ce, f_pe, f_be, f_se = element_forces(p, i, form, l_mtu, l_ce, v_ce, a)
    x = l_ce * inv_l_opt
    return x, f_ce, f_pe - f_be, f_se, _f_l_r(x, inv_w, c)


@kernel(inline="always")
def state_rate_terms(model, mp, p, form, i, u, a, l_mtu, l_ce, v_ce):
    """:func:`rate_terms` of muscle ``i`` at a state of ours (:func:`muscle_inputs`)."""
    x, f_act, f_pas, f_ten, fl = muscle_inputs(p, i, form, l_mtu, l_ce, v_ce, a)
    return rate_terms(model, mp, p, i, u, a, x, v_ce, f_act, f_pas, f_ten, fl)


@kernel
def rates_array(model, mp, p, u, a, l_norm, v_ce, f_active, f_passive, f_tendon, f_l):
    """:func:`rate_terms` over ``(n_rows, n_muscles)`` input arrays: ``(N_ROWS, n_rows, n)`` [W]."""
    n_rows, n = u.shape
    out = np.empty((N_ROWS, n_rows, n))
    for r in range(n_rows):
        for i in range(n):
            t = rate_terms(model, mp, p, i, u[r, i], a[r, i], l_norm[r, i], v_ce[r, i],
                           f_active[r, i], f_passive[r, i], f_tendon[r, i], f_l[r, i])
            for j in range(N_ROWS):
                out[j, r, i] = t[j]
    return out


@kernel
def state_rates_array(model, mp, p, form, u, a, l_mtu, l_ce, v_ce):
    """:func:`state_rate_terms` over ``(n_rows, n_muscles)`` state arrays: ``(N_ROWS, n_rows, n)``."""
    n_rows, n = u.shape
    out = np.empty((N_ROWS, n_rows, n))
    for r in range(n_rows):
        for i in range(n):
            t = state_rate_terms(model, mp, p, form, i, u[r, i], a[r, i], l_mtu[r, i], l_ce[r, i], v_ce[r, i])
            for j in range(N_ROWS):
                out[j, r, i] = t[j]
    return out


# --- building and checking models ---------------------------------------------------------------


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise bad(name, "True or False", value)
    return bool(value)


def _real(name: str, value: object, low: float, high: float = math.inf, *, low_open: bool = False,
          unit: str = "") -> float:
    if isinstance(value, bool):
        raise bad(name, "a number", value)
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise bad(name, "a number", value) from None
    below = v <= low if low_open else v < low
    if not math.isfinite(v) or below or v > high:
        text = f"in {'(' if low_open else '['}{low:g}, {high:g}]{' [' + unit + ']' if unit else ''}"
        raise bad(name, text, value)
    return v


def _options(cls: type, options: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(options) - set(cls._fields) - {"curve_b"})
    if unknown:
        import difflib

        hints = [f"{difflib.get_close_matches(k, cls._fields, n=1)[0]!r} for {k!r}"
                 for k in unknown if difflib.get_close_matches(k, cls._fields, n=1)]
        hint = f" (did you mean {', '.join(hints)}?)" if hints else ""
        raise ParameterError(f"{cls.__name__} has no option(s) {unknown}; options: "
                             f"{[f for f in cls._fields if f != 'curve_b']}{hint}")
    return {**cls._field_defaults, **options}


def _checked(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, value in values.items():
        default = cls._field_defaults[key]
        if isinstance(default, bool):
            out[key] = _flag(key, value)
        elif isinstance(default, float):
            if key == "muscle_effort_scaling_factor":
                out[key] = _real(key, value, 0.0, 1.0)
            elif key == "basal_exponent":
                out[key] = _real(key, value, -math.inf)
            elif key in ("basal_coefficient", "aerobic_factor"):
                out[key] = _real(key, value, 0.0, unit="W/kg" if key == "basal_coefficient" else "")
            else:  # pragma: no cover - every float option is listed above
                out[key] = _real(key, value, -math.inf)
        else:
            out[key] = value
    return out


def wang2012(**options: Any) -> Wang2012:
    """The Wang 2012 model as SCONE has it; ``basal_coefficient`` [W/kg] (1.51).

    >>> wang2012().basal_coefficient
    1.51
    """
    return Wang2012(**_checked(Wang2012, _options(Wang2012, options)))


def bhargava2004(**options: Any) -> Bhargava2004:
    """The Bhargava 2004 model with OpenSim 4.6's options (names and defaults of its
    ``Bhargava2004MuscleMetabolicsProbe``; :mod:`myotendon.energy.bhargava2004` has every term).
    ``curve_x``, ``curve_y``: the maintenance heat's fibre-length dependence, strictly
    increasing ``x`` [l_opt] (at least two points).

    >>> bhargava2004(include_negative_mechanical_work=False).forbid_negative_total_power
    True
    >>> bhargava2004(shortening_rate=False)
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: Bhargava2004 has no option(s) ['shortening_rate']; options: ['activation_rate_on', 'maintenance_rate_on', 'shortening_rate_on', 'basal_rate_on', 'mechanical_work_rate_on', 'enforce_minimum_heat_rate_per_muscle', 'use_force_dependent_shortening_prop_constant', 'include_negative_mechanical_work', 'forbid_negative_total_power', 'muscle_effort_scaling_factor', 'basal_coefficient', 'basal_exponent', 'curve_x', 'curve_y'] (did you mean 'shortening_rate_on' for 'shortening_rate'?)
    """
    values = _options(Bhargava2004, options)
    x = _curve("curve_x", values["curve_x"])
    y = _curve("curve_y", values["curve_y"])
    if len(x) != len(y):
        raise ParameterError(f"curve_x and curve_y must have one length, got {len(x)} and {len(y)}")
    if len(x) < 2 or not np.all(np.diff(x) > 0.0):
        raise bad("curve_x", "at least two strictly increasing fibre lengths [l_opt]", x.tolist())
    values = _checked(Bhargava2004, {k: v for k, v in values.items() if not k.startswith("curve")})
    return Bhargava2004(**values, curve_x=x, curve_y=y, curve_b=curve_slopes(x, y))


def _curve(name: str, value: ArrayLike) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise bad(name, "a sequence of numbers", value) from None
    if not np.all(np.isfinite(arr)):
        raise bad(name, "finite numbers", value)
    return arr


def umberger2010(**options: Any) -> Umberger2010:
    """The Umberger 2010 model with OpenSim 4.6's options (names and defaults of its
    ``Umberger2010MuscleMetabolicsProbe``; :mod:`myotendon.energy.umberger2010` has every term).

    >>> umberger2010().aerobic_factor, umberger2010().use_Bhargava_recruitment_model
    (1.5, True)
    """
    return Umberger2010(**_checked(Umberger2010, _options(Umberger2010, options)))


_FACTORIES = {"wang2012": wang2012, "bhargava2004": bhargava2004, "umberger2010": umberger2010}


def model(name: str, **options: Any) -> Model:
    """A model by name (``"wang2012"``, ``"bhargava2004"``, ``"umberger2010"``) with options.

    >>> type(model("umberger2010")).__name__
    'Umberger2010'
    """
    if name not in _FACTORIES:
        raise bad("model", f"one of {sorted(_FACTORIES)}", name)
    return _FACTORIES[name](**options)


def check_model(m: object) -> Model:
    """``m`` checked as a model (a kind built directly is checked as its factory would)."""
    for name, cls in NAMES.items():
        if type(m) is cls:
            opts = m._asdict()  # type: ignore[attr-defined]
            opts.pop("curve_b", None)
            return _FACTORIES[name](**opts)
    raise bad("model", f"a metabolic model ({', '.join(c.__name__ for c in NAMES.values())}) or its name", m)


def model_name(m: Model) -> str:
    """``"bhargava2004"`` for a :class:`Bhargava2004`, etc."""
    return {cls: name for name, cls in NAMES.items()}[type(m)]


def terms(m: Model) -> tuple[str, ...]:
    """The names of a model's terms (Umberger's ``activation_maintenance`` is one term)."""
    return tuple(name for name, _ in TERMS[type(m)])


def basal_rate(m: Model, body_mass: float) -> float:
    """The model's basal rate [W] for a body of ``body_mass`` [kg] (0 when switched off).

    >>> basal_rate(bhargava2004(), 80.0), basal_rate(wang2012(), 80.0)
    (96.0, 120.8)
    """
    mass = _real("body_mass", body_mass, 0.0, unit="kg")
    mod = {Wang2012: _wa, Bhargava2004: _bh, Umberger2010: _um}[type(check_model(m))]
    return mod.basal_rate(m, mass)


# --- rates on arrays ---------------------------------------------------------------------------


def _as_model(m: Model | str) -> Model:
    return model(m) if isinstance(m, str) else check_model(m)


def _grid(name: str, value: ArrayLike, shape: tuple[int, ...], *, low: float = -math.inf,
          high: float = math.inf, low_open: bool = False) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise bad(name, "a number or an array of numbers", value) from None
    try:
        arr = np.broadcast_to(arr, shape)
    except ValueError:
        raise ParameterError(f"{name} must broadcast to shape {shape} (rows x muscles), got shape {arr.shape}") from None
    bad_mask = ~np.isfinite(arr) | (arr > high) | ((arr <= low) if low_open else (arr < low))
    if bad_mask.any():
        text = f"finite and in {'(' if low_open else '['}{low:g}, {high:g}]"
        raise bad(name, text, arr[bad_mask].flat[0].item())
    return np.ascontiguousarray(arr, dtype=np.float64)


def _shape(n: int, *values: ArrayLike) -> tuple[int, int]:
    shape = np.broadcast_shapes(*(np.shape(v) for v in values), (n,))
    if len(shape) > 2:
        raise ParameterError(f"state arrays must have at most 2 axes (rows, muscles), got shape {shape}")
    return (1, n) if len(shape) == 1 else shape  # type: ignore[return-value]


def _pack(out: NDArray[np.float64], m: Model, squeeze: bool) -> dict[str, NDArray[np.float64]]:
    res = {name: out[row] for name, row in TERMS[type(m)]}
    res["total"] = out[R_TOTAL]
    return {k: v[0] for k, v in res.items()} if squeeze else res


def rates(m: Model | str, muscles: MusclesLike, params: MetabolicParams, *, u: ArrayLike, a: ArrayLike,
          l_ce: ArrayLike, v_ce: ArrayLike, f_active: ArrayLike, f_passive: ArrayLike,
          f_tendon: ArrayLike | None = None, f_l: ArrayLike | None = None) -> dict[str, NDArray[np.float64]]:
    """Rates [W] of each term and each muscle's total from the quantities a muscle reports
    (the module docstring; SI units), arrays of shape ``(n_muscles,)`` or ``(n_rows,
    n_muscles)``, scalars broadcast. ``f_tendon`` defaults to ``f_active + f_passive``,
    ``f_l`` to our muscles' force-length curve at ``l_ce``. Returns ``{term: rates, "total":
    rates}`` (:func:`terms`), each of the inputs' shape.

    This is the entry for states that come from elsewhere (OpenSim's muscles, a walker's
    records); :func:`state_rates` takes the state of our muscles.
    """
    mod = _as_model(m)
    ms = as_muscle_set(muscles)
    check_matches(params, ms)
    squeeze = np.ndim(u) <= 1 and all(np.ndim(x) <= 1 for x in (a, l_ce, v_ce, f_active, f_passive))
    shape = _shape(len(ms), u, a, l_ce, v_ce, f_active, f_passive)
    uu = _grid("u", u, shape, low=0.0, high=1.0)
    aa = _grid("a", a, shape, low=0.0, high=1.0)
    lc = _grid("l_ce", l_ce, shape, low=0.0, low_open=True)
    vc = _grid("v_ce", v_ce, shape)
    fa = _grid("f_active", f_active, shape)
    fp = _grid("f_passive", f_passive, shape)
    ft = fa + fp if f_tendon is None else _grid("f_tendon", f_tendon, shape)
    x = lc / ms.l_opt
    if f_l is None:
        from myotendon.curves import force_length

        fl = np.ascontiguousarray(force_length(x, w=ms.w, c=ms.c), dtype=np.float64)
    else:
        fl = _grid("f_l", f_l, shape)
    out = rates_array(mod, params.packed, ms.packed, uu, aa, np.ascontiguousarray(x), vc, fa, fp,
                      np.ascontiguousarray(ft), fl)
    return _pack(out, mod, squeeze)


def state_rates(m: Model | str, muscles: MusclesLike, params: MetabolicParams, *, u: ArrayLike,
                a: ArrayLike, l_mtu: ArrayLike, l_ce: ArrayLike, v_ce: ArrayLike,
                formulation: str = "gh2010") -> dict[str, NDArray[np.float64]]:
    """Rates [W] of our muscles at states ``(u, a, l_mtu, l_ce, v_ce)`` (SI units; shapes as in
    :func:`rates`): the forces come from the muscle model (:func:`muscle_inputs`).

    >>> from myotendon.presets import geyer_herr_2010
    >>> from myotendon.energy import MetabolicParams
    >>> vas = geyer_herr_2010().select(["VAS"])
    >>> r = state_rates("wang2012", vas, MetabolicParams.for_muscles(vas), u=1.0, a=1.0,
    ...                 l_mtu=0.08 + 0.23 * 1.04, l_ce=0.08, v_ce=-0.2)
    >>> # F_CE (-v) = 6000 f_V(v_n) 0.2 W with v_n = -0.2 / 0.96, f_V = (1 + v_n) / (1 - 5 v_n)
    >>> round(float(r["work"][0]), 6)
    465.306122
    """
    mod = _as_model(m)
    ms = as_muscle_set(muscles)
    check_matches(params, ms)
    form = formulation_code(formulation)
    squeeze = all(np.ndim(x) <= 1 for x in (u, a, l_mtu, l_ce, v_ce))
    shape = _shape(len(ms), u, a, l_mtu, l_ce, v_ce)
    out = state_rates_array(mod, params.packed, ms.packed, form,
                            _grid("u", u, shape, low=0.0, high=1.0), _grid("a", a, shape, low=0.0, high=1.0),
                            _grid("l_mtu", l_mtu, shape, low=0.0, low_open=True),
                            _grid("l_ce", l_ce, shape, low=0.0, low_open=True), _grid("v_ce", v_ce, shape))
    return _pack(out, mod, squeeze)
