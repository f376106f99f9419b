"""Loading models three ways and converting MuJoCo muscles into ours (issue #12)."""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np
import pytest

import myotendon.interop as mi
import myotendon.mujoco as mm
from myotendon.errors import ConversionWarning, ParameterError
from myotendon.interop.fidelity import conversion_fidelity, mujoco_tension
from myotendon.interop.mjmuscles import EPS_REF, FALLBACK_SLACK_FRACTION, mujoco_force_length
from myotendon.mujoco.table import load_table

EXAMPLE = mi.mujoco_example()


def spec_of(path=EXAMPLE) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(path))


# --- 1. load: a path, an MjSpec, a built-in name ----------------------------------------------


def test_load_accepts_path_spec_and_builtin_name_alike():
    xml, table = mm.builtin_paths("planar_arm")
    by_path = mm.load(xml, table)
    by_name = mm.load("planar_arm")
    spec = spec_of(xml)
    by_spec = mm.load(spec, table)
    q = np.array([0.3, 1.1])
    assert by_path.names == by_name.names == by_spec.names
    np.testing.assert_array_equal(by_path.lengths(q), by_name.lengths(q))
    np.testing.assert_array_equal(by_path.lengths(q), by_spec.lengths(q))
    assert len(spec.actuators) == 0  # the caller's spec is not changed


def test_load_refuses_unknown_model_and_missing_table():
    with pytest.raises(ParameterError, match="nor a built-in model"):
        mm.load("no_such_model")
    with pytest.raises(ParameterError, match="needs a muscle table"):
        mm.load(EXAMPLE)
    with pytest.raises(ParameterError, match="an MJCF path, a mujoco.MjSpec"):
        mm.load(42, {})
    with pytest.raises(ParameterError, match="myotendon.interop.load"):
        mm.load(EXAMPLE, "convert")


def test_load_never_doubles_an_actuator_on_a_muscle_tendon(tmp_path):
    conv = mi.convert(EXAMPLE)
    table = conv.write_table(tmp_path / "t.toml")
    with pytest.raises(ParameterError) as e:
        mm.load(EXAMPLE, table)
    for name in ("BIC", "TRI", "BRA", "ANC"):
        assert f"tendon {name!r}: {name}" in str(e.value)
    model = mm.load(EXAMPLE, table, existing="replace")
    names = [model.mj_model.actuator(i).name for i in range(model.mj_model.nu)]
    assert names == [f"myotendon_{n}" for n in ("BIC", "TRI", "BRA", "ANC")]


# --- 2. conversion --------------------------------------------------------------------------


def test_conversion_rule_from_mujoco_parameters():
    conv = mi.convert(EXAMPLE)
    m = mujoco.MjModel.from_xml_path(str(EXAMPLE))
    by = {c.name: c for c in conv.muscles}
    for name in ("BIC", "TRI", "BRA"):
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        g, (l0, l1) = m.actuator_gainprm[i], m.actuator_lengthrange[i]
        L0 = (l1 - l0) / (g[1] - g[0])
        p = by[name].params
        assert not by[name].fallback and by[name].notes == ()
        assert p["l_opt"] == pytest.approx(L0, rel=1e-12)
        assert p["l_slack"] == pytest.approx((l0 - g[0] * L0) / (1 + EPS_REF), rel=1e-12)
        assert p["v_max"] == g[6] and p["n"] == g[8]
        assert (p["tau"], p["tau_deact"]) == tuple(m.actuator_dynprm[i, :2])
        # MuJoCo's passive force is quadratic up to b = (1 + lmax) / 2: ours is the same there
        b = 0.5 * (1 + g[5])
        assert ((b - 1) / p["eps_pe"]) ** 2 == pytest.approx(0.5 * g[7], rel=1e-12)
    assert by["BIC"].params["f_max"] == 600.0
    tri = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "TRI")
    assert by["TRI"].mujoco["force"] == -1.0  # automatic: F0 = scale / acc0
    assert by["TRI"].params["f_max"] == pytest.approx(400.0 / m.actuator_acc0[tri], rel=1e-12)
    assert by["BRA"].params["f_max"] == 900.0  # a <general> actuator of muscle type


def test_negative_tendon_slack_uses_the_fallback_and_says_why():
    conv = mi.convert(EXAMPLE)
    anc = next(c for c in conv.muscles if c.name == "ANC")
    assert anc.mujoco["LT"] < 0 and anc.fallback
    (l0, l1), (r0, r1) = anc.mujoco["lengthrange"], anc.mujoco["range"]
    assert anc.params["l_slack"] == pytest.approx(FALLBACK_SLACK_FRACTION * l0)
    mid = (0.5 * (l0 + l1) - anc.params["l_slack"] * (1 + EPS_REF)) / anc.params["l_opt"]
    assert mid == pytest.approx(0.5 * (r0 + r1))
    assert "is not positive" in anc.notes[0] and "ANC (tendon ANC) [fallback]" in conv.report()
    with pytest.warns(ConversionWarning, match="1 of 4 .*: ANC"):
        mi.load(EXAMPLE)


