"""A* on the occupancy grid (numba): 8-connected on 2-D maps, 26-connected in 3-D.

Step costs 1, sqrt 2, sqrt 3 (in cells). Without corner cutting (the default, the Moving AI
rule) a diagonal move needs every cell of its bounding box free. The heuristic is the octile
distance (its 3-D form in 3-D), which is consistent for these moves, so the first time the goal
is popped its cost is optimal. Ties in f are broken towards larger g (deeper nodes first).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit

__all__ = ["move_set", "astar_cells"]

SQRT2 = math.sqrt(2.0)
SQRT3 = math.sqrt(3.0)


def move_set(is_2d: bool, corner_cutting: bool, level: int = 3):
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
    return SQRT3 * c + SQRT2 * (b - c) + (a - b)


@njit(cache=True, inline="always")
def _heap_swap(hf, hg, hn, i, j):
    hf[i], hf[j] = hf[j], hf[i]
    hg[i], hg[j] = hg[j], hg[i]
    hn[i], hn[j] = hn[j], hn[i]


@njit(cache=True, inline="always")
def _heap_push(hf, hg, hn, size, f, g, n):
    i = size
    hf[i] = f
    hg[i] = g
    hn[i] = n
    while i > 0:
        p = (i - 1) >> 1
        # order: smaller f first; equal f -> larger g first
        if hf[p] < hf[i] or (hf[p] == hf[i] and hg[p] >= hg[i]):
            break
        _heap_swap(hf, hg, hn, i, p)
        i = p
    return size + 1


@njit(cache=True, inline="always")
def _heap_pop(hf, hg, hn, size):
    n = hn[0]
    g = hg[0]
    size -= 1
    hf[0] = hf[size]
    hg[0] = hg[size]
    hn[0] = hn[size]
    i = 0
    while True:
        l = 2 * i + 1
        if l >= size:
            break
        r = l + 1
        c = l
        if r < size and (hf[r] < hf[l] or (hf[r] == hf[l] and hg[r] > hg[l])):
            c = r
        if hf[i] < hf[c] or (hf[i] == hf[c] and hg[i] >= hg[c]):
            break
        _heap_swap(hf, hg, hn, i, c)
        i = c
    return n, g, size


@njit(cache=True)
def _astar(occ, s, t, off, cost, guards, n_guards, h_weight):
    nx, ny, nz = occ.shape
    N = nx * ny * nz
    g_best = np.full(N, np.inf)
    parent = np.full(N, -1, np.int32)
    closed = np.zeros(N, np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hn = np.empty(cap, np.int64)
    start = (s[0] * ny + s[1]) * nz + s[2]
    goal = (t[0] * ny + t[1]) * nz + t[2]
    g_best[start] = 0.0
    size = _heap_push(hf, hg, hn, 0, h_weight * _octile(s[0], s[1], s[2], t[0], t[1], t[2]), 0.0, start)
    expanded = 0
    K = off.shape[0]
    while size > 0:
        n, g, size = _heap_pop(hf, hg, hn, size)
        if closed[n]:
            continue
        if g > g_best[n]:
            continue
        closed[n] = True
        expanded += 1
        if n == goal:
            break
        k = n % nz
        j = (n // nz) % ny
        i = n // (nz * ny)
        for m in range(K):
            i2 = i + off[m, 0]
            j2 = j + off[m, 1]
            k2 = k + off[m, 2]
            if i2 < 0 or j2 < 0 or k2 < 0 or i2 >= nx or j2 >= ny or k2 >= nz:
                continue
            if occ[i2, j2, k2]:
                continue
            ok = True
            for q in range(n_guards[m]):
                if occ[i + guards[m, q, 0], j + guards[m, q, 1], k + guards[m, q, 2]]:
                    ok = False
                    break
            if not ok:
                continue
            n2 = (i2 * ny + j2) * nz + k2
            if closed[n2]:
                continue
            g2 = g + cost[m]
            if g2 < g_best[n2]:
                g_best[n2] = g2
                parent[n2] = n
                if size == cap:
                    cap *= 2
                    hf2 = np.empty(cap)
                    hg2 = np.empty(cap)
                    hn2 = np.empty(cap, np.int64)
                    hf2[:size] = hf[:size]
                    hg2[:size] = hg[:size]
                    hn2[:size] = hn[:size]
                    hf = hf2
                    hg = hg2
                    hn = hn2
                size = _heap_push(hf, hg, hn, size, g2 + h_weight * _octile(i2, j2, k2, t[0], t[1], t[2]), g2, n2)
    if not closed[goal]:
        return np.empty((0, 3), np.int64), np.inf, expanded
    count = 1
    n = goal
    while n != start:
        n = parent[n]
        count += 1
    cells = np.empty((count, 3), np.int64)
    n = goal
    for q in range(count - 1, -1, -1):
        cells[q, 0] = n // (nz * ny)
        cells[q, 1] = (n // nz) % ny
        cells[q, 2] = n % nz
        if q > 0:
            n = parent[n]
    return cells, g_best[goal], expanded


def astar_cells(occ, start_cell, goal_cell, corner_cutting: bool = False, level: int = 3, h_weight: float = 1.0):
    """Optimal cell path (M, 3) int, its length in cells and the number of expanded nodes.

    An empty path and an infinite length mean the goal cannot be reached. h_weight <= 1 keeps
    the heuristic admissible (and the path optimal).
    """
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    off, cost, guards, n_guards = move_set(occ.shape[2] == 1, corner_cutting, level)
    s = np.asarray(start_cell, dtype=np.int64)
    t = np.asarray(goal_cell, dtype=np.int64)
    cells, length, expanded = _astar(occ, s, t, off, cost, guards, n_guards, float(h_weight))
    return cells, float(length), int(expanded)
