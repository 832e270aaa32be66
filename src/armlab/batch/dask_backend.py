"""Running the chunks of a sweep on Dask (``distributed``).

Each chunk is one task: the worker rebuilds the chunk's runs from the plan (the study and
its base scenario, sent with every task as a few kB of pickle), simulates them with one
numba thread (a worker process is one core) and returns the rows as a pyarrow Table.  The
client writes each chunk file as its task finishes, so workers need no shared file system.

If a worker dies in the middle of a chunk, the scheduler runs the chunk again on another
worker (``distributed`` does so by itself for tasks lost with their worker); the chunk is
written once, when a result arrives.  A chunk's rows depend only on the plan and the chunk
number, so which worker ran it, and how often, does not matter.
"""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from armlab.errors import ArmlabError

__all__ = ["DaskSession", "SchedulerError", "chunk_task", "connect", "run_dask"]

_PLANS: dict[str, Any] = {}


def chunk_task(payload: bytes, digest: str, chunk: int):
    """The Dask task of one chunk: its rows, simulated with one numba thread."""
    from armlab.batch.sweep import run_chunk

    plan = _PLANS.get(digest)
    if plan is None:
        plan = pickle.loads(payload)
        _PLANS.clear()
        _PLANS[digest] = plan
    return run_chunk(plan, chunk, threads=1)


def _local_cluster(LocalCluster, workers: int | None):
    return LocalCluster(
        n_workers=int(workers or 1),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    )


class SchedulerError(ArmlabError, ConnectionError):
    """The Dask scheduler cannot be reached (or the local cluster cannot start)."""


class DaskSession:
    """A connected Dask client (and the local cluster it runs on, if any).

    Made by :func:`connect` before the sweep touches its output folder, so that an
    unreachable scheduler leaves nothing behind.
    """

    def __init__(self, client, cluster=None) -> None:
        self.client = client
        self.cluster = cluster

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self) -> DaskSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(
    *, workers: int | None = None, scheduler: str | None = None, timeout: float = 10.0
) -> DaskSession:
    """Connect to the scheduler at ``scheduler``, or start a local cluster of ``workers``.

    Parameters
    ----------
    workers : int, optional
        Start a ``LocalCluster`` of ``workers`` processes with one thread each (on
        127.0.0.1, no dashboard).
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:port``); its workers must have
        armlab installed.
    timeout : float
        Seconds to wait for the scheduler (s).

    Raises
    ------
    SchedulerError
        One line naming the address and the reason.
    """
    from distributed import Client, LocalCluster

    if scheduler is None:
        with warnings.catch_warnings():
            # the nannies' HTTP servers pick another port when 8787 is taken: harmless
            warnings.filterwarnings("ignore", message="Port .* is already in use")
            try:
                cluster = _local_cluster(LocalCluster, workers)
            except Exception as e:  # noqa: BLE001 - one line for the user
                raise SchedulerError(
                    f"cannot start a local Dask cluster of {workers} workers: {_one_line(e)}"
                ) from None
        try:
            return DaskSession(Client(cluster), cluster)
        except BaseException:
            cluster.close()
            raise
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except Exception as e:  # noqa: BLE001 - OSError, TimeoutError, ValueError (address)
        raise SchedulerError(
            f"--scheduler {scheduler}: cannot connect to the Dask scheduler: {_one_line(e)}"
        ) from None
    return DaskSession(client)


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= 300 else text[:297] + "..."


def run_dask(
    plan,
    chunks: Sequence[int],
    on_result: Callable[[int, Any], None],
    session: DaskSession,
) -> None:
    """Run ``chunks`` of ``plan`` on the client of ``session`` (:func:`connect`), calling
    ``on_result(chunk, table)`` as they finish."""
    from distributed import as_completed

    client = session.client
    payload = pickle.dumps(plan, protocol=pickle.HIGHEST_PROTOCOL)
    futures = {}
    for c in chunks:
        f = client.submit(
            chunk_task,
            payload,
            plan.digest,
            c,
            key=f"armlab-sweep-{plan.digest[:12]}-chunk-{c:05d}",
            pure=False,
            retries=2,
        )
        futures[f.key] = (c, f)
    for fut in as_completed([f for _, f in futures.values()]):
        c, _ = futures[fut.key]
        table = fut.result()
        on_result(c, table)
        fut.release()
