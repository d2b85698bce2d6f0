"""Safe corridors: one obstacle-free axis-aligned box per path segment (docs/design.md, step 3).

From a path whose segments have line of sight on the (inflated) grid, each segment gets a box
of free cells that contains it, grown face by face into the free space around it and clipped to
the altitude band. Consecutive boxes overlap (both contain their shared waypoint). A segment
whose cells' bounding box is not free (a long diagonal past a corner) is split at its middle
until every piece's box is free, so the returned path can have more points than the input.
Keeping every Bernstein control point of segment i inside box i keeps the whole trajectory
inside the free space: that is what turns "collision-free" into a guarantee.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from constraints.errors import InputError

__all__ = ["Corridor", "build_corridor"]


@dataclass(frozen=True)
class Corridor:
    """waypoints (N + 1, 3) metres, the path the boxes follow; boxes (N, 6) metres, (xmin,
    ymin, zmin, xmax, ymax, zmax), box i holding segment i."""

    waypoints: np.ndarray
    boxes: np.ndarray

    def contains(self, i: int, points, tol: float = 1e-9) -> np.ndarray:
        b = self.boxes[i]
        p = np.atleast_2d(points)
        return np.all((p >= b[:3] - tol) & (p <= b[3:] + tol), axis=1)


def _cell_range(grid, a, b):
    """Inclusive cell index ranges (3, 2) of the bounding box of the cells segment a-b meets."""
    cells = grid.segment_cells(a, b)
    return np.stack([cells.min(axis=0), cells.max(axis=0)], axis=1)


def _free(occ, r):
    return not occ[r[0, 0]:r[0, 1] + 1, r[1, 0]:r[1, 1] + 1, r[2, 0]:r[2, 1] + 1].any()


def _grow(occ, r, kz_lo, kz_hi, max_cells):
    """Grow the index box r (3, 2) one cell layer at a time on every face that stays free."""
    r = r.copy()
    shape = occ.shape
    limit_lo = r[:, 0] - max_cells
    limit_hi = r[:, 1] + max_cells
    grown = True
    while grown:
        grown = False
        for axis in range(3):
            for side in (0, 1):
                c = r[axis, side] + (1 if side else -1)
                lo_bound = kz_lo if axis == 2 else 0
                hi_bound = kz_hi if axis == 2 else shape[axis] - 1
                if c < lo_bound or c > hi_bound or c < limit_lo[axis] or c > limit_hi[axis]:
                    continue
                slab = r.copy()
                slab[axis] = (c, c)
                if _free(occ, slab):
                    r[axis, side] = c
                    grown = True
    return r


def build_corridor(grid, path, z_band=None, max_growth: float = 10.0) -> Corridor:
    """The corridor of a path (M, 3) metres on an inflated grid.

    z_band: (h_min, h_max) metres, the altitude band the boxes are clipped to (None: the grid);
    max_growth: how far (metres) a box may grow beyond its segment on each side. Raises
    ValueError naming the segment when a segment is not in free space.
    """
    path = np.asarray(path, float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise InputError("path", f"expected (M >= 2, 3) points, got shape {path.shape}")
    occ = grid.occupied
    res = grid.resolution
    max_cells = max(0, int(np.floor(max_growth / res)))
    nz = occ.shape[2]
    if z_band is None or grid.is_2d:
        kz_lo, kz_hi = 0, nz - 1
    else:
        z = grid.origin[2] + (np.arange(nz) + 0.5) * res
        inside = np.flatnonzero((z >= z_band[0] - 0.5 * res) & (z <= z_band[1] + 0.5 * res))
        kz_lo, kz_hi = (int(inside[0]), int(inside[-1])) if len(inside) else (0, -1)
    pts, boxes = [path[0]], []
    stack = [(path[i], path[i + 1]) for i in range(len(path) - 1)][::-1]
    while stack:
        a, b = stack.pop()
        if not grid.line_of_sight(a, b):
            raise InputError("path", f"segment {a.tolist()} -> {b.tolist()} is not in free space on the grid")
        r = _cell_range(grid, a, b)
        if not _free(occ, r):
            if np.linalg.norm(b - a) < 1e-9:
                raise InputError("path", f"point {a.tolist()} has no free cell around it")
            m = 0.5 * (a + b)
            stack.append((m, b))
            stack.append((a, m))
            continue
        r = _grow(occ, r, min(kz_lo, r[2, 0]), max(kz_hi, r[2, 1]), max_cells)
        lo = grid.origin + r[:, 0] * res
        hi = grid.origin + (r[:, 1] + 1) * res
        if grid.is_2d:
            lo[2] = hi[2] = a[2]  # a 2-D map: the flight stays on its layer
        elif z_band is not None:
            lo[2] = max(lo[2], min(z_band[0], a[2], b[2]))
            hi[2] = min(hi[2], max(z_band[1], a[2], b[2]))
        boxes.append(np.concatenate([lo, hi]))
        pts.append(b)
    corridor = Corridor(np.array(pts), np.array(boxes))
    _verify(grid, corridor)
    return corridor


def _verify(grid, corridor):
    """Every box holds its segment and covers only free cells (the guarantee, checked)."""
    res = grid.resolution
    for i, box in enumerate(corridor.boxes):
        a, b = corridor.waypoints[i], corridor.waypoints[i + 1]
        if not (corridor.contains(i, a)[0] and corridor.contains(i, b)[0]):
            raise AssertionError(f"corridor box {i} does not contain its segment")
        lo = np.floor((box[:3] - grid.origin) / res + 1e-9).astype(int)
        hi = np.ceil((box[3:] - grid.origin) / res - 1e-9).astype(int) - 1
        hi = np.maximum(hi, lo)
        lo = np.clip(lo, 0, np.array(grid.shape) - 1)
        hi = np.clip(hi, 0, np.array(grid.shape) - 1)
        if grid.occupied[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1].any():
            raise AssertionError(f"corridor box {i} covers an occupied cell")


def hull_inside(traj, boxes, z_band=None, tol: float = 1e-9) -> bool:
    """Every Bernstein control point of piece i inside box i (and the band): the whole curve
    then is (convex hull), an exact test, not a sampled one."""
    cps = traj.bernstein(0)
    if boxes is not None:
        b = np.asarray(boxes, float)
        if ((cps < b[:, None, :3] - tol) | (cps > b[:, None, 3:] + tol)).any():
            return False
    if z_band is not None:
        if (cps[:, :, 2] < z_band[0] - tol).any() or (cps[:, :, 2] > z_band[1] + tol).any():
            return False
    return True
