"""OpenSim ``.osim`` models -> an MJCF file and a muscle table (docs/interop.md §3).

OpenSim's own Python package (``pip install opensim``, the ``bench`` extra) reads the model and
evaluates it; nothing of the ``.osim`` XML is parsed here. Missing mesh files never matter:
meshes are not converted (the bodies get no visual geometry beyond the wrap objects).

How each part is represented in MuJoCo:

- **gravity**: OpenSim's (``-y`` in its models; MuJoCo's own default is ``-z``);
- **bodies**: one MuJoCo body per OpenSim body, with its mass, centre of mass and inertia; the
  body's pose in its parent is OpenSim's with every coordinate at zero (so MuJoCo's
  ``qpos = 0`` is OpenSim's all-zero pose);
- **joints**: a weld joint is no joint. Each axis of a custom joint (a pin joint is one)
  whose function depends on a coordinate becomes a MuJoCo ``hinge`` (rotation) or ``slide``
  (translation) on that axis, at the joint's child frame. A linear function of slope 1 or -1
  of an independent coordinate makes the coordinate's own MuJoCo joint (same name, same
  range, sign folded into the axis). Any other function (the knee's translations, splines of
  the knee angle; the patella's rotation), and any coordinate coupled to another by a
  ``CoordinateCouplerConstraint``, makes a **coupled joint** named ``<coordinate>:<axis>``:
  a MuJoCo joint equality constraint holds it at a quartic polynomial of the independent
  coordinate's joint, fitted to OpenSim's function over the coordinate's range (the fit's
  largest error is in :attr:`OsimImport.notes`). :meth:`OsimImport.qpos` sets every joint,
  coupled ones included, exactly from OpenSim's functions;
- **coordinate ranges**: the joints' ``range`` (limited where OpenSim clamps); default values
  as the keyframe ``default``;
- **muscles**: a MuJoCo spatial tendon per muscle through a site per path point. Fixed points
  are sites. A conditional point (present while a coordinate is in a range) is kept as a
  fixed site if it is active over at least half of its coordinate's range, else dropped. A
  moving point (its location a function of coordinates) is a fixed site at its location in
  the default pose. Both choices are reported per muscle and their effect is measured
  (:func:`path_fidelity`). Such a muscle, and one whose tendon misses OpenSim's path
  (:data:`TENDON_TOL_MM`), gets a **function path** instead: its length a piecewise polynomial
  of the coordinates it spans, fitted to OpenSim's lengths and moment arms
  (:mod:`myotendon.interop.osim_fit`; :attr:`OsimImport.function_paths`, written as
  ``NAME_paths.json``; the tendon stays as a drawing of the path);
- **wrap objects**: a cylinder is a MuJoCo wrapping cylinder (same radius; MuJoCo's is
  infinitely long), a sphere a wrapping sphere, an ellipsoid a wrapping sphere of its smallest
  radius (MuJoCo wraps over spheres and cylinders only; on arm26 the smallest radius gave
  smaller length errors than the mean or the largest). The quadrant (``+x``,
  ``-y``, ...) becomes a MuJoCo side site just outside the surface in that direction. The wrap
  goes on the path segment that passes closest to the object in the default pose (MuJoCo fixes
  the segment; OpenSim picks it per pose); a second wrap on the same segment is dropped and
  reported;
- **muscle parameters**: ``f_max`` = max isometric force x cos(pennation at optimum),
  ``l_opt`` = optimal fibre length x cos(pennation at optimum): our muscles have no pennation,
  so the fibre is taken as it lies along the tendon at its optimum; ``l_slack`` = tendon
  slack length; ``v_max`` = max contraction velocity [l_opt/s]; ``eps_ref`` = the tendon strain
  at max isometric force where the muscle model has it (Thelen 2003: ``FmaxTendonStrain``,
  Millard 2012: its tendon curve's strain at one normalized force), else ours (0.04);
  activation and deactivation time constants where the model has them.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.files import atomic_write

__all__ = ["OUTLIER_MM", "OsimImport", "PATH_KINDS", "PathFidelity", "TENDON_TOL_MM", "import_osim",
           "path_fidelity"]


def _opensim():
    try:
        import opensim
    except ImportError:
        raise ParameterError("reading .osim files needs OpenSim's Python package: pip install "
                             "opensim (the 'bench' extra of myotendon)") from None
    return opensim


def _vec(v) -> NDArray[np.float64]:
    return np.array([v.get(i) for i in range(3)], dtype=np.float64)


def _quat(R) -> NDArray[np.float64]:
    q = R.convertRotationToQuaternion()
    return np.array([q.get(i) for i in range(4)], dtype=np.float64)


def _mat(R) -> NDArray[np.float64]:
    return np.array([[R.get(i, j) for j in range(3)] for i in range(3)], dtype=np.float64)


def _fmt(a) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(a))


def _mat_to_quat(m: NDArray[np.float64]) -> NDArray[np.float64]:
    import mujoco
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m).ravel())
    return q


@dataclass
class _Joint:
    name: str          # MuJoCo joint name
    kind: str          # "hinge" or "slide"
    body: str
    axis: NDArray[np.float64]  # in the MuJoCo body frame
    pos: NDArray[np.float64]
    function: Any      # OpenSim Function of the coordinate
    coordinate: str    # OpenSim coordinate the function reads
    value0: float      # function value at the all-zero pose
    primary: bool      # the coordinate's own joint (value = coordinate)
    sign: float = 1.0


@dataclass
class OsimImport:
    """An OpenSim model converted to MuJoCo: :attr:`xml` (MJCF text), :meth:`table_dict` (muscle
    table), :attr:`notes` (everything approximated, per muscle or joint), and what
    :func:`path_fidelity` needs to evaluate both models at the same pose."""

    source: str
    xml: str
    muscles: list[dict[str, Any]]
    notes: dict[str, list[str]]
    coordinates: list[str]             # independent OpenSim coordinates (MuJoCo joints)
    ranges: dict[str, tuple[float, float]]
    defaults: dict[str, float]
    wraps: dict[str, bool]             # muscle -> has wrap objects in OpenSim
    joints: list[_Joint] = field(repr=False, default_factory=list)
    couplers: dict[str, tuple[str, Any]] = field(repr=False, default_factory=dict)
    osim_model: Any = field(repr=False, default=None)
    credits: str = ""
    function_paths: dict[str, Any] = field(default_factory=dict)
    """Muscle -> its :class:`~myotendon.paths.function.PolynomialPath`, for the muscles whose
    path is a function of the coordinates (fitted to OpenSim's, :mod:`.osim_fit`); the others
    run on their MuJoCo tendons."""
    tendon_fidelity: Any = field(repr=False, default=None)
    _state: Any = field(repr=False, default=None)

    @property
    def opensim(self):
        """OpenSim's Python module."""
        return _opensim()

    def osim_state(self):
        """An OpenSim state of :attr:`osim_model` (one, reused)."""
        if self._state is None:
            self._state = self.osim_model.initSystem()
        return self._state

    def reload_osim_model(self) -> None:
        """Read :attr:`osim_model` anew from :attr:`source` (and drop the reused state): once
        OpenSim's wrapping has failed at a pose, the model can stay failed at later ones."""
        osim = _opensim()
        self.osim_model = osim.Model(self.source)
        self.osim_model.initSystem()
        self._state = None

    def sweepable_coordinates(self) -> tuple[str, ...]:
        """The independent coordinates but the root's translations (which move every path
        point alike)."""
        return tuple(c for c in self.coordinates if not _is_free_translation(self, c))

    def table_dict(self) -> dict[str, Any]:
        """The muscle table (docs/muscle-tables.md) of the imported model."""
        return {"model": Path(self.source).name,
                "source": "imported from OpenSim by myotendon.interop.osim (docs/interop.md)",
                "muscle": [dict(m) for m in self.muscles]}

    def coordinate_values(self, independent: dict[str, float]) -> dict[str, float]:
        """Every OpenSim coordinate's value, coupled ones through their constraint's function,
        from the independent coordinates (missing ones at their defaults)."""
        osim = _opensim()
        values = {c: float(independent.get(c, self.defaults[c])) for c in self.coordinates}
        for dep, (indep, fn) in self.couplers.items():
            values[dep] = fn.calcValue(osim.Vector([values[indep]]))
        return values

    def qpos(self, independent: dict[str, float]) -> NDArray[np.float64]:
        """MuJoCo's ``qpos`` (one entry per joint, in :attr:`joints` order) at OpenSim's pose
        given by ``independent`` coordinates, coupled joints set exactly by their functions."""
        osim = _opensim()
        values = self.coordinate_values(independent)
        return np.array([j.function.calcValue(osim.Vector([values[j.coordinate]])) - j.value0
                         for j in self.joints]) * np.array([j.sign for j in self.joints])

    def write(self, folder: str | os.PathLike[str], stem: str | None = None) -> tuple[Path, ...]:
        """Write ``<stem>.xml``, ``<stem>_muscles.toml`` and, when some muscles have function
        paths, ``<stem>_paths.json`` into ``folder`` (atomically); load them with
        :func:`myotendon.interop.osim_model.load_osim`."""
        from myotendon.interop.mjmuscles import _toml_str
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        stem = stem or Path(self.source).stem
        xml_path, toml_path = folder / f"{stem}.xml", folder / f"{stem}_muscles.toml"
        atomic_write(xml_path, self.xml)
        lines = [f"# Muscle table of {xml_path.name}, imported from {Path(self.source).name} "
                 f"by myotendon.interop.osim", "# (how: docs/interop.md). " + self.credits,
                 f"model = {_toml_str(xml_path.name)}",
                 f"source = {_toml_str(self.table_dict()['source'])}"]
        for m in self.muscles:
            lines += ["", "[[muscle]]"]
            lines += [f"# {n}" for n in self.notes.get(m["name"], [])]
            for k, v in m.items():
                lines.append(f"{k} = {_toml_str(v) if isinstance(v, str) else repr(float(v))}")
        atomic_write(toml_path, "\n".join(lines) + "\n")
        if not self.function_paths:
            return xml_path, toml_path
        from myotendon.interop.osim_model import write_paths
        return xml_path, toml_path, write_paths(folder / f"{stem}_paths.json",
                                                self.function_paths, Path(self.source).name)

    def load(self):
        """This import as an :class:`~myotendon.interop.osim_model.OsimModel` (MuJoCo model,
        muscle table and function paths), without writing files."""
        import mujoco

        from myotendon.interop.osim_model import OsimModel
        from myotendon.mujoco.model import load_spec
        from myotendon.mujoco.table import table_from_dict
        base = load_spec(mujoco.MjSpec.from_string(self.xml),
                         table_from_dict(self.table_dict(), Path(self.source).name), self.source)
        return OsimModel(base, self.function_paths)


def _param(mu, osim) -> tuple[dict[str, float], list[str]]:
    notes = []
    alpha = float(mu.getPennationAngleAtOptimalFiberLength())
    c = math.cos(alpha)
    p = {"f_max": float(mu.getMaxIsometricForce()) * c,
         "l_opt": float(mu.getOptimalFiberLength()) * c,
         "l_slack": float(mu.getTendonSlackLength()),
         "v_max": float(mu.getMaxContractionVelocity())}
    if alpha > 0:
        notes.append(f"pennation {math.degrees(alpha):.3g} deg at optimum: f_max and l_opt "
                     f"taken along the tendon (x cos = {c:.4f})")
    th = osim.Thelen2003Muscle.safeDownCast(mu)
    mi = osim.Millard2012EquilibriumMuscle.safeDownCast(mu)
    if th is not None:
        p["eps_ref"] = float(th.get_FmaxTendonStrain())
        p["tau"] = float(th.get_activation_time_constant())
        p["tau_deact"] = float(th.get_deactivation_time_constant())
    elif mi is not None:
        p["eps_ref"] = float(mi.getTendonForceLengthCurve().get_strain_at_one_norm_force())
        p["tau"] = float(mi.get_activation_time_constant())
        p["tau_deact"] = float(mi.get_deactivation_time_constant())
    else:
        notes.append(f"{mu.getConcreteClassName()}: tendon strain and time constants are ours")
    return p, notes


def _zero_state(model, osim):
    state = model.initSystem()
    for c in model.getCoordinateSet():
        c.setValue(state, 0.0, False)
    model.realizePosition(state)
    return state


def _default_state(model):
    state = model.initSystem()
    model.realizePosition(state)
    return state


PATH_KINDS = ("auto", "tendons", "functions")
"""How :func:`import_osim` represents the muscle paths: ``"auto"`` a MuJoCo tendon where it
matches OpenSim's path (:data:`TENDON_TOL_MM`), else a function path; ``"tendons"`` every muscle
on its MuJoCo tendon; ``"functions"`` every muscle on a function path."""

TENDON_TOL_MM = (0.5, 1.0)
"""With ``paths="auto"``, a muscle keeps its MuJoCo tendon when it has neither conditional nor
moving points and the tendon's largest length and moment-arm differences from OpenSim's over
the fidelity sweep (7 points a coordinate) are within these [mm]."""


def import_osim(path: str | os.PathLike[str], paths: str = "auto",
                progress: bool = False) -> OsimImport:
    """Read ``path`` with OpenSim and convert it (see the module docstring); ``paths`` one of
    :data:`PATH_KINDS` (docs/interop.md §3); ``progress`` shows the fits' progress."""
    if paths not in PATH_KINDS:
        raise ParameterError(f"paths must be one of {list(PATH_KINDS)}, got {paths!r}")
    osim = _opensim()
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"cannot read OpenSim model {str(path)!r}: no such file")
    try:
        osim.Logger.setLevelString("error")
    except AttributeError:
        pass
    try:
        model = osim.Model(str(path))
        model.initSystem()
    except RuntimeError as e:
        raise ParameterError(f"{path}: OpenSim cannot read it: {e}") from None
    notes: dict[str, list[str]] = {}
    zero = _zero_state(model, osim)
    ground = model.getGround()

    couplers: dict[str, tuple[str, Any]] = {}
    for k in range(model.getConstraintSet().getSize()):
        con = model.getConstraintSet().get(k)
        cc = osim.CoordinateCouplerConstraint.safeDownCast(con)
        if cc is None:
            notes.setdefault("model", []).append(
                f"constraint {con.getName()} ({con.getConcreteClassName()}) not converted")
            continue
        indep = cc.getIndependentCoordinateNames()
        if indep.getSize() != 1:
            raise ParameterError(f"{path}: coupler {cc.getName()} has {indep.getSize()} "
                                 f"independent coordinates; one is supported")
        couplers[cc.getDependentCoordinateName()] = (indep.get(0), cc.getFunction().clone())

    coords = [c for c in model.getCoordinateSet()]
    independent = [c.getName() for c in coords if c.getName() not in couplers]
    ranges = {c.getName(): (float(c.getRangeMin()), float(c.getRangeMax())) for c in coords}
    defaults = {c.getName(): float(c.getDefaultValue()) for c in coords}
    clamped = {c.getName(): bool(c.get_clamped()) for c in coords}

    # --- bodies and joints ---------------------------------------------------------------
    root = ET.Element("mujoco", model=path.stem)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", balanceinertia="true")
    ET.SubElement(root, "option", timestep="0.001", integrator="implicitfast",
                  gravity=_fmt(_vec(model.getGravity())))
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", rgba="0.8 0.8 0.75 0.4")
    ET.SubElement(default, "site", size="0.003", rgba="0.8 0.2 0.2 1")
    world = ET.SubElement(root, "worldbody")
    elements: dict[str, ET.Element] = {ground.getName(): world}
    joints: list[_Joint] = []
    primary: dict[str, _Joint] = {}
    pending = [j for j in model.getJointSet()]
    frames_done = {ground.getName()}
    while pending:
        progressed = False
        for joint in list(pending):
            parent = joint.getParentFrame().findBaseFrame().getName()
            child_frame = joint.getChildFrame()
            child = child_frame.findBaseFrame().getName()
            if parent not in frames_done:
                continue
            progressed = True
            pending.remove(joint)
            frames_done.add(child)
            body = osim.Body.safeDownCast(model.getComponent(child_frame.findBaseFrame()
                                                             .getAbsolutePathString()))
            X = body.findTransformBetween(zero, joint.getParentFrame().findBaseFrame())
            el = ET.SubElement(elements[parent], "body", name=child, pos=_fmt(_vec(X.p())),
                               quat=_fmt(_quat(X.R())))
            elements[child] = el
            inertia = body.getInertia()
            mom, prod = _vec(inertia.getMoments()), _vec(inertia.getProducts())
            mass = max(float(body.getMass()), 1e-6)
            full = [*mom, *prod]
            if float(body.getMass()) <= 0:
                notes.setdefault("model", []).append(f"body {child} has no mass: given 1e-6 kg")
                full = [1e-9, 1e-9, 1e-9, 0, 0, 0]
            ET.SubElement(el, "inertial", pos=_fmt(_vec(body.getMassCenter())), mass=f"{mass:.9g}",
                          fullinertia=_fmt(np.maximum(full, [1e-9] * 3 + [-np.inf] * 3)))
            joints_here = _joint_axes(joint, body, zero, osim, couplers, path)
            for j in joints_here:
                jel = ET.SubElement(el, "joint", name=j.name, type=j.kind, axis=_fmt(j.axis),
                                    pos=_fmt(j.pos))
                coord = j.coordinate
                if j.primary:
                    lo, hi = ranges[coord]
                    jel.set("range", _fmt([lo, hi]))
                    jel.set("limited", "true" if clamped[coord] else "false")
                    primary[coord] = j
                else:
                    jel.set("limited", "false")
                joints.append(j)
        if not progressed:
            raise ParameterError(f"{path}: joints do not form a tree from ground: "
                                 f"{[j.getName() for j in pending]}")

    # coupled joints: equality constraints, quartic in the independent coordinate's joint
    equality = ET.SubElement(root, "equality")
    values_of = _coupled_values(couplers, osim)
    for j in joints:
        if j.primary:
            continue
        indep = couplers[j.coordinate][0] if j.coordinate in couplers else j.coordinate
        if indep not in primary:
            raise ParameterError(f"{path}: joint axis {j.name} depends on {indep}, which has "
                                 f"no joint of its own")
        lo, hi = ranges[indep]
        x = np.linspace(lo, hi, 101)
        y = np.array([j.sign * (j.function.calcValue(osim.Vector([values_of(j.coordinate, xi)]))
                                - j.value0) for xi in x])
        xj = primary[indep].sign * x
        coef = np.polynomial.polynomial.polyfit(xj, y, 4)
        err = float(np.max(np.abs(np.polynomial.polynomial.polyval(xj, coef) - y)))
        ET.SubElement(equality, "joint", joint1=j.name, joint2=primary[indep].name,
                      polycoef=_fmt(coef))
        unit = "rad" if j.kind == "hinge" else "m"
        notes.setdefault("joints", []).append(
            f"{j.name}: {j.kind} coupled to {primary[indep].name} by a quartic (MuJoCo joint "
            f"equality), largest fit error {err:.2g} {unit} over {lo:.3g}..{hi:.3g}")
    if not len(equality):
        root.remove(equality)

    # --- muscles: paths, wraps, parameters -----------------------------------------------
    default_state = _default_state(model)
    tendon_el = ET.SubElement(root, "tendon")
    wrap_geoms: dict[str, tuple[str, NDArray, float]] = {}
    muscles: list[dict[str, Any]] = []
    wraps: dict[str, bool] = {}
    for mu in model.getMuscles():
        name = mu.getName()
        mnotes: list[str] = []
        gp = mu.getGeometryPath()
        ps = gp.getPathPointSet()
        points: list[tuple[str, NDArray]] = []
        for i in range(ps.getSize()):
            pp = ps.get(i)
            bname = pp.getParentFrame().findBaseFrame().getName()
            cond = osim.ConditionalPathPoint.safeDownCast(pp)
            mov = osim.MovingPathPoint.safeDownCast(pp)
            X = pp.getParentFrame().findTransformInBaseFrame()
            if cond is not None:
                cname = cond.getCoordinate().getName()
                lo, hi = ranges[cname]
                a, b = max(cond.get_range(0), lo), min(cond.get_range(1), hi)
                share = max(0.0, b - a) / (hi - lo)
                keep = share >= 0.5
                mnotes.append(f"conditional point {pp.getName()} (active for {cname} in "
                              f"{cond.get_range(0):.3g}..{cond.get_range(1):.3g}, "
                              f"{100 * share:.0f} % of its range): "
                              + ("kept as a fixed site" if keep else "dropped"))
                if not keep:
                    continue
                loc = _vec(pp.getLocation(zero))
            elif mov is not None:
                loc = _vec(pp.getLocation(default_state))
                mnotes.append(f"moving point {pp.getName()}: a fixed site at its location in "
                              f"the default pose")
            else:
                loc = _vec(pp.getLocation(zero))
            loc = _vec(X.p()) + _mat(X.R()) @ loc
            points.append((bname, loc))
        sites = []
        for k, (bname, loc) in enumerate(points):
            sname = f"{name}-P{k + 1}"
            ET.SubElement(elements[bname], "site", name=sname, pos=_fmt(loc))
            sites.append(sname)
        # wraps
        ws = gp.getWrapSet()
        wraps[name] = ws.getSize() > 0
        on_segment: dict[int, str] = {}
        for k in range(ws.getSize()):
            pw = ws.get(k)
            wname = pw.getWrapObjectName()
            wo = _find_wrap(model, wname, osim)
            if wo is None:
                mnotes.append(f"wrap object {wname} not found: ignored")
                continue
            geom_name, side = _wrap_geom(wo, elements, wrap_geoms, osim, mnotes)
            seg = _closest_segment(model, default_state, points, wo, elements, osim, pw)
            if seg is None:
                continue
            if seg in on_segment:
                mnotes.append(f"wrap {wname}: same segment as {on_segment[seg][0]}; dropped "
                              f"(MuJoCo takes one wrap between two sites)")
                continue
            on_segment[seg] = (geom_name, side)
        sp = ET.SubElement(tendon_el, "spatial", name=name, width="0.002")
        for k, s in enumerate(sites):
            ET.SubElement(sp, "site", site=s)
            if k in on_segment:
                g, side = on_segment[k]
                attrs = {"geom": g}
                if side:
                    attrs["sidesite"] = side
                ET.SubElement(sp, "geom", **attrs)
        params, pnotes = _param(mu, osim)
        mnotes += pnotes
        muscles.append({"tendon": name, "name": name, **params})
        notes[name] = mnotes

    # keyframe: OpenSim's default pose
    imp = OsimImport(str(path), "", muscles, notes, independent, ranges, defaults, wraps,
                     joints, couplers, model, _credits(model))
    keys = ET.SubElement(root, "keyframe")
    ET.SubElement(keys, "key", name="default", qpos=_fmt(imp.qpos({})))
    ET.indent(root)
    header = (f"<!-- Imported from {path.name} by myotendon.interop.osim (docs/interop.md).\n"
              f"     {imp.credits} -->\n")
    imp.xml = header + ET.tostring(root, encoding="unicode") + "\n"
    if paths != "tendons":
        _fit_functions(imp, paths, progress)
    return imp


