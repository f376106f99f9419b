r"""Geyer's ground and soft joint limits as applied forces, integrated linearly implicitly.

Two applied-force kinds for the ``apply_forces`` seam of :mod:`myotendon.mujoco.stages`:

- :class:`GeyerGround` -- Geyer & Herr 2010's ground at contact points (MuJoCo sites), with a
  stick/slide state machine per point, and the model's soft joint limits; both are stiff
  dampers, so their forces are solved together, implicitly in the body's velocities;
- :class:`SitePushes` -- constant forces on sites over step windows (pushes on the trunk).

A :class:`GeyerGround` must come **last** in a :func:`~myotendon.mujoco.stages.force_list`:
its solve takes every other generalized force of the step as given (``qfrc_applied`` as it
stands, MuJoCo's passive and bias forces), and it needs a model with no actuators, no active
constraints and zero joint damping (MuJoCo's Euler step is then ``qacc = M^-1 qfrc``, which the
solve relies on; :func:`check_model` says what is wrong otherwise).

The ground (per contact point, ``docs/walker.md``; heights ``z`` above the ground, in contact
while ``z <= 0``)
----------------------------------------------------------------------------------------
- vertical: ``F_z = -k_z z (1 - zdot / v_z)`` while ``zdot / v_z < 1``, else 0;
- horizontal, sticking: ``F_x = -k_x dx (1 + sgn(dx) xdot / v_x)``, ``dx = x - x_anchor``, the
  anchor where sticking began; sticking turns into sliding when ``|F_x| > mu_stick F_z``;
- sliding: ``F_x = -sgn(xdot) mu_slide F_z``; sliding turns into sticking when
  ``|xdot| < v_stick``, and when the solved step would reverse the point's velocity (Coulomb
  friction stops a point, it does not push it back).

The soft limits: past a limit by ``dphi > 0`` a torque ``k dphi (1 + dphi_dot / w_max)`` toward
the allowed range while that factor is positive (the same law as
:class:`~myotendon.mujoco.stages.SoftLimits`).

The implicit solve
------------------
Every force above is ``F(y, ydot)`` of a coordinate ``y`` (a point's height or horizontal
position, a joint angle) whose velocity is ``u = J v`` (``J`` the site's translation Jacobian,
or a unit row for a joint). Over a step ``h`` MuJoCo's Euler integrator takes
``v+ = v + h a`` and ``y+ = y + h u+``. The force is evaluated at the end of the step,
linearized (one Newton step of backward Euler)::

    F+ = F + dF/dy h u+ + dF/dydot (u+ - u) = e - G (u+ - u),
    e = F - K h u,   G = C + h K,   K = -dF/dy,  C = -dF/dydot

(``K`` is clipped at zero so that ``G`` never adds energy). With all of them, the step's
accelerations solve ::

    (M + h sum_p J_p' G_p J_p) a = qfrc_applied + qfrc_passive - qfrc_bias + sum_p J_p' e_p

(a joint limit's ``J`` is a unit row). The solve uses the low rank of the update: with ``J``
the ``r`` rows in force (two per point in the ground, one per engaged limit), ``W = M^-1 J'``
and ``a_0 = M^-1 (qfrc + J' e)``, the push-through identity gives ``a = a_0 - W y`` with the
small system ``(I + h G J W) y = h G J a_0`` (``r x r``, Gaussian elimination with partial
pivoting, since a sliding point's ``G`` is not symmetric: ``F_x = -s mu F_z`` follows the
vertical force), and the solved forces are ``F+ = e - h G J a = e - y``. The system needs
only ``J W = J M^-1 J'`` and ``J M^-1 qfrc``: with MuJoCo's own tree-sparse factor
``M = L' D L`` (``mj_step1`` made it) and the half solve ``x = D^-1/2 L'^-1 y`` of each row
(``mj_solveM2``, one call for ``r + 1`` right-hand sides), ``y_a' M^-1 y_b = x_a' x_b``. No
dense ``nv x nv`` matrix is formed and no full solve is made. The solved forces are written
to ``qfrc_applied``, so that MuJoCo's own step makes ``a``. Then the state machine is checked
on the solved forces: a point whose vertical force came out negative is dropped, a sticking
point past its friction limit slides, a sliding point whose velocity would reverse sticks, and
the small system is solved again with the same ``J W`` (each point changes at most once per
step). The point's state, anchor and solved force are
kept in MuJoCo's ``userdata`` (:data:`U_STATE` ...), so a snapshot carries them and a
controller reads them.

>>> import numpy as np
>>> k_z = 80.0 * 9.81 / 0.01                 # 80 kg on 1 cm
>>> round(80.0 * 9.81 / 4 / k_z * 1000, 3)   # static sink [mm] of 80 kg on four points
2.5
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from myotendon._jit import kernel
from myotendon.errors import ParameterError
from myotendon.mujoco._capi import mj_jacSite, mj_solveM2
from myotendon.mujoco.stages import FORCES, apply_forces

__all__ = [
    "GROUND_FIELDS", "GeyerGround", "NONE", "SLIDE", "STICK", "SitePushes", "U_ANCHOR",
    "U_FX", "U_FZ", "U_STATE", "U_STRIDE", "apply_forces_now", "check_model", "geyer_ground",
    "ground_params", "site_pushes",
]

NONE, STICK, SLIDE = 0, 1, 2
"""A contact point's state: out of the ground, sticking, sliding."""

