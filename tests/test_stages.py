"""The coupled step's seams (applied forces, a compiled controller with a delay line, termination,
lever paths), the status of a run, exact resume and the step-by-step interface (issue #8)."""

from __future__ import annotations

import math
import warnings

import numba
import numpy as np
import pytest

import myotendon.mujoco as mm
from myotendon.control import LengthFeedback
from myotendon.control.delay import delay_put_get, delay_steps, new_delay_line
from myotendon.errors import ParameterError, SimulationError, SimulationFailedWarning
from myotendon.mujoco.stages import (
    DIVERGED,
    TERMINATED,
    NoForces,
    QposBounds,
    SoftLimits,
    apply_tension,
    force_list,
    lever_paths,
    soft_limit,
)


def _square(t):
    return np.full(7, 0.05 + 0.6 * (np.floor(t / 0.05) % 2))


# --- the lean pipeline --------------------------------------------------------------------------


def test_the_lean_pipeline_says_why_a_model_cannot_take_it(mass, arm):
    with pytest.raises(ParameterError, match="pipeline") as e:
        mass.simulator(pipeline="fast")
    assert "'fast'" in str(e.value) and "lean" in str(e.value)
    with pytest.raises(ParameterError, match=r"it has actuators \(1\); it has tendons \(1\)"):
        mass.simulator(pipeline="lean")
    limits = SoftLimits(*(np.zeros(1, dtype=np.int64) for _ in range(2)),
                        *(np.array([v]) for v in (-1.0, 1.0, 10.0, 1.0, 0.0)))
    with pytest.raises(ParameterError, match="SoftLimits, which needs MuJoCo's whole step"):
        arm.simulator(forces=limits, pipeline="lean")


def test_lean_reasons_name_each_stage_a_model_needs():
    from myotendon.mujoco.loop import lean_reasons
    import mujoco

    xml = ('<mujoco><option integrator="RK4" density="1"><flag contact="disable" '
           'constraint="disable" energy="enable"/></option><worldbody><body>'
           '<joint type="hinge" damping="1" stiffness="2"/><geom size="0.1"/></body>'
           '</worldbody></mujoco>')
    reasons = lean_reasons(mujoco.MjModel.from_xml_string(xml))
    assert reasons == ["integrator is mjINT_RK4, not mjINT_EULER",
                       "it has joint damping (dof_damping)", "it has joint stiffness (jnt_stiffness)",
                       "it has fluid forces (option density or viscosity)", "mjENBL_ENERGY is enabled"]
    fine = mujoco.MjModel.from_xml_string(
        xml.replace('integrator="RK4" density="1"', "").replace(' energy="enable"', "")
        .replace(' damping="1" stiffness="2"', ""))
    assert lean_reasons(fine) == []
    mujoco.set_mjcb_control(lambda m, d: None)
    try:
        assert lean_reasons(fine) == ["MuJoCo's mjcb_control callback is set"]
    finally:
        mujoco.set_mjcb_control(None)
    assert lean_reasons(fine) == []


# --- status -----------------------------------------------------------------------------------


def test_a_diverging_run_stops_says_when_and_why_and_raises_on_request(mass):
    with pytest.warns(SimulationFailedWarning, match=r"diverged at t = 0\.5 s: the tension of "
                      r"muscle 'lifter' became non-finite or absurd .*reduce dt \(now 0\.05 s\)"):
        res = mass.simulate(3.0, 0.05, dt=0.05)
    assert not res.success and res.status == DIVERGED and res.t_end == pytest.approx(0.5)
    assert res.t[-1] < res.t_end and len(res.t) == 10  # the rows before it, nothing after
    assert np.all(np.isfinite(res.qpos)) and res.muscles.f_se.max() < 100 * 1500
    with pytest.raises(SimulationError, match="diverged at t = 0.5 s"):
        res.raise_for_status()
    assert res.meta["status"] == DIVERGED and "reduce dt" in res.meta["message"]


def test_explicit_methods_are_told_to_go_implicit(mass):
    with pytest.warns(SimulationFailedWarning, match="or use method='implicit'"):
        res = mass.simulate(3.0, 0.05, dt=0.05, method="euler")
    assert res.status == DIVERGED


def test_a_run_that_reaches_its_end_says_so(mass):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = mass.simulate(0.1, 0.3)
    assert res.success and res.status == 0 and res.t_end == pytest.approx(0.1)
    assert res.raise_for_status() is res and res.counters["steps"] == 100
    assert res.message == "reached t = 0.1 s"


