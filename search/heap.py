"""The open list of the grid searches: a 4-ary min-heap of (key, node) rows in one array, numba.

The callers allocate the (cap, 2) float64 array (``np.empty((4096, 2))``) in their own kernel;
one array keeps a row's key and node in the same cache line, and four children
per node halve the depth; together they made A* about twice as fast as three parallel arrays
with a binary heap (benchmarks/search.py, maze512). Ties are broken by the key itself: the
planners push ``g + h * (1 + TIE)``, which orders equal f towards smaller h (deeper nodes) and
shifts f by at most ``TIE * h`` (A* with unit costs pushes ``g + h * (1 - TIE)``: there nearly
every f ties, and the shallower node first reaches each cell by its shortest way, so fewer
cells are pushed twice). What that costs: the path found is at most a relative
``TIE`` (about 1e-9) longer than the optimum. On 2-D lattices it is exactly optimal as long as
paths are shorter than about 2e4 cells (two distinct lengths a + b sqrt 2 differ by at least
1 / (2 L)); in 3-D, lengths a + b sqrt 2 + c sqrt 3 can come closer than that, so only the
relative bound holds. Nodes are stored as float64, exact below 2**53.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["TIE", "heap_grow", "heap_push", "heap_pop"]

TIE = 2.0**-30


@njit(cache=True, nogil=True)
def heap_grow(H, size):
    """A heap array of twice the capacity holding the same rows."""
    H2 = np.empty((2 * H.shape[0], 2))
    H2[:size] = H[:size]
    return H2


@njit(cache=True, inline="always")
def heap_push(H, size, key, node):
    """Insert (key, node) into a heap with room for it (the caller grows it with
    :func:`heap_grow` when ``size == len(H)``: returning the array from here would cost a
    reference-count round trip per push); returns the new size."""
    i = size
    while i > 0:
        p = (i - 1) >> 2
        if H[p, 0] <= key:
            break
        H[i, 0] = H[p, 0]
        H[i, 1] = H[p, 1]
        i = p
    H[i, 0] = key
    H[i, 1] = node
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(H, size):
    """Remove the row with the least key; returns its node and the new size."""
    n = np.int64(H[0, 1])
    size -= 1
    if size > 0:
        lk = H[size, 0]
        ln = H[size, 1]
        i = 0
        while True:
            c0 = 4 * i + 1
            if c0 >= size:
                break
            best = c0
            bk = H[c0, 0]
            for c in range(c0 + 1, min(c0 + 4, size)):
                if H[c, 0] < bk:
                    best = c
                    bk = H[c, 0]
            if lk <= bk:
                break
            H[i, 0] = bk
            H[i, 1] = H[best, 1]
            i = best
        H[i, 0] = lk
        H[i, 1] = ln
    return n, size
