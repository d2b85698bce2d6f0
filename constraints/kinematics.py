"""What a payload feels, computed once: every kinematic formula and threshold of trajopt.

The bounds (:mod:`constraints.bounds`), the retiming's stretch, the time map, the metrics and
the figures all read these; none writes its own. Inputs are velocities ``v`` and
accelerations ``a`` as (M, 3) arrays in m/s and m/s^2, or a curve's derivatives with respect
to any parameter (the formulas that are ratios of the right powers are parameter-free).

Thresholds:

* :data:`JUDGING_SPEED` (0.5 m/s, a tenth of the paper's cruise speed): heading rate,
  curvature and climb angle need a direction of travel; they are judged where the relevant
  speed is at least this. At a standstill a multirotor turns on the spot without swinging its
  load, and the curvature of a path at rest is not a property of the flight.
* :data:`SLOW_FACTOR` (0.85): a sample counts as "below the judging speed" for the retiming
  only under ``SLOW_FACTOR * JUDGING_SPEED`` (between two check samples 0.02 s apart the speed
  can change by a_max * 0.02 = 0.05 m/s, a tenth of the judging speed).
* :data:`CORNER_PACE_FACTOR` (0.8): where the curve bends tighter than R_min (or climbs
  steeper than the bound) and no speed makes it hold, the retiming caps the speed at
  ``CORNER_PACE_FACTOR * JUDGING_SPEED``, clearly below the slow threshold above so that a
  capped sample is counted as slow.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from .errors import InputError
from .jit import lazy_kernel

__all__ = ["JUDGING_SPEED", "SLOW_FACTOR", "CORNER_PACE_FACTOR", "G", "Kinematics", "slow_speed", "corner_pace", "climb_slope_of",
           "squared_parts", "row_norm", "SharedSamples", "kinematics_of"]

JUDGING_SPEED = 0.5  # m/s
SLOW_FACTOR = 0.85
CORNER_PACE_FACTOR = 0.8
G = 9.80665  # m/s^2, standard gravity (the swing angle)

# below this speed (m/s) a direction is numerically undefined: tangential acceleration is |a|,
# lateral acceleration 0
_AT_REST = 1e-9


def squared_parts(v, a):
    """(|v x a|^2, |v|^2, |v_xy|^2) of velocity and acceleration triples (v[0], v[1], v[2]):
    numpy columns or CasADi expressions alike (the NLP's faces use the squared forms, with no
    root or division)."""
    cross = [v[1] * a[2] - v[2] * a[1], v[2] * a[0] - v[0] * a[2], v[0] * a[1] - v[1] * a[0]]
    return (cross[0] ** 2 + cross[1] ** 2 + cross[2] ** 2, v[0] ** 2 + v[1] ** 2 + v[2] ** 2,
            v[0] ** 2 + v[1] ** 2)


def row_norm(x) -> np.ndarray:
    """(M,) the Euclidean norms of the rows of x (M, 3) (written out per column: a fifth of
    linalg.norm's time, two thirds of einsum's)."""
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[1] != 3:
        return np.sqrt(np.einsum("ij,ij->i", x, x))
    x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
    return np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


def slow_speed(judging_speed: float = JUDGING_SPEED) -> float:
    """m/s: a sample under this is counted as below the judging speed."""
    return SLOW_FACTOR * judging_speed


def _climb_angle(v_z, horizontal_speed) -> np.ndarray:
    """gamma = atan2(|v_z|, |v_xy|) (Eq. 12), rad: the climb angle's one formula."""
    return np.arctan2(np.abs(v_z), np.maximum(horizontal_speed, 1e-300))


def climb_slope_of(gamma: float) -> float:
    """tan gamma for a climb bound gamma (rad); inf from pi / 2 on (no slope exceeds a vertical
    bound, as no angle exceeds pi / 2)."""
    return math.tan(gamma) if gamma < math.pi / 2 else math.inf


def corner_pace(judging_speed: float = JUDGING_SPEED) -> float:
    """m/s: the pace at which a corner that no speed can make hold is flown."""
    return CORNER_PACE_FACTOR * judging_speed


#: the rows of :func:`_kinematics_pass`'s output
(_SPEED, _HSPEED, _CLIMB_SLOPE, _ALONG, _TANGENTIAL, _LATERAL, _CURVATURE, _HEADING) = range(8)
_ROWS_V, _ROWS = _CLIMB_SLOPE + 1, _HEADING + 1  # the rows from v alone, all rows
#: each row's power of 1 / alpha under a uniform time stretch by alpha (v / alpha, a / alpha^2)
_STRETCH_POWERS = np.array([1, 1, 0, 2, 2, 2, 0, 1], float)