def _fit_functions(imp: OsimImport, paths: str, progress: bool) -> None:
    from tqdm import tqdm

    from myotendon.interop.osim_fit import fit_function_path

    names = [m["name"] for m in imp.muscles]
    if paths == "functions":
        chosen = names
    else:
        fid = path_fidelity(imp, n=7, functions=False)
        imp.tendon_fidelity = fid
        structural = {nm for nm in names
                      if any(("conditional point" in x or "moving point" in x)
                             for x in imp.notes.get(nm, []))}
        chosen = [nm for i, nm in enumerate(names)
                  if nm in structural or fid.max_length_mm[i] > TENDON_TOL_MM[0]
                  or fid.max_arm_mm[i] > TENDON_TOL_MM[1]]
    for nm in tqdm(chosen, desc="fitting function paths", disable=not progress):
        fp = fit_function_path(imp, nm)
        imp.function_paths[nm] = fp
        fit = fp.fit
        imp.notes.setdefault(nm, []).append(
            f"function path over {', '.join(fp.coordinates)} (degree {fp.degree}, "
            f"{fp.coef.shape[0]} cells, {fit['samples']} OpenSim samples, largest residual "
            f"{1e3 * fit['max_length_residual_m']:.3g} mm in length, "
            f"{1e3 * fit['max_slope_residual_m']:.3g} mm in moment arm"
            + (f", {fit['outliers_left_out']} OpenSim outliers left out"
               if fit.get("outliers_left_out") else "") + ")")


