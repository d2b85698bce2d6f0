"""A bound's toppra face, built from path-derivative functions: the one place that imports
toppra on the constraints side (on first use, not at ``import constraints``)."""

from __future__ import annotations

import numpy as np

__all__ = ["toppra_constraint"]


def toppra_constraint(x_max=None, accel=None, gridded=False):
    """A toppra LinearConstraint from path-derivative functions (toppra imported here only).

    x_max(d1, d2) -> (N,) upper bounds on x = sdot^2; accel(d1, d2) -> (a, b, limit): the
    bound |a u + b x| <= limit on u = sddot and x. gridded: both also take the gridpoints s
    (N,) as a third argument (a bound that holds only on part of the path)."""
    import toppra

    class PathConstraint(toppra.constraint.LinearConstraint):
        def __init__(self):
            super().__init__()
            self.dof = 3
            self.identical = accel is not None

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            d1, d2 = path(gridpoints, 1), path(gridpoints, 2)
            extra = (np.asarray(gridpoints, float),) if gridded else ()
            xbound = None
            if x_max is not None:
                hi = np.minimum(x_max(d1, d2, *extra), 1e12)
                xbound = np.column_stack([np.zeros(len(gridpoints)), hi])
            if accel is None:
                return None, None, None, None, None, None, xbound
            a, b, limit = accel(d1, d2, *extra)
            if np.ndim(limit):  # a bound per gridpoint: scale the rows instead (F and g are shared)
                scale = 1.0 / np.asarray(limit, float)
                a, b, limit = a * scale, b * scale, 1.0
            F = np.array([[1.0], [-1.0]])
            g = np.array([limit, limit])
            return a[:, None], b[:, None], np.zeros((len(gridpoints), 1)), F, g, None, xbound

    return PathConstraint()
