"""Near time-optimal retiming, delivered as a smooth (jerk-continuous) trajectory.

toppra (TOPP-RA, Pham and Pham 2018) finds the fastest speed profile along a fixed path under
bounds on the speed profile; our bounds emit their toppra form (``constraints.*.toppra()``):
speed as a norm, acceleration along the path, lateral acceleration v^2 kappa, heading rate and
the ascent column's vertical bounds. toppra enforces them only at its gridpoints, and its
constant-acceleration profile jumps in acceleration at every gridpoint, which a payload feels,
so it is the reference here, not what is flown. :func:`retime` delivers, in order of preference:

1. the same curve under a smooth time map (:mod:`trajopt.time_map`): the corridor guarantee
   stays, the result is continuous up to jerk;
2. when that is not within ``near_optimal`` of toppra's duration, the min snap re-solved on
   toppra's timing through knots pinned on the curve (closed form, then the corridor QP), each
   piece's duration then scaled by what its own samples need and solved again, a few rounds;
3. the input curve itself.

Each candidate is finally stretched (or shrunk) uniformly just enough for the tightest
time-dependent bound, which keeps the curve and scales speed by 1/alpha, accelerations by
1/alpha^2 and jerk by 1/alpha^3 (see :func:`required_stretch`), and checked on dense samples
and at every knot; the fastest whose report holds wins.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from constraints import Acceleration, Curvature, HeadingRate, LateralAcceleration, Speed, check, from_limits

from .minsnap import closed_form, qp
from .trajectory import Trajectory

__all__ = ["retime", "toppra_profile", "toppra_durations", "TIME_POWER"]

log = logging.getLogger(__name__)

#: how a bound scales when time stretches by alpha: value ~ alpha^-p (curve unchanged)
TIME_POWER = {"speed": 1, "heading_rate": 1, "acceleration": 2, "lateral_acceleration": 2, "jerk": 3,
              "ascent_speed": 1, "ascent_acceleration": 2}


def _arc_samples(traj: Trajectory, per_segment: int = 32):
    """Times along traj (knots included), the points there and their cumulative chord length."""
    ts = [traj.knots[i] + np.linspace(0, 1, per_segment, endpoint=False) * traj.durations[i] for i in range(traj.n_segments)]
    t = np.concatenate(ts + [[traj.duration]])
    p = traj.position(t)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    return t, p, s


def toppra_profile(traj: Trajectory, limits, n_grid: int = 400, columns=()):
    """The time-optimal speed profile along traj's curve under the limits' speed, acceleration,
    lateral-acceleration and heading-rate bounds, rest to rest: a function mapping times on
    traj (its own parameter) to the profile's times, the profile's duration, and what toppra did.
    columns: (t0, t1) windows of traj's time (ascent columns) with the vertical speed and
    acceleration bounds of the limits."""
    import toppra as ta

    t0 = time.perf_counter()
    tau, p, s = _arc_samples(traj)
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    path = ta.SplineInterpolator(s[keep], p[keep])
    grid = np.linspace(0.0, s[-1], int(n_grid) + 1)
    bounds = [Speed(limits.v_max), Acceleration(limits.a_max), LateralAcceleration(limits.a_lat_max),
              HeadingRate(limits.yaw_rate_max)]
    d1, d2 = path(grid, 1), path(grid, 2)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(np.linalg.norm(d1, axis=1), 1e-12) ** 3
    if (kappa > limits.kappa_max).any():  # only then does curvature bound the speed profile
        bounds.append(Curvature(limits.kappa_max))
    cons = [b.toppra() for b in bounds]
    if len(columns):
        from constraints import AscentAcceleration, AscentSpeed

        ranges = [tuple(np.interp([a, b], tau, s)) for a, b in columns]
        cons += [AscentSpeed(limits.ascent_speed_max).toppra(ranges), AscentAcceleration(limits.ascent_accel_max).toppra(ranges)]
    instance = ta.algorithm.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or np.isnan(sd).any():
        raise RuntimeError("toppra: the path cannot be parametrised under these bounds")
    sd = np.maximum(sd, 0.0)
    # constant acceleration between gridpoints: dt = 2 ds / (sdot_i + sdot_i+1)
    dt = 2.0 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-12)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])

    def new_time(t_old):
        return np.interp(np.interp(t_old, tau, s), grid, t_grid)

    return new_time, float(t_grid[-1]), {"toppra_s": time.perf_counter() - t0, "toppra_duration_s": float(t_grid[-1]),
                                          "gridpoints": len(grid)}


def toppra_durations(traj: Trajectory, limits, n_grid: int = 400):
    """Segment durations (N,) s that traj's segments take on the time-optimal profile."""
    new_time, _, info = toppra_profile(traj, limits, n_grid)
    return np.maximum(np.diff(new_time(traj.knots)), 1e-3), info


