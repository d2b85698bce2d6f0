"""Grid transforms the potential field reads: the exact Euclidean feature transform (each
cell's nearest obstacle cell) and the box mean of a grid (the local obstacle density, Eq. 29).

Both are compiled here rather than taken from ``scipy.ndimage``: importing scipy.ndimage costs
the command line 0.15-0.17 s at every start (it builds its array-API wrappers from every
function's docstring), more than the field itself takes, and these are the only two of its
functions a plan uses. Each gives scipy's result bit for bit (the tests compare them with
``distance_transform_edt(..., return_indices=True)`` and ``uniform_filter(..., mode="constant")``
on random grids): the same algorithm (Maurer, Qi and Raghavan, "A linear time algorithm for
computing exact Euclidean distance transforms of binary images in arbitrary dimensions", IEEE
PAMI 25, 2003: one pass per axis, each line's lower envelope of the features found so far),
the same order of axes and the same tie-breaking, so the field's nearest obstacle, and with it
every path, is the one it was.
"""

from __future__ import annotations

import numpy as np

from constraints.jit import lazy_kernel

__all__ = ["feature_transform", "box_mean"]


def feature_transform(free) -> np.ndarray:
    """(3, nx, ny, nz) int32: for each cell of the grid ``free`` (nx, ny, nz) bool, the cell
    index of its nearest cell that is not free (Euclidean, in cells); a non-free cell is its
    own. What ``scipy.ndimage.distance_transform_edt(free, return_indices=True)[1]`` gives,
    ties included. Without any non-free cell, component 0 is -1 everywhere (no feature)."""
    free = np.ascontiguousarray(free, dtype=np.bool_)
    if free.ndim != 3:
        raise ValueError(f"feature_transform: expected a 3-D grid, got shape {free.shape}")
    ft = np.zeros((3,) + free.shape, np.int32)
    if free.size:
        _ft_kernel()(free, ft)
    return ft


def box_mean(a, sizes) -> np.ndarray:
    """The mean of a (nx, ny, nz) float32 over a box of ``sizes`` (3,) odd cells centred on each
    cell, cells outside the grid counted as 0: ``scipy.ndimage.uniform_filter(a, size=sizes,
    mode="constant", cval=0.0)`` for a float32 array, bit for bit (one running sum per axis in
    double precision, each pass stored as float32, the axes of size 1 skipped)."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    sizes = np.asarray(sizes, np.int64).reshape(-1)
    if a.ndim != 3 or sizes.shape != (3,) or (sizes < 1).any():
        raise ValueError(f"box_mean: expected a 3-D array and three sizes >= 1, got {a.shape} and {sizes.tolist()}")
    out = a.copy()
    if a.size == 0:
        return out
    for axis in range(3):
        if sizes[axis] > 1:
            nxt = np.empty_like(out)
            _mean_kernel()(out, int(axis), int(sizes[axis]), nxt)
            out = nxt
    return out


# ---- compiled ------------------------------------------------------------------------------


def _element(d, ii, coor):
    """The (i, j, k) of position ii along axis d of the line through coor."""
    i = ii if d == 0 else coor[0]
    j = ii if d == 1 else coor[1]
    k = ii if d == 2 else coor[2]
    return i, j, k


def _voronoi_line(ft, d, coor, n, f, g):
    """One line along axis d (through coor, the other two coordinates): each cell takes the
    nearest of the features its cells hold so far (f (n, 3) their copy, g (n,) the envelope)."""
    for ii in range(n):
        i, j, k = _element(d, ii, coor)
        for jj in range(3):
            f[ii, jj] = ft[jj, i, j, k]
    top = -1
    for ii in range(n):
        if f[ii, 0] < 0:
            continue
        fd = float(f[ii, d])
        w_r = 0.0
        for jj in range(3):
            if jj != d:
                tw = float(f[ii, jj] - coor[jj])
                w_r += tw * tw
        # drop the envelope's last feature while the new one and the one before it hide it
        while top >= 1:
            i1 = g[top]
            i2 = g[top - 1]
            f1 = float(f[i1, d])
            a = f1 - float(f[i2, d])
            b = fd - f1
            c = a + b
            u_r = 0.0
            v_r = 0.0
            for jj in range(3):
                if jj != d:
                    tu = float(f[i2, jj] - coor[jj])
                    tv = float(f[i1, jj] - coor[jj])
                    u_r += tu * tu
                    v_r += tv * tv
            if c * v_r - b * u_r - a * w_r - a * b * c <= 0.0:
                break
            top -= 1
        top += 1
        g[top] = ii
    if top < 0:
        return
    m = 0
    for ii in range(n):  # each cell's nearest on the envelope: the first of equal distances
        delta1 = 0.0
        for jj in range(3):
            t = float(f[g[m], jj] - (ii if jj == d else coor[jj]))
            delta1 += t * t
        while m < top:
            delta2 = 0.0
            for jj in range(3):
                t = float(f[g[m + 1], jj] - (ii if jj == d else coor[jj]))
                delta2 += t * t
            if delta1 <= delta2:
                break
            delta1 = delta2
            m += 1
        i, j, k = _element(d, ii, coor)
        for jj in range(3):
            ft[jj, i, j, k] = f[g[m], jj]


def _feature_transform(free, ft):
    """ft (3, nx, ny, nz) int32 (zeros in) <- the feature transform of free: the obstacle cells
    as features, then one pass per axis, axis 0 first, each line on its own."""
    nx, ny, nz = free.shape
    shape = (nx, ny, nz)
    longest = max(nx, max(ny, nz))
    f = np.empty((longest, 3), np.int64)
    g = np.empty(longest, np.int64)
    coor = np.zeros(3, np.int64)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if free[i, j, k]:
                    ft[0, i, j, k] = -1
                else:
                    ft[0, i, j, k] = i
                    ft[1, i, j, k] = j
                    ft[2, i, j, k] = k
    for d in range(3):
        a1 = 1 if d == 0 else 0
        a2 = 1 if d == 2 else 2
        for u in range(shape[a1]):
            for v in range(shape[a2]):
                coor[a1] = u
                coor[a2] = v
                coor[d] = 0
                _voronoi_line(ft, d, coor, shape[d], f, g)


def _running_mean(a, axis, size, out):
    """out <- the mean of a (nx, ny, nz) float32 over ``size`` cells along axis, 0 beyond the
    ends (a running sum over a padded double line, as ``uniform_filter1d`` takes it)."""
    nx, ny, nz = a.shape
    shape = (nx, ny, nz)
    n = shape[axis]
    before = size // 2
    after = size - before - 1
    line = np.zeros(n + before + after)
    a1 = 1 if axis == 0 else 0
    a2 = 1 if axis == 2 else 2
    coor = np.zeros(3, np.int64)
    for u in range(shape[a1]):
        for v in range(shape[a2]):
            coor[a1] = u
            coor[a2] = v
            for ii in range(n):
                i, j, k = _element(axis, ii, coor)
                line[before + ii] = a[i, j, k]
            total = 0.0
            for q in range(size):
                total += line[q]
            i, j, k = _element(axis, 0, coor)
            out[i, j, k] = total / size
            for ii in range(1, n):
                total += line[ii + size - 1] - line[ii - 1]
                i, j, k = _element(axis, ii, coor)
                out[i, j, k] = total / size


_ft_kernel = lazy_kernel(_feature_transform, helpers=(_element, _voronoi_line))
_mean_kernel = lazy_kernel(_running_mean, helpers=(_element,))
