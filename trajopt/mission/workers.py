"""The mission planned in parallel: each leg's search is independent of the others', and each
rest-to-rest flight is independent of the others once its legs are searched, so both run on a
persistent pool of worker processes (:class:`Scheduler`): every leg's search is handed over at
once, then each flight as soon as its legs are back, the longest ready one first, while the
planning process only wraps the legs in corridors, hands the flights over, makes the mirrored
flights (a reversal and a check, about a millisecond each, or the flight's own optimisation
should that check fail: ``trajopt.mission.plan.fly_mirrored``) and joins them. (Searching in
the planning process beside two flying workers put three busy processes on two CPUs: the
searches took 119 ms instead of 56 and the mission 0.145-0.167 s; on the workers, 0.125 s.)

Processes, not threads, for the workers: a flight is mostly short numpy calls and PIQP's
solve, which hold the GIL (a second thread of flights beside the first gained nothing: the
mission 0.160 -> 0.165 s, the fastest of 10 alternating plans). In one process the flights
may fly on one thread beside the search (:class:`LoopJobs` with ``thread``,
``trajopt.mission.plan.FLIGHTS_ON_A_THREAD``), which overlaps the search's compiled kernels,
run without the GIL, with the flights' work, where the second CPU is free. The pool is made
on first use and kept for the next plan (a fresh worker costs the
imports and the kernel cache once); on Linux the workers are forked, so they start with every
module and compiled kernel the planning process has loaded, elsewhere they are spawned. Each
job carries the caller's time limit and memory cap (:func:`constraints.budget.budget_state`),
and an error in a worker is raised in the caller as the same exception. A flight computes the
same numbers wherever it runs, so the result does not depend on the number of workers.
"""

from __future__ import annotations

import atexit
import contextvars
import ctypes
import heapq
import logging
import multiprocessing
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from constraints import InputError, check_time
from constraints.budget import CAPS, budget_state, stage_of, within_budget

__all__ = ["resolve_workers", "run_all", "Jobs", "LoopJobs", "Scheduler", "shutdown", "keep_freed_memory", "KEEP_BLOCK_BYTES",
           "KEEP_FREED_BYTES"]

log = logging.getLogger(__name__)

_POOL: dict = {}  # workers -> the ProcessPoolExecutor kept for the next plan
_THREAD: list = []  # the one ThreadPoolExecutor of LoopJobs(..., thread=True), made on first use
_THREAD_LOCK = threading.Lock()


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
        pool = _POOL[workers] = ProcessPoolExecutor(max_workers=workers, mp_context=_context(),
                                                    initializer=keep_freed_memory)
    return pool


#: glibc's mallopt parameters: the size above which a block is mapped on its own (and unmapped
#: when freed), and the free space at the heap's top above which it is given back to the system
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: blocks up to this size come from the heap (:func:`keep_freed_memory`): the largest mapping
#: threshold every glibc accepts (up to 2.34 it refuses more than 32 MiB). A flight allocates and
#: frees arrays of up to ~10 MB (its samples every 0.02 s), which glibc by default maps and
#: unmaps, or trims off the heap, and the next flight faults back in page by page: 3 000 to
#: 8 000 page faults a mission, about a tenth of its planning time on this machine
KEEP_BLOCK_BYTES = 32 * 2**20
#: the free space kept at the heap's top (64 MiB left 18 page faults a mission, 512 MiB 20)
KEEP_FREED_BYTES = 64 * 2**20


def keep_freed_memory() -> bool:
    """Blocks up to :data:`KEEP_BLOCK_BYTES` from the heap, and up to :data:`KEEP_FREED_BYTES`
    of freed memory at its top kept with this process for the next flight instead of going
    back to the system (glibc's ``mallopt``). Returns whether both were set; where the first is
    refused (another libc) the second is not tried, and nothing changes. The worker processes
    do it (the pool's initializer), and so do the ``trajopt`` and ``python -m trajopt.solve``
    commands in their own processes; the library never does it in a caller's process, whose
    allocator is the caller's: a program that plans again and again may call it itself (the
    mission's warm plan in one process, on this machine: 0.18-0.19 -> 0.17-0.18 s). The cost:
    the process's resident memory can stay up to KEEP_FREED_BYTES above what it uses."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # a libc without mallopt
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, KEEP_BLOCK_BYTES)) and bool(mallopt(_M_TRIM_THRESHOLD, KEEP_FREED_BYTES))


def _thread():
    with _THREAD_LOCK:
        if not _THREAD:
            _THREAD.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="trajopt-flights"))
        return _THREAD[0]


def _forget_thread_in_child():
    # a forked child has none of the parent's threads: an executor it inherited would queue
    # calls that never run; it makes its own (and its own lock, which the parent may have held)
    global _THREAD_LOCK
    _THREAD.clear()
    _THREAD_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_thread_in_child)


def shutdown(now: bool = False):
    """Stop the worker processes (they are made again on the next parallel plan). now: end
    them at once, for a process about to end without its interpreter's teardown (the command
    line's ``os._exit``): a worker left waiting for its next call outlives it, and holds the
    streams it inherited, so a caller reading the command's output would wait for ever."""
    while _POOL:
        _, pool = _POOL.popitem()
        if now:
            _kill_workers(pool)
        pool.shutdown(wait=False, cancel_futures=True)