U_STATE, U_ANCHOR, U_FX, U_FZ = 0, 1, 2, 3
"""Per contact point ``p``, its slots at ``userdata[adr + U_STRIDE p + U_*]``: state, anchor
``x`` [m], the solved horizontal and vertical ground force on the point [N] (over the last step,
i.e. at the end of it)."""
U_STRIDE = 4

GROUND_FIELDS = ("k_z", "v_z", "k_x", "v_x", "mu_stick", "mu_slide", "v_stick")
"""The ground's constants, in the order of ``GeyerGround.params`` (then ``h``, the step)."""
_KZ, _VZ, _KX, _VX, _MU_STICK, _MU_SLIDE, _V_STICK, _H = range(8)


class GeyerGround(NamedTuple):
    r"""Geyer's ground at the sites ``site`` and soft limits on hinges, solved implicitly.

    ``params`` holds :data:`GROUND_FIELDS` and the step ``h`` [s]; ``ud`` the first userdata
    slot of the points' state; per limit ``j``: ``lim_qpos``, ``lim_dof``, ``lim_lower``,
    ``lim_upper`` [rad] (``-inf``/``inf`` for none), ``lim_k`` [N m/rad] and ``lim_w`` [rad/s].
    The rest is scratch. Build it with :func:`geyer_ground`.
    """

    site: NDArray[np.int64]
    params: NDArray[np.float64]
    ud: int
    lim_qpos: NDArray[np.int64]
    lim_dof: NDArray[np.int64]
    lim_lower: NDArray[np.float64]
    lim_upper: NDArray[np.float64]
    lim_k: NDArray[np.float64]
    lim_w: NDArray[np.float64]
    jac: NDArray[np.float64]        # (n_points, 3, nv)
    rows: NDArray[np.float64]       # (1 + n_rows, nv): the step's other forces, then J's rows
    half: NDArray[np.float64]       # (1 + n_rows, nv): the half solve D^-1/2 L'^-1 of each
    sqrt_dinv: NDArray[np.float64]  # (nv,): sqrt(1/diag(D)) of M's factor
    dl: NDArray[np.float64]         # (n_rows, n_rows): J M^-1 J' of the rows in force
    cb: NDArray[np.float64]         # (n_rows,): J M^-1 (the step's other forces)
    sm: NDArray[np.float64]         # (n_rows, n_rows): the small system
    b: NDArray[np.float64]          # (n_rows,)
    y: NDArray[np.float64]          # (n_rows,)
    rv: NDArray[np.float64]         # (n_rows, 4): e, h G on itself, h G on its partner, F+
    ci: NDArray[np.int64]           # (n_rows, 2): kind (x, z, limit) and point or limit index
    act: NDArray[np.int64]          # (n_rows + 1,): the rows in this solve, then their count
    cand: NDArray[np.int64]         # (n_points,): a point's x row (its z row follows), or -1
    pt: NDArray[np.float64]         # (n_points, 10): see _P_*
    lim: NDArray[np.float64]        # (n_limits, 3): explicit torque, G, active
    stats: NDArray[np.int64]        # solves, drops, stick->slide, slide->stick in the solve


