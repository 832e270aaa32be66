"""Sweeps in process: table, metadata, summary, replay, chunking, resume after losses."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from armlab.batch import ResumeError, load_study, make_plan, run_sweep, wilson_interval
from armlab.batch.build import RunBuilder, same_run
from armlab.errors import SamplingWarning
from tests.batch.conftest import SMALL, assert_same_rows, read_rows, write_study

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def reference_sweep(tmp_path_factory):
    """The small study run once, uninterrupted, in process."""
    folder = tmp_path_factory.mktemp("ref")
    study = write_study(folder)
    out = folder / "out"
    path = run_sweep(study, out, progress=False)
    return study, out, read_rows(path)


def test_table_rows_and_metadata(reference_sweep):
    study, out, table = reference_sweep
    assert table.num_rows == 12
    assert table.column("index").to_pylist() == list(range(12))
    names = table.column_names
    for c in (
        "plant.m1",
        "amplitude",
        "disturbance.d1.low",
        "disturbance.d1.high",
        "controller.K_1",
        "controller.K_2",
        "seed",
        "rms_error_after_1",
        "max_error_after_2",
        "status",
        "fail_time",
        "passed",
        "error",
    ):
        assert c in names, c
    st, _ = load_study(study)
    for i in range(12):
        values, _ = st.realise(i)
        row = table.slice(i, 1).to_pylist()[0]
        assert row["plant.m1"] == values["plant.m1"]
        assert row["seed"] == values["seed"]
        assert [row["controller.K_1"], row["controller.K_2"]] == values["controller.K"]
        assert row["disturbance.d1.low"] == -values["amplitude"]
    meta = pq.read_schema(out / "runs.parquet").metadata
    assert meta[b"armlab.version"].decode() == __import__("armlab").__version__
    assert b'base = "thesis_dist3"' in meta[b"armlab.study_toml"]
    assert json.loads(meta[b"armlab.study_json"])["chunk_size"] == 5
    assert set(table.column("status").to_pylist()) <= {"finished", "diverged", "state_limit"}
    assert sorted(p.name for p in (out / "chunks").glob("*.parquet")) == [
        "chunk_00000.parquet",
        "chunk_00001.parquet",
        "chunk_00002.parquet",
    ]


def test_summary_files(reference_sweep):
    _, out, table = reference_sweep
    s = json.loads((out / "summary.json").read_text())
    ok = table.column("passed").to_numpy()
    assert s["n_runs"] == 12 and s["passed"]["n_passed"] == int(ok.sum())
    lo, hi = wilson_interval(int(ok.sum()), 12)
    assert s["passed"]["ci95"] == pytest.approx([lo, hi])
    assert "max_error_after < 0.05" in s["passed"]["criterion"]
    md = (out / "summary.md").read_text()
    assert "95 % Wilson interval" in md and "armlab simulate" in md
    for f in ("robustness_map.png", "success_rate.png", "histograms.png"):
        assert (out / f).stat().st_size > 1000, f
        assert f in s["figures"]
    assert len(s["worst"]) == 3
    assert s["throughput"]["runs_per_s"] > 0 and s["throughput"]["arm_steps_per_s"] > 0


def test_worst_runs_replay_alone(reference_sweep):
    """A worst run's scenario file, simulated alone, gives the metrics of its row."""
    from armlab.scenarios import load_scenario
    from armlab.sim import simulate_batch

    _, out, table = reference_sweep
    s = json.loads((out / "summary.json").read_text())
    rows = table.to_pylist()
    errs = [max(r["max_error_after_1"], r["max_error_after_2"]) for r in rows]
    assert s["worst"][0]["index"] == int(np.argmax(errs))
    for w in s["worst"]:
        path = out / w["scenario"]  # the paths are from the sweep folder
        assert w["replay"].startswith(f"armlab simulate {w['scenario']} --out worst/")
        sc = load_scenario(path)
        res = simulate_batch([sc.to_run()], sc.sim_config(), warn=False)
        row = rows[w["index"]]
        assert res.metrics["max_error_after"][0, 0] == row["max_error_after_1"]
        assert res.metrics["rms_error"][0, 1] == row["rms_error_2"]
        assert res.metrics["peak_torque"][0, 0] == row["peak_torque_1"]


