"""``trajopt.plan_route``: a world and points to visit in order -> a checked trajectory.

search (the hybrid by default) on the grid inflated by the vehicle's bounding sphere plus the
safety distance -> collision-aware RDP -> a corridor of free boxes -> the corridor QP (the
points to visit are fixed knots, the others move inside their boxes) -> toppra retiming ->
the report on dense samples, clearance measured to the world's real (not inflated) boxes.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from constraints import Limits

from .corridor import build_corridor
from .optimizer import InfeasibleError, optimize

__all__ = ["plan_route", "search_path", "PLANNER_DEFAULTS"]

log = logging.getLogger(__name__)

PLANNER_DEFAULTS = {"algorithm": "hybrid"}


def plan_route(world, points, limits: Limits | None = None, planner: dict | None = None, dt_check: float = 0.02):
    """The trajectory that visits ``points`` (M, 3) m in order in ``world`` (a
    :class:`trajopt.worlds.World` with one domain), under ``limits``.

    planner: ``{"algorithm": name, **options}`` for :func:`search.plan` (default the hybrid;
    the limits are passed to planners that take them). Raises ``NoPathError`` (search) or
    :class:`InfeasibleError` when the task cannot be done, ValueError for bad input.
    """
    t0 = time.perf_counter()
    limits = Limits() if limits is None else limits
    if len(world.domains) != 1:
        raise ValueError(f"world: {world.name!r} has {len(world.domains)} domains; plan_route plans on one grid "
                         "(warehouse, city or a custom world)")
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise ValueError(f"waypoints: expected at least two points [x, y, z], got shape {pts.shape}")
    if world.grid.is_2d:
        off = np.flatnonzero(np.abs(pts[:, 2] - pts[0, 2]) > 1e-9)
        if len(off):
            i = int(off[0])
            raise ValueError(f"waypoints[{i}]: a 2-D world has one altitude; z = {pts[i, 2]:g} differs from waypoints[0]'s {pts[0, 2]:g}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])  # a repeated point is one visit
    pts = pts[keep]
    if len(pts) < 2:
        raise ValueError("waypoints: need at least two distinct points")
    grid = world.grid.inflate(limits.inflation_radius)
    path, visit, legs = search_path(grid, pts, limits, planner)
    search_s = time.perf_counter() - t0
    band = None if grid.is_2d else (limits.h_min, limits.h_max)
    corridor = build_corridor(grid, path, band)
    # the corridor keeps every input point (it only inserts midpoints): find the visited ones
    visit_c = [int(np.flatnonzero(np.all(np.abs(corridor.waypoints - path[k]) < 1e-9, axis=1))[0]) for k in visit]
    try:
        traj = optimize(None, limits, corridor=corridor, obstacles=world.boxes, visit=visit_c, dt_check=dt_check)
    except InfeasibleError as e:
        if e.trajectory is not None:
            e.trajectory.info.update(path=path, legs=legs)
        raise
    traj.info.update(path=path, legs=legs, search_s=search_s, planning_time_s=time.perf_counter() - t0,
                     visit=[int(k) for k in np.asarray(traj.info["knot_map"])[visit_c]])
    return traj


def search_path(grid, points, limits: Limits, planner: dict | None = None):
    """Search (inflated) grid from each point to the next and simplify each leg with the
    collision-aware RDP: (path (M, 3), index of each point in path, one dict per leg with
    ``algorithm``, ``time_s``, ``nodes_expanded``, ``length_m``, ``points``). Errors name the
    waypoint (``waypoints[i]``) or the planner option (``planner.<name>``)."""
    from search import NoPathError, plan
    from search.planning import _PLANNERS
    from search.rdp import simplify

    pts = np.asarray(points, float)
    opts = dict(PLANNER_DEFAULTS, **(planner or {}))
    algorithm = opts.pop("algorithm")
    if algorithm not in _PLANNERS:
        raise ValueError(f"planner.algorithm: unknown {algorithm!r} (valid: {', '.join(sorted(_PLANNERS))})")
    if "limits" in _PLANNERS[algorithm].defaults:
        opts.setdefault("limits", limits)
    gamma = None if grid.is_2d else limits.gamma_max
    path, visit, legs = [pts[0]], [0], []
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        try:
            res = plan(grid, a, b, algorithm, **opts)
        except NoPathError as e:
            raise NoPathError(f"waypoints[{i}] -> waypoints[{i + 1}]: {e.reason}", e.status, e.partial) from None
        except ValueError as e:
            msg = str(e)
            for word, k in (("start", i), ("goal", i + 1)):
                if msg.startswith(word):  # the planner names the leg's point: name the waypoint
                    raise ValueError(f"waypoints[{k}]{msg[len(word):]}") from None
            raise ValueError(f"planner.{msg}") from None
        except TypeError as e:
            raise TypeError(f"planner.{e}") from None
        leg = simplify(grid, res.path, 1.0, gamma)
        legs.append({"algorithm": algorithm, "time_s": res.time_s, "nodes_expanded": res.nodes_expanded,
                     "length_m": res.length, "points": len(leg)})
        path.extend(leg[1:])
        visit.append(len(path) - 1)
    return np.array(path), visit, legs
