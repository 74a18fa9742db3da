"""Fixtures of the batch tests: a per-test time bound and one local 2-worker Dask cluster."""

from __future__ import annotations

import signal

import pytest

TEST_TIMEOUT_S = 60


@pytest.fixture(autouse=True)
def _bounded():
    """Every test here is bounded: SIGALRM raises in the main thread after the timeout."""

    def fire(signum, frame):  # noqa: ANN001
        raise TimeoutError(f"test exceeded {TEST_TIMEOUT_S} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(TEST_TIMEOUT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="session")
def cluster():
    """A 2-worker Dask cluster on 127.0.0.1 (one thread per worker process)."""
    pytest.importorskip("distributed", reason="Dask distributed not installed (extra 'batch')")
    from dask.distributed import Client, LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                     scheduler_port=0, dashboard_address=":0", silence_logs=40)
    client = Client(c, set_as_default=False)
    yield c, client
    client.close()
    c.close()
