"""Writing results to a folder, and the demo's report (``index.html``).

The writers here are what the command line calls: each takes a result or a muscle, writes CSV
(with its JSON sidecar) + PNG + a JSON summary into a folder (every file through a temporary
name and a rename) and returns the paths: :func:`write_presets`, :func:`write_curves`,
:func:`write_experiment`, :func:`write_simulation` (``myotendon simulate``) and
:func:`write_run` (``myotendon run``, and the arm of the demo). Every summary has a ``units``
entry. The demo (:func:`build_demo`) runs them for the preset muscles and the planar arm, and
writes ``summary.json`` and a self-contained ``index.html``: every figure with a short text
saying what is plotted and what to notice.
"""

from __future__ import annotations

import html
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from myotendon import curves
from myotendon.experiments import EXPERIMENTS, ExperimentResult
from myotendon.io import write_json, write_table_csv, write_text
from myotendon.params import (
    PARAM_NAMES,
    PARAM_UNITS,
    MuscleParams,
    MuscleSet,
    param_ranges,
)

log = logging.getLogger(__name__)


# --- writers ---------------------------------------------------------------------------------


def write_presets(ms: MuscleSet, out: Path) -> list[Path]:
    """``presets.csv`` (one row per muscle), ``presets.png``, ``presets_summary.json`` and
    ``presets.json`` (the CSV's units)."""
    from myotendon.viz import plot

    paths = [out / "presets.csv", out / "presets.png", out / "presets_summary.json"]
    cols = {"name": np.array(ms.names, dtype=str)} | {p: getattr(ms, p).copy() for p in PARAM_NAMES}
    paths += write_table_csv(paths[0], cols, PARAM_UNITS, title="muscle parameters")[1:]
    plot.save_figure(plot.plot_presets(ms), paths[1])
    write_json(paths[2], {"muscles": {m.name: m.as_dict() for m in ms}, "units": PARAM_UNITS,
                          "ranges": param_ranges()})
    return paths


CURVE_UNITS = {"l_ce_norm": "l_opt", "f_l": "1", "f_pe": "1", "f_be": "1", "v_norm": "v_max l_opt",
               "f_v": "1", "strain": "1", "f_se": "1"}
"""Units of the columns of ``curves_NAME.csv`` (pairs of x and the curve over it)."""


def curve_key_points(m: MuscleParams) -> dict[str, float]:
    """The curves' defining values for muscle ``m`` (docs/model.md §2): 1, 0.05, 0, 1, N, 1, 1, 1."""
    return {
        "f_L(1)": float(curves.force_length(1.0, w=m.w, c=m.c)),
        "f_L(1+w)": float(curves.force_length(1.0 + m.w, w=m.w, c=m.c)),
        "f_V(-1)": float(curves.force_velocity(-1.0, n=m.n, k=m.k)),
        "f_V(0)": float(curves.force_velocity(0.0, n=m.n, k=m.k)),
        "f_V(1)": float(curves.force_velocity(1.0, n=m.n, k=m.k)),
        "f_SE(eps_ref)": float(curves.tendon_force(m.eps_ref, eps_ref=m.eps_ref)),
        "f_PE(1+eps_pe)": float(curves.parallel_force(1.0 + m.eps_pe, eps_pe=m.eps_pe)),
        "f_BE(1-w-eps_be)": float(curves.buffer_force(1.0 - m.w - m.eps_be, w=m.w, eps_be=m.eps_be)),
    }


def write_curves(m: MuscleParams, out: Path, formulation: str = "gh2010") -> tuple[list[Path], dict[str, Any]]:
    """``curves_NAME.csv`` (sampled curves), ``curves_NAME.png``, ``curves_NAME_summary.json``
    and ``curves_NAME.json`` (the CSV's units)."""
    from myotendon.viz import plot

    x = np.linspace(0.0, 2.0, 201)
    v = np.linspace(-1.0, 1.0, 201)
    eps = np.linspace(-0.01, 0.06, 201)
    samples = {
        "l_ce_norm": x, "f_l": curves.force_length(x, w=m.w, c=m.c),
        "f_pe": curves.parallel_force(x, eps_pe=m.eps_pe), "f_be": curves.buffer_force(x, w=m.w, eps_be=m.eps_be),
        "v_norm": v, "f_v": curves.force_velocity(v, n=m.n, k=m.k),
        "strain": eps, "f_se": curves.tendon_force(eps, eps_ref=m.eps_ref),
    }
    paths = [out / f"curves_{m.name}.csv", out / f"curves_{m.name}.png", out / f"curves_{m.name}_summary.json"]
    paths += write_table_csv(paths[0], samples, CURVE_UNITS, title=f"element curves of {m.name}")[1:]
    plot.save_figure(plot.plot_curves(m, formulation), paths[1])
    summary = {"muscle": m.as_dict(), "formulation": formulation, "key_points": curve_key_points(m),
               "units": {"muscle": PARAM_UNITS, "key_points": "normalized: curve values in 1 (force / F_max)"}}
    write_json(paths[2], summary)
    return paths, summary


