"""Jump Point Search (Eq. 26) on the 8-connected 2-D and 26-connected 3-D lattice, numba.

Pruning follows Harabor and Grastien's definition directly instead of hand-written forced
neighbour tables, so one kernel serves 2-D and 3-D and both corner rules: a neighbour ``n`` of
``x`` (reached from its parent ``p`` by move ``d``) is pruned when some path from ``p`` to ``n``
that stays in the 3 x 3 (x 3) block around ``x`` without visiting ``x`` is no longer than
``p -> x -> n`` (``d`` straight) or strictly shorter (``d`` diagonal). The kept neighbours in
an empty block are the *natural* ones; any other kept neighbour is *forced* and makes ``x`` a
jump point. The rule is evaluated by a tiny Dijkstra over the block and memoised per block
occupancy pattern and move (a direct-mapped cache), so a pattern is analysed about once per search.

Between two jump points the path is a straight run of one move, so the turn penalty of the
improved A* (4.1.4) applies at jump points only; with penalties the search is greedy (one
state per cell), without them it is optimal (tested against Dijkstra).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from constraints.errors import InputError

from .astar import _octile
from .heap import TIE, heap_grow, heap_pop, heap_push
from .moves import move_free

__all__ = ["jps_cells"]

_BIG = 1e18
_OUT_OF_PLANE = sum(1 << q for q in range(27) if q % 3 != 1)  # block positions with dz != 0


@njit(cache=True, inline="always")
def _bpos(dx, dy, dz):
    return (dx + 1) * 9 + (dy + 1) * 3 + (dz + 1)


@njit(cache=True, nogil=True)
def _pattern(occ, i, j, k):
    """27-bit mask of the 3 x 3 x 3 block around (i, j, k): bit set = blocked or outside."""
    nx, ny, nz = occ.shape
    if nz == 1:
        # a 2-D map: the out-of-plane positions are always outside; read only the 3 x 3 ring
        pat = _OUT_OF_PLANE
        for dx in range(-1, 2):
            a = i + dx
            for dy in range(-1, 2):
                b = j + dy
                if a < 0 or b < 0 or a >= nx or b >= ny or occ[a, b, 0]:
                    pat |= 1 << ((dx + 1) * 9 + (dy + 1) * 3 + 1)
        return pat
    pat = 0
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            for dz in range(-1, 2):
                a = i + dx
                b = j + dy
                c = k + dz
                if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz or occ[a, b, c]:
                    pat |= 1 << _bpos(dx, dy, dz)
    return pat


@njit(cache=True, nogil=True)
def _move_ok_in_block(pat, ax, ay, az, dx, dy, dz, corner_cutting):
    """Move (dx, dy, dz) from block position (ax, ay, az) stays legal in pattern pat."""
    bx = ax + dx
    by = ay + dy
    bz = az + dz
    if bx < -1 or by < -1 or bz < -1 or bx > 1 or by > 1 or bz > 1:
        return False
    if (pat >> _bpos(bx, by, bz)) & 1:
        return False
    if corner_cutting:
        return True
    for sx in range(min(0, dx), max(0, dx) + 1):
        for sy in range(min(0, dy), max(0, dy) + 1):
            for sz in range(min(0, dz), max(0, dz) + 1):
                if (pat >> _bpos(ax + sx, ay + sy, az + sz)) & 1:
                    return False
    return True


@njit(cache=True, nogil=True)
def _kept_local(pat, d, off, corner_cutting):
    """Bit mask over moves m of the neighbours kept at x (block centre) when reached by move d."""
    K = off.shape[0]
    # Dijkstra over the 27 block positions from the parent, never entering the centre (13)
    dist = np.full(27, _BIG)
    done = np.zeros(27, np.bool_)
    px, py, pz = -off[d, 0], -off[d, 1], -off[d, 2]
    dist[_bpos(px, py, pz)] = 0.0
    for _ in range(27):
        best = -1
        bd = _BIG
        for q in range(27):
            if not done[q] and dist[q] < bd:
                bd = dist[q]
                best = q
        if best < 0:
            break
        done[best] = True
        ax = best // 9 - 1
        ay = (best // 3) % 3 - 1
        az = best % 3 - 1
        for m in range(K):
            if not _move_ok_in_block(pat, ax, ay, az, off[m, 0], off[m, 1], off[m, 2], corner_cutting):
                continue
            q = _bpos(ax + off[m, 0], ay + off[m, 1], az + off[m, 2])
            if q == 13:
                continue
            nd = bd + math.sqrt(float(off[m, 0] ** 2 + off[m, 1] ** 2 + off[m, 2] ** 2))
            if nd < dist[q]:
                dist[q] = nd
    straight = abs(off[d, 0]) + abs(off[d, 1]) + abs(off[d, 2]) == 1
    dlen = math.sqrt(float(off[d, 0] ** 2 + off[d, 1] ** 2 + off[d, 2] ** 2))
    kept = 0
    for m in range(K):
        if not _move_ok_in_block(pat, 0, 0, 0, off[m, 0], off[m, 1], off[m, 2], corner_cutting):
            continue
        q = _bpos(off[m, 0], off[m, 1], off[m, 2])
        if q == _bpos(px, py, pz):
            continue
        via = dlen + math.sqrt(float(off[m, 0] ** 2 + off[m, 1] ** 2 + off[m, 2] ** 2))
        if straight:
            pruned = dist[q] <= via + 1e-9
        else:
            pruned = dist[q] < via - 1e-9
        if not pruned:
            kept |= 1 << m
    return kept


@njit(cache=True, nogil=True)
def _kept(occ, i, j, k, d, off, natural, memo, corner_cutting, K):
    pat = _pattern(occ, i, j, k)
    if pat == natural[K]:  # an empty block (in 2-D: the out-of-plane positions are "outside")
        return natural[d], False
    key = pat * (K + 1) + d
    slot = (key * 0x9E3779B97F4A7C15) >> 48 & (memo.shape[0] - 1)  # direct-mapped cache
    if memo[slot, 0] == key:
        kept = memo[slot, 1]
    else:
        kept = _kept_local(pat, d, off, corner_cutting)
        memo[slot, 0] = key
        memo[slot, 1] = kept
    return kept, (kept & ~natural[d]) != 0


@njit(cache=True, nogil=True)
def _jump_straight(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K):
    """Steps along straight move m to the next jump point; (-1, 0) when there is none."""
    n = 0
    nx, ny, nz = occ.shape
    if nz == 1 and not cc:
        # 2-D without corner cutting the general rule reduces to: x (reached from p) has a
        # forced neighbour on a side where the cell beside p is blocked and the cell beside x
        # is free (tested against the general rule through the Dijkstra oracle)
        dx = off[m, 0]
        dy = off[m, 1]
        px = abs(dy)
        py = abs(dx)
        while True:
            i2 = i + dx
            j2 = j + dy
            if i2 < 0 or j2 < 0 or i2 >= nx or j2 >= ny or occ[i2, j2, 0]:
                return -1, 0, 0, 0
            n += 1
            if i2 == t[0] and j2 == t[1]:
                return n, i2, j2, 0
            for sgn in (-1, 1):
                si = i + sgn * px
                sj = j + sgn * py
                xi = i2 + sgn * px
                xj = j2 + sgn * py
                p_blocked = si < 0 or sj < 0 or si >= nx or sj >= ny or occ[si, sj, 0]
                x_free = 0 <= xi < nx and 0 <= xj < ny and not occ[xi, xj, 0]
                if p_blocked and x_free:
                    return n, i2, j2, 0
            i = i2
            j = j2
    while True:
        if not move_free(occ, i, j, k, m, guards, gstart):
            return -1, 0, 0, 0
        i += off[m, 0]
        j += off[m, 1]
        k += off[m, 2]
        n += 1
        if i == t[0] and j == t[1] and k == t[2]:
            return n, i, j, k
        _, forced = _kept(occ, i, j, k, m, off, natural, memo, cc, K)
        if forced:
            return n, i, j, k


@njit(cache=True, nogil=True)
def _jump_diag2(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K, subs):
    n = 0
    flat = occ.shape[2] == 1
    while True:
        if not move_free(occ, i, j, k, m, guards, gstart):
            return -1, 0, 0, 0
        i += off[m, 0]
        j += off[m, 1]
        k += off[m, 2]
        n += 1
        if i == t[0] and j == t[1] and k == t[2]:
            return n, i, j, k
        # in 2-D without corner cutting a diagonal move never has a forced neighbour (the
        # cells beside it are free, or the move would be illegal)
        if not (flat and not cc):
            _, forced = _kept(occ, i, j, k, m, off, natural, memo, cc, K)
            if forced:
                return n, i, j, k
        for q in range(subs.shape[1]):
            s = subs[m, q]
            if s < 0:
                break
            r = _jump_straight(occ, i, j, k, s, t, off, guards, gstart, natural, memo, cc, K)
            if r[0] > 0:
                return n, i, j, k


@njit(cache=True, nogil=True)
def _jump(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K, subs, order):
    # the 3-D diagonal repeats _jump_diag2's walk with a wider choice of sub-jumps: the jump is
    # recursive by nature, and one kernel per order keeps numba from compiling self-recursion
    if order[m] == 1:
        return _jump_straight(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K)
    if order[m] == 2:
        return _jump_diag2(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K, subs)
    n = 0
    while True:
        if not move_free(occ, i, j, k, m, guards, gstart):
            return -1, 0, 0, 0
        i += off[m, 0]
        j += off[m, 1]
        k += off[m, 2]
        n += 1
        if i == t[0] and j == t[1] and k == t[2]:
            return n, i, j, k
        _, forced = _kept(occ, i, j, k, m, off, natural, memo, cc, K)
        if forced:
            return n, i, j, k
        for q in range(subs.shape[1]):
            s = subs[m, q]
            if s < 0:
                break
            if order[s] == 1:
                r = _jump_straight(occ, i, j, k, s, t, off, guards, gstart, natural, memo, cc, K)
            else:
                r = _jump_diag2(occ, i, j, k, s, t, off, guards, gstart, natural, memo, cc, K, subs)
            if r[0] > 0:
                return n, i, j, k


@njit(cache=True, nogil=True)
def _jps(occ, s, t, off, cost, guards, gstart, natural, subs, order, turn, h_weight, cc):
    nx, ny, nz = occ.shape
    K = off.shape[0]
    N = nx * ny * nz
    memo = np.full((1 << 14, 2), -1, np.int64)  # (key, kept) per slot
    g_best = np.full(N, np.inf)
    parent = np.full(N, -1, np.int64)
    dir_in = np.full(N, K, np.int16)
    closed = np.zeros(N, np.bool_)
    H = np.empty((4096, 2))  # the heap rows (key, node), see search.heap
    hw = h_weight * (1.0 + TIE)
    start = (s[0] * ny + s[1]) * nz + s[2]
    goal = (t[0] * ny + t[1]) * nz + t[2]
    g_best[start] = 0.0
    size = heap_push(H, 0, hw * _octile(s[0], s[1], s[2], t[0], t[1], t[2]), start)
    all_moves = (1 << K) - 1
    expanded = 0
    while size > 0:
        n, size = heap_pop(H, size)
        if closed[n]:
            continue
        closed[n] = True
        g = g_best[n]
        expanded += 1
        if n == goal:
            break
        k = n % nz
        j = (n // nz) % ny
        i = n // (nz * ny)
        a = dir_in[n]
        if a == K:
            kept = all_moves
        else:
            kept, _ = _kept(occ, i, j, k, a, off, natural, memo, cc, K)
        for m in range(K):
            if not (kept >> m) & 1:
                continue
            steps, i2, j2, k2 = _jump(occ, i, j, k, m, t, off, guards, gstart, natural, memo, cc, K, subs, order)
            if steps < 0:
                continue
            n2 = (i2 * ny + j2) * nz + k2
            if closed[n2]:
                continue
            g2 = g + steps * cost[m] + turn[a, m]
            if g2 < g_best[n2]:
                g_best[n2] = g2
                parent[n2] = n
                dir_in[n2] = m
                if size == H.shape[0]:
                    H = heap_grow(H, size)
                size = heap_push(H, size, g2 + hw * _octile(i2, j2, k2, t[0], t[1], t[2]), n2)
    if not closed[goal]:
        return np.empty((0, 3), np.int64), np.inf, expanded
    # unroll the straight runs between jump points
    count = 1
    n = goal
    while n != start:
        p = parent[n]
        di = abs(n // (nz * ny) - p // (nz * ny))
        dj = abs((n // nz) % ny - (p // nz) % ny)
        dk = abs(n % nz - p % nz)
        count += max(di, max(dj, dk))
        n = p
    cells = np.empty((count, 3), np.int64)
    q = count - 1
    n = goal
    while True:
        ci = n // (nz * ny)
        cj = (n // nz) % ny
        ck = n % nz
        cells[q, 0] = ci
        cells[q, 1] = cj
        cells[q, 2] = ck
        if n == start:
            break
        p = parent[n]
        m = dir_in[n]
        steps = max(abs(ci - p // (nz * ny)), max(abs(cj - (p // nz) % ny), abs(ck - p % nz)))
        for r in range(1, steps):
            q -= 1
            cells[q, 0] = ci - r * off[m, 0]
            cells[q, 1] = cj - r * off[m, 1]
            cells[q, 2] = ck - r * off[m, 2]
        q -= 1
        n = p
    return cells, g_best[goal], expanded


def _tables(moves, corner_cutting, is_2d):
    """natural (K + 1,) masks (free-space kept sets), subs (K, K) natural sub-moves (-1 padded),
    order (K,) number of axes each move changes."""
    off = moves.offsets
    K = len(off)
    base = _OUT_OF_PLANE if is_2d else 0
    # natural[K] holds the empty block's pattern
    natural = np.array([_kept_local(base, d, off, corner_cutting) for d in range(K)] + [base], np.int64)
    order = np.count_nonzero(off, axis=1).astype(np.int64)
    subs = np.full((K, K), -1, np.int64)
    for d in range(K):
        cand = [m for m in range(K) if (natural[d] >> m) & 1 and m != d and order[m] < order[d]]
        cand.sort(key=lambda m: order[m])
        subs[d, : len(cand)] = cand
    return natural, subs, order


_TABLES: dict = {}


def jps_cells(occ, start_cell, goal_cell, moves, turn=None, allowed_z=None, h_weight: float = 1.0,
              corner_cutting: bool = False):
    """Cell path (M, 3) int (every cell, the jumps unrolled), its cost in cells (length plus
    turn penalties at the jump points) and the number of expanded jump points.

    moves: the full lattice (:func:`search.moves.move_set` with all axes, no climb bound, the
    same ``corner_cutting``);
    turn: (K + 1, K) penalties or None; allowed_z: (nz,) bool, levels outside are treated as
    blocked.
    """
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    is_2d = occ.shape[2] == 1
    K = len(moves)
    if not moves.lattice or K != (8 if is_2d else 26):
        raise InputError("jps", "needs the full lattice (8-connected in 2-D, 26-connected in 3-D)")
    cc = bool(corner_cutting)
    key = (cc, moves.offsets.tobytes())  # the tables are indexed by move position
    if key not in _TABLES:
        _TABLES[key] = _tables(moves, cc, is_2d)
    natural, subs, order = _TABLES[key]
    if allowed_z is not None and not np.all(allowed_z):
        occ = occ | ~np.asarray(allowed_z, bool)[None, None, :]
    turn = np.zeros((K + 1, K)) if turn is None else np.ascontiguousarray(turn, np.float64)
    cells, cost, expanded = _jps(
        occ, np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64), moves.offsets, moves.cost,
        moves.guards, moves.guard_start, natural, subs, order, turn, float(h_weight), cc,
    )
    return cells, float(cost), int(expanded)
