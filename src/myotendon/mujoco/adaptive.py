r"""An error-controlled, third-order coupled method: body and muscles integrated together.

The fixed-step loop (:mod:`myotendon.mujoco.loop`) advances the muscles between MuJoCo's two half
steps; that split is first order in ``dt`` whatever the muscle method. Here the body state
``(q, v)`` and every muscle's state ``(a, l_ce)`` are one state of one ODE (docs/model.md §9):

.. math::

    \dot q = v, \qquad M(q)\,\dot v = f(q, v, F_{SE}(l_{mtu}(q), l_{ce})), \qquad
    \dot a = (u - a)/\tau, \qquad \dot l_{ce} = v_{ce}(a, l_{mtu}(q), l_{ce}),

MuJoCo giving the accelerations for given ``q``, ``v`` and tensions (``mj_fwdPosition``,
``mj_fwdVelocity``, ``mj_fwdActuation``, ``mj_fwdAcceleration``, ``mj_fwdConstraint``: the
forward dynamics without integration), and the muscles' equations the force balance of
docs/model.md §1.

Method ``"ars443"``
-------------------
An implicit-explicit Runge-Kutta pair partitioned by component: the body is explicit, the
muscles implicit. The coefficients are Ascher, Ruuth & Spiteri (1997)'s ARS(4,4,3) (Appl.
Numer. Math. 25:151, §2.8): third order for the coupled system, the implicit part L-stable and
stiffly accurate, so the fibre's stiffness at low activation (eigenvalues of ``-1e4 /s`` and
beyond, growing without bound as ``a -> 0``) costs no step size. Each implicit stage is, per
muscle, exactly the backward-Euler force balance of the fixed-step ``"implicit"`` method
(:func:`myotendon.integrate.implicit_l_ce`) with step ``h/2`` from a known fibre length: the
bracketed Newton solve that holds at ``a = 0``, so the singular explicit velocity relation is
never evaluated. The implicit tableau's first column is zero: no stage needs the fibre velocity
of the step's start. Both tableaus end in the step's result (first same as last), so a step
costs four forward-dynamics evaluations and four balance solves per muscle.

Error control: the embedded second-order solution is the trapezoidal rule on the body (its
rates at the step's two ends) and a combination of the implicit stages with ``R(inf) = 0``
(:data:`B_HAT_I`), so a very stiff fibre does not inflate the estimate. The error norm is the
root mean square of ``err_j / (atol_j + rtol max(|y_j|, |y_j'|))`` over every component, with
``atol`` per group (joint positions, joint velocities, activations, fibre lengths), and the step
grows or shrinks by ``0.9 err^(-1/3)`` within [0.2, 5] (no growth right after a rejected
step). A step whose state or tension is not
finite, or whose tension passes :data:`~myotendon.mujoco.stages.DIVERGED_F_NORM` ``F_max``, is
a *failed* step: retried at a quarter of its size (counted apart from error-test rejections).

Events: the excitation is piecewise constant (held over each interval of the excitation grid,
as in the fixed-step loop); steps end exactly at each change and at each output time, so the
error control never straddles a discontinuity, and the activation's time constant is the one
of the step's start (a held excitation is never crossed).

Method ``"ark436"``
-------------------
Kennedy & Carpenter (2003)'s ARK4(3)6L[2]SA (Appl. Numer. Math. 44:139; coefficients as in
SUNDIALS' ARKODE tables), partitioned the same way: the body explicit, the muscles implicit
(ESDIRK, diagonal 1/4, L-stable and stiffly accurate), fourth order with an embedded third-order
solution, six stages. Its first stage is explicit in both parts, so it needs the fibre rate at
the step's start: the explicit force-velocity relation (:func:`myotendon.mtu.v_ce_explicit`) at
the end state of the last step, one more evaluation per step (six in all). That relation is
singular at ``a = 0`` with a short fibre, so a step that starts with any muscle below
:data:`A_MIN_ARK` is an ARS(4,4,3) step instead (error exponent 1/3 there, 1/4 otherwise);
both are one-step methods, so they mix freely. Implicit stages are the same backward-Euler
balance solves with step ``h/4``.

Its embedded solution is not L-stable (``R(inf) = -0.15``; ``0.2`` for ``"ark548"``), so a stiff
fibre's error estimate is filtered as in Hairer & Wanner (Solving ODEs II, §IV.8): each fibre's
part is divided by ``1 - gamma h lambda`` (at least 1), ``lambda = dv_ce/dl_ce`` at the last
stage (:func:`_fibre_damping`, from the force balance's derivatives).

Turning fibres: ``f_V``'s slope jumps at ``v_ce = 0`` (docs/model.md §2), so a step across a
fibre's turn is of low order, and its error estimate does not see it. A step in which a
fibre's stage rate has the other sign than at the start is therefore tried again, ending
where that fibre turns (:func:`_kink_fraction`: Newton from the start on the branch it
approaches), up to :data:`KINK_CUTS` times; the next step starts at the turn
(``counters["kink_cuts"]``). Only turns that can matter at the tolerance cut steps
(:data:`KINK_ERR`), and at most :data:`KINK_RUN` accepted steps in a row end at one.

Method ``"ark548"``
-------------------
The same with Kennedy & Carpenter (2003)'s ARK5(4)8L[2]SA: fifth order, embedded fourth order,
eight stages (eight evaluations per step with the end state's), diagonal 41/200.

Scope: MuJoCo tendon paths, hinge and slide joints (``nq = nv``), open-loop excitation, no
applied-force or termination kinds; MuJoCo's joint limits and equality constraints act through
its constraint solver, but its contacts are for the fixed-step loop (contacts switch the
dynamics at every touch).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import types
from numpy.typing import NDArray

from myotendon._jit import kernel
from myotendon.integrate import implicit_bracket
from myotendon.mtu import (EQ_OK, L_CE_MIN_NORM, STEP_R_TOL, balance_residual,
                           equilibrium_kernel, solve_balance, tension, v_ce_explicit)
from myotendon.mujoco import _capi  # noqa: F401  (loads libmujoco into LLVM's symbol table)
from myotendon.mujoco.stages import DIVERGED, DIVERGED_F_NORM, QMAX, RUNNING
from myotendon.params import P_F_MAX, P_L_OPT, P_TAU, P_TAU_DEACT, P_V_MAX

__all__ = ["AE", "AI", "B_HAT_E", "B_HAT_I", "Body", "K_ACCEPTED", "K_EVALS", "K_FAILED",
           "K_NEWTON", "K_REJECTED", "K_ROW", "K_STATUS", "N_K", "N_WORK",
           "integrate_chunk"]

_SIG = types.void(types.uintp, types.uintp)
mj_fwdPosition = types.ExternalFunction("mj_fwdPosition", _SIG)
mj_fwdVelocity = types.ExternalFunction("mj_fwdVelocity", _SIG)
mj_fwdActuation = types.ExternalFunction("mj_fwdActuation", _SIG)
mj_fwdAcceleration = types.ExternalFunction("mj_fwdAcceleration", _SIG)
mj_fwdConstraint = types.ExternalFunction("mj_fwdConstraint", _SIG)

# --- the tableaus (Ascher, Ruuth & Spiteri 1997, ARS(4,4,3)) ----------------------------------

AE = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
               [1 / 2, 0.0, 0.0, 0.0, 0.0],
               [11 / 18, 1 / 18, 0.0, 0.0, 0.0],
               [5 / 6, -5 / 6, 1 / 2, 0.0, 0.0],
               [1 / 4, 7 / 4, 3 / 4, -7 / 4, 0.0]])
"""Explicit tableau (the body); its last row is its weights."""
AI = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
               [0.0, 1 / 2, 0.0, 0.0, 0.0],
               [0.0, 1 / 6, 1 / 2, 0.0, 0.0],
               [0.0, -1 / 2, 1 / 2, 1 / 2, 0.0],
               [0.0, 3 / 2, -3 / 2, 1 / 2, 1 / 2]])
"""Implicit tableau (the muscles), diagonal 1/2; its last row is its weights."""
GAMMA = 0.5


def _embedded_implicit() -> NDArray[np.float64]:
    # second order (sum 1, b.c = 1/2), R(inf) = 0 (b A^-1 1 = 1), from the implicit stages
    # 2..5, the third-order condition missed by 0.02 (a moderate error constant)
    a, c = AI[1:, 1:], AE.sum(axis=1)[1:]
    m = np.vstack([np.ones(4), c, np.linalg.solve(a, np.ones(4))])
    null = np.linalg.svd(m)[2][-1]
    b = AI[4, 1:] - 0.02 * null / (null @ c**2)
    return np.concatenate([[0.0], b])


B_HAT_I = _embedded_implicit()
"""Embedded weights of the implicit part (second order, ``R(inf) = 0``)."""
B_HAT_E = np.array([0.5, 0.0, 0.0, 0.0, 0.5])
"""Embedded weights of the explicit part: the trapezoidal rule (the rate at the step's end is
the next step's first stage, computed anyway)."""

# --- the tableaus of "ark436" (Kennedy & Carpenter 2003, ARK4(3)6L[2]SA) -----------------------

AE4 = np.zeros((6, 6))
AE4[1, 0] = 1 / 2
AE4[2, :2] = [13861 / 62500, 6889 / 62500]
AE4[3, :3] = [-116923316275 / 2393684061468, -2731218467317 / 15368042101831,
              9408046702089 / 11113171139209]
AE4[4, :4] = [-451086348788 / 2902428689909, -2682348792572 / 7519795681897,
              12662868775082 / 11960479115383, 3355817975965 / 11060851509271]
AE4[5, :5] = [647845179188 / 3216320057751, 73281519250 / 8382639484533,
              552539513391 / 3454668386233, 3354512671639 / 8306763924573, 4040 / 17871]
"""Explicit tableau of ARK4(3)6L[2]SA (the body)."""
AI4 = np.zeros((6, 6))
AI4[1, :2] = [1 / 4, 1 / 4]
AI4[2, :3] = [8611 / 62500, -1743 / 31250, 1 / 4]
AI4[3, :4] = [5012029 / 34652500, -654441 / 2922500, 174375 / 388108, 1 / 4]
AI4[4, :5] = [15267082809 / 155376265600, -71443401 / 120774400, 730878875 / 902184768,
              2285395 / 8070912, 1 / 4]
AI4[5, :6] = [82889 / 524892, 0.0, 15625 / 83664, 69875 / 102672, -2260 / 8211, 1 / 4]
"""Implicit tableau of ARK4(3)6L[2]SA (the muscles), diagonal 1/4, stiffly accurate: its last
row is the weights of both parts."""
B4 = AI4[5].copy()
"""Weights of both parts of ARK4(3)6L[2]SA (fourth order)."""
D4 = np.array([4586570599 / 29645900160, 0.0, 178811875 / 945068544, 814220225 / 1159782912,
               -3700637 / 11593932, 61727 / 225920])
"""Embedded weights of ARK4(3)6L[2]SA (third order)."""
C4 = AE4.sum(axis=1)
"""Abscissae of ARK4(3)6L[2]SA."""
GAMMA4 = 0.25
A_MIN_ARK = 0.01
"""Smallest activation at a step's start at which ``"ark436"`` takes its own step; below it (in
any muscle) the step is an ARS(4,4,3) step, which never evaluates the fibre rate of a known
state (docs/model.md §9)."""
ERR_E3 = np.concatenate([AE[4] - B_HAT_E, [0.0]])
ERR_I3 = np.concatenate([AI[4] - B_HAT_I, [0.0]])
ERR_4 = B4 - D4
# --- the tableaus of "ark548" (Kennedy & Carpenter 2003, ARK5(4)8L[2]SA) -----------------------

AE5 = np.zeros((8, 8))
AI5 = np.zeros((8, 8))
AE5[1, 0] = 41 / 100
AE5[2, :2] = [367902744464 / 2072280473677, 677623207551 / 8224143866563]
AE5[3, [0, 2]] = [1268023523408 / 10340822734521, 1029933939417 / 13636558850479]
AE5[4, [0, 2, 3]] = [14463281900351 / 6315353703477, 66114435211212 / 5879490589093,
                     -54053170152839 / 4284798021562]
AE5[5, [0, 2, 3, 4]] = [14090043504691 / 34967701212078, 15191511035443 / 11219624916014,
                        -18461159152457 / 12425892160975, -281667163811 / 9011619295870]
AE5[6, [0, 2, 3, 4, 5]] = [19230459214898 / 13134317526959, 21275331358303 / 2942455364971,
                           -38145345988419 / 4862620318723, -1 / 8, -1 / 8]
AE5[7, [0, 2, 3, 4, 5, 6]] = [-19977161125411 / 11928030595625, -40795976796054 / 6384907823539,
                              177454434618887 / 12078138498510, 782672205425 / 8267701900261,
                              -69563011059811 / 9646580694205, 7356628210526 / 4942186776405]
GAMMA5 = 41 / 200
AI5[1, :2] = [GAMMA5, GAMMA5]
AI5[2, :3] = [41 / 400, -567603406766 / 11931857230679, GAMMA5]
AI5[3, [0, 2, 3]] = [683785636431 / 9252920307686, -110385047103 / 1367015193373, GAMMA5]
AI5[4, [0, 2, 3, 4]] = [3016520224154 / 10081342136671, 30586259806659 / 12414158314087,
                        -22760509404356 / 11113319521817, GAMMA5]
AI5[5, [0, 2, 3, 4, 5]] = [218866479029 / 1489978393911, 638256894668 / 5436446318841,
                           -1179710474555 / 5321154724896, -60928119172 / 8023461067671, GAMMA5]
AI5[6, [0, 2, 3, 4, 5, 6]] = [1020004230633 / 5715676835656, 25762820946817 / 25263940353407,
                              -2161375909145 / 9755907335909, -211217309593 / 5846859502534,
                              -4269925059573 / 7827059040749, GAMMA5]
AI5[7, [0, 3, 4, 5, 6, 7]] = [-872700587467 / 9133579230613, 22348218063261 / 9555858737531,
                              -1143369518992 / 8141816002931, -39379526789629 / 19018526304540,
                              32727382324388 / 42900044865799, GAMMA5]
B5 = AI5[7].copy()
D5 = np.zeros(8)
D5[[0, 3, 4, 5, 6, 7]] = [-975461918565 / 9796059967033, 78070527104295 / 32432590147079,
                          -548382580838 / 3424219808633, -33438840321285 / 15594753105479,
                          3629800801594 / 4656183773603, 4035322873751 / 18575991585200]
C5 = np.array([0.0, 41 / 100, 2935347310677 / 11292855782101, 1426016391358 / 7196633302097,
               92 / 100, 24 / 100, 3 / 5, 1.0])
"""ARK5(4)8L[2]SA: explicit (``AE5``) and implicit (``AI5``, diagonal 41/200, stiffly
accurate) tableaus, weights ``B5`` (fifth order), embedded weights ``D5`` (fourth order),
abscissae ``C5``."""
ERR_5 = B5 - D5
SCHEMES = ("ars443", "ark436", "ark548")
"""The methods of :func:`integrate_chunk` (its ``scheme`` argument is the index)."""

(K_STATUS, K_ROW, K_ACCEPTED, K_REJECTED, K_FAILED, K_EVALS, K_SEG, K_OUT, K_NEWTON,
 K_KINK) = range(10)
"""Indices into the counters of :func:`integrate_chunk`: status, next record row, accepted,
rejected (error test) and failed (non-finite or absurd) steps, forward-dynamics evaluations,
current excitation segment, next output time, Newton iterations of the fibre stages (balance
evaluations), steps tried and cut short at a fibre's change of direction."""
N_K = 10
N_WORK = 46
"""Rows of :func:`integrate_chunk`'s scratch."""

H_MIN = 1e-12
"""Smallest step [s]: a failed step below it ends the run (diverged)."""
KINK_CUTS = 4
"""Most times one step is cut short at a fibre's change of direction (:func:`_kink_fraction`)."""
KINK_RUN = 3
"""Most accepted steps in a row that end at a turn: a fibre coming to rest (its rate touching
zero, not crossing it) or hovering about zero would otherwise cut every step."""
KINK_ERR = 1e-2
"""A turn cuts the step only where ``KINK_ERR h max|k_r - v0|`` (a bound on the error of the
step across it, the rate's change over the step times ``h``) exceeds the fibre's error scale
``atol + rtol |l_ce|_max``: at loose tolerances a turn is left inside the step."""
KINK_THETA = 1e-3
"""A change of direction within this fraction of a step's start or end is left inside it."""
KINK_V_EPS = 1e-6
"""Fibre rates below this [m/s] count as no direction (a fibre at rest does not cut steps)."""


class Body(NamedTuple):
    """MuJoCo as the method sees it: pointers, and NumPy views on ``mjData``."""

    m_ptr: int
    d_ptr: int
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    qacc: NDArray[np.float64]
    ctrl: NDArray[np.float64]
    ten_length: NDArray[np.float64]


@kernel(inline="always")
def _positions(body, ten_id, q, v, l_mtu):
    """Write ``(q, v)``, run MuJoCo's position and velocity stages, read each path's length."""
    for j in range(q.shape[0]):
        body.qpos[j] = q[j]
        body.qvel[j] = v[j]
    mj_fwdPosition(body.m_ptr, body.d_ptr)
    mj_fwdVelocity(body.m_ptr, body.d_ptr)
    for i in range(ten_id.shape[0]):
        l_mtu[i] = body.ten_length[ten_id[i]]


@kernel(inline="always")
def _accelerations(body, act_id, p, l_mtu, l_ce, acc):
    """Tensions at ``(l_mtu, l_ce)`` onto the tendons, MuJoCo's acceleration stages, ``acc =
    qacc``. Returns False where a tension or an acceleration is not finite or absurd."""
    for i in range(act_id.shape[0]):
        f = tension(p, i, l_mtu[i], l_ce[i])
        if not f <= DIVERGED_F_NORM * p[P_F_MAX, i]:
            return False
        body.ctrl[act_id[i]] = -f
    mj_fwdActuation(body.m_ptr, body.d_ptr)
    mj_fwdAcceleration(body.m_ptr, body.d_ptr)
    mj_fwdConstraint(body.m_ptr, body.d_ptr)
    for j in range(acc.shape[0]):
        acc[j] = body.qacc[j]
        if not abs(acc[j]) <= QMAX:
            return False
    return True


@kernel(inline="always")
def _fibre_stage(p, i, form, hg, a_i, known_l, v_guess, l_mtu):
    """The backward-Euler fibre length of :func:`myotendon.integrate.implicit_l_ce` (step
    ``hg`` from ``known_l``) and the Newton iterations it took."""
    lo, hi, inv_h, closed = implicit_bracket(p, i, form, hg, a_i, known_l, l_mtu)
    if closed != 0:
        x, it = (lo if closed < 0 else hi), 0
    else:
        x, it, _ = solve_balance(p, i, form, l_mtu, a_i, known_l, inv_h, lo, hi,
                                 known_l + v_guess * hg, STEP_R_TOL, 0.0)
    return max(x, L_CE_MIN_NORM * p[P_L_OPT, i]), it


START_OK, START_NO_EQUILIBRIUM, START_BAD_TENSION = 0, 1, 2
"""Outcomes of :func:`start_state`."""


@kernel
def start_state(body, ten_id, act_id, p, form, q, v, a, l_ce, acc, l_mtu):
    """The run's first state in one call: the path lengths at ``(q, v)``, every fibre in static
    equilibrium there at activation ``a`` (:func:`myotendon.mtu.equilibrium_kernel`, into
    ``l_ce``), and the body's accelerations (into ``acc``). Returns :data:`START_OK`,
    :data:`START_NO_EQUILIBRIUM` (a muscle without one, or a fibre longer than its unit:
    :func:`myotendon.mtu.equilibrium` says which and why) or :data:`START_BAD_TENSION`."""
    _positions(body, ten_id, q, v, l_mtu)
    for i in range(ten_id.shape[0]):
        if not l_mtu[i] > 0.0:
            return START_NO_EQUILIBRIUM
        x, _, status = equilibrium_kernel(p, i, form, l_mtu[i], a[i])
        if status != EQ_OK or x > l_mtu[i]:
            return START_NO_EQUILIBRIUM
        l_ce[i] = x
    if not _accelerations(body, act_id, p, l_mtu, l_ce, acc):
        return START_BAD_TENSION
    return START_OK


@kernel(_nrt=False)
def integrate_chunk(body, ten_id, act_id, p, form, scheme, u_rows, t_breaks, t_out, record_steps,
                    t_end, rtol, atol, h_fixed, h_max, state, t_h, rec_t, rec_q, rec_v, rec_a,
                    rec_l, rec_vce, rec_lmtu, rec_u, k, work):
    """Integrate from ``t_h[0]`` toward ``t_end`` until the end or a full record, by the method
    ``SCHEMES[scheme]``.

    ``state`` rows: ``q``, ``v``, ``acc`` (the body's rates at the current state), ``a``,
    ``l_ce``, ``v_ce`` (the fibre rate at the current state), each ``max(nv, n)`` long. ``t_h`` =
    ``[t, h, rejected, turns]`` (time, proposed step, 1 if the last step tried was rejected, the
    accepted steps in a row that ended at a fibre's turn).
    Excitation: ``u_rows[s]`` held on ``[t_breaks[s], t_breaks[s + 1])``. A record row is written
    at each output time ``t_out`` (steps end on them) and, with ``record_steps``, after every
    accepted step. ``atol`` per group ``(q, v, a, l_ce)``; ``h_fixed > 0`` takes steps of that
    size with no error control (for convergence studies). ``k`` the counters (:data:`K_STATUS`
    ...), ``work`` scratch of shape ``(N_WORK, max(nv, n))``.
    """
    nv = body.qvel.shape[0]
    n = ten_id.shape[0]
    q = state[0, :nv]
    v = state[1, :nv]
    acc = state[2, :nv]
    a = state[3, :n]
    l_ce = state[4, :n]
    v_ce = state[5, :n]
    # stage arrays: rates of the explicit part (velocity, acceleration) and of the implicit
    # part (activation, fibre) at each of the five stages
    ke_q = work[0:8, :nv]
    ke_v = work[8:16, :nv]
    ki_a = work[16:24, :n]
    ki_l = work[24:32, :n]
    qs = work[32, :nv]
    vs = work[33, :nv]
    a_s = work[34, :n]
    l_s = work[35, :n]
    l_mtu = work[36, :n]
    u = work[37, :n]
    # the largest magnitude of each component so far (the error's relative scale)
    y_max = work[38:42]
    # each fibre rate's slope at the step's start [m/s^2], from the last step's last two
    # stages (Newton's first guess at the first stage)
    dv_ce = work[42, :n]
    # "ark436": the step's end state of the body (its last stage is not the end state)
    q_end = work[43, :nv]
    v_end = work[44, :nv]
    # each fibre's 1 - gamma h dv_ce/dl_ce at the step's last stage (the error estimate's filter)
    damp = work[45, :n]
    # the additive pair of "ark436" / "ark548"
    if scheme == 2:
        ae, ai, bw, cc, ew, gam, ns, expo_hi = AE5, AI5, B5, C5, ERR_5, GAMMA5, 8, 0.2
    else:
        ae, ai, bw, cc, ew, gam, ns, expo_hi = AE4, AI4, B4, C4, ERR_4, GAMMA4, 6, 0.25

    t = t_h[0]
    h = t_h[1]
    after_reject = t_h[2] != 0.0
    # a fibre's change of direction inside the last step tried: the end of the next try
    h_kink = 0.0
    kink_cuts = 0
    kink_run = int(t_h[3])
    n_seg = u_rows.shape[0]
    while t < t_end and k[K_STATUS] == RUNNING:
        if k[K_ROW] >= rec_t.shape[0]:
            break
        while k[K_SEG] + 1 < n_seg and t_breaks[k[K_SEG] + 1] <= t:
            k[K_SEG] += 1
        seg = k[K_SEG]
        for i in range(n):
            u[i] = u_rows[seg, i]
        # the step ends at the next excitation change, output time or the end, whichever first
        stop = t_end
        if seg + 1 < n_seg and t_breaks[seg + 1] < stop:
            stop = t_breaks[seg + 1]
        while k[K_OUT] < t_out.shape[0] and t_out[k[K_OUT]] <= t:
            k[K_OUT] += 1
        if k[K_OUT] < t_out.shape[0] and t_out[k[K_OUT]] < stop:
            stop = t_out[k[K_OUT]]
        h_try = h_fixed if h_fixed > 0.0 else min(h, h_max)
        clipped = t + h_try >= stop - 1e-12 * max(1.0, abs(stop))
        if clipped:
            h_try = stop - t
        cut = h_kink > 0.0 and h_kink < h_try
        if cut:
            h_try = h_kink
            clipped = False
        four = scheme >= 1
        if four:
            for i in range(n):
                if a[i] < A_MIN_ARK:
                    four = False
        if four:
            ok = _ark_step(body, ten_id, act_id, p, form, u, h_try, q, v, acc, a, l_ce, v_ce,
                           dv_ce, ke_q, ke_v, ki_a, ki_l, qs, vs, a_s, l_s, l_mtu, q_end,
                           v_end, k, ae, ai, bw, cc, gam, ns)
        else:
            ok = _ars_step(body, ten_id, act_id, p, form, u, h_try, q, v, acc, a, l_ce, v_ce,
                           dv_ce, ke_q, ke_v, ki_a, ki_l, qs, vs, a_s, l_s, l_mtu, k)
        if not ok:
            k[K_FAILED] += 1
            h = 0.25 * h_try
            if not h >= H_MIN or h_fixed > 0.0:
                k[K_STATUS] = DIVERGED
                break
            continue
        turned = False
        if four and h_fixed == 0.0:
            theta = _kink_fraction(v_ce, dv_ce, h_try, ki_l, cc, ns, l_ce, y_max[3], atol[3],
                                   rtol)
            turned = theta < 1.0
            if (KINK_THETA < theta < 1.0 - KINK_THETA and kink_cuts < KINK_CUTS
                    and kink_run < KINK_RUN):
                # f_V's slope jumps where a fibre turns (v_ce = 0): a step across it is low
                # order and its error estimate blind to that, so the step ends there instead
                k[K_KINK] += 1
                kink_cuts += 1
                h_kink = theta * h_try
                continue
        expo = expo_hi if four else 1.0 / 3.0
        if h_fixed > 0.0:
            err = 0.0
        elif four:
            for i in range(n):
                damp[i] = _fibre_damping(p, i, form, gam * h_try, a_s[i], l_s[i],
                                         ki_l[ns - 1, i], l_mtu[i])
            err = _scaled_error(h_try, ns, ew, ew, q, v, a, l_ce, ke_q, ke_v, ki_a, ki_l,
                                q_end, v_end, a_s, l_s, y_max, rtol, atol, damp)
        else:
            err = _error_norm(h_try, q, v, a, l_ce, ke_q, ke_v, ki_a, ki_l, qs, vs, a_s, l_s,
                              y_max, rtol, atol)
        if err > 1.0:
            k[K_REJECTED] += 1
            h = h_try * max(0.2, 0.9 * err ** (-expo))
            after_reject = True
            continue
        if four:
            # the rates at the end state (the next step's first stage): the body's last stage
            # is not the end state, so one more evaluation; its rows 1 of ke_v and ki_l are
            # free now
            k[K_EVALS] += 1
            if not _end_rates(body, ten_id, act_id, p, form, q_end, v_end, a_s, l_s, l_mtu,
                              ki_l[ns - 1], ke_v[1], ki_l[1]):
                k[K_FAILED] += 1
                h = 0.25 * h_try
                if not h >= H_MIN or h_fixed > 0.0:
                    k[K_STATUS] = DIVERGED
                    break
                continue
            for j in range(nv):
                q[j] = q_end[j]
                v[j] = v_end[j]
                acc[j] = ke_v[1, j]
            for i in range(n):
                dv_ce[i] = (ki_l[1, i] - ki_l[ns - 2, i]) / ((1.0 - cc[ns - 2]) * h_try)
                v_ce[i] = ki_l[1, i]
        else:
            # the last stage is the new state (both tableaus are stiffly accurate)
            for j in range(nv):
                q[j] = qs[j]
                v[j] = vs[j]
                acc[j] = ke_v[4, j]
            for i in range(n):
                v_ce[i] = ki_l[4, i]
                dv_ce[i] = (ki_l[4, i] - ki_l[3, i]) / (0.5 * h_try)
        for j in range(nv):
            y_max[0, j] = max(y_max[0, j], abs(q[j]))
            y_max[1, j] = max(y_max[1, j], abs(v[j]))
        for i in range(n):
            a[i] = a_s[i]
            l_ce[i] = l_s[i]
            y_max[2, i] = max(y_max[2, i], a[i])
            y_max[3, i] = max(y_max[3, i], l_ce[i])
        t = stop if clipped else t + h_try
        k[K_ACCEPTED] += 1
        h_kink = 0.0
        kink_cuts = 0
        # a run of steps ending at turns lasts until a step without one
        kink_run = kink_run + 1 if cut else (kink_run if turned else 0)
        factor = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** (-expo)))
        if after_reject:
            # no growth right after a rejection (Hairer, Norsett & Wanner, II.4)
            factor = min(factor, 1.0)
        after_reject = False
        # a step cut short by an event, an output or a turning fibre keeps the size the error
        # asked for
        h_next = h_try * factor
        h = max(h, h_next) if clipped or cut else h_next
        at_out = k[K_OUT] < t_out.shape[0] and abs(t_out[k[K_OUT]] - t) <= 1e-12 * max(1.0, t)
        if record_steps or at_out:
            r = k[K_ROW]
            rec_t[r] = t
            for j in range(nv):
                rec_q[r, j] = q[j]
                rec_v[r, j] = v[j]
            for i in range(n):
                rec_a[r, i] = a[i]
                rec_l[r, i] = l_ce[i]
                rec_vce[r, i] = v_ce[i]
                rec_lmtu[r, i] = l_mtu[i]
                rec_u[r, i] = u[i]
            k[K_ROW] = r + 1
        if at_out:
            k[K_OUT] += 1
    t_h[0] = t
    t_h[1] = h
    t_h[2] = 1.0 if after_reject else 0.0
    t_h[3] = kink_run


