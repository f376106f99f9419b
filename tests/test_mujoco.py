"""Tests of ``myotendon.mujoco``: loading, muscle tables, geometry at a pose, results, files."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import myotendon.mujoco as mm
from myotendon.errors import ParameterError
from myotendon.paths import find_crossing_segment, moment_arm, path_length
from myotendon.mujoco import _capi
from myotendon.mujoco.table import load_table, match_tendons, table_from_dict
from myotendon.trajectory import Trajectory

MASS_XML = """
<mujoco model="two_masses">
  <option timestep="0.001"/>
  {default}
  <worldbody>
    <site name="top_a" pos="0 0 1"/><site name="top_b" pos="0.5 0 1"/>
    <body name="a" pos="0 0 0.5"><joint name="za" type="slide" axis="0 0 1"/>
      <geom size="0.05" mass="20" contype="0" conaffinity="0"/><site name="hook_a" pos="0 0 0.05"/>
    </body>
    <body name="b" pos="0.5 0 0.5"><joint name="zb" type="slide" axis="0 0 1"/>
      <geom size="0.05" mass="20" contype="0" conaffinity="0"/><site name="hook_b" pos="0 0 0.05"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="ta"><site site="top_a"/><site site="hook_a"/></spatial>
    <spatial name="tb"><site site="top_b"/><site site="hook_b"/></spatial>
  </tendon>
  {actuator}
