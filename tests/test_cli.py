"""The ``myotendon`` command (issue #3): each subcommand on a small case, and each error case."""

from __future__ import annotations

import json
import re
import sys
import types

import click
import numpy as np
import pytest
from click.testing import CliRunner

from myotendon.viz import report
from myotendon.cli import main
from myotendon.io import read_table_csv
from myotendon.trajectory import Trajectory


def run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def _no_temp_files(folder) -> None:
    leftovers = [p.name for p in folder.rglob("*") if p.name.startswith(".") or p.suffix == ".tmp"]
    assert leftovers == []


# --- each subcommand --------------------------------------------------------------------------


def test_presets(tmp_path, gh2010):
    r = run("presets", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[0].split()[:3] == ["muscle", "f_max", "[N]"]
    assert "VAS" in r.stdout and "6000" in r.stdout
    cols, meta = read_table_csv(tmp_path / "presets.csv")
    assert cols["name"].tolist() == list(gh2010.names)
    np.testing.assert_array_equal(cols["f_max"], gh2010.f_max)
    assert meta["units"]["l_opt"] == "m"
    summary = json.loads((tmp_path / "presets_summary.json").read_text())
    assert summary["muscles"]["SOL"]["v_max"] == 6.0
    assert (tmp_path / "presets.png").read_bytes()[:4] == b"\x89PNG"
    _no_temp_files(tmp_path)


def test_curves(tmp_path):
    r = run("curves", "--muscle", "SOL,TA", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    for name in ("SOL", "TA"):
        summary = json.loads((tmp_path / f"curves_{name}_summary.json").read_text())
        assert summary["key_points"]["f_L(1)"] == 1.0
        assert summary["key_points"]["f_V(1)"] == 1.5
        assert (tmp_path / f"curves_{name}.png").stat().st_size > 10_000
    cols, _ = read_table_csv(tmp_path / "curves_SOL.csv")
    assert cols["f_se"][np.argmin(np.abs(cols["strain"] - 0.04))] == pytest.approx(1.0, abs=0.02)
    assert "f_V(-1)" in r.stdout


def test_experiment_isotonic(tmp_path):
    r = run("experiment", "isotonic", "--muscle", "VAS", "--loads", "0,0.5,1.2", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    assert "pass" in r.stdout and "shortening_max_error_pct" in r.stdout
    cols, _ = read_table_csv(tmp_path / "isotonic_points.csv")
    assert cols["load_norm"].tolist() == [0.0, 0.5, 1.2]
    assert cols["v_norm"][0] == pytest.approx(-1.0, abs=1e-9)
    assert cols["v_norm"][1] == pytest.approx(-0.142857, abs=2e-3)
    s = json.loads((tmp_path / "isotonic_summary.json").read_text())
    assert s["passed"] is True and s["settings"]["loads_f_max"] == [0.0, 0.5, 1.2]
    assert (tmp_path / "isotonic.png").exists() and (tmp_path / "isotonic_traces.csv").exists()
    _no_temp_files(tmp_path)


def test_experiment_isometric(tmp_path):
    r = run("experiment", "isometric", "--muscle", "SOL", "--activations", "1", "--lengths", "0.8,1,1.2",
            "--out", tmp_path)
    assert r.exit_code == 0, r.output
    cols, _ = read_table_csv(tmp_path / "isometric_points.csv")
    assert cols["force"][1] == pytest.approx(4000.0, rel=1e-4)
    assert json.loads((tmp_path / "isometric_summary.json").read_text())["max_abs_error_pct"] < 0.5


@pytest.mark.parametrize(("name", "extra", "table"), [
    ("isokinetic", ["--speeds", "-0.5,0.5"], "isokinetic_points.csv"),
    ("twitch", ["--pulse", "0.01"], "twitch_traces.csv"),
    ("tetanus", ["--stimulus", "0.1"], "tetanus_traces.csv"),
])
def test_experiment_others(tmp_path, name, extra, table):
    r = run("experiment", name, "--muscle", "VAS", *extra, "--out", tmp_path)
    assert r.exit_code == 0, r.output
    cols, _ = read_table_csv(tmp_path / table)
    assert set(cols["muscle"].tolist()) == {"VAS"}
    s = json.loads((tmp_path / f"{name}_summary.json").read_text())
    if name == "tetanus":
        assert s["per_muscle"]["VAS"]["a_rise_63_s"] == pytest.approx(0.01, rel=0.01)
        assert s["settings"]["stimulus_s"] == pytest.approx(0.1)
    if name == "twitch":
        assert s["per_muscle"]["VAS"]["a_peak"] == pytest.approx(1 - np.exp(-1.0), rel=1e-6)
    if name == "isokinetic":
        assert s["crossings"] == 2


def test_simulate_values(tmp_path):
    r = run("simulate", "--muscles", "VAS,SOL", "--l-mtu", "0.32,0.31", "--excitation", "0.5",
            "--duration", "0.2", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    tr = Trajectory.from_csv(tmp_path / "simulate.csv")
    assert tr.names == ("VAS", "SOL") and tr.t[-1] == pytest.approx(0.2)
    np.testing.assert_allclose(tr.a[-1], 0.5)
    np.testing.assert_allclose(tr.l_mtu[0], [0.32, 0.31])
    s = json.loads((tmp_path / "simulate_summary.json").read_text())
    assert s["per_muscle"]["VAS"]["final_force_N"] == pytest.approx(tr.f_se[-1, 0])
    assert (tmp_path / "simulate.sto").read_text().startswith("myotendon")
    assert "peak_force_N" in r.stdout
    # a plain CSV (header first), its metadata beside it
    assert (tmp_path / "simulate.csv").read_text().startswith("time,u:VAS,u:SOL,")
    assert json.loads((tmp_path / "simulate.json").read_text())["units"]["f_se"] == "N"
    assert f"wrote 5 file(s) to {tmp_path}" in r.stdout


def test_simulate_csv_inputs(tmp_path):
    (tmp_path / "l.csv").write_text("time,VAS\n0,0.31\n0.1,0.30\n")
    (tmp_path / "u.csv").write_text("time,VAS\n0,0.02\n0.05,0.52\n0.1,1\n")
    r = run("simulate", "--muscles", "VAS", "--l-mtu", tmp_path / "l.csv", "--excitation", tmp_path / "u.csv",
            "--duration", "0.1", "--dt", "0.001", "--method", "rk4", "--out", tmp_path / "out")
    assert r.exit_code == 0, r.output
    tr = Trajectory.from_csv(tmp_path / "out" / "simulate.csv")
    assert tr.l_mtu[50, 0] == pytest.approx(0.305)
    assert tr.u[25, 0] == pytest.approx(0.27)
    assert tr.meta["method"] == "rk4"


def test_simulate_muscle_file(tmp_path):
    (tmp_path / "m.toml").write_text('[[muscle]]\nname = "BIC"\nf_max = 600.0\nl_opt = 0.12\n'
                                     'l_slack = 0.2\nv_max = 10.0\n')
    r = run("simulate", "--muscles", tmp_path / "m.toml", "--duration", "0.05", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    assert Trajectory.from_csv(tmp_path / "simulate.csv").names == ("BIC",)


def test_demo(tmp_path):
    r = run("demo", "--out", tmp_path, "--no-arm")
    assert r.exit_code == 0, r.output
    html = (tmp_path / "index.html").read_text()
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 9  # presets, 2 curves, 5 classic experiments, energy
    for png in pngs:
        assert f"src='{png}'" in html
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert all(c["ok"] for c in summary["checks"]) and len(summary["checks"]) == 8
    assert summary["experiments"]["isotonic"]["shortening_max_error_pct"] <= 1.0
    assert "isotonic lengthening" in r.stdout
    # the reflex walker: 10 s of the 2006 gains, its gait figures, metrics and cost of transport
    walker = sorted(p.name for p in (tmp_path / "walker").glob("*.png"))
    assert walker == ["gait_activations.png", "gait_angles.png", "gait_grf.png",
                      "gait_metabolic.png"]
    for png in walker:
        assert f"src='walker/{png}'" in html
    m = summary["walker"]["metrics"]
    assert m["time"] == 10.0 and m["fall"] is None and m["strides"] >= 2
    assert 2.0 < m["cost_of_transport"] < 6.0 and "cost of transport" in html
    assert "walker: gross cost of transport" in r.stdout
    _no_temp_files(tmp_path)
    # its video, rendered by MuJoCo, shown in the page (where an OpenGL back end works)
    video = summary["walker"]["video"]
    if video is None:
        pytest.skip("no OpenGL back end for offscreen rendering here: the walker's video is left out")
    assert video in ("walk.mp4", "walk_3d.gif") and (tmp_path / "walker" / video).stat().st_size > 10_000
    assert f"walker/{video}" in html


# --- the arm model hook -----------------------------------------------------------------------


def _fake_arm(out_dir, progress=False):
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    fig = Figure()
    fig.add_subplot().plot([0, 1])
    fig.savefig(out_dir / "arm.png")
    (out_dir / "arm.csv").write_text("time\n0.0\n")
    return [("arm.png", "A fake arm.", ["arm.csv"])]


def test_demo_includes_arm_figures(tmp_path, monkeypatch, gh2010):
    monkeypatch.setattr(report, "_find_arm", lambda: (_fake_arm, ""))
    out = report.build_demo(tmp_path, muscles=gh2010.select(["VAS", "SOL"]), curve_muscles=["VAS"],
                            experiments=["twitch"], walker=False)
    assert out["failures"] == []
    html = (tmp_path / "index.html").read_text()
    assert "src='arm/arm.png'" in html and "A fake arm." in html and "href='arm/arm.csv'" in html
    assert out["n_figures"] == 1 + 1 + 1 + 1


def test_demo_arm_failure_is_reported(tmp_path, monkeypatch, gh2010):
    def broken(out_dir, progress=False):
        raise RuntimeError("no tendon sites")

    monkeypatch.setattr(report, "_find_arm", lambda: (broken, ""))
    out = report.build_demo(tmp_path, muscles=gh2010.select(["TA"]), curve_muscles=[], experiments=[],
                            walker=False)
    assert out["failures"] == ["arm demo failed: RuntimeError: no tendon sites"]
    assert "The arm model failed: no tendon sites" in (tmp_path / "index.html").read_text()


def test_a_command_whose_module_cannot_be_imported_is_left_out_and_says_why(monkeypatch):
    from myotendon.cli.main import _Group

    monkeypatch.setitem(_Group.lazy, "run", ("myotendon._no_such_module", "run"))
    listed = run("--help").stdout.split("Commands:")[1].split()
    assert "run" not in listed and "simulate" in listed
    r = run("run")
    assert r.exit_code == 2 and "the 'run' command is not available: No module named" in r.stderr

    @click.command()
    def fake():
        """A fake run command."""
        click.echo("ran")

    module = types.ModuleType("myotendon._fake_run")
    module.run = fake
    monkeypatch.setitem(sys.modules, "myotendon._fake_run", module)
    monkeypatch.setitem(_Group.lazy, "run", ("myotendon._fake_run", "run"))
    assert "A fake run command" in run("--help").stdout.split("Commands:")[1]
    assert run("run").stdout == "ran\n"


# --- help, version, logging -------------------------------------------------------------------


@pytest.mark.parametrize("cmd", ["presets", "curves", "experiment", "simulate", "demo"])
def test_help_has_an_example(cmd):
    r = run(cmd, "--help")
    assert r.exit_code == 0
    assert "Example" in r.stdout and f"myotendon {cmd}" in r.stdout and "--out" in r.stdout


def test_version_and_verbose(tmp_path):
    assert run("--version").stdout.strip() == "myotendon, version 0.1.0"
    r = run("-v", "presets", "--out", tmp_path)
    assert "wrote" in r.stderr and "presets.csv" in r.stderr
    assert "INFO" not in r.stdout


# --- errors: message and exit code --------------------------------------------------------------


@pytest.mark.parametrize(("args", "message"), [
    (["curves", "--muscle", "VSA"], "unknown muscle 'VSA'; known: SOL, TA, GAS, VAS, HAM, GLU, HFL (did you mean 'VAS'?)"),
    (["experiment", "twitch", "--muscle", "VAS,SOLL"], "did you mean 'SOL'?"),
    (["simulate", "--muscles", "VASS"], "did you mean 'VAS'?"),
    (["experiment", "isotonic", "--loads", "0,2"], "Invalid value for '--loads': 2 is not in the allowed range [0, 1.45] F_max"),
    (["experiment", "isometric", "--activations", "0.5,x"], "Invalid value for '--activations': 'x' is not a number"),
    (["experiment", "isokinetic", "--speeds", "0"], "speeds must be non-zero"),
    (["experiment", "isotonic", "--activations", "0.5"], "--activations applies to the isometric experiment, not isotonic"),
    (["experiment", "isotonic", "--plot-muscle", "XYZ"], "Invalid value for '--plot-muscle': unknown muscle 'XYZ'"),
    (["experiment", "walk"], "'walk' is not one of"),
    (["simulate", "--dt", "0"], "Invalid value for '--dt': 0.0 is not in the range 0.0<x<=0.01"),
    (["simulate", "--duration", "-1"], "Invalid value for '--duration'"),
    (["simulate", "--excitation", "1.5"], "Invalid value for '--excitation': excitation must be in [0, 1], got 1.5"),
    (["simulate", "--l-mtu", "0.3,0.3"], "expected one value or 1 (one per muscle: VAS), got 2"),
    (["simulate", "--l-mtu", "abc"], "'abc' is not a number or a .csv file"),
    (["simulate", "--method", "heun"], "'heun' is not one of"),
    (["simulate", "--excitation", "missing.csv"], "file 'missing.csv' does not exist"),
    (["simulate", "--muscles", "missing.toml"], "muscle file 'missing.toml' does not exist"),
])
def test_usage_errors_exit_2(tmp_path, args, message):
    r = run(*args, "--out", tmp_path)
    assert r.exit_code == 2
    assert message in r.output
    assert not any(tmp_path.iterdir())          # nothing written


def test_malformed_csv_names_file_line_column(tmp_path):
    bad = tmp_path / "u.csv"
    bad.write_text("time,VAS\n0,0.1\n0.1,abc\n")
    r = run("simulate", "--excitation", bad, "--duration", "0.1", "--out", tmp_path / "out")
    assert r.exit_code == 2
    assert f"{bad}: line 3, column 2 ('VAS'): 'abc' is not a number" in r.output
    assert not (tmp_path / "out").exists()


def test_malformed_toml(tmp_path):
    bad = tmp_path / "m.toml"
    bad.write_text("[[muscle]]\nname = \n")
    r = run("presets", "--muscles", bad, "--out", tmp_path / "out")
    assert r.exit_code == 2
    assert f"{bad}: not valid TOML" in r.output


def test_toml_errors_are_usage_errors_naming_the_file(tmp_path):
    latin = tmp_path / "latin.toml"
    latin.write_bytes('[[muscle]]\nname = "BÍC"\n'.encode("latin-1"))
    r = run("presets", "--muscles", latin, "--out", tmp_path / "out")
    assert r.exit_code == 2 and f"{latin}: not a UTF-8 text file" in r.output
    shapes = tmp_path / "shapes.toml"
    shapes.write_text('[shapes]\ntau = 0.02\n[[muscle]]\nname = "BIC"\nf_max = 600.0\nl_opt = 0.12\n'
                      'l_slack = 0.2\nv_max = 10.0\n')
    r = run("simulate", "--muscles", shapes, "--out", tmp_path / "out")
    assert r.exit_code == 2 and "did you mean 'shape' for 'shapes'?" in r.output
    assert not (tmp_path / "out").exists()


def test_a_run_too_large_for_memory_is_a_one_line_usage_error(tmp_path):
    r = run("simulate", "--duration", "3600", "--dt", "1e-9", "--out", tmp_path / "out")
    assert r.exit_code == 2
    message = r.stderr.strip().splitlines()[-1]
    assert message.startswith("Error: the run would need 288 TiB of memory") and "MEMORY_MAX = 2 GiB" in message
    assert "(--every >= " in message and "record=" not in message
    assert not (tmp_path / "out").exists()
    # a CSV input counts too: held at every step time, it cannot be thinned by --every
    (tmp_path / "u.csv").write_text("time,VAS\n0,1\n3600,1\n")
    r = run("simulate", "--excitation", tmp_path / "u.csv", "--duration", "3600", "--dt", "1e-6",
            "--every", "1000000", "--out", tmp_path / "out")
    assert r.exit_code == 2 and re.search(r"GiB for 1 CSV input\(s\) at the 3\d{9} step times", r.stderr)
    assert "--every >=" not in r.stderr and "take fewer steps" in r.stderr


def test_absurd_values_warn_in_one_line_on_stderr(tmp_path):
    import warnings

    before = warnings.showwarning
    r = run("simulate", "--muscles", "VAS", "--l-mtu", "1.0", "--duration", "0.05", "--out", tmp_path)
    assert r.exit_code == 0
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
    assert lines == [ln for ln in r.stderr.splitlines() if "warning" in ln.lower()]     # nothing else
    assert len(lines) == 1 and lines[0].startswith("warning: tendon force above 9 F_max")
    assert "muscle 'VAS' 163 F_max at t=0 s (l_mtu = 1 m" in lines[0] and "warning" not in r.stdout
    assert run("-q", "simulate", "--muscles", "VAS", "--l-mtu", "1.0", "--duration", "0.05",
               "--out", tmp_path, "--overwrite").stderr == ""
    cm = tmp_path / "cm.toml"
    cm.write_text('[[muscle]]\nname = "BIC"\nf_max = 600.0\nl_opt = 12\nl_slack = 0.2\nv_max = 10.0\n')
    r = run("presets", "--muscles", cm, "--out", tmp_path / "p")
    assert r.exit_code == 0
    assert f"warning: {cm}: muscle 'BIC': l_opt = 12.0 m is above 1 m" in r.stderr
    assert warnings.showwarning is before      # restored when the command ends


def test_a_non_finite_force_exits_1(tmp_path):
    huge = tmp_path / "huge.toml"
    huge.write_text('[[muscle]]\nname = "HUGE"\nf_max = 1e308\nl_opt = 0.08\nl_slack = 0.23\nv_max = 12.0\n')
    r = run("simulate", "--muscles", huge, "--l-mtu", "0.5", "--duration", "0.01", "--out", tmp_path / "o")
    assert r.exit_code == 1
    assert "FloatingPointError: muscle 'HUGE': f_pe is inf N at t=0.0 s" in r.stderr
    assert not (tmp_path / "o" / "simulate.csv").exists()


def test_failure_exits_1_and_leaves_no_partial_files(tmp_path):
    r = run("simulate", "--l-mtu", "0.1", "--formulation", "geyer2003", "--out", tmp_path)
    assert r.exit_code == 1
    assert "EquilibriumError: muscle 'VAS': no static equilibrium" in r.output
    assert list(tmp_path.iterdir()) == []


def test_out_is_a_file(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    r = run("presets", "--out", target)
    assert r.exit_code == 2
    assert "'--out'" in r.output
