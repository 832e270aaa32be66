"""Sweeps on Dask: a real LocalCluster on 127.0.0.1, worker processes, a killed worker."""

from __future__ import annotations

import pytest

from armlab.batch import run_sweep
from tests.batch.conftest import assert_same_rows, read_rows

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        env={"NUMBA_NUM_THREADS": "1"},
    ) as c:
        yield c


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    from tests.batch.conftest import write_study

    folder = tmp_path_factory.mktemp("dask_ref")
    study = write_study(folder)
    return study, read_rows(run_sweep(study, folder / "out", progress=False))


def test_one_and_two_workers_give_the_same_rows(tmp_path, cluster, in_process):
    study, ref = in_process
    one = read_rows(run_sweep(study, tmp_path / "one", workers=1, progress=False))
    two = read_rows(
        run_sweep(study, tmp_path / "two", scheduler=cluster.scheduler_address, progress=False)
    )
    assert one.num_rows == 12
    assert_same_rows(one, two)
    assert_same_rows(one, ref)  # and the same as in process
    assert (tmp_path / "one" / "runs.parquet").read_bytes() == (
        tmp_path / "two" / "runs.parquet"
    ).read_bytes()


def test_killed_worker_costs_one_chunk_retry(tmp_path, cluster, in_process):
    """A worker process dies while it runs chunk 1; the sweep still has every row once."""
    from distributed import Client
    from distributed.diagnostics.plugin import WorkerPlugin

    study, ref = in_process
    marker = tmp_path / "killed"

    class KillOnce(WorkerPlugin):  # defined here: pickled by value to the workers
        name = "armlab-test-kill-once"

        def __init__(self, marker: str) -> None:
            self.marker = marker

        def setup(self, worker) -> None:
            self.worker = worker

        def transition(self, key, start, finish, **kw) -> None:
            import os

            if finish == "executing" and "chunk-00001" in str(key):
                try:
                    fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                except FileExistsError:
                    return  # killed once already: let the retry run
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os._exit(1)  # the worker process dies in the middle of the chunk

    with Client(cluster.scheduler_address) as client:
        client.register_plugin(KillOnce(str(marker)))
        try:
            done: list[int] = []
            table = read_rows(
                run_sweep(
                    study,
                    tmp_path / "out",
                    scheduler=cluster.scheduler_address,
                    progress=False,
                    on_chunk=done.append,
                )
            )
        finally:
            client.unregister_worker_plugin(KillOnce.name)
    assert marker.exists()  # a worker was killed
    assert sorted(done) == [0, 1, 2]  # each chunk written exactly once
    idx = table.column("index").to_pylist()
    assert idx == list(range(12))
    assert_same_rows(table, ref)
