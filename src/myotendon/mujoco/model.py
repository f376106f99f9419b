"""Muscles coupled to a MuJoCo model: loading, lengths and moment arms at a pose, simulation.

:func:`load` reads an MJCF file whose tendons are the muscle paths and a muscle table (see
:mod:`myotendon.mujoco.table`), adds one tendon actuator per muscle through MuJoCo's
model-editing API (``mujoco.MjSpec``; the user's file is never written) and returns a
:class:`MusculoskeletalModel`. Each added actuator is a plain force on its tendon
(``<general tendon=... gainprm="1" biasprm="0 0 0" ctrllimited="false" dyntype="none">``,
every field set explicitly so that default classes of the user's file do not leak in); the
muscle sets its control to ``-F_SE`` each step (a tendon actuator's positive force lengthens
the tendon; a muscle pulls). The coupling scheme is described in :mod:`myotendon.mujoco.loop`.

>>> import myotendon.mujoco as mm
>>> model = mm.load_builtin("hanging_mass")
>>> model.names, model.joint_names
(('lifter',), ('lift',))
>>> result = model.simulate(0.2, excitation=0.3)
>>> result.qpos.shape, result.muscles.f_se.shape, result.moment_arms.shape
((201, 1), (201, 1), (201, 1, 1))
>>> bool(result.qpos[-1, 0] > result.qpos[0, 0])  # the muscle lifts the mass
True
"""

from __future__ import annotations

import os
import time
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.checks import count, positive
from myotendon.errors import ParameterError, SimulationFailedWarning, bad
from myotendon.mtu import forces_array
from myotendon.mujoco._compat import set_fields, tendon_jacobian_dense
from myotendon.mujoco.coupled import (
    COUPLED_METHODS,
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    simulate_coupled,
)
from myotendon.mujoco.result import SimulationResult
from myotendon.mujoco.simulator import LOOPS, RunState, Simulator, status_fields
from myotendon.mujoco.stages import TendonPaths
from myotendon.mujoco.table import (
    MuscleTable,
    load_table,
    match_tendons,
    table_from_dict,
)
from myotendon.params import MuscleSet
from myotendon.simulate import n_steps_for
from myotendon.trajectory import Trajectory

__all__ = ["BUILTIN", "EXISTING", "LOOPS", "MusculoskeletalModel", "builtin_paths", "load",
           "load_builtin", "load_spec", "read_spec", "tendon_actuators"]

BUILTIN: dict[str, tuple[str, str]] = {
    "hanging_mass": ("hanging_mass.xml", "hanging_mass_muscles.toml"),
    "planar_arm": ("planar_arm.xml", "planar_arm_muscles.toml"),
    "arm26": ("arm26.xml", "arm26_muscles.toml"),
}
"""Models shipped in ``myotendon/data``: name -> (MJCF file, muscle table)."""

ACTUATOR_PREFIX = "myotendon_"
"""Name prefix of the tendon actuators the loader adds (``myotendon_<muscle>``)."""



def builtin_paths(name: str) -> tuple[Path, Path]:
    """Paths of a shipped model's MJCF file and muscle table (see :data:`BUILTIN`).

    >>> xml, table = builtin_paths("planar_arm")
    >>> xml.name, table.name
    ('planar_arm.xml', 'planar_arm_muscles.toml')
    """
    if name not in BUILTIN:
        raise bad("model", f"one of {sorted(BUILTIN)}", name)
    root = resources.files("myotendon.data")
    xml, table = BUILTIN[name]
    return Path(str(root.joinpath(xml))), Path(str(root.joinpath(table)))


def load_builtin(name: str) -> MusculoskeletalModel:
    """Load a shipped model by name (a key of :data:`BUILTIN`) with its muscle table."""
    xml, table = builtin_paths(name)
    return _with_function_paths(load(xml, muscles=table), xml)


