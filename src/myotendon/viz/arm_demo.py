"""The planar-arm demonstration: flex the elbow, then extend it; figures and an animation.

:func:`flex_extend_excitation` is the excitation pattern, :func:`arm_demo` runs it on the
shipped planar arm (``myotendon/data/planar_arm.xml``) and writes it as ``myotendon run``
writes a run: data files, the figures of :mod:`myotendon.viz.coupled` and a GIF
(:mod:`myotendon.viz.animate`).
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError

__all__ = ["DEMO_DURATION", "DEMO_KEY", "arm_demo", "flex_extend_excitation"]

DEMO_DURATION = 3.5
"""Simulated time of the demo [s]."""
DEMO_KEY = "rest"
"""Initial pose: the planar arm's keyframe near where the relaxed arm comes to rest
(shoulder 0.27 rad, elbow 1.0 rad; 15 and 57 deg)."""

ARM_VIDEOS = ("arm.mp4", "arm_3d.gif")
"""The demo arm run's video: MP4, or a GIF where no MP4 encoder is installed."""

FLEXORS = ("BIClong", "BICshort", "BRA")
EXTENSORS = ("TRIlong", "TRIlat")


def flex_extend_excitation(names: Sequence[str], *, baseline: float = 0.02,
                           flex: tuple[float, float, float] = (0.3, 1.5, 0.10),
                           extend: tuple[float, float, float] = (1.5, 2.7, 0.15),
                           shoulder: dict[str, float] | None = None
                           ) -> Callable[[float], NDArray[np.float64]]:
    """Excitation ``t -> u`` that flexes the elbow, then extends it.

    Every muscle gets ``baseline``; the elbow flexors (biceps heads, brachialis) get
    ``flex[2]`` for ``flex[0] <= t < flex[1]``, then the triceps heads ``extend[2]`` over
    ``extend[0] <= t < extend[1]``; the shoulder muscles hold a steady tone (``shoulder``,
    default anterior deltoid 0.08, posterior 0.05) so the arm does not swing freely.

    >>> u = flex_extend_excitation(["BIClong", "TRIlat"], shoulder={})
    >>> u(0.0).tolist(), u(1.0).tolist(), u(2.0).tolist()
    ([0.02, 0.02], [0.1, 0.02], [0.02, 0.15])
    """
    names = list(names)
    tone = {"DELTant": 0.08, "DELTpost": 0.05} if shoulder is None else dict(shoulder)
    for key in tone:
        if key not in names:
            raise ParameterError(f"shoulder muscle {key!r} is not among the muscles {names}")
    base = np.full(len(names), float(baseline))
    for key, value in tone.items():
        base[names.index(key)] = value
    flex_idx = [names.index(n) for n in FLEXORS if n in names]
    ext_idx = [names.index(n) for n in EXTENSORS if n in names]

    def excitation(t: float) -> NDArray[np.float64]:
        u = base.copy()
        if flex[0] <= t < flex[1]:
            u[flex_idx] = flex[2]
        elif extend[0] <= t < extend[1]:
            u[ext_idx] = extend[2]
        return u

    return excitation


def arm_demo(out_dir: pathlib.Path, progress: bool = False) -> list[tuple[str, str, list[str]]]:
    """Run the planar arm with the flex-then-extend pattern and write it as ``myotendon run``
    writes a run (:func:`myotendon.viz.report.write_run`: CSV with JSON sidecars, ``.sto``,
    the four figures, ``animation.gif``, the video ``arm.mp4`` rendered by MuJoCo (``arm_3d.gif``
    without the extra ``video``; where no OpenGL back end works, neither: the 2-D animation
    stands alone) and ``summary.json``) into ``out_dir`` (created if needed). Returns ``(figure file relative to out_dir, one-sentence caption, data files)``
    for each figure.
    """
    from myotendon.mujoco.model import load_builtin
    from myotendon.viz.report import write_run

    out = pathlib.Path(out_dir)
    arm = load_builtin("planar_arm")
    pattern = flex_extend_excitation(arm.names)
    result = arm.simulate(DEMO_DURATION, pattern, key=DEMO_KEY, progress=progress)
    result.raise_for_status()
    elbow = np.degrees(result.joint("elbow")["qpos"])
    peak = float(elbow.max())
    low = float(elbow[(result.t > 1.5) & (result.t < 2.7)].min())
    settings = {"model": "planar_arm (built in)", "excitation": "flex_extend_excitation (0.3-1.5 s "
                "flexors 0.10, 1.5-2.7 s triceps 0.15, baseline 0.02)", "duration": DEMO_DURATION,
                "key": DEMO_KEY}
    from myotendon.viz.render import video_encoder_missing

    video = ARM_VIDEOS[1] if video_encoder_missing(ARM_VIDEOS[0]) else ARM_VIDEOS[0]
    paths = write_run(arm, result, out, settings=settings, gif=True, gif_frames=56,
                      gif_title="planar arm: flex, then extend the elbow", progress=progress,
                      video=video, video_options={"fps": 25.0, "width": 640, "height": 480})
    data = [p.name for p in paths if p.suffix in (".csv", ".sto", ".json")]
    captions = {
        "joint_angles.png":
            (f"Planar arm, shoulder and elbow angles: the elbow flexes to {peak:.0f} deg while "
             f"the flexors are excited (0.3-1.5 s), then the triceps extend it to {low:.0f} deg "
             f"(1.5-2.7 s)."),
        "muscle_forces.png":
            ("Planar arm, excitation, activation and tendon force of the seven muscles during the "
             "flex-then-extend pattern; muscles driven alike share one activation line, named "
             "together in the legend."),
        "fibre_lengths.png":
            ("Planar arm, fibre lengths relative to optimal: the flexor fibres shorten while the "
             "elbow flexes and the triceps fibres are stretched, then the reverse."),
        "moment_arms.png":
            ("Planar arm, moment arms about shoulder and elbow as the pose changes (positive: "
             "tension flexes the joint); heads that share a path over a joint share a line "
             "(BIClong = BICshort at the elbow)."),
        "animation.gif":
            ("Animation of the planar arm flexing then extending its elbow: bones in grey, muscle "
             "paths coloured by activation (blue relaxed, red the most active)."),
        video:
            ("The same run rendered by MuJoCo (myotendon run ... --video arm.mp4), in real time: "
             "the muscles' tendons coloured by activation on the scale of the legend, the time "
             "stamp at the top left."),
    }
    import json

    if json.loads((out / "summary.json").read_text()).get("video", {}).get("backend") == "2-D":
        captions.pop(video, None)  # no OpenGL back end: the video is the 2-D animation again
    return [(p.name, captions[p.name], data) for p in paths if p.name in captions]
