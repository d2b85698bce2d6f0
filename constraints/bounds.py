"""One object per constraint (paper section 3.2 and the payload bounds), each checking a
sampled trajectory.

A sampled trajectory is a dict with ``t`` (M,) s and ``p``, ``v``, ``a`` (M, 3) in SI units
(``j`` (M, 3) for the jerk). Quantities that need a direction of travel (heading rate,
curvature, climb angle) are checked where the relevant speed is at least ``v_min`` (default
:data:`~constraints.kinematics.JUDGING_SPEED`); every formula comes from
:mod:`constraints.kinematics`.

The faces, each with one signature (declared in :mod:`constraints.faces`):

* ``check(samples) -> list[Check]`` on every bound;
* ``toppra(s_windows=()) -> toppra constraint | None`` where the bound limits the speed
  profile along a fixed path (``s_windows``: path-parameter ranges a windowed bound applies in);
* ``qp_rows(piece) -> (R, h) | None`` for the min-snap QP over one piece's power coefficients,
  given its :class:`~constraints.faces.Piece`, where the bound is linear or has a linear inner
  approximation;
* ``casadi(v, a, v_ref, margin=0.0)`` for the NLP (g <= 0 at collocation points).

``time_power`` says how a bound's worst value scales when every duration is stretched by
alpha with the curve kept: value ~ alpha^-time_power (speed 1, accelerations 2, jerk 3); 0
for a property of the curve alone (curvature, climb angle, corridor). They emit; the solvers
solve.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from .faces import Piece
from .kinematics import JUDGING_SPEED, Kinematics, corner_pace, squared_parts
from .report import Check, Report
from .toppra_form import toppra_constraint

__all__ = [
    "Piece", "Speed", "Acceleration", "Jerk", "LateralAcceleration", "HeadingRate", "Curvature", "ClimbAngle",
    "Altitude", "AscentSpeed", "AscentAcceleration", "CorridorContainment", "Clearance", "Range", "from_limits",
    "check", "time_dependent",
]


def _norm(x):
    return np.linalg.norm(x, axis=1)


def _worst(values, t, upper=True):
    if len(values) == 0:
        return (0.0 if upper else math.inf), None
    i = int(np.argmax(values) if upper else np.argmin(values))
    return float(values[i]), float(t[i])


def _rows(rx=None, ry=None, rz=None, h=None, n=0):
    """(R (m, 3, n + 1), h (m,)): rows sum_axis R[:, axis] @ a_axis <= h."""
    m = len(h)
    R = np.zeros((m, 3, n))
    for axis, r in enumerate((rx, ry, rz)):
        if r is not None:
            R[:, axis] = r
    return R, np.asarray(h, float)


class _Bound(abc.ABC):
    name = ""
    unit = ""
    upper = True
    note = ""
    time_power = 0  # value ~ alpha^-time_power under a uniform time stretch alpha

    def toppra(self, s_windows=()):
        """This bound as a toppra constraint on the speed profile along a path, or None when
        it does not bound the speed profile (geometric bounds: curvature, climb, corridor)."""
        return None

    @abc.abstractmethod
    def values(self, s):
        """(values (K,), times (K,)) the bound applies to."""

    def stretch_need(self, s, kin: Kinematics, slow: float):
        """(M,) per sample: the uniform time stretch alpha this bound needs there (below 1
        where it has room to spare), or None when no stretch changes it. kin: the samples'
        :class:`Kinematics`; slow: the speed (m/s) under which a sample counts as below the
        judging speed (:func:`~constraints.kinematics.slow_speed`)."""
        return None

    def check(self, s) -> list[Check]:
        v, t = self.values(s)
        worst, at = _worst(v, t, self.upper)
        return [Check(self.name, worst, self.limit, self.upper, self.unit, at, self.note)]


class Speed(_Bound):
    """|v| <= v_max (a norm, not per axis)."""

    name, unit, time_power = "speed", "m/s", 1

    def __init__(self, v_max):
        self.limit = float(v_max)

    def toppra(self, s_windows=()):
        """|q'| sdot <= v_max, i.e. x <= v_max^2 / |q'|^2."""
        lim = self.limit
        return toppra_constraint(x_max=lambda d1, d2: lim**2 / np.maximum(_norm(d1) ** 2, 1e-12))

    def values(self, s):
        return Kinematics(s["v"], s.get("a")).speed, s["t"]

    def stretch_need(self, s, kin, slow):
        return kin.speed / self.limit


class Acceleration(_Bound):
    """Acceleration along the path |a . v / |v|| <= a_max (|a| at a standstill)."""

    name, unit, time_power = "acceleration", "m/s^2", 2
    note = "tangential: a . v / |v|"

    def __init__(self, a_max):
        self.limit = float(a_max)

    def toppra(self, s_windows=()):
        """a_t = |q'| u + (q' . q'' / |q'|) x, linear in (u, x): |a_t| <= a_max."""
        lim = self.limit

        def accel(d1, d2):
            k = Kinematics(d1, d2)
            return np.maximum(k.speed, 1e-12), k.along_path_acceleration, lim

        return toppra_constraint(accel=accel)

    def values(self, s):
        return Kinematics(s["v"], s.get("a")).tangential_acceleration, s["t"]

    def stretch_need(self, s, kin, slow):
        return np.sqrt(kin.tangential_acceleration / self.limit)


