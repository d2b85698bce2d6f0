"""``trajopt.optimize``: waypoints from any planner -> a checked, retimed trajectory."""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from constraints import Limits

from .corridor import Corridor
from .minsnap import allocate_times, closed_form, qp
from .retime import retime

__all__ = ["optimize", "InfeasibleError", "METHODS"]

log = logging.getLogger(__name__)

METHODS = ("auto", "closed_form", "qp", "nlp")


class InfeasibleError(RuntimeError):
    """The task is well formed but the bounds cannot all hold; ``failed`` names them and
    ``trajectory`` is the best attempt (its report says by how much)."""

    def __init__(self, reason: str, failed=(), trajectory=None):
        super().__init__(reason)
        self.reason = reason
        self.failed = list(failed)
        self.trajectory = trajectory


def _clean_waypoints(waypoints) -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("waypoints: expected a list of [x, y, z] points (numbers)") from None
    if w.ndim != 2 or w.shape[1] != 3:
        raise ValueError(f"waypoints: expected points [x, y, z] as rows, got an array of shape {w.shape}")
    if not np.isfinite(w).all():
        bad = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise ValueError(f"waypoints[{bad}]: coordinates must be finite, got {w[bad].tolist()}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-9])
    w = w[keep]
    if len(w) < 2:
        raise ValueError("waypoints: need at least two distinct points")
    return w


def _split_long(w, durations, boxes, climb_exempt, max_piece_s):
    """Cut segments longer than max_piece_s seconds into equal pieces (knots placed on the
    segment, the same box): a long polynomial's Bernstein hull is a loose bound, and tight
    boxes then make the QP infeasible. Returns the new waypoints, durations, boxes, exempt
    pieces and the index of each old waypoint among the new ones."""
    n = np.maximum(1, np.ceil(durations / max_piece_s).astype(int))
    if (n == 1).all():
        return w, durations, boxes, tuple(climb_exempt), np.arange(len(w))
    pts, dur, parent = [w[0]], [], []
    for i, k in enumerate(n):
        f = np.arange(1, k + 1) / k
        pts.extend(w[i] + f[:, None] * (w[i + 1] - w[i]))
        dur.extend([durations[i] / k] * k)
        parent.extend([i] * k)
    parent = np.array(parent)
    new_boxes = None if boxes is None else boxes[parent]
    exempt = tuple(int(j) for j in np.flatnonzero(np.isin(parent, list(climb_exempt))))
    index = np.concatenate([[0], np.cumsum(n)])
    return np.array(pts), np.array(dur), new_boxes, exempt, index


def _bends_too_hard(traj, limits, climb_exempt, dt):
    """The curve's geometric bounds (curvature, climb) fail on samples; timing (lateral
    acceleration, heading rate) is the retiming's to fix."""
    from constraints import ClimbAngle, Curvature, check

    times = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
    rep = check(traj.sample(dt), [Curvature(limits.kappa_max), ClimbAngle(limits.gamma_max, exempt=times)])
    return not rep.ok


def optimize(waypoints, limits: Limits | None = None, corridor=None, method: str = "auto", obstacles=None,
             climb_exempt=(), visit=(), dt_check: float = 0.02, timed: bool = True, max_piece_s: float = 8.0):
    """A minimum-snap trajectory through (or, with a corridor, along) the waypoints (M, 3) m,
    retimed under ``limits`` and checked on samples every dt_check s.

    corridor: a :class:`trajopt.corridor.Corridor` (its waypoints replace ``waypoints``) or
    (M - 1, 6) boxes, one per segment; with a corridor the knots may move inside the boxes,
    without one the trajectory passes through every waypoint; visit: indices of waypoints the
    trajectory must pass through even with a corridor (the first and last always are). method: "closed_form" (waypoints
    and continuity only), "qp" (corridor, altitude band, climb-angle bound on top), "auto" (the
    QP, or the closed form when the QP cannot be solved). obstacles: boxes (K, 6) for the
    clearance check; climb_exempt: segment indices a climb bound cannot apply to (vertical).
    timed: retime with toppra (False returns the min-snap on the trapezoid allocation);
    max_piece_s: segments longer than this (in the initial allocation) are cut into pieces.
    ``info["knot_map"]`` gives the index of each waypoint among the result's knots.

    Returns the :class:`Trajectory` with ``report``; raises :class:`InfeasibleError` naming the
    bounds that fail, ValueError for bad input.
    """
    t0 = time.perf_counter()
    limits = Limits() if limits is None else limits
    if not isinstance(limits, Limits):
        raise TypeError(f"limits: expected constraints.Limits, got {type(limits).__name__}")
    if method not in METHODS:
        raise ValueError(f"method: unknown {method!r} (valid: {', '.join(METHODS)})")
    boxes = None
    if isinstance(corridor, Corridor):
        w, boxes = np.asarray(corridor.waypoints, float), np.asarray(corridor.boxes, float)
        if boxes.shape != (len(w) - 1, 6) or len(w) < 2 or (np.linalg.norm(np.diff(w, axis=0), axis=1) <= 1e-9).any():
            raise ValueError(f"corridor: expected distinct waypoints and one box per segment, got {len(w)} points, {boxes.shape} boxes")
    else:
        w = _clean_waypoints(waypoints)
        if corridor is not None:
            boxes = np.asarray(corridor, float)
            if boxes.shape != (len(w) - 1, 6):
                raise ValueError(f"corridor: expected ({len(w) - 1}, 6) boxes, one per segment, got {boxes.shape}")
    for name, idx, n in (("climb_exempt", climb_exempt, len(w) - 1), ("visit", visit, len(w))):
        for j, i in enumerate(idx):
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < n:
                raise ValueError(f"{name}[{j}]: expected an index in 0..{n - 1}, got {i!r}")
    band = (limits.h_min, limits.h_max)
    outside = np.flatnonzero((w[:, 2] < band[0] - 1e-9) | (w[:, 2] > band[1] + 1e-9))
    if len(outside):
        i = int(outside[0])
        raise InfeasibleError(
            f"altitude: waypoint {i} {w[i].tolist()} is outside the altitude band [{band[0]:g}, {band[1]:g}] m of the limits",
            failed=["altitude"])
    tan_g = math.tan(limits.gamma_max) if limits.gamma_max < math.pi / 2 - 1e-9 else None
    if tan_g is not None:
        d = np.diff(w, axis=0)
        steep = np.abs(d[:, 2]) > tan_g * np.hypot(d[:, 0], d[:, 1]) + 1e-9
        steep[list(climb_exempt)] = False
        if steep.any():
            i = int(np.flatnonzero(steep)[0])
            angle = math.degrees(math.atan2(abs(d[i, 2]), math.hypot(d[i, 0], d[i, 1])))
            raise InfeasibleError(
                f"climb_angle: waypoints[{i}] -> waypoints[{i + 1}] climbs at {angle:.1f} deg, above the bound "
                f"{limits.gamma_max_deg:g} deg: a trajectory through both cannot keep it (exempt a vertical segment "
                "with climb_exempt, or add waypoints that climb more gently)", failed=["climb_angle"])
    durations = allocate_times(w, limits.v_max, limits.a_max)
    if boxes is not None:  # without boxes the knots are the waypoints, nothing to loosen
        w, durations, boxes, climb_exempt, index = _split_long(w, durations, boxes, climb_exempt, max_piece_s)
    else:
        index = np.arange(len(w))
    visit = [int(index[i]) for i in visit]
    traj, how, qp_s = None, method, 0.0
    if method in ("auto", "qp", "nlp"):
        fixed = True if boxes is None else {int(i) for i in visit if 0 < int(i) < len(w) - 1}
        traj, res = qp(w, durations, boxes=boxes, z_band=band, tan_gamma=tan_g, climb_exempt=climb_exempt,
                       pass_waypoints=fixed)
        if traj is None and method == "qp":
            raise InfeasibleError(f"qp: {res.status} (corridor, altitude band or climb bound "
                                  f"{limits.gamma_max_deg:g} deg cannot all hold)", failed=["corridor", "altitude", "climb_angle"])
        how = f"qp ({res.solver})"
        qp_s = res.time_s
        if traj is None:
            log.info("optimize: QP not solved (%s); falling back to the closed form", res.status)
        elif method == "nlp" or (method == "auto" and _bends_too_hard(traj, limits, climb_exempt, dt_check)):
            from .nlp import nlp

            better, nres = nlp(w, durations, limits, boxes=boxes, z_band=band, x0=res.x, climb_exempt=climb_exempt,
                               pass_waypoints=fixed)
            if better is not None:
                traj, how = better, "nlp (ipopt)"
            elif method == "nlp":
                raise InfeasibleError(f"nlp: {nres.status}", failed=["curvature", "climb_angle", "lateral_acceleration"])
            else:
                log.info("optimize: NLP not solved (%s); keeping the QP", nres.status)
    if traj is None:
        traj = closed_form(w, durations)
        how = "closed_form" if method == "closed_form" else "closed_form (QP not solved)"
    if timed:
        use_qp = how.startswith(("qp", "nlp"))
        fixed = None if boxes is None else [0, len(w) - 1, *visit]
        try:
            traj = retime(traj, limits, corridor=boxes, boxes=obstacles, z_band=band if use_qp else None,
                          tan_gamma=tan_g if use_qp else None, climb_exempt=climb_exempt, fixed=fixed, dt_check=dt_check)
        except RuntimeError as e:  # toppra found no admissible speed profile along the curve
            raise InfeasibleError(f"retiming: {e}", failed=["speed profile"]) from None
    else:
        from constraints import check, from_limits

        exempt = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
        traj.report = check(traj.sample_with_knots(dt_check), from_limits(limits, boxes=obstacles, corridor=boxes, knots=traj.knots,
                                                                 climb_exempt=exempt))
    inner = np.asarray(traj.info.get("knot_map", np.arange(traj.n_segments + 1)))
    traj.info["knot_map"] = inner[index]
    traj.info = {**traj.info, "optimizer": how, "optimize_s": time.perf_counter() - t0, "qp_s": qp_s}
    if not traj.report.ok:
        failed = traj.report.failed()
        detail = "; ".join(str(traj.report[n]) for n in failed)
        raise InfeasibleError(f"bounds that do not hold: {detail}", failed=failed, trajectory=traj)
    return traj