@kernel(inline="always")
def _explicit_sum(q, v, ke_q, ke_v, w, n_terms, h, q_out, v_out):
    """The body's state ``(q, v) + h sum_r w[r] k_r`` over the first ``n_terms`` stages' rates
    into ``q_out, v_out`` (a stage of the explicit part, or a step's end); False where it is not
    finite or absurd."""
    for j in range(q.shape[0]):
        dq = 0.0
        dv = 0.0
        for r in range(n_terms):
            dq += w[r] * ke_q[r, j]
            dv += w[r] * ke_v[r, j]
        q_out[j] = q[j] + h * dq
        v_out[j] = v[j] + h * dv
        if not (abs(q_out[j]) <= QMAX and abs(v_out[j]) <= QMAX):
            return False
    return True


@kernel(inline="always")
def _implicit_stage(p, form, u, a, l_ce, w, r0, s, h, hg, ki_a, ki_l, i, v_guess, l_mtu_i, a_s,
                    l_s, k):
    """Muscle ``i`` at implicit stage ``s`` (weights ``w`` of the earlier stages' rates from
    ``r0``, diagonal ``hg = gamma h``): the activation solved exactly with the step's starting
    time constant, the fibre by the balance solve from ``v_guess``; its stage values into
    ``a_s, l_s`` and its rates into ``ki_*[s]``."""
    da = 0.0
    dl = 0.0
    for r in range(r0, s):
        da += w[r] * ki_a[r, i]
        dl += w[r] * ki_l[r, i]
    known_a = a[i] + h * da
    known_l = l_ce[i] + h * dl
    # the held excitation is never crossed: the time constant of the step's start
    tau = p[P_TAU, i] if u[i] >= a[i] else p[P_TAU_DEACT, i]
    a_i = (known_a + hg * u[i] / tau) / (1.0 + hg / tau)
    a_i = min(max(a_i, 0.0), 1.0)
    l_i, it = _fibre_stage(p, i, form, hg, a_i, known_l, v_guess, l_mtu_i)
    k[K_NEWTON] += it
    ki_a[s, i] = (a_i - known_a) / hg
    ki_l[s, i] = (l_i - known_l) / hg
    a_s[i] = a_i
    l_s[i] = l_i


