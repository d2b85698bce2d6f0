"""The grid's move graph as a scipy sparse matrix, and shortest lengths on it by Dijkstra.

This is the independent reference the planners are tested and benchmarked against: it is
built straight from the occupancy array with numpy and solved by scipy.sparse.csgraph, and
shares no code with them.
"""

import itertools

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra


__all__ = ["move_graph", "shortest_length", "turn_state_objective"]


def move_graph(occ: np.ndarray, corner_cutting: bool = False) -> sp.csr_matrix:
    """Sparse graph of the 8-connected (2-D, nz = 1) or 26-connected (3-D) moves between free
    cells; step costs 1, sqrt 2, sqrt 3 (in cells). Without corner cutting a diagonal move needs
    every cell of its bounding box free (the Moving AI rule)."""
    occ = np.asarray(occ, bool)
    if occ.ndim == 2:
        occ = occ[:, :, None]
    shape = occ.shape
    free = ~occ
    idx = np.arange(occ.size).reshape(shape)
    dims = 2 if shape[2] == 1 else 3
    rows, cols, cost = [], [], []
    for step in itertools.product((-1, 0, 1), repeat=dims):
        if not any(step):
            continue
        d = np.array(list(step) + [0] * (3 - dims))
        src = tuple(slice(max(0, -s), n - max(0, s)) for s, n in zip(d, shape))
        dst = tuple(slice(a.start + s, a.stop + s) for a, s in zip(src, d))
        ok = free[src] & free[dst]
        if not corner_cutting and np.count_nonzero(d) > 1:
            for sub in itertools.product(*[(0, s) if s else (0,) for s in d]):
                sub = np.array(sub)
                if not sub.any() or (sub == d).all():
                    continue
                mid = tuple(slice(a.start + s, a.stop + s) for a, s in zip(src, sub))
                ok &= free[mid]
        rows.append(idx[src][ok])
        cols.append(idx[dst][ok])
        cost.append(np.full(ok.sum(), np.sqrt(np.count_nonzero(d))))
    r = np.concatenate(rows)
    return sp.csr_matrix((np.concatenate(cost), (r, np.concatenate(cols))), shape=(occ.size, occ.size))


def shortest_length(occ, start_cell, goal_cell, corner_cutting: bool = False) -> float:
    """Optimal path length, in cells, between two cells (3,) or (2,) (inf when unreachable)."""
    occ = np.asarray(occ, bool)
    shape = occ.shape if occ.ndim == 3 else occ.shape + (1,)
    g = move_graph(occ, corner_cutting)
    s = np.ravel_multi_index(tuple(start_cell)[:2] + (tuple(start_cell)[2:] or (0,)), shape)
    t = np.ravel_multi_index(tuple(goal_cell)[:2] + (tuple(goal_cell)[2:] or (0,)), shape)
    return float(dijkstra(g, indices=s)[t])


def turn_state_objective(occ, start_cell, goal_cell, offsets, turn, allowed_z=None) -> float:
    """Least ``length + turn penalty`` (cells) from start to goal over (cell, incoming move)
    states, by scipy Dijkstra on an explicit state graph (small grids only: cells x K^2 edges).

    offsets: (K, 3) int moves; turn: (K + 1, K) penalty of move b after move a (row K: the start).
    A move needs every cell of its bounding box free (no corner cutting) and its destination on
    an allowed level (allowed_z (nz,) bool, default all).
    """
    occ = np.asarray(occ, bool)
    if occ.ndim == 2:
        occ = occ[:, :, None]
    shape = occ.shape
    nc = occ.size
    offsets = np.asarray(offsets, int)
    K = len(offsets)
    S = K + 1
    allowed = np.ones(shape[2], bool) if allowed_z is None else np.asarray(allowed_z, bool)
    free = ~occ & allowed[None, None, :]
    ii, jj, kk = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    src_all = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1)
    rows, cols, w = [], [], []
    for b, d in enumerate(offsets):
        dst = src_all + d
        inside = np.all((dst >= 0) & (dst < shape), axis=1)
        ok = inside & ~occ.ravel()
        ok[inside] &= free[tuple(dst[inside].T)]
        for sub in itertools.product(*[range(min(0, v), max(0, v) + 1) for v in d]):
            sub = np.array(sub)
            mid = src_all + sub
            inb = np.all((mid >= 0) & (mid < shape), axis=1)
            ok &= inb
            ok[ok] &= ~occ[tuple(mid[ok].T)]
        src = np.flatnonzero(ok)
        dstc = np.ravel_multi_index(tuple(dst[ok].T), shape)
        length = float(np.linalg.norm(d))
        for a in range(S):
            rows.append(src * S + a)
            cols.append(dstc * S + b)
            w.append(np.full(len(src), length + turn[a, b]))
    r = np.concatenate(rows)
    g = sp.csr_matrix((np.concatenate(w) + 1e-300, (r, np.concatenate(cols))), shape=(nc * S, nc * S))
    s = np.ravel_multi_index(tuple(start_cell), shape) * S + K
    t = np.ravel_multi_index(tuple(goal_cell), shape) * S
    dist = dijkstra(g, indices=s)
    return float(dist[t:t + S].min())
