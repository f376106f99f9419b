"""The GH2010 reflex walker (issue #15): the angle map and the sign map in MuJoCo, the start
state, each reflex term against hand-computed values, exact delays, the gain files, falls as a
status, compiled and Python loops alike, and the published gains walking 300 s."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner
from numba import njit

from myotendon.cli import main
from myotendon.control.gh2010 import GAIN_NAMES, GH2010Reflex, gains_array, load_gains
from myotendon.errors import ParameterError
from myotendon.mtu import tension
from myotendon.mujoco.ground import U_FZ, U_STRIDE
from myotendon.mujoco.simulator import _control_now, _sense_now
from myotendon.mujoco.stages import TERMINATED, apply_tension
from myotendon.walker.build import OUT_ADR
from myotendon.walker import WalkerModel, walk
from myotendon.walker.build import layout, walker_simulator
from myotendon.walker.gait import limit_torques, muscle_power, touchdowns
from myotendon.walker.model import (
    ANGLE_MAP,
    LEGS,
    LEVERS,
    MUSCLES,
    POINTS,
    geyer_angles,
    q_from_geyer,
)

DEG = math.pi / 180


@njit
def _apply_tension_now(paths, engine, p, l_new, l_ce):
    return apply_tension(paths, engine, p, l_new, l_ce)


@pytest.fixture(scope="module")
def walker() -> WalkerModel:
    return WalkerModel()


# --- body, angle map, start -------------------------------------------------------------------


def test_the_start_pose_has_geyers_angles_and_the_stance_foot_flat_on_the_ground(walker):
    q = walker.start_qpos()
    np.testing.assert_allclose(np.degrees(geyer_angles(q, "l")), [85, 175, 175], atol=1e-12)
    np.testing.assert_allclose(np.degrees(geyer_angles(q, "r")), [90, 175, 140], atol=1e-12)
    m = walker.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    heel, ball = d.site_xpos[walker.sites["heel_l"]], d.site_xpos[walker.sites["ball_l"]]
    assert abs(heel[2]) < 1e-12 and abs(ball[2]) < 1e-12 and ball[0] == pytest.approx(0.0)
    assert d.site_xpos[walker.sites["heel_r"], 2] > 0.05  # the swing foot is in the air
    assert m.body_subtreemass[1] == pytest.approx(80.0)
    assert q[2] == pytest.approx(5 * DEG)  # the trunk leans 5 deg forward at Geyer's angles


def test_the_angle_map_round_trips_and_follows_geyers_senses(walker):
    for joint, (offset, sign) in ANGLE_MAP.items():
        for phi in (0.5, 1.5, 3.0):
            assert offset + sign * q_from_geyer(joint, phi) == pytest.approx(phi)
    m = walker.mj_model
    d = mujoco.MjData(m)

    def ankle_and_toe(q_ankle):
        d.qpos[:] = walker.start_qpos()
        d.qpos[walker.joint("ankle", "l")[0]] = q_ankle
        mujoco.mj_kinematics(m, d)
        return d.site_xpos[walker.sites["ball_l"], 2]

    # plantarflexion (a larger phi12) puts the toes down
    assert ankle_and_toe(q_from_geyer("ankle", 100 * DEG)) < ankle_and_toe(
        q_from_geyer("ankle", 80 * DEG))


def _one_muscle_tension(walker, i, f):
    """Lengths and fibre lengths that give muscle ``i`` tension ``f`` and every other none."""
    p = walker.muscles.packed
    l_mtu = walker.muscles.l_opt + walker.muscles.l_slack
    l_ce = l_mtu - walker.muscles.l_slack  # slack tendons
    strain = 0.02
    l_ce[i] = l_mtu[i] - walker.muscles.l_slack[i] * (1 + strain)
    assert tension(p, i, l_mtu[i], l_ce[i]) > 0
    return l_mtu, l_ce


def test_the_sign_map_in_mujoco_each_muscle_extends_and_lengthens_as_the_table_says(walker):
    """Each muscle's tension alone, through the compiled paths stage into MuJoCo: the joint's
    acceleration moves its Geyer angle the way the muscle pulls (extensors, s = -1, increase it),
    and flexing the joint (its Geyer angle down) lengthens an extensor, shortens a flexor."""
    sim = walker_simulator(dt=0.001, model=walker)
    m, d, paths, engine = sim.m, sim.d, sim.paths, sim.engine
    checked = 0
    for leg in LEGS:
        for muscle, joint, _, _, _, _, s in LEVERS:
            i = walker.muscle_index(muscle, leg)
            qadr, dof = walker.joint(joint, leg)
            sign = ANGLE_MAP[joint].sign
            d.qpos[:] = walker.start_qpos()
            d.qpos[1] += 1.0  # in the air
            d.qvel[:] = 0.0
            mujoco.mj_forward(m, d)
            l_mtu, l_ce = _one_muscle_tension(walker, i, 100.0)
            d.qfrc_applied[:] = 0.0
            assert _apply_tension_now(paths, engine, walker.muscles.packed, l_mtu, l_ce) == -1
            tau = d.qfrc_applied.copy()
            # the joint's own acceleration under its own torque alone (M^-1 e_j tau_j)
            only = np.zeros(m.nv)
            only[dof] = tau[dof]
            acc = np.zeros(m.nv)
            mujoco.mj_solveM(m, d, acc[None, :], only[None, :])
            phi_acc = sign * acc[dof]
            assert (phi_acc > 0) == (s < 0), (muscle, joint, leg)  # extensors open the joint
            # length: flex the joint by 1 deg (its Geyer angle down)
            lengths = []
            for dphi in (0.0, -1 * DEG):
                d.qpos[qadr] = walker.start_qpos()[qadr] + dphi / sign
                out, scratch = np.empty(walker.n_muscles), np.empty(walker.n_muscles)
                _sense_now(paths, engine, 0.0, out, scratch)
                lengths.append(out[i])
            assert (lengths[1] > lengths[0]) == (s < 0), (muscle, joint, leg)
            checked += 1
    assert checked == 2 * len(LEVERS)


def test_the_walker_starts_with_muscles_in_equilibrium_and_activation_001(walker):
    sim = walker_simulator(dt=0.001, model=walker)
    np.testing.assert_allclose(sim.state.a, 0.01)
    assert np.all(sim.state.v_ce == 0.0)
    from myotendon.mtu import equilibrium

    l_ce = equilibrium(walker.muscles, sim.state.l_mtu, sim.state.a)
    np.testing.assert_allclose(sim.state.l_ce, l_ce, rtol=1e-12)


# --- the reflex law ---------------------------------------------------------------------------


def _law_at(walker, qpos, qvel, ud_fz, l_ce=None, gains="2006", k=0):
    """The law's first answer (delay lines filled with the present) at a crafted state."""
    sim = walker_simulator(gains, dt=0.001, model=walker)
    d = sim.d
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(sim.m, d)
    for p, f in enumerate(ud_fz):
        d.userdata[U_STRIDE * p + U_FZ] = f
    if l_ce is not None:
        sim.state.l_ce[:] = l_ce
    kind = GH2010Reflex(layout(walker), gains).kind(sim._context())
    _control_now(kind, k, sim.engine, sim.muscle_model, sim.state)
    return sim, kind, sim.state.u.copy()


