"""``plan_mission``: the delivery mission as a short list of stages (see :mod:`trajopt.mission`
for how the pieces join). Each stage is a function; :func:`plan_mission` calls them in order:
:func:`validate`, :func:`search_legs`, :func:`boundary_pieces`, :func:`split_flights`,
:func:`fly` (one optimisation per flight; :func:`fly_mirrored` for a flight whose problem
mirrors an earlier one's: that flight reversed and checked), :func:`join_and_check`."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from constraints import (
    Altitude, InfeasibleError, InputError, Kinematics, Limits, NoPathError, Report, UnreachablePointError, check_time,
    from_limits, merged, time_limit,
)
from constraints.budget import TimeLimitError, time_left

from ..corridor import Corridor, build_corridor, merge_knots
from ..optimizer import MIN_WAYPOINT_SPACING, check_least_duration, check_range, optimize
from ..route import search_path, takes_reverse
from ..timing.stretch import report_of
from ..trajectory import Trajectory
from .boundary import boundary_box
from .options import MissionOptions
from .result import BandWindow, Flight, Junction, Leg, LegKind, MissionResult
from .workers import LoopJobs, Scheduler, resolve_workers

__all__ = ["plan_mission", "validate", "search_legs", "boundary_pieces", "split_flights", "fly", "join_and_check"]

log = logging.getLogger(__name__)


@dataclass
class _Mission:
    """What the stages share: the points (start, the exit's three, the route), the bands, the
    limits flown under (``wide``: the union band), the obstacles and the stage timings."""

    world: object
    limits: Limits
    wide: Limits
    options: MissionOptions
    start: np.ndarray
    indoor_goal: np.ndarray
    transition: np.ndarray
    takeoff: np.ndarray
    route_names: list
    route: list
    obstacles: np.ndarray
    stages: dict = field(default_factory=dict)

    @property
    def bands(self) -> dict:
        return {"indoor": self.options.indoor_band, "outdoor": self.options.outdoor_band,
                "boundary": (self.options.indoor_band[0], self.options.outdoor_band[1])}


def plan_mission(world, limits: Limits | None = None, options: MissionOptions | None = None,
                 planner: dict | None = None, deliveries=None, dt_check: float = 0.02,
                 method: str = "qp", time_limit_s: float | None = None, workers=1) -> MissionResult:
    """Plan the delivery mission in a two-domain world (the built-in ``delivery``).

    limits: the vehicle's bounds (their altitude band is replaced by the two domains' bands of
    ``options``); planner: ``{"algorithm": name, **options}`` for the legs (default the hybrid);
    deliveries: (K, 3) m delivery points to visit instead of ``options.route`` (named
    ``waypoints[i]`` in messages and arrivals); method: the optimiser of each flight (see
    :func:`trajopt.optimize`); "qp" by default, not "auto": on flights of 36-200 segments the
    NLP hit IPOPT's 2 s cap in every trial, and the QP's curve holds the curvature bound on the
    mission's flights by itself (no walking pace in mid-air in the example; the test holds it
    under 2 s).
    time_limit_s: stop cleanly (``constraints.TimeLimitError``, naming the stage) once planning
    has taken that long.
    workers: the legs are searched and the rest-to-rest flights planned on this many worker
    processes (:mod:`trajopt.mission.workers`; an int, or "auto" for one per CPU); 1, the
    default, plans them in this process, the flights after the search (or on one thread
    beside it, each as soon as its legs are searched, with :data:`FLIGHTS_ON_A_THREAD`). The
    result, and the error raised, are the same for any number of workers, with the flights on
    a thread or in line.
    Raises ``search.NoPathError`` or :class:`InfeasibleError` when the mission cannot be flown,
    :class:`InputError` for bad input.
    """
    workers = resolve_workers(workers)
    with time_limit(time_limit_s):
        return _plan_mission(world, limits, options, planner, deliveries, dt_check, method, workers)


def _plan_mission(world, limits, options, planner, deliveries, dt_check, method, workers) -> MissionResult:
    t0 = time.perf_counter()
    m = validate(world, Limits() if limits is None else limits, MissionOptions() if options is None else options,
                 deliveries, dt_check)
    exit_out, ascent, descent, exit_in = boundary_pieces(m)
    # the chain's layout is known before any search (one piece per leg): indoors out, the exit
    # and the ascent, outdoors, the descent and the entry, indoors back
    n_out, n_outdoor = 1, len(m.route) + 1
    i_exit = n_out  # the exit piece; the ascent follows it, D1 is reached after the piece after that
    i_descent = i_exit + 2 + n_outdoor
    chain = [None] * (i_descent + 2 + 1)
    chain[i_exit:i_exit + 2] = [exit_out, ascent]
    chain[i_descent:i_descent + 2] = [descent, exit_in]
    at_delivery = {i_exit + 2 + k for k in range(len(m.route))} if m.options.stop_at_deliveries else set()
    # a vertical column starts and ends at rest: the climb bound outside it allows no steeper
    # velocity, so turning into it at speed would swing the drone sideways inside it
    columns = {i_exit, i_exit + 1, i_descent - 1, i_descent} if m.options.vertical_columns else set()
    flights = split_flights(list(range(len(chain))), at_delivery | columns)  # of chain indices
    hover_after = [k < len(flights) - 1 and flights[k][-1] in at_delivery for k in range(len(flights))]
    firsts = (0, i_exit + 2, i_descent + 2)  # where each domain's pieces sit in the chain
    if workers > 1:
        flown, jobs = _on_workers(m, planner, chain, flights, firsts, dt_check, method, workers)
    else:
        runner = _Flights()
        # on one CPU a second thread only adds the lock's hand-overs; under a time limit the QPs
        # go to Clarabel through qpsolvers, whose warnings are caught process-wide
        thread = FLIGHTS_ON_A_THREAD and resolve_workers("auto") > 1 and time_left() is None
        jobs, submitted, problems = LoopJobs(runner, thread=thread), [], {}  # in the order handed over
        # the loop's order: each flight after its last leg's search (the columns' after the first), by index
        step = {}
        for k in SEARCH_ORDER:
            for i in range((n_out, n_outdoor, 1)[k]):
                step[firsts[k] + i] = len(step)

        def hand_over():  # every flight whose pieces are all searched (at first: the columns')
            ready = [f for f in range(len(flights)) if f not in submitted and all(chain[i] is not None for i in flights[f])]
            for f in ready:
                flight = [chain[i] for i in flights[f]]
                problems[f] = flight_problem(m, flight)
                key = max([step[i] for i in flights[f] if i in step], default=0), f
                jobs.submit((f, m, flight, dt_check, method, _mirror_of(problems, submitted, f)), key)
                submitted.append(f)

        def searched(k: int, pieces: list):
            # each flight is handed over as soon as its pieces are searched
            chain[firsts[k]:firsts[k] + len(pieces)] = pieces
            hand_over()

        try:
            hand_over()
            search_legs(m, planner, searched)
        except KeyboardInterrupt:
            jobs.stop(wait_running=False)
            raise
        except BaseException:  # a search's error comes first, as in the loop; the running flight ends first
            jobs.stop()
            raise
        # the flights were handed over in the order their pieces were searched; back to the chain's
        flown = dict(zip(submitted, jobs.results()))
        flown = [flown[f] for f in range(len(flights))]
    flights = [[chain[i] for i in fl] for fl in flights]
    return join_and_check(m, flights, flown, dt_check, t0, hover_after, jobs)


#: in one process (workers=1), True flies the flights on one thread beside the one that searches
#: the legs, each as soon as its legs are (:class:`~trajopt.mission.workers.LoopJobs`; the columns'
#: flights before the first search): the search's compiled kernels (the A*, the field, the
#: inflation) run without the GIL while a flight runs. Off by default: it paid only where the
#: second CPU was free. Alternating plans in one process (``benchmarks/flights_thread.py``):
#: in quiet spells 0.173 -> 0.160 s and 0.199 -> 0.180 s at the fastest (medians 0.190 -> 0.177
#: and 0.209 -> 0.193 s), the CPU time about 5 % more (the lock's hand-overs); with the second
#: CPU busy elsewhere, as on this project's shared machine most of the time, the same within
#: its noise or slower (medians 0.953x-1.116x, 4-28 % more CPU time). Where it is set the flights still run in
#: line on one CPU and under a time limit (the QPs then go to Clarabel through qpsolvers,
#: whose warnings are caught process-wide). In line or not, the flights run and fail as in the
#: loop's order (a search's error first, then the first flight's in the order handed over
#: after each search). ``MissionResult.info["flights_on_a_thread"]`` says which ran
FLIGHTS_ON_A_THREAD = False


class _Flights:
    """The flights in one process, in the order handed over: each a :func:`fly`, or a
    :func:`fly_mirrored` of the earlier flight it mirrors (which has flown by then)."""

    def __init__(self):
        self.flown: dict = {}

    def __call__(self, f: int, m, pieces, dt_check, method, mirror):
        if mirror is None:
            self.flown[f] = fly(m, pieces, dt_check, method)
        else:
            self.flown[f] = fly_mirrored(m, pieces, self.flown[mirror], dt_check, method)
        return self.flown[f]


def _mirror_of(problems: dict, earlier, f: int):
    """The first of the flights ``earlier`` (handed over before f) whose problem flight f's
    mirrors (:meth:`_Problem.mirrors`), or None."""
    return next((g for g in earlier if problems[f].mirrors(problems[g])), None)


def validate(world, limits: Limits, options: MissionOptions, deliveries, dt_check: float = 0.02) -> _Mission:
    """The world, the route and the points checked before any search: InputError for what is
    malformed, InfeasibleError for a point outside its band or an exit steeper than the bound."""
    if deliveries is not None:
        deliveries = np.asarray(deliveries, float)
        if deliveries.ndim != 2 or deliveries.shape[1] != 3 or not len(deliveries) or not np.isfinite(deliveries).all():
            raise InputError("waypoints", f"expected delivery points [x, y, z], got shape {deliveries.shape}")
        route_names = [f"waypoints[{i}]" for i in range(len(deliveries))]
    else:
        route_names = list(options.route)
    indoor_goal, transition, takeoff = _exit_path(world, () if deliveries is not None else options.route)
    band_in, band_out = options.indoor_band, options.outdoor_band
    wide = limits.with_band((min(band_in[0], band_out[0]), max(band_in[1], band_out[1])))
    start = np.asarray(world.points["start"], float)
    route = list(deliveries) if deliveries is not None else [np.asarray(world.points[r], float) for r in route_names]
    for name, p, band in [("start", start, band_in)] + [(r, q, band_out) for r, q in zip(route_names, route)]:
        if not band[0] <= p[2] <= band[1]:
            raise InfeasibleError(f"altitude: point {name} {p.tolist()} is outside its domain's band "
                                  f"[{band[0]:g}, {band[1]:g}] m", failed=["altitude"])
    # consecutive points of the outdoor route must differ (a zero-length leg has no direction)
    fields = [("waypoints", i) if deliveries is not None else ("mission", "route", i) for i in range(len(route))]
    stops = [(None, takeoff)] + list(zip(fields, route)) + [(None, takeoff)]
    for (fa, a), (fb, b) in zip(stops[:-1], stops[1:]):
        if np.linalg.norm(np.asarray(a) - np.asarray(b)) < MIN_WAYPOINT_SPACING:
            here, other = (fb, fa) if fb is not None else (fa, fb)
            what = "the take-off point" if other is None else _point_label(other, route_names, deliveries is None)
            name = f"{route_names[here[-1]]!r} is " if deliveries is None else ""
            raise InputError(here, f"{name}within {MIN_WAYPOINT_SPACING:g} m of {what} ({np.asarray(b).tolist()}); each delivery point "
                                   f"must be at least {MIN_WAYPOINT_SPACING:g} m from the point before it and from the "
                                   "take-off point")
    # the whole mission in straight lines: a lower bound on its length and (at v_max) its time
    tour = np.vstack([start, indoor_goal, transition, takeoff, *route, takeoff, transition, indoor_goal, start])
    check_range(tour, limits)
    hover = options.hover_s * len(route) if options.stop_at_deliveries else 0.0
    check_least_duration(tour, limits, dt_check, ("limits", "v_max"), hover, ("mission", "hover_s"), ("limits", "a_max"))
    exit_climb = math.degrees(Kinematics((transition - indoor_goal)[None]).climb_angle[0])
    if exit_climb > limits.gamma_max_deg + 1e-9:
        raise InfeasibleError(f"climb_angle: the exit from the indoor goal {indoor_goal.tolist()} to the transition point "
                              f"{transition.tolist()} climbs at {exit_climb:.1f} deg, above limits.gamma_max_deg "
                              f"{limits.gamma_max_deg:g}", failed=["climb_angle"])
    return _Mission(world, limits, wide, options, start, indoor_goal, transition, takeoff, route_names, route,
                    world.boxes)


def _point_label(field_path, route_names, named) -> str:
    i = field_path[-1]
    return f"mission.route[{i}] ({route_names[i]})" if named else f"waypoints[{i}]"


def _exit_path(world, route):
    """The exit boundary's [indoor goal, transition point, take-off point] (3, 3) m."""
    names = {d.name for d in world.domains}
    if not {"indoor", "outdoor"} <= names:
        raise InputError("world", f"a delivery mission needs an 'indoor' and an 'outdoor' domain; {world.name!r} has "
                                  f"{', '.join(sorted(names))}")
    exits = [b for b in world.boundaries if set(b.between) == {"indoor", "outdoor"}]
    if not exits:
        raise InputError("world", f"{world.name!r} has no boundary between 'indoor' and 'outdoor'")
    for name in ("start", *route):
        if name not in world.points:
            raise InputError(("mission", "route"), f"{name!r} is not a point of world {world.name!r} "
                                                   f"(points: {', '.join(sorted(world.points))})")
    path = np.asarray(exits[0].path, float)
    if len(path) != 3:
        raise InputError("world", "the exit boundary must be [indoor goal, transition point, take-off point]")
    return path


