"""Timing a fixed curve. :func:`retime` tries, in order of preference, the smooth time map
(:mod:`.time_map`), then the re-solve candidates (:mod:`.resolve`), then the curve uniformly
retimed; every candidate is finally fitted by the uniform stretch (:mod:`.stretch`) and
measured against the toppra reference (:mod:`.toppra_reference`)."""

from .retime import Candidate, retime
from .time_map import TimeMapResult, time_map
from .toppra_reference import ToppraProfile, toppra_profile

__all__ = ["retime", "Candidate", "time_map", "TimeMapResult", "toppra_profile", "ToppraProfile"]
