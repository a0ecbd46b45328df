"""The batch engine on a real local Dask cluster of two worker processes: results come back for
every job, a job that raises or kills its worker fails alone with one line, and nothing hangs."""

from __future__ import annotations

import os
import sys

import cloudpickle
import pytest

from friction_walk.batch.engine import BatchError, JobFailure, dask_client, run_jobs

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import a test module


def square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is\nnot allowed")
    if x == 5:
        os._exit(13)  # the worker process dies under the job
    return x * x


def blas_threads(_: int) -> str | None:
    return os.environ.get("OMP_NUM_THREADS")


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def test_every_job_comes_back_and_failures_are_one_line_each(client):
    out = dict(run_jobs(client, square_or_fail, range(8), progress=False))
    assert sorted(out) == list(range(8))
    for i in (0, 1, 2, 4, 6, 7):
        assert out[i] == i * i
    assert isinstance(out[3], JobFailure) and out[3].reason == "ValueError: three is not allowed"
    assert isinstance(out[5], JobFailure) and "worker process died" in out[5].reason
    # the cluster is still there: the nanny restarted the worker
    assert dict(run_jobs(client, square_or_fail, [2, 4], progress=False)) == {0: 4, 1: 16}


def test_the_local_cluster_is_two_single_threaded_workers_on_localhost(client):
    client.wait_for_workers(2, timeout=60)  # a worker killed by the test above may still be restarting
    info = client.scheduler_info()
    assert len(info["workers"]) == 2
    assert all(w["nthreads"] == 1 and w["host"] == "127.0.0.1" for w in info["workers"].values())
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    assert set(dict(run_jobs(client, blas_threads, range(4), progress=False)).values()) == {"1"}


def test_an_unreachable_scheduler_is_one_line():
    with pytest.raises(BatchError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        with dask_client("tcp://127.0.0.1:9"):
            pass
