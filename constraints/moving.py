"""Moving obstacles (an intruder drone: paper section 5.4.1) and the clearance from them.

A :class:`MovingObstacle` is a sphere whose centre follows a sampled track (times t (K,) s,
centres p (K, 3) m, linear between samples, held at the ends: before its track starts and after
it ends the obstacle waits where it is). :class:`MovingClearance` checks every sample of a
trajectory against each obstacle's position at that sample's own time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bound import Bound
from .errors import InputError

__all__ = ["MovingObstacle", "MovingClearance"]


@dataclass(frozen=True)
class MovingObstacle:
    """A sphere of ``radius`` m whose centre is at p[k] (m) at time t[k] (s)."""

    radius: float
    t: np.ndarray
    p: np.ndarray
    name: str = "intruder"

    def __post_init__(self):
        if isinstance(self.radius, bool) or not (isinstance(self.radius, (int, float)) and math.isfinite(self.radius)
                                                 and self.radius > 0):
            raise InputError("radius", f"expected a number > 0 (m), got {self.radius!r}")
        if not isinstance(self.name, str):
            raise InputError("name", f"expected a string, got {self.name!r}")
        try:
            t = np.asarray(self.t, float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError("t", f"expected times in seconds, got {self.t!r}") from None
        try:
            p = np.asarray(self.p, float)
        except (TypeError, ValueError):
            raise InputError("p", f"expected centres [x, y, z] (m), got {self.p!r}") from None
        if len(t) == 0 or not np.isfinite(t).all():
            raise InputError("t", "expected one or more finite times (s)")
        if p.shape != (len(t), 3) or not np.isfinite(p).all():
            raise InputError("p", f"expected finite centres (K, 3) for {len(t)} times, got shape {p.shape}")
        if (np.diff(t) <= 0).any():
            raise InputError("t", "the track's times must increase")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "radius", float(self.radius))

    @classmethod
    def crossing(cls, start, end, speed: float, radius: float, t_start: float = 0.0, name: str = "intruder"):
        """At constant speed (m/s) from start to end (3,) m, leaving start at t_start s."""
        start, end = np.asarray(start, float), np.asarray(end, float)
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise InputError("speed", f"expected a number > 0, got {speed!r}")
        duration = float(np.linalg.norm(end - start)) / speed
        return cls(radius, [t_start, t_start + duration], np.array([start, end]), name)

    def position(self, t) -> np.ndarray:
        """(M, 3) m: the centre at times t (M,) s."""
        t = np.asarray(t, float).reshape(-1)
        return np.column_stack([np.interp(t, self.t, self.p[:, a]) for a in range(3)])

    def velocity(self, t: float) -> np.ndarray:
        """(3,) m/s at time t (0 before and after the track)."""
        if len(self.t) < 2 or t < self.t[0] or t >= self.t[-1]:
            return np.zeros(3)
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        return (self.p[k + 1] - self.p[k]) / (self.t[k + 1] - self.t[k])

    def predicted(self, t_now: float, horizon_s: float) -> "MovingObstacle":
        """What a sensor at t_now predicts: the obstacle from its position there at its velocity
        there, for horizon_s seconds (constant velocity)."""
        p0, v = self.position([t_now])[0], self.velocity(t_now)
        return MovingObstacle(self.radius, [t_now, t_now + horizon_s], np.array([p0, p0 + v * horizon_s]), self.name)

    def to_dict(self) -> dict:
        return {"name": self.name, "radius": self.radius, "t": self.t.tolist(), "p": self.p.tolist()}


class MovingClearance(Bound):
    """The distance (m) from every sample to the surface of each moving obstacle at that
    sample's time >= radius (the vehicle's bounding sphere plus the safety distance).
    time_offset (s): added to the samples' times to get the obstacles' (a replan's own time
    starts at 0 at the splice)."""

    name, unit, upper = "moving_clearance", "m", False
    note = "to each moving obstacle's true position at every sample"

    def __init__(self, obstacles, radius: float, time_offset: float = 0.0):
        self.obstacles = list(obstacles)
        self.limit = float(radius)
        self.time_offset = float(time_offset)

    def values(self, s):
        p, t = s["p"], s["t"]
        best = np.full(len(p), math.inf)
        for ob in self.obstacles:
            d = np.linalg.norm(p - ob.position(t + self.time_offset), axis=1) - ob.radius
            best = np.minimum(best, d)
        return best, t