def write_experiment(result: ExperimentResult, out: Path, plot_muscle: str | None = None) -> list[Path]:
    """``NAME_<table>.csv`` per table with its ``NAME_<table>.json``, ``NAME.png`` and
    ``NAME_summary.json``."""
    from myotendon.viz import plot

    paths = result.to_csv(out)
    paths.append(plot.save_figure(plot.plot_experiment(result, plot_muscle), out / f"{result.name}.png"))
    summary_path = out / f"{result.name}_summary.json"
    write_json(summary_path, _with_units({"experiment": result.name, "muscles": list(result.muscles),
                                          "settings": result.meta, **result.summary}))
    paths.append(summary_path)
    return paths


SUMMARY_UNITS = {
    "_pct": "% of F_max", "_s": "s", "_ms": "ms", "_N": "N", "_m": "m", "_m_s": "m/s",
    "_norm": "normalized: forces in F_max, lengths in l_opt, speeds in v_max l_opt",
    "a_": "activation, 0-1", "_f_max": "F_max",
}
"""How to read the keys of a summary: a key's suffix (or prefix ``a_``) names its unit."""


def _with_units(summary: dict[str, Any], units: dict[str, str] | None = None) -> dict[str, Any]:
    return {**summary, "units": {**SUMMARY_UNITS, **(units or {})}}


def write_simulation(tr, out: Path, settings: dict[str, Any]) -> tuple[list[Path], dict[str, Any]]:
    """``simulate.csv`` (the trajectory; its metadata and units in ``simulate.json``),
    ``simulate.sto`` (OpenSim), ``simulate.png`` and ``simulate_summary.json`` (settings,
    final and peak values per muscle, units). Returns the paths and the per-muscle values."""
    from myotendon.viz import plot

    names = list(tr.names)
    f_max = np.asarray(settings.pop("f_max"), dtype=float)
    paths = [out / "simulate.csv", out / "simulate.sto", out / "simulate.png",
             out / "simulate_summary.json", out / "simulate.json"]
    tr.to_csv(paths[0])
    tr.to_sto(paths[1])
    plot.save_figure(plot.plot_trajectory(tr), paths[2])
    per = {}
    for j, m in enumerate(names):
        per[m] = {"final_a": float(tr.a[-1, j]), "final_l_ce_m": float(tr.l_ce[-1, j]),
                  "final_force_N": float(tr.f_se[-1, j]), "peak_force_N": float(tr.f_se[:, j].max()),
                  "peak_force_norm": float(tr.f_se[:, j].max() / f_max[j]),
                  "min_v_ce_m_s": float(tr.v_ce[:, j].min()), "max_v_ce_m_s": float(tr.v_ce[:, j].max())}
    write_json(paths[3], _with_units({"settings": {**tr.meta, **settings}, "per_muscle": per},
                                     {"final_a": "activation, 0-1", "peak_force_norm": "F_max",
                                      "dt": "s", "duration": "s", "t_end": "s"}))
    return paths, per


def run_summary(result, settings: dict[str, Any] | None = None) -> dict[str, Any]:
    """The digest of a coupled run (:meth:`SimulationResult.summary`) with the status, the
    settings and the units: each joint's range in its own unit (rad for hinges, m for
    slides), per muscle the peak tension [N], mean activation and fibre range."""
    summary = result.summary()
    slides = set(result.meta.get("slide_joints", ()))
    for name, entry in summary["joints"].items():
        entry["unit"] = "m" if name in slides else "rad"
    summary["status"] = {"success": bool(result.success), "status": int(result.status),
                         "message": result.message, "t_end_s": float(result.t_end)}
    if settings is not None:
        summary["settings"] = settings
    return _with_units(summary, {"joints": "min, max, final: in each joint's unit (rad or m)",
                                 "a_mean": "activation, 0-1", "l_ce_norm_range": "l_opt",
                                 "dt": "s", "duration": "s", "wall_time_s": "s"})


