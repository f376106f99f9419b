"""Matplotlib figures of muscles, trajectories and experiments, in one style.

Every function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (so no
global figure state and no GUI backend: figures render on the Agg canvas), with axis labels in
units and legends, in the one style of :mod:`myotendon.viz.style`; :func:`save_figure` writes
a PNG atomically. Nothing here simulates: the figures are functions of results.

>>> from myotendon.presets import geyer_herr_2010
>>> fig = plot_curves(geyer_herr_2010()["VAS"])
>>> len(fig.axes)
4
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from myotendon import curves
from myotendon.experiments import ExperimentResult, static_force_norm
from myotendon.params import MuscleParams, MuscleSet, MusclesLike, as_muscle_set
from myotendon.trajectory import Trajectory
from myotendon.viz.style import (
    MARKERS,
    act_color,
    coincident_groups,
    figure,
    muscle_color,
    panel_label,
    save_figure,
    signed_color,
    style,
)

__all__ = ["plot_curves", "plot_experiment", "plot_isokinetic", "plot_isometric", "plot_isotonic",
           "plot_presets", "plot_stimulus", "plot_trajectory", "save_figure"]

# --- muscles -------------------------------------------------------------------------------


def plot_curves(muscle: MuscleParams, formulation: str = "gh2010"):
    """The element curves of one muscle (docs/model.md §2) and its static MTU force-length relation.

    Panels: (a) ``f_L``, ``f_PE``, ``f_BE`` against ``l_ce / l_opt``; (b) ``f_V`` against
    ``v_ce / (v_max l_opt)``; (c) ``f_SE`` against tendon strain; (d) the static tendon force
    [N] against MTU length [m] at several activations (:func:`myotendon.mtu.equilibrium`).
    """
    from myotendon.mtu import equilibrium, mtu_forces

    m = muscle
    with style():
        fig = figure(9.0, 6.6)
        axs = fig.subplots(2, 2)
        x = np.linspace(0.0, 2.0, 401)
        ax = axs[0, 0]
        ax.plot(x, curves.force_length(x, w=m.w, c=m.c), color="C0", label=r"$f_L$ active (force-length)")
        ax.plot(x, curves.parallel_force(x, eps_pe=m.eps_pe), color="C1", label=r"$f_{PE}$ parallel elastic")
        if formulation == "gh2010":
            ax.plot(x, curves.buffer_force(x, w=m.w, eps_be=m.eps_be), color="C2", label=r"$f_{BE}$ buffer")
        for xv in (1.0 - m.w, 1.0 + m.w):
            ax.axvline(xv, color="0.6", lw=0.8, ls=":")
        ax.annotate(r"$f_L(1\pm w) = 0.05$", (1.0 + m.w, 0.05), xytext=(1.6, 0.6), fontsize=7.5,
                    arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 0.8})
        ax.set(xlim=(0, 2), ylim=(0, 2.0), xlabel=r"fibre length $l_{CE}$ [$l_{opt}$]",
               ylabel=r"force [$F_{max}$]")
        ax.legend(loc="upper center")
        panel_label(ax, "(a) length dependence")

        ax = axs[0, 1]
        v = np.linspace(-1.1, 1.15, 451)
        ax.plot(v, curves.force_velocity(v, n=m.n, k=m.k), color="C3", label=r"$f_V$ (Hill; eccentric: Aubert)")
        ax.axhline(m.n, color="0.6", lw=0.8, ls=":")
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
        ax.axvline(0.0, color="0.6", lw=0.8, ls=":")
        ax.text(-1.05, m.n + 0.04, f"N = {m.n:g} (lengthening at $v_{{max}}$)", fontsize=7.5)
        ax.text(0.05, 0.2, "lengthening →", fontsize=7.5, color="0.3")
        ax.text(1.0, 1.62, "linear beyond 1\n(slope 100) ", fontsize=7, color="0.3", ha="right")
        ax.text(-0.6, 0.2, "← shortening", fontsize=7.5, color="0.3")
        ax.set(xlim=(-1.1, 1.15), ylim=(0, 1.8), xlabel=r"fibre velocity $v_{CE}$ [$v_{max} l_{opt}$]",
               ylabel=r"force-velocity factor $f_V$ [1]")
        ax.legend(loc="upper left")
        panel_label(ax, "(b) force-velocity")

        ax = axs[1, 0]
        eps = np.linspace(-0.01, 0.06, 300)
        ax.plot(eps * 100.0, curves.tendon_force(eps, eps_ref=m.eps_ref), color="C4",
                label=r"$f_{SE} = (\varepsilon/\varepsilon_{ref})^2$")
        ax.axvline(m.eps_ref * 100.0, color="0.6", lw=0.8, ls=":")
        ax.text(m.eps_ref * 100.0 + 0.1, 0.15, rf"$\varepsilon_{{ref}}$ = {m.eps_ref * 100:g} %", fontsize=7.5)
        ax.set(xlim=(-1, 6), ylim=(0, 2.3), xlabel=r"tendon strain $(l_{SE} - l_{slack})/l_{slack}$ [%]",
               ylabel=r"tendon force $f_{SE}$ [$F_{max}$]")
        ax.legend(loc="upper left")
        panel_label(ax, "(c) tendon (series elastic)")

        ax = axs[1, 1]
        # from where the fibre still fits inside the unit: with a slack tendon the buffer holds it
        # at up to (1 - w) l_opt, which a short tendon (l_slack < 0.14 l_opt) does not reach
        l_lo = max(m.l_slack + 0.3 * m.l_opt, (1.0 - m.w) * m.l_opt)
        l_hi = m.l_slack * (1.0 + 1.2 * m.eps_ref) + 1.7 * m.l_opt
        l_mtu = np.linspace(l_lo, l_hi, 200)
        ms = MuscleSet([m.replace(name=f"{m.name}#{j}") for j in range(len(l_mtu))])
        for j, a in enumerate((0.0, 0.25, 0.5, 1.0)):
            l_ce = equilibrium(ms, l_mtu, a, formulation=formulation)
            f = mtu_forces(ms, l_mtu, l_ce, 0.0, a, formulation=formulation)["f_se"]
            ax.plot(l_mtu * 100.0, f, color=act_color(a), label=f"a = {a:g}")
        ax.axvline((m.l_slack + m.l_opt) * 100.0, color="0.6", lw=0.8, ls=":")
        ax.text((m.l_slack + m.l_opt) * 100.0, m.f_max * 1.55, r" $l_{slack} + l_{opt}$", fontsize=7.5)
        ax.set(xlim=(l_lo * 100, l_hi * 100), ylim=(0, m.f_max * 1.7), xlabel="MTU length [cm]",
               ylabel="static tendon force [N]")
        ax.legend(loc="upper left", title="activation", title_fontsize=7.5)
        panel_label(ax, f"(d) {m.name}: static MTU force-length")
        fig.suptitle(f"Element curves of {m.name}  (F_max = {m.f_max:g} N, l_opt = {m.l_opt * 100:g} cm, "
                     f"l_slack = {m.l_slack * 100:g} cm, v_max = {m.v_max:g} l_opt/s; {formulation})",
                     fontsize=10)
    return fig


def plot_presets(muscles: MusclesLike):
    """The parameters of a muscle set as bars: F_max [N], fibre and tendon lengths [cm], v_max."""
    ms = as_muscle_set(muscles)
    names = list(ms.names)
    x = np.arange(len(names))
    colors = [muscle_color(nm, i) for i, nm in enumerate(names)]
    with style():
        fig = figure(10.0, 3.4)
        axs = fig.subplots(1, 3)
        axs[0].bar(x, ms.f_max, color=colors)
        axs[0].set(ylabel=r"$F_{max}$ [N]")
        panel_label(axs[0], "maximum isometric force")
        axs[1].bar(x, ms.l_opt * 100.0, color=colors, label=r"fibre $l_{opt}$")
        axs[1].bar(x, ms.l_slack * 100.0, bottom=ms.l_opt * 100.0, color=colors, alpha=0.35,
                   hatch="//", edgecolor="0.4", label=r"tendon $l_{slack}$")
        axs[1].set(ylabel="length [cm]")
        axs[1].legend(loc="upper right")
        panel_label(axs[1], "fibre and tendon lengths")
        axs[2].bar(x, ms.v_max, color=colors)
        axs[2].set(ylabel=r"$v_{max}$ [$l_{opt}$/s]")
        panel_label(axs[2], "maximum shortening speed")
        for ax in axs:
            ax.set_xticks(x, names)
            ax.grid(axis="x", visible=False)
    return fig


# --- trajectories --------------------------------------------------------------------------


def plot_trajectory(tr: Trajectory, muscles: Sequence[str] | None = None):
    """A simulation's time courses: excitation and activation, MTU length, fibre length and
    velocity (normalized), element forces [N]. One colour per muscle; line styles tell the
    quantities apart (see the panel titles).
    """
    names = list(tr.names if muscles is None else muscles)
    have = set(tr.fields)
    with style():
        fig = figure(8.5, 9.0)
        axs = fig.subplots(5, 1, sharex=True, height_ratios=[1, 0.7, 1, 1, 1.3])
        for i, nm in enumerate(names):
            d = tr.muscle(nm)
            c = muscle_color(nm, i)
            if "u" in have:
                axs[0].plot(tr.t, d["u"], color=c, ls="--", lw=1.0)
            if "a" in have:
                axs[0].plot(tr.t, d["a"], color=c, label=nm)
            if "l_mtu" in have:
                axs[1].plot(tr.t, d["l_mtu"] * 100.0, color=c)
            if "l_ce" in have:
                axs[2].plot(tr.t, d["l_ce"] * 100.0, color=c)
            if "v_ce" in have:
                axs[3].plot(tr.t, d["v_ce"], color=c)
            for f, ls in (("f_se", "-"), ("f_ce", "--"), ("f_pe", ":"), ("f_be", "-.")):
                if f in have:
                    axs[4].plot(tr.t, d[f], color=c, ls=ls, lw=1.6 if f == "f_se" else 1.0)
        axs[0].set(ylabel="a, u [0-1]", ylim=(-0.05, 1.05))
        panel_label(axs[0], "activation a (solid), excitation u (dashed)" + _alike(tr, names, ["a"]))
        axs[1].set(ylabel=r"$l_{MTU}$ [cm]")
        panel_label(axs[1], "MTU length l_MTU")
        axs[2].set(ylabel=r"$l_{CE}$ [cm]")
        panel_label(axs[2], "fibre length l_CE")
        axs[3].set(ylabel=r"$v_{CE}$ [m/s]")
        panel_label(axs[3], "fibre velocity v_CE (lengthening positive)")
        axs[4].set(ylabel="force [N]", xlabel="time [s]")
        panel_label(axs[4], "tendon force F_SE (solid), F_CE (dashed), F_PE (dotted), F_BE (dash-dot)"
                    + _alike_forces(tr, names, [f for f in ("f_se", "f_ce", "f_pe", "f_be") if f in have]))
        fig.legend(*axs[0].get_legend_handles_labels(), loc="outside upper right", ncol=min(len(names), 7))
        meta = tr.meta
        fig.suptitle(f"Simulation ({meta.get('method', '?')}, dt = {meta.get('dt', float('nan')):g} s, "
                     f"{meta.get('formulation', '?')})", fontsize=10, x=0.02, ha="left")
    return fig


def _alike(tr: Trajectory, names: Sequence[str], fields: Sequence[str]) -> str:
    """``"; on each other: VAS = SOL"``: the curves of ``fields`` x ``names`` that lie on each
    other (:func:`~myotendon.viz.style.coincident_groups`), to name in a panel title; ``""``
    when every curve shows."""
    fields = [f for f in fields if f in tr.fields]
    if not fields:
        return ""
    keys = [(nm, f) for f in fields for nm in names]
    groups = [g for g in coincident_groups([tr.muscle(nm)[f] for nm, f in keys]) if len(g) > 1]
    if not groups:
        return ""
    label = (lambda k: keys[k][0]) if len(fields) == 1 else (lambda k: f"{keys[k][0]} {keys[k][1].upper()}")
    parts = [" = ".join(label(k) for k in g) for g in groups[:3]]
    return "\non each other: " + "; ".join(parts) + ("; ..." if len(groups) > 3 else "")


def _alike_forces(tr: Trajectory, names: Sequence[str], fields: Sequence[str]) -> str:
    """``"; on each other: F_CE = F_SE (VAS, SOL); F_PE = F_BE = 0 (VAS, SOL)"``: per muscle,
    the element forces whose curves lie on each other, muscles with the same pattern together."""
    short = {"f_se": "F_SE", "f_ce": "F_CE", "f_pe": "F_PE", "f_be": "F_BE"}
    patterns: dict[str, list[str]] = {}
    for nm in names:
        d = tr.muscle(nm)
        scale = max(float(np.abs(d[f]).max()) for f in fields) if fields else 0.0
        for g in coincident_groups([d[f] for f in fields]):
            if len(g) < 2:
                continue
            zero = scale > 0 and float(np.abs(d[fields[g[0]]]).max()) <= 2e-3 * scale
            text = " = ".join(short[fields[k]] for k in g) + (" = 0" if zero else "")
            patterns.setdefault(text, []).append(nm)
    if not patterns:
        return ""
    return "\non each other: " + "; ".join(f"{t} ({', '.join(m)})" for t, m in patterns.items())


# --- experiments ---------------------------------------------------------------------------


def _pick(result: ExperimentResult, muscle: str | None) -> str:
    if muscle is None:
        return "VAS" if "VAS" in result.muscles else result.muscles[0]
    if muscle not in result.muscles:
        from myotendon.params import unknown_muscle_message

        raise KeyError(unknown_muscle_message(muscle, result.muscles))
    return muscle


def plot_isometric(result: ExperimentResult, muscle: str | None = None):
    """Isometric force-length: (a) one muscle's total, active and passive force [N] against
    fibre length, measured (markers) and analytic (lines); (b) every muscle's deviation from
    ``a f_L + f_PE`` in % of F_max, against the 0.5 % requirement."""
    name = _pick(result, muscle)
    ms = _params(result)
    m = ms[name]
    one = MuscleSet([m])
    pts = result.select("points", muscle=name)
    acts = sorted(set(pts["a"].tolist()))
    with style():
        fig = figure(10.5, 4.2)
        ax, ax2 = fig.subplots(1, 2, width_ratios=[1.35, 1])
        x = np.linspace(min(pts["l_ce_norm"].min(), 0.5), max(pts["l_ce_norm"].max(), 1.6), 300)
        for a in acts:
            c = act_color(a)
            sel = np.abs(pts["a"] - a) < 1e-12
            total = m.f_max * static_force_norm(one, x[:, None], a)[:, 0]
            active = m.f_max * a * curves.force_length(x, w=m.w, c=m.c)
            ax.plot(x, total, color=c, lw=1.4)
            ax.plot(x, active, color=c, lw=1.0, ls="--")
            ax.plot(pts["l_ce_norm"][sel], pts["force"][sel], "o", color=c, mfc="none", label=f"a = {a:g}")
            ax.plot(pts["l_ce_norm"][sel], pts["force_active"][sel], "^", color=c, ms=3.5)
        ax.plot(x, m.f_max * curves.parallel_force(x, eps_pe=m.eps_pe), color="0.35", lw=1.0, ls=":")
        ax.plot(pts["l_ce_norm"], pts["force_passive"], "x", color="0.35", ms=3.5)
        from matplotlib.lines import Line2D

        handles = ax.get_legend_handles_labels()[0] + [
            Line2D([], [], color="k", lw=1.4, marker="o", mfc="none", label="total: sim (o), a f_L + f_PE (line)"),
            Line2D([], [], color="k", lw=1.0, ls="--", marker="^", ms=3.5, label="active F_CE: sim (^), a f_L (dashed)"),
            Line2D([], [], color="0.35", lw=1.0, ls=":", marker="x", ms=3.5, label="passive F_PE: sim (x), f_PE (dotted)"),
        ]
        ax.legend(handles=handles, loc="upper left")
        ax.set(xlabel=r"settled fibre length $l_{CE}$ [$l_{opt}$]", ylabel="force [N]",
               ylim=(0, m.f_max * 1.65))
        panel_label(ax, f"(a) {name}: isometric force-length")
        thr = result.summary.get("threshold_pct", 0.5)
        for i, nm in enumerate(result.muscles):
            p = result.select("points", muscle=nm)
            err = np.maximum(np.abs(p["error_norm"]) * 100.0, 1e-11)
            ax2.semilogy(p["l_ce_norm"], err, MARKERS[i % len(MARKERS)], color=muscle_color(nm, i),
                         ms=3.5, mfc="none", label=nm)
        ax2.axhline(thr, color="C3", lw=1.2, ls="--")
        ax2.text(ax2.get_xlim()[0], thr * 1.3, f" required: {thr:g} % of F_max", color="C3", fontsize=7.5)
        ax2.set(xlabel=r"settled fibre length $l_{CE}$ [$l_{opt}$]",
                ylabel=r"|sim $-$ analytic| [% of $F_{max}$] (floor 1e-11)", ylim=(5e-12, 30))
        ax2.legend(loc="upper right", ncol=4)
        panel_label(ax2, "(b) deviation from a f_L + f_PE, all muscles")
    return fig


def _params(result: ExperimentResult) -> MuscleSet:
    if result.params is not None:
        return result.params
    from myotendon.presets import geyer_herr_2010

    return geyer_herr_2010()


def plot_isotonic(result: ExperimentResult, muscle: str | None = None):
    """Quick release: (a) one muscle's tendon force and (b) fibre length against time for
    several loads; (c) the measured force-velocity points of every muscle against ``f_V``;
    (d) their deviation from the analytic force at the measured state, % of F_max."""
    name = _pick(result, muscle)
    ms = _params(result)
    m = ms[name]
    tr = result.select("traces", muscle=name)
    loads = sorted(set(tr["load_norm"].tolist()))
    show = [L for L in loads if any(abs(L - s) < 1e-9 for s in (0.0, 0.25, 0.5, 0.75, 1.0, 1.2, 1.4))] or loads
    lmax = max(max(loads) - 1.0, 1e-9)
    with style():
        fig = figure(10.5, 7.2)
        axs = fig.subplots(2, 2)
        for L in show:
            sel = np.abs(tr["load_norm"] - L) < 1e-9
            c = signed_color(L - 1.0, 1.0 if L <= 1.0 else lmax) if L != 1.0 else "0.2"
            axs[0, 0].plot(tr["time"][sel] * 1e3, tr["force_norm"][sel], color=c, label=f"{L:g}")
            axs[0, 1].plot(tr["time"][sel] * 1e3, tr["l_ce_norm"][sel], color=c, label=f"{L:g}")
        w = result.meta.get("window_s", [0.002, 0.006])
        for ax in axs[0]:
            ax.axvline(0.0, color="0.5", lw=0.8)
            ax.axvspan(w[0] * 1e3, w[1] * 1e3, color="0.85", alpha=0.5, lw=0)
        axs[0, 0].set(xlabel="time since release [ms]", ylabel=r"tendon force [$F_{max}$]")
        axs[0, 0].legend(title=r"load [$F_{max}$]", title_fontsize=7.5, loc="center left", ncol=2)
        panel_label(axs[0, 0], f"(a) {name}: force clamped at the load")
        axs[0, 1].set(xlabel="time since release [ms]", ylabel=r"fibre length $l_{CE}$ [$l_{opt}$]")
        axs[0, 1].text(0.03, 0.3, f"grey window ({w[0] * 1e3:g}-{w[1] * 1e3:g} ms after the release):\n"
                       "fibre velocity measured there\nby finite differences", transform=axs[0, 1].transAxes,
                       fontsize=7.5, va="center")
        panel_label(axs[0, 1], f"(b) {name}: fibre shortens or lengthens")

        ax = axs[1, 0]
        v = np.linspace(-1.0, 0.12, 300)
        points = [result.select("points", muscle=nm) for nm in result.muscles]
        # the lengthening branch spans a hundredth of the shortening one in v: an inset shows it
        inset = ax.inset_axes((0.13, 0.47, 0.36, 0.45))
        v_len = max([float(p["v_norm"].max()) for p in points] + [0.01]) * 1.15
        for target, vv in ((ax, v), (inset, np.linspace(-0.1 * v_len, v_len, 200))):
            target.plot(vv, curves.force_velocity(vv, n=m.n, k=m.k), color="k", lw=1.2,
                        label=r"analytic $f_V$ (at $l_{opt}$, a = 1)")
            for i, (nm, p) in enumerate(zip(result.muscles, points)):
                target.plot(p["v_norm"], p["load_norm"], MARKERS[i % len(MARKERS)],
                            color=muscle_color(nm, i), mfc="none", label=nm)
        inset.set(xlim=(-0.1 * v_len, v_len), ylim=(0.95, float(curves.force_velocity(v_len, n=m.n, k=m.k)) + 0.05),
                  xlabel=r"$v_{CE}$ [$v_{max} l_{opt}$]", ylabel=r"load [$F_{max}$]")
        inset.set_title("lengthening (load > 1)", fontsize=7.5)
        inset.tick_params(labelsize=6.5)
        inset.xaxis.label.set_size(7)
        inset.yaxis.label.set_size(7)
        ax.indicate_inset_zoom(inset, edgecolor="0.5")
        ax.set(xlabel=r"measured fibre velocity $v_{CE}$ [$v_{max} l_{opt}$]",
               ylabel=r"load [$F_{max}$]", xlim=(-1.05, 0.12), ylim=(-0.02, 1.5))
        groups = coincident_groups([np.concatenate([p["v_norm"], p["load_norm"]]) for p in points])
        if len(points) > 1 and len(groups) == 1:
            ax.text(-0.3, 0.0, f"the {len(points)} muscles' points coincide\n(normalized units)",
                    fontsize=7, color="0.3")
        ax.legend(loc="lower left", ncol=3, fontsize=6.5, handlelength=1.2, columnspacing=0.8,
                  bbox_to_anchor=(0.0, 0.13))
        panel_label(ax, "(c) force-velocity from quick releases")

        ax = axs[1, 1]
        for i, nm in enumerate(result.muscles):
            p = result.select("points", muscle=nm)
            err = np.maximum(np.abs(p["error_norm"]) * 100.0, 1e-10)
            ax.semilogy(p["load_norm"], err, MARKERS[i % len(MARKERS)], color=muscle_color(nm, i),
                        mfc="none", ms=3.5, label=nm)
        s = result.summary
        ax.plot([0, 1], [s["shortening_threshold_pct"]] * 2, color="C3", ls="--", lw=1.2)
        ax.plot([1, 1.45], [s["lengthening_threshold_pct"]] * 2, color="C3", ls="--", lw=1.2)
        ax.text(0.02, s["shortening_threshold_pct"] * 1.4, "required: 1 % (shortening)", color="C3", fontsize=7.5)
        ax.text(1.02, s["lengthening_threshold_pct"] * 1.4, "2 % (lengthening)", color="C3", fontsize=7.5)
        ax.set(xlabel=r"load [$F_{max}$]", ylabel=r"|load $-$ analytic| [% of $F_{max}$] (floor 1e-10)",
               ylim=(1e-10, 30))
        ax.legend(loc="lower left", ncol=4)
        panel_label(ax, "(d) deviation from the force-velocity relation")
    return fig


def plot_isokinetic(result: ExperimentResult, muscle: str | None = None):
    """Isokinetic ramps: (a) one muscle's tendon force and (b) fibre length against time for
    every speed; (c) force against fibre velocity along the ramps, with the points where the
    fibre passes ``l_opt`` for every muscle and the analytic ``f_V``."""
    name = _pick(result, muscle)
    ms = _params(result)
    m = ms[name]
    tr = result.select("traces", muscle=name)
    speeds = sorted(set(tr["speed_norm"].tolist()))
    smax = max(abs(s) for s in speeds)
    with style():
        fig = figure(11.5, 4.0)
        axs = fig.subplots(1, 3)
        pts = result.select("points", muscle=name)
        for s in speeds:
            sel = np.abs(tr["speed_norm"] - s) < 1e-12
            c = signed_color(s, smax)
            axs[0].plot(tr["time"][sel], tr["force_norm"][sel], color=c, label=f"{s:+g}")
            axs[1].plot(tr["time"][sel], tr["l_ce_norm"][sel], color=c, label=f"{s:+g}")
            axs[2].plot(tr["v_norm"][sel], tr["force_norm"][sel], color=c, lw=0.9, alpha=0.8)
            k = np.flatnonzero(np.abs(pts["speed_norm"] - s) < 1e-12)
            if k.size:
                axs[0].plot(pts["time"][k], pts["force_norm"][k], "o", color=c, mfc="none")
                axs[1].plot(pts["time"][k], [1.0] * k.size, "o", color=c, mfc="none")
        axs[0].set(xlabel="time since ramp start [s]", ylabel=r"tendon force [$F_{max}$]")
        # one legend for the three panels' colours, below them (the ramps fill panel (a))
        fig.legend(*axs[0].get_legend_handles_labels(), title=r"MTU speed [$v_{max} l_{opt}$]",
                   title_fontsize=7.5, ncol=len(speeds), loc="outside lower center")
        panel_label(axs[0], f"(a) {name}: force during ramps")
        axs[1].axhline(1.0, color="0.5", lw=0.8, ls=":")
        axs[1].set(xlabel="time since ramp start [s]", ylabel=r"fibre length $l_{CE}$ [$l_{opt}$]")
        panel_label(axs[1], f"(b) {name}: fibre length (o: passes $l_{{opt}}$)")
        ax = axs[2]
        v = np.linspace(-1.0, 1.0, 400)
        ax.plot(v, curves.force_velocity(v, n=m.n, k=m.k), color="k", lw=1.3, label=r"analytic $f_V$ at $l_{opt}$")
        for i, nm in enumerate(result.muscles):
            p = result.select("points", muscle=nm)
            ax.plot(p["v_norm"], p["force_norm"], MARKERS[i % len(MARKERS)], color=muscle_color(nm, i),
                    mfc="none", label=nm)
        ax.set(xlabel=r"fibre velocity $v_{CE}$ [$v_{max} l_{opt}$]", ylabel=r"tendon force [$F_{max}$]",
               xlim=(-1.0, 1.0), ylim=(0, 1.7))
        ax.legend(loc="center left", title=r"at $l_{CE} = l_{opt}$:", title_fontsize=7.5)
        panel_label(ax, "(c) force vs fibre velocity")
        ax.text(0.98, 0.03, f"thin lines: {name} ramps\nmarkers: fibre at $l_{{opt}}$", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=7.5)
    return fig


def plot_stimulus(result: ExperimentResult, muscle: str | None = None):
    """Twitch or tetanus: (a) one muscle's excitation, activation and normalized force against
    time, with the measured times; (b) every muscle's force, normalized to its peak."""
    name = _pick(result, muscle)
    tr = result.select("traces", muscle=name)
    row = result.summary["per_muscle"][name]
    t_ms = tr["time"] * 1e3
    with style():
        fig = figure(10.5, 4.0)
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(t_ms, tr["u"], color="0.5", lw=1.0, ls="--", label="excitation u")
        ax.plot(t_ms, tr["a"], color="C0", label="activation a")
        ax.plot(t_ms, tr["force_norm"], color="C3", label=r"tendon force / $F_{max}$")
        tau = row["tau_s"] * 1e3
        if result.name == "tetanus":
            t63 = row["a_rise_63_s"] * 1e3
            ax.plot([t63], [1.0 - np.exp(-1.0)], "o", color="C0", mfc="none")
            ax.annotate(f"63 % at {t63:.2f} ms (tau = {tau:g} ms)", (t63, 1.0 - np.exp(-1.0)),
                        xytext=(t63 + 25, 0.45), fontsize=7.5,
                        arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 0.8})
            text = (f"activation rise 10-90 %: {row['a_rise_10_90_s'] * 1e3:.2f} ms (tau ln 9 = {tau * np.log(9):.2f})\n"
                    f"activation fall to 37 %: {row['a_fall_37_s'] * 1e3:.2f} ms (tau_deact = {row['tau_deact_s'] * 1e3:g})\n"
                    f"force rise 10-90 %: {row['force_rise_10_90_s'] * 1e3:.1f} ms, "
                    f"fall 90-10 %: {row['force_fall_90_10_s'] * 1e3:.1f} ms")
        else:
            text = (f"peak activation {row['a_peak']:.3f} (1 - exp(-pulse/tau) = {row['a_peak_analytic']:.3f})\n"
                    f"activation fall to 37 %: {row['a_fall_37_s'] * 1e3:.2f} ms (tau_deact = {row['tau_deact_s'] * 1e3:g})\n"
                    f"force peak {row['force_peak_norm']:.3f} F_max at {row['force_time_to_peak_s'] * 1e3:.1f} ms, "
                    f"half relaxation {row['force_half_relaxation_s'] * 1e3:.1f} ms")
        ax.text(0.98, 0.97, text, transform=ax.transAxes, ha="right", va="top", fontsize=7.2,
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.8"})
        rest = float(tr["force_norm"][np.searchsorted(tr["time"], 0.0)])
        ax.annotate(f"resting force\n{rest:.2f} F_max (the\ntendon's passive\ntension)",
                    (t_ms[-1], rest), xytext=(0.98, 0.1), textcoords="axes fraction", ha="right",
                    fontsize=7.2, arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 0.8})
        ax.set(xlabel="time since excitation onset [ms]", ylabel=r"u, a [0-1]; tendon force [$F_{max}$]",
               ylim=(-0.03, 1.32))
        if result.name == "twitch":
            for a_ in (ax, ax2):
                a_.set_xlim(-10, min(150.0, float(t_ms.max())))
        if result.name == "twitch":
            ax.legend(loc="center right")
        else:  # during the stimulus, above the lines at zero and below the plateau
            ax.legend(loc="lower center", bbox_to_anchor=(0.5, 0.1))
        panel_label(ax, f"(a) {name}: {result.name}")
        for i, nm in enumerate(result.muscles):
            p = result.select("traces", muscle=nm)
            base = float(p["force_norm"][np.searchsorted(p["time"], 0.0)])
            rise = max(float(p["force_norm"].max()) - base, 1e-12)
            ax2.plot(p["time"] * 1e3, (p["force_norm"] - base) / rise, color=muscle_color(nm, i),
                     label=f"{nm}: +{rise:.2f}")
        p = result.select("traces", muscle=result.muscles[0])
        ax2.plot(p["time"] * 1e3, p["a"] / max(float(p["a"].max()), 1e-12), color="k", ls=":", lw=1.0,
                 label=f"activation / peak (tau = {tau:g} ms)")
        ax2.set(xlabel="time since excitation onset [ms]",
                ylabel="force above rest [its peak rise]", ylim=(-0.03, 1.12))
        # beside the axes: the curves fill the panel; the title says what the numbers are
        ax2.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                   title="peak rise of the\ntendon force above\nits resting value\n[F_max]",
                   title_fontsize=7.2, alignment="left")
        panel_label(ax2, "(b) all muscles: force rise, each scaled to its peak")
    return fig


