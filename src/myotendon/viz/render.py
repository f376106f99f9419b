"""Videos of coupled runs rendered by MuJoCo, offscreen: :func:`render`.

A video is drawn from the recorded states of a run (the arm, the hanging mass, a model of your
own, the walker): frames at a fixed rate, in real time or slowed down (``speed``), each the pose
interpolated between the recorded rows, the muscles coloured by activation (MuJoCo tendons
recoloured per frame; the walker's muscles, which have no tendon paths, as lines between the
segments they span), a time stamp and a colour legend. The camera looks at the plane of motion
from the side and follows the body horizontally (or is a named camera of the model). MP4 is
written through imageio-ffmpeg (the optional extra ``video``: ``pip install 'myotendon[video]'``,
whose wheel carries its own ffmpeg), GIF through Pillow; both through a temporary name and a
rename.

OpenGL back end: MuJoCo reads ``MUJOCO_GL`` once, when it is imported, so the frames are drawn
in a child process whose ``MUJOCO_GL`` is set, trying in order a display (GLFW, where
``DISPLAY`` or ``WAYLAND_DISPLAY`` is set), EGL and OSMesa; the first that opens a context draws
the video. A ``MUJOCO_GL`` that you set yourself is the only one tried, and then in this
process. Where none works, :func:`render` says which library is missing and writes the 2-D
Matplotlib animation instead (:mod:`myotendon.viz.animate`); :attr:`Rendered.note` says so.

>>> import tempfile, os
>>> import myotendon.mujoco as mm
>>> result = mm.load_builtin("hanging_mass").simulate(0.2, excitation=0.3)
>>> out = render(result, os.path.join(tempfile.mkdtemp(), "mass.gif"), fps=10, width=160,
...              height=120)
>>> out.frames
3
"""

from __future__ import annotations

import ctypes.util
import json
import logging
import math
import os
import pickle
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError, bad
from myotendon.files import atomic_path

__all__ = ["BACKENDS", "RenderError", "Rendered", "backend_candidates", "frame_times", "render",
           "resample", "video_encoder_missing"]

log = logging.getLogger(__name__)

BACKENDS = ("glfw", "egl", "osmesa")
"""MuJoCo's OpenGL back ends on Linux, in the order tried: a display, EGL, OSMesa."""

LIBRARIES = {
    "glfw": "a display (DISPLAY or WAYLAND_DISPLAY) that GLFW can open a window on",
    "egl": "libEGL with a Mesa or GPU driver (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)",
    "osmesa": "libOSMesa (Debian: libosmesa6)",
}
"""What each back end needs, as the messages name it."""

FORMATS = (".mp4", ".gif")
_CMAP = "coolwarm"
_FRAMES_SCRIPT = Path(__file__).with_name("_frames.py")
_working: list[str] = []  # the back end that worked in this process, once one has


class RenderError(RuntimeError):
    """Rendering failed after an OpenGL context was made (not a missing back end)."""


class _NoBackend(Exception):
    def __init__(self, reasons: list[str]):
        super().__init__("; ".join(reasons))
        self.reasons = reasons


@dataclass(frozen=True)
class Rendered:
    """What :func:`render` wrote: ``path``, ``frames`` at ``fps``, the ``backend`` that drew
    them (``"egl"``, ``"osmesa"``, ``"glfw"``, or ``"2-D"`` for the Matplotlib fallback) and,
    for the fallback, a ``note`` saying which library is missing."""

    path: Path
    frames: int
    fps: float
    backend: str
    note: str = ""

    @property
    def fallback(self) -> bool:
        return self.backend == "2-D"


# --- frame times and states ----------------------------------------------------------------


def frame_times(t_start: float, t_end: float, fps: float, speed: float = 1.0) -> NDArray[np.float64]:
    """Simulated times [s] of the frames of a video at ``fps`` frames per second of video,
    ``speed`` simulated seconds per second of video (1 real time, 0.25 four times slower).

    >>> frame_times(0.0, 1.0, 4).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> frame_times(0.0, 0.5, 4, speed=0.5).tolist()
    [0.0, 0.125, 0.25, 0.375, 0.5]
    """
    step = speed / fps
    n = int(math.floor((t_end - t_start) / step + 1e-9)) + 1
    return t_start + step * np.arange(n)