class Jerk(_Bound):
    """|j| <= jerk_max."""

    name, unit, time_power = "jerk", "m/s^3", 3

    def __init__(self, jerk_max):
        self.limit = float(jerk_max)

    def values(self, s):
        return _norm(s["j"]), s["t"]

    def stretch_need(self, s, kin, slow):
        return np.cbrt(_norm(s["j"]) / self.limit)


class LateralAcceleration(_Bound):
    """The acceleration normal to the path |v x a| / |v| <= a_lat_max (= v^2 kappa, Eq. 2-3)."""

    name, unit, time_power = "lateral_acceleration", "m/s^2", 2

    def __init__(self, a_lat_max):
        self.limit = float(a_lat_max)

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (|v x a|^2 - a_lat^2 |v|^2) / (v_ref a_lat)^2, for casadi expressions v, a
        (three each) at collocation points; the bound tightened by ``margin``."""
        c2, v2, _ = squared_parts(v, a)
        lim = (1.0 - margin) * self.limit
        return (c2 - lim**2 * v2) / (v_ref**2 * self.limit**2)

    def toppra(self, s_windows=()):
        """a_n = |q' x q''| / |q'| x (the tangential part of q' u drops out): x <= a_lat / a_n(q', q'')."""
        lim = self.limit
        return toppra_constraint(
            x_max=lambda d1, d2: lim / np.maximum(Kinematics(d1, d2).lateral_acceleration, 1e-12))

    def values(self, s):
        return Kinematics(s["v"], s.get("a")).lateral_acceleration, s["t"]

    def stretch_need(self, s, kin, slow):
        return np.sqrt(kin.lateral_acceleration / self.limit)


class HeadingRate(_Bound):
    """|d psi / dt| = |v_x a_y - v_y a_x| / v_h^2 <= the yaw-rate bound (Eq. 4, 9), where the
    horizontal speed v_h >= v_min."""

    name, unit, time_power = "heading_rate", "rad/s", 1

    def __init__(self, yaw_rate_max, v_min=JUDGING_SPEED):
        self.limit = float(yaw_rate_max)
        self.v_min = float(v_min)
        self.note = f"where the horizontal speed >= {self.v_min:g} m/s"

    def toppra(self, s_windows=()):
        """psi_dot = sdot psi'(q', q''): x <= (omega / psi')^2, or slower than the corner pace
        horizontally (below v_min, where the check does not apply either)."""
        lim, pace = self.limit, corner_pace(self.v_min)

        def x_max(d1, d2):
            k = Kinematics(d1, d2)
            turn = (lim / np.maximum(k.heading_rate, 1e-12)) ** 2
            slow = pace**2 / np.maximum(k.horizontal_speed, 1e-12) ** 2
            return np.maximum(turn, slow)

        return toppra_constraint(x_max=x_max)

    def values(self, s):
        k = Kinematics(s["v"], s.get("a"))
        m = k.judged_horizontally(self.v_min)
        return k.heading_rate[m], s["t"][m]

    def stretch_need(self, s, kin, slow):
        """Judged only above v_min: a sample also passes once it is slower than ``slow``."""
        vh = kin.horizontal_speed
        return np.where(vh > 1e-9, np.minimum(kin.heading_rate / self.limit, vh / slow), 0.0)


class Curvature(_Bound):
    """kappa = |v x a| / |v|^3 <= 1 / R_min (Eq. 38-39), where |v| >= v_min."""

    name, unit = "curvature", "1/m"

    def __init__(self, kappa_max, v_min=JUDGING_SPEED):
        self.limit = float(kappa_max)
        self.v_min = float(v_min)
        self.note = f"where the speed >= {self.v_min:g} m/s"

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (|v x a|^2 - kappa^2 |v|^6) / v_ref^6 (Eq. 38-39, squared: no root or
        division). The rows come out of order kappa^2, not 1: scaled to 1 they steered IPOPT to
        a worse local solution on the tests' corner, so they stay as measured."""
        c2, v2, _ = squared_parts(v, a)
        lim = (1.0 - margin) * self.limit
        return (c2 - lim**2 * v2**3) / v_ref**6

    def toppra(self, s_windows=()):
        """Curvature is a property of the curve; where it exceeds the bound, the only way to
        meet the check is to pass there below v_min: x <= corner_pace^2 / |q'|^2."""
        lim, pace = self.limit, corner_pace(self.v_min)

        def x_max(d1, d2):
            k = Kinematics(d1, d2)
            return np.where(k.curvature > lim, pace**2 / np.maximum(k.speed, 1e-12) ** 2, np.inf)

        return toppra_constraint(x_max=x_max)

    def values(self, s):
        k = Kinematics(s["v"], s.get("a"))
        m = k.judged(self.v_min)
        return k.curvature[m], s["t"][m]

    def stretch_need(self, s, kin, slow):
        """A property of the curve: where it fails, only passing slower than ``slow`` helps."""
        bad = (kin.curvature > self.limit) & kin.moving
        return np.where(bad, kin.speed / slow, 0.0)


class ClimbAngle(_Bound):
    """gamma = atan(|v_z| / v_h) <= gamma_max (Eq. 12-13), where |v| >= v_min and outside the
    exempt time intervals (a vertical ascent or descent, which no climb bound can apply to)."""

    name, unit = "climb_angle", "rad"

    def __init__(self, gamma_max, v_min=JUDGING_SPEED, exempt=(), exempt_pieces=()):
        self.limit = float(gamma_max)
        self.v_min = float(v_min)
        self.exempt = [tuple(map(float, e)) for e in exempt]
        self.exempt_pieces = {int(i) for i in exempt_pieces}
        self.note = f"where the speed >= {self.v_min:g} m/s" + (
            "; exempt: " + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in self.exempt) if self.exempt else "")

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (v_z^2 - tan^2(gamma) |v_h|^2) / v_ref^2, the exact bound (Eq. 12-13) squared."""
        _, _, vh2 = squared_parts(v, a)
        tg2 = math.tan((1.0 - margin) * self.limit) ** 2
        return (v[2] ** 2 - tg2 * vh2) / v_ref**2

    def qp_rows(self, piece):
        """A linear inner approximation on the velocity control points c_j:
        |c_z| <= tan(gamma) c . d, d the piece's horizontal direction; since the velocity is a
        convex combination of the c_j, |v_z| <= tan(gamma) v . d <= tan(gamma) |v_h| follows
        everywhere on the piece. None for exempt or vertical pieces."""
        if piece.index in self.exempt_pieces or piece.direction is None or self.limit >= math.pi / 2 - 1e-9:
            return None
        V = piece.velocity
        tg = math.tan(self.limit)
        hx, hy = -tg * piece.direction[0] * V, -tg * piece.direction[1] * V
        return _rows(np.vstack([hx, hx]), np.vstack([hy, hy]), np.vstack([V, -V]), h=np.zeros(2 * len(V)), n=V.shape[1])

    def values(self, s):
        k, t = Kinematics(s["v"], s.get("a")), s["t"]
        m = k.judged(self.v_min)
        for a, b in self.exempt:
            m &= ~((t >= a) & (t <= b))
        return k.climb_angle[m], t[m]

    def stretch_need(self, s, kin, slow):
        """A property of the curve: where it fails, only passing slower than ``slow`` helps."""
        bad = (kin.climb_angle > self.limit) & kin.moving & ~_in_windows(s["t"], self.exempt)
        return np.where(bad, kin.speed / slow, 0.0)


class _Windowed(_Bound):
    """A bound judged only inside time windows [(t0, t1), ...] s (an ascent column)."""

    def __init__(self, limit, windows=()):
        self.limit = float(limit)
        self.windows = [(float(a), float(b)) for a, b in windows]

    def _mask(self, t):
        return _in_windows(t, self.windows)


def _in_windows(x, windows):
    """bool (M,): x inside any of the closed windows [(x0, x1), ...]."""
    m = np.zeros(len(x), bool)
    for a, b in windows:
        m |= (x >= a) & (x <= b)
    return m


class AscentSpeed(_Windowed):
    """|v_z| <= ascent_speed_max inside the ascent and descent columns (the climb-angle bound
    is exempt there)."""

    name, unit, time_power = "ascent_speed", "m/s", 1

    def toppra(self, s_windows=()):
        """|q_z'| sdot <= limit where the path parameter is in s_windows [(s0, s1), ...]."""
        s_ranges = s_windows
        lim = self.limit

        def x_max(d1, d2, s):
            return np.where(_in_windows(s, s_ranges), lim**2 / np.maximum(d1[:, 2] ** 2, 1e-12), 1e12)

        return toppra_constraint(x_max=x_max, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["v"][m, 2]), s["t"][m]

    def stretch_need(self, s, kin, slow):
        return np.where(self._mask(s["t"]), np.abs(s["v"][:, 2]) / self.limit, 0.0)


