"""Figures of model import: converted MuJoCo muscles beside MuJoCo's, OpenSim paths beside ours.

>>> from myotendon.interop import convert, mujoco_example
>>> from myotendon.interop.fidelity import conversion_fidelity
>>> fig = plot_conversion_fidelity(conversion_fidelity(convert(mujoco_example()), n=11))
>>> len(fig.axes)
4
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from myotendon.viz.style import figure, panel_label, style

__all__ = ["plot_conversion_fidelity", "plot_path_fidelity"]

MAX_PANELS = 12
"""At most this many muscles get a panel; in larger models, the ones that differ most."""


def _grid(k: int) -> tuple[int, int]:
    cols = min(4, k)
    return math.ceil(k / cols), cols


def plot_conversion_fidelity(fid: Any, title: str = ""):
    """One panel per muscle (the :data:`MAX_PANELS` largest active differences where there
    are more): tension at full activation and passive [F_max] against the muscle-tendon length
    over MuJoCo's length range, ours solid and MuJoCo's dashed."""
    order = np.argsort(-np.nan_to_num(fid.max_active, nan=np.inf))
    shown = sorted(order[:MAX_PANELS]) if len(fid.names) > MAX_PANELS else range(len(fid.names))
    shown = list(shown)
    rows, cols = _grid(len(shown))
    with style():
        fig = figure(2.6 * cols, 2.1 * rows + 0.6)
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
        for ax, j in zip(axes, shown):
            x = fid.l_mtu[:, j] * 100.0
            fm = fid.f_max[j]
            ax.plot(x, fid.active_ours[:, j] / fm, color="C0", label="active, ours")
            ax.plot(x, fid.active_mujoco[:, j] / fm, color="C0", ls="--", label="active, MuJoCo")
            ax.plot(x, fid.passive_ours[:, j] / fm, color="C3", label="passive, ours")
            ax.plot(x, fid.passive_mujoco[:, j] / fm, color="C3", ls="--",
                    label="passive, MuJoCo")
            tag = " (fallback)" if fid.fallback[j] else ""
            panel_label(ax, f"{fid.names[j]}{tag}")
            ax.text(0.02, 0.97, f"RMS {fid.rms_active[j]:.3f}, max {fid.max_active[j]:.3f}",
                    transform=ax.transAxes, fontsize=7, va="top")
            ax.set_xlabel("muscle-tendon length [cm]")
            ax.set_ylabel("tension [F_max]")
            ax.set_ylim(bottom=0.0, top=max(1.25, 1.1 * float(np.nanmax(
                np.r_[fid.active_ours[:, j], fid.active_mujoco[:, j]] / fm))))
        for ax in axes[len(shown):]:
            ax.set_visible(False)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=4)
        more = (f"; the {len(shown)} of {len(fid.names)} muscles that differ most"
                if len(shown) < len(fid.names) else "")
        fig.suptitle(f"{title}Converted muscles beside MuJoCo's, static, over the joint range "
                     f"(active: a = 1; RMS, max |difference| in F_max){more}", fontsize=9)
    return fig


def plot_path_fidelity(fid: Any, title: str = "", before: Any = None):
    """Per muscle: the largest length difference [mm] to OpenSim over each sweep, and the
    largest moment-arm difference [mm], as bars (see :mod:`myotendon.interop.osim`); hatched
    bars are function paths, and ``before`` (the same check with every muscle on its MuJoCo
    tendon) marks where those muscles' tendons were."""
    names = list(fid.names)
    y = np.arange(len(names))
    kinds = list(fid.kinds) if fid.kinds else ["tendon"] * len(names)
    with style():
        fig = figure(7.0, 1.1 + 0.22 * len(names))
        ax1, ax2 = fig.subplots(1, 2, sharey=True)
        colors = ["C1" if w else "C0" for w in fid.wraps]
        hatches = ["////" if k == "function" else "" for k in kinds]
        panels = ((ax1, fid.max_length_mm, None if before is None else before.max_length_mm),
                  (ax2, fid.max_arm_mm, None if before is None else before.max_arm_mm))
        for ax, vals, old in panels:
            bars = ax.barh(y, vals, color=colors, edgecolor="white", lw=0.0)
            for bar, h in zip(bars, hatches):
                bar.set_hatch(h)
            top = float(np.max(vals))
            if old is not None:
                sel = [k for k in range(len(names)) if kinds[k] == "function"]
                ax.scatter(old[sel], y[sel], marker="o", s=14, facecolors="none",
                           edgecolors="0.25", lw=0.8, zorder=3,
                           label="as a MuJoCo tendon" if ax is ax2 else None)
                for k in sel:
                    ax.plot([vals[k], old[k]], [k, k], color="0.6", lw=0.6, zorder=2)
                top = max(top, float(np.max(old[sel]))) if sel else top
            ax.axvline(1.0, color="0.4", lw=0.8, ls="--")
            ax.axvline(3.0, color="0.4", lw=0.8, ls=":")
            ax.set_xscale("symlog", linthresh=0.01)
            ax.set_xlim(0.0, 10 ** math.ceil(math.log10(max(10.0, top * 3))))
            for k, v in enumerate(vals):
                ax.text(max(v, 0.0) * 1.1 + 0.002, k - 0.25, f"{v:.2g}", va="center",
                        fontsize=6.5)
        ax1.set_yticks(y, names)
        ax1.invert_yaxis()
        ax1.set_xlabel("max |length difference| [mm]")
        panel_label(ax1, "(a) muscle-tendon length")
        ax2.set_xlabel("max |moment-arm difference| [mm]")
        panel_label(ax2, "(b) moment arms")
        if before is not None and "function" in kinds:
            ax2.legend(loc="lower right", fontsize=6.5, frameon=False)
        fig.suptitle(f"{title}imported paths against OpenSim over each coordinate's range\n"
                     f"(orange: the path wraps; hatched: function path; dashed 1 mm, dotted 3 mm)",
                     fontsize=9)
    return fig
