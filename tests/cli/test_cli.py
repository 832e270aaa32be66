"""The ``armlab`` command end to end: files in, files out, one-line errors."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

import armlab
from armlab.cli import app, main
from armlab.scenarios import THESIS_CASES, builtin_names, load_scenario, parse_scenario

REQUIRED_COLUMNS = ["t", "q1", "q2", "qd1", "qd2", "q1_ref", "q2_ref", "tau1", "tau2",
                    "d1", "d2", "s1", "s2"]  # fmt: skip

runner = CliRunner()
PYPROJECT = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_console_script_is_main_and_prints_the_version(capsys):
    module, _, func = PYPROJECT["project"]["scripts"]["armlab"].partition(":")
    assert getattr(importlib.import_module(module), func) is main
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"armlab {PYPROJECT['project']['version']}\n"
    assert armlab.__version__ == PYPROJECT["project"]["version"]


def test_help_lists_the_commands():
    res = invoke("--help")
    assert res.exit_code == 0
    for cmd in ("scenarios", "controllers", "metrics", "show", "simulate", "animate",
                "reproduce", "compare", "sweep"):  # fmt: skip
        assert cmd in res.stdout


def test_scenarios_lists_every_builtin():
    res = invoke("scenarios")
    assert res.exit_code == 0
    rows = [line.split("\t") for line in res.stdout.splitlines()]
    assert [r[0] for r in rows] == builtin_names()
    assert all(len(r) == 2 and r[1] == load_scenario(r[0]).description for r in rows)


def test_show_prints_toml_to_copy(tmp_path):
    res = invoke("show", "thesis_dist3")
    assert res.exit_code == 0
    assert res.stdout.startswith("# Thesis sec. 6.3.2")
    assert parse_scenario(res.stdout) == load_scenario("thesis_dist3")
    res = invoke("show", "--resolved", "thesis_fast")
    assert res.exit_code == 0
    data = tomllib.loads(res.stdout)
    assert data["plant"]["m1"] == 0.7 and data["sim"]["control_rate"] == 1e4
    f = tmp_path / "copy.toml"
    f.write_text(res.stdout)
    assert load_scenario(f) == load_scenario("thesis_fast")


def test_simulate_writes_every_file(tmp_path):
    out = tmp_path / "run"
    res = invoke("simulate", "thesis_dist1", "--out", str(out), "--t-final", "1", "--svg")
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["metrics.json", "plot.png", "plot.svg", "scenario.toml",
                     "simulate.html", "timeseries.csv"]  # fmt: skip
    df = pd.read_csv(out / "timeseries.csv")
    assert set(REQUIRED_COLUMNS) <= set(df.columns)
    assert len(df) == 1 * 10_000 + 1
    assert df["d1"].abs().max() > 0 and (df["d2"] == 8.0).all()
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["scenario"] == "thesis_dist1"
    assert len(doc["metrics"]["max_error_after"]) == 2
    assert doc["units"]["peak_torque"] == "N m"
    sc = load_scenario(out / "scenario.toml")
    assert sc.sim.t_final == 1.0 and sc.sim.transient == 0.5
    assert sc.disturbance.d2 == 8.0
    assert (out / "plot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_with_set_and_control_rate(tmp_path):
    out = tmp_path / "run"
    res = invoke("simulate", "thesis_slow_sat", "--out", str(out), "--t-final", "0.5",
                 "--control-rate", "1000", "--set", "plant.m1=1.2", "--set",
                 "controller.switch=tanh", "-q")  # fmt: skip
    assert res.exit_code == 0, res.output
    sc = load_scenario(out / "scenario.toml")
    assert sc.plant.m1 == 1.2 and sc.controller.params["switch"] == "tanh"
    assert sc.sim.control_rate == 1000.0
    assert len(pd.read_csv(out / "timeseries.csv")) == 501


def test_set_and_time_options_are_checked_together(tmp_path):
    # dt = 0.01 s fits the --control-rate of 100 Hz only, not the scenario's own rate
    out = tmp_path / "run"
    res = invoke("simulate", "thesis_slow_sat", "--out", str(out), "--t-final", "0.5",
                 "--set", "sim.dt=0.01", "--control-rate", "100", "-q")  # fmt: skip
    assert res.exit_code == 0, res.output
    sc = load_scenario(out / "scenario.toml")
    assert (sc.sim.dt, sc.sim.control_rate, sc.sim.t_final) == (0.01, 100.0, 0.5)


def test_sampling_warning_is_one_line(tmp_path):
    res = invoke("simulate", "thesis_dist1", "--out", str(tmp_path), "--t-final", "0.5",
                 "--control-rate", "1000", "-q")  # fmt: skip
    assert res.exit_code == 0
    lines = [x for x in res.stderr.splitlines() if x.startswith("warning:")]
    assert len(lines) == 1 and "control period 0.001 s" in lines[0]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("[controller]\nK = [24]\n", ["`controller.K`", "[24]", "2 entries"]),
        ("[plant]\nmass = 1\n", ["`plant.mass`", "unknown key"]),
        ("[reference]\nkind = 'spline'\n", ["`reference.kind`", '"spline"']),
        ("[disturbance]\nd1 = '8*sin(t'\n", ["`disturbance.d1`", "syntax"]),
        ("[plant\n", ["not valid TOML"]),
    ],
)
def test_bad_file_exits_2_with_one_line(tmp_path, content, words):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    out = tmp_path / "out"
    res = invoke("simulate", str(f), "--out", str(out))
    assert res.exit_code == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {f}")
    for w in words:
        assert w in err[0]
    assert "Traceback" not in res.output
    assert not out.exists()  # nothing written for a bad file


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "no_such_case", "--out", "x"],
        ["simulate", "missing.toml", "--out", "x"],
        ["simulate", "thesis_fast", "--out", "x", "--set", "plant.m1=-1"],
        ["simulate", "thesis_fast", "--out", "x", "--set", "plant.m1"],
        ["simulate", "thesis_fast", "--out", "x", "--control-rate", "3000"],
        ["show", "no_such_case"],
        ["animate", "thesis_fast", "--out", "x.gif", "--fps", "0"],
        ["sweep", "missing_study.toml", "--out", "x"],
    ],
)
def test_user_errors_exit_2(tmp_path, monkeypatch, args):
    monkeypatch.chdir(tmp_path)
    res = invoke(*args)
    assert res.exit_code == 2, res.output
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert "Traceback" not in res.output


def test_animate_writes_a_gif(tmp_path):
    from PIL import Image

    out = tmp_path / "anim" / "arm.gif"
    res = invoke("animate", "thesis_fast", "--out", str(out), "--fps", "10",
                 "--duration-s", "1.5", "--size", "200")  # fmt: skip
    assert res.exit_code == 0, res.output
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (200, 200)
        assert im.n_frames == 16
    assert [p.name for p in out.parent.iterdir()] == ["arm.gif"]


def test_console_script_bad_file_has_no_traceback(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[controller]\nK = [24]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "armlab.cli", "simulate", str(f), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert "`controller.K`" in proc.stderr and "Traceback" not in proc.stderr


def test_thesis_cases_are_builtin():
    assert set(THESIS_CASES) <= set(builtin_names())
    assert Path(load_scenario("thesis_fast").name) == Path("thesis_fast")


# ---- results that tell the truth, any size (issue 9) ------------------------------------

WILD_TOML = """\
name = "wild"
[controller]
type = "computed_torque"
Kp = [1e6, 1e6]
Kd = [1e5, 1e5]
[sim]
t_final = 0.5
dt = 1e-3
control_rate = 1e3
transient = 0.0
"""


def test_run_that_fails_writes_what_it_has_and_exits_3(tmp_path):
    from armlab.cli.app import EXIT_FAILED
    from armlab.sim.status import DIVERGED, STATE_LIMIT

    f = tmp_path / "wild.toml"
    f.write_text(WILD_TOML)
    out = tmp_path / "out"
    res = invoke("simulate", str(f), "--out", str(out))
    assert res.exit_code == EXIT_FAILED == 3
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "plot.png", "scenario.toml", "simulate.html", "timeseries.csv",
    ]  # fmt: skip
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] in (DIVERGED, STATE_LIMIT) and doc["success"] is False
    t_fail = float(doc["message"].split("at t = ")[1].split(" s")[0])
    df = pd.read_csv(out / "timeseries.csv")
    assert len(df) >= 1 and (df["t"] < t_fail).all() and df[["q1", "q2"]].notna().all().all()
    err = [x for x in res.stderr.splitlines() if x.startswith("error:")]
    assert len(err) == 1 and doc["message"] in err[0] and "Traceback" not in res.output


@pytest.mark.parametrize(
    ("sets", "words"),
    [
        (["reference.q1='log(t - 2)'"], ["`reference.q1`", "not finite", "t = 0 s"]),
        (["reference.q1='9**9**9**9'"], ["`reference.q1`", "inf"]),
        (["disturbance.d1='1/(t - 0.25)'"], ["`disturbance.d1`", "t = 0.25 s"]),
        (["sim.t_final=1e9"], ["`sim.t_final` = 1e+09 s", "`sim.dt`", "memory", "shorten"]),
        (["sim.control_rate=10"], ["`sim.control_rate`", "default `sim.hf_cutoff`"]),
    ],
)
def test_inputs_that_cannot_run_exit_2_naming_the_key(tmp_path, sets, words):
    out = tmp_path / "out"
    sets = ["sim.t_final=0.5", "sim.transient=0.25", *sets]  # later keys win
    args = [x for s in sets for x in ("--set", s)]
    res = invoke("simulate", "thesis_slow_sign", "--out", str(out), *args)
    assert res.exit_code == 2, res.output
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    for w in words:
        assert w in err[0]
    assert not out.exists()


def test_every_and_format(tmp_path):
    out = tmp_path / "run"
    res = invoke("simulate", "thesis_slow_sign", "--out", str(out), "--t-final", "0.5",
                 "--every", "7", "--format", "parquet", "--no-plot", "--no-html",
                 "-q")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "scenario.toml", "timeseries.parquet",
    ]  # fmt: skip
    df = pd.read_parquet(out / "timeseries.parquet")
    n = int(0.5 * 10_000)
    assert len(df) == n // 7 + 1
    assert df["t"].diff().dropna().round(12).eq(7e-4).all()
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settings"]["record_every"] == 7
    # the metrics are those of every sample, whatever the stride
    full = load_scenario("thesis_slow_sign").with_overrides(
        {"sim.t_final": 0.5, "sim.transient": 0.25}
    ).simulate(warn=False)  # fmt: skip
    assert doc["metrics"]["rms_error"] == pytest.approx(list(full.metrics["rms_error"]))
    res = invoke("simulate", "thesis_slow_sign", "--out", str(out), "--format", "xlsx")
    assert res.exit_code == 2 and "--format" in res.stderr


def test_default_output_of_a_thesis_run_is_thinned(tmp_path):
    from armlab.cli.app import DEFAULT_MAX_ROWS

    out = tmp_path / "run"
    res = invoke("simulate", "thesis_slow_sign", "--out", str(out), "-q")
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out / "timeseries.csv")
    n_ctrl = 20 * 10_000
    stride = -(-n_ctrl // (DEFAULT_MAX_ROWS - 1))
    assert len(df) == n_ctrl // stride + 1 <= DEFAULT_MAX_ROWS
    assert df["t"].iloc[-1] == pytest.approx(20.0)
    assert (out / "timeseries.csv").stat().st_size < 20e6
    # the chattering metrics of every sample, whatever the stride (i11 item 2)
    from armlab.metrics import CHATTER_METRICS, METRIC_UNITS

    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settings"]["record_every"] == stride > 1
    for name in CHATTER_METRICS:
        assert all(v is not None and v > 0 for v in doc["metrics"][name]), name
        assert doc["units"][name] == METRIC_UNITS[name]
    # the sign switch at 10 kHz chatters far above what a 1 kHz series could resolve
    assert min(doc["metrics"]["chatter_frequency"]) > 0.5 / (stride * 1e-4)