def test_each_reflex_term_against_hand_computed_values(walker):
    g = dict(zip(GAIN_NAMES, gains_array(load_gains("2006"))))
    q = walker.start_qpos()
    knee_l = walker.joint("knee", "l")
    q[knee_l[0]] = q_from_geyer("knee", 172 * DEG)  # past phi_k_off = 170 deg, extending
    q[2] = 9 * DEG  # trunk lean
    q[1] -= 0.05  # the stance foot well in the ground, the swing foot still above it
    qvel = np.zeros(9)
    qvel[knee_l[1]] = -0.5  # phi23 grows: 0.5 rad/s
    qvel[2] = 0.3
    fz = [300.0, 500.0, 0.0, 0.0]  # 800 N on the left leg
    rng = np.random.default_rng(15)
    base = walker_simulator(dt=0.001, model=walker).state
    l_ce = base.l_ce * rng.uniform(0.98, 1.02, walker.n_muscles)
    sim, kind, u = _law_at(walker, q, qvel, fz, l_ce)
    assert sim.d.userdata[OUT_ADR] == 1.0 and sim.d.userdata[OUT_ADR + 4] == 0.0  # stance, swing
    p = walker.muscles.packed
    st = sim.state
    F = {n: tension(p, walker.muscle_index(n, "l"), st.l_mtu[walker.muscle_index(n, "l")],
                    st.l_ce[walker.muscle_index(n, "l")])
         / p[0, walker.muscle_index(n, "l")] for n in MUSCLES}
    L = {n: st.l_ce[walker.muscle_index(n, "l")] / walker.muscles.l_opt[walker.muscle_index(n, "l")]
         for n in MUSCLES}
    Lr = {n: st.l_ce[walker.muscle_index(n, "r")] / walker.muscles.l_opt[walker.muscle_index(n, "r")]
          for n in MUSCLES}
    Fr = {n: tension(p, walker.muscle_index(n, "r"), st.l_mtu[walker.muscle_index(n, "r")],
                     st.l_ce[walker.muscle_index(n, "r")])
          / p[0, walker.muscle_index(n, "r")] for n in MUSCLES}
    l_ld = max((800.0 - 13.25 * 9.81) / (53.5 * 9.81), 0.0)
    P = g["k_p"] * (9 * DEG - g["theta_ref_deg"]) + g["k_d"] * 0.3
    clip = lambda x: min(max(x, 0.01), 1.0)  # noqa: E731
    ext = min(max((g["S0_BAL"] + max(P, 0)) * l_ld, 0), 1)
    stance = {
        "SOL": g["S0"] + g["G_SOL"] * F["SOL"],
        "GAS": g["S0"] + g["G_GAS"] * F["GAS"],
        "TA": g["S0"] + g["G_TA"] * max(L["TA"] - g["l_off_TA"], 0) - g["G_SOLTA"] * F["SOL"],
        "VAS": g["S0_VAS"] + g["G_VAS"] * F["VAS"] - g["k_phi"] * (2 * DEG),  # DS = 0
        "HAM": ext, "GLU": 0.7 * ext,
        "HFL": min(max((g["S0_BAL"] + max(-P, 0)) * l_ld, 0), 1),
    }
    for n, value in stance.items():
        assert u[walker.muscle_index(n, "l")] == pytest.approx(clip(value), rel=1e-12), n
    theta_to = sim.d.qpos[2]  # the right leg is in swing from the start: its held lean
    swing = {
        "SOL": 0.01, "GAS": 0.01, "VAS": 0.0,
        "TA": g["S0"] + g["G_TA"] * max(Lr["TA"] - g["l_off_TA"], 0),
        "HFL": (g["S0"] + g["k_lean"] * (theta_to - g["theta_ref_deg"])
                + g["G_HFL"] * max(Lr["HFL"] - g["l_off_HFL"], 0)
                - g["G_HAMHFL"] * max(Lr["HAM"] - g["l_off_HAM"], 0)),
        "HAM": g["S0"] + g["G_HAM"] * Fr["HAM"], "GLU": g["S0"] + g["G_GLU"] * Fr["GLU"],
    }
    for n, value in swing.items():
        assert u[walker.muscle_index(n, "r")] == pytest.approx(clip(value), rel=1e-12), n
    # the law is idempotent per step: asked again for step 0 it answers the same
    _control_now(kind, 0, sim.engine, sim.muscle_model, sim.state)
    np.testing.assert_array_equal(sim.state.u, u)


