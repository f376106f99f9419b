"""Animation of a planar model as a GIF, drawn with Matplotlib (works on any machine).

Bodies are drawn from their geoms (capsules as thick lines, spheres and cylinders seen end-on as
circles, boxes as outlines), muscle paths as lines through MuJoCo's tendon path points (sites and
wrapping tangent points, ``wrap_xpos``), coloured by activation on a scale from 0 to the run's
peak activation (shown by the colour bar). The drawing plane is the one
perpendicular to the model's hinge axes (the plane of motion), seen from the side. The GIF is
written through a temporary name and a rename; ``progress=True`` shows a bar over the frames.

>>> import tempfile, os
>>> import myotendon.mujoco as mm
>>> from myotendon.viz.animate import animate
>>> model = mm.load_builtin("hanging_mass")
>>> result = model.simulate(0.1, excitation=0.3)
>>> path = os.path.join(tempfile.mkdtemp(), "mass.gif")
>>> animate(model, result, path, max_frames=5)
5
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from numpy.typing import NDArray

from myotendon.errors import bad
from myotendon.files import atomic_path
from myotendon.viz.style import style
from myotendon.mujoco.model import MusculoskeletalModel
from myotendon.mujoco.result import SimulationResult

__all__ = ["animate", "draw_pose", "projection"]

_CMAP = "coolwarm"
_CAPSULE, _CYLINDER = int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_SPHERE, _BOX = int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_BOX)


def projection(model: MusculoskeletalModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """In-plane unit vectors ``(horizontal, vertical)`` of the plane of motion.

    The plane's normal is the world axis closest to the mean hinge axis at ``qpos0`` (the y
    axis when there are no hinges); the vertical is world z unless z is the normal.
    """
    m = model.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    hinges = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]
    axis = np.abs(d.xaxis[hinges]).sum(axis=0) if hinges else np.array([0.0, 1.0, 0.0])
    normal = int(np.argmax(axis))
    eye = np.eye(3)
    if normal == 2:
        return eye[0], eye[1]
    horizontal = eye[1 - normal] if normal in (0, 1) else eye[0]
    return horizontal, eye[2]


def _project(points: NDArray, h: NDArray, v: NDArray) -> NDArray:
    return np.stack([points @ h, points @ v], axis=-1)


def _body_segments(m: mujoco.MjModel, d: mujoco.MjData, h: NDArray, v: NDArray):
    """Projected line segments (with widths) and circles (centre, radius) of the geoms."""
    normal = np.cross(h, v)
    lines, widths, circles = [], [], []
    for g in range(m.ngeom):
        if m.geom_rgba[g, 3] < 0.05:
            continue
        kind = int(m.geom_type[g])
        pos = d.geom_xpos[g]
        mat = d.geom_xmat[g].reshape(3, 3)
        size = m.geom_size[g]
        if kind in (_CAPSULE, _CYLINDER):
            axis = mat[:, 2]
            if abs(axis @ normal) > 0.9:  # seen end-on: a circle
                circles.append((_project(pos, h, v), size[0]))
                continue
            ends = np.array([pos - size[1] * axis, pos + size[1] * axis])
            lines.append(_project(ends, h, v))
            widths.append(size[0])
        elif kind == _SPHERE:
            circles.append((_project(pos, h, v), size[0]))
        elif kind == _BOX:
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)]) * size
            world = pos + corners @ mat.T
            p2 = _project(world, h, v)
            lo, hi = p2.min(axis=0), p2.max(axis=0)
            rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]],
                             [lo[0], lo[1]]])
            for k in range(4):
                lines.append(rect[k:k + 2])
                widths.append(0.002)
    return lines, widths, circles


def _muscle_paths(model: MusculoskeletalModel, d: mujoco.MjData, h: NDArray, v: NDArray):
    """Projected polyline of each muscle's tendon (pulleys split into separate pieces)."""
    paths = []
    # MuJoCo stores the path points flat: wrap_obj (nwrap x 2) and wrap_xpos (nwrap x 6) hold
    # two points per row, and ten_wrapadr / ten_wrapnum index single points
    all_objs = d.wrap_obj.reshape(-1)
    all_pts = d.wrap_xpos.reshape(-1, 3)
    for t in model.tendon_ids:
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        objs = all_objs[adr:adr + num]
        pts = all_pts[adr:adr + num]
        keep = objs != -2  # -2 marks a pulley (a break in the path)
        paths.append(_project(pts[keep], h, v))
    return paths


