"""Occupancy grids: the map every planner searches (paper section 3.1).

Convention (docs/design.md): cell ``(i, j, k)`` is the cube
``origin + [i, i+1] x [j, j+1] x [k, k+1] * resolution`` with its centre at
``origin + (i + 0.5, j + 0.5, k + 0.5) * resolution``. ``nz == 1`` is a 2-D map: the z coordinate
of a query point is then ignored and cell centres sit at ``origin_z + 0.5 * resolution``.

A grid is immutable (its ``occupied`` array is read-only): planners read it, never change it.
Operations that change the map (``inflate``, ``layer``) return a new grid.
"""

from __future__ import annotations

import hashlib
import logging
import math
import threading
from collections import OrderedDict

import numpy as np

from constraints.budget import check_memory, check_time
from constraints.errors import InputError, check_numbers

from constraints.jit import lazy_kernel

from .boxes import as_boxes

__all__ = ["OccupancyGrid"]

log = logging.getLogger(__name__)

_SNAP = 1e-9  # cell units: box faces this close to a cell face are taken to lie on it


#: the most cells a grid built from boxes may have (1 byte each; inflation and the planners
#: keep a few more arrays of the same size)
MAX_CELLS = 2**31
#: the largest side of a world built from boxes (m): ten thousand kilometres
MAX_EXTENT_M = 1e7
#: what planning on a grid holds per cell (the grid, its inflated copy, the padded copy and the
#: searches' g, parent and closed arrays; measured 12-21 B on 0.8M-cell 3-D grids with A*,
#: Theta* and JPS): the memory cap is checked against this. Improved A*'s states (a cell per
#: incoming move, 16 B each) are checked on their own when it starts
BYTES_PER_CELL = 24


#: the most bytes of derived arrays (:meth:`OccupancyGrid.cached`) kept by grid content
#: across grids, the least recently used dropped first: a replan on the same map skips the
#: nearest-obstacle transform, the density filter and the padded and summed copies (17 ms
#: of the delivery mission's 0.24 s warm plan)
SHARED_BYTES = 64 * 2**20
_SHARED: OrderedDict = OrderedDict()  # (content key, key) -> array (or a tuple of arrays)
_SHARED_LOCK = threading.Lock()


def _nbytes(value) -> int:
    """The bytes of an array, or of the arrays in a tuple or list (the padded copy's three)."""
    if isinstance(value, (tuple, list)):
        return sum(_nbytes(v) for v in value)
    return int(getattr(value, "nbytes", 0))


def _shared(content: tuple, key, build):
    """The array build() makes for a grid of this content, built once while it is kept."""
    with _SHARED_LOCK:
        hit = _SHARED.get((content, key))
        if hit is not None:
            _SHARED.move_to_end((content, key))
            return hit
    value = build()
    if _nbytes(value) <= SHARED_BYTES:
        with _SHARED_LOCK:
            _SHARED[(content, key)] = value
            total = sum(_nbytes(v) for v in _SHARED.values())
            while total > SHARED_BYTES:
                _, old = _SHARED.popitem(last=False)
                total -= _nbytes(old)
    return value


_NUMBERS = (float, int, np.float64, np.float32, np.int64, np.int32)  # what a point's fast path takes
_EPS = float(np.finfo(float).eps)  # np.finfo per call: a third of a point's world_to_cell


def _snap_tol(abs_coord, resolution: float):
    """Face tolerance in cell units: 1e-9 plus the rounding error of coordinates this large."""
    return _SNAP + 8.0 * _EPS * np.abs(abs_coord) / resolution


def _vec3(value, name: str, *, allow2: bool = False, positive: bool = False) -> np.ndarray:
    check_numbers(value, name)
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(name, f"expected 3 numbers, got {value!r}") from None
    if allow2 and arr.shape == (2,):
        arr = np.append(arr, np.nan)
    if arr.shape != (3,):
        raise InputError(name, f"expected 3 numbers, got {np.asarray(value).tolist()!r}")
    finite = arr[~np.isnan(arr)] if allow2 else arr
    if not np.isfinite(finite).all():
        raise InputError(name, f"every value must be finite, got {arr.tolist()}")
    if positive and (finite <= 0).any():
        raise InputError(name, f"every value must be > 0, got {np.asarray(value).tolist()}")
    return arr


