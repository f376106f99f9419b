"""Tests of ``myotendon.params``: the docs/model.md §7 bounds, MuscleSet, and where muscles are accepted."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from myotendon import equilibrium, fiber_velocity, mtu_forces, simulate
from myotendon.errors import ParameterError
from myotendon.params import (
    N_FIELDS,
    N_PARAMS,
    P_EPS_REF,
    P_INV_EPS_BE,
    P_INV_EPS_PE,
    P_INV_EPS_REF,
    P_INV_L_OPT,
    P_INV_L_SLACK,
    P_INV_W,
    P_W,
    P_EPS_BE,
    P_EPS_PE,
    P_F_MAX,
    P_L_OPT,
    P_L_SLACK,
    P_TAU_DEACT,
    P_V_MAX,
    PARAM_NAMES,
    MuscleParams,
    MuscleSet,
    as_muscle_set,
    param_ranges,
    unknown_muscle_message,
)

BASE = dict(f_max=6000.0, l_opt=0.08, l_slack=0.23, v_max=12.0)

# docs/model.md §7 ranges, written out independently of the module: field -> (low, high) open interval.
SPEC_RANGES = {
    "f_max": (0.0, math.inf), "l_opt": (0.0, math.inf), "l_slack": (0.0, math.inf),
    "v_max": (0.0, math.inf), "w": (0.0, 1.0), "c": (-math.inf, 0.0), "n": (1.0, math.inf),
    "k": (0.0, math.inf), "eps_ref": (0.0, math.inf), "eps_pe": (0.0, math.inf),
    "eps_be": (0.0, math.inf), "tau": (0.0, math.inf), "tau_deact": (0.0, math.inf),
}


def _bad_values(field: str) -> list[float]:
    low, high = SPEC_RANGES[field]
    values = [math.nan, math.inf, -math.inf]
    if math.isfinite(low):
        values += [low, low - 1.0]
    if math.isfinite(high):
        values += [high, high + 0.5]
    return values


BOUND_CASES = [(f, v) for f in SPEC_RANGES for v in _bad_values(f)]


def _range_pattern(field: str) -> str:
    low, high = SPEC_RANGES[field]
    return rf"\({low:g}, {high:g}\)"


@pytest.mark.parametrize(("field", "value"), BOUND_CASES,
                         ids=[f"{f}={v!r}" for f, v in BOUND_CASES])
def test_each_bound_is_enforced_and_named(field, value):
    pattern = rf"muscle 'VAS': {field} must be in {_range_pattern(field)}.*got {re.escape(repr(float(value)))}"
    with pytest.raises(ValueError, match=pattern):
        MuscleParams("VAS", **{**BASE, field: value})


@pytest.mark.filterwarnings("ignore::myotendon.errors.PhysicalRangeWarning")  # legal, if absurd
@pytest.mark.parametrize("field", list(SPEC_RANGES))
def test_values_just_inside_each_bound_are_accepted(field):
    low, high = SPEC_RANGES[field]
    inside = [v for v in (low + 1e-9 if math.isfinite(low) else -1e9,
                          high - 1e-9 if math.isfinite(high) else 1e9)]
    for v in inside:
        m = MuscleParams("VAS", **{**BASE, field: v})
        assert getattr(m, field) == v


def test_every_spec_field_has_a_bound_and_the_ranges_table_says_so():
    assert set(PARAM_NAMES) == set(SPEC_RANGES)
    ranges = param_ranges()
    for field, (low, high) in SPEC_RANGES.items():
        assert re.search(_range_pattern(field), ranges[field]), (field, ranges[field])


def test_bad_errors_are_parameter_errors_and_value_errors():
    with pytest.raises(ParameterError, match=r"l_opt must be in \(0, inf\)"):
        MuscleParams("X", **{**BASE, "l_opt": -0.1})
    assert issubclass(ParameterError, ValueError)


@pytest.mark.parametrize("field", ["f_max", "w", "tau"])
@pytest.mark.parametrize("value", ["abc", None, [1.0], "4000", b"4000", True])
def test_non_numbers_are_rejected_with_the_field(field, value):
    # None is a "use the default" marker only for eps_pe, eps_be and tau_deact
    with pytest.raises(ValueError, match=rf"muscle 'X': {field} must be a number, got {re.escape(repr(value))}"):
        MuscleParams("X", **{**BASE, field: value})


def test_muscle_names_match_ignoring_case_only_when_unambiguous():
    from myotendon.params import match_muscle_name

    assert match_muscle_name("sol", ["SOL", "TA"]) == "SOL"
    assert match_muscle_name("SOL", ["SOL", "sol"]) == "SOL"          # exact first
    assert match_muscle_name("Sol", ["SOL", "sol"]) is None           # two ignoring case
    assert match_muscle_name("SOLL", ["SOL"]) is None


@pytest.mark.parametrize("name", ["", None, 3])
def test_name_must_be_a_non_empty_string(name):
    with pytest.raises(ValueError, match=r"name must be a non-empty string"):
        MuscleParams(name, **BASE)


@pytest.mark.parametrize(("name", "problem"), [
    ("VAS,SOL", "it contains a comma"),
    ("VAS\nSOL", "it contains a newline"),
    ("VAS\tSOL", "it contains a tab"),
    ("VAS\r", "it contains a carriage return"),
    ('VAS"', "it contains a double quote"),
    ("VAS'", "it contains a single quote"),
    ("VAS\x00", "it contains the control character U+0000"),
    ("VAS\x1b[31m", "it contains the control character U+001B"),
    ("VAS\u2028", "it contains the control character U+2028"),
    ("\ufeffVAS", "it contains the control character U+FEFF"),
    (" VAS", "it has leading or trailing spaces"),
    ("VAS ", "it has leading or trailing spaces"),
])
def test_names_that_would_break_csv_and_sto_headers_are_rejected(name, problem):
    # the name heads CSV and .sto columns: a comma, tab or newline would split or shift them
    with pytest.raises(ValueError, match=rf"muscle name must be a non-empty string without commas, quotes, tabs, "
                                         rf"newlines or other control characters, and without leading or trailing "
                                         rf"spaces, got {re.escape(repr(name))} \({re.escape(problem)}\)"):
        MuscleParams(name, **BASE)
    assert MuscleParams("VAS:left #2 (é)", **BASE).name == "VAS:left #2 (é)"


def test_defaults_follow_gh2010_and_resolve_to_numbers():
    m = MuscleParams("VAS", **BASE)
    assert (m.w, m.c, m.n, m.k, m.eps_ref, m.tau) == (0.56, math.log(0.05), 1.5, 5.0, 0.04, 0.01)
    assert (m.eps_pe, m.eps_be, m.tau_deact) == (0.56, 0.28, 0.01)
    custom = MuscleParams("VAS", **BASE, w=0.4, tau=0.02)
    assert (custom.eps_pe, custom.eps_be, custom.tau_deact) == (0.4, 0.2, 0.02)
    explicit = MuscleParams("VAS", **BASE, eps_pe=0.6, eps_be=0.3, tau_deact=0.04)
    assert (explicit.eps_pe, explicit.eps_be, explicit.tau_deact) == (0.6, 0.3, 0.04)


def test_params_are_frozen_and_replace_validates():
    m = MuscleParams("VAS", **BASE)
    with pytest.raises(dataclasses.FrozenInstanceError, match="f_max"):
        m.f_max = 1.0  # type: ignore[misc]
    assert m.replace(f_max=5000.0).f_max == 5000.0
    assert m.f_max == 6000.0
    with pytest.raises(ValueError, match=r"muscle 'VAS': v_max must be in \(0, inf\).*got -1\.0"):
        m.replace(v_max=-1.0)
    d = m.as_dict()
    assert list(d) == ["name", *PARAM_NAMES]
    assert MuscleParams(**d) == m


def test_integers_are_stored_as_floats():
    m = MuscleParams("VAS", f_max=6000, l_opt=1, l_slack=1, v_max=12)
    assert type(m.f_max) is float and type(m.v_max) is float


# --- MuscleSet ---------------------------------------------------------------------------------


@pytest.fixture
def three() -> MuscleSet:
    return MuscleSet([
        MuscleParams("VAS", **BASE),
        MuscleParams("SOL", f_max=4000.0, l_opt=0.04, l_slack=0.26, v_max=6.0),
        MuscleParams("TA", f_max=800.0, l_opt=0.06, l_slack=0.24, v_max=12.0, tau_deact=0.04),
    ])


def test_muscle_set_names_len_iteration_and_getitem(three):
    assert three.names == ("VAS", "SOL", "TA")
    assert len(three) == 3
    assert [m.name for m in three] == ["VAS", "SOL", "TA"]
    assert three["SOL"].v_max == 6.0
    assert three[2].name == "TA"
    assert "TA" in three and "HAM" not in three
    assert three.index("TA") == 2


def test_muscle_set_columns_and_packed_layout(three):
    np.testing.assert_array_equal(three.l_opt, [0.08, 0.04, 0.06])
    np.testing.assert_array_equal(three.tau_deact, [0.01, 0.01, 0.04])
    assert three.packed.shape == (N_PARAMS, 3) and three.packed.dtype == np.float64
    for row, name in [(P_F_MAX, "f_max"), (P_L_OPT, "l_opt"), (P_L_SLACK, "l_slack"), (P_V_MAX, "v_max"),
                      (P_EPS_PE, "eps_pe"), (P_EPS_BE, "eps_be"), (P_TAU_DEACT, "tau_deact")]:
        np.testing.assert_array_equal(three.packed[row], [getattr(m, name) for m in three])
    for i, name in enumerate(PARAM_NAMES):
        np.testing.assert_array_equal(three.packed[i], getattr(three, name))
    assert not three.array.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        three.l_opt[0] = 1.0
    with pytest.raises(AttributeError, match="not_a_field"):
        three.not_a_field  # noqa: B018


def test_packed_reciprocal_rows_are_the_reciprocals_and_stay_out_of_the_fields(three):
    # the kernels multiply by these rows where the equations divide (docs/model.md §2)
    assert N_FIELDS == len(PARAM_NAMES) and N_PARAMS > N_FIELDS
    assert len({P_INV_L_OPT, P_INV_L_SLACK, P_INV_W, P_INV_EPS_REF, P_INV_EPS_PE, P_INV_EPS_BE}) == 6
    p = three.packed
    for inv, row in [(P_INV_L_OPT, P_L_OPT), (P_INV_L_SLACK, P_L_SLACK), (P_INV_W, P_W),
                     (P_INV_EPS_REF, P_EPS_REF), (P_INV_EPS_PE, P_EPS_PE), (P_INV_EPS_BE, P_EPS_BE)]:
        assert N_FIELDS <= inv < N_PARAMS
        np.testing.assert_array_equal(p[inv], [1.0 / x for x in p[row]])
    assert three.array.shape == p.shape and not three.array.flags.writeable
    m = three["TA"]
    assert list(m.as_dict()) == ["name", *PARAM_NAMES]
    assert not any(name.startswith("inv") for name in PARAM_NAMES)
    # a copy with a changed constant gets its reciprocal anew
    np.testing.assert_array_equal(MuscleSet([m.replace(w=0.3)]).packed[P_INV_W], [1.0 / 0.3])


def test_select_keeps_the_order_given(three):
    sub = three.select(["TA", "VAS"])
    assert sub.names == ("TA", "VAS")
    np.testing.assert_array_equal(sub.l_opt, [0.06, 0.08])
    assert sub["TA"] == three["TA"]


def test_unknown_name_lists_known_and_nearest(three):
    msg = r"unknown muscle 'VSA'; known: VAS, SOL, TA \(did you mean 'VAS'\?\)"
    with pytest.raises(KeyError, match=msg):
        three["VSA"]
    with pytest.raises(KeyError, match=r"unknown muscle 'SOLL'; known: VAS, SOL, TA \(did you mean 'SOL'\?\)"):
        three.select(["TA", "SOLL"])
    with pytest.raises(KeyError, match=r"unknown muscle 'QQQQ'; known: VAS, SOL, TA") as info:
        three["QQQQ"]
    assert "did you mean" not in str(info.value)
    with pytest.raises(KeyError, match=r"unknown muscle 'GLU'"):
        three.index("GLU")
    assert "did you mean" not in unknown_muscle_message("QQQQ", three.names)


def test_duplicate_and_empty_sets_are_rejected():
    vas = MuscleParams("VAS", **BASE)
    with pytest.raises(ValueError, match=r"muscle names must be unique, got 'VAS' twice"):
        MuscleSet([vas, vas.replace(f_max=1.0)])
    with pytest.raises(ValueError, match=r"at least one muscle"):
        MuscleSet([])
    with pytest.raises(ValueError, match=r"muscles must be MuscleParams, got dict"):
        MuscleSet([{"name": "VAS"}])  # type: ignore[list-item]


def test_as_muscle_set_accepts_the_three_forms(three):
    vas = three["VAS"]
    assert as_muscle_set(three) is three
    assert as_muscle_set(vas).names == ("VAS",)
    assert as_muscle_set([vas, three["SOL"]]).names == ("VAS", "SOL")
    assert as_muscle_set((vas,)).names == ("VAS",)
    with pytest.raises(ValueError, match=r"muscles must be a MuscleSet, a MuscleParams or a list of them, got str"):
        as_muscle_set("VAS")  # type: ignore[arg-type]


def test_every_entry_point_takes_a_set_a_muscle_or_a_list(three):
    vas = three["VAS"]
    forms = [MuscleSet([vas]), vas, [vas], (vas,)]
    l_mtu, a = 0.08 + 0.23 * 1.02, 0.5
    eq = [equilibrium(m, l_mtu, a) for m in forms]
    fv = [fiber_velocity(m, l_mtu, 0.07, a) for m in forms]
    fo = [mtu_forces(m, l_mtu, 0.07, 0.01, a)["f_se"] for m in forms]
    tr = [simulate(m, 0.01, 1e-3, l_mtu, 1.0).f_se for m in forms]
    for results in (eq, fv, fo, tr):
        for r in results[1:]:
            np.testing.assert_array_equal(r, results[0])
    for entry in (lambda m: equilibrium(m, l_mtu, a), lambda m: fiber_velocity(m, l_mtu, 0.07, a),
                  lambda m: mtu_forces(m, l_mtu, 0.07, 0.0, a), lambda m: simulate(m, 0.01, 1e-3, l_mtu, 1.0)):
        with pytest.raises(ValueError, match=r"muscles must be a MuscleSet, a MuscleParams or a list"):
            entry({"VAS": vas})


def test_unknown_muscle_suggests_the_name_whatever_its_case():
    from myotendon.presets import geyer_herr_2010

    with pytest.raises(KeyError, match=r"unknown muscle 'vas'.*did you mean 'VAS'\?"):
        geyer_herr_2010()["vas"]


def test_replace_derives_the_defaults_again_unless_they_were_given():
    m = MuscleParams("X", 1000.0, 0.1, 0.2, 10.0)
    assert m.replace(tau=0.05).tau_deact == 0.05
    assert m.replace(w=0.4).eps_pe == 0.4 and m.replace(w=0.4).eps_be == 0.2
    given = MuscleParams("X", 1000.0, 0.1, 0.2, 10.0, tau_deact=0.04, eps_pe=0.5)
    assert given.replace(tau=0.05).tau_deact == 0.04
    assert given.replace(w=0.4).eps_pe == 0.5 and given.replace(w=0.4).eps_be == 0.2
    assert MuscleParams(**m.as_dict(derived=False)) == m
    assert m.as_dict()["tau_deact"] == 0.01 and m.as_dict(derived=False)["tau_deact"] is None


# --- legal but absurd values warn (issue #9) ------------------------------------------------------


@pytest.mark.parametrize(("field", "value", "text"), [
    ("l_opt", 10.0, "l_opt = 10.0 m is above 1 m, outside the range of any real muscle (0.0001 to 1 m)"),
    ("l_opt", 5e-5, "l_opt = 5e-05 m is below 0.0001 m"),
    ("l_slack", 23.0, "l_slack = 23.0 m is above 2 m, outside the range of any real muscle (up to 2 m)"),
    ("f_max", 6e5, "f_max = 600000.0 N is above 100000 N"),
    ("v_max", 120.0, "v_max = 120.0 l_opt/s is above 50 l_opt/s"),
    ("v_max", 0.05, "v_max = 0.05 l_opt/s is below 0.1 l_opt/s"),
    ("eps_ref", 4.0, "eps_ref = 4.0 is above 0.2, outside the range of any real muscle (up to 0.2)"),
    ("tau", 10.0, "tau = 10.0 s is above 1 s"),
    ("tau_deact", 40.0, "tau_deact = 40.0 s is above 1 s"),
])
def test_values_far_outside_any_muscle_warn_naming_muscle_field_value_and_range(field, value, text):
    from myotendon.errors import PhysicalRangeWarning
    from myotendon.params import PHYSICAL_RANGES

    assert field in PHYSICAL_RANGES
    with pytest.warns(PhysicalRangeWarning, match=rf"^muscle 'X': {re.escape(text)}") as record:
        MuscleParams("X", **{**BASE, field: value})
    assert len(record) == 1 and record[0].filename == __file__   # points at the caller's line
    assert issubclass(PhysicalRangeWarning, UserWarning)


def test_real_muscles_do_not_warn_and_copies_warn_only_about_what_changes(recwarn):
    from myotendon.errors import PhysicalRangeWarning
    from myotendon.presets import geyer_herr_2010

    for m in geyer_herr_2010():
        m.replace(name=m.name + "2")
    assert not [w for w in recwarn if issubclass(w.category, PhysicalRangeWarning)]
    with pytest.warns(PhysicalRangeWarning, match="tau = 10.0 s") as record:
        odd = MuscleParams("X", **BASE, tau=10.0)     # tau_deact follows tau: one warning, not two
    assert len(record) == 1
    recwarn.clear()
    odd.replace(name="Y"), odd.replace(f_max=5000.0)  # noqa: B018 (nothing new is absurd)
    assert not [w for w in recwarn if issubclass(w.category, PhysicalRangeWarning)]
    with pytest.warns(PhysicalRangeWarning, match="muscle 'X': f_max = 200000.0 N"):
        odd.replace(f_max=2e5)