def assert_rows_replay_alone(out: Path, table) -> None:
    """Every row, its scenario rebuilt from the folder and simulated alone, gives the
    row's status and every metric bit for bit."""
    from armlab.batch import load_plan
    from armlab.sim import simulate_batch
    from armlab.sim.engine import METRICS
    from armlab.sim.status import status_text

    plan = load_plan(out)
    rows = table.to_pylist()
    for i, row in enumerate(rows):
        sc = plan.scenario(i)
        res = simulate_batch([sc.to_run()], sc.sim_config(), warn=False)
        assert row["status"] == status_text(res.status[0]), i
        assert row["seed"] == sc.seed
        for m in METRICS:
            for j in (0, 1):
                got, want = row[f"{m}_{j + 1}"], float(res.metrics[m][0, j])
                assert got == want or (np.isnan(got) and np.isnan(want)), (i, m, j)


def test_every_run_replays_from_the_folder(reference_sweep):
    _, out, table = reference_sweep
    assert_rows_replay_alone(out, table)


def test_a_folder_of_another_table_format_is_not_replayed(tmp_path, reference_sweep):
    """A sweep written with per-run draws (format 1) would replay other inputs: refused."""
    from armlab.batch import load_plan

    _, ref_out, _ = reference_sweep
    out = tmp_path / "old"
    shutil.copytree(ref_out, out)
    man = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**man, "format": 1}))
    with pytest.raises(ResumeError, match="table format 1"):
        load_plan(out)


def test_status_and_passed_are_separate(tmp_path, reference_sweep):
    """`status` is how a run ended, `passed` the criterion; the summary counts both."""
    from armlab.batch.summary import headline

    _, _, ref = reference_sweep
    err = np.maximum(
        ref.column("max_error_after_1").to_numpy(), ref.column("max_error_after_2").to_numpy()
    )
    bound = float(np.median(err))  # about half the runs pass
    study = write_study(
        tmp_path, SMALL.replace("max_error_after = 0.05", f"max_error_after = {bound!r}")
    )
    out = tmp_path / "out"
    table = read_rows(run_sweep(study, out, progress=False))
    status = np.array(table.column("status").to_pylist())
    passed = table.column("passed").to_numpy()
    np.testing.assert_array_equal(passed, (status == "finished") & (err < bound))
    assert (status == "finished").sum() > passed.sum() > 0  # finished but not passed exists
    s = json.loads((out / "summary.json").read_text())
    assert s["n_finished"] == int((status == "finished").sum()) == s["status"]["finished"]
    assert sum(s["status"].values()) == 12
    assert s["passed"]["n_passed"] == int(passed.sum())
    line = headline(s)
    assert line.startswith(f"finished: {s['n_finished']}, passed: {int(passed.sum())} of 12 (")
    assert line in (out / "summary.md").read_text()


RANDOM_EVERYTHING = """
name = "random_everything"
base = "thesis_dist3"
root_seed = 11
n_samples = 6
chunk_size = 4
[overrides]
"sim.t_final" = 0.3
"sim.transient" = 0.1
"sim.dt" = 2e-4
"sim.control_rate" = 5000.0
[[grid]]
path = "nominal.m1"
values = [0.6, 0.8]
[[random]]
path = "plant.m2"
distribution = "uniform"
low = 0.3
high = 0.7
[[random]]
path = "controller.K"
distribution = "uniform"
low = [18.0, 14.0]
high = [30.0, 24.0]
[[random]]
path = "initial.q"
distribution = "normal"
mean = [0.0, 0.0]
std = [0.05, 0.05]
[[random]]
name = "amp"
path = ["disturbance.d1.low", "disturbance.d1.high"]
scale = [-1.0, 1.0]
distribution = "uniform"
low = 0.0
high = 15.0
[[random]]
path = "seed"
distribution = "integers"
"""


def test_random_sections_build_by_columns_and_replay(tmp_path):
    """Every section varied at random: the column builder is used, equals the scenario
    path run by run, and every row replays alone bit for bit."""
    study = write_study(tmp_path, RANDOM_EVERYTHING)
    st, text = load_study(study)
    plan = make_plan(st, text, study)
    assert plan.fast
    built = plan.builder().build(0, st.n_runs)
    slow = RunBuilder(plan.base, st)
    for i, run in enumerate(built.runs):
        ref_run, ref_config = slow.slow(st.realise(i)[1])
        assert same_run(run, ref_run) and built.configs[i] == ref_config, i
    # grid values share objects: two nominal masses, two controllers per K draw at most
    assert len({id(r.controller.nominal) for r in built.runs}) <= st.n_runs
    table = read_rows(run_sweep(study, tmp_path / "out", progress=False))
    assert_rows_replay_alone(tmp_path / "out", table)
    # the worst runs' scenario files replay too
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["worst"] and all((tmp_path / "out" / w["scenario"]).is_file() for w in s["worst"])


