"""OpenSim .osim import: MJCF + muscle table, paths against OpenSim's own (issue #12)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from myotendon.errors import ParameterError

osim = pytest.importorskip("opensim", reason="OpenSim's Python package is not installed "
                                              "(pip install opensim)")
from myotendon.interop.osim import import_osim, path_fidelity  # noqa: E402

MODELS = Path(__file__).resolve().parent / "data" / "opensim"
"""The OpenSim test models (credits: CREDITS.md there)."""


def model_file(name: str) -> Path:
    return MODELS / f"{name}.osim"


@pytest.fixture(scope="module")
def arm26():
    imp = import_osim(model_file("arm26"))
    return imp, path_fidelity(imp, n=9)


@pytest.fixture(scope="module")
def leg():
    imp = import_osim(model_file("leg6dof9musc"))
    return imp, path_fidelity(imp, n=9)


def _by_name(fid):
    return {n: i for i, n in enumerate(fid.names)}


def test_arm26_paths_match_opensim(arm26):
    imp, fid = arm26
    i = _by_name(fid)
    assert fid.names == ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    # no wrapping: within 1 mm (here to round-off)
    assert not fid.wraps[i["BICshort"]]
    assert fid.max_length_mm[i["BICshort"]] < 1.0 and fid.max_arm_mm[i["BICshort"]] < 1.0
    # wrapping over the elbow cylinder: within the 3 mm goal
    for name in ("TRIlat", "TRImed", "BRA"):
        assert fid.wraps[i[name]] and fid.max_length_mm[i[name]] < 3.0
    # the ellipsoid wraps approximated by spheres in the tendons, reported; those two muscles
    # run on function paths fitted to OpenSim's (tests/test_osim_function_paths.py)
    assert any("sphere" in n for n in imp.notes["BIClong"])
    assert any("dropped" in n for n in imp.notes["TRIlong"])
    assert fid.kinds == ("function", "tendon", "tendon", "function", "tendon", "tendon")
    assert all(fid.max_length_mm < 3.0)
    assert np.all(np.isfinite(fid.max_length_mm)) and fid.n_poses == 2 * 3 * 9


def test_arm26_muscle_parameters_and_pennation(arm26):
    imp, _ = arm26
    model = imp.osim_model
    for m in imp.muscles:
        mu = model.getMuscles().get(m["name"])
        c = np.cos(mu.getPennationAngleAtOptimalFiberLength())
        assert m["f_max"] == pytest.approx(mu.getMaxIsometricForce() * c)
        assert m["l_opt"] == pytest.approx(mu.getOptimalFiberLength() * c)
        assert m["l_slack"] == mu.getTendonSlackLength()
        assert m["v_max"] == mu.getMaxContractionVelocity()
        assert m["eps_ref"] == osim.Thelen2003Muscle.safeDownCast(mu).get_FmaxTendonStrain()


def test_leg_coupled_knee_and_fixed_paths(leg):
    imp, fid = leg
    m = mujoco.MjModel.from_xml_string(imp.xml)
    assert m.neq == 5  # knee translations, patella rotation and translations
    assert "knee_angle_pat_r" in imp.couplers
    i = _by_name(fid)
    for name in ("bifemlh_r", "bifemsh_r", "glut_max2_r", "soleus_r", "tib_ant_r"):
        assert fid.max_length_mm[i[name]] < 1.0 and fid.max_arm_mm[i[name]] < 1.0
    # conditional and moving points: approximations in the tendons, reported per muscle; the
    # muscles with them run on function paths, within 1 mm of OpenSim's
    assert any("moving point" in n for n in imp.notes["rect_fem_r"])
    assert any("conditional point" in n for n in imp.notes["med_gas_r"])
    assert any("function path" in n for n in imp.notes["med_gas_r"])
    assert np.all(fid.max_length_mm < 1.0) and np.all(fid.max_arm_mm < 1.0)
    # the coupled joints follow OpenSim's functions through MuJoCo's equality constraints
    # (residuals within the quartic fit's reported error: 0.3 mm, 0.022 rad for the patella)
    d = mujoco.MjData(m)
    kinds = [m.jnt_type[m.eq_obj1id[k]] for k in range(m.neq)]
    for q in (-2.0, -1.2, -0.3, 0.1):
        pose = dict(imp.defaults)
        pose["knee_angle_r"] = q
        d.qpos[:] = imp.qpos(pose)
        mujoco.mj_forward(m, d)
        assert list(d.efc_type[:m.neq]) == [mujoco.mjtConstraint.mjCNSTR_EQUALITY] * m.neq
        for k, kind in enumerate(kinds):
            bound = 0.025 if kind == mujoco.mjtJoint.mjJNT_HINGE else 4e-4
            assert abs(d.efc_pos[k]) < bound


def test_shipped_arm26_is_the_import(arm26):
    from myotendon.mujoco.model import builtin_paths
    import myotendon.mujoco as mm
    imp, _ = arm26
    xml, table = builtin_paths("arm26")
    assert xml.read_text().split("-->", 1)[1] == imp.xml.split("-->", 1)[1]
    model = mm.load("arm26")
    assert model.names == tuple(m["name"] for m in imp.muscles)
    # with the function paths of the muscles its tendons cannot reproduce
    assert sorted(model.function_paths) == sorted(imp.function_paths) == ["BIClong", "TRIlong"]
    assert type(mm.load_builtin("arm26")) is type(model)


def test_missing_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="no such file"):
        import_osim(tmp_path / "none.osim")
    bad = tmp_path / "bad.osim"
    bad.write_text("<OpenSimDocument><Model name='x'><junk/></Model>")
    with pytest.raises(ParameterError):
        import_osim(bad)


def test_gait10dof18musc_imports_and_fixed_paths_match():
    imp = import_osim(model_file("gait10dof18musc"))
    fid = path_fidelity(imp, n=5, others=())
    i = _by_name(fid)
    assert len(fid.names) == 18
    for name in ("hamstrings_r", "bifemsh_l", "glut_max_r", "soleus_l", "tib_ant_r"):
        assert fid.max_length_mm[i[name]] < 1.0 and fid.kinds[i[name]] == "tendon"
    # no path of this model wraps: every one within 1 mm, the function paths included
    assert not any(fid.wraps) and fid.kinds.count("function") == 8
    assert np.all(fid.max_length_mm < 1.0) and np.all(fid.max_arm_mm < 1.0)


def test_cli_import_osim_and_mjcf(tmp_path):
    from click.testing import CliRunner

    from myotendon.cli.main import main
    from myotendon.interop import mujoco_example

    runner = CliRunner()
    r = runner.invoke(main, ["import", str(model_file("arm26")), "--points", "5",
                             "--out", str(tmp_path / "arm")])
    assert r.exit_code == 0, r.output
    for f in ("arm26.xml", "arm26_muscles.toml", "arm26_paths.json", "report.txt",
              "fidelity.csv", "fidelity.png"):
        assert (tmp_path / "arm" / f).is_file()
    import myotendon.mujoco as mm
    model = mm.load(tmp_path / "arm" / "arm26.xml", tmp_path / "arm" / "arm26_muscles.toml")
    assert model.n_muscles == 6
    from myotendon.interop.osim_model import load_osim
    assert sorted(load_osim(tmp_path / "arm" / "arm26.xml").function_paths) == ["BIClong",
                                                                                 "TRIlong"]
    assert "function" in (tmp_path / "arm" / "fidelity.csv").read_text()
    r = runner.invoke(main, ["import", str(mujoco_example()), "--points", "5",
                             "--out", str(tmp_path / "elbow")])
    assert r.exit_code == 0, r.output
    assert "ANC" in (tmp_path / "elbow" / "report.txt").read_text()
    r = runner.invoke(main, ["import", str(model_file("arm26")), "--out", str(tmp_path / "arm")])
    assert r.exit_code == 2 and "--overwrite" in r.output