@pytest.mark.parametrize("dt, scale", [(0.001, 1), (0.0005, 2)])
def test_the_delays_are_exact_in_samples(walker, dt, scale):
    """A step in the trunk's lean rate reaches the stance HAM exactly 5 ms later, a step in the
    knee angle the VAS 10 ms later, a step in TA's fibre length the TA 20 ms later."""
    sim = walker_simulator(dt=dt, model=walker)
    d = sim.d
    d.qpos[1] -= 0.05  # the stance foot well in the ground: stance throughout
    for p, f in enumerate([300.0, 500.0, 0.0, 0.0]):
        d.userdata[U_STRIDE * p + U_FZ] = f
    d.qvel[:] = 0.0
    kind = GH2010Reflex(layout(walker), "2006").kind(sim._context())
    ham, vas, ta = (walker.muscle_index(n, "l") for n in ("HAM", "VAS", "TA"))
    knee = walker.joint("knee", "l")
    out = []
    for k in range(60 * scale):
        if k == 3:
            d.qvel[2] = 1.0                                         # lean rate
            d.qpos[knee[0]] = q_from_geyer("knee", 174 * DEG)       # overextended knee
            d.qvel[knee[1]] = -0.1
            sim.state.l_ce[ta] *= 1.2                                # TA stretched
        mujoco.mj_kinematics(sim.m, d)
        for p, f in enumerate([300.0, 500.0, 0.0, 0.0]):
            d.userdata[U_STRIDE * p + U_FZ] = f
        _control_now(kind, k, sim.engine, sim.muscle_model, sim.state)
        out.append(sim.state.u[[ham, vas, ta]].copy())
    out = np.array(out)
    first_change = [int(np.flatnonzero(np.abs(np.diff(out[:, j])) > 1e-12)[0]) + 1
                    for j in range(3)]
    assert first_change == [3 + 5 * scale, 3 + 10 * scale, 3 + 20 * scale]


