"""The README's Python examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for code in blocks:
        exec(compile(code, str(README), "exec"), namespace)  # noqa: S102 - our own README
    assert (tmp_path / "run.csv").exists() and (tmp_path / "run.png").exists()


def test_readme_scenario_example_loads_and_runs(tmp_path):
    from armlab.scenarios import load_scenario

    (block,) = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    path = tmp_path / "my_case.toml"
    path.write_text(block)
    sc = load_scenario(path)
    assert sc.plant.m1 == 1.2 and sc.nominal.m1 == 0.7
    res = sc.with_overrides({"sim.t_final": 1.0, "sim.transient": 0.5}).simulate()
    assert res.success and res.info["scenario"] == "my_case"
