"""Tests of ``myotendon run`` (the click command), the figures of a coupled run, the animation
and the demo's excitation pattern."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import myotendon.mujoco as mm
from myotendon.cli.run import run
from myotendon.viz.animate import animate
from myotendon.viz.arm_demo import flex_extend_excitation
from myotendon.viz.coupled import save_figures


@pytest.fixture(scope="module")
def mass_files() -> tuple[str, str]:
    xml, table = mm.builtin_paths("hanging_mass")
    return str(xml), str(table)


def test_run_writes_results_figures_and_summary(mass_files, tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], "--excitation",
                                   "0.3", "--duration", "0.2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "lifter" in res.output and f"wrote 14 file(s) to {out}" in res.output
    names = {p.name for p in out.iterdir()}
    assert {"joints.csv", "muscles.csv", "moment_arms.csv", "joints.sto", "muscles.sto",
            "joint_angles.png", "muscle_forces.png", "fibre_lengths.png", "moment_arms.png",
            "summary.json"} <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["excitation"] == "0.3" and summary["meta"]["n_steps"] == 200
    assert summary["muscles"]["lifter"]["f_se_max_N"] > 196.0


def test_run_reads_an_excitation_csv_and_makes_a_gif(mass_files, tmp_path):
    csv = tmp_path / "u.csv"
    csv.write_text("time,lifter\n0,0\n0.05,0.5\n0.1,0.5\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], "--excitation",
                                   str(csv), "--duration", "0.1", "--dt", "0.002", "--out",
                                   str(out)])
    assert res.exit_code == 0, res.output
    u = np.loadtxt(out / "muscles.csv", delimiter=",", skiprows=1)[:, 1]
    np.testing.assert_allclose(u[[0, 25, 50]], [0.0, 0.5, 0.5])
    gif_out = tmp_path / "gif"
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], "--duration",
                                   "0.008", "--gif", "--out", str(gif_out)])
    assert res.exit_code == 0, res.output
    assert Image.open(gif_out / "animation.gif").n_frames == 9


def test_run_and_simulate_read_excitation_files_by_one_rule(mass_files, tmp_path):
    # one reader (myotendon.io.read_signal_csv) for both commands: each takes its muscles'
    # columns and ignores the others, and both refuse a file that ends before the run does
    from myotendon.cli import main

    csv = tmp_path / "u.csv"
    csv.write_text("time,lifter,VAS\n0,0,0\n0.1,1,1\n")
    common = ["--excitation", str(csv), "--dt", "0.002"]
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], *common,
                                   "--duration", "0.1", "--out", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(main, ["simulate", "--muscles", "VAS", *common, "--duration", "0.1",
                                    "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output
    t = np.arange(51) * 0.002
    u_run = np.loadtxt(tmp_path / "run" / "muscles.csv", delimiter=",", skiprows=1)[:, 1]
    u_sim = np.loadtxt(tmp_path / "sim" / "simulate.csv", delimiter=",", skiprows=1)[:, 1]
    np.testing.assert_allclose(u_run, t / 0.1, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(u_run, u_sim)
    too_short = f"{csv}: the time column covers 0..0.1 s but the simulation needs 0..0.2 s"
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], *common,
                                   "--duration", "0.2", "--out", str(tmp_path / "run2")])
    assert res.exit_code == 2 and too_short in res.output, res.output      # one policy
    res = CliRunner().invoke(main, ["simulate", "--muscles", "VAS", *common, "--duration", "0.2",
                                    "--out", str(tmp_path / "sim2")])
    assert res.exit_code == 2 and too_short in res.output, res.output


@pytest.mark.parametrize("args, code, message", [
    (["--excitation", "2"], 2, "must be in [0, 1]"),
    (["--excitation", "u.txt"], 2, "must be a number in [0, 1] or a .csv file"),
    (["--excitation", "missing.csv"], 2, "does not exist"),
    (["--duration", "0"], 2, "--duration"),
])
def test_run_usage_errors_exit_2(mass_files, tmp_path, args, code, message):
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", mass_files[1], *args, "--out",
                                   str(tmp_path / "o")])
    assert res.exit_code == code and message in res.output, res.output


def test_run_replaces_its_own_files_only_with_overwrite_and_leaves_others(mass_files, tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    args = [mass_files[0], "--muscles", mass_files[1], "--duration", "0.01", "--out",
            str(tmp_path)]
    assert CliRunner().invoke(run, args).exit_code == 0          # keep.txt is not in the way
    res = CliRunner().invoke(run, args)
    assert res.exit_code == 2 and "already holds" in res.output and "--overwrite" in res.output
    assert CliRunner().invoke(run, args + ["--overwrite"]).exit_code == 0
    assert (tmp_path / "keep.txt").read_text() == "x"


def test_run_model_errors_are_usage_errors_with_the_message(mass_files, tmp_path):
    table = tmp_path / "t.toml"
    table.write_text('[[muscle]]\ntendon = "liftr"\npreset = "geyer_herr_2010:GAS"\n')
    res = CliRunner().invoke(run, [mass_files[0], "--muscles", str(table), "--out",
                                   str(tmp_path / "o")])
    assert res.exit_code == 2
    assert "tendon 'liftr'" in res.output and "did you mean 'lifter'" in res.output


def test_run_refuses_a_joint_name_that_would_break_the_headers_before_simulating(mass_files, tmp_path):
    xml = Path(mass_files[0]).read_text(encoding="utf-8")
    assert xml.count('<joint name="') == 1
    model = tmp_path / "m.xml"
    model.write_text(xml.replace('<joint name="', '<joint name="x,'), encoding="utf-8")
    res = CliRunner().invoke(run, [str(model), "--muscles", mass_files[1], "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert "joint name in" in res.output and "(it contains a comma)" in res.output
    assert not (tmp_path / "o").exists()


def test_run_help_shows_an_example():
    res = CliRunner().invoke(run, ["--help"])
    assert res.exit_code == 0 and "Examples:" in res.output and "--muscles" in res.output


def test_figures_and_animation_of_the_arm(tmp_path):
    arm = mm.load_builtin("planar_arm")
    result = arm.simulate(0.3, flex_extend_excitation(arm.names, flex=(0.0, 0.3, 0.3)),
                          key="rest")
    written = save_figures(result, tmp_path)
    assert [name for name, _ in written] == ["joint_angles.png", "muscle_forces.png",
                                             "fibre_lengths.png", "moment_arms.png"]
    assert all(caption.endswith(".") for _, caption in written)
    assert animate(arm, result, tmp_path / "arm.gif", max_frames=6) == 6
    gif = Image.open(tmp_path / "arm.gif")
    assert gif.n_frames == 6 and gif.size[0] > 300


def test_flex_extend_excitation_flexes_then_extends_the_elbow():
    arm = mm.load_builtin("planar_arm")
    result = arm.simulate(2.7, flex_extend_excitation(arm.names), key="rest", every=10,
                          moment_arms=False)
    elbow = np.degrees(result.joint("elbow")["qpos"])
    t = result.t
    start, flexed = elbow[0], elbow[(t > 0.9) & (t < 1.5)].mean()
    extended = elbow[(t > 2.0) & (t < 2.7)].mean()
    assert flexed > start + 40 and extended < start - 15


def test_demo_module_names_its_outputs_without_running():
    from myotendon.viz import arm_demo as demo

    assert callable(demo.arm_demo) and demo.DEMO_KEY == "rest"
    assert Path(mm.builtin_paths("planar_arm")[0]).read_text().count('<key name="rest"') == 1


def test_a_diverging_run_exits_1_says_when_and_what_to_change_and_writes_nothing(mass_files,
                                                                                  tmp_path):
    # dt is at most 0.01 s, as in 'simulate'; a 0.2 kg mass on GAS is stiff enough to diverge there
    out = tmp_path / "out"
    light = tmp_path / "light.xml"
    light.write_text(Path(mass_files[0]).read_text().replace('mass="20"', 'mass="0.2"'))
    res = CliRunner().invoke(run, [str(light), "--muscles", mass_files[1], "--excitation",
                                   "0.5", "--duration", "1", "--dt", "0.01", "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert "diverged at t = 0.48 s" in res.output and "reduce dt (now 0.01 s)" in res.output
    assert "Traceback" not in res.output and not out.exists()


def test_run_names_the_built_in_models_and_bounds_dt_like_simulate(tmp_path):
    res = CliRunner().invoke(run, ["hanging_mass", "--duration", "0.0155", "--dt", "0.01", "--every", "1",
                                   "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "the run takes 2 steps, to t = 0.02 s" in res.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["model"] == "hanging_mass (built in)"
    assert summary["settings"]["steps_note"].startswith("duration 0.0155 s is not a whole number")
    assert summary["joints"]["lift"]["unit"] == "m" and summary["units"]["l_ce_norm_range"] == "l_opt"
    assert summary["status"]["success"] is True
    res = CliRunner().invoke(run, ["hanging_mass", "--dt", "0.05", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "'--dt': 0.05 is not in the range 0.0<x<=0.01" in res.output
    res = CliRunner().invoke(run, ["Planar_Arm", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "did you mean the built-in model 'planar_arm'?" in res.output
    res = CliRunner().invoke(run, ["arm.xml", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "neither a built-in model" in res.output


def test_an_explicit_method_at_low_excitation_warns_in_a_coupled_run(tmp_path):
    from myotendon.cli import main

    res = CliRunner().invoke(main, ["run", "hanging_mass", "--method", "euler", "--excitation", "0",
                                    "--duration", "0.01", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "warning: method 'euler' with excitation 0.0 < 1e-06" in res.stderr
