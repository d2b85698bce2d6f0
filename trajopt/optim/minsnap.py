"""Minimum-snap trajectories (paper section 4.3; docs/design.md, step 4): time allocation, the
closed form and the snap energy; the corridor QP is in :mod:`trajopt.optim.qp`.

A trajectory is N segments of degree 7 (8 normalised coefficients per axis, see
:mod:`trajopt.trajectory`) minimising the integral of squared snap.

- **Closed form**: with the waypoints, the start and end states (p, v, a, j) and nothing else
  imposed, the optimum is the piecewise degree-7 polynomial that is continuous up to the 6th
  derivative at every interior waypoint (the optimality conditions of the snap energy, as in
  MINCO); that is 8 N linear equations with a band of width 16, solved in O(N) by
  ``scipy.linalg.solve_banded`` for the three axes at once.
- **QP**: the same energy over the coefficients, with waypoint and boundary equalities and
  continuity up to snap, plus inequalities: every Bernstein control point of segment i inside
  box i of a corridor (so the whole curve is inside), the altitude band, and a linear inner
  approximation of the climb-angle bound on the velocity control points. Solved through
  qpsolvers (any installed backend) in :mod:`trajopt.optim.qp`, which also states it in cvxpy.

Rows are scaled so that every equation is O(1) whatever the segment durations.
"""

from __future__ import annotations

import logging
import math
from functools import lru_cache

import numpy as np
from scipy.linalg import solve_banded

from constraints import InputError

from ..trajectory import Method, Trajectory, falling_factorial

__all__ = ["allocate_times", "closed_form", "snap_cost", "snap_gram", "boundary_state", "DEGREE", "NC"]

log = logging.getLogger(__name__)

DEGREE = 7
NC = DEGREE + 1  # coefficients per segment and axis


# ------------------------------------------------------------------ time allocation
def trapezoid_time(distance, v_max: float, a_max: float):
    """Rest-to-rest time (s) of a trapezoidal (or triangular) speed profile over distance (m)."""
    d = np.asarray(distance, float)
    ramp = v_max * v_max / a_max  # distance needed to reach v_max and stop again
    return np.where(d >= ramp, d / v_max + v_max / a_max, 2.0 * np.sqrt(np.maximum(d, 0.0) / a_max))


#: the "path" allocation gives a segment at least this share of its own rest-to-rest time: a
#: 8 cm segment at cruise speed (0.016 s) made Clarabel fail on the QP's conditioning (the snap
#: weights scale as T^-7); 0.3 was the smallest share that held on the mission's flights, 0.6
#: already slowed them (1585 s -> 1601 s)
PATH_FLOOR = 0.3


def allocate_times(waypoints, v_max: float, a_max: float, minimum: float = 1e-3, strategy: str = "segment",
                   v_start: float = 0.0, v_end: float = 0.0) -> np.ndarray:
    """Time allocation, (N + 1, 3) waypoints -> (N,) seconds.

    strategy "segment" (the default): each segment's rest-to-rest trapezoidal time from v_max
    and a_max, conservative (the optimised trajectory does not stop at the waypoints; the
    retiming makes it time-optimal). "path": one trapezoidal profile over the whole polyline,
    each segment getting the time the profile spends on it, which suits corridors of many
    short pieces (a per-segment allocation times them as if it stopped at every knot); each
    segment gets at least :data:`PATH_FLOOR` of its own rest-to-rest time (at 5 m/s and
    2.5 m/s^2 that floor sets every segment under 3.6 m, so the total can exceed the one
    profile's time). v_start, v_end (m/s): the speeds at the ends of a flight that does not
    start or end at rest (a replan from a moving state): "path" then starts its profile at
    that speed, and the first (last) segment gets no floor, which would have it arrive later
    than its start speed carries it (the curve would loop to spend the time)."""
    w = np.asarray(waypoints, float)
    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if strategy == "segment":
        return np.maximum(trapezoid_time(seg, v_max, a_max), minimum)
    if strategy != "path":
        raise InputError("strategy", f"unknown {strategy!r} (valid: segment, path)")
    s = np.concatenate([[0.0], np.cumsum(seg)])
    L = s[-1]
    if v_start > 0.0 or v_end > 0.0:
        return _moving_allocation(s, seg, v_max, a_max, minimum, v_start, v_end)
    v = min(v_max, math.sqrt(a_max * L))  # peak speed of the (possibly triangular) profile
    ramp = v * v / (2.0 * a_max)  # distance to accelerate to v

    def time_at(x):
        x = np.asarray(x, float)
        up = np.sqrt(2.0 * np.minimum(x, ramp) / a_max)
        cruise = np.clip(x - ramp, 0.0, max(L - 2 * ramp, 0.0)) / v
        down_x = np.clip(x - (L - ramp), 0.0, ramp)
        down = (v - np.sqrt(np.maximum(v * v - 2.0 * a_max * down_x, 0.0))) / a_max
        return up + cruise + down

    return np.maximum(np.maximum(np.diff(time_at(s)), PATH_FLOOR * trapezoid_time(seg, v_max, a_max)), minimum)


