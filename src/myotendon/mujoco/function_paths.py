r"""The paths kind :class:`FunctionPaths`: some muscles on MuJoCo tendons, the others on function
paths (their length a fitted function of joint coordinates, :mod:`myotendon.paths.function`).

A function path's muscle ``i`` has length ``l(q)`` of the joints' ``qpos`` it spans, lengthens at
``sum_k dl/dq_k qvel_k`` and applies its tension ``F`` as the generalized forces ``-F dl/dq_k``
on those joints' dofs (``qfrc_applied``; virtual work, docs/model.md §6). Its MuJoCo tendon and
tendon actuator stay in the model (the actuator's control is held at zero), so the model still
draws a path. :class:`FunctionPathModel` is a model with such paths (read from a JSON file by
:func:`read_paths`, written by :func:`write_paths`); :func:`myotendon.mujoco.load` makes one for a
built-in model shipped with ``NAME_paths.json``. A muscle on a MuJoCo tendon pulls through its tendon actuator exactly as
:class:`~myotendon.mujoco.stages.TendonPaths`. The kind registers its four functions into the
paths seams of :mod:`myotendon.mujoco.stages` when this module is imported.

The function paths' coordinates must each be a joint of its own (a hinge or slide: one qpos, one
dof). Joints held to a coordinate by MuJoCo equality constraints (OpenSim's coupled coordinates)
are part of the function, which reads only the independent joint: its generalized force acts on
the independent joint's dof, which the constraints pass on.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.errors import ParameterError
from myotendon.files import atomic_write
from myotendon.mujoco.model import MusculoskeletalModel
from myotendon.mujoco.stages import (
    PATHS_APPLY,
    PATHS_RECORD,
    PATHS_SENSE,
    PATHS_SPEED,
    muscle_tensions,
)
from myotendon.paths.function import PolynomialPath, function_path_kernel

__all__ = ["FunctionPathModel", "FunctionPaths", "function_paths", "read_paths",
           "write_paths"]


class FunctionPaths(NamedTuple):
    """Muscles ``ten_muscle[j]`` on MuJoCo tendons ``ten_id[j]`` through tendon actuators
    ``ten_act[j]``; muscles ``f_muscle[f]`` on function paths ``f`` (their own tendon actuators
    ``f_act[f]`` held at zero). Path ``f`` spans coordinate rows ``c_from[f] ..
    c_from[f + 1] - 1`` (each a joint: ``qpos_adr``, ``dof_adr``; breaks
    ``brk[brk0[c]:brk0[c + 1]]``), its terms are rows ``t_from[f] .. t_from[f + 1] - 1`` of
    ``expo``, its cells rows ``cell_from[f] ..`` of ``coef``, of total degree ``degree[f]``
    (:func:`myotendon.paths.function.function_path_kernel`). ``T``, ``dT``, ``grad`` and
    ``f_scratch`` are scratch."""

    ten_muscle: NDArray[np.int64]
    ten_id: NDArray[np.int64]
    ten_act: NDArray[np.int64]
    f_muscle: NDArray[np.int64]
    f_act: NDArray[np.int64]
    c_from: NDArray[np.int64]
    qpos_adr: NDArray[np.int64]
    dof_adr: NDArray[np.int64]
    brk: NDArray[np.float64]
    brk0: NDArray[np.int64]
    t_from: NDArray[np.int64]
    expo: NDArray[np.int64]
    cell_from: NDArray[np.int64]
    coef: NDArray[np.float64]
    degree: NDArray[np.int64]
    T: NDArray[np.float64]
    dT: NDArray[np.float64]
    grad: NDArray[np.float64]
    f_scratch: NDArray[np.float64]


def function_paths(n_muscles: int, tendons: dict[int, tuple[int, int]],
                   functions: dict[int, tuple[int, PolynomialPath, Sequence[tuple[int, int]]]]
                   ) -> FunctionPaths:
    """Build the kind: ``tendons`` muscle -> ``(tendon id, actuator id)``; ``functions``
    muscle -> ``(actuator id, path, [(qpos_adr, dof_adr) of each of its coordinates])``. Every
    muscle ``0 .. n_muscles - 1`` must be in exactly one of them.

    >>> import numpy as np
    >>> from myotendon.paths.function import fit_polynomial_path
    >>> q = np.linspace(0.0, 1.0, 11)[:, None]
    >>> path = fit_polynomial_path(("elbow",), [np.array([0.0, 1.0])], 2, q, 0.3 - 0.02 * q[:, 0])
    >>> kind = function_paths(2, {0: (0, 0)}, {1: (1, path, [(0, 0)])})
    >>> kind.f_muscle.tolist(), kind.ten_muscle.tolist()
    ([1], [0])
    """
    both = set(tendons) & set(functions)
    every = set(tendons) | set(functions)
    if both or every != set(range(n_muscles)):
        raise ValueError(f"each of the {n_muscles} muscles needs one path: on both "
                         f"{sorted(both)}, missing {sorted(set(range(n_muscles)) - every)}")
    ten = sorted(tendons)
    fs = sorted(functions)
    c_from, qadr, dadr, brks, brk0, t_from, expos, cell_from, coefs, degrees = \
        [0], [], [], [], [0], [0], [], [0], [], []
    max_d, max_deg, max_t = 1, 1, 1
    for i in fs:
        _, path, joints = functions[i]
        d = len(path.coordinates)
        if len(joints) != d:
            raise ValueError(f"muscle {i}: {d} coordinates, {len(joints)} joints given")
        for (qa, da), b in zip(joints, path.breaks):
            qadr.append(qa)
            dadr.append(da)
            brks.append(b)
            brk0.append(brk0[-1] + b.size)
        c_from.append(c_from[-1] + d)
        expos.append(path.exponents)
        t_from.append(t_from[-1] + path.exponents.shape[0])
        coefs.append(path.coef)
        cell_from.append(cell_from[-1] + path.coef.shape[0])
        degrees.append(path.degree)
        max_d, max_deg = max(max_d, d), max(max_deg, path.degree)
        max_t = max(max_t, path.exponents.shape[0])
    expo = np.zeros((max(1, t_from[-1]), max_d), dtype=np.int64)
    for e, start in zip(expos, t_from):
        expo[start:start + e.shape[0], :e.shape[1]] = e
    coef = np.zeros((max(1, cell_from[-1]), max_t))
    for c, start in zip(coefs, cell_from):
        coef[start:start + c.shape[0], :c.shape[1]] = c
    i64 = np.int64
    return FunctionPaths(
        np.array(ten, dtype=i64), np.array([tendons[i][0] for i in ten], dtype=i64),
        np.array([tendons[i][1] for i in ten], dtype=i64),
        np.array(fs, dtype=i64), np.array([functions[i][0] for i in fs], dtype=i64),
        np.array(c_from, dtype=i64), np.array(qadr, dtype=i64), np.array(dadr, dtype=i64),
        np.concatenate(brks) if brks else np.zeros(0), np.array(brk0, dtype=i64),
        np.array(t_from, dtype=i64), expo, np.array(cell_from, dtype=i64), coef,
        np.array(degrees, dtype=i64), np.zeros((max_d, max_deg + 1)),
        np.zeros((max_d, max_deg + 1)), np.zeros(max_d), np.zeros(n_muscles))


@kernel(inline="always")
def _eval(paths, engine, f):
    return function_path_kernel(
        engine.qpos, paths.qpos_adr, paths.c_from[f], paths.c_from[f + 1] - paths.c_from[f],
        paths.brk, paths.brk0, paths.expo, paths.t_from[f], paths.t_from[f + 1] - paths.t_from[f],
        paths.coef, paths.cell_from[f], paths.degree[f], paths.T, paths.dT, paths.grad)


@kernel(inline="always")
def _speed(paths, engine, f):
    v = 0.0
    for k in range(paths.c_from[f + 1] - paths.c_from[f]):
        v += paths.grad[k] * engine.qvel[paths.dof_adr[paths.c_from[f] + k]]
    return v


def _function_sense(paths, engine, dt, l_now, l_new):
    for j in range(paths.ten_muscle.shape[0]):
        i = paths.ten_muscle[j]
        t = paths.ten_id[j]
        l_now[i] = engine.ten_length[t]
        l_new[i] = engine.ten_length[t] + engine.ten_velocity[t] * dt
    for f in range(paths.f_muscle.shape[0]):
        i = paths.f_muscle[f]
        length = _eval(paths, engine, f)
        l_now[i] = length
        l_new[i] = length + _speed(paths, engine, f) * dt


def _function_speeds(paths, engine, v_mtu):
    for j in range(paths.ten_muscle.shape[0]):
        v_mtu[paths.ten_muscle[j]] = engine.ten_velocity[paths.ten_id[j]]
    for f in range(paths.f_muscle.shape[0]):
        _eval(paths, engine, f)
        v_mtu[paths.f_muscle[f]] = _speed(paths, engine, f)


def _function_apply(paths, engine, p, l_new, l_ce):
    force = paths.f_scratch
    failed = muscle_tensions(p, l_new, l_ce, force)
    if failed >= 0:
        return failed
    for j in range(paths.ten_muscle.shape[0]):
        engine.ctrl[paths.ten_act[j]] = -force[paths.ten_muscle[j]]
    for f in range(paths.f_muscle.shape[0]):
        engine.ctrl[paths.f_act[f]] = 0.0
        _eval(paths, engine, f)
        tension_f = force[paths.f_muscle[f]]
        for k in range(paths.c_from[f + 1] - paths.c_from[f]):
            engine.qfrc_applied[paths.dof_adr[paths.c_from[f] + k]] -= tension_f * paths.grad[k]
    return -1


def _function_record(paths, engine, rec, row):
    for j in range(paths.ten_muscle.shape[0]):
        rec.ten[row, paths.ten_muscle[j]] = engine.ten_length[paths.ten_id[j]]
    for f in range(paths.f_muscle.shape[0]):
        rec.ten[row, paths.f_muscle[f]] = _eval(paths, engine, f)
    if rec.arm.shape[0] > 0:
        for j in range(paths.ten_muscle.shape[0]):
            i = paths.ten_muscle[j]
            t = paths.ten_id[j]
            for d in range(rec.arm.shape[2]):
                rec.arm[row, i, d] = 0.0
            for k in range(engine.ten_J_rownnz[t]):
                adr = engine.ten_J_rowadr[t] + k
                rec.arm[row, i, engine.ten_J_colind[adr]] = -engine.ten_J[adr]
        for f in range(paths.f_muscle.shape[0]):
            i = paths.f_muscle[f]
            for d in range(rec.arm.shape[2]):
                rec.arm[row, i, d] = 0.0
            _eval(paths, engine, f)
            for k in range(paths.c_from[f + 1] - paths.c_from[f]):
                rec.arm[row, i, paths.dof_adr[paths.c_from[f] + k]] = -paths.grad[k]


PATHS_SENSE[FunctionPaths] = _function_sense
PATHS_SPEED[FunctionPaths] = _function_speeds
PATHS_APPLY[FunctionPaths] = _function_apply
PATHS_RECORD[FunctionPaths] = _function_record


# --- models with function paths and their files ------------------------------------------------

PATHS_FORMAT = "myotendon function paths 1"


def write_paths(path: str | os.PathLike[str], paths: dict[str, PolynomialPath],
                source: str = "") -> Path:
    """Write function paths (muscle -> :class:`PolynomialPath`) as JSON, atomically."""
    doc = {"format": PATHS_FORMAT, "source": source,
           "muscles": {name: p.to_dict() for name, p in paths.items()}}
    atomic_write(Path(path), json.dumps(doc, indent=1) + "\n")
    return Path(path)


def read_paths(path: str | os.PathLike[str]) -> dict[str, PolynomialPath]:
    """Read what :func:`write_paths` wrote."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise ParameterError(f"cannot read function paths {str(path)!r}: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != PATHS_FORMAT:
        raise ParameterError(f"{path}: not a function-paths file (format {PATHS_FORMAT!r})")
    out = {}
    for name, data in doc.get("muscles", {}).items():
        try:
            out[name] = PolynomialPath.from_dict(data)
        except ParameterError as e:
            raise ParameterError(f"{path}: muscle {name!r}: {e}") from None
    return out