def _credits(model) -> str:
    parts = []
    for getter in ("get_credits", "get_publications"):
        try:
            text = getattr(model, getter)().strip()
        except (AttributeError, RuntimeError):
            text = ""
        if text:
            parts.append(text.replace("--", "-"))
    return " ".join(parts)


def _coupled_values(couplers, osim):
    def value(coordinate: str, x: float) -> float:
        if coordinate in couplers:
            return couplers[coordinate][1].calcValue(osim.Vector([x]))
        return x
    return value


def _joint_axes(joint, body, zero, osim, couplers, path) -> list[_Joint]:
    """MuJoCo joints of one OpenSim joint, axes in the child body's frame."""
    cls = joint.getConcreteClassName()
    if cls == "WeldJoint":
        return []
    child = joint.getChildFrame()
    Xbc = child.findTransformInBaseFrame()            # child frame in the child body
    R_bm = _mat(Xbc.R())
    Xmf = joint.getParentFrame().findTransformBetween(zero, child)   # parent frame in child frame
    R_mf = _mat(Xmf.R())
    pos = _vec(Xbc.p())
    out: list[_Joint] = []
    if cls == "CustomJoint":
        st = osim.CustomJoint.safeDownCast(joint).getSpatialTransform()
        axes = [st.getTransformAxis(k) for k in range(6)]
    elif cls in ("PinJoint", "SliderJoint"):
        axes = None
    else:
        raise ParameterError(f"{path}: joint {joint.getName()} is a {cls}; supported: "
                             f"WeldJoint, PinJoint, SliderJoint, CustomJoint")
    if axes is None:
        c = joint.get_coordinates(0)
        kind = "hinge" if cls == "PinJoint" else "slide"
        axis_f = np.array([0.0, 0.0, 1.0]) if cls == "PinJoint" else np.array([1.0, 0.0, 0.0])
        fn = osim.LinearFunction(1.0, 0.0)
        return [_Joint(c.getName(), kind, body.getName(), R_bm @ R_mf @ axis_f, pos, fn,
                       c.getName(), 0.0, c.getName() not in couplers)]
    # OpenSim translates in the parent frame, then rotates (X = T R): MuJoCo applies a body's
    # joints in order, so its slides come first
    for k in (3, 4, 5, 0, 1, 2):
        ta = axes[k]
        names = ta.getCoordinateNamesInArray()
        if names.getSize() == 0:
            continue
        if names.getSize() > 1:
            raise ParameterError(f"{path}: joint {joint.getName()} axis {k} depends on "
                                 f"{names.getSize()} coordinates; one is supported")
        cname = names.get(0)
        fn = ta.get_function().clone()
        v0 = fn.calcValue(osim.Vector([0.0]))
        axis_f = _vec(ta.getAxis())
        axis_f = axis_f / np.linalg.norm(axis_f)
        kind = "hinge" if k < 3 else "slide"
        lin = osim.LinearFunction.safeDownCast(fn)
        slope = float(lin.getSlope()) if lin is not None else None
        is_primary = (lin is not None and abs(abs(slope) - 1.0) < 1e-12
                      and abs(float(lin.getIntercept())) < 1e-15 and cname not in couplers)
        axis_b = R_bm @ R_mf @ axis_f
        if is_primary:
            out.append(_Joint(cname, kind, body.getName(), axis_b * slope, pos, fn, cname, v0,
                              True, 1.0))
            out[-1].sign = 1.0  # the slope's sign is in the axis; qpos = coordinate
            out[-1].function = osim.LinearFunction(1.0, 0.0)
            out[-1].value0 = 0.0
        else:
            out.append(_Joint(f"{cname}:{'rx ry rz tx ty tz'.split()[k]}", kind, body.getName(),
                              axis_b, pos, fn, cname, v0, False, 1.0))
    return out


