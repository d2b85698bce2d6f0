"""Receding-horizon replanning around moving obstacles (paper section 5.4.1).

While a trajectory is flown, every ``period_s`` seconds the sensor sees each moving obstacle
where it truly is and predicts it at constant velocity for ``horizon_s`` seconds. Where the
rest of the plan would come within the clearance (plus ``margin_m``) of a predicted obstacle, a
new plan is made from the state the vehicle will be in after the planning latency
(``latency_s``): the same search, corridor, QP and retiming as :func:`trajopt.plan_route`,
from that moving state (:class:`~trajopt.state.MotionState`), on the grid with the cells the
obstacle may hold blocked, and spliced in at that time, so the flight stays continuous up to
jerk. A cell is blocked when the predicted obstacle comes within reach of it at any time after
the earliest the vehicle could get there (its straight-line distance at v_max): the planner
passes behind a crossing intruder, where it has already been, not through where it will be.
The new plan is kept only if it clears the predicted obstacles at every sample; the flown
trajectory's report checks the clearance against the obstacles' true motion.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from constraints import InfeasibleError, InputError, Limits, MovingObstacle, NoPathError, check, from_limits
from search import OccupancyGrid

from .optimizer import MIN_WAYPOINT_SPACING, optimize
from .route import fly_route, limits_in, search_path
from .state import MotionState
from .trajectory import Trajectory

__all__ = ["receding_horizon", "ReplanEvent", "ReplanResult", "ReplanStatus", "first_conflict", "PREDICTIONS"]

log = logging.getLogger(__name__)


class ReplanStatus(str, Enum):
    SUCCESS = "success"  # every bound holds on the flown trajectory, the moving clearance included
    VIOLATED = "violated"  # a bound fails on the flown trajectory (the report names it)


@dataclass
class ReplanEvent:
    """One replan: when the conflict was seen (t, s of flight), where the new plan takes over
    (t_splice = t + latency), why, how long planning took (s), whether the new plan was kept,
    and the conflict (obstacle name, predicted time, predicted distance to its surface, m)."""

    t: float
    t_splice: float
    reason: str
    planning_time_s: float
    accepted: bool
    detail: str = ""

    def to_dict(self) -> dict:
        return {"t": self.t, "t_splice": self.t_splice, "reason": self.reason,
                "planning_time_s": self.planning_time_s, "accepted": self.accepted, "detail": self.detail}


@dataclass
class ReplanResult:
    """The flown trajectory (the plan with every accepted replan spliced in; its ``report``
    has every bound and ``moving_clearance`` against the obstacles' true motion), the first
    plan, the log of replans, the obstacles and the status."""

    trajectory: Trajectory
    initial: Trajectory
    events: list = field(default_factory=list)
    obstacles: list = field(default_factory=list)
    status: ReplanStatus = ReplanStatus.SUCCESS

    @property
    def planning_times(self) -> np.ndarray:
        """(R,) s: the wall time of every replan (kept or not)."""
        return np.array([e.planning_time_s for e in self.events])


def first_conflict(traj: Trajectory, t0: float, t1: float, obstacles, clearance: float, dt: float = 0.1,
                   time_offset: float = 0.0):
    """(t, obstacle, distance) of the first sample of traj in [t0, t1] s whose distance to an
    obstacle's surface (at that time plus time_offset) is under clearance m, or None."""
    if t1 <= t0:
        return None
    ts = np.append(np.arange(t0, t1, dt), t1)
    p = traj.position(ts)
    first = None
    for ob in obstacles:
        d = np.linalg.norm(p - ob.position(ts + time_offset), axis=1) - ob.radius
        bad = np.flatnonzero(d < clearance)
        if len(bad) and (first is None or ts[bad[0]] < first[0]):
            first = (float(ts[bad[0]]), ob, float(d[bad[0]]))
    return first


def _blocked(grid: OccupancyGrid, p_start, t_start: float, predicted, reach: float, v_max: float, horizon_s: float,
             dt: float = 0.25) -> OccupancyGrid:
    """grid with every cell blocked that a predicted obstacle comes within reach m of (the
    distance to the cell's centre, less half its diagonal) at a time the vehicle, leaving
    p_start at t_start at v_max, could be there; the start cell stays free (the vehicle is in
    it)."""
    occ = grid.occupied.copy()
    idx = np.argwhere(~occ)
    centres = grid.cell_to_world(idx)
    half_diag = 0.5 * grid.resolution * math.sqrt(2.0 if grid.is_2d else 3.0)
    earliest = t_start + np.linalg.norm(centres - p_start, axis=1) / v_max
    taus = np.arange(t_start, t_start + horizon_s + dt, dt)
    hit = np.zeros(len(idx), bool)
    for ob in predicted:
        for tau, c in zip(taus, ob.position(taus)):
            near = np.linalg.norm(centres - c, axis=1) <= ob.radius + reach + half_diag
            hit |= near & (earliest <= tau)
    occ[tuple(idx[hit].T)] = True
    start = tuple(grid.world_to_cell(p_start))
    occ[start] = False
    return OccupancyGrid(occ, grid.resolution, grid.origin)


#: how the obstacles' motion is predicted: from their announced tracks (a flight plan shared over
#: ADS-B or a UTM service: the obstacle's own track is the prediction), or by a sensor that sees
#: where each one is and extrapolates its velocity
PREDICTIONS = ("track", "constant_velocity")


def receding_horizon(traj: Trajectory, world, goal, limits: Limits, obstacles, period_s: float = 1.0,
                     latency_s: float = 0.2, horizon_s: float = 30.0, margin_m: float = 5.0, planner: dict | None = None,
                     dt_check: float = 0.02, prediction: str = "constant_velocity") -> ReplanResult:
    """Fly traj (planned in ``world`` towards ``goal`` (3,) m) while the moving ``obstacles``
    (:class:`~constraints.MovingObstacle`) move, replanning as the module docstring says.
    limits: as the plan was flown (the world's band where they give none). prediction: one of
    :data:`PREDICTIONS`. Returns the
    :class:`ReplanResult`; a replan that finds no path or no trajectory is logged (not kept)
    and tried again at the next period."""
    for name, value, low in (("period_s", period_s, 0.0), ("latency_s", latency_s, -1e-12), ("horizon_s", horizon_s, 0.0),
                             ("margin_m", margin_m, -1e-12)):
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > low):
            raise InputError(name, f"expected a number {'>' if low == 0.0 else '>='} 0, got {value!r}")
    if isinstance(dt_check, bool) or not (isinstance(dt_check, (int, float)) and math.isfinite(dt_check) and dt_check > 0):
        raise InputError("dt_check", f"expected a number of seconds > 0, got {dt_check!r}")
    if prediction not in PREDICTIONS:
        raise InputError("prediction", f"unknown {prediction!r} (valid: {', '.join(PREDICTIONS)})")
    if not isinstance(traj, Trajectory):
        raise InputError("traj", f"expected a trajopt.Trajectory, got {type(traj).__name__}")
    obstacles = [obstacles] if isinstance(obstacles, MovingObstacle) else list(obstacles)
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, MovingObstacle):
            raise InputError(("obstacles", i), f"expected a constraints.MovingObstacle, got {type(ob).__name__}")
    goal_arr = np.asarray(goal, float) if not isinstance(goal, str) else np.zeros(0)
    if goal_arr.shape != (3,) or not np.isfinite(goal_arr).all():
        raise InputError("goal", f"expected a point [x, y, z] (m), got {goal!r}")
    limits = Limits() if limits is None else limits
    limits = limits_in(world, limits)
    grid = world.grid.inflate(limits.inflation_radius)
    clearance = limits.body_radius + limits.safety_distance
    goal = goal_arr

    def predict(t_now, horizon):  # what is known at t_now of the obstacles' next horizon seconds
        return obstacles if prediction == "track" else [ob.predicted(t_now, horizon) for ob in obstacles]

    current, events, t = traj, [], period_s
    while t + latency_s < current.duration:
        predicted = predict(t, horizon_s)
        hit = first_conflict(current, t + latency_s, min(t + horizon_s, current.duration), predicted, clearance + margin_m)
        if hit is not None:
            new, event = _replan(world, grid, current, t, latency_s, goal, limits, predict, hit, clearance, margin_m,
                                 horizon_s, planner, dt_check)
            events.append(event)
            if new is not None:
                current = Trajectory.joined([current.until(event.t_splice), new])
        t += period_s
    flown = current
    cons = from_limits(limits, boxes=world.obstacles, knots=flown.knots, moving=obstacles)
    flown.report = check(flown.sample_with_knots(dt_check), cons)
    status = ReplanStatus.SUCCESS if flown.report.ok else ReplanStatus.VIOLATED
    return ReplanResult(flown, traj, events, list(obstacles), status)