def _moving_allocation(s, seg, v_max, a_max, minimum, v_start, v_end, n: int = 4000) -> np.ndarray:
    """The "path" allocation between end speeds v_start and v_end: the speed along the polyline
    is the least of v_max, sqrt(v_start^2 + 2 a_max x) and sqrt(v_end^2 + 2 a_max (L - x));
    time is integrated on a fine grid by dt = 2 dx / (v_i + v_i+1), exact for constant
    acceleration. Floors as for "path", none on a moving end's segment."""
    L = s[-1]
    x = np.linspace(0.0, L, n + 1)
    v = np.minimum.reduce([np.full_like(x, v_max), np.sqrt(v_start**2 + 2.0 * a_max * x),
                           np.sqrt(v_end**2 + 2.0 * a_max * (L - x))])
    t = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(x) / np.maximum(v[1:] + v[:-1], 1e-12))])
    floor = PATH_FLOOR * trapezoid_time(seg, v_max, a_max)
    if v_start > 0.0:
        floor[0] = 0.0
    if v_end > 0.0:
        floor[-1] = 0.0
    return np.maximum(np.maximum(np.diff(np.interp(s, x, t)), floor), minimum)


# ------------------------------------------------------------------ the closed form
def boundary_state(state, T, name):
    """(4, 3) p, v, a, j of a boundary, each row scaled to the normalised time (times T^r)."""
    out = np.zeros((4, 3))
    for r, value in enumerate(state):
        if value is not None:
            out[r] = np.asarray(value, float) * T**r
    return out


def closed_form(waypoints, durations, v0=None, a0=None, vT=None, aT=None, j0=None, jT=None) -> Trajectory:
    """The minimum-snap trajectory through the waypoints (N + 1, 3) with segment durations
    (N,) s, at rest (or with the given velocity, acceleration and jerk, (3,) each) at both ends."""
    w = np.asarray(waypoints, float)
    T = np.asarray(durations, float).reshape(-1)
    N = len(T)
    if w.ndim != 2 or w.shape[1] != 3 or len(w) != N + 1:
        raise InputError("waypoints", f"expected ({N + 1}, 3) for {N} durations, got {w.shape}")
    start = boundary_state([w[0], v0, a0, j0], T[0], "start")
    end = boundary_state([w[-1], vT, aT, jT], T[-1], "end")
    n = NC * N
    # the rows of one interior knot (2 positions, 6 continuities) over the 16 coefficients of
    # the two segments it joins, built once and scaled per knot; placed into the band by index
    L, R, dpow = _KNOT_TEMPLATE
    rho = T[1:] / T[:-1]  # (N - 1,)
    blocks = np.concatenate([L[None] * rho[:, None, None] ** (dpow[None, :, None] / 2),
                             R[None] * rho[:, None, None] ** (-dpow[None, :, None] / 2)], axis=2)  # (N-1, 8, 16)
    lower, upper = 11, 3
    ab = np.zeros((lower + upper + 1, n))
    rr, kk = np.nonzero(np.concatenate([L, R], axis=1))
    if N > 1:
        c0 = NC * np.arange(N - 1)
        ab[upper + 4 + rr[None, :] - kk[None, :], c0[:, None] + kk[None, :]] = blocks[:, rr, kk]
    for d in range(4):
        ab[upper, d] = math.factorial(d)  # start rows: d! a_{0,d}
        for k in range(d, NC):  # end rows 8N - 4 + d
            ab[upper + 4 + d - k, NC * (N - 1) + k] = falling_factorial(k, d)
    rhs = np.zeros((n, 3))
    rhs[:4] = start
    if N > 1:
        knot_rows = 4 + NC * np.arange(N - 1)
        rhs[knot_rows] = w[1:-1]
        rhs[knot_rows + 1] = w[1:-1]
    rhs[n - 4:] = end
    x = solve_banded((lower, upper), ab, rhs, check_finite=False)
    coeffs = x.reshape(N, NC, 3).transpose(0, 2, 1)
    return Trajectory(coeffs, T, waypoints=w, method=Method.CLOSED_FORM)


def _knot_template():
    """(L, R, d): the 8 x 8 left and right parts of an interior knot's rows and each row's
    derivative order (for the (T_i / T_{i-1})^(d/2) scaling)."""
    L = np.zeros((NC, NC))
    R = np.zeros((NC, NC))
    L[0, :] = 1.0  # p_{i-1}(1) = w_i
    R[1, 0] = 1.0  # p_i(0) = w_i
    dpow = np.zeros(NC)
    for d in range(1, 2 * 4 - 1):
        r = d + 1
        dpow[r] = d
        for k in range(d, NC):
            L[r, k] = falling_factorial(k, d)
        R[r, d] = -math.factorial(d)
    return L, R, dpow


_KNOT_TEMPLATE = _knot_template()


def snap_cost(traj: Trajectory) -> float:
    """Integral of squared snap, summed over the axes, m^2/s^7."""
    Q = snap_gram()
    total = 0.0
    for i in range(traj.n_segments):
        total += float(np.einsum("ak,kl,al->", traj.coeffs[i], Q, traj.coeffs[i])) / traj.durations[i] ** 7
    return total


@lru_cache(maxsize=1)
def snap_gram() -> np.ndarray:
    """(8, 8) G with int_0^1 (d^4/ds^4 sum a_k s^k)^2 ds = a^T G a. Cached, so read-only."""
    G = np.zeros((NC, NC))
    for k in range(4, NC):
        for l in range(4, NC):
            G[k, l] = falling_factorial(k, 4) * falling_factorial(l, 4) / (k + l - 7)
    G.setflags(write=False)
    return G