def _kill_workers(pool):
    """End a pool's worker processes at once: ``kill_workers`` where the executor has it
    (Python 3.14), else each of its processes (the executor's own table, ``_processes``, on
    3.11-3.13; should a Python have neither, the command's workers would outlive it again, which
    ``tests/trajopt/test_workers.py`` catches)."""
    kill = getattr(pool, "kill_workers", None)
    if kill is not None:
        kill()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.kill()


atexit.register(shutdown)


def _pool_died(workers: int):
    """A worker died (killed, out of memory): the pool is made anew next time; the time limit's
    error if that is what killed it, else RuntimeError."""
    _POOL.pop(workers, None)
    check_time()
    raise RuntimeError(f"a worker process of the mission died ({workers} workers)") from None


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


class Jobs:
    """Calls of one function, started as they are handed over and collected in order.

    On one worker nothing runs until :meth:`results` (which then runs the calls in order, as a
    loop would: the mission's flights on one worker; on more it uses :class:`Scheduler`); on
    more, :meth:`submit` starts each call on the pool at once, so the caller can go on
    (:func:`run_all`). ``span_s`` is the wall time from the first call's start to the last
    result, ``wait_s`` the part of it :meth:`results` waited."""

    def __init__(self, fn, workers: int = 1):
        self.fn, self.workers = fn, workers
        self.jobs: list = []
        self.futures: list = []
        self.state = budget_state()
        self.t_first = None
        self.span_s = self.wait_s = 0.0

    def submit(self, batch: list, cost=None):
        """Hand over a batch of argument tuples; cost: a number per call, the larger started
        first (the pool takes calls in order, so the longest flights do not start last)."""
        if self.t_first is None and self.workers > 1:  # on one worker the calls start in results()
            self.t_first = time.perf_counter()
        order = sorted(range(len(batch)), key=lambda i: -cost[i]) if cost is not None else range(len(batch))
        base = len(self.jobs)
        self.jobs.extend(batch)
        self.futures.extend([None] * len(batch))
        if self.workers > 1:
            pool = _pool(self.workers)
            for i in order:
                self.futures[base + i] = pool.submit(_call, self.fn, batch[i], self.state)

    def cancel(self):
        """Cancel the calls not yet started (after an error of the caller's own)."""
        for f in self.futures:
            if f is not None:
                f.cancel()

    def results(self) -> list:
        """[fn(*args) for every call, in the order handed over]; the first call to fail (in
        that order) raises its exception here, the others finished or cancelled."""
        t0 = time.perf_counter()
        if self.t_first is None:
            self.t_first = t0
        try:
            if self.workers <= 1:
                out = [("ok", self.fn(*args)) for args in self.jobs]
            else:
                out = [f.result() for f in self.futures]
        except BrokenProcessPool:
            _pool_died(self.workers)
        except BaseException:  # an interrupt or the time limit's timer in this process: stop the rest
            self.cancel()
            raise
        end = time.perf_counter()
        self.wait_s, self.span_s = end - t0, end - self.t_first
        log.debug("%d calls on %d workers: %.3f s", len(self.jobs), self.workers, self.span_s)
        for res in out:
            if res[0] == "error":
                self.cancel()
                _raise(*res)
        return [res[1] for res in out]


#: how often (s) :meth:`LoopJobs.results` reads the running call's stage while it waits
STAGE_POLL_S = 0.05


