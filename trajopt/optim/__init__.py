"""Shaping the curve: minimum snap in closed form and as the corridor QP (:mod:`.minsnap`),
the CasADi/IPOPT stage for curvature and the exact climb angle (:mod:`.nlp`, casadi loaded
only when it runs), solver results (:mod:`.result`) and :func:`optimize`, which chains them
with the retiming."""

from .optimize import METHODS, optimize
from .result import SolverResult, SolveStatus

__all__ = ["optimize", "METHODS", "SolverResult", "SolveStatus"]
