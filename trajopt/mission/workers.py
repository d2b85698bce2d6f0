"""The flights of a mission planned in parallel: each rest-to-rest flight is independent of the
others once the legs are searched, so they run on a persistent pool of worker processes.

Processes, not threads: a flight is mostly short numpy calls and Clarabel's solve, which hold
the GIL. The pool is made on first use and kept for the next plan (a fresh worker costs the
imports and the kernel cache once); on Linux the workers are forked, so they start with every
module and compiled kernel the planning process has loaded, elsewhere they are spawned. Each
job carries the caller's time limit and memory cap (:func:`constraints.budget.budget_state`),
and an error in a worker is raised in the caller as the same exception. A flight computes the
same numbers wherever it runs, so the result does not depend on the number of workers.
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from constraints import InputError, check_time
from constraints.budget import CAPS, budget_state, within_budget

__all__ = ["resolve_workers", "run_all", "shutdown"]

log = logging.getLogger(__name__)

_POOL: dict = {}  # workers -> the ProcessPoolExecutor kept for the next plan


def resolve_workers(workers) -> int:
    """The number of worker processes for ``workers``: 1 (the default: plan in this process),
    an int >= 1, or "auto" (one per CPU this process may run on). InputError naming
    ``workers`` otherwise."""
    if workers is None:
        return 1
    if workers == "auto":
        try:
            return max(1, min(len(os.sched_getaffinity(0)), CAPS["workers"]))
        except AttributeError:  # not on Linux
            return max(1, min(os.cpu_count() or 1, CAPS["workers"]))
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= CAPS["workers"]:
        raise InputError("workers", f"expected an integer in [1, {CAPS['workers']}] or \"auto\", got {workers!r}")
    return workers


def _context():
    # fork where it is safe and cheap (Linux); macOS and Windows spawn
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return multiprocessing.get_context(method)


def _pool(workers: int):
    pool = _POOL.get(workers)
    if pool is None:
        pool = _POOL[workers] = ProcessPoolExecutor(max_workers=workers, mp_context=_context())
    return pool


def shutdown():
    """Stop the worker processes (they are made again on the next parallel plan)."""
    while _POOL:
        _, pool = _POOL.popitem()
        pool.shutdown(wait=False, cancel_futures=True)


atexit.register(shutdown)


def _call(fn, args, state):
    """In a worker: fn(*args) under the caller's budget; ("ok", result) or ("error", the
    exception's class, args and attributes), which every exception of ours survives (their
    constructors take other arguments than their ``args``)."""
    try:
        with within_budget(state):
            return "ok", fn(*args)
    except Exception as e:  # carried to the caller, raised there
        return "error", type(e), e.args, dict(e.__dict__)


def _raise(kind, cls, args, attrs):
    err = cls.__new__(cls)
    err.args = args
    err.__dict__.update(attrs)
    raise err


def run_all(fn, jobs: list, workers: int = 1, cost=None) -> list:
    """[fn(*job) for job in jobs], on ``workers`` processes when more than one (and more than one
    job); cost: a number per job, the larger started first (the pool takes jobs in order, so
    the longest flights do not start last). The first job to fail (in the jobs' order) raises
    its exception here, after the others have finished or been cancelled."""
    if workers <= 1 or len(jobs) <= 1:
        return [fn(*job) for job in jobs]
    order = sorted(range(len(jobs)), key=lambda i: -cost[i]) if cost is not None else range(len(jobs))
    state = budget_state()
    t0 = time.perf_counter()
    pool = _pool(workers)
    futures = {}
    try:
        for i in order:
            futures[i] = pool.submit(_call, fn, jobs[i], state)
        out = [futures[i].result() for i in range(len(jobs))]
    except BrokenProcessPool:  # a worker died (killed, out of memory): a new pool next time
        _POOL.pop(workers, None)
        check_time()
        raise RuntimeError(f"a worker process of the mission's flights died ({workers} workers)") from None
    except BaseException:  # an interrupt or the time limit's timer in this process: stop the rest
        for f in futures.values():
            f.cancel()
        raise
    log.debug("%d jobs on %d workers: %.3f s", len(jobs), workers, time.perf_counter() - t0)
    for res in out:
        if res[0] == "error":
            _raise(*res)
    return [res[1] for res in out]