def search_legs(m: _Mission, planner, searched=None) -> tuple[list, list, list]:
    """The searched legs, each on its own domain's inflated grid, as (Corridor, Leg) pieces:
    indoors out, outdoors (take-off -> the deliveries -> take-off), indoors back. A leg whose
    opposite (the same domain, its start and goal swapped) came before it is that leg
    reversed, without a search (:func:`_mirrored`: the way back indoors).
    searched(k, pieces): called for domain k (0, 1, 2) each time one more of its legs is
    searched, with its pieces so far (so a flight can start before its domain's last leg is)."""
    grids, parts = _search_setup(m)
    out = [[] for _ in parts]
    done = {}  # (domain, start, goal) -> (that leg's piece, whether it may be taken reversed)
    for k in SEARCH_ORDER:
        kind, pts, names = parts[k]
        for i in range(len(pts) - 1):
            opposite = done.get(_leg_key(kind, pts[i + 1], pts[i])) if takes_reverse(planner) else None
            if opposite is not None and opposite[1]:
                _mirrored(m, grids, kind, names[i:i + 2], opposite[0], out[k])
                reverses = True
            else:
                route, seconds = search_leg(grids[kind.value], pts[i:i + 2], m.limits.with_band(m.bands[kind.value]),
                                            planner, names[i:i + 2], kind.value)
                m.stages["search_s"] += seconds
                _wrap(m, grids, kind, names[i:i + 2], route, out[k])
                reverses = _reverses(route)
            done[_leg_key(kind, pts[i], pts[i + 1])] = out[k][-1], reverses
            if searched is not None:
                searched(k, list(out[k]))
    return tuple(out)


