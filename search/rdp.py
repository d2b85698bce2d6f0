"""Path simplification on the grid, numba: the collision-aware Ramer-Douglas-Peucker of the
paper (Eq. 31-33), and line-of-sight shortcutting (the post-smoothing of grid paths).

A run of points is replaced by its chord only when every point lies within ``epsilon`` of the
chord (Eq. 33) *and* the chord has line of sight on the grid (and, when a climb bound is given,
climbs no steeper than it); otherwise the run is split at its farthest point, or in the middle
when the farthest point is within epsilon but the chord is blocked. The distance is to the
chord as a segment, not to its infinite line (Eq. 32), so a point beyond the chord's ends
counts by its true distance. Dropping a point never lengthens the path (triangle inequality).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from constraints.errors import InputError

from .line_of_sight import segment_blocked

__all__ = ["rdp_keep", "simplify", "shortcut_keep", "shortcut"]


@njit(cache=True, inline="always")
def _seg_dist(p, a, b):
    ab0 = b[0] - a[0]
    ab1 = b[1] - a[1]
    ab2 = b[2] - a[2]
    den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
    t = 0.0
    if den > 0:
        t = ((p[0] - a[0]) * ab0 + (p[1] - a[1]) * ab1 + (p[2] - a[2]) * ab2) / den
        t = min(1.0, max(0.0, t))
    d0 = p[0] - a[0] - t * ab0
    d1 = p[1] - a[1] - t * ab1
    d2 = p[2] - a[2] - t * ab2
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit(cache=True, nogil=True)
def _climb_ok(a, b, tan_gamma):
    if tan_gamma < 0:
        return True
    h = math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2)
    return abs(b[2] - a[2]) <= tan_gamma * h + 1e-9


@njit(cache=True, nogil=True)
def rdp_keep(occ, pts, eps, tan_gamma):
    """Keep mask (M,) bool for points pts (M, 3) in cell units; tan_gamma < 0: no climb bound."""
    M = pts.shape[0]
    keep = np.zeros(M, np.bool_)
    keep[0] = True
    keep[M - 1] = True
    stack = np.empty((M + 1, 2), np.int64)
    top = 0
    stack[0, 0] = 0
    stack[0, 1] = M - 1
    top = 1
    while top > 0:
        top -= 1
        i0 = stack[top, 0]
        i1 = stack[top, 1]
        if i1 - i0 < 2:
            continue
        dmax = -1.0
        imax = i0 + 1
        for i in range(i0 + 1, i1):
            d = _seg_dist(pts[i], pts[i0], pts[i1])
            if d > dmax:
                dmax = d
                imax = i
        if dmax <= eps and _climb_ok(pts[i0], pts[i1], tan_gamma) and not segment_blocked(occ, pts[i0], pts[i1]):
            continue
        if dmax <= eps:
            imax = (i0 + i1) // 2
        keep[imax] = True
        stack[top, 0] = i0
        stack[top, 1] = imax
        stack[top + 1, 0] = imax
        stack[top + 1, 1] = i1
        top += 2
    return keep


def _kernel_args(grid, path, gamma_max):
    """What the kernels take: the occupancy, the points in cell units (a 2-D map's on its
    layer) and tan of the climb bound (-1: none, as on a 2-D map)."""
    u = grid.to_units(path)
    if grid.is_2d:
        u[:, 2] = 0.5
    tan_g = -1.0 if gamma_max is None or grid.is_2d else math.tan(min(gamma_max, math.pi / 2 - 1e-9))
    return np.ascontiguousarray(grid.occupied), np.ascontiguousarray(u, np.float64), tan_g


def simplify(grid, path, epsilon: float = 1.0, gamma_max: float | None = None) -> np.ndarray:
    """The path (M, 3) in metres with redundant points removed; epsilon in cells; gamma_max in
    radians (None: no climb bound; ignored on a 2-D map). Every kept segment has line of sight."""
    path = np.asarray(path, float)
    if len(path) <= 2:
        return path.copy()
    if not np.isfinite(epsilon) or epsilon < 0:
        raise InputError("epsilon", f"expected a number >= 0 (cells), got {epsilon!r}")
    occ, u, tan_g = _kernel_args(grid, path, gamma_max)
    keep = rdp_keep(occ, u, float(epsilon), tan_g)
    return path[keep]


@njit(cache=True, nogil=True)
def shortcut_keep(occ, pts, tan_gamma):
    """Keep mask (M,) bool for pts (M, 3) in cell units: from each kept point the path goes
    straight to the last point before the first later point it cannot see (line of sight, and
    the climb bound unless tan_gamma < 0), scanning forward. Every kept segment is free and, by
    the triangle inequality, the path only gets shorter."""
    M = pts.shape[0]
    keep = np.zeros(M, np.bool_)
    keep[0] = True
    keep[M - 1] = True
    anchor = 0
    j = 2
    while j < M:
        if _climb_ok(pts[anchor], pts[j], tan_gamma) and not segment_blocked(occ, pts[anchor], pts[j]):
            j += 1
            continue
        anchor = j - 1  # the last point the anchor sees (its segment is one of the path's own)
        keep[anchor] = True
        j = anchor + 2
    return keep


def shortcut(grid, path, gamma_max: float | None = None) -> np.ndarray:
    """The path (M, 3) in metres shortened by greedy line-of-sight shortcutting (see
    :func:`shortcut_keep`); gamma_max in radians (None: no climb bound; ignored on a 2-D map).
    The path's own segments must be free; so is every segment of the result."""
    path = np.asarray(path, float)
    if len(path) <= 2:
        return path.copy()
    keep = shortcut_keep(*_kernel_args(grid, path, gamma_max))
    return path[keep]
