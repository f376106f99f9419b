r"""MuJoCo's own contact as a ground: small spheres at contact points on a plane, its forces read.

An alternative to :class:`~myotendon.mujoco.ground.GeyerGround`: MuJoCo detects and solves the
contacts (its soft-constraint solver, in ``mj_step2``), and the applied-force kind
:class:`MujocoContact` reads each point's contact force into the same ``userdata`` slots
(:data:`~myotendon.mujoco.ground.U_STATE` ...) Geyer's ground uses, so controllers, recorded
rows and gait metrics read either ground the same way.

The ground (:func:`add_contact_ground`)
---------------------------------------
- a plane at ``z = -radius`` and a sphere of ``radius`` centred on each contact site: a point
  touches when its site reaches ``z = 0``, the height Geyer's ground and a stance sensor use
  (``site z <= 0``), and its penetration is ``-z`` as in Geyer's ground;
- friction ``mu`` (MuJoCo has one coefficient for sticking and sliding), ``condim`` 3, an
  elliptic cone, ``impratio``; the spheres have priority over the plane, so their settings are
  the contact's;
- a contact sensor per point (``reduce="netforce"``: the force on the sphere in the world
  frame).

MuJoCo's soft contact, and stiffness and damping in force units
---------------------------------------------------------------
MuJoCo solves each constraint row (MuJoCo's documentation, *Computation*, soft constraints;
``engine_core_constraint.c``) with the reference acceleration ``aref = -B v - K I r`` (``r``
the distance, negative in penetration, ``v`` its rate) and the regularizer ``R = (1 - I)/I Â``,
``I`` the impedance (``solimp``; flat when ``solimp[0] == solimp[1] = d``), ``Â`` MuJoCo's
approximation of the row's inverse inertia (for a contact, ``body_invweight0`` of the two
bodies' translation, the plane's world body adding nothing); with direct ``solref = (-k', -b')``,
``K = k'/d^2`` and ``B = b'/d``. The force ``f`` satisfies ``R f = aref - a_1`` (``a_1`` the
row's acceleration) while in the cone. At rest (``a_1 = 0``, ``v = 0``) a point carries
``f = K d^2 (-r) / ((1 - d) Â) = k' (-r) / ((1 - d) Â)``, and in motion the velocity term adds
``b' (-v) / ((1 - d) Â)``: a spring of stiffness ``k = k' / ((1 - d) Â)`` [N/m] and a damper
``c = b' / ((1 - d) Â)`` [N s/m]. :func:`contact_solref` inverts this, so the contact's
stiffness and damping are given in force units. The rest of MuJoCo's law: the row's motion is
``(m_e / rho) a_1 = F - c v - k r`` with ``m_e`` its effective mass and ``rho = R / (A + R)``
(``1 - d`` when ``Â`` is the exact ``A``): a fraction ``d`` of the point's free acceleration is
removed as by a hard contact, which keeps the stiff damper stable at a 1 ms step (a plain
explicit damper of 6500 N s/m on a foot of about a kilogram is not).

Static sink: ``n`` points of one body of mass ``m``, loaded alike, each carry ``m g / n``, so
``-r = m g (1 - d) Â / (n k')``, i.e. ``m g / (n k)`` with ``k`` from :func:`contact_solref`.

Friction rows have ``K = 0``: a sticking point creeps at ``v = R_t f_t / B`` (``R_t = R /
impratio``), ``f_t / (impratio c)`` in force units; sliding is Coulomb's ``|f_t| = mu f_n``.

The forces, and when they are read
----------------------------------
The contact forces of a step exist only after MuJoCo's constraint solve in ``mj_step2``. The
kind :class:`MujocoContact` (the **last** applied-force kind: every other force of the step is
then in ``qfrc_applied``) runs that solve once itself -- ``mj_fwdActuation``,
``mj_fwdAcceleration``, ``mj_fwdConstraint``, ``mj_sensorAcc``, the first stages of
``mj_step2`` -- and writes each point's force to userdata; ``mj_step2`` then repeats them on the
same inputs (the solver starts from ``qacc_warmstart``, which only the integrator writes), so
the forces read are the ones MuJoCo applies over the step, at the same step as Geyer's ground
stores its own. Per point: ``U_STATE`` :data:`~myotendon.mujoco.ground.NONE` (no contact),
``STICK`` or ``SLIDE`` (the friction force on the cone, ``|f_t| >= (1 - 1e-3) mu f_n``),
``U_ANCHOR`` the site's ``x``, ``U_FX``, ``U_FZ`` the force on the point [N].

>>> s = ContactSettings(stiffness=78480.0, damping=6540.0, impedance=0.9)
>>> [round(v, 4) for v in contact_solref(s, inv_weight=0.5)]    # Â = 0.5 1/kg
[-3924.0, -327.0]
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from typing import NamedTuple

import mujoco
import numpy as np
from numba import types
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.mujoco import _capi  # noqa: F401  (loads libmujoco's symbols for the functions)
from myotendon.mujoco.ground import NONE, SLIDE, STICK, U_ANCHOR, U_FX, U_FZ, U_STATE, U_STRIDE
from myotendon.mujoco.stages import FORCES, FULL_STEP_FORCES

__all__ = ["ContactSettings", "MujocoContact", "add_contact_ground", "contact_solref",
           "mujoco_contact", "set_contact_solref", "slide_tolerance"]

_SIG = types.void(types.uintp, types.uintp)
mj_fwdActuation = types.ExternalFunction("mj_fwdActuation", _SIG)
mj_fwdAcceleration = types.ExternalFunction("mj_fwdAcceleration", _SIG)
mj_fwdConstraint = types.ExternalFunction("mj_fwdConstraint", _SIG)
mj_sensorAcc = types.ExternalFunction("mj_sensorAcc", _SIG)

slide_tolerance = 1e-3
"""A contact slides when its friction force is within this fraction of the cone's edge."""