def _find_wrap(model, name: str, osim):
    for body in model.getBodySet():
        ws = body.getWrapObjectSet()
        for i in range(ws.getSize()):
            if ws.get(i).getName() == name:
                return ws.get(i)
    ws = model.getGround().getWrapObjectSet()
    for i in range(ws.getSize()):
        if ws.get(i).getName() == name:
            return ws.get(i)
    return None


def _wrap_frame(wo, osim) -> tuple[NDArray, NDArray]:
    r = _vec(wo.get_xyz_body_rotation())
    R = osim.Rotation(osim.BodyRotationSequence, r[0], osim.CoordinateAxis(0), r[1],
                      osim.CoordinateAxis(1), r[2], osim.CoordinateAxis(2))
    return _vec(wo.get_translation()), _mat(R)


def _wrap_geom(wo, elements, done, osim, mnotes) -> tuple[str, str]:
    """The MuJoCo geom (and side site) of an OpenSim wrap object, made once."""
    name = wo.getName()
    body = wo.getFrame().findBaseFrame().getName()
    if name in done:
        return done[name][0], done[name][1]
    p, R = _wrap_frame(wo, osim)
    cyl = osim.WrapCylinder.safeDownCast(wo)
    sph = osim.WrapSphere.safeDownCast(wo)
    ell = osim.WrapEllipsoid.safeDownCast(wo)
    attrs = {"name": name, "pos": _fmt(p), "quat": _fmt(_mat_to_quat(R))}
    if cyl is not None:
        radius = float(cyl.get_radius())
        attrs.update(type="cylinder", size=_fmt([radius, 0.5 * float(cyl.get_length())]))
    elif sph is not None:
        radius = float(sph.get_radius())
        attrs.update(type="sphere", size=_fmt([radius]))
    elif ell is not None:
        dims = _vec(ell.get_dimensions())
        radius = float(np.min(dims))
        attrs.update(type="sphere", size=_fmt([radius]))
        mnotes.append(f"wrap ellipsoid {name} (radii {_fmt(dims)} m): a sphere of radius "
                      f"{radius:.4g} m")
    else:
        raise ParameterError(f"wrap object {name} is a {wo.getConcreteClassName()}; supported: "
                             f"WrapCylinder, WrapSphere, WrapEllipsoid")
    ET.SubElement(elements[body], "geom", **attrs)
    quadrant = wo.get_quadrant().strip().lower()
    side = ""
    if quadrant not in ("", "all"):
        sign = -1.0 if quadrant.startswith("-") else 1.0
        axis = "xyz".index(quadrant[-1])
        side = f"{name}-side"
        ET.SubElement(elements[body], "site", name=side,
                      pos=_fmt(p + R[:, axis] * sign * 1.5 * radius))
    done[name] = (name, side, radius)
    return name, side


