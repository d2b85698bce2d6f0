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

The heuristic is the octile distance (the gentle-climb bound off the lattice), weighted by
(1 - P). Where the way winds between obstacles that bound sees none of the detour, and the exact
search expands nearly every state of the band (the mission's indoor legs: 18 714 of its
(cell, incoming move) states for 12 100 free cells). So once the exact search has expanded as
many states as it costs (:data:`COLUMN_SWITCH`), it computes the exact distance over the map's
columns to the goal's (a Dijkstra over :func:`search.moves.column_edges`, through columns with
a free cell in the band: turns and levels left out, so it never overestimates and is
consistent) and takes the larger of the two from then on, its open states keyed anew. The
result is as exact as before (8 562 states on those legs, the same paths). A search that ends
before its budget pays only for counting the free columns, and that only once it has expanded
as many states as a pass over the cells costs (:data:`MASK_COST`). The paper's greedy and
variable-step variants keep its heuristic.
"""

from __future__ import annotations

import math
import threading
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit

from constraints.budget import check_memory

from .astar import SQRT2, _octile
from .heap import TIE, heap_grow, heap_pop, heap_push
from .moves import column_edges, steps_free

__all__ = ["turn_astar_cells", "state_bytes"]


@njit(cache=True, inline="always")
def _gentle(i, j, k, gi, gj, gk, climb, rho):
    """A consistent heuristic for the gentle-climb move set (cells): the largest of the
    Euclidean distance, ``rho`` times the in-plane octile distance (rho = the least ratio of a
    move's cost to the octile length of its horizontal offset: 1 up to ring radius 2, below 1
    from radius 3, where (3, 1, 1) costs sqrt 11 < 1 + 2 sqrt 2) and |dz| times the cheapest
    climb (every level changed costs at least one climb)."""
    a = abs(i - gi)
    b = abs(j - gj)
    c = abs(k - gk)
    e = math.sqrt(float(a * a + b * b + c * c))
    o = (a + b) + (SQRT2 - 2.0) * min(a, b)
    return max(e, max(rho * o, c * climb))


class TurnQuery(NamedTuple):
    """What the (cell, incoming move) search reads: occ (nx, ny, nz) bool; allowed_z (nz,)
    bool, the levels in the altitude band; s, t (3,) the start and goal cells; the move set's
    off (K, 3), cost (K,), guards and gstart; turn (K + 1, K) the turn penalty of each move
    after each move (row K: from the start); dom (K + 1, K + 1) the dominance margins;
    h_weight: the heuristic's weight (1 - P, Eq. 23); lattice: the moves are the full lattice;
    exact: search (cell, incoming move) states; step_div: the variable step's divisor (0: off);
    col_off (E, 2), col_w (E,): the moves' column edges (:func:`search.moves.column_edges`);
    mask_after: after this many expansions the columns with a free cell in the band are found
    and counted (-1: never), and after column_switch * (free columns) * E / K expansions the
    heuristic takes their distances to the goal too (:data:`COLUMN_SWITCH`, :data:`MASK_COST`)."""

    occ: np.ndarray
    allowed_z: np.ndarray
    s: np.ndarray
    t: np.ndarray
    off: np.ndarray
    cost: np.ndarray
    guards: np.ndarray
    gstart: np.ndarray
    turn: np.ndarray
    dom: np.ndarray
    h_weight: float
    lattice: bool
    exact: bool
    step_div: int
    col_off: np.ndarray
    col_w: np.ndarray
    mask_after: int
    column_switch: float


class TurnBuffers(NamedTuple):
    """The search's state arrays, reused between searches (see :func:`_state_arrays`)."""

    mark: np.ndarray
    base: np.ndarray
    g_arr: np.ndarray
    par: np.ndarray
    dir_of: np.ndarray
    rep: np.ndarray
    vmask: np.ndarray


