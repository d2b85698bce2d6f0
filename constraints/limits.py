"""The vehicle and mission limits (paper Table 4 and section 3.2).

Defaults are the paper's where it gives one: v_max 5 m/s, lateral acceleration 0.25 g
(2.5 m/s^2, Eq. 3), heading rate 30 deg/s (Eq. 4, 9), climb angle 30 deg (Eq. 13), R_min 2 m
(Eq. 39), range 15 km (Eq. 11), safety distance 0.5 m, UAV 0.8 x 0.8 x 0.4 m. The paper gives
no longitudinal acceleration or jerk bound; we take a_max = 2.5 m/s^2 (the same 0.25 g, so a
braking payload feels no more than a turning one) and jerk_max = 10 m/s^3 (a 0 -> a_max ramp
in 0.25 s). The altitude band defaults to the warehouse's (0.5 to 4.5 m under a 5 m roof).

A vertical ascent (or descent) column, where the climb-angle bound cannot apply, has its own
bounds instead: vertical speed ascent_speed_max = 2 m/s and vertical acceleration
ascent_accel_max = 1 m/s^2 (the paper gives none; a slow, gentle lift for a slung load).

Angles are given in degrees at this edge (``*_deg`` fields) and read in radians through the
properties of the same name without the suffix.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field, fields

__all__ = ["Limits"]


@dataclass(frozen=True)
class Limits:
    v_max: float = 5.0  # m/s, speed (a norm)
    a_max: float = 2.5  # m/s^2, acceleration along the path
    jerk_max: float = 10.0  # m/s^3
    a_lat_max: float = 2.5  # m/s^2, v * omega (Eq. 2-3)
    yaw_rate_max_deg: float = 30.0  # deg/s, heading rate (Eq. 4)
    gamma_max_deg: float = 30.0  # deg, flight-path inclination (Eq. 12-13)
    h_min: float = 0.5  # m, altitude band (Eq. 14)
    h_max: float = 4.5  # m
    r_min: float = 2.0  # m, minimum turning radius, kappa <= 1 / r_min (Eq. 39)
    range_max: float = 15000.0  # m, flight range (Eq. 11)
    safety_distance: float = 0.5  # m, kept between the vehicle's body and any obstacle
    uav_size: tuple[float, float, float] = field(default=(0.8, 0.8, 0.4))  # m, L x W x H
    ascent_speed_max: float = 2.0  # m/s, vertical speed in an ascent or descent column
    ascent_accel_max: float = 1.0  # m/s^2, vertical acceleration there

    def __post_init__(self):
        positive = ("v_max", "a_max", "jerk_max", "a_lat_max", "yaw_rate_max_deg", "r_min", "range_max",
                    "ascent_speed_max", "ascent_accel_max")
        for name in positive:
            _check_number(self, name, lo=0.0, lo_open=True)
        _check_number(self, "gamma_max_deg", lo=0.0, lo_open=True, hi=90.0)
        _check_number(self, "safety_distance", lo=0.0)
        _check_number(self, "h_min")
        _check_number(self, "h_max")
        if not self.h_min < self.h_max:
            raise ValueError(f"limits.h_min ({self.h_min:g}) must be below limits.h_max ({self.h_max:g})")
        size = self.uav_size
        try:
            size = tuple(float(v) for v in size)
        except (TypeError, ValueError):
            raise ValueError(f"limits.uav_size: expected 3 numbers > 0, got {self.uav_size!r}") from None
        if len(size) != 3 or not all(math.isfinite(v) and v > 0 for v in size):
            raise ValueError(f"limits.uav_size: expected 3 numbers > 0, got {self.uav_size!r}")
        object.__setattr__(self, "uav_size", size)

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
        """Limits from a mapping of field -> value; unknown fields are an error naming them."""
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise ValueError(f"{name}: expected an object of limit -> value, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{name}.{unknown[0]}: unknown limit (known: {', '.join(sorted(known))})")
        kwargs = dict(data)
        if "uav_size" in kwargs and isinstance(kwargs["uav_size"], list):
            kwargs["uav_size"] = tuple(kwargs["uav_size"])
        try:
            return cls(**kwargs)
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg.replace("limits.", f"{name}.", 1) if name != "limits" else msg) from None

    def to_dict(self) -> dict:
        """Every field, JSON-ready."""
        d = asdict(self)
        d["uav_size"] = list(self.uav_size)
        return d


def _check_number(obj, name: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"limits.{name}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"limits.{name}: expected a finite number, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ValueError(f"limits.{name}: must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
    if hi is not None and value > hi:
        raise ValueError(f"limits.{name}: must be <= {hi:g}, got {value:g}")
    object.__setattr__(obj, name, value)
