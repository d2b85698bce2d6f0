"""Retiming a fixed curve by a smooth time map: q(t) = p(tau(t)).

The curve p (a :class:`Trajectory`, in its own time tau) is kept exactly; only the speed along
it changes, through tau_dot = F(tau). Every bound on the speed profile is a bound on F or on
G = F^2 at each tau, computed from p's exact derivatives on a dense grid:

* speed |p'| F <= v_max; lateral acceleration |p' x p''| / |p'| G <= a_lat_max (the term in F'
  is along the velocity); heading rate (p' x p'')_z / |p'_h|^2 F <= yaw_rate_max (the same);
* where the curve bends tighter than R_min, or climbs steeper than gamma_max outside an
  ascent column, the speed |p'| F stays below ``slow`` (the corner pace, under the judging
  speed, where the report does not
  judge those bounds: a multirotor takes such a corner at walking pace);
* in the ascent columns |p'_z| F <= ascent_speed_max;
* tangential acceleration c G + |p'| G' / 2 with c = p'' . p'/|p'| within +-a_max (the
  ascent acceleration in the columns): a forward and a backward pass over the grid, as in
  the numerical-integration TOPP (Bobrow; Pham's TOPP-RA solves the same problem).

The profile is then smoothed so that the acceleration is continuous and the jerk bounded:
the squared speed (see :func:`_smooth`) is eroded (a running minimum) over ``smooth_s``
seconds and averaged by a kernel of the same support, so the smooth profile never exceeds the
admissible one (each average is over values no larger than the centre's). The result is written back as degree-7 pieces: at knots about
every ``piece_s`` seconds (and at every knot of p, so each piece lies on one segment of p and in
its corridor box) the position, velocity, acceleration and jerk of p(tau(t)) are matched by a
Hermite interpolant, so the trajectory is continuous up to jerk. Between knots it stays within
a millimetre of the curve (a few millimetres ahead of or behind the intended timing); corridor containment is then checked exactly on each
piece's Bernstein hull, and every bound on dense samples (the caller stretches uniformly for
what the grid missed).

The base curve starts and ends at rest with zero acceleration and jerk (the min-snap's
boundary conditions), so q does too for any finite F; near the ends F starts from the base's
own timing (F = 1).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgtsv

from constraints import InfeasibleError, Kinematics, check_time
from constraints.jit import lazy_kernel
from constraints.kinematics import SharedSamples, corner_pace

from ..corridor import hull_inside
from ..trajectory import MAX_SAMPLES, Method, Trajectory, falling_factorial
from .stretch import stretch_need, stretch_of

__all__ = ["time_map", "TimeMapResult"]

log = logging.getLogger(__name__)


def _hermite_inverse() -> np.ndarray:
    """(8, 8) H^-1: power coefficients of a degree-7 piece on [0, 1] from its value and first
    three derivatives (in normalised time) at 0 and at 1."""
    H = np.zeros((8, 8))
    for d in range(4):
        H[d, d] = math.factorial(d)
        for k in range(d, 8):
            H[4 + d, k] = falling_factorial(k, d)
    return np.linalg.inv(H)


_HINV = _hermite_inverse()
#: the jerk of the ramp from and to rest, as a share of jerk_max (the rest is the Hermite
#: pieces' and the smoothing's)
RAMP_JERK = 0.7
#: near a rest end the pieces are this share of piece_s long. The ramp's jerk drops to zero
#: where its acceleration reaches the cap (a corner 0.35 s from rest with the defaults), which
#: no C^3 piece follows: a piece of piece_s across it overshot the acceleration by 8 % (2.61
#: against 2.425 m/s^2), and every city flight of the mission took a second round to lower the
#: profile around it. A quarter piece overshoots a quarter as much; with the accelerations'
#: room at margin^2 the mission takes one build a flight, 23 -> 11 rounds, 1509.7 -> 1512.5 s
#: (as long as the short pieces end before the speed nears v_max: there the smoothing's own
#: jerk steps are what a long piece averages out; ending 2.5 s from rest they made 21 rounds)
END_PIECE_SHARE = 0.25
# G = F^2 at the rest ends: the base curve's own timing (the jerk-limited ramp caps the speed
# there: 0.25 gave the same mission flights; 4 left one flight with a jerk peak to stretch for)
_END_G = 1.0


@dataclass
class TimeMapResult:
    """The retimed trajectory (its ``corridor``, ``climb_exempt`` and ``knot_map``: the boxes of
    its pieces, the exempt pieces and the piece where each knot of p starts), the number of
    rebuild rounds, the worst stretch its samples still needed, and the wall time (s)."""

    trajectory: Trajectory
    rounds: int
    worst_need: float
    time_s: float
    unsmoothed_s: float  # the profile's duration before smoothing
    samples: dict | None = None  # the trajectory's samples its worst need was read on (every dt_check s, every knot)

    def summary(self) -> dict:
        return {"pieces": self.trajectory.n_segments, "rounds": self.rounds, "worst_need": self.worst_need,
                "time_s": self.time_s, "unsmoothed_s": self.unsmoothed_s}


#: a segment longer than twice this (s of the base curve's time) plus two coarse steps is
#: gridded every dtau only within this of its ends, where its corners and the ramps from and to
#: rest are, and every :data:`LONG_SEGMENT_STEP` dtau in between, where a long street's piece
#: runs straight at its cap. On the delivery mission the time map's grid has 54 % fewer points
#: (its 32 s pieces), the time map 41.2 -> 28.0 ms, and every flight as fast or faster (the
#: mission 1512.88 -> 1506.93 s, the city example 334.16 -> 333.50 s, free space 16.725 ->
#: 16.705 s; the warehouse, whose segments are all short, the same). The whole grid at 0.04 s
#: had made 12 instead of 14 of 17 replans along a warehouse flight hold their bounds from a
#: moving start; 3 s edges or steps of 0.04-0.1 s gave the mission 1508-1509 s.
LONG_SEGMENT_EDGE_S = 2.0
#: the grid step in the middle of a long segment, in units of dtau
LONG_SEGMENT_STEP = 3.0


def _grid(traj, dtau):
    """Dense parameter values (every knot included) and each one's segment: every dtau s of
    the base curve's time, in a long segment's middle every :data:`LONG_SEGMENT_STEP` dtau."""
    T, knots = traj.durations, traj.knots
    edge, coarse = LONG_SEGMENT_EDGE_S, LONG_SEGMENT_STEP * dtau
    long_ = T > 2.0 * edge + 2.0 * coarse
    ne = int(math.ceil(edge / dtau - 1e-9))  # points in each fine edge
    nm = np.where(long_, np.ceil((T - 2.0 * edge) / coarse - 1e-9), 0).astype(np.int64)  # in the middle
    n = np.where(long_, 2 * ne + nm, np.maximum(8, np.ceil(T / dtau).astype(np.int64)))
    seg = np.repeat(np.arange(traj.n_segments), n)
    j = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n)  # 0 .. n - 1 within each segment
    local = j / n[seg] * T[seg]
    if long_.any():
        on = long_[seg]
        jl, Tl, nml = j[on], T[seg[on]], nm[seg[on]]
        mid = Tl - 2.0 * edge
        local[on] = np.where(jl < ne, jl * (edge / ne),
                             np.where(jl < ne + nml, edge + (jl - ne) * (mid / np.maximum(nml, 1)),
                                      edge + mid + (jl - ne - nml) * (edge / ne)))
    tau = np.append(knots[seg] + local, traj.duration)
    seg = np.append(seg, traj.n_segments - 1)
    keep = np.concatenate([[True], np.diff(tau) > 1e-12 * max(1.0, traj.duration)])  # a tiny segment
    return tau[keep], seg[keep]


def _caps(k, seg, limits, exempt, slow):
    """(G_cap (N,), a_tangential (N,)): the bound on G = F^2 from every speed-type bound and
    the tangential acceleration limit at each grid point (k: the :class:`Kinematics` of the
    curve's first two derivatives in its own time), in one compiled pass (:func:`_caps_pass`)."""
    col = np.isin(seg, list(exempt))
    G, a_t = np.empty(len(seg)), np.empty(len(seg))
    _caps_kernel()(k.speed, k.moving, k.horizontal_speed, k.lateral_acceleration, k.heading_rate, k.curvature,
                   k.steeper_than(limits.gamma_max), np.ascontiguousarray(k.v[:, 2]), col, float(limits.v_max),
                   float(limits.a_lat_max), float(limits.yaw_rate_max), float(limits.kappa_max),
                   float(limits.ascent_speed_max), float(slow), float(limits.a_max),
                   float(min(limits.a_max, limits.ascent_accel_max)), G, a_t)
    return G, a_t


def _caps_pass(sp, moving, vh, lateral, heading, curvature, steep, vz, col, v_max, a_lat_max, yaw_rate_max,
               kappa_max, ascent_speed_max, slow, a_max, a_column, G, a_t):
    """The caps of :func:`_caps` for each grid point into G and a_t (N,): F = dtau/dt under
    every bound, G = F^2 (compiled: a dozen numpy passes over ~10^4 points a flight before);
    steep (N,) bool: climbing steeper than the bound (``Kinematics.steeper_than``)."""
    big = 1e6  # a cap on F (G = F^2 <= 1e12) where a bound does not bind

    def cap(num, den, on):  # num / den where on and den > 0, else big (no overflow)
        return min(num / den, big) if on and den > 1e-12 else big

    for m in range(len(sp)):
        on = moving[m]
        s = sp[m]
        F = min(big, cap(v_max, s, on))
        F = min(F, math.sqrt(cap(a_lat_max, lateral[m], on)))
        # heading rate is judged only above the judging speed (as in the report): below slow it never binds
        F = min(F, max(cap(yaw_rate_max, heading[m], vh[m] > 1e-9), cap(slow, s, on)))
        if on and (curvature[m] > kappa_max or (steep[m] and not col[m])):
            F = min(F, cap(slow, s, on))  # tighter than R_min, steeper than gamma_max: the corner pace
        if col[m]:
            F = min(F, cap(ascent_speed_max, abs(vz[m]), True))
        G[m] = F * F
        a_t[m] = a_column if col[m] else a_max


_caps_kernel = lazy_kernel(_caps_pass)


def _jerk_ramp(x, J, A):
    """Speed (m/s) at distance x (m) from rest of a ramp at jerk J until the acceleration is A
    (v = J t^2 / 2, x = J t^3 / 6), then unbounded (the acceleration passes take over)."""
    x1 = A**3 / (6.0 * J**2)  # where the jerk phase ends
    out = np.full(np.shape(x), 1e6)
    near = x < x1  # the few metres from rest (the cube root over every point cost 2 ms a flight)
    t = np.cbrt(6.0 * np.maximum(x[near], 0.0) / J)
    out[near] = 0.5 * J * t**2
    return out


class _Steps(NamedTuple):
    """The grid's steps, made once per time map (each pass read them anew: a tenth of its
    numpy calls): dtau (N - 1,) the parameter steps, mid (N - 1,) |p'| over each step (0 only at
    a rest end) and x (N,) m the arc length at each grid point."""

    dtau: np.ndarray
    mid: np.ndarray
    x: np.ndarray

    @staticmethod
    def of(tau, sp) -> "_Steps":
        dtau = np.diff(tau)
        mid = 0.5 * (sp[1:] + sp[:-1])
        return _Steps(dtau, mid, np.concatenate([[0.0], np.cumsum(mid * dtau)]))


def _passes(G_cap, tau, sp, c, a_t, G0, G1, steps: _Steps | None = None):
    """The largest G under G_cap with |c G + |p'| G' / 2| <= a_t (explicit steps on the grid)."""
    steps = _Steps.of(tau, sp) if steps is None else steps
    G = np.minimum(G_cap, 1e12).astype(float)
    G[0], G[-1] = min(G[0], G0), min(G[-1], G1)
    mid = np.maximum(steps.mid, 1e-12)  # |p'| over each step (0 only at a rest end)
    _pass_kernel()(G, steps.dtau, mid, np.ascontiguousarray(c, float), np.ascontiguousarray(a_t, float))
    return G


def _sweeps(G, dtau, mid, c, a_t):
    """The two sweeps, compiled by numba (a sequential recurrence over ~10^4 points)."""
    # |c G + |p'| G' / 2| <= a; the c G term is taken at the unknown end of each step
    # where that damps it (semi-implicit), so a near-stop of the base curve (|p'| -> 0,
    # |c| G large) cannot overshoot to a false zero
    n = len(G)
    for k in range(n - 1):  # accelerating: G' <= 2 (a - c G) / |p'|
        r = 2.0 * dtau[k] / mid[k]
        if c[k + 1] > 0.0:
            g = (G[k] + r * a_t[k]) / (1.0 + r * c[k + 1])
        else:
            g = G[k] + r * (a_t[k] - c[k] * G[k])
        G[k + 1] = min(G[k + 1], max(g, 0.0))
    for k in range(n - 2, -1, -1):  # braking: G' >= -2 (a + c G) / |p'|
        r = 2.0 * dtau[k] / mid[k]
        if c[k] < 0.0:
            g = (G[k + 1] + r * a_t[k + 1]) / (1.0 - r * c[k])
        else:
            g = G[k + 1] + r * (a_t[k + 1] + c[k + 1] * G[k + 1])
        G[k] = min(G[k], max(g, 0.0))


_pass_kernel = lazy_kernel(_sweeps)


def _interp_walk(x, xp, fp, out):
    """np.interp(x, xp, fp) into out (x (n,) best increasing, xp (k,) non-empty and
    non-decreasing; at a repeated xp the last of its values, as numpy): numpy's formula and end
    values bit for bit, the interval found by a walk from the last one instead of a binary
    search per point."""
    k = len(xp)
    j = 0
    for i in range(len(x)):
        v = x[i]
        if math.isnan(v):
            out[i] = v
        elif v < xp[0]:
            out[i] = fp[0]
        elif v >= xp[k - 1]:
            out[i] = fp[k - 1]
        else:
            while j > 0 and xp[j] > v:
                j -= 1
            while xp[j + 1] <= v:
                j += 1
            if xp[j] == v:
                out[i] = fp[j]
            else:
                slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
                r = slope * (v - xp[j]) + fp[j]
                if math.isnan(r):  # numpy's second try from the right end
                    r = slope * (v - xp[j + 1]) + fp[j + 1]
                    if math.isnan(r) and fp[j] == fp[j + 1]:
                        r = fp[j]
                out[i] = r


def _erode(a, size, out):
    """The running minimum of a (n,) over windows of ``size`` points into out (what
    ``minimum_filter1d(a, size, mode="nearest")`` gives: the window's centre at size // 2):
    a queue of the window's ascending minima, O(n)."""
    n = len(a)
    before = size // 2
    after = size - before - 1
    queue = np.empty(n, np.int64)  # indices of ascending values, the window's minimum first
    head = tail = 0
    nxt = 0  # the next index to enter the window
    for i in range(n):
        hi = min(n - 1, i + after)
        while nxt <= hi:
            while tail > head and a[queue[tail - 1]] >= a[nxt]:
                tail -= 1
            queue[tail] = nxt
            tail += 1
            nxt += 1
        while queue[head] < i - before:
            head += 1
        out[i] = a[queue[head]]


def _box_average(a, m, out):
    """The mean of a (n,) over windows of m points into out, a's ends repeated beyond them: a
    running sum, as ``uniform_filter1d(a, m, mode="nearest")`` takes it (the same additions in
    the same order, so the same values bit for bit)."""
    n = len(a)
    before = m // 2
    total = 0.0
    for q in range(m):
        total += a[min(max(q - before, 0), n - 1)]
    out[0] = total / m
    for q in range(1, n):
        total += a[min(max(q + m - 1 - before, 0), n - 1)] - a[min(max(q - 1 - before, 0), n - 1)]
        out[q] = total / m


def _resampled_average(u, xs, ys, erode, m, at, out):
    """ys (k,) given at xs (k,), resampled onto the even grid u (U,), eroded over ``erode``
    points (0: not), averaged by three box filters of m points (a quadratic B-spline kernel)
    and read back at the points at (n,) into out: the smoothing of :func:`_smooth` in one
    compiled pass (a dozen numpy and scipy calls over ~10^5 points a flight before)."""
    if len(u) == 0 or len(xs) == 0:
        raise ValueError("resampled average: no grid or no values")
    a = np.empty(len(u))
    b = np.empty(len(u))
    _interp_walk(u, xs, ys, a)
    if erode > 0:
        _erode(a, erode, b)
        a, b = b, a
    for _ in range(3):
        _box_average(a, m, b)
        a, b = b, a
    _interp_walk(at, u, a, out)


_average_kernel = lazy_kernel(_resampled_average, helpers=(_interp_walk, _erode, _box_average))


def _dilate(a, size, out):
    """The running maximum of a (n,) over windows of ``size`` points into out: the running
    minimum of -a, negated (``maximum_filter1d(a, size, mode="nearest")``, exactly: negation
    is exact)."""
    neg = -a
    _erode(neg, size, out)
    for i in range(len(out)):
        out[i] = -out[i]


_dilate_kernel = lazy_kernel(_dilate, helpers=(_erode,))


def _smooth(G, tau, sp, smooth_s, ramp_m, eps=0.05, dt_u=0.01, dx=0.05, steps: _Steps | None = None):
    """G smoothed, never above it (a function of tau).

    What is smoothed is rho = G (|p'|^2 + eps^2): the squared physical speed |p'|^2 G, plus a
    little of G itself so that it stays positive where the base curve is at rest (its ends);
    smoothing G alone would carry the base's own speed variations into the result. Along the
    flight, rho is eroded (a running minimum) over smooth_s seconds of its own timing and
    averaged by a kernel of the same support, so it does not exceed the admissible rho. From
    and to rest (within ramp_m metres of the ends, blended over as much again) the erosion
    would delay the start without end (a running minimum of a ramp lags it); there rho is
    averaged along the arc length instead, where a ramp at constant acceleration is linear
    (v^2 = 2 a x) and its average stays on it; the jerk-limited start (v^2 ~ x^(4/3)) is
    convex, so there the average can rise above G, and the final minimum with G keeps it
    under (the acceleration this clip leaves is continuous to a few mm/s^2, and the Hermite
    pieces are continuous up to jerk by construction)."""
    steps = _Steps.of(tau, sp) if steps is None else steps
    w = sp**2 + eps**2
    rho = G * w
    # along the flight, in time
    F = np.sqrt(np.maximum(G, 1e-18))
    t0 = np.concatenate([[0.0], np.cumsum(2.0 * steps.dtau / (F[1:] + F[:-1]))])
    tu = np.arange(0.0, t0[-1] + dt_u, dt_u)
    m = max(1, int(round(smooth_s / 3.0 / dt_u)))
    S_t = np.empty_like(rho)
    _average_kernel()(tu, t0, rho, 3 * m, m, t0, S_t)
    # near the ends, along the arc length
    x = steps.x
    keep = np.concatenate([[True], np.diff(x) > 1e-12])
    xu = np.arange(0.0, x[-1] + dx, dx)
    mx = max(1, int(round(ramp_m / 3.0 / dx)))  # support ramp_m: a second at v_max where braking begins
    d = np.minimum(x, x[-1] - x)
    b = np.clip((d - ramp_m) / ramp_m, 0.0, 1.0)
    b = b * b * (3.0 - 2.0 * b)  # smoothstep: 0 within ramp_m of an end, 1 beyond 2 ramp_m
    # the arc-length average is read only within 2 ramp_m of an end: it is made over that
    # stretch and the three filters' reach beyond it, not over the whole flight
    near = b < 1.0
    S_x = np.zeros_like(rho)
    k1 = min(len(xu), int(math.ceil((2.0 * ramp_m + 3 * (mx + 1) * dx) / dx)) + 1)
    k0 = len(xu) - k1
    if k0 <= k1:  # a short flight: the two stretches meet
        spans = [(xu, near)]
    else:
        spans = [(xu[:k1], near & (x <= xu[k1 - 1])), (xu[k0:], near & (x >= xu[k0]))]
    xk, rk = x[keep], rho[keep]
    for u, at in spans:
        out = np.empty(int(np.count_nonzero(at)))
        _average_kernel()(u, xk, rk, 0, mx, x[at], out)
        S_x[at] = out
    return np.minimum((b * S_t + (1.0 - b) * S_x) / w, G)


def time_map(traj: Trajectory, limits, corridor=None, climb_exempt=(), dtau: float = 0.02,
             smooth_s: float = 1.0, piece_s: float = 1.0, slow: float | None = None, margin: float = 0.97,
             z_band=None, tol: float = 1e-3, rounds: int = 4, dt_check: float = 0.02, moving=(False, False)):
    """traj's curve retimed near-optimally and smoothly (see the module docstring); a
    :class:`TimeMapResult`, or None when a piece's hull leaves its box by more than tol m
    even after halving piece_s twice. corridor: (N, 6) a box per segment of traj;
    climb_exempt: segments of traj in an ascent column; margin: the caps are scaled by it (the
    grid is dense but not continuous). After each build the result is sampled every dt_check
    seconds; where a sample still needs a stretch (jerk, which the caps do not see, or what
    the smoothing and the grid let through) the cap there and within :data:`NEED_SPREAD`
    smoothing supports of it is lowered by that need and the profile rebuilt, up to
    ``rounds`` times; the round with the shortest duration after the
    caller's final uniform stretch is returned. The first build (between rest ends) is tight:
    the accelerations capped at margin^2 and quarter pieces at the jerk ramps' corners
    (:data:`END_PIECE_SHARE`); when it needs no stretch the rounds stop there, else they
    start from the plain profile (accelerations at margin, full pieces), not counting it.
    moving: (start, end) True at an end that is not at rest (a replan from a moving state): there the base's own timing is held, F = 1 with
    F' = F'' = 0 (so position, velocity, acceleration and jerk there are the base's), over
    :func:`_hold_m` metres, blended into the profile over as much again."""
    t_start = time.perf_counter()
    slow = corner_pace() if slow is None else slow
    exempt = {int(i) for i in climb_exempt}
    tau, seg = _grid(traj, dtau)
    d1, d2 = traj._evaluate_many(tau, (1, 2))  # the segments located once
    kin = Kinematics(d1, d2)
    sp, c = kin.speed, kin.along_path_acceleration
    G_cap, a_t = _caps(kin, seg, limits, exempt, slow)
    # leaving and reaching rest with bounded jerk: within the distance a jerk-limited ramp
    # needs to reach a_max, the speed is at most that ramp's (the passes take over after it)
    steps = _Steps.of(tau, sp)
    x = steps.x
    moving = (bool(moving[0]), bool(moving[1]))
    from_rest = np.minimum(np.inf if moving[0] else x, np.inf if moving[1] else x[-1] - x)
    G_cap = G_cap * margin**2
    J_ramp = RAMP_JERK * limits.jerk_max

    def profile_caps(a_room):  # the caps with the ramps from and to rest up to a_max * a_room
        ramp = _jerk_ramp(from_rest, J_ramp, limits.a_max * a_room)
        ramp_cap = np.where(sp > 1e-9, ramp**2 / np.maximum(sp, 1e-12) ** 2, 1e12) * margin**2
        return np.minimum(G_cap, ramp_cap), ramp_cap

    # The first build is the tight one: every cap leaves the same room in the units of the
    # stretch a sample needs (speed v / v_max, accelerations sqrt(a / a_max)), the accelerations
    # at margin^2, so the caller's uniform stretch gives all of it back; and short pieces at
    # the ramps' corners. Where a sample of it still needs time (jerk at lower jerk limits),
    # the rounds go on as before from the plain profile (accelerations at margin), whose room
    # they free by lowering the profile where samples need it.
    tight = not any(moving)  # from a moving end no stretch follows to give the room back
    plain_caps = profile_caps(margin)
    G_cap, ramp_cap = profile_caps(margin**2) if tight else plain_caps
    a_room = margin**2 if tight else margin
    boxes = None if corridor is None else np.asarray(corridor, float)
    best = None
    if any(moving):  # no uniform stretch follows: the rounds alone must meet every bound
        rounds = max(rounds, MOVING_ROUNDS)
    # from a moving end no stretch takes up the margin the wide lowering leaves, and the
    # rounds alone must meet every bound: lowered only where the samples need it
    spread = 0.0 if any(moving) else NEED_SPREAD * smooth_s
    kept = mode_best = None
    # the passes under the plain caps alone: the time-optimal reference (the room left as by
    # the plain profile), and the check that the flight's samples fit
    G = _passes(plain_caps[0], tau, sp, c, a_t * margin, _END_G, _END_G, steps)
    unsmoothed = _check_duration(G, tau, dt_check, limits, margin, steps)
    k = built_rounds = discarded = 0
    wide = False  # whether this round's caps were lowered wide
    while built_rounds <= rounds:
        check_time("retiming (time map)")
        if k > 0 or tight:
            G = _passes(G_cap, tau, sp, c, a_t * a_room, _END_G, _END_G, steps)
            _check_duration(G, tau, dt_check, limits, margin, steps)  # a lowered round may be too long
        Gs = _smooth(G, tau, sp, smooth_s, limits.v_max**2 / (2.0 * limits.a_max), steps=steps)
        if any(moving):
            Gs = _hold_ends(Gs, x, sp, moving, limits, G_cap, np.linalg.norm(d2, axis=1) / (margin * a_t))
        ends = _corner_ends(G, ramp_cap, x, a_t * a_room, J_ramp, piece_s) if tight else (0.0, 0.0)
        built = _build(traj, tau, Gs, boxes, exempt, piece_s, z_band, tol, moving, ends, steps.dtau)
        if built is None:
            return best
        out, t_of = built
        times = [(out.knots[i], out.knots[i + 1]) for i in out.climb_exempt]
        # what the stretch needs read (and the report, after the stretch: with their kinematics)
        s = SharedSamples(out.sample_with_knots(dt_check))
        need = stretch_need(s, limits, times)
        worst = float(need.max())
        result = TimeMapResult(out, k - discarded, worst, time.perf_counter() - t_start, unsmoothed, s)
        if best is None or _better(out.duration, worst, best, any(moving)):
            if best is not None:
                best.samples = None  # only the result's samples are kept
            best = result
        else:
            result.samples = None
        improved = mode_best is None or _better(out.duration, worst, mode_best, any(moving))
        if improved:
            mode_best = result
            kept = (G_cap, Gs, s["t"], need, t_of)
        log.debug("time map round %d: %.1f s, worst need %.3f%s", k, out.duration, worst, " (tight)" if tight else "")
        k += 1
        t_s = s["t"]
        if tight:
            if worst <= 1.0:
                break
            tight, a_room, G_cap, mode_best, kept = False, margin, plain_caps[0], None, None
            discarded = 1  # the plain profile's first build is round 0
            continue
        built_rounds += 1
        if wide and not improved:
            # the wide lowering made it worse (a short flight near rest, the ascent column):
            # from the best round again, lowering only where its samples need time, and that
            # round is not counted
            spread = 0.0
            built_rounds -= 1
            G_cap, Gs, t_s, need, t_of = kept
        elif worst <= 1.0:
            break
        # lower the cap where samples still need time (G scales as 1 / need^2), around them too
        wide = spread > 0.0 and float(need.max()) <= SPREAD_WORST_MAX
        if wide:
            need_grid = _spread(t_s, need, spread, dt_check, t_of)
        else:
            need_grid = np.interp(tau, np.interp(t_s, t_of, tau), need)
        G_cap = np.where(need_grid > 1.0, np.minimum(G_cap, Gs / np.maximum(need_grid, 1.0) ** 2 * margin**2), G_cap)
    return best


#: how far (in smoothing supports, smooth_s, either side) a sample's need for more time lowers
#: the cap around it. A dip as narrow as the need is as steep as the smoothing lets it be, and
#: its sides make new jerk: the mission's flights took two to five rounds to come down to a
#: need of about 1.0, which left the margin in the profile. Spread over 2 smooth_s most
#: flights' second round needs none (0.97-0.99: the margin, which the uniform stretch gives
#: back): the mission's flight 1546.0 -> 1509.7 s in 23 rounds instead of 33; the city example
#: 341.2 -> 333.6 s, the warehouse 43.26 -> 43.07 s, free space 17.05 -> 16.85 s, random walks
#: of 20 segments 0.6-2.2 % shorter. 1 smooth_s gave the mission 1530.5 s, 3 gave 1512.2 s,
#: a tent instead of a plateau 1573.8 s. Where the wide lowering makes a round worse (the
#: ascent column, near rest all along) the rounds go on from the best one without it.
NEED_SPREAD = 2.0

#: the spread is for a round whose worst need is at most this: the smoothing's sides leave
#: 1.016-1.024 on the mission's flights; a larger need is a local excess the caps missed,
#: which a spread need^2 over four seconds flattens (a short random flight with need 1.79:
#: 19.4 s spread against 17.8 s narrowly). On 20 random flights 1.05 and 1.1 gave the same,
#: 1.2 made one 3 % slower, no limit that one 9 %.
SPREAD_WORST_MAX = 1.1


def _spread(t, need, width, cell, t_grid):
    """The need (M,) of samples at times t (M,) s (increasing), raised to its largest within
    +-width s, at the grid's times t_grid (N,) s: on cells of ``cell`` s (each holds the
    largest need of its samples, so no peak is lost between samples)."""
    idx = np.minimum((np.asarray(t) / cell).astype(np.int64), int(t_grid[-1] / cell) + 1)
    n = int(max(idx.max(), t_grid[-1] / cell)) + 2
    cells = np.zeros(n)
    np.maximum.at(cells, idx, need)
    spread = np.empty_like(cells)
    _dilate_kernel()(cells, 2 * int(math.ceil(width / cell)) + 1, spread)
    cells = spread
    return cells[np.clip((np.asarray(t_grid) / cell).astype(np.int64), 0, n - 1)]


def _check_duration(G, tau, dt_check, limits, margin, steps: _Steps | None = None) -> float:
    """The duration (s) of the passes' profile G; InfeasibleError when the fastest timing of the
    curve is longer than a flight that can be checked (MAX_SAMPLES every dt_check), before the
    smoothing's arrays (a sample per 0.01 s of it) are made. G, before any smoothing, with its
    margin taken off (G holds margin^2 of the caps; the final uniform stretch can shrink by as
    much) is a lower bound on any timing of the curve."""
    dtau = np.diff(tau) if steps is None else steps.dtau
    duration = float(2.0 * np.sum(dtau / (np.sqrt(G[1:]) + np.sqrt(G[:-1]))))
    fastest = margin * duration
    if not fastest / dt_check <= MAX_SAMPLES:
        raise InfeasibleError(
            f"retiming: the fastest timing of the curve under the limits takes {fastest:.4g} s, longer than can be "
            f"checked ({MAX_SAMPLES} samples every {dt_check:g} s); a limit is far too small (v_max {limits.v_max:g} "
            f"m/s, a_max {limits.a_max:g} and a_lat_max {limits.a_lat_max:g} m/s^2, jerk_max {limits.jerk_max:g} m/s^3, "
            f"yaw_rate_max {limits.yaw_rate_max_deg:g} deg/s)", failed=["retiming"])
    return duration


#: rebuild rounds from a moving end, where no uniform stretch follows to take up what is left
MOVING_ROUNDS = 12


def _better(duration, worst, best, moving) -> bool:
    """Whether a round beats the best so far: the shortest after the caller's uniform stretch
    (:func:`~trajopt.timing.stretch.stretch_of` its worst need, below 1 a shrink);
    from a moving end (no stretch), one that needs none first, then the shortest."""
    if moving:
        return (worst > 1.0, duration if worst <= 1.0 else worst) < (best.worst_need > 1.0, best.trajectory.duration
                                                                       if best.worst_need <= 1.0 else best.worst_need)
    return duration * stretch_of(worst) < best.trajectory.duration * stretch_of(best.worst_need)


def _hold_m(speed: float) -> float:
    """Metres over which a moving end keeps the base's timing: half a second at its speed, at
    least half a metre."""
    return max(0.5, 0.5 * speed)


def _blend_s(dv: float, limits) -> float:
    """Seconds a smoothstep needs to change the speed by dv (m/s) with at most half the jerk
    and half the acceleration bounds (a smoothstep of duration T: peak acceleration 1.5 dv / T,
    peak jerk 6 dv / T^2); at least half a second."""
    dv = abs(dv)
    return max(0.5, math.sqrt(12.0 * dv / limits.jerk_max), 3.0 * dv / limits.a_max)


def _hold_ends(Gs, x, sp, moving, limits, G_cap=None, acc_share=None):
    """Gs with G = 1 (the base's own timing) within :func:`_hold_m` of each moving end, but no
    further than where the base's timing first exceeds G_cap (N,), the caps with their margin
    and the rounds' lowering (a base that leaves a fast state accelerating passes v_max within
    half a second: 3 of 30 replans along a flight failed so), nor than where its acceleration
    first exceeds the bound: acc_share (N,) > 1, |p''| over margin times the acceleration cap
    there (a replan at full acceleration: the base reached 2.64 m/s^2 in the held half second,
    where no round can lower it), blended (smoothstep, flat at
    both ends of the blend) into Gs over the time :func:`_blend_s` gives for the speed change
    the blend makes (a fixed length made a jerk peak where the profile wants another speed
    than the base's)."""
    out = Gs.copy()
    for moves, d, k in ((moving[0], x, 0), (moving[1], x[-1] - x, -1)):
        if not moves:
            continue
        v0 = float(sp[k])
        h = _hold_m(v0)
        if G_cap is not None:  # no further than the base's own timing keeps within the caps
            over = (G_cap < 1.0) & (d > 0.0)
            if acc_share is not None:  # and within the acceleration bound (with the caps' margin)
                over |= (acc_share > 1.0) & (d > 0.0)
            if over.any():
                h = min(h, float(d[over].min()))
        length = h
        for _ in range(3):  # the speed change over the blend sets the blend's length
            ahead = (d >= h) & (d <= h + length)
            v1 = float(np.min(np.sqrt(Gs[ahead]) * sp[ahead])) if ahead.any() else v0
            length = max(h, _blend_s(v0 - v1, limits) * 0.5 * (v0 + v1))
        b = np.clip((d - h) / length, 0.0, 1.0)
        b = b * b * (3.0 - 2.0 * b)
        out = b * out + (1.0 - b)
    return out


def _not_a_knot_spline(x, y):
    """The not-a-knot cubic interpolant of y (n,) at increasing x (n,), as a function of points
    -> (value, first, second derivative): the interpolant scipy's ``make_interp_spline(x, y,
    k=3)`` gives (within rounding), without importing scipy.interpolate (0.13 s of the cold
    command). The slopes m solve the tridiagonal system of C2 continuity, its first and last
    rows the not-a-knot conditions (a continuous third derivative at x[1] and x[-2])."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    dx = np.diff(x)
    slope = np.diff(y) / dx
    if n < 4:  # the polynomial through them (a line or a parabola) is their not-a-knot spline
        poly = np.polynomial.Polynomial.fit(x, y, n - 1)
        return lambda t: (poly(t), poly.deriv(1)(t), poly.deriv(2)(t))
    # the tridiagonal system by its diagonals: below, on and above
    lower, diag, upper, b = np.empty(n - 1), np.empty(n), np.empty(n - 1), np.empty(n)
    upper[1:] = dx[:-1]
    diag[1:-1] = 2.0 * (dx[:-1] + dx[1:])
    lower[:-1] = dx[1:]
    b[1:-1] = 3.0 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    d0, d1 = x[2] - x[0], x[-1] - x[-3]
    diag[0], upper[0] = dx[1], d0
    b[0] = ((dx[0] + 2.0 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d0
    diag[-1], lower[-1] = dx[-2], d1
    b[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * d1 + dx[-1]) * dx[-2] * slope[-1]) / d1
    # LAPACK's gtsv, what solve_banded((1, 1), ...) calls, without its wrapper's checks and
    # copies (0.14 -> 0.09 ms on 3 000 points)
    m, info = dgtsv(lower, diag, upper, b, 1, 1, 1, 1)[3:]
    if info != 0:
        raise np.linalg.LinAlgError(f"time map: the spline's system is singular (gtsv info {info})")
    c2 = (3.0 * slope - 2.0 * m[:-1] - m[1:]) / dx
    c3 = (m[:-1] + m[1:] - 2.0 * slope) / dx**2

    def evaluate(t):
        t = np.asarray(t, float)
        i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, n - 2)
        h = t - x[i]
        value = y[i] + h * (m[i] + h * (c2[i] + h * c3[i]))
        return value, m[i] + h * (2.0 * c2[i] + 3.0 * h * c3[i]), 2.0 * c2[i] + 6.0 * h * c3[i]

    return evaluate


def _corner_ends(G, ramp_cap, x, a_cap, J, piece_s) -> tuple:
    """(start, end): the seconds from each end at rest that its short pieces cover, where the
    profile G (N,) follows the jerk ramp's cap ramp_cap (N,) from rest: the ramp's corner
    (where its acceleration J t reaches the end's cap a_cap (N,) m/s^2, at A / J s and
    A^3 / (6 J^2) m along x (N,) m) and a piece of piece_s after it; else 0. Elsewhere the
    profile near the end is another bound's (a corner of the curve), whose jerk steps the long
    pieces average out and short ones follow (on a random flight at jerk_max 3 m/s^3 they
    raised the jerk need 1.25 -> 1.61)."""
    out = []
    for d, k in ((x, 0), (x[-1] - x, -1)):
        A = float(a_cap[k])
        # a grid point inside the ramp: the end's cap A is at most the ramp's own, so the probe
        # lies before the ramp's corner, where ramp_cap is the ramp's
        i = int(np.argmin(np.abs(d - RAMP_PROBE * A**3 / (6.0 * J**2))))
        follows = G[i] >= CORNER_FOLLOWED * ramp_cap[i]
        out.append(A / J + piece_s if follows else 0.0)
    return tuple(out)


#: the profile follows the ramp when it reaches this share of the ramp's cap at RAMP_PROBE of
#: the corner's distance from rest (before the corner: where a lower acceleration bound, the
#: ascent column's, takes over, its corner comes earlier)
CORNER_FOLLOWED, RAMP_PROBE = 0.98, 0.25


def _member(x, sorted_values) -> np.ndarray:
    """bool (n,): each x (n,) among the increasing sorted_values (np.isin's answer, by a search)."""
    at = np.minimum(np.searchsorted(sorted_values, x), len(sorted_values) - 1)
    return sorted_values[at] == x


def _with_end_knots(tt, tb, duration, h, end_s):
    """The knot times tt (M,) s (increasing, the last at the end) with knots every h s added
    within end_s[0] s of the start and end_s[1] s of the end (0: none; none closer than 0.3 h
    to a knot there already, nor to one added from the other end), and each piece's segment
    of p (tb (N,): the segments' end times)."""
    extra = np.concatenate([np.arange(h, end_s[0] + 1e-9, h), duration - np.arange(h, end_s[1] + 1e-9, h)])
    extra = extra[(extra > 0.0) & (extra < duration)]
    if len(extra):  # a flight shorter than a quarter piece has none
        # the distance to the nearest knot: one of the two either side (tt is increasing; a
        # full (extra, knots) matrix of differences took 0.2 ms a flight)
        at = np.clip(np.searchsorted(tt, extra), 1, len(tt) - 1)
        near = np.minimum(np.abs(extra - tt[at - 1]), np.abs(extra - tt[at])) < 0.3 * h
        tt = np.sort(np.concatenate([tt, extra[~near]]))
        keep = np.concatenate([np.diff(tt) > 0.3 * h, [True]])  # two added ones from either end
        tt = tt[keep | _member(tt, tb)]
    # a piece belongs to the segment its end time closes (segment ends are knots)
    parent = np.minimum(np.searchsorted(tb, tt - 1e-9 * max(1.0, duration), side="left"), len(tb) - 1)
    return tt, parent


def _build(traj, tau, Gs, boxes, exempt, piece_s, z_band, tol, moving=(False, False), end_s=(0.0, 0.0), dtau=None):
    """Degree-7 Hermite pieces along p(tau(t)) with dtau/dt = sqrt(Gs): (trajectory with its
    pieces' boxes, exempt pieces and knot map, new time at each grid tau), or None when a hull
    leaves its box by more than tol even at a quarter of piece_s. Within end_s (start, end)
    seconds of an end at rest the pieces are :data:`END_PIECE_SHARE` as long."""
    F = np.sqrt(np.maximum(Gs, 1e-18))
    dtau = np.diff(tau) if dtau is None else dtau
    t_of = np.concatenate([[0.0], np.cumsum(2.0 * dtau / (F[1:] + F[:-1]))])
    spline = _not_a_knot_spline(tau, F)
    for attempt in range(3):
        h = piece_s / 2**attempt
        # each segment of p in n equal steps of the new time (what np.linspace gives, for all
        # segments at once: a loop over them cost half of this function on the mission)
        tk = np.interp(traj.knots, tau, t_of)
        ta, tb = tk[:-1], tk[1:]
        n = np.maximum(1, np.ceil((tb - ta) / h).astype(np.int64))
        parent = np.repeat(np.arange(traj.n_segments), n)
        j = np.arange(1, len(parent) + 1) - np.repeat(np.cumsum(n) - n, n)  # 1 .. n within each segment
        tt = np.where(j == n[parent], tb[parent], j * ((tb - ta) / n)[parent] + ta[parent])
        if max(end_s) > 0.0:
            tt, parent = _with_end_knots(tt, tb, t_of[-1], END_PIECE_SHARE * h, end_s)
        kt = np.concatenate([[0.0], np.interp(tt, t_of, tau)])
        kt[-1] = traj.duration
        t_k = np.interp(kt, tau, t_of)
        Fk, F1, F2 = spline(kt)
        for moves, k in zip(moving, (0, -1)):  # the held timing, exactly: the end state is the base's
            if moves:
                Fk[k], F1[k], F2[k] = 1.0, 0.0, 0.0
        p = traj._evaluate_many(kt, (0, 1, 2, 3))
        # first three derivatives of tau in the new time: F, F' F, F'' F^2 + F'^2 F
        td = [Fk, F1 * Fk, F2 * Fk**2 + F1**2 * Fk]
        q = [p[0], p[1] * td[0][:, None],
             p[2] * td[0][:, None] ** 2 + p[1] * td[1][:, None],
             p[3] * td[0][:, None] ** 3 + 3 * p[2] * (td[0] * td[1])[:, None] + p[1] * td[2][:, None]]
        H = np.diff(t_k)
        if (H <= 0).any():
            return None
        rhs = np.stack([q[d][:-1] * H[:, None] ** d for d in range(4)] + [q[d][1:] * H[:, None] ** d for d in range(4)],
                       axis=1)
        coeffs = np.ascontiguousarray(np.matmul(_HINV, rhs).transpose(0, 2, 1))  # (pieces, 3, 8); einsum: 8x slower
        pboxes = None if boxes is None else boxes[parent]
        km = np.concatenate([np.searchsorted(parent, np.arange(traj.n_segments)), [len(parent)]])
        in_column = np.zeros(traj.n_segments, bool)
        in_column[[i for i in exempt if 0 <= i < traj.n_segments]] = True
        ex = tuple(int(j) for j in np.flatnonzero(in_column[parent]))
        out = Trajectory(coeffs, H, waypoints=p[0], method=Method.TIME_MAP, corridor=pboxes, climb_exempt=ex, knot_map=km)
        if boxes is None or hull_inside(out, pboxes, z_band, tol=tol):
            return out, t_of
        log.debug("time map: a piece leaves its box at %.2f s pieces; halving", h)
    return None
