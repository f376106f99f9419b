"""Every subcommand through a table of bad inputs (issue #9): bad paths, output folders that
cannot be written, malformed files, absurd numbers. Each gives one error line, no traceback,
the exit code of the one policy (2: usage, 1: failure) and no file written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from myotendon.cli import main

COMMANDS = {
    "presets": ["presets"],
    "curves": ["curves"],
    "experiment": ["experiment", "twitch", "--muscle", "VAS"],
    "simulate": ["simulate", "--duration", "0.01"],
    "run": ["run", "hanging_mass", "--duration", "0.01"],
    "demo": ["demo"],
}


@pytest.fixture
def files(tmp_path) -> dict[str, Path]:
    """Bad input files, and paths that are no output folder."""
    f = {
        "bad.csv": tmp_path / "bad.csv", "binary.csv": tmp_path / "binary.csv",
        "short.csv": tmp_path / "short.csv", "bad.toml": tmp_path / "bad.toml",
        "a_file": tmp_path / "a_file",
    }
    f["bad.csv"].write_text("time,VAS,lifter\n0,0.1,0.1\n0.1,abc,0.1\n")
    f["binary.csv"].write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    f["short.csv"].write_text("time,VAS,lifter\n0,0.1,0.1\n0.001,0.1,0.1\n")
    f["bad.toml"].write_text("[[muscle]]\nname = \n")
    f["a_file"].write_text("x")
    return f


def _readonly_folder(tmp_path: Path) -> Path | None:
    """A folder this process cannot write into: a mode-555 one, or for root (whom modes do not
    stop) /sys/fs, where even root cannot create a file."""
    if os.geteuid() != 0:
        ro = tmp_path / "readonly"
        ro.mkdir()
        ro.chmod(0o555)
        return ro
    sysfs = Path("/sys/fs")
    try:
        (sysfs / ".myotendon-probe").touch()
    except OSError:
        return sysfs
    return None


def invoke(args: list[str]):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def check_one_error(r, code: int, message: str) -> None:
    assert r.exit_code == code, r.output
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1, r.stderr
    assert message in errors[0], r.stderr
    assert "Traceback" not in r.output


OUT_CASES = [
    ("a_file", "exists and is not a folder"),
    ("/dev/full", "exists and is not a folder"),
    ("a_file/sub", "is not a folder"),
    ("readonly", "cannot write into"),
]


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("out", "message"), OUT_CASES)
def test_an_output_folder_that_cannot_be_written_is_a_usage_error(command, out, message, files, tmp_path):
    if out == "readonly":
        target = _readonly_folder(tmp_path)
        if target is None:
            pytest.skip("no folder that this (root) process cannot write into")
    elif out == "/dev/full":
        if not Path("/dev/full").exists():
            pytest.skip("no /dev/full on this machine")
        target = Path(out)
    else:
        target = files["a_file"] if out == "a_file" else files["a_file"] / "sub"
    before = sorted(tmp_path.rglob("*"))
    check_one_error(invoke(COMMANDS[command] + ["--out", target]), 2, message)
    assert sorted(tmp_path.rglob("*")) == before


def _bad_inputs(f: dict[str, Path]) -> list[tuple[str, list, int, str]]:
    muscles = [("missing.toml", "does not exist"), (f["bad.toml"], "not valid TOML"),
               ("XYZ", "unknown muscle 'XYZ'"), ("VAS,VAS", "a muscle is named twice")]
    rows = []
    for cmd in ("presets", "curves", "experiment", "simulate"):
        base = COMMANDS[cmd]
        rows += [(cmd, base + ["--muscles", spec], 2, msg) for spec, msg in muscles]
    sim, run_ = COMMANDS["simulate"], COMMANDS["run"]
    rows += [
        ("simulate", sim + ["--excitation", f["bad.csv"]], 2, "line 3, column 2 ('VAS'): 'abc' is not a number"),
        ("simulate", sim + ["--l-mtu", f["binary.csv"]], 2, "not a text (UTF-8) file"),
        ("simulate", sim + ["--excitation", "missing.csv"], 2, "file 'missing.csv' does not exist"),
        ("simulate", ["simulate", "--duration", "0.1", "--excitation", f["short.csv"]], 2,
         "the time column covers 0..0.001 s but the simulation needs 0..0.1 s"),
        ("simulate", sim + ["--excitation", "inf"], 2, "excitation must be in [0, 1], got inf"),
        ("simulate", sim + ["--excitation", "nan"], 2, "excitation must be in [0, 1], got nan"),
        ("simulate", sim + ["--l-mtu", "-1"], 2, "l_mtu must be in (0, 10] m, got -1"),
        ("simulate", sim + ["--activation", "2"], 2, "activation must be in [0, 1], got 2"),
        ("simulate", sim + ["--activation", f["bad.csv"]], 2, "not a file"),
        ("simulate", sim + ["--duration", "1e300"], 2, "'--duration'"),
        ("simulate", sim + ["--duration", "nan"], 2, "'--duration'"),
        ("simulate", sim + ["--dt", "1e-300"], 2, "the run would need"),
        ("simulate", sim + ["--every", "0"], 2, "'--every'"),
        ("simulate", sim + ["--dt", "0.1"], 2, "0.1 is not in the range 0.0<x<=0.01"),
        ("experiment", ["experiment", "isotonic", "--loads", "1e400"], 2, "1e400 is not in the allowed range"),
        ("experiment", ["experiment", "twitch", "--pulse", "0"], 2, "'--pulse'"),
        ("experiment", ["experiment", "twitch", "--muscle", "VAS", "--plot-muscle", "SOL"], 2,
         "unknown muscle 'SOL'"),
        ("run", ["run", "missing.xml"], 2, "neither a built-in model"),
        ("run", run_ + ["--muscles", "missing.toml"], 2, "does not exist"),
        ("run", run_ + ["--muscles", f["bad.toml"]], 2, "not valid TOML"),
        ("run", run_ + ["--excitation", f["bad.csv"]], 2, "'abc' is not a number"),
        ("run", run_ + ["--excitation", f["binary.csv"]], 2, "not a text (UTF-8) file"),
        ("run", ["run", "hanging_mass", "--duration", "0.1", "--excitation", f["short.csv"]], 2,
         "the time column covers"),
        ("run", run_ + ["--excitation", "nan"], 2, "must be in [0, 1], got nan"),
        ("run", run_ + ["--duration", "inf"], 2, "'--duration'"),
        ("run", run_ + ["--dt", "1"], 2, "'--dt'"),
        ("run", run_ + ["--every", "-1"], 2, "'--every'"),
        ("run", run_ + ["--key", "nokey"], 2, "nokey"),
        ("simulate", ["simulate", "--muscles", "VAS", "--l-mtu", "0.1", "--formulation", "geyer2003",
                      "--duration", "0.01"], 1, "EquilibriumError: muscle 'VAS'"),
    ]
    return rows


def test_every_subcommand_meets_the_table_of_bad_inputs(files, tmp_path):
    rows = _bad_inputs(files)
    assert {r[0] for r in rows} | {"demo"} == set(COMMANDS)  # (demo takes no inputs but --out)
    for n, (cmd, args, code, message) in enumerate(rows):
        out = tmp_path / f"out{n}"
        r = invoke(args + ["--out", out])
        try:
            check_one_error(r, code, message)
        except AssertionError as e:
            raise AssertionError(f"{args}: {e}") from None
        assert not out.exists(), args


def test_muscle_and_muscles_are_one_option_and_names_match_ignoring_case(tmp_path):
    for cmd in (["presets"], ["curves"], ["experiment", "twitch"], ["simulate", "--duration", "0.01"]):
        for option in ("--muscle", "--muscles"):
            out = tmp_path / f"{cmd[0]}{option}"
            r = invoke(cmd + [option, "sol", "--out", out])
            assert r.exit_code == 0, (cmd, option, r.output)
    assert "SOL" in (tmp_path / "presets--muscle" / "presets.csv").read_text()
    assert (tmp_path / "curves--muscles" / "curves_SOL.png").exists()


def _full_disk(args: list[str], cwd: Path, limit: int) -> subprocess.CompletedProcess:
    import resource

    def limit_file_size():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "myotendon", *args], cwd=cwd, capture_output=True,
                          text=True, preexec_fn=limit_file_size, timeout=600)


@pytest.mark.parametrize("args", [["presets"], ["simulate", "--duration", "0.05"],
                                  ["run", "hanging_mass", "--duration", "0.05"]])
def test_a_full_disk_is_a_one_line_failure_and_leaves_no_half_file(args, tmp_path):
    # a file-size limit makes every write past 20 kB fail as on a full disk (EFBIG); a first run
    # without it fills Numba's cache, whose writes the limit would stop too
    subprocess.run([sys.executable, "-m", "myotendon", *args, "--out", str(tmp_path / "warm")],
                   cwd=tmp_path, capture_output=True, check=True, timeout=600)
    out = tmp_path / "out"
    r = _full_disk([*args, "--out", str(out)], tmp_path, 20_000)
    assert r.returncode == 1, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and "cannot write into" in errors[0] and "File too large" in errors[0], r.stderr
    assert "Traceback" not in r.stderr
    left = sorted(p.name for p in out.iterdir())
    assert left and not [n for n in left if n.startswith(".")], left     # no temporary file left
    assert all(p.stat().st_size < 20_000 for p in out.iterdir())          # and none cut at the limit