def _replan(world, grid, current, t, latency_s, goal, limits, predict, hit, clearance, margin_m, horizon_s, planner,
            dt_check):
    """One replan from the state at t + latency: (the new trajectory or None, the event). Two
    manoeuvres, in order: a detour (a new path on the grid with the cells the obstacle may hold
    blocked), then yielding (brake to a stop on the current path, hover until the obstacle has
    passed, fly on from rest); the first that clears the predicted obstacles is kept."""
    t0 = time.perf_counter()
    t_s = t + latency_s
    p_s, state = current.position([t_s])[0], MotionState.of(current, t_s)
    t_hit, ob, d = hit
    reason = f"{ob.name} predicted {d:.1f} m from its surface at t = {t_hit:.1f} s (needs {clearance + margin_m:.1f} m)"
    notes = []
    for name, manoeuvre in (("detour", _detour), ("yield", _yield)):
        try:
            new, detail = manoeuvre(world, grid, current, t, t_s, p_s, state, goal, limits, predict, clearance,
                                    margin_m, horizon_s, planner, dt_check)
        except (NoPathError, InfeasibleError, InputError) as e:
            log.info("replan at %.1f s, %s: %s", t, name, e)
            notes.append(f"{name}: no plan ({e})")
            continue
        # kept only if it clears the predicted obstacles (the new plan's time starts at t_s)
        ahead = predict(t, max(horizon_s, t_s - t + new.duration))
        still = first_conflict(new, 0.0, new.duration, ahead, clearance, time_offset=t_s)
        if still is None:
            elapsed = time.perf_counter() - t0
            log.debug("replan at %.1f s: %s, %.3f s, %.1f s flight", t, name, elapsed, new.duration)
            return new, ReplanEvent(t, t_s, reason, elapsed, True, "; ".join(notes + [f"{name}: {detail}"]))
        notes.append(f"{name}: still {still[2]:.1f} m from {still[1].name} at {t_s + still[0]:.1f} s")
    return None, ReplanEvent(t, t_s, reason, time.perf_counter() - t0, False, "; ".join(notes))