class LoopJobs:
    """The calls of a loop that runs them in the order of their keys, handed over one by one
    as they become ready (a mission's flights in one process, keyed by the loop's order).

    In line (the default), :meth:`results` runs them in key order. With ``thread``,
    :meth:`submit` starts each at once on the process's one thread (made on first use, the same
    for every plan), which runs them in the order handed over, each in a copy of the caller's
    context (its time limit), while the caller goes on. Either way the outcome is the loop's:
    the first failure in key order is raised, no call after it in key order is run (or its
    result kept), and the calls before it run. A call that reads another's result must be
    handed over after it, with a larger key. While :meth:`results` waits it checks the time
    limit under the running call's stage (so the limit, or the command's timer, names the
    flight, not the last search). ``span_s`` is the wall time from the first call's start to
    the last result, ``wait_s`` the part of it :meth:`results` waited."""

    workers = 1

    def __init__(self, fn, thread: bool = False):
        self.fn, self.thread = fn, bool(thread)
        self.calls: list = []  # (key, args) in the order handed over
        self.futures: list = []
        self.contexts: list = []
        self.t_first = None
        self.span_s = self.wait_s = 0.0
        self._lock = threading.Lock()
        self._failed_at = None  # the smallest key of a failed call
        self._dropped = False  # the caller's own error: nothing more is started

    def submit(self, args: tuple, key):
        """Hand over one call, ``key`` its place in the loop's order."""
        self.calls.append((key, args))
        if not self.thread:
            return
        if self.t_first is None:
            self.t_first = time.perf_counter()
        ctx = contextvars.copy_context()
        self.contexts.append(ctx)
        self.futures.append(_thread().submit(ctx.run, self._here, args, key))

    def _here(self, args, key):
        with self._lock:
            if self._dropped or (self._failed_at is not None and key > self._failed_at):
                return None  # after the first failure in the loop's order: the loop does not come to it
        try:
            return self.fn(*args)
        except BaseException:
            with self._lock:
                if self._failed_at is None or key < self._failed_at:
                    self._failed_at = key
            raise

    def stop(self, wait_running: bool = True):
        """After the caller's own error: the calls not started are dropped; wait_running: until the
        running one has ended (past the time limit it stops at its stage's next check), so
        that the next plan does not queue behind it."""
        with self._lock:
            self._dropped = True
        for f in self.futures:
            f.cancel()
        if wait_running and self.futures:
            wait(self.futures)

    def _wait(self):
        pending = set(self.futures)
        while pending:
            _, pending = wait(pending, timeout=STAGE_POLL_S, return_when=FIRST_COMPLETED)
            running = next((c for c, f in zip(self.contexts, self.futures) if f.running()), None)
            if running is not None:
                check_time(stage_of(running))

    def results(self) -> list:
        """[fn(*args) for every call, in the order handed over], the first failure in key
        order raised instead."""
        t0 = time.perf_counter()
        if self.t_first is None:
            self.t_first = t0
        try:
            if self.thread:
                self._wait()
                failed = [(key, f.exception()) for (key, _), f in zip(self.calls, self.futures) if f.exception()]
                if failed:
                    raise min(failed, key=lambda kf: kf[0])[1]
                out = [f.result() for f in self.futures]
            else:
                out = [None] * len(self.calls)
                for i in sorted(range(len(self.calls)), key=lambda i: self.calls[i][0]):
                    out[i] = self.fn(*self.calls[i][1])
        except KeyboardInterrupt:  # at once
            self.stop(wait_running=False)
            raise
        except BaseException:  # a failure, the time limit or its timer: the running call ends first
            self.stop()
            raise
        end = time.perf_counter()
        self.wait_s, self.span_s = end - t0, end - self.t_first
        log.debug("%d calls %s: %.3f s", len(self.calls), "on the thread" if self.thread else "in line", self.span_s)
        return out


#: calls handed to the pool beyond one per worker: the pool starts calls in the order it gets
#: them, so the scheduler keeps the rest and hands over the most costly ready one when a worker
#: frees up; spares, so that a worker does not wait for this process between two calls. Measured
#: as the workers' idle time between their first call and the last one's end (the median of 10
#: plans, three times over, on 2 workers): 1 spare 18.8-22.9 ms, 2 spares 13.8-16.5, 3 16.5-17.7,
#: 4 15.3-18.1, 6 18.2-22.1 (more spares commit short flights before a longer one is ready)
SPARE_CALLS = 2