class AscentAcceleration(_Windowed):
    """|a_z| <= ascent_accel_max inside the ascent and descent columns."""

    name, unit, time_power = "ascent_acceleration", "m/s^2", 2

    def toppra(self, s_windows=()):
        """|q_z' sddot + q_z'' sdot^2| <= limit where the path parameter is in s_windows."""
        s_ranges = s_windows
        lim = self.limit

        def accel(d1, d2, s):
            return d1[:, 2], d2[:, 2], np.where(_in_windows(s, s_ranges), lim, 1e9)

        return toppra_constraint(accel=accel, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["a"][m, 2]), s["t"][m]

    def stretch_need(self, s, kin, slow):
        return np.where(self._mask(s["t"]), np.sqrt(np.abs(s["a"][:, 2]) / self.limit), 0.0)


class Altitude:
    """h_min <= z <= h_max (Eq. 14): two checks, ``altitude_min`` and ``altitude_max``.

    bands (N, 2) with knots (N + 1,) s: a band per segment instead (a mission flies indoors
    and out, each domain with its own band); the checks then report the worst margin, as
    ``altitude_min`` = h_min + min(z - band low) and ``altitude_max`` = h_max + max(z - band
    high), against h_min and h_max, the lowest low and the highest high."""

    time_power = 0

    def __init__(self, h_min, h_max, bands=None, knots=None):
        self.h_min = None if h_min is None else float(h_min)
        self.h_max = None if h_max is None else float(h_max)
        self.bands = None if bands is None else np.asarray(bands, float).reshape(-1, 2)
        self.knots = None if knots is None else np.asarray(knots, float)
        if self.bands is not None:
            if self.knots is None or len(self.knots) != len(self.bands) + 1:
                raise ValueError("altitude: bands need knots, one more than bands")
            self.h_min, self.h_max = float(self.bands[:, 0].min()), float(self.bands[:, 1].max())

    def qp_rows(self, piece):
        """Every position control point's z in [h_min, h_max] (so the whole piece is)."""
        M = piece.position
        n = M.shape[1]
        m = len(M)
        return _rows(rz=np.vstack([M, -M]), h=np.concatenate([np.full(m, self.h_max), np.full(m, -self.h_min)]), n=n)

    def check(self, s):
        z, t = s["p"][:, 2], s["t"]
        if self.bands is not None:
            i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.bands) - 1)
            lo, tlo = _worst(self.h_min + z - self.bands[i, 0], t, upper=False)
            hi, thi = _worst(self.h_max + z - self.bands[i, 1], t, upper=True)
            return [Check("altitude_min", lo, self.h_min, False, "m", tlo, "worst margin over the segment bands"),
                    Check("altitude_max", hi, self.h_max, True, "m", thi, "worst margin over the segment bands")]
        lo, tlo = _worst(z, t, upper=False)
        hi, thi = _worst(z, t, upper=True)
        return [Check("altitude_min", lo, self.h_min, False, "m", tlo), Check("altitude_max", hi, self.h_max, True, "m", thi)]


