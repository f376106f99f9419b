"""The planar-arm demonstration: flex the elbow, then extend it; figures and an animation.

:func:`flex_extend_excitation` is the excitation pattern, :func:`arm_demo` runs it on the
shipped planar arm (``myotendon/data/planar_arm.xml``) and writes the figures of
:mod:`myotendon.mujoco.plots` and a GIF (:mod:`myotendon.mujoco.animate`).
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


def arm_demo(out_dir: pathlib.Path, progress: bool = False) -> list[tuple[str, str]]:
    """Run the planar arm with the flex-then-extend pattern; write figures and a GIF.

    Writes ``arm_joint_angles.png``, ``arm_muscle_forces.png``, ``arm_fibre_lengths.png``,
    ``arm_moment_arms.png`` and ``arm.gif`` into ``out_dir`` (created if needed). Returns
    ``(file name relative to out_dir, one-sentence caption)`` for each.
    """
    from myotendon.mujoco.animate import animate
    from myotendon.mujoco.model import load_builtin
    from myotendon.mujoco.plots import (
        plot_fibre_lengths,
        plot_joint_angles,
        plot_moment_arms,
        plot_muscle_forces,
    )

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    arm = load_builtin("planar_arm")
    pattern = flex_extend_excitation(arm.names)
    result = arm.simulate(DEMO_DURATION, pattern, key=DEMO_KEY, progress=progress)
    elbow = np.degrees(result.joint("elbow")["qpos"])
    peak = float(elbow.max())
    low = float(elbow[(result.t > 1.5) & (result.t < 2.7)].min())
    figures = [
        ("arm_joint_angles.png", plot_joint_angles,
         (f"Planar arm, shoulder and elbow angles: the elbow flexes to {peak:.0f} deg while "
          f"the flexors are excited (0.3-1.5 s), then the triceps extend it to {low:.0f} deg "
          f"(1.5-2.7 s).")),
        ("arm_muscle_forces.png", plot_muscle_forces,
         ("Planar arm, excitation, activation and tendon force of the seven muscles during the "
          "flex-then-extend pattern.")),
        ("arm_fibre_lengths.png", plot_fibre_lengths,
         ("Planar arm, fibre lengths relative to optimal: the flexor fibres shorten while the "
          "elbow flexes and the triceps fibres are stretched, then the reverse.")),
        ("arm_moment_arms.png", plot_moment_arms,
         ("Planar arm, moment arms about shoulder and elbow as the pose changes (positive: "
          "tension flexes the joint).")),
    ]
    written = []
    for name, plot, caption in figures:
        plot(result).savefig(out / name, dpi=110)
        written.append((name, caption))
    animate(arm, result, out / "arm.gif", max_frames=56,
            title="planar arm: flex, then extend the elbow")
    written.append(("arm.gif", ("Animation of the planar arm flexing then extending its elbow: "
                                "bones in grey, muscle paths coloured by activation (blue "
                                "relaxed, red the most active).")))
    return written
