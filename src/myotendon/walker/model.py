r"""The planar biped of Geyer & Herr 2010: body, angle map, muscles on lever paths, limits, falls.

The body is ``data/gh2010_walker.xml`` (seven segments, 80 kg; ``docs/walker.md`` §1). Its
hinges turn about ``+y`` (x forward, z up); the joint angles of the model's muscle and reflex
laws are Geyer's inner angles. **The map, written once here** (:data:`ANGLE_MAP`)::

    ankle  phi12 = pi/2 + q_ankle     (foot-shank, 90 deg neutral, plantarflexion increases it)
    knee   phi23 = pi   - q_knee      (shank-thigh, 180 deg straight, flexion decreases it)
    hip    phi34 = pi   + q_hip       (thigh-trunk, 180 deg straight, flexion decreases it)
    trunk  theta = q_trunk            (lean of the trunk's axis from vertical, > 0 forward)

so a torque that increases a Geyer angle is ``angle_sign`` times a generalized force on ``q``.

>>> import numpy as np
>>> w = WalkerModel()
>>> w.n_muscles, w.mj_model.nv, w.names[:3]
(14, 9, ('SOL_l', 'TA_l', 'GAS_l'))
>>> q = w.start_qpos()
>>> [round(float(np.degrees(a))) for a in geyer_angles(q, "l")]   # ankle, knee, hip
[85, 175, 175]
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.mujoco.contact import ContactSettings, add_contact_ground, set_contact_solref
from myotendon.mujoco.stages import LeverPaths, QposBounds, SoftLimits, lever_paths
from myotendon.params import MuscleSet
from myotendon.presets import geyer_herr_2010

__all__ = [
    "ANGLE_MAP", "BODY", "FALLS", "G", "GROUNDS", "HIP_HEIGHT_MIN", "LEGS", "LEVERS", "LIMITS",
    "MUJOCO_CONTACT", "MUSCLES", "POINTS", "StartState", "WalkerModel", "geyer_angles", "q_from_geyer",
]

G = 9.81
"""Gravity [m/s^2]."""

BODY = {"foot": 1.25, "shank": 3.5, "thigh": 8.5, "HAT": 53.5}
"""Segment masses [kg] (80 kg in all)."""
M_BODY = BODY["HAT"] + 2 * (BODY["foot"] + BODY["shank"] + BODY["thigh"])
M_LEG = BODY["foot"] + BODY["shank"] + BODY["thigh"]

LEGS = ("l", "r")
"""Leg suffixes: left (stance at the start), right."""

MUSCLES = ("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL")
"""The seven muscles of a leg, in the model's order (each leg's block; left then right)."""

POINTS = ("heel_l", "ball_l", "heel_r", "ball_r")
"""The contact points (sites), in the ground's order."""

GROUNDS = ("geyer", "mujoco")
"""Ground models: ``"geyer"`` (Geyer's ground as applied forces, the default) and
``"mujoco"`` (MuJoCo's own contact with :data:`MUJOCO_CONTACT`, ``docs/walker.md`` §5)."""


class JointMap(NamedTuple):
    """Geyer angle ``phi = offset + sign q`` [rad] of a hinge's coordinate ``q``."""

    offset: float
    sign: float


ANGLE_MAP = {"ankle": JointMap(np.pi / 2, 1.0), "knee": JointMap(np.pi, -1.0),
             "hip": JointMap(np.pi, 1.0)}
"""The Geyer <-> MuJoCo angle map (module docstring)."""


def q_from_geyer(joint: str, phi: float) -> float:
    """The hinge coordinate [rad] of a Geyer angle ``phi`` [rad] at ``joint``.

    >>> round(float(np.degrees(q_from_geyer("knee", np.radians(175.0)))), 6)
    5.0
    """
    offset, sign = ANGLE_MAP[joint]
    return (phi - offset) / sign


def geyer_angles(qpos: NDArray[np.float64], leg: str) -> tuple[float, float, float]:
    """``(phi12, phi23, phi34)`` [rad] of ``leg`` at the walker's ``qpos``."""
    adr = {"l": 3, "r": 6}[leg]
    return tuple(float(ANGLE_MAP[j].offset + ANGLE_MAP[j].sign * qpos[adr + i])
                 for i, j in enumerate(("hip", "knee", "ankle")))[::-1]