class CorridorContainment(_Bound):
    """Every sample inside the box of its segment: the largest distance outside (m) <= 0.

    boxes: (N, 6) (xmin, ymin, zmin, xmax, ymax, zmax); knots: (N + 1,) segment times, s.
    """

    name, unit = "corridor", "m"

    def __init__(self, boxes, knots=None):
        self.boxes = np.asarray(boxes, float).reshape(-1, 6)
        self.knots = None if knots is None else np.asarray(knots, float)
        self.limit = 0.0

    def qp_rows(self, piece):
        """Every position control point of piece i inside box i (convex hull: the piece is)."""
        M = piece.position
        n, m = M.shape[1], len(M)
        if getattr(self, "_template", (None,))[0] is not M:  # the rows are the same for every piece
            R = np.zeros((6 * m, 3, n))
            for axis in range(3):
                R[2 * m * axis:2 * m * axis + m, axis] = M
                R[2 * m * axis + m:2 * m * (axis + 1), axis] = -M
            self._template = (M, R)
        lo, hi = self.boxes[piece.index, :3], self.boxes[piece.index, 3:]
        h = np.repeat(np.column_stack([hi, -lo]), m, axis=1).ravel()
        return self._template[1], h

    def values(self, s):
        t, p = s["t"], s["p"]
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.boxes) - 1)
        lo, hi = self.boxes[i, :3], self.boxes[i, 3:]
        out = np.maximum(np.maximum(lo - p, p - hi), 0.0)
        return _norm(out), t


