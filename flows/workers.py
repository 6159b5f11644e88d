"""Dask workers for one plan (planner.strategy.workers): a local cluster of ``workers`` processes
with one thread each, or an existing scheduler at ``dask_address`` (the same options as
``dtnplan sweep``), as the executor the strategy hands its independent work to."""

from __future__ import annotations

from contextlib import contextmanager

from planner.strategy import workers as strategy_workers


class DaskWorkers:
    """A Dask client as the strategy's executor: each job a task of its own (never deduplicated)."""

    def __init__(self, client):
        self.client = client

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)


@contextmanager
def plan_workers(workers: int | None = None, dask_address: str | None = None):
    """The strategy's work on Dask inside the block: ``dask_address``'s scheduler, else a local cluster
    of ``workers`` processes; neither given: in-process, as always."""
    if not dask_address and not workers:
        yield None
        return
    from distributed import Client, LocalCluster

    if dask_address:
        client, cluster = Client(dask_address), None
    else:
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        with strategy_workers.using(DaskWorkers(client)) as executor:
            yield executor
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
