"""One entry point for every discrete planner: ``plan(grid, start, goal, algorithm, **options)``.

A planner is a function ``(grid, start_cell, goal_cell, **options) -> (cells (K, 3) int,
nodes_expanded)`` registered under its name with its options and their defaults; ``plan``
validates the query (points in the world and free, algorithm known, options known), times the
search and builds the :class:`SearchResult`. Planners read the grid; they never change it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .grid import OccupancyGrid

__all__ = ["plan", "SearchResult", "NoPathError", "algorithms"]

log = logging.getLogger(__name__)


class NoPathError(RuntimeError):
    """The query is well formed but no path exists; ``reason`` says why."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class SearchResult:
    """A planned path.

    path: (M, 3) world coordinates, metres, the exact start first and the exact goal last
    (the centres of the start and goal cells follow and precede them when the points are not
    at those centres, so every segment stays inside free cells).
    cells: (K, 3) int, the grid cells the path visits in order.
    """

    path: np.ndarray
    cells: np.ndarray
    nodes_expanded: int
    time_s: float
    algorithm: str
    options: dict = field(default_factory=dict)
    status: str = "success"

    @property
    def length(self) -> float:
        """Length of ``path``, metres."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())


@dataclass(frozen=True)
class _Planner:
    run: Callable
    defaults: dict


_PLANNERS: dict[str, _Planner] = {}


def register(name: str, **defaults):
    """Register a planner function under ``name`` with its options and their defaults."""

    def wrap(fn):
        _PLANNERS[name] = _Planner(fn, defaults)
        return fn

    return wrap


def algorithms() -> list[str]:
    """Names of the registered planners."""
    return sorted(_PLANNERS)


def _query_cell(grid: OccupancyGrid, point, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The query point as the grid reads it (3,) (z on the layer of a 2-D map) and its cell."""
    p = np.asarray(point, dtype=float).reshape(-1)
    if p.shape not in ((2,), (3,)) or not np.isfinite(p).all():
        raise ValueError(f"{name}: expected a finite point (x, y, z), got {np.asarray(point).tolist()!r}")
    cell = grid.world_to_cell(p, name=name)
    if grid.occupied[tuple(cell)]:
        raise ValueError(
            f"{name} {p.tolist()} is inside an obstacle (cell {tuple(int(c) for c in cell)}"
            + (f", obstacles inflated by {grid.inflation_radius:g} m" if grid.inflation_radius else "")
            + ")"
        )
    return grid.to_units(p) * grid.resolution + grid.origin, cell


def plan(grid: OccupancyGrid, start, goal, algorithm: str, **options) -> SearchResult:
    """Plan from ``start`` to ``goal`` (world coordinates, metres) on ``grid`` as given.

    Inflating the obstacles for the vehicle is the caller's step (``grid.inflate(radius)``).
    Raises ``ValueError`` for an unknown algorithm or a start/goal outside the world or in an
    obstacle, ``TypeError`` for an unknown option, :class:`NoPathError` when there is no path.
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid: expected an OccupancyGrid, got {type(grid).__name__}")
    if algorithm not in _PLANNERS:
        raise ValueError(f"algorithm: unknown {algorithm!r} (valid: {', '.join(algorithms())})")
    planner = _PLANNERS[algorithm]
    unknown = sorted(set(options) - set(planner.defaults))
    if unknown:
        raise TypeError(
            f"{algorithm}: unknown option {unknown[0]!r} (its options: {', '.join(sorted(planner.defaults)) or 'none'})"
        )
    opts = {**planner.defaults, **options}
    start_pt, s = _query_cell(grid, start, "start")
    goal_pt, t = _query_cell(grid, goal, "goal")
    t0 = time.perf_counter()
    cells, expanded = planner.run(grid, s, t, **opts)
    elapsed = time.perf_counter() - t0
    if len(cells) == 0:
        raise NoPathError(
            f"{algorithm}: no path from start {np.asarray(start, float).tolist()} to goal "
            f"{np.asarray(goal, float).tolist()} ({expanded} nodes expanded; the free cell of the start does not connect to the goal's)"
        )
    path = _path_through(grid.cell_to_world(cells), start_pt, goal_pt)
    log.debug("%s: %d cells, %d expanded, %.3f ms", algorithm, len(cells), expanded, 1e3 * elapsed)
    return SearchResult(path, cells, int(expanded), elapsed, algorithm, opts)


def _path_through(centres: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """start, the cell centres (K, 3), goal; a centre equal to its end point is dropped."""
    path = np.vstack([start, centres, goal])
    keep = np.ones(len(path), bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]


# ---------------------------------------------------------------------------- planners
def _connectivity_level(grid: OccupancyGrid, connectivity) -> int:
    """Max number of axes a move may change, from the connectivity (2-D: 4, 8; 3-D: 6, 18, 26)."""
    table = {4: 1, 8: 2} if grid.is_2d else {6: 1, 18: 2, 26: 3}
    if connectivity is None:
        return 2 if grid.is_2d else 3
    if connectivity not in table:
        kind = "a 2-D map" if grid.is_2d else "a 3-D grid"
        raise ValueError(f"connectivity: {connectivity!r} is not valid on {kind} (valid: {', '.join(map(str, table))})")
    return table[connectivity]


@register("astar", connectivity=None, corner_cutting=False)
def _astar(grid, s, t, connectivity, corner_cutting):
    from .astar import astar_cells

    level = _connectivity_level(grid, connectivity)
    cells, _, expanded = astar_cells(grid.occupied, s, t, corner_cutting=bool(corner_cutting), level=level)
    return cells, expanded
