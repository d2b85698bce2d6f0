"""``trajopt.plan_route``: a world and points to visit in order -> a checked trajectory.

search (the hybrid by default) on the grid inflated by the vehicle's bounding sphere plus the
safety distance -> collision-aware RDP -> a corridor of free boxes -> the corridor QP (the
points to visit are fixed knots, the others move inside their boxes) -> the retiming -> the
report on dense samples, clearance measured to the world's real (not inflated) boxes.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from constraints import InfeasibleError, InputError, Limits, NoPathError, UnreachablePointError, check_time, time_limit
from constraints.errors import field_name
from search import plan, planner_options
from search.rdp import simplify

from .corridor import build_corridor
from .optimizer import check_range, distinct_points, optimize
from .worlds import limits_in

__all__ = ["plan_route", "search_path", "route_of", "fly_route", "limits_in", "Route", "LegSearch", "PLANNER_DEFAULTS",
           "takes_reverse"]

log = logging.getLogger(__name__)

PLANNER_DEFAULTS = {"algorithm": "hybrid"}


@dataclass(frozen=True)
class LegSearch:
    """One searched leg: the planner, its wall time (s), nodes expanded, the searched length
    (m, before RDP) and the number of points after RDP; global_cells (M, 3): the global
    search's cells where the planner has one (improved A*, the hybrid), which the opposite
    leg's search may take reversed (their ``reverse_of`` option)."""

    algorithm: str
    time_s: float
    nodes_expanded: int
    length_m: float
    points: int
    global_cells: np.ndarray | None = field(default=None, compare=False, repr=False)


@dataclass
class Route:
    """How a world trajectory was found: the planner's polyline ``path`` (M, 3) m after RDP,
    the index of each visited point in it (``path_index``) and among the trajectory's knots
    (``visit``), one :class:`LegSearch` per leg, and the wall times (s)."""

    path: np.ndarray
    path_index: list
    legs: list = field(default_factory=list)
    visit: list = field(default_factory=list)
    search_s: float = 0.0
    planning_time_s: float = 0.0


def _points(world, points) -> np.ndarray:
    try:
        pts = np.asarray(points, float)
    except (TypeError, ValueError):
        raise InputError("waypoints", f"expected at least two points [x, y, z] of numbers, got {str(points)[:60]}") from None
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise InputError("waypoints", f"expected at least two points [x, y, z], got shape {pts.shape}")
    bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
    if len(bad):
        raise InputError(("waypoints", int(bad[0])), f"{pts[bad[0]].tolist()}: coordinates must be finite", sep=" ")
    if world.grid.is_2d:
        off = np.flatnonzero(np.abs(pts[:, 2] - pts[0, 2]) > 1e-9)
        if len(off):
            i = int(off[0])
            raise InputError(("waypoints", i), f"a 2-D world has one altitude; z = {pts[i, 2]:g} differs from "
                                               f"waypoints[0]'s {pts[0, 2]:g}")
    pts = distinct_points(pts)  # a repeated point is one visit
    if len(pts) < 2:
        raise InputError("waypoints", "need at least two distinct points")
    return pts


def plan_route(world, points, limits: Limits | None = None, planner: dict | None = None, dt_check: float = 0.02,
               start_state=None, time_limit_s: float | None = None):
    """The trajectory that visits ``points`` (M, 3) m in order in ``world`` (a
    :class:`trajopt.worlds.World` with one domain), under ``limits``; its ``route`` is the
    :class:`Route`.

    planner: ``{"algorithm": name, **options}`` for :func:`search.plan` (default the hybrid;
    the limits are passed to planners that take them). Without a band in the limits, the
    world's band applies (:func:`limits_in`). start_state: the
    :class:`~trajopt.state.MotionState` at the first point (a flight already under way; rest by
    default). time_limit_s: stop cleanly (``constraints.TimeLimitError``, naming the stage)
    once planning has taken that long. Raises ``NoPathError`` (search) or
    :class:`InfeasibleError` when the task cannot be done, :class:`InputError` for bad input.
    """
    with time_limit(time_limit_s):
        return _plan_route(world, points, limits, planner, dt_check, start_state)


def _plan_route(world, points, limits, planner, dt_check, start_state):
    t0 = time.perf_counter()
    limits = Limits() if limits is None else limits
    if len(world.domains) != 1:
        raise InputError("world", f"{world.name!r} has {len(world.domains)} domains; plan_route plans on one grid "
                                  "(warehouse, city or a custom world)")
    limits = limits_in(world, limits)
    pts = _points(world, points)
    check_range(pts, limits)
    grid = world.grid.inflate(limits.inflation_radius)
    route = search_path(grid, pts, limits, planner)
    traj = fly_route(world, grid, route, limits, dt_check, start_state=start_state)
    route.planning_time_s = time.perf_counter() - t0
    return traj


