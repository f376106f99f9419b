r"""The coupled time loop: muscles advanced between MuJoCo's two half steps.

Coupling scheme, per step of length ``dt`` from ``t_k`` to ``t_{k+1}``
--------------------------------------------------------------------
1. ``mj_step1``: MuJoCo's position and velocity stages at ``t_k``; now ``ten_length`` ``L_k``
   and ``ten_velocity`` ``V_k`` of every muscle's tendon are current.
2. The muscles are advanced from ``t_k`` to ``t_{k+1}`` by
   :func:`myotendon.integrate.advance` (implicit by default, docs/model.md §4; ``"bdf2"`` through
   :func:`myotendon.integrate.advance_bdf2` with its one-step history), with the excitation
   ``u_k`` held over the step and the end-of-step length predicted as
   ``l_mtu_{k+1} = L_k + V_k dt`` (the implicit method solves the force balance at that length).
3. ``ctrl = -F_SE`` of the new muscle state: the tension at the end of the step (a tendon
   actuator's positive force lengthens its tendon, so a pull is negative).
4. ``mj_step2``: actuation, accelerations and MuJoCo's integrator; the actuator applies
   ``-F_SE`` along the tendon, i.e. ``qfrc = F_SE * moment_arm`` on every joint the path crosses
   (docs/model.md §6, eq. 9).

Why this scheme: the tension that drives the skeleton over the step is the one the implicit
muscle step produced for the length the tendon is heading to, so the stiff part (the fibre's
force-velocity response) stays implicit and the force is never a step late; MuJoCo's own
``mj_step1``/``mj_step2`` split (its documented way of setting controls that depend on the
current state) keeps the skeleton's integrator untouched. The only explicit link is the length
prediction, whose error against the length MuJoCo reaches at ``t_{k+1}`` (``L_k + dt J
v_{k+1}`` with its semi-implicit Euler) is ``O(dt^2)`` per step. The muscle state carries no
memory of the predicted length (the implicit step uses only the end length), so the error does
not accumulate beyond first order. MuJoCo's RK4 integrator cannot be split this way (MuJoCo's
documentation: "the RK4 solver does not work with mj_step1/2") and is refused by the loader.

The lean pipeline
-----------------
A model whose forces all come as generalized forces (the GH2010 walker on Geyer's ground: no
actuators, tendons, sensors, passive forces, contact or constraints; :func:`lean_reasons`)
gives most of ``mj_step1``/``mj_step2`` nothing to do, yet each of their stages still runs its
checks. With ``Engine.lean`` the loop calls only the stages with work (:func:`engine_positions`,
:func:`engine_dynamics`): the same functions of MuJoCo's in the same order, and MuJoCo's own
vector operations where ``mj_step2`` uses them, so the trajectory is the same to the bit (the
tests check it on the walker); only what those stages would have left unchanged (sensors,
energy, warnings of MuJoCo's own checks) is not recomputed. A non-finite or huge state still
ends the run (:func:`engine_failure`).

The step runs as the named stages of :mod:`myotendon.mujoco.stages` (paths, control, muscles,
forces on the body, other applied forces, termination), over the structures defined there.

Two loops do the same thing: :func:`run_steps`, compiled with Numba, calls ``mj_step1`` and
``mj_step2`` through :mod:`myotendon.mujoco._capi` and touches MjData only through its NumPy
views (no Python per step); :func:`run_steps_python` is the plain Python reference, calling
``mujoco.mj_step1``/``mj_step2`` from Python and each stage through a compiled wrapper. The
tests check that both give bitwise the same trajectory.

Recording: a row holds the state at a step ``k`` that is a multiple of ``every`` (``t = k dt``;
``Recorder.step`` keeps ``k``), the state after a run's last step, and the state at which a
termination condition ended the run: joint positions
and velocities, tendon lengths from MuJoCo, moment arms ``-dL/dq`` (from MuJoCo's sparse
``ten_J``), the muscle state ``(a, l_ce, v_ce)``, the length ``l_mtu`` the muscle state was
solved at (``L_{k-1} + V_{k-1} dt``; at ``k = 0`` MuJoCo's length at the initial pose) and the
excitation ``u_k`` held over the next step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from myotendon._jit import kernel
from myotendon.integrate import step_muscles
from myotendon.meter import meter
from myotendon.mujoco._capi import (
    callbacks_set,
    mj_comPos,
    mj_comVel,
    mj_factorM,
    mj_integratePos,
    mj_kinematics,
    mj_makeM,
    mj_rne,
    mj_solveM,
    mj_step,
    mj_step1,
    mj_step2,
    mju_addToScl,
    mju_sub,
)
from myotendon.mujoco.stages import (
    C_CLAMPED,
    C_INFO,
    C_ROW,
    C_STATUS,
    C_STEP,
    C_TERM_STEP,
    DIVERGED,
    QMAX,
    RUNNING,
    TERMINATED,
    WARNED,
    apply_forces,
    apply_tension,
    check_termination,
    control,
    record_paths,
    sense_paths,
)

__all__ = ["LEAN_FLAGS", "engine_dynamics", "engine_positions", "lean_reasons", "mj_step_n",
           "run_steps", "run_steps_python"]


# --- MuJoCo's half steps ------------------------------------------------------------------------


@kernel(inline="always")
def engine_positions(engine):
    """Stage 1: MuJoCo's position and velocity stages at the current state -- ``mj_step1``, or,
    with ``engine.lean``, only the ones a lean model needs (:func:`lean_reasons`): poses,
    centre-of-mass frames, the inertia and its factor, velocities and the bias force
    (``mj_kinematics``, ``mj_comPos``, ``mj_makeM``, ``mj_factorM``, ``mj_comVel``,
    ``mj_rne``), as ``mj_step1`` calls them."""
    if engine.lean:
        mj_kinematics(engine.m_ptr, engine.d_ptr)
        mj_comPos(engine.m_ptr, engine.d_ptr)
        mj_makeM(engine.m_ptr, engine.d_ptr)
        mj_factorM(engine.m_ptr, engine.d_ptr)
        mj_comVel(engine.m_ptr, engine.d_ptr)
        mj_rne(engine.m_ptr, engine.d_ptr, 0, engine.qfrc_bias.ctypes.data)
    else:
        mj_step1(engine.m_ptr, engine.d_ptr)


@kernel(inline="always")
def engine_dynamics(engine, dt):
    """Stage 9: accelerations and MuJoCo's Euler step over ``dt`` [s] -- ``mj_step2``, or, with
    ``engine.lean``, what it computes for a lean model: ``qacc = M^-1 (qfrc_applied -
    qfrc_bias)`` by MuJoCo's factor, ``qvel += dt qacc``, ``qpos`` advanced by ``mj_integratePos``,
    ``time += dt``; the same operations in the same order as ``mj_step2``, so the same bits."""
    if engine.lean:
        # MuJoCo's own vector operations: the package's kernels may fuse a multiply and an add
        # (FASTMATH), MuJoCo's step does not, and the lean step must round as it does
        nv = np.int32(engine.qacc.shape[0])
        mju_sub(engine.qacc.ctypes.data, engine.qfrc_applied.ctypes.data,
                engine.qfrc_bias.ctypes.data, nv)
        mj_solveM(engine.m_ptr, engine.d_ptr, engine.qacc.ctypes.data, engine.qacc.ctypes.data, 1)
        mju_addToScl(engine.qvel.ctypes.data, engine.qacc.ctypes.data, dt, nv)
        mj_integratePos(engine.m_ptr, engine.qpos.ctypes.data, engine.qvel.ctypes.data, dt)
        engine.time[0] += dt
    else:
        mj_step2(engine.m_ptr, engine.d_ptr)


LEAN_FLAGS = {"contact": mujoco.mjtDisableBit.mjDSBL_CONTACT,
              "constraint": mujoco.mjtDisableBit.mjDSBL_CONSTRAINT}
"""The ``<flag>`` settings a lean model must disable."""


def lean_reasons(m: mujoco.MjModel) -> list[str]:
    """Why ``m`` cannot be stepped by the lean pipeline (:func:`engine_positions`,
    :func:`engine_dynamics`): an empty list when it can.

    The lean pipeline leaves out every stage of ``mj_step1``/``mj_step2`` that has nothing to do
    for a model whose forces all come as ``qfrc_applied`` (and gravity): no actuators, tendons,
    sensors, flexes or plugins, no passive forces (joint springs and damping, gravity
    compensation, fluid forces), contact and constraints disabled, energy and sleep off, and
    MuJoCo's Euler integrator, and neither ``mjcb_control`` nor ``mjcb_passive`` set (checked
    now; set one later and the lean pipeline will not call it). ``xfrc_applied`` is not applied
    (the simulator refuses a run with it set).

    >>> m = mujoco.MjModel.from_xml_string(
    ...     '<mujoco><worldbody><body><joint type="slide" damping="1"/><geom size="1"/></body>'
    ...     '</worldbody></mujoco>')
    >>> lean_reasons(m)[:2]
    ['contact is not disabled (<flag contact="disable"/>)', 'constraint is not disabled (<flag constraint="disable"/>)']
    """
    out = []
    for name, bit in LEAN_FLAGS.items():
        if not m.opt.disableflags & bit:
            out.append(f'{name} is not disabled (<flag {name}="disable"/>)')
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER:
        out.append(f"integrator is {mujoco.mjtIntegrator(m.opt.integrator).name}, not mjINT_EULER")
    for what, n in (("actuators", m.nu), ("activations", m.na), ("tendons", m.ntendon),
                    ("sensors", m.nsensor), ("flexes", m.nflex), ("plugins", m.nplugin)):
        if n:
            out.append(f"it has {what} ({n})")
    for what, values in (("joint damping (dof_damping)", m.dof_damping),
                         ("joint stiffness (jnt_stiffness)", m.jnt_stiffness),
                         ("gravity compensation (body_gravcomp)", m.body_gravcomp)):
        if np.any(values != 0.0):
            out.append(f"it has {what}")
    if m.opt.density != 0.0 or m.opt.viscosity != 0.0:
        out.append("it has fluid forces (option density or viscosity)")
    for name in ("mjENBL_ENERGY", "mjENBL_SLEEP", "mjENBL_FWDINV"):
        bit = getattr(mujoco.mjtEnableBit, name, None)
        if bit is not None and m.opt.enableflags & bit:
            out.append(f"{name} is enabled")
    out += [f"MuJoCo's {name} callback is set" for name in callbacks_set()]
    return out


@kernel(inline="always")
def engine_failure(engine):
    """``(status, info)`` after a MuJoCo stage: a warning MuJoCo raised since the chunk began
    (``info`` its ``mjtWarning`` index, the lowest), a non-finite or huge body state (``info``
    ``-1``), or ``(RUNNING, 0)``."""
    # Loops without an early exit: with early returns here, LLVM left every loop over muscles
    # later in the compiled step scalar (benchmarks/walker.py; the implicit muscle step is
    # written to vectorize), and these loops are a few elements long.
    first = -1
    for w in range(engine.warning.shape[0] - 1, -1, -1):
        if engine.warning[w] != engine.warning_base[w]:
            first = w
    huge = 0
    for j in range(engine.qpos.shape[0]):
        huge += 0 if abs(engine.qpos[j]) <= QMAX else 1
    for j in range(engine.qvel.shape[0]):
        huge += 0 if abs(engine.qvel[j]) <= QMAX else 1
    if first >= 0:
        return WARNED, first
    if huge > 0:
        return DIVERGED, -1
    return RUNNING, 0


@kernel(inline="always")
def record_row(rec, paths, engine, state, row, k):
    """Stage: copy the state at step ``k`` into row ``row`` of the record."""
    rec.step[row] = k
    for j in range(engine.qpos.shape[0]):
        rec.qpos[row, j] = engine.qpos[j]
    for j in range(engine.qvel.shape[0]):
        rec.qvel[row, j] = engine.qvel[j]
    for i in range(state.a.shape[0]):
        rec.u[row, i] = state.u[i]
        rec.a[row, i] = state.a[i]
        rec.l_ce[row, i] = state.l_ce[i]
        rec.v_ce[row, i] = state.v_ce[i]
        rec.l_mtu[row, i] = state.l_mtu[i]
    for j in range(rec.userdata.shape[1]):
        rec.userdata[row, j] = engine.userdata[j]
    if rec.energy.shape[0] > 0 and state.acc.energy.shape[0] > 0:
        total = state.acc.energy.shape[0] - 1  # an energy meter's last row: each muscle's total
        for i in range(rec.energy.shape[1]):
            rec.energy[row, i] = state.acc.energy[total, i]
    record_paths(paths, engine, rec, row)


@kernel(inline="always")
def _begin_step(engine, paths, muscles, state, ctrl, term, rec, counters, k):
    """Stages 1-4 at step ``k`` (``mj_step1`` done): checks, termination, control, record.
    Returns False when the run stops here. (:func:`run_steps` writes these stages out in its
    own body; keep the two the same.)"""
    status, info = engine_failure(engine)
    if status != RUNNING:
        counters[C_STATUS] = status
        counters[C_INFO] = info
        counters[C_TERM_STEP] = k
        return False
    cond = check_termination(term, engine, k)
    counters[C_CLAMPED] += control(ctrl, k, engine, muscles, state)
    meter(muscles.meter, muscles.p, muscles.form, state.u, state.a, state.l_mtu, state.l_ce,
          state.v_ce, state.acc, k)
    if cond >= 0 or k % rec.every == 0:
        row = counters[C_ROW]
        if row < rec.step.shape[0]:
            record_row(rec, paths, engine, state, row, k)
            counters[C_ROW] = row + 1
    if cond >= 0:
        counters[C_STATUS] = TERMINATED
        counters[C_INFO] = cond
        counters[C_TERM_STEP] = k
        return False
    return True


@kernel(inline="always")
def _muscle_step(engine, paths, muscles, state, forces, counters, k, dt):
    """Stages 5-8 at step ``k``: paths, muscles, forces on the body, other applied forces.
    Returns False when a tension diverged (nothing is applied then). (:func:`run_steps` writes
    these stages out in its own body; keep the two the same.)"""
    sense_paths(paths, engine, dt, state.l_now, state.l_mtu)
    step_muscles(muscles.method, muscles.p, muscles.form, state.u, state.l_now, state.l_mtu,
                 state.a, state.l_ce, state.v_ce, state.history)
    for j in range(engine.qfrc_applied.shape[0]):
        engine.qfrc_applied[j] = 0.0
    bad = apply_tension(paths, engine, muscles.p, state.l_mtu, state.l_ce)
    if bad >= 0:
        counters[C_STATUS] = DIVERGED
        counters[C_INFO] = bad
        counters[C_TERM_STEP] = k + 1
        return False
    apply_forces(forces, engine, k)
    return True


@kernel(_nrt=False)
def run_steps(engine, paths, muscles, state, ctrl, forces, term, rec, counters, n_steps, dt,
              final):
    """Run ``n_steps`` steps of the coupled loop from step ``counters[C_STEP]`` (the stages of
    :mod:`myotendon.mujoco.stages`), stopping early when ``counters[C_STATUS]`` turns non-zero.

    ``engine``, ``paths``, ``muscles``, ``state``, ``ctrl``, ``forces``, ``term`` and ``rec``
    are the structures and kinds of :mod:`myotendon.mujoco.stages`; ``dt`` [s] is MuJoCo's
    step. With ``final`` the state after the last step is made current (``mj_step1``), checked,
    and recorded whatever its step (its excitation: the one a continued run would hold next).
    """
    # Compiled without Numba's reference counting (_nrt=False): every array the structures hold
    # belongs to the caller for the whole call and no stage allocates one (Numba refuses to
    # compile a stage that does), so the counts would only be atomic increments and decrements
    # of each array a structure carries, every time it is handed to an inlined stage.
    # The stages are called here, in the loop's own body, rather than through _begin_step and
    # _muscle_step (which the Python reference runs): each level of inlined function that the
    # structures pass through costs reference-count traffic on every array they hold, per step
    # (benchmarks/walker.py measured 1.5-3 us a step on the walker); the arithmetic is the same.
    for _ in range(n_steps):
        k = counters[C_STEP]
        engine_positions(engine)
        status, info = engine_failure(engine)
        if status != RUNNING:
            counters[C_STATUS] = status
            counters[C_INFO] = info
            counters[C_TERM_STEP] = k
            return
        cond = check_termination(term, engine, k)
        counters[C_CLAMPED] += control(ctrl, k, engine, muscles, state)
        meter(muscles.meter, muscles.p, muscles.form, state.u, state.a, state.l_mtu, state.l_ce,
              state.v_ce, state.acc, k)
        if cond >= 0 or k % rec.every == 0:
            row = counters[C_ROW]
            if row < rec.step.shape[0]:
                record_row(rec, paths, engine, state, row, k)
                counters[C_ROW] = row + 1
        if cond >= 0:
            counters[C_STATUS] = TERMINATED
            counters[C_INFO] = cond
            counters[C_TERM_STEP] = k
            return
        sense_paths(paths, engine, dt, state.l_now, state.l_mtu)
        step_muscles(muscles.method, muscles.p, muscles.form, state.u, state.l_now, state.l_mtu,
                     state.a, state.l_ce, state.v_ce, state.history)
        for j in range(engine.qfrc_applied.shape[0]):
            engine.qfrc_applied[j] = 0.0
        bad = apply_tension(paths, engine, muscles.p, state.l_mtu, state.l_ce)
        if bad >= 0:
            counters[C_STATUS] = DIVERGED
            counters[C_INFO] = bad
            counters[C_TERM_STEP] = k + 1
            return
        apply_forces(forces, engine, k)
        engine_dynamics(engine, dt)
        counters[C_STEP] = k + 1
    if final:
        _finish(engine, paths, muscles, state, ctrl, term, rec, counters)


@kernel(inline="always")
def _finish(engine, paths, muscles, state, ctrl, term, rec, counters):
    engine_positions(engine)
    _finish_after_step1(engine, paths, muscles, state, ctrl, term, rec, counters)


# --- the Python reference: the same stages, stepped from Python -------------------------------


@kernel
def _py_begin(engine, paths, muscles, state, ctrl, term, rec, counters, k):
    return _begin_step(engine, paths, muscles, state, ctrl, term, rec, counters, k)


@kernel
def _py_muscles(engine, paths, muscles, state, forces, counters, k, dt):
    return _muscle_step(engine, paths, muscles, state, forces, counters, k, dt)


@kernel
def _py_finish(engine, paths, muscles, state, ctrl, term, rec, counters):
    _finish_after_step1(engine, paths, muscles, state, ctrl, term, rec, counters)


@kernel(inline="always")
def _finish_after_step1(engine, paths, muscles, state, ctrl, term, rec, counters):
    # the excitation at the final time is recorded with it; control stages are idempotent per
    # step, so a run continued from here asks for it again and gets the same
    k = counters[C_STEP]
    status, info = engine_failure(engine)
    if status != RUNNING:
        counters[C_STATUS] = status
        counters[C_INFO] = info
        counters[C_TERM_STEP] = k
        return
    cond = check_termination(term, engine, k)
    control(ctrl, k, engine, muscles, state)
    meter(muscles.meter, muscles.p, muscles.form, state.u, state.a, state.l_mtu, state.l_ce,
          state.v_ce, state.acc, k)
    if counters[C_ROW] < rec.step.shape[0]:
        record_row(rec, paths, engine, state, counters[C_ROW], k)
        counters[C_ROW] += 1
    if cond >= 0:
        counters[C_STATUS] = TERMINATED
        counters[C_INFO] = cond
    counters[C_TERM_STEP] = k


def run_steps_python(m: mujoco.MjModel, d: mujoco.MjData, engine, paths, muscles, state, ctrl,
                     forces, term, rec, counters, n_steps: int, dt: float, final: bool) -> None:
    """The same loop as :func:`run_steps`, stepped from Python (the reference implementation):
    MuJoCo's half steps (or the lean pipeline's stages) through its Python bindings, each group
    of stages through a compiled wrapper of the very kernels :func:`run_steps` inlines."""
    for _ in range(n_steps):
        k = int(counters[C_STEP])
        _py_positions(m, d, engine.lean)
        if not _py_begin(engine, paths, muscles, state, ctrl, term, rec, counters, k):
            return
        if not _py_muscles(engine, paths, muscles, state, forces, counters, k, dt):
            return
        _py_dynamics(m, d, engine.lean, dt)
        counters[C_STEP] = k + 1
    if final:
        _py_positions(m, d, engine.lean)
        _py_finish(engine, paths, muscles, state, ctrl, term, rec, counters)


def _py_positions(m: mujoco.MjModel, d: mujoco.MjData, lean: bool) -> None:
    """:func:`engine_positions` through MuJoCo's Python bindings."""
    if not lean:
        mujoco.mj_step1(m, d)
        return
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_makeM(m, d)
    mujoco.mj_factorM(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_rne(m, d, 0, d.qfrc_bias)


def _py_dynamics(m: mujoco.MjModel, d: mujoco.MjData, lean: bool, dt: float) -> None:
    """:func:`engine_dynamics` through MuJoCo's Python bindings."""
    if not lean:
        mujoco.mj_step2(m, d)
        return
    qfrc = d.qfrc_applied - d.qfrc_bias
    mujoco.mj_solveM(m, d, d.qacc.reshape(1, -1), qfrc.reshape(1, -1))
    d.qvel += d.qacc * dt
    mujoco.mj_integratePos(m, d.qpos, d.qvel, dt)
    d.time += dt


@kernel
def mj_step_n(m_ptr, d_ptr, n_steps):
    """``mj_step`` ``n_steps`` times in compiled code: MuJoCo on its own, for benchmarks."""
    for _ in range(n_steps):
        mj_step(m_ptr, d_ptr)
