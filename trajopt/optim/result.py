"""What a solver run returns: its status as an enum, with the solver's own words beside it
(as qpsolvers' ``Solution`` and toppra's return codes do)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["SolveStatus", "SolverResult"]


class SolveStatus(str, Enum):
    SOLVED = "solved"
    ALMOST_SOLVED = "almost_solved"  # stalled short of its tolerances, the point checked to 1e-6
    NOT_SOLVED = "not_solved"  # the solver ran and returned no usable point
    FAILED = "failed"  # the solver raised

    @property
    def ok(self) -> bool:
        return self in (SolveStatus.SOLVED, SolveStatus.ALMOST_SOLVED)


@dataclass
class SolverResult:
    """status; solver: the backend ("clarabel", "ipopt"); time_s: wall time; x: the solution
    vector (None unless ok); detail: the solver's own message; iterations, when it says."""

    status: SolveStatus
    solver: str
    time_s: float
    x: np.ndarray | None = None
    detail: str = ""
    iterations: int | None = None

    @property
    def ok(self) -> bool:
        return self.status.ok

    def __str__(self) -> str:
        return f"{self.solver}: {self.status.value}" + (f" ({self.detail})" if self.detail else "")