def _closest_segment(model, state, points, wo, elements, osim, pw) -> int | None:
    """Index of the first point of the segment passing closest to the wrap object's centre in
    the default pose (or the segment given by the path wrap's range)."""
    rng = (pw.get_range(0), pw.get_range(1))
    ground = model.getGround()
    world = []
    for bname, loc in points:
        frame = ground if bname == ground.getName() else model.getBodySet().get(bname)
        world.append(_vec(frame.findStationLocationInGround(state, osim.Vec3(*loc))))
    wbody = wo.getFrame().findBaseFrame()
    centre = _vec(wbody.findStationLocationInGround(state, osim.Vec3(*_wrap_frame(wo, osim)[0])))
    candidates = range(len(points) - 1)
    if rng[0] > 0 and rng[1] > 0:
        candidates = range(max(0, rng[0] - 1), min(len(points) - 1, rng[1] - 1))
    best, best_d = None, np.inf
    for k in candidates:
        a, b = world[k], world[k + 1]
        t = np.clip(np.dot(centre - a, b - a) / max(np.dot(b - a, b - a), 1e-18), 0.0, 1.0)
        d = float(np.linalg.norm(a + t * (b - a) - centre))
        if d < best_d:
            best, best_d = k, d
    return best


# --- fidelity against OpenSim --------------------------------------------------------------