def test_rows_do_not_depend_on_chunking(tmp_path, reference_sweep):
    _, _, ref = reference_sweep
    study = write_study(tmp_path, SMALL.replace("chunk_size = 5", "chunk_size = 2"))
    table = read_rows(run_sweep(study, tmp_path / "out", progress=False, threads=1))
    assert_same_rows(table, ref)


def test_fast_builder_equals_scenario_path(small_study):
    st, text = load_study(small_study)
    plan = make_plan(st, text, small_study)
    assert plan.fast
    built = plan.builder().build(0, 12)
    assert built.pos.tolist() == list(range(12)) and built.errors == [""] * 12
    slow = RunBuilder(plan.base, st)
    for i, (run, config) in enumerate(zip(built.runs, built.configs, strict=True)):
        ref_run, ref_config = slow.slow(st.realise(i)[1])
        assert same_run(run, ref_run) and config == ref_config
    # one plant per mass and one disturbance per amplitude, shared by their runs
    assert len({id(r.plant) for r in built.runs}) == 3
    assert len({id(r.disturbance) for r in built.runs}) == 2


def test_invalid_draws_become_rows(tmp_path):
    """A random draw the scenario rejects (negative mass) is a row with status 'invalid'."""
    study = write_study(
        tmp_path,
        """
        base = "thesis_slow_sat"
        root_seed = 1
        n_samples = 20
        chunk_size = 8
        [overrides]
        "sim.t_final" = 0.2
        "sim.transient" = 0.1
        "sim.dt" = 2e-4
        "sim.control_rate" = 5000.0
        [[random]]
        path = "plant.m2"
        distribution = "normal"
        mean = 0.3
        std = 0.3
    """,
    )
    st, _ = load_study(study)
    m2 = np.array([st.realise(i)[0]["plant.m2"] for i in range(20)])
    assert m2[0] > 0 and m2[-1] > 0 and (m2 <= 0).any()  # the plan checks runs 0 and 19
    table = read_rows(run_sweep(study, tmp_path / "out", progress=False))
    status = np.array(table.column("status").to_pylist())
    np.testing.assert_array_equal(status == "invalid", m2 <= 0)
    err = table.column("error").to_pylist()
    assert all(("plant.m2" in e) == (m <= 0) for e, m in zip(err, m2, strict=True))
    assert np.isnan(table.column("rms_error_1").to_numpy()[m2 <= 0]).all()
    assert not table.column("passed").to_numpy()[m2 <= 0].any()


def test_resume_after_lost_chunks(tmp_path, reference_sweep):
    study, ref_out, ref = reference_sweep
    out = tmp_path / "out"
    shutil.copytree(ref_out, out)
    (out / "chunks" / "chunk_00001.parquet").unlink()
    (out / "chunks" / "chunk_00002.parquet").write_bytes(b"half a file")  # corrupt
    (out / "chunks" / ".chunk_00000.parquet.123.tmp").write_bytes(b"left by a crash")
    (out / "runs.parquet").unlink()
    done: list[int] = []
    table = read_rows(run_sweep(study, out, resume=True, progress=False, on_chunk=done.append))
    assert sorted(done) == [1, 2]  # only the missing and the unreadable chunk ran again
    assert_same_rows(table, ref)
    # the very same file as the uninterrupted sweep's
    assert (out / "runs.parquet").read_bytes() == (ref_out / "runs.parquet").read_bytes()
    assert not list((out / "chunks").glob(".*tmp"))
    # resuming a complete sweep runs nothing and gives the same table
    done.clear()
    assert_same_rows(
        read_rows(run_sweep(study, out, resume=True, progress=False, on_chunk=done.append)), ref
    )
    assert done == []


def test_resume_refuses_another_study(tmp_path, reference_sweep):
    study, ref_out, _ = reference_sweep
    out = tmp_path / "out"
    shutil.copytree(ref_out, out)
    other = write_study(tmp_path, SMALL.replace("root_seed = 7", "root_seed = 8"), "other.toml")
    with pytest.raises(ResumeError, match="another study"):
        run_sweep(other, out, resume=True, progress=False)
    with pytest.raises(ResumeError, match="--resume"):
        run_sweep(study, out, progress=False)
    # the name, description and [summary] do not change a row: resuming after editing is fine
    edited = write_study(tmp_path, SMALL.replace("worst = 3", "worst = 1"), "edited.toml")
    done: list[int] = []
    run_sweep(edited, out, resume=True, progress=False, on_chunk=done.append)
    assert done == [] and len(json.loads((out / "summary.json").read_text())["worst"]) == 1