def _groups(traj, new_time, piece_s, corridor, climb_exempt, fixed):
    """Runs of consecutive segments of traj to re-solve as one stretch, with the box that holds
    the old curve over the whole run: a segment the profile crosses in under piece_s / 2 joins
    its neighbour when one of their boxes holds both (a piece much shorter in time than the
    others makes the QP ill-conditioned: its snap weight grows as 1 / T^7). Knots in fixed,
    and exempt segments, are never merged. Returns [(first, last, box or None)]."""
    T_new = np.diff(new_time(traj.knots))
    keep_knot = np.zeros(traj.n_segments + 1, bool)
    keep_knot[[0, -1]] = True
    for k in fixed or ():
        keep_knot[int(k)] = True
    for i in climb_exempt:
        keep_knot[[int(i), int(i) + 1]] = True
    corridor = None if corridor is None else np.asarray(corridor, float)

    def holds(box, a, b):
        p = traj.position(np.linspace(traj.knots[a], traj.knots[b + 1], 16 * (b - a + 1) + 1))
        return bool(np.all(p >= box[:3] - 1e-9) and np.all(p <= box[3:] + 1e-9))

    groups = []
    for i in range(traj.n_segments):
        if groups and not keep_knot[i]:
            a, b, box = groups[-1]
            short = min(T_new[a:b + 1].sum(), T_new[i]) < 0.5 * piece_s
            if short:
                if corridor is None:
                    groups[-1] = (a, i, None)
                    continue
                for cand in (box, corridor[i]):
                    if holds(cand, a, i):
                        groups[-1] = (a, i, cand)
                        break
                else:
                    groups.append((i, i, corridor[i]))
                continue
        groups.append((i, i, None if corridor is None else corridor[i]))
    return groups