@dataclass(frozen=True)
class PathFidelity:
    """Lengths and moment arms of the imported paths against OpenSim's: per muscle the largest
    and RMS absolute length difference [mm] and moment-arm difference [mm] over every sweep
    (each coordinate over its range, the others at a few poses); ``wraps``: the path has wrap
    objects in OpenSim; ``kinds``: ``"tendon"`` (a MuJoCo spatial tendon) or ``"function"``
    (:attr:`OsimImport.function_paths`); ``osim_outliers``: poses left out because OpenSim's
    own length there is an isolated outlier (:data:`OUTLIER_MM`)."""

    names: tuple[str, ...]
    wraps: tuple[bool, ...]
    max_length_mm: NDArray[np.float64]
    rms_length_mm: NDArray[np.float64]
    max_arm_mm: NDArray[np.float64]
    rms_arm_mm: NDArray[np.float64]
    n_poses: int
    kinds: tuple[str, ...] = ()
    osim_outliers: NDArray[np.int64] | None = None

    def table(self) -> dict[str, NDArray]:
        out = {"muscle": np.array(self.names), "wraps": np.array(self.wraps)}
        if self.kinds:
            out["path"] = np.array(self.kinds)
        out.update({"max_length_mm": self.max_length_mm, "rms_length_mm": self.rms_length_mm,
                    "max_moment_arm_mm": self.max_arm_mm, "rms_moment_arm_mm": self.rms_arm_mm})
        if self.osim_outliers is not None:
            out["opensim_outliers"] = self.osim_outliers
        return out