def write_run(model, result, out: Path, *, settings: dict[str, Any] | None = None, gif: bool = False,
              gif_frames: int = 80, gif_title: str | None = None, progress: bool = False,
              video: str | None = None, video_options: dict[str, Any] | None = None) -> list[Path]:
    """Write a coupled run into ``out``: ``joints``, ``muscles`` and ``moment_arms`` as CSV (each
    with its JSON sidecar) and OpenSim ``.sto``, the figures of :mod:`myotendon.viz.coupled`,
    ``animation.gif`` if ``gif``, the video ``video`` (a file name, ``.mp4`` or ``.gif``,
    :func:`myotendon.viz.render.render` with ``video_options``) and ``summary.json``
    (:func:`run_summary`) last; every file through a temporary name and a rename. Returns the
    paths written. Where no OpenGL back end works the video is the 2-D animation (a GIF) and
    ``summary.json``'s ``video`` entry says why."""
    from myotendon.viz.coupled import save_figures

    out.mkdir(parents=True, exist_ok=True)
    paths = list(result.to_csv(out)) + list(result.to_sto(out))
    paths += [out / name for name, _ in save_figures(result, out)]
    if gif:
        from myotendon.viz.animate import animate

        animate(model, result, out / "animation.gif", max_frames=gif_frames, title=gif_title,
                progress=progress)
        paths.append(out / "animation.gif")
    rendered = None
    if video:
        from myotendon.viz.render import render

        rendered = render(result, out / video, model=model, progress=progress,
                          **(video_options or {}))
        paths.append(rendered.path)
    summary = run_summary(result, settings)
    if rendered is not None:
        summary["video"] = {"file": rendered.path.name, "frames": rendered.frames,
                            "fps": rendered.fps, "backend": rendered.backend, "note": rendered.note}
    summary["files"] = [p.name for p in paths] + ["summary.json"]
    write_json(out / "summary.json", summary)
    paths.append(out / "summary.json")
    return paths


# --- captions --------------------------------------------------------------------------------


def _pct(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.2g} %"


def experiment_caption(result: ExperimentResult, muscle: str = "VAS") -> str:
    """What the experiment's figure shows and what to notice, with its measured figures."""
    s = result.summary
    per = s["per_muscle"]
    m = muscle if muscle in per else result.muscles[0]
    if result.name == "isometric":
        return (f"Isometric force-length. The MTU is held at a fixed length, the muscle is excited from rest "
                f"(a = {', '.join(f'{a:g}' for a in result.meta['activations'])}) and simulated until the force "
                f"stops changing. Left: {m}'s settled total (o), active (^) and passive (x) force against the settled "
                f"fibre length, with the analytic a f_L + f_PE (lines). Notice the bell-shaped active force peaking at "
                f"l_opt and the passive force rising above l_opt. Right: the deviation of every muscle from the "
                f"analytic curve, at most {_pct(s['max_abs_error_pct'])} of F_max against the 0.5 % required.")
    if result.name == "isotonic":
        return (f"Quick release (isotonic). The fully activated muscle is held isometric at l_opt, then the tendon "
                f"force is clamped at a load between 0 and 1.4 F_max. (a, b) {m}: the force jumps to the load and the "
                f"fibre shortens (loads below F_max) or lengthens (above) at a constant speed; the speed is measured "
                f"by finite differences in the grey window. (c) The measured points of all seven muscles fall on the "
                f"analytic force-velocity curve f_V: fast shortening at low loads, maximal shortening speed v_max at "
                f"zero load, slow lengthening up to 1.4 F_max. (d) Deviations from the analytic force at the measured "
                f"state: {_pct(s['shortening_max_error_pct'])} (shortening, 1 % required) and "
                f"{_pct(s['lengthening_max_error_pct'])} (lengthening, 2 % required) of F_max.")
    if result.name == "isokinetic":
        return (f"Isokinetic ramps. From isometric full activation the MTU is shortened or lengthened at constant "
                f"speed (fractions of v_max l_opt) through 0.4 l_opt, then held. (a) {m}'s force drops during "
                f"shortening and rises above F_max during lengthening, more so the faster the ramp, and recovers "
                f"after the ramp; (b) the fibre length (the tendon stretches and recoils, so the fibre does not follow "
                f"the MTU exactly). (c) Force against fibre velocity: where the fibre passes l_opt (markers, all "
                f"muscles) the points lie on f_V (max deviation {_pct(s['max_abs_error_pct'])} of F_max).")
    if result.name == "twitch":
        r = per[m]
        return (f"Twitch: a {result.meta['pulse_s'] * 1e3:g} ms excitation pulse from rest, MTU held at the length "
                f"where full activation puts the fibre at l_opt. (a) {m}: activation rises to "
                f"{r['a_peak']:.3f} (= 1 - exp(-pulse/tau)) and decays to 37 % after {r['a_fall_37_s'] * 1e3:.2f} ms "
                f"= tau_deact; the force lags it and peaks at {r['force_time_to_peak_s'] * 1e3:.1f} ms. (b) The active "
                f"force of each muscle, normalized: muscles with long, compliant tendons (SOL, GAS) twitch slower "
                f"and weaker, because the fibre must shorten to stretch the tendon.")
    if result.name == "energy":
        r = per[m]
        return (f"Metabolic rates against contraction velocity. {m} ({r['mass_kg']:.2f} kg, slow-twitch fraction "
                f"{r['slow_twitch']:g}) fully excited with the fibre at l_opt, at fibre velocities from v_max "
                f"shortening to v_max lengthening, each in force balance. Per model, every term (dashed) and the "
                f"muscle's total (solid): Wang 2012 counts positive work only and has no floor; Bhargava 2004 and "
                f"Umberger 2010 (OpenSim's defaults) count negative work while lengthening and raise the heat so that "
                f"the total never falls below 0. Isometric totals: Wang {r['wang2012_total_isometric_W']:.0f} W, "
                f"Bhargava {r['bhargava2004_total_isometric_W']:.0f} W, Umberger {r['umberger2010_total_isometric_W']:.0f} W. "
                f"Right: every muscle's Bhargava total per kg, highest in fast shortening, where the work is done.")
    if result.name == "tetanus":
        r = per[m]
        return (f"Tetanus: sustained excitation for {result.meta['stimulus_s']:g} s from rest, then off. (a) {m}: "
                f"activation reaches 63 % after {r['a_rise_63_s'] * 1e3:.2f} ms (tau = {r['tau_s'] * 1e3:g} ms) and "
                f"falls to 37 % after {r['a_fall_37_s'] * 1e3:.2f} ms (tau_deact); the force rises more slowly "
                f"(10-90 % in {r['force_rise_10_90_s'] * 1e3:.0f} ms). (b) All muscles: the force rise time is "
                f"set by the tendon compliance and v_max (SOL is slowest), the relaxation by tau_deact.")
    return result.name