def _reverses(route) -> bool:
    """Whether a searched leg may be taken reversed by its opposite (:func:`_mirrored`): its
    search left the cells for that (``global_cells``: an exact search whose moves and turn
    penalty are symmetric, not re-planned for the range)."""
    return route.legs[0].global_cells is not None


def _leg_key(kind: LegKind, a, b) -> tuple:
    """A leg's (domain, start, goal): the key its opposite leg finds it by."""
    return kind.value, tuple(np.asarray(a, float).tolist()), tuple(np.asarray(b, float).tolist())


def _mirrored(m: _Mission, grids, kind: LegKind, names, opposite: tuple, out: list):
    """The leg from names[0] to names[1] as its opposite's piece (Corridor, Leg) reversed, after
    the domain's pieces so far (out): its path (after the planner's refinement and RDP) and its
    boxes in reverse order, without a search (0 states expanded). Taken where the opposite's
    search was exact with a symmetric objective (:func:`_reverses`; :func:`search.moves.reversible`:
    its optimum reversed is an optimum of the way back), else the leg is searched; the refinement
    (the APF's corner rounding) is not symmetric, so the way back is the way out's path, not
    the one the refinement would make from the other end, and the flight over it is the way
    out's flight mirrored where its problem is (:func:`_mirror_of`). Should the domain's last
    piece end elsewhere than the opposite starts (the planner rounds points its own way), the
    path starts there and its corridor is built anew."""
    tc = time.perf_counter()
    corridor, leg = opposite
    path = leg.path[::-1].copy()
    if out and not np.array_equal(out[-1][1].path[-1], path[0]):
        path[0] = out[-1][1].path[-1]
        corridor = _leg_corridor(grids[kind.value], path, m.bands[kind.value])
    else:
        corridor = Corridor(corridor.waypoints[::-1].copy(), corridor.boxes[::-1].copy())
    out.append((corridor, Leg(kind, names[0], names[1], path, 0.0, 0)))
    m.stages["corridor_s"] += time.perf_counter() - tc


