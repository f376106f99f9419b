"""Function paths (issue #12 item 5): the fit, the shipped arm26 against OpenSim's stored values,
the FunctionPaths kind in the coupled loop, and, where OpenSim is installed, every test model's
imported paths against OpenSim's live."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from myotendon.errors import ParameterError
from myotendon.interop.osim_model import builtin_osim, load_osim, read_paths, write_paths
from myotendon.paths.function import PolynomialPath, fit_polynomial_path

HERE = Path(__file__).resolve().parent
FIXTURE = HERE / "fixtures" / "osim_paths.json"
"""OpenSim's lengths and moment arms of arm26's TRIlong and BIClong at 200 random poses
(made by tests/fixtures/osim_paths.py, which runs OpenSim)."""
MODELS = HERE / "data" / "opensim"


# --- the function and its fit -----------------------------------------------------------------


def _kinked(q):
    """A 2-D length [m] with a kink along q0 at 0.3 (the moment arm jumps by 10 mm there)."""
    q0, q1 = q[:, 0], q[:, 1]
    return 0.3 + 0.03 * np.sin(q0) + 0.01 * np.maximum(q0 - 0.3, 0.0) + 0.02 * np.cos(q1) * q0


def _kinked_slope(q):
    q0, q1 = q[:, 0], q[:, 1]
    return np.stack([0.03 * np.cos(q0) + 0.01 * (q0 > 0.3) + 0.02 * np.cos(q1),
                     -0.02 * np.sin(q1) * q0], axis=1)


def _grid(breaks, n):
    axes = [np.concatenate([np.linspace(a + 1e-5, b - 1e-5, n) for a, b in zip(br[:-1], br[1:])])
            for br in breaks]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(breaks))


def test_a_break_at_the_kink_reproduces_it_and_slopes_are_the_derivative():
    breaks = [np.array([-1.0, 0.3, 1.0]), np.array([0.0, 1.5])]
    q = _grid(breaks, 12)
    path = fit_polynomial_path(("a", "b"), breaks, 8, q, _kinked(q), _kinked_slope(q))
    rng = np.random.default_rng(1)
    test = rng.uniform([-1.0, 0.0], [1.0, 1.5], size=(300, 2))
    length, slope = path.evaluate(test)
    assert np.max(np.abs(length - _kinked(test))) < 1e-7
    assert np.max(np.abs(slope - _kinked_slope(test))) < 1e-5
    # the analytic slope is the derivative of the evaluated length (central differences)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd = (path.evaluate(test + e)[0] - path.evaluate(test - e)[0]) / (2 * h)
        np.testing.assert_allclose(slope[:, k], fd, atol=1e-7)
    # without the break, one polynomial smears the kink
    smooth = fit_polynomial_path(("a", "b"), [np.array([-1.0, 1.0]), breaks[1]], 8, q,
                                 _kinked(q), _kinked_slope(q))
    assert np.max(np.abs(smooth.evaluate(test)[1] - _kinked_slope(test))) > 1e-3


def test_beyond_the_range_the_length_continues_linearly():
    q = np.linspace(0.0, 1.0, 30)[:, None]
    path = fit_polynomial_path(("x",), [np.array([0.0, 1.0])], 6, q, 0.2 + 0.05 * q[:, 0] ** 2)
    (l_end, l_out), slope = path.evaluate([[1.0], [1.2]])
    assert l_out == pytest.approx(l_end + slope[0, 0] * 0.2)
    assert slope[1, 0] == pytest.approx(slope[0, 0])
    assert np.all(np.isfinite(path.evaluate([[-50.0], [50.0]])[0]))


def test_paths_round_trip_through_json_and_bad_input_is_refused(tmp_path):
    q = np.linspace(0.0, 1.0, 30)[:, None]
    path = fit_polynomial_path(("x",), [np.array([0.0, 0.4, 1.0])], 5, q, 0.2 + 0.05 * q[:, 0])
    write_paths(tmp_path / "p.json", {"m": path})
    again = read_paths(tmp_path / "p.json")["m"]
    probe = np.linspace(-0.1, 1.1, 13)[:, None]
    assert np.array_equal(again.evaluate(probe)[0], path.evaluate(probe)[0])
    with pytest.raises(ValueError, match="q"):
        path.evaluate([[np.nan]])
    with pytest.raises(ParameterError, match="breaks"):
        PolynomialPath(("x",), (np.array([1.0, 0.0]),), 1, np.array([[0], [1]]),
                       np.zeros((1, 2)), {})
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ParameterError, match="function-paths"):
        read_paths(tmp_path / "bad.json")


# --- the shipped arm26 against OpenSim's stored values ------------------------------------------


@pytest.fixture(scope="module")
def arm26():
    return load_osim(builtin_osim())


def test_shipped_arm26_function_paths_match_opensims_stored_lengths(arm26):
    doc = json.loads(FIXTURE.read_text())
    q = np.array(doc["q"])
    assert tuple(doc["coordinates"]) == ("r_shoulder_elev", "r_elbow_flex")
    for name, values in doc["muscles"].items():
        path = arm26.function_paths[name]
        assert path.coordinates == tuple(doc["coordinates"])
        length, slope = path.evaluate(q)
        dl = np.abs(length - values["length_m"]) * 1e3
        darm = np.abs(-slope - np.array(values["moment_arm_m"])) * 1e3
        # both wrap (ellipsoids, TRIlong over two): the 3 mm goal of wrapping paths
        assert dl.max() < 3.0 and np.sqrt(np.mean(dl ** 2)) < 1.0, name
        assert darm.max() < 3.0 and np.sqrt(np.mean(darm ** 2)) < 0.5, name


def test_model_lengths_and_moment_arms_follow_the_functions(arm26):
    m = arm26.mj_model
    i = arm26.names.index("BIClong")
    sh, el = (int(m.joint(n).qposadr[0]) for n in ("r_shoulder_elev", "r_elbow_flex"))
    q = np.tile(m.key("default").qpos, (5, 1))
    q[:, sh] = np.linspace(-1.0, 2.5, 5)
    q[:, el] = np.linspace(0.2, 2.0, 5)
    lengths, arms = arm26.lengths(q), arm26.moment_arms(q)
    l_fn, g_fn = arm26.function_paths["BIClong"].evaluate(q[:, [sh, el]])
    np.testing.assert_array_equal(lengths[:, i], l_fn)
    # moment arm = -dl/dq, by central differences of the model's lengths
    h = 1e-6
    for adr in (sh, el):
        dof = int(m.jnt_dofadr[list(m.jnt_qposadr).index(adr)])
        up, down = q.copy(), q.copy()
        up[:, adr] += h
        down[:, adr] -= h
        fd = -(arm26.lengths(up) - arm26.lengths(down)) / (2 * h)
        np.testing.assert_allclose(arms[:, :, dof], fd, atol=2e-7)
    # the tendon muscles still come from MuJoCo
    j = arm26.names.index("BICshort")
    d = mujoco.MjData(m)
    d.qpos[:] = q[2]
    mujoco.mj_fwdPosition(m, d)
    assert lengths[2, j] == d.ten_length[arm26.tendon_ids[j]]


def test_coupled_run_on_function_paths_compiled_equals_python(arm26):
    runs = {loop: arm26.simulate(0.2, 0.4, key="default", loop=loop) for loop in
            ("compiled", "python")}
    c, p = runs["compiled"], runs["python"]
    assert c.success and p.success
    np.testing.assert_allclose(c.qpos, p.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.muscles.f_se, p.muscles.f_se, rtol=1e-10, atol=1e-9)
    # the recorded lengths and moment arms are the model's at the recorded poses
    rows = slice(None, None, 40)
    np.testing.assert_allclose(c.tendon_length[rows], arm26.lengths(c.qpos[rows]), atol=1e-12)
    np.testing.assert_allclose(c.moment_arms[rows], arm26.moment_arms(c.qpos[rows]), atol=1e-12)
    # the muscles pull the arm: it moves, and the function-path muscles carry tension
    assert np.ptp(c.qpos[:, 1]) > 0.01
    assert np.all(c.muscles.f_se[-1, [arm26.names.index(n) for n in ("TRIlong", "BIClong")]] > 1.0)


def test_function_path_forces_are_generalized_forces_and_their_actuators_stay_idle(arm26):
    from numba import njit

    from myotendon.mtu import equilibrium, tension
    from myotendon.mujoco.simulator import engine_for
    from myotendon.mujoco.stages import apply_tension

    @njit
    def apply(paths, engine, p, l_mtu, l_ce):
        return apply_tension(paths, engine, p, l_mtu, l_ce)

    m = arm26.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = m.key("default").qpos
    d.qpos[1] = 1.2
    mujoco.mj_fwdPosition(m, d)
    d.ctrl[:] = 7.0
    engine, paths = engine_for(m, d), arm26.paths_kind()
    l_mtu = arm26.lengths(d.qpos)
    l_ce = equilibrium(arm26.muscles, l_mtu, np.full(arm26.n_muscles, 0.5))
    assert apply(paths, engine, arm26.muscles.packed, l_mtu, l_ce) == -1
    p = arm26.muscles.packed
    forces = np.array([tension(p, i, l_mtu[i], l_ce[i]) for i in range(arm26.n_muscles)])
    arms = arm26.moment_arms(d.qpos)
    expected = np.zeros(arm26.n_dof)
    for i, name in enumerate(arm26.names):
        act = arm26.actuator_ids[i]
        if name in arm26.function_paths:
            assert d.ctrl[act] == 0.0  # its tendon actuator stays idle
            expected += forces[i] * arms[i]
        else:
            assert d.ctrl[act] == pytest.approx(-forces[i])
    assert np.all(forces > 0.0)
    np.testing.assert_allclose(d.qfrc_applied, expected, rtol=1e-12, atol=1e-12)


def test_error_controlled_methods_refuse_function_paths(arm26):
    with pytest.raises(ParameterError, match="function paths"):
        arm26.simulate(0.01, 0.1, method="ars443")


# --- live, against OpenSim ------------------------------------------------------------------


@pytest.fixture(scope="module")
def opensim():
    return pytest.importorskip("opensim", reason="OpenSim's Python package is not installed "
                                                 "(pip install opensim)")


@pytest.fixture(scope="module")
def leg(opensim):
    from myotendon.interop.osim import import_osim, path_fidelity
    imp = import_osim(MODELS / "leg6dof9musc.osim")
    return imp, path_fidelity(imp, n=9)


def test_leg_paths_within_1_mm_of_opensim_conditional_and_moving_points_included(leg):
    imp, fid = leg
    # the muscles with conditional or moving points got function paths; the others kept tendons
    assert sorted(imp.function_paths) == ["med_gas_r", "psoas_r", "rect_fem_r", "vas_int_r"]
    assert imp.function_paths["rect_fem_r"].coordinates == ("hip_flexion_r", "knee_angle_r")
    assert not any(fid.wraps)
    assert np.all(fid.max_length_mm < 1.0) and np.all(fid.max_arm_mm < 1.0)
    assert np.all(fid.osim_outliers == 0)
    # psoas' conditional point switches at hip flexion -1.5708 (length jumps 20 mm) and 0.785:
    # both are breaks of its function
    b = imp.function_paths["psoas_r"].breaks[0]
    assert np.min(np.abs(b - (-1.5708))) < 1e-3 and np.min(np.abs(b - 0.7854)) < 1e-3


def test_leg_runs_with_function_paths_across_the_coupled_knee(leg):
    imp, _ = leg
    model = imp.load()
    res = model.simulate(0.1, 0.3, key="default")
    assert res.success
    knee = model.mj_model.joint("knee_angle_r")
    assert np.ptp(res.joint("knee_angle_r")["qpos"]) > 1e-3  # the muscles move the knee
    np.testing.assert_allclose(res.tendon_length[::20], model.lengths(res.qpos[::20]),
                               atol=1e-12)
    # a function path pulls on the independent knee joint only; the coupled joints follow it
    i = model.names.index("vas_int_r")
    arms = res.moment_arms[-1, i]
    assert arms[int(knee.dofadr[0])] != 0.0
    assert np.count_nonzero(arms) == 1


def test_fixture_is_still_what_opensim_computes(opensim):
    from myotendon.interop.osim import import_osim
    from myotendon.interop.osim_fit import osim_evaluate
    doc = json.loads(FIXTURE.read_text())
    imp = import_osim(MODELS / "arm26.osim", paths="tendons")
    poses = [dict(zip(doc["coordinates"], row)) for row in doc["q"][:20]]
    for name, values in doc["muscles"].items():
        lengths, arms = osim_evaluate(imp, name, poses, tuple(doc["coordinates"]))
        np.testing.assert_allclose(lengths, values["length_m"][:20], atol=1e-9)
        np.testing.assert_allclose(arms, values["moment_arm_m"][:20], atol=1e-9)


def test_live_arm26_import_matches_the_shipped_function_paths_and_opensim(opensim):
    from myotendon.interop.osim import import_osim, path_fidelity
    imp = import_osim(MODELS / "arm26.osim")
    assert sorted(imp.function_paths) == ["BIClong", "TRIlong"]
    shipped = read_paths(builtin_osim().with_name("arm26_paths.json"))
    probe = np.array([[0.3, 1.0], [2.0, 0.5], [-1.0, 2.0]])
    for name, path in imp.function_paths.items():
        np.testing.assert_allclose(path.evaluate(probe)[0], shipped[name].evaluate(probe)[0],
                                   atol=1e-9)
    fid = path_fidelity(imp, n=9)
    # lengths within the 3 mm goal of wrapping paths (BICshort, without wraps, within 1 mm);
    # TRIlong's moment arm, over two ellipsoids, comes to about 3 mm near 2 rad of shoulder
    assert np.all(fid.max_length_mm < 3.0) and np.all(fid.max_arm_mm < 4.0)
    assert fid.max_length_mm[4] < 1.0 and fid.max_arm_mm[4] < 1.0
    assert fid.kinds == ("function", "tendon", "tendon", "function", "tendon", "tendon")