@kernel(inline="always")
def _ars_step(body, ten_id, act_id, p, form, u, h, q, v, acc, a, l_ce, v_ce, dv_ce, ke_q, ke_v,
              ki_a, ki_l, qs, vs, a_s, l_s, l_mtu, k):
    """One ARS(4,4,3) step of size ``h`` from ``(q, v, a, l_ce)`` with ``acc`` its rates; the
    stage values of the last stage (the new state) are left in ``qs, vs, a_s, l_s`` and every
    stage's rates in ``ke_*``, ``ki_*``. Returns False on a non-finite or absurd stage."""
    nv = q.shape[0]
    n = a.shape[0]
    for j in range(nv):
        ke_q[0, j] = v[j]
        ke_v[0, j] = acc[j]
    for i in range(n):
        ki_l[0, i] = v_ce[i]
        ki_a[0, i] = 0.0
    hg = GAMMA * h
    for s in range(1, 5):
        if not _explicit_sum(q, v, ke_q, ke_v, AE[s], s, h, qs, vs):
            return False
        _positions(body, ten_id, qs, vs, l_mtu)
        for i in range(n):
            # Newton starts from the last stage's fibre rate (the step's start: the last step's
            # end rate); the first column of the implicit tableau is zero
            _implicit_stage(p, form, u, a, l_ce, AI[s], 1, s, h, hg, ki_a, ki_l, i,
                            _rate_guess(ki_l, s, i, dv_ce[i], h), l_mtu[i], a_s, l_s, k)
        k[K_EVALS] += 1
        if not _accelerations(body, act_id, p, l_mtu, l_s, ke_v[s]):
            return False
        for j in range(nv):
            ke_q[s, j] = vs[j]
    return True