#: the order the domains' legs are searched in (0 indoors out, 1 outdoors, 2 indoors back):
#: both indoor legs first, so that their flights, the two longest, are handed to the workers
#: before the outdoor ones and do not start last
SEARCH_ORDER = (0, 2, 1)


def _search_setup(m: _Mission):
    """The domains' inflated grids and the legs' (kind, points, names) of each domain."""
    t0 = time.perf_counter()
    radius = m.limits.inflation_radius
    grids = {d: m.world.domain(d).grid.inflate(radius) for d in ("indoor", "outdoor")}
    m.stages.update(inflate_s=time.perf_counter() - t0, search_s=0.0, corridor_s=0.0)
    outdoor_names = ["takeoff", *m.route_names, "takeoff"]
    parts = [(LegKind.INDOOR, [m.start, m.indoor_goal], ["start", "indoor_goal"]),
             (LegKind.OUTDOOR, [m.takeoff, *m.route, m.takeoff], outdoor_names),
             (LegKind.INDOOR, [m.indoor_goal, m.start], ["indoor_goal", "start"])]
    return grids, parts


def search_leg(grid, pts, limits: Limits, planner, names, domain: str):
    """One leg's search on its domain's inflated grid (a worker's job, or the loop's): (the
    :class:`~trajopt.route.Route`, its seconds); errors name the domain."""
    ts = time.perf_counter()
    try:
        route = search_path(grid, pts, limits, planner, names=names)
    except NoPathError as e:
        raise e.within(domain) from None
    except (InputError, UnreachablePointError) as e:
        raise e if e.path[:1] == ("planner",) else e.within(domain) from None
    return route, time.perf_counter() - ts


def _leg_corridor(grid, path, band) -> Corridor:
    """A leg's corridor, the knots that only split it dropped (:func:`trajopt.corridor.merge_knots`)."""
    return merge_knots(build_corridor(grid, path, band))


def _wrap(m: _Mission, grids, kind: LegKind, names, route, out: list):
    """A searched leg as a (Corridor, Leg) piece after the domain's pieces so far (out), whose
    last it starts exactly where it ends (the planner's own rounding of the point)."""
    tc = time.perf_counter()
    path = route.path
    if out:
        path = path.copy()
        path[0] = out[-1][1].path[-1]
    corridor = _leg_corridor(grids[kind.value], path, m.bands[kind.value])
    out.append((corridor, Leg(kind, names[0], names[1], path, route.legs[0].time_s, route.legs[0].nodes_expanded)))
    m.stages["corridor_s"] += time.perf_counter() - tc


