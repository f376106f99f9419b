"""MuJoCo muscles -> compliant Geyer muscles on the same tendons (docs/interop.md §1).

A MuJoCo ``<muscle>`` (or a ``<general>`` actuator whose dynamics, gain and bias are all of
muscle type) is a rigid-tendon Hill muscle. Its parameters (``gainprm``) are the operating
range ``range = (r0, r1)`` of normalized fibre length, the peak force ``force`` (or, when it is
negative, "automatic": ``F0 = scale / acc0``), the width of the force-length curve
``lmin, lmax``, the shortening speed ``vmax`` [L0/s], the passive force ``fpmax`` and the
lengthening force ``fvmax``; MuJoCo computes the actuator's ``lengthrange = (l0, l1)``, the
range of its tendon's length over the joint ranges. MuJoCo's muscle then has (MuJoCo
documentation, "Muscles")::

    L0 = (l1 - l0) / (r1 - r0)          optimal fibre length [m]
    LT = l0 - r0 * L0                   rigid tendon length [m]

:func:`convert` turns each into one of our compliant muscles (docs/model.md §1) by the rule

==============  =====================================================================
field           rule
==============  =====================================================================
``f_max``       ``F0`` (``force``, or ``scale / acc0`` when ``force < 0``) [N]
``l_opt``       ``L0`` [m]
``l_slack``     ``LT / (1 + eps_ref)``: the compliant tendon, stretched by ``eps_ref``
                at ``F_max``, is ``LT`` long where the fibre is at its optimum [m]
``v_max``       ``vmax`` (both in optimal fibre lengths per second)
``w``           least squares of our force-length curve against MuJoCo's over the
                operating range ``(r0, r1)`` (:func:`fit_width`), within [0.05, 0.99]
``eps_pe``      ``(b - 1) sqrt(2 / fpmax)``, ``b = (1 + lmax) / 2``: the same quadratic
                passive force up to ``b`` (MuJoCo's passive curve is linear beyond)
``n``           ``fvmax`` (force plateau of lengthening)
``tau``,        ``dynprm[0]``, ``dynprm[1]`` (activation and deactivation time constants)
``tau_deact``
==============  =====================================================================

and the documented fallbacks, each reported by the muscle's :attr:`ConvertedMuscle.notes`:

- ``LT <= 0`` (the tendon's length range is wider than the fibre can cover within
  ``range``: "negative tendon slack"): ``l_slack = 5 %`` of the shortest path ``l0``, and
  ``l_opt`` such that the middle of the length range puts the fibre at the middle of
  ``range``: ``l_opt = ((l0 + l1) / 2 - l_slack (1 + eps_ref)) / ((r0 + r1) / 2)``;
- ``fpmax <= 0`` (no passive force): ``eps_pe = 10`` (our parallel element cannot be switched
  off; it stays below 1 % of ``F_max`` up to twice the optimal length);
- a value outside our parameter domain (``fvmax <= 1``, ``w`` not in (0, 1), a time
  constant not positive) is clipped into it.

Tendons without a muscle actuator (ligaments, passive tendons with stiffness or damping, or
tendons driven by other actuators) are left as they are and listed in the table's
``ignore_tendons``. A muscle's tendon with other actuators on it is refused (listing them),
or with ``existing="replace"`` those actuators are deleted; two MuJoCo muscles on one tendon
are always refused.

>>> from myotendon.interop import convert
>>> conv = convert(mujoco_example())
>>> [m.name for m in conv.muscles], conv.passive
(['BIC', 'TRI', 'BRA', 'ANC'], {'ligament': 'no actuator (stiffness 5)'})
>>> [m.name for m in conv.muscles if m.fallback]
['ANC']
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError, bad
from myotendon.files import atomic_write
from myotendon.mujoco.model import EXISTING, read_spec, tendon_actuators
from myotendon.mujoco.table import MuscleTable, table_from_dict
from myotendon.params import MuscleParams

__all__ = ["ConvertedMuscle", "Conversion", "convert", "is_muscle", "mujoco_example",
           "table_toml"]

EPS_REF = MuscleParams.__dataclass_fields__["eps_ref"].default
"""Tendon strain at ``F_max`` the rule assumes (our default, docs/model.md §2)."""
C_FL = MuscleParams.__dataclass_fields__["c"].default
"""Force-length exponent factor the rule assumes (``ln 0.05``)."""
FALLBACK_SLACK_FRACTION = 0.05
"""Fallback tendon slack length, as a fraction of the shortest path length."""
FALLBACK_EPS_PE = 10.0
"""Fallback ``eps_pe`` where MuJoCo's muscle has no passive force (``fpmax <= 0``)."""
W_BOUNDS = (0.05, 0.99)
"""Range the fitted force-length width ``w`` is kept in (our domain is ``0 < w < 1``)."""


