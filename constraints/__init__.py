"""The vocabulary every other package speaks: the limits a payload-carrying UAV must respect
(paper Table 4, section 3.2), the kinematics they are judged by, one object per constraint
that checks a sampled trajectory (and emits its solver faces), the report those checks make,
and the error hierarchy. numpy only (toppra on first use of a toppra face)."""

import logging

from .bounds import (
    Acceleration, Altitude, AscentAcceleration, AscentSpeed, ClimbAngle, Clearance, CorridorContainment, Curvature,
    HeadingRate, Jerk, LateralAcceleration, MovingClearance, MovingObstacle, Range, Speed, check, from_limits, merged,
    time_dependent,
)
from .budget import TimeLimitError, check_time, time_limit
from .errors import InfeasibleError, InputError, InputTypeError, NoPathError, TrajoptError, UnreachablePointError
from .faces import CasadiFace, Checked, Piece, Pieces, QPBatchFace, QPFace, QPIntervalFace, ToppraFace
from .kinematics import JUDGING_SPEED, Kinematics
from .limits import Limits
from .obstacles import Obstacles, Prism
from .report import Check, Report

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "Limits", "Check", "Report", "check", "from_limits", "time_dependent", "Speed", "Acceleration",
    "Jerk", "LateralAcceleration", "HeadingRate", "Curvature", "ClimbAngle", "Altitude", "AscentSpeed",
    "AscentAcceleration", "CorridorContainment", "Clearance", "Range", "Kinematics", "JUDGING_SPEED", "Piece", "Pieces", "QPBatchFace",
    "Checked", "ToppraFace", "QPFace", "QPIntervalFace", "CasadiFace", "TrajoptError", "InputError", "InputTypeError", "InfeasibleError",
    "NoPathError", "UnreachablePointError", "MovingObstacle", "MovingClearance", "Obstacles", "Prism",
    "TimeLimitError", "time_limit", "check_time", "merged",
]
