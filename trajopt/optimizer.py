"""``trajopt.optimize``: waypoints from any planner -> a checked, retimed trajectory. It sits
on both :mod:`trajopt.optim` (the curve) and :mod:`trajopt.timing` (the speed along it).

The stages, each a function: :func:`read_geometry` (the waypoints and the corridor boxes),
:func:`check_reachable` (the band and the climb bound on the waypoints themselves),
:func:`split_long` (long segments cut so their hulls stay tight), :func:`shape_curve` (the QP,
the NLP where the QP's curve bends too hard, or the closed form), then
:func:`trajopt.timing.retime`, and :func:`raise_if_failed`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from constraints import (
    ClimbAngle, Curvature, InfeasibleError, InputError, InputTypeError, Kinematics, Limits, check, check_time,
    from_limits, time_limit,
)

from .corridor import Corridor, build_corridor, repair_path
from .optim.minsnap import allocate_times, closed_form
from .optim.qp import qp
from .optim.nlp import nlp
from .timing.retime import retime
from .timing.toppra_reference import reference_duration
from .state import MotionState
from .trajectory import MAX_SAMPLES, Method, Trajectory
from .worlds import limits_in

__all__ = ["optimize", "METHODS"]

log = logging.getLogger(__name__)

METHODS = ("auto", "closed_form", "qp", "nlp")


@dataclass
class _Geometry:
    """The waypoints (M, 3) m the optimiser works on, one box per segment (or None), the
    segments exempt from the climb bound, and the index of each input waypoint among w."""

    w: np.ndarray
    boxes: np.ndarray | None
    climb_exempt: tuple
    index: np.ndarray
    bands: np.ndarray | None = None  # (N, 2) m: an altitude band per segment, for the report


#: consecutive waypoints within this distance (m) of each other are the same point: one visit
SAME_POINT_M = 1e-9
#: consecutive waypoints closer than this (m) but not the same point are an input error: a
#: segment of a micrometre makes the min snap ill-conditioned (a 10 m route once flew out to
#: x = 944 m through one 1e-6 m long; 1e-3 m still planned well)
MIN_WAYPOINT_SPACING = 0.01


def distinct_points(w, field="waypoints") -> np.ndarray:
    """w (M, 3) m with each repeated point (within SAME_POINT_M of the one before it) kept
    once; InputError naming the point when two consecutive points are closer than
    :data:`MIN_WAYPOINT_SPACING` without being the same point."""
    d = np.linalg.norm(np.diff(w, axis=0), axis=1)
    close = np.flatnonzero((d > SAME_POINT_M) & (d < MIN_WAYPOINT_SPACING))
    if len(close):
        i = int(close[0]) + 1
        raise InputError((field, i), f"{d[i - 1]:.3g} m from the point before it: consecutive points must be the same "
                                     f"point or at least {MIN_WAYPOINT_SPACING:g} m apart")
    return w[np.concatenate([[True], d > SAME_POINT_M])]


def _clean_waypoints(waypoints) -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise InputError("waypoints", "expected a list of [x, y, z] points (numbers)") from None
    if w.ndim != 2 or w.shape[1] != 3:
        raise InputError("waypoints", f"expected points [x, y, z] as rows, got an array of shape {w.shape}")
    if not np.isfinite(w).all():
        bad = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise InputError(("waypoints", bad), f"coordinates must be finite, got {w[bad].tolist()}")
    w = distinct_points(w)
    if len(w) < 2:
        raise InputError("waypoints", "need at least two distinct points")
    return w


def read_geometry(waypoints, corridor, climb_exempt, visit) -> _Geometry:
    """The waypoints and boxes from either form of ``corridor`` (a :class:`Corridor`, whose
    waypoints replace ``waypoints``, or (M - 1, 6) boxes), with the indices validated."""
    boxes = None
    if isinstance(corridor, Corridor):
        w, boxes = np.asarray(corridor.waypoints, float), np.asarray(corridor.boxes, float)
        if boxes.shape != (len(w) - 1, 6) or len(w) < 2 or (np.linalg.norm(np.diff(w, axis=0), axis=1) <= SAME_POINT_M).any():
            raise InputError("corridor", f"expected distinct waypoints and one box per segment, got {len(w)} points, "
                                         f"{boxes.shape} boxes")
    else:
        w = _clean_waypoints(waypoints)
        if corridor is not None:
            boxes = np.asarray(corridor, float)
            if boxes.shape != (len(w) - 1, 6):
                raise InputError("corridor", f"expected ({len(w) - 1}, 6) boxes, one per segment, got {boxes.shape}")
    for name, idx, n in (("climb_exempt", climb_exempt, len(w) - 1), ("visit", visit, len(w))):
        for j, i in enumerate(idx):
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < n:
                raise InputError((name, j), f"expected an index in 0..{n - 1}, got {i!r}")
    return _Geometry(w, boxes, tuple(int(i) for i in climb_exempt), np.arange(len(w)))


def _tan_gamma(limits: Limits) -> float | None:
    return math.tan(limits.gamma_max) if limits.gamma_max < math.pi / 2 - 1e-9 else None


def check_least_duration(points, limits: Limits, dt: float, field="waypoints", hover_s: float = 0.0,
                         hover_field=None, a_field=None):
    """InputError before any work when the straight lines between the points (M, 3) m take
    more samples every ``dt`` s than a trajectory may have (MAX_SAMPLES), flown as fast as the
    limits allow from rest to rest: at least length / v_max, and 2 sqrt(length / a_max) (the
    acceleration along the path is bounded by a_max), a lower bound on any flight through them.
    ``field`` is the field the message names (``a_field`` instead when the acceleration bound
    is what makes it long); hover_s: seconds of hovering besides (named ``hover_field`` when
    they are the most of it)."""
    length = float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())
    cruise_s, accel_s = length / limits.v_max, 2.0 * math.sqrt(length / limits.a_max)
    flight_s = max(cruise_s, accel_s)
    if a_field is not None and accel_s > cruise_s:
        field = a_field
    least_s = flight_s + hover_s
    if least_s / dt > MAX_SAMPLES and hover_s > flight_s:
        raise InputError(hover_field, f"{hover_s:.4g} s of hovering and at least {flight_s:.4g} s of flight: "
                                      f"{least_s / dt:.3g} samples every {dt:g} s, more than {MAX_SAMPLES}")
    if least_s / dt > MAX_SAMPLES:
        raise InputError(field, f"{length:.4g} m of path takes at least {least_s:.4g} s at v_max {limits.v_max:g} m/s "
                                f"and a_max {limits.a_max:g} m/s^2: {least_s / dt:.3g} samples every {dt:g} s, more "
                                f"than {MAX_SAMPLES}")


def check_range(points, limits: Limits):
    """Raise :class:`InfeasibleError` before any work when the straight lines between the
    points (M, 3) m, the shortest way through them, are already longer than the range (Eq. 11)."""
    length = float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())
    if length > limits.range_max:
        raise InfeasibleError(f"range: the waypoints are {length:.6g} m apart in straight lines, more than the range "
                              f"{limits.range_max:g} m (Eq. 11)", failed=["range"])


def check_reachable(g: _Geometry, limits: Limits, dt_check: float = 0.02):
    """Raise :class:`InfeasibleError` when a waypoint is outside the altitude band, a chord
    (not exempt) climbs steeper than the bound (no trajectory through both ends keeps it), or
    the chords are longer than the range; InputError when they would take more samples every
    dt_check s than a trajectory may have (:func:`check_least_duration`)."""
    check_range(g.w, limits)
    check_least_duration(g.w, limits, dt_check)
    w, band = g.w, limits.z_band
    if band is not None:
        outside = np.flatnonzero((w[:, 2] < band[0] - 1e-9) | (w[:, 2] > band[1] + 1e-9))
        if len(outside):
            i = int(outside[0])
            raise InfeasibleError(f"altitude: waypoint {i} {w[i].tolist()} is outside the altitude band "
                                  f"[{band[0]:g}, {band[1]:g}] m of the limits", failed=["altitude"])
    tan_g = _tan_gamma(limits)
    if tan_g is None:
        return
    gamma = Kinematics(np.diff(w, axis=0)).climb_angle  # of each chord
    steep = gamma > limits.gamma_max + 1e-9
    steep[list(g.climb_exempt)] = False
    if steep.any():
        i = int(np.flatnonzero(steep)[0])
        angle = math.degrees(gamma[i])
        raise InfeasibleError(
            f"climb_angle: waypoints[{i}] -> waypoints[{i + 1}] climbs at {angle:.1f} deg, above the bound "
            f"{limits.gamma_max_deg:g} deg: a trajectory through both cannot keep it (exempt a vertical segment "
            "with climb_exempt, or add waypoints that climb more gently)", failed=["climb_angle"])


def split_long(g: _Geometry, durations, max_piece_s: float):
    """Cut segments longer than max_piece_s seconds into equal pieces (knots placed on the
    segment): a long polynomial's Bernstein hull is a loose bound, and tight boxes then make the
    QP infeasible. Each piece keeps its segment's box cut, along the segment's main axis, to the
    piece's own stretch and a quarter piece either side, so each knot stays within a quarter
    piece of its place and neighbouring knots at least half a piece apart: with the whole box,
    the free knots of a long straight tube slid together along it, and the curve idled where
    they bunched (a near-stop with a cusp, flown at walking pace), because the pieces'
    durations are fixed. Returns the new geometry and durations."""
    n = np.maximum(1, np.ceil(durations / max_piece_s).astype(int))
    if g.boxes is None or (n == 1).all():  # without boxes the knots are the waypoints
        return g, durations
    w = g.w
    pts, dur, parent, boxes = [w[0]], [], [], []
    for i, k in enumerate(n):
        f = np.arange(0, k + 1) / k
        ends = w[i] + f[:, None] * (w[i + 1] - w[i])
        pts.extend(ends[1:])
        dur.extend([durations[i] / k] * k)
        parent.extend([i] * k)
        box = g.boxes[i]
        if k == 1:
            boxes.append(box)
            continue
        ax = int(np.argmax(np.abs(w[i + 1] - w[i])))
        margin = 0.25 * abs(w[i + 1, ax] - w[i, ax]) / k  # a quarter piece: neighbouring knots stay apart
        for j in range(k):
            b = box.copy()
            lo, hi = sorted((ends[j, ax], ends[j + 1, ax]))
            b[ax], b[ax + 3] = max(box[ax], lo - margin), min(box[ax + 3], hi + margin)
            boxes.append(b)
    parent = np.array(parent)
    exempt = tuple(int(j) for j in np.flatnonzero(np.isin(parent, list(g.climb_exempt))))
    index = np.concatenate([[0], np.cumsum(n)])
    bands = None if g.bands is None else g.bands[parent]
    return _Geometry(np.array(pts), np.array(boxes), exempt, index, bands), np.array(dur)


def _bends_too_hard(traj, limits, climb_exempt, dt):
    """The curve's geometric bounds (curvature, climb) fail on samples; timing (lateral
    acceleration, heading rate) is the retiming's to fix."""
    times = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
    rep = check(traj.sample(dt), [Curvature(limits.kappa_max), ClimbAngle(limits.gamma_max, exempt=times)])
    return not rep.ok


