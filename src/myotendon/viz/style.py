"""The one style of every figure: rc parameters, colours, a figure factory, atomic PNG saving,
and the checks every figure passes (legends clear of data, units on every axis).

Every figure of :mod:`myotendon.viz` is made by :func:`figure` inside :func:`style` and saved by
:func:`save_figure` (through a temporary file and a rename). Nothing here simulates.

>>> fig = figure(4.0, 3.0)
>>> ax = fig.subplots()
>>> _ = ax.plot([0, 1], [0, 1], label="x")
>>> _ = ax.legend(loc="lower right")
>>> legend_overlaps(fig)
[]
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DPI", "LINESTYLES", "MARKERS", "MUSCLE_COLORS", "STYLE", "act_color", "coincident_groups",
           "color_cycle", "figure", "legend_overlaps", "muscle_color", "panel_label", "plot_grouped", "save_figure",
           "signed_color", "style", "unlabelled_axes"]

STYLE: dict[str, Any] = {
    "font.size": 9, "axes.titlesize": 10, "axes.titleweight": "bold", "axes.labelsize": 9,
    "legend.fontsize": 7.5, "legend.frameon": False, "xtick.labelsize": 8, "ytick.labelsize": 8,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.6,
    "axes.spines.top": False, "axes.spines.right": False,
    "lines.linewidth": 1.6, "lines.markersize": 4.5, "figure.facecolor": "white",
}
"""Matplotlib rc parameters of every figure."""

DPI = 130
"""Resolution of saved PNGs [dots per inch]."""

_TAB10 = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
          "#7f7f7f", "#bcbd22", "#17becf"]
MUSCLE_COLORS: dict[str, str] = dict(zip(("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL"), _TAB10))
"""A fixed colour per preset muscle, the same in every figure."""

MARKERS = "osD^v<>ph*"
"""Marker per muscle (by position), so that points of different muscles stay apart in grey."""

LINESTYLES = ("-", "--", "-.", ":")
"""Line styles that tell curves apart where they lie on each other."""


def muscle_color(name: str, index: int = 0) -> str:
    """The muscle's colour: fixed for the presets, else by position."""
    return MUSCLE_COLORS.get(name, _TAB10[index % len(_TAB10)])


def color_cycle(n: int) -> list:
    """``n`` distinct colours (tab10, tab20 above ten)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def act_color(a: float) -> tuple:
    """Colour of an activation level: dark for 1, light for 0 (viridis)."""
    from matplotlib import colormaps

    return colormaps["viridis"](0.85 * (1.0 - a))


def signed_color(x: float, x_max: float) -> tuple:
    """Blue for shortening (``x < 0``), red for lengthening, darker for larger ``|x|``."""
    from matplotlib import colormaps

    level = 0.4 + 0.55 * min(abs(x) / x_max, 1.0) if x_max > 0 else 0.95
    return colormaps["Blues" if x < 0 else "Reds"](level)


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Context in which a figure gets the package style (:data:`STYLE`); use it around
    figure creation and saving."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        yield


def figure(width: float, height: float):
    """A Matplotlib figure on the Agg canvas (no pyplot, no GUI backend), constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def panel_label(ax, text: str) -> None:
    """The panel's title, left-aligned: ``(a) what it shows``."""
    ax.set_title(text, loc="left")


def save_figure(fig, path: str | os.PathLike[str], *, dpi: int = DPI) -> Path:
    """Save ``fig`` as PNG at ``path`` through a temporary file and a rename; returns the path."""
    from myotendon.files import atomic_path

    p = Path(path)
    with style(), atomic_path(p) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return p


# --- checks every figure passes (used by the tests) -------------------------------------------


def _every_axes(fig) -> list:
    """The figure's axes and their insets."""
    out = []
    for ax in fig.axes:
        out += [ax, *ax.child_axes]
    return out


def legend_overlaps(fig, *, samples: int = 400) -> list[str]:
    """Which legends cover data: for each legend inside an axes, the artists (lines, markers)
    with a drawn point inside the legend's box; ``[]`` when every legend is clear.

    Lines are sampled densely between their points (a segment crossing the box counts);
    returns ``"<panel title>: <legend> covers <label>"`` strings.
    """
    fig.canvas.draw()
    found = []
    for ax in _every_axes(fig):
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent().padded(-1.0)
        for line in ax.get_lines():
            if not line.get_visible() or line in legend.get_lines():
                continue
            xy = line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if line.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
                t = np.linspace(0.0, 1.0, max(2, samples // len(xy) + 2))[:, None, None]
                xy = (xy[:-1][None] * (1 - t) + xy[1:][None] * t).reshape(-1, 2)
            clip = ax.bbox
            inside_axes = ((xy[:, 0] >= clip.x0) & (xy[:, 0] <= clip.x1)
                           & (xy[:, 1] >= clip.y0) & (xy[:, 1] <= clip.y1))
            hit = inside_axes & ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1)
                                 & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1))
            if hit.any():
                found.append(f"{ax.get_title(loc='left') or ax.get_ylabel()}: legend covers "
                             f"{line.get_label()!r}")
    return found


def unlabelled_axes(fig) -> list[str]:
    """Axes whose y label does not name a quantity and a unit (``name [unit]``, the unit not
    alone): ``[]`` when every data axis has one."""
    import re

    bad = []
    for ax in _every_axes(fig):
        if not ax.get_lines() and not ax.collections and not ax.patches:
            continue
        label = " ".join(ax.get_ylabel().split())
        m = re.search(r"\[([^\]]+)\]", label)
        if m is None or not label[:m.start()].strip():
            bad.append(f"{ax.get_title(loc='left') or '(untitled)'}: y label {label!r}")
    return bad


# --- curves that lie on each other ------------------------------------------------------------


def coincident_groups(series, *, rtol: float = 2e-3) -> list[list[int]]:
    """Indices of ``series`` (equal-length 1-D arrays) grouped where the curves lie on each
    other: within ``rtol`` of the whole data range everywhere, i.e. closer than a plot can
    show. Groups keep the order of first appearance.

    >>> coincident_groups([np.array([0.0, 1.0]), np.array([0.0, 1.0 + 1e-6]), np.array([1.0, 0.0])])
    [[0, 1], [2]]
    """
    arrays = [np.asarray(s, dtype=float) for s in series]
    finite = [a[np.isfinite(a)] for a in arrays if a.size]
    span = max((float(f.max() - f.min()) for f in finite if f.size), default=0.0)
    scale = max((float(np.abs(f).max()) for f in finite if f.size), default=0.0)
    tol = rtol * (span if span > 0 else max(scale, 1e-300))
    groups: list[list[int]] = []
    for i, a in enumerate(arrays):
        for g in groups:
            b = arrays[g[0]]
            if a.shape == b.shape and np.all(np.abs(a - b) <= tol):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def plot_grouped(ax, x, series, names, colors, **kwargs) -> list[list[int]]:
    """Plot ``series`` against ``x``, one line per group of :func:`coincident_groups`, in the
    colour of its first member and labelled ``"A = B = C"``, so a line hidden under another is
    named in the legend. Returns the groups."""
    groups = coincident_groups(series)
    for g in groups:
        ax.plot(x, series[g[0]], color=colors[g[0]], label=" = ".join(names[i] for i in g), **kwargs)
    return groups
