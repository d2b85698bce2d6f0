"""The time-optimal reference: toppra (TOPP-RA, Pham and Pham 2018) along a fixed curve.

Every bound that limits the speed profile emits its toppra face (``bound.toppra(s_windows)``):
speed as a norm, acceleration along the path, lateral acceleration v^2 kappa, heading rate,
curvature where the curve is tighter than R_min (the corner pace), and the ascent column's
vertical bounds. toppra enforces them only at its gridpoints, and its constant-acceleration
profile jumps in acceleration at every gridpoint, which a payload feels: it is the reference
the retiming measures itself against, not what is flown.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from constraints import (
    Acceleration, AscentAcceleration, AscentSpeed, Curvature, HeadingRate, InfeasibleError, Kinematics,
    LateralAcceleration, Speed,
)

from ..trajectory import Trajectory

__all__ = ["ToppraProfile", "toppra_profile", "reference_duration"]


@dataclass(frozen=True)
class ToppraProfile:
    """new_time: maps times on the curve's own parameter (s, (M,)) to the profile's times;
    duration_s: the profile's duration; time_s: how long toppra took; gridpoints: its grid."""

    new_time: Callable
    duration_s: float
    time_s: float
    gridpoints: int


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
    lateral-acceleration and heading-rate bounds (curvature where the curve bends tighter than
    R_min), rest to rest, as a :class:`ToppraProfile`. columns: (t0, t1) windows of traj's time
    (ascent columns) with the vertical speed and acceleration bounds of the limits. Raises
    :class:`InfeasibleError` when toppra finds no admissible profile."""
    import toppra as ta  # heavy: imported on first use

    t0 = time.perf_counter()
    tau, p, s = _arc_samples(traj)
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    path = ta.SplineInterpolator(s[keep], p[keep])
    grid = np.linspace(0.0, s[-1], int(n_grid) + 1)
    bounds = [Speed(limits.v_max), Acceleration(limits.a_max), LateralAcceleration(limits.a_lat_max),
              HeadingRate(limits.yaw_rate_max)]
    if (Kinematics(path(grid, 1), path(grid, 2)).curvature > limits.kappa_max).any():
        bounds.append(Curvature(limits.kappa_max))  # only then does curvature bound the speed profile
    ranges = [tuple(np.interp([a, b], tau, s)) for a, b in columns]
    if ranges:
        bounds += [AscentSpeed(limits.ascent_speed_max), AscentAcceleration(limits.ascent_accel_max)]
    cons = [b.toppra(ranges) for b in bounds]
    instance = ta.algorithm.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    try:
        _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    except (RuntimeError, ValueError, ArithmeticError) as exc:  # toppra's own numerical failure
        raise InfeasibleError(f"retiming: toppra failed along the path ({type(exc).__name__}: {exc})",
                              failed=["speed profile"]) from None
    if sd is None or np.isnan(sd).any():
        raise InfeasibleError("retiming: toppra cannot parametrise the path under these bounds",
                              failed=["speed profile"])
    sd = np.maximum(sd, 0.0)
    # constant acceleration between gridpoints: dt = 2 ds / (sdot_i + sdot_i+1)
    dt = 2.0 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-12)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])

    def new_time(t_old):
        return np.interp(np.interp(t_old, tau, s), grid, t_grid)

    return ToppraProfile(new_time, float(t_grid[-1]), time.perf_counter() - t0, len(grid))


def reference_duration(traj: Trajectory, limits, n_grid: int = 400) -> float:
    """toppra's time-optimal duration (s) along a finished trajectory's curve, its
    ``climb_exempt`` pieces as the ascent columns: the yardstick of a retimed flight, computed
    on request (see :func:`toppra_profile`)."""
    columns = [(traj.knots[i], traj.knots[i + 1]) for i in (traj.climb_exempt or ())]
    return toppra_profile(traj, limits, n_grid, columns).duration_s