def shape_curve(g: _Geometry, durations, limits: Limits, method: str, visit, dt_check: float,
                boundary: dict | None = None, last: bool = True) -> Trajectory:
    """The min-snap curve: the corridor QP (method "qp", "nlp", "auto"), the NLP on top where
    asked or (auto) where the QP's curve bends harder than R_min or climbs too steeply, the
    closed form where asked or where the QP is not solved (auto). ``timings["qp"]``,
    ``timings["nlp"]`` hold the solvers' wall times. boundary: v0, a0, j0, vT, aT, jT of a
    flight that does not start or end at rest (the NLP keeps rest ends: "auto" then keeps the
    QP's curve). last=False: a QP without a solution raises :class:`_TryFiner` (a finer
    split of the segments follows) instead of failing or falling back."""
    w, boxes, exempt = g.w, g.boxes, g.climb_exempt
    boundary = boundary or {}
    if method == "closed_form":
        return closed_form(w, durations, **boundary)
    band, tan_g = limits.z_band, _tan_gamma(limits)
    fixed = True if boxes is None else {int(i) for i in visit if 0 < int(i) < len(w) - 1}
    check_time("corridor QP")
    traj, res = qp(w, durations, boxes=boxes, z_band=band, tan_gamma=tan_g, climb_exempt=exempt, pass_waypoints=fixed,
                   **boundary)
    if traj is None:
        if not last:
            raise _TryFiner(f"qp: {res}")
        if method == "qp":
            raise InfeasibleError(f"qp: {res} (corridor, altitude band or climb bound {limits.gamma_max_deg:g} deg "
                                  "cannot all hold)", failed=["corridor", "altitude", "climb_angle"])
        log.info("optimize: QP not solved (%s); falling back to the closed form", res)
        out = closed_form(w, durations, **boundary)
        out.info["fallback"] = f"QP not solved: {res}"
        out.timings["qp"] = res.time_s
        return out
    traj.timings["qp"] = res.time_s
    if method == "nlp" and boundary:
        raise InputError("method", "the NLP flies from rest to rest; use method 'qp' from a moving state")
    if method == "nlp" or (method == "auto" and not boundary and _bends_too_hard(traj, limits, exempt, dt_check)):
        check_time("NLP (curvature and climb)")
        better, nres = nlp(w, durations, limits, boxes=boxes, z_band=band, x0=res.x, climb_exempt=exempt,
                           pass_waypoints=fixed)
        if better is not None:
            better.timings.update(qp=res.time_s, nlp=nres.time_s)
            return better
        if method == "nlp":
            raise InfeasibleError(f"nlp: {nres}", failed=["curvature", "climb_angle", "lateral_acceleration"])
        log.info("optimize: NLP not solved (%s); keeping the QP", nres)
        traj.info["nlp"] = str(nres)
    return traj


