"""Tests of ``myotendon.presets``: the GH2010 table of docs/model.md §7 and user TOML muscle files."""

from __future__ import annotations

import math
import re

import pytest

from myotendon.params import MuscleSet
from myotendon.presets import PRESETS, geyer_herr_2010, load_muscles, muscles_from_dict

# docs/model.md §7, copied by hand: name, F_max [N], l_opt [m], v_max [l_opt/s], l_slack [m]
SPEC_TABLE = [
    ("SOL", 4000.0, 0.04, 6.0, 0.26),
    ("TA", 800.0, 0.06, 12.0, 0.24),
    ("GAS", 1500.0, 0.05, 12.0, 0.40),
    ("VAS", 6000.0, 0.08, 12.0, 0.23),
    ("HAM", 3000.0, 0.10, 12.0, 0.31),
    ("GLU", 1500.0, 0.11, 12.0, 0.13),
    ("HFL", 2000.0, 0.11, 12.0, 0.10),
]


def _toml(rows, shape: str = "") -> str:
    out = [shape] if shape else []
    for name, f_max, l_opt, v_max, l_slack in rows:
        out.append(f'[[muscle]]\nname = "{name}"\nf_max = {f_max!r}\nl_opt = {l_opt!r}\n'
                   f'v_max = {v_max!r}\nl_slack = {l_slack!r}\n')
    return "\n".join(out)


def test_geyer_herr_2010_is_exactly_the_spec_table():
    ms = geyer_herr_2010()
    assert ms.names == tuple(r[0] for r in SPEC_TABLE)
    for name, f_max, l_opt, v_max, l_slack in SPEC_TABLE:
        m = ms[name]
        assert (m.f_max, m.l_opt, m.v_max, m.l_slack) == (f_max, l_opt, v_max, l_slack), name


def test_geyer_herr_2010_uses_the_spec_shape_constants():
    for m in geyer_herr_2010():
        assert (m.w, m.n, m.k, m.eps_ref) == (0.56, 1.5, 5.0, 0.04)
        assert m.c == math.log(0.05)
        assert (m.eps_pe, m.eps_be) == (0.56, 0.28)
        assert m.tau == 0.01 and m.tau_deact == 0.01


def test_presets_registry_builds_fresh_equal_sets():
    assert PRESETS["geyer_herr_2010"]() == geyer_herr_2010()


def test_user_file_loads_the_same_way(tmp_path):
    path = tmp_path / "gh.toml"
    path.write_text(_toml(SPEC_TABLE), encoding="utf-8")
    assert load_muscles(path) == geyer_herr_2010()
    assert load_muscles(str(path)) == geyer_herr_2010()


def test_shape_table_overrides_defaults_and_muscle_fields_override_shape(tmp_path):
    text = _toml(SPEC_TABLE[:2], shape="[shape]\nw = 0.5\ntau = 0.02\ntau_deact = 0.04\n")
    text += '\n[[muscle]]\nname = "X"\nf_max = 10.0\nl_opt = 0.1\nl_slack = 0.2\nv_max = 10.0\nw = 0.4\n'
    path = tmp_path / "shape.toml"
    path.write_text(text, encoding="utf-8")
    ms = load_muscles(path)
    assert ms.names == ("SOL", "TA", "X")
    for name in ("SOL", "TA"):
        m = ms[name]
        assert (m.w, m.tau, m.tau_deact) == (0.5, 0.02, 0.04)
        assert (m.eps_pe, m.eps_be) == (0.5, 0.25)   # defaults follow the overridden w
    assert ms["X"].w == 0.4 and ms["X"].eps_be == 0.2 and ms["X"].tau == 0.02
    assert isinstance(ms, MuscleSet)


def test_dict_documents_load_like_files():
    doc = {"shape": {"k": 4.0}, "muscle": [{"name": "A", "f_max": 1.0, "l_opt": 0.1, "l_slack": 0.2, "v_max": 10.0}]}
    ms = muscles_from_dict(doc, "mine")
    assert ms["A"].k == 4.0


def test_malformed_toml_names_the_file_and_the_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[[muscle]]\nname = "VAS"\nf_max = = 6000\n', encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*not valid TOML.*line 3"):
        load_muscles(path)


def test_unknown_muscle_field_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "unknown.toml"
    path.write_text(_toml(SPEC_TABLE[:1]) + "f_maximum = 1.0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: muscle #1 has unknown field\(s\) \['f_maximum'\]"):
        load_muscles(path)