def _on_workers(m: _Mission, planner, chain: list, flights: list, firsts: tuple, dt_check: float, method: str,
                workers: int):
    """The legs searched and the flights flown on the worker processes
    (:class:`~trajopt.mission.workers.Scheduler`): every leg's search at once (each is
    independent of the others), except a leg whose opposite comes before it in the loop's
    order (the way back indoors; outdoors a route that goes back along a leg), which is that
    leg reversed (:func:`_mirrored`) once it is wrapped; then each flight as soon as its legs
    are back, the longest first (:func:`_flight_cost`). This process only wraps the legs in
    corridors, in order within each domain (each leg starts where the one before ended), hands
    the flights over, and makes a flight that mirrors one handed over before it once that one
    is back (:func:`fly_mirrored`: a reversal and a check, about a millisecond, while the
    workers fly on). Returns (the flights' results in chain order, the scheduler)."""
    grids, parts = _search_setup(m)
    carried = replace(m, world=None, stages={})  # a worker needs what a flight reads, not the world's grids
    sched = Scheduler(workers)
    where, keys, opposite_of = [], {}, {}  # opposite_of: leg -> the earlier leg it may be the reverse of

    def submit_search(j):
        k, i = where[j]
        kind, pts, names = parts[k]
        sched.submit(("search", j), search_leg,
                     (grids[kind.value], pts[i:i + 2], m.limits.with_band(m.bands[kind.value]), planner,
                      names[i:i + 2], kind.value), priority=(0, j), order=(0, j))

    for k in SEARCH_ORDER:  # the searches first: they unlock the flights
        kind, pts, names = parts[k]
        for i in range(len(pts) - 1):
            j = len(where)
            where.append((k, i))
            opposite = keys.get(_leg_key(kind, pts[i + 1], pts[i]))
            keys[_leg_key(kind, pts[i], pts[i + 1])] = j
            if opposite is not None and takes_reverse(planner):
                opposite_of[j] = opposite  # its opposite reversed, or searched once that is known not to reverse
            else:
                submit_search(j)
    routes = [[None] * (len(p[1]) - 1) for p in parts]
    out = [[] for _ in parts]
    pieces_of, reverses, problems, flown, started, waiting = {}, {}, {}, {}, [], {}  # waiting: flight -> its mirrors
    step = {kj: j for j, kj in enumerate(where)}  # the loop's order of the legs' searches
    legs_at = {firsts[k] + i: (k, i) for k, i in where}  # chain index -> leg

    def flight_order(f):
        # the loop hands a flight over after its last leg's search (the columns' after the
        # first search) and flies them in that order after every search
        return 1, max([step[legs_at[i]] for i in flights[f] if i in legs_at], default=0), f

    def submit_flight(f, pieces):
        sched.submit(("flight", f), fly, (carried, pieces, dt_check, method), priority=(1, -_flight_cost(pieces), f),
                     order=flight_order(f))

    def hand_over():  # every flight whose pieces are all searched (at first: the columns')
        for f in range(len(flights)):
            if f not in started and all(chain[i] is not None for i in flights[f]):
                pieces = [chain[i] for i in flights[f]]
                problems[f] = flight_problem(m, pieces)
                mirror = _mirror_of(problems, started, f)
                started.append(f)
                if mirror is None:
                    submit_flight(f, pieces)
                elif mirror in flown:
                    fly_here(f, pieces, flown[mirror])
                else:
                    waiting.setdefault(mirror, []).append((f, pieces))

    def fly_here(f, pieces, original):
        # a mirrored flight is a reversal and a check, about a millisecond: here, while the
        # workers fly on (on a worker it waited for a free one, and the last flight's mirror
        # added a round trip after it), in its turn should it fail
        order = flight_order(f)
        if sched.stopped(order):
            return
        try:
            flown[f] = fly_mirrored(m, pieces, original, dt_check, method)
        except TimeLimitError:  # this process's own time limit: at once, as the loop raises it
            raise
        except Exception as e:
            sched.fail(order, e)
            return
        for g, more in waiting.pop(f, ()):  # a flight that mirrors this mirror (a route back and forth)
            fly_here(g, more, flown[f])

    def wrap_ready():  # each domain's legs in order, as far as they are back (a mirror once its opposite is wrapped)
        grown = False
        for k in range(len(parts)):
            kind, _, names = parts[k]
            n0 = len(out[k])
            while len(out[k]) < len(routes[k]):
                n = len(out[k])
                j = step[(k, n)]
                if sched.stopped((0, j)):
                    break
                if j in opposite_of and opposite_of[j] in pieces_of and not reverses[opposite_of[j]]:
                    del opposite_of[j]  # its opposite's search may not be taken reversed: searched, as the loop does
                    submit_search(j)
                if routes[k][n] is None and opposite_of.get(j) not in pieces_of:
                    break
                try:
                    if j in opposite_of:
                        _mirrored(m, grids, kind, names[n:n + 2], pieces_of[opposite_of[j]], out[k])
                        reverses[j] = True
                    else:
                        _wrap(m, grids, kind, names[n:n + 2], routes[k][n], out[k])
                        reverses[j] = _reverses(routes[k][n])
                except Exception as e:  # raised in its turn: after what the loop would have raised before it
                    sched.fail((0, j), e)
                    break
                pieces_of[j] = out[k][-1]
            if len(out[k]) > n0:
                chain[firsts[k]:firsts[k] + len(out[k])] = out[k]
                grown = True
        return grown

    try:
        hand_over()
        while (done := sched.next_done()) is not None:
            (what, j), result = done
            if what == "flight":
                flown[j] = result
                for f, pieces in waiting.pop(j, ()):
                    fly_here(f, pieces, result)
                continue
            k, i = where[j]
            route, seconds = result
            routes[k][i] = route
            m.stages["search_s"] += seconds
            while wrap_ready():  # a mirror in one domain may wait for a leg of another
                hand_over()
    except BaseException:  # this process's own error (the time limit, an interrupt): stop the workers' calls
        sched.cancel()
        raise
    log.debug("mission: searched and flown on %d workers in %.3f s", workers, sched.span_s)
    return [flown[f] for f in range(len(flights))], sched


def _flight_cost(pieces: list) -> float:
    """About the milliseconds a flight takes to plan (to start the longest first): its work grows
    with its length (the time map and the checks read it every 0.02 s) and with its boxes (the
    QP's pieces), over a fixed part (a least-squares fit to the delivery mission's nine
    optimised flights, warm in one process: the indoor flight, 163 m and 36 boxes, 13.3 ms;
    the city's 775-1368 m with 3-7 boxes 8.1-15.5 ms; the ascent, 20 m, 4.0 ms; the model
    gives 12.5, 8.6-12.8 and 2.7 ms, and ranks the indoor flight second, after the longest
    city flight, as they ran. The model before it, 60 m or 3 boxes a millisecond with nothing
    fixed, ranked the indoor flight after every city flight, so it started last)."""
    length = sum(float(np.linalg.norm(np.diff(leg.path, axis=0), axis=1).sum()) for _, leg in pieces)
    return 2.3 + length / 140.0 + sum(len(c.boxes) for c, _ in pieces) / 4.0


