"""Discrete planning on occupancy grids: the grid, line of sight, and the planners behind ``plan``.

``import search`` stays light (numpy, and the numpy-only ``constraints``): numba kernels
compile on first use (and are cached on disk).
"""

import logging

from constraints.errors import NoPathError

from .boxes import as_boxes, point_box_distance
from .grid import OccupancyGrid
from .planning import plan
from .registry import algorithms, planner_options
from .result import SearchResult, SearchStatus

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = ["OccupancyGrid", "plan", "SearchResult", "SearchStatus", "NoPathError", "algorithms", "planner_options",
           "as_boxes", "point_box_distance"]