@njit(cache=True, nogil=True)
def _column_distances(free2, t0, t1, col_off, col_w):
    """(nx * ny,) the shortest way (cells) from each column to column (t0, t1) over the column
    edges through free columns (Dijkstra from the goal's; inf where none)."""
    nx, ny = free2.shape
    dist = np.full(nx * ny, np.inf)
    done = np.zeros(nx * ny, np.bool_)
    H = np.empty((1024, 2))
    g = t0 * ny + t1
    dist[g] = 0.0
    size = heap_push(H, 0, 0.0, g)
    while size > 0:
        u, size = heap_pop(H, size)
        if done[u]:
            continue
        done[u] = True
        du = dist[u]
        ui = u // ny
        uj = u - ui * ny
        for e in range(col_off.shape[0]):  # the edge p -> u exists: u is free
            pi = ui - col_off[e, 0]
            pj = uj - col_off[e, 1]
            if 0 <= pi < nx and 0 <= pj < ny and free2[pi, pj]:
                p = pi * ny + pj
                d = du + col_w[e]
                if d < dist[p]:
                    dist[p] = d
                    if size == H.shape[0]:
                        H = heap_grow(H, size)
                    size = heap_push(H, size, d, p)
    return dist


@njit(cache=True, nogil=True)
def _free_columns(occ, allowed_z):
    """(nx, ny) bool: the columns with a free cell on an allowed level, and how many."""
    nx, ny, nz = occ.shape
    free2 = np.zeros((nx, ny), np.bool_)
    count = 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if allowed_z[k] and not occ[i, j, k]:
                    free2[i, j] = True
                    count += 1
                    break
    return free2, count


@njit(cache=True, inline="always")
def _geometric(i, j, k, t, lattice, climb, rho):
    if lattice:
        return _octile(i, j, k, t[0], t[1], t[2])
    return _gentle(i, j, k, t[0], t[1], t[2], climb, rho)


