"""What a planner is given and what it returns: the validated :class:`Query`, a planner's raw
:class:`Found`, and the :class:`SearchResult` that ``search.plan`` builds from it."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from .grid import OccupancyGrid

__all__ = ["SearchStatus", "SearchResult", "Query", "Found", "path_through"]


class SearchStatus(str, Enum):
    """How a search ended (a ``str``: ``SearchStatus.SUCCESS == "success"``)."""

    SUCCESS = "success"
    STALLED = "stalled"  # only on ``NoPathError.partial``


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
    filters: str = ""  # the hard filters in force, for the message when there is no path


def path_through(centres: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """start, the cell centres (K, 3), goal; a centre equal to its end point is dropped."""
    path = np.vstack([start, centres, goal])
    keep = np.ones(len(path), bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]