@dataclasses.dataclass(frozen=True)
class ContactSettings:
    """MuJoCo contact settings in physical units (module docstring).

    ``stiffness`` [N/m] and ``damping`` [N s/m] per contact point, the flat impedance
    ``impedance`` (``solimp[0] = solimp[1]``, in (0, 1)), ``friction`` ``mu``, ``radius`` [m] of
    the spheres, ``condim``, ``cone`` (``"elliptic"`` or ``"pyramidal"``) and ``impratio``.
    """

    stiffness: float
    damping: float
    impedance: float = 0.9
    friction: float = 0.9
    radius: float = 0.005
    condim: int = 3
    cone: str = "elliptic"
    impratio: float = 1.0

    def __post_init__(self):
        for name in ("stiffness", "damping", "friction", "radius", "impratio"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"contact {name} must be finite and > 0, got {v!r}")
        if not 0.0001 <= self.impedance <= 0.9999:
            raise ParameterError(f"contact impedance must be in [0.0001, 0.9999] (MuJoCo's "
                                 f"range), got {self.impedance!r}")
        if self.condim not in (3, 4, 6):
            raise ParameterError(f"contact condim must be 3, 4 or 6 (with friction), got "
                                 f"{self.condim!r}")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ParameterError(f"contact cone must be 'elliptic' or 'pyramidal', got "
                                 f"{self.cone!r}")


def contact_solref(settings: ContactSettings, inv_weight: float) -> tuple[float, float]:
    """MuJoCo's direct ``solref = (-k', -b')`` that gives a point of inverse weight
    ``inv_weight`` (``Â`` [1/kg], MuJoCo's ``body_invweight0`` of its body's translation) the
    stiffness and damping of ``settings`` in force units: ``k' = k (1 - d) Â``,
    ``b' = c (1 - d) Â`` (module docstring)."""
    scale = (1.0 - settings.impedance) * inv_weight
    return (-settings.stiffness * scale, -settings.damping * scale)


def add_contact_ground(xml: str, sites: list[str], settings: ContactSettings) -> str:
    """The MJCF text ``xml`` with MuJoCo's contact turned on, a ground plane, a sphere at each
    of ``sites`` and a contact sensor per sphere (named ``contact_<site>``). The spheres' solref
    is left for :func:`mujoco_contact` to set, once MuJoCo has computed each body's weight."""
    root = ET.fromstring(xml)
    option = root.find("option")
    if option is None:
        option = ET.SubElement(root, "option")
        root.remove(option)
        root.insert(0, option)
    option.set("cone", settings.cone)
    option.set("impratio", repr(float(settings.impratio)))
    flag = option.find("flag")
    if flag is not None:
        for name in ("contact", "constraint"):
            flag.attrib.pop(name, None)
    world = root.find("worldbody")
    r = float(settings.radius)
    d = float(settings.impedance)
    ground = ET.Element("geom", {"name": "ground", "type": "plane", "pos": f"0 0 {-r!r}",
                                 "size": "0 0 1", "contype": "0", "conaffinity": "2",
                                 "condim": str(settings.condim), "rgba": "0.8 0.8 0.8 1"})
    world.insert(0, ground)
    parents = {child: parent for parent in root.iter() for child in parent}
    sensor = root.find("sensor")
    if sensor is None:
        sensor = ET.SubElement(root, "sensor")
    for name in sites:
        site = next((s for s in root.iter("site") if s.get("name") == name), None)
        if site is None:
            raise ParameterError(f"no site {name!r} in the model")
        body = parents[site]
        body.append(ET.Element("geom", {
            "name": f"contact_{name}", "type": "sphere", "size": repr(r),
            "pos": site.get("pos", "0 0 0"), "contype": "2", "conaffinity": "0",
            "condim": str(settings.condim), "priority": "1", "mass": "0",
            "friction": f"{settings.friction!r} 0.005 0.0001",
            "solimp": f"{d!r} {d!r} 0.001 0.5 2", "solref": "0.02 1",
            "rgba": "0.2 0.2 0.2 1"}))
        ET.SubElement(sensor, "contact", {"name": f"contact_{name}", "geom1": "ground",
                                          "geom2": f"contact_{name}", "num": "1",
                                          "data": "found force", "reduce": "netforce"})
    return ET.tostring(root, encoding="unicode")


