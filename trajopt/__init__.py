"""trajopt: payload-aware trajectory planning for cargo drones.

Light at import: numpy and ``constraints`` only; the optimiser (scipy), the retiming and the
mission load on first access of ``optimize``, ``plan_route``, ``plan_mission`` or
``Trajectory``, and the solvers (casadi, cvxpy, toppra, numba kernels) where they run.
"""

import importlib
import logging

from constraints import InfeasibleError, InputError, Limits, NoPathError, TrajoptError, UnreachablePointError

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.2.0"
__all__ = ["Limits", "optimize", "plan_route", "plan_mission", "Trajectory", "TrajoptError", "InputError",
           "InfeasibleError", "NoPathError", "UnreachablePointError", "__version__"]

# name -> the module that defines it (imported on first access: keeps ``import trajopt`` light)
_LAZY = {"optimize": ".optimizer", "Trajectory": ".trajectory", "plan_route": ".route",
         "plan_mission": ".mission"}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'trajopt' has no attribute {name!r}")