class Clearance(_Bound):
    """The distance from every sample to every obstacle box >= radius (m): the vehicle's
    bounding sphere plus the safety distance."""

    name, unit, upper = "clearance", "m", False

    def __init__(self, boxes, radius):
        self.boxes = np.asarray(boxes, float).reshape(-1, 6)
        self.limit = float(radius)

    def values(self, s):
        p, t = s["p"], s["t"]
        if len(self.boxes) == 0:
            return np.full(len(p), math.inf), t
        best = np.full(len(p), math.inf)
        lo_b, hi_b = self.boxes[:, :3], self.boxes[:, 3:]
        for k in range(0, len(p), 256):
            q = p[k:k + 256]
            lo, hi = q.min(axis=0), q.max(axis=0)
            # exact culling: every sample here is within the chunk's diameter of q[0], so a box
            # farther from the chunk's bounding box than q[0]'s nearest box plus that diameter
            # is nobody's nearest
            reach = _norm(np.maximum(np.maximum(lo_b - q[0], q[0] - hi_b), 0.0)).min() + float(np.linalg.norm(hi - lo))
            gap = _norm(np.maximum(np.maximum(lo_b - hi, lo - hi_b), 0.0))
            near = self.boxes[gap <= reach + 1e-9]
            d = np.maximum(np.maximum(near[None, :, :3] - q[:, None], q[:, None] - near[None, :, 3:]), 0.0)
            best[k:k + 256] = np.linalg.norm(d, axis=2).min(axis=1)
        return best, t


class Range(_Bound):
    """The flown length (sum of |dp| over the samples) <= range_max (Eq. 11)."""

    name, unit = "range", "m"

    def __init__(self, range_max):
        self.limit = float(range_max)

    def values(self, s):
        return np.array([float(_norm(np.diff(s["p"], axis=0)).sum())]), np.array([float(s["t"][-1])])


def from_limits(limits, boxes=None, corridor=None, knots=None, climb_exempt=(), v_min=JUDGING_SPEED, bands=None) -> list:
    """The constraint objects a trajectory flown under ``limits`` must meet; obstacle boxes
    add the clearance check, a corridor (with its segment knots) the containment check,
    climb-exempt windows (an ascent column) the vertical speed and acceleration checks there,
    bands (N, 2) with knots an altitude band per segment."""
    cons = [
        Speed(limits.v_max), Acceleration(limits.a_max), Jerk(limits.jerk_max),
        LateralAcceleration(limits.a_lat_max), HeadingRate(limits.yaw_rate_max, v_min), Curvature(limits.kappa_max, v_min),
        ClimbAngle(limits.gamma_max, v_min, climb_exempt),
        Range(limits.range_max),
    ]
    if bands is not None or limits.z_band is not None:
        lo, hi = limits.z_band or (None, None)
        cons.insert(-1, Altitude(lo, hi, bands, knots if bands is not None else None))
    if len(climb_exempt):
        cons += [AscentSpeed(limits.ascent_speed_max, climb_exempt), AscentAcceleration(limits.ascent_accel_max, climb_exempt)]
    if corridor is not None:
        cons.append(CorridorContainment(corridor, knots))
    if boxes is not None and len(boxes):
        cons.append(Clearance(boxes, limits.body_radius + limits.safety_distance))
    return cons


def time_dependent(constraints) -> list[str]:
    """Report names of the bounds whose worst value changes under a uniform time stretch."""
    return [c.name for c in constraints if c.time_power]


def check(samples, constraints) -> Report:
    """Run every constraint's check over the samples into one :class:`Report`."""
    rows = []
    for c in constraints:
        rows.extend(c.check(samples))
    return Report(rows)
