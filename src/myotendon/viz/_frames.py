"""Frames of a planned video, drawn by MuJoCo's renderer and encoded (MP4 or GIF).

This file is the part of :mod:`myotendon.viz.render` that touches OpenGL. It imports nothing
of myotendon, so that it also runs as a script in a child process
(``python _frames.py JOB STATUS``) whose ``MUJOCO_GL`` is set before MuJoCo is imported: MuJoCo
reads that variable once, when it is first imported, and a process cannot change its OpenGL
back end afterwards.

A *job* is a plain dict (pickled for the child): the render model (``model``), one ``qpos``
row per frame, the colours of the model's tendons per frame (``tendon_ids``, ``tendon_rgba``),
extra lines between body points (``lines``, ``line_rgba``, ``line_width``; muscles that are no
MuJoCo tendon), the camera (``camera``), a text per frame, a legend image, the size, the frame
rate and the output (``path``, ``format``, ``frame_ms``).
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import sys
import tempfile
from typing import Any

import numpy as np

GL_UNAVAILABLE = 3
"""The child's exit code when no OpenGL context could be made (the parent tries the next
back end)."""


class GLUnavailable(RuntimeError):
    """MuJoCo's renderer could not make an OpenGL context with this back end."""


@contextlib.contextmanager
def _quiet_stderr():
    """Send file descriptor 2 to a temporary file (libraries print there while probing a back
    end); yields a function that returns what was printed."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lambda: (tmp.seek(0), tmp.read().decode(errors="replace"))[1]
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


def open_renderer(model, width: int, height: int):
    """``mujoco.Renderer`` of ``model``, or :class:`GLUnavailable` saying why not."""
    import mujoco

    with _quiet_stderr() as printed:
        try:
            renderer = mujoco.Renderer(model, height, width)
        except Exception as e:  # the back ends fail in many ways: ImportError, FatalError, ...
            text = printed().strip().splitlines()
            raise GLUnavailable(f"{type(e).__name__}: {e}".strip()
                                + (f" ({text[-1]})" if text else "")) from None
    return renderer


def _camera(job: dict[str, Any], k: int):
    import mujoco

    spec = job["camera"]
    cam = mujoco.MjvCamera()
    if spec["mode"] == "fixed":
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = int(spec["id"])
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.azimuth, cam.elevation = float(spec["azimuth"]), float(spec["elevation"])
        cam.distance = float(spec["distance"])
        cam.lookat[:] = spec["lookat"][k]
    return cam


def _add_lines(scene, model, data, job: dict[str, Any], k: int) -> None:
    """Capsules between body points (muscles drawn as lines), appended to the scene."""
    import mujoco

    for i, (body_a, point_a, body_b, point_b) in enumerate(job["lines"]):
        if scene.ngeom >= scene.maxgeom:
            return
        a = data.xpos[body_a] + data.xmat[body_a].reshape(3, 3) @ np.asarray(point_a)
        b = data.xpos[body_b] + data.xmat[body_b].reshape(3, 3) @ np.asarray(point_b)
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, int(mujoco.mjtGeom.mjGEOM_CAPSULE), np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), np.asarray(job["line_rgba"][k, i], dtype=np.float32))
        mujoco.mjv_connector(geom, int(mujoco.mjtGeom.mjGEOM_CAPSULE), float(job["line_width"]),
                             a, b)
        scene.ngeom += 1


def _overlay(pixels: np.ndarray, text: str, legend: np.ndarray | None, font):
    """The frame with its time stamp (top left) and the colour legend (top right)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(pixels)
    if legend is not None:
        leg = Image.fromarray(legend)
        img.paste(leg, (img.width - leg.width - 8, 8), leg)
    draw = ImageDraw.Draw(img)
    x, y = 10, 8
    box = draw.textbbox((x, y), text, font=font)
    draw.rectangle((box[0] - 4, box[1] - 3, box[2] + 4, box[3] + 3), fill=(255, 255, 255))
    draw.text((x, y), text, fill=(20, 20, 20), font=font)
    return img


