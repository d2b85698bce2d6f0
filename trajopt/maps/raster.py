"""Occupied cells as obstacle boxes, and the world a map's cells make.

A grid map's real obstacles are its occupied cells. Kept as one box per cell, a 512 x 512 maze
would carry 10^5 boxes into every clearance check; :func:`cell_boxes` merges them into
rectangles (runs along x, then equal runs stacked along y, then equal rectangles along z),
which cover exactly the same cells.
"""

from __future__ import annotations

import numpy as np

from constraints import InputError
from search import OccupancyGrid
from search.grid import MAX_CELLS

from ..worlds import Domain, World

__all__ = ["cell_boxes", "world_from_cells", "MAX_MAP_CELLS"]

#: the most cells a map may have (a file that asks for more is refused before it is read)
MAX_MAP_CELLS = min(MAX_CELLS, 2**28)


def _runs(row) -> list:
    """[(start, stop), ...] of the True runs of a 1-D bool array."""
    d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def cell_boxes(occ: np.ndarray, resolution: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(K, 6) m boxes covering exactly the occupied cells of occ (nx, ny, nz)."""
    occ = np.asarray(occ, bool)
    r, o = float(resolution), np.asarray(origin, float)
    rects = []  # (x0, x1, y0, y1, z) in cells, merged along y
    for z in range(occ.shape[2]):
        open_runs: dict = {}  # (x0, x1) -> y0 of the rectangle still growing
        for y in range(occ.shape[1] + 1):
            runs = set(_runs(occ[:, y, z])) if y < occ.shape[1] else set()
            for run in list(open_runs):
                if run not in runs:
                    rects.append((run[0], run[1], open_runs.pop(run), y, z))
            for run in runs:
                open_runs.setdefault(run, y)
    # equal rectangles in consecutive layers become one box
    merged: dict = {}
    out = []
    for x0, x1, y0, y1, z in sorted(rects, key=lambda q: q[4]):
        key = (x0, x1, y0, y1)
        if key in merged and merged[key][1] == z:
            merged[key][1] = z + 1
        else:
            if key in merged:
                out.append((*key, *merged[key]))
            merged[key] = [z, z + 1]
    out.extend((*k, *v) for k, v in merged.items())
    b = np.array([[x0, y0, z0, x1, y1, z1] for x0, x1, y0, y1, z0, z1 in out], float).reshape(-1, 6)
    return b * r + np.concatenate([o, o])


def world_from_cells(occ: np.ndarray, resolution: float, origin, name: str, source: str, height: float | None = None,
                     points: dict | None = None) -> World:
    """The one-domain world of a map's occupied cells (nx, ny, nz): a 2-D map (nz = 1) is
    extruded to ``height`` m (None: one layer, a planar map)."""
    occ = np.asarray(occ, bool)
    r = float(resolution)
    origin = np.asarray(origin, float)
    if occ.shape[2] == 1 and height is not None:
        nz = int(round(height / r))
        if nz < 1 or abs(nz * r - height) > 1e-6 * max(1.0, height):
            raise InputError("height", f"= {height!r} m is not a whole multiple of the resolution {r:g} m", sep=" ")
        occ = np.repeat(occ, nz, axis=2)
    if occ.size > MAX_MAP_CELLS:
        raise InputError("resolution", f"the map has {occ.size:.3g} cells, more than {MAX_MAP_CELLS:.3g}")
    boxes = cell_boxes(occ, r, origin)
    size = np.array(occ.shape, float) * r
    if occ.shape[2] == 1:
        size = size[:2]
    grid = OccupancyGrid.from_boxes(size, r, boxes, origin)
    return World(name=name, domains=(Domain("world", grid),), points=dict(points or {}), source=source)
