"""A controller written by a user, outside the package: the worked example of
``docs/controllers.md``, through Python, the CLI and sweeps, from a notebook cell, and
the conformance checker's one-line finding for each kind of mistake."""

from __future__ import annotations

import json
import linecache
import re
import shutil
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from armlab.cli import app
from armlab.control import check_controller, load_controller_file, make_controller
from armlab.errors import ParameterError
from armlab.model import TwoLinkArm
from armlab.scenarios import load_scenario
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.trajectory import Setpoint

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "exp_reaching.py"
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


def test_the_docs_show_the_tested_example_whole():
    doc = (ROOT / "docs" / "controllers.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    assert EXAMPLE.read_text() in blocks
    n = len(EXAMPLE.read_text().splitlines())
    assert 30 <= n <= 60


def test_example_follows_its_reaching_law():
    """Exact model, no disturbance: outside the layer ``sdot = -k s - eta`` (s > 0), so
    ``s(t) = (s0 + eta/k) exp(-k t) - eta/k`` until ``s`` reaches ``phi``.  The torque is
    held over each 0.1 ms period while the arm moves, so the sampled loop follows this to
    O(T): about 5e-4 rad/s here, against a change of 1.2 rad/s."""
    (cls,) = load_controller_file(EXAMPLE)
    ctrl = make_controller("exp_reaching", k=(5.0, 5.0), eta=(20.0, 20.0), phi=(0.01, 0.01))
    arm = TwoLinkArm()
    ref = Setpoint(0.3, 0.2)
    res = simulate(arm, ctrl, ref, q0=(0.0, 0.0), config=SimConfig(t_final=0.1, transient=0.05),
                   warn=False)  # fmt: skip
    lam = 4.0
    s0 = lam * np.array([0.3, 0.2])
    for j in range(2):
        k, eta = 5.0, 20.0
        pred = (s0[j] + eta / k) * np.exp(-k * res.t) - eta / k
        outside = pred > 0.05
        assert outside.sum() > 50
        np.testing.assert_allclose(res.s[outside, j], pred[outside], rtol=0, atol=1e-3)
        assert np.all(np.abs(res.s[res.t > 0.08, j]) < 0.01 + 1e-6)  # inside the layer later


def test_example_tracks_like_the_thesis_smc_under_disturbance():
    load_controller_file(EXAMPLE)
    run = load_scenario("thesis_dist2").to_run()
    ctrl = make_controller("exp_reaching", run.controller.nominal)
    res = simulate(run.plant, ctrl, run.reference, run.disturbance, q0=run.q0, warn=False,
                   config=SimConfig(t_final=8.0, transient=5.0))  # fmt: skip
    assert res.success
    assert np.all(res.metrics["max_error_after"] < 0.02)  # thesis SMC: about 0.011 rad


def test_user_law_in_a_batch_with_builtins_equals_single_runs():
    load_controller_file(EXAMPLE)
    base = load_scenario("thesis_dist3").to_run()
    runs = [Run(plant=base.plant, controller=make_controller(n), reference=base.reference,
                disturbance=base.disturbance, q0=base.q0, seed=s)
            for n, s in (("smc", 1), ("exp_reaching", 2), ("pid", 3),
                         ("exp_reaching", 4))]  # fmt: skip
    cfg = SimConfig(t_final=0.5, transient=0.25)
    out = simulate_batch(runs, cfg, record_stride=5, warn=False)
    for i, r in enumerate(runs):
        one = simulate_batch([r], cfg, record_stride=5, warn=False)
        for key, v in out.metrics.items():
            np.testing.assert_array_equal(v[i], one.metrics[key][0], err_msg=key)
        np.testing.assert_array_equal(out.trajectories[:, :, i], one.trajectories[:, :, 0])


def test_a_law_from_a_notebook_cell_runs(tmp_path):
    """A notebook keeps a cell's source in linecache under a made-up file name."""
    src = EXAMPLE.read_text().replace('"exp_reaching"', '"exp_reaching_cell"')
    filename = "<ipython-input-7-cell>"
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    ns = {"__name__": "__main__"}
    exec(compile(src, filename, "exec"), ns)  # noqa: S102 - the test's own code
    ctrl = make_controller("exp_reaching_cell")
    res = simulate(TwoLinkArm(), ctrl, Setpoint(0.3, 0.2),
                   config=SimConfig(t_final=0.2, transient=0.1), warn=False)  # fmt: skip
    assert res.success and res.metrics["max_error"][0] > 0


def test_cli_runs_a_file_controller_everywhere(tmp_path):
    law = tmp_path / "laws" / "my_law.py"
    law.parent.mkdir()
    shutil.copy(EXAMPLE, law)
    case = tmp_path / "case.toml"
    sc = load_scenario("thesis_dist2").with_overrides({"sim.t_final": 1.0, "sim.transient": 0.5})
    text = sc.to_toml()
    text = text.replace('[controller]\ntype = "smc"', '[controller]\nfile = "laws/my_law.py"')
    text = re.sub(r"(?m)^(K|lam|phi|switch) = .*\n", "", text)
    case.write_text(text)
    r = invoke("simulate", case, "--out", tmp_path / "run")
    assert r.exit_code == 0, r.output
    saved = (tmp_path / "run" / "scenario.toml").read_text()
    assert 'type = "exp_reaching"' in saved and str(law.resolve()) in saved
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics is not None
    r = invoke("simulate", "thesis_slow_sat", "--controller-file", law, "--t-final", "0.5",
               "--out", tmp_path / "run2")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert 'type = "exp_reaching"' in (tmp_path / "run2" / "scenario.toml").read_text()
    r = invoke("compare", "--controller-file", law, "--controllers", "smc",
               "--scenarios", "thesis_dist2", "--out", tmp_path / "cmp")  # fmt: skip
    assert r.exit_code == 0, r.output
    table = (tmp_path / "cmp" / "comparison.csv").read_text()
    assert "exp_reaching" in table and "smc" in table
    r = invoke("check-controller", law)
    assert r.exit_code == 0 and "exp_reaching: ok" in r.output, r.output


def test_cli_sweeps_a_file_controller(tmp_path):
    law = tmp_path / "my_law.py"
    shutil.copy(EXAMPLE, law)
    study = tmp_path / "study.toml"
    study.write_text(textwrap.dedent("""\
        name = "user_law_sweep"
        base = "thesis_dist2"
        chunk_size = 2
        [overrides]
        "controller.type" = "exp_reaching"
        "sim.t_final" = 0.5
        "sim.transient" = 0.25
        [[grid]]
        path = "plant.m1"
        values = [0.5, 0.9]
        [success]
        max_error_after = 0.5
    """))
    r = invoke("sweep", study, "--controller-file", law, "--out", tmp_path / "sw")
    assert r.exit_code == 0, r.output
    import pandas as pd

    runs = pd.read_parquet(tmp_path / "sw" / "runs.parquet")
    assert len(runs) == 2 and set(runs["status"]) == {"finished"}


MISTAKES = {
    "numba_law": ("from numba import njit\n", "    @staticmethod\n    @njit\n    def law(c):",
                  "is a numba function"),
    "unused_parameter": ("", None, "parameter `unused` is declared but never read"),
    "undeclared_state": ("", "        c.x.memory[j] = 1.0", "state `memory` is not declared"),
    "writes_measurement": ("", "        c.q[j] = 0.0", "is a measurement; a law cannot write it"),
    "non_finite": ("", "        c.tau[j] = 1.0 / (c.q[j] - c.q[j])", "finite"),
    "plain_helper": ("def helper(x):\n    return 2 * x\n\n\n", "        c.s[j] = helper(e)",
                     "`helper`, a plain Python function"),
    "builtin_max": ("", "        c.s[j] = max(e, 0.0)", "builtin max compiles to a call"),
    "not_inlined": ("from numba import njit\n\n\n@njit\ndef twice(x):\n    return 2 * x\n\n\n",
                    "        c.s[j] = twice(e)", "without inline=\"always\""),
    "random": ("import numpy as np\n",
               "        c.tau[j] = c.p.K[j] * e + 0.01 * np.random.random()", None),
    "no_citation": ("", None, "citation"),
    "numba_typing": ("", "        c.s[j] = e.real.nope",
                     "Unknown attribute 'nope' of type float64"),
}


def _mistake_file(tmp_path, kind: str) -> Path:
    head, line, _ = MISTAKES[kind]
    doc = '"""A user law."""' if kind == "no_citation" else '"""A user law (Slotine 1991)."""'
    body = [doc, "", "from armlab.control import Controller, param", head,
            "class Bad(Controller):", f'    """{doc.strip(chr(34))}"""',
            f'    name = "bad_{kind}"',
            '    K = param(5.0, unit="N m", per_joint=True, low=0.0)']  # fmt: skip
    if kind == "unused_parameter":
        body.append('    unused = param(1.0, unit="1/s")')
    law_def = "    def law(c):"
    if kind == "numba_law":
        law_def = line
    body += [law_def, "        for j in c.joints:", "            e = c.q_ref[j] - c.q[j]",
             "            c.tau[j] = c.p.K[j] * e"]  # fmt: skip
    if line and kind != "numba_law":
        extra = line.replace("        ", "            ", 1).replace("\n        ", "\n            ")
        body.append(extra)
    path = tmp_path / f"{kind}.py"
    path.write_text("\n".join(body) + "\n")
    return path


@pytest.mark.parametrize("kind", [k for k in MISTAKES if k != "random"])
def test_each_mistake_gets_its_one_line_finding(tmp_path, kind):
    path = _mistake_file(tmp_path, kind)
    want = MISTAKES[kind][2]
    r = invoke("check-controller", path)
    assert r.exit_code == 1, r.output
    lines = [x for x in r.output.splitlines() if want in x]
    assert lines, r.output
    findings = [x for x in r.output.splitlines() if not x.startswith("armlab: compiling")]
    assert all(x.startswith(f"bad_{kind}: ") for x in findings)  # one line each, named


def test_results_that_differ_between_runs_are_found(tmp_path):
    path = _mistake_file(tmp_path, "random")
    (cls,) = load_controller_file(path)
    report = check_controller(cls)
    assert any(f.check in ("determinism", "batch") for f in report.findings), str(report)


@pytest.mark.parametrize(("kind", "word"), [("undeclared_state", "memory"),
                                            ("numba_typing", "nope")])  # fmt: skip
def test_findings_name_the_line_of_the_law(tmp_path, kind, word):
    path = _mistake_file(tmp_path, kind)
    (line_no,) = [k + 1 for k, x in enumerate(path.read_text().splitlines()) if word in x]
    r = invoke("check-controller", path)
    assert f"{path.resolve()}:{line_no}:" in r.output, r.output


def test_a_name_registered_already_is_an_error(tmp_path):
    path = tmp_path / "clash.py"
    path.write_text(EXAMPLE.read_text().replace('"exp_reaching"', '"smc"'))
    with pytest.raises(ParameterError, match="registered already"):
        load_controller_file(path)
    r = invoke("check-controller", path)
    assert r.exit_code == 2 and "registered already" in r.output


def test_a_file_that_does_not_run_names_its_line(tmp_path):
    path = tmp_path / "broken.py"
    path.write_text("x = 1\ny = undefined_name + 1\n")
    with pytest.raises(ParameterError, match="line 2: NameError"):
        load_controller_file(path)


def test_a_compilation_is_announced_once(tmp_path, monkeypatch):
    """The CLI sets ``kernels.on_compile`` to print what it compiles (a law not in the
    cache); each message comes once per process."""
    from armlab.sim import kernels

    heard: list[str] = []
    monkeypatch.setattr(kernels, "on_compile", heard.append)
    path = tmp_path / "announced.py"
    src = EXAMPLE.read_text().replace('"exp_reaching"', '"announced"')
    fresh = 1 + (time.time_ns() % 10**9) * 1e-12  # a source no cache has seen
    path.write_text(src.replace("c.p.k[j] * s", f"c.p.k[j] * s * {fresh!r}"))
    load_controller_file(path)
    run = Run(controller=make_controller("announced"), reference=Setpoint(0.1, 0.1))
    cfg = SimConfig(t_final=0.01, transient=0.0)
    simulate_batch([run], cfg, warn=False)
    simulate_batch([run], cfg, warn=False)
    assert [m for m in heard if "announced" in m] == [
        "compiling the law of `announced` (first use; cached for next time)"
    ]
