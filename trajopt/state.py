"""The motion state a trajectory starts (or ends) in: velocity, acceleration and jerk.

A flight from rest has the zero state. Replanning starts from the state the vehicle is in
(or will be in after the planning latency) on the trajectory being flown: the new trajectory
takes it as its start, so the splice is continuous in position, velocity, acceleration and jerk
(:meth:`MotionState.of`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from constraints.errors import InputError

__all__ = ["MotionState", "REST"]


def _vector(value, name) -> np.ndarray:
    try:
        v = np.zeros(3) if value is None else np.asarray(value, float)
    except (TypeError, ValueError):
        raise InputError(name, f"expected a finite [x, y, z], got {value!r}") from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(name, f"expected a finite [x, y, z], got {np.asarray(value).tolist()!r}")
    return v


@dataclass(frozen=True)
class MotionState:
    """v (3,) m/s, a (3,) m/s^2, j (3,) m/s^3 at one end of a trajectory (the position is the
    waypoint there)."""

    v: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a: np.ndarray = field(default_factory=lambda: np.zeros(3))
    j: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        for name in ("v", "a", "j"):
            object.__setattr__(self, name, _vector(getattr(self, name), name))

    @property
    def at_rest(self) -> bool:
        """True when velocity, acceleration and jerk are all zero."""
        return not (self.v.any() or self.a.any() or self.j.any())

    @classmethod
    def of(cls, traj, t: float) -> "MotionState":
        """The state of a trajectory at time t (s): what a replan from there must start with."""
        v, a, j = (traj.evaluate([t], d)[0] for d in (1, 2, 3))
        return cls(v, a, j)

    @classmethod
    def coerce(cls, value, name: str) -> "MotionState":
        """A MotionState from None (rest), a MotionState, or a dict with ``v``, ``a``, ``j``
        (each optional); InputError naming ``name`` otherwise."""
        if value is None:
            return REST
        if isinstance(value, MotionState):
            return value
        if isinstance(value, dict):
            unknown = set(value) - {"v", "a", "j"}
            if unknown:
                raise InputError(name, f"unknown keys {sorted(unknown)} (valid: v, a, j)")
            try:
                return cls(value.get("v"), value.get("a"), value.get("j"))
            except InputError as e:
                raise e.prefixed(name) from None
        raise InputError(name, f"expected a MotionState or a dict of v, a, j, got {type(value).__name__}")

    def to_dict(self) -> dict:
        return {"v": self.v.tolist(), "a": self.a.tolist(), "j": self.j.tolist()}


#: at rest
REST = MotionState()