# --- the demo --------------------------------------------------------------------------------


@dataclass
class _Section:
    title: str
    intro: str
    figures: list[tuple[str, str, list[str]]] = field(default_factory=list)
    """(relative path of the image, caption, relative paths of its data files)"""


def _rel(paths: Sequence[Path], out: Path) -> list[str]:
    return [str(p.relative_to(out)) for p in paths]


def _checks(results: dict[str, ExperimentResult]) -> list[list[Any]]:
    rows: list[list[Any]] = []
    if "isometric" in results:
        s = results["isometric"].summary
        rows.append(["isometric: |F - F_max(a f_L + f_PE)|", f"{s['max_abs_error_pct']:.2g} % F_max",
                     f"<= {s['threshold_pct']:g} %", s["passed"]])
    if "isotonic" in results:
        s = results["isotonic"].summary
        rows.append(["isotonic shortening: |load - F_max f_V(v)...|", f"{s['shortening_max_error_pct']:.2g} % F_max",
                     f"<= {s['shortening_threshold_pct']:g} %",
                     s["shortening_max_error_pct"] <= s["shortening_threshold_pct"]])
        rows.append(["isotonic lengthening: |load - F_max f_V(v)...|", f"{s['lengthening_max_error_pct']:.2g} % F_max",
                     f"<= {s['lengthening_threshold_pct']:g} %",
                     s["lengthening_max_error_pct"] <= s["lengthening_threshold_pct"]])
    if "isokinetic" in results:
        s = results["isokinetic"].summary
        rows.append(["isokinetic: F at l_opt vs F_max f_V(v)", f"{_pct(s['max_abs_error_pct'])} F_max",
                     "-", s["crossings"] == s["ramps"]])
    if "tetanus" in results:
        s = results["tetanus"].summary
        d = max(abs(s["a_rise_63_vs_tau_max_rel_dev"]), abs(s["a_fall_37_vs_tau_deact_max_rel_dev"]))
        rows.append(["tetanus: activation 63 % rise / 37 % fall vs tau", f"{d:.2g} relative", "<= 0.01", d <= 0.01])
    if "twitch" in results:
        s = results["twitch"].summary
        d = max(abs(s["a_peak_max_rel_dev"]), abs(s["a_fall_37_vs_tau_deact_max_rel_dev"]))
        rows.append(["twitch: peak a, 37 % fall vs tau", f"{d:.2g} relative", "<= 0.01", d <= 0.01])
    return rows


WALKER_SECONDS = 10.0
"""Simulated time [s] of the demo's walk."""

WALKER_FILES = ("walk.csv", "walk.json", "walk.sto", "metrics.json", "gait_grf.png",
                "gait_angles.png", "gait_activations.png", "gait_metabolic.png")
"""What the demo's walk writes into ``out/walker``, besides its video."""

WALKER_VIDEOS = ("walk.mp4", "walk_3d.gif")
"""The demo walk's video: MP4, or a GIF where no MP4 encoder is installed (the 2-D
animation ``walk_3d.gif`` where no OpenGL back end works)."""


OPTIMIZE_GENERATIONS = 20
"""Generations of the demo's optimisation (the shipped ``hold_arm`` scenario)."""