def _detour(world, grid, current, t, t_s, p_s, state, goal, limits, predict, clearance, margin_m, horizon_s, planner,
            dt_check):
    blocked = _blocked(grid, p_s, t_s, predict(t, horizon_s), clearance + margin_m, limits.v_max, horizon_s)
    route = search_path(blocked, [p_s, goal], limits, planner)
    new = fly_route(world, blocked, route, limits, dt_check, start_state=state)
    return new, f"new path, {new.duration:.1f} s, {route.path.shape[0]} waypoints"


def _spaced(path: np.ndarray) -> np.ndarray:
    """path (M, 3) without the points closer than MIN_WAYPOINT_SPACING to the one kept before
    them (samples of a slow flight lie millimetres apart); its first and last points stay."""
    kept = [path[0]]
    for q in path[1:-1]:
        if np.linalg.norm(q - kept[-1]) >= MIN_WAYPOINT_SPACING:
            kept.append(q)
    while len(kept) > 1 and np.linalg.norm(path[-1] - kept[-1]) < MIN_WAYPOINT_SPACING:
        kept.pop()
    if np.linalg.norm(path[-1] - kept[-1]) < MIN_WAYPOINT_SPACING:
        raise InfeasibleError("yield: no room to stop before the goal", failed=["moving_clearance"])
    return np.array([*kept, path[-1]])


def _yield(world, grid, current, t, t_s, p_s, state, goal, limits, predict, clearance, margin_m, horizon_s, planner,
           dt_check, hover_step: float = 0.5, hover_max: float = 120.0):
    """Brake along the current path to a stop (at most half the acceleration bound, with room
    to spare), hover until the predicted obstacle lets the rest of the flight pass, then fly on
    from rest (a new route from the stop to the goal)."""
    speed = float(np.linalg.norm(state.v))
    reach = speed**2 / limits.a_max + 0.5 * speed  # braking at a_max / 2, and half a second more
    ts = np.linspace(t_s, current.duration, 400)
    p = current.position(ts)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    k = int(min(np.searchsorted(arc, reach), len(ts) - 1))
    if k < 2:
        raise InfeasibleError("yield: no room to stop before the goal", failed=["moving_clearance"])
    stride = max(1, k // 8)
    path = _spaced(np.vstack([p[:k:stride], p[k]]))
    stop = optimize(path, limits, world=world, start_state=state, dt_check=dt_check)
    p_stop = stop.position([stop.duration])[0]
    rest = fly_route(world, grid, search_path(grid, [p_stop, goal], limits, planner), limits, dt_check)
    t_stopped = t_s + stop.duration
    ahead = predict(t, t_stopped - t + hover_max + rest.duration)
    for hover in np.arange(0.0, hover_max + hover_step, hover_step):
        if first_conflict(rest, 0.0, rest.duration, ahead, clearance + margin_m, time_offset=t_stopped + hover) is None:
            break
    else:
        raise InfeasibleError(f"yield: the obstacle does not clear the path within {hover_max:g} s",
                              failed=["moving_clearance"])
    parts = [stop] + ([Trajectory.hover(p_stop, float(hover))] if hover > 0 else []) + [rest]
    new = Trajectory.joined(parts)
    return new, f"stop at {np.round(p_stop, 1).tolist()} after {stop.duration:.1f} s, hover {hover:.1f} s, fly on"
