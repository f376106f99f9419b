"""``myotendon import``: bring your own model (an OpenSim ``.osim`` file, or an MJCF file with
MuJoCo muscles) and write a MuJoCo model with a muscle table, a report and fidelity figures.

A thin shell over :mod:`myotendon.interop` (docs/interop.md).
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import click

from myotendon.cli.options import check_out, out_options, print_table, writing, written
from myotendon.cli.policy import command

__all__ = ["EXAMPLE", "FILES", "import_model"]

FILES = ("*.xml", "*_muscles.toml", "*_paths.json", "report.txt", "fidelity.csv",
         "fidelity.png")
"""What the command writes into --out (globs)."""

EXAMPLE = "elbow_mj_muscles"
"""MODEL name of the shipped MJCF example with four MuJoCo muscles and a ligament."""

_EXAMPLE = """
\b
Examples:
  myotendon import arm26.osim --out results/arm26
  myotendon import myoelbow.xml --out results/myoelbow
  myotendon import elbow_mj_muscles --out results/import

\b
MODEL is an OpenSim model (.osim, read and evaluated with OpenSim's Python package), an
MJCF file whose MuJoCo <muscle> actuators are converted into compliant muscles, or
elbow_mj_muscles, a shipped MJCF example.

\b
Writes into DIR: NAME.xml (the MuJoCo model; for an MJCF file a copy of it), NAME_muscles.toml
(the muscle table, to edit), for .osim NAME_paths.json (the function paths of the muscles
MuJoCo's tendons cannot reproduce; load the three with myotendon.interop.osim_model.load_osim),
report.txt (every approximation, fallback and clip, and why),
fidelity.csv and fidelity.png: for .osim, muscle-tendon lengths and moment arms against
OpenSim's over each coordinate's range; for MJCF, each converted muscle's static force at full
activation and passive against MuJoCo's, in F_max.
"""


@command("import", epilog=_EXAMPLE)
@click.argument("model", metavar="MODEL", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--points", type=click.IntRange(3, 201), default=11, show_default=True,
              help="Points of each sweep of the fidelity check.")
@out_options
def import_model(model: Path, points: int, out: Path, overwrite: bool) -> None:
    """Import a model: OpenSim .osim -> MJCF + muscle table, or MuJoCo muscles -> ours."""
    if not model.is_file() and str(model) == EXAMPLE:
        from myotendon.interop import mujoco_example
        model = mujoco_example()
    if not model.is_file():
        raise click.BadParameter(f"{str(model)!r}: no such file (nor {EXAMPLE!r}, the shipped "
                                 f"example)", param_hint="'MODEL'")
    check_out(out, FILES, overwrite)
    from myotendon.files import atomic_write, write_table_csv
    from myotendon.viz.style import save_figure

    if model.suffix.lower() == ".osim":
        from myotendon.interop.osim import import_osim, path_fidelity
        from myotendon.viz.interop import plot_path_fidelity

        imp = import_osim(model, progress=True)
        fid = path_fidelity(imp, n=points)
        tendons = path_fidelity(imp, n=points, functions=False) if imp.function_paths else fid
        report = [f"{model.name}: {len(imp.muscles)} muscles, coordinates "
                  f"{', '.join(imp.coordinates)}"]
        for key, lines in imp.notes.items():
            report += [f"{key}: {line}" for line in lines]
        fig = plot_path_fidelity(fid, f"{model.stem}: ", before=tendons)
        with writing(out):
            paths = list(imp.write(out, model.stem))
            rows = [(n, "yes" if w else "no", k, a, b, c, e) for n, w, k, a, b, c, e in zip(
                fid.names, fid.wraps, fid.kinds, fid.max_length_mm, fid.rms_length_mm,
                fid.max_arm_mm, fid.rms_arm_mm)]
            columns = {**fid.table(), "tendon_max_length_mm": tendons.max_length_mm,
                       "tendon_max_moment_arm_mm": tendons.max_arm_mm}
            paths += write_table_csv(out / "fidelity.csv", columns,
                                     {"max_length_mm": "mm", "rms_length_mm": "mm",
                                      "max_moment_arm_mm": "mm", "rms_moment_arm_mm": "mm",
                                      "tendon_max_length_mm": "mm",
                                      "tendon_max_moment_arm_mm": "mm"},
                                     title=f"{model.name} against OpenSim, {fid.n_poses} poses")
            paths.append(save_figure(fig, out / "fidelity.png"))
            atomic_write(out / "report.txt", "\n".join(report) + "\n")
            paths.append(out / "report.txt")
        print_table(["muscle", "wraps", "path", "max dL [mm]", "RMS dL [mm]", "max d arm [mm]",
                     "RMS d arm [mm]"], rows)
        written(paths, out)
        return

    import myotendon.interop as mi
    from myotendon.interop.fidelity import conversion_fidelity
    from myotendon.viz.interop import plot_conversion_fidelity

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the report says it all
        conv = mi.convert(model)
    fid = conversion_fidelity(conv, n=points)
    fig = plot_conversion_fidelity(fid, f"{model.stem}: ")
    with writing(out):
        xml = out / f"{model.stem}.xml"
        paths = []
        if xml.resolve() != model.resolve():
            shutil.copyfile(model, xml)
            paths.append(xml)
        paths.append(conv.write_table(out / f"{model.stem}_muscles.toml"))
        paths += write_table_csv(out / "fidelity.csv", fid.table(),
                                 title=f"{model.name}: converted muscles against MuJoCo's, F_max")
        paths.append(save_figure(fig, out / "fidelity.png"))
        atomic_write(out / "report.txt", conv.report() + "\n")
        paths.append(out / "report.txt")
    print_table(["muscle", "fallback", "RMS active [F_max]", "max active [F_max]",
                 "max passive [F_max]"],
                [(n, "yes" if f else "no", a, b, c) for n, f, a, b, c in zip(fid.names, fid.fallback, fid.rms_active,
                                                          fid.max_active, fid.max_passive)])
    click.echo("load it with myotendon.mujoco.load(MODEL.xml, MODEL_muscles.toml, "
               "existing='replace'): the copy still has MuJoCo's muscles")
    written(paths, out)