OUTLIER_MM = 1.0
"""A pose is an outlier of OpenSim's own path when OpenSim's length there differs by more than
this [mm] from the mean of its lengths a hair to either side along the swept coordinate
(1e-4 of its range), while those two agree within half of it: OpenSim's wrapping now and then
returns such isolated lengths (arm26's BIClong). Such poses are left out of the fidelity of that
muscle, and counted."""


def _sweep_poses(imp: OsimImport, n: int, others: tuple[float, ...]):
    """(coordinate swept, independent values) over each coordinate's range; the others at
    their defaults and at fractions ``others`` of their ranges."""
    poses = []
    swept = [c for c in imp.coordinates if not _is_free_translation(imp, c)]
    for c in swept:
        lo, hi = imp.ranges[c]
        backgrounds = [dict(imp.defaults)]
        for f in others:
            backgrounds.append({o: (imp.ranges[o][0] + f * (imp.ranges[o][1] - imp.ranges[o][0])
                                    if o in swept else imp.defaults[o]) for o in imp.coordinates})
        for bg in backgrounds:
            for x in np.linspace(lo, hi, n):
                pose = {k: bg[k] for k in imp.coordinates}
                pose[c] = float(x)
                poses.append((c, pose))
    return poses


def _is_free_translation(imp: OsimImport, c: str) -> bool:
    # the root's translations move every path point alike: lengths do not depend on them
    return any(j.coordinate == c and j.kind == "slide" and j.primary for j in imp.joints) and \
        not any(j.coordinate == c and j.kind == "hinge" for j in imp.joints)


