"""The vehicle and mission limits (paper Table 4 and section 3.2).

Defaults are the paper's where it gives one: v_max 5 m/s, lateral acceleration 0.25 g
(2.5 m/s^2, Eq. 3), heading rate 30 deg/s (Eq. 4, 9), climb angle 30 deg (Eq. 13), R_min 2 m
(Eq. 39), range 15 km (Eq. 11), safety distance 0.5 m, UAV 0.8 x 0.8 x 0.4 m. The paper gives
no longitudinal acceleration or jerk bound; we take a_max = 2.5 m/s^2 (the same 0.25 g, so a
braking payload feels no more than a turning one) and jerk_max = 10 m/s^3 (a 0 -> a_max ramp
in 0.25 s). There is no altitude band by default (``h_min`` and ``h_max`` None): a band belongs
to a world (``trajopt.worlds``: the warehouse's 0.5 to 4.5 m under its 5 m roof, the city's 10
to 95 m) or to the task's limits, which give both ends or neither.

A vertical ascent (or descent) column, where the climb-angle bound cannot apply, has its own
bounds instead: vertical speed ascent_speed_max = 2 m/s and vertical acceleration
ascent_accel_max = 1 m/s^2 (the paper gives none; a slow, gentle lift for a slung load).

Angles are given in degrees at this edge (``*_deg`` fields) and read in radians through the
properties of the same name without the suffix.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field, replace

from .errors import InputError, known_fields
from .kinematics import JUDGING_SPEED

__all__ = ["Limits"]


@dataclass(frozen=True)
class Limits:
    v_max: float = 5.0  # m/s, speed (a norm)
    a_max: float = 2.5  # m/s^2, acceleration along the path
    jerk_max: float = 10.0  # m/s^3
    a_lat_max: float = 2.5  # m/s^2, v * omega (Eq. 2-3)
    yaw_rate_max_deg: float = 30.0  # deg/s, heading rate (Eq. 4)
    gamma_max_deg: float = 30.0  # deg, flight-path inclination (Eq. 12-13)
    h_min: float | None = None  # m, altitude band (Eq. 14); None: no band
    h_max: float | None = None  # m
    r_min: float = 2.0  # m, minimum turning radius, kappa <= 1 / r_min (Eq. 39)
    range_max: float = 15000.0  # m, flight range (Eq. 11)
    safety_distance: float = 0.5  # m, kept between the vehicle's body and any obstacle
    uav_size: tuple[float, float, float] = field(default=(0.8, 0.8, 0.4))  # m, L x W x H
    ascent_speed_max: float = 2.0  # m/s, vertical speed in an ascent or descent column
    ascent_accel_max: float = 1.0  # m/s^2, vertical acceleration there

    def __post_init__(self):
        try:
            self._validate()
        except InputError as e:
            raise e.prefixed("limits") from None

    def _validate(self):
        positive = ("v_max", "a_max", "jerk_max", "a_lat_max", "yaw_rate_max_deg", "r_min", "range_max",
                    "ascent_speed_max", "ascent_accel_max")
        for name in positive:
            _check_number(self, name, lo=0.0, lo_open=True, hi=LIMIT_CAPS.get(name))
        _check_number(self, "gamma_max_deg", lo=0.0, lo_open=True, hi=90.0)
        _check_number(self, "safety_distance", lo=0.0, hi=LIMIT_CAPS["safety_distance"])
        if (self.h_min is None) != (self.h_max is None):
            given, missing = ("h_min", "h_max") if self.h_max is None else ("h_max", "h_min")
            raise InputError(missing, f"an altitude band needs both ends: {given} is given, {missing} is not")
        if self.h_min is not None:
            _check_number(self, "h_min")
            _check_number(self, "h_max")
            if not self.h_min < self.h_max:
                raise InputError("h_min", f"({self.h_min:g}) must be below h_max ({self.h_max:g})", sep=" ")
        self._check_judged()
        size = self.uav_size
        try:
            size = tuple(float(v) for v in size)
        except (TypeError, ValueError):
            raise InputError("uav_size", f"expected 3 numbers > 0, got {self.uav_size!r}") from None
        if len(size) != 3 or not all(math.isfinite(v) and 0 < v <= LIMIT_CAPS["uav_size"] for v in size):
            raise InputError("uav_size", f"expected 3 numbers in (0, {LIMIT_CAPS['uav_size']:g}] m, got {self.uav_size!r}")
        object.__setattr__(self, "uav_size", size)

    def _check_judged(self):
        """The heading-rate and lateral-acceleration bounds must hold at the judging speed on the
        tightest curve the curvature bound allows (omega = v kappa, a_lat = v^2 kappa): below
        the judging speed nothing is judged, so a smaller bound would be met only by flying
        its corners at a pace where it is not looked at, its letter without its intent."""
        k = 1.0 / self.r_min
        yaw_floor, lat_floor = math.degrees(JUDGING_SPEED * k), JUDGING_SPEED**2 * k
        if self.yaw_rate_max_deg < yaw_floor:
            raise InputError("yaw_rate_max_deg", f"{self.yaw_rate_max_deg:g} deg/s is below {yaw_floor:.3g} deg/s, the "
                                                 f"heading rate at the judging speed {JUDGING_SPEED:g} m/s on the tightest "
                                                 f"curve r_min {self.r_min:g} m allows (raise r_min for a slower turn)",
                             sep=" ")
        if self.a_lat_max < lat_floor:
            raise InputError("a_lat_max", f"{self.a_lat_max:g} m/s^2 is below {lat_floor:.3g} m/s^2, the lateral "
                                          f"acceleration at the judging speed {JUDGING_SPEED:g} m/s on the tightest curve "
                                          f"r_min {self.r_min:g} m allows (raise r_min for a gentler turn)", sep=" ")

    @property
    def z_band(self) -> tuple[float, float] | None:
        """(h_min, h_max) m, or None when there is no altitude band."""
        return None if self.h_min is None else (self.h_min, self.h_max)

    def with_band(self, band) -> "Limits":
        """These limits with the altitude band ``band`` ((low, high) m, or None for none)."""
        return replace(self, h_min=None if band is None else band[0], h_max=None if band is None else band[1])

    # radians at the core
    @property
    def yaw_rate_max(self) -> float:
        """Heading-rate bound, rad/s."""
        return math.radians(self.yaw_rate_max_deg)

    @property
    def gamma_max(self) -> float:
        """Climb-angle bound, rad."""
        return math.radians(self.gamma_max_deg)

    @property
    def kappa_max(self) -> float:
        """Curvature bound 1 / R_min, 1/m (Eq. 39)."""
        return 1.0 / self.r_min

    @property
    def body_radius(self) -> float:
        """Radius of the sphere enclosing the vehicle (half its box diagonal), m.

        The vehicle yaws, so the obstacle margin must hold for every heading: its bounding
        sphere (0.6 m for 0.8 x 0.8 x 0.4 m) rather than half its width (0.4 m).
        """
        return 0.5 * math.sqrt(sum(v * v for v in self.uav_size))

    @property
    def inflation_radius(self) -> float:
        """How far obstacles are grown for the planners: body radius + safety distance, m."""
        return self.body_radius + self.safety_distance

    # the task-file edge
    @classmethod
    def from_dict(cls, data, name: str = "limits") -> "Limits":
        """Limits from a mapping of field -> value; unknown fields are an error naming them
        (under ``name``, the mapping's own field in the caller's input)."""
        if data is None:
            return cls()
        kwargs = known_fields(data, cls, name, "limit", "an object of limit -> value")
        if "uav_size" in kwargs and isinstance(kwargs["uav_size"], list):
            kwargs["uav_size"] = tuple(kwargs["uav_size"])
        try:
            return cls(**kwargs)
        except InputError as exc:
            raise exc.at(name) from None

    def to_dict(self) -> dict:
        """Every field, JSON-ready."""
        d = asdict(self)
        d["uav_size"] = list(self.uav_size)
        return d


#: the largest value each bound may take: far beyond any multirotor (a bound of 10^9 m/s once
#: sized the retiming's filters by v_max^2 / a_max and ran out of memory)
LIMIT_CAPS = {"v_max": 200.0, "a_max": 100.0, "jerk_max": 10_000.0, "a_lat_max": 100.0, "yaw_rate_max_deg": 3600.0,
              "ascent_speed_max": 200.0, "ascent_accel_max": 100.0, "range_max": 1e7, "r_min": 1e4,
              "safety_distance": 1e3, "uav_size": 100.0}


def _check_number(obj, name: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(name, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(name, f"expected a finite number, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise InputError(name, f"must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
    if hi is not None and value > hi:
        raise InputError(name, f"must be <= {hi:g}, got {value:g}")
    object.__setattr__(obj, name, value)