def test_converted_model_replaces_mujoco_muscles_and_leaves_the_ligament():
    with pytest.warns(ConversionWarning):
        model = mi.load(EXAMPLE)
    m = model.mj_model
    assert m.nu == 4 and all(not mi.is_muscle(m, i) for i in range(m.nu))
    assert model.conversion.passive == {"ligament": "no actuator (stiffness 5)"}
    lig = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "ligament")
    assert m.tendon_stiffness[lig] == 5.0  # left as it was
    # the same geometry as MuJoCo's own model
    orig = mujoco.MjModel.from_xml_path(str(EXAMPLE))
    d0, d1 = mujoco.MjData(orig), mujoco.MjData(m)
    for q in (0.0, 0.7, 2.0):
        d0.qpos[0] = d1.qpos[0] = q
        mujoco.mj_fwdPosition(orig, d0)
        mujoco.mj_fwdPosition(m, d1)
        np.testing.assert_array_equal(d0.ten_length, d1.ten_length)
    # at rest and zero excitation, the converted muscles pull only passively
    result = model.simulate(0.05, excitation=0.0, key=None)
    assert result.success and np.all(result.muscles.f_se >= 0.0)


def test_other_actuators_on_a_muscle_tendon_are_refused_or_replaced():
    spec = spec_of()
    motor = spec.add_actuator()
    motor.name, motor.target = "helper", "BIC"
    motor.trntype = mujoco.mjtTrn.mjTRN_TENDON
    with pytest.raises(ParameterError, match="BIC: helper"):
        mi.convert(spec)
    conv = mi.convert(spec, existing="replace")
    assert "helper" in conv.removed and len(spec.actuators) == 5  # caller's spec unchanged
    assert len(conv.spec.actuators) == 0


def test_two_muscles_on_one_tendon_are_refused():
    spec = spec_of()
    extra = spec.add_actuator()
    extra.name, extra.target, extra.trntype = "BIC2", "BIC", mujoco.mjtTrn.mjTRN_TENDON
    bic = spec.actuators[0]
    extra.dyntype, extra.gaintype, extra.biastype = bic.dyntype, bic.gaintype, bic.biastype
    extra.gainprm, extra.biasprm, extra.dynprm = bic.gainprm, bic.biasprm, bic.dynprm
    with pytest.raises(ParameterError, match="more than one MuJoCo muscle: BIC: BIC, BIC2"):
        mi.convert(spec)


def test_a_model_without_muscles_is_refused():
    with pytest.raises(ParameterError, match="has no MuJoCo muscle actuator"):
        mi.convert("planar_arm")


def test_written_table_loads_back_to_the_same_muscles(tmp_path):
    conv = mi.convert(EXAMPLE)
    path = conv.write_table(tmp_path / "muscles.toml")
    text = path.read_text()
    assert "# fallback: MuJoCo's tendon length" in text and 'ignore_tendons = ["ligament"]' in text
    table = load_table(path)
    assert table.tendons == ("BIC", "TRI", "BRA", "ANC")
    assert table.ignore_tendons == ("ligament",)
    for c in conv.muscles:
        for key, value in c.params.items():
            assert getattr(table.muscles[c.name], key) == value  # repr round-trips floats


# --- 3. fidelity ------------------------------------------------------------------------------


def test_mujoco_tension_is_mujocos_actuator_force():
    m = mujoco.MjModel.from_xml_path(str(EXAMPLE))
    d = mujoco.MjData(m)
    d.qpos[0] = 1.0
    d.act[:] = 1.0
    mujoco.mj_forward(m, d)
    for i in range(m.nu):
        t = mujoco_tension(m.actuator_gainprm[i, :9], m.actuator_lengthrange[i],
                           m.actuator_acc0[i], d.actuator_length[i], 1.0)
        # at rest (qvel = 0) the actuator force is the static one
        assert t == pytest.approx(-d.actuator_force[i], rel=1e-9)


def test_fidelity_active_and_passive_within_bounds_for_the_example():
    fid = conversion_fidelity(mi.convert(EXAMPLE), n=31)
    assert fid.no_solution.sum() == 0
    # direct rule: a few % of F_max; the fallback muscle does worse, and is flagged
    assert np.all(fid.rms_active[:3] < 0.05) and np.all(fid.max_active[:3] < 0.08)
    assert np.all(fid.max_passive < 0.05)
    assert fid.fallback == (False, False, False, True)
    # at the optimum both are at F_max
    assert np.all(np.nanmax(fid.active_ours, axis=0) / fid.f_max == pytest.approx(1.0, abs=0.03))


