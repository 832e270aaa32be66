"""``armlab reproduce``: every figure, metrics.csv, report.md, and the thesis cases within
the bounds the report states."""

from __future__ import annotations

import re

import pandas as pd
import pytest
from typer.testing import CliRunner

from armlab.cli import app
from armlab.report.reproduce import (
    BOUNDS,
    CASE_RUNS,
    FIGURES,
    QUICK_T_FINAL,
    _save,
    fig_name,
    reproduce,
    run_cases,
)
from armlab.scenarios import THESIS_CASES

PNG = b"\x89PNG\r\n\x1a\n"
FIG6 = [f"fig6_{k:02d}.png" for k in range(5, 21)]
FIG4 = [f"fig4_{k}.png" for k in range(1, 7)]


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The full report (20 s runs at 10 kHz), through the command line.

    Its speed is measured by ``benchmarks/``, not asserted here.
    """
    out = tmp_path_factory.mktemp("reproduce")
    res = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--no-progress"],
                             catch_exceptions=False)  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "(PASS)" in res.stdout
    return out, out / "report.md"


def test_one_figure_per_thesis_figure():
    assert [n for n, *_ in FIGURES] == [f"6.{k}" for k in range(5, 21)]
    assert [fig_name(n) + ".png" for n, *_ in FIGURES] == FIG6
    assert fig_name("4.1") == "fig4_1"


@pytest.mark.slow
def test_full_run_writes_everything(full):
    out, report = full
    assert report == out / "report.md"
    for name in FIG6 + FIG4 + ["fig_sampling_rate.png"]:
        assert (out / name).read_bytes()[:8] == PNG, name
    assert not list(out.glob(".*"))  # no temporary files left behind
    text = report.read_text()
    assert "**Overall: PASS**" in text
    # every figure is linked from the report, and every link exists
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert set(FIG6 + FIG4) <= set(links)
    assert all((out / link).is_file() for link in links)
    for claim in ("Tight tracking", "Chattering", "disturbance sets", "m1 = 1.2 kg",
                  "1 kHz against 10 kHz", "Chapter 4"):  # fmt: skip
        assert claim in text


@pytest.mark.slow
def test_metrics_csv_one_row_per_case(full):
    out, _ = full
    df = pd.read_csv(out / "metrics.csv")
    assert list(df["case"]) == [c.key for c in CASE_RUNS]
    assert set(THESIS_CASES) <= set(df["case"])
    for col in ("max_error_after_1", "max_error_after_2", "torque_variation_1", "hf_share_2",
                "peak_torque_1", "reaching_time_2", "control_rate_hz"):  # fmt: skip
        assert col in df.columns


@pytest.mark.slow
def test_thesis_cases_within_the_stated_bounds(full):
    out, _ = full
    df = pd.read_csv(out / "metrics.csv").set_index("case")
    for case in THESIS_CASES:
        bound = (
            BOUNDS["tracking_max_error_after"]
            if case in ("thesis_slow_sign", "thesis_slow_sat", "thesis_fast")
            else BOUNDS["robust_max_error_after"]
        )
        for j in (1, 2):
            assert df.loc[case, f"max_error_after_{j}"] < bound, (case, j)
    sign, sat = df.loc["thesis_slow_sign"], df.loc["thesis_slow_sat"]
    for j in (1, 2):
        ratio = sign[f"torque_variation_{j}"] / sat[f"torque_variation_{j}"]
        assert ratio > BOUNDS["chatter_tv_ratio_min"]
        assert sat[f"hf_share_{j}"] < BOUNDS["sat_hf_share_max"]
        for case in ("thesis_dist1", "thesis_dist2"):
            hi = df.loc[case, f"torque_variation_{j}"]
            lo = df.loc[f"{case}_1khz", f"torque_variation_{j}"]
            assert hi < BOUNDS["tv_10khz_max"] and lo / hi > BOUNDS["sampling_tv_ratio_min"]
        par = df.loc["thesis_parametric", f"peak_torque_after_{j}"]
        nom = df.loc["parametric_nominal_plant", f"peak_torque_after_{j}"]
        assert 0 < par / nom < BOUNDS["parametric_peak_ratio_max"]


@pytest.mark.slow
def test_report_numbers_are_the_measured_ones(full):
    out, report = full
    df = pd.read_csv(out / "metrics.csv").set_index("case")
    text = report.read_text()
    v = df.loc["thesis_dist2", "max_error_after_2"]
    assert f"{v:.4g}" in text


@pytest.mark.slow
def test_quick_runs_and_svg_output(tmp_path):
    from matplotlib.figure import Figure

    runs = run_cases(quick=True)
    assert list(runs) == [c.key for c in CASE_RUNS]
    assert all(r.result.t[-1] == QUICK_T_FINAL for r in runs.values())
    assert runs["thesis_dist1_1khz"].warned and not runs["thesis_dist1"].warned
    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    assert _save(fig, tmp_path, "f", svg=True) == ["f.png", "f.svg"]
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")


def test_reproduce_function_signature():
    import inspect

    params = inspect.signature(reproduce).parameters
    assert list(params)[:1] == ["out"]
    assert params["svg"].default is False and params["progress"].default is True