def _subdivide(traj, new_time, piece_s, min_spacing, corridor, climb_exempt, fixed=None):
    """Knots every ~piece_s seconds of the new timing, but no closer than min_spacing metres
    along the curve (dense knots where the flight is slow make the min-snap wiggle), over the
    runs of :func:`_groups`: old-curve positions there (M + 1, 3), their durations (M,), each
    piece's box, the exempt pieces and the new index of each knot of traj (a knot merged
    away maps to the next kept one)."""
    pts, dur, box, parent = [traj.position([0.0])[0]], [], [], []
    knot_map = np.zeros(traj.n_segments + 1, int)
    for i, j, gbox in _groups(traj, new_time, piece_s, corridor, climb_exempt, fixed):
        a, b = traj.knots[i], traj.knots[j + 1]
        ta_, tb_ = new_time(np.array([a, b]))
        seg_len = float(np.linalg.norm(np.diff(traj.position(np.linspace(a, b, 33)), axis=0), axis=1).sum())
        n = max(1, min(int(math.ceil((tb_ - ta_) / piece_s)), int(seg_len // min_spacing)))
        # the old times whose new times are evenly spaced over the run
        old = np.linspace(a, b, 64)
        want = np.linspace(ta_, tb_, n + 1)
        t_old = np.interp(want, new_time(old), old)
        knot_map[i:j + 1] = len(dur)
        pts.extend(traj.position(t_old[1:]))
        dur.extend(np.maximum(np.diff(want), 1e-3))
        box.extend([gbox] * n)
        parent.extend([i] * n)
    knot_map[-1] = len(dur)
    parent = np.array(parent)
    boxes = None if corridor is None else np.array(box)
    exempt = tuple(int(j) for j in np.flatnonzero(np.isin(parent, list(climb_exempt))))
    return np.array(pts), np.array(dur), boxes, exempt, knot_map


def stretch_need(s, limits, climb_exempt_times=(), c: float = 0.85) -> np.ndarray:
    """(n,) per sample: the uniform stretch alpha that sample needs (see
    :func:`required_stretch`); below 1 where it has room to spare."""
    from constraints.bounds import V_MIN

    v, a, j, t = s["v"], s["a"], s["j"], s["t"]
    speed = np.linalg.norm(v, axis=1)
    safe = np.maximum(speed, 1e-12)
    tang = np.abs((a * v).sum(axis=1)) / safe
    tang = np.where(speed > 1e-9, tang, np.linalg.norm(a, axis=1))
    cross = np.cross(v, a)
    lat = np.where(speed > 1e-9, np.linalg.norm(cross, axis=1) / safe, 0.0)
    need = np.maximum.reduce([speed / limits.v_max, np.sqrt(tang / limits.a_max), np.sqrt(lat / limits.a_lat_max),
                              np.cbrt(np.linalg.norm(j, axis=1) / limits.jerk_max)])
    slow = c * V_MIN
    vh = np.hypot(v[:, 0], v[:, 1])
    rate = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.maximum(vh, 1e-12) ** 2
    need = np.maximum(need, np.where(vh > 1e-9, np.minimum(rate / limits.yaw_rate_max, vh / slow), 0.0))
    kappa = np.linalg.norm(cross, axis=1) / safe**3
    bad = (kappa > limits.kappa_max) & (speed > 1e-9)
    gamma = np.arctan2(np.abs(v[:, 2]), np.maximum(vh, 1e-300))
    exempt = np.zeros(len(t), bool)
    for lo, hi in climb_exempt_times:
        exempt |= (t >= lo) & (t <= hi)
    bad |= (gamma > limits.gamma_max) & (speed > 1e-9) & ~exempt
    if exempt.any():  # the column's own vertical bounds (speed alpha^-1, acceleration alpha^-2)
        col = np.maximum(np.abs(v[:, 2]) / limits.ascent_speed_max, np.sqrt(np.abs(a[:, 2]) / limits.ascent_accel_max))
        need = np.where(exempt, np.maximum(need, col), need)
    return np.where(bad, np.maximum(need, speed / slow), need)


def required_stretch(s, limits, climb_exempt_times=(), c: float = 0.85) -> float:
    """The least alpha such that stretching every duration by alpha meets the time-dependent
    bounds on these samples: speed, acceleration, jerk and lateral acceleration scale as
    alpha^-1, -2, -3, -2; heading rate (alpha^-1), curvature and climb angle (unchanged) are
    judged only above the speed ``V_MIN``, so a sample also passes once stretching brings it
    below c * V_MIN (c = 0.85: between two check samples 0.02 s apart the speed can change by
    a_max * 0.02 = 0.05 m/s, a tenth of V_MIN). May be below 1 (a trajectory with room to spare
    is sped up)."""
    need = stretch_need(s, limits, climb_exempt_times, c)
    return max(float(need.max()) if len(need) else 0.0, 1e-3) * (1.0 + 5e-3)  # 0.5 %: a peak between samples


def segment_need(traj: Trajectory, limits, climb_exempt=(), dt: float = 0.02) -> np.ndarray:
    """(N,) the stretch each segment of traj needs on its own (its samples' worst
    :func:`stretch_need`, with at least 16 samples per segment)."""
    n = np.maximum(16, np.ceil(traj.durations / dt).astype(int))
    seg = np.repeat(np.arange(traj.n_segments), n)
    frac = np.concatenate([np.arange(k) / k for k in n])
    t = traj.knots[seg] + frac * traj.durations[seg]
    s = {"t": t, "v": traj.evaluate(t, 1), "a": traj.evaluate(t, 2), "j": traj.evaluate(t, 3)}
    times = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
    need = stretch_need(s, limits, times)
    return np.maximum.reduceat(need, np.concatenate([[0], np.cumsum(n)[:-1]]))


def _local_fit(limits, durations, climb_exempt, resolve, dt, rounds: int = 10, target: float = 0.95):
    """Re-solve on durations (N,), then scale each piece's duration by the stretch it needs on
    its own (:func:`segment_need`, aiming at target) and re-solve again, up to rounds times; a
    local, not uniform, stretch. Changing one duration reshapes its neighbours too, so each
    step is damped (power 0.8, factor within [0.5, 2]). Returns the round whose duration
    after the final uniform stretch (sum T * worst need) is least, how it was solved and the
    rounds taken; (None, reason, 0) when the first re-solve fails."""
    T = np.asarray(durations, float).copy()
    best, best_est, how_best, how = None, math.inf, "", ""
    T_ok, step, retried = None, None, False
    for k in range(rounds):
        out, how = resolve(T)
        if out is None:
            if T_ok is None or retried:
                return best, (how_best if best is not None else how), k
            T, retried = T_ok * np.sqrt(step), True  # a smaller step from the last solved durations
            continue
        retried = False
        need = segment_need(out, limits, climb_exempt, dt)
        est = float(T.sum() * need.max())
        log.debug("local fit round %d: %.1f s, worst need %.2f at piece %d", k, T.sum(), need.max(), need.argmax())
        if est > 2.0 * best_est:  # diverging: the re-solved curves bend harder each round
            break
        if est < best_est:
            improved = est < 0.99 * best_est
            best, best_est, how_best = out, est, how
            if not improved and k >= 2 and need.max() <= 1.05:  # converged
                return best, how_best, k + 1
        # a piece over its bounds drags its neighbours' time up with it: slowing one piece alone
        # bends it and them harder (the knots stay put), so the pieces next to it stretch too
        over = np.where(need > target, need, 0.0)
        near = np.maximum(np.r_[over[1:], 0.0], np.r_[0.0, over[:-1]])
        step = np.clip(np.maximum(need, near) / target, 0.5, 2.0) ** 0.8
        T_ok, T = T, T * step
    return best, how_best, rounds


def hull_inside(traj: Trajectory, boxes, z_band=None, tol: float = 1e-9) -> bool:
    """Every Bernstein control point of piece i inside box i (and the band): the whole curve
    then is (convex hull), an exact test, not a sampled one."""
    cps = traj.bernstein(0)
    if boxes is not None:
        b = np.asarray(boxes, float)
        if ((cps < b[:, None, :3] - tol) | (cps > b[:, None, 3:] + tol)).any():
            return False
    if z_band is not None:
        if (cps[:, :, 2] < z_band[0] - tol).any() or (cps[:, :, 2] > z_band[1] + tol).any():
            return False
    return True


def _resolve(waypoints, durations, corridor, z_band, tan_gamma, climb_exempt, pass_waypoints):
    if corridor is None and z_band is None and tan_gamma is None:
        return closed_form(waypoints, durations), "closed_form"
    out, res = qp(waypoints, durations, boxes=corridor, z_band=z_band, tan_gamma=tan_gamma, climb_exempt=climb_exempt,
                  pass_waypoints=pass_waypoints)
    return out, f"qp ({res.status})"


def retime(traj: Trajectory, limits, corridor=None, boxes=None, z_band=None, tan_gamma=None, climb_exempt=(),
           fixed=None, n_grid: int = 400, piece_s: float = 1.0, min_spacing: float = 1.0,
           dt_check: float = 0.02, near_optimal: float = 1.20, worth_qp: float = 1.35) -> Trajectory:
    """The trajectory along traj's curve, timed close to time-optimally and smooth, with its
    report (checked on samples every dt_check seconds).

    Candidates, each finally stretched or shrunk uniformly until the tightest time-dependent
    bound (speed, acceleration, jerk, lateral acceleration, heading rate) is just met, which
    keeps its curve: (1) the closed-form min-snap through knots pinned on traj's curve about
    every piece_s seconds of toppra's timing (at most one per min_spacing metres), then each
    piece's duration scaled by the stretch it needs on its own and solved again, for a few
    rounds (:func:`_local_fit`: one tight corner then slows its own neighbourhood instead of
    the whole flight), kept only if every piece's Bernstein hull is inside its box; (2) unless
    (1) already holds every bound within near_optimal times toppra's duration, the same with
    the corridor QP (the corridor, the band and the climb bound kept exactly); (3) traj
    itself. The fastest candidate whose report holds wins (else the one with fewer failures):
    re-solving can make the curve bend harder than traj did, and then traj's own curve,
    merely retimed, is the safe answer.

    corridor: (N, 6) boxes per segment of traj; boxes: obstacle boxes for the clearance check;
    z_band, tan_gamma: the altitude band and climb bound of the QP; climb_exempt: segments of
    traj exempt from the climb bound (a vertical ascent).
    """
    t_start = time.perf_counter()
    info = {}
    columns = [(traj.knots[i], traj.knots[i + 1]) for i in climb_exempt]
    new_time, total, tinfo = toppra_profile(traj, limits, n_grid, columns)
    info.update(tinfo)

    def report_of(tr, cboxes, exempt):
        times = [(tr.knots[i], tr.knots[i + 1]) for i in exempt]
        cons = from_limits(limits, boxes=boxes, corridor=cboxes, knots=tr.knots, climb_exempt=times)
        return check(tr.sample_with_knots(dt_check), cons)

    def fit_time(tr, cboxes, exempt):
        times = [(tr.knots[i], tr.knots[i + 1]) for i in exempt]
        alpha = required_stretch(tr.sample_with_knots(dt_check), limits, times)
        for attempt in range(6):
            if attempt:
                alpha *= 1.05  # the samples moved: a little more
            out = Trajectory(tr.coeffs, tr.durations * alpha, tr.waypoints, info=dict(tr.info))
            rep = report_of(out, cboxes, exempt)
            if not any(n in rep.failed() for n in (*TIME_POWER, "curvature", "climb_angle")):
                break
        return out, rep, alpha

    candidates = []
    # (0) traj's own curve under a smooth time map (no re-solve: the corridor guarantee stays)
    from .time_map import time_map

    tm = time_map(traj, limits, corridor, climb_exempt, z_band=z_band, dt_check=dt_check)
    if tm is not None:
        tr, rep, alpha = fit_time(tm.trajectory, tm.boxes, tm.exempt)
        candidates.append((tr, rep, {"candidate": "traj's curve under a smooth time map", "stretch": alpha,
                                     "corridor": tm.boxes, "climb_exempt": tm.exempt, "knot_map": tm.knot_map,
                                     "time_map": tm.info}))
    else:
        info.setdefault("resolve_attempts", []).append("time map: no result (a piece leaves its box, or the map folds)")

    def settled(factor):
        ok = [c for c in candidates if c[1].ok]
        return bool(ok) and min(c[0].duration for c in ok) <= factor * total

    if settled(near_optimal):
        return _finish(traj, candidates, info, total, t_start)
    length = traj.length()
    # (1) the closed form through knots pinned on traj's curve (O(N) per round); it keeps the
    # corridor guarantee only if every piece's Bernstein hull is inside its box, checked exactly
    w, durations, cboxes_f, exempt_f, knot_map_f = _subdivide(traj, new_time, piece_s, max(min_spacing, length / 400),
                                                              corridor, climb_exempt, fixed)
    cf, _, rounds = _local_fit(limits, durations, exempt_f, lambda T: (closed_form(w, T), "closed_form"), dt_check)
    if cf is not None and hull_inside(cf, cboxes_f, z_band):
        tr, rep, alpha = fit_time(cf, cboxes_f, exempt_f)
        candidates.append((tr, rep, {"candidate": "closed form through the pinned knots on toppra's timing", "stretch": alpha,
                                     "corridor": cboxes_f, "climb_exempt": exempt_f, "knot_map": knot_map_f}))
    else:
        info.setdefault("resolve_attempts", []).append(f"{len(durations)} pieces, closed form: leaves its boxes")
    good_enough = settled(worth_qp)
    # (2) the QP (corridor, band, climb) re-solved the same way, unless the closed form is
    # already within near_optimal of toppra's bound: finer knots follow the profile better but
    # make a bigger QP, which can stall, so coarser next; pinned to traj's curve, then (in a
    # corridor) free but for the fixed knots (free knots can bunch up and leave the timing behind)
    sizes = [(piece_s, max(min_spacing, length / 200)), (4 * piece_s, max(16 * min_spacing, length / 50))]
    attempts = [] if good_enough else [(ps, ms, True) for ps, ms in sizes]
    if corridor is not None and not good_enough:
        attempts += [(ps, ms, False) for ps, ms in sizes]
    resolved = None
    for ps, ms, pinned in attempts:
        w, durations, cboxes, exempt, knot_map = _subdivide(traj, new_time, ps, ms, corridor, climb_exempt, fixed)
        pin = True if pinned else (set(range(1, len(w) - 1)) if fixed is None else {int(knot_map[i]) for i in fixed})
        resolved, how, rounds = _local_fit(
            limits, durations, exempt, lambda T: _resolve(w, T, cboxes, z_band, tan_gamma, exempt, pin), dt_check)
        info.setdefault("resolve_attempts", []).append(
            f"{len(durations)} pieces, {'pinned' if pinned else 'free'}: {how}, {rounds} local rounds")
        if resolved is not None:
            break
    if resolved is not None:
        tr, rep, alpha = fit_time(resolved, cboxes, exempt)
        candidates.append((tr, rep, {"candidate": f"re-solved on toppra's timing ({how})", "stretch": alpha,
                                     "corridor": cboxes, "climb_exempt": exempt, "knot_map": knot_map}))
    tr, rep, alpha = fit_time(traj, corridor, tuple(climb_exempt))
    candidates.append((tr, rep, {"candidate": "input curve, uniformly retimed", "stretch": alpha, "corridor": corridor,
                                 "climb_exempt": tuple(climb_exempt), "knot_map": np.arange(traj.n_segments + 1)}))
    return _finish(traj, candidates, info, total, t_start)


def _finish(traj, candidates, info, total, t_start):
    """The fastest candidate whose report holds (else the one with fewest failures)."""
    best = min(candidates, key=lambda c: (len(c[1].failed()), c[0].duration))
    cur, rep, extra = best
    cur.report = rep
    cur.info = {**traj.info, **info, **extra, "method": f"retimed {traj.info.get('method', '')}".strip(),
                "retime_s": time.perf_counter() - t_start,
                "candidates": [(c[2]["candidate"], round(c[0].duration, 3), c[1].failed()) for c in candidates]}
    log.debug("retime: %.2f s (toppra %.2f s), %s, report ok=%s", cur.duration, total, extra["candidate"], rep.ok)
    return cur
