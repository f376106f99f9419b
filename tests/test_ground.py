"""Geyer's ground as applied forces, solved implicitly (issue #15): a dropped block settles at
the analytic sink, sticking turns into sliding at the friction limit, sliding friction is
mu_slide times the load, a sliding block sticks again, and MuJoCo's step reproduces the solve."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from myotendon.errors import ParameterError
from myotendon.mujoco.ground import (
    SLIDE,
    STICK,
    U_FX,
    U_FZ,
    U_STATE,
    U_STRIDE,
    geyer_ground,
    ground_params,
    site_pushes,
)
from myotendon.mujoco.stages import force_list

from blockscene import BLOCK, G, POINTS, WEIGHT, run_block

K_Z = 78480.0  # the walker's: 80 kg g / 1 cm

SINK = WEIGHT / 4 / K_Z
"""Static sink [m] of the block on its four points: each carries a quarter of its weight."""


def _block(dt=0.001):
    m = mujoco.MjModel.from_xml_string(BLOCK)
    m.opt.timestep = dt
    return m, mujoco.MjData(m)


def _run(m, d, forces, n):
    return run_block(m, d, forces, n, after_step2=lambda m, d: d.qacc.copy())


@pytest.mark.parametrize("dt", [0.001, 0.002])
def test_a_dropped_block_settles_at_the_analytic_sink(dt):
    m, d = _block(dt)
    ground = geyer_ground(m, POINTS, ground_params(K_Z), dt)
    d.qpos[1], d.qvel[1] = 0.1, -0.5  # points at the ground, falling at 0.5 m/s
    qpos, qvel, ud, _ = _run(m, d, ground, round(3.0 / dt))
    sink = 0.1 - qpos[-1, 1]
    assert sink == pytest.approx(SINK, rel=1e-6)  # 1.875 mm
    fz = ud[:, U_FZ::U_STRIDE]
    np.testing.assert_allclose(fz[-1], WEIGHT / 4, rtol=1e-6)
    assert np.all(fz >= 0.0) and np.all(np.isfinite(qpos))
    # the impact: a few body weights, no bounce off the ground (the damper holds it)
    peak = fz.sum(axis=1).max() / WEIGHT
    assert 3.0 < peak < 15.0
    assert np.all(qpos[:, 1] < 0.1 + 1e-9)


def test_sticking_turns_into_sliding_at_the_friction_limit_and_back():
    m, d = _block()
    ground = geyer_ground(m, POINTS, ground_params(K_Z), 0.001)
    d.qpos[1] = 0.1 - SINK
    # a push on the block that grows by 1 % of its weight every 20 ms
    ramp = [("p1", 0.1 + 0.02 * i, 10.0, (WEIGHT / 100, 0.0, 0.0)) for i in range(100)]
    qpos, qvel, ud, _ = _run(m, d, force_list(site_pushes(m, 0.001, ramp), ground), 2200)
    state = ud[:, U_STATE::U_STRIDE]
    slide = int(np.argmax((state == SLIDE).any(axis=1)))
    assert slide > 0 and np.all(state[:slide] == STICK)
    push = sum(WEIGHT / 100 for i in range(100) if round((0.1 + 0.02 * i) / 0.001) <= slide)
    assert push / WEIGHT == pytest.approx(0.9, abs=0.011)  # mu_stick, to one ramp step
    # sliding: friction is mu_slide times the load, against the motion
    fx, fz = ud[-1, U_FX::U_STRIDE].sum(), ud[-1, U_FZ::U_STRIDE].sum()
    assert np.all(state[-1] == SLIDE) and fx / fz == pytest.approx(-0.8, rel=1e-9)
    acc = (qvel[-1, 0] - qvel[-101, 0]) / 0.1
    assert acc == pytest.approx((1.0 - 0.8) * G, rel=1e-3)  # the whole ramp (1 W) is on


def test_a_sliding_block_stops_and_sticks_again():
    m, d = _block()
    ground = geyer_ground(m, POINTS, ground_params(K_Z), 0.001)
    d.qpos[1], d.qvel[0] = 0.1 - SINK, 0.5
    qpos, qvel, ud, _ = _run(m, d, ground, 400)
    state = ud[:, U_STATE::U_STRIDE]
    assert np.any(state == SLIDE)  # a foot landing at 0.5 m/s slides first
    assert np.all(state[-1] == STICK) and abs(qvel[-1, 0]) < 0.01
    # it slid about v^2 / (2 mu g): 16 mm
    assert qpos[-1, 0] == pytest.approx(0.5**2 / (2 * 0.8 * G), rel=0.25)


def _check_implicit_step(ground, qacc, h):
    """Every row in force carries its linearized force at the end of the step at MuJoCo's own
    accelerations ``qacc``: ``F = e - h G J a`` (a point's x row also follows its z row when
    sliding). With MuJoCo's ``a = M^-1 (f + J' F)`` this is the implicit step's equation, so it
    checks the whole solve (the half solves of ``M``'s factor, the small system)."""
    n = ground.act[-1]
    assert n > 0
    for c in ground.act[:n]:
        rate = ground.rows[1 + c] @ qacc
        partner = ground.rows[2 + c] @ qacc if ground.ci[c, 0] == 0 else 0.0  # x row: its z row
        e, hg, hg_partner, force = ground.rv[c]
        assert force == pytest.approx(e - hg * rate - hg_partner * partner, rel=1e-9, abs=1e-9)


def test_mujocos_step_reproduces_the_implicit_solve():
    m, d = _block()
    ground = geyer_ground(m, POINTS, ground_params(K_Z), 0.001)
    d.qpos[1], d.qvel[1], d.qvel[2] = 0.1, -0.5, 1.0
    _, _, ud, qacc = _run(m, d, ground, 50)
    # every point's force is its linearized force at the end of the step, F = e - G h J a,
    # at the accelerations MuJoCo's step took with the solved forces applied
    h = 0.001
    for p in range(4):
        row = ground.pt[p]
        assert row[0] == 1.0  # in force
        du_x, du_z = h * ground.jac[p, 0] @ qacc[-1], h * ground.jac[p, 2] @ qacc[-1]
        fx, fz = ud[-1, U_STRIDE * p + U_FX], ud[-1, U_STRIDE * p + U_FZ]
        assert fz == pytest.approx(row[4] - row[7] * du_z, rel=1e-9)      # e_z, G_zz
        assert fx == pytest.approx(row[3] - row[5] * du_x - row[6] * du_z, rel=1e-9, abs=1e-9)
    _check_implicit_step(ground, qacc[-1], h)


def test_the_walkers_ground_and_limits_solve_the_implicit_step():
    # a tree of bodies (two legs on a trunk), both feet down, soft limits engaged: the rows of
    # the two feet and the limits' unit rows share only some of the tree's dofs
    from myotendon.mujoco.ground import GeyerGround
    from myotendon.walker.build import walker_simulator

    sim = walker_simulator("2006", energy=None)
    ground = sim.forces
    while not isinstance(ground, GeyerGround):
        ground = ground.rest
    seen = set()
    for _ in range(1500):
        sim.step(1)
        n = ground.act[-1]
        rows = ground.ci[ground.act[:n]]
        points = {int(p) for kind, p in rows if kind != 2}  # left heel, ball, right heel, ball
        if n:
            _check_implicit_step(ground, sim.d.qacc, sim.dt)
            seen.add((bool(np.any(rows[:, 0] == 2)), bool(points & {0, 1} and points & {2, 3})))
    assert {(True, True), (False, True), (False, False)} <= seen, seen  # (limit, both feet)


def test_the_ground_refuses_a_model_it_cannot_solve_and_bad_constants():
    m = mujoco.MjModel.from_xml_string(BLOCK.replace('<flag contact="disable" '
                                                     'constraint="disable"/>', ""))
    with pytest.raises(ParameterError, match="constraints"):
        geyer_ground(m, POINTS, ground_params(K_Z), 0.001)
    with pytest.raises(ParameterError, match="no site 'heel'"):
        geyer_ground(_block()[0], ["heel"], ground_params(K_Z), 0.001)
    with pytest.raises(ParameterError, match="ground v_z must be finite and > 0"):
        ground_params(K_Z, v_z=0.0)


def test_the_small_dense_solve_pivots_and_matches_numpy():
    from myotendon.mujoco.ground import _solve_dense

    rng = np.random.default_rng(15)
    for n in (1, 2, 4, 7):
        a = rng.standard_normal((9, 9))
        a[:n, :n] += np.diag(rng.uniform(0.0, 1e-3, n))  # small diagonals: rows get swapped
        a[0, 0] = 1e-14
        b = rng.standard_normal(9)
        want = np.linalg.solve(a[:n, :n], b[:n])
        x = np.zeros(9)
        _solve_dense(a.copy(), b.copy(), x, n)
        np.testing.assert_allclose(x[:n], want, rtol=1e-9, atol=1e-12)