_ROW_X, _ROW_Z, _ROW_LIMIT = 0, 1, 2
"""A row's kind (``GeyerGround.ci[:, 0]``)."""


# per-point scratch columns
_P_ACTIVE, _P_UX, _P_UZ, _P_EX, _P_EZ, _P_GXX, _P_GXZ, _P_GZZ, _P_CHANGED, _P_SIGN = range(10)


def ground_params(k_z: float, v_z: float = 0.03, k_x: float | None = None, v_x: float = 0.03,
                  mu_stick: float = 0.9, mu_slide: float = 0.8,
                  v_stick: float = 0.01) -> dict[str, float]:
    """Geyer's ground constants, checked: ``k_z`` [N/m] (Geyer: body weight over 1 cm), ``v_z``
    [m/s], ``k_x`` [N/m] (default ``k_z / 10``: body weight over 10 cm), ``v_x`` [m/s], the
    friction coefficients and the slide-to-stick speed ``v_stick`` [m/s].

    >>> ground_params(78480.0)["k_x"]
    7848.0
    """
    values = {"k_z": k_z, "v_z": v_z, "k_x": k_z / 10.0 if k_x is None else k_x, "v_x": v_x,
              "mu_stick": mu_stick, "mu_slide": mu_slide, "v_stick": v_stick}
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"ground {name} must be finite and > 0, got {value!r}")
    if mu_slide > mu_stick:
        raise ParameterError(f"ground mu_slide ({mu_slide!r}) must not exceed mu_stick "
                             f"({mu_stick!r})")
    return {k: float(v) for k, v in values.items()}


def check_model(m: mujoco.MjModel) -> None:
    """Refuse a model :class:`GeyerGround`'s solve cannot serve (see the module docstring)."""
    problems = []
    if m.nu:
        problems.append(f"it has {m.nu} actuator(s)")
    if np.any(m.dof_damping != 0):
        problems.append("a joint has damping")
    if int(m.opt.integrator) != int(mujoco.mjtIntegrator.mjINT_EULER):
        problems.append("its integrator is not Euler")
    constraint_off = m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    if not constraint_off and (m.neq or np.any(m.jnt_limited) or not (
            m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT))):
        problems.append("its constraints (contacts, limits, equalities) are on")
    if problems:
        raise ParameterError("Geyer's ground solves the step itself and needs a model without "
                             "actuators, constraints or joint damping, with MuJoCo's Euler "
                             "integrator: " + "; ".join(problems))


def geyer_ground(m: mujoco.MjModel, sites: list[str], params: dict[str, float], dt: float,
                 *, limits: dict | None = None, userdata_adr: int = 0) -> GeyerGround:
    """A :class:`GeyerGround` for the named ``sites`` of ``m`` at step ``dt`` [s].

    ``limits`` maps arrays ``qpos``, ``dof`` (addresses), ``lower``, ``upper`` [rad], ``k``
    [N m/rad] and ``w`` [rad/s], one entry per limited joint (none by default). The points'
    state takes ``U_STRIDE * len(sites)`` slots of ``userdata`` from ``userdata_adr``.
    """
    check_model(m)
    ids = []
    for name in sites:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ParameterError(f"no site {name!r} in the model")
        ids.append(sid)
    n_p = len(ids)
    if userdata_adr + U_STRIDE * n_p > m.nuserdata:
        raise ParameterError(f"Geyer's ground needs {U_STRIDE * n_p} userdata slots from "
                             f"{userdata_adr}; the model has nuserdata = {m.nuserdata}")
    lim = limits or {}
    n_l = len(lim.get("qpos", ()))

    def arr(key, dtype=np.float64):
        return np.asarray(lim.get(key, np.zeros(0)), dtype=dtype).reshape(n_l).copy()

    p = np.array([params[f] for f in GROUND_FIELDS] + [float(dt)])
    nv = m.nv
    n_r = 2 * n_p + n_l
    return GeyerGround(
        np.array(ids, dtype=np.int64), p, int(userdata_adr), arr("qpos", np.int64),
        arr("dof", np.int64), arr("lower"), arr("upper"), arr("k"), arr("w"),
        np.zeros((n_p, 3, nv)), np.zeros((1 + n_r, nv)), np.zeros((1 + n_r, nv)), np.zeros(nv),
        np.zeros((n_r, n_r)), np.zeros(n_r), np.zeros((n_r, n_r)), np.zeros(n_r), np.zeros(n_r),
        np.zeros((n_r, 4)), np.zeros((n_r, 2), dtype=np.int64), np.zeros(n_r + 1, dtype=np.int64),
        np.full(n_p, -1, dtype=np.int64), np.zeros((n_p, 10)), np.zeros((n_l, 3)),
        np.zeros(4, dtype=np.int64))


