"""Figures of a coupled run: joint angles, muscle forces, fibre lengths, moment arms.

Each ``plot_*`` function takes a :class:`~myotendon.mujoco.result.SimulationResult` and returns a
Matplotlib ``Figure`` in the package style (:mod:`myotendon.viz.style`); :func:`save_figures`
writes them all as PNG files, each through a temporary name and a rename. Curves that lie on
each other (two biceps heads with the same moment arm) are drawn once and named together in the
legend (``BIClong = BICshort``); legends sit beside the axes, never on the data.

>>> import myotendon.mujoco as mm
>>> from myotendon.viz.coupled import plot_joint_angles
>>> result = mm.load_builtin("hanging_mass").simulate(0.05, excitation=0.3)
>>> fig = plot_joint_angles(result)
>>> [ax.get_ylabel() for ax in fig.axes]
['lift position [m]']
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from myotendon.mujoco.result import SimulationResult
from myotendon.viz.style import (
    coincident_groups,
    color_cycle,
    figure,
    panel_label,
    plot_grouped,
    save_figure,
    style,
)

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

_BESIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}
"""Legend placement beside the axes (never over the data)."""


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
    with style():
        fig = figure(7.5, 0.8 + 2.0 * max(1, len(joints)))
        axes = fig.subplots(max(1, len(joints)), 1, sharex=True, squeeze=False)[:, 0]
        for ax, (name, col, angle) in zip(axes, joints):
            q = result.qpos[:, col]
            ax.plot(result.t, np.degrees(q) if angle else q, color="k", label=name)
            ax.set_ylabel(f"{name} angle [deg]" if angle else f"{name} position [m]")
        axes[-1].set_xlabel("time [s]")
        fig.suptitle("Joint coordinates")
    return fig


def plot_muscle_forces(result: SimulationResult) -> Figure:
    """Excitation and activation (top) and tendon force ``F_SE`` (bottom) of every muscle."""
    tr = result.muscles
    names = list(tr.names)
    colors = color_cycle(len(names))
    with style():
        fig = figure(8.5, 5.8)
        ax_a, ax_f = fig.subplots(2, 1, sharex=True)
        plot_grouped(ax_a, result.t, [tr.a[:, j] for j in range(len(names))], names, colors)
        for g in coincident_groups([tr.u[:, j] for j in range(len(names))]):
            ax_a.plot(result.t, tr.u[:, g[0]], color=colors[g[0]], ls=":", lw=1.0)
        ax_a.set_ylabel("activation a, excitation u [0-1]")
        top = float(max(np.max(tr.u), np.max(tr.a))) if tr.u.size else 1.0
        ax_a.set_ylim(-0.02, min(1.02, max(0.1, 1.15 * top)))
        panel_label(ax_a, "activation (solid) and excitation (dotted)")
        ax_a.legend(**_BESIDE)
        plot_grouped(ax_f, result.t, [tr.f_se[:, j] for j in range(len(names))], names, colors)
        ax_f.set_ylabel("tendon force F_SE [N]")
        ax_f.set_xlabel("time [s]")
        panel_label(ax_f, "tendon force")
        ax_f.legend(**_BESIDE)
        fig.suptitle("Muscle activation and force")
    return fig


def plot_fibre_lengths(result: SimulationResult) -> Figure:
    """Fibre length ``l_ce / l_opt`` of every muscle (1 = the top of the force-length curve)."""
    tr = result.muscles
    names = list(tr.names)
    l_opt = np.asarray(result.meta.get("l_opt", np.ones(len(names))))
    with style():
        fig = figure(8.5, 3.6)
        ax = fig.subplots()
        plot_grouped(ax, result.t, [tr.l_ce[:, j] / l_opt[j] for j in range(len(names))], names,
                     color_cycle(len(names)))
        ax.axhline(1.0, color="0.4", lw=0.8, ls="--", label="l_opt")
        ax.set_ylabel("fibre length l_CE / l_opt [l_opt]")
        ax.set_xlabel("time [s]")
        ax.legend(**_BESIDE)
        fig.suptitle("Fibre lengths")
    return fig


def plot_moment_arms(result: SimulationResult) -> Figure:
    """Moment arm ``-dL/dq`` of every muscle about every dof it crosses, over time.

    Rotational dofs in cm, slide dofs dimensionless (m per m); positive where tension increases
    the coordinate (docs/model.md §6).
    """
    if result.moment_arms is None:
        raise ValueError("moment arms were not recorded; simulate(..., moment_arms=True)")
    arms = result.moment_arms
    # a path that does not cross a joint has an arm of round-off size (MuJoCo's Jacobian
    # difference of two points on the same body); 1e-9 m separates it from any real arm
    crosses = np.abs(arms).max(axis=0) > _ARM_TOL  # (n_muscles, n_dof)
    dofs = [j for j in range(arms.shape[2]) if crosses[:, j].any()]
    colors = color_cycle(len(result.names))
    with style():
        fig = figure(8.5, 0.8 + 2.4 * max(1, len(dofs)))
        axes = fig.subplots(max(1, len(dofs)), 1, sharex=True, squeeze=False)[:, 0]
        for ax, j in zip(axes, dofs):
            dof = result.dof_names[j]
            angle = _is_angle(result, dof.split(":")[0])
            scale, unit = (100.0, "cm") if angle else (1.0, "m/m")
            which = [i for i in range(len(result.names)) if crosses[i, j]]
            plot_grouped(ax, result.t, [scale * arms[:, i, j] for i in which],
                         [result.names[i] for i in which], [colors[i] for i in which])
            ax.axhline(0.0, color="0.4", lw=0.8)
            ax.set_ylabel(f"{dof} moment arm [{unit}]")
            ax.legend(**_BESIDE)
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


def save_figures(result: SimulationResult, directory: str | os.PathLike[str]
                 ) -> list[tuple[str, str]]:
    """Write the figures of :data:`FIGURES` as PNG into ``directory`` (each atomically).

    The moment-arm figure is skipped when they were not recorded. Returns ``(file name,
    caption)`` pairs, names relative to ``directory``.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (plot, caption) in FIGURES.items():
        if plot is plot_moment_arms and result.moment_arms is None:
            continue
        save_figure(plot(result), out / name)
        written.append((name, caption))
    return written
