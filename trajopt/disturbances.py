"""The robustness scenarios of paper section 5.4 on the city leg to D1, with every bound held:
a moving intruder (replanning around it), noisy position fixes (smoothed into a trajectory that
stays in the clean path's corridor), and a crosswind gust (a replan from the displaced, moving
state back to the path).

Where the leg starts: the paper flies from S (102, 102, 3), a point of its exit bay 3 m up, which
is under the city's altitude band (10-95 m); ours starts at the take-off point (100, 100, 25)
above it, the mission's own start of the outdoor flight. Each scenario returns a
:class:`Scenario`; :mod:`trajopt.io.robustness_cmd` writes them (``trajopt robustness``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from constraints import InfeasibleError, Kinematics, Limits, MovingObstacle, NoPathError, check, from_limits
from constraints.kinematics import G

from . import worlds
from .corridor import Corridor, build_corridor
from .metrics import path_metrics
from .optimizer import optimize
from .paper import SECTION_5_4
from .replan import receding_horizon
from .route import fly_route, limits_in, plan_route, search_path
from .state import MotionState
from .trajectory import Trajectory

__all__ = ["Scenario", "START", "SCENARIOS", "clean_leg", "crossing_intruder", "dynamic_obstacle", "noisy_points",
           "wind_gust"]

#: where our leg starts (see the module docstring) and where it goes
START = (100.0, 100.0, 25.0)
GOAL_NAME = "D1"


@dataclass
class Scenario:
    """One scenario's result: the trajectory flown (its ``report`` holds every bound), the
    world, the limits, the planner's polyline, the planning time (s), ``ours`` (our figures,
    plain data) beside ``paper`` (section 5.4's), ``series`` (arrays for the figures) and
    ``files`` (more JSON documents to write beside the trajectory, name -> data)."""

    name: str
    trajectory: Trajectory
    world: object
    limits: Limits
    path: np.ndarray
    planning_time_s: float
    ours: dict
    paper: dict
    series: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)


def _world_and_limits(world, limits):
    world = worlds.city() if world is None else world
    return world, limits_in(world, Limits() if limits is None else limits)


def clean_leg(world, limits) -> Trajectory:
    """The undisturbed leg from :data:`START` to D1 (``plan_route``)."""
    return plan_route(world, [START, world.points[GOAL_NAME]], limits)


def _swing(traj, dt=0.05) -> tuple[float, float]:
    """(worst, mean) quasi-static swing atan(v omega / g), deg, where it is judged."""
    s = traj.sample(dt)
    k = Kinematics(s["v"], s["a"])
    judged = k.judged_horizontally()
    sw = np.degrees(k.swing_angle()[judged]) if judged.any() else np.zeros(1)
    return float(sw.max()), float(sw.mean())


def crossing_intruder(traj: Trajectory) -> MovingObstacle:
    """Section 5.4.1's intruder: radius 20 m, 10 m/s, 55 m up, from (10, 480) to (180, 480),
    leaving (10, 480) at the time that puts it where ``traj`` crosses y = 480 m when traj gets
    there (before that it waits at its start, after that at its end)."""
    spec = SECTION_5_4["dynamic_obstacle"]["intruder"]
    s = traj.sample(0.02)
    i = int(np.argmin(np.abs(s["p"][:, 1] - spec["from"][1])))
    t_cross, x_cross = float(s["t"][i]), float(s["p"][i, 0])
    start = np.array(spec["from"], float)
    t_start = t_cross - (x_cross - start[0]) / spec["speed_m_s"]
    return MovingObstacle.crossing(start, spec["to"], spec["speed_m_s"], spec["radius_m"], t_start, "intruder")


#: the intruder shifted in time (s) for more replans to time
TIMING_SHIFTS_S = (-2.0, -1.0, 1.0, 2.0)


def dynamic_obstacle(world=None, limits=None, period_s: float = 1.0, latency_s: float = 0.2,
                     horizon_s: float = 30.0) -> Scenario:
    """5.4.1: the leg flown while the intruder crosses it, replanning every period_s with the
    intruder's announced track as its prediction (its flight plan, as ADS-B or a UTM service
    shares it); the same flight with only a sensor's constant-velocity prediction is run too and
    reported (``sensor_only``): the intruder waits at (10, 480) until it darts across, and when
    it starts the vehicle is too close to get out of its way under the bounds."""
    world, limits = _world_and_limits(world, limits)
    t0 = time.perf_counter()
    first = clean_leg(world, limits)
    intruder = crossing_intruder(first)
    goal = world.points[GOAL_NAME]
    res = receding_horizon(first, world, goal, limits, [intruder], period_s, latency_s, horizon_s, prediction="track")
    planning_s = time.perf_counter() - t0
    # the replanning time over more replans: the same intruder a second or two earlier or later
    timings = list(res.planning_times)
    for shift in TIMING_SHIFTS_S:
        shifted = MovingObstacle(intruder.radius, intruder.t + shift, intruder.p, intruder.name)
        other = receding_horizon(first, world, goal, limits, [shifted], period_s, latency_s, horizon_s, prediction="track")
        timings += list(other.planning_times)
    sensor = receding_horizon(first, world, goal, limits, [intruder], period_s, latency_s, horizon_s,
                              prediction="constant_velocity")
    flown = res.trajectory
    # without replanning: the first plan against the intruder's true motion
    unplanned = check(first.sample_with_knots(0.02), from_limits(limits, moving=[intruder]))["moving_clearance"]
    s = flown.sample(0.05)
    centre = np.linalg.norm(s["p"] - intruder.position(s["t"]), axis=1)
    times = np.array(timings)
    kept = [e for e in res.events if e.accepted]
    swing_max, swing_mean = _swing(flown)
    ours = {
        "L_m": float(flown.length()), "duration_s": flown.duration, "first_plan_duration_s": first.duration,
        "replans": len(res.events), "replans_kept": len(kept), "timed_replans": len(times),
        "replan_s_median": float(np.median(times)) if len(times) else None,
        "replan_s_worst": float(times.max()) if len(times) else None,
        "min_distance_to_centre_m": float(centre.min()),
        "min_clearance_to_surface_m": flown.report["moving_clearance"].worst,
        "without_replanning_clearance_m": unplanned.worst,
        "swing_max_deg": swing_max, "swing_mean_deg": swing_mean,
        "events": [e.to_dict() for e in res.events], "status": res.status.value, "prediction": "track",
        "intruder_start_s": float(intruder.t[0]),
        "sensor_only": {"status": sensor.status.value, "replans": len(sensor.events),
                        "replans_kept": sum(e.accepted for e in sensor.events),
                        "clearance_m": sensor.trajectory.report["moving_clearance"].worst,
                        "first_seen_s": next((e.t for e in sensor.events), None),
                        "replan_s_worst": float(sensor.planning_times.max()) if len(sensor.events) else None},
    }
    sample_t = np.arange(0.0, flown.duration + 0.5, 0.5)
    files = {"obstacles.json": {"obstacles": [{"name": intruder.name, "radius": intruder.radius,
                                               "t": sample_t.tolist(), "p": intruder.position(sample_t).tolist()}]}}
    f_s = first.sample(0.2)
    series = {"first": f_s["p"], "first_t": f_s["t"], "flown": s["p"], "t": s["t"], "intruder": intruder.position(s["t"]),
              "intruder_radius": intruder.radius, "splices": [e.t_splice for e in kept]}
    path = first.route.path
    return Scenario("dynamic_obstacle", flown, world, limits, path, planning_s, ours,
                    SECTION_5_4["dynamic_obstacle"], series, files)


def _arc_points(traj: Trajectory, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along traj every ``spacing`` metres of its arc (the last at its end) and their arc
    lengths (m)."""
    s = traj.sample(0.02)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(s["p"], axis=0), axis=1))])
    u = np.append(np.arange(0.0, arc[-1], spacing), arc[-1])
    return np.column_stack([np.interp(u, arc, s["p"][:, a]) for a in range(3)]), u