# --- termination ------------------------------------------------------------------------------


@pytest.mark.parametrize("loop", ["compiled", "python"])
def test_a_termination_condition_ends_the_run_cleanly_with_its_name(mass, loop):
    top = QposBounds(np.array([0]), np.array([-1.0]), np.array([0.005]))
    res = mass.simulate(1.0, 0.6, termination=top, termination_names=("mass above 5 mm",),
                        loop=loop)
    assert res.success and res.status == TERMINATED
    assert res.message.startswith(f"terminated at t = {res.t_end:g} s: mass above 5 mm")
    assert res.qpos[-1, 0] > 0.005 >= res.qpos[-2, 0]  # the last row is the state that ended it
    assert res.t[-1] == pytest.approx(res.t_end) and res.t_end < 1.0


# --- applied forces: soft limits with implicit damping -----------------------------------------


def test_soft_limit_torque_and_damping_by_hand():
    k, w = 0.3 * 180 / np.pi, np.deg2rad(1.0)  # 0.3 N m/deg, 1 deg/s
    # 0.1 rad past the upper limit, moving out at 0.01 rad/s
    spring, damping = soft_limit(1.1, 0.01, -1.0, 1.0, k, w)
    assert spring == pytest.approx(-k * 0.1) and damping == pytest.approx(k * 0.1 / w)
    # the torque -spring - damping * qdot equals -k dphi (1 + dphi_dot / w_max)
    assert spring - damping * 0.01 == pytest.approx(-k * 0.1 * (1 + 0.01 / w))
    # below the lower limit, moving back in fast: the factor is negative, no torque
    assert soft_limit(-1.1, 0.5, -1.0, 1.0, k, w) == (0.0, 0.0)
    assert soft_limit(0.0, 5.0, -1.0, 1.0, k, w) == (0.0, 0.0)  # inside: nothing


def _elbow_limit(arm, upper):
    m = arm.mj_model
    j = m.joint("elbow").id
    return SoftLimits(np.array([m.jnt_qposadr[j]]), np.array([m.jnt_dofadr[j]]),
                      np.array([-10.0]), np.array([upper]), np.array([50.0]),
                      np.array([0.05]), np.array([float(m.dof_damping[m.jnt_dofadr[j]])]))


@pytest.mark.parametrize("loop", ["compiled", "python"])
def test_soft_limits_hold_the_elbow_that_the_flexors_pull_past_them(arm, loop):
    damping = arm.mj_model.dof_damping.copy()
    free = arm.simulate(0.5, 0.6, key="rest", moment_arms=False)
    upper = free.joint("elbow")["qpos"][0] + 0.2
    assert free.joint("elbow")["qpos"].max() > upper + 0.3  # unlimited, it flexes far past
    limited = arm.simulate(0.5, 0.6, key="rest", forces=_elbow_limit(arm, upper),
                           moment_arms=False, loop=loop)
    assert limited.success
    q = limited.joint("elbow")["qpos"]
    assert q.max() < upper + 0.15 and np.all(np.isfinite(q))
    # the simulator changed the damping of its own copy only
    np.testing.assert_array_equal(arm.mj_model.dof_damping, damping)


def test_several_applied_forces_at_once(arm):
    upper = arm.qpos0[1] + 0.2
    one = arm.simulate(0.2, 0.6, key="rest", forces=_elbow_limit(arm, upper), moment_arms=False)
    two = arm.simulate(0.2, 0.6, key="rest", moment_arms=False,
                       forces=force_list(NoForces(), _elbow_limit(arm, upper)))
    np.testing.assert_array_equal(one.qpos, two.qpos)


# --- a compiled controller with a delay line -----------------------------------------------------


def test_delay_lines_are_exact_in_samples_and_refuse_delays_dt_does_not_divide():
    line = new_delay_line(lag=3, n=2, fill=np.array([-1.0, -2.0]))
    out = []
    for k in range(8):
        out.append([delay_put_get(line, k, 0, float(k)), delay_put_get(line, k, 1, 10.0 * k)])
        # asking twice for one step changes nothing
        assert delay_put_get(line, k, 0, float(k)) == out[-1][0]
    assert [o[0] for o in out] == [-1, -1, -1, 0, 1, 2, 3, 4]
    assert [o[1] for o in out] == [-2, -2, -2, 0, 10, 20, 30, 40]
    assert delay_steps("delay", 0.02, 0.001) == 20 and delay_steps("delay", 0.01, 0.005) == 2
    with pytest.raises(ParameterError, match=r"delay = 0.005 s must be a whole number of steps"):
        delay_steps("delay", 0.005, 0.002)


