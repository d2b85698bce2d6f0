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

from constraints import InfeasibleError, InputError, Limits, NoPathError, check, from_limits
from search import OccupancyGrid

from .route import fly_route, limits_in, search_path
from .state import MotionState
from .trajectory import Trajectory

__all__ = ["receding_horizon", "ReplanEvent", "ReplanResult", "ReplanStatus", "first_conflict"]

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


def receding_horizon(traj: Trajectory, world, goal, limits: Limits, obstacles, period_s: float = 1.0,
                     latency_s: float = 0.2, horizon_s: float = 30.0, margin_m: float = 5.0, planner: dict | None = None,
                     dt_check: float = 0.02) -> ReplanResult:
    """Fly traj (planned in ``world`` towards ``goal`` (3,) m) while the moving ``obstacles``
    (:class:`~constraints.MovingObstacle`) move, replanning as the module docstring says.
    limits: as the plan was flown (the world's band where they give none). Returns the
    :class:`ReplanResult`; a replan that finds no path or no trajectory is logged (not kept)
    and tried again at the next period."""
    for name, value, low in (("period_s", period_s, 0.0), ("latency_s", latency_s, -1e-12), ("horizon_s", horizon_s, 0.0),
                             ("margin_m", margin_m, -1e-12)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > low):
            raise InputError(name, f"expected a number {'>' if low == 0.0 else '>='} 0, got {value!r}")
    limits = limits_in(world, limits)
    grid = world.grid.inflate(limits.inflation_radius)
    clearance = limits.body_radius + limits.safety_distance
    goal = np.asarray(goal, float)
    current, events, t = traj, [], period_s
    while t + latency_s < current.duration:
        predicted = [ob.predicted(t, horizon_s) for ob in obstacles]
        hit = first_conflict(current, t + latency_s, min(t + horizon_s, current.duration), predicted, clearance + margin_m)
        if hit is not None:
            new, event = _replan(world, grid, current, t, latency_s, goal, limits, predicted, hit, clearance, margin_m,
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


def _replan(world, grid, current, t, latency_s, goal, limits, predicted, hit, clearance, margin_m, horizon_s, planner,
            dt_check):
    """One replan from the state at t + latency: (the new trajectory or None, the event)."""
    t0 = time.perf_counter()
    t_s = t + latency_s
    p_s, state = current.position([t_s])[0], MotionState.of(current, t_s)
    t_hit, ob, d = hit
    reason = f"{ob.name} predicted {d:.1f} m from its surface at t = {t_hit:.1f} s (needs {clearance + margin_m:.1f} m)"
    try:
        blocked = _blocked(grid, p_s, t_s, predicted, clearance + margin_m, limits.v_max, horizon_s)
        route = search_path(blocked, [p_s, goal], limits, planner)
        new = fly_route(world, blocked, route, limits, dt_check, start_state=state)
    except (NoPathError, InfeasibleError, InputError) as e:
        log.info("replan at %.1f s: %s", t, e)
        return None, ReplanEvent(t, t_s, reason, time.perf_counter() - t0, False, f"no new plan: {e}")
    # kept only if it clears the predicted obstacles (the new plan's time starts at t_s)
    ahead = [ob_.predicted(t, max(horizon_s, t_s - t + new.duration)) for ob_ in predicted]
    still = first_conflict(new, 0.0, new.duration, ahead, clearance, time_offset=t_s)
    elapsed = time.perf_counter() - t0
    if still is not None:
        return None, ReplanEvent(t, t_s, reason, elapsed, False,
                                 f"the new plan still comes {still[2]:.1f} m from {still[1].name} at {t_s + still[0]:.1f} s")
    log.debug("replan at %.1f s: %.3f s, %.1f s flight", t, elapsed, new.duration)
    return new, ReplanEvent(t, t_s, reason, elapsed, True, f"new plan: {new.duration:.1f} s, {route.path.shape[0]} waypoints")
