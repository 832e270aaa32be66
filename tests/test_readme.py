"""The README's examples run as written and do what the README says they do."""

from __future__ import annotations

import linecache
import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_python_blocks_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for k, code in enumerate(blocks):
        # each block under a name of its own, in linecache as a notebook keeps its cells:
        # a controller's law is read back from its source
        name = f"<README.md block {k}>"
        linecache.cache[name] = (len(code), None, code.splitlines(True), name)
        exec(compile(code, name, "exec"), namespace)  # noqa: S102 - our own README
    assert (tmp_path / "run.csv").exists() and (tmp_path / "run.png").exists()
    # the first block: the parametric test with disturbance set 2 at 10 kHz
    res = namespace["res"]
    assert res.info["plant"]["m1"] == 1.2
    assert res.t[-1] == pytest.approx(20.0)
    np.testing.assert_allclose(res.disturbance[:, 0], 10 * np.sin(res.t), atol=1e-9)
    np.testing.assert_allclose(res.disturbance[:, 1], -10 * np.sin(2 * res.t), atol=1e-9)
    # the batch block: one row per mass, in the order given
    out = namespace["out"]
    assert out.metrics["max_error_after"].shape == (4, 2)
    # the own-controller block: registered by name, and it tracks
    from armlab.control import make_controller
    from armlab.sim import SimConfig, simulate
    from armlab.trajectory import THESIS_SLOW

    mine = simulate(namespace["TwoLinkArm"](), make_controller("my_smc"), THESIS_SLOW,
                    config=SimConfig(t_final=6.0, transient=5.0), warn=False)  # fmt: skip
    assert mine.success and np.all(mine.metrics["max_error_after"] < 1e-3)


def test_readme_scenario_example_loads_and_runs(tmp_path):
    from armlab.scenarios import load_scenario

    (block,) = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    path = tmp_path / "my_case.toml"
    path.write_text(block)
    sc = load_scenario(path)
    assert sc.plant.m1 == 1.2 and sc.nominal.m1 == 0.7
    res = sc.with_overrides({"sim.t_final": 0.6, "sim.transient": 0.3}).simulate()
    assert res.info["scenario"] == "my_case"
    assert res.t[-1] == pytest.approx(0.6) and np.all(np.isfinite(res.q))
    # d1 = 8 sin t as written; d2 uniform in (-10, 10), one value per 0.5 s interval
    np.testing.assert_allclose(res.disturbance[:, 0], 8 * np.sin(res.t), atol=1e-9)
    d2 = res.disturbance[:, 1]
    assert np.all((d2 > -10) & (d2 < 10))
    for lo, hi in ((0.0, 0.5), (0.5, 0.6)):
        window = d2[(res.t >= lo) & (res.t < hi)]
        assert np.ptp(window) == 0.0
    assert d2[res.t < 0.5][0] != d2[res.t >= 0.5][0]
