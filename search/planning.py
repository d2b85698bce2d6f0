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
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .grid import OccupancyGrid

__all__ = ["plan", "SearchResult", "NoPathError", "algorithms", "register", "Query", "Found"]

log = logging.getLogger(__name__)


class NoPathError(RuntimeError):
    """The query is well formed but no path was found; ``reason`` says why.

    status: ``"no_path"`` (the goal is not connected to the start under the planner's moves
    and filters), ``"stalled"`` (a potential-field planner stopped in a local minimum or ran
    out of iterations) or ``"range"`` (every path found is longer than the range bound, Eq. 11).
    partial: for ``"stalled"``, the :class:`SearchResult` of the path flown up to the stall.
    """

    def __init__(self, reason: str, status: str = "no_path", partial: "SearchResult | None" = None):
        super().__init__(reason)
        self.reason = reason
        self.status = status
        self.partial = partial


@dataclass(frozen=True)
class SearchResult:
    """A planned path.

    path: (M, 3) world coordinates, metres, the exact start first and the exact goal last
    (the centres of the start and goal cells follow and precede them when the points are not
    at those centres, so every segment stays inside free cells).
    cells: (K, 3) int, the grid cells the path visits in order (for the continuous planners,
    the cells of the path's points).
    status: ``"success"`` for every returned result; ``"stalled"`` only on
    ``NoPathError.partial``.
    info: what the planner reports beyond the path (objective, coverage ratio, re-plans, ...).
    """

    path: np.ndarray
    cells: np.ndarray
    nodes_expanded: int
    time_s: float
    algorithm: str
    options: dict = field(default_factory=dict)
    status: str = "success"
    info: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        """Length of ``path``, metres."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())


@dataclass(frozen=True)
class Query:
    """A validated query: the grid, the exact start and goal (3,) in metres and their cells."""

    grid: OccupancyGrid
    start: np.ndarray
    goal: np.ndarray
    start_cell: np.ndarray
    goal_cell: np.ndarray


@dataclass
class Found:
    """What a planner returns: the cells it visits, or a continuous ``path`` (M, 3) from the
    exact start to the exact goal; the expanded nodes (or iterations) and anything to report."""

    cells: np.ndarray
    nodes_expanded: int
    path: np.ndarray | None = None
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class _Planner:
    run: Callable
    defaults: dict


_PLANNERS: dict[str, _Planner] = {}


def register(name: str, **defaults):
    """Register a planner ``fn(query, **options) -> Found`` under ``name`` with its options and
    their defaults."""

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
    inflated = f", obstacles inflated by {grid.inflation_radius:g} m" if grid.inflation_radius else ""
    if grid.occupied[tuple(cell)]:
        raise ValueError(f"{name} {p.tolist()} is inside an obstacle (cell {tuple(int(c) for c in cell)}{inflated})")
    q = grid.to_units(p) * grid.resolution + grid.origin
    if not grid.line_of_sight(q, q):
        # on a face, edge or corner of an occupied cell: under the closed-cube rule the point
        # already touches the obstacle, and so would any path leaving it
        raise ValueError(f"{name} {p.tolist()} lies on the boundary of an obstacle cell{inflated}; move it into free space")
    return q, cell


def plan(grid: OccupancyGrid, start, goal, algorithm: str = "improved_astar", **options) -> SearchResult:
    """Plan from ``start`` to ``goal`` (world coordinates, metres) on ``grid`` as given.

    algorithm: one of :func:`algorithms` (default the paper's improved A*); options: that
    planner's options (``plan`` rejects any other name). Inflating the obstacles for the
    vehicle is the caller's step (``grid.inflate(radius)``).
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
    query = Query(grid, start_pt, goal_pt, s, t)
    t0 = time.perf_counter()
    found = planner.run(query, **opts)
    if found.path is None and len(found.cells) == 0:
        raise NoPathError(
            f"{algorithm}: no path from start {start_pt.tolist()} to goal {goal_pt.tolist()} "
            f"({found.nodes_expanded} nodes expanded; the free cells reachable from the start "
            "do not include the goal's" + (f", {found.info['filters']}" if "filters" in found.info else "") + ")"
        )
    path = found.path if found.path is not None else path_through(grid.cell_to_world(found.cells), start_pt, goal_pt)
    elapsed = time.perf_counter() - t0
    log.debug("%s: %d points, %d expanded, %.3f ms", algorithm, len(path), found.nodes_expanded, 1e3 * elapsed)
    return SearchResult(path, np.asarray(found.cells), int(found.nodes_expanded), elapsed, algorithm, opts, "success", found.info)


def path_through(centres: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """start, the cell centres (K, 3), goal; a centre equal to its end point is dropped."""
    path = np.vstack([start, centres, goal])
    keep = np.ones(len(path), bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]




from . import planners as _planners  # noqa: E402,F401  (registers the planners)