def path_fidelity(imp: OsimImport, mj_model=None, n: int = 11,
                  others: tuple[float, ...] = (0.25, 0.75), h: float = 1e-5, *,
                  functions: bool = True) -> PathFidelity:
    """Compare the imported paths' lengths and moment arms with OpenSim's (``getLength``,
    ``computeMomentArm``) on the poses of each coordinate's sweep (``n`` points over its range,
    the other coordinates at their defaults and at the fractions ``others`` of their ranges).

    A muscle on a MuJoCo tendon: MuJoCo's ``ten_length`` and ``-dL/dq`` by central differences
    (step ``h``) through the coupled joints; a muscle with a function path (and ``functions``):
    the function and its analytic ``-dl/dq``. Poses where OpenSim's own length is an isolated
    outlier (:data:`OUTLIER_MM`) are left out of that muscle's numbers and counted."""
    import mujoco

    osim = _opensim()
    if mj_model is None:
        mj_model = mujoco.MjModel.from_xml_string(imp.xml)
    d = mujoco.MjData(mj_model)
    model = imp.osim_model
    state = imp.osim_state()
    names = tuple(m["name"] for m in imp.muscles)
    fpaths = imp.function_paths if functions else {}
    tid = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_TENDON, nm) for nm in names]
    jadr = [int(mj_model.jnt_qposadr[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j.name)])
            for j in imp.joints]
    osim_muscles = [model.getMuscles().get(nm) for nm in names]
    coord_set = model.getCoordinateSet()

    def mj_lengths(pose):
        d.qpos[:] = 0.0
        d.qpos[jadr] = imp.qpos(pose)
        mujoco.mj_fwdPosition(mj_model, d)
        return d.ten_length[tid].copy()

    def osim_lengths(pose):
        for k, v in imp.coordinate_values(pose).items():
            coord_set.get(k).setValue(state, v, False)
        model.realizePosition(state)
        return np.array([m.getLength(state) for m in osim_muscles])

    dl, da, outlier = [], [], []
    for c, pose in _sweep_poses(imp, n, others):
        l_os = osim_lengths(pose)
        arm_os = np.array([m.computeMomentArm(state, coord_set.get(c)) for m in osim_muscles])
        l_mj = mj_lengths(pose)
        up, down = dict(pose), dict(pose)
        up[c] += h
        down[c] -= h
        arm_mj = -(mj_lengths(up) - mj_lengths(down)) / (2 * h)
        for i, nm in enumerate(names):
            if nm in fpaths:
                fp = fpaths[nm]
                lf, gf = fp.evaluate([[pose[k] for k in fp.coordinates]])
                l_mj[i] = lf[0]
                arm_mj[i] = -gf[0, fp.coordinates.index(c)] if c in fp.coordinates else 0.0
        err = np.abs(l_mj - l_os) * 1e3
        bad = np.zeros(len(names), dtype=bool)
        if np.any(err > OUTLIER_MM):
            lo, hi = imp.ranges[c]
            a, b = dict(pose), dict(pose)
            a[c] -= 1e-4 * (hi - lo)
            b[c] += 1e-4 * (hi - lo)
            la, lb = osim_lengths(a), osim_lengths(b)
            bad = ((np.abs(l_os - 0.5 * (la + lb)) * 1e3 > OUTLIER_MM)
                   & (np.abs(la - lb) * 1e3 < 0.5 * OUTLIER_MM))
        dl.append(np.where(bad, np.nan, l_mj - l_os))
        da.append(np.where(bad, np.nan, arm_mj - arm_os))
        outlier.append(bad)
    dl, da = np.abs(np.array(dl)) * 1e3, np.abs(np.array(da)) * 1e3
    wraps = tuple(imp.wraps[nm] for nm in names)
    kinds = tuple("function" if nm in fpaths else "tendon" for nm in names)
    return PathFidelity(names, wraps, np.nanmax(dl, axis=0), np.sqrt(np.nanmean(dl ** 2, axis=0)),
                        np.nanmax(da, axis=0), np.sqrt(np.nanmean(da ** 2, axis=0)), len(dl),
                        kinds, np.array(outlier).sum(axis=0))