@kernel(inline="always")
def _rate_guess(ki_l, s, i, slope, h):
    """Newton's first fibre rate at stage ``s``: the earlier stages' rates extrapolated
    linearly to the stage's time (abscissae 0, 1/2, 2/3, 1/2, 1); at the first stage, the
    step's start rate and its ``slope`` from the last step."""
    if s == 1:
        return ki_l[0, i] + slope * (0.5 * h)
    if s == 2:
        return ki_l[1, i] + (ki_l[1, i] - ki_l[0, i]) / 3.0
    if s == 3:
        return ki_l[1, i]
    return ki_l[2, i] + 2.0 * (ki_l[2, i] - ki_l[3, i])


@kernel(inline="always")
def _error_norm(h, q, v, a, l_ce, ke_q, ke_v, ki_a, ki_l, qs, vs, a_s, l_s, y_max, rtol, atol):
    """RMS of the scaled difference between the third-order ARS(4,4,3) step and its embedded
    pair (:func:`_scaled_error` with its weights)."""
    return _scaled_error(h, 5, ERR_E3, ERR_I3, q, v, a, l_ce, ke_q, ke_v, ki_a, ki_l, qs, vs,
                         a_s, l_s, y_max, rtol, atol, a_s[:0])


@kernel(inline="always")
def _scaled_error(h, n_stages, w_e, w_i, q, v, a, l_ce, ke_q, ke_v, ki_a, ki_l, q_new, v_new,
                  a_new, l_new, y_max, rtol, atol, damp):
    """RMS over every component of ``h sum_r w[r] k_r`` (the step minus its embedded pair; ``w_e``
    for the body's rates, ``w_i`` for the muscles') scaled by ``atol + rtol max(|y_old|,
    |y_new|, |y|_max so far)`` (``y_max`` rows: ``q``, ``v``, ``a``, ``l_ce``)."""
    nv = q.shape[0]
    n = a.shape[0]
    total = 0.0
    for j in range(nv):
        eq = 0.0
        ev = 0.0
        for r in range(n_stages):
            eq += w_e[r] * ke_q[r, j]
            ev += w_e[r] * ke_v[r, j]
        sq = atol[0] + rtol * max(max(abs(q[j]), abs(q_new[j])), y_max[0, j])
        sv = atol[1] + rtol * max(max(abs(v[j]), abs(v_new[j])), y_max[1, j])
        total += (h * eq / sq) ** 2 + (h * ev / sv) ** 2
    for i in range(n):
        ea = 0.0
        el = 0.0
        for r in range(n_stages):
            ea += w_i[r] * ki_a[r, i]
            el += w_i[r] * ki_l[r, i]
        sa = atol[2] + rtol * max(max(abs(a[i]), abs(a_new[i])), y_max[2, i])
        sl = atol[3] + rtol * max(max(abs(l_ce[i]), abs(l_new[i])), y_max[3, i])
        if damp.shape[0] > 0:
            el /= damp[i]
        total += (h * ea / sa) ** 2 + (h * el / sl) ** 2
    return (total / (2 * nv + 2 * n)) ** 0.5


