"""An imported OpenSim model in MuJoCo with its function paths (docs/interop.md §3).

:func:`load_osim` loads what :meth:`~myotendon.interop.osim.OsimImport.write` wrote (the MJCF
file, the muscle table and, when some muscles have function paths, ``NAME_paths.json``) as an
:class:`OsimModel`: a :class:`~myotendon.mujoco.model.MusculoskeletalModel` whose paths stage is
:class:`~myotendon.mujoco.function_paths.FunctionPaths`, so that those muscles' lengths,
speeds, moment arms and forces come from their functions, in simulation and in
:meth:`OsimModel.lengths` / :meth:`OsimModel.moment_arms` alike. OpenSim is not needed to load
or run it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.errors import ParameterError
from myotendon.files import atomic_write
from myotendon.mujoco.function_paths import FunctionPaths, function_paths
from myotendon.mujoco.model import MusculoskeletalModel, load
from myotendon.paths.function import PolynomialPath

__all__ = ["OsimModel", "load_osim", "read_paths", "write_paths"]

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


class OsimModel(MusculoskeletalModel):
    """A :class:`~myotendon.mujoco.model.MusculoskeletalModel` with function paths for the
    muscles named in :attr:`function_paths` (each coordinate a hinge or slide joint of the
    model, by name); the others run on their MuJoCo tendons."""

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


def load_osim(model: str | os.PathLike[str], muscles: Any = None,
              paths: str | os.PathLike[str] | dict[str, PolynomialPath] | None = None
              ) -> OsimModel:
    """Load an imported OpenSim model: ``model`` the MJCF file (``NAME.xml``), ``muscles`` its
    table (default ``NAME_muscles.toml`` beside it), ``paths`` its function paths (default
    ``NAME_paths.json`` beside it when that exists, else none).

    >>> m = load_osim(builtin_osim())
    >>> sorted(m.function_paths)
    ['BIClong', 'TRIlong']
    """
    xml = Path(model)
    stem = xml.with_suffix("")
    if muscles is None:
        muscles = Path(f"{stem}_muscles.toml")
    if paths is None:
        candidate = Path(f"{stem}_paths.json")
        paths = read_paths(candidate) if candidate.is_file() else {}
    elif not isinstance(paths, dict):
        paths = read_paths(paths)
    return OsimModel(load(xml, muscles), paths)


def builtin_osim(name: str = "arm26") -> Path:
    """The MJCF file of a shipped imported model (its table and function paths beside it)."""
    from myotendon.mujoco.model import builtin_paths
    return builtin_paths(name)[0]