_D = np.radians
LEVERS = (
    # muscle, joint, r0 [m], phi_max [rad] (None: constant lever), phi_ref [rad], rho, s
    ("SOL", "ankle", 0.05, _D(110.0), _D(80.0), 0.5, -1.0),
    ("TA", "ankle", 0.04, _D(80.0), _D(110.0), 0.7, 1.0),
    ("GAS", "ankle", 0.05, _D(110.0), _D(80.0), 0.7, -1.0),
    ("GAS", "knee", 0.05, _D(140.0), _D(165.0), 0.7, 1.0),
    ("VAS", "knee", 0.06, _D(165.0), _D(125.0), 0.7, -1.0),
    ("HAM", "knee", 0.05, _D(180.0), _D(180.0), 0.7, 1.0),
    ("HAM", "hip", 0.08, None, _D(155.0), 0.7, -1.0),
    ("GLU", "hip", 0.10, None, _D(150.0), 0.5, -1.0),
    ("HFL", "hip", 0.10, None, _D(180.0), 0.5, 1.0),
)
"""Geyer & Herr 2010's muscle-joint links (``docs/model.md`` §6): ``s = -1`` extends the joint."""

LIMITS = {"ankle": (_D(70.0), _D(130.0)), "knee": (-np.inf, _D(175.0)),
          "hip": (-np.inf, _D(230.0))}
"""Soft limits in Geyer angles [rad] (lower, upper), engaging past them."""
LIMIT_K = 0.3 * 180.0 / np.pi
"""Soft-limit stiffness [N m/rad] (0.3 N m/deg)."""
LIMIT_W = _D(1.0)
"""Soft-limit relaxation speed [rad/s] (1 deg/s)."""

K_Z = M_BODY * G / 0.01
"""Geyer's vertical ground stiffness per contact point [N/m]: body weight over 1 cm."""
V_Z = 0.03
"""Geyer's vertical relaxation speed [m/s]."""

MUJOCO_CONTACT = ContactSettings(stiffness=K_Z, damping=K_Z * 0.0025 / V_Z, impedance=0.5,
                                 friction=0.9, radius=0.005, condim=3, cone="elliptic",
                                 impratio=1.0)
"""MuJoCo's contact for ``ground="mujoco"`` (``docs/walker.md`` §5): per point Geyer's
stiffness ``k_z`` and his damping ``k_z pen / v_z`` at the 2.5 mm sink of the body standing on
four points (6540 N s/m), a flat impedance 0.5, friction 0.9 (Geyer's sticking limit),
spheres of 5 mm, condim 3, an elliptic cone."""

FALLS = {"ankle": (_D(30.0), _D(170.0)), "knee": (_D(40.0), _D(185.0)),
         "hip": (_D(10.0), _D(260.0))}
"""A fall: a Geyer angle leaves its range [rad]."""
HIP_HEIGHT_MIN = 0.7
"""A fall: the hip below this height [m] (0.7 of the straight leg's 1 m; walking keeps it
above 0.85 m)."""


@dataclasses.dataclass(frozen=True)
class StartState:
    """The start of a walk: ``qpos``, ``qvel`` and the muscles' activation ``a0``."""

    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    a0: float


