"""The paper's evaluation metrics (section 3.3) and what a payload feels on a trajectory.

``path_metrics`` scores a polyline: L (Eq. 1), N, S (Eq. 15), C, A. ``composite_score`` is the
weighted min-max score F (Eq. 16-20) across the algorithms of one scenario.
``payload_metrics`` reads a sampled trajectory: lateral acceleration (Eq. 2, the acceleration
normal to the velocity, as bounded by v^2 kappa <= a_lat_max), heading rate, payload swing
angle atan(v * omega / g) (horizontal speed times heading rate), curvature (Eq. 38), climb
angle (Eq. 12) and the clearance to obstacle boxes.

Where the paper is inconsistent, we follow its tables:

* A is the mean turning angle *over the turns* (angles above 5 deg). Section 3.3 says "all
  inter-segment turning angles", but Table 5 gives standard A* 16 turns and A = 45.0 deg,
  which only the mean over turns yields (every 8-connected turn is 45 deg).
* The tables' "Smoothness" column falls as paths get smoother (A* 0.1444, hybrid 0.0168),
  so it prints 1 - S, not S of Eq. 15 (1 for a straight line). We return S and print both.
* Eq. 15 is over interior waypoints; consecutive duplicate points are dropped first (a
  zero-length segment has no direction). A polyline with no interior point has S = 1.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from constraints import InputError, Kinematics
from constraints.kinematics import G, JUDGING_SPEED
from search.boxes import point_box_distance

__all__ = [
    "TURN_THRESHOLD_DEG",
    "PAPER_WEIGHTS",
    "turning_angles",
    "path_metrics",
    "composite_score",
    "payload_metrics",
    "slow_in_mid_air_s",
    "STOP_RADIUS_M",
]

TURN_THRESHOLD_DEG = 5.0
STOP_RADIUS_M = 5.0  # a sample this close to a stop is landing or leaving it, not in mid-air
PAPER_WEIGHTS = {"L": 0.30, "N": 0.15, "T": 0.10, "S": 0.25, "C": 0.05, "A": 0.15}  # Eq. 20


def _number(v) -> bool:
    return not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v)


def _polyline(points, name: str = "points") -> np.ndarray:
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name, f"expected an (M, 3) array of numbers, got {points!r:.80}") from None
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InputError(name, f"expected an (M, 3) array of points, got shape {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    if len(p) < 2:
        raise InputError(name, f"a path needs at least 2 points, got {len(p)}")
    if not np.isfinite(p).all():
        i = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InputError((name, i), f"= {p[i].tolist()}: coordinates must be finite (no NaN or inf)", sep=" ")
    return p


def turning_angles(points) -> np.ndarray:
    """Turning angle theta_i (Eq. 7), radians, at each interior waypoint: (M', ) for M' interior points.

    Consecutive duplicates are dropped first, so (M, 3) points give at most M - 2 angles.
    """
    p = _polyline(points)
    seg = np.diff(p, axis=0)
    norm = np.linalg.norm(seg, axis=1)
    scale = max(1.0, float(np.abs(p).max()))
    seg = seg[norm > 1e-12 * scale]
    if len(seg) < 2:
        return np.zeros(0)
    u = seg / np.linalg.norm(seg, axis=1, keepdims=True)
    cos = np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)
    # arccos loses precision near 0; atan2 of |cross| and dot does not.
    sin = np.linalg.norm(np.cross(u[:-1], u[1:]), axis=1)
    return np.arctan2(sin, cos)


def path_metrics(points, turn_threshold_deg: float = TURN_THRESHOLD_DEG) -> dict:
    """L, N, S, C, A of an (M, 3) polyline (paper section 3.3).

    Returns a dict: ``L`` length, m (Eq. 1); ``N`` number of waypoints (M); ``S`` smoothness
    1 - mean(1 - cos theta_i) over interior waypoints (Eq. 15; 1 is straight); ``C`` turns above
    ``turn_threshold_deg``; ``A`` mean turning angle over those turns, degrees (0 if none).
    """
    p = _polyline(points)
    theta = turning_angles(p)
    L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
    S = 1.0 - float(np.mean(1.0 - np.cos(theta))) if len(theta) else 1.0
    turns = theta[theta > math.radians(turn_threshold_deg)]
    A = float(np.degrees(turns).mean()) if len(turns) else 0.0
    return {"L": L, "N": int(len(p)), "S": S, "C": int(len(turns)), "A": A}


def composite_score(rows: Sequence[Mapping], weights: Mapping | None = None) -> list[float]:
    """F (Eq. 16-20) for each row of one scenario; smaller is better.

    rows: one dict per algorithm with ``L, N, T, S, C, A`` (S as in Eq. 15, 1 = straight).
    S is direction-aligned as 1 - S (Eq. 17), then every metric is min-max scaled over the rows
    (Eq. 18) and weighted (Eq. 19); weights default to the paper's (Eq. 20) and must be six
    non-negative numbers summing to 1. A metric equal across all rows scales to 0 for all.
    """
    keys = ("L", "N", "T", "S", "C", "A")
    w = dict(PAPER_WEIGHTS if weights is None else weights)
    unknown = sorted(set(w) - set(keys))
    missing = [k for k in keys if k not in w]
    if unknown or missing:
        raise InputError("weights", f"expected the keys {', '.join(keys)}; unknown {unknown}, missing {missing}")
    for k in keys:
        if not _number(w[k]) or w[k] < 0:
            raise InputError(f"weights[{k!r}]", f"= {w[k]!r}: must be a finite number >= 0", sep=" ")
    total = sum(w.values())
    if abs(total - 1.0) > 1e-9:
        raise InputError("weights", f"must sum to 1, they sum to {total:.6g}")
    rows = list(rows)
    if not rows:
        raise InputError("rows", "need at least one row (one per algorithm)")
    X = np.empty((len(rows), len(keys)))
    for i, row in enumerate(rows):
        for j, k in enumerate(keys):
            if k not in row:
                raise InputError(("rows", i), f"missing metric {k!r} (each row needs {', '.join(keys)})")
            v = row[k]
            if not _number(v):
                raise InputError(("rows", i, f"[{k!r}]"), f"= {v!r}: must be a finite number", sep=" ")
            X[i, j] = float(v)
    X[:, keys.index("S")] = 1.0 - X[:, keys.index("S")]  # Eq. 17
    lo, hi = X.min(axis=0), X.max(axis=0)
    span = hi - lo
    Xs = np.where(span > 0, (X - lo) / np.where(span > 0, span, 1.0), 0.0)  # Eq. 18
    wv = np.array([w[k] for k in keys], dtype=float)
    return [float(v) for v in Xs @ wv]  # Eq. 19


def payload_metrics(samples: Mapping, boxes=None, g: float = G, speed_eps: float = JUDGING_SPEED) -> dict:
    """What a slung payload feels along a sampled trajectory (formulas:
    :class:`constraints.Kinematics`).

    samples: ``p``, ``v``, ``a`` arrays (M, 3) (SI units), as from ``Trajectory.sample(dt)``.
    boxes: obstacle boxes (K, 6) for the clearance, or None.

    Returns worst values (SI, radians):
    ``a_lat_max`` m/s^2: |v x a| / |v|, the acceleration normal to the velocity (= v * omega, Eq. 2);
    ``heading_rate_max`` rad/s: |d psi / dt| of the horizontal heading psi = atan2(vy, vx);
    ``swing_angle_max`` rad: atan(v * omega / g) with v the horizontal speed and omega the
    heading rate: the sideways pull a turn puts on a slung load (a vertical pull-up changes the
    load's weight, not its swing, so it is not in);
    ``curvature_max`` 1/m: |v x a| / |v|^3 (Eq. 38);
    ``climb_angle_max`` rad: |atan(vz / |v_xy|)| (Eq. 12);
    ``speed_max`` m/s, ``clearance_min`` m (inf without boxes).
    Directions are undefined at rest, so heading rate, swing, curvature and climb angle are
    taken only where the relevant speed is at least ``speed_eps`` m/s (the horizontal speed for
    heading rate and swing; by default the judging speed of the report); lateral acceleration
    is 0 at rest.
    """
    p = _samples(samples, "p")
    k = Kinematics(_samples(samples, "v", len(p)), _samples(samples, "a", len(p)))
    moving, horiz = k.judged(speed_eps), k.judged_horizontally(speed_eps)

    def worst(x, where):
        return float(np.max(x, where=where, initial=0.0))

    clearance = float(np.min(point_box_distance(p, boxes))) if boxes is not None and len(np.atleast_2d(boxes)) else math.inf
    return {
        "a_lat_max": float(k.lateral_acceleration.max()),
        "heading_rate_max": worst(k.heading_rate, horiz),
        "swing_angle_max": worst(k.swing_angle(g), horiz),
        "curvature_max": worst(k.curvature, moving),
        "climb_angle_max": worst(k.climb_angle, moving),
        "speed_max": float(k.speed.max()),
        "clearance_min": clearance,
    }


def _samples(samples: Mapping, key: str, n: int | None = None) -> np.ndarray:
    if key not in samples:
        raise InputError("samples", f"missing {key!r} (need p, v, a as (M, 3) arrays)")
    arr = np.asarray(samples[key], dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise InputError(f"samples[{key!r}]", f"expected an (M, 3) array, got shape {arr.shape}")
    if n is not None and len(arr) != n:
        raise InputError(f"samples[{key!r}]", f"has {len(arr)} rows, samples['p'] has {n}")
    if not np.isfinite(arr).all():
        raise InputError(f"samples[{key!r}]", "values must be finite (no NaN or inf)")
    return arr


def slow_in_mid_air_s(samples: Mapping, dt: float, stops, speed: float = JUDGING_SPEED,
                      radius: float = STOP_RADIUS_M) -> float:
    """Seconds at walking pace in mid-air: the samples (``p``, ``v`` (M, 3), every ``dt`` s)
    slower than ``speed`` (m/s, by default the judging speed of curvature and heading rate)
    and more than ``radius`` m from every stop (K, 3) m: the tight corners a retiming slows
    for, not the stops themselves."""
    p, v = np.asarray(samples["p"], float), np.asarray(samples["v"], float)
    stops = np.asarray(stops, float).reshape(-1, 3)
    away = np.min(np.linalg.norm(p[:, None, :] - stops[None], axis=2), axis=1) > radius if len(stops) else np.ones(len(p), bool)
    return float(((np.linalg.norm(v, axis=1) < speed) & away).sum() * dt)
