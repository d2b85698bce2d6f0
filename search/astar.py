"""A* on the occupancy grid (numba): 8-connected on 2-D maps, 26-connected in 3-D.

Step costs 1, sqrt 2, sqrt 3 (in cells). Without corner cutting (the default, the Moving AI
rule) a diagonal move needs every cell of its bounding box free. The heuristic is the octile
distance (its 3-D form in 3-D), which is consistent for these moves, so the first time the goal
is popped its cost is optimal. Ties in f are broken towards smaller h (deeper nodes first), see
:mod:`search.heap`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit

from .heap import TIE, heap_grow, heap_pop, heap_push

__all__ = ["guarded_lattice", "astar_cells"]

SQRT2 = math.sqrt(2.0)
SQRT3 = math.sqrt(3.0)


def guarded_lattice(is_2d: bool, corner_cutting: bool, level: int = 3):
    """The moves of the lattice: offsets (K, 3) int64, costs (K,) in cells, and for each move
    the cells of its bounding box that must also be free: ``guards`` (K, 6, 3), ``n_guards`` (K,).

    level: how many axes one move may change (1: 4- or 6-connected, 2: 8- or 18-, 3: 26-).
    """
    dims = 2 if is_2d else 3
    offsets = [
        d + (0,) * (3 - dims)
        for d in itertools.product((-1, 0, 1), repeat=dims)
        if any(d) and sum(1 for v in d if v) <= level
    ]
    K = len(offsets)
    off = np.array(offsets, dtype=np.int64)
    cost = np.sqrt(np.count_nonzero(off, axis=1)).astype(np.float64)
    guards = np.zeros((K, 6, 3), dtype=np.int64)
    n_guards = np.zeros(K, dtype=np.int64)
    if not corner_cutting:
        for m, d in enumerate(offsets):
            subs = [s for s in itertools.product(*[(0, v) if v else (0,) for v in d]) if any(s) and s != d]
            for g, s in enumerate(subs):
                guards[m, g] = s
            n_guards[m] = len(subs)
    return off, cost, guards, n_guards


@njit(cache=True, inline="always")
def _octile(i, j, k, gi, gj, gk):
    """The octile distance in cells (its 3-D form): exact in free space with Euclidean move costs."""
    return _diagonal_distance(i, j, k, gi, gj, gk, SQRT2, SQRT3)


@njit(cache=True, inline="always")
def _diagonal_distance(i, j, k, gi, gj, gk, c2, c3):
    """The free-space distance in cells when a move along two axes costs c2 and along three c3."""
    a = abs(i - gi)
    b = abs(j - gj)
    c = abs(k - gk)
    # sort a >= b >= c
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return c3 * c + c2 * (b - c) + (a - b)


@njit(cache=True)
def _astar(blocked, dims, s, t, dflat, doff, cost, gflat, gstart, h_weight, state, g_best, parent, c2, c3, tie):
    """A* on a padded, flattened grid: a move is an index offset, the blocked border stops it,
    so the inner loop has no bounds checks and no index arithmetic beyond one add.

    state (N,) uint8: 3 where blocked, 0 elsewhere (then 1 open, 2 closed); g_best (N,) float64
    and parent (N,) int32 come uninitialised from the caller: only the cells the search touches are written, so
    a short query on a huge grid costs memory for what it visits, not for the grid. c2, c3: the
    cost of a move along two and three axes in the heuristic (sqrt 2 and sqrt 3: the octile
    distance; 1 and 1 with unit costs: the Chebyshev distance). tie: +TIE orders equal f
    towards smaller h (deeper nodes), -TIE towards larger h (see search.heap)."""
    NY, NZ = dims[1], dims[2]
    H = np.empty((4096, 2))
    start = (s[0] * NY + s[1]) * NZ + s[2]
    goal = (t[0] * NY + t[1]) * NZ + t[2]
    g_best[start] = 0.0
    state[start] = 1
    H[0, 0] = 0.0
    H[0, 1] = start
    size = 1
    expanded = 0
    K = dflat.shape[0]
    tx, ty, tz = t[0], t[1], t[2]
    while size > 0:
        n, size = heap_pop(H, size)
        if state[n] == 2:
            continue  # a stale row: the node was reached more cheaply and expanded already
        state[n] = 2
        g = g_best[n]
        expanded += 1
        if n == goal:
            break
        if NZ == 1:
            k = 0
            i = n // NY
            j = n - i * NY  # one division, not two
        else:
            k = n % NZ
            j = (n // NZ) % NY
            i = n // (NZ * NY)
        for m in range(K):
            n2 = n + dflat[m]
            st2 = state[n2]
            if st2 >= 2:
                continue  # closed or blocked
            ok = True
            for q in range(gstart[m], gstart[m + 1]):
                if state[n + gflat[q]] == 3:
                    ok = False
                    break
            if not ok:
                continue
            g2 = g + cost[m]
            if st2 == 0 or g2 < g_best[n2]:
                state[n2] = 1
                g_best[n2] = g2
                parent[n2] = n
                if size == H.shape[0]:
                    H = heap_grow(H, size)
                if NZ == 1:
                    a = abs(i + doff[m, 0] - tx)
                    b = abs(j + doff[m, 1] - ty)
                    h = (a + b) + (c2 - 2.0) * min(a, b)
                else:
                    h = _diagonal_distance(i + doff[m, 0], j + doff[m, 1], k + doff[m, 2], tx, ty, tz, c2, c3)
                size = heap_push(H, size, g2 + h_weight * h * (1.0 + tie), n2)
    if state[goal] != 2:
        return np.empty((0, 3), np.int64), np.inf, expanded
    return unwind(parent, start, goal, NY, NZ), g_best[goal], expanded


@njit(cache=True)
def unwind(parent, start, goal, NY, NZ):
    """Cells (M, 3) from start to goal following parent pointers (flat indices, grid (., NY, NZ))."""
    count = 1
    n = goal
    while n != start:
        n = parent[n]
        count += 1
    cells = np.empty((count, 3), np.int64)
    n = goal
    for q in range(count - 1, -1, -1):
        cells[q, 0] = n // (NZ * NY)
        cells[q, 1] = (n // NZ) % NY
        cells[q, 2] = n % NZ
        if q > 0:
            n = parent[n]
    return cells


def padded(occ: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid with a blocked border (on z only in 3-D), flattened: (blocked (N,) bool,
    dims (3,) int64 of the padded grid, pad (3,) int64 offset of cell (0, 0, 0))."""
    pad = np.array([1, 1, 0 if occ.shape[2] == 1 else 1], np.int64)
    blocked = np.pad(occ, [(p, p) for p in pad], constant_values=True)
    return blocked.ravel(), np.array(blocked.shape, np.int64), pad