OPTIMIZE_FILES = ("generations.csv", "generations.json", "evaluations.csv", "evaluations.json",
                  "best.toml", "state.pkl", "convergence.png", "best_run.png", "index.html")
"""What the demo's optimisation writes into ``out/optimize``."""


def build_demo(out: Path, *, arm: bool = True, progress: bool = False, muscles: MuscleSet | None = None,
               curve_muscles: Sequence[str] = ("VAS", "SOL"),
               experiments: Sequence[str] | None = None, walker: bool = True,
               walker_seconds: float = WALKER_SECONDS, optimize: bool = False,
               optimize_generations: int = OPTIMIZE_GENERATIONS) -> dict[str, Any]:
    """Run the demo into ``out``: presets, curves, the experiments (default: all of
    :data:`~myotendon.experiments.EXPERIMENTS`) for ``muscles`` (default: the presets), the
    arm model if :mod:`myotendon.mujoco` is present and ``arm``, with ``walker`` a walk of
    the GH2010 reflex walker (``walker_seconds``, the 2006 gains) into ``out/walker``, and with
    ``optimize`` a short CMA-ES run of the shipped ``hold_arm`` scenario
    (``optimize_generations``, one worker per core) into ``out/optimize``.

    Returns ``{"checks": rows of (check, measured, required, ok), "n_figures", "n_files",
    "failures": [messages], "seconds"}``; writes ``summary.json`` and ``index.html``.
    """
    from tqdm import tqdm

    from myotendon.presets import geyer_herr_2010

    t_start = time.perf_counter()
    ms = geyer_herr_2010() if muscles is None else muscles
    arm_demo, arm_note = (_find_arm() if arm else (None, "skipped (--no-arm)"))
    chosen = list(EXPERIMENTS) if experiments is None else [e for e in EXPERIMENTS if e in experiments]
    walk_fn, walk_note = (_find_walker() if walker else (None, "skipped (--no-walker)"))
    tasks = (2 + len(chosen) + (1 if arm_demo is not None else 0) + (1 if walk_fn is not None else 0)
             + (1 if optimize else 0))
    bar = tqdm(total=tasks, desc="demo", unit="task", leave=False, disable=not progress, mininterval=0.2)
    sections: list[_Section] = []
    files: list[Path] = []
    timings: dict[str, float] = {}
    failures: list[str] = []

    def step(name: str, t0: float, following: str = "") -> None:
        timings[name] = round(time.perf_counter() - t0, 3)
        bar.set_postfix_str(following)
        bar.update(1)

    bar.set_postfix_str("presets")

    t0 = time.perf_counter()
    paths = write_presets(ms, out)
    files += paths
    sections.append(_Section(
        "The muscles", "The seven leg muscles of Geyer & Herr (2010), the presets of this package "
        "(`myotendon presets`).",
        [(paths[1].name, ("Parameters of the preset muscles. Left: maximum isometric force F_max. Middle: optimal "
          "fibre length l_opt (solid) and tendon slack length l_slack (hatched) - notice how much longer the tendons "
          "of SOL and GAS are than their fibres, which makes them compliant. Right: maximum shortening speed v_max "
          "in fibre lengths per second (SOL is the slow muscle)."), _rel([paths[0], *paths[2:]], out))]))
    step("presets", t0, "curves")

    t0 = time.perf_counter()
    sec = _Section("Element curves", "The normalized curves every muscle shares (docs/model.md §2), and what they "
                   "make of a whole muscle-tendon unit (`myotendon curves --muscle NAME`).")
    for name in curve_muscles:
        if name not in ms:
            continue
        paths, _ = write_curves(ms[name], out)
        files += paths
        sec.figures.append((paths[1].name, (
            f"Element curves with {name}'s parameters. (a) Active force-length f_L (bell, 0.05 at 1 ± w), parallel "
            f"elastic f_PE (above l_opt) and buffer f_BE (below 1 - w). (b) Force-velocity f_V: 0 at maximal "
            f"shortening speed, 1 when isometric, up to N = 1.5 when lengthening. (c) Tendon force, 1 at 4 % strain. "
            f"(d) The static tendon force of the whole MTU against its length at four activations: the fibre's "
            f"force-length curve, stretched along the length axis by the tendon"
            + (" (much for SOL, whose tendon is 6.5 fibre lengths long)." if name == "SOL" else ".")
        ), _rel([paths[0], *paths[2:]], out)))
    sections.append(sec)
    step("curves", t0, "isometric")

    results: dict[str, ExperimentResult] = {}
    sec = _Section("Experiments", "The classic protocols of muscle physiology, run on all seven preset "
                   "muscles (`myotendon experiment NAME`). Each compares what the simulation measured with the "
                   "model's analytic relation at the measured state.")
    for name in chosen:
        t0 = time.perf_counter()
        result = EXPERIMENTS[name](ms)
        results[name] = result
        paths = write_experiment(result, out)
        files += paths
        png = next(p for p in paths if p.suffix == ".png")
        sec.figures.append((png.name, experiment_caption(result), _rel([p for p in paths if p != png], out)))
        nxt = chosen[chosen.index(name) + 1] if name != chosen[-1] else (
            "arm" if arm_demo is not None else ("walker" if walk_fn is not None else ""))
        step(name, t0, nxt)
    sections.append(sec)

    if arm_demo is not None:
        t0 = time.perf_counter()
        _guarded_section("The arm model", "arm demo", lambda: _arm_section(arm_demo, out, progress),
                         sections, files, failures)
        step("arm", t0, "walker" if walk_fn is not None else "")
    elif arm_note:
        sections.append(_Section("The arm model", f"Not included: {arm_note}."))

    walker_checks: list[list[Any]] = []
    walker_summary: dict[str, Any] | None = None
    if walk_fn is not None:
        t0 = time.perf_counter()
        walker_checks, walker_summary = _guarded_section(
            "The reflex walker", "walker demo", lambda: _walker_section(walk_fn, out, walker_seconds),
            sections, files, failures) or ([], None)
        step("walker", t0, "optimize" if optimize else "")
    elif walk_note:
        sections.append(_Section("The reflex walker", f"Not included: {walk_note}."))

    optimize_checks: list[list[Any]] = []
    if optimize:
        t0 = time.perf_counter()
        optimize_checks, = _guarded_section(
            "Optimisation", "optimisation demo", lambda: _optimize_section(out, optimize_generations),
            sections, files, failures) or ([],)
        step("optimize", t0)
    bar.close()

    checks = _checks(results) + walker_checks + optimize_checks
    failures += [f"check failed: {row[0]} = {row[1]} (required {row[2]})" for row in checks if not row[3]]
    seconds = round(time.perf_counter() - t_start, 2)
    summary = _with_units({
        "checks": [{"check": c, "measured": m, "required": r, "ok": ok} for c, m, r, ok in checks],
        "experiments": {k: {kk: vv for kk, vv in r.summary.items()} for k, r in results.items()},
        "timings_s": timings, "seconds": seconds, "failures": failures,
        **({"walker": walker_summary} if walker_summary is not None else {}),
    })
    write_json(out / "summary.json", summary)
    n_figures = sum(len(s.figures) for s in sections)
    write_index(out / "index.html", sections, checks, seconds)
    return {"checks": checks, "n_figures": n_figures, "n_files": len(files) + 2, "failures": failures,
            "seconds": seconds}


