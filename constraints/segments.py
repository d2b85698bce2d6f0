"""Which segment of a piecewise trajectory each sample time falls in.

The checks and the evaluation look this up for every sample (tens of thousands a flight, five
or six times over); the samples come in time order, so one walk along the knots finds them all
(np.searchsorted took a binary search per sample: 25 ns each, a walk 2).
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .jit import lazy_kernel

__all__ = ["segment_of"]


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


def _segment_walk(knots, t):
    """The compiled :func:`segment_of`: a walk along the knots while the times increase, a
    binary search where they go back (or for a NaN, which numpy's search puts after the end)."""
    n = len(knots) - 1
    out = np.empty(len(t), np.int64)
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
    return out


_segment_kernel = lazy_kernel(_segment_walk)
