"""A run's size is known before it starts; interrupted writes leave nothing behind."""

from __future__ import annotations

import os
import signal

import pytest

from armlab.control import make_controller
from armlab.errors import ParameterError
from armlab.files import Terminated, atomic_write
from armlab.model import TwoLinkArm
from armlab.model.unmodelled import Delay, Unmodelled
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.sim import loop as L
from armlab.sim.budget import ENV_VAR, estimate_bytes, memory_limit, parse_size
from armlab.trajectory import THESIS_SLOW

CFG = SimConfig(t_final=0.5, dt=1e-3, control_rate=1e3, transient=0.0)


def test_parse_size_units_and_errors():
    assert parse_size("2GB") == 2e9 and parse_size("512 MiB") == 512 * 2**20
    assert parse_size("1e6") == 1e6 and parse_size(300) == 300.0
    for bad in ("lots", "-1GB", "0", "2 parsecs"):
        with pytest.raises(ParameterError, match=f"`{ENV_VAR}`"):
            parse_size(bad)


def test_limit_argument_beats_environment(monkeypatch):
    monkeypatch.setenv(ENV_VAR, "3GB")
    assert memory_limit() == (3e9, ENV_VAR)
    assert memory_limit("1GB")[0] == 1e9
    monkeypatch.delenv(ENV_VAR)
    assert 0 < memory_limit()[0]


def test_estimate_covers_the_arrays_a_batch_allocates():
    runs = [Run(controller=make_controller("smc"), reference=THESIS_SLOW)] * 3
    out = simulate_batch(runs, CFG, record_stride=4, warn=False)
    n_rec = CFG.n_ctrl // 4 + 1
    est = estimate_bytes(CFG.n_ctrl + 1, 3, n_references=1, n_tables=0,
                         n_half=2 * CFG.n_ctrl * CFG.n_sub + 1, n_rec=n_rec)  # fmt: skip
    allocated = out.trajectories.nbytes + out.reference_table.nbytes + CFG.sample_times().nbytes
    assert allocated <= est <= 1.01 * allocated


def test_estimate_covers_the_measured_rows_of_unmodelled_runs():
    late = Unmodelled(delay=Delay(command_periods=2))
    runs = [Run(controller=make_controller("smc"), reference=THESIS_SLOW, unmodelled=late)] * 3
    out = simulate_batch(runs, CFG, record_stride=4, warn=False)
    n_rec = CFG.n_ctrl // 4 + 1
    est = estimate_bytes(CFG.n_ctrl + 1, 3, n_references=1, n_tables=0,
                         n_half=2 * CFG.n_ctrl * CFG.n_sub + 1, n_rec=n_rec,
                         n_rec_fields=len(L.REC_FIELDS) + len(L.XREC_FIELDS))  # fmt: skip
    allocated = (out.trajectories.nbytes + out.measured.nbytes + out.reference_table.nbytes
                 + CFG.sample_times().nbytes)  # fmt: skip
    assert out.measured.nbytes > 0
    assert allocated <= est <= 1.01 * allocated


def test_huge_run_stops_before_allocating_with_one_line():
    cfg = SimConfig(t_final=1e9)
    with pytest.raises(ParameterError) as info:  # a MemoryError if it tried to allocate
        simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=cfg, warn=False)
    msg = str(info.value)
    assert "\n" not in msg and "`sim.t_final` = 1e+09 s" in msg and "`sim.dt` = 0.0001 s" in msg
    assert "TB of memory" in msg and "shorten `sim.t_final`" in msg


def test_environment_limit_applies(monkeypatch):
    need = estimate_bytes(CFG.n_ctrl + 1, 1, n_references=1, n_tables=0,
                          n_half=2 * CFG.n_ctrl + 1, n_rec=CFG.n_ctrl + 1)  # fmt: skip
    monkeypatch.setenv(ENV_VAR, str(0.5 * need))
    with pytest.raises(ParameterError, match=ENV_VAR):
        simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=CFG, warn=False)
    # a thinner recording fits
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=CFG, warn=False,
                   record_every=10)  # fmt: skip
    assert res.success
    monkeypatch.setenv(ENV_VAR, str(2 * need))
    assert simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=CFG,
                    warn=False).success  # fmt: skip


def _tmp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(("sig", "exc"), [(signal.SIGTERM, Terminated),
                                          (signal.SIGINT, KeyboardInterrupt)])  # fmt: skip
def test_signal_during_write_removes_the_temporary_file(tmp_path, sig, exc):
    def write(p):
        p.write_bytes(b"x" * 1000)
        os.kill(os.getpid(), sig)
        p.write_bytes(b"never")  # pragma: no cover

    # Python's own SIGINT handler, the signals unblocked, whatever an earlier test in this
    # worker process left (once in CI the KeyboardInterrupt did not come; the earlier
    # test was not found); atomic_write itself installs only its SIGTERM handler
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    blocked = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        with pytest.raises(exc):
            atomic_write(tmp_path / "data.csv", write)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        signal.signal(signal.SIGINT, previous)
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is not None  # the handler is put back
    atomic_write(tmp_path / "data.csv", lambda p: p.write_text("ok"))
    assert (tmp_path / "data.csv").read_text() == "ok"


def test_stale_temporary_file_of_a_dead_process_is_removed(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    dead = int(proc.stdout)
    stale = tmp_path / f".data.{dead}.tmp.csv"
    stale.write_text("half")
    other = tmp_path / f".other.{dead}.tmp.csv"
    other.write_text("not ours")
    atomic_write(tmp_path / "data.csv", lambda p: p.write_text("ok"))
    assert sorted(p.name for p in tmp_path.iterdir()) == [other.name, "data.csv"]
