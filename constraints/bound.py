"""The base of every bound object: a name, a unit, a limit, which side it bounds, how it
scales under a time stretch (``time_power``), the check over samples, and the helpers the
faces share. The faces and their signatures are declared in :mod:`constraints.faces`."""

from __future__ import annotations

import abc
import math

import numpy as np

from .kinematics import Kinematics, row_norm
from .report import Check

__all__ = ["Bound", "Windowed", "worst", "qp_rows_of", "one_sided", "in_windows", "in_merged", "merged_windows", "norm"]


def norm(x):
    """Row norms of (M, 3)."""
    return row_norm(x)


def worst(values, t, upper=True):
    """(the worst value, when) of values (K,) at times t (K,); an upper bound's largest."""
    if len(values) == 0:
        return (0.0 if upper else math.inf), None
    i = int(np.argmax(values) if upper else np.argmin(values))
    return float(values[i]), float(t[i])


def qp_rows_of(rx=None, ry=None, rz=None, h=None, n=0):
    """(R (m, 3, n + 1), h (m,)): rows sum_axis R[:, axis] @ a_axis <= h."""
    m = len(h)
    R = np.zeros((m, 3, n))
    for axis, r in enumerate((rx, ry, rz)):
        if r is not None:
            R[:, axis] = r
    return R, np.asarray(h, float)


def one_sided(R, lo, hi):
    """(R' (m', 3, n + 1), h' (m',)): the two-sided rows lo <= R a <= hi (an infinite side is
    absent) as one-sided rows R' a <= h': first every row with a finite upper side, then the
    negated rows with a finite lower side."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    up, down = np.isfinite(hi), np.isfinite(lo)
    return np.concatenate([R[up], -R[down]]), np.concatenate([hi[up], -lo[down]])


class Bound(abc.ABC):
    name = ""
    unit = ""
    upper = True
    note = ""
    time_power = 0  # value ~ alpha^-time_power under a uniform time stretch alpha
    # how pieces flown one after another combine (constraints.bounds.merged): the worst of
    # theirs, or "sum" for a total (the range: lengths add up)
    over_pieces = "worst"

    def toppra(self, s_windows=()):
        """This bound as a toppra constraint on the speed profile along a path, or None when
        it does not bound the speed profile (geometric bounds: curvature, climb, corridor)."""
        return None

    @abc.abstractmethod
    def values(self, s):
        """(values (K,), times (K,)) the bound applies to."""

    def stretch_need(self, s, kin: Kinematics, slow: float):
        """(M,) per sample: the uniform time stretch alpha this bound needs there (below 1
        where it has room to spare), or None when no stretch changes it. kin: the samples'
        :class:`Kinematics`; slow: the speed (m/s) under which a sample counts as below the
        judging speed (:func:`~constraints.kinematics.slow_speed`)."""
        return None

    def stretch_need_over(self, s, kin: Kinematics, slow: float, worst: np.ndarray):
        """:meth:`stretch_need` where it can exceed ``worst`` (M,), the largest need (>= 0) of
        the bounds read before this one, and anything in [0, worst] elsewhere (the caller keeps
        the larger of the two): a bound whose need is costly per sample computes it only where
        it counts. By default the need everywhere."""
        return self.stretch_need(s, kin, slow)

    def check(self, s) -> list[Check]:
        v, t = self.values(s)
        value, at = worst(v, t, self.upper)
        return [Check(self.name, value, self.limit, self.upper, self.unit, at, self.note)]


class Windowed(Bound):
    """A bound judged only inside time windows [(t0, t1), ...] s (an ascent column)."""

    def __init__(self, limit, windows=()):
        self.limit = float(limit)
        self.windows = [(float(a), float(b)) for a, b in windows]
        self._merged = merged_windows(self.windows)  # merged once: a flight reads the mask several times

    def _mask(self, t):
        return in_merged(t, self._merged)


def in_windows(x, windows):
    """bool (M,): x inside any of the closed windows [(x0, x1), ...].

    The windows are merged where they meet or overlap (a column's pieces are a window each, end
    to end) and each x looked up among them once (a pass over x per window was a tenth of a
    column flight's retiming)."""
    return in_merged(x, merged_windows(windows))


def in_merged(x, merged: tuple) -> np.ndarray:
    """:func:`in_windows` for windows already merged, (starts, ends) of :func:`merged_windows`."""
    x = np.asarray(x)
    starts, ends = merged
    if not len(starts):
        return np.zeros(len(x), bool)
    if len(starts) == 1:
        return (x >= starts[0]) & (x <= ends[0])
    k = np.searchsorted(starts, x, side="right") - 1  # the last window starting at or before x
    return (k >= 0) & (x <= ends[np.maximum(k, 0)])


def merged_windows(windows) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends) of the union of closed windows [(x0, x1), ...] as disjoint windows in
    increasing order (an empty window, x1 < x0, left out)."""
    w = sorted((float(a), float(b)) for a, b in windows if a <= b)
    starts, ends = [], []
    for a, b in w:
        if ends and a <= ends[-1]:
            ends[-1] = max(ends[-1], b)
        else:
            starts.append(a)
            ends.append(b)
    return np.array(starts, float), np.array(ends, float)