class Scheduler:
    """Calls of several functions on the worker pool, the most urgent ready call first.

    :meth:`submit` takes a call with its ``priority`` (the smallest first: what unlocks more
    work, then the longest) and its ``order`` (where it stands in the loop the calls replace);
    :meth:`next_done` returns (tag, result) of each call as it finishes, handing the pool the
    next calls as workers free up. A failure (a call's, or one of the caller's own that it
    reports with :meth:`fail`) stops everything after it in ``order``: those calls are dropped
    or, if already running, their results discarded, while the calls before it run on; once
    nothing else runs, the first failure in ``order`` is raised: the error a loop over the
    calls in that order would raise. ``span_s`` is the wall time from the first call's start
    to the last result, ``wait_s`` the part of it :meth:`next_done` waited, ``spans[kind]``
    the same span for the calls whose tag starts with ``kind``."""

    def __init__(self, workers: int):
        self.workers = workers
        self.state = budget_state()
        self.ready: list = []  # heap of (priority, count, order, tag, fn, args)
        self.running: dict = {}  # future -> (order, tag)
        self.failure = None  # (order, ("error", ...) of a call, or ("raise", exception) of the caller)
        self.count = 0
        self.t_first = None
        self.span_s = self.wait_s = 0.0
        self._spans: dict = {}  # kind -> [first hand-over, last result]

    @property
    def spans(self) -> dict:
        return {k: b - a for k, (a, b) in self._spans.items()}

    def stopped(self, order) -> bool:
        """Whether a failure comes before ``order`` (what stands after it is not to be done)."""
        return self.failure is not None and order > self.failure[0]

    def submit(self, tag, fn, args: tuple, priority, order):
        if self.stopped(order):
            return  # after the first failure in order: a loop would not have come to it
        now = time.perf_counter()
        if self.t_first is None:
            self.t_first = now
        self._spans.setdefault(tag[0] if isinstance(tag, tuple) else tag, [now, now])
        heapq.heappush(self.ready, (priority, self.count, order, tag, fn, args))
        self.count += 1
        self._fill()

    def fail(self, order, error: BaseException):
        """The caller's own failure at ``order`` (raised in its turn, as a call's)."""
        self._failed(order, ("raise", error))

    def _failed(self, order, record):
        if self.failure is None or order < self.failure[0]:
            self.failure = (order, record)
        self.ready = [r for r in self.ready if r[2] < order]
        heapq.heapify(self.ready)

    def _fill(self):
        try:
            pool = _pool(self.workers)
            while self.ready and len(self.running) < self.workers + SPARE_CALLS:
                _, _, order, tag, fn, args = heapq.heappop(self.ready)
                self.running[pool.submit(_call, fn, args, self.state)] = (order, tag)
        except BrokenProcessPool:  # a worker died between plans
            _pool_died(self.workers)

    def cancel(self):
        """Drop the calls not yet started (after an error of the caller's own)."""
        self.ready.clear()
        for f in list(self.running):
            if f.cancel():
                del self.running[f]

    def next_done(self):
        """(tag, result) of the next call to finish, or None when every call has (then the
        first failure in order, if any, is raised)."""
        try:
            while self.running:
                t0 = time.perf_counter()
                done, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
                self.wait_s += time.perf_counter() - t0
                f = min(done, key=lambda g: self.running[g][0])  # of several, the first in order
                order, tag = self.running.pop(f)
                res = f.result()
                if res[0] == "error" and not self.stopped(order):
                    self._failed(order, res)
                self._fill()
                if res[0] == "ok" and not self.stopped(order):
                    end = time.perf_counter()
                    self.span_s = end - self.t_first
                    self._spans[tag[0] if isinstance(tag, tuple) else tag][1] = end
                    return tag, res[1]
        except BrokenProcessPool:
            _pool_died(self.workers)
        except BaseException:  # an interrupt or the time limit's timer in this process: stop the rest
            self.cancel()
            raise
        if self.failure is not None:
            record = self.failure[1]
            if record[0] == "raise":
                raise record[1]
            _raise(*record)
        return None


def run_all(fn, jobs: list, workers: int = 1, cost=None) -> list:
    """[fn(*job) for job in jobs], on ``workers`` processes when more than one (see
    :class:`Jobs`; cost: a number per job, the larger started first)."""
    if workers <= 1 or len(jobs) <= 1:
        return [fn(*job) for job in jobs]
    batch = Jobs(fn, workers)
    batch.submit(jobs, cost)
    return batch.results()
