"""Ant colony optimisation on the grid's move graph (the paper's ACO baseline; it gives no
parameters, so these are the textbook ones of Dorigo's Ant System): each ant walks from the
start cell by the lattice moves (8-connected in 2-D, 26 in 3-D, no corner cutting, the climb
bound's gentle moves in 3-D), never into a cell it has visited (from a dead end it steps back
along its own walk), choosing move m with
probability proportional to tau^alpha eta^beta, eta = 1 / (distance from the move's end to the
goal + 1) (the heuristic 1/distance); after each iteration every pheromone evaporates by rho
and each ant that reached the goal deposits q / (its path length) on its moves. Compiled by
numba, seeded.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from constraints.budget import check_memory, check_time

from .moves import move_free

__all__ = ["aco_cells"]


#: ant steps one compiled call may take at most (a few tens of ms): the clock is checked between
#: calls, so a time limit holds within a call even in one long iteration
ANT_STEPS_PER_CALL = 200_000


@njit(cache=True, nogil=True)
def _seed(seed):
    np.random.seed(seed)


@njit(cache=True, nogil=True)
def _aco_walks(occ, allowed_z, s, t, off, cost, guards, gstart, a0, a1, alpha, beta, max_steps,
               tau, stamp, walk_cells, walk_moves, walk_len, walk_n, reached, best, best_moves, weights, counters,
               best_len):
    """The walks of ants a0 .. a1 - 1 of an iteration (the state lives in the arrays; counters
    = [best_n, steps, walk id], best_len (1,)), so that the caller can check the time between
    groups of ants; :func:`_aco_deposit` ends the iteration."""
    nx, ny, nz = occ.shape
    K = off.shape[0]
    best_n, steps, sid = counters[0], counters[1], counters[2]
    goal_c = (t[0] * ny + t[1]) * nz + t[2]
    for a in range(a0, a1):
        sid += 1
        i, j, k = s[0], s[1], s[2]
        c = (i * ny + j) * nz + k
        stamp[c] = sid
        walk_cells[a, 0] = c
        n, length, ok = 0, 0.0, False
        while n < max_steps:
            total = 0.0
            for m in range(K):
                weights[m] = 0.0
                i2, j2, k2 = i + off[m, 0], j + off[m, 1], k + off[m, 2]
                if i2 < 0 or j2 < 0 or k2 < 0 or i2 >= nx or j2 >= ny or k2 >= nz or not allowed_z[k2]:
                    continue
                c2 = (i2 * ny + j2) * nz + k2
                if stamp[c2] == sid or not move_free(occ, i, j, k, m, guards, gstart):
                    continue
                d = math.sqrt((i2 - t[0]) ** 2 + (j2 - t[1]) ** 2 + (k2 - t[2]) ** 2)
                w = tau[c, m] ** alpha * (1.0 / (d + 1.0)) ** beta
                weights[m] = w
                total += w
            if total <= 0.0:  # a dead end: step back (its cells stay visited, so it is not re-entered)
                if n == 0:
                    break  # back at the start with nowhere to go: this ant fails
                n -= 1
                length -= cost[walk_moves[a, n]]
                c = walk_cells[a, n]
                k = c % nz
                j = (c // nz) % ny
                i = c // (nz * ny)
                steps += 1
                continue
            r = np.random.random() * total
            m = 0
            acc = weights[0]
            while acc < r and m < K - 1:
                m += 1
                acc += weights[m]
            while weights[m] == 0.0:  # rounding at the top end: the last move with weight
                m -= 1
            walk_moves[a, n] = m
            i, j, k = i + off[m, 0], j + off[m, 1], k + off[m, 2]
            c = (i * ny + j) * nz + k
            stamp[c] = sid
            n += 1
            walk_cells[a, n] = c
            length += cost[m]
            steps += 1
            if c == goal_c:
                ok = True
                break
        reached[a], walk_n[a], walk_len[a] = ok, n, length
        if ok and length < best_len[0]:
            best_len[0], best_n = length, n
            best[:n + 1] = walk_cells[a, :n + 1]
            best_moves[:n] = walk_moves[a, :n]
    counters[0], counters[1], counters[2] = best_n, steps, sid


@njit(cache=True, nogil=True)
def _aco_deposit(tau, ants, rho, q, elite, walk_cells, walk_moves, walk_len, walk_n, reached, best, best_moves,
                 counters, best_len):
    """The end of an iteration: every pheromone evaporates, each ant that reached the goal
    deposits on its moves, the elitist ant on the best walk so far."""
    best_n = counters[0]
    tau *= 1.0 - rho
    for a in range(ants):
        if reached[a]:
            for e in range(walk_n[a]):
                tau[walk_cells[a, e], walk_moves[a, e]] += q / walk_len[a]
    if best_len[0] < np.inf:  # the elitist ant (Dorigo's elitist Ant System): the best walk so far, again
        for e in range(best_n):
            tau[best[e], best_moves[e]] += elite * q / best_len[0]


def aco_cells(occ, start_cell, goal_cell, moves, allowed_z, *, ants, iterations, alpha, beta, rho, q, elite, max_steps,
              seed):
    """(cells (L, 3) of the best ant's walk, start and goal included, or empty; its length in
    cells; ant steps taken) on occ with the move set ``moves``."""
    occ = np.ascontiguousarray(occ)
    nz = occ.shape[2]
    allowed = np.ones(nz, np.bool_) if allowed_z is None else np.ascontiguousarray(allowed_z, np.bool_)
    n_cells, K, ants, max_steps = occ.size, len(moves.offsets), int(ants), int(max_steps)
    check_memory(8.0 * n_cells * (K + 1) + 16.0 * ants * (max_steps + 1), "the colony's pheromone and walks",
                 "planner")
    tau = np.ones((n_cells, K))
    stamp = np.zeros(n_cells, np.int64)  # the walk that last visited each cell
    walk_cells = np.empty((ants, max_steps + 1), np.int64)
    walk_moves = np.empty((ants, max_steps), np.int64)
    walk_len, walk_n, reached = np.zeros(ants), np.zeros(ants, np.int64), np.zeros(ants, np.bool_)
    best, best_moves = np.empty(max_steps + 1, np.int64), np.empty(max_steps, np.int64)
    weights, counters, best_len = np.empty(K), np.zeros(3, np.int64), np.full(1, np.inf)
    s, t = np.asarray(start_cell, np.int64), np.asarray(goal_cell, np.int64)
    _seed(int(seed))  # numba's own generator: the walks continue one stream, whatever the groups
    group = max(1, ANT_STEPS_PER_CALL // max_steps)
    for _ in range(int(iterations)):
        for a0 in range(0, ants, group):
            check_time()  # a time limit (or a signal) is honoured between groups of ants
            _aco_walks(occ, allowed, s, t, moves.offsets, moves.cost, moves.guards, moves.guard_start, a0,
                       min(ants, a0 + group), float(alpha), float(beta), max_steps, tau, stamp, walk_cells, walk_moves,
                       walk_len, walk_n, reached, best, best_moves, weights, counters, best_len)
        _aco_deposit(tau, ants, float(rho), float(q), float(elite), walk_cells, walk_moves, walk_len, walk_n, reached,
                     best, best_moves, counters, best_len)
    flat, length, steps = best[:counters[0] + 1], best_len[0], counters[1]
    if not np.isfinite(length):
        return np.empty((0, 3), np.int64), float("inf"), int(steps)
    ny, nz = occ.shape[1], occ.shape[2]
    cells = np.column_stack([flat // (ny * nz), (flat // nz) % ny, flat % nz]).astype(np.int64)
    return cells, float(length), int(steps)
