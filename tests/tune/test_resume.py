"""A study killed with SIGKILL in the middle of a batch and resumed counts every trial once."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from armlab.tune import tune
from armlab.tune.driver import STUDY_NAME
from tests.tune.conftest import write_study

REPO = Path(__file__).resolve().parents[2]
BUDGET = 24


def _states(db: Path) -> dict[str, int]:
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1.0)
        try:
            rows = con.execute("SELECT state, COUNT(*) FROM trials GROUP BY state").fetchall()
        finally:
            con.close()
    except sqlite3.Error:
        return {}
    return {str(s): n for s, n in rows}


def _kill_mid_batch(study: Path, out: Path) -> None:
    """Start the study in a subprocess; SIGKILL it while trials are RUNNING."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    code = f"from armlab.tune import tune; tune({str(study)!r}, {str(out)!r}, report=False)"
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=REPO)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            s = _states(out / "study.db")
            if s.get("COMPLETE", 0) >= 6 and s.get("RUNNING", 0) >= 1:
                proc.send_signal(signal.SIGKILL)
                break
            if proc.poll() is not None:
                pytest.fail(f"the study ended before it could be killed: {s}")
            time.sleep(0.005)
        else:
            pytest.fail("no trial completed in time")
    finally:
        proc.kill()
        proc.wait()


def test_sigkill_then_resume_counts_each_trial_once(tmp_path):
    study = write_study(tmp_path, trials=BUDGET, batch=4, t_final=4.0, peak=200.0)
    for attempt in range(3):
        out = tmp_path / f"out{attempt}"
        _kill_mid_batch(study, out)
        if _states(out / "study.db").get("RUNNING", 0):
            break
    before = _states(out / "study.db")
    assert before.get("RUNNING", 0) >= 1, before
    assert before.get("COMPLETE", 0) < BUDGET

    result = tune(study, out, resume=True, report=False)
    assert result.n_complete == BUDGET

    trials = optuna.load_study(study_name=STUDY_NAME,
                               storage=f"sqlite:///{out / 'study.db'}").get_trials()  # fmt: skip
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == BUDGET
    assert not [t for t in trials if t.state in (TrialState.RUNNING, TrialState.WAITING)]
    interrupted = [t for t in trials if t.user_attrs.get("interrupted")]
    assert len(interrupted) == before["RUNNING"]
    assert all(t.state == TrialState.FAIL for t in interrupted)
    for t in interrupted:
        if len(t.params) < 5:
            continue  # killed while being asked: never simulated, nothing to re-run
        again = [c for c in complete if c.user_attrs.get("retry_of") == t.number]
        assert len(again) == 1, f"trial {t.number} re-run {len(again)} times"
        assert again[0].params == t.params
    # no trial evaluated twice: the COMPLETE trials' parameter sets are all different
    keys = {tuple(sorted(t.params.items())) for t in complete}
    assert len(keys) == BUDGET


def test_an_error_mid_batch_then_resume_in_the_same_process(tmp_path, monkeypatch):
    from armlab.tune import driver

    study = write_study(tmp_path, trials=12, batch=4, peak=200.0)
    real = driver.Worker._simulate
    calls = {"n": 0}

    def failing(self, points):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, points)

    monkeypatch.setattr(driver.Worker, "_simulate", failing)
    with pytest.raises(KeyboardInterrupt):
        tune(study, tmp_path / "out", report=False)
    result = tune(study, tmp_path / "out", resume=True, report=False)
    assert result.n_complete == 12
    db = f"sqlite:///{tmp_path / 'out' / 'study.db'}"
    trials = optuna.load_study(study_name=STUDY_NAME, storage=db).trials
    interrupted = [t for t in trials if t.user_attrs.get("interrupted")]
    assert len(interrupted) == 4
    for t in interrupted:
        again = [c for c in trials if c.user_attrs.get("retry_of") == t.number]
        assert len(again) == 1 and again[0].state == TrialState.COMPLETE
        assert again[0].params == t.params


def test_two_processes_complete_exactly_the_budget(tmp_path):
    study = write_study(tmp_path, trials=40, batch=2, peak=200.0)
    result = tune(study, tmp_path / "out", workers=2, report=False)
    assert result.n_complete == 40
    db = f"sqlite:///{tmp_path / 'out' / 'study.db'}"
    trials = optuna.load_study(study_name=STUDY_NAME, storage=db).trials
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 40
    assert sorted(t.number for t in trials) == list(range(40))