def _menger_curvature(p: np.ndarray) -> np.ndarray:
    """(M - 2,) 1/m: the curvature of the circle through each three consecutive points (the
    curvature of a polyline's interpolation at its vertices, in the limit)."""
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.linalg.norm(x, axis=1) for x in (b - a, c - b, a - c))
    u, w = b - a, c - a  # twice the triangle's area, |u x w|, by Lagrange's identity
    area2 = np.sqrt(np.maximum(np.einsum("ij,ij->i", u, u) * np.einsum("ij,ij->i", w, w)
                               - np.einsum("ij,ij->i", u, w) ** 2, 0.0))
    return 2.0 * area2 / np.maximum(ab * bc * ca, 1e-12)


def _in_corridor(points, corridor: Corridor, gamma_max: float):
    """The points in order, each clipped into a box of the corridor that follows (or is) the
    previous point's, with the corridor's own knots inserted where the box changes: (waypoints,
    boxes (one per segment), the indices of the given points among the waypoints). Every segment
    lies in one box, so a curve in its segment's box stays in the corridor. A point whose chord
    from the waypoint before it (or to the corridor knot after it) climbs steeper than
    gamma_max (rad) is left out: no trajectory through both could keep the climb bound."""
    tan_g = math.tan(gamma_max)

    def steep(a, b):
        return abs(b[2] - a[2]) > tan_g * np.linalg.norm(b[:2] - a[:2]) * 0.999

    def drop_back_to_reach(target):  # earlier given points that cannot reach target go
        while (steep(w[-1], target) or np.linalg.norm(target - w[-1]) < 1.0) and len(visit) > 1 \
                and visit[-1] == len(w) - 1:
            w.pop(), boxes.pop(), visit.pop()

    w, boxes, visit = [np.asarray(points[0], float)], [], [0]
    k = 0
    nb = len(corridor.boxes)
    last = len(points) - 1
    for n, q in enumerate(points[1:], start=1):
        inside = [j for j in range(k, nb) if corridor.contains(j, q)[0]]
        j = nb - 1 if n == last else (inside[0] if inside else max(k, _nearest_segment(corridor.waypoints, q)))
        while k < j:  # through the corridor's own knot between box k and box k + 1
            knot = corridor.waypoints[k + 1]
            drop_back_to_reach(knot)
            w.append(knot)
            boxes.append(corridor.boxes[k])
            k += 1
        b = corridor.boxes[k]
        q = np.clip(q, b[:3], b[3:])
        if n == last:  # the goal is always kept: the points before it give way
            drop_back_to_reach(q)
            if np.linalg.norm(q - w[-1]) < 1e-9:  # the goal is the corridor's last knot itself
                if visit[-1] != len(w) - 1:
                    visit.append(len(w) - 1)
                continue
        elif np.linalg.norm(q - w[-1]) < 1.0 or steep(w[-1], q):
            continue
        w.append(q)
        boxes.append(b)
        visit.append(len(w) - 1)
    return np.array(w), np.array(boxes), visit


