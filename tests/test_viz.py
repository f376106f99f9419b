"""Figures (issue #3): every axis labelled with units, legends, PNGs written atomically."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.figure import Figure

import myotendon
from myotendon import experiments as ex
from myotendon.viz import plot, style

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def two(gh2010):
    return gh2010.select(["VAS", "SOL"])


@pytest.fixture(scope="module")
def results(two):
    return {
        "isometric": ex.isometric(two, activations=[0.5, 1.0], lengths=[0.6, 1.0, 1.4]),
        "isotonic": ex.isotonic(two, loads=[0.0, 0.5, 1.0, 1.2]),
        "isokinetic": ex.isokinetic(two, speeds=[-0.25, 0.25]),
        "twitch": ex.twitch(two),
        "tetanus": ex.tetanus(two, stimulus=0.2, duration=0.3),
        "energy": ex.energy(two, velocities=[-0.5, 0.0, 0.5]),
    }


def _check_axes(fig: Figure, *, min_legends: int = 1) -> None:
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert axes
    for ax in axes:
        if ax.get_xlabel():      # shared x axes label only the bottom one
            assert UNIT.search(ax.get_xlabel()), ax.get_xlabel()
        assert UNIT.search(ax.get_ylabel()), ax.get_ylabel()
    assert any(ax.get_xlabel() for ax in axes)
    legends = [ax.get_legend() for ax in axes if ax.get_legend() is not None] + list(fig.legends)
    assert len(legends) >= min_legends


@pytest.mark.parametrize("name", list(ex.EXPERIMENTS))
def test_experiment_figures(results, name, tmp_path):
    fig = plot.plot_experiment(results[name], "SOL")
    _check_axes(fig, min_legends=2)
    assert "SOL" in " ".join(ax.get_title(loc="left") for ax in fig.axes)
    path = plot.save_figure(fig, tmp_path / f"{name}.png")
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in tmp_path.iterdir()] == [f"{name}.png"]


def test_experiment_figure_default_muscle_and_unknown(results):
    fig = plot.plot_experiment(results["isotonic"])
    assert "VAS" in fig.axes[0].get_title(loc="left")
    with pytest.raises(KeyError, match="did you mean 'VAS'"):
        plot.plot_experiment(results["isotonic"], "VSA")


def test_curves_and_presets(gh2010, tmp_path):
    _check_axes(plot.plot_curves(gh2010["GAS"]), min_legends=4)
    _check_axes(plot.plot_curves(gh2010["GAS"], formulation="geyer2003"))
    fig = plot.plot_presets(gh2010)
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == list(gh2010.names)
    assert all(UNIT.search(ax.get_ylabel()) for ax in fig.axes)
    assert plot.save_figure(fig, tmp_path / "p.png").stat().st_size > 10_000


def test_trajectory_figure(two):
    tr = myotendon.simulate(two, 0.1, 1e-3, two.l_opt + two.l_slack, lambda t: np.where(t > 0.02, 1.0, 0.0))
    fig = plot.plot_trajectory(tr)
    _check_axes(fig)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["VAS", "SOL"]
    lines = sum(len(ax.get_lines()) for ax in fig.axes)
    assert lines == 2 * 9          # u, a, l_mtu, l_ce, v_ce and four forces per muscle


def test_trajectory_figure_with_some_fields(two):
    tr = myotendon.simulate(two, 0.05, 1e-3, two.l_opt + two.l_slack, 0.5, record=["a", "f_se"])
    fig = plot.plot_trajectory(tr, ["SOL"])
    assert sum(len(ax.get_lines()) for ax in fig.axes) == 2


def test_muscle_colors_are_fixed():
    assert style.muscle_color("VAS") == style.MUSCLE_COLORS["VAS"]
    assert style.muscle_color("XYZ", 1) != style.muscle_color("XYZ", 2)


def test_curves_of_a_muscle_with_a_short_tendon(tmp_path):
    # the static force-length panel starts where the fibre still fits inside the unit
    from myotendon import MuscleParams

    short = MuscleParams("SHORT", 600.0, 0.12, 0.005, 10.0)
    plot.save_figure(plot.plot_curves(short), tmp_path / "short.png")
    assert (tmp_path / "short.png").stat().st_size > 0


# --- what every figure must do (issue #9): legends clear of data, units, curves distinguishable --


def _all_figures(results, two, gh2010):
    from myotendon.viz.style import figure

    figs = {name: plot.plot_experiment(results[name], "SOL") for name in results}
    figs |= {f"{n}-default": plot.plot_experiment(results[n]) for n in results}
    figs["curves"] = plot.plot_curves(gh2010["SOL"])
    figs["presets"] = plot.plot_presets(gh2010)
    tr = myotendon.simulate(two, 0.1, 1e-3, two.l_opt + two.l_slack, 1.0, a0=0.01)
    figs["trajectory"] = plot.plot_trajectory(tr)
    assert figure(1, 1).canvas is not None
    return figs


def test_no_legend_covers_data_and_every_y_axis_names_quantity_and_unit(results, two, gh2010):
    from myotendon.viz.style import legend_overlaps, unlabelled_axes

    for name, fig in _all_figures(results, two, gh2010).items():
        assert legend_overlaps(fig) == [], name
        assert unlabelled_axes(fig) == [], name


def test_the_checks_catch_a_covering_legend_and_a_bare_unit():
    from myotendon.viz.style import figure, legend_overlaps, unlabelled_axes

    fig = figure(4, 3)
    ax = fig.subplots()
    ax.plot([0, 1], [1, 1], label="flat at the top")
    ax.set_ylabel("[1]")
    ax.legend(loc="center")
    assert legend_overlaps(fig) and unlabelled_axes(fig)


def test_curves_on_each_other_are_named_together(two):
    from myotendon.viz.style import coincident_groups

    assert coincident_groups([np.zeros(3), np.full(3, 1e-9), np.ones(3)]) == [[0, 1], [2]]
    tr = myotendon.simulate(two, 0.1, 1e-3, two.l_opt + two.l_slack, 1.0, a0=0.01)
    titles = [ax.get_title(loc="left") for ax in plot.plot_trajectory(tr).axes]
    assert "on each other: VAS = SOL" in titles[0]            # same activation dynamics
    assert "F_SE = F_CE (VAS, SOL)" in titles[4] and "F_PE = F_BE = 0" in titles[4]


def test_isotonic_shows_the_lengthening_branch_and_twitch_its_offsets(results):
    fig = plot.plot_experiment(results["isotonic"])
    inset = [c for ax in fig.axes for c in ax.child_axes if c.get_title() == "lengthening (load > 1)"]
    assert len(inset) == 1
    lo, hi = inset[0].get_xlim()
    v_len = results["isotonic"].tables["points"]["v_norm"]
    assert lo <= 0.0 and hi >= v_len.max() and hi < 0.2      # zoomed on the eccentric points
    fig = plot.plot_experiment(results["twitch"])
    texts = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    assert "resting force" in texts
    legend = fig.axes[1].get_legend()
    assert "peak rise" in legend.get_title().get_text()


def test_coupled_run_figures_pass_the_same_checks():
    import myotendon.mujoco as mm
    from myotendon.viz.arm_demo import flex_extend_excitation
    from myotendon.viz.coupled import FIGURES
    from myotendon.viz.style import legend_overlaps, unlabelled_axes

    arm = mm.load_builtin("planar_arm")
    result = arm.simulate(0.6, flex_extend_excitation(arm.names, flex=(0.1, 0.6, 0.3)), key="rest", every=5)
    for name, (make, _) in FIGURES.items():
        fig = make(result)
        assert legend_overlaps(fig) == [] and unlabelled_axes(fig) == [], name
    labels = [t.get_text() for ax in FIGURES["moment_arms.png"][0](result).axes
              for t in ax.get_legend().get_texts()]
    assert "BIClong = BICshort" in labels          # the two heads share the elbow path


def test_energy_figure_names_the_terms_that_lie_on_each_other(results):
    # Wang's and Bhargava's activation and maintenance heat of VAS differ by a few percent: the
    # two dashed lines would hide each other, so each carries its name and value
    fig = plot.plot_experiment(results["energy"], "VAS")
    for ax in fig.axes[:2]:
        texts = [t.get_text() for t in ax.texts]
        assert any(re.fullmatch(r"activation \d+ W", t) for t in texts), texts
        assert any(re.fullmatch(r"maintenance \d+ W", t) for t in texts), texts
    # Umberger's activation and maintenance are one term: nothing to name
    assert not any("maintenance" in t.get_text() for t in fig.axes[2].texts)
