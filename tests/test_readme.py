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