KILL_SCRIPT = """
import os, signal, sys
from pathlib import Path
from armlab.batch import run_sweep

def on_chunk(c):
    if c == 1:
        os.kill(os.getpid(), signal.SIGKILL)   # dies with chunks 2.. not yet written

run_sweep(Path(sys.argv[1]), Path(sys.argv[2]), progress=False, threads=1, on_chunk=on_chunk)
"""


def test_resume_after_kill(tmp_path, reference_sweep):
    study, ref_out, ref = reference_sweep
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(KILL_SCRIPT), str(study), str(out)],
        env=env,
        capture_output=True,
        timeout=120,
    )
    assert proc.returncode == -9, proc.stderr.decode()[-2000:]
    chunks = sorted(p.name for p in (out / "chunks").glob("chunk_*.parquet"))
    assert chunks == ["chunk_00000.parquet", "chunk_00001.parquet"]
    assert not (out / "runs.parquet").exists()
    table = read_rows(run_sweep(study, out, resume=True, progress=False))
    assert_same_rows(table, ref)
    assert (out / "runs.parquet").read_bytes() == (ref_out / "runs.parquet").read_bytes()


MIXED = """
name = "mixed"
base = "thesis_dist3"
root_seed = 3
chunk_size = 3

[overrides]
"sim.t_final" = 0.3
"sim.transient" = 0.1
"sim.control_rate" = 2500.0

[[grid]]
path = "controller.type"
values = ["smc", "pd_gravity", "integral_smc"]

[[grid]]
path = "sim.dt"
values = [2e-4, 1e-4]
"""


def test_a_sweep_may_vary_controller_type_and_sim_settings(tmp_path):
    from armlab.batch import load_plan
    from armlab.sim import simulate_batch

    study = write_study(tmp_path, MIXED)
    with pytest.warns(SamplingWarning, match="integral_smc"):  # 2.5 kHz is slow for it
        table = read_rows(run_sweep(study, tmp_path / "out", progress=False))
    assert table.num_rows == 6 and all(table.column("passed").to_pylist())
    assert table.column("controller.type").to_pylist() == [
        "smc", "smc", "pd_gravity", "pd_gravity", "integral_smc", "integral_smc"
    ]  # fmt: skip
    plan = load_plan(tmp_path / "out")
    for i in range(6):
        sc = plan.scenario(i)
        assert sc.controller.type == table.column("controller.type")[i].as_py()
        res = simulate_batch([sc.to_run()], sc.sim_config(), warn=False)
        assert res.metrics["iae"][0, 0] == table.column("iae_1")[i].as_py()
        tv = table.column("torque_variation_2")[i].as_py()
        assert res.metrics["torque_variation"][0, 1] == tv


def test_chattering_metrics_in_every_row(tmp_path, reference_sweep):
    """With ``chattering = true`` every row has the four chattering metrics, equal to those
    of the run simulated alone (``Scenario.simulate``, which computes them from every
    sample); a study without it has no such columns and may not name them."""
    from armlab.metrics import CHATTER_METRICS
    from armlab.scenarios import ScenarioError

    text = SMALL.replace('"sim.t_final" = 0.5', '"sim.t_final" = 1.5').replace(
        'name = "small"', 'name = "small"\nchattering = true'
    )
    table = read_rows(run_sweep(write_study(tmp_path, text), tmp_path / "out", progress=False))
    plan = make_plan(*load_study(tmp_path / "study.toml"), tmp_path / "study.toml")
    rows = table.to_pylist()
    for i in (0, 7):
        alone = plan.scenario(i).simulate().metrics
        for m in CHATTER_METRICS:
            for j in (1, 2):
                assert rows[i][f"{m}_{j}"] == pytest.approx(alone[m][j - 1], rel=1e-9, abs=1e-15)
    assert all(np.isfinite(r["s_chatter_pp_1"]) for r in rows if r["status"] == "finished")
    assert "s_chatter_pp_1" not in reference_sweep[2].column_names
    with pytest.raises(ScenarioError, match="chattering = true"):
        load_study(write_study(tmp_path, SMALL.replace("max_error_after = 0.05",
                                                       "s_chatter_pp = 0.5")))  # fmt: skip