def _find_walker():
    """:func:`myotendon.walker.walk`, or ``(None, reason)`` when MuJoCo cannot be imported."""
    try:
        from myotendon.walker import walk
    except ImportError as e:
        log.warning("walker not available: %s", e)
        return None, f"the MuJoCo part could not be imported ({e})"
    return walk, ""


def _guarded_section(title: str, label: str, build, sections: list, files: list, failures: list):
    """Run one section of the demo (``build()`` returns the section, the files it wrote, and
    what else the caller needs) and add it; if it raises, the report still gets the section with
    the error, ``failures`` names it (the command then fails), and ``None`` is returned."""
    try:
        sec, written, *rest = build()
    except Exception as e:  # the demo still writes its report; the command then fails
        log.exception("%s failed", label)
        failures.append(f"{label} failed: {type(e).__name__}: {e}")
        sections.append(_Section(title, f"{title} failed: {e}"))
        return None
    sections.append(sec)
    files += written
    return rest


def _arm_section(arm_demo, out: Path, progress: bool):
    """The arm model's section: ``arm_demo`` writes its figures and data under ``out/arm``."""
    arm_dir = out / "arm"
    figs = arm_demo(arm_dir, progress=progress)
    sec = _Section("The arm model", "A musculoskeletal arm in MuJoCo driven by these muscles, "
                   "written as `myotendon run planar_arm --out DIR` writes a run.",
                   [(f"arm/{rel}", caption, [f"arm/{d}" for d in data]) for rel, caption, data in figs])
    written = sorted({arm_dir / rel for rel, _, data in figs} | {arm_dir / d for _, _, data in figs for d in data})
    return sec, written


