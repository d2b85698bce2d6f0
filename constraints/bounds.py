"""One object per constraint (paper section 3.2 and the payload bounds), each checking a
sampled trajectory.

A sampled trajectory is a dict with ``t`` (M,) s and ``p``, ``v``, ``a`` (M, 3) in SI units
(``j`` (M, 3) for the jerk). Quantities that need a direction of travel (heading rate,
curvature, climb angle) are only defined where the vehicle moves: they are checked where the
relevant speed is at least ``v_min`` (default 0.5 m/s, a tenth of the paper's cruise speed);
at a standstill a multirotor can turn on the spot without swinging its load, and the
curvature of a path at rest is not a property of the flight.

Each object's ``check(samples)`` returns :class:`~constraints.report.Check` rows. Bounds that
limit the speed profile emit a toppra constraint (``toppra()``); linear ones, or ones with a
linear inner approximation, emit rows for the min-snap QP (``qp_rows(piece)``) over one piece's
power coefficients, given the piece's :class:`Piece` (its Bernstein maps, duration, index and
horizontal direction); the nonlinear ones emit a CasADi expression for the NLP
(``casadi(v, a, v_ref)``, g <= 0 at collocation points). They emit; the solvers solve.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from .report import Check, Report

__all__ = [
    "Piece", "Speed", "Acceleration", "Jerk", "LateralAcceleration", "HeadingRate", "Curvature", "ClimbAngle",
    "Altitude", "AscentSpeed", "AscentAcceleration", "Corridor", "Clearance", "Range", "from_limits", "check",
]

V_MIN = 0.5  # m/s, below this heading rate, curvature and climb angle are not evaluated


def _norm(x):
    return np.linalg.norm(x, axis=1)


def _worst(values, t, upper=True):
    if len(values) == 0:
        return (0.0 if upper else math.inf), None
    i = int(np.argmax(values) if upper else np.argmin(values))
    return float(values[i]), float(t[i])


class Piece:
    """What a QP face needs about piece i of a polynomial trajectory: ``index``; ``position``
    (n + 1, n + 1), the power coefficients -> Bernstein control points map; ``velocity``
    (n, n + 1), power coefficients -> control points of the derivative in normalised time
    (T times the velocity's); ``direction`` (2,) the unit horizontal direction of the piece's
    chord (None when it is vertical)."""

    def __init__(self, index, position, velocity, direction):
        self.index, self.position, self.velocity, self.direction = index, position, velocity, direction


def _rows(rx=None, ry=None, rz=None, h=None, n=0):
    """(R (m, 3, n + 1), h (m,)): rows sum_axis R[:, axis] @ a_axis <= h."""
    m = len(h)
    R = np.zeros((m, 3, n))
    for axis, r in enumerate((rx, ry, rz)):
        if r is not None:
            R[:, axis] = r
    return R, np.asarray(h, float)


def _toppra_constraint(x_max=None, accel=None, gridded=False):
    """A toppra LinearConstraint from path-derivative functions (toppra imported here only).

    x_max(d1, d2) -> (N,) upper bounds on x = sdot^2; accel(d1, d2) -> (a, b, limit): the
    bound |a u + b x| <= limit on u = sddot and x. gridded: both also take the gridpoints s
    (N,) as a third argument (a bound that holds only on part of the path)."""
    import toppra

    class PathConstraint(toppra.constraint.LinearConstraint):
        def __init__(self):
            super().__init__()
            self.dof = 3
            self.identical = accel is not None

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            d1, d2 = path(gridpoints, 1), path(gridpoints, 2)
            extra = (np.asarray(gridpoints, float),) if gridded else ()
            xbound = None
            if x_max is not None:
                hi = np.minimum(x_max(d1, d2, *extra), 1e12)
                xbound = np.column_stack([np.zeros(len(gridpoints)), hi])
            if accel is None:
                return None, None, None, None, None, None, xbound
            a, b, limit = accel(d1, d2, *extra)
            if np.ndim(limit):  # a bound per gridpoint: scale the rows instead (F and g are shared)
                scale = 1.0 / np.asarray(limit, float)
                a, b, limit = a * scale, b * scale, 1.0
            F = np.array([[1.0], [-1.0]])
            g = np.array([limit, limit])
            return a[:, None], b[:, None], np.zeros((len(gridpoints), 1)), F, g, None, xbound

    return PathConstraint()


class _Bound(abc.ABC):
    name = ""
    unit = ""
    upper = True
    note = ""

    def toppra(self):
        """This bound as a toppra constraint on the speed profile along a path, or None when
        it does not bound the speed profile (geometric bounds: curvature, climb, corridor)."""
        return None

    @abc.abstractmethod
    def values(self, s):
        """(values (K,), times (K,)) the bound applies to."""

    def check(self, s) -> list[Check]:
        v, t = self.values(s)
        worst, at = _worst(v, t, self.upper)
        return [Check(self.name, worst, self.limit, self.upper, self.unit, at, self.note)]


class Speed(_Bound):
    """|v| <= v_max (a norm, not per axis)."""

    name, unit = "speed", "m/s"

    def __init__(self, v_max):
        self.limit = float(v_max)

    def toppra(self):
        """|q'| sdot <= v_max, i.e. x <= v_max^2 / |q'|^2."""
        lim = self.limit
        return _toppra_constraint(x_max=lambda d1, d2: lim**2 / np.maximum(_norm(d1) ** 2, 1e-12))

    def values(self, s):
        return _norm(s["v"]), s["t"]


class Acceleration(_Bound):
    """Acceleration along the path |a . v / |v|| <= a_max (|a| at a standstill)."""

    name, unit = "acceleration", "m/s^2"
    note = "tangential: a . v / |v|"

    def __init__(self, a_max):
        self.limit = float(a_max)

    def toppra(self):
        """a_t = |q'| u + (q' . q'' / |q'|) x, linear in (u, x): |a_t| <= a_max."""
        lim = self.limit

        def accel(d1, d2):
            n = np.maximum(_norm(d1), 1e-12)
            return n, (d1 * d2).sum(axis=1) / n, lim

        return _toppra_constraint(accel=accel)

    def values(self, s):
        v, a = s["v"], s["a"]
        speed = _norm(v)
        tang = np.where(speed > 1e-9, np.abs((a * v).sum(axis=1)) / np.maximum(speed, 1e-12), _norm(a))
        return tang, s["t"]


class Jerk(_Bound):
    """|j| <= jerk_max."""

    name, unit = "jerk", "m/s^3"

    def __init__(self, jerk_max):
        self.limit = float(jerk_max)

    def values(self, s):
        return _norm(s["j"]), s["t"]


def _casadi_parts(v, a):
    """|v x a|^2, |v|^2 and |v_h|^2 of casadi velocity and acceleration triples."""
    cross = [v[1] * a[2] - v[2] * a[1], v[2] * a[0] - v[0] * a[2], v[0] * a[1] - v[1] * a[0]]
    return (cross[0] ** 2 + cross[1] ** 2 + cross[2] ** 2, v[0] ** 2 + v[1] ** 2 + v[2] ** 2,
            v[0] ** 2 + v[1] ** 2)


class LateralAcceleration(_Bound):
    """The acceleration normal to the path |v x a| / |v| <= a_lat_max (= v^2 kappa, Eq. 2-3)."""

    name, unit = "lateral_acceleration", "m/s^2"

    def __init__(self, a_lat_max):
        self.limit = float(a_lat_max)

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (|v x a|^2 - a_lat^2 |v|^2) / (v_ref a_lat)^2, for casadi expressions v, a
        (three each) at collocation points; the bound tightened by ``margin``."""
        c2, v2, _ = _casadi_parts(v, a)
        lim = (1.0 - margin) * self.limit
        return (c2 - lim**2 * v2) / (v_ref**2 * self.limit**2)

    def toppra(self):
        """a_n = |q' x q''| / |q'| x (the tangential part of q' u drops out): x <= a_lat |q'| / |q' x q''|."""
        lim = self.limit
        return _toppra_constraint(
            x_max=lambda d1, d2: lim * _norm(d1) / np.maximum(_norm(np.cross(d1, d2)), 1e-12))

    def values(self, s):
        v, a = s["v"], s["a"]
        speed = _norm(v)
        lat = np.where(speed > 1e-9, _norm(np.cross(v, a)) / np.maximum(speed, 1e-12), 0.0)
        return lat, s["t"]


class HeadingRate(_Bound):
    """|d psi / dt| = |v_x a_y - v_y a_x| / v_h^2 <= the yaw-rate bound (Eq. 4, 9), where the
    horizontal speed v_h >= v_min."""

    name, unit = "heading_rate", "rad/s"

    def __init__(self, yaw_rate_max, v_min=V_MIN):
        self.limit = float(yaw_rate_max)
        self.v_min = float(v_min)
        self.note = f"where the horizontal speed >= {self.v_min:g} m/s"

    def toppra(self):
        """psi_dot = sdot (q' x q'')_z / |q'_h|^2: x <= (omega |q'_h|^2 / |(q' x q'')_z|)^2, or
        slower than v_min horizontally (where the check does not apply either)."""
        lim, vmin = self.limit, self.v_min

        def x_max(d1, d2):
            h2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
            cz = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
            turn = (lim * h2 / np.maximum(cz, 1e-12)) ** 2
            slow = (0.9 * vmin) ** 2 / np.maximum(h2, 1e-12)  # clearly below the threshold, not on it
            return np.maximum(turn, slow)

        return _toppra_constraint(x_max=x_max)

    def values(self, s):
        v, a = s["v"], s["a"]
        vh2 = v[:, 0] ** 2 + v[:, 1] ** 2
        m = vh2 >= self.v_min**2
        rate = np.abs(v[m, 0] * a[m, 1] - v[m, 1] * a[m, 0]) / vh2[m]
        return rate, s["t"][m]


class Curvature(_Bound):
    """kappa = |v x a| / |v|^3 <= 1 / R_min (Eq. 38-39), where |v| >= v_min."""

    name, unit = "curvature", "1/m"

    def __init__(self, kappa_max, v_min=V_MIN):
        self.limit = float(kappa_max)
        self.v_min = float(v_min)
        self.note = f"where the speed >= {self.v_min:g} m/s"

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (|v x a|^2 - kappa^2 |v|^6) / v_ref^6 (Eq. 38-39, squared: no root or
        division). The rows come out of order kappa^2, not 1: scaled to 1 they steered IPOPT to
        a worse local solution on the tests' corner, so they stay as measured."""
        c2, v2, _ = _casadi_parts(v, a)
        lim = (1.0 - margin) * self.limit
        return (c2 - lim**2 * v2**3) / v_ref**6

    def toppra(self):
        """Curvature is a property of the curve; where it exceeds the bound, the only way to
        meet the check is to pass there below v_min: x <= (0.9 v_min)^2 / |q'|^2."""
        lim, vmin = self.limit, self.v_min

        def x_max(d1, d2):
            n = np.maximum(_norm(d1), 1e-12)
            kappa = _norm(np.cross(d1, d2)) / n**3
            return np.where(kappa > lim, (0.9 * vmin) ** 2 / n**2, np.inf)

        return _toppra_constraint(x_max=x_max)

    def values(self, s):
        v, a = s["v"], s["a"]
        speed = _norm(v)
        m = speed >= self.v_min
        return _norm(np.cross(v[m], a[m])) / speed[m] ** 3, s["t"][m]


class ClimbAngle(_Bound):
    """gamma = atan(|v_z| / v_h) <= gamma_max (Eq. 12-13), where |v| >= v_min and outside the
    exempt time intervals (a vertical ascent or descent, which no climb bound can apply to)."""

    name, unit = "climb_angle", "rad"

    def __init__(self, gamma_max, v_min=V_MIN, exempt=(), exempt_pieces=()):
        self.limit = float(gamma_max)
        self.v_min = float(v_min)
        self.exempt = [tuple(map(float, e)) for e in exempt]
        self.exempt_pieces = {int(i) for i in exempt_pieces}
        self.note = f"where the speed >= {self.v_min:g} m/s" + (
            "; exempt: " + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in self.exempt) if self.exempt else "")

    def casadi(self, v, a, v_ref, margin=0.0):
        """g <= 0: (v_z^2 - tan^2(gamma) |v_h|^2) / v_ref^2, the exact bound (Eq. 12-13) squared."""
        _, _, vh2 = _casadi_parts(v, a)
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
        v, t = s["v"], s["t"]
        m = _norm(v) >= self.v_min
        for a, b in self.exempt:
            m &= ~((t >= a) & (t <= b))
        gamma = np.arctan2(np.abs(v[m, 2]), np.hypot(v[m, 0], v[m, 1]))
        return gamma, t[m]


class _Windowed(_Bound):
    """A bound judged only inside time windows [(t0, t1), ...] s (an ascent column)."""

    def __init__(self, limit, windows=()):
        self.limit = float(limit)
        self.windows = [(float(a), float(b)) for a, b in windows]

    def _mask(self, t):
        m = np.zeros(len(t), bool)
        for a, b in self.windows:
            m |= (t >= a) & (t <= b)
        return m


def _in_ranges(s, ranges):
    m = np.zeros(len(s), bool)
    for a, b in ranges:
        m |= (s >= a) & (s <= b)
    return m


class AscentSpeed(_Windowed):
    """|v_z| <= ascent_speed_max inside the ascent and descent columns (the climb-angle bound
    is exempt there)."""

    name, unit = "ascent_speed", "m/s"

    def toppra(self, s_ranges=()):
        """|q_z'| sdot <= limit where the path parameter is in s_ranges [(s0, s1), ...]."""
        lim = self.limit

        def x_max(d1, d2, s):
            return np.where(_in_ranges(s, s_ranges), lim**2 / np.maximum(d1[:, 2] ** 2, 1e-12), 1e12)

        return _toppra_constraint(x_max=x_max, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["v"][m, 2]), s["t"][m]


class AscentAcceleration(_Windowed):
    """|a_z| <= ascent_accel_max inside the ascent and descent columns."""

    name, unit = "ascent_acceleration", "m/s^2"

    def toppra(self, s_ranges=()):
        """|q_z' sddot + q_z'' sdot^2| <= limit where the path parameter is in s_ranges."""
        lim = self.limit

        def accel(d1, d2, s):
            return d1[:, 2], d2[:, 2], np.where(_in_ranges(s, s_ranges), lim, 1e9)

        return _toppra_constraint(accel=accel, gridded=True)

    def values(self, s):
        m = self._mask(s["t"])
        return np.abs(s["a"][m, 2]), s["t"][m]


class Altitude:
    """h_min <= z <= h_max (Eq. 14): two checks, ``altitude_min`` and ``altitude_max``.

    bands (N, 2) with knots (N + 1,) s: a band per segment instead (a mission flies indoors
    and out, each domain with its own band); the checks then report the worst margin, as
    ``altitude_min`` = h_min + min(z - band low) and ``altitude_max`` = h_max + max(z - band
    high), against h_min and h_max, the lowest low and the highest high."""

    def __init__(self, h_min, h_max, bands=None, knots=None):
        self.h_min, self.h_max = float(h_min), float(h_max)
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


class Corridor(_Bound):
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


def from_limits(limits, boxes=None, corridor=None, knots=None, climb_exempt=(), v_min=V_MIN, bands=None) -> list:
    """The constraint objects a trajectory flown under ``limits`` must meet; obstacle boxes
    add the clearance check, a corridor (with its segment knots) the containment check,
    climb-exempt windows (an ascent column) the vertical speed and acceleration checks there,
    bands (N, 2) with knots an altitude band per segment."""
    cons = [
        Speed(limits.v_max), Acceleration(limits.a_max), Jerk(limits.jerk_max),
        LateralAcceleration(limits.a_lat_max), HeadingRate(limits.yaw_rate_max, v_min), Curvature(limits.kappa_max, v_min),
        ClimbAngle(limits.gamma_max, v_min, climb_exempt),
        Altitude(limits.h_min, limits.h_max, bands, knots if bands is not None else None), Range(limits.range_max),
    ]
    if len(climb_exempt):
        cons += [AscentSpeed(limits.ascent_speed_max, climb_exempt), AscentAcceleration(limits.ascent_accel_max, climb_exempt)]
    if corridor is not None:
        cons.append(Corridor(corridor, knots))
    if boxes is not None and len(boxes):
        cons.append(Clearance(boxes, limits.body_radius + limits.safety_distance))
    return cons


def check(samples, constraints) -> Report:
    """Run every constraint's check over the samples into one :class:`Report`."""
    rows = []
    for c in constraints:
        rows.extend(c.check(samples))
    return Report(rows)