def test_gain_files_are_checked_by_name(tmp_path):
    assert load_gains("paper")["G_VAS"] == 1.15 and load_gains("2006")["G_VAS"] == 1.2
    assert set(load_gains("2006")) == set(GAIN_NAMES)
    f = tmp_path / "g.toml"
    f.write_text('base = "paper"\n[gains]\nG_SOL = 1.3\n')
    assert load_gains(f)["G_SOL"] == 1.3 and load_gains(f)["G_VAS"] == 1.15
    f.write_text('base = "paper"\n[gains]\nk_lena = 1.0\n')
    with pytest.raises(ParameterError, match=r"unknown gain\(s\) \['k_lena'\].*did you mean "
                                             r"'k_lean'"):
        load_gains(f)
    f.write_text('[gains]\nG_SOL = 1.3\n')
    with pytest.raises(ParameterError, match=r"missing gain\(s\).*base = "):
        load_gains(f)
    f.write_text('base = "2006"\n[gains]\nG_SOL = -1.0\n')
    with pytest.raises(ParameterError, match="gain G_SOL must be finite and >= 0"):
        load_gains(f)
    f.write_text('base = "2006"\n[gains]\nG_SOL = "1"\n')
    with pytest.raises(ParameterError, match="gain G_SOL must be a number"):
        load_gains(f)
    with pytest.raises(ParameterError, match="did you mean 'paper'"):
        load_gains("papr")


# --- walks ------------------------------------------------------------------------------------