def _walker_section(walk_fn, out: Path, seconds: float):
    """The walker's section: a walk of the 2006 gains, its figures, metrics and checks."""
    from myotendon.walker.gait import HUMAN_COT, METRIC_UNITS

    folder = out / "walker"
    res = walk_fn(seconds, gains="2006", out=folder, animation=False)
    m = res.metrics
    cot = m.get("cost_of_transport")

    def num(key, fmt=".3g"):
        v = m.get(key)
        return "n/a" if v is None or not np.isfinite(v) else format(v, fmt)

    data = [f"walker/{n}" for n in ("walk.csv", "walk.json", "walk.sto", "metrics.json")]
    head = (f"Geyer & Herr (2010)'s planar biped: 14 of these muscles on lever paths, driven by "
            f"reflexes with 5-20 ms delays, on Geyer's ground, {seconds:g} s from Geyer's start "
            f"with the 2006 gains at dt = {res.meta['dt'] * 1e3:g} ms (`myotendon walk`; "
            f"docs/walker.md). {res.message}. Over the {m['strides']} steady strides: "
            f"{num('speed')} m/s, step length {num('step_length')} m, cadence "
            f"{num('cadence', '.0f')} steps/min, stance {num('stance_fraction', '.0%')} and "
            f"double support {num('double_support_fraction', '.0%')} of the cycle, trunk lean "
            f"{num('trunk_lean_mean', '.1f')} deg; gross metabolic cost of transport "
            f"{num('cost_of_transport')} J/(kg m) (Wang 2012 metered in the loop; humans about "
            f"{HUMAN_COT[0]:g}-{HUMAN_COT[1]:g} near 1.3 m/s). Simulated at "
            f"{res.meta['real_time_factor']:.0f}x real time.")
    figs = [
        ("walker/gait_grf.png", "Ground reaction force on the left leg over the gait cycle (left "
         "touchdown to left touchdown), mean ± sd across the steady strides, in body weights; the "
         "dashed line is the mean toe-off. The vertical force has the double hump of human "
         "walking; the spike just after heel strike is the forefoot slapping down, which the "
         "published gains are known to do.", data),
        ("walker/gait_angles.png", "Hip flexion, knee flexion and ankle dorsiflexion of the left "
         "leg over the gait cycle (clinical angles from Geyer's inner joint angles).", data),
        ("walker/gait_activations.png", "Each left-leg muscle's activation (band: mean ± sd) and "
         "excitation (grey) over the gait cycle: the soleus and gastrocnemius build up through "
         "stance by positive force feedback, the vasti load early stance, the hip flexor swings "
         "the leg, the tibialis lifts the foot in swing.", data),
        ("walker/gait_metabolic.png", "Each left-leg muscle's metabolic power (Wang 2012, from "
         "the recorded states) over the gait cycle, and the walk's gross cost of transport "
         "(the muscles' metered energy plus the basal rate, per body mass and distance).", data),
    ]
    video = _walker_video(res, folder)
    if video is not None:
        figs.append((f"walker/{video.name}", "The same walk rendered by MuJoCo (`myotendon walk "
                     "--video walk.mp4`), in real time: the camera follows the walker, each "
                     "muscle drawn as a line beside the segments it spans, coloured by "
                     "activation on the scale of the legend.", data))
    ok_walk = not res.fell and res.success
    ok_cot = cot is not None and np.isfinite(cot) and 2.0 <= cot <= 6.0
    checks = [
        [f"walker: {seconds:g} s with the 2006 gains", res.message, "no fall", ok_walk],
        ["walker: gross cost of transport [J/(kg m)]", num("cost_of_transport"),
         f"2-6 (humans {HUMAN_COT[0]:g}-{HUMAN_COT[1]:g})", ok_cot],
    ]
    summary = {"message": res.message, "metrics": m, "units": METRIC_UNITS,
               "real_time_factor": res.meta["real_time_factor"],
               "video": None if video is None else video.name}
    return (_Section("The reflex walker", head, figs),
            [folder / n for n in WALKER_FILES] + ([video] if video is not None else []),
            checks, summary)


def _walker_video(res, folder: Path) -> Path | None:
    """The walk's video in ``folder`` (:data:`WALKER_VIDEOS`), or None where no OpenGL back end
    works (logged; the gait figures already show the walk, so no 2-D stand-in is drawn)."""
    from myotendon.viz.render import RenderError, render, video_encoder_missing

    name = WALKER_VIDEOS[1] if video_encoder_missing(WALKER_VIDEOS[0]) else WALKER_VIDEOS[0]
    try:
        return render(res, folder / name, fps=25.0, fallback=False).path
    except RenderError as e:
        if "no OpenGL back end" not in str(e):
            raise
        log.warning("walker video not written: %s", e)
        return None


