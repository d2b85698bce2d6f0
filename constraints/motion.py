"""The bounds on how the vehicle moves (paper section 3.2): speed, acceleration along the path,
jerk, lateral acceleration (Eq. 2-3), heading rate (Eq. 4, 9), curvature (Eq. 38-39) and the
climb angle (Eq. 12-13), each judged with :mod:`constraints.kinematics`."""

from __future__ import annotations

import math

import numpy as np

from .bound import Bound, in_merged, merged_windows, norm, qp_rows_of
from .kinematics import JUDGING_SPEED, Kinematics, corner_pace, kinematics_of, squared_parts
from .report import Check
from .toppra_form import toppra_constraint

__all__ = ["Speed", "Acceleration", "Jerk", "LateralAcceleration", "HeadingRate", "Curvature", "ClimbAngle"]


class Speed(Bound):
    """|v| <= v_max (a norm, not per axis)."""

    name, unit, time_power = "speed", "m/s", 1

    def __init__(self, v_max):
        self.limit = float(v_max)

    def toppra(self, s_windows=()):
        """|q'| sdot <= v_max, i.e. x <= v_max^2 / |q'|^2."""
        lim = self.limit
        return toppra_constraint(x_max=lambda d1, d2: lim**2 / np.maximum(norm(d1) ** 2, 1e-12))

    def values(self, s):
        return kinematics_of(s).speed, s["t"]

    def stretch_need(self, s, kin, slow):
        return kin.speed / self.limit


class Acceleration(Bound):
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
        return kinematics_of(s).tangential_acceleration, s["t"]

    def stretch_need(self, s, kin, slow):
        return np.sqrt(kin.tangential_acceleration / self.limit)


class Jerk(Bound):
    """|j| <= jerk_max."""

    name, unit, time_power = "jerk", "m/s^3", 3

    def __init__(self, jerk_max):
        self.limit = float(jerk_max)

    def values(self, s):
        return norm(s["j"]), s["t"]

    def stretch_need(self, s, kin, slow):
        return np.cbrt(norm(s["j"]) / self.limit)

    def stretch_need_over(self, s, kin, slow, worst):
        # the cube root only where it can beat worst (cruise has next to no jerk): np.cbrt was
        # half of a flight's stretch needs; elsewhere 0, whose max with worst is worst
        r = norm(s["j"]) / self.limit
        need = np.zeros_like(r)
        counts = np.flatnonzero(r > worst * worst * worst * (1.0 - 1e-12))  # cbrt(r) < worst elsewhere, rounding aside
        need[counts] = np.cbrt(r[counts])
        return need


class LateralAcceleration(Bound):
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
        return kinematics_of(s).lateral_acceleration, s["t"]

    def stretch_need(self, s, kin, slow):
        return np.sqrt(kin.lateral_acceleration / self.limit)


class HeadingRate(Bound):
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
        k = kinematics_of(s)
        m = k.judged_horizontally(self.v_min)
        return k.heading_rate[m], s["t"][m]

    def stretch_need(self, s, kin, slow):
        """Judged only above v_min: a sample also passes once it is slower than ``slow``."""
        vh = kin.horizontal_speed
        return np.where(vh > 1e-9, np.minimum(kin.heading_rate / self.limit, vh / slow), 0.0)


class Curvature(Bound):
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
        k = kinematics_of(s)
        m = k.judged(self.v_min)
        return k.curvature[m], s["t"][m]

    def stretch_need(self, s, kin, slow):
        """A property of the curve: where it fails, only passing slower than ``slow`` helps."""
        bad = (kin.curvature > self.limit) & kin.moving
        return np.where(bad, kin.speed / slow, 0.0)


class ClimbAngle(Bound):
    """gamma = atan(|v_z| / v_h) <= gamma_max (Eq. 12-13), where |v| >= v_min and outside the
    exempt time intervals (a vertical ascent or descent, which no climb bound can apply to)."""

    name, unit = "climb_angle", "rad"

    def __init__(self, gamma_max, v_min=JUDGING_SPEED, exempt=(), exempt_pieces=()):
        self.limit = float(gamma_max)
        self.v_min = float(v_min)
        self.exempt = [tuple(map(float, e)) for e in exempt]
        self._exempt = merged_windows(self.exempt)  # a column's pieces end to end: one window
        self.exempt_pieces = {int(i) for i in exempt_pieces}
        self.note = f"where the speed >= {self.v_min:g} m/s" + (
            "; exempt: " + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in zip(*self._exempt)) if self.exempt else "")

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
        VV, R = self._rows_template(piece.velocity)
        tg = math.tan(self.limit)
        R = R.copy()
        R[:, 0] = -tg * piece.direction[0] * VV
        R[:, 1] = -tg * piece.direction[1] * VV
        return R, np.zeros(len(R))

    def qp_rows_all(self, pieces):
        """The rows of :meth:`qp_rows` for every piece at once (lower sides -inf)."""
        d = pieces.directions
        on = ~np.isnan(d[:, 0])
        on[[i for i in self.exempt_pieces if 0 <= i < pieces.count]] = False
        if self.limit >= math.pi / 2 - 1e-9:
            on[:] = False
        at = np.flatnonzero(on)
        VV, R = self._rows_template(pieces.velocity)
        tg = math.tan(self.limit)
        rows = np.broadcast_to(R, (len(at),) + R.shape).copy()
        rows[:, :, 0] = (-tg * d[at, 0])[:, None, None] * VV
        rows[:, :, 1] = (-tg * d[at, 1])[:, None, None] * VV
        m = len(at) * len(R)
        return rows.reshape(-1, *R.shape[1:]), np.full(m, -math.inf), np.zeros(m), np.repeat(at, len(R))

    def _rows_template(self, V):
        """(VV, R): the rows' template, the same V for every piece of a QP (kept between them)."""
        template = getattr(self, "_template", None)
        if template is None or template[0] is not V:
            template = self._template = (V, np.vstack([V, V]),
                                         qp_rows_of(rz=np.vstack([V, -V]), h=np.zeros(2 * len(V)), n=V.shape[1])[0])
        return template[1:]

    def _judged(self, s):
        k, t = kinematics_of(s), s["t"]
        m = k.judged(self.v_min)
        if self.exempt:
            m = m & ~in_merged(t, self._exempt)
        return k, t, m

    def values(self, s):
        k, t, m = self._judged(s)
        return k.climb_angle[m], t[m]

    def check(self, s) -> list[Check]:
        """The steepest judged sample (:meth:`Kinematics.steepest`: the worst of :meth:`values`
        without the arctangent of every sample)."""
        k, t, m = self._judged(s)
        found = k.steepest(m)
        value, at = (0.0, None) if found is None else (found[1], float(t[found[0]]))
        return [Check(self.name, value, self.limit, self.upper, self.unit, at, self.note)]

    def stretch_need(self, s, kin, slow):
        """A property of the curve: where it fails, only passing slower than ``slow`` helps."""
        bad = kin.steeper_than(self.limit) & kin.moving & ~in_merged(s["t"], self._exempt)
        return np.where(bad, kin.speed / slow, 0.0)