def boundary_pieces(m: _Mission) -> tuple:
    """The boundary flown as given: exit, ascent, descent and entry, each a (Corridor, Leg)
    with the verified box of its segment."""
    radius, margin, band = m.limits.inflation_radius, m.options.boundary_margin, m.bands["boundary"]
    exit_box = boundary_box(m.indoor_goal, m.transition, m.obstacles, radius, margin, band)
    column_box = boundary_box(m.transition, m.takeoff, m.obstacles, radius, margin, band)

    def piece(kind, a, b, na, nb, box):
        return Corridor(np.array([a, b]), box[None]), Leg(kind, na, nb, np.array([a, b]))

    return (piece(LegKind.EXIT, m.indoor_goal, m.transition, "indoor_goal", "transition", exit_box),
            piece(LegKind.ASCENT, m.transition, m.takeoff, "transition", "takeoff", column_box),
            piece(LegKind.DESCENT, m.takeoff, m.transition, "takeoff", "transition", column_box),
            piece(LegKind.ENTRY, m.transition, m.indoor_goal, "transition", "indoor_goal", exit_box))


def split_flights(chain: list, stops) -> list:
    """The chain of pieces cut into rest-to-rest flights after each piece whose index is in
    ``stops`` (none: one flight that passes through)."""
    flights, current = [], []
    for k, piece in enumerate(chain):
        current.append(piece)
        if k in stops and k < len(chain) - 1:
            flights.append(current)
            current = []
    flights.append(current)
    return flights


def _last_piece(flights: list, k: int) -> int:
    """The chain index of flight k's last piece."""
    return sum(len(f) for f in flights[:k + 1]) - 1


@dataclass
class _Flown:
    """One flight optimised: its trajectory, and per input segment the band and domain."""

    name: str
    trajectory: Trajectory
    band_rows: list
    kinds: list
    exempt: list
    visit: list
    pieces: list
    band_checks: list = field(default_factory=list)  # each domain's altitude band on the flight's report samples


#: the joints at which a flight passes from one piece into the next without being held to the
#: point itself: where an indoor leg meets the exit bay. The indoor goal only ends the search of
#: the indoor leg; held there, the curve had to turn 52 deg into the 29.5 deg exit climb at the
#: point, at about 1 m radius, flown at walking pace (8 s over the mission). Free, the knot
#: moves within the two pieces' boxes and the turn is rounded above R_min.
FREE_JOINTS = {(LegKind.INDOOR, LegKind.EXIT), (LegKind.ENTRY, LegKind.INDOOR)}


@dataclass
class _Problem:
    """What one flight's optimisation is given, read off its pieces: the waypoints (M, 3) m
    and boxes (M - 1, 6) m, the segments in a column (exempt), the knot where each piece ends
    (ends, after the first waypoint), those free in their boxes at the :data:`FREE_JOINTS`
    (free; the others it must pass through), and per segment the altitude band and the domain."""

    name: str
    w: np.ndarray
    boxes: np.ndarray
    exempt: list
    ends: list
    free: set
    band_rows: list
    kinds: list

    @property
    def visit(self) -> list:
        """The knots the flight passes through: the first and every piece's end but the free."""
        return [k for k in self.ends if k not in self.free]

    def mirrors(self, other: "_Problem") -> bool:
        """Whether this problem is other's flown backwards: the same waypoints and boxes in
        reverse order, each segment with the band of its mirror, the columns, the visited and
        the free knots mirrored (so, under bounds on magnitudes, other's trajectory reversed
        is this one's optimum: :meth:`trajopt.trajectory.Trajectory.reversed`)."""
        n = len(self.boxes)
        return (self.w.shape == other.w.shape and np.array_equal(self.w, other.w[::-1])
                and np.array_equal(self.boxes, other.boxes[::-1])
                and self.band_rows == other.band_rows[::-1] and self.kinds == other.kinds[::-1]
                and sorted(self.exempt) == sorted(n - 1 - i for i in other.exempt)
                and sorted(self.ends) == sorted(n - i for i in other.ends)
                and self.free == {n - i for i in other.free})


def flight_problem(m: _Mission, pieces: list) -> _Problem:
    """The :class:`_Problem` of a rest-to-rest flight over its pieces (each piece's boxes and
    waypoints as blocks: row by row it took a tenth of a millisecond a flight, twice)."""
    w, boxes, exempt, ends, band_rows, kinds = [pieces[0][0].waypoints[:1]], [], [], [0], [], []
    free, n = set(), 0
    for p, (corridor, leg) in enumerate(pieces):
        k = len(corridor.boxes)
        if leg.kind.in_column:
            exempt.extend(range(n, n + k))
        boxes.append(corridor.boxes)
        w.append(corridor.waypoints[1:k + 1])
        band_rows.extend([tuple(m.bands[leg.domain])] * k)
        kinds.extend([leg.domain] * k)
        n += k
        ends.append(n)
        if p + 1 < len(pieces) and (leg.kind, pieces[p + 1][1].kind) in FREE_JOINTS:
            free.add(n)
    return _Problem(f"{pieces[0][1].start} -> {pieces[-1][1].end}", np.concatenate(w), np.concatenate(boxes), exempt,
                    ends, free, band_rows, kinds)