def _nearest_segment(path, q) -> int:
    a, b = path[:-1], path[1:]
    d = b - a
    f = np.clip(np.einsum("ij,ij->i", q - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0.0, 1.0)
    return int(np.argmin(np.linalg.norm(a + f[:, None] * d - q, axis=1)))


def _judged_stats(traj, dt=0.02) -> dict:
    s = traj.sample(dt)
    k = Kinematics(s["v"], s["a"])
    cur, rate = k.curvature[k.judged()], np.degrees(k.heading_rate[k.judged_horizontally()])
    return {"kappa_max": float(cur.max()), "kappa_mean": float(cur.mean()),
            "heading_rate_max_deg_s": float(rate.max()), "heading_rate_mean_deg_s": float(rate.mean())}


def noisy_points(world=None, limits=None, seed: int = 0, spacing_m: float = 5.0, sigma_m: float = 8.0,
                 control_interval_m: float = 25.0) -> Scenario:
    """5.4.2: the clean leg's path sampled every spacing_m, N(0, sigma_m) noise on x, y and z
    (seeded; the two ends are known exactly), smoothed by a least-squares cubic B-spline with a
    knot every control_interval_m of arc (the paper's control point interval), sampled there,
    clipped into the clean path's corridor, and flown through by the corridor QP and the
    retiming (the smoothed points are the trajectory's knots)."""
    from scipy.interpolate import make_lsq_spline  # heavy (0.13 s): only this scenario needs it

    world, limits = _world_and_limits(world, limits)
    t0 = time.perf_counter()
    clean = clean_leg(world, limits)
    fixes, u = _arc_points(clean, spacing_m)
    rng = np.random.default_rng(seed)
    noisy = fixes + rng.normal(0.0, sigma_m, fixes.shape)
    noisy[[0, -1]] = fixes[[0, -1]]
    inner = np.arange(control_interval_m, u[-1] - 0.5 * control_interval_m, control_interval_m)
    knots = np.concatenate([[u[0]] * 4, inner, [u[-1]] * 4])
    spline = make_lsq_spline(u, noisy, knots, k=3)
    uk = np.append(np.arange(0.0, u[-1], control_interval_m), u[-1])
    smoothed = spline(uk)
    smoothed[[0, -1]] = fixes[[0, -1]]
    grid = world.grid.inflate(limits.inflation_radius)
    corridor = build_corridor(grid, clean.route.path, limits.z_band)
    w, boxes, visit = _in_corridor(smoothed, corridor, limits.gamma_max)
    traj = optimize(None, limits, corridor=Corridor(w, boxes), obstacles=world.boxes, visit=visit)
    baseline = {"L_m": path_metrics(noisy)["L"], "kappa_max": float(_menger_curvature(noisy).max())}
    s = traj.sample(0.05)
    deviation = float(np.max([np.linalg.norm(clean.position([0.0])[0] - s["p"][0])] + [
        np.min(np.linalg.norm(fixes - p, axis=1)) for p in s["p"]]))
    ours = {"L_m": float(traj.length()), "clean_L_m": float(clean.length()), "fixes": len(fixes), "duration_s": traj.duration,
            **_judged_stats(traj), "max_distance_from_clean_m": deviation, "knots": len(w),
            "baseline_polyline": baseline, "seed": seed}
    series = {"clean": clean.sample(0.2)["p"], "noisy": noisy, "smoothed": smoothed, "flown": s["p"], "t": s["t"]}
    return Scenario("noisy_points", traj, world, limits, w, time.perf_counter() - t0, ours, SECTION_5_4["noisy_points"],
                    series)


#: when the recovery is planned, s after the gust's peak: the first try, then a second and two later
GUST_RETRY_S = (0.0, 1.0, 2.0)


def wind_gust(world=None, limits=None, seed: int = 0, amplitude_m: float = 40.0, centre: float = 0.40,
              width: float = 0.10, sensor_sigma_m: float = 2.5, rejoin: float = 0.60) -> Scenario:
    """5.4.3: a crosswind pushes the vehicle off the clean leg, sideways in the horizontal
    plane by delta(s) = A exp(-(s - s_c)^2 / (2 sigma^2)) (s the arc length, s_c = centre L,
    sigma = width L); at the peak the vehicle measures its position with N(0, sensor_sigma_m)
    noise (seeded) and replans from that moving state (its velocity and acceleration on the
    displaced track) back to the clean path at rejoin L and on to D1. The trajectory is the
    recovery (what we plan); the push itself is the wind's."""
    world, limits = _world_and_limits(world, limits)
    t0 = time.perf_counter()
    clean = clean_leg(world, limits)
    s = clean.sample(0.02)
    t, p, v = s["t"], s["p"], s["v"]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    L = arc[-1]
    s_c, sigma = centre * L, width * L
    vh = v[:, :2] / np.maximum(np.linalg.norm(v[:, :2], axis=1), 1e-9)[:, None]
    normal = np.column_stack([-vh[:, 1], vh[:, 0], np.zeros(len(t))])  # to the left of the track
    delta = amplitude_m * np.exp(-((arc - s_c) ** 2) / (2.0 * sigma**2))
    pushed = p + delta[:, None] * normal
    k0 = int(np.searchsorted(arc, s_c))
    vel = np.gradient(pushed, t, axis=0)
    acc = np.gradient(vel, t, axis=0)
    rng = np.random.default_rng(seed)
    back = p[int(np.searchsorted(arc, rejoin * L))]
    grid = world.grid.inflate(limits.inflation_radius)
    tr0 = time.perf_counter()
    # a replan that cannot hold the bounds from that state is tried again from where the gust
    # has carried the vehicle a second later, with a new fix (each from a moving state)
    for attempt, delay in enumerate(GUST_RETRY_S):
        k = int(np.searchsorted(t, t[k0] + delay))
        measured = pushed[k] + rng.normal(0.0, sensor_sigma_m, 3)
        try:
            route = search_path(grid, [measured, back, world.points[GOAL_NAME]], limits)
            recovery = fly_route(world, grid, route, limits, start_state=MotionState(vel[k], acc[k]))
            break
        except (InfeasibleError, NoPathError):
            if attempt == len(GUST_RETRY_S) - 1:
                raise
    replan_s = time.perf_counter() - tr0
    r = recovery.sample(0.02)
    a_lat = Kinematics(r["v"], r["a"]).lateral_acceleration / G
    rec_p = recovery.sample(0.05)["p"]
    ours = {"L_m": float(recovery.length()), "duration_s": recovery.duration, "t_gust_peak_s": float(t[k0]),
            "t_replan_s": float(t[k]), "replan_attempts": attempt + 1,
            "deviation_max_m": float(np.linalg.norm(measured - p[k])), "push_max_m": float(delta.max()),
            "a_lat_max_g": float(a_lat.max()), "a_lat_rms_g": float(np.sqrt(np.mean(a_lat**2))),
            "threshold_g": limits.a_lat_max / G, "replan_s": replan_s, "seed": seed}
    series = {"clean": p[::10], "pushed": pushed[: k + 1: 10], "recovery": rec_p, "measured": measured,
              "a_lat_g": a_lat, "t": r["t"], "t_peak": float(t[k0])}
    return Scenario("wind_gust", recovery, world, limits, route.path, time.perf_counter() - t0, ours,
                    SECTION_5_4["wind_gust"], series)


SCENARIOS = {"dynamic_obstacle": dynamic_obstacle, "noisy_points": noisy_points, "wind_gust": wind_gust}