def test_fitted_width_follows_mujocos_curve():
    prm = np.array([0.75, 1.05, 1.0, 200.0, 0.5, 1.6, 1.5, 1.3, 1.2])
    from myotendon.curves import force_length
    from myotendon.interop.mjmuscles import fit_width
    w, at_bound = fit_width(prm)
    x = np.linspace(0.75, 1.05, 41)
    err = np.abs(force_length(x, w=w) - mujoco_force_length(prm, x))
    assert not at_bound and err.max() < 0.05
    for w_other in (0.8 * w, 1.2 * w):
        assert np.sum(err ** 2) < np.sum((force_length(x, w=w_other)
                                          - mujoco_force_length(prm, x)) ** 2)


# --- myo-sim's models, when installed -------------------------------------------------------


def _myo_sim():
    try:
        import myo_sim
    except ImportError:
        pytest.skip("myo-sim is not installed (pip install --no-deps myo-sim: its MuJoCo pin "
                    "<4 would downgrade MuJoCo)")
    return myo_sim


@pytest.mark.myo_sim
@pytest.mark.parametrize("name, n_muscles, fallbacks", [("myoelbow", 6, []),
                                                        ("myolegs", 80, ["glmax3_r", "glmax3_l"])])
def test_myo_sim_models_convert(name, n_muscles, fallbacks):
    myo_sim = _myo_sim()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = myo_sim.load_spec(name)
        model = mi.load(spec)
    conv = model.conversion
    assert model.n_muscles == n_muscles == len(conv.muscles)
    assert [c.name for c in conv.muscles if c.fallback] == fallbacks
    m = model.mj_model
    assert all(not mi.is_muscle(m, i) for i in range(m.nu))
    q = m.qpos0.copy()
    assert np.all(np.isfinite(model.lengths(q)))
    fid = conversion_fidelity(conv, n=9)
    assert np.all(np.isfinite(fid.rms_active)) and fid.no_solution.sum() == 0
    assert math.isfinite(float(np.median(fid.rms_active)))


@pytest.mark.myo_sim
def test_myo_sim_elbow_runs_in_the_coupled_loop():
    # the compiled loop on the MuJoCo release in use (make test-mujoco3 runs this on 3.x):
    # the converted flexors, fully excited, flex the elbow far beyond where it settles unexcited
    myo_sim = _myo_sim()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = mi.load(myo_sim.load_spec("myoelbow"))
    flexors = [i for i, n in enumerate(model.names) if n.startswith(("BIC", "BRA"))]
    assert len(flexors) == 3
    angle = []
    for u in (0.0, 1.0):
        excitation = np.zeros(model.n_muscles)
        excitation[flexors] = u
        res = model.simulate(0.3, excitation)
        assert res.status == 0, res.message
        assert np.all(np.isfinite(res.qpos)) and np.all(res.muscles.f_se >= 0)
        angle.append(float(res.qpos[-1, 0]))
    assert angle[1] > angle[0] + 1.0


# --- 4. equilibrium start: slack muscles and why ------------------------------------------------


def test_equilibrium_start_reports_slack_muscles_and_why():
    arm = mm.load("planar_arm")
    # a path far shorter than the tendon: slack whatever the activation
    table = load_table(mm.builtin_paths("planar_arm")[1])
    l_mtu = arm.lengths()
    long_tendon = {"muscle": [{"tendon": t, "name": n, "f_max": 500.0, "l_opt": 0.1,
                               "l_slack": (float(l_mtu[k]) if n == "BRA" else 0.05), "v_max": 10.0}
                              for k, (n, t) in enumerate(zip(table.muscles.names, table.tendons))]}
    model = mm.load("planar_arm", long_tendon)
    sim = model.simulator()
    sim.reset(excitation=0.5)
    assert list(sim.slack_at_start) == ["BRA"]
    assert "shorter than l_slack" in sim.slack_at_start["BRA"]
    result = model.simulate(0.002, excitation=0.5)
    assert result.meta["slack_at_start"] == sim.slack_at_start
    # at zero activation a muscle whose fibre is not stretched beyond l_opt is slack too
    sim.reset(excitation=0.0)
    slack = sim.slack_at_start
    from myotendon.mtu import mtu_forces
    st = sim.state
    f_se = mtu_forces(model.muscles, st.l_mtu, st.l_ce, 0.0, st.a)["f_se"]
    assert set(slack) == {n for n, f in zip(model.names, f_se) if f == 0.0}
    assert "BRA" in slack and all("inactive (a = 0)" in slack[n] for n in slack if n != "BRA")