def fly(m: _Mission, pieces: list, dt_check: float, method: str) -> _Flown:
    """One rest-to-rest flight over its pieces as one corridor QP + retiming. The flight passes
    through each piece's end point, except at the :data:`FREE_JOINTS`, where the knot is free
    within the pieces' boxes."""
    pb = flight_problem(m, pieces)
    check_time(f"flight {pb.name}")
    try:
        traj = optimize(None, m.wide, corridor=Corridor(pb.w, pb.boxes), obstacles=m.obstacles, climb_exempt=pb.exempt,
                        visit=pb.visit, keep=sorted(pb.free), dt_check=dt_check, method=method,
                        segment_bands=pb.band_rows)
    except InfeasibleError as e:
        raise e.within(f"flight {pb.name}") from None
    except InputError as e:
        if e.field != "dt":
            raise
        # the flight is too long to check on dense samples: the limits make it crawl
        raise InfeasibleError(f"flight {pb.name}: too long to check every {dt_check:g} s ({e}); check the limits "
                              "(a tiny speed bound, such as ascent_speed_max, makes a very long flight)",
                              failed=["duration"]) from None
    return _flown(pb, traj, pieces)


def _flown(pb: _Problem, traj: Trajectory, pieces: list) -> _Flown:
    # each domain's band was checked on the flight's own report samples (segment_bands): its rows
    bands = [traj.report[n] for n in Altitude.names]
    return _Flown(pb.name, traj, pb.band_rows, pb.kinds, pb.exempt, pb.ends, pieces, bands)


def fly_mirrored(m: _Mission, pieces: list, original: _Flown, dt_check: float, method: str) -> _Flown:
    """A flight whose problem mirrors an earlier one's (:meth:`_Problem.mirrors`: the descent
    the ascent's, the way back indoors the way out's) as that flight's trajectory reversed in
    time, checked on its own samples (every dt_check s and every knot) against the same
    bounds: every bound of the mission is on a magnitude, so the reversed curve holds them
    where the original does, and the minimum-snap QP and the retiming, symmetric under time
    reversal, would give it up to their tolerances. Where the check finds a bound broken
    between the original's samples, the flight is optimised on its own (:func:`fly`)."""
    t0 = time.perf_counter()
    pb = flight_problem(m, pieces)
    check_time(f"flight {pb.name}")
    traj = original.trajectory.reversed()
    bands = np.repeat(np.array(pb.band_rows, float), np.diff(traj.knot_map), axis=0)
    tc = time.perf_counter()
    traj.report = report_of(traj, m.wide, m.obstacles, traj.corridor, traj.climb_exempt, dt_check, bands=bands)[0]
    if not traj.report.ok:
        log.info("flight %s: the reversed %s fails %s; optimised on its own", pb.name, original.name,
                 ", ".join(traj.report.failed()))
        return fly(m, pieces, dt_check, method)
    end = time.perf_counter()
    traj.info["mirror_of"] = original.name
    traj.timings = {"retime": end - tc, "optimize": end - t0}  # the check is the retiming's part
    return _flown(pb, traj, pieces)


def join_and_check(m: _Mission, flights: list, flown: list, dt_check: float, t0: float, hover_after: list,
                   jobs: LoopJobs | Scheduler | None = None) -> MissionResult:
    """The flights (and hovers, after the flights that end at a delivery point: hover_after
    (F,) bool; jobs: the :class:`~trajopt.mission.workers.LoopJobs` or
    :class:`~trajopt.mission.workers.Scheduler` that flew them, for their wall time) stacked
    into one trajectory, the arrivals, junctions, columns and bands in the joined time, and the
    report of every bound on the whole mission."""
    trajs, flight_rows, seg_bands, seg_boxes, columns, junctions, arrivals = [], [], [], [], [], [], {}
    t_offset, prev_kind = 0.0, None
    for f, fl in enumerate(flown):
        traj = fl.trajectory
        km = np.asarray(traj.knot_map)  # input segment start -> knot of the result
        knots = traj.knots + t_offset
        # each input segment's band for every piece of the result that it became
        seg_bands.append(np.repeat(np.array(fl.band_rows, float).reshape(-1, 2), np.diff(km), axis=0))
        for i in range(len(fl.band_rows)):
            if i in fl.exempt:
                columns.append((float(knots[km[i]]), float(knots[km[i + 1]])))
            if prev_kind is not None and fl.kinds[i] != prev_kind:  # within a flight or where one meets the next
                junctions.append(Junction(f"{prev_kind} -> {fl.kinds[i]}", float(knots[km[i]])))
            prev_kind = fl.kinds[i]
        seg_boxes.append(np.asarray(traj.corridor, float).reshape(-1, 6))
        for (_, leg), k in zip(fl.pieces, fl.visit[1:]):
            arrivals.setdefault(leg.end, []).append(float(knots[km[k]]))
        trajs.append(traj)
        flight_rows.append(Flight(fl.name, float(t_offset), float(t_offset + traj.duration)))
        t_offset += traj.duration
        if hover_after[f] and m.options.hover_s > 0:
            trajs.append(Trajectory.hover(traj.position([traj.duration])[0], m.options.hover_s))
            p = trajs[-1].waypoints[0]
            seg_bands.append(np.array([m.options.outdoor_band], float))
            seg_boxes.append(np.concatenate([p, p])[None])
            t_offset += m.options.hover_s
    arrivals.setdefault("start", []).insert(0, 0.0)
    joined = Trajectory.joined(trajs)
    seg_boxes, seg_bands = np.concatenate(seg_boxes), np.concatenate(seg_bands)
    cons = from_limits(m.wide, boxes=m.obstacles, corridor=seg_boxes, knots=joined.knots,
                       climb_exempt=columns, bands=seg_bands)
    check_time("mission check")
    tc = time.perf_counter()
    joined.report = mission_report([fl.trajectory.report for fl in flown], [fl.band_checks for fl in flown],
                                   [f.t_start for f in flight_rows], cons)
    joined.corridor = seg_boxes.copy()
    m.stages["mission_check_s"] = time.perf_counter() - tc
    planning_s = time.perf_counter() - t0
    workers = 1 if jobs is None else jobs.workers
    _stage_times(m.stages, [fl.trajectory for fl in flown], planning_s, jobs)
    joined.timings = {"planning": planning_s}
    if not joined.report.ok:
        failed = joined.report.failed()
        detail = "; ".join(str(joined.report[n]) for n in failed)
        raise InfeasibleError(f"mission: bounds that do not hold on the joined trajectory: {detail}", failed=failed,
                              trajectory=joined)
    return MissionResult(joined, [leg for pieces in flights for _, leg in pieces], flight_rows,
                         [fl.trajectory for fl in flown], arrivals, junctions, columns,
                         _band_windows(seg_bands, joined.knots), list(m.route_names),
                         {"start": m.start, **dict(zip(m.route_names, m.route))}, m.obstacles, planning_s, m.stages,
                         m.options, m.wide, workers=workers,
                         info={"flights_on_a_thread": bool(getattr(jobs, "thread", False))})