def raise_if_failed(traj: Trajectory, context: str = ""):
    """Raise :class:`InfeasibleError` naming the bounds that fail (the trajectory attached)."""
    if traj.report.ok:
        return
    failed = traj.report.failed()
    detail = "; ".join(str(traj.report[n]) for n in failed)
    raise InfeasibleError(f"{context}bounds that do not hold: {detail}", failed=failed, trajectory=traj)


def _world_corridor(world, waypoints, limits: Limits, obstacles):
    """(limits in the world's band, the repaired path's corridor, the world's obstacles)."""
    try:
        w = np.asarray(waypoints, float)
    except (TypeError, ValueError):
        raise InputError("waypoints", "expected a list of [x, y, z] points (numbers)") from None
    if w.ndim != 2 or w.shape[1] != 3 or len(w) < 2:
        raise InputError("waypoints", f"expected (M >= 2, 3) points, got shape {w.shape}")
    limits = limits_in(world, limits)
    grid = world.grid.inflate(limits.inflation_radius)
    real = world.obstacles if obstacles is None else obstacles
    path = repair_path(grid, w, real, limits.inflation_radius, None if grid.is_2d else limits.gamma_max)
    return limits, build_corridor(grid, path, limits.z_band), real


#: the allocations tried, in order, for a flight from (or to) a moving state (see ``optimize``)
MOVING_ALLOCATION_SCALES = (1.3, 0.8, 1.7)


