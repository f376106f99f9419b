"""Classic experiments (issue #3): accuracy against the model's analytic relations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from myotendon import curves
from myotendon import experiments as ex
from myotendon.errors import ParameterError
from myotendon.params import MuscleSet


@pytest.fixture(scope="module")
def isotonic_all(gh2010):
    return ex.isotonic(gh2010)


@pytest.fixture(scope="module")
def isometric_all(gh2010):
    return ex.isometric(gh2010)


# --- isotonic: the issue's 1 % / 2 % of F_max ---------------------------------------------------


def test_isotonic_meets_issue_thresholds(isotonic_all):
    s = isotonic_all.summary
    assert s["shortening_max_error_pct"] <= 1.0
    assert s["lengthening_max_error_pct"] <= 2.0
    assert s["passed"] is True
    assert set(s["per_muscle"]) == set(isotonic_all.muscles)


def test_isotonic_points_lie_on_f_v_computed_independently(isotonic_all, gh2010):
    # the analytic gh2010 balance written out from the curves, not through myotendon.mtu
    p = isotonic_all.tables["points"]
    for name in gh2010.names:
        m = gh2010[name]
        sel = p["muscle"] == name
        x, v, load = p["l_ce_norm"][sel], p["v_norm"][sel], p["load_norm"][sel]
        capacity = curves.force_length(x, w=m.w, c=m.c) + curves.parallel_force(x, eps_pe=m.eps_pe)
        fibre = curves.force_velocity(v, n=m.n, k=m.k) * capacity - curves.buffer_force(x, w=m.w, eps_be=m.eps_be)
        short = load <= 1.0
        assert np.max(np.abs(load - fibre)[short]) <= 0.01
        assert np.max(np.abs(load - fibre)[~short]) <= 0.02


def test_isotonic_velocity_shape(isotonic_all):
    vas = isotonic_all.select("points", muscle="VAS")
    order = np.argsort(vas["load_norm"])
    v = vas["v_norm"][order]
    assert v[0] == pytest.approx(-1.0, abs=1e-9)            # no load: v_max
    assert np.all(np.diff(v) > 0)                            # heavier load, slower shortening
    assert v[vas["load_norm"][order] == 1.0][0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(v[vas["load_norm"][order] > 1.0] > 0)      # above F_max it lengthens
    # docs/model.md §2 check value: f_V^-1(0.5) = -0.142857 at l_opt
    assert v[np.isclose(vas["load_norm"][order], 0.5)][0] == pytest.approx(-0.142857, abs=2e-3)


def test_isotonic_geyer2003_also_meets_thresholds(vas):
    r = ex.isotonic(vas, formulation="geyer2003")
    assert r.summary["passed"] is True
    assert r.meta["formulation"] == "geyer2003"


def test_isotonic_traces_hold_the_load(isotonic_all):
    tr = isotonic_all.select("traces", muscle="SOL", load_norm=0.5)
    after = tr["time"] > 0
    assert np.allclose(tr["force_norm"][after], 0.5)
    assert tr["force_norm"][tr["time"] < 0] == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.diff(tr["l_ce"][after]) < 0)


# --- isometric: 0.5 % of F_max ----------------------------------------------------------------


def test_isometric_meets_issue_threshold(isometric_all):
    s = isometric_all.summary
    assert s["max_abs_error_pct"] <= 0.5
    assert s["all_settled"] and s["passed"]


def test_isometric_matches_a_fl_plus_fpe_independently(isometric_all, gh2010):
    p = isometric_all.tables["points"]
    for name in gh2010.names:
        m = gh2010[name]
        sel = p["muscle"] == name
        x, a = p["l_ce_norm"][sel], p["a"][sel]
        fl, fpe = curves.force_length(x, w=m.w, c=m.c), curves.parallel_force(x, eps_pe=m.eps_pe)
        assert np.max(np.abs(p["force"][sel] / m.f_max - (a * fl + fpe))) <= 0.005
        assert np.max(np.abs(p["force_active"][sel] / m.f_max - a * fl)) <= 0.005
        assert np.max(np.abs(p["force_passive"][sel] / m.f_max - fpe)) <= 0.005


def test_isometric_settles_where_designed(isometric_all):
    # the MTU lengths were chosen so that the static balance puts the fibre on the grid
    p = isometric_all.tables["points"]
    grid = np.tile(np.asarray(ex.DEFAULT_LENGTHS), len(p["muscle"]) // len(ex.DEFAULT_LENGTHS))
    assert np.max(np.abs(p["l_ce_norm"] - grid)) < 1e-3


def test_isometric_force_length_shape(gh2010):
    r = ex.isometric(gh2010.select(["HAM"]), activations=[1.0], lengths=[0.6, 1.0, 1.4])
    f = r.tables["points"]["force_active"]
    assert f[1] == pytest.approx(3000.0, rel=1e-6)
    assert f[0] < f[1] and f[2] < f[1]


# --- isokinetic -------------------------------------------------------------------------------


def test_isokinetic_points_on_f_v(gh2010):
    r = ex.isokinetic(gh2010)
    p = r.tables["points"]
    assert r.summary["crossings"] == r.summary["ramps"] == 7 * len(ex.DEFAULT_SPEEDS)
    assert r.summary["max_abs_error_pct"] <= 0.5
    fv = curves.force_velocity(p["v_norm"])
    assert np.max(np.abs(p["force_norm"] - fv)) <= 0.005
    assert np.all(p["force_norm"][p["speed_norm"] > 0] > 1.0)
    assert np.all(p["force_norm"][p["speed_norm"] < 0] < 1.0)


def test_isokinetic_traces(vas):
    r = ex.isokinetic(vas, speeds=[-0.25, 0.25])
    tr = r.select("traces", muscle="VAS", speed_norm=-0.25)
    before = tr["time"] < 0
    assert np.allclose(tr["force_norm"][before], tr["force_norm"][0])        # isometric hold
    v_mtu = np.diff(tr["l_mtu"]) / np.diff(tr["time"])
    ramp = (tr["time"][1:] > 0.005) & (tr["time"][1:] < 0.4 * 0.08 / (0.25 * 12 * 0.08) - 0.005)
    assert np.allclose(v_mtu[ramp], -0.25 * 12 * 0.08)                       # constant speed [m/s]
    assert all(np.isfinite(col).all() for k, col in tr.items() if k != "muscle")


# --- twitch and tetanus: activation follows tau ------------------------------------------------


def test_tetanus_activation_rise_and_fall_follow_tau(gh2010):
    r = ex.tetanus(gh2010)
    for row in r.summary["per_muscle"].values():
        assert row["a_rise_63_s"] == pytest.approx(row["tau_s"], rel=0.01)
        assert row["a_rise_10_90_s"] == pytest.approx(row["tau_s"] * math.log(9.0), rel=0.01)
        assert row["a_fall_37_s"] == pytest.approx(row["tau_deact_s"], rel=0.01)
        assert row["force_peak_norm"] == pytest.approx(1.0, abs=0.01)          # settled at F_max
        assert row["force_rise_10_90_s"] > row["a_rise_10_90_s"]               # the tendon slows it
    assert abs(r.summary["a_rise_63_vs_tau_max_rel_dev"]) < 0.01


def test_tetanus_with_slow_deactivation(vas):
    slow = MuscleSet([vas["VAS"].replace(tau=0.02, tau_deact=0.04)])
    row = ex.tetanus(slow, stimulus=0.3, duration=0.6).summary["per_muscle"]["VAS"]
    assert row["a_rise_63_s"] == pytest.approx(0.02, rel=0.01)
    assert row["a_fall_37_s"] == pytest.approx(0.04, rel=0.01)
    assert row["a_fall_90_10_s"] == pytest.approx(0.04 * math.log(9.0), rel=0.01)


def test_twitch_peak_and_decay(gh2010):
    r = ex.twitch(gh2010, pulse=0.005)
    for row in r.summary["per_muscle"].values():
        assert row["a_peak"] == pytest.approx(1.0 - math.exp(-0.5), rel=1e-6)
        assert row["a_fall_37_s"] == pytest.approx(row["tau_deact_s"], rel=0.01)
        assert row["force_time_to_peak_s"] > 0.005                            # force lags activation
        assert 0.0 < row["force_peak_norm"] < 1.0
    tr = r.select("traces", muscle="VAS")
    assert tr["u"][(tr["time"] >= 0) & (tr["time"] < 0.005 - 1e-9)].min() == 1.0
    assert tr["u"][tr["time"] >= 0.005 + 1e-9].max() == 0.0


# --- the result object and validation ----------------------------------------------------------


def test_result_tables_and_csv(tmp_path, vas):
    from myotendon.io import read_table_csv

    r = ex.isometric(vas, activations=[0.5, 1.0], lengths=[0.8, 1.0])
    assert r.select("points", a=1.0)["force"].shape == (2,)
    assert r.units("points")["force"] == "N"
    path, side = r.to_csv(tmp_path)
    cols, meta = read_table_csv(path)
    assert path.name == "isometric_points.csv" and side.name == "isometric_points.json"
    assert cols["muscle"].tolist() == ["VAS"] * 4
    np.testing.assert_array_equal(cols["force"], r.tables["points"]["force"])   # exactly
    assert meta["units"]["l_ce"] == "m"
    assert r.params == vas


def test_result_rejects_ragged_or_unknown_columns():
    with pytest.raises(ParameterError, match="one length"):
        ex.ExperimentResult("x", ("A",), {"t": {"a": np.zeros(2), "u": np.zeros(3)}}, {})
    with pytest.raises(ParameterError, match="not in COLUMNS"):
        ex.ExperimentResult("x", ("A",), {"t": {"speed": np.zeros(2)}}, {})


@pytest.mark.parametrize(("func", "kwargs", "message"), [
    (ex.isometric, {"activations": [0.0]}, r"activations must be in \(0, 1\]"),
    (ex.isometric, {"lengths": [0.3]}, r"lengths must be in \(0.44, 2\] l_opt"),
    (ex.isometric, {"activations": []}, "non-empty list"),
    (ex.isotonic, {"loads": [1.6]}, r"loads must be in \[0, 1.45\] F_max"),
    (ex.isotonic, {"window": (0.006, 0.002)}, "window must be"),
    (ex.isotonic, {"a": 1.5}, r"a must be in \(0, 1\]"),
    (ex.isokinetic, {"speeds": [0.0]}, "speeds must be non-zero"),
    (ex.isokinetic, {"speeds": [-2.0]}, r"speeds must be in \[-1, 1\]"),
    (ex.twitch, {"pulse": 0.2, "duration": 0.1}, "duration must be > onset"),
    (ex.tetanus, {"dt": 0.01}, r"dt must be in \(0, 0.001\] s"),
    (ex.isometric, {"formulation": "hill"}, "formulation must be one of"),
])
def test_bad_arguments(vas, func, kwargs, message):
    with pytest.raises(ParameterError, match=message):
        func(vas, **kwargs)


def test_tendon_length_inverts_f_se(gh2010):
    f = np.linspace(0.0, 1.5, 16)[:, None]
    l_see = ex.tendon_length(gh2010, f)
    strain = l_see / gh2010.l_slack - 1.0
    np.testing.assert_allclose(curves.tendon_force(strain), np.broadcast_to(f, strain.shape), atol=1e-12)