def read_spec(model: str | os.PathLike[str] | mujoco.MjSpec
              ) -> tuple[mujoco.MjSpec, str, Path | None]:
    """The model as an ``MjSpec`` of its own: ``(spec, source, builtin_table)``.

    ``model`` is an MJCF file, an ``mujoco.MjSpec`` (copied: the caller's spec is never
    changed; MuJoCo's ``MjSpec.from_file``/``from_string`` or a package that builds specs, such
    as myo-sim's ``load_spec``, make one) or the name of a built-in model (:data:`BUILTIN`), whose
    muscle table is then returned as ``builtin_table`` (else ``None``). A path that exists wins
    over a built-in name.

    >>> spec, source, table = read_spec("planar_arm")
    >>> Path(source).name, table.name, len(spec.tendons)
    ('planar_arm.xml', 'planar_arm_muscles.toml', 7)
    """
    if isinstance(model, mujoco.MjSpec):
        name = model.modelname or "MjSpec"
        return model.copy(), f"<MjSpec {name!r}>", None
    if not isinstance(model, (str, os.PathLike)):
        raise bad("model", "an MJCF path, a mujoco.MjSpec or a built-in model name",
                  type(model).__name__)
    path = Path(model)
    builtin_table = None
    if not path.is_file() and str(model) in BUILTIN:
        path, builtin_table = builtin_paths(str(model))
    if not path.is_file():
        names = ", ".join(sorted(BUILTIN))
        raise ParameterError(f"cannot read MJCF model {str(path)!r}: no such file (nor a "
                             f"built-in model: {names})")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as e:  # MuJoCo's parser error, with file and line
        raise ParameterError(f"{path}: MuJoCo cannot parse it: {e}") from None
    return spec, str(path), builtin_table


def tendon_actuators(spec: mujoco.MjSpec) -> dict[str, list[str]]:
    """Tendon name -> the names of the actuators of ``spec`` that act on it (unnamed ones as
    ``actuator #k``), for tendons that have any."""
    out: dict[str, list[str]] = {}
    for k, act in enumerate(spec.actuators):
        if int(act.trntype) == int(mujoco.mjtTrn.mjTRN_TENDON):
            out.setdefault(act.target, []).append(act.name or f"actuator #{k + 1}")
    return out


EXISTING = ("refuse", "replace")
"""What :func:`load` does with actuators the model already has on a muscle's tendon."""


def load(model: str | os.PathLike[str] | mujoco.MjSpec,
         muscles: str | os.PathLike[str] | dict[str, Any] | MuscleTable | None = None,
         *, existing: str = "refuse") -> MusculoskeletalModel:
    """Load a MuJoCo model and its muscle table; add one tendon actuator per muscle.

    Parameters
    ----------
    model : path, mujoco.MjSpec or str
        An MJCF file, an ``MjSpec`` (copied, never changed), or a built-in model's name
        (:data:`BUILTIN`; see :func:`read_spec`). Its tendons (spatial through sites,
        optionally wrapping, or fixed) are the muscle paths. A file is read, never written. Its
        integrator must not be RK4 (MuJoCo's ``mj_step1``/``mj_step2`` split, which the
        coupling uses, cannot run it).
    muscles : path, dict or MuscleTable, optional
        Muscle table (TOML file, the parsed document as a dict, or a parsed table); see
        :mod:`myotendon.mujoco.table`. Optional only for a built-in model (its own table). To
        turn a model's MuJoCo ``<muscle>`` actuators into muscles of ours, use
        :func:`myotendon.interop.load` with ``muscles="convert"``.
    existing : str
        Actuators the model already has on a muscle's tendon would pull beside the muscle (a
        MuJoCo ``<muscle>`` keeps its passive force even at zero control): ``"refuse"``
        (default) raises, listing them; ``"replace"`` deletes them.

    Returns
    -------
    MusculoskeletalModel

    Raises
    ------
    ParameterError
        If a file cannot be read or parsed, a parameter is out of range, a muscle names a tendon
        the model lacks, a tendon of the model has no muscle, or a muscle's tendon already has an
        actuator and ``existing="refuse"`` (each message names it).

    >>> import mujoco
    >>> spec = mujoco.MjSpec.from_file(str(builtin_paths("planar_arm")[0]))
    >>> load(spec, builtin_paths("planar_arm")[1]).n_muscles
    7
    """
    if isinstance(muscles, str) and muscles == "convert":
        raise ParameterError("muscles='convert' is done by myotendon.interop.load(model, "
                             "muscles='convert'); myotendon.mujoco.load takes a muscle table")
    if existing not in EXISTING:
        raise bad("existing", f"one of {list(EXISTING)}", existing)
    spec, source, builtin_table = read_spec(model)
    own_table = muscles is None and builtin_table is not None
    if muscles is None:
        if builtin_table is None:
            raise ParameterError(f"{source}: needs a muscle table (muscles=...), or "
                                 f"myotendon.interop.load(model, muscles='convert') to convert "
                                 f"its MuJoCo muscles")
        muscles = builtin_table
    if isinstance(muscles, MuscleTable):
        table = muscles
    elif isinstance(muscles, dict):
        table = table_from_dict(muscles, "<muscles dict>")
    else:
        table = load_table(muscles)
    out = load_spec(spec, table, source, existing=existing)
    return _with_function_paths(out, Path(source)) if own_table else out