@kernel(_nrt=False)
def _ark_step(body, ten_id, act_id, p, form, u, h, q, v, acc, a, l_ce, v_ce, dv_ce, ke_q, ke_v,
              ki_a, ki_l, qs, vs, a_s, l_s, l_mtu, q_end, v_end, k, ae, ai, bw, cc, gamma, ns):
    """One step of size ``h`` of the additive pair ``ae, ai`` (weights ``bw``, abscissae ``cc``,
    diagonal ``gamma``, ``ns`` stages: ARK4(3)6L[2]SA or ARK5(4)8L[2]SA) from ``(q, v, a,
    l_ce)`` with ``acc`` and ``v_ce`` its rates (the first stage is explicit in both parts).
    Called, not inlined (Numba does not inline a call with this many arguments); compiled
    without reference counting like its caller, whose arrays it works in. The muscles' end state (the last
    stage: the implicit part is stiffly accurate) is left in ``a_s, l_s``, the body's in
    ``q_end, v_end``, every stage's rates in ``ke_*``, ``ki_*``. Returns False on a non-finite
    or absurd stage."""
    nv = q.shape[0]
    n = a.shape[0]
    for j in range(nv):
        ke_q[0, j] = v[j]
        ke_v[0, j] = acc[j]
    for i in range(n):
        tau = p[P_TAU, i] if u[i] >= a[i] else p[P_TAU_DEACT, i]
        ki_a[0, i] = (u[i] - a[i]) / tau
        ki_l[0, i] = v_ce[i]
    hg = gamma * h
    for s in range(1, ns):
        if not _explicit_sum(q, v, ke_q, ke_v, ae[s], s, h, qs, vs):
            return False
        _positions(body, ten_id, qs, vs, l_mtu)
        for i in range(n):
            if s == 1:
                v_guess = ki_l[0, i] + dv_ce[i] * cc[1] * h
            else:
                v_guess = ki_l[s - 1, i] + (ki_l[s - 1, i] - ki_l[s - 2, i]) * (
                    (cc[s] - cc[s - 1]) / (cc[s - 1] - cc[s - 2]))
            _implicit_stage(p, form, u, a, l_ce, ai[s], 0, s, h, hg, ki_a, ki_l, i, v_guess,
                            l_mtu[i], a_s, l_s, k)
        k[K_EVALS] += 1
        if not _accelerations(body, act_id, p, l_mtu, l_s, ke_v[s]):
            return False
        for j in range(nv):
            ke_q[s, j] = vs[j]
    return _explicit_sum(q, v, ke_q, ke_v, bw, ns, h, q_end, v_end)


