"""Signals on the command line: SIGTERM taken as Ctrl-C, and the timer that backs up the time
limit (a step in compiled code that ignores the stages' checks and its own solver limit is
interrupted when it hands control back). Both act only in a process's main thread."""

from __future__ import annotations

import contextlib
import signal
import threading

from constraints import TimeLimitError
from constraints.budget import current_stage

__all__ = ["interrupts", "held", "alarm", "ALARM_GRACE_S"]


@contextlib.contextmanager
def interrupts():
    """SIGTERM as Ctrl-C while the block runs: the outputs are written all or none, so either
    leaves no partial file."""
    def stop(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextlib.contextmanager
def held():
    """Ctrl-C and SIGTERM held back while the block runs and acted on when it ends, as the
    handlers in place would have: for steps that must happen together (a temporary file made
    and recorded for its removal; a task's result written and its line logged). Python runs
    signal handlers in the main thread only, so elsewhere nothing needs holding."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    old = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            if handler is not None:  # None: a handler not set from Python, which cannot be put back
                signal.signal(s, handler)
        if caught:
            handler = old[caught[0]]
            if callable(handler):
                handler(caught[0], None)  # Ctrl-C's KeyboardInterrupt, or SIGTERM taken as it
            elif handler == signal.SIG_DFL:
                signal.raise_signal(caught[0])  # the process ends as it would have


#: how long after the time limit the timer interrupts a step that did not stop by itself (s),
#: and how soon it rings again when that interruption was swallowed
ALARM_GRACE_S, RING_AGAIN_S, RINGS = 0.5, 0.02, 25


@contextlib.contextmanager
def alarm(limit_s):
    """A timer that interrupts planning limit_s seconds from now (the stages' own checks stop
    it between steps; this stops a long step), raising TimeLimitError naming the stage."""
    if limit_s is None or threading.current_thread() is not threading.main_thread():
        yield
        return

    rings = [0]

    def ring(signum, frame):
        # rings again soon: an exception raised where Python ignores it (a gc callback, a
        # __del__) is lost, and the step would run on; the block's end disarms the timer. A
        # few times only, so that the cleanup after a caught one is not interrupted for long
        rings[0] += 1
        if rings[0] < RINGS:
            signal.setitimer(signal.ITIMER_REAL, RING_AGAIN_S)
        raise TimeLimitError(limit_s, current_stage())

    old = signal.signal(signal.SIGALRM, ring)
    # a backstop: the stages' checks and the solvers' own limits (set from the same deadline)
    # stop first, cleanly; the timer only ends a step that ignores both
    signal.setitimer(signal.ITIMER_REAL, float(limit_s) + ALARM_GRACE_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
