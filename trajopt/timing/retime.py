"""Near time-optimal retiming, delivered as a smooth (jerk-continuous) trajectory.

toppra gives the time-optimal reference along the fixed curve
(:mod:`trajopt.timing.toppra_reference`); it is measured against, not flown (its acceleration
jumps at every gridpoint), and it runs only when asked for (``reference=True``) or when the time
map falls short and a re-solve needs its timing. :func:`retime` delivers, in order of preference:

1. the same curve under a smooth time map (:mod:`trajopt.timing.time_map`): the corridor guarantee
   stays, the result is continuous up to jerk;
2. when that is not within ``near_optimal`` of the time-optimal duration (toppra's when it ran,
   else the time map's own unsmoothed profile: its passes are the numerical-integration TOPP
   under the same caps, within a few per cent above toppra's on the mission's flights), the min snap re-solved on
   toppra's timing through knots pinned on the curve (closed form, then the corridor QP), each
   piece's duration then scaled by what its own samples need and solved again, a few rounds;
3. the input curve itself.

Each candidate is finally stretched (or shrunk) uniformly just enough for the tightest
time-dependent bound, which keeps the curve and scales speed by 1/alpha, accelerations by
1/alpha^2 and jerk by 1/alpha^3 (:mod:`trajopt.timing.stretch`), and checked on dense samples
and at every knot; the fastest whose report holds wins.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from constraints import InfeasibleError, check_time

from ..corridor import hull_inside
from ..optim.minsnap import closed_form
from ..trajectory import MAX_SAMPLES, Method, Retiming, Trajectory
from .resolve import local_fit, resolve, subdivide
from .stretch import fit_time
from .time_map import time_map
from .toppra_reference import toppra_profile

__all__ = ["retime", "Candidate"]

log = logging.getLogger(__name__)


def retime(traj: Trajectory, limits, corridor=None, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(),
           fixed=None, keep=(), n_grid: int = 400, piece_s: float = 1.0, min_spacing: float = 1.0,
           dt_check: float = 0.02, near_optimal: float = 1.20, worth_qp: float = 1.35,
           reference: bool = False, moving=(False, False), segment_bands=None) -> Trajectory:
    """The trajectory along traj's curve, timed close to time-optimally and smooth, with its
    report (checked on samples every dt_check seconds and at every knot), its ``retiming``,
    ``reference_duration_s`` (toppra's, when it ran: always with ``reference=True``) and
    ``timings``.

    The stages: (0) the curve itself under a smooth time map
    (:func:`~trajopt.timing.time_map.time_map`: the corridor guarantee stays, continuous up to
    jerk). Only when that is not within ``near_optimal`` of the time-optimal duration (toppra's
    with ``reference=True``, else the time map's unsmoothed profile; toppra then runs for the
    re-solves' timing): (1) the
    closed-form min snap through knots pinned on the curve about every piece_s seconds of
    toppra's timing (at most one per min_spacing metres), each piece's duration then scaled by
    what it needs on its own and solved again for a few rounds
    (:func:`~trajopt.timing.resolve.local_fit`), kept only if every piece's Bernstein hull is
    inside its box; (2) unless (1) is within ``worth_qp`` of toppra, the same with the corridor
    QP (corridor, band and climb bound kept exactly); (3) traj uniformly retimed. Each candidate
    is finally stretched or shrunk uniformly until the tightest time-dependent bound is just met
    (:func:`~trajopt.timing.stretch.fit_time`); the fastest whose report holds wins (else the
    one with the fewest failures).

    corridor: (N, 6) boxes per segment of traj; boxes: obstacle boxes for the clearance check;
    z_band, tan_gamma: the altitude band and climb bound of the QP; climb_exempt: segments of
    traj exempt from the climb bound (a vertical ascent); fixed: knots of traj the re-solves
    keep in place; keep: knots they keep as knots (never merged into a neighbour), free to
    move. moving: (start, end) True where traj does not start (end) at rest: the time map
    keeps the timing there (dtau/dt = 1 and its derivatives 0, so the state is kept exactly),
    and neither the uniform stretch nor a re-solve (both would change that state) is tried.
    segment_bands: (N, 2) m, an altitude band per segment of traj, for the report (its
    altitude rows the worst margins over each piece's band; see :func:`trajopt.optimize`).
    Raises :class:`~constraints.errors.InfeasibleError` when toppra finds no profile.
    """
    t_start = time.perf_counter()
    climb_exempt = tuple(int(i) for i in climb_exempt)

    def toppra():
        return toppra_profile(traj, limits, n_grid, [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt])

    ref = toppra() if reference else None
    moving = tuple(bool(m) for m in moving)
    fit = _Fitter(limits, boxes, dt_check, stretch=not any(moving), segment_bands=segment_bands)
    notes: list[str] = []
    candidates = [c for c in [_time_mapped(traj, limits, corridor, climb_exempt, z_band, dt_check, fit, notes, moving)] if c]

    def settled(factor):
        ok = [c for c in candidates if c.report.ok]
        if not ok:
            return False
        if ref is not None:
            optimum = ref.duration_s
        else:  # the time map's own TOPP passes (ok holds only the time-mapped candidate here)
            optimum = ok[0].trajectory.info["time_map"]["unsmoothed_s"]
        return min(c.trajectory.duration for c in ok) <= factor * optimum

    check_time("retiming (re-solve)")
    if any(moving):  # the re-solves start and end at rest; the input curve, unstretched, is the fallback
        candidates.append(fit(traj, corridor, climb_exempt, np.arange(traj.n_segments + 1), Retiming.UNIFORM))
    elif not settled(near_optimal):
        ref = ref or toppra()
        length = traj.length()
        spacing = max(min_spacing, length / 400)
        candidates += _resolved_closed_form(traj, ref, piece_s, spacing, corridor, climb_exempt, fixed, keep, z_band, fit, notes)
        if not settled(worth_qp):
            candidates += _resolved_qp(traj, ref, piece_s, min_spacing, length, corridor, climb_exempt, fixed, keep,
                                       z_band, tan_gamma, fit, notes)
        candidates.append(fit(traj, corridor, climb_exempt, np.arange(traj.n_segments + 1), Retiming.UNIFORM))
    candidates = [c for c in candidates if c is not None]
    if not candidates:
        raise InfeasibleError(f"retiming: no timing of the curve can be checked (every candidate would fly longer "
                              f"than {MAX_SAMPLES} samples of {dt_check:g} s: {', '.join(fit.dropped)})",
                              failed=["retiming"])
    notes += [f"{name}: dropped, too long to check" for name in fit.dropped]
    return _finish(traj, candidates, ref, notes, t_start)


@dataclass
class Candidate:
    """One retimed trajectory (with its corridor, exempt pieces and knot map set), its report,
    which :class:`Retiming` it is and the uniform stretch it took."""

    trajectory: Trajectory
    report: object
    retiming: Retiming
    stretch: float


class _Fitter:
    """Stretch a candidate uniformly to its bounds and check it (:func:`fit_time`)."""

    def __init__(self, limits, obstacles, dt_check, stretch: bool = True, segment_bands=None):
        self.limits, self.obstacles, self.dt_check, self.stretch = limits, obstacles, dt_check, stretch
        self.segment_bands = segment_bands  # (N, 2) per segment of the curve retimed, or None
        self.dropped: list[str] = []  # candidates whose stretch made them too long to check

    def __call__(self, tr, corridor, exempt, knot_map, retiming, worst_need=None, samples=None) -> Candidate:
        # each segment's band for every piece of the candidate that it became
        bands = None if self.segment_bands is None else np.repeat(self.segment_bands, np.diff(np.asarray(knot_map)), axis=0)
        fitted = fit_time(tr, self.limits, self.obstacles, corridor, exempt, self.dt_check, self.stretch, worst_need,
                          samples, bands)
        if fitted is None:
            self.dropped.append(retiming.value)
            return None
        out, rep, alpha = fitted
        out.corridor, out.climb_exempt, out.knot_map = corridor, tuple(exempt), np.asarray(knot_map)
        return Candidate(out, rep, retiming, alpha)


def _time_mapped(traj, limits, corridor, climb_exempt, z_band, dt_check, fit, notes, moving):
    """(0) traj's own curve under a smooth time map (no re-solve: the corridor guarantee stays)."""
    tm = time_map(traj, limits, corridor, climb_exempt, z_band=z_band, dt_check=dt_check, moving=moving)
    if tm is None:
        notes.append("time map: no result (a piece leaves its box, or the map folds)")
        return None
    out = tm.trajectory
    # the time map checked its result on the same samples: its worst need is the stretch's, and
    # its samples, scaled, the report's
    c = fit(out, out.corridor, out.climb_exempt, out.knot_map, Retiming.TIME_MAP, tm.worst_need, tm.samples)
    tm.samples = None  # not kept with the result
    if c is None:
        return None
    c.trajectory.timings["time_map"] = tm.time_s
    c.trajectory.info["time_map"] = tm.summary()
    return c


def _resolved_closed_form(traj, ref, piece_s, spacing, corridor, climb_exempt, fixed, keep, z_band, fit, notes):
    """(1) the closed form through knots pinned on traj's curve (O(N) per round); it keeps the
    corridor guarantee only if every piece's Bernstein hull is inside its box, checked exactly."""
    w, durations, boxes, exempt, knot_map = subdivide(traj, ref.new_time, piece_s, spacing, corridor, climb_exempt, fixed,
                                                      keep)
    cf, _, _ = local_fit(fit.limits, durations, exempt, lambda T: (closed_form(w, T), "closed_form"), fit.dt_check)
    if cf is not None and hull_inside(cf, boxes, z_band):
        return [c for c in [fit(cf, boxes, exempt, knot_map, Retiming.RESOLVED_CLOSED_FORM)] if c]
    notes.append(f"{len(durations)} pieces, closed form: leaves its boxes")
    return []


def _resolved_qp(traj, ref, piece_s, min_spacing, length, corridor, climb_exempt, fixed, keep, z_band, tan_gamma, fit,
                 notes):
    """(2) the QP (corridor, band, climb) re-solved the same way: finer knots follow the profile
    better but make a bigger QP, which can stall, so coarser next; pinned to traj's curve, then
    (in a corridor) free but for the fixed knots (free knots can bunch up and leave the timing
    behind)."""
    sizes = [(piece_s, max(min_spacing, length / 200)), (4 * piece_s, max(16 * min_spacing, length / 50))]
    attempts = [(ps, ms, True) for ps, ms in sizes] + ([(ps, ms, False) for ps, ms in sizes] if corridor is not None else [])
    for ps, ms, pinned in attempts:
        w, durations, boxes, exempt, knot_map = subdivide(traj, ref.new_time, ps, ms, corridor, climb_exempt, fixed, keep)
        pin = True if pinned else (set(range(1, len(w) - 1)) if fixed is None else {int(knot_map[i]) for i in fixed})
        out, how, rounds = local_fit(fit.limits, durations, exempt,
                                     lambda T: resolve(w, T, boxes, z_band, tan_gamma, exempt, pin), fit.dt_check)
        notes.append(f"{len(durations)} pieces, {'pinned' if pinned else 'free'}: {how}, {rounds} local rounds")
        if out is not None:
            retiming = Retiming.RESOLVED_QP if out.method == Method.QP else Retiming.RESOLVED_CLOSED_FORM
            return [c for c in [fit(out, boxes, exempt, knot_map, retiming)] if c]
    return []


def _finish(traj, candidates, ref, notes, t_start):
    """The fastest candidate whose report holds (else the one with fewest failures), with what
    it records: its report, the retiming, toppra's duration, the timings."""
    best = min(candidates, key=lambda c: (len(c.report.failed()), c.trajectory.duration))
    cur = best.trajectory
    cur.report, cur.retiming = best.report, best.retiming
    cur.reference_duration_s = None if ref is None else ref.duration_s
    cur.method, cur.solver = traj.method, traj.solver
    cur.timings = {**traj.timings, **cur.timings, "toppra": 0.0 if ref is None else ref.time_s,
                   "retime": time.perf_counter() - t_start}
    cur.info = {**traj.info, **cur.info, "stretch": best.stretch, "resolve_attempts": notes,
                "candidates": [(c.retiming.value, round(c.trajectory.duration, 3), c.report.failed()) for c in candidates]}
    log.debug("retime: %.2f s (toppra %s s), %s, report ok=%s", cur.duration, cur.reference_duration_s,
              best.retiming.value, best.report.ok)
    return cur