@kernel(inline="always")
def _kink_fraction(v0, dv0, h, ki_l, cc, ns, l_ce, l_max, atol_l, rtol):
    """The earliest fraction of a step of size ``h`` at which a fibre's rate changes sign (1 if
    none). A fibre moving at the step's start (``|v0| >`` :data:`KINK_V_EPS`) turns inside the
    step where a stage's rate has the other sign, if the turn can matter (:data:`KINK_ERR`,
    with ``l_max`` the largest fibre lengths so far). It turns where its rate, followed from
    the start with its slope ``dv0`` there, reaches zero (the turning point is approached on one
    smooth branch of f_V), or, where that slope points away from zero or past the step, where
    the line from the start to the earliest such stage does."""
    theta = 1.0
    for i in range(v0.shape[0]):
        w = v0[i]
        if abs(w) <= KINK_V_EPS:
            continue
        th = 1.0
        change = 0.0
        for r in range(1, ns):
            kr = ki_l[r, i]
            change = max(change, abs(kr - w))
            if kr * w < 0.0 and abs(kr) > KINK_V_EPS:
                th = min(th, cc[r] * w / (w - kr))
        scale = atol_l + rtol * max(l_ce[i], l_max[i])
        if th < 1.0 and KINK_ERR * h * change > scale:
            tangent = -w / (dv0[i] * h) if dv0[i] * w < 0.0 else 1.0
            theta = min(theta, tangent if tangent < 1.0 else th)
    return theta


