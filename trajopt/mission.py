"""The delivery mission end to end (paper sections 1, 3.1 and 5.1): warehouse -> exit -> ascent
-> the delivery points in order -> back to the take-off point -> descent -> back through the
warehouse to the start, as one trajectory.

How the pieces join:

* **Legs** are searched on the grid of their own domain, inflated by the vehicle's bounding
  sphere plus the safety distance: indoors (1 m) start -> indoor goal and, on the way back,
  indoor goal -> start; outdoors (20 m) take-off -> D1 -> ... -> D6 -> take-off. Each leg is
  simplified by the collision-aware RDP and wrapped in a corridor of free boxes grown in its
  own grid and clipped to that domain's altitude band.
* **The boundary** (the world's ``exit``: indoor goal [95, 95, 1] -> transition point
  [100, 100, 5] -> take-off point [100, 100, 25]) is flown as given, not searched: a box
  around each of its two segments, as wide as ``boundary_margin`` allows while keeping the
  clearance from every real obstacle box, verified exactly (box-to-box distance). Its points
  are fixed knots of the trajectory.
* **The ascent column** (transition -> take-off, and the descent back) is vertical, so the
  climb-angle bound cannot apply there: the column's segment is exempt from it (in the QP and
  in the report) and has its own bounds instead, ``ascent_speed_max`` on |v_z| and
  ``ascent_accel_max`` on |a_z`` (``constraints.AscentSpeed``, ``AscentAcceleration``). The
  report's climb-angle row names the exempt windows. The turns between the inclined exit and
  the vertical column, and between the column and the first outdoor leg, happen inside the
  column's box.
* **Flights**: the trajectory stops at each delivery point (a parcel is released there; a
  hover time can be added), so the mission is a chain of rest-to-rest flights, each one
  corridor QP + retiming over every domain it crosses: the first runs start -> indoor goal ->
  transition -> take-off -> D1 in one optimisation, so it is continuous up to jerk across the
  indoor-outdoor junctions (the retiming writes C^3 pieces), with no stop there. With ``stop_at_deliveries=False`` the whole
  mission is one flight that passes through the delivery points.
* **The report** is computed on the joined trajectory: every bound of the limits on dense
  samples, the altitude band of each segment's domain, the clearance from every real obstacle
  box indoors and out, the corridor, the range (15 km) over the whole mission, and the ascent
  bounds in the columns.

The paper's Tables 5-7 report the indoor leg (start -> indoor goal), the outdoor route and
"overall" = indoor + outdoor; our mission also flies back through the warehouse, so the
summary gives the paper's parts and the whole mission separately.
"""

from __future__ import annotations

import logging
import math
import re
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from constraints import Limits, check, from_limits

from .corridor import Corridor, build_corridor
from .optimizer import InfeasibleError, optimize
from .trajectory import Trajectory

__all__ = ["MissionOptions", "MissionResult", "Leg", "plan_mission", "summary", "DEFAULT_ROUTE", "PAPER_HYBRID"]

log = logging.getLogger(__name__)

DEFAULT_ROUTE = ("D1", "D2", "D3", "D4", "D5", "D6")


