"""examples/learn_residual.py (issue 12 item 6) runs, on tiny sizes: two CEM iterations; bad
arguments stop it before any work (audit of issue 12, D-learn-example-args)."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "learn_residual.py"


def test_learn_residual_runs_and_its_smc_baseline_is_armlabs_simulate(tmp_path, capsys):
    main = runpy.run_path(str(EXAMPLE), run_name="example")["main"]
    out = main(["--iterations", "2", "--population", "4", "--envs-per-member", "1",
                "--t-final", "0.2", "--eval-seeds", "2", "--out", str(tmp_path)])  # fmt: skip
    assert out["png"].stat().st_size > 10_000
    assert len(out["history"]) == 2 and out["theta"].shape == (2, 13)
    # the environment's SMC alone is armlab.simulate's run (errors observed as float32)
    np.testing.assert_allclose(out["dist2_smc"], out["simulate_smc"], rtol=1e-5)
    text = capsys.readouterr().out
    assert "held-out seeds" in text and "cut" in text


TINY = ["--iterations", "1", "--population", "3", "--envs-per-member", "1", "--t-final",
        "0.01", "--eval-seeds", "1"]  # fmt: skip
BAD = [
    (["--iterations", "0"], "--iterations: must be an integer >= 1, got 0"),
    (["--iterations", "2.5"], "--iterations: must be an integer >= 1, got '2.5'"),
    (["--population", "1"], "--population: must be >= 3 so that the elite"),
    (["--population", "2"], "--population: must be >= 3"),
    (["--envs-per-member", "0"], "--envs-per-member: must be an integer >= 1, got 0"),
    (["--eval-seeds", "0"], "--eval-seeds: must be an integer >= 1"),
    (["--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
    (["--t-final", "0"], "--t-final: must be a finite number of seconds > 0, got '0'"),
    (["--t-final", "inf"], "--t-final: must be a finite number of seconds > 0"),
    (["--t-final", "0.00015"], "must be a whole number of control periods"),
    (["--t-final", "1e9"], "needs about"),
    (["--population", "100000000", "--envs-per-member", "100"],
     "--population x --envs-per-member: `num_envs` = 10000000000"),
    (["--eval-seeds", "10000000000"], "--eval-seeds (2 arms each): `num_envs` = 20000000000"),
]  # fmt: skip


@pytest.mark.parametrize("bad, message", BAD)
def test_bad_arguments_exit_2_with_one_line_before_any_work(bad, message, tmp_path, capsys):
    main = runpy.run_path(str(EXAMPLE), run_name="example")["main"]
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--out", str(out), *bad])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("learn_residual.py: error: argument ")
    assert message in lines[0] and "Traceback" not in captured.err
    assert captured.out == "" and not out.exists()  # no iteration ran, nothing written


def test_out_must_be_a_folder(tmp_path, capsys):
    main = runpy.run_path(str(EXAMPLE), run_name="example")["main"]
    afile = tmp_path / "a_file"
    afile.write_text("")
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--out", str(afile)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"--out: {str(afile)!r} exists and is not a folder" in err