class MujocoContact(NamedTuple):
    """Reads MuJoCo's contact force at each point into userdata (module docstring): per point
    ``p``, ``sensor_adr[p]`` the address of its contact sensor's data (found, then the force on
    the sphere in the world frame) and ``site[p]`` its site; ``mu`` the friction coefficient;
    ``ud`` the first userdata slot. Build it with :func:`mujoco_contact`."""

    sensor_adr: NDArray[np.int64]
    site: NDArray[np.int64]
    mu: float
    ud: int


def _point_ids(m: mujoco.MjModel, name: str) -> tuple[int, int, int]:
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"contact_{name}")
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"contact_{name}")
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
    if gid < 0 or sid < 0 or site < 0:
        raise ParameterError(f"point {name!r}: no contact sphere or sensor (build the model "
                             f"with add_contact_ground)")
    return gid, sid, site


def set_contact_solref(m: mujoco.MjModel, sites: list[str], settings: ContactSettings) -> None:
    """Set each contact sphere's ``solref`` in the compiled model ``m`` (made from
    :func:`add_contact_ground`) to :func:`contact_solref` of its body's ``body_invweight0``."""
    for name in sites:
        gid, _, _ = _point_ids(m, name)
        m.geom_solref[gid] = contact_solref(settings,
                                            float(m.body_invweight0[m.geom_bodyid[gid], 0]))


def mujoco_contact(m: mujoco.MjModel, sites: list[str], settings: ContactSettings, *,
                   userdata_adr: int = 0) -> MujocoContact:
    """A :class:`MujocoContact` for the points ``sites`` of a model made by
    :func:`add_contact_ground` (and :func:`set_contact_solref`)."""
    off = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    if m.opt.disableflags & off:
        raise ParameterError("MuJoCo's contact is disabled in this model")
    if userdata_adr + U_STRIDE * len(sites) > m.nuserdata:
        raise ParameterError(f"the contact readout needs {U_STRIDE * len(sites)} userdata "
                             f"slots from {userdata_adr}; the model has nuserdata = "
                             f"{m.nuserdata}")
    adr, ids = [], []
    for name in sites:
        _, sid, site = _point_ids(m, name)
        adr.append(int(m.sensor_adr[sid]))
        ids.append(site)
    return MujocoContact(np.array(adr, dtype=np.int64), np.array(ids, dtype=np.int64),
                         float(settings.friction), int(userdata_adr))


def _mujoco_contact(forces, engine, k):
    # the first stages of mj_step2, once here: the contact forces MuJoCo will apply this step
    mj_fwdActuation(engine.m_ptr, engine.d_ptr)
    mj_fwdAcceleration(engine.m_ptr, engine.d_ptr)
    mj_fwdConstraint(engine.m_ptr, engine.d_ptr)
    mj_sensorAcc(engine.m_ptr, engine.d_ptr)
    ud = engine.userdata
    sd = engine.sensordata
    for p in range(forces.sensor_adr.shape[0]):
        a = forces.sensor_adr[p]
        slot = forces.ud + U_STRIDE * p
        ud[slot + U_ANCHOR] = engine.site_xpos[forces.site[p], 0]
        if sd[a] <= 0.0:
            ud[slot + U_STATE] = NONE
            ud[slot + U_FX] = 0.0
            ud[slot + U_FZ] = 0.0
            continue
        fx, fy, fz = sd[a + 1], sd[a + 2], sd[a + 3]
        tangential = np.sqrt(fx * fx + fy * fy)
        on_cone = fz > 0.0 and tangential >= (1.0 - slide_tolerance) * forces.mu * fz
        ud[slot + U_STATE] = SLIDE if on_cone else STICK
        ud[slot + U_FX] = fx
        ud[slot + U_FZ] = fz


FORCES[MujocoContact] = _mujoco_contact
FULL_STEP_FORCES.add(MujocoContact)
