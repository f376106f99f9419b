"""The result of a coupled simulation: joint and muscle trajectories with names and units.

Data first (DESIGN principle 6): :class:`SimulationResult` holds arrays; files (CSV, OpenSim
``.sto``) and figures are functions of it (:meth:`SimulationResult.to_csv`,
:meth:`SimulationResult.to_sto`, :func:`myotendon.viz.coupled.save_figures`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.checks import name as check_name
from myotendon.errors import ParameterError, SimulationError
from myotendon.files import sidecar_path, write_csv, write_sto
from myotendon.trajectory import Trajectory

__all__ = ["SimulationResult", "check_column_names"]


def check_column_names(joints: Sequence[str], dofs: Sequence[str], muscles: Sequence[str],
                       where: str) -> None:
    """Joint, dof and muscle names head the columns of every file of a run: each must follow
    :data:`myotendon.checks.NAME_RULE` (no commas, quotes, tabs, newlines or other control
    characters), else :class:`~myotendon.errors.ParameterError` names it and ``where`` it is.

    >>> check_column_names(["elbow"], ["elbow"], ["BIC"], "arm.xml")
    >>> check_column_names(["elbow,left"], [], [], "arm.xml")
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: joint name in arm.xml (it heads a CSV and .sto column) must be a non-empty string without commas, quotes, tabs, newlines or other control characters, and without leading or trailing spaces, got 'elbow,left' (it contains a comma)
    """
    for kind, names in (("joint", joints), ("dof", dofs), ("muscle", muscles)):
        for n in names:
            check_name(f"{kind} name in {where} (it heads a CSV and .sto column)", n)


@dataclass(frozen=True)
class SimulationResult:
    """Joint and muscle trajectories of a coupled run, recorded at times ``t`` [s].

    Attributes
    ----------
    t : ndarray (n_rec,)
        Recorded times (``n_rec = n_steps + 1`` when every step is recorded).
    qpos : ndarray (n_rec, nq)
        Joint positions (MuJoCo's ``qpos``: rad for hinges, m for slides).
    qvel : ndarray (n_rec, nv)
        Joint velocities (rad/s, m/s).
    joint_names, dof_names : tuple of str
        Joints and degrees of freedom; :meth:`joint` gives one joint's columns by name.
    muscles : Trajectory
        Muscle states and forces (fields of :data:`myotendon.trajectory.FIELDS`); ``f_se`` is
        the tension MuJoCo applied over the step ending at each time, ``l_mtu`` the length the
        muscle state was solved at (see :mod:`myotendon.mujoco.loop`).
    moment_arms : ndarray (n_rec, n_muscles, nv) or None
        ``-dL/dq`` [m per rad, or dimensionless for slides] of each muscle about each dof, at
        each recorded time; positive where tension increases the coordinate (docs/model.md §6).
    tendon_length : ndarray (n_rec, n_muscles)
        MuJoCo's ``ten_length`` at the recorded poses [m].
    meta : dict
        How it was made (model, table, dt, method, integrator, excitation, wall time, ...).
    success, status, message : bool, int, str
        How the run ended, SciPy style: ``status`` 0 it reached its end, 1 a termination
        condition ended it (a fall; ``success`` stays true), negative it diverged (-1 a
        non-finite or absurd state or tension, -2 a MuJoCo warning); ``message`` says when and
        why, and what to change.
    t_end : float
        The time [s] the run reached (where it stopped, for a run that ended early).
    counters : dict
        ``steps`` taken and ``clamped_excitations`` (controller outputs outside [0, 1]).
    final_state : RunState
        The whole state at the end, to continue from (``simulate(..., resume=result)``).
    energy : EnergyResult or None
        Metabolic energy metered in the loop (``simulate(..., energy="bhargava2004")``): per
        term and muscle since the run's start, ``total_energy`` with the basal rate,
        ``average_power``, ``cost_of_transport(distance)``; ``None`` when not asked for.
    """

    t: NDArray[np.float64]
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    joint_names: tuple[str, ...]
    dof_names: tuple[str, ...]
    muscles: Trajectory
    moment_arms: NDArray[np.float64] | None
    tendon_length: NDArray[np.float64]
    meta: dict[str, Any] = field(default_factory=dict)
    qpos_index: dict[str, tuple[int, int]] = field(default_factory=dict)
    qvel_index: dict[str, tuple[int, int]] = field(default_factory=dict)
    success: bool = True
    status: int = 0
    message: str = ""
    t_end: float = 0.0
    counters: dict[str, int] = field(default_factory=dict)
    final_state: Any = None
    energy: Any = None

    def raise_for_status(self) -> "SimulationResult":
        """Raise :class:`~myotendon.errors.SimulationError` with :attr:`message` if the run
        failed (``status < 0``); a run ended by a termination condition is no error. Returns
        the result, so calls chain."""
        if not self.success:
            raise SimulationError(self.message)
        return self

    @property
    def names(self) -> tuple[str, ...]:
        """Muscle names."""
        return self.muscles.names

    def joint(self, name: str) -> dict[str, NDArray[np.float64]]:
        """One joint's ``qpos`` and ``qvel`` columns: 1-D for hinges and slides, 2-D for ball
        and free joints."""
        if name not in self.qpos_index:
            raise KeyError(f"unknown joint {name!r}; joints: {', '.join(self.joint_names)}")
        a, b = self.qpos_index[name]
        c, e = self.qvel_index[name]
        squeeze = (lambda x: x[:, 0]) if b - a == 1 else (lambda x: x)
        return {"qpos": squeeze(self.qpos[:, a:b]), "qvel": squeeze(self.qvel[:, c:e])}

    def moment_arm(self, muscle: str, dof: str) -> NDArray[np.float64]:
        """Moment arm of one muscle about one dof over time [m], shape ``(n_rec,)``."""
        if self.moment_arms is None:
            raise ParameterError("moment arms were not recorded (simulate(moment_arms=True))")
        if muscle not in self.names:
            from myotendon.params import unknown_muscle_message

            raise KeyError(unknown_muscle_message(muscle, self.names))
        if dof not in self.dof_names:
            raise KeyError(f"unknown dof {dof!r}; dofs: {', '.join(self.dof_names)}")
        return self.moment_arms[:, self.names.index(muscle), self.dof_names.index(dof)]

    # --- labels -----------------------------------------------------------------------------

    def _qpos_labels(self) -> list[str]:
        labels = [""] * self.qpos.shape[1]
        for name, (a, b) in self.qpos_index.items():
            for k in range(a, b):
                labels[k] = name if b - a == 1 else f"{name}:{k - a}"
        return labels

    # --- files ------------------------------------------------------------------------------

    def _check_names(self) -> None:
        check_column_names(self.joint_names, self.dof_names, self.names,
                           str(self.meta.get("model", "the model")))

    def to_csv(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``joints.csv``, ``muscles.csv`` and (if recorded) ``moment_arms.csv``.

        ``joints.csv``: ``time``, ``qpos:<joint>`` (rad or m), ``qvel:<dof>`` (rad/s or m/s);
        ``muscles.csv``: the :class:`~myotendon.trajectory.Trajectory` CSV; ``moment_arms.csv``:
        ``time`` and ``<muscle>@<dof>`` [m], only the pairs whose arm exceeds 1e-9 m somewhere
        (a path that does not cross a joint has an arm of round-off size). Each has its
        metadata in the JSON file beside it (``joints.json``, ``muscles.json``,
        ``moment_arms.json``; :mod:`myotendon.files`). Returns the paths written, each CSV
        followed by its JSON file.
        """
        self._check_names()
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        labels = (["time"] + [f"qpos:{n}" for n in self._qpos_labels()]
                  + [f"qvel:{n}" for n in self.dof_names])
        table = np.hstack([self.t[:, None], self.qpos, self.qvel])
        paths = write_csv(out / "joints.csv", labels, table, meta=self.meta)
        self.muscles.to_csv(out / "muscles.csv")
        paths += [out / "muscles.csv", sidecar_path(out / "muscles.csv")]
        if self.moment_arms is not None:
            labels, table = self._arm_columns("@")
            paths += write_csv(out / "moment_arms.csv", labels, table, meta=self.meta)
        return paths

    def _arm_columns(self, sep: str) -> tuple[list[str], NDArray[np.float64]]:
        assert self.moment_arms is not None
        labels, cols = ["time"], [self.t[:, None]]
        for i, muscle in enumerate(self.names):
            for j, dof in enumerate(self.dof_names):
                column = self.moment_arms[:, i, j]
                if np.abs(column).max() > 1e-9:  # round-off arms of joints not crossed
                    labels.append(f"{muscle}{sep}{dof}")
                    cols.append(column[:, None])
        return labels, np.hstack(cols)

    def to_sto(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write OpenSim storage files: ``joints.sto`` (coordinate values and speeds as
        ``/jointset/<joint>/<joint>/value`` and ``/speed``, rad and rad/s, ``inDegrees=no``),
        ``muscles.sto`` (the Trajectory's) and ``moment_arms.sto`` (if recorded). Returns the
        paths written."""
        self._check_names()
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        qlabels = [f"/jointset/{n.split(':')[0]}/{n.replace(':', '_')}/value"
                   for n in self._qpos_labels()]
        vlabels = [f"/jointset/{n.split(':')[0]}/{n.replace(':', '_')}/speed"
                   for n in self.dof_names]
        paths = [out / "joints.sto", out / "muscles.sto"]
        write_sto(paths[0], ["time"] + qlabels + vlabels,
                  np.hstack([self.t[:, None], self.qpos, self.qvel]), name=paths[0].stem)
        self.muscles.to_sto(paths[1])
        if self.moment_arms is not None:
            labels, table = self._arm_columns("|moment_arm_")
            labels = ["time"] + [f"/forceset/{x}" for x in labels[1:]]
            paths.append(out / "moment_arms.sto")
            write_sto(paths[-1], labels, table, name=paths[-1].stem)
        return paths

    def summary(self) -> dict[str, Any]:
        """A JSON-ready digest: per joint the range of its coordinate, per muscle the peak
        tension, mean activation and range of ``l_ce / l_opt``, plus :attr:`meta`."""
        joints = {}
        for name in self.joint_names:
            q = self.joint(name)["qpos"]
            if q.ndim == 1:
                joints[name] = {"min": float(q.min()), "max": float(q.max()),
                                "final": float(q[-1])}
        l_opt = self.meta.get("l_opt")
        muscles = {}
        for j, name in enumerate(self.names):
            entry = {"f_se_max_N": float(self.muscles.f_se[:, j].max()),
                     "a_mean": float(self.muscles.a[:, j].mean()),
                     "l_ce_min_m": float(self.muscles.l_ce[:, j].min()),
                     "l_ce_max_m": float(self.muscles.l_ce[:, j].max())}
            if l_opt is not None:
                entry["l_ce_norm_range"] = [entry["l_ce_min_m"] / l_opt[j],
                                            entry["l_ce_max_m"] / l_opt[j]]
            muscles[name] = entry
        return {"meta": self.meta, "joints": joints, "muscles": muscles}

