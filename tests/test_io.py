"""CSV inputs for the command line, result tables, JSON summaries, atomic writes (issue #3)."""

from __future__ import annotations

import json
import math
import os
import re
import stat

import numpy as np
import pytest

from myotendon.errors import ParameterError
from myotendon.io import (
    atomic_path,
    read_signal_csv,
    read_table_csv,
    write_json,
    write_table_csv,
)

T = np.linspace(0.0, 0.2, 5)


def _csv(tmp_path, text: str, name: str = "in.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_signal_interpolated_onto_steps(tmp_path):
    path = _csv(tmp_path, "# a comment\ntime,VAS,SOL\n\n0.0,0.0,1.0\n0.2,1.0,0.0\n")
    out = read_signal_csv(path, ["SOL", "VAS"], T)
    np.testing.assert_allclose(out[:, 1], T / 0.2)
    np.testing.assert_allclose(out[:, 0], 1.0 - T / 0.2)


def test_signal_single_row_is_held_and_extra_columns_ignored(tmp_path, caplog):
    path = _csv(tmp_path, "time, VAS, TA\n0, 0.3, 0.9\n")
    with caplog.at_level("INFO", logger="myotendon.io"):
        out = read_signal_csv(path, ["VAS"], T)
    assert out.shape == (5, 1) and np.all(out == 0.3)
    assert "ignoring column(s) TA" in caplog.text


@pytest.mark.parametrize(("text", "message"), [
    ("", r"line 1: empty file"),
    ("# only a comment\n", r"line 1: empty file"),
    ("t,VAS\n0,1\n", r"line 1, column 1: the first column must be 'time', got 't'"),
    ("time,VAS,VAS\n0,1,1\n", r"line 1, column 3: column 'VAS' appears twice"),
    ("time,,VAS\n0,1,1\n", r"line 1, column 2: empty column name"),
    ("time\n0\n", r"line 1: needs a column per muscle"),
    ("time,VAS\n", r"line 2: no data rows"),
    ("time,VAS\n0,0.1\n0.1,abc\n", r"line 3, column 2 \('VAS'\): 'abc' is not a number"),
    ("time,VAS\n0,0.1\n0.1\n", r"line 3: expected 2 values \(time, VAS\), got 1"),
    ("time,VAS\n0,nan\n", r"line 2, column 2 \('VAS'\): 'nan' is not finite"),
    ("time,VAS\n0,0.1\n0.3,0.2\n0.2,0.1\n", r"line 4, column 1 \('time'\): time must increase, got 0.2 after 0.3"),
    ("time,VAS\n0,0.1\n0.2,1.5\n", r"line 3, column 2 \('VAS'\): excitation must be in \[0, 1\], got 1.5"),
    ("time,SOL\n0,0.1\n", r"line 1: no column for muscle\(s\) 'VAS'; columns: time, SOL"),
    ("time,VAS\n0,0.1\n0.1,0.2\n", r"covers 0..0.1 s but the simulation needs 0..0.2 s"),
])
def test_signal_errors_name_file_line_column(tmp_path, text, message):
    path = _csv(tmp_path, text)
    with pytest.raises(ParameterError, match=message) as info:
        read_signal_csv(path, ["VAS"], T, quantity="excitation", low=0.0, high=1.0)
    assert str(path) in str(info.value)


def test_signal_missing_file_and_directory(tmp_path):
    with pytest.raises(ParameterError, match="no such file"):
        read_signal_csv(tmp_path / "nope.csv", ["VAS"], T)
    with pytest.raises(ParameterError, match="is a directory"):
        read_signal_csv(tmp_path, ["VAS"], T)


def test_signal_open_lower_bound(tmp_path):
    path = _csv(tmp_path, "time,VAS\n0,0\n")
    with pytest.raises(ParameterError, match=r"l_mtu must be in \(0, 10\] m, got 0"):
        read_signal_csv(path, ["VAS"], T, quantity="l_mtu", low=0.0, high=10.0, low_open=True, unit="m")


def test_table_round_trip(tmp_path):
    path = tmp_path / "t.csv"
    cols = {"muscle": np.array(["VAS", "SOL"]), "force": np.array([6000.0, 1.0 / 3.0])}
    assert write_table_csv(path, cols, {"force": "N"}, title="demo") == [path, tmp_path / "t.json"]
    back, meta = read_table_csv(path)
    assert back["muscle"].tolist() == ["VAS", "SOL"]
    np.testing.assert_array_equal(back["force"], cols["force"])     # exactly
    assert meta == {"title": "demo", "units": {"muscle": "", "force": "N"}}
    assert path.read_text().splitlines()[0] == "muscle,force"
    assert json.loads((tmp_path / "t.json").read_text()) == {"written_by": "myotendon", **meta}


AWKWARD = [0.1, 0.003, 1.0 / 3.0, -0.0, 5e-324, 1e300, -2.2250738585072014e-308, np.pi * 1e-17, 6000.0]


def test_table_opens_with_default_options_and_numbers_are_shortest(tmp_path):
    # what pandas.read_csv, a spreadsheet or numpy do with no options: the first line is the
    # header, every other line a row; no metadata line to skip
    import csv

    path = tmp_path / "t.csv"
    write_table_csv(path, {"muscle": np.array(["M"] * len(AWKWARD)), "x": np.array(AWKWARD)},
                    {"x": "m"}, title="odd")
    rows = list(csv.DictReader(path.open(newline="")))
    assert [r["x"] for r in rows] == [repr(v) for v in AWKWARD]
    assert [float(r["x"]) for r in rows] == AWKWARD
    assert "0.003" in path.read_text() and "0.0030000000000000001" not in path.read_text()
    back = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert back.dtype.names == ("muscle", "x")
    np.testing.assert_array_equal(back["x"], AWKWARD)
    cols, _ = read_table_csv(path)
    np.testing.assert_array_equal(cols["x"], AWKWARD)


def test_table_without_sidecar_still_loads(tmp_path):
    path = _csv(tmp_path, "muscle,force\nVAS,6000.0\n")
    cols, meta = read_table_csv(path)
    assert meta == {} and cols["force"].tolist() == [6000.0]


def test_bad_sidecar_names_itself(tmp_path):
    path = _csv(tmp_path, "a,b\n1,2\n", "t.csv")
    (tmp_path / "t.json").write_text('{"title": "x",\n "units": }\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=rf"{re.escape(str(tmp_path / 't.json'))}: line 2: metadata is not valid JSON"):
        read_table_csv(path)
    (tmp_path / "t.json").write_text("[1, 2]\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="metadata must be a JSON object, got list"):
        read_table_csv(path)


def test_a_table_named_json_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="must not end in .json"):
        write_table_csv(tmp_path / "t.json", {"a": np.zeros(1)})


def test_table_functions_are_the_bottom_layers_re_exported():
    # the experiments layer writes tables without importing io (DESIGN "Layers")
    from myotendon import files, io

    assert io.write_table_csv is files.write_table_csv and io.read_table_csv is files.read_table_csv


def test_table_rejects_commas_and_ragged(tmp_path):
    with pytest.raises(ParameterError, match=r"column 'muscle' must not hold commas.*got 'A,B' \(it contains a comma\)"):
        write_table_csv(tmp_path / "t.csv", {"muscle": np.array(["A,B"])})
    for cell, problem in [("A\tB", "a tab"), ("A\nB", "a newline"), ('A"B', "a double quote"),
                          ("A\x00B", "the control character U+0000"), ("A\u2028B", "U+2028")]:
        with pytest.raises(ParameterError, match=re.escape(problem)):
            write_table_csv(tmp_path / "t.csv", {"muscle": np.array([cell])})
    with pytest.raises(ParameterError, match=r"the name of column 2 must be .*got 'f,x' \(it contains a comma\)"):
        write_table_csv(tmp_path / "t.csv", {"muscle": np.array(["A"]), "f,x": np.zeros(1)})
    with pytest.raises(ParameterError, match="one length"):
        write_table_csv(tmp_path / "t.csv", {"a": np.zeros(2), "b": np.zeros(3)})
    assert not any(tmp_path.iterdir())


def test_read_table_reports_line(tmp_path):
    path = _csv(tmp_path, "a,b\n1,2\n3\n")
    with pytest.raises(ParameterError, match="line 3: expected 2 values, got 1"):
        read_table_csv(path)


def test_json_has_no_nan(tmp_path):
    path = tmp_path / "s.json"
    write_json(path, {"x": math.nan, "y": np.float64(2.5), "z": np.arange(2), "w": [math.inf]})
    assert json.loads(path.read_text()) == {"x": None, "y": 2.5, "z": [0, 1], "w": [None]}


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="boom"), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_atomic_path_file_mode_follows_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_path(tmp_path / "x.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "x.txt").stat().st_mode) == 0o644


def test_a_users_json_beside_a_table_is_never_replaced(tmp_path):
    # the sidecar of x.csv is x.json: a file of that name that we did not write is the user's
    from myotendon.errors import ParameterError
    from myotendon.files import write_csv

    mine = tmp_path / "x.json"
    mine.write_text('{"my": "notes"}\n')
    with pytest.raises(ParameterError, match="x.json exists and was not written by myotendon"):
        write_csv(tmp_path / "x.csv", ["time"], np.zeros((1, 1)), meta={"dt": 1})
    assert mine.read_text() == '{"my": "notes"}\n' and not (tmp_path / "x.csv").exists()
    (tmp_path / "y.json").write_text("not json at all")
    with pytest.raises(ParameterError, match="y.json exists"):
        write_csv(tmp_path / "y.csv", ["time"], np.zeros((1, 1)), meta={})
    # ours is replaced, and read back without the mark
    write_csv(tmp_path / "z.csv", ["time"], np.zeros((1, 1)), meta={"dt": 1})
    write_csv(tmp_path / "z.csv", ["time"], np.zeros((1, 1)), meta={"dt": 2})
    from myotendon.files import read_sidecar
    assert read_sidecar(tmp_path / "z.csv") == {"dt": 2}


def test_a_killed_writers_temp_files_are_deleted_by_the_next_write_not_a_live_ones(tmp_path):
    import os
    import subprocess
    import sys

    from myotendon import files

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".x.csv.{pid}.k2j3h4.tmp.csv"
    live = tmp_path / f".y.png.{os.getppid()}.a1b2c3.tmp.png"
    other = tmp_path / ".hidden_but_not_ours.csv"
    for p in (stale, live, other):
        p.write_text("half")
    assert files.TEMP_PATTERN.match(stale.name) and not files.TEMP_PATTERN.match(other.name)
    files._CLEANED.discard(tmp_path.resolve())
    files.atomic_write(tmp_path / "z.txt", "done")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, other.name, "z.txt"])
