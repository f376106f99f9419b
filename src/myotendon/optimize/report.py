"""The report of a run: the convergence figure and ``index.html``, made from the run's folder.

:func:`plot_convergence` draws, against the generation, every candidate's value (failures
marked at the top), the best and median of each generation and the best so far; CMA-ES's step
size sigma; and the best-so-far parameters as fractions of their ranges. :func:`write_report`
saves it as ``convergence.png``, asks the problem for figures of the best candidate (the
``hold`` problem's ``best_run.png``), and writes ``index.html``, which links them with the
run's summary, the best parameters, the failures by reason and the data files.
"""

from __future__ import annotations

import html
import math
import os
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from myotendon.files import atomic_path, atomic_write
from myotendon.optimize.logs import History, read_history

__all__ = ["plot_convergence", "write_report"]

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; max-width: 1100px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.95em; color: #333; max-width: 60em; }
table { border-collapse: collapse; font-size: 0.92em; }
td, th { padding: 0.25em 0.8em; border-bottom: 1px solid #eee; } th { text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def plot_convergence(history: History):
    """The convergence figure of a run (a Matplotlib figure; see the module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = history.generations
    gen = np.asarray(g["generation"])
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(13.0, 3.8), layout="constrained")
    ok = ~history.failed
    values = history.f[ok]
    log_y = values.size > 0 and bool(np.all(values > 0))
    ax1.plot(history.generation[ok], values, ".", color="0.7", ms=3, label="candidates")
    ax1.plot(gen, g["f_best"], "-", color="C0", label="best of generation")
    ax1.plot(gen, g["f_median"], "--", color="C1", label="median of generation")
    ax1.plot(gen, g["f_best_so_far"], "-", color="k", lw=2.0, label="best so far")
    if np.any(history.failed):
        top = np.nanmax(values) if values.size else 1.0
        ax1.plot(history.generation[history.failed],
                 np.full(int(history.failed.sum()), top), "x", color="C3", ms=5,
                 label="failed (penalty), drawn at the top")
    if log_y:
        ax1.set_yscale("log")
    finite_median = np.asarray(g["f_median"])[np.isfinite(g["f_median"])]
    if values.size and finite_median.size:
        low = np.nanmin(values)
        high = min(np.nanmax(values), np.nanmax(finite_median) * (3 if log_y else 1.5))
        if high > low:
            pad = (high / low) ** 0.05 if log_y else 0.05 * (high - low)
            ax1.set_ylim(low / pad if log_y else low - pad, high * pad if log_y else high + pad)
    ax1.set(xlabel="generation", ylabel="objective [weighted sum of terms]",
            title="Objective")
    ax1.legend(loc="upper right", fontsize=7)
    ax2.semilogy(gen, g["sigma"], color="C2")
    ax2.set(xlabel="generation", ylabel="sigma [in units of each parameter's scale]",
            title="CMA-ES step size")
    params = history.meta.get("parameters", [])
    best_rows = _best_so_far_rows(history)
    named = _largest_movers(best_rows, params, LABELLED_PARAMETERS)
    for j, p in enumerate(params):
        frac = (best_rows[:, j] - p["low"]) / (p["high"] - p["low"])
        if j in named:  # tab10 without its grey (C7), which the unnamed lines use
            colour = f"C{(0, 1, 2, 3, 4, 5, 6, 8, 9)[named.index(j) % 9]}"
            ax3.plot(gen[: len(frac)], frac, lw=1.4, color=colour, label=p["name"], zorder=3)
        else:
            ax3.plot(gen[: len(frac)], frac, lw=0.8, color="0.75", zorder=2)
    others = len(params) - len(named)
    ax3.set(xlabel="generation", ylabel="(x - low) / (high - low) [-]", ylim=(-0.02, 1.02),
            title="Best-so-far parameters in their bounds"
                  + (f"\n(the {len(named)} that moved most named; {others} others grey)" if others else ""))
    if named:
        ax3.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
    return fig


LABELLED_PARAMETERS = 8
"""At most this many parameters are named in the convergence figure: those that moved most."""


def _largest_movers(best_rows: np.ndarray, params: list[dict], n: int) -> list[int]:
    """Indices of the ``n`` parameters whose best-so-far value moved most over the run, as
    fractions of their bounds (all of them when there are ``n`` or fewer), in parameter order.

    >>> rows = np.array([[0.0, 5.0, 1.0], [0.5, 5.0, 1.1]])
    >>> ps = [{"low": 0.0, "high": 1.0}, {"low": 0.0, "high": 10.0}, {"low": 0.0, "high": 2.0}]
    >>> _largest_movers(rows, ps, 2)
    [0, 2]
    """
    if len(params) <= n:
        return list(range(len(params)))
    finite = np.isfinite(best_rows).all(axis=1)
    if not finite.any():
        return []
    rows = best_rows[finite]
    span = np.array([p["high"] - p["low"] for p in params])
    moved = np.abs(rows[-1] - rows[0]) / span
    return sorted(int(j) for j in np.argsort(-moved, kind="stable")[:n])


def _best_so_far_rows(history: History) -> np.ndarray:
    """The best-so-far candidate after each generation, ``(n_generations, n)``."""
    gens = np.asarray(history.generations["generation"], dtype=np.int64)
    rows = np.full((len(gens), history.x.shape[1]), np.nan)
    best, best_x = math.inf, None
    for k, gen in enumerate(gens):
        sel = (history.generation == gen) & ~history.failed
        if np.any(sel):
            i = int(np.argmin(np.where(sel, history.f, np.inf)))
            if history.f[i] < best:
                best, best_x = history.f[i], history.x[i]
        if best_x is not None:
            rows[k] = best_x
    return rows


def write_report(out: str | os.PathLike[str], *, scenario: Any = None, result: Any = None
                 ) -> list[Path]:
    """Write ``convergence.png``, the problem's figures of the best candidate and
    ``index.html`` into the run's folder ``out``; returns the paths written."""
    import matplotlib.pyplot as plt

    d = Path(out)
    history = read_history(d)
    written = []
    fig = plot_convergence(history)
    with atomic_path(d / "convergence.png") as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)
    written.append(d / "convergence.png")
    extra: list[Path] = []
    if scenario is not None and result is not None and result.best:
        kind = scenario.kind
        problem = None
        if kind.figures is not None or kind.export is not None:
            problem = scenario.build()[0]
        if kind.figures is not None:
            extra += kind.figures(problem, result.best, d)
        if kind.export is not None:
            extra += kind.export(problem, result.best, d)
    written += extra
    atomic_write(d / "index.html", _page(history, scenario, result, extra))
    written.append(d / "index.html")
    return written


