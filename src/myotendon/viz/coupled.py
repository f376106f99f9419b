"""Figures of a coupled run: joint angles, muscle forces, fibre lengths, moment arms.

Each ``plot_*`` function takes a :class:`~myotendon.mujoco.result.SimulationResult` and returns a
Matplotlib ``Figure`` drawn on the Agg canvas (no pyplot, no global backend change);
:func:`save_figures` writes them all as PNG files.

>>> import myotendon.mujoco as mm
>>> from myotendon.mujoco.plots import plot_joint_angles
>>> result = mm.load_builtin("hanging_mass").simulate(0.05, excitation=0.3)
>>> fig = plot_joint_angles(result)
>>> [ax.get_ylabel() for ax in fig.axes]
['lift [m]']
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from myotendon.mujoco.result import SimulationResult

__all__ = [
    "FIGURES",
    "plot_fibre_lengths",
    "plot_joint_angles",
    "plot_moment_arms",
    "plot_muscle_forces",
    "save_figures",
]


_ARM_TOL = 1e-9
"""Moment arms below this [m] count as zero (the path does not cross the joint)."""


def _figure(n_rows: int, height: float = 2.2, width: float = 7.5) -> Figure:
    fig = Figure(figsize=(width, 0.6 + height * n_rows), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _colors(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _hinges(result: SimulationResult) -> list[tuple[str, int, bool]]:
    """(joint name, qpos column, is_angle) of each 1-dof joint."""
    out = []
    for name in result.joint_names:
        a, b = result.qpos_index[name]
        if b - a == 1:
            out.append((name, a, _is_angle(result, name)))
    return out


def _is_angle(result: SimulationResult, joint: str) -> bool:
    return joint not in result.meta.get("slide_joints", ())


def plot_joint_angles(result: SimulationResult) -> Figure:
    """Joint coordinates over time: hinge angles in degrees, slide positions in metres."""
    joints = _hinges(result)
    fig = _figure(max(1, len(joints)))
    axes = fig.subplots(max(1, len(joints)), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, col, angle) in zip(axes, joints):
        q = result.qpos[:, col]
        ax.plot(result.t, np.degrees(q) if angle else q, color="k", label=name)
        ax.set_ylabel(f"{name} [deg]" if angle else f"{name} [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Joint coordinates")
    return fig


def plot_muscle_forces(result: SimulationResult) -> Figure:
    """Excitation and activation (top) and tendon force ``F_SE`` (bottom) of every muscle."""
    tr = result.muscles
    fig = _figure(2, height=2.6)
    ax_a, ax_f = fig.subplots(2, 1, sharex=True)
    for j, (name, color) in enumerate(zip(tr.names, _colors(len(tr.names)))):
        ax_a.plot(result.t, tr.a[:, j], color=color, label=f"{name} a")
        ax_a.plot(result.t, tr.u[:, j], color=color, ls=":", lw=1)
        ax_f.plot(result.t, tr.f_se[:, j], color=color, label=name)
    ax_a.set_ylabel("activation a (solid)\nexcitation u (dotted) [1]")
    top = float(max(np.max(tr.u), np.max(tr.a))) if tr.u.size else 1.0
    ax_a.set_ylim(-0.02, min(1.02, max(0.1, 1.15 * top)))
    ax_f.set_ylabel("tendon force F_SE [N]")
    ax_f.set_xlabel("time [s]")
    for ax in (ax_a, ax_f):
        ax.grid(alpha=0.3)
    ax_f.legend(loc="upper right", fontsize="small", ncol=min(4, len(tr.names)))
    fig.suptitle("Muscle activation and force")
    return fig


def plot_fibre_lengths(result: SimulationResult) -> Figure:
    """Fibre length ``l_ce / l_opt`` of every muscle (1 = the top of the force-length curve)."""
    tr = result.muscles
    l_opt = np.asarray(result.meta.get("l_opt", np.ones(len(tr.names))))
    fig = _figure(1, height=3.2)
    ax = fig.subplots()
    for j, (name, color) in enumerate(zip(tr.names, _colors(len(tr.names)))):
        ax.plot(result.t, tr.l_ce[:, j] / l_opt[j], color=color, label=name)
    ax.axhline(1.0, color="0.4", lw=0.8, ls="--", label="l_opt")
    ax.set_ylabel("fibre length l_ce / l_opt [1]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small", ncol=min(4, len(tr.names) + 1))
    fig.suptitle("Fibre lengths")
    return fig


def plot_moment_arms(result: SimulationResult) -> Figure:
    """Moment arm ``-dL/dq`` of every muscle about every dof it crosses, over time.

    Rotational dofs in cm, slide dofs dimensionless; positive where tension increases the
    coordinate (docs/model.md §6).
    """
    if result.moment_arms is None:
        raise ValueError("moment arms were not recorded; simulate(..., moment_arms=True)")
    arms = result.moment_arms
    # a path that does not cross a joint has an arm of round-off size (MuJoCo's Jacobian
    # difference of two points on the same body); 1e-9 m separates it from any real arm
    crosses = np.abs(arms).max(axis=0) > _ARM_TOL  # (n_muscles, n_dof)
    dofs = [j for j in range(arms.shape[2]) if crosses[:, j].any()]
    fig = _figure(max(1, len(dofs)))
    axes = fig.subplots(max(1, len(dofs)), 1, sharex=True, squeeze=False)[:, 0]
    colors = _colors(len(result.names))
    for ax, j in zip(axes, dofs):
        dof = result.dof_names[j]
        angle = _is_angle(result, dof.split(":")[0])
        scale, unit = (100.0, "cm") if angle else (1.0, "1")
        for i, name in enumerate(result.names):
            if crosses[i, j]:
                ax.plot(result.t, scale * arms[:, i, j], color=colors[i], label=name)
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_ylabel(f"{dof} moment arm [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Moment arms (positive: tension increases the coordinate)")
    return fig


FIGURES = {
    "joint_angles.png": (plot_joint_angles,
                         "Joint coordinates over time (hinges in degrees, slides in metres)."),
    "muscle_forces.png": (plot_muscle_forces,
                          "Excitation, activation and tendon force of every muscle."),
    "fibre_lengths.png": (plot_fibre_lengths,
                          "Fibre length of every muscle relative to its optimal length."),
    "moment_arms.png": (plot_moment_arms,
                        "Moment arm of every muscle about each joint it crosses, over time."),
}
"""File name -> (plot function, one-sentence caption)."""


def save_figures(result: SimulationResult, directory: str | os.PathLike[str], *,
                 dpi: int = 110) -> list[tuple[str, str]]:
    """Write the figures of :data:`FIGURES` as PNG into ``directory``.

    The moment-arm figure is skipped when they were not recorded. Returns ``(file name,
    caption)`` pairs, names relative to ``directory``.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (plot, caption) in FIGURES.items():
        if plot is plot_moment_arms and result.moment_arms is None:
            continue
        fig = plot(result)
        fig.savefig(out / name, dpi=dpi)
        written.append((name, caption))
    return written