def plot_energy(result: ExperimentResult, muscle: str | None = None):
    """Energy experiment: each model's terms against fibre velocity for one muscle, and every
    muscle's total per kg (Bhargava 2004)."""
    m = _pick(result, muscle)
    labels = {"wang2012": "Wang 2012 (SCONE)", "bhargava2004": "Bhargava 2004 (OpenSim)",
              "umberger2010": "Umberger 2010 (OpenSim)"}
    terms = [("rate_activation", "activation"), ("rate_maintenance", "maintenance"),
             ("rate_activation_maintenance", "activation + maintenance"), ("rate_shortening", "shortening heat"),
             ("rate_work", "mechanical work"), ("rate_total", "total")]
    with style():
        fig = figure(16.0, 4.4)
        axes = fig.subplots(1, 4)
        top = max(float(np.nanmax(result.select("points", muscle=m, model=k)["rate_total"])) for k in labels)
        for ax, (model, title) in zip(axes[:3], labels.items()):
            rows = result.select("points", muscle=m, model=model)
            for k, (col, label) in enumerate(terms):
                y = rows[col]
                if np.all(np.isnan(y)):
                    continue
                ax.plot(rows["v_norm"], y, label=label, color=f"C{k}",
                        lw=2.2 if col == "rate_total" else 1.4, ls="-" if col == "rate_total" else "--")
            _name_close_lines(ax, rows, [(col, label, f"C{k}") for k, (col, label) in enumerate(terms)
                                         if col in ("rate_activation", "rate_maintenance")], top)
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.axvline(0.0, color="0.6", lw=0.8)
            ax.set_title(f"{m}: {title}", loc="left")
            ax.set_xlabel("fibre velocity [v_max l_opt] (lengthening +)")
            # one scale for the three models; the lengthening work and the heat that offsets it
            # (no negative total) run off it
            ax.set_ylim(-1.0 * top, 1.6 * top)
            ax.set_ylabel("rate [W]")
        axes[1].text(0.98, 0.03, "lengthening: the heat offsets\nthe negative work, total >= 0",
                     transform=axes[1].transAxes, ha="right", va="bottom", fontsize=8, color="0.3")
        # one legend for the terms of the three model panels, below them (the curves fill them)
        handles: dict[str, Any] = {}
        for a_ in axes[:3]:
            for h, lab in zip(*a_.get_legend_handles_labels()):
                handles.setdefault(lab, h)
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=len(handles),
                   fontsize=8)
        ax = axes[3]
        for j, name in enumerate(result.muscles):
            rows = result.select("points", muscle=name, model="bhargava2004")
            ax.plot(rows["v_norm"], rows["rate_total_per_kg"], color=muscle_color(name, j), label=name)
        ax.axvline(0.0, color="0.6", lw=0.8)
        names = list(result.muscles)
        groups = [[names[i] for i in g] for g in coincident_groups(
            [result.select("points", muscle=n, model="bhargava2004")["rate_total_per_kg"] for n in names],
            rtol=0.03) if len(g) > 1]
        if groups:
            ax.text(0.98, 0.55, "within 3 % of each other:\n" + "\n".join(", ".join(g) for g in groups),
                    transform=ax.transAxes, ha="right", va="top", fontsize=8, color="0.3")
        ax.set_title("every muscle: total per kg (Bhargava)", loc="left")
        ax.set_xlabel("fibre velocity [v_max l_opt] (lengthening +)")
        ax.set_ylabel("rate [W/kg]")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