def _page(history: History, scenario: Any, result: Any, extra: list[Path]) -> str:
    esc = html.escape
    meta = history.meta
    g = history.generations
    n_gen = len(g.get("generation", []))
    title = f"CMA-ES run: {Path(str(meta.get('scenario', 'objective'))).name}"
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{esc(title)}</h1>"]
    if meta.get("description"):
        parts.append(f"<p>{esc(meta['description'])}</p>")
    best = int(np.argmin(np.where(history.failed, np.inf, history.f))) if len(history.f) else -1
    rows = [("problem", meta.get("problem", "(a Python objective)")),
            ("objective", _objective_text(meta)),
            ("sub-scenarios", ", ".join(meta.get("subscenarios", [])) or "one"),
            ("seed, population, initial sigma",
             f"{meta.get('seed')}, {meta.get('popsize') or 'cma default'}, {meta.get('sigma0')}"),
            ("generations, evaluations", f"{n_gen}, {len(history.f)}"),
            ("failed evaluations", f"{int(history.failed.sum())}"),
            ("best value", f"{history.f[best]:.6g} (generation {history.generation[best]})"
             if best >= 0 and not history.failed[best] else "none"),
            ("stopped because", result.stop if result is not None else ""),
            ("wall time of the generations",
             f"{float(np.sum(g.get('seconds', [0.0]))):.1f} s")]
    parts.append("<h2>Run</h2><table>")
    parts += [f"<tr><th>{esc(k)}</th><td>{esc(str(v))}</td></tr>" for k, v in rows]
    parts.append("</table>")
    if best >= 0 and not history.failed[best]:
        parts.append("<h2>Best parameters</h2><table><tr><th>parameter</th><th>best</th>"
                     "<th>start</th><th>low</th><th>high</th><th>scale</th></tr>")
        for j, p in enumerate(meta.get("parameters", [])):
            parts.append(f"<tr><td><code>{esc(p['name'])}</code></td>"
                         + "".join(f"<td class='num'>{v:.6g}</td>" for v in
                                   (history.x[best, j], p["start"], p["low"], p["high"],
                                    p["scale"])) + "</tr>")
        parts.append("</table><p>Exact values: <a href='best.toml'>best.toml</a>.</p>")
        if history.terms:
            units = meta.get("units", {})
            parts.append("<table><tr><th>term</th><th>value of the best</th><th>unit</th></tr>")
            for t, v in history.terms.items():
                parts.append(f"<tr><td>{esc(t)}</td><td class='num'>{v[best]:.6g}</td>"
                             f"<td>{esc(units.get('term:' + t, ''))}</td></tr>")
            parts.append("</table>")
    parts.append("<h2>Convergence</h2><figure><img src='convergence.png' alt='convergence'>"
                 "<figcaption>Left: every successful candidate (grey), the best and median of "
                 "each generation and the best so far; failed candidates, which CMA-ES was "
                 "told the penalty for, are crosses at the top. Middle: CMA-ES's step size. "
                 "Right: the best-so-far parameters as fractions of their bounds.</figcaption>"
                 "</figure>")
    for p in extra:
        if p.suffix == ".png":
            parts.append(f"<figure><img src='{esc(p.name)}' alt='{esc(p.stem)}'><figcaption>"
                         f"The best candidate, simulated again ({esc(p.name)}).</figcaption>"
                         "</figure>")
    reasons = Counter(r for r, f in zip(history.failure, history.failed) if f)
    if reasons:
        parts.append("<h2>Failed evaluations</h2><table><tr><th>count</th><th>reason</th></tr>")
        parts += [f"<tr><td class='num'>{n}</td><td>{esc(r)}</td></tr>"
                  for r, n in reasons.most_common(20)]
        parts.append("</table>")
    files = ["generations.csv", "evaluations.csv", "best.toml"] + [
        p.name for p in extra if p.suffix != ".png"]
    parts.append("<h2>Files</h2><p>" + ", ".join(f"<a href='{esc(f)}'>{esc(f)}</a>"
                                                 for f in files)
                 + " (each CSV with a JSON file of units beside it); the checkpoint "
                   "<code>state.pkl</code> resumes the run.</p>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _objective_text(meta: dict) -> str:
    obj = meta.get("objective")
    if not obj:
        return "the objective function"
    terms = " + ".join(f"{w:g} * {t}" for t, w in obj["terms"].items())
    return f"{obj['aggregate']} over the sub-scenarios of {terms}"
