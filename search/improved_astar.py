"""Improved A* (section 4.1): f = g + (1 - P) h + lambda C_turn (Eq. 21-24), numba.

Two search spaces:

- ``exact=True`` (default): a state is (cell, incoming move). The turn penalty of a move
  depends only on the move before it, so on this state graph the objective
  ``length / resolution + lambda k sum f(theta)`` (in cell lengths) is an ordinary additive
  path cost; with a consistent heuristic the first goal state popped is optimal. This holds
  for the move set in :mod:`search.moves` (lattice moves plus the gentle climbs) with
  ``variable_step=False``.
- ``exact=False``: the paper's variant, one state per cell with a parent pointer; the turn
  penalty of a move is taken against the direction the cell was *first best* reached by, so a
  cell reached cheaply but badly aligned blocks a slightly longer, straighter arrival. It is
  greedy, not optimal, and kept for the ablation.

The variable step (Eq. 25, Algorithm 1) multiplies a move by ``d = max(1, floor(D / divisor))``
where D is the Chebyshev distance to the goal in cells (the paper writes Eq. 25 per axis but
Algorithm 1 with one scalar d per direction; a scalar keeps the move's direction, hence its
turn and climb angles). A long step is accepted when its centre-to-centre segment has line of
sight (the closed-cube supercover, stricter than Bresenham, which can skip the cells a line
clips at a corner), otherwise d is halved down to 1, where the move's own free-cell rule
applies. Variable steps skip cells, so they void exactness.

The altitude band (Eq. 14) is a mask of allowed levels; the climb bound (Eq. 13) is built into
the move set.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .astar import _octile
from .heap import TIE, heap_grow, heap_pop, heap_push

__all__ = ["turn_astar_cells", "state_bytes"]


@njit(cache=True, inline="always")
def _euclid(i, j, k, gi, gj, gk):
    return math.sqrt(float((i - gi) ** 2 + (j - gj) ** 2 + (k - gk) ** 2))


@njit(cache=True, inline="always")
def _steps_free(occ, i, j, k, m, d, off, guards, gstart):
    """d repetitions of move m from (i, j, k), each with its own free-cell rule. For a lattice
    move this is exactly the segment's closed-cube supercover; for a gentle climb it is a
    superset of it (the conservative side)."""
    nx, ny, nz = occ.shape
    for r in range(d):
        bi = i + r * off[m, 0]
        bj = j + r * off[m, 1]
        bk = k + r * off[m, 2]
        for q in range(gstart[m], gstart[m + 1]):
            gi = bi + guards[q, 0]
            gj = bj + guards[q, 1]
            gk = bk + guards[q, 2]
            if gi < 0 or gj < 0 or gk < 0 or gi >= nx or gj >= ny or gk >= nz or occ[gi, gj, gk]:
                return False
    return True


@njit(cache=True)
def _turn_astar(occ, allowed_z, s, t, off, cost, guards, gstart, turn, dom, h_weight, lattice, exact, step_div,
                seen, closed, g_arr, par, dir_of, rep):
    nx, ny, nz = occ.shape
    K = off.shape[0]
    S = K + 1 if exact else 1
    H = np.empty((4096, 2))  # the heap rows (key, node), see search.heap
    hw = h_weight * (1.0 + TIE)
    start_cell = (s[0] * ny + s[1]) * nz + s[2]
    goal_cell = (t[0] * ny + t[1]) * nz + t[2]
    st0 = start_cell * S + (K if exact else 0)
    seen[st0] = True
    g_arr[st0] = 0.0
    par[st0] = -1
    if exact:
        rep[start_cell] = K + 1
    else:
        dir_of[start_cell] = K
    if lattice:
        h0 = _octile(s[0], s[1], s[2], t[0], t[1], t[2])
    else:
        h0 = _euclid(s[0], s[1], s[2], t[0], t[1], t[2])
    size = heap_push(H, 0, hw * h0, st0)
    expanded = 0
    found = -1
    while size > 0:
        st, size = heap_pop(H, size)
        if closed[st]:
            continue
        closed[st] = True
        g = g_arr[st]
        c = st // S
        if exact:
            a = st % S
            # (c, a) is dominated by the cell's representative (c, b), its least-g state so
            # far: every continuation from (c, b) costs at most dom[b, a] more than from (c, a)
            b = rep[c] - 1
            if b != a and g_arr[c * S + b] + dom[b, a] <= g:
                continue
        else:
            a = dir_of[c]
        expanded += 1
        if c == goal_cell:
            found = st
            break
        k = c % nz
        j = (c // nz) % ny
        i = c // (nz * ny)
        dstep = 1
        if step_div > 0:
            cheb = max(abs(i - t[0]), max(abs(j - t[1]), abs(k - t[2])))
            dstep = max(1, cheb // step_div)
        for m in range(K):
            d = dstep
            ok = False
            while True:
                i2 = i + d * off[m, 0]
                j2 = j + d * off[m, 1]
                k2 = k + d * off[m, 2]
                if 0 <= i2 < nx and 0 <= j2 < ny and 0 <= k2 < nz and allowed_z[k2]:
                    ok = _steps_free(occ, i, j, k, m, d, off, guards, gstart)
                if ok or d == 1:
                    break
                d = max(1, d // 2)
            if not ok:
                continue
            c2 = (i2 * ny + j2) * nz + k2
            st2 = c2 * S + (m if exact else 0)
            if closed[st2]:
                continue
            g2 = g + d * cost[m] + turn[a, m]
            if exact:
                b = rep[c2] - 1
                if b >= 0 and b != m:
                    if g_arr[c2 * S + b] + dom[b, m] <= g2:
                        continue
                    if g2 < g_arr[c2 * S + b]:
                        rep[c2] = m + 1
                else:
                    rep[c2] = m + 1
            if (not seen[st2]) or g2 < g_arr[st2]:
                seen[st2] = True
                g_arr[st2] = g2
                par[st2] = st
                if not exact:
                    dir_of[c2] = m
                if lattice:
                    h = _octile(i2, j2, k2, t[0], t[1], t[2])
                else:
                    h = _euclid(i2, j2, k2, t[0], t[1], t[2])
                if size == H.shape[0]:
                    H = heap_grow(H, size)
                size = heap_push(H, size, g2 + hw * h, st2)
    if found < 0:
        return np.empty((0, 3), np.int64), np.inf, expanded
    count = 1
    st = found
    while par[st] >= 0:
        st = par[st]
        count += 1
    cells = np.empty((count, 3), np.int64)
    st = found
    for q in range(count - 1, -1, -1):
        c = st // S
        cells[q, 0] = c // (nz * ny)
        cells[q, 1] = (c // nz) % ny
        cells[q, 2] = c % nz
        st = par[st]
    return cells, g_arr[found], expanded


def state_bytes(n_cells: int, n_moves: int, exact: bool) -> int:
    """Bytes the search arrays take (seen, closed: 1; g: 8; parent: 8 per state; 2 per cell)."""
    states = n_cells * (n_moves + 1 if exact else 1)
    return states * 18 + 2 * n_cells


def turn_astar_cells(occ, start_cell, goal_cell, moves, turn, allowed_z=None, h_weight: float = 1.0,
                     exact: bool = True, step_divisor: int = 0):
    """Cell path (M, 3) int, its objective in cell lengths (length + turn penalties) and the
    number of expanded states.

    moves: :class:`search.moves.MoveSet`; turn: (K + 1, K) penalties from
    :func:`search.moves.turn_costs`; allowed_z: (nz,) bool levels inside the altitude band
    (default all); h_weight in [0, 1] scales the heuristic (Eq. 23); step_divisor > 0 turns on
    the variable step (Eq. 25). An empty path and an infinite objective: unreachable.
    """
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    n_cells = occ.size
    K = len(moves)
    S = K + 1 if exact else 1
    allowed = np.ones(occ.shape[2], np.bool_) if allowed_z is None else np.ascontiguousarray(allowed_z, np.bool_)
    # zeros is calloc'ed and empty is not touched: only the states the search reaches cost memory
    seen = np.zeros(n_cells * S, np.bool_)
    closed = np.zeros(n_cells * S, np.bool_)
    g_arr = np.empty(n_cells * S)
    par = np.empty(n_cells * S, np.int64)
    dir_of = np.empty(n_cells if not exact else 1, np.int16)
    rep = np.zeros(n_cells if exact else 1, np.int16)  # per cell: incoming move + 1 of its least-g state
    turn = np.ascontiguousarray(turn, np.float64)
    # dom[b, a] = max over moves m of turn[b, m] - turn[a, m] (rows and columns: K moves + start)
    padded = np.vstack([turn[:K], turn[K:K + 1]])
    dom = (padded[:, None, :] - padded[None, :, :]).max(axis=2)
    cells, obj, expanded = _turn_astar(
        occ, allowed, np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64),
        moves.offsets, moves.cost, moves.guards, moves.guard_start, turn, dom,
        float(h_weight), bool(moves.lattice), bool(exact), int(step_divisor),
        seen, closed, g_arr, par, dir_of, rep,
    )
    return cells, float(obj), int(expanded)
