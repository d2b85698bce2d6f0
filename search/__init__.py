"""Discrete planning on occupancy grids: the grid, line of sight, and the planners behind ``plan``.

``import search`` stays light: numba kernels compile on first use (and are cached on disk).
"""

import logging

from .boxes import as_boxes, point_box_distance
from .grid import OccupancyGrid
from .planning import NoPathError, SearchResult, algorithms, plan

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = ["OccupancyGrid", "plan", "SearchResult", "NoPathError", "algorithms", "as_boxes", "point_box_distance"]
