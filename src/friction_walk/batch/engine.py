"""Jobs on dask.distributed: a local cluster on this machine's cores, or a user's scheduler.

Why Dask and not a process pool of our own: a user with a cluster points ``--scheduler`` at it and
the same build or suite runs there, workers that die are noticed by the scheduler, and a job's
failure is a value, not a hang. Locally the cluster is one single-threaded worker process per
core, each with one BLAS thread, bound to localhost (nothing listens beyond this machine). Its
HTTP server starts even without a dashboard (dask/distributed#8136), so it gets a free loopback
port: two clusters on one machine do not fight over :8787.

A job that raises, or whose worker dies (Dask's ``KilledWorker``: the scheduler gives up on a task
the first time its worker dies under it, ``allowed-failures`` 0), comes back as a ``JobFailure``
with one line saying why; the other jobs go on and their results are kept.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from friction_walk.errors import FrictionWalkError

#: one BLAS / OpenMP thread per worker process: the workers are the parallelism
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: the scheduler's settings: a task whose worker dies fails at once (no retry that could kill
#: another worker), and each worker holds only the task it runs (the rest wait at the scheduler,
#: so a dying worker takes no queued job with it)
DASK_CONFIG = {"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}


class BatchError(FrictionWalkError):
    """The batch engine could not start or reach its scheduler."""


@dataclass(frozen=True)
class JobFailure:
    """A job that did not return: what went wrong, in one line."""

    reason: str


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: of ``scheduler`` (``tcp://HOST:PORT``), or of a local cluster of
    ``workers`` processes (default: the machine's cores), closed on exit."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(DASK_CONFIG):
        if scheduler:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise BatchError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            try:
                yield client
            finally:
                client.close()
            return
        n = int(workers or os.cpu_count() or 1)
        if n < 1:
            raise BatchError(f"a local cluster needs at least one worker, got {n}")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", env=dict(WORKER_ENV), silence_logs=40)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()


def run_jobs(client: Any, fn: Callable[[Any], Any], jobs: Iterable[Any], desc: str = "jobs",
             progress: bool = True) -> Iterator[tuple[int, Any]]:
    """Run ``fn(job)`` for every job on ``client``; yield (job index, result or ``JobFailure``) in the
    order they finish, with a progress bar. Pure functions of their job only: a job may run twice
    when a worker is lost before it reports."""
    from distributed import as_completed

    jobs = list(jobs)
    futures = client.map(fn, jobs, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    with tqdm(total=len(jobs), desc=desc, unit="job", disable=not progress) as bar:
        for future in as_completed(futures):
            i = index[future.key]
            try:
                value = future.result()
            except Exception as exc:  # noqa: BLE001 - any failure of a job is that job's outcome
                value = JobFailure(_one_line(exc))
            future.release()
            bar.update()
            yield i, value


def _one_line(exc: BaseException) -> str:
    name = type(exc).__name__
    text = " ".join(str(exc).split())
    if name == "KilledWorker":
        return "its worker process died (out of memory, a crash in native code, or killed)"
    return f"{name}: {text}"[:300]