@njit(cache=True, nogil=True)
def _turn_astar(query, buffers):
    (occ, allowed_z, s, t, off, cost, guards, gstart, turn, dom, h_weight, lattice, exact, step_div, col_off, col_w,
     mask_after, column_switch) = query
    mark, base, g_arr, par, dir_of, rep, vmask = buffers
    nx, ny, nz = occ.shape
    K = off.shape[0]
    S = K + 1 if exact else 1
    climb = 1e18
    rho = 1.0
    for m in range(K):
        if off[m, 2] != 0:
            climb = min(climb, cost[m])
        a = abs(off[m, 0])
        b = abs(off[m, 1])
        o = (a + b) + (SQRT2 - 2.0) * min(a, b)
        if o > 0:
            rho = min(rho, cost[m] / o)
    if climb > 1e17:
        climb = 0.0
    H = np.empty((4096, 2))  # the heap rows (key, node), see search.heap
    hw = h_weight * (1.0 + TIE)
    start_cell = (s[0] * ny + s[1]) * nz + s[2]
    goal_cell = (t[0] * ny + t[1]) * nz + t[2]
    st0 = start_cell * S + (K if exact else 0)
    mark[st0] = base
    g_arr[st0] = 0.0
    par[st0] = -1
    if exact:
        rep[start_cell] = K + 1
    else:
        dir_of[start_cell] = K
    h0 = _geometric(s[0], s[1], s[2], t, lattice, climb, rho)
    size = heap_push(H, 0, hw * h0, st0)
    expanded = 0
    found = -1
    # a search that has expanded as many states as the columns' distances cost (switch_after)
    # takes them into the heuristic from then on: exact over the columns (turns and levels
    # left out), so consistent, and much tighter where the way winds between obstacles;
    # the open states are keyed anew (closed states keep their optimal g: the search stays
    # exact). What they cost is known once the free columns are counted, which is itself
    # worth doing only after as many expansions as a pass over the cells (mask_after)
    to_goal = np.zeros(1)
    free2 = np.zeros((1, 1), np.bool_)
    switched = False
    switch_after = -1
    while size > 0:
        st, size = heap_pop(H, size)
        if mark[st] == base + 1:
            continue
        mark[st] = base + 1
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
        if expanded == mask_after:
            free2, n_free = _free_columns(occ, allowed_z)
            switch_after = max(expanded, int(math.ceil(column_switch * n_free * col_off.shape[0] / K)))
        if expanded == switch_after:
            to_goal = _column_distances(free2, t[0], t[1], col_off, col_w)
            switched = True
            H2 = np.empty((max(H.shape[0], 16), 2))
            size2 = 0
            for q in range(size):
                st_q = np.int64(H[q, 1])
                if mark[st_q] != base:  # closed since it was pushed
                    continue
                c_q = st_q // S
                d_col = to_goal[c_q // nz]
                if d_col == np.inf:  # no way to the goal from this column
                    continue
                k_q = c_q % nz
                j_q = (c_q // nz) % ny
                i_q = c_q // (nz * ny)
                h_q = max(_geometric(i_q, j_q, k_q, t, lattice, climb, rho), d_col)
                size2 = heap_push(H2, size2, g_arr[st_q] + hw * h_q, st_q)
            H, size = H2, size2
        k = c % nz
        j = (c // nz) % ny
        i = c // (nz * ny)
        dstep = 1
        if step_div > 0:
            cheb = max(abs(i - t[0]), max(abs(j - t[1]), abs(k - t[2])))
            dstep = max(1, cheb // step_div)
        # the unit moves legal from this cell, worked out once per cell (bit K: done); a cell is
        # expanded once per incoming direction in exact mode, so this pays off many times
        use_mask = vmask.shape[0] > 1
        if use_mask:
            mask = vmask[c]
            if mask == 0:
                mask = np.uint64(1) << np.uint64(K)
                for m in range(K):
                    i2 = i + off[m, 0]
                    j2 = j + off[m, 1]
                    k2 = k + off[m, 2]
                    if 0 <= i2 < nx and 0 <= j2 < ny and 0 <= k2 < nz and allowed_z[k2]:
                        if steps_free(occ, i, j, k, m, 1, off, guards, gstart):
                            mask |= np.uint64(1) << np.uint64(m)
                vmask[c] = mask
        for m in range(K):
            d = dstep
            if d == 1 and use_mask:  # the unit moves: legal by the cell's mask
                if (mask >> np.uint64(m)) & np.uint64(1) == 0:
                    continue
                i2 = i + off[m, 0]
                j2 = j + off[m, 1]
                k2 = k + off[m, 2]
            else:
                ok = False
                while True:
                    i2 = i + d * off[m, 0]
                    j2 = j + d * off[m, 1]
                    k2 = k + d * off[m, 2]
                    if 0 <= i2 < nx and 0 <= j2 < ny and 0 <= k2 < nz and allowed_z[k2]:
                        ok = steps_free(occ, i, j, k, m, d, off, guards, gstart)
                    if ok or d == 1:
                        break
                    d = max(1, d // 2)
                if not ok:
                    continue
            c2 = (i2 * ny + j2) * nz + k2
            st2 = c2 * S + (m if exact else 0)
            if mark[st2] == base + 1:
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
            if mark[st2] < base or g2 < g_arr[st2]:
                mark[st2] = base
                g_arr[st2] = g2
                par[st2] = st
                if not exact:
                    dir_of[c2] = m
                h = _geometric(i2, j2, k2, t, lattice, climb, rho)
                if switched:
                    d_col = to_goal[i2 * ny + j2]
                    if d_col == np.inf:  # no way to the goal from this column
                        continue
                    h = max(h, d_col)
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
    """Bytes the search arrays take (mark: 4; g: 8; parent: 4 per state, 8 from 2**31 states
    on; 12 per cell)."""
    states = n_cells * (n_moves + 1 if exact else 1)
    return states * (STATE_BYTES if states < 2**31 else STATE_BYTES + 4) + 12 * n_cells


#: when the exact search takes the columns' distances into its heuristic: after COLUMN_SWITCH *
#: (free columns) * (column edges) / (moves) expansions, about what the columns' Dijkstra costs
#: (measured on the mission's indoor legs: 41 ns per column and edge against 18 ns per move
#: tried by the search), so a search pays at most about twice what it would have without (on
#: a 2-D maze a move tried costs 37 ns, so there up to three times). The mission's indoor legs
#: (18 714 states, 14.6 ms) switch after 1782 and expand 8562 (8.0 ms with the Dijkstra);
#: its outdoor legs (257-2948 states against a budget of 4240), maze512's longest query
#: (476 072 against 571 000) and the benchmarks' 2-D maps never do
COLUMN_SWITCH = 2.25

#: the free columns are found after n_cells * MASK_COST / K expansions: a pass over the cells
#: (about 1.5 ns a cell) against a search's 18 ns a move tried, so a short search on a large
#: map never pays for it (the mission's indoor legs: after 104 expansions, 0.05 ms)
MASK_COST = 1.0 / 12.0

#: bytes per search state: int32 mark, float64 g, int32 parent (int64 from 2**31 states on,
#: which no search within the memory budget reaches). The int32 parent made the mission's
#: searches 8 % faster (a state's arrays are read where the neighbour lies, which misses the
#: cache: less memory, fewer misses)
STATE_BYTES = 16

#: per-state arrays up to this size are kept between calls (per thread): faulting fresh pages
#: in cost more than the search itself on the city (3 ms of a 4 ms query)
POOL_BYTES = 256 * 2**20
_pool = threading.local()


def _state_arrays(n_states: int):
    """(mark int32, base, g float64, parent int32 or int64) for n_states states. A state is
    seen when mark == base and closed when mark == base + 1; anything below base is unseen, so
    reused arrays need no clearing, only a new base."""
    if n_states >= 2**31:  # a parent index needs 64 bits
        return np.zeros(n_states, np.int32), 2, np.empty(n_states), np.empty(n_states, np.int64)
    if n_states * STATE_BYTES > POOL_BYTES:
        return np.zeros(n_states, np.int32), 2, np.empty(n_states), np.empty(n_states, np.int32)
    pool = getattr(_pool, "arrays", None)
    if pool is None or pool[0].size < n_states or pool[1] > 2**30:
        pool = [np.zeros(n_states, np.int32), 0, np.empty(n_states), np.empty(n_states, np.int32)]
    pool[1] += 2
    _pool.arrays = pool
    return pool[0], pool[1], pool[2], pool[3]


@lru_cache(maxsize=16)
def _dominance(turn: bytes, shape: tuple, K: int) -> np.ndarray:
    """dom[b, a] = max over moves m of turn[b, m] - turn[a, m] (rows and columns: K moves + the
    start) for the turn table (K + 1, K) as bytes: the same for every search with one table
    (a (K + 1)^2 K array to reduce, 0.15 ms a search)."""
    turn = np.frombuffer(turn).reshape(shape)
    padded = np.vstack([turn[:K], turn[K:K + 1]])
    dom = (padded[:, None, :] - padded[None, :, :]).max(axis=2)
    dom.setflags(write=False)
    return dom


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
    # a state per cell and incoming move and the per-cell arrays (state_bytes), and 10 B per
    # column for the columns' distances (mask, distance, done)
    check_memory(state_bytes(n_cells, K, exact) + 10.0 * occ.shape[0] * occ.shape[1],
                 f"improved A*'s {n_cells * S:.3g} search states ({n_cells:.3g} cells x {S} incoming moves)", "world")
    mark, base, g_arr, par = _state_arrays(n_cells * S)
    dir_of = np.empty(n_cells if not exact else 1, np.int16)
    vmask = np.zeros(n_cells if K < 64 else 1, np.uint64)  # per cell: legal unit moves, bit K = computed
    rep = np.zeros(n_cells if exact else 1, np.int16)  # per cell: incoming move + 1 of its least-g state
    turn = np.ascontiguousarray(turn, np.float64)
    dom = _dominance(turn.tobytes(), turn.shape, K).copy()
    col_off, col_w = column_edges(moves)
    # the exact search only (the paper's greedy and variable-step variants keep its heuristic),
    # and only where the heuristic counts (h_weight 0: uniform-cost search)
    use_columns = exact and step_divisor <= 0 and h_weight > 0
    mask_after = max(1, int(math.ceil(n_cells * MASK_COST / K))) if use_columns else -1
    query = TurnQuery(occ, allowed, np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64),
                      moves.offsets, moves.cost, moves.guards, moves.guard_start, turn, dom,
                      float(h_weight), bool(moves.lattice), bool(exact), int(step_divisor),
                      np.ascontiguousarray(col_off), np.ascontiguousarray(col_w), mask_after, float(COLUMN_SWITCH))
    cells, obj, expanded = _turn_astar(query, TurnBuffers(mark, base, g_arr, par, dir_of, rep, vmask))
    return cells, float(obj), int(expanded)
