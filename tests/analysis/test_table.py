"""Predicted against simulated chattering of the full nonlinear arm (docs/chattering.md
section 4): the LPRS within the stated bounds of armlab's compiled loop held at q0."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from armlab.analysis import JointLoop, describing_function, lprs_oscillation
from armlab.analysis.table import CASES, Case, compare_case, main, markdown

BY_NAME = {c.name: c for c in CASES}


@pytest.mark.parametrize(
    ("name", "joint", "coupled"),
    [("delay 1 ms", 0, False), ("2nd order 500 rad/s", 1, False), ("delay 1 ms", 0, True)],
)
def test_lprs_predicts_the_full_arm(name, joint, coupled):
    row = compare_case(BY_NAME[name], (0.2, 0.2), joint, coupled=coupled)
    p, s = row["lprs"], row["sim"]
    assert s["status"] == "finished"
    # stated bounds (docs/chattering.md section 4): frequency to 2 %, amplitudes to 6 %
    assert s["frequency"] == pytest.approx(p.frequency, rel=0.02)
    assert s["amplitude_s"] == pytest.approx(p.amplitude_s, rel=0.06)
    assert s["amplitude_q"] == pytest.approx(p.amplitude_q, rel=0.06)
    text = markdown([row])
    assert name in text and text.count("\n") == 5


def test_other_operating_point_and_delay(capsys):
    # the table reruns for a point, an actuator and a delay that are not in the docs
    argv = ["--q0", "0.6", "-0.4", "--first-order-ms", "1.5", "--delay-ms", "0.3",
            "--joint", "1"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "q0 = (0.6, -0.4)" in out and "| 1st order 1.5 ms + delay 0.3 ms | 1 |" in out
    case = Case("x", {"model": "first_order", "time_constant": 0.0015}, 3)
    row = compare_case(case, (0.6, -0.4), 0)
    p, s = row["lprs"], row["sim"]
    assert s["frequency"] == pytest.approx(p.frequency, rel=0.02)
    assert s["amplitude_s"] == pytest.approx(p.amplitude_s, rel=0.06)


def test_bad_arguments(capsys):
    assert main(["--delay-ms", "0.01"]) == 2
    assert "--delay-ms" in capsys.readouterr().err
    # beyond the longest delay: the option and its limit, not the scenario key it becomes
    assert main(["--delay-ms", "2000", "--joint", "1"]) == 2
    err = capsys.readouterr().err
    assert "--delay-ms 2000" in err and "1000 ms" in err and "command_periods" not in err
    # an actuator the RK4 step cannot integrate is refused before any simulation
    assert main(["--second-order", "1e6", "--joint", "1"]) == 2
    err = capsys.readouterr().err
    assert "`actuator.natural_frequency`" in err and "sim.dt" in err
    assert main(["--first-order-ms", "-1"]) == 2
    assert "--first-order-ms" in capsys.readouterr().err


@pytest.mark.parametrize("module", ["armlab.analysis.table", "armlab.analysis.study"])
def test_module_runs_without_runpy_warning(module):
    # docs/chattering.md tells users to run these with python -m: the package must not
    # import them first (runpy then warns of "unpredictable behaviour")
    src = str(Path(__file__).resolve().parents[2] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-m", module, "--help"],
                       capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
    assert p.returncode == 0 and "usage" in p.stdout, p.stderr


def test_markdown_prints_the_status_of_a_run_that_did_not_finish():
    loop = JointLoop(c=10.0, lam=4.0, period=1e-4, delay=1e-3)
    nan = {k: math.nan for k in ("frequency", "amplitude_s", "amplitude_q", "max_s", "max_q")}
    rows = [
        {
            "case": "x",
            "joint": 1,
            "df": describing_function(loop, 19.0),
            "lprs": lprs_oscillation(loop, 19.0),
            "sim": {**nan, "status": "state_limit"},
        }
    ]
    line = markdown(rows).splitlines()[-1]
    assert line.count("*state_limit*") == 3 and "nan" not in line
    assert line.count("|") == 15  # the table's 14 columns
