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

import os
from pathlib import Path
from typing import Any

from myotendon.mujoco.function_paths import FunctionPathModel, read_paths, write_paths
from myotendon.mujoco.model import load
from myotendon.paths.function import PolynomialPath

__all__ = ["OsimModel", "load_osim", "read_paths", "write_paths"]

OsimModel = FunctionPathModel
"""An imported OpenSim model: a :class:`~myotendon.mujoco.function_paths.FunctionPathModel`."""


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