def _resolution(value) -> float:
    check_numbers(value, "resolution")
    try:
        r = float(value)
    except (TypeError, ValueError):
        raise InputError("resolution", f"expected a number > 0, got {value!r}") from None
    if not np.isfinite(r) or r <= 0:
        raise InputError("resolution", f"expected a number > 0, got {value!r}")
    return r


class OccupancyGrid:
    """A boolean occupancy grid with a resolution and an origin.

    Parameters
    ----------
    occupied : bool array (nx, ny, nz), or (nx, ny) for a 2-D map. True = obstacle.
    resolution : cell edge in metres (> 0).
    origin : world coordinates (3,) of the corner of cell (0, 0, 0), metres.
    """

    def __init__(self, occupied, resolution: float = 1.0, origin=(0.0, 0.0, 0.0)):
        if not isinstance(occupied, np.ndarray):
            occupied = np.asarray(occupied)
        if occupied.dtype != np.bool_:
            raise InputError("occupied", f"expected a boolean array, got dtype {occupied.dtype}")
        if occupied.ndim == 2:
            occupied = occupied[:, :, None]
        if occupied.ndim != 3:
            raise InputError("occupied", f"expected shape (nx, ny, nz) or (nx, ny), got {occupied.shape}")
        if min(occupied.shape) == 0:
            raise InputError("occupied", f"every dimension must be >= 1, got shape {occupied.shape}")
        check_memory(float(occupied.size) * BYTES_PER_CELL, f"a grid of {occupied.size:.3g} cells", "occupied")
        occ = np.array(occupied, dtype=np.bool_, order="C", copy=True)
        occ.flags.writeable = False
        self._occ = occ
        self._res = _resolution(resolution)
        self._origin = _vec3(origin, "origin")
        self._origin.flags.writeable = False
        self._boxes: np.ndarray | None = None
        self._inflation = 0.0
        self._cache: dict = {}
        self._content: tuple | None = None  # the key of its derived arrays by content

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_boxes(cls, size, resolution: float, boxes, origin=(0.0, 0.0, 0.0)) -> "OccupancyGrid":
        """Grid of ``size`` metres (3,) marking every cell whose interior a box overlaps.

        A box thinner than a cell still blocks it; a box that only touches a cell's face does
        not, so a zero-thickness box lying exactly on a cell face marks no cell (give walls a
        thickness; ``inflate`` with any radius > 0 still blocks the cells on both sides).
        ``size`` may have 2 entries for a 2-D map (one layer, ``resolution`` thick); on a
        one-layer map the boxes' z extent is ignored. Every
        box must lie inside the world ``[origin, origin + size]``. The grid keeps the boxes
        (``grid.boxes``) so that ``inflate`` can work from the exact geometry.
        """
        r = _resolution(resolution)
        size_arr = _vec3(size, "size", allow2=True, positive=True)
        if (size_arr[np.isfinite(size_arr)] > MAX_EXTENT_M).any():
            raise InputError("size", f"expected at most {MAX_EXTENT_M:g} m a side, got {size_arr.tolist()}")
        if np.isnan(size_arr[2]):
            size_arr[2] = r
        o = _vec3(origin, "origin")
        if (np.abs(o) >= 1e9).any():  # as the waypoints' coordinates
            raise InputError("origin", f"expected coordinates below 1e9 m, got {o.tolist()}")
        n_float = size_arr / r
        n = np.rint(n_float)
        bad = np.abs(n_float - n) > 1e-6 * np.maximum(1.0, n)
        if bad.any() or (n < 1).any():
            ax = int(np.flatnonzero(bad | (n < 1))[0])
            raise InputError(("size", ax), f"= {size_arr[ax]:g} is not a positive whole multiple of resolution {r:g}",
                             sep=" ")
        shape = tuple(int(v) for v in n)
        cells = float(np.prod(n))
        if cells > MAX_CELLS:
            raise InputError("resolution", f"{r:g} m over a world of {size_arr.tolist()} m makes {cells:.3g} cells, more "
                                           f"than {MAX_CELLS:.3g} (a bool each, and planners copy the grid); use a "
                                           "coarser resolution")
        check_memory(cells * BYTES_PER_CELL, f"a grid of {cells:.3g} cells ({r:g} m over {size_arr.tolist()} m)",
                     "resolution")
        two_d = shape[2] == 1  # one layer: a 2-D map, box z ignored (as everywhere for nz == 1)
        b = as_boxes(boxes)
        lo, hi = o, o + size_arr
        tol = 1e-9 * max(1.0, float(np.abs(hi).max()))
        blo, bhi = b[:, :3].copy(), b[:, 3:].copy()
        if two_d:  # a 2-D map ignores z
            blo[:, 2], bhi[:, 2] = lo[2], hi[2]
        outside = np.flatnonzero((blo < lo - tol).any(axis=1) | (bhi > hi + tol).any(axis=1))
        if len(outside):
            i = int(outside[0])
            raise InputError(
                ("boxes", i), f"= {b[i].tolist()} lies outside the world "
                f"[{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}] x [{lo[2]:g}, {hi[2]:g}]", sep=" "
            )
        occ = np.zeros(shape, dtype=np.bool_)
        for _, sl in cls._box_slices_all(b, o, r, shape, two_d):
            occ[sl] = True
        grid = cls(occ, r, o)
        grid._boxes = b.copy()
        grid._boxes.flags.writeable = False
        return grid

    @staticmethod
    def _box_ranges(boxes, origin, r, shape, two_d, pad: float = 0.0):
        """The cells whose open interior overlaps each box of boxes (K, 6) grown by ``pad``
        metres, for the boxes that cover a cell: (keep (K',) their indices into boxes, lo
        (K', 3), hi (K', 3) the cell index ranges lo <= i < hi).
        Cells i with i < hi and i + 1 > lo, i in [floor(lo), ceil(hi) - 1], faces snapped; a flat
        box inside a cell covers it, one lying on a face covers none. Computed for all boxes at
        once (a raster map's hundred thousand boxes took 16 us each one by one)."""
        boxes = np.asarray(boxes, float).reshape(-1, 6)
        lo = (boxes[:, :3] - pad - origin) / r
        hi = (boxes[:, 3:] + pad - origin) / r
        tol = _snap_tol(np.maximum(np.abs(boxes[:, :3]), np.abs(origin)) + pad, r)
        lo_s = np.where(np.abs(lo - np.rint(lo)) < tol, np.rint(lo), lo)
        hi_s = np.where(np.abs(hi - np.rint(hi)) < tol, np.rint(hi), hi)
        i0 = np.floor(lo_s).astype(np.int64)
        i1 = np.ceil(hi_s).astype(np.int64) - 1
        if two_d:
            i0[:, 2], i1[:, 2] = 0, 0
        i0 = np.maximum(i0, 0)
        i1 = np.minimum(i1, np.asarray(shape) - 1)
        keep = np.flatnonzero((i1 >= i0).all(axis=1))
        return keep, i0[keep], i1[keep] + 1

    @classmethod
    def _box_slices_all(cls, boxes, origin, r, shape, two_d, pad: float = 0.0):
        """:meth:`_box_ranges` as a list of (index into boxes, slices)."""
        keep, a, c = cls._box_ranges(boxes, origin, r, shape, two_d, pad)
        return [(int(k), (slice(x0, x1), slice(y0, y1), slice(z0, z1)))
                for k, (x0, y0, z0), (x1, y1, z1) in zip(keep.tolist(), a.tolist(), c.tolist())]

    # ------------------------------------------------------------------ properties
    @property
    def occupied(self) -> np.ndarray:
        """Read-only bool array (nx, ny, nz)."""
        return self._occ

    @property
    def resolution(self) -> float:
        return self._res

    @property
    def origin(self) -> np.ndarray:
        return self._origin

    @property
    def shape(self) -> tuple[int, int, int]:
        return self._occ.shape  # type: ignore[return-value]

    @property
    def is_2d(self) -> bool:
        return self._occ.shape[2] == 1

    @property
    def size(self) -> np.ndarray:
        """World extent in metres (3,)."""
        return np.asarray(self.shape, dtype=float) * self._res

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower corner, upper corner) of the world, metres."""
        return self._origin.copy(), self._origin + self.size

    @property
    def boxes(self) -> np.ndarray | None:
        """The obstacle boxes (K, 6) the grid was built from (not inflated), or None."""
        return self._boxes

    @property
    def inflation_radius(self) -> float:
        """Total radius the obstacles of this grid have been inflated by, metres."""
        return self._inflation

    @property
    def occupied_fraction(self) -> float:
        return float(self._occ.mean())

    def __repr__(self) -> str:
        nx, ny, nz = self.shape
        return (
            f"OccupancyGrid(shape=({nx}, {ny}, {nz}), resolution={self._res:g}, "
            f"origin={self._origin.tolist()}, occupied={self.occupied_fraction:.1%}"
            + (f", inflated by {self._inflation:g} m" if self._inflation else "")
            + ")"
        )

    # ------------------------------------------------------------------ coordinates
    def _points(self, points, name: str) -> tuple[np.ndarray, bool]:
        try:
            p = np.asarray(points, dtype=float)
        except (TypeError, ValueError):
            raise InputError(name, f"expected a point (x, y, z) or points (M, 3) of numbers, got {points!r}") from None
        single = p.ndim == 1
        p = np.atleast_2d(p)
        if p.ndim != 2 or p.shape[1] not in (2, 3):
            raise InputError(name, f"expected a point (3,) or points (M, 3), got shape {np.shape(points)}")
        if p.shape[1] == 2:
            if not self.is_2d:
                raise InputError(name, f"(x, y) points need a 2-D map; this grid has {self.shape[2]} layers, give (x, y, z)")
            p = np.column_stack([p, np.full(len(p), self._origin[2] + 0.5 * self._res)])
        if not np.isfinite(p).all():
            i = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
            raise InputError(name, f"{p[i].tolist()}: coordinates must be finite", sep=" ")
        if self.is_2d:
            p = p.copy()
            p[:, 2] = self._origin[2] + 0.5 * self._res
        return p, single

    def _fast_point(self, point):
        """A finite point (3,) (an array or a list or tuple of numbers) as three floats, z on the
        layer of a 2-D map; None for anything else, which the general path reads and names
        what is wrong. A query's points go this way: the general path's array checks were
        most of a search's fixed cost on the city (0.25 ms a point for its cell and line of
        sight), and its arithmetic is the same, element by element."""
        kind = type(point)
        if kind is np.ndarray:
            if point.shape != (3,) or point.dtype.kind not in "fiu":
                return None
            x, y, z = point.tolist()
        elif (kind is list or kind is tuple) and len(point) == 3:
            x, y, z = point
            if not (type(x) in _NUMBERS and type(y) in _NUMBERS and type(z) in _NUMBERS):
                return None
        else:
            return None
        x, y, z = float(x), float(y), float(z)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return None
        if self.is_2d:
            z = float(self._origin[2]) + 0.5 * self._res
        return x, y, z

    def _float_box(self) -> tuple:
        """(low corner, high corner, origin) as lists of floats: the world box widened by
        :meth:`contains`' tolerance, and the origin, kept (the grid is immutable)."""
        got = self.__dict__.get("_tol_floats")
        if got is None:
            lo, hi = self._tol_bounds()
            got = self.__dict__["_tol_floats"] = (lo.tolist(), hi.tolist(), self._origin.tolist())
        return got

    def _inside_fast(self, f) -> bool:
        """Whether three floats lie inside the closed world box (as :meth:`contains`)."""
        lo, hi, _ = self._float_box()
        return lo[0] <= f[0] <= hi[0] and lo[1] <= f[1] <= hi[1] and lo[2] <= f[2] <= hi[2]

    def _units_fast(self, f) -> list:
        """Cell units of three floats, as :meth:`to_units` computes them."""
        o, r = self._float_box()[2], self._res
        return [(f[0] - o[0]) / r, (f[1] - o[1]) / r, (f[2] - o[2]) / r]

    def to_units(self, points) -> np.ndarray:
        """Continuous cell coordinates ``(p - origin) / resolution``; (M, 3) or (3,)."""
        f = self._fast_point(points)
        if f is not None:
            return np.array(self._units_fast(f))
        p, single = self._points(points, "points")
        u = (p - self._origin) / self._res
        return u[0] if single else u

    def contains(self, points) -> np.ndarray | bool:
        """True for points inside the closed world box."""
        p, single = self._points(points, "points")
        lo, hi = self._tol_bounds()
        inside = ((p >= lo) & (p <= hi)).all(axis=1)
        return bool(inside[0]) if single else inside

    def _tol_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The world box widened by contains' tolerance, kept (a point's checks call it
        several times; the grid is immutable)."""
        got = self.__dict__.get("_tol_box")
        if got is None:
            lo, hi = self.bounds
            tol = 1e-9 * max(1.0, float(np.abs(hi).max()))
            got = self.__dict__["_tol_box"] = (lo - tol, hi + tol)
        return got

    def world_to_cell(self, points, name: str = "point") -> np.ndarray:
        """Index (3,) int, or (M, 3), of the cell containing each point.

        A point on a face between two cells belongs to the upper one; a point on the upper
        face of the world belongs to the last cell. Raises ``ValueError`` naming the point
        when it lies outside the world.
        """
        f = self._fast_point(points)
        if f is not None and self._inside_fast(f):
            o, r = self._float_box()[2], self._res
            idx = []
            for d in range(3):
                # the general path's arithmetic on one coordinate (_snap_tol, floor, clip)
                u = (f[d] - o[d]) / r
                k = math.floor(u + (_SNAP + 8.0 * _EPS * abs(max(abs(f[d]), abs(o[d]))) / r))
                idx.append(min(max(k, 0), self._occ.shape[d] - 1))
            return np.array(idx, np.int64)
        p, single = self._points(points, name)
        inside = self.contains(p)
        if not np.all(inside):
            i = int(np.flatnonzero(~np.atleast_1d(inside))[0])
            lo, hi = self.bounds
            label = (name,) if single else (name, i)
            given = np.atleast_2d(np.asarray(points, dtype=float))[i]  # as the caller wrote it
            raise InputError(
                label, f"{np.round(given, 6).tolist()} is outside the world "
                f"[{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}] x [{lo[2]:g}, {hi[2]:g}]", sep=" "
            )
        u = (p - self._origin) / self._res
        idx = np.floor(u + _snap_tol(np.maximum(np.abs(p), np.abs(self._origin)), self._res)).astype(np.int64)
        idx = np.minimum(np.maximum(idx, 0), np.subtract(self._occ.shape, 1))  # np.clip: its wrapper costs more here
        return idx[0] if single else idx

    def cell_to_world(self, cells) -> np.ndarray:
        """Centre (3,) or (M, 3) of cell index (3,) or (M, 3)."""
        c = np.asarray(cells)
        return self._origin + (c.astype(float) + 0.5) * self._res

    def is_free(self, points) -> np.ndarray | bool:
        """True where a point lies in the world and its cell is free.

        A point on a face belongs to the upper cell (``world_to_cell``), so a point on the face
        of an occupied cell can be "free" while any segment from it touches that cell: line
        of sight checks closed cubes.
        """
        p, single = self._points(points, "points")
        inside = np.atleast_1d(self.contains(p))
        free = np.zeros(len(p), dtype=bool)
        if inside.any():
            idx = self.world_to_cell(p[inside])
            free[inside] = ~self._occ[idx[:, 0], idx[:, 1], idx[:, 2]]
        return bool(free[0]) if single else free

    # ------------------------------------------------------------------ line of sight
    def _segment_units(self, p, q) -> tuple[np.ndarray, np.ndarray]:
        fp, fq = self._fast_point(p), self._fast_point(q)
        if fp is not None and fq is not None and self._inside_fast(fp) and self._inside_fast(fq):
            shape = self._occ.shape
            a = [min(max(u, 0.0), float(n)) for u, n in zip(self._units_fast(fp), shape)]
            b = [min(max(u, 0.0), float(n)) for u, n in zip(self._units_fast(fq), shape)]
            return np.array(a), np.array(b)
        ends = []
        for name, pt in (("p", p), ("q", q)):
            pt_arr, single = self._points(pt, f"segment end {name}")
            if not single:
                raise InputError(f"segment end {name}", f"expected one point (x, y, z), got shape {np.shape(pt)}")
            ends.append(pt_arr[0])
        if not self.contains(np.vstack(ends)).all():  # both at once; the error names the end outside
            for name, e in zip("pq", ends):
                self.world_to_cell(e, name=f"segment end {name}")
        # contains() admits rounding error outside the world: clip so the kernel sees every cell
        hi = np.asarray(self.shape, dtype=float)
        a = np.minimum(np.maximum((ends[0] - self._origin) / self._res, 0.0), hi)
        b = np.minimum(np.maximum((ends[1] - self._origin) / self._res, 0.0), hi)
        return a, b

    def line_of_sight(self, p, q) -> bool:
        """True when the segment p-q (world, metres) meets no occupied cell.

        Uses the 3-D supercover of the segment: every cell whose closed cube the segment meets
        is checked, so passing exactly through an edge or a corner checks all cells sharing it.
        Both ends must be inside the world (``ValueError`` otherwise).
        """
        from .line_of_sight import segment_blocked  # numba: imported on first use

        a, b = self._segment_units(p, q)
        return not segment_blocked(self._occ, a, b)

    def segment_cells(self, p, q, unique: bool = True) -> np.ndarray:
        """Every cell (K, 3) int the segment p-q meets (the supercover), sorted; unique=False:
        in the order met, a cell possibly more than once (cheaper, for bounds)."""
        from .line_of_sight import segment_cells_units

        a, b = self._segment_units(p, q)
        return segment_cells_units(self.shape, a, b, unique)

    # ------------------------------------------------------------------ map measures
    def _cell_box(self, p, q, name: str) -> tuple[slice, slice, slice]:
        c0 = self.world_to_cell(p, name=f"{name} start")
        c1 = self.world_to_cell(q, name=f"{name} goal")
        lo, hi = np.minimum(c0, c1), np.maximum(c0, c1)
        return tuple(slice(int(a), int(b) + 1) for a, b in zip(lo, hi))  # type: ignore[return-value]

    def coverage_ratio(self, p, q) -> float:
        """Obstacle coverage ratio P of the box of cells spanned by points p and q (Eq. 23).

        P = occupied cells / cells in the axis-aligned block whose opposite corners are the
        cells containing p and q (both included); in [0, 1]. On a 2-D map it is an area ratio,
        in 3-D a volume ratio.
        """
        return float(self._occ[self._cell_box(p, q, "coverage_ratio")].mean())

    def _window(self, radius) -> int:
        if isinstance(radius, bool) or not isinstance(radius, (int, float, np.integer, np.floating)) or not np.isfinite(radius) or radius <= 0:
            raise InputError("radius", f"expected a number > 0, got {radius!r}")
        return max(1, int(np.floor(radius / self._res + 0.5)))

    def __getstate__(self) -> dict:
        # a grid sent to another process goes without its derived arrays (several times its
        # own size): they are made there again, or found by content (:data:`SHARED_BYTES`)
        return {**self.__dict__, "_cache": {}}

    def __setstate__(self, state: dict):
        self.__dict__.update(state)
        self.__dict__.setdefault("_content", None)
        for arr in (self._occ, self._origin, self._boxes):  # read-only again (an unpickled array is writeable)
            if arr is not None:
                arr.flags.writeable = False

    def cached(self, key, build):
        """A derived array of this (immutable) grid, built by ``build()`` on first use and kept
        with the grid: planners share the padded copy, the nearest-obstacle map, densities.
        ``build`` must depend on nothing but the grid's cells, resolution and origin: the
        array is also kept by the grid's content (:data:`SHARED_BYTES`), so another grid with
        the same content (a replan on the same map, whose world and inflated grids are made
        anew) finds it built."""
        if key not in self._cache:
            self._cache[key] = _shared(self._content_key(), key, build)
        return self._cache[key]

    def _content_key(self) -> tuple:
        if self._content is None:  # 0.02-0.1 ms on the mission's 50 000-cell grids
            digest = hashlib.blake2b(np.packbits(self._occ).data, digest_size=16).digest()
            self._content = (self._occ.shape, self._res, tuple(self._origin.tolist()), digest)
        return self._content

    def _integral(self) -> np.ndarray:
        def build():
            s = np.zeros(tuple(n + 1 for n in self.shape), dtype=np.int64)
            s[1:, 1:, 1:] = self._occ.cumsum(0).cumsum(1).cumsum(2)
            return s

        return self.cached("integral", build)

    def local_density(self, points, radius: float) -> np.ndarray | float:
        """Local obstacle density rho around each point (Eq. 29).

        The local region is the block of cells within ``w = max(1, floor(radius / resolution
        + 0.5))`` cells of the point's cell along each axis (x and y only on a 2-D map),
        clipped to the grid; rho = occupied cells / cells of that region, in [0, 1].
        Returns (M,) for (M, 3) points, a float for one point.
        """
        w = self._window(radius)
        cells = np.atleast_2d(self.world_to_cell(points))
        n = np.asarray(self.shape)
        wz = 0 if self.is_2d else w
        lo = np.clip(cells - np.array([w, w, wz]), 0, n)
        hi = np.clip(cells + np.array([w, w, wz]) + 1, 0, n)
        rho = self.occupied_in(lo, hi) / np.prod(hi - lo, axis=1)
        return float(rho[0]) if np.ndim(points) == 1 else rho

    def occupied_in(self, lo, hi) -> np.ndarray:
        """The number of occupied cells (K,) int in each block of cells lo <= index < hi
        (lo, hi (K, 3) int, within [0, shape]), from the grid's summed-area table."""
        s = self._integral()
        x0, y0, z0 = np.asarray(lo, np.int64).T
        x1, y1, z1 = np.asarray(hi, np.int64).T
        return (s[x1, y1, z1] - s[x0, y1, z1] - s[x1, y0, z1] - s[x1, y1, z0]
                + s[x0, y0, z1] + s[x0, y1, z0] + s[x1, y0, z0] - s[x0, y0, z0])

    def clearance_map(self) -> np.ndarray:
        """Distance (nx, ny, nz), metres, from each cell centre to the nearest occupied cell centre.

        0 in occupied cells, ``inf`` everywhere when nothing is occupied. Computed once with
        ``scipy.ndimage.distance_transform_edt``. The distance to the obstacle *surface* is
        smaller by at most half a cell diagonal.
        """
        def build():
            from scipy.ndimage import distance_transform_edt

            if not self._occ.any():
                return np.full(self.shape, np.inf)
            dist = distance_transform_edt(~self._occ, sampling=self._res)
            dist.flags.writeable = False
            return dist

        return self.cached("clearance", build)

    def clearance(self, points) -> np.ndarray | float:
        """``clearance_map()`` at the cells containing the points: (M,) or a float."""
        cells = np.atleast_2d(self.world_to_cell(points))
        vals = self.clearance_map()[cells[:, 0], cells[:, 1], cells[:, 2]]
        return float(vals[0]) if np.ndim(points) == 1 else vals

    # ------------------------------------------------------------------ derived grids
    def inflate(self, radius: float) -> "OccupancyGrid":
        """A new grid in which every cell that comes closer than ``radius`` metres to an
        obstacle is occupied (the UAV half-size plus the safety distance).

        A cell is blocked when the Euclidean distance between the cell (as a cube) and the
        obstacle geometry is below ``radius``: so every point of every free cell keeps at least
        ``radius`` from every obstacle, and a path through free cells keeps it too. The
        geometry is the grid's boxes when it was built from boxes (exact and less
        conservative on coarse grids), else its occupied cells.
        """
        try:
            radius = float(radius)
        except (TypeError, ValueError):
            raise InputError("radius", f"expected a number >= 0, got {radius!r}") from None
        if not np.isfinite(radius) or radius < 0:
            raise InputError("radius", f"expected a number >= 0, got {radius!r}")
        if radius == 0:
            return self
        if self._boxes is not None:
            occ = self._inflate_boxes(radius)
        else:
            occ = self._inflate_cells(radius)
        grid = OccupancyGrid(occ, self._res, self._origin)
        grid._boxes = self._boxes
        grid._inflation = self._inflation + radius
        log.debug("inflated by %.3f m: %.1f%% -> %.1f%% occupied", radius,
                  100 * self.occupied_fraction, 100 * grid.occupied_fraction)
        return grid

    def _inflate_cells(self, radius: float) -> np.ndarray:
        from scipy.ndimage import binary_dilation, distance_transform_edt

        if not self._occ.any():
            return self._occ.copy()
        # dist(cell c, cell o) = r * ||max(|c - o| - 1, 0)||, which is the centre distance
        # from c to the one-cell dilation of the obstacles: so dilate once, then EDT.
        if self.is_2d:
            grown = binary_dilation(self._occ[:, :, 0], structure=np.ones((3, 3), bool))[:, :, None]
        else:
            grown = binary_dilation(self._occ, structure=np.ones((3, 3, 3), bool))
        dist = distance_transform_edt(~grown, sampling=self._res)
        return dist < radius

    def _inflate_boxes(self, radius: float) -> np.ndarray:
        # grow the real boxes by the total radius (inflating twice adds the radii)
        radius = self._inflation + radius
        occ = np.zeros(self.shape, dtype=np.bool_)
        r, o, shape = self._res, self._origin, self.shape
        keep, lo, hi = self._box_ranges(self._boxes, o, r, shape, self.is_2d, pad=radius)
        boxes = np.ascontiguousarray(self._boxes[keep], np.float64)
        for n in range(0, len(keep), 4096):
            check_time()  # a map of a hundred thousand boxes takes a while here
            _inflate_kernel()(occ, boxes[n:n + 4096], lo[n:n + 4096], hi[n:n + 4096], np.asarray(o, np.float64),
                              float(r), float(radius), self.is_2d)
        return occ

    def layer(self, z: float) -> "OccupancyGrid":
        """The 2-D map (nz = 1) of the layer containing height z, with cell centres at height z.

        Its origin's z is moved so that the centres sit at z; x and y are unchanged.
        """
        if self.is_2d:
            raise InputError("layer", "the grid is already a 2-D map")
        k = int(self.world_to_cell([self._origin[0], self._origin[1], z], name="layer height")[2])
        origin = self._origin.copy()
        origin[2] = float(z) - 0.5 * self._res
        grid = OccupancyGrid(self._occ[:, :, k : k + 1], self._res, origin)
        grid._inflation = self._inflation
        return grid