def _kinematics_pass(v, a, with_a, out):
    """Every quantity of :class:`Kinematics` for each sample in one pass (compiled by numba on
    first use: 5-10x faster than the numpy expressions, each of which made a pass over the
    samples and a temporary): v, a (M, 3) C-contiguous; out (8, M). Without a (with_a False)
    only the rows of v are written. The formulas of trajopt's kinematics: written here once."""
    for m in range(v.shape[0]):
        v0, v1, v2 = v[m, 0], v[m, 1], v[m, 2]
        speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        hspeed = math.sqrt(v0 * v0 + v1 * v1)
        out[_SPEED, m] = speed
        out[_HSPEED, m] = hspeed
        # tan gamma (Eq. 12): the angle itself only where it is read (atan2 took two thirds of this
        # pass), the bound compared on the slope (:meth:`Kinematics.steeper_than`)
        out[_CLIMB_SLOPE, m] = abs(v2) / max(hspeed, 1e-300)
        if not with_a:
            continue
        a0, a1, a2 = a[m, 0], a[m, 1], a[m, 2]
        c0, c1, c2 = v1 * a2 - v2 * a1, v2 * a0 - v0 * a2, v0 * a1 - v1 * a0  # v x a
        cross_norm = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        safe = max(speed, 1e-12)
        moving = speed > _AT_REST
        along = (a0 * v0 + a1 * v1 + a2 * v2) / safe if moving else 0.0
        out[_ALONG, m] = along
        out[_TANGENTIAL, m] = abs(along) if moving else math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        out[_LATERAL, m] = cross_norm / safe if moving else 0.0  # v^2 kappa, Eq. 2-3
        out[_CURVATURE, m] = cross_norm / (safe * safe * safe)  # Eq. 38
        hsafe = max(hspeed, 1e-12)
        out[_HEADING, m] = abs(c2) / (hsafe * hsafe)  # |d psi / dt|, Eq. 4, 9


_kinematics_kernel = lazy_kernel(_kinematics_pass)