def fly_route(world, grid, route: Route, limits: Limits, dt_check: float = 0.02, start_state=None):
    """The searched ``route`` flown: a corridor on ``grid`` (the world's grid inflated for the
    vehicle) around its path, the corridor QP with the visited points as fixed knots, the
    retiming and the report (clearance to the world's real boxes). ``limits`` as flown (their
    band the corridor's). Returns the :class:`Trajectory`, its ``route`` the route; raises
    :class:`InfeasibleError` (its ``trajectory`` carrying the route) when a bound cannot hold.
    start_state: the :class:`~trajopt.state.MotionState` at the route's first point (a
    replan from a moving state; rest by default)."""
    band = None if grid.is_2d else limits.z_band
    check_time("corridor")
    corridor = build_corridor(grid, route.path, band)
    # the corridor keeps every input point (it only inserts midpoints): find the visited ones
    visit_c = [int(np.flatnonzero(np.all(np.abs(corridor.waypoints - route.path[k]) < 1e-9, axis=1))[0])
               for k in route.path_index]
    try:
        traj = optimize(None, limits, corridor=corridor, obstacles=world.obstacles, visit=visit_c, dt_check=dt_check,
                        start_state=start_state)
    except InfeasibleError as e:
        if e.trajectory is not None:
            e.trajectory.route = route
        raise
    route.visit = [int(k) for k in np.asarray(traj.knot_map)[visit_c]]
    traj.route = route
    return traj


def _options(planner, limits):
    """(algorithm, options) from ``{"algorithm": name, **options}``, errors under ``planner``."""
    opts = dict(PLANNER_DEFAULTS, **(planner or {}))
    algorithm = opts.pop("algorithm")
    try:
        defaults = planner_options(algorithm)
    except InputError as e:
        raise e.prefixed("planner") from None
    if "limits" in defaults:
        opts.setdefault("limits", limits)
    return algorithm, opts


def takes_reverse(planner: dict | None) -> bool:
    """Whether the planner (``{"algorithm": name, **options}``, default the hybrid) can take the
    opposite leg's path reversed (a ``reverse_of`` option: improved A*, the hybrid)."""
    algorithm = dict(PLANNER_DEFAULTS, **(planner or {}))["algorithm"]
    try:
        return "reverse_of" in planner_options(algorithm)
    except InputError:
        return False  # the search itself names the unknown planner


def search_path(grid, points, limits: Limits, planner: dict | None = None, names=None) -> Route:
    """Search (inflated) grid from each point to the next and simplify each leg with the
    collision-aware RDP: a :class:`Route` (its ``visit`` is filled in by the optimiser).
    Errors name the point (``waypoints[i]``, or ``names[i]`` when given) or the planner
    option (``planner.<name>``)."""
    t0 = time.perf_counter()
    pts = np.asarray(points, float)
    algorithm, opts = _options(planner, limits)
    gamma = None if grid.is_2d else limits.gamma_max
    label = (lambda k: ("waypoints", k)) if names is None else (lambda k: (names[k],))
    results = []
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        check_time(f"search {field_name(label(i))} -> {field_name(label(i + 1))}")
        try:
            res = plan(grid, a, b, algorithm, **opts)
        except NoPathError as e:
            raise e.within(f"{field_name(label(i))} -> {field_name(label(i + 1))}") from None
        except (InputError, UnreachablePointError) as e:  # the leg's start and goal are the caller's points
            point = {"start": i, "goal": i + 1}.get(e.path[0] if e.path else None)
            if point is not None:
                raise e.at(*label(point)) from None
            raise e.prefixed("planner") if isinstance(e, InputError) else e from None
        results.append(res)
    return route_of(grid, results, gamma, t0, start=pts[0])


def route_of(grid, results, gamma_max: float | None = None, t0: float | None = None, start=None) -> Route:
    """The :class:`Route` of searched legs (``search.SearchResult`` each, leg k ending where
    leg k + 1 starts), each simplified by the collision-aware RDP on ``grid`` (gamma_max: the
    climb bound, radians, None on a 2-D map). ``search_s`` is the time since t0 (default: the
    legs' own search times); start: the route's first point (default the first leg's)."""
    path, index, legs = [results[0].path[0] if start is None else np.asarray(start, float)], [0], []
    for res in results:
        leg = simplify(grid, res.path, 1.0, gamma_max)
        legs.append(LegSearch(res.algorithm, res.time_s, res.nodes_expanded, res.length, len(leg),
                              res.info.get("global_cells")))
        path.extend(leg[1:])
        index.append(len(path) - 1)
    search_s = sum(leg.time_s for leg in legs) if t0 is None else time.perf_counter() - t0
    path = np.array(path)
    if grid.is_2d:  # the search runs on cell centres; a 2-D map's flight keeps the points' one altitude
        path[:, 2] = path[0, 2]
    return Route(path, index, legs, search_s=search_s)
