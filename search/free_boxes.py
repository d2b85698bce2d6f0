"""Free boxes of cells along a polyline: for each segment, the bounding box of the cells its
supercover meets (:mod:`search.line_of_sight`), split at its middle until that box is free,
then grown face by face into the free space around it. What ``trajopt.corridor`` makes its
corridors of, compiled by numba as one pass over the path (a Python loop over the segments
took 0.12 ms a segment, 18 ms of the delivery mission's plan).

Coordinates are metres in and cell indices out; a segment's ends are taken to cell units as
:meth:`search.OccupancyGrid.segment_cells` takes them (clipped to the grid), so the cells are
the same.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .line_of_sight import _segment_cells

__all__ = ["free_boxes", "grow_box", "FREE", "BLOCKED", "NO_FREE_CELL"]

#: statuses of :func:`free_boxes`
FREE, BLOCKED, NO_FREE_CELL = 0, 1, 2


@njit(cache=True, nogil=True)
def grow_box(occ, r0, kz_lo, kz_hi, max_cells):
    """The index box r0 (3, 2) (inclusive ranges) grown one cell layer at a time on every face
    that stays free (each face in turn, x low, x high, y low, ..., until none can grow), at
    most max_cells beyond r0 on each side and within [kz_lo, kz_hi] vertically."""
    r = r0.copy()
    lo_limit = r[:, 0] - max_cells
    hi_limit = r[:, 1] + max_cells
    grown = True
    while grown:
        grown = False
        for axis in range(3):
            for side in range(2):
                c = r[axis, side] + (1 if side else -1)
                lo_bound = kz_lo if axis == 2 else 0
                hi_bound = kz_hi if axis == 2 else occ.shape[axis] - 1
                if c < lo_bound or c > hi_bound or c < lo_limit[axis] or c > hi_limit[axis]:
                    continue
                # the slab of cells the face would take in
                i0, i1 = (c, c) if axis == 0 else (r[0, 0], r[0, 1])
                j0, j1 = (c, c) if axis == 1 else (r[1, 0], r[1, 1])
                k0, k1 = (c, c) if axis == 2 else (r[2, 0], r[2, 1])
                if _box_free(occ, i0, i1, j0, j1, k0, k1):
                    r[axis, side] = c
                    grown = True
    return r


@njit(cache=True, nogil=True, inline="always")
def _box_free(occ, i0, i1, j0, j1, k0, k1):
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            for k in range(k0, k1 + 1):
                if occ[i, j, k]:
                    return False
    return True


@njit(cache=True, nogil=True)
def _units(p, origin, res, hi):
    u = np.empty(3)
    for c in range(3):
        u[c] = min(max((p[c] - origin[c]) / res, 0.0), hi[c])
    return u


@njit(cache=True, nogil=True)
def free_boxes(occ, path, origin, res, kz_lo, kz_hi, max_cells):
    """The boxes of path (M, 3) metres, each end inside the grid: (status, ends (K, 3) metres,
    ranges (K, 3, 2) int, the inclusive cell ranges of each piece's box, failing (2, 3) metres).

    Each segment a-b in turn: the cells its supercover meets must all be free (else status
    BLOCKED, failing = [a, b]); when their bounding box is not free, the segment is split at its
    middle (unless it is shorter than 1e-9 m: status NO_FREE_CELL at a) and its halves are
    done in order; a free box is grown (:func:`grow_box`; vertically within [min(kz_lo, the
    box's bottom), max(kz_hi, its top)]) and ends the piece at b. The pieces' ends follow the
    path, with the split points between."""
    nx, ny, nz = occ.shape
    hi = np.array([float(nx), float(ny), float(nz)])
    ends = np.empty((0, 3))
    ranges = np.empty((0, 3, 2), np.int64)
    failing = np.zeros((2, 3))
    out_e = []
    out_r = []
    for seg in range(path.shape[0] - 1):
        stack = [(path[seg + 1].copy(), path[seg].copy())]  # (b, a): the last pushed is done first
        while len(stack):
            b, a = stack.pop()
            cells = _segment_cells(nx, ny, nz, _units(a, origin, res, hi), _units(b, origin, res, hi))
            r = np.empty((3, 2), np.int64)
            for c in range(3):
                r[c, 0] = cells[0, c]
                r[c, 1] = cells[0, c]
            blocked = False
            for m in range(cells.shape[0]):
                if occ[cells[m, 0], cells[m, 1], cells[m, 2]]:
                    blocked = True
                    break
                for c in range(3):
                    r[c, 0] = min(r[c, 0], cells[m, c])
                    r[c, 1] = max(r[c, 1], cells[m, c])
            if blocked:
                failing[0] = a
                failing[1] = b
                return BLOCKED, ends, ranges, failing
            if not _box_free(occ, r[0, 0], r[0, 1], r[1, 0], r[1, 1], r[2, 0], r[2, 1]):
                d = b - a
                if np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) < 1e-9:
                    failing[0] = a
                    failing[1] = b
                    return NO_FREE_CELL, ends, ranges, failing
                mid = 0.5 * (a + b)
                stack.append((b, mid))
                stack.append((mid, a))
                continue
            out_r.append(grow_box(occ, r, min(kz_lo, r[2, 0]), max(kz_hi, r[2, 1]), max_cells))
            out_e.append(b)
    ends = np.empty((len(out_e), 3))
    ranges = np.empty((len(out_r), 3, 2), np.int64)
    for k in range(len(out_e)):
        ends[k] = out_e[k]
        ranges[k] = out_r[k]
    return FREE, ends, ranges, failing