class _Writer:
    """MP4 through imageio-ffmpeg (H.264, yuv420p) or GIF through Pillow."""

    def __init__(self, job: dict[str, Any]):
        self.format, self.path, self.fps = job["format"], job["path"], float(job["fps"])
        self.frames: list = []
        self.durations = [int(d) for d in job.get("frame_ms") or []]
        if self.format == "mp4":
            import imageio_ffmpeg

            self.gen = imageio_ffmpeg.write_frames(
                self.path, (job["width"], job["height"]), fps=float(job["fps"]), codec="libx264",
                pix_fmt_out="yuv420p", quality=7, macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-movflags", "+faststart"])
            self.gen.send(None)

    def add(self, img) -> None:
        if self.format == "mp4":
            self.gen.send(np.ascontiguousarray(np.asarray(img.convert("RGB"))))
        else:
            self.frames.append(img.convert("P", palette=1, colors=255))  # 1: ADAPTIVE

    def close(self) -> None:
        if self.format == "mp4":
            self.gen.close()
        elif self.frames:
            self.frames[0].save(self.path, format="GIF", save_all=True,
                                append_images=self.frames[1:],
                                duration=self.durations or round(1000 / self.fps),
                                loop=0, optimize=False, disposal=1)


def render_frames(job: dict[str, Any], renderer=None) -> int:
    """Draw and encode every frame of ``job``; returns the number of frames.

    ``renderer`` is an open ``mujoco.Renderer`` of ``job["model"]`` (:func:`open_renderer`
    makes one; it is closed here either way).
    """
    import mujoco
    from PIL import ImageFont

    model = job["model"]
    if renderer is None:
        renderer = open_renderer(model, job["width"], job["height"])
    try:
        data = mujoco.MjData(model)
        option = mujoco.MjvOption()
        option.sitegroup[:] = 0  # sites are the paths' anchor points: not drawn
        option.flags[mujoco.mjtVisFlag.mjVIS_TENDON] = 1
        font = ImageFont.load_default(size=max(12, job["height"] // 28))
        writer = _Writer(job)
        n = len(job["qpos"])
        bar = None
        if job.get("progress"):
            from tqdm import tqdm

            bar = tqdm(total=n, unit="frame", desc=job.get("desc", "rendering"), leave=False,
                       mininterval=0.2, file=sys.stderr)
        tendon_ids = np.asarray(job["tendon_ids"], dtype=np.int64)
        try:
            for k in range(n):
                data.qpos[:] = job["qpos"][k]
                mujoco.mj_fwdPosition(model, data)
                if len(tendon_ids):
                    model.tendon_rgba[tendon_ids] = job["tendon_rgba"][k]
                renderer.update_scene(data, camera=_camera(job, k), scene_option=option)
                # shadows more than double the time of a frame drawn in software (llvmpipe)
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                if job["lines"]:
                    _add_lines(renderer.scene, model, data, job, k)
                writer.add(_overlay(renderer.render(), job["texts"][k], job.get("legend"), font))
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        writer.close()
    finally:
        renderer.close()
    return n


def main(argv: list[str]) -> int:
    """The child: read the job, render it, write ``{"ok": ...}`` to the status file."""
    job_path, status_path = argv[1], argv[2]
    with open(job_path, "rb") as f:
        job = pickle.load(f)
    try:
        renderer = open_renderer(job["model"], job["width"], job["height"])
    except GLUnavailable as e:
        status, code = {"ok": False, "gl": True, "error": str(e)}, GL_UNAVAILABLE
    else:
        try:
            status, code = {"ok": True, "frames": render_frames(job, renderer)}, 0
        except Exception as e:
            status, code = {"ok": False, "gl": False, "error": f"{type(e).__name__}: {e}"}, 1
    with open(status_path, "w") as f:
        json.dump(status, f)
    return code


if __name__ == "__main__":
    code = main(sys.argv)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skips the GL libraries' destructors, which print at interpreter exit
