"""End to end: a tiny study, its constraint, its replay, several objectives, the CLI."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from armlab.scenarios import load_scenario
from armlab.tune import tune
from armlab.tune.objective import member_values, risk
from armlab.tune.report import pareto_mask
from tests.tune.conftest import write_study


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    folder = tmp_path_factory.mktemp("single")
    study = write_study(folder, trials=12, batch=4)
    result = tune(study, folder / "out")
    return folder / "out", result


def test_budget_met_and_best_respects_the_constraint(single):
    out, result = single
    assert result.n_complete == 12
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert [r["state"] for r in rows] == ["complete"] * 12
    feasible = [r["feasible"] == "True" for r in rows]
    assert not all(feasible), "the peak-torque bound should cut some trials"
    best = json.loads((out / "best.json").read_text())
    assert all(v <= 0 for v in best["constraints"].values())
    # the best is the smallest objective among the feasible trials, not among all
    vals = [float(r["objective_0"]) for r, f in zip(rows, feasible, strict=True) if f]
    assert best["values"][0] == min(vals)
    members = list(csv.DictReader(open(out / "best" / "members.csv")))
    peaks = [max(float(m["peak_torque_1"]), float(m["peak_torque_2"])) for m in members]
    assert max(peaks) <= 45.0


def test_best_member_files_replay_to_the_stored_objective(single):
    out, _ = single
    best = json.loads((out / "best.json").read_text())
    files = sorted((out / "best").glob("member_*.toml"))
    assert len(files) == 4
    metrics = {}
    finished = []
    for f in files:
        res = load_scenario(f).simulate(warn=False)
        finished.append(res.success)
        for k, v in res.metrics.items():
            metrics.setdefault(k, []).append(v)
    metrics = {k: np.array(v) for k, v in metrics.items()}
    v = member_values(metrics, {"rms_error_after": 1.0, "torque_variation": 1e-5}, "max",
                      np.array(finished))  # fmt: skip
    assert abs(risk(v, "cvar", 0.5) - best["values"][0]) <= 1e-12
    assert best["replayed_values"] == best["values"]


def test_held_out_validation_is_reported(single):
    out, _ = single
    best = json.loads((out / "best.json").read_text())
    assert np.isfinite(best["validation_values"][0])
    # another draw of the tracking members: not the training value
    assert best["validation_values"][0] != best["values"][0]
    assert "held-out" in (out / "report.md").read_text()
    for name in ("convergence.png", "validation.csv", "best.toml"):
        assert (out / name).stat().st_size > 0


def test_several_objectives_give_a_pareto_front(tmp_path):
    study = write_study(tmp_path, trials=10, batch=5, sampler="nsga2", multi=True, peak=200.0)
    tune(study, tmp_path / "out")
    rows = list(csv.DictReader(open(tmp_path / "out" / "pareto.csv")))
    front = np.array([[float(r["objective_0"]), float(r["objective_1"])] for r in rows])
    allv = np.array([[float(r["objective_0"]), float(r["objective_1"])]
                     for r in csv.DictReader(open(tmp_path / "out" / "trials.csv"))
                     if r["feasible"] == "True"])  # fmt: skip
    assert len(front) >= 1
    for p in front:  # no feasible trial dominates a front point
        assert not np.any(np.all(allv <= p, axis=1) & np.any(allv < p, axis=1))
    assert pareto_mask(front).all()
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 0


def test_cli_refuses_an_existing_study_without_resume(single, tmp_path):
    from typer.testing import CliRunner

    from armlab.cli.app import app

    out, _ = single
    study = write_study(tmp_path)
    r = CliRunner().invoke(app, ["tune", str(study), "--out", str(out)])
    assert r.exit_code == 2
    assert "--resume" in r.output
    r = CliRunner().invoke(app, ["tune", str(tmp_path / "nope.toml"), "--out", str(out)])
    assert r.exit_code == 2 and "no such tune study file" in r.output


@pytest.mark.parametrize("sampler", ["cmaes", "random"])
def test_other_samplers_complete_the_budget(tmp_path, sampler):
    text = write_study(tmp_path, trials=8, batch=4, sampler=sampler).read_text()
    text = text[: text.index("[[constraints]]")]  # CMA-ES takes no constraints
    study = tmp_path / "nc.toml"
    study.write_text(text)
    result = tune(study, tmp_path / "out", report=False)
    assert result.n_complete == 8


def test_best_toml_alone_matches_armlab_simulate(single, tmp_path):
    from typer.testing import CliRunner

    from armlab.cli.app import app

    out, _ = single
    best = json.loads((out / "best.json").read_text())
    r = CliRunner().invoke(app, ["simulate", str(out / "best.toml"), "--out",
                                 str(tmp_path / "run"), "--no-plot", "-q"])  # fmt: skip
    assert r.exit_code == 0, r.output
    got = json.loads((tmp_path / "run" / "metrics.json").read_text())["metrics"]
    assert got["rms_error_after"] == best["scenario_alone"]["metrics"]["rms_error_after"]
    value = max(got["rms_error_after"]) + 1e-5 * max(got["torque_variation"])
    assert abs(value - best["scenario_alone"]["values"][0]) <= 1e-12
