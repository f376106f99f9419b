"""MuJoCo's own contact as a ground (issue #15): spheres at contact points on a plane, their
forces read into the ground's userdata slots. A dropped block settles at the sink MuJoCo's
soft-contact law predicts, a slowly pushed block sticks until the friction limit and then slides
with Coulomb friction, the forces read are the ones MuJoCo applies, and the walker runs on it
with the same result from the compiled and the Python loop."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from myotendon.errors import ParameterError
from myotendon.mujoco.contact import (
    ContactSettings,
    add_contact_ground,
    contact_solref,
    mujoco_contact,
    set_contact_solref,
)
from myotendon.mujoco.ground import (
    NONE,
    SLIDE,
    STICK,
    U_FX,
    U_FZ,
    U_STATE,
    U_STRIDE,
    site_pushes,
)
from myotendon.mujoco.stages import force_list

from blockscene import BLOCK, G, MASS, POINTS, WEIGHT, run_block

SETTINGS = ContactSettings(stiffness=78480.0, damping=6540.0, impedance=0.9, friction=0.9)

def _block(settings=SETTINGS, dt=0.001):
    m = mujoco.MjModel.from_xml_string(add_contact_ground(BLOCK, POINTS, settings))
    m.opt.timestep = dt
    set_contact_solref(m, POINTS, settings)
    return m, mujoco.MjData(m)


def _contact_forces(m, d):
    """MuJoCo's own contact forces of the step, ``(x, z)`` per point, world frame, on the point."""
    applied = np.zeros((len(POINTS), 2))
    for i in range(d.ncon):
        f = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, f)
        c = d.contact[i]
        world = c.frame.reshape(3, 3).T @ f[:3]  # on geom2 (the sphere)
        applied[POINTS.index(m.geom(c.geom2).name.removeprefix("contact_"))] = world[[0, 2]]
    return applied


def _run(m, d, forces, n):
    """The ground's userdata as the reflexes read it (before ``mj_step2``), and the forces
    MuJoCo applied in the step."""
    qpos, qvel, _, read, applied = run_block(m, d, forces, n,
                                             before_step2=lambda m, d: d.userdata.copy(),
                                             after_step2=_contact_forces)
    return qpos, qvel, read, applied


def sink(settings, m, n_points=4):
    r"""The static sink [m] of a block of mass ``MASS`` on ``n_points`` alike points, from
    MuJoCo's soft-constraint law (``myotendon.mujoco.contact``): at rest a point's row has
    ``a_1 = 0`` and ``v = 0``, so ``R f = aref = -K I r`` with ``R = (1 - I)/I Â``; with the
    flat impedance ``I = d`` and direct ``solref = (-k', -b')``, ``K = k'/d^2``, hence
    ``f = k' (-r) / ((1 - d) Â)``; with ``solref = (T, zeta)``, ``K = 1/(d^2 T^2 zeta^2)`` and
    ``f = (-r) / ((1 - d) Â T^2 zeta^2)``. Each point carries ``m g / n``. ``Â`` is MuJoCo's
    ``body_invweight0`` of the block's translation (2/(3 m) for a body that translates in a
    plane: MuJoCo averages over three directions)."""
    gid = m.geom("contact_p0").id
    inv_weight = m.body_invweight0[m.geom_bodyid[gid], 0]
    d = m.geom_solimp[gid, 0]
    ref = m.geom_solref[gid]
    per_unit = -ref[0] if ref[0] < 0 else 1.0 / (ref[0] ** 2 * ref[1] ** 2)
    return WEIGHT / n_points * (1.0 - d) * inv_weight / per_unit


def test_solref_gives_the_settings_stiffness_in_force_units():
    m, _ = _block()
    inv_weight = m.body_invweight0[1, 0]
    assert inv_weight == pytest.approx(2.0 / (3.0 * MASS), rel=1e-9)
    k1, b1 = contact_solref(SETTINGS, inv_weight)
    assert sink(SETTINGS, m) == pytest.approx(WEIGHT / 4 / SETTINGS.stiffness, rel=1e-12)
    assert (k1, b1) == tuple(m.geom_solref[m.geom("contact_p2").id])


@pytest.mark.parametrize("dt, standard", [(0.001, False), (0.0005, False), (0.001, True)])
def test_a_dropped_block_settles_at_mujocos_analytic_sink(dt, standard):
    m, d = _block(dt=dt)
    if standard:  # MuJoCo's usual (time constant, damping ratio) form of solref
        for p in POINTS:
            m.geom_solref[m.geom(f"contact_{p}").id] = (0.02, 1.0)
    kind = mujoco_contact(m, POINTS, SETTINGS)
    d.qpos[1], d.qvel[1] = 0.1, -0.5  # points at the ground, falling at 0.5 m/s
    qpos, _, ud, applied = _run(m, d, kind, round(6.0 / dt))
    expected = sink(SETTINGS, m)
    assert 0.1 - qpos[-1, 1] == pytest.approx(expected, rel=1e-3)
    fz = ud[:, U_FZ::U_STRIDE]
    np.testing.assert_allclose(fz[-1], WEIGHT / 4, rtol=1e-6)
    assert np.all(fz >= 0.0) and np.all(np.isfinite(qpos))
    assert np.all(ud[-1, U_STATE::U_STRIDE] == STICK)
    # the readout is MuJoCo's own force of the same step, the force on the point
    np.testing.assert_allclose(ud[:, U_FX::U_STRIDE], applied[:, :, 0], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fz, applied[:, :, 1], rtol=1e-12, atol=1e-9)