def flat_moves(dims, off, guards, n_guards):
    """Moves and their guard cells as index offsets in the padded flat grid."""
    NY, NZ = int(dims[1]), int(dims[2])
    flat = lambda d: (d[..., 0] * NY + d[..., 1]) * NZ + d[..., 2]  # noqa: E731
    dflat = flat(off).astype(np.int64)
    gl, start = [], [0]
    for m in range(len(off)):
        gl.extend(flat(guards[m, : n_guards[m]]).tolist())
        start.append(len(gl))
    return dflat, np.array(gl, np.int64), np.array(start, np.int64)


def astar_cells(occ, start_cell, goal_cell, corner_cutting: bool = False, level: int = 3, h_weight: float = 1.0,
                padded_grid=None, unit_cost: bool = False):
    """Optimal cell path (M, 3) int, its length in cells and the number of expanded nodes.

    unit_cost: every move costs 1 (a diagonal as much as a straight step; the heuristic then
    the Chebyshev distance), the problem pyastar2d solves with ``allow_diagonal``; the
    default costs a move its Euclidean length.

    An empty path and an infinite length mean the goal cannot be reached. h_weight <= 1 keeps
    the heuristic admissible (and the path optimal). padded_grid: ``padded(occ)`` when the
    caller keeps it (the grid caches it). Memory: at most 13 bytes per cell (g float64, parent
    int32, state), touched only where the search goes, plus the padded copy of the grid.
    """
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    off, cost, guards, n_guards = guarded_lattice(occ.shape[2] == 1, corner_cutting, level)
    c2, c3 = (1.0, 1.0) if unit_cost else (SQRT2, SQRT3)
    if unit_cost:
        cost = np.ones_like(cost)
    blocked, dims, pad = padded(occ) if padded_grid is None else padded_grid
    dflat, gflat, gstart = flat_moves(dims, off, guards, n_guards)
    s = np.asarray(start_cell, dtype=np.int64) + pad
    t = np.asarray(goal_cell, dtype=np.int64) + pad
    n = blocked.size
    # empty is malloc: its pages are only paid for where the search writes
    state = blocked.view(np.uint8) * np.uint8(3)
    g_best, parent = np.empty(n), np.empty(n, np.int32 if n < 2**31 - 1 else np.int64)
    # with unit costs most f are equal: the deeper node first reaches cells by longer ways and
    # pushes them again when a shorter one comes (324 669 pushes on the longest maze512 query);
    # the shallower first reaches them by their shortest way (249 472): 20 % faster there
    tie = -TIE if unit_cost else TIE
    cells, length, expanded = _astar(blocked, dims, s, t, dflat, off, cost, gflat, gstart, float(h_weight),
                                     state, g_best, parent, c2, c3, tie)
    if len(cells):
        cells = cells - pad
    return cells, float(length), int(expanded)
