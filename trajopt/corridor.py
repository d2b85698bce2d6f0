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

from constraints.errors import InfeasibleError, InputError
from search import plan

__all__ = ["Corridor", "build_corridor", "merge_knots", "repair_path"]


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


def build_corridor(grid, path, z_band=None, max_growth: float = 10.0) -> Corridor:
    """The corridor of a path (M, 3) metres on an inflated grid.

    z_band: (h_min, h_max) metres, the altitude band the boxes are clipped to (None: the grid);
    max_growth: how far (metres) a box may grow beyond its segment on each side. Raises
    InputError naming the segment when a segment is not in free space, or the point when a
    path on a 2-D map (one layer) changes altitude.
    """
    path = np.asarray(path, float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise InputError("path", f"expected (M >= 2, 3) points, got shape {path.shape}")
    if grid.is_2d:  # one layer: the flight keeps one altitude (the boxes are flat at it)
        off = np.flatnonzero(np.abs(path[:, 2] - path[0, 2]) > 1e-9)
        if len(off):
            raise InputError(("path", int(off[0])), f"a 2-D map has one altitude; z = {path[off[0], 2]:g} differs "
                                                    f"from the first point's {path[0, 2]:g}")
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
    from search.free_boxes import BLOCKED, FREE, free_boxes  # numba: compiled on first use

    inside = np.isfinite(path).all(axis=1)
    inside[inside] = grid.contains(path[inside])
    outside = np.flatnonzero(~inside)
    # the boxes of the segments before the first end outside the grid (that segment's error
    # comes after theirs, as the segments are taken in order)
    n_ok = len(path) if not len(outside) else max(int(outside[0]), 1)
    status, ends, ranges, failing = free_boxes(occ, np.ascontiguousarray(path[:n_ok]), grid.origin.astype(float),
                                               float(res), int(kz_lo), int(kz_hi), int(max_cells))
    if status == BLOCKED:
        raise InputError("path", f"segment {failing[0].tolist()} -> {failing[1].tolist()} is not in free space on the grid")
    if status != FREE:
        raise InputError("path", f"point {failing[0].tolist()} has no free cell around it")
    if len(outside):  # named as the grid names a segment's end (on a 2-D map at its layer's height)
        i = int(outside[0])
        end = path[i].copy()
        if grid.is_2d and np.isfinite(end[2]):
            end[2] = grid.origin[2] + 0.5 * res
        grid.world_to_cell(end, name=f"segment end {'p' if i == 0 else 'q'}")
    pts = np.vstack([path[:1], ends])
    lo = grid.origin + ranges[:, :, 0] * res
    hi = grid.origin + (ranges[:, :, 1] + 1) * res
    a, b = pts[:-1], pts[1:]
    if grid.is_2d:
        lo[:, 2] = hi[:, 2] = a[:, 2]  # a 2-D map: the flight stays on its layer
    elif z_band is not None:
        lo[:, 2] = np.maximum(lo[:, 2], np.minimum(np.minimum(z_band[0], a[:, 2]), b[:, 2]))
        hi[:, 2] = np.minimum(hi[:, 2], np.maximum(np.maximum(z_band[1], a[:, 2]), b[:, 2]))
    boxes = np.concatenate([lo, hi], axis=1)
    corridor = Corridor(pts, boxes.reshape(-1, 6))
    _verify(grid, corridor)
    return corridor


def merge_knots(corridor: Corridor) -> Corridor:
    """The corridor with each inner knot dropped that only splits it: where the chord from the
    knot before to the knot after lies in the box of one of the two segments (both its ends
    do: a box is convex), the two segments become one in that box (the larger, where both
    hold it), and the knots either side are tried again against the merged segment, until no
    knot's neighbours share one of its boxes. Every box is one of the corridor's, so free, and
    holds its segment; the first and last points stay. The corridor QP then has a piece fewer
    per knot dropped: the field's rounding cuts each warehouse corner into three short
    segments, whose boxes mostly hold their neighbours' chords (the delivery mission's
    warehouse flight 36 -> 18 pieces, its QP 14.3 -> 7.0 ms; the mission's QPs 51-57 -> 43-44
    ms a plan)."""
    w = corridor.waypoints.tolist()
    b = corridor.boxes.tolist()
    tol = 1e-9

    def holds(box, p):
        return (box[0] - tol <= p[0] <= box[3] + tol and box[1] - tol <= p[1] <= box[4] + tol
                and box[2] - tol <= p[2] <= box[5] + tol)

    def volume(box):
        return (box[3] - box[0]) * (box[4] - box[1]) * (box[5] - box[2])

    j = 1
    while j < len(w) - 1:
        a, c = w[j - 1], w[j + 1]
        around = [k for k in (j - 1, j) if holds(b[k], a) and holds(b[k], c)]
        if around:
            k = max(around, key=lambda k: volume(b[k]))  # the first of equal ones
            b[j - 1] = b[k]
            del w[j], b[j]
            j = max(1, j - 1)  # the knot before now borders the merged segment
        else:
            j += 1
    if len(w) == len(corridor.waypoints):
        return corridor
    return Corridor(np.array(w, float), np.array(b, float).reshape(-1, 6))


def _verify(grid, corridor):
    """Every box holds its segment and covers only free cells (the guarantee, checked)."""
    res, boxes, w = grid.resolution, corridor.boxes, corridor.waypoints
    tol = 1e-9
    for ends in (w[:-1], w[1:]):
        inside = np.all((ends >= boxes[:, :3] - tol) & (ends <= boxes[:, 3:] + tol), axis=1)
        if not inside.all():
            raise AssertionError(f"corridor box {int(np.flatnonzero(~inside)[0])} does not contain its segment")
    # the cells each box covers, all boxes at once (inclusive index ranges)
    top = np.array(grid.shape) - 1
    lo = np.floor((boxes[:, :3] - grid.origin) / res + 1e-9).astype(np.int64)
    hi = np.ceil((boxes[:, 3:] - grid.origin) / res - 1e-9).astype(np.int64) - 1
    hi = np.clip(np.maximum(hi, lo), 0, top)
    lo = np.clip(lo, 0, top)
    covered = grid.occupied_in(lo, hi + 1)
    if covered.any():
        raise AssertionError(f"corridor box {int(np.flatnonzero(covered)[0])} covers an occupied cell")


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


def _nearest_free_point(grid, p):
    """The point of a free cell nearest p (cells searched in growing shells; the point kept
    inside its cell, not on a face), or None."""
    c = grid.world_to_cell(p)
    occ = grid.occupied
    r = grid.resolution
    # the point's own layer first: a move up or down would make its segments climb
    for k in [(kk, 0) for kk in range(1, 6)] + [(kk, kk) for kk in range(1, 6)]:
        k, kz = k
        lo = np.maximum(c - [k, k, kz], 0)
        hi = np.minimum(c + [k + 1, k + 1, kz + 1], occ.shape)
        sub = np.argwhere(~occ[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]) + lo
        if len(sub):
            cell_lo = grid.origin + sub * r
            q = np.clip(p, cell_lo + 1e-3 * r, cell_lo + r - 1e-3 * r)
            return q[int(np.argmin(np.linalg.norm(q - p, axis=1)))]
    return None


def _segment_clearance(obstacles, a, b, step: float) -> tuple[float, np.ndarray]:
    """(the least distance m from the segment a-b to the obstacles, where), on samples at most
    ``step`` m apart."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
    q = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    d = obstacles.distance(q)
    i = int(np.argmin(d))
    return float(d[i]), q[i]


def _detour(grid, a, b, gamma_max):
    """A free path a -> b on the grid: on the layer at their height when both are at one (a
    detour at cell-centre heights would climb), else in 3-D; simplified by the RDP."""
    from search.rdp import simplify  # numba: compiled on first use

    if not grid.is_2d and abs(a[2] - b[2]) < 0.01 * grid.resolution:
        z = 0.5 * (a[2] + b[2])
        flat = grid.layer(z)
        p = plan(flat, a, b, "astar").path
        p = np.column_stack([p[:, :2], np.linspace(a[2], b[2], len(p))])
        return simplify(flat, p, 1.0, None)
    return simplify(grid, plan(grid, a, b, "astar").path, 1.0, gamma_max)


def repair_path(grid, path, obstacles, clearance: float, gamma_max: float | None = None) -> np.ndarray:
    """A path (M, 3) m from another planner made fit for :func:`build_corridor` on ``grid`` (the
    world's grid inflated by ``clearance``): a point in an inflated cell moves to the nearest
    free cell's nearest point, and a segment without line of sight on the grid is replaced by a search
    between its ends (A* on the grid, simplified by the collision-aware RDP), when the point or
    segment keeps ``clearance`` m from the real obstacles (``constraints.Obstacles``: what the
    other planner judged at its own resolution); when it does not, InfeasibleError names the
    point or segment and its clearance. Grids mark a cell blocked when the obstacle only clips
    its corner, so a path checked against the real geometry can still cross blocked cells."""
    path = np.asarray(path, float).reshape(-1, 3)
    step = 0.25 * grid.resolution
    pts = []
    for i, p in enumerate(path):
        if grid.contains(p) and grid.is_free(p):
            pts.append(p)
            continue
        d = float(obstacles.distance(p[None])[0])
        moved = _nearest_free_point(grid, p) if grid.contains(p) else None
        if d < clearance - 1e-9 or moved is None:
            raise InfeasibleError(f"clearance: path[{i}] {p.round(3).tolist()} is {d:.2f} m from the nearest obstacle, "
                                  f"under the clearance {clearance:.2f} m (bounding sphere + safety distance)",
                                  failed=["clearance"])
        pts.append(moved)
    out = [pts[0]]
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        if grid.line_of_sight(a, b):
            out.append(b)
            continue
        d, where = _segment_clearance(obstacles, path[i], path[i + 1], step)
        if d < clearance - 1e-9:
            raise InfeasibleError(f"clearance: segment path[{i}] -> path[{i + 1}] comes {d:.2f} m from an obstacle at "
                                  f"{where.round(2).tolist()}, under the clearance {clearance:.2f} m",
                                  failed=["clearance"])
        out.extend(_detour(grid, a, b, gamma_max)[1:])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(np.array(out), axis=0), axis=1) > 1e-9])
    return np.array(out)[keep]
