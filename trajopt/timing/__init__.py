"""Timing a fixed curve. :func:`retime` tries, in order of preference, the smooth time map
(:mod:`.time_map`), then the re-solve candidates (:mod:`.resolve`), then the curve uniformly
retimed; every candidate is finally fitted by the uniform stretch (:mod:`.stretch`). The toppra
reference (:mod:`.toppra_reference`) is measured against on request."""

from .retime import Candidate, retime
from .time_map import TimeMapResult, time_map
from .toppra_reference import ToppraProfile, reference_duration, toppra_profile

__all__ = ["retime", "Candidate", "time_map", "TimeMapResult", "toppra_profile", "ToppraProfile", "reference_duration"]