@dataclass(frozen=True)
class MissionOptions:
    """What the mission flies (the task file's ``mission`` object).

    route: names of the world's points to deliver to, in order (default D1 ... D6, Table 2);
    stop_at_deliveries: come to rest at each delivery point (default True: a parcel is released
    there); hover_s: seconds to hover there (default 0; needs the stop); indoor_band,
    outdoor_band: altitude bands (m) of the two domains (the warehouse's 0.5-4.5 m under its
    5 m roof; outdoors 10-95 m, under the 100 m ceiling of the city model and over the lowest
    buildings' rooftop clutter); boundary_margin: how far (m) the boxes of the exit and the
    ascent column may reach around their segments.
    """

    route: tuple = DEFAULT_ROUTE
    stop_at_deliveries: bool = True
    hover_s: float = 0.0
    indoor_band: tuple = (0.5, 4.5)
    outdoor_band: tuple = (10.0, 95.0)
    boundary_margin: float = 4.0

    def __post_init__(self):
        if not isinstance(self.route, (list, tuple)) or not self.route or not all(isinstance(r, str) for r in self.route):
            raise ValueError(f"mission.route: expected a list of point names such as [\"D1\", \"D2\"], got {self.route!r}")
        for i in range(1, len(self.route)):
            if self.route[i] == self.route[i - 1]:
                raise ValueError(f"mission.route[{i}]: {self.route[i]!r} again right after itself (one visit is one stop)")
        object.__setattr__(self, "route", tuple(self.route))
        if not isinstance(self.stop_at_deliveries, bool):
            raise ValueError(f"mission.stop_at_deliveries: expected true or false, got {self.stop_at_deliveries!r}")
        for name, lo in (("hover_s", 0.0), ("boundary_margin", 0.5)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
                why = "the column needs room to turn between vertical and level flight" if lo else ""
                raise ValueError(f"mission.{name}: expected a number >= {lo:g}, got {v!r}" + (f" ({why})" if why else ""))
            object.__setattr__(self, name, float(v))
        if self.hover_s > 0 and not self.stop_at_deliveries:
            raise ValueError("mission.hover_s: a hover needs stop_at_deliveries true")
        for name in ("indoor_band", "outdoor_band"):
            band = getattr(self, name)
            try:
                lo, hi = (float(x) for x in band)
            except (TypeError, ValueError):
                raise ValueError(f"mission.{name}: expected [low, high] in metres, got {band!r}") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"mission.{name}: expected low < high, got {band!r}")
            object.__setattr__(self, name, (lo, hi))

    @classmethod
    def from_dict(cls, data, name: str = "mission") -> "MissionOptions":
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise ValueError(f"{name}: expected an object, got {type(data).__name__}")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{name}.{unknown[0]}: unknown field (known: {', '.join(sorted(known))})")
        return cls(**data)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(route=list(self.route), indoor_band=list(self.indoor_band), outdoor_band=list(self.outdoor_band))
        return d


@dataclass
class Leg:
    """One searched (or, for the boundary, given) part of the mission: ``name`` ("start ->
    indoor_goal"), ``domain`` ("indoor", "outdoor" or "boundary"), ``path`` (M, 3) m after
    RDP, ``search_s``, ``nodes_expanded``."""

    name: str
    domain: str
    path: np.ndarray
    search_s: float = 0.0
    nodes_expanded: int = 0


@dataclass
class MissionResult:
    """The planned mission.

    status "success" (a mission whose report fails raises instead); trajectory: the joined
    :class:`Trajectory` (its ``report`` is the whole mission's); legs: the :class:`Leg` list
    in flight order; flights: (name, t_start, t_end) s of each rest-to-rest flight; arrivals:
    point name -> [times, s] the trajectory is at that point (a point visited twice, such as
    the take-off point, has two); junctions: (name, t) s where the domain changes; columns:
    (t0, t1) s of the ascent and descent columns (exempt from the climb angle);
    planning_time_s: wall time of every stage (search, corridor, QP, NLP, retiming, checks).
    """

    status: str
    trajectory: Trajectory
    legs: list
    flights: list
    arrivals: dict
    junctions: list
    columns: list
    planning_time_s: float
    options: MissionOptions
    limits: Limits
    info: dict = field(default_factory=dict)

    @property
    def report(self):
        return self.trajectory.report

    def visited_points(self) -> np.ndarray:
        """(K, 3) m: start, the delivery points in order, start."""
        names = ["start", *self.info["route"], "start"]
        return np.array([self.info["points"][n] for n in names])

    def leg_path(self, *names) -> np.ndarray:
        """The polyline (M, 3) over the legs with these names, in flight order."""
        rows = []
        for leg in self.legs:
            if leg.name in names:
                p = np.asarray(leg.path, float)
                rows.append(p if not rows else p[1:])
        return np.vstack(rows)

    def path(self, domain: str | None = None) -> np.ndarray:
        """The planner's polyline (after RDP) over the legs of one domain (or all), (M, 3) m."""
        rows = []
        for leg in self.legs:
            if domain is not None and leg.domain != domain:
                continue
            p = np.asarray(leg.path, float)
            rows.append(p if not rows or not np.allclose(rows[-1][-1], p[0]) else p[1:])
        return np.vstack(rows) if rows else np.zeros((0, 3))


