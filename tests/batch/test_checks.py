"""Every check before the first side effect: nothing is written for a sweep that cannot run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from armlab.batch import ResumeError, run_sweep
from armlab.errors import ScenarioError
from tests.batch.conftest import SMALL, read_rows, write_study

ROOT = Path(__file__).resolve().parents[2]

pytest.importorskip("distributed")


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run(
        [sys.executable, "-m", "armlab.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )


def test_unreachable_scheduler_leaves_nothing_and_a_rerun_works(tmp_path):
    """`--scheduler tcp://127.0.0.1:1`: exit 2, one line, no folder; then a plain run works."""
    study = write_study(tmp_path)
    out = tmp_path / "out"
    proc = _cli("sweep", str(study), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --scheduler tcp://127.0.0.1:1")
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    table = read_rows(run_sweep(study, out, progress=False))
    assert table.num_rows == 12


def test_unreachable_scheduler_from_python(tmp_path):
    from armlab.batch.dask_backend import SchedulerError

    study = write_study(tmp_path)
    out = tmp_path / "deep" / "out"
    with pytest.raises(SchedulerError, match="cannot connect"):
        run_sweep(study, out, scheduler="tcp://127.0.0.1:1", progress=False, connect_timeout=1)
    assert not (tmp_path / "deep").exists()


def test_bad_output_paths_are_refused_before_anything(tmp_path):
    study = write_study(tmp_path)
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    with pytest.raises(ResumeError, match="not a folder"):
        run_sweep(study, a_file, progress=False)
    with pytest.raises(ResumeError, match="not a folder"):
        run_sweep(study, a_file / "out", progress=False)
    assert a_file.read_text() == "x"
    # a folder holding chunk files but no manifest: refused, left as it was
    odd = tmp_path / "odd"
    (odd / "chunks").mkdir(parents=True)
    (odd / "chunks" / "chunk_00000.parquet").write_bytes(b"?")
    with pytest.raises(ResumeError, match="no manifest.json"):
        run_sweep(study, odd, progress=False)
    assert sorted(p.name for p in odd.rglob("*")) == ["chunk_00000.parquet", "chunks"]


def test_invalid_study_writes_nothing(tmp_path):
    study = write_study(tmp_path, SMALL.replace('path = "plant.m1"', 'path = "plant.mass1"'))
    out = tmp_path / "out"
    with pytest.raises(ScenarioError, match="plant.mass1"):
        run_sweep(study, out, progress=False)
    assert not out.exists()
    proc = _cli("sweep", str(study), "--out", str(out))
    assert proc.returncode == 2 and proc.stderr.startswith("error: invalid study")
    assert not out.exists()


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("n_samples = 2", "n_sample = 2", ["`n_sample`", "did you mean 'n_samples'"]),
        ("values = [0.5, 0.7, 1.2]", "value = [0.5, 0.7, 1.2]", ["did you mean 'values'"]),
        ("max_error_after = 0.05", "max_eror_after = 0.05", ["did you mean 'max_error_after'"]),
        (
            "[[random]]",
            '[[grid]]\npath = "controller.type"\nvalues = ["smcc"]\n\n[[random]]',
            ["unknown controller 'smcc'", "did you mean 'smc'", "grid[2]"],
        ),
    ],
)
def test_misspelt_names_get_a_suggestion(tmp_path, old, new, words):
    from armlab.batch import load_study, make_plan

    study = write_study(tmp_path, SMALL.replace(old, new, 1))
    with pytest.raises(ScenarioError) as e:
        make_plan(*load_study(study), study)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
