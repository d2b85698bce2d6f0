"""B-splines through or near points (paper Eq. 34-38), with scipy.interpolate.

The curve is parametrised by normalised chord length u in [0, 1]. ``interpolate`` passes a
cubic (degree k) spline through every point; ``smooth`` fits a smoothing spline and, given a
curvature bound, raises the smoothing until the curvature kappa = |r' x r''| / |r'|^3 (Eq. 38)
holds on dense samples. These serve noisy points (the paper's GPS-denied test) and the
comparisons; the flown trajectory comes from the min-snap stage, which also times it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from constraints import InfeasibleError, InputError, Kinematics

__all__ = ["SplinePath", "interpolate", "smooth"]


@dataclass
class SplinePath:
    """A parametric spline r(u), u in [0, 1] (chord-length parametrisation of the points it was
    made from); ``spline`` is a scipy ``BSpline`` with 3-D values."""

    spline: object
    smoothing: float = 0.0

    def __call__(self, u, derivative: int = 0) -> np.ndarray:
        """r^(derivative)(u), (M, 3) for u (M,)."""
        return np.atleast_2d(self.spline(np.clip(np.asarray(u, float), 0.0, 1.0), nu=derivative))

    def curvature(self, u) -> np.ndarray:
        """kappa(u) = |r' x r''| / |r'|^3 (Eq. 38), 1/m, (M,)."""
        return Kinematics(self(u, 1), self(u, 2)).curvature

    def sample(self, n: int = 1000) -> np.ndarray:
        """n points (n, 3) evenly spaced in u."""
        return self(np.linspace(0.0, 1.0, n))

    def length(self, n: int = 2000) -> float:
        p = self.sample(n)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _points(points, k):
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError("points", f"expected (M, 3) points [x, y, z], got an array of shape {p.shape}")
    if not np.isfinite(p).all():
        raise InputError("points", "coordinates must be finite")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12])
    p = p[keep]
    if len(p) < k + 1:
        raise InputError("points", f"a degree-{k} spline needs at least {k + 1} distinct points, got {len(p)}")
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return p, u / u[-1]


def interpolate(points, k: int = 3) -> SplinePath:
    """The degree-k spline through every point (Eq. 34-37), not-a-knot end conditions."""
    from scipy.interpolate import make_interp_spline

    p, u = _points(points, k)
    return SplinePath(make_interp_spline(u, p, k=k, axis=0))


def smooth(points, smoothing: float | None = None, kappa_max: float | None = None, k: int = 3,
           n_check: int = 2000) -> SplinePath:
    """A smoothing spline near the points.

    smoothing: scipy's s, the allowed sum of squared residuals (m^2); default M * sigma^2
    with sigma estimated from the points' second differences. kappa_max: 1/m, when given the
    smoothing is raised (doubling, then bisection) until the curvature on n_check samples
    is at most kappa_max; ValueError if even a nearly straight fit cannot meet it.
    """
    from scipy.interpolate import BSpline, splprep

    p, u = _points(points, k)
    if smoothing is None:
        # white noise of variance sigma^2 gives second differences of variance 6 sigma^2
        dd = np.diff(p, 2, axis=0)
        sigma2 = float((dd**2).sum(axis=1).mean() / 6.0) if len(dd) else 0.0
        smoothing = len(p) * sigma2

    def fit(s):
        (t, c, deg), _ = splprep(p.T, u=u, k=k, s=s)  # FITPACK, available in every scipy we support
        return SplinePath(BSpline(t, np.asarray(c).T, deg), s)

    path = fit(smoothing)
    if kappa_max is None:
        return path
    uu = np.linspace(0.0, 1.0, n_check)

    def worst(pth):
        return float(pth.curvature(uu).max())

    if worst(path) <= kappa_max:
        return path
    lo, hi = smoothing, max(smoothing, 1.0)
    while True:
        hi *= 2.0
        cand = fit(hi)
        if worst(cand) <= kappa_max:
            break
        if hi > 1e12 * max(1.0, len(p)):
            raise InfeasibleError(f"kappa_max: no smoothing brings the curvature down to {kappa_max:g} 1/m",
                                  failed=["curvature"])
        lo = hi
    best = cand
    for _ in range(30):  # bisection on s: the least smoothing that meets the bound
        mid = 0.5 * (lo + hi)
        cand = fit(mid)
        if worst(cand) <= kappa_max:
            best, hi = cand, mid
        else:
            lo = mid
        if hi - lo <= 1e-3 * hi:
            break
    return best