def mission_report(reports: list, band_checks: list, starts: list, cons: list):
    """The report of every bound on the whole mission, checked once per flight: each flight was
    checked on its own dense samples (every dt_check s and every knot) against the same
    limits, obstacles, corridor and columns, so the mission's worst values are the flights'
    worst (:func:`constraints.merged`; the range adds up, the hovers are at rest at a flight's
    end). A flight is planned within the union of the domains' altitude bands and its report's
    altitude rows are its segments' own bands (``optimize(segment_bands=...)``, read on its
    report's samples); band_checks: those rows of each flight, rebased here on the mission's
    lowest low and highest high."""
    report = merged(reports, starts, cons)
    mission_band = next(c for c in cons if isinstance(c, Altitude))
    # each flight's rows report its worst margin on its own baseline (the lowest low and the
    # highest high of its own segments' bands): on the mission's, before they are compared
    base = {"altitude_min": mission_band.h_min, "altitude_max": mission_band.h_max}
    rebased = [Report([replace(c, worst=base[c.name] + (c.worst - c.limit), limit=base[c.name]) for c in checks])
               for checks in band_checks]
    for c in merged(rebased, starts, [mission_band]).values():
        report[c.name] = c
    return report


def _stage_times(stages: dict, trajs: list, planning_s: float, jobs):
    """Where the planning time went, from what each flight's optimiser recorded (s);
    ``flights_s`` is the flights' wall time (from the first flight's hand-over to the last
    one's end). On more than one worker the legs are searched and the flights flown on the workers,
    each flight as soon as its legs are searched, and the search's and the flights' stages
    (search, qp, toppra, time map, retime other) are summed over the workers, so they add up to
    more than the wall time; ``other_s`` is then the planning process's own time outside the
    named stages and its waits for the workers (``jobs.wait_s``). In one process with the
    flights on a thread beside the search (:data:`FLIGHTS_ON_A_THREAD`), the flights' stages
    overlap the search's, and each stage's time is its thread's wall time, its waits for the
    other thread's hold on the interpreter included; ``other_s`` is the planning thread's time
    outside its named stages and its wait for the last flight. The flights' checks of their
    domains' bands are part of their reports (``segment_bands``), so of the retiming's time."""
    total = {k: sum(t.timings.get(k, 0.0) for t in trajs) for k in ("qp", "nlp", "toppra", "time_map", "retime")}
    outside = sum(stages.values())  # inflate, search, corridor, mission check
    on_workers = jobs is not None and jobs.workers > 1
    # in line: the stages add up to the wall time; on a thread or on workers the flights overlap the search
    serial = not on_workers and not getattr(jobs, "thread", False)
    # the planning thread's own wall time (on workers, the search ran there)
    own = outside - stages.get("search_s", 0.0) if on_workers else outside
    stages["qp_s"] = total["qp"]
    if total["toppra"]:  # only where a re-solve needed toppra's timing
        stages["toppra_s"] = total["toppra"]
    stages["time_map_s"] = total["time_map"]
    stages["retime_other_s"] = total["retime"] - total["toppra"] - total["time_map"]
    inside = sum(stages.values()) - outside
    stages["other_s"] = planning_s - own - (inside if serial else jobs.wait_s)
    # the flights' span: from the first one handed over to the last one's end
    if jobs is None:
        stages["flights_s"] = math.nan
    else:
        stages["flights_s"] = jobs.spans["flight"] if isinstance(jobs, Scheduler) else jobs.span_s


def _band_windows(seg_bands, knots) -> list:
    """The altitude band in force over time, merged where it does not change."""
    bands = np.asarray(seg_bands, float).reshape(-1, 2)
    if not len(bands):
        return []
    knots = np.asarray(knots, float)
    starts = np.flatnonzero(np.concatenate([[True], (bands[1:] != bands[:-1]).any(axis=1)]))
    ends = np.append(starts[1:], len(bands))
    return [BandWindow(float(knots[a]), float(knots[b]), float(bands[a, 0]), float(bands[a, 1]))
            for a, b in zip(starts, ends)]