# ------------------------------------------------------------------ the boundary
def _box_gap(box, boxes) -> np.ndarray:
    """Euclidean distance (K,) from one box (6,) to each of boxes (K, 6)."""
    if len(boxes) == 0:
        return np.zeros(0)
    gap = np.maximum(np.maximum(boxes[:, :3] - box[3:], box[:3] - boxes[:, 3:]), 0.0)
    return np.linalg.norm(gap, axis=1)


def boundary_box(a, b, obstacles, radius: float, margin: float, z_band) -> np.ndarray:
    """The box (6,) around segment a-b grown by up to ``margin`` m on every side (halved until it
    keeps ``radius`` from every real obstacle box) and clipped to z_band; raises
    :class:`InfeasibleError` when the segment itself comes closer than radius to an obstacle."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    obstacles = np.asarray(obstacles, float).reshape(-1, 6)
    m = float(margin)
    while True:
        box = np.concatenate([lo - m, hi + m])
        box[2], box[5] = max(box[2], z_band[0]), min(box[5], z_band[1])
        gap = _box_gap(box, obstacles)
        if not len(gap) or gap.min() >= radius:
            return box
        if m < 1e-3:
            k = int(np.argmin(gap))
            raise InfeasibleError(
                f"boundary: the segment {a.tolist()} -> {b.tolist()} passes {gap[k]:.2f} m from obstacle box "
                f"{obstacles[k].tolist()}, closer than the {radius:.2f} m the vehicle needs", failed=["clearance"])
        m = m / 2 if m > 0.05 else 0.0


# ------------------------------------------------------------------ planning
def _check_world(world, route):
    names = {d.name for d in world.domains}
    if not {"indoor", "outdoor"} <= names:
        raise ValueError(f"world: a delivery mission needs an 'indoor' and an 'outdoor' domain; {world.name!r} has "
                         f"{', '.join(sorted(names))}")
    exits = [b for b in world.boundaries if set(b.between) == {"indoor", "outdoor"}]
    if not exits:
        raise ValueError(f"world: {world.name!r} has no boundary between 'indoor' and 'outdoor'")
    for name in ("start", *route):
        if name not in world.points:
            raise ValueError(f"mission.route: {name!r} is not a point of world {world.name!r} "
                             f"(points: {', '.join(sorted(world.points))})")
    path = np.asarray(exits[0].path, float)
    if len(path) != 3:
        raise ValueError("world: the exit boundary must be [indoor goal, transition point, take-off point]")
    return path


def plan_mission(world, limits: Limits | None = None, options: MissionOptions | None = None,
                 planner: dict | None = None, deliveries=None, dt_check: float = 0.02,
                 method: str = "qp") -> MissionResult:
    """Plan the delivery mission in a two-domain world (the built-in ``delivery``).

    limits: the vehicle's bounds (their h_min / h_max are replaced by the two domains' bands of
    ``options``); planner: ``{"algorithm": name, **options}`` for the legs (default the hybrid);
    deliveries: (K, 3) m delivery points to visit instead of ``options.route`` (named
    ``waypoints[i]`` in messages and arrivals); method: the optimiser of each flight (see
    :func:`trajopt.optimize`); "qp" by default, not "auto": on flights of 50-200 segments the
    NLP hit IPOPT's 2 s cap in every trial, and where the QP's curve bends tighter than R_min
    the retiming slows to below the 0.5 m/s at which curvature is judged.
    Raises ``search.NoPathError`` or :class:`InfeasibleError` when the mission cannot be flown,
    ValueError for bad input.
    """
    from search import NoPathError

    from .route import search_path

    t0 = time.perf_counter()
    limits = Limits() if limits is None else limits
    options = MissionOptions() if options is None else options
    if deliveries is not None:
        deliveries = np.asarray(deliveries, float)
        if deliveries.ndim != 2 or deliveries.shape[1] != 3 or not len(deliveries) or not np.isfinite(deliveries).all():
            raise ValueError(f"waypoints: expected delivery points [x, y, z], got shape {deliveries.shape}")
        route_names = [f"waypoints[{i}]" for i in range(len(deliveries))]
    else:
        route_names = list(options.route)
    exit_path = _check_world(world, () if deliveries is not None else options.route)
    indoor_goal, transition, takeoff = exit_path
    band_in, band_out = options.indoor_band, options.outdoor_band
    wide = replace(limits, h_min=min(band_in[0], band_out[0]), h_max=max(band_in[1], band_out[1]))
    radius = limits.inflation_radius
    obstacles = world.boxes
    start = np.asarray(world.points["start"], float)
    route = list(deliveries) if deliveries is not None else [np.asarray(world.points[r], float) for r in route_names]
    for name, p, band in [("start", start, band_in)] + [(r, q, band_out) for r, q in zip(route_names, route)]:
        if not band[0] <= p[2] <= band[1]:
            raise InfeasibleError(f"altitude: point {name} {p.tolist()} is outside its domain's band "
                                  f"[{band[0]:g}, {band[1]:g}] m", failed=["altitude"])

    # consecutive points of the outdoor route must differ (a zero-length leg has no direction)
    fields = [n if deliveries is not None else f"mission.route[{i}] ({n})" for i, n in enumerate(route_names)]
    stops = [("the take-off point", takeoff)] + list(zip(fields, route)) + [("the take-off point", takeoff)]
    for (na, a), (nb, b) in zip(stops[:-1], stops[1:]):
        if np.linalg.norm(np.asarray(a) - np.asarray(b)) < 1e-6:
            field, other = (nb, na) if nb != "the take-off point" else (na, nb)
            raise ValueError(f"{field}: the same point as {other} ({np.asarray(b).tolist()}); each delivery point must "
                             "differ from the point before it and from the take-off point")
    d = transition - indoor_goal
    exit_climb = math.degrees(math.atan2(abs(d[2]), math.hypot(d[0], d[1])))
    if exit_climb > limits.gamma_max_deg + 1e-9:
        raise InfeasibleError(f"climb_angle: the exit from the indoor goal {indoor_goal.tolist()} to the transition point "
                              f"{transition.tolist()} climbs at {exit_climb:.1f} deg, above limits.gamma_max_deg "
                              f"{limits.gamma_max_deg:g}", failed=["climb_angle"])

    # the legs, each on its own domain's inflated grid
    grids = {d: world.domain(d).grid.inflate(radius) for d in ("indoor", "outdoor")}
    bands = {"indoor": band_in, "outdoor": band_out}
    outdoor_points = [takeoff, *route, takeoff]
    outdoor_names = ["takeoff", *route_names, "takeoff"]
    legs = []
    stage = {"inflate_s": time.perf_counter() - t0, "search_s": 0.0, "corridor_s": 0.0}

    def searched(domain, pts, names):
        """(chain pieces, one per leg): each a Corridor plus its Leg."""
        ts = time.perf_counter()
        dlim = replace(limits, h_min=bands[domain][0], h_max=bands[domain][1])  # the planner's band

        def named(msg):  # search_path numbers the points of this domain's list: name them
            return re.sub(r"waypoints\[(\d+)\]", lambda m: names[int(m.group(1))], msg)

        try:
            ts = time.perf_counter()
            path, visit, info = search_path(grids[domain], pts, dlim, planner)
            stage["search_s"] += time.perf_counter() - ts
        except NoPathError as e:
            raise NoPathError(f"{domain}: {named(e.reason)}", e.status, e.partial) from None
        except ValueError as e:
            raise ValueError(f"{domain}: {named(str(e))}") from None
        out = []
        tc = time.perf_counter()
        for k in range(len(pts) - 1):
            piece = path[visit[k]:visit[k + 1] + 1]
            corridor = build_corridor(grids[domain], piece, bands[domain])
            leg = Leg(f"{names[k]} -> {names[k + 1]}", domain, piece, info[k]["time_s"], info[k]["nodes_expanded"])
            out.append((corridor, leg))
        stage["corridor_s"] += time.perf_counter() - tc
        log.debug("mission: %s legs searched and wrapped in %.3f s", domain, time.perf_counter() - ts)
        return out

    indoor_out = searched("indoor", [start, indoor_goal], ["start", "indoor_goal"])
    outdoor = searched("outdoor", outdoor_points, outdoor_names)
    indoor_back = searched("indoor", [indoor_goal, start], ["indoor_goal", "start"])
    # the boundary, flown as given
    z_boundary = (band_in[0], band_out[1])
    exit_box = boundary_box(indoor_goal, transition, obstacles, radius, options.boundary_margin, z_boundary)
    column_box = boundary_box(transition, takeoff, obstacles, radius, options.boundary_margin, z_boundary)

    def boundary(a, b, box, name):
        return Corridor(np.array([a, b]), box[None]), Leg(name, "boundary", np.array([a, b]))

    exit_out = boundary(indoor_goal, transition, exit_box, "indoor_goal -> transition")
    ascent = boundary(transition, takeoff, column_box, "transition -> takeoff (ascent)")
    descent = boundary(takeoff, transition, column_box, "takeoff -> transition (descent)")
    exit_in = boundary(transition, indoor_goal, exit_box, "transition -> indoor_goal")

    # the chain of pieces, then the flights: split at the delivery points when stopping there
    chain = indoor_out + [exit_out, ascent] + outdoor + [descent, exit_in] + indoor_back
    stops = set()
    if options.stop_at_deliveries:
        first = len(indoor_out) + 2
        stops = {first + k for k in range(len(route))}  # the piece after which the drone is at rest
    flights, current = [], []
    for k, piece in enumerate(chain):
        current.append(piece)
        if k in stops:
            flights.append(current)
            current = []
    flights.append(current)

    trajs, flight_rows, seg_bands, seg_boxes, columns, junctions, arrivals = [], [], [], [], [], [], {}
    t_offset = 0.0
    for f, pieces in enumerate(flights):
        w, boxes, exempt, visit, band_rows, kinds = [pieces[0][0].waypoints[0]], [], [], [0], [], []
        for corridor, leg in pieces:
            for i in range(len(corridor.boxes)):
                if leg.name.endswith("(ascent)") or leg.name.endswith("(descent)"):
                    exempt.append(len(boxes))
                boxes.append(corridor.boxes[i])
                w.append(corridor.waypoints[i + 1])
                band_rows.append(z_boundary if leg.domain == "boundary" else bands[leg.domain])
                kinds.append(leg.domain)
            visit.append(len(w) - 1)
        w, boxes = np.array(w), np.array(boxes)
        name = f"{pieces[0][1].name.split(' -> ')[0]} -> {pieces[-1][1].name.split(' -> ')[1].split(' ')[0]}"
        try:
            traj = optimize(None, wide, corridor=Corridor(w, boxes), obstacles=obstacles, climb_exempt=exempt,
                            visit=visit, dt_check=dt_check, method=method)
        except InfeasibleError as e:
            raise InfeasibleError(f"flight {name}: {e}", failed=e.failed, trajectory=e.trajectory) from None
        except ValueError as e:
            if not str(e).startswith("dt:"):
                raise
            # the flight is too long to check on dense samples: the limits make it crawl
            raise InfeasibleError(f"flight {name}: too long to check every {dt_check:g} s ({e}); check the limits "
                                  "(a tiny speed bound, such as ascent_speed_max, makes a very long flight)",
                                  failed=["duration"]) from None
        km = np.asarray(traj.info["knot_map"])  # input waypoint -> knot of the result
        knots = traj.knots + t_offset
        for i in range(len(boxes)):
            for j in range(km[i], km[i + 1]):
                seg_bands.append(band_rows[i])
            if i in exempt:
                columns.append((float(knots[km[i]]), float(knots[km[i + 1]])))
            if i > 0 and kinds[i] != kinds[i - 1]:
                junctions.append((f"{kinds[i - 1]} -> {kinds[i]}", float(knots[km[i]])))
        cb = traj.info.get("corridor")
        seg_boxes.extend(boxes[np.searchsorted(km, np.arange(traj.n_segments), side="right") - 1] if cb is None else cb)
        for (corridor, leg), k in zip(pieces, visit[1:]):
            end = leg.name.split(" -> ")[1].split(" ")[0]
            arrivals.setdefault(end, []).append(float(knots[km[k]]))
        trajs.append(traj)
        flight_rows.append((name, float(t_offset), float(t_offset + traj.duration)))
        t_offset += traj.duration
        if f < len(flights) - 1 and options.hover_s > 0:
            trajs.append(_hover(traj.position([traj.duration])[0], options.hover_s))
            p = trajs[-1].waypoints[0]
            seg_bands.append(band_out)
            seg_boxes.append(np.concatenate([p, p]))
            t_offset += options.hover_s
    arrivals.setdefault("start", []).insert(0, 0.0)
    joined = _join(trajs)
    windows = [(a, b) for a, b in columns]
    cons = from_limits(wide, boxes=obstacles, corridor=np.array(seg_boxes), knots=joined.knots, climb_exempt=windows,
                       bands=np.array(seg_bands))
    tc = time.perf_counter()
    joined.report = check(joined.sample_with_knots(dt_check), cons)
    stage["mission_check_s"] = time.perf_counter() - tc
    planning_s = time.perf_counter() - t0
    infos = [t.info for t in trajs if t.info.get("method") != "hover"]
    stage["qp_s"] = sum(i.get("qp_s", 0.0) for i in infos)
    stage["toppra_s"] = sum(i.get("toppra_s", 0.0) for i in infos)
    stage["time_map_s"] = sum(i.get("time_map", {}).get("time_s", 0.0) for i in infos)
    stage["retime_other_s"] = sum(i.get("retime_s", 0.0) for i in infos) - stage["toppra_s"] - stage["time_map_s"]
    stage["other_s"] = planning_s - sum(stage.values())
    legs = [leg for pieces in flights for _, leg in pieces]
    joined.info = {"method": "mission", "flights": len(flights), "planning_time_s": planning_s,
                   "flight_info": [t.info for t in trajs if t.info.get("method") != "hover"]}
    if not joined.report.ok:
        failed = joined.report.failed()
        detail = "; ".join(str(joined.report[n]) for n in failed)
        raise InfeasibleError(f"mission: bounds that do not hold on the joined trajectory: {detail}", failed=failed,
                              trajectory=joined)
    points = {"start": start, **dict(zip(route_names, route))}
    band_windows = []  # the altitude band in force over time, merged where it does not change
    for (lo, hi), a, b in zip(seg_bands, joined.knots[:-1], joined.knots[1:]):
        if band_windows and band_windows[-1][2:] == [float(lo), float(hi)]:
            band_windows[-1][1] = float(b)
        else:
            band_windows.append([float(a), float(b), float(lo), float(hi)])
    return MissionResult("success", joined, legs, flight_rows, arrivals, junctions, windows, planning_s, options, wide,
                         info={"search_s": sum(leg.search_s for leg in legs), "route": route_names,
                               "bands": band_windows, "stages": stage,
                               "points": points, "obstacles": obstacles, "outdoor_legs": [f"{a} -> {b}" for a, b in
                                                                  zip(outdoor_names[:-1], outdoor_names[1:])]})


def _hover(p, seconds) -> Trajectory:
    coeffs = np.zeros((1, 3, 8))
    coeffs[0, :, 0] = p
    return Trajectory(coeffs, [seconds], waypoints=np.array([p, p]), info={"method": "hover"})


def _join(trajs) -> Trajectory:
    """One trajectory from consecutive ones that meet at rest (coefficients are per segment in
    normalised time, so joining is stacking)."""
    coeffs = np.concatenate([t.coeffs for t in trajs])
    durations = np.concatenate([t.durations for t in trajs])
    w = [trajs[0].position([0.0])[0]]
    for t in trajs:
        w.extend(t.position(t.knots[1:]))
    return Trajectory(coeffs, durations, waypoints=np.array(w))


# ------------------------------------------------------------------ the summary
#: the paper's hybrid A*-APF rows (mean over its runs): Table 5 indoor, Table 6 outdoor,
#: Table 7 overall; "1-S" is the tables' smoothness column (it falls as paths get smoother).
#: Its text gives other figures for the outdoor row (6500.42 m, 40.1 turns, 34.7 deg) than
#: its Table 6 (6634.80 m, 45, 40.0 deg); we quote the table.
PAPER_HYBRID = {
    "indoor": {"L": 135.11, "N": 2383, "T": 0.656, "1-S": 0.0168, "C": 4.0, "A": 23.1},
    "outdoor": {"L": 6634.80, "N": 8379, "T": 0.969, "1-S": 0.0124, "C": 45.0, "A": 40.0},
    "overall": {"L": 6770.94, "N": 8920, "T": 1.409, "1-S": 0.0130, "C": 51.7, "A": 37.8},
}


def summary(m: MissionResult, dt: float = 0.05) -> dict:
    """The mission as plain data (JSON-ready): options, flights, arrivals, junctions, the climb-
    exempt columns, the altitude band in force over time (so the output can be re-checked per
    domain without trajopt), each leg with its metrics, the paper's parts (indoor: start -> indoor goal;
    outdoor: take-off -> deliveries -> take-off; overall: indoor + exit + ascent + outdoor, as
    the paper's Table 7 adds them) and the whole mission, and the payload figures on samples
    every dt seconds. Metrics are on the planner's polylines after RDP; T of a part is its
    legs' search time, T of the whole mission every stage (search, corridor, QP, NLP, retiming,
    checks)."""
    from .metrics import path_metrics, payload_metrics

    def row(points, T):
        r = path_metrics(points)
        return {"L": r["L"], "N": r["N"], "T": T, "S": r["S"], "1-S": 1.0 - r["S"], "C": r["C"], "A": r["A"]}

    legs = {leg.name: leg for leg in m.legs}
    outdoor_names = m.info["outdoor_legs"]
    indoor_names = ["start -> indoor_goal"]
    boundary_names = ["indoor_goal -> transition", "transition -> takeoff (ascent)"]
    parts = {
        "indoor": row(m.leg_path(*indoor_names), sum(legs[n].search_s for n in indoor_names)),
        "outdoor": row(m.leg_path(*outdoor_names), sum(legs[n].search_s for n in outdoor_names)),
        "overall": row(m.leg_path(*indoor_names, *boundary_names, *outdoor_names),
                       sum(legs[n].search_s for n in indoor_names + outdoor_names)),
        "whole mission": row(m.path(), m.planning_time_s),
    }
    s = m.trajectory.sample(dt)
    pay = payload_metrics(s, m.info.get("obstacles"))
    # walking pace in mid-air: below the 0.5 m/s at which curvature and heading rate are judged,
    # more than 5 m from every stop (tight corners the time map slows for)
    stops = np.array(list(m.info["points"].values()) + [m.trajectory.position([a])[0] for a, _ in m.columns])
    away = np.min(np.linalg.norm(s["p"][:, None, :] - stops[None], axis=2), axis=1) > 5.0
    slow_s = float(((np.linalg.norm(s["v"], axis=1) < 0.5) & away).sum() * dt)
    drift = 0.0
    for a, b in m.columns:
        p = m.trajectory.position(np.linspace(a, b, 2001))
        axis = m.trajectory.position([a])[0][:2]
        drift = max(drift, float(np.abs(p[:, :2] - axis).max()))  # per axis, as the box bounds it
    return {
        "options": m.options.to_dict(),
        "flights": [{"name": n, "t_start": a, "t_end": b} for n, a, b in m.flights],
        "arrivals": m.arrivals,
        "junctions": [{"between": n, "t": t} for n, t in m.junctions],
        "climb_exempt": [{"t_start": a, "t_end": b, "note": "vertical column: climb angle not judged; ascent_speed and "
                          "ascent_acceleration bound it"} for a, b in m.columns],
        "altitude_bands": [{"t_start": a, "t_end": b, "low": lo, "high": hi} for a, b, lo, hi in m.info["bands"]],
        "legs": [{"name": leg.name, "domain": leg.domain, "search_s": leg.search_s, "nodes_expanded": leg.nodes_expanded,
                  **row(leg.path, leg.search_s)} for leg in m.legs],
        "parts": parts,
        "paper_hybrid": PAPER_HYBRID,
        "payload": {"a_lat_max": pay["a_lat_max"], "swing_angle_max_deg": math.degrees(pay["swing_angle_max"]),
                    "heading_rate_max_deg_s": math.degrees(pay["heading_rate_max"]),
                    "climb_angle_max_deg": math.degrees(m.report["climb_angle"].worst),
                    "clearance_min": m.report["clearance"].worst, "speed_max": pay["speed_max"]},
        "slow_in_mid_air_s": slow_s,
        "column_drift_m": drift,
        "stages_s": m.info["stages"],
        "flight_time_s": m.trajectory.duration,
        "planning_time_s": m.planning_time_s,
    }