def test_compiled_and_python_loops_walk_the_same(walker):
    # to rounding, not bitwise: fused multiply-adds in the ground's solve round differently
    # in the two loops' inlining contexts (last bits from 40 ms on), see myotendon._jit
    a = walk(0.3, loop="compiled")
    b = walk(0.3, loop="python")
    np.testing.assert_allclose(a.qpos, b.qpos, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.grf, b.grf, rtol=1e-8, atol=1e-6)
    np.testing.assert_allclose(a.muscles["a"], b.muscles["a"], rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(a.contact, b.contact)


def test_a_push_that_throws_it_over_ends_the_walk_with_the_condition_named():
    res = walk(5.0, pushes=[(-1500.0, 1.0, 0.2)], record_every=0.001)
    assert res.status == TERMINATED and res.fell and res.success
    assert res.message.startswith(f"terminated at t = {res.t_end:g} s: fall: ")
    assert res.metrics["fall"] and res.metrics["fall"] in res.message
    assert 1.0 < res.t_end < 5.0
    assert np.all(np.isfinite(res.qpos)) and np.all(np.isfinite(res.grf))


@pytest.fixture(scope="module")
def walk8():
    """8 s of the 2006 gains at 1 ms, every step recorded, Wang 2012 metered."""
    return walk(8.0, record_every=0.001, figures=False)


def test_stance_is_clean_the_double_support_flag_toggles_once_per_step(walk8):
    res = walk8
    assert res.success and not res.fell
    for leg in range(2):
        td = touchdowns(res.leg_contact(leg))
        ds_on = touchdowns(res.signals[:, leg, 1] > 0.5)
        # once per stride each: the leg touches down once, and is the trailing leg once
        assert abs(len(ds_on) - len(td)) <= 1
        assert len(td) >= 6


# --- energy and the metrics an optimiser reads -------------------------------------------------


def test_the_loop_meters_what_the_recorded_states_cost(walk8):
    # the meter integrates, in the loop, the rates of the very states a row records: the
    # trapezoid of the rates computed after the fact over every step equals it
    res = walk8
    rates = muscle_power(res)["total"]
    t = res.t
    after = np.concatenate([np.zeros((1, 14)), np.cumsum(
        0.5 * np.diff(t)[:, None] * (rates[1:] + rates[:-1]), axis=0)])
    np.testing.assert_allclose(res.muscle_energy, after, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.energy.muscle_energy, res.muscle_energy[-1], rtol=1e-12)
    assert res.energy.model == "wang2012" and res.energy.basal == pytest.approx(1.51 * 80.0)


def test_cost_of_transport_is_the_gross_power_over_the_speed_of_the_steady_strides(walk8):
    m = walk8.metrics
    assert m["strides"] >= 2
    assert m["cost_of_transport"] == pytest.approx(m["metabolic_power"] / m["speed"], rel=1e-12)
    # gross: the basal rate (1.51 W/kg) is in it, and the muscles add to it
    assert m["metabolic_power"] > 1.51 * 1.5
    # the whole run includes Geyer's start; its energy and distance are the metered ones
    e = walk8.energy.total_energy
    assert m["cost_of_transport_run"] == pytest.approx(e / (80.0 * m["distance"]), rel=1e-12)
    assert walk8.metric("cost_of_transport") == m["cost_of_transport"]
    with pytest.raises(KeyError, match="no metric"):
        walk8.metric("cot")


def test_the_metabolic_model_is_selectable_and_metering_does_not_change_the_walk(walk8):
    plain = walk(0.3, energy=None, figures=False)
    np.testing.assert_array_equal(plain.qpos, walk8.qpos[:len(plain.qpos)])
    assert plain.energy is None and math.isnan(plain.metric("cost_of_transport_run"))
    assert len(plain.muscle_energy) == 0 and walk8.meta["energy"] == "wang2012"
    sim = walker_simulator(energy="bhargava2004")
    assert type(sim.energy_model).__name__ == "Bhargava2004"
    # the walker's muscles take Wang's slow-twitch fractions by name, legs alike
    from myotendon.energy.params import M_SLOW

    slow = dict(zip(sim.model.names, sim.meter.mp[M_SLOW]))
    assert slow["SOL_l"] == slow["SOL_r"] == 0.81 and slow["HAM_r"] == 0.44


def test_soft_limit_torques_push_back_into_the_range(walker):
    q = walker.start_qpos()
    n = walker.mj_model.nv
    qpos, qvel = np.tile(q, (3, 1)), np.zeros((3, n))
    knee_q, knee_v = walker.joint("knee", "l")
    ankle_q, _ = walker.joint("ankle", "r")
    qpos[1, knee_q] = q_from_geyer("knee", np.radians(178.0))      # past 175 deg by 3 deg
    qpos[2, ankle_q] = q_from_geyer("ankle", np.radians(65.0))     # below 70 deg by 5 deg
    tau = limit_torques(walker, qpos, qvel)
    assert np.all(tau[0] == 0.0)
    assert tau[1, 0, 1] == pytest.approx(-0.3 * 3.0)                # 0.3 N m/deg, back down
    assert tau[2, 1, 0] == pytest.approx(0.3 * 5.0)                 # back up
    qvel[1, knee_v] = -np.radians(2.0) / ANGLE_MAP["knee"].sign       # phi23 falls at 2 deg/s
    assert limit_torques(walker, qpos, qvel)[1, 0, 1] == 0.0        # relaxing faster than w_max


@pytest.mark.parametrize("gains", ["2006", "paper"])
def test_the_published_gains_walk_300_s_on_geyers_ground(gains):
    res = walk(300.0, gains=gains, record_every=0.05, figures=False)
    assert res.status == 0 and not res.fell, res.message
    assert 1.0 < res.metrics["speed"] < 1.5 and res.metrics["distance"] > 300.0


def test_walk_cli_writes_the_tables_and_figures(tmp_path):
    out = tmp_path / "w"
    r = CliRunner().invoke(main, ["walk", "--duration", "3", "--push", "50,1,0.1", "--no-gif",
                                  "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "walking speed" in r.output and "t = " in r.output
    assert "cost of transport" in r.output and "wang2012" in r.output
    for name in ("walk.csv", "walk.json", "walk.sto", "metrics.json", "gait_grf.png",
                 "gait_angles.png", "gait_activations.png", "gait_metabolic.png"):
        assert (out / name).exists(), name
    r = CliRunner().invoke(main, ["walk", "--push", "50,1"])
    assert r.exit_code == 2 and "FORCE,START,DURATION" in r.output
    r = CliRunner().invoke(main, ["walk", "--gains", "2007"])
    assert r.exit_code == 1 and "neither a shipped set" in r.output


# --- the lean pipeline --------------------------------------------------------------------------


def test_the_lean_pipeline_steps_the_walker_as_mujocos_whole_step_bit_for_bit():
    # Geyer's ground, a push: every force is a generalized force, so the lean pipeline leaves
    # out only stages with nothing to do, and must round as mj_step1/mj_step2 do
    def state(pipeline, loop, n):
        sim = walker_simulator("tuned", pipeline=pipeline, loop=loop, energy=None,
                               pushes=[(150.0, 0.1, 0.1)])
        assert sim.engine.lean == (pipeline == "lean")
        assert sim.step(n) == 0
        return np.concatenate([sim.d.qpos, sim.d.qvel, sim.d.qacc, sim.d.userdata,
                               sim.state.a, sim.state.l_ce, [sim.d.time]])

    np.testing.assert_array_equal(state("lean", "compiled", 1000), state("mujoco", "compiled", 1000))
    np.testing.assert_array_equal(state("lean", "python", 250), state("lean", "compiled", 250))
    assert walker_simulator(energy=None).pipeline == "lean"
    assert walker_simulator(ground="mujoco", energy=None).pipeline == "mujoco"


def test_the_lean_pipeline_refuses_what_it_would_not_apply():
    sim = walker_simulator(energy=None)
    sim.d.xfrc_applied[1, 0] = 10.0
    with pytest.raises(ParameterError, match="xfrc_applied"):
        sim.step(1)
    sim.d.xfrc_applied[:] = 0.0
    assert sim.step(1) == 0
