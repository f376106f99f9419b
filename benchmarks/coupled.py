"""Benchmark of the muscle-MuJoCo coupling on the hanging-mass scene, side by side in one run.

Scene: n identical copies (n = 1, 10, 100) of myotendon's ``hanging_mass`` model, side by side:
a 20 kg body on a vertical slider hanging from the ceiling by one muscle (GH2010's GAS), 1 ms
steps, MuJoCo's Euler integrator, no slider limit (OpenSim's slider is not clamped either),
constant excitation 0.3 from t = 0 with every muscle in
static equilibrium at the start.

Rows, per n:

* ``mujoco_muscle``: the same scene with MuJoCo's own ``<muscle>`` actuators (rigid tendon,
  activation dynamics), ``mj_step`` called in compiled code (Numba through
  ``myotendon.mujoco._capi``: no Python per step).
* ``mujoco_bare``: the same scene with plain tendon actuators at constant ctrl, ``mj_step``
  compiled: the rigid-body cost alone.
* ``ours``: ``myotendon.mujoco`` (implicit GH2010 muscles, compliant tendon) through the
  compiled loop, recording only the last state (``every = n_steps``, no moment arms).
* ``ours_recorded``: the same, recording every step including moment arms.
* ``ours_python``: the same through the plain Python reference loop (for scale).
* ``opensim_euler`` / ``opensim_default``: OpenSim 4.6 with Millard2012EquilibriumMuscle
  (compliant tendon), explicit Euler at a fixed 1 ms step / OpenSim's default adaptive
  integrator (Runge-Kutta-Merson, accuracy 1e-5); see ``opensim_scene.py``, run in a
  subprocess (``pip install opensim``; if missing, the exact error is recorded instead).

Per-step cost is the median over repeats (the runs alternate, the machine is noisy) of the
marginal wall time per step (myotendon: the difference of a long and a short run, so the fixed
set-up of a call is not counted; MuJoCo: the compiled stepping loop alone; OpenSim: one
``integrate`` over the run, per 1 ms of simulated time); wall time per simulated second in ms
equals the per-step cost in us at 1 ms steps. Accuracy (n = 1): the slider
position sampled every 10 ms over 1 s against a tight reference of the same engine and muscle
model (OpenSim: Runge-Kutta-Merson at accuracy 1e-10; ours: the same coupled loop at 10 us).

    python benchmarks/coupled.py [--repeats 5] [--duration 10] [--quick]

prints a table and writes benchmarks/out/coupled.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

import myotendon
import myotendon.mujoco as mm
from myotendon.mujoco import loop as _loop

HERE = Path(__file__).resolve().parent
SIZES = (1, 10, 100)
U = 0.3


LEAN_FLAGS = 'contact="disable" constraint="disable" eulerdamp="disable"'
"""MuJoCo ``<flag>`` settings of the lean scene: stages that have nothing to do here."""


def scene_xml(n: int, actuators: str, lean: bool = True) -> str:
    """n copies of hanging_mass.xml side by side; ``actuators``: "" (ours, added by the
    loader), "muscle" (MuJoCo's) or "bare" (plain tendon actuators).

    The slider has no range here, unlike the shipped model's +-0.2 m: OpenSim's slider
    (opensim_scene.py) is not clamped (OpenSim's default), so this is the same scene; the masses
    move a few cm in these runs, where the old range would never act anyway.

    ``lean``: switch off the MuJoCo stages this scene has nothing for (``LEAN_FLAGS``: no geom
    collides, there is no constraint, no joint has damping). The trajectory is bitwise the same
    (checked by :func:`lean_is_identical`); the step is cheaper for every MuJoCo row alike."""
    bodies, tendons, acts = [], [], []
    for i in range(n):
        x = 0.3 * i
        bodies.append(
            f'<site name="origin{i}" pos="{x} 0 1"/>'
            f'<body name="mass{i}" pos="{x} 0 0.5">'
            f'<joint name="lift{i}" type="slide" axis="0 0 1"/>'
            f'<geom type="sphere" size="0.05" mass="20" contype="0" conaffinity="0"/>'
            f'<site name="insertion{i}" pos="0 0 0.05"/></body>')
        tendons.append(f'<spatial name="lifter{i}"><site site="origin{i}"/>'
                       f'<site site="insertion{i}"/></spatial>')
        if actuators == "muscle":
            # MuJoCo's muscle with GAS's F_max and time constants; the optimal length range
            # is placed around this path's length (rigid tendon, so only cost is compared)
            acts.append(f'<muscle tendon="lifter{i}" force="1500" lengthrange="0.40 0.46" '
                        f'range="0.75 1.05" timeconst="0.01 0.01"/>')
        elif actuators == "bare":
            acts.append(f'<general tendon="lifter{i}" gainprm="1" biasprm="0 0 0"/>')
    act = f"<actuator>{''.join(acts)}</actuator>" if acts else ""
    flags = f"<flag {LEAN_FLAGS}/>" if lean else ""
    return (f'<mujoco model="hanging_masses_{n}"><compiler autolimits="true"/>'
            f'<option timestep="0.001" integrator="Euler">{flags}</option>'
            f'<worldbody>{"".join(bodies)}'
            f'</worldbody><tendon>{"".join(tendons)}</tendon>{act}</mujoco>')


def lean_is_identical(tmp: Path, n: int = 5) -> dict:
    """Run 2 s with and without ``LEAN_FLAGS`` (excitation 0.3, then 0.8 from 1 s): ours (n
    muscles, enough for the implicit step's SIMD pass) and MuJoCo's own muscles; the largest
    differences of slider position and of our tendon force (expected: 0)."""
    runs, mj_runs = [], []
    for lean in (False, True):
        xml = tmp / f"identity_{lean}.xml"
        xml.write_text(scene_xml(n, "", lean=lean))
        model = mm.load(xml, muscles=muscle_table(n))
        runs.append(model.simulate(2.0, lambda t: np.full(n, 0.3 + 0.5 * (t > 1.0)),
                                   moment_arms=False))
        m = mujoco.MjModel.from_xml_string(scene_xml(n, "muscle", lean=lean))
        d = mujoco.MjData(m)
        q = []
        for k in range(2000):
            d.ctrl[:] = 0.3 + 0.5 * (k * 1e-3 > 1.0)
            mujoco.mj_step(m, d)
            q.append(d.qpos.copy())
        mj_runs.append(np.array(q))
    return {"max_abs_dq_m": float(np.max(np.abs(runs[0].qpos - runs[1].qpos))),
            "max_abs_df_se_N": float(np.max(np.abs(runs[0].muscles.f_se - runs[1].muscles.f_se))),
            "mujoco_muscle_max_abs_dq_m": float(np.max(np.abs(mj_runs[0] - mj_runs[1])))}


def muscle_table(n: int) -> dict:
    return {"muscle": [{"tendon": f"lifter{i}", "preset": "geyer_herr_2010:GAS"}
                       for i in range(n)]}


def time_mj_step(m: mujoco.MjModel, n_steps: int, ctrl: float) -> float:
    d = mujoco.MjData(m)
    d.ctrl[:] = ctrl
    _loop.mj_step_n(m._address, d._address, 10)  # warm (compiled once, cached)
    t0 = time.perf_counter()
    _loop.mj_step_n(m._address, d._address, n_steps)
    return (time.perf_counter() - t0) / n_steps


def time_ours(model: mm.MusculoskeletalModel, n_steps: int, recorded: bool,
              loop: str = "compiled") -> float:
    """Marginal cost of one step: (wall(n_steps) - wall(n_steps / 10)) / (0.9 n_steps), so
    the fixed set-up of a simulate() call (MjData, equilibrium, result) is not counted."""
    walls = []
    for steps in (n_steps, n_steps // 10):
        t0 = time.perf_counter()
        res = model.simulate(steps * 1e-3, U, every=1 if recorded else steps,
                             moment_arms=recorded, loop=loop)
        walls.append(time.perf_counter() - t0)
        assert np.all(np.isfinite(res.qpos))
    return (walls[0] - walls[1]) / (n_steps - n_steps // 10)


def opensim(args: list[str]) -> dict:
    cmd = [sys.executable, str(HERE / "opensim_scene.py"), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        err = lines[-1] if lines else (proc.stderr.strip().splitlines() or ["no output"])[-1]
        try:
            err = json.loads(err).get("error", err)
        except (ValueError, AttributeError):
            pass
        return {"error": err, "returncode": proc.returncode}
    return json.loads(lines[-1])


def accuracy(opensim_ok: bool) -> dict:
    out: dict = {}
    model = mm.load_builtin("hanging_mass")
    grid = np.arange(0, 101) * 0.01
    ours = model.simulate(1.0, U, moment_arms=False)
    fine = model.simulate(1.0, U, dt=1e-5, every=1000, moment_arms=False)
    q1 = ours.qpos[::10, 0]
    q_ref = fine.qpos[:, 0]
    out["ours_dt_1ms_vs_dt_10us"] = {"max_abs_err_m": float(np.max(np.abs(q1 - q_ref))),
                                     "final_q_m": float(q_ref[-1])}
    if opensim_ok:
        ref = opensim(["--n", "1", "--integrator", "reference", "--duration", "1",
                       "--sample", "0.01"])
        for kind in ("euler", "default"):
            run = opensim(["--n", "1", "--integrator", kind, "--duration", "1", "--sample",
                           "0.01"])
            if "error" in run or "error" in ref:
                out[f"opensim_{kind}"] = {"error": run.get("error") or ref.get("error")}
                continue
            err = np.max(np.abs(np.array(run["q"]) - np.array(ref["q"])))
            out[f"opensim_{kind}_vs_reference"] = {"max_abs_err_m": float(err),
                                                   "final_q_m": float(ref["q"][-1])}
        out["grid_s"] = [float(grid[0]), float(grid[-1]), 0.01]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated seconds per MuJoCo/myotendon timing run")
    parser.add_argument("--opensim-duration", type=float, default=2.0,
                        help="simulated seconds per OpenSim timing run")
    parser.add_argument("--quick", action="store_true", help="1 repeat, 1 s: a smoke test")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats, args.duration, args.opensim_duration = 1, 1.0, 0.2
    n_steps = round(args.duration / 1e-3)

    rows: dict[int, dict] = {}
    probe = opensim(["--n", "1", "--integrator", "euler", "--duration", "0.01"])
    opensim_ok = "error" not in probe
    with tempfile.TemporaryDirectory() as tmp:
        for n in SIZES:
            xml = Path(tmp) / f"masses{n}.xml"
            xml.write_text(scene_xml(n, ""))
            ours_model = mm.load(xml, muscles=muscle_table(n))
            xml_full = Path(tmp) / f"masses{n}_full.xml"
            xml_full.write_text(scene_xml(n, "", lean=False))
            ours_full = mm.load(xml_full, muscles=muscle_table(n))
            m_muscle = mujoco.MjModel.from_xml_string(scene_xml(n, "muscle"))
            m_muscle_full = mujoco.MjModel.from_xml_string(scene_xml(n, "muscle", lean=False))
            m_bare = mujoco.MjModel.from_xml_string(scene_xml(n, "bare"))
            times: dict[str, list[float]] = {k: [] for k in (
                "mujoco_muscle", "mujoco_bare", "ours", "ours_recorded", "ours_python",
                "mujoco_muscle_all_stages", "ours_all_stages", "opensim_euler",
                "opensim_default")}
            time_ours(ours_model, 100, recorded=False)  # compile or load the cache first
            time_ours(ours_full, 100, recorded=False)
            for _ in range(args.repeats):
                times["mujoco_muscle"].append(time_mj_step(m_muscle, n_steps, U))
                times["ours"].append(time_ours(ours_model, n_steps, recorded=False))
                times["mujoco_muscle_all_stages"].append(time_mj_step(m_muscle_full, n_steps, U))
                times["ours_all_stages"].append(time_ours(ours_full, n_steps, recorded=False))
                # plain actuators holding each mass's weight (20 kg x 9.81): nothing moves
                times["mujoco_bare"].append(time_mj_step(m_bare, n_steps, -20.0 * 9.81))
                times["ours_recorded"].append(
                    time_ours(ours_model, max(1000, n_steps // 10), recorded=True))
            times["ours_python"].append(time_ours(ours_model, 2000, recorded=False,
                                                  loop="python"))
            if opensim_ok:
                for _ in range(max(1, min(args.repeats, 3))):
                    for kind in ("euler", "default"):
                        r = opensim(["--n", str(n), "--integrator", kind, "--duration",
                                     str(args.opensim_duration)])
                        if "error" in r:
                            times[f"opensim_{kind}"] = [float("nan")]
                            rows.setdefault(n, {})[f"opensim_{kind}_error"] = r["error"]
                            continue
                        # per 1 ms of simulated time, whatever steps the integrator took
                        times[f"opensim_{kind}"].append(r["wall_s"] / (
                            args.opensim_duration / 1e-3))
            row = rows.setdefault(n, {})
            for key, values in times.items():
                if values:
                    row[key] = {"per_step_us": float(np.median(values) * 1e6),
                                "wall_per_sim_s_ms": float(np.median(values) * 1e6),
                                "repeats_us": [v * 1e6 for v in values]}
        identity = lean_is_identical(Path(tmp))
    # per step [us] x 1000 steps per simulated second / 1000 = [ms per simulated second]
    acc = accuracy(opensim_ok)

    print(f"hanging-mass scene, dt = 1 ms, {args.repeats} repeats (median), "
          f"{args.duration:g} s simulated per MuJoCo/myotendon run"
          f"{'' if not opensim_ok else f', {args.opensim_duration:g} s per OpenSim run'}")
    head = (f"{'n':>4} {'MuJoCo muscle':>14} {'MuJoCo bare':>12} {'ours':>9} {'ratio':>6}"
            f" {'ours+rec':>9} {'ours py':>9} {'OpenSim Euler':>14} {'x faster':>9}"
            f" {'OpenSim adapt.':>15} {'x faster':>9}")
    print("per-step cost in us (= ms of wall time per simulated second); ratio = ours / "
          "MuJoCo muscle (target <= 1.3); x faster = OpenSim / ours (target >= 10 vs Euler)")
    print(head)
    summary = {}
    for n, row in rows.items():
        ours = row["ours"]["per_step_us"]
        mj = row["mujoco_muscle"]["per_step_us"]
        ose = row.get("opensim_euler", {}).get("per_step_us", float("nan"))
        osd = row.get("opensim_default", {}).get("per_step_us", float("nan"))
        summary[n] = {"ratio_ours_to_mujoco_muscle": ours / mj,
                      "speedup_vs_opensim_euler": ose / ours,
                      "speedup_vs_opensim_default": osd / ours}
        print(f"{n:>4} {mj:14.2f} {row['mujoco_bare']['per_step_us']:12.2f} {ours:9.2f} "
              f"{ours / mj:6.2f} {row['ours_recorded']['per_step_us']:9.2f} "
              f"{row['ours_python']['per_step_us']:9.1f} {ose:14.1f} "
              f"{ose / ours:9.1f} {osd:15.1f} {osd / ours:9.1f}")
    print(f"lean scene: MuJoCo flags {LEAN_FLAGS} (stages with nothing to do here); the same "
          f"trajectory as with every stage on: max |dq| = {identity['max_abs_dq_m']:.1e} m, "
          f"max |dF_SE| = {identity['max_abs_df_se_N']:.1e} N (ours); max |dq| = "
          f"{identity['mujoco_muscle_max_abs_dq_m']:.1e} m (MuJoCo's muscle)")
    print("with every MuJoCo stage on (MuJoCo's default flags):")
    print(f"{'n':>4} {'MuJoCo muscle':>14} {'ours':>9} {'ratio':>6} {'x faster vs OpenSim Euler':>26}")
    for n, row in rows.items():
        ours_all = row["ours_all_stages"]["per_step_us"]
        mj_all = row["mujoco_muscle_all_stages"]["per_step_us"]
        ose = row.get("opensim_euler", {}).get("per_step_us", float("nan"))
        summary[n].update({"ratio_ours_to_mujoco_muscle_all_stages": ours_all / mj_all,
                           "speedup_vs_opensim_euler_all_stages": ose / ours_all})
        print(f"{n:>4} {mj_all:14.2f} {ours_all:9.2f} {ours_all / mj_all:6.2f} {ose / ours_all:26.1f}")
    print("accuracy (n = 1, slider position every 10 ms over 1 s, vs a tight reference of the "
          "same engine):")
    for key, value in acc.items():
        if isinstance(value, dict):
            text = (f"max |error| = {value['max_abs_err_m']:.3e} m (final q "
                    f"{value['final_q_m']:.6f} m)" if "max_abs_err_m" in value
                    else f"error: {value['error']}")
            print(f"  {key}: {text}")
    if not opensim_ok:
        print(f"OpenSim: not run: {probe['error']}")

    result = {
        "scene": "n x hanging_mass (20 kg slider, GH2010 GAS muscle), dt 1 ms, u = 0.3",
        "repeats": args.repeats, "duration_s": args.duration,
        "opensim_duration_s": args.opensim_duration, "rows": rows, "summary": summary,
        "lean_flags": LEAN_FLAGS, "lean_identity": identity,
        "accuracy": acc, "opensim_probe": probe if not opensim_ok else {"ok": True},
        "versions": {"myotendon": myotendon.__version__, "mujoco": mujoco.__version__,
                     "python": platform.python_version(), "machine": platform.machine(),
                     "cpus": os.cpu_count()},
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
    }
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "coupled.json").write_text(json.dumps(result, indent=2, default=str) + "\n")
    print(f"wrote {out / 'coupled.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