def resample(t: NDArray, rows: NDArray, times: NDArray, quaternions: tuple[int, ...] = ()
             ) -> NDArray[np.float64]:
    """``rows`` (recorded at increasing ``t``) linearly interpolated at ``times`` (held at the
    ends); the four columns from each index in ``quaternions`` renormalized (MuJoCo's free and
    ball joints).

    >>> resample(np.array([0.0, 1.0]), np.array([[0.0], [2.0]]), np.array([0.25, 2.0])).tolist()
    [[0.5], [2.0]]
    """
    rows = np.asarray(rows, dtype=np.float64)
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    nxt = np.minimum(idx + 1, len(t) - 1)
    span = t[nxt] - t[idx]
    w = np.where(span > 0, (times - t[idx]) / np.where(span > 0, span, 1.0), 0.0).clip(0.0, 1.0)
    out = rows[idx] + w[:, None] * (rows[nxt] - rows[idx])
    for q in quaternions:
        norm = np.linalg.norm(out[:, q:q + 4], axis=1, keepdims=True)
        out[:, q:q + 4] /= np.where(norm > 0, norm, 1.0)
    return out


def _quaternion_columns(m: mujoco.MjModel) -> tuple[int, ...]:
    cols = []
    for j in range(m.njnt):
        kind = int(m.jnt_type[j])
        if kind == int(mujoco.mjtJoint.mjJNT_FREE):
            cols.append(int(m.jnt_qposadr[j]) + 3)
        elif kind == int(mujoco.mjtJoint.mjJNT_BALL):
            cols.append(int(m.jnt_qposadr[j]))
    return tuple(cols)


# --- what is drawn: the render model, the muscles ------------------------------------------


@dataclass
class _Scene:
    """A run made drawable: the render model (the run's body with a sky, lights and, for the
    walker, a floor), the recorded ``t``, ``qpos`` and activations ``a``, each muscle's tendon
    (``tendon_ids``) or line between two body points (``lines``), and the body to follow."""

    model: mujoco.MjModel
    t: NDArray[np.float64]
    qpos: NDArray[np.float64]
    a: NDArray[np.float64]
    tendon_ids: NDArray[np.int64]
    lines: list[tuple[int, tuple[float, ...], int, tuple[float, ...]]]
    follow: int
    title: str
    fallback: Any  # (path, fps, seconds) -> frames written: the 2-D animation


def _decorate(spec: mujoco.MjSpec, *, floor: bool, width: int, height: int) -> mujoco.MjModel:
    """Compile ``spec`` with what a picture needs and the model may lack: a sky, a light, a
    floor (``floor``), an offscreen buffer of ``width`` x ``height``."""
    if not any(int(t.type) == int(mujoco.mjtTexture.mjTEXTURE_SKYBOX) for t in spec.textures):
        spec.add_texture(name="myotendon_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                         builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.97, 0.98, 1.0],
                         rgb2=[0.72, 0.76, 0.82], width=64, height=384)
    if not spec.lights:
        spec.worldbody.add_light(name="myotendon_key", pos=[0.0, -3.0, 4.0], dir=[0.3, 0.6, -0.8],
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                                 diffuse=[0.6, 0.6, 0.6], specular=[0.2, 0.2, 0.2],
                                 castshadow=False)
    if floor:
        spec.add_texture(name="myotendon_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                         builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.88, 0.88, 0.86],
                         rgb2=[0.78, 0.78, 0.76], width=256, height=256)
        mat = spec.add_material(name="myotendon_grid", texrepeat=[2.0, 2.0], texuniform=True,
                                emission=0.35)
        mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "myotendon_grid"
        spec.worldbody.add_geom(name="myotendon_floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                size=[0.0, 0.0, 0.05], material="myotendon_grid",
                                contype=0, conaffinity=0)
    g = spec.visual.global_
    g.offwidth, g.offheight = max(int(g.offwidth), width), max(int(g.offheight), height)
    return spec.compile()