# --- the compiled kind ----------------------------------------------------------------------


@kernel(inline="always")
def _solve_dense(a, b, x, n):
    """Solve ``a x = b`` on the leading ``n x n`` block by Gaussian elimination with partial
    pivoting (``a``, ``b`` are overwritten)."""
    for c in range(n):
        piv = c
        best = abs(a[c, c])
        for r in range(c + 1, n):
            if abs(a[r, c]) > best:
                best = abs(a[r, c])
                piv = r
        if piv != c:  # columns left of c are never read again
            for j in range(c, n):
                tmp = a[c, j]
                a[c, j] = a[piv, j]
                a[piv, j] = tmp
            tmp = b[c]
            b[c] = b[piv]
            b[piv] = tmp
        inv = 1.0 / a[c, c]
        for r in range(c + 1, n):
            f = a[r, c] * inv
            if f != 0.0:
                for j in range(c + 1, n):
                    a[r, j] -= f * a[c, j]
                b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        s = b[c]
        for j in range(c + 1, n):
            s -= a[c, j] * x[j]
        x[c] = s / a[c, c]


@kernel(inline="always")
def _point_setup(g, engine, p, h):
    """State machine at the start of the step and the point's linearized force (``e``, ``G``)."""
    ud = engine.userdata
    slot = g.ud + U_STRIDE * p
    s = g.site[p]
    x = engine.site_xpos[s, 0]
    z = engine.site_xpos[s, 2]
    row = g.pt[p]
    row[_P_CHANGED] = 0.0
    if z > 0.0:
        ud[slot + U_STATE] = NONE
        ud[slot + U_FX] = 0.0
        ud[slot + U_FZ] = 0.0
        row[_P_ACTIVE] = 0.0
        return
    mj_jacSite(engine.m_ptr, engine.d_ptr, g.jac[p].ctypes.data, 0, np.int32(s))
    ux = 0.0
    uz = 0.0
    for j in range(engine.qvel.shape[0]):
        ux += g.jac[p, 0, j] * engine.qvel[j]
        uz += g.jac[p, 2, j] * engine.qvel[j]
    prm = g.params
    state = ud[slot + U_STATE]
    if state == NONE:
        state = STICK
        ud[slot + U_ANCHOR] = x
    elif state == SLIDE and abs(ux) < prm[_V_STICK]:
        state = STICK
        ud[slot + U_ANCHOR] = x
    elif state == STICK and abs(ud[slot + U_FX]) > prm[_MU_STICK] * ud[slot + U_FZ]:
        state = SLIDE
        row[_P_SIGN] = 1.0 if ux > 0.0 else (-1.0 if ux < 0.0 else
                                             (-1.0 if ud[slot + U_FX] > 0.0 else 1.0))
    if state == SLIDE and ux != 0.0:
        row[_P_SIGN] = 1.0 if ux > 0.0 else -1.0
    ud[slot + U_STATE] = state
    row[_P_UX] = ux
    row[_P_UZ] = uz
    # vertical: F = k_z pen (1 - uz/v_z); K = -dF/dz = k_z (1 - uz/v_z); C = k_z pen / v_z
    factor = 1.0 - uz / prm[_VZ]
    if factor <= 0.0:  # leaving faster than the ground relaxes: no force, in the ground still
        ud[slot + U_FX] = 0.0
        ud[slot + U_FZ] = 0.0
        row[_P_ACTIVE] = 0.0
        return
    row[_P_ACTIVE] = 1.0
    pen = -z
    kz = prm[_KZ] * factor
    row[_P_EZ] = prm[_KZ] * pen * factor - kz * h * uz
    row[_P_GZZ] = prm[_KZ] * pen / prm[_VZ] + h * kz
    _horizontal(g, engine, p, h, x)