def _optimize_section(out: Path, generations: int):
    """The optimisation's section: ``myotendon optimize hold_arm`` for a few generations."""
    from myotendon.optimize import api, read_history
    from myotendon.optimize.cli import scenario_path

    folder = out / "optimize"
    t0 = time.perf_counter()
    run = api.optimize(scenario_path("hold_arm"), folder, generations=generations,
                       progress=False)
    seconds = time.perf_counter() - t0
    hist = read_history(folder)
    first = float(hist.generations["f_best"][0])
    head = (f"CMA-ES (the `cma` package) tunes the planar arm's length-feedback reflex to hold a "
            f"pose: the shipped scenario `hold_arm`, {run.generations} generations, "
            f"{run.evaluations} simulations on a pool of worker processes in {seconds:.0f} s "
            f"(`myotendon optimize hold_arm --out DIR`; docs/optimize.md). The best objective "
            f"went from {first:.4g} (first generation) to {run.f_best:.4g}; stopped: {run.stop}. "
            f"The run's own report is [optimize/index.html](optimize/index.html); the walker's "
            f"gains are tuned the same way (`myotendon optimize walker_tuned`, docs/walker.md).")
    figs = [("optimize/convergence.png", "Every candidate's objective per generation with the "
             "best, median and best so far; the step size sigma; the best-so-far parameters "
             "within their bounds.", ["optimize/generations.csv", "optimize/evaluations.csv",
                                      "optimize/best.toml"])]
    checks = [["optimisation: best objective below the first generation's best",
               f"{run.f_best:.4g} vs {first:.4g}", "lower", run.f_best < first]]
    written = [folder / n for n in OPTIMIZE_FILES if (folder / n).exists()]
    return _Section("Optimisation", head, figs), written, checks


def _find_arm():
    """The arm demo function of :mod:`myotendon.viz.arm_demo`, or ``(None, reason)``."""
    try:
        from myotendon.viz.arm_demo import arm_demo
    except ModuleNotFoundError as e:
        if e.name in ("myotendon.mujoco", "myotendon.viz.arm_demo"):
            return None, ""
        log.warning("arm model not available: %s", e)
        return None, f"the MuJoCo part could not be imported ({e})"
    except ImportError as e:
        log.warning("arm model not available: %s", e)
        return None, f"the MuJoCo part could not be imported ({e})"
    return arm_demo, ""


_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; max-width: 1180px; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
figure { margin: 1.5em 0; } figure img, figure video { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.95em; color: #333; max-width: 60em; }
table { border-collapse: collapse; font-size: 0.92em; } td, th { padding: 0.25em 0.8em; border-bottom: 1px solid #eee; }
th { text-align: left; } .ok { color: #1a7f37; font-weight: bold; } .fail { color: #c62828; font-weight: bold; }
.files { font-size: 0.85em; color: #555; } code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _inline(text: str) -> str:
    """Escape ``text`` for HTML and turn `backticked` spans into code."""
    import re

    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def write_index(path: Path, sections: Sequence[_Section], checks: Sequence[Sequence[Any]], seconds: float) -> None:
    """The self-contained report: relative links to the figures (MP4 videos as HTML5
    ``<video>``), a caption under each."""
    esc = html.escape
    parts = [
        "<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
        "<title>myotendon demo</title>", f"<style>{_CSS}</style></head><body>",
        "<h1>myotendon: a Hill-type muscle-tendon model at work</h1>",
        ("<p>Muscles after Geyer &amp; Herr (2010): a contractile element with force-length and "
         "force-velocity relations, a parallel elastic element, a buffer element and an elastic tendon in force "
         "balance, with first-order activation dynamics. Every figure below was made by "
         f"<code>myotendon demo</code> in {seconds:.1f} s; the numbers behind each are in the CSV and JSON files "
         "linked under it (SI units; forces in N, lengths in m, normalized quantities marked).</p>"),
        "<h2>Checks</h2><table><tr><th>what is compared</th><th>measured</th><th>required</th><th></th></tr>",
    ]
    for check, measured, required, ok in checks:
        parts.append(f"<tr><td>{esc(str(check))}</td><td>{esc(str(measured))}</td><td>{esc(str(required))}</td>"
                     f"<td class='{'ok' if ok else 'fail'}'>{'ok' if ok else 'FAILED'}</td></tr>")
    parts.append("</table>")
    for sec in sections:
        parts.append(f"<h2>{esc(sec.title)}</h2><p>{_inline(sec.intro)}</p>")
        for rel, caption, data in sec.figures:
            links = ", ".join(f"<a href='{esc(f)}'>{esc(f)}</a>" for f in data)
            shown = (f"<video src='{esc(rel)}' controls autoplay muted loop playsinline "
                     f"preload='auto'>{esc(rel)}</video>" if rel.lower().endswith(".mp4")
                     else f"<a href='{esc(rel)}'><img src='{esc(rel)}' alt='{esc(rel)}'></a>")
            parts.append(f"<figure>{shown}"
                         f"<figcaption>{esc(caption)}"
                         + (f"<br><span class='files'>Data: {links}</span>" if links else "")
                         + "</figcaption></figure>")
    parts.append("</body></html>")
    write_text(path, "\n".join(parts) + "\n")
