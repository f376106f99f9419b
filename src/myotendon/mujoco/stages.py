r"""The coupled step in named stages, and the few structures that carry a run.

One step of :func:`myotendon.mujoco.loop.run_steps` from ``t_k`` to ``t_{k+1}`` is this fixed
sequence (the scheme and why it is built so are in :mod:`myotendon.mujoco.loop`):

1. **engine positions** -- ``mj_step1`` (or the lean pipeline's stages,
   :func:`myotendon.mujoco.loop.engine_positions`); MuJoCo's warnings and a non-finite body
   state end the run (:data:`DIVERGED`);
2. **termination** -- :func:`check_termination`: a condition (a fall) ends the run cleanly
   (:data:`TERMINATED`);
3. **sensors and control** -- :func:`control` writes the excitations held over the step;
4. **record** -- every ``every``-th step the state goes to the :class:`Recorder`;
5. **paths** -- :func:`sense_paths`: each muscle's length now and predicted at ``t_{k+1}``;
6. **muscles** -- :func:`myotendon.integrate.step_muscles` by the run's method;
7. **forces on the body** -- :func:`apply_tension`: the tensions go to MuJoCo along the paths;
   an absurd or non-finite tension ends the run (:data:`DIVERGED`);
8. **other applied forces** -- :func:`apply_forces` (soft joint limits, a ground, ...);
9. **engine dynamics** -- ``mj_step2`` (or the lean pipeline's,
   :func:`myotendon.mujoco.loop.engine_dynamics`).

Each of :func:`sense_paths`, :func:`apply_tension`, :func:`control`, :func:`apply_forces` and
:func:`check_termination` is a *seam*: a compiled function whose implementation is chosen, when
the loop is compiled, by the class of its first argument -- a ``NamedTuple`` that holds the
kind's parameters and its state arrays. A new kind is a ``NamedTuple`` class plus a function
registered in the seam's table (:data:`PATHS_SENSE`, :data:`PATHS_APPLY`, :data:`PATHS_RECORD`,
:data:`CONTROLLERS`, :data:`FORCES`, :data:`TERMINATIONS`); the loop is not edited, and it
compiles only the kinds it runs (:func:`myotendon._jit.seam`).
A kind's function works in the arrays its ``NamedTuple`` holds and must not allocate new ones
(the time loop is compiled without Numba's reference counting, and Numba refuses to compile an
allocation there): scratch space belongs in the kind, made when it is built.

Kinds defined here: paths :class:`TendonPaths` (MuJoCo tendons, forces through tendon
actuators) and :class:`LeverPaths` (Geyer & Herr 2010's joint-angle lever functions, forces as
generalized forces, ``docs/model.md`` §6); control :class:`Schedule` (open loop: rows of
excitations); applied forces :class:`NoForces`, :class:`SoftLimits` (Geyer & Herr's joint
limits, their damping handed to MuJoCo's implicit joint damping) and :func:`force_list` (several
at once); termination :class:`NoTermination` and :class:`QposBounds`. Reflex controllers are in
:mod:`myotendon.control`, registered into :data:`CONTROLLERS` from there (the layer above).

The structures (flat arrays, as MuJoCo's ``mjModel``/``mjData``): :class:`Engine` (MuJoCo's
pointers and array views), :class:`MuscleModel` (parameters, formulation, method; immutable),
:class:`MuscleState` (what changes), :class:`Recorder` (the record arrays) and the ``counters``
array (:data:`C_STEP` ...), which holds the step index, the status and the run's counters.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel, seam
from myotendon._math import SIN_COS_X_MAX, sin_cos, sin_cos_any
from myotendon.errors import ParameterError
from myotendon.mtu import tendon_force, tension
from myotendon.params import P_F_MAX
from myotendon.paths.lever import lever_from_term, lever_kernel_at, lever_sin_ref

__all__ = [
    "C_CLAMPED", "C_INFO", "C_ROW", "C_STATUS", "C_STEP", "C_TERM_STEP", "CONTROLLERS", "DIVERGED",
    "DIVERGED_F_NORM", "Engine", "FORCES", "FULL_STEP_FORCES", "ForcePair", "LeverPaths",
    "MuscleModel", "MuscleState", "NoForces", "NoTermination", "N_COUNTERS", "PATHS_APPLY", "PATHS_RECORD",
    "PATHS_SENSE", "PATHS_SPEED", "QposBounds", "RUNNING", "Recorder", "Schedule", "SoftLimits", "STATUS_NAMES",
    "TERMINATED", "TendonPaths", "TERMINATIONS", "WARNED", "apply_forces", "apply_tension",
    "check_termination", "control", "force_kinds", "force_list", "lever_paths", "path_speeds", "record_paths",
    "sense_paths",
]

# --- the counters array and the status codes ----------------------------------------------------

C_STEP, C_ROW, C_STATUS, C_INFO, C_TERM_STEP, C_CLAMPED = 0, 1, 2, 3, 4, 5
"""Indices into a run's ``counters`` (int64): the global index of the next step, the next free
record row, the status, what the status refers to (a muscle, a warning, a condition), the step
at which the run stopped, and how many excitations a controller gave outside [0, 1]."""
N_COUNTERS = 6

RUNNING, TERMINATED, DIVERGED, WARNED = 0, 1, -1, -2
"""Status codes, SciPy style: ``0`` the run reached its end (``RUNNING`` while it goes), ``1`` a
termination condition ended it, negative codes a failure: ``-1`` a non-finite or absurd state or
force, ``-2`` a MuJoCo warning."""
STATUS_NAMES = {RUNNING: "success", TERMINATED: "terminated", DIVERGED: "diverged",
                WARNED: "engine warning"}

DIVERGED_F_NORM = 100.0
"""A tension above this many ``F_max`` (a tendon stretched to 10 times its reference strain, 40 % at
the default ``eps_ref``; tendons tear near 10 %) is
taken as divergence, as is any non-finite one."""


@kernel(inline="always")
def muscle_tensions(p, l_new, l_ce, out):
    """Each muscle's tension [N] at the step's end (:func:`myotendon.mtu.tension`) into ``out``;
    returns the first muscle whose tension is not finite or above :data:`DIVERGED_F_NORM`
    ``F_max`` (the run diverged), or ``-1``."""
    # every tension first, the check after: a loop without an early exit vectorizes
    for i in range(out.shape[0]):
        out[i] = tendon_force(p, i, l_new[i], l_ce[i])
    first = -1
    for i in range(out.shape[0] - 1, -1, -1):
        first = i if not out[i] <= DIVERGED_F_NORM * p[P_F_MAX, i] else first
    return first


QMAX = 1e10
"""Body coordinates or velocities beyond this (MuJoCo's ``mjMAXVAL``) are taken as divergence."""


# --- the structures -------------------------------------------------------------------------------


class Engine(NamedTuple):
    """MuJoCo, as the compiled loop sees it: the raw pointers and NumPy views on its memory.

    ``userdata`` (MuJoCo's ``mjData.userdata``, ``nuserdata`` long) is where applied-force kinds
    with a state keep it (a ground's stick/slide states and solved forces): MuJoCo's integration
    state includes it, so snapshots carry it, controllers can read it, and it is recorded.
    ``sensordata`` is MuJoCo's sensor output (a ground made of MuJoCo's contact reads its contact
    sensors there).

    ``lean`` picks how the loop steps MuJoCo (:mod:`myotendon.mujoco.loop`): ``False``, its
    ``mj_step1``/``mj_step2``; ``True``, only the stages a model without actuators, tendons,
    sensors, passive forces and constraints needs, the same arithmetic in the same order (same
    bits). ``qacc`` is MuJoCo's ``mjData.qacc``, ``time`` a one-element view of
    ``mjData.time``."""

    m_ptr: int
    d_ptr: int
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    ctrl: NDArray[np.float64]
    qfrc_applied: NDArray[np.float64]
    ten_length: NDArray[np.float64]
    ten_velocity: NDArray[np.float64]
    ten_J: NDArray[np.float64]
    ten_J_rownnz: NDArray[np.int32]
    ten_J_rowadr: NDArray[np.int32]
    ten_J_colind: NDArray[np.int32]
    dof_damping: NDArray[np.float64]
    warning: NDArray[np.int32]
    warning_base: NDArray[np.int32]
    site_xpos: NDArray[np.float64]
    userdata: NDArray[np.float64]
    qfrc_bias: NDArray[np.float64]
    qfrc_passive: NDArray[np.float64]
    sensordata: NDArray[np.float64]
    qLDiagInv: NDArray[np.float64]
    qacc: NDArray[np.float64]
    time: NDArray[np.float64]
    lean: bool


class MuscleModel(NamedTuple):
    """The muscles' constants: packed parameters ``p``, formulation code, method kind, and the
    meter's kind (:class:`myotendon.meter.NoMeter`, or
    :class:`myotendon.energy.meter.EnergyMeter`)."""

    p: NDArray[np.float64]
    form: int
    method: Any
    meter: Any


class MuscleState(NamedTuple):
    """The muscles' state, updated in place: activation ``a``, fibre length ``l_ce`` [m], fibre
    velocity ``v_ce`` [m/s], the method's ``history``, ``l_mtu`` the length [m] the state was
    solved at, ``u`` the excitation held over the current step, ``l_now`` scratch, and ``acc``
    the meter's accumulator (:class:`myotendon.meter.MeterState`; no rows without a meter)."""

    a: NDArray[np.float64]
    l_ce: NDArray[np.float64]
    v_ce: NDArray[np.float64]
    history: NDArray[np.float64]
    l_mtu: NDArray[np.float64]
    u: NDArray[np.float64]
    l_now: NDArray[np.float64]
    acc: Any


class Recorder(NamedTuple):
    """Record arrays, one row per recorded step (``step[r]`` its global index); ``arm`` with 0
    rows records no moment arms; ``userdata`` is MuJoCo's ``mjData.userdata`` (the state of
    applied-force kinds that keep one there, :class:`Engine`); ``energy`` each muscle's metered
    energy [J] since the start (the meter's total row; 0 rows without an energy meter), so the
    energy of any stretch of the run is the difference of two rows."""

    every: int
    step: NDArray[np.int64]
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    ten: NDArray[np.float64]
    arm: NDArray[np.float64]
    u: NDArray[np.float64]
    a: NDArray[np.float64]
    l_ce: NDArray[np.float64]
    v_ce: NDArray[np.float64]
    l_mtu: NDArray[np.float64]
    userdata: NDArray[np.float64]
    energy: NDArray[np.float64]


# --- the seams ------------------------------------------------------------------------------------

PATHS_SENSE: dict[type, Any] = {}
PATHS_APPLY: dict[type, Any] = {}
PATHS_RECORD: dict[type, Any] = {}
PATHS_SPEED: dict[type, Any] = {}
CONTROLLERS: dict[type, Any] = {}
FORCES: dict[type, Any] = {}
TERMINATIONS: dict[type, Any] = {}


@seam(PATHS_SENSE, "paths")
def sense_paths(paths, engine, dt, l_now, l_new):
    """Paths stage: ``l_now`` the length [m] of each muscle's path at ``t_k``, ``l_new`` its
    prediction at ``t_{k+1}`` (``L_k + V_k dt``)."""
    raise TypeError("stages run inside compiled code")


@seam(PATHS_SPEED, "paths")
def path_speeds(paths, engine, v_mtu):
    """Each muscle's path lengthening speed [m/s] now (for controllers and sensors)."""
    raise TypeError("stages run inside compiled code")


@seam(PATHS_APPLY, "paths")
def apply_tension(paths, engine, p, l_new, l_ce):
    """Forces-on-the-body stage: each muscle's tension at ``(l_new, l_ce)`` applied along its path
    for the coming step. Returns the first muscle whose tension is non-finite or above
    :data:`DIVERGED_F_NORM` ``F_max`` (nothing is applied then), or ``-1``."""
    raise TypeError("stages run inside compiled code")


@seam(PATHS_RECORD, "paths")
def record_paths(paths, engine, rec, row):
    """Record stage of the paths: ``rec.ten[row]`` the lengths, ``rec.arm[row]`` (if recorded)
    the generalized force per newton of tension on each dof [m or 1]."""
    raise TypeError("stages run inside compiled code")


@seam(CONTROLLERS, "controller")
def control(ctrl, k, engine, muscles, state):
    """Sensors-and-control stage: write ``state.u``, the excitations held over step ``k``.
    Returns how many of them were outside [0, 1] before clamping."""
    raise TypeError("stages run inside compiled code")


@seam(FORCES, "applied force")
def apply_forces(forces, engine, k):
    """Other-applied-forces stage: add to ``engine.qfrc_applied`` (cleared before the muscles'
    stage) and set what else MuJoCo integrates (e.g. implicit joint damping)."""
    raise TypeError("stages run inside compiled code")


@seam(TERMINATIONS, "termination")
def check_termination(term, engine, k):
    """Termination stage: the index of the condition that ends the run at step ``k``, or ``-1``."""
    raise TypeError("stages run inside compiled code")


# --- paths: MuJoCo tendons ----------------------------------------------------------------------


class TendonPaths(NamedTuple):
    """Muscle ``i`` runs along MuJoCo tendon ``ten_id[i]`` and pulls through the tendon actuator
    ``act_id[i]`` (``ctrl = -F_SE``: a tendon actuator's positive force lengthens its tendon)."""

    ten_id: NDArray[np.int64]
    act_id: NDArray[np.int64]


def _tendon_sense(paths, engine, dt, l_now, l_new):
    for i in range(paths.ten_id.shape[0]):
        t = paths.ten_id[i]
        l_now[i] = engine.ten_length[t]
        l_new[i] = engine.ten_length[t] + engine.ten_velocity[t] * dt


def _tendon_apply(paths, engine, p, l_new, l_ce):
    for i in range(paths.act_id.shape[0]):
        f = tension(p, i, l_new[i], l_ce[i])
        if not f <= DIVERGED_F_NORM * p[P_F_MAX, i]:
            return i
        engine.ctrl[paths.act_id[i]] = -f
    return -1


def _tendon_record(paths, engine, rec, row):
    for i in range(paths.ten_id.shape[0]):
        rec.ten[row, i] = engine.ten_length[paths.ten_id[i]]
    if rec.arm.shape[0] > 0:
        for i in range(paths.ten_id.shape[0]):
            t = paths.ten_id[i]
            for j in range(rec.arm.shape[2]):
                rec.arm[row, i, j] = 0.0
            for k in range(engine.ten_J_rownnz[t]):
                adr = engine.ten_J_rowadr[t] + k
                rec.arm[row, i, engine.ten_J_colind[adr]] = -engine.ten_J[adr]


def _tendon_speeds(paths, engine, v_mtu):
    for i in range(paths.ten_id.shape[0]):
        v_mtu[i] = engine.ten_velocity[paths.ten_id[i]]


PATHS_SENSE[TendonPaths] = _tendon_sense
PATHS_SPEED[TendonPaths] = _tendon_speeds
PATHS_APPLY[TendonPaths] = _tendon_apply
PATHS_RECORD[TendonPaths] = _tendon_record


# --- paths: Geyer & Herr 2010's lever functions ---------------------------------------------------


class LeverPaths(NamedTuple):
    r"""Muscles on joint-angle lever functions (``docs/model.md`` §6), one row per muscle-joint
    link ``j``: muscle ``muscle[j]`` crosses the hinge whose angle is ``qpos[qpos_adr[j]]`` and
    velocity ``qvel[dof_adr[j]]``. The joint's Geyer angle is ``phi = angle_offset[j] +
    angle_sign[j] q`` [rad]. With ``has_max[j]`` (ankle, knee) the length change is ``s rho r0
    [sin(phi - phi_max) - sin(phi_ref - phi_max)]`` and the lever ``r0 cos(phi - phi_max)``;
    otherwise (hip) ``s rho r0 (phi - phi_ref)`` and ``r0``. ``l_rest[i]`` is muscle ``i``'s
    length with every joint at ``phi_ref`` (``l_opt + l_slack`` in the walker). The tension
    ``F`` applies the torque ``-s F lever`` on ``phi``, i.e. ``-s F lever angle_sign`` on ``q``
    (``rho`` scales the length change only, not the lever). ``f_scratch`` (per muscle),
    ``sin_ref`` (``sin(phi_ref - phi_max)`` per link) and the angle terms are derived: build it
    with :func:`lever_paths`.

    Angle terms: links that share a joint, its map to ``phi`` and ``phi_max`` (SOL and GAS at
    the ankle, the three hip muscles) share one term ``t``: ``term_qpos[t]``, ``term_map[:, t]``
    (``angle_offset``, ``angle_sign``, ``phi_max``), ``term_has_max[t]``, and ``trig[:, t]``,
    the last paths stage's ``phi``, ``value`` and ``cos`` of
    :func:`myotendon.paths.lever.lever_from_term` (``sin``, ``cos`` of ``phi - phi_max``, or
    ``phi`` and 1 for the hip) and the joint coordinate ``q`` they are of (NaN before the first
    stage), which the forces stage of the same step reuses. Per link: its term ``link_term``,
    ``link_gain = s rho r0`` [m] and ``link_ref``, the ``ref`` of
    :func:`~myotendon.paths.lever.lever_from_term`."""

    l_rest: NDArray[np.float64]
    muscle: NDArray[np.int64]
    qpos_adr: NDArray[np.int64]
    dof_adr: NDArray[np.int64]
    angle_offset: NDArray[np.float64]
    angle_sign: NDArray[np.float64]
    r0: NDArray[np.float64]
    rho: NDArray[np.float64]
    phi_max: NDArray[np.float64]
    phi_ref: NDArray[np.float64]
    has_max: NDArray[np.bool_]
    sign: NDArray[np.float64]
    f_scratch: NDArray[np.float64]
    sin_ref: NDArray[np.float64]
    trig: NDArray[np.float64]
    term_qpos: NDArray[np.int64]
    term_map: NDArray[np.float64]
    term_has_max: NDArray[np.bool_]
    link_term: NDArray[np.int64]
    link_gain: NDArray[np.float64]
    link_ref: NDArray[np.float64]


def lever_paths(l_rest: ArrayLike, muscle: ArrayLike, qpos_adr: ArrayLike, dof_adr: ArrayLike,
                angle_offset: ArrayLike, angle_sign: ArrayLike, r0: ArrayLike, rho: ArrayLike,
                phi_max: ArrayLike, phi_ref: ArrayLike, has_max: ArrayLike,
                sign: ArrayLike) -> LeverPaths:
    """A :class:`LeverPaths` of the given links (one entry per link, ``l_rest`` one per
    muscle), with its derived arrays: each link's ``sin(phi_ref - phi_max)`` (``sin_ref``), the
    angle terms (:class:`LeverPaths`) and ``f_scratch`` the tensions.

    >>> p = lever_paths([0.5], [0], [0], [0], [0.0], [1.0], [0.05], [0.5], [1.2], [1.0], [True],
    ...                 [-1.0])
    >>> p.sin_ref.round(6).tolist(), p.trig.shape
    ([-0.198669], (4, 1))
    >>> two = lever_paths([0.5, 0.5], [0, 1], [0, 0], [0, 0], [0.0, 0.0], [1.0, 1.0],
    ...                   [0.05, 0.04], [0.5, 0.5], [1.2, 1.2], [1.0, 1.1], [True, True],
    ...                   [-1.0, 1.0])
    >>> two.link_term.tolist(), two.trig.shape       # one joint, one phi_max: one sin_cos
    ([0, 0], (4, 1))
    """
    f, i = np.float64, np.int64
    links = dict(muscle=np.array(muscle, dtype=i), qpos_adr=np.array(qpos_adr, dtype=i),
                 dof_adr=np.array(dof_adr, dtype=i), angle_offset=np.array(angle_offset, dtype=f),
                 angle_sign=np.array(angle_sign, dtype=f), r0=np.array(r0, dtype=f),
                 rho=np.array(rho, dtype=f), phi_max=np.array(phi_max, dtype=f),
                 phi_ref=np.array(phi_ref, dtype=f), has_max=np.array(has_max, dtype=np.bool_),
                 sign=np.array(sign, dtype=f))
    n = links["muscle"].shape[0]
    for name, value in links.items():
        if value.shape != (n,):
            raise ParameterError(f"lever paths: {name} must have one entry per link ({n}), "
                                 f"got shape {value.shape}")
    l_rest = np.array(l_rest, dtype=f)
    sin_ref = lever_sin_ref(links["phi_ref"], links["phi_max"])
    has_max = links["has_max"]
    terms: dict[tuple, int] = {}
    link_term = np.empty(n, dtype=i)
    for j in range(n):
        key = (int(links["qpos_adr"][j]), float(links["angle_offset"][j]),
               float(links["angle_sign"][j]), float(links["phi_max"][j]) if has_max[j] else 0.0,
               bool(has_max[j]))
        link_term[j] = terms.setdefault(key, len(terms))
    keys = list(terms)
    term_map = np.array([[k[1] for k in keys], [k[2] for k in keys], [k[3] for k in keys]],
                        dtype=f).reshape(3, len(keys))
    return LeverPaths(
        l_rest=l_rest, **links, f_scratch=np.zeros(l_rest.shape[0]), sin_ref=sin_ref,
        # no coordinate yet (row 3): the first forces stage computes its levers
        trig=np.vstack([np.zeros((3, len(keys))), np.full((1, len(keys)), np.nan)]),
        term_qpos=np.array([k[0] for k in keys], dtype=i), term_map=term_map,
        term_has_max=np.array([k[4] for k in keys], dtype=np.bool_), link_term=link_term,
        # (s rho) r0, as lever_from_sin_cos multiplies it
        link_gain=links["sign"] * links["rho"] * links["r0"],
        link_ref=np.where(has_max, sin_ref, links["phi_ref"]))


@kernel(inline="always")
def lever_link(paths, j, q):
    """Length change [m], lever [m] and ``d(dl)/dphi`` [m/rad] of link ``j`` at joint
    coordinate ``q`` (:func:`myotendon.paths.lever.lever_kernel_at` at ``phi = offset + sign
    q``)."""
    phi = paths.angle_offset[j] + paths.angle_sign[j] * q
    return lever_kernel_at(phi, paths.r0[j], paths.rho[j], paths.phi_ref[j], paths.sin_ref[j],
                           paths.phi_max[j], paths.has_max[j], paths.sign[j])


@kernel(inline="always")
def _lever_trig(paths, engine):
    """Every angle term's ``phi``, ``value``, ``cos`` and ``q`` into ``paths.trig``
    (:class:`LeverPaths`): the Geyer angles gathered first, so that the sines and cosines are
    one vector pass (:func:`myotendon._math.sin_cos`; the C library's beyond its range)."""
    trig, term = paths.trig, paths.term_map
    n = trig.shape[1]
    for t in range(n):
        trig[3, t] = engine.qpos[paths.term_qpos[t]]
        trig[0, t] = term[0, t] + term[1, t] * trig[3, t]
    for t in range(n):
        s, c = sin_cos(trig[0, t] - term[2, t])
        trig[1, t] = s if paths.term_has_max[t] else trig[0, t]
        trig[2, t] = c if paths.term_has_max[t] else 1.0
    for t in range(n):
        x = trig[0, t] - term[2, t]
        if paths.term_has_max[t] and not abs(x) <= SIN_COS_X_MAX:
            trig[1, t], trig[2, t] = sin_cos_any(x)


@kernel(inline="always")
def _trig_link(paths, j):
    """:func:`lever_link` of link ``j`` from ``paths.trig`` (:func:`_lever_trig`)."""
    t = paths.link_term[j]
    return lever_from_term(paths.trig[1, t], paths.trig[2, t], paths.link_gain[j],
                           paths.link_ref[j], paths.r0[j])


def _lever_sense(paths, engine, dt, l_now, l_new):
    # one pass over the links for lengths and speeds (the same sums as _lever_speeds')
    for i in range(l_now.shape[0]):
        l_now[i] = paths.l_rest[i]
        l_new[i] = 0.0
    _lever_trig(paths, engine)
    for j in range(paths.muscle.shape[0]):
        dl, _, dl_dphi = _trig_link(paths, j)
        i = paths.muscle[j]
        l_now[i] += dl
        l_new[i] += dl_dphi * paths.angle_sign[j] * engine.qvel[paths.dof_adr[j]]
    for i in range(l_now.shape[0]):
        l_new[i] = l_now[i] + l_new[i] * dt


def _lever_apply(paths, engine, p, l_new, l_ce):
    f = paths.f_scratch
    failed = muscle_tensions(p, l_new, l_ce, f)
    if failed >= 0:
        return failed
    qfrc = engine.qfrc_applied
    # the paths stage of this step left every term at this very coordinate, unless the caller
    # moved the body since (then the levers are computed again, to the same bits)
    fresh = True
    for t in range(paths.term_qpos.shape[0]):
        fresh &= paths.trig[3, t] == engine.qpos[paths.term_qpos[t]]
    # the links of one joint follow each other: their torques are summed in a register, in
    # link order, and stored once, rather than each through memory after the last
    dof = -1
    torque = 0.0
    for j in range(paths.muscle.shape[0]):
        if paths.dof_adr[j] != dof:
            if dof >= 0:
                qfrc[dof] = torque
            dof = paths.dof_adr[j]
            torque = qfrc[dof]
        lever = (_trig_link(paths, j)[1] if fresh
                 else lever_link(paths, j, engine.qpos[paths.qpos_adr[j]])[1])
        torque -= paths.sign[j] * f[paths.muscle[j]] * lever * paths.angle_sign[j]
    if dof >= 0:
        qfrc[dof] = torque
    return -1


def _lever_record(paths, engine, rec, row):
    for i in range(rec.ten.shape[1]):
        rec.ten[row, i] = paths.l_rest[i]
    for j in range(paths.muscle.shape[0]):
        dl, _, _ = lever_link(paths, j, engine.qpos[paths.qpos_adr[j]])
        rec.ten[row, paths.muscle[j]] += dl
    if rec.arm.shape[0] > 0:
        for i in range(rec.arm.shape[1]):
            for d in range(rec.arm.shape[2]):
                rec.arm[row, i, d] = 0.0
        for j in range(paths.muscle.shape[0]):
            _, lever, _ = lever_link(paths, j, engine.qpos[paths.qpos_adr[j]])
            rec.arm[row, paths.muscle[j], paths.dof_adr[j]] -= (paths.sign[j] * lever
                                                                * paths.angle_sign[j])


def _lever_speeds(paths, engine, v_mtu):
    for i in range(v_mtu.shape[0]):
        v_mtu[i] = 0.0
    _lever_trig(paths, engine)
    for j in range(paths.muscle.shape[0]):
        _, _, dl_dphi = _trig_link(paths, j)
        v_mtu[paths.muscle[j]] += dl_dphi * paths.angle_sign[j] * engine.qvel[paths.dof_adr[j]]


PATHS_SENSE[LeverPaths] = _lever_sense
PATHS_SPEED[LeverPaths] = _lever_speeds
PATHS_APPLY[LeverPaths] = _lever_apply
PATHS_RECORD[LeverPaths] = _lever_record


# --- control: open loop -----------------------------------------------------------------------


class Schedule(NamedTuple):
    """Open-loop excitations: ``rows`` has one row (held) or one row per step from step ``k0`` on
    (row ``k - k0`` held over step ``k``); already clamped to [0, 1] by the caller."""

    rows: NDArray[np.float64]
    k0: int


def _schedule_control(ctrl, k, engine, muscles, state):
    row = ctrl.rows[min(k - ctrl.k0, ctrl.rows.shape[0] - 1)]
    for i in range(state.u.shape[0]):
        state.u[i] = row[i]
    return 0


CONTROLLERS[Schedule] = _schedule_control


# --- other applied forces -----------------------------------------------------------------------


class NoForces(NamedTuple):
    """No applied forces besides the muscles'."""


def _no_forces(forces, engine, k):
    pass


class SoftLimits(NamedTuple):
    r"""Geyer & Herr 2010's soft joint limits on hinges (``docs/model.md`` §6).

    Past a limit by ``dphi > 0`` [rad] a torque ``k dphi (1 + dphi_dot / w_max)`` [N m] pushes
    back while that factor is positive. Its stiff damping part ``k dphi / w_max`` [N m s/rad] is
    handed to MuJoCo as the joint's damping for the step (``dof_damping``), which MuJoCo's Euler
    and implicit integrators integrate implicitly -- an explicit one blows up on a light foot;
    the spring part is an applied force. Per limited joint ``j``: ``qpos_adr``, ``dof_adr``,
    ``lower``/``upper`` [rad] (``-inf``/``inf`` for none), ``stiffness`` ``k`` [N m/rad],
    ``w_max`` [rad/s] and ``damping`` [N m s/rad], the joint's own damping outside its limits.
    """

    qpos_adr: NDArray[np.int64]
    dof_adr: NDArray[np.int64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    w_max: NDArray[np.float64]
    damping: NDArray[np.float64]


@kernel(inline="always")
def soft_limit(q, qdot, lower, upper, stiffness, w_max):
    """``(spring, damping)``: the limit's torque toward the allowed range without its damping
    [N m], and the damping coefficient [N m s/rad] that adds ``-damping * qdot``."""
    if q > upper:
        dphi = q - upper
        direction = -1.0
        rate = qdot
    elif q < lower:
        dphi = lower - q
        direction = 1.0
        rate = -qdot
    else:
        return 0.0, 0.0
    if 1.0 + rate / w_max <= 0.0:
        return 0.0, 0.0
    return direction * stiffness * dphi, stiffness * dphi / w_max


def _soft_limits(forces, engine, k):
    for j in range(forces.qpos_adr.shape[0]):
        dof = forces.dof_adr[j]
        spring, damping = soft_limit(engine.qpos[forces.qpos_adr[j]], engine.qvel[dof],
                                     forces.lower[j], forces.upper[j], forces.stiffness[j],
                                     forces.w_max[j])
        engine.qfrc_applied[dof] += spring
        # mj_step1's passive stage already applied -dof_damping qvel with the last step's
        # damping; mj_step2's implicit solve uses the one set here: make the force match it
        new_damping = forces.damping[j] + damping
        engine.qfrc_applied[dof] -= (new_damping - engine.dof_damping[dof]) * engine.qvel[dof]
        engine.dof_damping[dof] = new_damping


class ForcePair(NamedTuple):
    """Two applied forces at once, ``first`` then ``rest`` (build longer lists with
    :func:`force_list`)."""

    first: Any
    rest: Any


def force_list(*kinds: Any) -> Any:
    """Several applied-force kinds as one, applied in order (nested ForcePair kinds).

    >>> force_list(NoForces(), NoForces())
    ForcePair(first=NoForces(), rest=NoForces())
    """
    if not kinds:
        return NoForces()
    if len(kinds) == 1:
        return kinds[0]
    return ForcePair(kinds[0], force_list(*kinds[1:]))


def _force_pair(forces, engine, k):
    apply_forces(forces.first, engine, k)
    apply_forces(forces.rest, engine, k)


FORCES[NoForces] = _no_forces
FORCES[SoftLimits] = _soft_limits
FORCES[ForcePair] = _force_pair

FULL_STEP_FORCES: set[type] = {SoftLimits}
"""Applied-force kinds that need MuJoCo's whole ``mj_step1``/``mj_step2`` (not the loop's lean
pipeline): :class:`SoftLimits` hands its damping to MuJoCo's implicit joint damping, a kind of
MuJoCo's contact reads its constraint solve. A kind module adds its own."""


def force_kinds(forces: Any) -> list[Any]:
    """The single kinds in an applied-force kind (a :func:`force_list` taken apart).

    >>> force_kinds(force_list(NoForces(), NoForces()))
    [NoForces(), NoForces()]
    """
    if isinstance(forces, ForcePair):
        return force_kinds(forces.first) + force_kinds(forces.rest)
    return [forces]


# --- termination ------------------------------------------------------------------------------


class NoTermination(NamedTuple):
    """The run goes to its end."""


def _no_termination(term, engine, k):
    return -1


class QposBounds(NamedTuple):
    """Condition ``c`` ends the run when ``qpos[index[c]]`` leaves ``[low[c], high[c]]`` (a fall:
    a joint angle out of range, a hip below a height)."""

    index: NDArray[np.int64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]


def _qpos_bounds(term, engine, k):
    for c in range(term.index.shape[0]):
        q = engine.qpos[term.index[c]]
        if not (term.low[c] <= q <= term.high[c]):
            return c
    return -1


TERMINATIONS[NoTermination] = _no_termination
TERMINATIONS[QposBounds] = _qpos_bounds