@kernel(inline="always")
def _horizontal(g, engine, p, h, x):
    ud = engine.userdata
    slot = g.ud + U_STRIDE * p
    row = g.pt[p]
    prm = g.params
    ux = row[_P_UX]
    if ud[slot + U_STATE] == STICK:
        dx = x - ud[slot + U_ANCHOR]
        sg = 1.0 if dx > 0.0 else (-1.0 if dx < 0.0 else 0.0)
        factor = 1.0 + sg * ux / prm[_VX]
        kx = max(prm[_KX] * factor, 0.0)
        row[_P_EX] = -prm[_KX] * dx * factor - kx * h * ux
        row[_P_GXX] = prm[_KX] * abs(dx) / prm[_VX] + h * kx
        row[_P_GXZ] = 0.0
    else:
        s = row[_P_SIGN]
        mu = prm[_MU_SLIDE]
        row[_P_EX] = -s * mu * row[_P_EZ]
        row[_P_GXX] = 0.0
        row[_P_GXZ] = -s * mu * row[_P_GZZ]


@kernel(inline="always")
def _limits_setup(g, engine, h):
    for j in range(g.lim_qpos.shape[0]):
        q = engine.qpos[g.lim_qpos[j]]
        v = engine.qvel[g.lim_dof[j]]
        k = g.lim_k[j]
        w = g.lim_w[j]
        g.lim[j, 2] = 0.0
        if q > g.lim_upper[j]:
            dphi = q - g.lim_upper[j]
            factor = 1.0 + v / w
            if factor > 0.0:
                kq = k * factor
                g.lim[j, 0] = -k * dphi * factor - kq * h * v
                g.lim[j, 1] = k * dphi / w + h * kq
                g.lim[j, 2] = 1.0
        elif q < g.lim_lower[j]:
            dphi = g.lim_lower[j] - q
            factor = 1.0 - v / w
            if factor > 0.0:
                kq = k * factor
                g.lim[j, 0] = k * dphi * factor - kq * h * v
                g.lim[j, 1] = k * dphi / w + h * kq
                g.lim[j, 2] = 1.0


@kernel(inline="always")
def _solve(g, h, n_cand):
    """The small system over the rows in force now (their ``e`` and ``G`` from the points' and
    limits' scratch): the solved forces into ``rv[:, 3]``, the rows into ``act``."""
    n = 0
    for c in range(n_cand):
        kind = g.ci[c, 0]
        idx = g.ci[c, 1]
        if kind == _ROW_LIMIT:
            on = g.lim[idx, 2] != 0.0
            e = g.lim[idx, 0]
            gs = h * g.lim[idx, 1]
            gx = 0.0
        elif kind == _ROW_X:
            on = g.pt[idx, _P_ACTIVE] != 0.0
            e = g.pt[idx, _P_EX]
            gs = h * g.pt[idx, _P_GXX]
            gx = h * g.pt[idx, _P_GXZ]
        else:
            on = g.pt[idx, _P_ACTIVE] != 0.0
            e = g.pt[idx, _P_EZ]
            gs = h * g.pt[idx, _P_GZZ]
            gx = 0.0
        g.rv[c, 0] = e
        g.rv[c, 1] = gs
        g.rv[c, 2] = gx
        g.rv[c, 3] = 0.0
        if on:
            g.act[n] = c
            n += 1
    g.act[g.act.shape[0] - 1] = n
    for ia in range(n):  # J a_0, a_0 = M^-1 (qfrc + J' e)
        c = g.act[ia]
        s = g.cb[c]
        for ib in range(n):
            s += g.dl[c, g.act[ib]] * g.rv[g.act[ib], 0]
        g.y[ia] = s
    for ia in range(n):  # an x row couples to its point's z row, the next one in force
        c = g.act[ia]
        gs = g.rv[c, 1]
        gx = g.rv[c, 2]
        x_row = g.ci[c, 0] == _ROW_X
        g.b[ia] = gs * g.y[ia] + (gx * g.y[ia + 1] if x_row else 0.0)
        for ib in range(n):
            d = g.act[ib]
            v = gs * g.dl[c, d] + (gx * g.dl[c + 1, d] if x_row else 0.0)
            g.sm[ia, ib] = v + (1.0 if ia == ib else 0.0)
    g.stats[0] += 1
    _solve_dense(g.sm, g.b, g.y, n)
    for ia in range(n):
        c = g.act[ia]
        g.rv[c, 3] = g.rv[c, 0] - g.y[ia]