@pytest.mark.parametrize("delay", [0.0, 0.01])
def test_length_feedback_reads_the_fibre_length_delay_seconds_ago(arm, delay):
    ctrl = LengthFeedback(gain=2.0, l_ref=1.0, u0=0.05, delay=delay)
    res = arm.simulate(0.2, ctrl, qpos0=[0.3, 1.6], a0=0.05)
    lag = round(delay / 1e-3)
    length = res.muscles.l_ce / arm.muscles.l_opt
    past = np.vstack([np.repeat(length[:1], lag, axis=0), length])[:len(length)]
    expected = np.clip(0.05 + 2.0 * np.maximum(past - 1.0, 0.0), 0.0, 1.0)
    np.testing.assert_allclose(res.muscles.u, expected, rtol=0, atol=1e-15)
    assert res.muscles.u.max() > 0.06  # the reflex did fire


def test_length_feedback_refuses_a_delay_the_step_does_not_divide(arm):
    with pytest.raises(ParameterError, match="delay = 0.0015 s must be a whole number"):
        arm.simulate(0.01, LengthFeedback(delay=0.0015))


# --- exact resume and the step interface ----------------------------------------------------------


@pytest.mark.parametrize("source", ["callable", "reflex", "held"])
def test_two_seconds_equal_one_plus_one_continued_bitwise(arm, source):
    def excitation():
        return {"callable": _square, "held": 0.3,
                "reflex": LengthFeedback(gain=3.0, u0=0.05, delay=0.02, period=0.005)}[source]

    full = arm.simulate(0.4, excitation(), key="rest")
    first = arm.simulate(0.2, excitation(), key="rest")
    ctrl = excitation()
    second = arm.simulate(0.2, ctrl, resume=first)
    np.testing.assert_array_equal(first.qpos, full.qpos[:201])
    np.testing.assert_array_equal(second.t, full.t[200:])
    np.testing.assert_array_equal(second.qpos, full.qpos[200:])
    np.testing.assert_array_equal(second.qvel, full.qvel[200:])
    np.testing.assert_array_equal(second.moment_arms, full.moment_arms[200:])
    for name in ("u", "a", "l_ce", "v_ce", "f_se", "l_mtu"):
        np.testing.assert_array_equal(getattr(second.muscles, name),
                                      getattr(full.muscles, name)[200:])
    if source == "reflex":  # the controller's memory carried over
        np.testing.assert_array_equal(second.final_state.controller.line.buffer,
                                      full.final_state.controller.line.buffer)


def test_resume_refuses_a_new_start_and_another_model(arm, mass):
    first = arm.simulate(0.01, 0.1)
    with pytest.raises(ParameterError, match="drop key"):
        arm.simulate(0.01, 0.1, resume=first, key="rest")
    with pytest.raises(ParameterError, match="belongs to another model"):
        mass.simulate(0.01, 0.1, resume=first)


def test_step_by_step_equals_one_run(arm):
    sim = arm.simulator()
    sim.reset(0.2, key="rest")
    for _ in range(10):
        sim.step(10)
    sim.excitation = 0.6
    sim.step(50)
    whole = arm.simulator()
    whole.reset(0.2, key="rest")
    whole.step(100)
    whole.excitation = 0.6
    whole.step(50)
    assert sim.time == pytest.approx(0.15) and sim.status == 0
    np.testing.assert_array_equal(sim.d.qpos, whole.d.qpos)
    np.testing.assert_array_equal(sim.state.l_ce, whole.state.l_ce)
    with pytest.raises(ParameterError, match="call reset"):
        arm.simulator().step(1)


# --- lever paths (GH2010's joint-angle lever functions) ---------------------------------------


