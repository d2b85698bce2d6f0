"""The limits a payload-carrying UAV must respect (paper Table 4, section 3.2), one object per
constraint that checks a sampled trajectory, and the report those checks make."""

import logging

from .bounds import (
    Acceleration, Altitude, AscentAcceleration, AscentSpeed, ClimbAngle, Clearance, Corridor, Curvature, HeadingRate, Jerk, LateralAcceleration,
    Range, Speed, check, from_limits,
)
from .limits import Limits
from .report import Check, Report

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "Limits", "Check", "Report", "check", "from_limits", "Speed", "Acceleration", "Jerk", "LateralAcceleration",
    "HeadingRate", "Curvature", "ClimbAngle", "Altitude", "AscentSpeed", "AscentAcceleration", "Corridor", "Clearance",
    "Range",
]
