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
  approximation; and ``qp_interval_rows(piece) -> (R, lo, hi) | None``, the same rows with
  two sides, where they come in pairs (a box's two faces, the altitude band's two ends);
* ``casadi(v, a, v_ref, margin=0.0)`` for the NLP (g <= 0 at collocation points).

``time_power`` says how a bound's worst value scales when every duration is stretched by
alpha with the curve kept: value ~ alpha^-time_power (speed 1, accelerations 2, jerk 3); 0
for a property of the curve alone (curvature, climb angle, corridor). They emit; the solvers
solve.
"""

from __future__ import annotations

from .bound import Bound, Windowed
from .column import AscentAcceleration, AscentSpeed
from .faces import Piece
from .kinematics import JUDGING_SPEED, SharedSamples
from .moving import MovingClearance, MovingObstacle
from .motion import Acceleration, ClimbAngle, Curvature, HeadingRate, Jerk, LateralAcceleration, Speed
from .report import Check, Report
from .space import Altitude, Clearance, CorridorContainment, Range

__all__ = [
    "Bound", "Windowed", "Piece", "Speed", "Acceleration", "Jerk", "LateralAcceleration", "HeadingRate", "Curvature",
    "ClimbAngle", "Altitude", "AscentSpeed", "AscentAcceleration", "CorridorContainment", "Clearance", "Range",
    "MovingObstacle", "MovingClearance", "from_limits", "check", "time_dependent", "merged",
]


def from_limits(limits, boxes=None, corridor=None, knots=None, climb_exempt=(), v_min=JUDGING_SPEED, bands=None,
                moving=(), time_offset: float = 0.0) -> list:
    """The constraint objects a trajectory flown under ``limits`` must meet; obstacle boxes
    add the clearance check, a corridor (with its segment knots) the containment check,
    climb-exempt windows (an ascent column) the vertical speed and acceleration checks there,
    bands (N, 2) with knots an altitude band per segment, moving obstacles
    (:class:`MovingObstacle`) the clearance from each at every sample's time (plus
    time_offset s)."""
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
    if len(moving):
        cons.append(MovingClearance(moving, limits.body_radius + limits.safety_distance, time_offset))
    return cons


def time_dependent(constraints) -> list[str]:
    """Report names of the bounds whose worst value changes under a uniform time stretch."""
    return [c.name for c in constraints if c.time_power]


def check(samples, constraints) -> Report:
    """Run every constraint's check over the samples into one :class:`Report`."""
    rows, shared = [], samples if isinstance(samples, SharedSamples) else SharedSamples(samples)
    for c in constraints:
        rows.extend(c.check(shared))
    return Report(rows)


def merged(reports, offsets, constraints) -> Report:
    """The report of pieces flown one after another (a mission's rest-to-rest flights), from
    each piece's own report (checked on its own dense samples): each check's worst over the
    pieces, its ``at_t`` moved by the piece's start time ``offsets[k]`` s; a bound whose
    ``over_pieces`` is "sum" (the range) adds the pieces' values up. constraints: the objects
    the reports came from (their rule and their order: a check of them all at once would list
    the rows so)."""
    rule = {getattr(c, "name", None): getattr(c, "over_pieces", "worst") for c in constraints}
    order = [n for c in constraints for n in getattr(c, "names", (getattr(c, "name", None),))]
    rows: dict = {}
    for rep, off in zip(reports, offsets):
        for name, c in rep.items():
            at = None if c.at_t is None else c.at_t + off
            prev = rows.get(name)
            if prev is None:
                rows[name] = Check(c.name, c.worst, c.limit, c.upper, c.unit, at, c.note)
            elif rule.get(name) == "sum":
                rows[name] = Check(c.name, prev.worst + c.worst, c.limit, c.upper, c.unit, at, c.note)
            elif (c.worst > prev.worst) if c.upper else (c.worst < prev.worst):
                rows[name] = Check(c.name, c.worst, c.limit, c.upper, c.unit, at, c.note)
    rank = {n: k for k, n in enumerate(order)}
    return Report(sorted(rows.values(), key=lambda c: rank.get(c.name, len(rank))))