def _coupled_scene(result, model, width: int, height: int) -> _Scene:
    from myotendon.mujoco.model import load

    if model is None:
        xml, table = result.meta.get("model"), result.meta.get("muscle_table")
        if not (xml and table and Path(xml).is_file() and Path(table).is_file()):
            raise ParameterError("render needs the run's model: pass model=, or keep the files "
                                 f"the run was made from (model {xml!r}, muscle table {table!r})")
        model = load(xml, muscles=table)
    m = model.mj_model
    if result.qpos.shape[1] != m.nq:
        raise bad("model", f"the run's model (nq = {result.qpos.shape[1]})", f"nq = {m.nq}")
    try:
        spec = mujoco.MjSpec.from_file(str(model.source))
        for t in spec.tendons:  # a little wider than the model's own: the muscles are the point
            t.width = max(float(t.width), 0.006)
        rm = _decorate(spec, floor=False, width=width, height=height)
        if rm.nq != m.nq:
            raise ValueError("the model file changed since it was loaded")
    except Exception as e:  # the file is gone or changed: draw the compiled model as it is
        log.info("rendering the compiled model without a sky (%s)", e)
        rm = pickle.loads(pickle.dumps(m))
        g = rm.vis.global_
        g.offwidth, g.offheight = max(int(g.offwidth), width), max(int(g.offheight), height)
    tendon_ids = np.array([mujoco.mj_name2id(rm, mujoco.mjtObj.mjOBJ_TENDON, n)
                           for n in model.tendons], dtype=np.int64)

    def fallback(path: Path, fps: float, seconds: float) -> int:
        from myotendon.viz.animate import animate

        return animate(model, result, path, max_frames=max(2, int(seconds * fps)), progress=False)

    return _Scene(rm, np.asarray(result.t), np.asarray(result.qpos), np.asarray(result.muscles.a),
                  tendon_ids, [], _follow_body(rm), Path(str(model.source)).stem, fallback)


_WALKER_LINES = {
    # muscle: (body, point in its frame), (body, point): a schematic of where each muscle runs
    # (the walker's muscles act through lever functions, not paths); x forward, z up at rest
    "SOL": (("shank", (-0.04, 0.0, -0.15)), ("foot", (-0.05, 0.0, 0.01))),
    "TA": (("shank", (0.04, 0.0, -0.12)), ("foot", (0.07, 0.0, 0.015))),
    "GAS": (("thigh", (-0.04, 0.0, -0.44)), ("foot", (-0.05, 0.0, 0.03))),
    "VAS": (("thigh", (0.045, 0.0, -0.18)), ("shank", (0.045, 0.0, -0.06))),
    "HAM": (("HAT", (-0.07, 0.0, -0.02)), ("shank", (-0.045, 0.0, -0.07))),
    "GLU": (("HAT", (-0.08, 0.0, 0.12)), ("thigh", (-0.045, 0.0, -0.14))),
    "HFL": (("HAT", (0.07, 0.0, 0.12)), ("thigh", (0.045, 0.0, -0.14))),
}
_WALKER_HIP_Y = 0.1  # the legs drawn apart (the model's are both at y = 0; its motion is planar)


def _walker_scene(result, width: int, height: int) -> _Scene:
    from importlib import resources

    from myotendon.walker.model import LEGS, MUSCLES, WalkerModel

    wm = WalkerModel()
    spec = mujoco.MjSpec.from_string(
        resources.files("myotendon.walker.data").joinpath(wm.XML).read_text())
    for leg, y in zip(LEGS, (_WALKER_HIP_Y, -_WALKER_HIP_Y)):
        spec.body(f"thigh_{leg}").pos = [0.0, y, 0.0]
    spec.body("HAT").add_geom(name="pelvis", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.05, 0, 0],
                              fromto=[0.0, -_WALKER_HIP_Y, 0.0, 0.0, _WALKER_HIP_Y, 0.0],
                              rgba=[0.7, 0.7, 0.75, 1.0], contype=0, conaffinity=0, mass=0)
    rm = _decorate(spec, floor=True, width=width, height=height)
    lines = []
    for leg in LEGS:
        y = _WALKER_HIP_Y if leg == "l" else -_WALKER_HIP_Y
        for muscle in MUSCLES:
            (ba, pa), (bb, pb) = _WALKER_LINES[muscle]
            ids = [mujoco.mj_name2id(rm, mujoco.mjtObj.mjOBJ_BODY, b if b == "HAT" else f"{b}_{leg}")
                   for b in (ba, bb)]
            # points on the HAT sit at the leg's hip (y); the legs' bodies are already there
            pa = (pa[0], y if ba == "HAT" else 0.0, pa[2])
            lines.append((ids[0], pa, ids[1], pb))

    def fallback(path: Path, fps: float, seconds: float) -> int:
        from myotendon.walker.figures import animate_walk

        fps2 = int(min(fps, 25))
        animate_walk(result, path, seconds=float(result.t[-1] - result.t[0]), fps=fps2)
        return len(np.arange(0.0, float(result.t[-1] - result.t[0]) + 1e-9, 1.0 / fps2))

    return _Scene(rm, np.asarray(result.t), np.asarray(result.qpos),
                  np.asarray(result.muscles["a"]), np.zeros(0, dtype=np.int64), lines,
                  mujoco.mj_name2id(rm, mujoco.mjtObj.mjOBJ_BODY, "HAT"), "GH2010 walker", fallback)