class WalkerModel:
    """The GH2010 biped as the coupled loop runs it: the MuJoCo body, 14 muscles on lever paths.

    Attributes are those :class:`~myotendon.mujoco.simulator.Simulator` reads: ``mj_model``,
    ``muscles`` (``SOL_l`` ... ``HFL_r``), ``names``, ``n_muscles``, ``joint_names``,
    ``dof_names``, and :meth:`paths_kind`.
    """

    XML = "gh2010_walker.xml"

    def __init__(self, xml: str | None = None, ground: str = "geyer"):
        if ground not in GROUNDS:
            raise ParameterError(f"ground must be one of {list(GROUNDS)}, got {ground!r}")
        text = resources.files("myotendon.walker.data").joinpath(xml or self.XML).read_text()
        self.ground = ground
        if ground == "mujoco":
            text = add_contact_ground(text, list(POINTS), MUJOCO_CONTACT)
        self.mj_model = mujoco.MjModel.from_xml_string(text)
        if ground == "mujoco":
            set_contact_solref(self.mj_model, list(POINTS), MUJOCO_CONTACT)
        self.source = xml or self.XML
        m = self.mj_model
        base = geyer_herr_2010()
        self.muscles = MuscleSet([dataclasses.replace(base[n], name=f"{n}_{leg}")
                                  for leg in LEGS for n in MUSCLES])
        self.joint_names = tuple(m.joint(j).name for j in range(m.njnt))
        self.dof_names = self.joint_names
        self.sites = {name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
                      for name in (*POINTS, "HAT_com")}

    @property
    def names(self) -> tuple[str, ...]:
        return self.muscles.names

    @property
    def n_muscles(self) -> int:
        return len(self.muscles)

    def metabolic_params(self):
        """Metabolic parameters of the 14 muscles (:class:`myotendon.energy.MetabolicParams`):
        each takes the slow-twitch fraction of its muscle's name without the leg's suffix
        (Wang 2012's table: SOL 0.81, TA 0.70, GAS 0.54, VAS 0.50, HAM 0.44, GLU 0.50, HFL
        0.50), masses from ``F_max`` and ``l_opt``."""
        from myotendon.energy import WANG2012_SLOW_TWITCH, MetabolicParams

        slow = {name: WANG2012_SLOW_TWITCH[name.rsplit("_", 1)[0]] for name in self.names}
        return MetabolicParams.for_muscles(self.muscles, slow_twitch=slow)

    def muscle_index(self, muscle: str, leg: str) -> int:
        """Index of ``muscle`` (``"SOL"`` ...) of ``leg`` (``"l"``/``"r"``)."""
        return LEGS.index(leg) * len(MUSCLES) + MUSCLES.index(muscle)

    def joint(self, joint: str, leg: str) -> tuple[int, int]:
        """``(qpos address, dof address)`` of ``joint`` (``"ankle"``, ``"knee"``, ``"hip"``,
        or ``"trunk"``, ``"x"``, ``"z"`` with any leg) of ``leg``."""
        name = joint if joint in ("trunk", "x", "z") else f"{joint}_{leg}"
        j = self.mj_model.joint(name).id
        return int(self.mj_model.jnt_qposadr[j]), int(self.mj_model.jnt_dofadr[j])

    def paths_kind(self) -> LeverPaths:
        """The 18 muscle-joint links of :data:`LEVERS`, per leg."""
        rows = []
        for leg in LEGS:
            for muscle, joint, r0, phi_max, phi_ref, rho, s in LEVERS:
                qadr, dadr = self.joint(joint, leg)
                offset, sign = ANGLE_MAP[joint]
                rows.append((self.muscle_index(muscle, leg), qadr, dadr, offset, sign, r0, rho,
                             0.0 if phi_max is None else phi_max, phi_ref, phi_max is not None,
                             s))
        cols = list(zip(*rows))
        return lever_paths(
            self.muscles.l_opt + self.muscles.l_slack, muscle=cols[0], qpos_adr=cols[1],
            dof_adr=cols[2], angle_offset=cols[3], angle_sign=cols[4], r0=cols[5], rho=cols[6],
            phi_max=cols[7], phi_ref=cols[8], has_max=cols[9], sign=cols[10])

    # --- limits and falls in MuJoCo's coordinates ------------------------------------------

    def _q_range(self, joint: str, low: float, high: float) -> tuple[float, float]:
        a, b = q_from_geyer(joint, low), q_from_geyer(joint, high)
        return (min(a, b), max(a, b))

    def soft_limits(self) -> SoftLimits:
        """The soft limits as MuJoCo-integrated forces (for ``ground="mujoco"``): the spring
        applied, the damping handed to MuJoCo's implicit joint damping."""
        lim = self.limits()
        n = len(lim["qpos"])
        return SoftLimits(lim["qpos"].astype(np.int64), lim["dof"].astype(np.int64),
                          lim["lower"].astype(np.float64), lim["upper"].astype(np.float64),
                          lim["k"].astype(np.float64), lim["w"].astype(np.float64), np.zeros(n))

    def limits(self) -> dict[str, NDArray]:
        """The soft limits as :func:`myotendon.mujoco.ground.geyer_ground` takes them."""
        out = {"qpos": [], "dof": [], "lower": [], "upper": [], "k": [], "w": []}
        for leg in LEGS:
            for joint, (low, high) in LIMITS.items():
                qadr, dadr = self.joint(joint, leg)
                lo, hi = self._q_range(joint, low, high)
                out["qpos"].append(qadr)
                out["dof"].append(dadr)
                out["lower"].append(lo)
                out["upper"].append(hi)
                out["k"].append(LIMIT_K)
                out["w"].append(LIMIT_W)
        return {k: np.array(v) for k, v in out.items()}

    def falls(self) -> tuple[QposBounds, tuple[str, ...]]:
        """The fall conditions as a termination kind, with a name for each."""
        index, low, high, names = [], [], [], []
        for leg in LEGS:
            side = {"l": "left", "r": "right"}[leg]
            for joint, (lo_g, hi_g) in FALLS.items():
                qadr, _ = self.joint(joint, leg)
                lo, hi = self._q_range(joint, lo_g, hi_g)
                index.append(qadr)
                low.append(lo)
                high.append(hi)
                names.append(f"fall: {side} {joint} angle left "
                             f"[{np.degrees(lo_g):g}, {np.degrees(hi_g):g}] deg")
        qz, _ = self.joint("z", "l")
        index.append(qz)
        low.append(HIP_HEIGHT_MIN)
        high.append(np.inf)
        names.append(f"fall: hip below {HIP_HEIGHT_MIN:g} m")
        return (QposBounds(np.array(index, dtype=np.int64), np.array(low), np.array(high)),
                tuple(names))

    # --- the start ----------------------------------------------------------------------------

    def start_qpos(self, stance=(85.0, 175.0, 175.0), swing=(90.0, 175.0, 140.0)) -> NDArray:
        """The pose of Geyer's start: the left (stance) foot flat with its ball at the origin,
        the other angles as given (ankle, knee, hip in degrees); the trunk follows from the
        stance leg (5 deg forward at Geyer's angles)."""
        ankle, knee, hip = (np.radians(a) for a in stance)
        # absolute segment directions (angle of the segment's upward vector from vertical,
        # > 0 tilted forward): foot flat, shank up at (pi/2 - phi12) forward, ...
        shank = np.pi / 2 - ankle
        thigh = shank - (np.pi - knee)
        trunk = thigh + (np.pi - hip)
        ankle_xy = np.array([-0.16, 0.0])
        knee_xy = ankle_xy + 0.5 * np.array([np.sin(shank), np.cos(shank)])
        hip_xy = knee_xy + 0.5 * np.array([np.sin(thigh), np.cos(thigh)])
        q = np.zeros(self.mj_model.nq)
        q[0], q[1], q[2] = hip_xy[0], hip_xy[1], trunk
        for leg, (a, k, h) in (("l", stance), ("r", swing)):
            q[self.joint("hip", leg)[0]] = q_from_geyer("hip", np.radians(h))
            q[self.joint("knee", leg)[0]] = q_from_geyer("knee", np.radians(k))
            q[self.joint("ankle", leg)[0]] = q_from_geyer("ankle", np.radians(a))
        return q

    def start(self, speed: float = 1.3) -> StartState:
        """Geyer's start (``docs/walker.md`` §6): the pose of :meth:`start_qpos`, every body
        moving forward at ``speed`` [m/s], activations 0.01."""
        if not (np.isfinite(speed) and -5.0 <= speed <= 5.0):
            raise ParameterError(f"initial speed must be in [-5, 5] m/s, got {speed!r}")
        qvel = np.zeros(self.mj_model.nv)
        qvel[0] = speed
        return StartState(self.start_qpos(), qvel, 0.01)