@kernel(inline="always")
def _fibre_damping(p, i, form, hg, a_i, l_i, v_i, l_mtu_i):
    """``1 - hg lambda`` of muscle ``i``'s fibre at a stage (``lambda = dv_ce/dl_ce`` at fixed
    ``a`` and ``l_mtu``; at least 1): the force balance ``Phi(l, v) = 0`` at the stage's length
    ``l_i`` and rate ``v_i``, its derivative along a backward-Euler step of ``hg`` and of
    ``2 hg`` through the same state giving ``Phi_l + Phi_v / hg`` and ``Phi_l + Phi_v / (2 hg)``."""
    inv_h = 1.0 / (p[P_V_MAX, i] * p[P_L_OPT, i] * hg)
    _, d1 = balance_residual(p, i, form, l_mtu_i, a_i, l_i, l_i - hg * v_i, inv_h)
    _, d2 = balance_residual(p, i, form, l_mtu_i, a_i, l_i, l_i - 2.0 * hg * v_i, 0.5 * inv_h)
    phi_v = 2.0 * (d1 - d2)
    return max(1.0, d1 / phi_v) if phi_v < 0.0 else 1.0


@kernel(inline="always")
def _end_rates(body, ten_id, act_id, p, form, q, v, a, l_ce, l_mtu, v_last, acc, v_ce):
    """The body's accelerations and each fibre's rate (the explicit force-velocity relation,
    docs/model.md §1) at a state. A fibre whose activation is below :data:`A_MIN_ARK` keeps
    ``v_last`` (the last stage's balance rate) instead: the relation is singular at ``a = 0``,
    and the next step is then an ARS(4,4,3) step, which takes the rate as Newton's first guess
    only. Returns False where a rate is not finite or absurd."""
    _positions(body, ten_id, q, v, l_mtu)
    for i in range(ten_id.shape[0]):
        if a[i] >= A_MIN_ARK:
            v_ce[i] = v_ce_explicit(p, i, form, a[i], l_mtu[i], l_ce[i])
        else:
            v_ce[i] = v_last[i]
        if not abs(v_ce[i]) <= QMAX:
            return False
    return _accelerations(body, act_id, p, l_mtu, l_ce, acc)