def _kernel_input(x) -> np.ndarray:
    """x as the kernel takes it (C-contiguous, writeable float64: another layout would compile
    another version of it on the spot)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return x if x.flags.writeable else x.copy()


class Kinematics:
    """The kinematic quantities of samples (v (M, 3), a (M, 3); a may be left out for speeds
    and the climb angle), computed together on first use (:func:`_kinematics_pass`), as (M,)
    arrays in SI units (radians for angles). Every value is defined everywhere
    (safe denominators); where a quantity is judged is the caller's mask (``moving``,
    ``judged``)."""

    def __init__(self, v, a=None):
        self.v = np.asarray(v, float)
        self._a = None if a is None else np.asarray(a, float)

    @property
    def a(self) -> np.ndarray:
        if self._a is None:
            raise InputError("a", "this quantity needs the accelerations (samples without 'a')")
        return self._a

    @cached_property
    def _rows(self) -> np.ndarray:
        v = self.v
        if v.ndim != 2 or v.shape[1] != 3:
            raise InputError("v", f"expected velocities of shape (M, 3), got {v.shape}")
        with_a = self._a is not None
        a = v
        if with_a:
            v, a = np.broadcast_arrays(v, self._a)
        out = np.empty((_ROWS if with_a else _ROWS_V, len(v)))
        _kinematics_kernel()(_kernel_input(v), _kernel_input(a), with_a, out)
        return out

    def _row(self, k: int) -> np.ndarray:
        if k >= _ROWS_V:
            _ = self.a  # InputError without the accelerations
        return self._rows[k]

    @property
    def speed(self) -> np.ndarray:
        """|v|, m/s."""
        return self._rows[_SPEED]

    @property
    def horizontal_speed(self) -> np.ndarray:
        """|v_xy|, m/s."""
        return self._rows[_HSPEED]

    @cached_property
    def moving(self) -> np.ndarray:
        """bool (M,): a direction of travel exists."""
        return self.speed > _AT_REST

    @property
    def cross(self) -> np.ndarray:
        """v x a, (M, 3)."""
        # computed where it is read: v x a and its norm were a third of the pass's rows, written
        # for every sample and read by no check (the pass's memory traffic is most of its time)
        return np.cross(*np.broadcast_arrays(self.v, self.a))  # InputError without the accelerations

    @property
    def cross_norm(self) -> np.ndarray:
        """|v x a|."""
        return np.linalg.norm(self.cross, axis=1)

    @property
    def along_path_acceleration(self) -> np.ndarray:
        """a . v / |v|, m/s^2, signed (speeding up > 0); 0 at rest."""
        return self._row(_ALONG)

    @property
    def tangential_acceleration(self) -> np.ndarray:
        """|a . v| / |v|, m/s^2, the acceleration along the path (|a| at rest)."""
        return self._row(_TANGENTIAL)

    @property
    def lateral_acceleration(self) -> np.ndarray:
        """|v x a| / |v| = v^2 kappa, m/s^2, the acceleration normal to the path (Eq. 2-3); 0 at rest."""
        return self._row(_LATERAL)

    @property
    def curvature(self) -> np.ndarray:
        """kappa = |v x a| / |v|^3, 1/m (Eq. 38)."""
        return self._row(_CURVATURE)

    @property
    def heading_rate(self) -> np.ndarray:
        """|d psi / dt| = |v_x a_y - v_y a_x| / |v_xy|^2, rad/s (Eq. 4, 9)."""
        return self._row(_HEADING)

    @cached_property
    def heading_rate_signed(self) -> np.ndarray:
        """d psi / dt with its sign (turning left > 0), rad/s."""
        return np.copysign(self.heading_rate, self.cross[:, 2])

    @cached_property
    def climb_angle_signed(self) -> np.ndarray:
        """The climb angle with its sign (climbing > 0), rad."""
        return np.copysign(self.climb_angle, self.v[:, 2])

    @property
    def climb_slope(self) -> np.ndarray:
        """tan gamma = |v_z| / |v_xy| (very large, up to inf, where the horizontal speed is 0)."""
        return self._rows[_CLIMB_SLOPE]

    @cached_property
    def climb_angle(self) -> np.ndarray:
        """gamma = atan(|v_z| / |v_xy|), rad (Eq. 12)."""
        return _climb_angle(self.v[:, 2], self.horizontal_speed)

    def steepest(self, where) -> tuple[int, float] | None:
        """(index, angle rad) of the first sample of ``where`` (bool (M,)) with the largest climb
        angle, np.argmax's choice over their angles, or None where no sample is; the angle is
        computed only for the samples within 1e-12 rad of the steepest slope's (atan2 errs by
        ulps, 2e-16 rad: no sample further below holds the largest angle), not for all of them
        (the arctangent of every sample was most of a flight's climb check)."""
        idx = np.flatnonzero(where)
        if not len(idx):
            return None
        slope = self.climb_slope[idx]
        floor = math.atan(float(slope.max())) - 1e-12
        # a NaN slope (an infinite velocity, inf / inf) has an angle all the same: then every
        # sample's angle is computed
        near = idx if not floor > 0.0 else idx[slope >= math.tan(floor) * (1.0 - 1e-12)]
        angles = _climb_angle(self.v[near, 2], self.horizontal_speed[near])
        j = int(np.argmax(angles))
        return int(near[j]), float(angles[j])

    def steeper_than(self, gamma: float) -> np.ndarray:
        """bool (M,): climb angle > gamma (rad), the same verdicts as comparing the angle: on the
        slope (no arctangent), and by the angle itself for the samples within rounding of the
        bound's slope."""
        bound = climb_slope_of(gamma)
        slope = self.climb_slope
        if math.isinf(bound):  # no climb is steeper than vertical
            return np.zeros(len(slope), bool)
        out = slope > bound
        near = np.flatnonzero(np.abs(slope - bound) <= 1e-12 * bound)
        if len(near):
            out[near] = _climb_angle(self.v[near, 2], self.horizontal_speed[near]) > gamma
        return out

    def stretched(self, alpha: float, v=None, a=None, in_place: bool = False) -> "Kinematics":
        """The kinematics of the same samples after a uniform time stretch by alpha (velocities
        / alpha, accelerations / alpha^2): each quantity scaled by its power of alpha (speeds
        alpha^-1, accelerations alpha^-2, heading rate alpha^-1; the curvature and
        the climb angle do not change), not computed again. At a standstill (|v| <= 1e-9 m/s,
        where nothing is judged) the branch taken is the unstretched one's. v, a: the stretched
        samples, when the caller has them; in_place: scale this one's quantities themselves (it
        is not to be read again)."""
        if v is None:
            v, a = self.v / alpha, None if self._a is None else self._a / alpha**2
        out = Kinematics(v, a)
        rows = self._rows
        factors = (float(alpha) ** -_STRETCH_POWERS[:len(rows)])[:, None]
        if in_place:
            rows *= factors
        else:
            rows = rows * factors
        out.__dict__["_rows"] = rows
        return out

    def swing_angle(self, g: float = G) -> np.ndarray:
        """atan(|v_xy| |d psi / dt| / g), rad: the sideways pull a turn puts on a slung load (a
        vertical pull-up changes the load's weight, not its swing)."""
        return np.arctan(self.horizontal_speed * self.heading_rate / g)

    def judged(self, judging_speed: float = JUDGING_SPEED) -> np.ndarray:
        """bool (M,): |v| >= the judging speed (curvature, climb angle)."""
        return self.speed >= judging_speed

    def judged_horizontally(self, judging_speed: float = JUDGING_SPEED) -> np.ndarray:
        """bool (M,): |v_xy| >= the judging speed (heading rate)."""
        return self.horizontal_speed >= judging_speed


class SharedSamples(dict):
    """Samples (the dict of :mod:`constraints.bounds`) whose :class:`Kinematics` every bound of
    one check reads once: speed, |v x a| and the rest are computed for the first bound that needs
    them, not again for each bound (a copy of the dict's references; the caller's dict is not
    changed)."""

    @cached_property
    def kinematics(self) -> Kinematics:
        return Kinematics(self["v"], self.get("a"))


def kinematics_of(s) -> Kinematics:
    """The :class:`Kinematics` of samples s: the shared one of a :class:`SharedSamples`, else new."""
    return s.kinematics if isinstance(s, SharedSamples) else Kinematics(s["v"], s.get("a"))
