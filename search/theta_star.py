"""Theta* (any-angle A*, Nash et al. 2007) on the grid, numba.

Successors are the lattice moves (the astar move set); when a successor can see the current
node's parent (grid line of sight, the closed-cube supercover), it is linked to that parent
directly with the straight-line cost. The heuristic is the Euclidean distance, consistent for
straight-line costs. Every returned segment has line of sight.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .astar import _heap_pop, _heap_push
from .line_of_sight import segment_blocked

__all__ = ["theta_star_cells"]


@njit(cache=True, inline="always")
def _dist(a, b, nz, ny):
    ai = a // (nz * ny)
    aj = (a // nz) % ny
    ak = a % nz
    bi = b // (nz * ny)
    bj = (b // nz) % ny
    bk = b % nz
    return math.sqrt(float((ai - bi) ** 2 + (aj - bj) ** 2 + (ak - bk) ** 2))


@njit(cache=True)
def _theta_star(occ, s, t, off, cost, guards, gstart):
    nx, ny, nz = occ.shape
    N = nx * ny * nz
    K = off.shape[0]
    g_best = np.full(N, np.inf)
    parent = np.full(N, -1, np.int64)
    closed = np.zeros(N, np.bool_)
    pa = np.empty(3)
    pb = np.empty(3)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hn = np.empty(cap, np.int64)
    start = (s[0] * ny + s[1]) * nz + s[2]
    goal = (t[0] * ny + t[1]) * nz + t[2]
    g_best[start] = 0.0
    parent[start] = start
    size = _heap_push(hf, hg, hn, 0, _dist(start, goal, nz, ny), 0.0, start)
    expanded = 0
    while size > 0:
        n, g, size = _heap_pop(hf, hg, hn, size)
        if closed[n] or g > g_best[n]:
            continue
        closed[n] = True
        expanded += 1
        if n == goal:
            break
        k = n % nz
        j = (n // nz) % ny
        i = n // (nz * ny)
        p = parent[n]
        pa[0] = p // (nz * ny) + 0.5
        pa[1] = (p // nz) % ny + 0.5
        pa[2] = p % nz + 0.5
        for m in range(K):
            ok = True
            for q in range(gstart[m], gstart[m + 1]):
                a = i + guards[q, 0]
                b = j + guards[q, 1]
                c = k + guards[q, 2]
                if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz or occ[a, b, c]:
                    ok = False
                    break
            if not ok:
                continue
            i2 = i + off[m, 0]
            j2 = j + off[m, 1]
            k2 = k + off[m, 2]
            n2 = (i2 * ny + j2) * nz + k2
            if closed[n2]:
                continue
            # path 2: straight from the parent when it is in sight
            pb[0] = i2 + 0.5
            pb[1] = j2 + 0.5
            pb[2] = k2 + 0.5
            if p != n and not segment_blocked(occ, pa, pb):
                g2 = g_best[p] + _dist(p, n2, nz, ny)
                par2 = p
            else:
                g2 = g + cost[m]
                par2 = n
            if g2 < g_best[n2]:
                g_best[n2] = g2
                parent[n2] = par2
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
                size = _heap_push(hf, hg, hn, size, g2 + _dist(n2, goal, nz, ny), g2, n2)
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
        n = parent[n]
    return cells, g_best[goal], expanded


def theta_star_cells(occ, start_cell, goal_cell, moves):
    """Any-angle cell path (M, 3) int (the turning cells), its length in cells, expansions."""
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    cells, length, expanded = _theta_star(
        occ, np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64),
        moves.offsets, moves.cost, moves.guards, moves.guard_start,
    )
    return cells, float(length), int(expanded)
