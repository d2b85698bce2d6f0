"""One entry point for every discrete planner: ``plan(grid, start, goal, algorithm, **options)``.

A planner is a function ``(query: Query, **options) -> Found`` registered under its name with
its options and their defaults; ``plan`` validates the query (points in the world and free,
algorithm known, options known), times the search and builds the :class:`SearchResult`.
Planners read the grid; they never change it. The planners themselves live in
:mod:`search.planners`.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from constraints.errors import InputError, NoPathError, InputTypeError, UnreachablePointError

from . import planners  # noqa: F401  (fills the registry)
from .grid import OccupancyGrid
from .registry import get_planner
from .result import Query, SearchResult, SearchStatus, path_through

__all__ = ["plan"]

log = logging.getLogger(__name__)


def _query_cell(grid: OccupancyGrid, point, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The query point as the grid reads it (3,) (z on the layer of a 2-D map) and its cell."""
    try:
        p = np.asarray(point, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(name, f"expected a finite point (x, y, z), got {point!r}") from None
    if p.shape not in ((2,), (3,)) or not np.isfinite(p).all():
        raise InputError(name, f"expected a finite point (x, y, z), got {np.asarray(point).tolist()!r}")
    cell = grid.world_to_cell(p, name=name)
    inflated = f", obstacles inflated by {grid.inflation_radius:g} m" if grid.inflation_radius else ""
    if grid.occupied[tuple(cell)]:
        raise UnreachablePointError(name, f"{p.tolist()} is inside an obstacle (cell {tuple(int(c) for c in cell)}{inflated})")
    q = grid.to_units(p) * grid.resolution + grid.origin
    if not grid.line_of_sight(q, q):
        # on a face, edge or corner of an occupied cell: under the closed-cube rule the point
        # already touches the obstacle, and so would any path leaving it
        raise UnreachablePointError(name, f"{p.tolist()} lies on the boundary of an obstacle cell{inflated}; move it into free space")
    return q, cell


def plan(grid: OccupancyGrid, start, goal, algorithm: str = "improved_astar", **options) -> SearchResult:
    """Plan from ``start`` to ``goal`` (world coordinates, metres) on ``grid`` as given.

    algorithm: one of :func:`algorithms` (default the paper's improved A*); options: that
    planner's options (``plan`` rejects any other name). Inflating the obstacles for the
    vehicle is the caller's step (``grid.inflate(radius)``).
    Raises :class:`~constraints.errors.InputError` (a ``ValueError``) for an unknown algorithm
    or a start/goal outside the world, :class:`~constraints.errors.UnreachablePointError` (an
    infeasible error that is also a ``ValueError``) for a start/goal in or on an obstacle or
    outside the altitude band, :class:`~constraints.errors.InputTypeError` (a ``TypeError``)
    for an unknown option, :class:`NoPathError` when there is no path.
    """
    if not isinstance(grid, OccupancyGrid):
        raise InputTypeError("grid", f"expected an OccupancyGrid, got {type(grid).__name__}")
    planner = get_planner(algorithm)
    unknown = sorted(set(options) - set(planner.defaults))
    if unknown:
        raise InputTypeError(
            unknown[0], f"not an option of {algorithm} (its options: {', '.join(sorted(planner.defaults)) or 'none'})"
        )
    opts = {**planner.defaults, **options}
    start_pt, s = _query_cell(grid, start, "start")
    goal_pt, t = _query_cell(grid, goal, "goal")
    query = Query(grid, start_pt, goal_pt, s, t)
    t0 = time.perf_counter()
    found = planner.run(query, **opts)
    if found.path is None and len(found.cells) == 0:
        raise NoPathError(
            f"{algorithm}: no path from start {start_pt.tolist()} to goal {goal_pt.tolist()} "
            f"({found.nodes_expanded} nodes expanded; the free cells reachable from the start "
            "do not include the goal's" + (f", {found.filters}" if found.filters else "") + ")"
        )
    path = found.path if found.path is not None else path_through(grid.cell_to_world(found.cells), start_pt, goal_pt)
    elapsed = time.perf_counter() - t0
    log.debug("%s: %d points, %d expanded, %.3f ms", algorithm, len(path), found.nodes_expanded, 1e3 * elapsed)
    return SearchResult(path, np.asarray(found.cells), int(found.nodes_expanded), elapsed, algorithm, opts,
                        SearchStatus.SUCCESS, found.info)