def test_unknown_shape_field_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "shape.toml"
    path.write_text(_toml(SPEC_TABLE[:1], shape="[shape]\nwidth = 0.5\n"), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: \[shape\] has unknown field\(s\) \['width'\]"):
        load_muscles(path)


@pytest.mark.parametrize("field", ["name", "f_max", "l_opt", "l_slack", "v_max"])
def test_missing_field_names_the_file_and_the_field(tmp_path, field):
    text = _toml(SPEC_TABLE[:2])
    # drop the field from the second muscle only
    head, tail = text.split("[[muscle]]", 2)[1:]
    tail = "\n".join(line for line in tail.splitlines() if not line.startswith(f"{field} ="))
    path = tmp_path / "missing.toml"
    path.write_text(f"[[muscle]]{head}[[muscle]]{tail}\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: muscle #2 is missing \['{field}'\]"):
        load_muscles(path)


def test_out_of_range_value_names_the_file_the_muscle_and_the_field(tmp_path):
    path = tmp_path / "range.toml"
    path.write_text(_toml([("VAS", 6000.0, -0.08, 12.0, 0.23)]), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: muscle 'VAS': l_opt must be in \(0, inf\).*got -0\.08"):
        load_muscles(path)


def test_wrong_type_value_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "type.toml"
    path.write_text(_toml(SPEC_TABLE[:1]).replace("f_max = 4000.0", 'f_max = "strong"'), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: muscle 'SOL': f_max must be a number, got 'strong'"):
        load_muscles(path)


def test_file_without_muscles_and_missing_file(tmp_path):
    empty = tmp_path / "empty.toml"
    empty.write_text("[shape]\nw = 0.5\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{re.escape(str(empty))}: needs at least one \[\[muscle\]\] table"):
        load_muscles(empty)
    missing = tmp_path / "nope.toml"
    with pytest.raises(ValueError, match=rf"cannot read muscle file '{re.escape(str(missing))}'"):
        load_muscles(missing)


def test_duplicate_names_in_a_file_are_rejected(tmp_path):
    path = tmp_path / "dup.toml"
    path.write_text(_toml([SPEC_TABLE[0], SPEC_TABLE[0]]), encoding="utf-8")
    # like every other error of a file (load_muscles: "errors name the file"), this names it
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: .*muscle names must be unique, got 'SOL' twice"):
        load_muscles(path)


def test_muscle_entry_that_is_not_a_table_names_the_file_and_the_entry(tmp_path):
    path = tmp_path / "notable.toml"
    path.write_text('muscle = ["VAS"]\n', encoding="utf-8")
    # not "unknown field(s) ['A', 'S', 'V']" (the letters of the string taken as field names)
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: muscle #1 .*table"):
        load_muscles(path)


# --- strict files: nothing is silently ignored or converted (issue #9) ---------------------------


@pytest.mark.parametrize(("extra", "message"), [
    ("[shapes]\ntau = 0.02\n", r"has unknown top-level key\(s\) \['shapes'\]; allowed: \['muscle', 'shape'\] "
                               r"\(did you mean 'shape' for 'shapes'\?\)"),
    ("[[muscles]]\nname = 'X'\n", r"has unknown top-level key\(s\) \['muscles'\].*did you mean 'muscle' for 'muscles'"),
    ("[meta]\nauthor = 'me'\n", r"has unknown top-level key\(s\) \['meta'\]; allowed: \['muscle', 'shape'\]$"),
])
def test_unknown_top_level_tables_are_errors_with_the_allowed_names(tmp_path, extra, message):
    path = tmp_path / "top.toml"
    path.write_text(extra + "\n" + _toml(SPEC_TABLE[:1]), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))} {message}"):
        load_muscles(path)


def test_top_level_keys_before_any_table_are_errors(tmp_path):
    path = tmp_path / "key.toml"
    path.write_text("tau = 0.02\n" + _toml(SPEC_TABLE[:1]), encoding="utf-8")
    with pytest.raises(ValueError, match=r"has unknown top-level key\(s\) \['tau'\]"):
        load_muscles(path)


def test_unknown_fields_suggest_the_nearest(tmp_path):
    path = tmp_path / "near.toml"
    path.write_text(_toml(SPEC_TABLE[:1]) + "fmax = 1.0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"muscle #1 has unknown field\(s\) \['fmax'\]; allowed: .*"
                                         r"\(did you mean 'f_max' for 'fmax'\?\)"):
        load_muscles(path)


@pytest.mark.parametrize(("old", "new", "where"), [
    ("f_max = 4000.0", 'f_max = "4000"', "muscle 'SOL': f_max"),
    ("l_opt = 0.04", "l_opt = '0.04'", "muscle 'SOL': l_opt"),
    ("v_max = 6.0", "v_max = true", "muscle 'SOL': v_max"),
])
def test_numbers_given_as_strings_name_the_file_the_muscle_and_the_key(tmp_path, old, new, where):
    path = tmp_path / "str.toml"
    path.write_text(_toml(SPEC_TABLE[:1]).replace(old, new), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}: {where} must be a number, got "):
        load_muscles(path)


def test_a_string_in_shape_names_the_shape_table(tmp_path):
    path = tmp_path / "shape_str.toml"
    path.write_text(_toml(SPEC_TABLE[:1], shape='[shape]\ntau = "0.02"\n'), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}: \[shape\]: tau must be a number, got '0.02' "
                                         r"\(a string; write the number without quotes\)"):
        load_muscles(path)


def test_a_file_that_is_not_utf8_names_itself(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(_toml(SPEC_TABLE[:1]).replace('"SOL"', '"SOLé"').encode("latin-1"))
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}: not a UTF-8 text file \(muscle file\)"):
        load_muscles(path)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + _toml(SPEC_TABLE[:1]).encode("utf-8"))
    assert load_muscles(path).names == ("SOL",)


def test_an_absurd_value_in_a_file_warns_naming_the_file(tmp_path):
    from myotendon.errors import PhysicalRangeWarning

    path = tmp_path / "cm.toml"
    path.write_text(_toml([("BIC", 600.0, 12.0, 10.0, 0.2)]), encoding="utf-8")   # l_opt typed in cm
    with pytest.warns(PhysicalRangeWarning, match=rf"^{re.escape(str(path))}: muscle 'BIC': l_opt = 12.0 m is above 1 m"):
        assert load_muscles(path)["BIC"].l_opt == 12.0