def mujoco_force_length(gainprm: Any, l_norm: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo's active force-length curve at normalized fibre lengths ``l_norm`` [L0], from
    MuJoCo's own ``mju_muscleGain`` (at ``v = 0``, unit force, ``L0 = 1``, ``LT = 0``)."""
    prm = np.array(gainprm[:9], dtype=np.float64)
    prm[2] = 1.0
    lr = np.array([prm[0], prm[1]])
    return np.array([-mujoco.mju_muscleGain(float(x), 0.0, lr, 1.0, prm) for x in l_norm])


def fit_width(gainprm: Any, n: int = 41) -> tuple[float, bool]:
    """The width ``w`` [l_opt] of Geyer's force-length curve (docs/model.md §2) that best fits
    MuJoCo's (least squares on ``n`` points over MuJoCo's operating ``range``), within
    :data:`W_BOUNDS`; and whether the best fit lies at a bound."""
    from scipy.optimize import minimize_scalar

    from myotendon.curves import force_length

    l_norm = np.linspace(gainprm[0], gainprm[1], n)
    target = mujoco_force_length(gainprm, l_norm)
    res = minimize_scalar(lambda w: float(np.sum((force_length(l_norm, w=w, c=C_FL) - target)
                                                 ** 2)), bounds=W_BOUNDS, method="bounded",
                          options={"xatol": 1e-6})
    w = float(res.x)
    return w, bool(min(w - W_BOUNDS[0], W_BOUNDS[1] - w) < 1e-4)


def mujoco_example() -> Path:
    """The test model of the conversion: a forearm with four MuJoCo muscles and a ligament
    (``tests/data/elbow_mj_muscles.xml`` of the source tree, shipped in the package)."""
    from importlib import resources
    return Path(str(resources.files("myotendon.data").joinpath("elbow_mj_muscles.xml")))


def is_muscle(m: mujoco.MjModel, i: int) -> bool:
    """Is actuator ``i`` a MuJoCo muscle: dynamics, gain and bias all of muscle type (what
    ``<muscle>`` sets, and what a ``<general>`` actuator may set)?"""
    return (int(m.actuator_dyntype[i]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)
            and int(m.actuator_gaintype[i]) == int(mujoco.mjtGain.mjGAIN_MUSCLE)
            and int(m.actuator_biastype[i]) == int(mujoco.mjtBias.mjBIAS_MUSCLE))


@dataclass(frozen=True)
class ConvertedMuscle:
    """One MuJoCo muscle and the Geyer muscle made from it.

    ``params``: our parameters (SI; the keys of a muscle table entry); ``mujoco``: what they
    came from (``force`` as given, ``f0`` the force MuJoCo uses, ``range``, ``lengthrange``,
    ``L0``, ``LT``, ``vmax``, ``lmin``, ``lmax``, ``fpmax``, ``fvmax``, ``acc0``, ``dynprm``);
    ``fallback``: the direct rule was invalid and a fallback was used; ``notes``: every
    fallback and clip, and why.
    """

    name: str
    tendon: str
    actuator_id: int
    params: dict[str, float]
    mujoco: dict[str, Any]
    fallback: bool = False
    notes: tuple[str, ...] = ()

    @property
    def clipped(self) -> bool:
        """A value was clipped into our parameter domain (see :attr:`notes`)."""
        return any(n.startswith("clipped") for n in self.notes)


@dataclass
class Conversion:
    """The result of :func:`convert`.

    ``spec``: the model with its MuJoCo muscles (and with ``existing="replace"`` the other
    actuators on their tendons) deleted, ready for :func:`myotendon.mujoco.load_spec`;
    ``muscles``: the converted muscles; ``passive``: tendons left alone -> why; ``removed``:
    the actuators deleted; ``source``: where the model came from; ``mj_model``: the original
    model compiled (MuJoCo's muscles still in it, for comparisons).
    """

    spec: mujoco.MjSpec
    source: str
    muscles: list[ConvertedMuscle]
    passive: dict[str, str]
    removed: list[str]
    mj_model: mujoco.MjModel = field(repr=False)

    def table_dict(self) -> dict[str, Any]:
        """The converted muscle table as a parsed TOML document (docs/muscle-tables.md)."""
        doc: dict[str, Any] = {"model": self.source,
                               "source": "converted from MuJoCo muscle actuators by "
                                         "myotendon.interop.convert (docs/interop.md)"}
        if self.passive:
            doc["ignore_tendons"] = list(self.passive)
        doc["muscle"] = [{"tendon": c.tendon, "name": c.name, **c.params} for c in self.muscles]
        return doc

    def table(self) -> MuscleTable:
        """The converted muscle table, parsed and checked."""
        return table_from_dict(self.table_dict(), f"{self.source} (converted)")

    def report(self) -> str:
        """What was converted, every fallback and clip and why, what was left alone."""
        lines = [f"{self.source}: {len(self.muscles)} MuJoCo muscle(s) converted"]
        for c in self.muscles:
            tag = " [fallback]" if c.fallback else (" [clipped]" if c.clipped else "")
            p = c.params
            lines.append(f"  {c.name} (tendon {c.tendon}){tag}: f_max {p['f_max']:.4g} N, "
                         f"l_opt {p['l_opt']:.4g} m, l_slack {p['l_slack']:.4g} m, "
                         f"v_max {p['v_max']:.4g} l_opt/s")
            lines.extend(f"    {n}" for n in c.notes)
        for t, why in self.passive.items():
            lines.append(f"  tendon {t}: left alone, {why}")
        if self.removed:
            lines.append(f"  actuators deleted: {', '.join(self.removed)}")
        return "\n".join(lines)

    def write_table(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as an editable TOML file (atomically); returns the path."""
        path = Path(path)
        atomic_write(path, table_toml(self))
        return path


def _fmt(x: float) -> str:
    return repr(float(x))


def table_toml(conv: Conversion) -> str:
    """The TOML text of a conversion's muscle table, each muscle's MuJoCo values and notes
    beside it as comments (the file :meth:`Conversion.write_table` writes)."""
    doc = conv.table_dict()
    out = [f"# Muscle table converted from the MuJoCo muscles of {conv.source}",
           "# by myotendon.interop.convert; the rule and its fallbacks: docs/interop.md.",
           "# Edit any value: the file is read by myotendon.mujoco.load(model, muscles=...).",
           f"model = {_toml_str(doc['model'])}", f"source = {_toml_str(doc['source'])}"]
    if "ignore_tendons" in doc:
        out.append("# tendons left alone: " + "; ".join(f"{t}: {w}" for t, w in
                                                        conv.passive.items()))
        out.append("ignore_tendons = [" + ", ".join(_toml_str(t) for t in doc["ignore_tendons"])
                   + "]")
    for c in conv.muscles:
        mj = c.mujoco
        out += ["", "[[muscle]]",
                f"# MuJoCo: force {mj['force']:.6g} (F0 {mj['f0']:.6g} N), range "
                f"{mj['range'][0]:.4g}..{mj['range'][1]:.4g}, lengthrange "
                f"{mj['lengthrange'][0]:.6g}..{mj['lengthrange'][1]:.6g} m, L0 {mj['L0']:.6g} m, "
                f"LT {mj['LT']:.6g} m, vmax {mj['vmax']:.4g}, fpmax {mj['fpmax']:.4g}"]
        out += [f"# {n}" for n in c.notes]
        out += [f"tendon = {_toml_str(c.tendon)}", f"name = {_toml_str(c.name)}"]
        out += [f"{k} = {_fmt(v)}" for k, v in c.params.items()]
    return "\n".join(out) + "\n"


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _passive_reason(m: mujoco.MjModel, t: int, drivers: list[str]) -> str:
    if drivers:
        return f"driven by actuator(s) {', '.join(drivers)}, none a muscle"
    parts = []
    if float(m.tendon_stiffness[t]) > 0:
        parts.append(f"stiffness {float(m.tendon_stiffness[t]):g}")
    if float(m.tendon_damping[t]) > 0:
        parts.append(f"damping {float(m.tendon_damping[t]):g}")
    return "no actuator" + (f" ({', '.join(parts)})" if parts else "")


def _rule(name: str, mj: dict[str, Any]) -> tuple[dict[str, float], bool, list[str]]:
    """Our parameters from MuJoCo's (the table of the module docstring), fallbacks, notes."""
    notes: list[str] = []
    fallback = False
    (r0, r1), (l0, l1) = mj["range"], mj["lengthrange"]
    L0, LT = mj["L0"], mj["LT"]
    l_opt, l_slack = L0, LT / (1.0 + EPS_REF)
    if not LT > 0.0:
        fallback = True
        l_slack = FALLBACK_SLACK_FRACTION * l0
        l_opt = (0.5 * (l0 + l1) - l_slack * (1.0 + EPS_REF)) / (0.5 * (r0 + r1))
        notes.append(
            f"fallback: MuJoCo's tendon length LT = l0 - r0 L0 = {LT:.4g} m is not positive (the "
            f"path's length range {l0:.4g}..{l1:.4g} m is wider than a fibre of L0 = {L0:.4g} m "
            f"covers within range {r0:g}..{r1:g}); l_slack = {FALLBACK_SLACK_FRACTION:g} x the "
            f"shortest path = {l_slack:.4g} m, l_opt = {l_opt:.4g} m puts the fibre at "
            f"{0.5 * (r0 + r1):g} l_opt in the middle of the range")
    w, at_bound = fit_width(mj["gainprm"])
    if at_bound:
        notes.append(f"clipped: the force-length width w that best fits MuJoCo's curve over the "
                     f"range {r0:g}..{r1:g} (lmin {mj['lmin']:g}, lmax {mj['lmax']:g}) lies at "
                     f"or beyond our bound; used w = {w:g}")
    b = 0.5 * (1.0 + mj["lmax"])
    if mj["fpmax"] > 0.0 and b > 1.0:
        eps_pe = (b - 1.0) * math.sqrt(2.0 / mj["fpmax"])
    else:
        eps_pe = FALLBACK_EPS_PE
        fallback = True
        notes.append(f"fallback: MuJoCo's muscle has no passive force (fpmax = {mj['fpmax']:g}, "
                     f"lmax = {mj['lmax']:g}); eps_pe = {FALLBACK_EPS_PE:g} keeps ours below "
                     f"1 % of F_max up to 2 l_opt")
    n = mj["fvmax"]
    if not n > 1.0:
        notes.append(f"clipped: fvmax = {n:g} must be > 1 for our force-velocity curve; used 1.01")
        n = 1.01
    params = {"f_max": mj["f0"], "l_opt": l_opt, "l_slack": l_slack, "v_max": mj["vmax"],
              "w": w, "eps_pe": eps_pe, "n": n}
    for key, value in (("tau", mj["dynprm"][0]), ("tau_deact", mj["dynprm"][1])):
        if not value > 0.0:
            notes.append(f"clipped: {key} = dynprm {value:g} must be > 0; used 0.01 s")
            value = 0.01
        params[key] = float(value)
    if mj["dynprm"][2] > 0.0:
        notes.append(f"ignored: tausmooth = {mj['dynprm'][2]:g} (our activation has no smoothing)")
    if not mj["vmax"] > 0.0:
        notes.append(f"clipped: vmax = {mj['vmax']:g} must be > 0; used 1")
        params["v_max"] = 1.0
    return {k: float(v) for k, v in params.items()}, fallback, notes


def convert(model: str | os.PathLike[str] | mujoco.MjSpec, *,
            existing: str = "refuse") -> Conversion:
    """Convert every MuJoCo muscle actuator of ``model`` into a Geyer muscle on its tendon.

    Parameters
    ----------
    model : path, mujoco.MjSpec or str
        As :func:`myotendon.mujoco.load` takes it (copied; the caller's spec is not changed).
    existing : str
        Other actuators on a muscle's tendon: ``"refuse"`` (default) raises listing them,
        ``"replace"`` deletes them.

    Returns
    -------
    Conversion
        The spec without MuJoCo's muscles, the converted muscles (rule, fallbacks and clips in
        their notes), the tendons left alone.

    Raises
    ------
    ParameterError
        No muscle actuator; a muscle acting on something other than a tendon, or with a gear
        other than 1; two muscles on one tendon; other actuators on a muscle's tendon with
        ``existing="refuse"``; the model cannot be compiled.
    """
    if existing not in EXISTING:
        raise bad("existing", f"one of {list(EXISTING)}", existing)
    spec, source, _ = read_spec(model)
    try:
        m = spec.copy().compile()
    except ValueError as e:
        raise ParameterError(f"{source}: MuJoCo cannot compile it: {e}") from None
    muscle_ids = [i for i in range(m.nu) if is_muscle(m, i)]
    if not muscle_ids:
        raise ParameterError(f"{source}: has no MuJoCo muscle actuator (<muscle>, or <general> "
                             f"with dyntype, gaintype and biastype 'muscle') to convert")
    not_tendon = [m.actuator(i).name or f"#{i + 1}" for i in muscle_ids
                  if int(m.actuator_trntype[i]) != int(mujoco.mjtTrn.mjTRN_TENDON)]
    if not_tendon:
        raise ParameterError(f"{source}: muscle actuator(s) {', '.join(not_tendon)} act on a "
                             f"joint or site, not a tendon; myotendon's muscles pull on tendons")
    geared = [m.actuator(i).name or f"#{i + 1}" for i in muscle_ids
              if abs(float(m.actuator_gear[i, 0]) - 1.0) > 1e-12]
    if geared:
        raise ParameterError(f"{source}: muscle actuator(s) {', '.join(geared)} have a gear "
                             f"other than 1; give the tendon its real length instead")
    by_tendon: dict[int, list[int]] = {}
    for i in muscle_ids:
        by_tendon.setdefault(int(m.actuator_trnid[i, 0]), []).append(i)
    two = {m.tendon(t).name: [m.actuator(i).name for i in ids]
           for t, ids in by_tendon.items() if len(ids) > 1}
    if two:
        raise ParameterError(f"{source}: tendons with more than one MuJoCo muscle: "
                             + "; ".join(f"{t}: {', '.join(a)}" for t, a in two.items())
                             + " (one muscle per tendon)")
    tendon_trn = int(mujoco.mjtTrn.mjTRN_TENDON)
    acts = list(spec.actuators)  # in the compiled model's order
    muscle_tendons = {m.tendon(t).name for t in by_tendon}
    other_ids = [k for k, a in enumerate(acts) if k not in set(muscle_ids)
                 and int(a.trntype) == tendon_trn and a.target in muscle_tendons]
    others: dict[str, list[str]] = {}
    for k in other_ids:
        others.setdefault(acts[k].target, []).append(acts[k].name or f"actuator #{k + 1}")
    if others and existing == "refuse":
        raise ParameterError(
            f"{source}: muscle tendons also have other actuators, which would pull beside the "
            f"converted muscles: " + "; ".join(f"{t}: {', '.join(a)}" for t, a in others.items())
            + "; pass existing='replace' to delete them")
    drivers = tendon_actuators(spec)

    converted: list[ConvertedMuscle] = []
    for i in muscle_ids:
        t = int(m.actuator_trnid[i, 0])
        g = m.actuator_gainprm[i]
        (r0, r1), (l0, l1) = g[0:2], m.actuator_lengthrange[i]
        force, scale, acc0 = float(g[2]), float(g[3]), float(m.actuator_acc0[i])
        f0 = force if force > 0 else scale / acc0
        L0 = (l1 - l0) / (r1 - r0)
        name = m.actuator(i).name or m.tendon(t).name
        mj = {"force": force, "scale": scale, "acc0": acc0, "f0": float(f0),
              "range": (float(r0), float(r1)), "lengthrange": (float(l0), float(l1)),
              "L0": float(L0), "LT": float(l0 - r0 * L0), "lmin": float(g[4]),
              "lmax": float(g[5]), "vmax": float(g[6]), "fpmax": float(g[7]),
              "fvmax": float(g[8]), "dynprm": tuple(float(x) for x in m.actuator_dynprm[i, :3]),
              "gainprm": tuple(float(x) for x in g[:9])}
        if not (np.isfinite(f0) and f0 > 0 and l1 > l0 and r1 > r0):
            raise ParameterError(f"{source}: muscle {name!r}: cannot convert force {f0!r}, "
                                 f"lengthrange ({l0!r}, {l1!r}), range ({r0!r}, {r1!r})")
        params, fallback, notes = _rule(name, mj)
        converted.append(ConvertedMuscle(name, m.tendon(t).name, i, params, mj, fallback,
                                         tuple(notes)))

    removed = [acts[k].name or f"actuator #{k + 1}" for k in sorted(set(muscle_ids) | set(other_ids))]
    for k in sorted(set(muscle_ids) | set(other_ids)):
        spec.delete(acts[k])
    passive = {m.tendon(t).name: _passive_reason(m, t, drivers.get(m.tendon(t).name, []))
               for t in range(m.ntendon) if t not in by_tendon}
    return Conversion(spec, source, converted, passive, removed, m)
