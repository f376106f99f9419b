"""Gait figures of a walk: ground forces, joint angles and activations over the gait cycle,
and the stick figure as an animated GIF.

Every curve over the gait cycle is the mean (line) and ± one standard deviation (band) across
the steady strides of the left leg, from its touchdown (0 %) to its next one (100 %); the
vertical line marks the mean toe-off. Figures are Matplotlib ``Figure`` objects on the Agg
canvas (no pyplot).

>>> from myotendon.walker import walk
>>> from myotendon.walker.figures import plot_grf
>>> fig = plot_grf(walk(duration=0.3))          # too short for a stride: says so
>>> fig.axes[0].get_title()
'vertical ground reaction force (no steady strides)'
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from myotendon.files import atomic_path
from myotendon.walker.gait import BW, HUMAN_COT, WalkResult, cycle, liftoffs, muscle_power, strides
from myotendon.walker.model import LEGS, MUSCLES

__all__ = ["animate_walk", "plot_activations", "plot_angles", "plot_grf", "plot_metabolic",
           "save_gait_figures"]

PCT = np.linspace(0.0, 100.0, 101)


def _figure(rows: int, cols: int, width: float = 7.5, height: float = 2.4) -> Figure:
    fig = Figure(figsize=(width, 0.5 + height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    fig.subplots(rows, cols, squeeze=False)
    return fig


def _toe_off(res: WalkResult, leg: int = 0) -> float | None:
    """Mean toe-off of ``leg`` in % of its gait cycle."""
    lo = liftoffs(res.leg_contact(leg))
    pct = []
    for a, b in strides(res, leg):
        inside = lo[(lo > a) & (lo < b)]
        if len(inside):
            pct.append(100.0 * (res.t[inside[0]] - res.t[a]) / (res.t[b] - res.t[a]))
    return float(np.mean(pct)) if pct else None


def _band(ax, curves: np.ndarray, color: str, label: str | None = None) -> None:
    mean, sd = curves.mean(axis=0), curves.std(axis=0)
    ax.fill_between(PCT, mean - sd, mean + sd, color=color, alpha=0.25, lw=0)
    ax.plot(PCT, mean, color=color, lw=1.8, label=label)


def _finish(ax, res: WalkResult, ylabel: str, title: str, n: int) -> None:
    ax.set_xlim(0, 100)
    ax.set_ylabel(ylabel)
    ax.set_title(title if n else f"{title} (no steady strides)")
    to = _toe_off(res) if n else None
    if to is not None:
        ax.axvline(to, color="0.5", lw=0.8, ls="--")
    ax.grid(alpha=0.3)


def _subtitle(res: WalkResult, n: int) -> str:
    m = res.metrics
    speed = m.get("speed")
    speed_txt = "" if speed is None or np.isnan(speed) else f", {speed:.2f} m/s"
    return (f"gains {res.meta['gains']}, {res.meta['ground']} ground, dt {res.meta['dt'] * 1e3:g} "
            f"ms: mean ± sd of {n} strides (left leg){speed_txt}")


def plot_grf(res: WalkResult) -> Figure:
    """Vertical and horizontal ground reaction force on the left leg over the gait cycle
    [body weights]."""
    fig = _figure(2, 1)
    ax_v, ax_h = fig.axes
    curves = cycle(res, res.grf[:, 0, :] / BW)
    n = len(curves)
    if n:
        _band(ax_v, curves[:, :, 1], "C0")
        _band(ax_h, curves[:, :, 0], "C3")
    ax_h.axhline(0.0, color="0.3", lw=0.6)
    _finish(ax_v, res, "vertical GRF [BW]", "vertical ground reaction force", n)
    _finish(ax_h, res, "horizontal GRF [BW]", "horizontal ground reaction force (+ forward)", n)
    ax_h.set_xlabel("gait cycle [%] (left touchdown to left touchdown)")
    fig.suptitle(_subtitle(res, n), fontsize=9)
    return fig


def plot_angles(res: WalkResult) -> Figure:
    """Hip, knee and ankle angles of the left leg over the gait cycle, clinical convention
    [deg]: hip flexion = 180 - phi34, knee flexion = 180 - phi23, ankle dorsiflexion = 90 -
    phi12 (Geyer's inner angles)."""
    fig = _figure(3, 1, height=2.0)
    clinical = np.degrees(np.stack([np.pi - res.angles[:, 0, 2], np.pi - res.angles[:, 0, 1],
                                    np.pi / 2 - res.angles[:, 0, 0]], axis=-1))
    curves = cycle(res, clinical)
    n = len(curves)
    labels = [("hip flexion [deg]", "hip"), ("knee flexion [deg]", "knee"),
              ("ankle dorsiflexion [deg]", "ankle")]
    for j, ax in enumerate(fig.axes):
        if n:
            _band(ax, curves[:, :, j], f"C{j}")
        _finish(ax, res, labels[j][0], labels[j][1], n)
    fig.axes[-1].set_xlabel("gait cycle [%] (left touchdown to left touchdown)")
    fig.suptitle(_subtitle(res, n), fontsize=9)
    return fig


def plot_activations(res: WalkResult) -> Figure:
    """Each left-leg muscle's activation (and, thin, its excitation) over the gait cycle."""
    fig = _figure(4, 2, height=1.9)
    idx = [res.names.index(f"{m}_{LEGS[0]}") for m in MUSCLES]
    act = cycle(res, res.muscles["a"][:, idx])
    exc = cycle(res, res.muscles["u"][:, idx])
    n = len(act)
    for j, muscle in enumerate(MUSCLES):
        ax = fig.axes[j]
        if n:
            ax.plot(PCT, exc[:, :, j].mean(axis=0), color="0.55", lw=0.8, label="excitation")
            _band(ax, act[:, :, j], "C2", "activation")
        _finish(ax, res, "[0-1]", muscle, n)
        ax.set_ylim(0, 1.02)
    fig.axes[0].legend(fontsize=7, loc="upper right")
    ax = fig.axes[-1]
    ax.axis("off")
    ax.text(0.02, 0.5, _subtitle(res, n).replace(": ", ":\n"), fontsize=8, va="center")
    for ax in fig.axes[-3:-1]:
        ax.set_xlabel("gait cycle [%]")
    return fig


def plot_metabolic(res: WalkResult) -> Figure:
    """Each left-leg muscle's metabolic power [W] over the gait cycle (its total rate by the
    walk's energy model, from the recorded states), with the walk's gross cost of transport
    beside the human one."""
    fig = _figure(4, 2, height=1.9)
    rates = muscle_power(res)
    idx = [res.names.index(f"{m}_{LEGS[0]}") for m in MUSCLES]
    power = cycle(res, rates["total"][:, idx])
    n = len(power)
    model = res.meta.get("energy") or "wang2012"
    for j, muscle in enumerate(MUSCLES):
        ax = fig.axes[j]
        if n:
            _band(ax, power[:, :, j], "C4")
            ax.set_ylim(bottom=0.0)
        _finish(ax, res, "power [W]", muscle, n)
    ax = fig.axes[-1]
    ax.axis("off")
    m = res.metrics
    cot = m.get("cost_of_transport")
    lines = [_subtitle(res, n).replace(": ", ":\n"), f"metabolic model: {model}"]
    if cot is not None and np.isfinite(cot):
        lines.append(f"gross cost of transport {cot:.2f} J/(kg m)\n(humans about "
                     f"{HUMAN_COT[0]:g}-{HUMAN_COT[1]:g} near 1.3 m/s)")
        lines.append(f"gross metabolic power {m['metabolic_power']:.2f} W/kg (basal included)")
    ax.text(0.02, 0.5, "\n".join(lines), fontsize=8, va="center")
    for ax in fig.axes[-3:-1]:
        ax.set_xlabel("gait cycle [%]")
    return fig


def _segments(res: WalkResult, r: int) -> list[np.ndarray]:
    """Line strips (x, z) of the stick figure at row ``r``: trunk, and per leg
    hip-knee-ankle-heel-ball-ankle."""
    q = res.qpos[r]
    hip = np.array([q[0], q[1]])
    top = hip + 0.8 * np.array([np.sin(q[2]), np.cos(q[2])])
    strips = [np.array([hip, top])]
    for leg in range(2):
        a_thigh = q[2] + q[3 + 3 * leg]
        knee = hip + 0.5 * np.array([-np.sin(a_thigh), -np.cos(a_thigh)])
        a_shank = a_thigh + q[4 + 3 * leg]
        ankle = knee + 0.5 * np.array([-np.sin(a_shank), -np.cos(a_shank)])
        heel, ball = res.points[r, 2 * leg], res.points[r, 2 * leg + 1]
        strips.append(np.array([hip, knee, ankle, heel, ball, ankle]))
    return strips


def animate_walk(res: WalkResult, path: str | os.PathLike[str], *, seconds: float = 4.0,
                 fps: int = 25) -> Path:
    """The stick figure over the last ``seconds`` of the walk as a GIF (left leg blue, right
    red, the ground force on each leg as an arrow, 1 body weight = 0.5 m)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    t_end = res.t[-1]
    times = np.arange(max(0.0, t_end - seconds), t_end + 1e-9, 1.0 / fps)
    rows = np.searchsorted(res.t, times).clip(0, len(res.t) - 1)
    fig = Figure(figsize=(6.0, 3.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    colors = ["0.25", "C0", "C3"]
    lines = [ax.plot([], [], color=c, lw=3 if i == 0 else 2.2, solid_capstyle="round")[0]
             for i, c in enumerate(colors)]
    arrows = [ax.plot([], [], color=c, lw=1.2)[0] for c in colors[1:]]
    ax.axhline(0.0, color="0.4", lw=1)
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, 1.9)
    title = ax.set_title("")

    def draw(i):
        r = rows[i]
        for line, strip in zip(lines, _segments(res, r)):
            line.set_data(strip[:, 0], strip[:, 1])
        for leg, arrow in enumerate(arrows):
            base = res.points[r, 2 * leg:2 * leg + 2].mean(axis=0)
            f = res.grf[r, leg] / BW * 0.5
            arrow.set_data([base[0], base[0] + f[0]], [0.0, f[1]])
        x = res.qpos[r, 0]
        ax.set_xlim(x - 1.6, x + 1.6)
        title.set_text(f"t = {res.t[r]:.2f} s")
        return [*lines, *arrows, title]

    anim = FuncAnimation(fig, draw, frames=len(rows), blit=False)
    with atomic_path(path) as tmp:
        anim.save(str(tmp), writer=PillowWriter(fps=fps))
    return Path(path)


FIGURES = {"gait_grf.png": plot_grf, "gait_angles.png": plot_angles,
           "gait_activations.png": plot_activations, "gait_metabolic.png": plot_metabolic}
"""The gait figures and their file names."""


def save_gait_figures(res: WalkResult, folder: str | os.PathLike[str], *,
                      animation: bool = True, dpi: int = 130) -> list[Path]:
    """Write :data:`FIGURES` (PNG) and, with ``animation``, ``walk.gif`` into ``folder``."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, plot in FIGURES.items():
        fig = plot(res)
        with atomic_path(out / name) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
        written.append(out / name)
    if animation:
        written.append(animate_walk(res, out / "walk.gif"))
    return written