def _with_function_paths(model: MusculoskeletalModel, xml: Path) -> MusculoskeletalModel:
    """A built-in model shipped with function paths (``NAME_paths.json`` beside its MJCF file:
    the imported OpenSim arm26) gets them (:mod:`myotendon.mujoco.function_paths`)."""
    paths_file = xml.with_name(f"{xml.stem}_paths.json")
    if not paths_file.is_file():
        return model
    from myotendon.mujoco.function_paths import FunctionPathModel, read_paths
    return FunctionPathModel(model, read_paths(paths_file))


def load_spec(spec: mujoco.MjSpec, table: MuscleTable, source: str, *,
              existing: str = "refuse") -> MusculoskeletalModel:
    """:func:`load` on a spec that is the caller's to change (it gains the muscles'
    actuators). ``source`` names the model in messages."""
    path = source
    tendon_names = [t.name for t in spec.tendons]
    for k, name in enumerate(tendon_names):
        if not name:
            raise ParameterError(f"{path}: tendon #{k + 1} has no name; muscle tendons must be "
                                 f"named (or remove it)")
    match_tendons(table, tendon_names, str(path))
    if int(spec.option.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4):
        raise ParameterError(
            f"{path}: option integrator must be Euler, implicit, implicitfast or discrete "
            f"(mj_step1/mj_step2 cannot split RK4), got RK4")
    on_tendon = tendon_actuators(spec)
    doubled = {t: on_tendon[t] for t in table.tendons if t in on_tendon}
    if doubled and existing == "refuse":
        listed = "; ".join(f"tendon {t!r}: {', '.join(a)}" for t, a in doubled.items())
        raise ParameterError(
            f"{path}: muscle tendons already have actuators, which would pull beside the "
            f"muscles ({listed}); pass existing='replace' to delete them, or convert MuJoCo "
            f"muscles with myotendon.interop.load(model, muscles='convert')")
    if doubled:
        tendon_trn = int(mujoco.mjtTrn.mjTRN_TENDON)
        for act in [a for a in spec.actuators
                    if int(a.trntype) == tendon_trn and a.target in doubled]:
            spec.delete(act)
    existing_names = {a.name for a in spec.actuators}
    for name, tendon in zip(table.muscles.names, table.tendons):
        act_name = ACTUATOR_PREFIX + name
        if act_name in existing_names:
            raise ParameterError(f"{path}: already has an actuator named {act_name!r}; rename "
                                 f"it or the muscle {name!r}")
        _add_tension_actuator(spec, act_name, tendon)
    try:
        mj_model = spec.compile()
    except ValueError as e:
        raise ParameterError(f"{path}: MuJoCo cannot compile it: {e}") from None
    return MusculoskeletalModel(mj_model, table, str(path))


def _add_tension_actuator(spec: mujoco.MjSpec, name: str, tendon: str) -> None:
    # every field is set: add_actuator() starts from the file's default class, which may set
    # ctrl limits, gains or a delay that would change the force the muscle asks for
    act = spec.add_actuator()
    act.name = name
    act.target = tendon
    act.trntype = mujoco.mjtTrn.mjTRN_TENDON
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.gainprm = [1.0] + [0.0] * 9
    act.biasprm = [0.0] * 10
    act.dynprm = [1.0] + [0.0] * 9
    act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.actdim = 0
    act.actearly = False
    # fields of newer MuJoCo releases (absent ones: no such behaviour to switch off)
    set_fields(act, {"damping": [0.0, 0.0, 0.0], "armature": 0.0, "delay": 0.0, "nsample": 0,
                     "interp": 0, "velrange": [0.0, 0.0], "ffrange": [0.0, 0.0]})


