"""Fixtures shared by the study tests."""

import logging

import pytest


@pytest.fixture(scope="module")
def client():
    """A real 2-worker Dask LocalCluster of single-threaded processes (one per module)."""
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as c:
        yield c