def _inflate_cells_of_boxes(occ, boxes, lo, hi, origin, r, radius, two_d):
    """Mark every cell within ``radius`` m of box k (boxes (K, 6)) among the cells lo[k] <=
    i < hi[k]: the box-to-cell gap per axis (0 where they overlap, the z gap 0 on a 2-D map),
    squared and summed in x, y, z order. Compiled (:data:`_inflate_kernel`)."""
    r2 = radius * radius
    for k in range(boxes.shape[0]):
        for i in range(lo[k, 0], hi[k, 0]):
            c = origin[0] + i * r
            gx = max(max(boxes[k, 0] - (c + r), c - boxes[k, 3]), 0.0)
            for j in range(lo[k, 1], hi[k, 1]):
                c = origin[1] + j * r
                gy = max(max(boxes[k, 1] - (c + r), c - boxes[k, 4]), 0.0)
                for m in range(lo[k, 2], hi[k, 2]):
                    gz = 0.0
                    if not two_d:
                        c = origin[2] + m * r
                        gz = max(max(boxes[k, 2] - (c + r), c - boxes[k, 5]), 0.0)
                    if gx * gx + gy * gy + gz * gz < r2:
                        occ[i, j, m] = True


_inflate_kernel = lazy_kernel(_inflate_cells_of_boxes)