def test_lever_paths_lengths_speeds_and_torque_against_finite_differences(arm):
    m = arm.mj_model
    j = m.joint("elbow").id
    n = arm.n_muscles
    paths = lever_paths(
        l_rest=arm.muscles.l_opt + arm.muscles.l_slack, muscle=np.array([0, 1]),
        qpos_adr=np.array([m.jnt_qposadr[j]] * 2), dof_adr=np.array([m.jnt_dofadr[j]] * 2),
        angle_offset=np.array([np.pi, np.pi]), angle_sign=np.array([-1.0, -1.0]),
        r0=np.array([0.05, 0.04]), rho=np.array([0.7, 0.5]),
        phi_max=np.array([2.4, 0.0]), phi_ref=np.array([2.9, 2.5]),
        has_max=np.array([True, False]), sign=np.array([1.0, -1.0]))
    sim = arm.simulator()
    sim.paths = paths
    sim.reset(0.0, qpos0=[0.2, 1.0], qvel0=[0.0, 0.7])
    from myotendon.mujoco.simulator import _sense_now, _speeds_now

    def lengths(q1):
        sim.d.qpos[1] = q1
        out, scratch = np.empty(n), np.empty(n)
        _sense_now(paths, sim.engine, 0.0, out, scratch)
        return out

    h = 1e-6
    dl_dq = (lengths(1.0 + h) - lengths(1.0 - h)) / (2 * h)
    lengths(1.0)
    v = np.empty(n)
    _speeds_now(paths, sim.engine, v)
    np.testing.assert_allclose(v[:2], dl_dq[:2] * 0.7, rtol=1e-8)
    assert np.all(v[2:] == 0.0)
    # the generalized force per newton: -s * lever * angle_sign, and d(length)/dq = rho times
    # the lever's virtual-work value (rho scales the length change only)
    phi = np.pi - 1.0
    lever = np.array([0.05 * np.cos(phi - 2.4), 0.04])
    np.testing.assert_allclose(dl_dq[:2], -np.array([0.7, -0.5]) * lever, rtol=1e-7)


@numba.njit
def _lever_torque_now(paths, engine, p, l_new, l_ce):
    for j in range(engine.qfrc_applied.shape[0]):
        engine.qfrc_applied[j] = 0.0
    return apply_tension(paths, engine, p, l_new, l_ce)


def test_the_forces_stage_reuses_a_lever_only_at_the_coordinate_it_was_computed_at(arm):
    m = arm.mj_model
    j = m.joint("elbow").id
    n = arm.n_muscles
    paths = lever_paths(
        l_rest=arm.muscles.l_opt + arm.muscles.l_slack, muscle=[0, 1],
        qpos_adr=[m.jnt_qposadr[j]] * 2, dof_adr=[m.jnt_dofadr[j]] * 2,
        angle_offset=[np.pi, np.pi], angle_sign=[-1.0, -1.0], r0=[0.05, 0.04], rho=[0.7, 0.5],
        phi_max=[2.4, 0.0], phi_ref=[2.9, 2.5], has_max=[True, False], sign=[1.0, -1.0])
    assert paths.sin_ref[0] == math.sin(2.9 - 2.4) and np.isnan(paths.trig[3]).all()
    sim = arm.simulator()
    sim.paths = paths
    sim.reset(0.0, qpos0=[0.2, 1.0], qvel0=[0.0, 0.0])
    from myotendon.mujoco.simulator import _sense_now

    p = arm.muscles.packed
    l_ce = arm.muscles.l_opt.copy()
    l_new = l_ce + arm.muscles.l_slack * 1.02            # every tendon stretched: a tension
    dof = m.jnt_dofadr[j]

    def torque(q, sense):
        sim.d.qpos[1] = q
        if sense:
            _sense_now(paths, sim.engine, 0.0, np.empty(n), np.empty(n))
        assert _lever_torque_now(paths, sim.engine, p, l_new, l_ce) == -1
        return sim.d.qfrc_applied[dof]

    fresh = torque(1.3, sense=True)
    assert np.all(paths.trig[3] == 1.3)
    stale = torque(0.6, sense=False)                   # the cache is of q = 1.3: not used
    assert np.all(paths.trig[3] == 1.3)
    assert stale == torque(0.6, sense=True) and stale != fresh
    f = paths.f_scratch[:2]
    levers = np.array([0.05 * np.cos(np.pi - 0.6 - 2.4), 0.04])
    assert stale == pytest.approx(np.sum(np.array([1.0, -1.0]) * f * levers), rel=1e-12)


def test_the_last_step_is_recorded_whatever_every_is():
    mass = mm.load_builtin("hanging_mass")
    res = mass.simulate(0.01, 0.3, every=3, moment_arms=False)
    assert res.t.tolist() == pytest.approx([0.0, 0.003, 0.006, 0.009, 0.010])
    every_step = mass.simulate(0.01, 0.3, moment_arms=False)
    assert np.array_equal(res.qpos[-1], every_step.qpos[-1])
    assert np.array_equal(res.muscles.l_ce[-1], every_step.muscles.l_ce[-1])
