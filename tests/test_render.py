"""Videos rendered by MuJoCo offscreen (myotendon.viz.render): frames of the arm whose muscle
colours follow activation, MP4 and GIF, the walker, the choice of back end and the 2-D fallback.

The rendering tests need an OpenGL back end (EGL or OSMesa here; ``.ci/run`` installs Debian's
libosmesa6 where it can): where none works they skip, saying which library is missing.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from PIL import Image, ImageSequence

import myotendon.mujoco as mm
from myotendon.errors import ParameterError
from myotendon.viz import render as R


@pytest.fixture(scope="module")
def arm_step():
    """The planar arm, relaxed for 0.1 s, then every muscle fully excited: activation rises
    from 0.01 to near 1 by 0.4 s."""
    arm = mm.load_builtin("planar_arm")
    result = arm.simulate(0.4, lambda t: np.full(arm.n_muscles, 0.01 if t < 0.1 else 1.0),
                          key="rest")
    assert result.success
    return arm, result


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(im)]


def _render_or_skip(*args, **kwargs) -> R.Rendered:
    try:
        return R.render(*args, fallback=False, **kwargs)
    except R.RenderError as e:
        if "no OpenGL back end" in str(e):
            pytest.skip(f"no OpenGL back end for offscreen rendering here: {e}")
        raise


def _reddish(img: np.ndarray) -> int:
    return int(np.sum(img[..., 0] - img[..., 2] > 60))


def _bluish(img: np.ndarray) -> int:
    return int(np.sum(img[..., 2] - img[..., 0] > 60))


def test_arm_muscle_colours_follow_activation(arm_step, tmp_path):
    arm, result = arm_step
    out = _render_or_skip(result, tmp_path / "arm.gif", model=arm, fps=10, width=240, height=180)
    frames = _frames(out.path)
    assert out.backend in R.BACKENDS and out.frames == len(frames) == 5
    assert frames[0].shape == (180, 240, 3)
    # the legend (top right) holds both ends of the scale in every frame: look below it
    low, high = frames[0][60:], frames[-1][60:]
    a = result.muscles.a
    assert a[0].max() < 0.05 and a[-1].min() > 0.8
    # relaxed: the muscles are drawn blue, none red; fully active: red, hardly any blue
    assert _bluish(low) > 150 and _reddish(low) < 10, (_bluish(low), _reddish(low))
    assert _reddish(high) > 150 and _bluish(high) < 0.2 * _bluish(low), (_reddish(high), _bluish(high))


def test_mp4_frames_size_and_rate(arm_step, tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="MP4 needs the optional extra 'video'")
    import imageio_ffmpeg

    arm, result = arm_step
    out = _render_or_skip(result, tmp_path / "arm.mp4", model=arm, fps=20, speed=0.5,
                          width=160, height=120)
    reader = imageio_ffmpeg.read_frames(str(out.path))
    meta = next(reader)
    frames = list(reader)
    # 0.4 s shown at half speed: 0.8 s of video at 20 frames/s, both ends included
    assert out.frames == len(frames) == 17
    assert tuple(meta["size"]) == (160, 120) and meta["fps"] == pytest.approx(20.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.mp4"]


def test_walker_renders_with_floor_and_following_camera(tmp_path):
    from myotendon.walker import walk

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Numba's compile notes
        res = walk(duration=0.6)
    out = _render_or_skip(res, tmp_path / "walk.gif", fps=5, width=160, height=120)
    frames = _frames(out.path)
    assert out.frames == len(frames) == 4
    # the hip travels ~0.7 m; the camera follows it, so the body stays near the middle
    for f in frames:
        body = np.argwhere(np.abs(f[40:, :, 0] - f[40:, :, 2]) > 60)  # the coloured muscles
        assert len(body) > 20
        assert 40 < body[:, 1].mean() < 120


def test_fallback_says_what_is_missing_and_writes_the_2d_animation(arm_step, tmp_path, monkeypatch):
    arm, result = arm_step
    if R._in_this_process() is not None:
        pytest.skip("MUJOCO_GL was set for this process: its back end is the only one tried")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("MUJOCO_GL", "glfw")  # a display back end, with no display
    out = R.render(result, tmp_path / "arm.mp4", model=arm, fps=10)
    assert out.fallback and out.backend == "2-D"
    assert "glfw" in out.note and "display" in out.note and "arm.gif" in out.note
    assert out.path == tmp_path / "arm.gif" and len(_frames(out.path)) == out.frames
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.gif"]
    with pytest.raises(R.RenderError, match="no OpenGL back end"):
        R.render(result, tmp_path / "again.gif", model=arm, fallback=False)
    assert not (tmp_path / "again.gif").exists()


@pytest.mark.parametrize("kwargs, match", [
    ({"path": "x.avi"}, "path must be a file ending in .mp4 or .gif"),
    ({"fps": 0}, "fps must be a number in"),
    ({"fps": float("nan")}, "fps must be a number in"),
    ({"speed": -1}, "speed must be"),
    ({"width": 15}, "width must be an integer"),
    ({"path": "x.mp4", "width": 161}, "even numbers"),
    ({"camera": "nope"}, "camera must be"),
    ({"t_start": 0.3, "t_end": 0.2}, "t_start < t_end"),
])
def test_bad_arguments_name_the_field_and_write_nothing(arm_step, tmp_path, kwargs, match):
    arm, result = arm_step
    path = tmp_path / kwargs.pop("path", "x.gif")
    with pytest.raises(ParameterError, match=match):
        R.render(result, path, model=arm, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_result_of_another_kind_is_refused():
    with pytest.raises(ParameterError, match="result must be a SimulationResult"):
        R.render(object(), "x.gif")


def test_resample_interpolates_and_renormalizes_quaternions():
    t = np.array([0.0, 1.0])
    q = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    out = R.resample(t, q, np.array([0.5]), quaternions=(0,))
    assert np.allclose(out, [[np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0]])


def test_frame_ms_keeps_the_clock():
    ms = R._frame_ms(300, 30.0)
    assert sum(ms) == 10000 and set(ms) <= {30, 40}


# --- the command line ----------------------------------------------------------------------


def test_run_video_writes_the_rendered_video_and_says_how(tmp_path):
    import json

    from click.testing import CliRunner

    from myotendon.cli.run import run

    res = CliRunner().invoke(run, ["hanging_mass", "--duration", "0.2", "--video", "mass.gif",
                                   "--video-fps", "10", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    video = json.loads((tmp_path / "summary.json").read_text())["video"]
    if video["backend"] == "2-D":
        pytest.skip(f"no OpenGL back end here: {video['note']}")
    assert video["file"] == "mass.gif" and video["frames"] == 3
    assert len(_frames(tmp_path / "mass.gif")) == 3


@pytest.mark.parametrize("args, match", [
    (["--video", "sub/x.mp4"], "must be a file name ending in .mp4 or .gif"),
    (["--video", "x.avi"], "must be a file name ending in .mp4 or .gif"),
    (["--video", "animation.gif", "--gif"], "another file the command writes"),
    (["--video", "x.gif", "--video-speed", "0"], "video-speed"),
])
def test_run_video_bad_options_are_usage_errors(tmp_path, args, match):
    from click.testing import CliRunner

    from myotendon.cli.run import run

    res = CliRunner().invoke(run, ["hanging_mass", "--duration", "0.1", *args, "--out",
                                   str(tmp_path / "o")])
    assert res.exit_code == 2 and match in res.output, res.output
    assert not (tmp_path / "o").exists()


def test_view_without_a_display_says_so(monkeypatch):
    from click.testing import CliRunner

    from myotendon.cli.view import display_missing, view

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    res = CliRunner().invoke(view, ["planar_arm", "--excitation", "0.1"])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert "no display" in res.output and "--video out.mp4" in res.output
    assert display_missing() in res.output
    bad = CliRunner().invoke(view, ["planar_arm", "--excitation", "1.5"])
    assert bad.exit_code == 2 and "must be in [0, 1]" in bad.output
