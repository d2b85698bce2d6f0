"""Grid line of sight: the 3-D supercover of a segment.

Coordinates here are *cell units*: ``u = (p - origin) / resolution``, so cell ``(i, j, k)`` is
the closed unit cube ``[i, i+1] x [j, j+1] x [k, k+1]``. A segment *passes through* a cell when
it meets that closed cube; passing exactly through an edge or a corner therefore touches every
cell that shares it (the conservative choice: a diagonal step between two blocked cells is not
a gap). These kernels are numba-compiled so the planners can call them from their own loops.

Why events and not a DDA: the set of cells met by a segment can only change where some
coordinate crosses an integer. Checking the cells around every crossing (both sides of each
coordinate that sits on an integer there) and at both ends covers every cell the segment meets,
in any order, with no tie-breaking rules to get wrong.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["segment_blocked", "segment_cells_units"]

_EPS = 1e-9  # cell units: a coordinate this close to an integer sits on the cell face


@njit(cache=True, inline="always")
def _axis_cells(c, n, out):
    """Indices of the cells of one axis whose closed interval contains coordinate c."""
    m = np.floor(c + 0.5)
    cnt = 0
    if abs(c - m) <= _EPS:
        mi = int(m)
        if 0 <= mi - 1 < n:
            out[cnt] = mi - 1
            cnt += 1
        if 0 <= mi < n:
            out[cnt] = mi
            cnt += 1
    else:
        f = int(np.floor(c))
        if 0 <= f < n:
            out[cnt] = f
            cnt += 1
    return cnt


@njit(cache=True, nogil=True)
def _visit(occ, nx, ny, nz, a, d, t, ci, cj, ck, cells, count, collect):
    """Check (and optionally record) the cells touched at parameter t. Returns new count or -1."""
    ni = _axis_cells(a[0] + t * d[0], nx, ci)
    nj = _axis_cells(a[1] + t * d[1], ny, cj)
    nk = _axis_cells(a[2] + t * d[2], nz, ck)
    for ii in range(ni):
        for jj in range(nj):
            for kk in range(nk):
                i = ci[ii]
                j = cj[jj]
                k = ck[kk]
                if collect:
                    cells[count, 0] = i
                    cells[count, 1] = j
                    cells[count, 2] = k
                    count += 1
                elif occ[i, j, k]:
                    return -1
    return count


@njit(cache=True, nogil=True)
def _traverse(occ, nx, ny, nz, a, b, cells, collect):
    d = b - a
    ci = np.empty(2, np.int64)
    cj = np.empty(2, np.int64)
    ck = np.empty(2, np.int64)
    count = 0
    for t in (0.0, 1.0):
        count = _visit(occ, nx, ny, nz, a, d, t, ci, cj, ck, cells, count, collect)
        if count < 0:
            return -1
    for ax in range(3):
        if d[ax] == 0.0:
            continue
        lo = min(a[ax], b[ax])
        hi = max(a[ax], b[ax])
        m = np.floor(lo) + 1.0
        while m < hi:
            t = (m - a[ax]) / d[ax]
            count = _visit(occ, nx, ny, nz, a, d, t, ci, cj, ck, cells, count, collect)
            if count < 0:
                return -1
            m += 1.0
    return count


@njit(cache=True, inline="always")
def _axis_range(c, n):
    """[lo, hi) of the cells of one axis whose closed interval contains c (clipped to [0, n))."""
    m = np.floor(c + 0.5)
    if abs(c - m) <= _EPS:
        lo = int(m) - 1
        hi = int(m) + 1
    else:
        lo = int(np.floor(c))
        hi = lo + 1
    return max(lo, 0), min(hi, n)


@njit(cache=True, nogil=True)
def _touches_occupied(occ, nx, ny, nz, x, y, z):
    i0, i1 = _axis_range(x, nx)
    j0, j1 = _axis_range(y, ny)
    k0, k1 = _axis_range(z, nz)
    for i in range(i0, i1):
        for j in range(j0, j1):
            for k in range(k0, k1):
                if occ[i, j, k]:
                    return True
    return False


@njit(cache=True, nogil=True)
def segment_blocked(occ, a, b):
    """True when the segment a-b (cell units, float64 (3,)) meets an occupied cell of occ.

    The same events as :func:`_traverse`, without allocating (the planners call it per node).
    """
    nx, ny, nz = occ.shape
    d0 = b[0] - a[0]
    d1 = b[1] - a[1]
    d2 = b[2] - a[2]
    if _touches_occupied(occ, nx, ny, nz, a[0], a[1], a[2]) or _touches_occupied(occ, nx, ny, nz, b[0], b[1], b[2]):
        return True
    for ax in range(3):
        dax = d0 if ax == 0 else (d1 if ax == 1 else d2)
        if dax == 0.0:
            continue
        aa = a[ax]
        bb = b[ax]
        lo = min(aa, bb)
        hi = max(aa, bb)
        m = np.floor(lo) + 1.0
        while m < hi:
            t = (m - aa) / dax
            if _touches_occupied(occ, nx, ny, nz, a[0] + t * d0, a[1] + t * d1, a[2] + t * d2):
                return True
            m += 1.0
    return False


@njit(cache=True, nogil=True)
def _segment_cells(nx, ny, nz, a, b):
    d = np.abs(b - a)
    n_events = 2 + int(d[0]) + int(d[1]) + int(d[2]) + 3
    cells = np.empty((8 * n_events, 3), np.int64)
    occ = np.zeros((1, 1, 1), np.bool_)  # not read when collecting
    count = _traverse(occ, nx, ny, nz, a, b, cells, True)
    return cells[:count]


def segment_cells_units(shape, a, b, unique: bool = True) -> np.ndarray:
    """All cells (K, 3) int of a grid of this shape that segment a-b (cell units) meets, sorted
    (unique=False: as met, with repeats)."""
    nx, ny, nz = (int(s) for s in shape)
    raw = _segment_cells(nx, ny, nz, np.asarray(a, np.float64), np.asarray(b, np.float64))
    if raw.shape[0] == 0 or not unique:
        return raw
    return np.unique(raw, axis=0)
