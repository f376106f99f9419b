"""The README's API tour runs as written (so the README stays true)."""

from __future__ import annotations

import os
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_api_tour_runs(tmp_path, monkeypatch):
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no python block"
    # the tour works from any folder after 'pip install .': the shipped files through the package
    code = "\n".join(blocks)
    assert "src/" not in code
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert os.path.exists("run.csv") and os.path.exists("run.sto") and os.path.exists("isotonic.png")
    assert namespace["out"].qpos.shape[0] == namespace["out"].t.shape[0]


def test_readme_commands_run_from_any_folder_each_into_its_own(tmp_path, monkeypatch):
    import shlex

    from click.testing import CliRunner

    from myotendon.cli import main

    text = README.read_text(encoding="utf-8")
    section = text.split("## The command line", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, flags=re.S).group(1)
    lines = [ln.split("#")[0].strip() for ln in block.splitlines() if ln.startswith("myotendon ")]
    assert len(lines) >= 6
    monkeypatch.chdir(tmp_path)
    outs = []
    for line in lines:
        args = shlex.split(line)[1:]
        out = args[args.index("--out") + 1]
        outs.append(out)
        if args[0] == "demo" or "my_arm.xml" in args or "my_model.osim" in args:  # long; yours
            continue
        r = CliRunner().invoke(main, args, catch_exceptions=False)
        assert r.exit_code == 0, (line, r.output)
        assert any(Path(out).iterdir()), line
    assert len(set(outs)) == len(outs)                      # each writes into a folder of its own
    assert "results" in outs and not any(Path("results").glob("*.png"))   # the demo's stay its own