def draw_pose(model: MusculoskeletalModel, qpos: NDArray, activation: NDArray, ax,
              plane=None) -> None:
    """Draw one pose on a Matplotlib axes: bodies and muscle paths coloured by activation."""
    from matplotlib import colormaps
    from matplotlib.patches import Circle

    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_fwdPosition(m, d)
    h, v = plane if plane is not None else projection(model)
    lines, widths, circles = _body_segments(m, d, h, v)
    ax.add_collection(LineCollection(lines, linewidths=[max(1.0, 150 * w) for w in widths],
                                     colors="0.55", capstyle="round", zorder=1))
    for centre, radius in circles:
        ax.add_patch(Circle(centre, radius, facecolor="0.8", edgecolor="0.4", zorder=1))
    cmap = colormaps[_CMAP]
    for path, a in zip(_muscle_paths(model, d, h, v), activation):
        ax.plot(path[:, 0], path[:, 1], color=cmap(float(a)), lw=2.2, zorder=2)


def animate(model: MusculoskeletalModel, result: SimulationResult,
            path: str | os.PathLike[str], *, max_frames: int = 80, fps: float | None = None,
            dpi: int = 80, title: str | None = None, progress: bool = False) -> int:
    """Write a GIF of the run: bodies as lines, muscle paths coloured by activation.

    ``max_frames`` evenly spaced frames (fewer if fewer steps were recorded); ``fps`` defaults
    to real time (clipped to 5 to 30 frames per second); ``progress`` shows a bar over the
    frames on stderr. Returns the number of frames written.
    """
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 1:
        raise bad("max_frames", "an integer >= 1", max_frames)
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle

    m = model.mj_model
    d = mujoco.MjData(m)
    h, v = projection(model)
    n_frames = min(max_frames, len(result.t))
    frames = np.unique(np.linspace(0, len(result.t) - 1, n_frames).round().astype(int))
    duration = float(result.t[-1] - result.t[0])
    if fps is None:
        fps = float(np.clip(len(frames) / duration, 5.0, 30.0)) if duration > 0 else 10.0

    # the view: every position the bodies and paths take, with a margin
    extent = []
    for k in frames[:: max(1, len(frames) // 20)].tolist() + [frames[-1]]:
        d.qpos[:] = result.qpos[k]
        mujoco.mj_fwdPosition(m, d)
        lines, _, circles = _body_segments(m, d, h, v)
        extent += [p for seg in lines for p in seg] + [c for c, _ in circles]
        extent += [p for path in _muscle_paths(model, d, h, v) for p in path]
    extent = np.array(extent)
    lo, hi = extent.min(axis=0), extent.max(axis=0)
    pad = 0.08 * max(hi - lo) + 0.02

    with style():  # the package's one figure style (fonts, line widths)
        fig = Figure(figsize=(5.2, 5.0))
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0.12, 0.1, 0.66, 0.8))
        cax = fig.add_axes((0.82, 0.1, 0.035, 0.8))
        cmap = colormaps[_CMAP]
        a_rec = result.muscles.a
        # colour scale up to the run's peak activation (rounded up to 0.05), so that low but
        # different activations stay distinguishable; the colour bar gives the scale
        a_top = float(np.clip(np.ceil(a_rec.max() * 20.0) / 20.0, 0.1, 1.0))
        norm = Normalize(0.0, a_top)
        fig.colorbar(ScalarMappable(norm, cmap=cmap), cax=cax, label="activation a [0-1]")
        names = ("x", "y", "z")
        h_name, v_name = names[int(np.argmax(np.abs(h)))], names[int(np.argmax(np.abs(v)))]

        body_lines = LineCollection([], colors="0.55", capstyle="round", zorder=1)
        ax.add_collection(body_lines)
        muscle_lines = LineCollection([], linewidths=2.4, zorder=2)
        ax.add_collection(muscle_lines)
        circle_patches: list = []
        label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{h_name} [m]")
        ax.set_ylabel(f"{v_name} [m]")
        ax.set_title(title or Path(model.source).stem)

        def update(i: int):
            k = int(frames[i])
            d.qpos[:] = result.qpos[k]
            mujoco.mj_fwdPosition(m, d)
            lines, widths, circles = _body_segments(m, d, h, v)
            body_lines.set_segments(lines)
            body_lines.set_linewidths([max(1.0, 150 * w) for w in widths])
            for patch in circle_patches:
                patch.remove()
            circle_patches.clear()
            for centre, radius in circles:
                circle_patches.append(ax.add_patch(
                    Circle(centre, radius, facecolor="0.8", edgecolor="0.4", zorder=1)))
            muscle_lines.set_segments(_muscle_paths(model, d, h, v))
            muscle_lines.set_colors([cmap(norm(float(a))) for a in a_rec[k]])
            label.set_text(f"t = {result.t[k]:.2f} s")
            return [body_lines, muscle_lines, label, *circle_patches]

        anim = FuncAnimation(fig, update, frames=len(frames), blit=False)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(frames), unit="frame", desc="animating", leave=False, mininterval=0.2)
        try:
            with atomic_path(path) as tmp:
                anim.save(str(tmp), writer=PillowWriter(fps=fps), dpi=dpi,
                          progress_callback=None if bar is None else (lambda i, n: bar.update(1)))
        finally:
            if bar is not None:
                bar.close()
    return len(frames)