class FunctionPathModel(MusculoskeletalModel):
    """A :class:`~myotendon.mujoco.model.MusculoskeletalModel` with function paths for the
    muscles named in :attr:`function_paths` (each coordinate a hinge or slide joint of the
    model, by name); the others run on their MuJoCo tendons. Its paths stage is
    :class:`FunctionPaths`, and :meth:`lengths` / :meth:`moment_arms` evaluate the functions
    for those muscles, so simulation and analysis agree.

    >>> import myotendon.mujoco as mm
    >>> arm = mm.load("arm26")   # the shipped OpenSim arm26 comes with two function paths
    >>> type(arm).__name__, sorted(arm.function_paths)
    ('FunctionPathModel', ['BIClong', 'TRIlong'])
    """

    def __init__(self, base: MusculoskeletalModel, paths: dict[str, PolynomialPath]):
        super().__init__(base.mj_model, _Table(base), base.source)
        self.table_source = base.table_source
        unknown = sorted(set(paths) - set(self.names))
        if unknown:
            raise ParameterError(f"function paths for muscles the model lacks: {unknown}")
        self.function_paths = dict(paths)
        m = self.mj_model
        self._joints: dict[str, list[tuple[int, int]]] = {}
        for name, p in self.function_paths.items():
            joints = []
            for c in p.coordinates:
                j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, c)
                if j < 0 or int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                                       int(mujoco.mjtJoint.mjJNT_SLIDE)):
                    raise ParameterError(f"function path of {name!r}: coordinate {c!r} is not a "
                                         f"hinge or slide joint of the model")
                joints.append((int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])))
            self._joints[name] = joints

    def paths_kind(self) -> FunctionPaths:
        """The paths stage: function paths where given, MuJoCo tendons for the rest."""
        tendons, functions = {}, {}
        for i, name in enumerate(self.names):
            if name in self.function_paths:
                functions[i] = (int(self.actuator_ids[i]), self.function_paths[name],
                                self._joints[name])
            else:
                tendons[i] = (int(self.tendon_ids[i]), int(self.actuator_ids[i]))
        return function_paths(self.n_muscles, tendons, functions)

    def _at_poses(self, qpos: ArrayLike | None, want_arms: bool):
        lengths, arms, single = super()._at_poses(qpos, want_arms)
        q2, _ = self._poses(qpos)
        for i, name in enumerate(self.names):
            p = self.function_paths.get(name)
            if p is None:
                continue
            joints = self._joints[name]
            q = q2[:, [qa for qa, _ in joints]]
            l, g = p.evaluate(q)
            lengths[:, i] = l
            if want_arms:
                arms[:, i, :] = 0.0
                for k, (_, da) in enumerate(joints):
                    arms[:, i, da] = -g[:, k]
        return lengths, arms, single

    def _simulate_coupled(self, *args: Any, **kwargs: Any):
        if self.function_paths:
            raise ParameterError("the error-controlled methods run MuJoCo tendons only; this "
                                 "model has function paths: use the fixed-step loop "
                                 "(method='implicit')")
        return super()._simulate_coupled(*args, **kwargs)


class _Table:
    """The parts of a muscle table a model keeps (to rebuild one from a loaded model)."""

    def __init__(self, base: MusculoskeletalModel):
        self.muscles = base.muscles
        self.tendons = base.tendons
        self.source = base.table_source
