"""Which segment of a piecewise trajectory each sample time falls in.

The checks and the evaluation look this up for every sample (tens of thousands a flight, five
or six times over); the samples come in time order, so one walk along the knots finds them all
(np.searchsorted took a binary search per sample: 25 ns each, a walk 2).
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .jit import lazy_kernel

__all__ = ["segment_of", "locate"]


def segment_of(knots, t) -> np.ndarray:
    """(M,) int64: the segment of each time t (M,) s among the segments between knots (N + 1,)
    s (increasing): ``clip(searchsorted(knots, t, side="right") - 1, 0, N - 1)``, so a time on
    a knot belongs to the segment it starts, the end time to the last segment, and times before
    the start or after the end to the first or the last. Times in any order; increasing ones
    (the samples of a flight) take one walk along the knots."""
    knots = np.ascontiguousarray(knots, float)
    if knots.ndim != 1 or len(knots) < 2:
        raise InputError("knots", f"expected the segments' knot times (N + 1,), N >= 1, got shape {knots.shape}")
    t = np.ascontiguousarray(t, float).reshape(-1)
    return _segment_kernel()(knots, t)


def locate(knots, durations, t) -> tuple[np.ndarray, np.ndarray]:
    """(segment (M,) int64, s (M,)) of each time t (M,) s on a trajectory whose segments last
    durations (N,) s between knots (N + 1,) s (from 0): t clipped to [0, knots[-1]], its
    :func:`segment_of`, and s = (t - knots[i]) / durations[i] in [0, 1], the normalised time
    within it, in one compiled pass (four numpy passes and a temporary each before). NaN stays
    NaN, in the last segment."""
    knots = np.ascontiguousarray(knots, float)
    if knots.ndim != 1 or len(knots) < 2:
        raise InputError("knots", f"expected the segments' knot times (N + 1,), N >= 1, got shape {knots.shape}")
    durations = np.ascontiguousarray(durations, float)
    if durations.shape != (len(knots) - 1,):
        raise InputError("durations", f"expected one per segment ({len(knots) - 1},), got shape {durations.shape}")
    t = np.ascontiguousarray(t, float).reshape(-1)
    seg, s = np.empty(len(t), np.int64), np.empty(len(t))
    _locate_kernel()(knots, durations, t, seg, s)
    return seg, s


def _segment_walk(knots, t):
    """The compiled :func:`segment_of`."""
    out = np.empty(len(t), np.int64)
    _walk(knots, t, out)
    return out


def _walk(knots, t, out):
    """The segment of each time t into out: a walk along the knots while the times increase, a
    binary search where they go back (or for a NaN, which numpy's search puts after the end)."""
    n = len(knots) - 1
    i = -1  # the last knot <= the last time (not NaN) so far
    prev = -np.inf
    for m in range(len(t)):
        x = t[m]
        if x != x:  # NaN: after the end, as numpy sorts it; the walk goes on from the time before
            out[m] = n - 1
            continue
        if x < prev:
            i = np.searchsorted(knots, x, side="right") - 1
        while i + 1 <= n and knots[i + 1] <= x:
            i += 1
        prev = x
        out[m] = min(max(i, 0), n - 1)


def _locate_pass(knots, durations, t, seg, s):
    """The compiled :func:`locate` (np.clip's values: NaN passes through)."""
    end = knots[len(knots) - 1]
    clipped = np.empty(len(t))
    for m in range(len(t)):
        x = t[m]
        clipped[m] = x if x != x else min(max(x, 0.0), end)
    _walk(knots, clipped, seg)
    for m in range(len(t)):
        i = seg[m]
        x = (clipped[m] - knots[i]) / durations[i]
        s[m] = x if x != x else min(max(x, 0.0), 1.0)


_segment_kernel = lazy_kernel(_segment_walk, helpers=(_walk,))
_locate_kernel = lazy_kernel(_locate_pass, helpers=(_walk,))
