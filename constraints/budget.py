"""Budgets: the caps every input is held to, a memory cap checked before anything big is
allocated, and a time limit that stops planning cleanly between stages.

* **Memory**: :func:`check_memory` refuses (``InputError`` naming the field and the size) an
  allocation that would exceed the cap, :data:`DEFAULT_MEMORY_CAP` (4 GiB) unless
  ``TRAJOPT_MEMORY_CAP_GIB`` or :func:`set_memory_cap` says otherwise.
* **Time**: inside ``with time_limit(seconds):`` every :func:`check_time` (the stages call it
  between their steps) raises :class:`TimeLimitError` once the limit has passed, naming the
  stage; the command line also arms a timer that interrupts a long stage (``alarm_time_limit``).
  :func:`current_stage` names the stage that was running.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import time

from .errors import InfeasibleError, InputError

__all__ = ["TimeLimitError", "time_limit", "check_time", "current_stage", "stage_of", "check_memory", "memory_cap",
           "set_memory_cap", "DEFAULT_MEMORY_CAP", "GIB", "CAPS", "time_left", "check_count", "budget_state",
           "within_budget"]

GIB = 2**30
DEFAULT_MEMORY_CAP = 4 * GIB
#: the longest time limit (s): a week (a larger one overflows the timer and limits nothing)
MAX_TIME_LIMIT_S = 7 * 24 * 3600.0
#: the largest memory cap (GiB) the environment may set
MAX_MEMORY_CAP_GIB = 2.0**20

#: every documented cap on the input (docs/budgets.md lists them with their reasons)
CAPS = {
    "task_file_bytes": 64 * 2**20,  # a task file larger than this is not read
    "json_depth": 32,  # nesting of a task's JSON (a real task nests 4 deep)
    "waypoints": 10_000,  # points of a task
    "n_buildings": 400,  # buildings of a generated city (about 330-360 fit in the 2 km city)
    "iterations": 1_000_000,  # iterations or generations of a planner (GA, PSO, ACO, OMPL, APF's max_iter)
    "population": 10_000,  # individuals, particles or ants of a planner
    "via_points": 1_000,  # via points of a GA or PSO path
    "evaluations": 10_000_000,  # population x generations (GA, PSO) or ants x iterations (ACO)
    "workers": 256,  # worker processes of a mission's flights
}

_cap = [None]
_deadline: contextvars.ContextVar = contextvars.ContextVar("trajopt_deadline", default=None)
_stage: contextvars.ContextVar = contextvars.ContextVar("trajopt_stage", default="planning")


class TimeLimitError(InfeasibleError):
    """The time limit was reached; ``stage`` names where, ``limit_s`` the limit."""

    def __init__(self, limit_s: float, stage: str):
        super().__init__(f"time limit {limit_s:g} s reached in {stage}", failed=["time_limit"])
        self.limit_s, self.stage = float(limit_s), stage


def memory_cap() -> int:
    """The memory cap in bytes."""
    if _cap[0] is not None:
        return _cap[0]
    env = os.environ.get("TRAJOPT_MEMORY_CAP_GIB")
    if env:
        try:
            value = float(env)
        except ValueError:
            value = -1.0
        if not (math.isfinite(value) and 0 < value <= MAX_MEMORY_CAP_GIB):
            raise InputError("TRAJOPT_MEMORY_CAP_GIB", f"expected a number of GiB in (0, {MAX_MEMORY_CAP_GIB:g}], "
                                                       f"got {env!r}")
        return int(value * GIB)
    return DEFAULT_MEMORY_CAP


def set_memory_cap(nbytes: int | None):
    """Set the memory cap (bytes; None: back to the default or the environment's)."""
    if nbytes is not None and not (isinstance(nbytes, int) and nbytes > 0):
        raise InputError("memory_cap", f"expected a number of bytes > 0, got {nbytes!r}")
    _cap[0] = nbytes


def check_memory(nbytes: float, what: str, field="world"):
    """InputError naming ``field`` when ``what`` would need more than the memory cap."""
    cap = memory_cap()
    if nbytes > cap:
        raise InputError(field, f"{what} would need {nbytes / GIB:.3g} GiB, more than the memory cap of "
                                f"{cap / GIB:.3g} GiB (TRAJOPT_MEMORY_CAP_GIB)")


@contextlib.contextmanager
def time_limit(seconds: float | None):
    """Within the block, :func:`check_time` raises once ``seconds`` have passed (None: no
    limit; an outer, earlier limit stays in force); a block that ends after its limit raises
    :class:`TimeLimitError` too (no late result)."""
    if seconds is None:
        yield
        return
    if isinstance(seconds, bool) or not (isinstance(seconds, (int, float)) and math.isfinite(seconds)
                                         and 0 < seconds <= MAX_TIME_LIMIT_S):
        raise InputError("time_limit_s", f"expected a number of seconds in (0, {MAX_TIME_LIMIT_S:g}], got {seconds!r}")
    end = time.monotonic() + float(seconds)
    outer = _deadline.get()
    token = _deadline.set((end, float(seconds)) if outer is None or end < outer[0] else outer)
    try:
        yield
        # a result after the limit is late: refused like any other overrun (a service asked for
        # an answer by then), whatever stage the last check saw
        if time.monotonic() > end:
            raise TimeLimitError(float(seconds), _stage.get())
    finally:
        _deadline.reset(token)


def check_time(stage: str | None = None):
    """Record the stage (None: keep the current one, for a check inside a stage's loop); raise
    :class:`TimeLimitError` when the time limit has passed."""
    if stage is None:
        stage = _stage.get()
    _stage.set(stage)
    limit = _deadline.get()
    if limit is not None and time.monotonic() > limit[0]:
        raise TimeLimitError(limit[1], stage)


def time_left() -> float | None:
    """Seconds until the time limit (None: no limit; 0 once it has passed), for a solver or a
    planner with a time budget of its own (OMPL's, Clarabel's) that should stop by then."""
    limit = _deadline.get()
    return None if limit is None else max(0.0, limit[0] - time.monotonic())


def check_count(name: str, value: int, cap: str):
    """InputError naming ``name`` when a count is above ``CAPS[cap]``."""
    if value > CAPS[cap]:
        raise InputError(name, f"{value:.4g}: at most {CAPS[cap]:,} ({cap} cap; docs/budgets.md)")


def current_stage() -> str:
    """The stage the last :func:`check_time` named."""
    return _stage.get()


def stage_of(context: contextvars.Context) -> str:
    """The stage the last :func:`check_time` named in ``context`` (a call running in a copy of
    the caller's context on another thread)."""
    return context.get(_stage, "planning")


def budget_state() -> tuple:
    """(deadline, memory cap) in force here, for work carried to another process
    (:func:`within_budget` there). The deadline is on ``time.monotonic``, one clock for every
    process of the machine."""
    return _deadline.get(), memory_cap()


@contextlib.contextmanager
def within_budget(state: tuple):
    """Within the block, the deadline and memory cap of :func:`budget_state` (taken in the
    process that handed the work over) are in force."""
    deadline, cap = state
    token, before = _deadline.set(deadline), _cap[0]
    _cap[0] = cap
    try:
        yield
    finally:
        _deadline.reset(token)
        _cap[0] = before
