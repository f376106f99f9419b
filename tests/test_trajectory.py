"""Tests of ``myotendon.trajectory``: the result object, CSV and OpenSim ``.sto`` files."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

from myotendon import simulate
from myotendon.trajectory import DESCRIPTIONS, FIELDS, UNITS, Trajectory, atomic_write


@pytest.fixture(scope="module")
def run(gh2010) -> Trajectory:
    trio = gh2010.select(["VAS", "SOL", "GLU"])
    return simulate(trio, 0.05, 1e-3, lambda t: trio.l_opt + trio.l_slack * (1.0 + 0.2 * t),
                    lambda t: 1.0 if t >= 0.01 else 0.01)


def _sto_table(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    end = lines.index("endheader")
    labels = lines[end + 1].split("\t")
    rows = [[float(v) for v in line.split("\t")] for line in lines[end + 2:]]
    return lines[:end + 1], labels, np.array(rows)


# --- the object --------------------------------------------------------------------------------


def test_fields_units_and_descriptions_cover_every_field():
    assert FIELDS == ("u", "a", "l_mtu", "l_ce", "v_ce", "f_ce", "f_pe", "f_be", "f_se")
    assert set(UNITS) == set(FIELDS) == set(DESCRIPTIONS)
    assert UNITS["l_ce"] == "m" and UNITS["v_ce"] == "m/s" and UNITS["f_se"] == "N"


def test_attribute_access_and_one_muscle(run):
    assert run.fields == FIELDS
    np.testing.assert_array_equal(run.f_se, run.data["f_se"])
    sol = run.muscle("SOL")
    assert set(sol) == set(FIELDS)
    np.testing.assert_array_equal(sol["l_ce"], run.l_ce[:, 1])
    with pytest.raises(KeyError, match=r"unknown muscle 'SOLL'; known: VAS, SOL, GLU \(did you mean 'SOL'\?\)"):
        run.muscle("SOLL")
    with pytest.raises(AttributeError, match="velocity"):
        run.velocity  # noqa: B018


def test_construction_checks_fields_and_shapes():
    t = np.array([0.0, 0.1])
    with pytest.raises(ValueError, match=r"trajectory field must be one of \[.*\], got 'force'"):
        Trajectory(t=t, names=("VAS",), data={"force": np.zeros((2, 1))})
    with pytest.raises(ValueError, match=r"field 'a' must have shape \(2, 1\), got \(2, 2\)"):
        Trajectory(t=t, names=("VAS",), data={"a": np.zeros((2, 2))})


# --- CSV ---------------------------------------------------------------------------------------


def test_csv_round_trip_is_bitwise_with_meta(run, tmp_path):
    path = tmp_path / "run.csv"
    run.to_csv(path)
    back = Trajectory.from_csv(path)
    assert back.names == run.names
    assert back.fields == run.fields
    np.testing.assert_array_equal(back.t, run.t)
    for field in FIELDS:
        np.testing.assert_array_equal(back.data[field], run.data[field], err_msg=field)
    assert back.meta == run.meta
    assert back.meta["dt"] == 1e-3 and back.meta["method"] == "implicit"


def test_csv_is_a_plain_table_and_its_metadata_is_beside_it(run, tmp_path):
    # opens with any reader's default options: the first line is the header, then numbers
    import csv
    import json

    path = tmp_path / "run.csv"
    run.to_csv(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("time,u:VAS,") and not any(ln.startswith("#") for ln in lines)
    rows = list(csv.reader(path.open(newline="")))
    assert len(rows) == len(run.t) + 1 and {len(r) for r in rows} == {1 + len(FIELDS) * 3}
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], run.t)
    side = json.loads((tmp_path / "run.json").read_text(encoding="utf-8"))
    assert side["method"] == "implicit" and side["units"]["f_se"] == "N"


def test_csv_numbers_are_the_shortest_exact_form(tmp_path):
    tr = Trajectory(t=np.array([0.0, 0.003]), names=("VAS",), data={"a": np.array([[0.1], [1.0 / 3.0]])})
    path = tmp_path / "t.csv"
    tr.to_csv(path)
    assert path.read_text(encoding="utf-8").splitlines()[1:] == ["0.0,0.1", "0.003,0.3333333333333333"]


def test_csv_without_sidecar_still_loads(run, tmp_path):
    path = tmp_path / "run.csv"
    run.to_csv(path)
    (tmp_path / "run.json").unlink()
    back = Trajectory.from_csv(path)
    assert back.meta == {}
    np.testing.assert_array_equal(back.f_se, run.f_se)


def test_csv_round_trip_of_awkward_numbers(tmp_path):
    values = np.array([[0.1], [1.0 / 3.0], [-0.0], [5e-324], [1e300], [-2.2250738585072014e-308], [np.pi * 1e-17]])
    t = np.arange(len(values)) * 0.1
    tr = Trajectory(t=t, names=("M:1",), data={"v_ce": values, "a": np.abs(values)}, meta={"note": "x,y"})
    path = tmp_path / "odd.csv"
    tr.to_csv(path)
    back = Trajectory.from_csv(path)
    np.testing.assert_array_equal(back.v_ce, values)
    np.testing.assert_array_equal(back.a, np.abs(values))
    np.testing.assert_array_equal(back.t, t)
    assert back.names == ("M:1",) and back.meta == {"note": "x,y"}


def test_csv_of_recorded_subset(run, tmp_path):
    tr = Trajectory(t=run.t, names=run.names, data={"f_se": run.f_se, "a": run.a}, meta=run.meta)
    path = tmp_path / "subset.csv"
    tr.to_csv(path)
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header == "time,a:VAS,a:SOL,a:GLU,f_se:VAS,f_se:SOL,f_se:GLU"
    back = Trajectory.from_csv(path)
    assert back.fields == ("a", "f_se")


def test_csv_columns_are_matched_to_muscles_by_name(tmp_path):
    # a hand-edited file may list the muscles of a field in another order
    path = tmp_path / "order.csv"
    path.write_text("time,a:VAS,a:SOL,l_ce:SOL,l_ce:VAS\n0,0.1,0.2,0.04,0.08\n", encoding="utf-8")
    back = Trajectory.from_csv(path)
    assert back.muscle("VAS")["l_ce"][0] == 0.08
    assert back.muscle("SOL")["l_ce"][0] == 0.04


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


META = '# a comment line before the header (files of earlier versions had one)\n'


def test_from_csv_bad_number_names_file_line_and_column(tmp_path):
    path = _write(tmp_path, "bad.csv", META + "time,a:VAS,a:SOL\n0,0.1,0.2\n0.001,0.3,abc\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*line 4.*column 3"):
        Trajectory.from_csv(path)


def test_from_csv_ragged_row_names_file_and_line(tmp_path):
    path = _write(tmp_path, "ragged.csv", "time,a:VAS,a:SOL\n0,0.1,0.2\n0.001,0.3\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*line 3"):
        Trajectory.from_csv(path)


def test_from_csv_bad_metadata_names_the_sidecar_and_line(tmp_path):
    path = _write(tmp_path, "meta.csv", "time,a:VAS\n0,0.1\n")
    side = _write(tmp_path, "meta.json", '{"method": \n')
    with pytest.raises(ValueError, match=rf"{re.escape(str(side))}: line 1: metadata is not valid JSON"):
        Trajectory.from_csv(path)
    _write(tmp_path, "meta.json", '"implicit"\n')
    with pytest.raises(ValueError, match=rf"{re.escape(str(side))}: line 1: metadata must be a JSON object"):
        Trajectory.from_csv(path)


def test_from_csv_skips_comment_lines_before_the_header(tmp_path):
    path = _write(tmp_path, "old.csv", META + "time,a:VAS\n0,0.1\n")
    back = Trajectory.from_csv(path)
    assert back.a.tolist() == [[0.1]] and back.meta == {}


def test_from_csv_binary_file_names_it(tmp_path):
    path = tmp_path / "bin.csv"
    path.write_bytes(b"time,a:VAS\n\xff\xfe\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: not a text \(UTF-8\) file"):
        Trajectory.from_csv(path)


def test_from_csv_bad_label_names_file_and_column(tmp_path):
    path = _write(tmp_path, "label.csv", "time,a:VAS,force:VAS\n0,0.1,0.2\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: line 1: column 3 'force:VAS' is not <field>:<muscle>"):
        Trajectory.from_csv(path)
    path = _write(tmp_path, "nomuscle.csv", "time,a:VAS,l_ce\n0,0.1,0.2\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: line 1: column 3 'l_ce' is not <field>:<muscle>"):
        Trajectory.from_csv(path)


def test_from_csv_missing_header_names_file_and_line(tmp_path):
    path = _write(tmp_path, "nohdr.csv", "a:VAS\n0.1\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: line 1: expected a header starting with 'time'"):
        Trajectory.from_csv(path)
    path = _write(tmp_path, "nohdr2.csv", META + "0,0.1\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: line 2: expected a header starting with 'time'"):
        Trajectory.from_csv(path)


def test_from_csv_incomplete_columns_name_the_file(tmp_path):
    # l_ce is given for VAS only: the file, not just a shape, must be named
    path = _write(tmp_path, "incomplete.csv", "time,a:VAS,a:SOL,l_ce:VAS\n0,0.1,0.2,0.08\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*l_ce"):
        Trajectory.from_csv(path)


def test_from_csv_missing_file(tmp_path):
    path = tmp_path / "nope.csv"
    with pytest.raises(ValueError, match=rf"cannot read trajectory '{re.escape(str(path))}'"):
        Trajectory.from_csv(path)


# --- OpenSim .sto ------------------------------------------------------------------------------


def test_sto_header_is_opensims(run, tmp_path):
    path = tmp_path / "run.sto"
    run.to_sto(path)
    header, labels, table = _sto_table(path)
    assert "version=1" in header
    assert "inDegrees=no" in header
    assert header[-1] == "endheader"
    n_rows = int(next(h for h in header if h.startswith("nRows=")).split("=")[1])
    n_cols = int(next(h for h in header if h.startswith("nColumns=")).split("=")[1])
    assert n_rows == len(run.t) == table.shape[0]
    assert n_cols == 1 + len(FIELDS) * len(run.names) == table.shape[1] == len(labels)
    assert labels[0] == "time"
    assert "/forceset/VAS/activation" in labels and "/forceset/SOL/fiber_length" in labels
    assert "/forceset/GLU|tendon_force" in labels


def test_sto_table_parses_back_to_the_same_numbers(run, tmp_path):
    path = tmp_path / "run.sto"
    run.to_sto(path)
    _, labels, table = _sto_table(path)
    np.testing.assert_array_equal(table[:, 0], run.t)
    col = {label: j for j, label in enumerate(labels)}
    for j, name in enumerate(run.names):
        np.testing.assert_array_equal(table[:, col[f"/forceset/{name}/activation"]], run.a[:, j])
        np.testing.assert_array_equal(table[:, col[f"/forceset/{name}/fiber_length"]], run.l_ce[:, j])
        np.testing.assert_array_equal(table[:, col[f"/forceset/{name}|tendon_force"]], run.f_se[:, j])
        np.testing.assert_array_equal(table[:, col[f"/forceset/{name}|fiber_velocity"]], run.v_ce[:, j])
    # and the whole table, field by field in file order
    expected = np.hstack([run.t[:, None]] + [run.data[f] for f in FIELDS])
    np.testing.assert_array_equal(table, expected)
    # numpy's own tab-separated reader agrees
    lines = path.read_text(encoding="utf-8").splitlines()
    np.testing.assert_array_equal(np.loadtxt(path, delimiter="\t", skiprows=lines.index("endheader") + 2), expected)


# --- atomic writes -----------------------------------------------------------------------------


@pytest.mark.parametrize("writer", ["to_csv", "to_sto"])
def test_write_into_a_missing_folder_raises_and_leaves_nothing(run, tmp_path, writer):
    target = tmp_path / "no_such_dir" / "run.out"
    with pytest.raises(OSError, match="No such file or directory"):
        getattr(run, writer)(target)
    assert not target.exists()
    assert not target.parent.exists()
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("writer", ["to_csv", "to_sto"])
def test_failed_write_keeps_the_old_file_and_no_temporary(run, tmp_path, monkeypatch, writer):
    target = tmp_path / "run.out"
    target.write_text("old contents\n", encoding="utf-8")

    def broken_replace(src, dst):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr("myotendon.trajectory.os.replace", broken_replace)
    with pytest.raises(OSError, match=r"disk full \(simulated\)"):
        getattr(run, writer)(target)
    assert target.read_text(encoding="utf-8") == "old contents\n"
    assert os.listdir(tmp_path) == ["run.out"]


def test_atomic_write_replaces_whole_files(tmp_path):
    path = tmp_path / "f.txt"
    atomic_write(path, "first\n")
    atomic_write(path, "second\n")
    assert path.read_text(encoding="utf-8") == "second\n"
    assert os.listdir(tmp_path) == ["f.txt"]


def test_written_files_get_the_ordinary_permissions(tmp_path):
    tr = Trajectory(t=np.array([0.0]), names=("VAS",), data={"a": np.array([[0.5]])})
    tr.to_csv(tmp_path / "t.csv")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "t.csv").stat().st_mode & 0o777 == 0o666 & ~mask


def test_sto_loads_in_opensim_itself(tmp_path):
    """OpenSim's own readers (TimeSeriesTable, Storage) load the file with the same numbers.

    Runs where the optional ``bench`` extra is installed; OpenSim is loaded in a subprocess so
    its libraries never share a process with MuJoCo and Numba."""
    import importlib.util
    import subprocess
    import sys

    if importlib.util.find_spec("opensim") is None:
        pytest.skip("OpenSim is not installed (pip install -e '.[bench]')")
    tr = Trajectory(t=np.array([0.0, 0.001, 0.002]), names=("VAS", "SOL"),
                    data={"a": np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]]),
                          "f_se": np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.5]])})
    path = tmp_path / "run.sto"
    tr.to_sto(path)
    code = (
        "import sys, opensim as osim\n"
        "t = osim.TimeSeriesTable(sys.argv[1])\n"
        "print(list(t.getColumnLabels()))\n"
        "print([t.getIndependentColumn()[i] for i in range(t.getNumRows())])\n"
        "print(t.getDependentColumn('/forceset/SOL|tendon_force').to_numpy().tolist())\n"
        "print('rows', osim.Storage(sys.argv[1]).getSize())\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, cwd=tmp_path,
                         check=True, timeout=120).stdout.splitlines()
    assert out[0] == str(["/forceset/VAS/activation", "/forceset/SOL/activation",
                          "/forceset/VAS|tendon_force", "/forceset/SOL|tendon_force"])
    assert out[1] == str([0.0, 0.001, 0.002])
    assert out[2] == str([2.0, 4.0, 6.5])
    assert "rows 3" in out[3:]  # Storage logs an [info] line first