def _name_close_lines(ax, rows, lines: list[tuple[str, str, str]], top: float) -> None:
    """Write name and value beside each of ``lines`` (column, label, colour) at the right edge
    where two of them lie within a few percent of ``top`` of each other, so neither hides the
    other without a word (activation and maintenance heat are nearly equal in some models)."""
    ends = [(float(rows[col][-1]), label, colour) for col, label, colour in lines
            if not np.all(np.isnan(rows[col]))]
    if len(ends) < 2 or abs(ends[0][0] - ends[1][0]) > 0.06 * top:
        return
    ends.sort()
    x = float(rows["v_norm"][-1])
    for (y, label, colour), va in zip(ends, ("top", "bottom")):
        ax.annotate(f"{label} {y:.0f} W", (x, y), xytext=(0, -3 if va == "top" else 3),
                    textcoords="offset points", ha="right", va=va, fontsize=7.5, color=colour)


_PLOTS = {"isometric": plot_isometric, "isotonic": plot_isotonic, "isokinetic": plot_isokinetic,
          "twitch": plot_stimulus, "tetanus": plot_stimulus, "energy": plot_energy}


def plot_experiment(result: ExperimentResult, muscle: str | None = None):
    """The figure of any experiment result (dispatch on ``result.name``).

    ``muscle`` picks the muscle of the detailed panels (default VAS, or the first).
    """
    return _PLOTS[result.name](result, muscle)