def optimize(waypoints, limits: Limits | None = None, corridor=None, method: str = "auto", obstacles=None,
             climb_exempt=(), visit=(), dt_check: float = 0.02, timed: bool = True, max_piece_s: float | None = None,
             allocation: str = "path", keep=(), reference: bool = False, start_state=None, end_state=None,
             world=None, time_limit_s: float | None = None, segment_bands=None):
    """A minimum-snap trajectory through (or, with a corridor, along) the waypoints (M, 3) m,
    retimed under ``limits`` and checked on samples every dt_check s.

    corridor: a :class:`trajopt.corridor.Corridor` (its waypoints replace ``waypoints``) or
    (M - 1, 6) boxes, one per segment; with a corridor the knots may move inside the boxes,
    without one the trajectory passes through every waypoint; visit: indices of waypoints the
    trajectory must pass through even with a corridor (the first and last always are); keep:
    indices of waypoints that stay knots of the result (the retiming never merges them into a
    neighbour; ``knot_map`` finds them) but are free in their boxes.
    method: "closed_form" (waypoints and continuity only), "qp" (corridor, altitude band,
    climb-angle bound on top), "nlp" (the QP, then curvature, exact climb and lateral
    acceleration by CasADi + IPOPT), "auto" (the QP; the NLP where its curve bends too hard;
    the closed form when the QP cannot be solved). obstacles: boxes (K, 6) for the clearance
    check; climb_exempt: segment indices a climb bound cannot apply to (vertical). timed:
    retime near time-optimally (:func:`trajopt.timing.retime`: a smooth time map, toppra as the
    reference); False keeps the min snap on the trapezoid allocation. max_piece_s: segments
    longer than this (in the initial allocation, s) are cut into pieces; None (the default):
    the splits of :data:`PIECE_SPLITS_S` in turn, the coarsest first, a finer one where the
    corridor QP has no solution or a bound fails on the coarser. allocation: the time
    allocation of :func:`trajopt.optim.minsnap.allocate_times`, "path" (one trapezoidal
    profile over the whole polyline, the default) or "segment" (each segment from rest to rest:
    slower in short segments, so the min snap idles and turns tighter there; measured on the
    examples and the mission, "path" flies 0-12 % faster with no more time at walking pace).
    start_state, end_state: the :class:`~trajopt.state.MotionState` (or a dict of ``v``, ``a``,
    ``j``) at the first and last waypoint, rest by default: a replan starts from the state the
    vehicle is in, and the result starts exactly in it (continuous up to jerk with the
    trajectory it replaces); the retiming then keeps that end's timing (no uniform stretch, no
    re-solve), so a bound the state itself breaks, or one it leaves no room to meet, raises.
    world: a one-domain :class:`~trajopt.worlds.World` the path (from any planner) is flown in:
    the corridor is built from its grid inflated for the vehicle (:func:`trajopt.corridor.repair_path`
    first mends points and segments that a planner judged free at its own resolution but that
    touch inflated cells, when they keep the clearance to the real obstacles), the world's band
    applies where the limits give none, and the clearance is checked against its obstacles.
    time_limit_s: stop cleanly (``constraints.TimeLimitError`` naming the stage) once it has
    taken that long.
    segment_bands: (N, 2) m, an altitude band per box of the corridor (a flight through domains
    with bands of their own): the report's altitude rows are then the worst margins over each
    segment's band, read on the report's own samples (the QP and the retiming hold the limits'
    band, which should cover them all).
    reference: also run toppra along the final curve and record its time-optimal duration in
    ``reference_duration_s`` (off by default: it is a yardstick, not part of the plan; the
    retiming runs it on its own only where a re-solve needs its timing).

    Returns the :class:`Trajectory` with its ``report``, ``method``, ``knot_map`` (the knot of
    each waypoint), ``corridor``, ``timings`` and ``reference_duration_s``. Raises
    :class:`InfeasibleError` naming the bounds that fail, :class:`InputError` for bad input.
    """
    with time_limit(time_limit_s):
        return _optimize(waypoints, limits, corridor, method, obstacles, climb_exempt, visit, dt_check, timed,
                         max_piece_s, allocation, keep, reference, start_state, end_state, world, segment_bands)


