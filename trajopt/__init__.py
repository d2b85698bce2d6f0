"""trajopt: payload-aware trajectory planning for cargo drones.

Light at import: the worlds and metrics load numpy only; solvers load where they are used
(``optimize`` and ``Trajectory`` are imported on first access).
"""

import logging

from constraints import Limits

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"
__all__ = ["Limits", "optimize", "plan_route", "InfeasibleError", "Trajectory", "__version__"]

_LAZY = {"optimize": ".optimizer", "InfeasibleError": ".optimizer", "Trajectory": ".trajectory", "plan_route": ".route"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'trajopt' has no attribute {name!r}")