def _scene(result, model, width: int, height: int) -> _Scene:
    from myotendon.mujoco.result import SimulationResult

    if isinstance(result, SimulationResult):
        return _coupled_scene(result, model, width, height)
    from myotendon.walker.gait import WalkResult

    if isinstance(result, WalkResult):
        return _walker_scene(result, width, height)
    inner = getattr(result, "result", None)  # a result that carries a coupled run inside
    if isinstance(inner, SimulationResult):
        return _coupled_scene(inner, model, width, height)
    raise bad("result", "a SimulationResult (a coupled run) or a WalkResult (the walker)",
              type(result).__name__)


def _follow_body(m: mujoco.MjModel) -> int:
    """The first body with a slide or free joint (the one whose travel the camera follows),
    or -1 when no body travels (a model fixed to the world)."""
    for j in range(m.njnt):
        if int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            return int(m.jnt_bodyid[j])
    return -1


# --- the camera ------------------------------------------------------------------------------


def _plane(m: mujoco.MjModel) -> tuple[int, float, float]:
    """(index of the world axis normal to the plane of motion, azimuth, elevation) [deg]: the
    side view of a planar model, +x (or +y) to the right."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    hinges = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]
    axis = np.abs(d.xaxis[hinges]).sum(axis=0) if hinges else np.array([0.0, 1.0, 0.0])
    normal = int(np.argmax(axis))
    return normal, {0: 180.0, 1: 90.0, 2: 90.0}[normal], (-89.0 if normal == 2 else -8.0)


def _extent_points(m: mujoco.MjModel, d: mujoco.MjData) -> NDArray[np.float64]:
    """Points that bound what is drawn: each visible geom's ends (spheres: ± radius), the
    tendons' path points."""
    pts = []
    for g in range(m.ngeom):
        if m.geom_rgba[g, 3] < 0.05 or int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
            continue
        r = float(m.geom_rbound[g])
        if r > 5.0:
            continue
        pts += [d.geom_xpos[g] - r, d.geom_xpos[g] + r]
    if m.ntendon:
        n = int(np.sum(d.ten_wrapnum))
        keep = d.wrap_obj.reshape(-1)[:n] != -2  # -2 marks a pulley, no point
        pts += list(d.wrap_xpos.reshape(-1, 3)[:n][keep])
    return np.array(pts) if pts else np.zeros((1, 3))