@kernel(inline="always")
def _row_rate(g, c):
    """``(J a)`` of row ``c`` at the solved accelerations."""
    n = g.act[g.act.shape[0] - 1]
    s = g.cb[c]
    for ib in range(n):
        s += g.dl[c, g.act[ib]] * g.rv[g.act[ib], 3]
    return s


@kernel(inline="always")
def _check_points(g, engine, h):
    """The state machine on the solved forces; True when a point changed (solve again)."""
    ud = engine.userdata
    prm = g.params
    again = False
    for p in range(g.site.shape[0]):
        row = g.pt[p]
        if row[_P_ACTIVE] == 0.0 or row[_P_CHANGED] != 0.0:
            continue
        slot = g.ud + U_STRIDE * p
        c = g.cand[p]
        fx = g.rv[c, 3]
        fz = g.rv[c + 1, 3]
        if fz < 0.0:  # the ground cannot pull: the point carries nothing this step
            row[_P_ACTIVE] = 0.0
            row[_P_CHANGED] = 1.0
            g.stats[1] += 1
            again = True
            continue
        state = ud[slot + U_STATE]
        if state == STICK and abs(fx) > prm[_MU_STICK] * fz:
            ud[slot + U_STATE] = SLIDE
            row[_P_SIGN] = -1.0 if fx > 0.0 else 1.0  # friction keeps the sticking force's sense
            _horizontal(g, engine, p, h, 0.0)
            row[_P_CHANGED] = 1.0
            g.stats[2] += 1
            again = True
        elif state == SLIDE and (row[_P_UX] + h * _row_rate(g, c)) * row[_P_SIGN] < 0.0:
            ud[slot + U_STATE] = STICK
            x = engine.site_xpos[g.site[p], 0]
            ud[slot + U_ANCHOR] = x
            _horizontal(g, engine, p, h, x)
            row[_P_CHANGED] = 1.0
            g.stats[3] += 1
            again = True
    return again


@kernel(inline="always")
def _project(g, engine, n_cand):
    """``J M^-1 J'`` into ``dl`` and ``J M^-1 f`` into ``cb`` (``f`` the step's other forces,
    ``rows[0]``), from half solves: with ``M = L' D L`` (MuJoCo's factor) and
    ``x = D^-1/2 L'^-1 y`` of each row, ``y_a' M^-1 y_b = x_a' x_b``."""
    nv = engine.qvel.shape[0]
    for i in range(nv):
        g.sqrt_dinv[i] = np.sqrt(engine.qLDiagInv[i])
    mj_solveM2(engine.m_ptr, engine.d_ptr, g.half.ctypes.data, g.rows.ctypes.data,
               g.sqrt_dinv.ctypes.data, np.int32(1 + n_cand))
    for a in range(n_cand):
        s = 0.0
        for i in range(nv):
            s += g.half[1 + a, i] * g.half[0, i]
        g.cb[a] = s
        for b in range(a, n_cand):
            s = 0.0
            for i in range(nv):
                s += g.half[1 + a, i] * g.half[1 + b, i]
            g.dl[a, b] = s
            g.dl[b, a] = s


