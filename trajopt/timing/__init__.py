"""Timing a fixed curve: the toppra reference (:mod:`.toppra_reference`), the uniform stretch
(:mod:`.stretch`), the smooth time map (:mod:`.time_map`), the re-solve candidates
(:mod:`.resolve`) and :func:`retime`, which tries them in that order of preference."""

from .retime import Candidate, retime
from .time_map import TimeMapResult, time_map
from .toppra_reference import ToppraProfile, toppra_profile

__all__ = ["retime", "Candidate", "time_map", "TimeMapResult", "toppra_profile", "ToppraProfile"]