class MusculoskeletalModel:
    """A compiled MuJoCo model with one Hill muscle on each muscle tendon.

    Attributes
    ----------
    mj_model : mujoco.MjModel
        The compiled model, the user's plus one actuator ``myotendon_<muscle>`` per muscle.
    muscles : MuscleSet
        Muscle parameters, in table order; ``names`` are their names.
    tendons : tuple of str
        The tendon each muscle pulls on. ``tendon_ids``, ``actuator_ids`` are their MuJoCo ids.
    joint_names, dof_names : tuple of str
        Joint names (``njnt``) and degree-of-freedom names (``nv``; a hinge or slide joint's
        dof carries the joint's name, a ball's ``name:0..2``, a free joint's ``name:0..5``).
    source, table_source : str
        The files the model and the table came from.
    conversion : myotendon.interop.Conversion or None
        How the muscles were converted from MuJoCo's, when :func:`myotendon.interop.load` made
        the model.
    """

    def __init__(self, mj_model: mujoco.MjModel, table: MuscleTable, source: str):
        self.mj_model = mj_model
        self.muscles: MuscleSet = table.muscles
        self.tendons = table.tendons
        self.source = source
        self.table_source = table.source
        self.conversion: Any = None  # set by myotendon.interop.load when muscles were converted
        m = mj_model
        self.tendon_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t) for t in self.tendons],
            dtype=np.int64)
        self.actuator_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, ACTUATOR_PREFIX + n)
             for n in self.muscles.names], dtype=np.int64)
        self.joint_names = tuple(m.joint(j).name or f"joint{j}" for j in range(m.njnt))
        dofs = []
        for j in range(m.nv):
            jnt = int(m.dof_jntid[j])
            n_dof = {0: 6, 1: 3}.get(int(m.jnt_type[jnt]), 1)  # free, ball, else 1
            name = self.joint_names[jnt]
            dofs.append(name if n_dof == 1 else f"{name}:{j - int(m.jnt_dofadr[jnt])}")
        self.dof_names = tuple(dofs)
        self._scratch = mujoco.MjData(m)

    # --- description ----------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        """Muscle names, in table order."""
        return self.muscles.names

    @property
    def n_muscles(self) -> int:
        return len(self.muscles)

    @property
    def n_dof(self) -> int:
        return int(self.mj_model.nv)

    @property
    def qpos0(self) -> NDArray[np.float64]:
        """The model's default pose (MuJoCo's ``qpos0``), a copy."""
        return self.mj_model.qpos0.copy()

    def __repr__(self) -> str:
        return (f"MusculoskeletalModel({Path(self.source).name!r}, muscles={list(self.names)}, "
                f"joints={list(self.joint_names)})")

    # --- geometry at a pose ---------------------------------------------------------------

    def _poses(self, qpos: ArrayLike | None) -> tuple[NDArray[np.float64], bool]:
        nq = self.mj_model.nq
        q = self.mj_model.qpos0 if qpos is None else np.asarray(qpos, dtype=np.float64)
        single = q.ndim == 1
        q2 = np.atleast_2d(q)
        if q2.ndim != 2 or q2.shape[1] != nq:
            raise ParameterError(f"qpos must have shape ({nq},) or (n_poses, {nq}), "
                                 f"got {np.shape(q)}")
        if not np.all(np.isfinite(q2)):
            raise bad("qpos", "finite", q2[~np.isfinite(q2)][0].item())
        return q2, single

    def _at_poses(self, qpos: ArrayLike | None, want_arms: bool):
        q2, single = self._poses(qpos)
        m, d = self.mj_model, self._scratch
        lengths = np.empty((len(q2), self.n_muscles))
        arms = np.empty((len(q2), self.n_muscles, m.nv)) if want_arms else None
        jac = np.zeros((m.ntendon, m.nv))
        for r, q in enumerate(q2):
            d.qpos[:] = q
            mujoco.mj_fwdPosition(m, d)
            lengths[r] = d.ten_length[self.tendon_ids]
            if want_arms:
                tendon_jacobian_dense(m, d, jac)
                arms[r] = -jac[self.tendon_ids]
        return lengths, arms, single

    def lengths(self, qpos: ArrayLike | None = None) -> NDArray[np.float64]:
        """Muscle-tendon lengths [m] at a pose (MuJoCo's ``ten_length``).

        ``qpos`` is ``(nq,)`` (default: the model's ``qpos0``) giving shape ``(n_muscles,)``,
        or ``(n_poses, nq)`` giving ``(n_poses, n_muscles)``.
        """
        lengths, _, single = self._at_poses(qpos, want_arms=False)
        return lengths[0] if single else lengths

    def moment_arms(self, qpos: ArrayLike | None = None) -> NDArray[np.float64]:
        """Moment arms [m] (rad-based; m for slide dofs, dimensionless), ``-dL/dq`` per dof.

        docs/model.md §6 sign: positive where tension increases the coordinate; a muscle of tension
        ``F`` applies the generalized force ``F * moment_arms(q)[i]``. Shape
        ``(n_muscles, n_dof)`` for ``qpos`` of shape ``(nq,)`` (default ``qpos0``), or
        ``(n_poses, n_muscles, n_dof)``. Computed by MuJoCo (``ten_J``), which includes wrapping;
        for via-point paths it equals :func:`myotendon.paths.moment_arm` (tested).
        """
        _, arms, single = self._at_poses(qpos, want_arms=True)
        return arms[0] if single else arms

    # --- simulation -----------------------------------------------------------------------

    def simulate(
        self,
        duration: float,
        excitation: Any,
        dt: float | None = None,
        *,
        method: str = "implicit",
        formulation: str = "gh2010",
        qpos0: ArrayLike | None = None,
        qvel0: ArrayLike | None = None,
        key: str | None = None,
        a0: ArrayLike | None = None,
        every: int = 1,
        moment_arms: bool = True,
        loop: str = "compiled",
        progress: bool = False,
        forces: Any = None,
        termination: Any = None,
        termination_names: tuple[str, ...] | None = None,
        resume: SimulationResult | RunState | None = None,
        energy: Any = None,
        energy_params: Any = None,
        rtol: float | None = None,
        atol: Any = None,
        t_eval: ArrayLike | None = None,
    ) -> SimulationResult:
        """Simulate the muscles and the skeleton together for ``duration`` seconds.

        Parameters
        ----------
        duration : float
            Simulated time [s]; ``n_steps = ceil(duration / dt)``.
        excitation
            Excitation ``u`` in [0, 1] (clamped), one of: a scalar or an ``(n_muscles,)``
            array (held); an ``(n_steps + 1, n_muscles)`` array at the step times (row ``k``
            held over step ``k``); a callable ``t -> (n_muscles,)`` (open loop, evaluated ahead
            in chunks, so the compiled loop never calls Python per step); or a
            :class:`~myotendon.mujoco.controllers.Controller`, called with the
            :class:`~myotendon.mujoco.controllers.ModelState` every ``controller.period``
            seconds (every step by default), its output held until the next call; the compiled
            loop then runs the steps between calls.
        dt : float, optional
            Time step [s]; default the model's ``timestep``. MuJoCo and the muscles share it.
        method : str
            Muscle integrator of the fixed-step loop (docs/model.md §4): ``"implicit"``
            (default), ``"bdf2"``, ``"euler"`` or ``"rk4"``; or ``"ars443"`` / ``"ark436"`` /
            ``"ark548"``, body and muscles integrated together by an error-controlled third- /
            fourth- / fifth-order method (docs/model.md §9,
            :func:`myotendon.mujoco.coupled.simulate_coupled`; models without contact, open-loop
            excitation; ``dt`` is then the excitation's grid).
        formulation : str
            ``"gh2010"`` (default) or ``"geyer2003"`` (docs/model.md §1).
        qpos0, qvel0 : array_like, optional
            Initial pose and velocity; default the model's ``qpos0`` and rest.
        key : str, optional
            Start from this keyframe of the model instead (its ``qpos`` and ``qvel``).
        a0 : array_like, optional
            Initial activation; default the excitation at ``t = 0``. Every muscle starts in
            static equilibrium (docs/model.md §5) at the length MuJoCo gives at the initial pose.
        every : int
            Record every ``every``-th step; the first and the last step are always recorded.
        moment_arms : bool
            Record the moment arms at each recorded step (``n_rec x n_muscles x n_dof``).
        loop : str
            ``"compiled"`` (default) or ``"python"`` (the reference loop; same result).
        progress : bool
            Show a progress bar.
        forces : stage kind, optional
            Applied forces besides the muscles' (e.g.
            :class:`~myotendon.mujoco.stages.SoftLimits`); see :mod:`myotendon.mujoco.stages`.
        termination : stage kind, optional
            Conditions that end the run cleanly (e.g.
            :class:`~myotendon.mujoco.stages.QposBounds`), named by ``termination_names``.
        resume : SimulationResult or RunState, optional
            Continue from the end of an earlier run (its ``final_state``) instead of starting
            at rest: the pose, the muscles and a compiled controller's memory carry over, and a
            run of 2 s equals 1 s continued by 1 s, bitwise. ``excitation`` is then the source
            from the snapshot's time on (a callable is asked at absolute times, a table's row 0
            is the snapshot's time).
        energy : str or energy model kind, optional
            Meter metabolic energy during the run with this model of :mod:`myotendon.energy`
            (``"wang2012"``, ``"bhargava2004"``, ``"umberger2010"``); the result's ``energy``
            then holds it (an :class:`~myotendon.energy.EnergyResult`: per term and muscle,
            total with the basal rate of the model's mass, average power, cost of transport).
        energy_params : MetabolicParams, optional
            Per-muscle metabolic parameters for ``energy``.

        rtol, atol, t_eval
            Tolerances (default 1e-6 and 1e-8; ``atol`` one number or four: joint positions,
            velocities, activations, fibre lengths) and the times to record (default every
            step) of the error-controlled methods.

        Returns
        -------
        SimulationResult
            With ``success``, ``status`` (0 reached the end, 1 ended by a termination
            condition, negative: diverged), ``message`` and ``t_end``. A run that diverges
            stops at once, keeps the rows recorded before, and warns
            (:class:`~myotendon.errors.SimulationFailedWarning`); ``raise_for_status()``
            raises instead.
        """
        if method in COUPLED_METHODS:
            return self._simulate_coupled(duration, excitation, dt, method, formulation, qpos0,
                                          qvel0, key, a0, rtol, atol, t_eval, forces,
                                          termination, resume, energy, loop)
        if (rtol, atol, t_eval) != (None, None, None):
            raise ParameterError(f"rtol, atol and t_eval are for the error-controlled methods "
                                 f"({', '.join(COUPLED_METHODS)}), not method={method!r}")
        t_start = time.perf_counter()
        duration = positive("duration", duration)
        every = count("every", every)
        sim = self.simulator(dt, method=method, formulation=formulation, forces=forces,
                             termination=termination, termination_names=termination_names,
                             loop=loop, energy=energy, energy_params=energy_params)
        n_steps = n_steps_for(duration, sim.dt)
        if resume is None:
            sim.reset(excitation, qpos0=qpos0, qvel0=qvel0, key=key, a0=a0)
        else:
            given = [k for k, v in (("qpos0", qpos0), ("qvel0", qvel0), ("key", key),
                                    ("a0", a0)) if v is not None]
            if given:
                raise ParameterError(f"a resumed run starts from its snapshot; drop "
                                     f"{', '.join(given)}")
            snapshot = resume.final_state if isinstance(resume, SimulationResult) else resume
            if not isinstance(snapshot, RunState):
                raise bad("resume", "a SimulationResult or a RunState", type(resume).__name__)
            sim.restore(snapshot, excitation)
        rec = sim.run(n_steps, every=every, moment_arms=moment_arms, progress=progress)
        return self._result(sim, rec, n_steps, every, moment_arms, excitation, t_start)

    def _simulate_coupled(self, duration, excitation, dt, method, formulation, qpos0, qvel0, key,
                          a0, rtol, atol, t_eval, forces, termination, resume, energy, loop):
        from myotendon.mujoco.controllers import Controller

        unsupported = [name for name, value in (("forces", forces), ("termination", termination),
                                                ("resume", resume), ("energy", energy))
                       if value is not None]
        if loop != "compiled":
            unsupported.append("loop")
        if isinstance(excitation, Controller):
            unsupported.append("a Controller excitation")
        if unsupported:
            raise ParameterError(f"method={method!r} runs open-loop models without applied-force, "
                                 f"termination or energy kinds; drop {', '.join(unsupported)} or "
                                 f"use the fixed-step loop (method='implicit')")
        return simulate_coupled(self, duration, excitation, dt, method=method,
                                rtol=DEFAULT_RTOL if rtol is None else rtol,
                                atol=DEFAULT_ATOL if atol is None else atol, t_eval=t_eval,
                                formulation=formulation, qpos0=qpos0, qvel0=qvel0, key=key,
                                a0=a0)

    def simulator(self, dt: float | None = None, *, method: str = "implicit",
                  formulation: str = "gh2010", forces: Any = None, termination: Any = None,
                  termination_names: tuple[str, ...] | None = None,
                  loop: str = "compiled", energy: Any = None,
                  energy_params: Any = None, pipeline: str = "mujoco") -> Simulator:
        """A :class:`~myotendon.mujoco.simulator.Simulator` of this model, for step-by-step use
        (``reset()``, ``step(n)``, ``excitation``, ``snapshot()``); arguments as
        :meth:`simulate`'s, and ``pipeline`` as the simulator's."""
        return Simulator(self, dt, method=method, formulation=formulation, forces=forces,
                         termination=termination, termination_names=termination_names,
                         loop=loop, energy=energy, energy_params=energy_params,
                         pipeline=pipeline)

    def paths_kind(self) -> TendonPaths:
        """The paths stage of this model: every muscle on its MuJoCo tendon."""
        return TendonPaths(self.tendon_ids, self.actuator_ids)

    def _result(self, sim: Simulator, rec, n_steps: int, every: int, moment_arms: bool,
                excitation: Any, t_start: float) -> SimulationResult:
        p, form, m = self.muscles.packed, sim.muscle_model.form, sim.m
        t = rec.step * sim.dt
        forces = forces_array(p, form, rec.l_mtu, rec.l_ce, rec.v_ce, rec.a)
        data = {"u": rec.u, "a": rec.a, "l_mtu": rec.l_mtu, "l_ce": rec.l_ce,
                "v_ce": rec.v_ce, "f_ce": forces[0], "f_pe": forces[1], "f_be": forces[2],
                "f_se": forces[3]}
        status = status_fields(sim)
        meta = {
            "model": self.source, "muscle_table": self.table_source, "method": sim.method,
            "formulation": sim.formulation, "dt": sim.dt, "n_steps": n_steps, "every": every,
            "duration": n_steps * sim.dt, "loop": sim.loop,
            "integrator": mujoco.mjtIntegrator(int(m.opt.integrator)).name,
            "excitation": sim.source_description(excitation),
            "tendons": dict(zip(self.names, self.tendons)),
            "l_opt": self.muscles.l_opt.tolist(),
            "slide_joints": [n for j, n in enumerate(self.joint_names)
                             if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_SLIDE)],
            "status": status["status"], "message": status["message"],
            "t_end": status["t_end"], "counters": status["counters"],
            "slack_at_start": dict(sim.slack_at_start),
            "wall_time_s": time.perf_counter() - t_start,
        }
        muscles = Trajectory(t=t, names=self.names, data=data,
                             meta={k: meta[k] for k in ("method", "formulation", "dt", "n_steps",
                                                        "every", "duration")})
        result = SimulationResult(
            t=t, qpos=rec.qpos, qvel=rec.qvel, joint_names=self.joint_names,
            dof_names=self.dof_names, muscles=muscles,
            moment_arms=rec.arm if moment_arms else None, tendon_length=rec.ten,
            meta=meta, qpos_index=self._qpos_index(), qvel_index=self._qvel_index(),
            success=status["success"], status=status["status"], message=status["message"],
            t_end=status["t_end"], counters=status["counters"], final_state=sim.snapshot(),
            energy=sim.energy_result())
        if not result.success:
            warnings.warn(result.message, SimulationFailedWarning, stacklevel=3)
        return result

    # --- helpers --------------------------------------------------------------------------

    def _qpos_index(self) -> dict[str, tuple[int, int]]:
        m = self.mj_model
        sizes = {0: 7, 1: 4, 2: 1, 3: 1}  # free, ball, slide, hinge
        return {name: (int(m.jnt_qposadr[j]), int(m.jnt_qposadr[j]) + sizes[int(m.jnt_type[j])])
                for j, name in enumerate(self.joint_names)}

    def _qvel_index(self) -> dict[str, tuple[int, int]]:
        m = self.mj_model
        sizes = {0: 6, 1: 3, 2: 1, 3: 1}
        return {name: (int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + sizes[int(m.jnt_type[j])])
                for j, name in enumerate(self.joint_names)}