</mujoco>
"""

GAS = {"preset": "geyer_herr_2010:GAS"}


def _write(tmp_path: Path, text: str, name: str = "model.xml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _two(tmp_path: Path, default: str = "", actuator: str = "") -> Path:
    return _write(tmp_path, MASS_XML.format(default=default, actuator=actuator))


# --- the binding ---------------------------------------------------------------------------


def test_capi_binds_the_library_the_mujoco_package_loaded():
    assert _capi.mujoco is mujoco and Path(mujoco.__file__).parent == _capi.LIBRARY.parent
    if sys.platform.startswith("linux"):
        maps = Path("/proc/self/maps").read_text().splitlines()
        libs = {line.split()[-1] for line in maps if "libmujoco" in line}
        assert libs == {str(_capi.LIBRARY)}, libs


def test_runs_unset_mujocos_profiling_timer_and_put_it_back_with_the_same_numbers(monkeypatch):
    # the mujoco package sets mjcb_time when imported; a run unsets it and leaves it as it was
    from myotendon.mujoco import simulator

    before = _capi._MJCB_TIME.value
    with _capi.timer_off():
        assert _capi._MJCB_TIME.value is None
        with _capi.timer_off():
            assert _capi._MJCB_TIME.value is None
        assert _capi._MJCB_TIME.value is None
    assert _capi._MJCB_TIME.value == before
    calls = []

    def clock():
        calls.append(1)
        return 0.0

    model = mm.load_builtin("planar_arm")
    plain, timed = model.simulator(), model.simulator()
    mujoco.set_mjcb_time(clock)
    try:
        plain.reset(0.3)
        calls.clear()
        plain.step(200)
        assert not calls and _capi._MJCB_TIME.value is not None
        timed.reset(0.3)
        with monkeypatch.context() as mp:  # the same run with the timer left on
            mp.setattr(simulator, "timer_off", contextlib.nullcontext)
            timed.step(200)
        assert calls
    finally:
        mujoco.set_mjcb_time(None)
        _capi._MJCB_TIME.value = before
    assert np.array_equal(plain.d.qpos, timed.d.qpos) and np.array_equal(plain.d.qvel, timed.d.qvel)
    for a, b in zip(plain.state[:7], timed.state[:7]):
        assert np.array_equal(a, b)


# --- loading and tables --------------------------------------------------------------------


def test_load_adds_one_tension_actuator_per_muscle_and_leaves_the_file_alone(tmp_path):
    xml = _two(tmp_path)
    digest = hashlib.sha256(xml.read_bytes()).hexdigest()
    model = mm.load(xml, muscles={"muscle": [{"tendon": "ta", **GAS}, {"tendon": "tb", **GAS}]})
    m = model.mj_model
    assert hashlib.sha256(xml.read_bytes()).hexdigest() == digest
    assert model.names == ("ta", "tb") and m.nu == 2
    for i, t in zip(model.actuator_ids, model.tendon_ids):
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON and m.actuator_trnid[i, 0] == t
        assert m.actuator_gainprm[i, 0] == 1.0 and not np.any(m.actuator_biasprm[i])
        assert m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
        assert not m.actuator_ctrllimited[i] and not m.actuator_forcelimited[i]


def test_default_classes_of_the_file_do_not_leak_into_the_added_actuators(tmp_path):
    default = ('<default><general ctrllimited="true" ctrlrange="0 1" gainprm="5" '
               'biasprm="1 2 3" forcelimited="true" forcerange="-1 1"/></default>')
    model = mm.load(_two(tmp_path, default=default),
                    muscles={"muscle": [{"tendon": "ta", **GAS}, {"tendon": "tb", **GAS}]})
    m = model.mj_model
    assert not m.actuator_ctrllimited.any() and not m.actuator_forcelimited.any()
    assert np.all(m.actuator_gainprm[:, 0] == 1.0) and not m.actuator_biasprm.any()


def test_table_presets_shape_and_overrides_take_precedence_in_order():
    t = table_from_dict({"shape": {"v_max": 10.0, "tau": 0.02},
                         "muscle": [{"tendon": "x", "name": "X", "preset": "geyer_herr_2010:VAS",
                                     "tau": 0.03},
                                    {"tendon": "y", "f_max": 100.0, "l_opt": 0.1,
                                     "l_slack": 0.2}]})
    assert t.tendons == ("x", "y") and t.muscles.names == ("X", "y")
    assert t.muscles["X"].f_max == 6000.0 and t.muscles["X"].v_max == 10.0
    assert t.muscles["X"].tau == 0.03 and t.muscles["y"].tau == 0.02


@pytest.mark.parametrize("doc, match", [
    ({"muscle": [{"tendon": "x", "preset": "nope:GAS"}]}, "unknown preset set 'nope'"),
    ({"muscle": [{"tendon": "x", "preset": "geyer_herr_2010:GSA"}]},
     "has no muscle 'GSA'.*did you mean 'GAS'"),
    ({"muscle": [{"tendon": "x", "preset": "GAS"}]}, "preset must be 'set:muscle'"),
    ({"muscle": [{"tendon": "x", "f_max": 1.0}]}, r"muscle #1 \(tendon 'x'\): is missing"),
    ({"muscle": [{"tendon": "x", **GAS, "f_max": -1.0}]}, "f_max must be in"),
    ({"muscle": [{"tendon": "x", **GAS, "fmax": 1.0}]}, r"unknown field\(s\) \['fmax'\]"),
    ({"muscle": [{"tendon": "x", **GAS}, {"tendon": "x", **GAS}]}, "already has a muscle"),
    ({"muscle": [{**GAS}]}, "tendon must be the name of a tendon"),
    ({"muscle": []}, r"needs at least one \[\[muscle\]\]"),
    ({"muscles": [{"tendon": "x", **GAS}]}, r"unknown top-level key\(s\) \['muscles'\]"),
    ({"shapes": {"tau": 0.02}, "muscle": [{"tendon": "x", **GAS}]},
     r"unknown top-level key\(s\) \['shapes'\]; allowed: .* \(did you mean 'shape' for 'shapes'\?\)"),
    ({"muscle": [{"tendon": "x", **GAS, "fmax": 1.0}]}, r"did you mean 'f_max' for 'fmax'\?"),
    ({"muscle": [{"tendon": "x", **GAS, "f_max": "624.3"}]},
     r"t.toml: muscle #1 \(tendon 'x'\): f_max must be a number, got '624.3' \(a string; write the number without quotes\)"),
    ({"shape": {"v_max": "10"}, "muscle": [{"tendon": "x", **GAS}]},
     r"t.toml: \[shape\]: v_max must be a number, got '10'"),
])
def test_table_errors_name_the_muscle_and_the_problem(doc, match):
    with pytest.raises(ParameterError, match=match):
        table_from_dict(doc, "t.toml")


def test_a_muscle_whose_tendon_the_model_lacks_is_an_error_naming_it(tmp_path):
    doc = {"muscle": [{"tendon": "ta", **GAS}, {"tendon": "tc", **GAS}]}
    with pytest.raises(ParameterError, match="muscle 'tc' pulls on tendon 'tc', which .* does "
                                             "not have; its tendons: ta, tb"):
        mm.load(_two(tmp_path), muscles=doc)


def test_a_tendon_without_muscle_is_an_error_naming_it_unless_ignored(tmp_path):
    with pytest.raises(ParameterError, match="tendon 'tb' has no muscle in"):
        mm.load(_two(tmp_path), muscles={"muscle": [{"tendon": "ta", **GAS}]})
    model = mm.load(_two(tmp_path), muscles={"ignore_tendons": ["tb"],
                                             "muscle": [{"tendon": "ta", **GAS}]})
    assert model.tendons == ("ta",) and model.mj_model.nu == 1


def test_ignoring_a_tendon_the_model_lacks_is_an_error():
    table = table_from_dict({"ignore_tendons": ["zz"], "muscle": [{"tendon": "a", **GAS}]})
    with pytest.raises(ParameterError, match="ignore_tendons names tendon 'zz'"):
        match_tendons(table, ["a"], "m.xml")


def test_load_refuses_rk4_files_it_cannot_parse_and_name_collisions(tmp_path):
    doc = {"muscle": [{"tendon": "ta", **GAS}, {"tendon": "tb", **GAS}]}
    rk4 = MASS_XML.format(default="", actuator="").replace(
        '<option timestep="0.001"/>', '<option timestep="0.001" integrator="RK4"/>')
    with pytest.raises(ParameterError, match="cannot split RK4"):
        mm.load(_write(tmp_path, rk4, "rk4.xml"), muscles=doc)
    with pytest.raises(ParameterError, match="MuJoCo cannot parse it"):
        mm.load(_write(tmp_path, "<mujoco><worldbody>", "broken.xml"), muscles=doc)
    with pytest.raises(ParameterError, match="no such file"):
        mm.load(tmp_path / "missing.xml", muscles=doc)
    clash = '<actuator><motor name="myotendon_ta" joint="za"/></actuator>'
    with pytest.raises(ParameterError, match="already has an actuator named 'myotendon_ta'"):
        mm.load(_two(tmp_path, actuator=clash), muscles=doc)


def test_load_table_errors_name_the_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot read muscle table"):
        load_table(tmp_path / "none.toml")
    latin = tmp_path / "latin.toml"
    latin.write_bytes('[[muscle]]\ntendon = "bíceps"\n'.encode("latin-1"))
    with pytest.raises(ParameterError, match=f"{latin}: not a UTF-8 text file \\(muscle table\\)"):
        load_table(latin)
    bad = _write(tmp_path, "[[muscle]\n", "bad.toml")
    with pytest.raises(ParameterError, match="bad.toml: not valid TOML"):
        load_table(bad)


def test_shipped_tables_load_with_their_models():
    for name in mm.BUILTIN:
        model = mm.load_builtin(name)
        assert len(model.names) >= 1 and model.names == model.tendons


# --- geometry at a pose --------------------------------------------------------------------


def test_arm_has_the_muscles_the_issue_asks_for(arm):
    assert {"BIClong", "BICshort", "BRA", "TRIlong", "TRIlat", "DELTant", "DELTpost"} <= set(
        arm.names)
    assert arm.joint_names == ("shoulder", "elbow") and arm.dof_names == arm.joint_names


def test_moment_arm_signs_and_shapes(arm, mass):
    r = arm.moment_arms([0.5, 1.2])
    assert r.shape == (arm.n_muscles, arm.n_dof) == (7, 2)
    sh, el = 0, 1
    i = {n: arm.names.index(n) for n in arm.names}
    assert r[i["DELTant"], sh] > 0.01 and r[i["DELTpost"], sh] < -0.01  # flexor, extensor
    assert r[i["BIClong"], el] > 0.02 and r[i["BRA"], el] > 0.01
    assert r[i["TRIlong"], el] < -0.01 and r[i["TRIlat"], el] < -0.01
    assert abs(r[i["BRA"], sh]) < 1e-12 and abs(r[i["DELTant"], el]) < 1e-12
    assert mass.moment_arms().tolist() == [[1.0]]  # tension lifts the mass (+z)
    poses = np.array([[0.0, 0.0], [0.5, 1.2], [1.0, 2.0]])
    assert arm.moment_arms(poses).shape == (3, 7, 2) and arm.lengths(poses).shape == (3, 7)


def test_arm_moment_arms_keep_their_anatomical_sign_over_the_joint_ranges(arm):
    sign = {"DELTant": (1, 0), "DELTpost": (-1, 0), "BIClong": (1, 1), "BICshort": (1, 1),
            "BRA": (0, 1), "TRIlong": (-1, -1), "TRIlat": (0, -1)}
    lo, hi = arm.mj_model.jnt_range[:, 0], arm.mj_model.jnt_range[:, 1]
    grid = np.array([[s, e] for s in np.linspace(lo[0], hi[0], 12)
                     for e in np.linspace(lo[1], hi[1], 12)])
    r = arm.moment_arms(grid)
    for i, name in enumerate(arm.names):
        for j in range(2):
            if sign[name][j]:
                assert np.all(np.sign(r[:, i, j]) == sign[name][j]), (name, j)


def test_arm_paths_are_continuous_past_the_joint_ranges_by_the_soft_limits_overshoot(arm):
    # a soft limit lets a fast arm pass its range by a few hundredths of a radian; the
    # posterior deltoid's path jumps by 3 cm at a shoulder angle of 1.6095 rad, so the range
    # must end short of that by more than the overshoot
    m = arm.mj_model
    d = mujoco.MjData(m)
    (s_lo, s_hi), (e_lo, e_hi) = m.jnt_range
    step = 5e-4
    for e in np.linspace(e_lo - 0.05, e_hi + 0.05, 7):
        lengths = []
        for s in np.arange(s_lo - 0.05, s_hi + 0.05, step):
            d.qpos[:] = [s, e]
            mujoco.mj_fwdPosition(m, d)
            lengths.append(d.ten_length.copy())
        # a smooth path changes by (moment arm <= 5 cm) x step per step
        assert np.abs(np.diff(lengths, axis=0)).max() < 0.05 * step * 1.5, e


@pytest.mark.parametrize("pose", [[0.5, 1.2], [0.1, 0.4], [1.2, 2.0], [-0.4, 0.9]])
def test_moment_arms_equal_minus_dl_dq_by_central_differences(arm, pose):
    h = 1e-6
    r = arm.moment_arms(pose)
    for j in range(arm.n_dof):
        up, down = np.array(pose, float), np.array(pose, float)
        up[j] += h
        down[j] -= h
        fd = -(arm.lengths(up) - arm.lengths(down)) / (2 * h)
        np.testing.assert_allclose(r[:, j], fd, atol=1e-6)


def test_via_point_muscle_agrees_with_the_geometry_module(arm):
    # the brachialis runs through sites only: myotendon.paths must give MuJoCo's length
    # and moment arm (the wrapping muscles are checked against finite differences above)
    m = arm.mj_model
    d = mujoco.MjData(m)
    t = arm.tendon_ids[arm.names.index("BRA")]
    adr, num = m.tendon_adr[t], m.tendon_num[t]
    sites = m.wrap_objid[adr:adr + num]
    elbow = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "elbow")
    for pose in ([0.0, 0.0], [0.5, 1.2], [1.0, 2.4]):
        d.qpos[:] = pose
        mujoco.mj_fwdPosition(m, d)
        points = d.site_xpos[sites]
        c = find_crossing_segment(m.site_bodyid[sites], m.jnt_bodyid[elbow], m.body_parentid)
        assert abs(path_length(points) - arm.lengths(pose)[arm.names.index("BRA")]) < 1e-12
        ours = moment_arm(points, d.xanchor[elbow], c, d.xaxis[elbow])
        assert abs(ours - arm.moment_arms(pose)[arm.names.index("BRA"), 1]) < 1e-9


def test_pose_errors(arm):
    with pytest.raises(ParameterError, match=r"qpos must have shape \(2,\)"):
        arm.lengths([0.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match="qpos must be finite"):
        arm.moment_arms([np.nan, 0.0])


# --- results and files ---------------------------------------------------------------------


def test_result_shapes_and_names(arm):
    res = arm.simulate(0.05, 0.1, key="rest")
    n = 51
    assert res.t.shape == (n,) and res.qpos.shape == (n, 2) and res.qvel.shape == (n, 2)
    assert res.joint_names == ("shoulder", "elbow")
    assert isinstance(res.muscles, Trajectory) and res.muscles.f_se.shape == (n, 7)
    assert res.moment_arms.shape == (n, 7, 2) and res.tendon_length.shape == (n, 7)
    np.testing.assert_array_equal(res.joint("elbow")["qpos"], res.qpos[:, 1])
    np.testing.assert_allclose(res.qpos[0], [0.27, 1.0])
    np.testing.assert_array_equal(res.moment_arms[0], arm.moment_arms([0.27, 1.0]))
    np.testing.assert_array_equal(res.moment_arm("BRA", "elbow"), res.moment_arms[:, 4, 1])
    sparse = arm.simulate(0.05, 0.1, every=10, moment_arms=False)
    assert sparse.t.tolist() == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    assert sparse.moment_arms is None
    with pytest.raises(KeyError, match="unknown joint 'knee'"):
        res.joint("knee")


def test_all_muscles_start_in_static_equilibrium_at_the_initial_pose(arm):
    res = arm.simulate(0.01, 0.2, qpos0=[0.4, 1.1])
    from myotendon.mtu import equilibrium

    l0 = arm.lengths([0.4, 1.1])
    np.testing.assert_array_equal(res.muscles.l_mtu[0], l0)
    np.testing.assert_array_equal(res.muscles.l_ce[0], equilibrium(arm.muscles, l0, 0.2))
    assert np.all(res.muscles.v_ce[0] == 0.0) and np.all(res.muscles.a[0] == 0.2)


def test_files_csv_and_sto(arm, tmp_path):
    res = arm.simulate(0.02, 0.1)
    csv_files = res.to_csv(tmp_path)
    sto_files = res.to_sto(tmp_path)
    assert [p.name for p in csv_files] == ["joints.csv", "joints.json", "muscles.csv", "muscles.json",
                                           "moment_arms.csv", "moment_arms.json"]
    assert all(p.exists() for p in csv_files)
    assert [p.name for p in sto_files] == ["joints.sto", "muscles.sto", "moment_arms.sto"]
    back = Trajectory.from_csv(tmp_path / "muscles.csv")
    np.testing.assert_array_equal(back.f_se, res.muscles.f_se)
    joints = np.loadtxt(tmp_path / "joints.csv", delimiter=",", skiprows=1)   # a plain table
    np.testing.assert_array_equal(joints[:, 1:3], res.qpos)
    assert json.loads((tmp_path / "joints.json").read_text())["dt"] == res.meta["dt"]
    header = (tmp_path / "joints.sto").read_text().splitlines()
    assert "endheader" in header and header[header.index("endheader") + 1].split("\t")[1] == \
        "/jointset/shoulder/shoulder/value"
    arms_header = (tmp_path / "moment_arms.csv").read_text().splitlines()[0].split(",")
    assert "BRA@elbow" in arms_header and "BRA@shoulder" not in arms_header


def test_joint_names_that_would_break_the_file_headers_are_refused_before_writing(tmp_path):
    xml = _two(tmp_path).read_text().replace('joint name="za"', 'joint name="z&#9;a"')
    model = mm.load(_write(tmp_path, xml, "tab.xml"), muscles={"muscle": [{"tendon": "ta", **GAS},
                                                                         {"tendon": "tb", **GAS}]})
    res = model.simulate(0.002, 0.1)
    out = tmp_path / "out"
    for writer in (res.to_csv, res.to_sto):
        with pytest.raises(ParameterError, match=r"joint name in .*tab.xml \(it heads a CSV and .sto column\) must "
                                                 r"be .*, got 'z\\ta' \(it contains a tab\)"):
            writer(out)
    assert not out.exists()


def test_tendon_names_that_would_break_the_file_headers_are_refused_at_load(tmp_path):
    xml = _two(tmp_path).read_text().replace('spatial name="ta"', 'spatial name="t,a"')
    with pytest.raises(ParameterError, match=r"muscle #1 \(tendon 't,a'\): muscle name must be .*\(it contains a comma\)"):
        mm.load(_write(tmp_path, xml, "comma.xml"), muscles={"muscle": [{"tendon": "t,a", **GAS},
                                                                        {"tendon": "tb", **GAS}]})


@pytest.mark.parametrize("kwargs, match", [
    ({"duration": -1.0}, "duration must be finite and > 0"),
    ({"dt": 0.0}, "dt must be finite and > 0"),
    ({"method": "reference"}, "method must be one of"),
    ({"loop": "cuda"}, "loop must be one of"),
    ({"every": 0}, "every must be an integer >= 1"),
    ({"excitation": np.zeros(3)}, r"excitation must have shape \(7,\)"),
    ({"excitation": np.nan}, "excitation must be finite"),
    ({"qpos0": [0.0]}, r"qpos0 must have shape \(2,\)"),
    ({"key": "nope"}, "key must be a keyframe of the model"),
    ({"a0": 2.0}, r"a0 must be in \[0, 1\]"),
])
def test_simulate_argument_errors(arm, kwargs, match):
    args = {"duration": 0.01, "excitation": 0.1, **kwargs}
    with pytest.raises(ParameterError, match=match):
        arm.simulate(args.pop("duration"), args.pop("excitation"), **args)


def test_dt_changes_only_the_simulation_copy(mass):
    res = mass.simulate(0.01, 0.3, dt=0.0005)
    assert res.meta["dt"] == 0.0005 and len(res.t) == 21
    assert mass.mj_model.opt.timestep == 0.001


def test_import_mujoco_inside_the_package_is_the_real_mujoco():
    import myotendon.mujoco.model as model_module

    assert model_module.mujoco is mujoco and hasattr(model_module.mujoco, "MjSpec")
    assert os.path.basename(os.path.dirname(mujoco.__file__)) == "mujoco"
    assert not math.isnan(float(mujoco.__version__.split(".")[0]))


def test_preset_overrides_move_the_derived_defaults_along():
    from myotendon.mujoco.table import table_from_dict

    doc = {"muscle": [{"tendon": "t", "preset": "geyer_herr_2010:GAS", "tau": 0.02, "w": 0.4}]}
    gas = table_from_dict(doc).muscles["t"]
    assert gas.tau_deact == 0.02 and gas.eps_pe == 0.4 and gas.eps_be == 0.2