def test_a_block_out_of_the_ground_carries_nothing():
    m, d = _block()
    kind = mujoco_contact(m, POINTS, SETTINGS)
    d.qpos[1] = 0.2
    _, _, ud, _ = _run(m, d, kind, 20)
    assert np.all(ud[:, U_STATE::U_STRIDE] == NONE) and not ud[:, U_FZ::U_STRIDE].any()


def test_sticking_turns_into_sliding_at_the_friction_limit():
    m, d = _block()
    kind = mujoco_contact(m, POINTS, SETTINGS)
    d.qpos[1] = 0.1 - sink(SETTINGS, m)
    # a push on the block that grows by 1 % of its weight every 20 ms
    starts = [round((0.1 + 0.02 * i) / 0.001) for i in range(100)]
    ramp = [("p1", 0.1 + 0.02 * i, 10.0, (WEIGHT / 100, 0.0, 0.0)) for i in range(100)]
    qpos, qvel, ud, _ = _run(m, d, force_list(site_pushes(m, 0.001, ramp), kind), 2050)
    push = np.array([sum(WEIGHT / 100 for k0 in starts if k0 <= k) for k in range(2050)])
    state = ud[:, U_STATE::U_STRIDE]
    slide = int(np.argmax((state == SLIDE).all(axis=1)))  # the whole block slides
    assert slide > 0 and push[slide] / WEIGHT == pytest.approx(SETTINGS.friction, abs=0.011)
    assert not np.any(state[push < 0.85 * WEIGHT] == SLIDE)
    # while it sticks, MuJoCo's soft friction rows let it creep, at f_t / c per point
    before = int(np.argmax(push >= 0.8 * WEIGHT)) - 1
    creep = push[before] / 4 / SETTINGS.damping
    assert qvel[before, 0] == pytest.approx(creep, rel=0.2)
    # sliding: friction is mu times the load, against the motion, and the block accelerates
    # at (F - mu F_z) / m
    fx, fz = ud[:, U_FX::U_STRIDE].sum(axis=1), ud[:, U_FZ::U_STRIDE].sum(axis=1)
    on = slice(slide, slide + 100)
    assert np.all(state[on] == SLIDE)
    np.testing.assert_allclose(fx[on] / fz[on], -SETTINGS.friction, rtol=1e-3)
    gain = qvel[slide + 100, 0] - qvel[slide, 0]
    expected = ((push - SETTINGS.friction * fz)[slide + 1: slide + 101]).sum() * 0.001 / MASS
    assert gain > 0.01 and gain == pytest.approx(expected, rel=0.02)


def test_settings_and_models_are_checked():
    with pytest.raises(ParameterError, match="impedance"):
        ContactSettings(stiffness=1.0, damping=1.0, impedance=1.0)
    with pytest.raises(ParameterError, match="friction"):
        ContactSettings(stiffness=1.0, damping=1.0, friction=0.0)
    with pytest.raises(ParameterError, match="no site 'p9'"):
        add_contact_ground(BLOCK, ["p9"], SETTINGS)
    plain = mujoco.MjModel.from_xml_string(BLOCK)
    with pytest.raises(ParameterError, match="disabled"):
        mujoco_contact(plain, POINTS, SETTINGS)
    m, _ = _block(dataclasses.replace(SETTINGS, cone="pyramidal"))
    assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL


# --- the walker on MuJoCo's contact ---------------------------------------------------------


def test_the_walker_walks_on_mujocos_contact_and_both_loops_agree():
    from myotendon.walker import walk
    from myotendon.walker.model import WalkerModel

    runs = {loop: walk(1.0, gains="2006", ground="mujoco", loop=loop, figures=False,
                       energy=None) for loop in ("compiled", "python")}
    res = runs["compiled"]
    assert res.meta["ground"] == "mujoco" and not res.fell and res.t_end == pytest.approx(1.0)
    np.testing.assert_array_equal(res.qpos, runs["python"].qpos)
    np.testing.assert_array_equal(res.grf, runs["python"].grf)
    # the stance leg carries the body; forces only where a point is in the ground
    assert np.all(np.isfinite(res.qpos)) and res.grf[:, :, 1].min() >= 0.0
    assert res.grf[:, :, 1].sum(axis=1).mean() / (80.0 * G) == pytest.approx(1.0, abs=0.15)
    touching = res.contact.reshape(-1, 2, 2).any(axis=2)
    assert np.all(res.grf[~touching][:, 1] == 0.0)
    # the reflexes saw the stance and load (recorded signals), the soft limits acted
    assert res.signals[:, 0, 0].any() and res.signals[:, :, 2].max() > 0.5
    assert np.abs(res.limits).max() > 1.0
    with pytest.raises(ParameterError, match="built for ground 'geyer'"):
        from myotendon.walker.build import walker_simulator

        walker_simulator(ground="mujoco", model=WalkerModel())


def test_myotendon_walk_takes_ground_mujoco(tmp_path):
    import json

    from click.testing import CliRunner

    from myotendon.cli import main

    runner = CliRunner()
    help_text = " ".join(runner.invoke(main, ["walk", "--help"]).output.split())
    assert "mujoco" in help_text and "MuJoCo's own contact" in help_text
    out = tmp_path / "walk"
    result = runner.invoke(main, ["walk", "--ground", "mujoco", "--duration", "0.2",
                                  "--no-figures", "--energy", "none", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "metrics.json").read_text())["meta"]["ground"] == "mujoco"
    bad = runner.invoke(main, ["walk", "--ground", "rubber", "--duration", "0.1"])
    assert bad.exit_code == 2