def _camera(scene: _Scene, qpos: NDArray, camera: str, width: int, height: int,
            fps: float, speed: float) -> dict[str, Any]:
    m = scene.model
    if camera not in ("follow", "fixed"):
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam < 0:
            names = [m.camera(i).name for i in range(m.ncam)]
            raise bad("camera", f"'follow', 'fixed' or a camera of the model {names}", camera)
        return {"mode": "fixed", "id": cam}
    normal, azimuth, elevation = _plane(m)
    horizontal = 0 if normal != 0 else 1
    vertical = 2 if normal != 2 else 1
    d = mujoco.MjData(m)
    n = len(qpos)
    follow = scene.follow if camera == "follow" else -1
    centre = np.zeros((n, 3))
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    travel = np.zeros(n)
    for k in range(n):
        d.qpos[:] = qpos[k]
        mujoco.mj_fwdPosition(m, d)
        if follow >= 0:
            travel[k] = d.xpos[follow][horizontal]
    # the camera follows the body's travel smoothed over a second of simulated time, so that it
    # pans steadily through the body's sway (centred window, held at the ends)
    if follow >= 0 and np.ptp(travel) > 1e-3:
        window = max(1, int(round(fps / speed)))
        pad = np.pad(travel, (window // 2, window - 1 - window // 2), mode="edge")
        travel = np.convolve(pad, np.ones(window) / window, mode="valid")
    else:
        travel[:] = 0.0
    for k in np.unique(np.linspace(0, n - 1, min(n, 40)).round().astype(int)):
        d.qpos[:] = qpos[k]
        mujoco.mj_fwdPosition(m, d)
        pts = _extent_points(m, d)
        pts[:, horizontal] -= travel[k]
        lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    mid = (lo + hi) / 2.0
    centre[:] = mid
    centre[:, horizontal] = mid[horizontal] + travel
    fovy = math.radians(float(m.vis.global_.fovy))
    half_v = (hi[vertical] - lo[vertical]) / 2.0
    half_h = (hi[horizontal] - lo[horizontal]) / 2.0 / (width / height)
    distance = 1.1 * max(half_v, half_h, 0.05) / math.tan(fovy / 2.0) + (hi[normal] - lo[normal]) / 2
    return {"mode": "free", "azimuth": azimuth, "elevation": elevation, "distance": distance,
            "lookat": centre}


# --- colours and the legend ------------------------------------------------------------------


def _colour_scale(a: NDArray) -> float:
    """Top of the activation colour scale: the run's peak rounded up to 0.05, in [0.1, 1] (low
    but different activations stay distinguishable; the legend gives the scale)."""
    return float(np.clip(np.ceil(float(np.max(a)) * 20.0) / 20.0, 0.1, 1.0))


def _rgba(a: NDArray, a_top: float) -> NDArray[np.float32]:
    from matplotlib import colormaps

    return colormaps[_CMAP](np.clip(a / a_top, 0.0, 1.0)).astype(np.float32)


def _legend(a_top: float, height: int) -> NDArray[np.uint8]:
    """An RGBA image: the activation colour bar, 0 to ``a_top``, labelled."""
    from PIL import Image, ImageDraw, ImageFont

    size = max(11, height // 34)
    font = ImageFont.load_default(size=size)
    bar_w, bar_h = max(60, height // 4), max(8, height // 40)
    label = "activation"
    w = bar_w + 16
    h = bar_h + 2 * size + 18
    img = Image.new("RGBA", (w, h), (255, 255, 255, 225))
    grad = (_rgba(np.linspace(0.0, a_top, bar_w), a_top)[:, :3] * 255).astype(np.uint8)
    img.paste(Image.fromarray(np.repeat(grad[None], bar_h, axis=0)), (8, size + 8))
    draw = ImageDraw.Draw(img)
    draw.text((8, 3), label, fill=(20, 20, 20), font=font)
    draw.text((8, size + bar_h + 11), "0", fill=(20, 20, 20), font=font)
    top = f"{a_top:g}"
    draw.text((8 + bar_w - draw.textlength(top, font=font), size + bar_h + 11), top,
              fill=(20, 20, 20), font=font)
    return np.asarray(img)


# --- back ends ---------------------------------------------------------------------------------


def backend_candidates(environ: dict[str, str] | None = None) -> list[str]:
    """The back ends to try, in order: ``MUJOCO_GL`` alone when it is set; else a display
    (GLFW) where ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set, then EGL, then OSMesa.

    >>> backend_candidates({})
    ['egl', 'osmesa']
    >>> backend_candidates({"DISPLAY": ":0"})
    ['glfw', 'egl', 'osmesa']
    >>> backend_candidates({"MUJOCO_GL": "osmesa"})
    ['osmesa']
    """
    env = os.environ if environ is None else environ
    chosen = env.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return [chosen]
    display = bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))
    return [b for b in BACKENDS if b != "glfw" or display]


def _missing_library(backend: str) -> str:
    """Whether the library a back end loads is on the machine, as a short clause."""
    lib = {"egl": "EGL", "osmesa": "OSMesa"}.get(backend)
    if lib and ctypes.util.find_library(lib) is None:
        return f"lib{lib} is not installed"
    return ""


def video_encoder_missing(path: str | os.PathLike[str]) -> str:
    """Why a video cannot be written to ``path`` here ("" when it can): MP4 needs the optional
    extra ``video`` (imageio-ffmpeg)."""
    if Path(path).suffix.lower() != ".mp4":
        return ""
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return "MP4 needs imageio-ffmpeg: pip install 'myotendon[video]' (or write a .gif)"
    return ""


def _in_this_process() -> str | None:
    """The back end of this process when it was chosen by the user (``MUJOCO_GL`` set before
    MuJoCo was imported); else None (frames are drawn in a child process)."""
    from mujoco.rendering.classic import gl_context

    chosen = str(getattr(gl_context, "_MUJOCO_GL", "")).strip().lower()
    return chosen if chosen in BACKENDS else None


def _run_child(job: dict[str, Any], backend: str) -> tuple[bool, str]:
    """Draw ``job`` in a child process with ``MUJOCO_GL=backend``: (True, "") when written,
    (False, why) when the back end opened no context; :class:`RenderError` for a failure
    after it did."""
    with tempfile.TemporaryDirectory(prefix="myotendon-render-") as tmp:
        job_path, status_path = Path(tmp) / "job.pkl", Path(tmp) / "status.json"
        job_path.write_bytes(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
        env = dict(os.environ, MUJOCO_GL=backend)
        env.pop("PYOPENGL_PLATFORM", None)
        proc = subprocess.run([sys.executable, str(_FRAMES_SCRIPT), str(job_path), str(status_path)],
                              env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=None, check=False)
        try:
            status = json.loads(status_path.read_text())
        except (OSError, ValueError):
            status = {"ok": False, "gl": True,
                      "error": f"the renderer's process ended with exit code {proc.returncode}"}
    if status.get("ok"):
        return True, ""
    if status.get("gl"):
        return False, str(status.get("error", ""))
    raise RenderError(f"rendering with {backend} failed: {status.get('error')}")


def _draw(job: dict[str, Any]) -> tuple[str | None, list[str]]:
    """Draw ``job`` with the first back end that works: (back end, []) or (None, why each
    failed)."""
    from myotendon.viz import _frames

    here = _in_this_process()
    if here is not None:
        try:
            renderer = _frames.open_renderer(job["model"], job["width"], job["height"])
        except _frames.GLUnavailable as e:
            return None, [_why(here, str(e))]
        try:
            _frames.render_frames(job, renderer)
        except Exception as e:
            raise RenderError(f"rendering with {here} failed: {type(e).__name__}: {e}") from e
        return here, []
    reasons = []
    order = backend_candidates()
    order = [b for b in _working if b in order] + [b for b in order if b not in _working]
    for backend in order:
        ok, why = _run_child(job, backend)
        if ok:
            _working[:] = [backend]
            return backend, []
        reasons.append(_why(backend, why))
    return None, reasons


def _why(backend: str, error: str) -> str:
    """One clause: the back end, what it needs, and (when no library is plainly missing) the
    start of its error."""
    missing = _missing_library(backend)
    needs = LIBRARIES.get(backend, f"MUJOCO_GL={backend}")
    error = error.split("\n")[0]
    error = error if len(error) <= 90 else error[:87] + "..."
    return f"{backend}: {missing or 'no context'}, needs {needs}" + (f" [{error}]" if error and not missing else "")


# --- render ----------------------------------------------------------------------------------


def render(result, path: str | os.PathLike[str], *, model=None, fps: float = 30.0,
           speed: float = 1.0, width: int = 640, height: int = 480, camera: str = "follow",
           t_start: float | None = None, t_end: float | None = None, progress: bool = False,
           fallback: bool = True) -> Rendered:
    """Write a video of a run, rendered by MuJoCo offscreen, to ``path`` (``.mp4`` or ``.gif``).

    Parameters
    ----------
    result : SimulationResult or WalkResult
        A coupled run (:meth:`MusculoskeletalModel.simulate`) or a walk
        (:func:`myotendon.walker.walk`).
    model : MusculoskeletalModel, optional
        The run's model (default: loaded again from the files named in ``result.meta``).
    fps : float
        Frames per second of video, in [1, 120].
    speed : float
        Simulated seconds per second of video, in (0, 10]: 1 real time, 0.25 four times slower.
    width, height : int
        Frame size [pixels], each in [16, 4096] (MP4: even numbers).
    camera : str
        ``"follow"`` (side view of the plane of motion, following the body's horizontal travel),
        ``"fixed"`` (the same view, still) or the name of a camera of the model.
    t_start, t_end : float, optional
        The part of the run to show [s] (default: all of it).
    progress : bool
        A progress bar over the frames (stderr).
    fallback : bool
        Where no OpenGL back end works: write the 2-D Matplotlib animation instead (a GIF;
        beside ``path`` with the suffix ``.gif`` when an MP4 was asked for) and say so in
        :attr:`Rendered.note`; with ``fallback=False``, raise :class:`RenderError`.

    Returns
    -------
    Rendered
    """
    out = Path(path)
    if out.suffix.lower() not in FORMATS:
        raise bad("path", f"a file ending in {' or '.join(FORMATS)}", str(path))
    fps = _number("fps", fps, 1.0, 120.0)
    speed = _number("speed", speed, 1e-3, 10.0)
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int) or not 16 <= value <= 4096:
            raise bad(name, "an integer in [16, 4096]", value)
    fmt = out.suffix.lower()[1:]
    if fmt == "mp4" and (width % 2 or height % 2):
        raise bad("width and height", "even numbers for MP4 (H.264)", (width, height))
    missing = video_encoder_missing(out)
    if missing:
        raise ParameterError(missing)
    scene = _scene(result, model, width, height)
    t0 = float(scene.t[0]) if t_start is None else float(t_start)
    t1 = float(scene.t[-1]) if t_end is None else float(t_end)
    if not (scene.t[0] - 1e-9 <= t0 < t1 <= scene.t[-1] + 1e-9):
        raise bad("t_start, t_end", f"t_start < t_end within the run's [{scene.t[0]:g}, "
                  f"{scene.t[-1]:g}] s", (t_start, t_end))
    times = frame_times(t0, t1, fps, speed)
    qpos = resample(scene.t, scene.qpos, times, _quaternion_columns(scene.model))
    a = resample(scene.t, scene.a, times)
    a_top = _colour_scale(scene.a)
    rgba = _rgba(a, a_top)
    slow = "" if speed == 1.0 else (f"  ({1 / speed:g}x slower)" if speed < 1 else f"  ({speed:g}x faster)")
    job = {
        "model": scene.model, "qpos": qpos, "width": width, "height": height, "fps": fps,
        "format": fmt, "texts": [f"t = {t:.2f} s{slow}" for t in times],
        "legend": _legend(a_top, height), "tendon_ids": scene.tendon_ids,
        "tendon_rgba": rgba if len(scene.tendon_ids) else None,
        "lines": scene.lines, "line_rgba": rgba if scene.lines else None,
        "line_width": 0.012, "camera": _camera(scene, qpos, camera, width, height, fps, speed),
        "frame_ms": _frame_ms(len(times), fps) if fmt == "gif" else None,
        "progress": progress, "desc": f"rendering {out.name}",
    }
    try:
        with atomic_path(out) as tmp:
            job["path"] = str(tmp)
            backend, reasons = _draw(job)
            if backend is None:  # leaves no file behind
                raise _NoBackend(reasons)
        return Rendered(out, len(times), fps, backend)
    except _NoBackend as e:
        reasons = e.reasons
    note = ("no OpenGL back end for MuJoCo's offscreen renderer: " + "; ".join(reasons))
    if not fallback:
        raise RenderError(note)
    gif = out if fmt == "gif" else out.with_suffix(".gif")
    note += f"; wrote the 2-D animation {gif.name} instead"
    log.warning(note)
    frames = scene.fallback(gif, fps, (t1 - t0) / speed)
    return Rendered(gif, frames, fps, "2-D", note)


def _number(name: str, value: float, low: float, high: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise bad(name, f"a number in [{low:g}, {high:g}]", value) from None
    if not (math.isfinite(x) and low <= x <= high):
        raise bad(name, f"a number in [{low:g}, {high:g}]", value)
    return x


def _frame_ms(n: int, fps: float) -> list[int]:
    """GIF frame durations [ms]: GIF counts in 10 ms, so they alternate (30, 40, 30 ... at 30
    frames per second) to keep the video's clock on time.

    >>> _frame_ms(6, 30.0)
    [30, 40, 30, 30, 40, 30]
    """
    edges = np.round(np.arange(n + 1) * 100.0 / fps) * 10
    return np.diff(edges).astype(int).tolist()
