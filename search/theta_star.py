"""Theta* (any-angle A*) on the grid, numba: the lazy variant (Nash, Koenig and Tovey 2010).

Successors are the lattice moves (the astar move set). A successor is linked to the current
node's parent with the straight-line cost on the assumption that it can see it; the line of
sight (the closed-cube supercover) is checked once, when the successor is expanded, and if it
fails the successor falls back to its best expanded lattice neighbour. That is one line-of-sight
check per expansion instead of one per generated node (the eager Theta*), the difference that
matters on long corridors. The heuristic is the Euclidean distance, consistent for
straight-line costs. Every returned segment has line of sight, without corner cutting (the
default): with ``corner_cutting=True`` the lattice fallback may squeeze diagonally between two
blocked cells, as astar then does, which the closed-cube line of sight calls blocked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .astar import unwind
from .heap import TIE, heap_grow, heap_pop, heap_push
from .moves import move_free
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


@njit(cache=True, nogil=True)
def _theta_star(occ, s, t, off, cost, guards, gstart):
    nx, ny, nz = occ.shape
    N = nx * ny * nz
    K = off.shape[0]
    g_best = np.full(N, np.inf)
    parent = np.full(N, -1, np.int64)
    closed = np.zeros(N, np.bool_)
    pa = np.empty(3)
    pb = np.empty(3)
    H = np.empty((4096, 2))  # the heap rows (key, node), see search.heap
    hw = 1.0 + TIE
    start = (s[0] * ny + s[1]) * nz + s[2]
    goal = (t[0] * ny + t[1]) * nz + t[2]
    g_best[start] = 0.0
    parent[start] = start
    size = heap_push(H, 0, hw * _dist(start, goal, nz, ny), start)
    expanded = 0
    while size > 0:
        n, size = heap_pop(H, size)
        if closed[n]:
            continue
        k = n % nz
        j = (n // nz) % ny
        i = n // (nz * ny)
        p = parent[n]
        if p != n:
            # lazy: the link to the parent was assumed; check it now, once per expansion
            pa[0] = p // (nz * ny) + 0.5
            pa[1] = (p // nz) % ny + 0.5
            pa[2] = p % nz + 0.5
            pb[0] = i + 0.5
            pb[1] = j + 0.5
            pb[2] = k + 0.5
            if segment_blocked(occ, pa, pb):
                # fall back to the best closed lattice neighbour
                best = np.inf
                for m in range(K):
                    if not move_free(occ, i, j, k, m, guards, gstart):
                        continue
                    n2 = ((i + off[m, 0]) * ny + (j + off[m, 1])) * nz + (k + off[m, 2])
                    if closed[n2] and g_best[n2] + cost[m] < best:
                        best = g_best[n2] + cost[m]
                        parent[n] = n2
                g_best[n] = best
        closed[n] = True
        expanded += 1
        if n == goal:
            break
        p = parent[n]
        for m in range(K):
            if not move_free(occ, i, j, k, m, guards, gstart):
                continue
            n2 = ((i + off[m, 0]) * ny + (j + off[m, 1])) * nz + (k + off[m, 2])
            if closed[n2]:
                continue
            g2 = g_best[p] + _dist(p, n2, nz, ny)  # path 2, checked when n2 is expanded
            if g2 < g_best[n2]:
                g_best[n2] = g2
                parent[n2] = p
                if size == H.shape[0]:
                    H = heap_grow(H, size)
                size = heap_push(H, size, g2 + hw * _dist(n2, goal, nz, ny), n2)
    if not closed[goal]:
        return np.empty((0, 3), np.int64), np.inf, expanded
    return unwind(parent, start, goal, ny, nz), g_best[goal], expanded


def theta_star_cells(occ, start_cell, goal_cell, moves):
    """Any-angle cell path (M, 3) int (the turning cells), its length in cells, expansions."""
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    cells, length, expanded = _theta_star(
        occ, np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64),
        moves.offsets, moves.cost, moves.guards, moves.guard_start,
    )
    return cells, float(length), int(expanded)
