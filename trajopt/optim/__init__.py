"""Shaping the curve: minimum snap in closed form (:mod:`.minsnap`) and as the corridor QP (:mod:`.qp`),
the CasADi/IPOPT stage for curvature and the exact climb angle (:mod:`.nlp`, casadi loaded
only when it runs) and what a solver run returns (:mod:`.result`). :func:`trajopt.optimize`
chains them with the retiming of :mod:`trajopt.timing`."""

from .result import SolverResult, SolveStatus

__all__ = ["SolverResult", "SolveStatus"]