def _optimize(waypoints, limits, corridor, method, obstacles, climb_exempt, visit, dt_check, timed, max_piece_s,
              allocation, keep, reference, start_state, end_state, world, segment_bands=None):
    t0 = time.perf_counter()
    limits = Limits() if limits is None else limits
    if not isinstance(limits, Limits):
        raise InputTypeError("limits", f"expected constraints.Limits, got {type(limits).__name__}")
    if method not in METHODS:
        raise InputError("method", f"unknown {method!r} (valid: {', '.join(METHODS)})")
    if allocation not in ("path", "segment"):
        raise InputError("allocation", f"unknown {allocation!r} (valid: path, segment)")
    if world is not None:
        if corridor is not None:
            raise InputError("corridor", "give a world or a corridor, not both (with a world the corridor is built)")
        limits, corridor, obstacles = _world_corridor(world, waypoints, limits, obstacles)
    start, end = MotionState.coerce(start_state, "start_state"), MotionState.coerce(end_state, "end_state")
    g = read_geometry(waypoints, corridor, climb_exempt, visit)
    if segment_bands is not None:
        g.bands = _segment_bands(segment_bands, g)
    check_reachable(g, limits, dt_check)
    moving = (not start.at_rest, not end.at_rest)
    boundary = {} if not any(moving) else dict(v0=start.v, a0=start.a, j0=start.j, vT=end.v, aT=end.a, jT=end.j)
    durations = allocate_times(g.w, limits.v_max, limits.a_max, strategy=allocation,
                               v_start=float(np.linalg.norm(start.v)), v_end=float(np.linalg.norm(end.v)))
    splits = PIECE_SPLITS_S if max_piece_s is None else (float(max_piece_s),)
    for k, piece_s in enumerate(splits):
        try:
            return _optimize_split(g, durations, piece_s, limits, method, obstacles, visit, keep, dt_check, timed,
                                   reference, boundary, moving, corridor, t0, last=k == len(splits) - 1)
        except _TryFiner as e:  # too coarse for the boxes' hulls: cut the long segments finer
            log.info("optimize: on pieces of at most %g s: %s; again finer", piece_s, e)