def _geyer_ground(forces, engine, k):
    g = forces
    h = g.params[_H]
    nv = engine.qvel.shape[0]
    n_p = g.site.shape[0]
    _limits_setup(g, engine, h)
    for p in range(n_p):
        _point_setup(g, engine, p, h)
    # the rows that may carry a force this step: points in the ground, engaged limits
    n_cand = 0
    for p in range(n_p):
        g.cand[p] = -1
        if g.pt[p, _P_ACTIVE] != 0.0:
            g.cand[p] = n_cand
            for r in range(2):
                for i in range(nv):
                    g.rows[1 + n_cand, i] = g.jac[p, 2 * r, i]
                g.ci[n_cand, 0] = _ROW_X if r == 0 else _ROW_Z
                g.ci[n_cand, 1] = p
                n_cand += 1
    for j in range(g.lim_qpos.shape[0]):
        if g.lim[j, 2] != 0.0:
            for i in range(nv):
                g.rows[1 + n_cand, i] = 0.0
            g.rows[1 + n_cand, g.lim_dof[j]] = 1.0
            g.ci[n_cand, 0] = _ROW_LIMIT
            g.ci[n_cand, 1] = j
            n_cand += 1
    if n_cand > 0:
        for i in range(nv):
            g.rows[0, i] = engine.qfrc_applied[i] + engine.qfrc_passive[i] - engine.qfrc_bias[i]
        _project(g, engine, n_cand)
        _solve(g, h, n_cand)
        for _ in range(2 * n_p):
            if not _check_points(g, engine, h):
                break
            _solve(g, h, n_cand)
    else:
        g.act[g.act.shape[0] - 1] = 0
    # the solved forces, applied: MuJoCo's Euler step then makes the solved accelerations
    n = g.act[g.act.shape[0] - 1]
    for ia in range(n):
        c = g.act[ia]
        f = g.rv[c, 3]
        for i in range(nv):
            engine.qfrc_applied[i] += g.rows[1 + c, i] * f
    ud = engine.userdata
    for p in range(n_p):
        slot = g.ud + U_STRIDE * p
        if g.pt[p, _P_ACTIVE] == 0.0:
            ud[slot + U_FX] = 0.0
            ud[slot + U_FZ] = 0.0
        else:
            ud[slot + U_FX] = g.rv[g.cand[p], 3]
            ud[slot + U_FZ] = g.rv[g.cand[p] + 1, 3]


FORCES[GeyerGround] = _geyer_ground


# --- pushes ------------------------------------------------------------------------------------


class SitePushes(NamedTuple):
    """Push ``i``: the world force ``force[i]`` [N] (3,) on site ``site[i]`` over the steps
    ``k0[i] <= k < k1[i]``; ``jac`` is scratch (3, nv)."""

    site: NDArray[np.int64]
    k0: NDArray[np.int64]
    k1: NDArray[np.int64]
    force: NDArray[np.float64]
    jac: NDArray[np.float64]


def site_pushes(m: mujoco.MjModel, dt: float,
                pushes: list[tuple[str, float, float, tuple[float, float, float]]]) -> SitePushes:
    """:class:`SitePushes` from ``(site, t_start [s], duration [s], (F_x, F_y, F_z) [N])``
    tuples, at step ``dt`` (the window is rounded to whole steps)."""
    sites, k0, k1, force = [], [], [], []
    for site, t0, duration, f in pushes:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
        if sid < 0:
            raise ParameterError(f"push: no site {site!r} in the model")
        if not (np.isfinite(t0) and t0 >= 0 and np.isfinite(duration) and duration > 0):
            raise ParameterError(f"push: time must be >= 0 and duration > 0 [s], got "
                                 f"{t0!r}, {duration!r}")
        f = np.asarray(f, dtype=np.float64)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ParameterError(f"push: force must be 3 finite numbers [N], got {f.tolist()!r}")
        sites.append(sid)
        k0.append(round(t0 / dt))
        k1.append(max(round((t0 + duration) / dt), round(t0 / dt) + 1))
        force.append(f)
    return SitePushes(np.array(sites, dtype=np.int64), np.array(k0, dtype=np.int64),
                      np.array(k1, dtype=np.int64), np.array(force).reshape(len(sites), 3),
                      np.zeros((3, m.nv)))


def _site_pushes(forces, engine, k):
    for i in range(forces.site.shape[0]):
        if forces.k0[i] <= k < forces.k1[i]:
            mj_jacSite(engine.m_ptr, engine.d_ptr, forces.jac.ctypes.data, 0,
                       np.int32(forces.site[i]))
            for j in range(engine.qvel.shape[0]):
                engine.qfrc_applied[j] += (forces.jac[0, j] * forces.force[i, 0]
                                           + forces.jac[1, j] * forces.force[i, 1]
                                           + forces.jac[2, j] * forces.force[i, 2])


FORCES[SitePushes] = _site_pushes


@kernel
def apply_forces_now(forces, engine, k):
    """The applied-force stage of step ``k`` from Python (after ``mj_step1``; clear
    ``qfrc_applied`` first): for tests and step-by-step use."""
    apply_forces(forces, engine, k)
