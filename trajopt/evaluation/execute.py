"""Every run a Dask task: on a ``LocalCluster`` of processes on this machine (the default), or
on an existing cluster by its scheduler's address. The results come back in the order of the
specs whichever worker ran which (each spec carries its own seed)."""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

from constraints import InputError

from .runs import error_result, run_spec

__all__ = ["run_all", "cluster_client"]

log = logging.getLogger(__name__)


@contextmanager
def cluster_client(scheduler: str | None = None, workers: int | None = None):
    """A ``dask.distributed.Client``: connected to ``scheduler`` (``"tcp://host:8786"``), or
    to a new ``LocalCluster`` of ``workers`` single-threaded processes (default: one per core),
    closed on exit. Yields (client, description)."""
    from dask.distributed import Client, LocalCluster  # heavy; only the evaluation needs it

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, ValueError, TypeError) as e:
            raise InputError("scheduler", f"cannot reach a Dask scheduler at {scheduler!r}: {e}") from None
        try:
            yield client, f"the Dask cluster at {scheduler} ({len(client.scheduler_info()['workers'])} workers)"
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    # processes, one thread each: numba and OMPL release nothing to share, and timings stay per core
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client, f"a Dask LocalCluster of {n} processes on this machine"


def run_all(specs, client, on_result=None) -> list[dict]:
    """Run every spec on ``client``; ``on_result(result)`` after each finishes (for a progress
    bar). Returns the results (see :func:`run_spec`) in the order of ``specs``."""
    from dask.base import tokenize
    from dask.distributed import as_completed

    # the key carries a token of the whole spec: two evaluations on one scheduler never share a result
    keys = [f"{s.key}-{tokenize(s.table, s.label, s.run, s.seed, s.planner, s.fly, s.iterations)}" for s in specs]
    futures = client.map(run_spec, specs, key=keys, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    out = [None] * len(specs)
    for fut in as_completed(futures):
        try:
            res = fut.result()
        except Exception as e:  # noqa: BLE001  (a worker lost or killed: that run is an error row)
            res = error_result(specs[index[fut.key]], e)
        out[index[fut.key]] = res
        fut.release()
        if on_result is not None:
            on_result(res)
    log.info("evaluation: %d runs done", len(out))
    return out