def _segment_bands(bands, g) -> np.ndarray:
    """The segment_bands of :func:`optimize` checked against the corridor: (N, 2) m, each low <= high."""
    if g.boxes is None:
        raise InputError("segment_bands", "a band per segment needs a corridor (one box per segment)")
    try:
        b = np.asarray(bands, float)
    except (TypeError, ValueError):
        raise InputError("segment_bands", f"expected ({len(g.boxes)}, 2) altitude bands [low, high], got {bands!r}") from None
    if b.shape != (len(g.boxes), 2) or not np.isfinite(b).all() or (b[:, 0] > b[:, 1]).any():
        raise InputError("segment_bands", f"expected ({len(g.boxes)}, 2) finite altitude bands [low, high] with low <= "
                                          f"high, one per box of the corridor, got shape {b.shape}")
    return b


class _TryFiner(Exception):
    """On a split that is not the last to try: the corridor QP was not solved, or a bound
    fails on the result."""


#: the longest piece (s, of the initial allocation) a segment is flown as, tried in order: each
#: split that leaves the corridor QP unsolvable (a long piece's Bernstein hull is a loose bound
#: in a tight box) gives way to the next. On the delivery mission pieces of 32 s solved every
#: flight, in a QP a third the size of 8 s pieces' (60 against 150 ms over the flights) and
#: with a faster flight (1546 against 1555 s: fewer knots give the curve more room); one
#: flight's QP had no solution with no cut at all.
PIECE_SPLITS_S = (32.0, 8.0)


def _optimize_split(g, durations, max_piece_s, limits, method, obstacles, visit, keep, dt_check, timed, reference,
                    boundary, moving, corridor, t0, last=True):
    """The rest of :func:`optimize` once the geometry is read, its long segments cut into
    pieces of at most max_piece_s s; raises :class:`_TryFiner` (unless ``last``) when the
    corridor QP has no solution on these pieces or a bound fails on the result."""
    g, durations = split_long(g, durations, max_piece_s)
    visit = [int(g.index[i]) for i in visit]
    keep = [int(g.index[i]) for i in keep]
    if timed:
        fixed = None if g.boxes is None else [0, len(g.w) - 1, *visit]
        tries = []
        # from a moving state the retiming keeps the min snap's own timing at that end, so the
        # allocation decides whether the first second can hold the bounds: the time each
        # segment took in the last try's retiming is the next try's allocation (the base
        # timing then matches the profile the time map wants), then a few scalings
        allocations = [durations] if not any(moving) else [durations, None, None,
                                                           *(durations * f for f in MOVING_ALLOCATION_SCALES)]
        for alloc in allocations:
            if alloc is None:
                prev = tries[-1]
                km = np.asarray(prev.knot_map)
                alloc = np.maximum(np.diff(prev.knots[km]), 1e-3)
            check_time("min snap")
            curve = shape_curve(g, alloc, limits, method, visit, dt_check, boundary, last)
            check_time("retiming")
            held = curve.method in (Method.QP, Method.NLP)  # a curve the band and climb bound hold on
            tries.append(retime(curve, limits, corridor=g.boxes, boxes=obstacles, z_band=limits.z_band if held else None,
                                tan_gamma=_tan_gamma(limits) if held else None, climb_exempt=g.climb_exempt,
                                fixed=fixed, keep=keep, dt_check=dt_check, reference=reference, moving=moving,
                                segment_bands=g.bands))
            if tries[-1].report.ok:
                break
        traj = min(tries, key=lambda tr: (len(tr.report.failed()), tr.duration))
    else:
        curve = shape_curve(g, durations, limits, method, visit, dt_check, boundary, last)
        traj = curve
        exempt = [(traj.knots[i], traj.knots[i + 1]) for i in g.climb_exempt]
        traj.corridor, traj.climb_exempt, traj.knot_map = g.boxes, g.climb_exempt, np.arange(traj.n_segments + 1)
        traj.report = check(traj.sample_with_knots(dt_check),
                            from_limits(limits, boxes=obstacles, corridor=g.boxes, knots=traj.knots, climb_exempt=exempt,
                                        bands=g.bands))
    if reference and traj.reference_duration_s is None:
        traj.reference_duration_s = reference_duration(traj, limits)
    if not last and not traj.report.ok:  # a bound fails on the coarse pieces: the finer may hold it
        raise _TryFiner(f"bounds that do not hold: {', '.join(traj.report.failed())}")
    traj.knot_map = np.asarray(traj.knot_map)[g.index]
    traj.timings["optimize"] = time.perf_counter() - t0
    raise_if_failed(traj)
    return traj
