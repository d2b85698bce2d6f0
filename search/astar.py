"""A* on the occupancy grid (numba): 8-connected on 2-D maps, 26-connected in 3-D.

Step costs 1, sqrt 2, sqrt 3 (in cells). Without corner cutting (the default, the Moving AI
rule) a diagonal move needs every cell of its bounding box free. The heuristic is the octile
distance (its 3-D form in 3-D), which is consistent for these moves, so the first time the goal
is popped its cost is optimal. Ties in f are broken towards smaller h (deeper nodes first), see
:mod:`search.heap`. Where every move costs 1 (``unit_cost``, or axis moves only) f is a whole
number and a bucket queue replaces the heap (:func:`_astar_unit`).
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


@njit(cache=True, nogil=True)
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


@njit(cache=True, inline="always")
def _unit_h(i, j, k, tx, ty, tz, manhattan):
    """The unit-cost heuristic in moves: Manhattan for axis moves, Chebyshev when a move may change
    several axes at once (both consistent: one move changes either by at most 1)."""
    a = abs(i - tx)
    b = abs(j - ty)
    c = abs(k - tz)
    return a + b + c if manhattan else max(a, max(b, c))


@njit(cache=True, nogil=True)
def _astar_unit(blocked, dims, s, t, dflat, doff, gflat, gstart, manhattan, parent):
    """A* where every move costs 1, on a bucket queue; returns (cells, length in moves, expanded).

    g and h are whole numbers and one move changes g by 1 and h by at most 1, so every f on the
    open list lies in [f_min, f_min + 2] (the heuristic is consistent: f_min never falls), and
    four FIFO buckets by f mod 4 replace the heap (O(1) push and pop; within one f the node pushed
    first, the shallower, comes first). One int32 array g (N,) does the work of the heap
    kernel's state and g_best: -1 where blocked, INT32_MAX where unseen, so one comparison
    ``g + 1 < g[n2]`` rejects a blocked, closed (its g is already optimal) or no-better
    neighbour; a popped entry is stale when g[n] + h(n) is no longer its bucket's f. That one
    branch per neighbour instead of three made the longest maze512 query 31 -> 17 ms. Memory: g
    is written for the whole grid (4 bytes per cell), parent (N,) only where the search goes."""
    NY, NZ = dims[1], dims[2]
    N = blocked.shape[0]
    unseen = np.int32(2**31 - 1)
    g = np.empty(N, np.int32)
    for q in range(N):
        g[q] = -1 if blocked[q] else unseen
    cap = 4096
    node_of = np.empty(cap, np.int64)
    nxt = np.empty(cap, np.int64)
    head = np.full(4, -1, np.int64)
    tail = np.full(4, -1, np.int64)
    start = (s[0] * NY + s[1]) * NZ + s[2]
    goal = (t[0] * NY + t[1]) * NZ + t[2]
    tx, ty, tz = t[0], t[1], t[2]
    g[start] = 0
    f_min = _unit_h(s[0], s[1], s[2], tx, ty, tz, manhattan)
    node_of[0], nxt[0] = start, -1
    head[f_min & 3] = tail[f_min & 3] = 0
    used, n_open, expanded = 1, 1, 0
    K = dflat.shape[0]
    found = False
    while n_open > 0:
        b = f_min & 3
        while head[b] == -1:
            f_min += 1
            b = f_min & 3
        e = head[b]
        head[b] = nxt[e]
        if head[b] == -1:
            tail[b] = -1
        n_open -= 1
        n = node_of[e]
        if NZ == 1:
            k = 0
            i = n // NY
            j = n - i * NY
        else:
            k = n % NZ
            j = (n // NZ) % NY
            i = n // (NZ * NY)
        gn = np.int64(g[n])
        if gn + _unit_h(i, j, k, tx, ty, tz, manhattan) != f_min:
            continue  # stale: reached more cheaply since, and expanded from there
        expanded += 1
        if n == goal:
            found = True
            break
        g2 = gn + 1
        for m in range(K):
            n2 = n + dflat[m]
            if not g2 < g[n2]:
                continue  # blocked, closed or reached as cheaply
            ok = True
            for q in range(gstart[m], gstart[m + 1]):
                if g[n + gflat[q]] < 0:
                    ok = False
                    break
            if not ok:
                continue
            g[n2] = g2
            parent[n2] = n
            b2 = (g2 + _unit_h(i + doff[m, 0], j + doff[m, 1], k + doff[m, 2], tx, ty, tz, manhattan)) & 3
            if used == cap:
                cap *= 2
                grown = np.empty(cap, np.int64)
                grown[:used] = node_of[:used]
                node_of = grown
                grown = np.empty(cap, np.int64)
                grown[:used] = nxt[:used]
                nxt = grown
            node_of[used] = n2
            nxt[used] = -1
            if tail[b2] == -1:
                head[b2] = used
            else:
                nxt[tail[b2]] = used
            tail[b2] = used
            used += 1
            n_open += 1
    if not found:
        return np.empty((0, 3), np.int64), np.inf, expanded
    return unwind(parent, start, goal, NY, NZ), float(g[goal]), expanded


@njit(cache=True, nogil=True)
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
    default costs a move its Euclidean length. Where every move costs 1 (unit_cost, or
    level 1: 4- or 6-connected, the heuristic then the Manhattan distance) and h_weight is 1,
    the search runs on a bucket queue (:func:`_astar_unit`), elsewhere on the heap.

    An empty path and an infinite length mean the goal cannot be reached. h_weight <= 1 keeps
    the heuristic admissible (and the path optimal). padded_grid: ``padded(occ)`` when the
    caller keeps it (the grid caches it). Memory, besides the padded copy of the grid: on the
    heap, at most 13 bytes per cell (g float64, parent int32, state), touched only where the
    search goes; on the bucket queue, 4 bytes per cell written for the whole grid (g int32) and
    4 (parent) where the search goes.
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
    parent = np.empty(n, np.int32 if n < 2**31 - 1 else np.int64)
    if (unit_cost or level == 1) and h_weight == 1.0:  # every move costs 1: the bucket queue
        cells, length, expanded = _astar_unit(blocked, dims, s, t, dflat, off, gflat, gstart, level == 1, parent)
    else:
        # empty is malloc: its pages are only paid for where the search writes
        state = blocked.view(np.uint8) * np.uint8(3)
        g_best = np.empty(n)
        # with unit costs most f are equal: the deeper node first reaches cells by longer ways and
        # pushes them again when a shorter one comes (324 669 pushes on the longest maze512 query);
        # the shallower first reaches them by their shortest way (249 472): 20 % faster there
        tie = -TIE if unit_cost else TIE
        cells, length, expanded = _astar(blocked, dims, s, t, dflat, off, cost, gflat, gstart, float(h_weight),
                                         state, g_best, parent, c2, c3, tie)
    if len(cells):
        cells = cells - pad
    return cells, float(length), int(expanded)
