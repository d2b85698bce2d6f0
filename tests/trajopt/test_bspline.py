"""B-splines: interpolation through the points, the curvature of a circle, smoothing noisy
points under a curvature bound (the paper's GPS-denied test, Eq. 34-38)."""

import numpy as np
import pytest

from trajopt.bspline import interpolate, smooth


def _circle(R=20.0, n=60, turns=0.75):
    a = np.linspace(0, 2 * np.pi * turns, n)
    return np.c_[R * np.cos(a), R * np.sin(a), np.full(n, 30.0)]


def test_interpolation_passes_through_the_points():
    p = _circle()
    path = interpolate(p)
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    assert np.allclose(path(u / u[-1]), p, atol=1e-9)


def test_curvature_of_a_circle_is_one_over_r():
    path = interpolate(_circle(R=20.0, n=80))
    k = path.curvature(np.linspace(0.1, 0.9, 200))
    assert np.allclose(k, 1 / 20.0, rtol=1e-3)


def test_smoothing_noisy_points_under_a_curvature_bound():
    rng = np.random.default_rng(0)
    clean = np.c_[np.linspace(0, 750, 150), 60 * np.sin(np.linspace(0, 3, 150)), np.full(150, 40.0)]
    noisy = clean + rng.normal(0, 8.0, clean.shape)  # sigma = 8 m, as in the paper's test
    raw = interpolate(noisy)
    assert raw.curvature(np.linspace(0, 1, 2000)).max() > 0.5  # the noise makes it bend hard
    path = smooth(noisy, kappa_max=0.5)
    assert path.curvature(np.linspace(0, 1, 5000)).max() <= 0.5 * 1.01
    # and it stays near the clean curve: the noise is removed, not the shape
    fit = path(np.linspace(0, 1, 150))
    assert np.sqrt(((fit - clean) ** 2).sum(axis=1).mean()) < 8.0


def test_bad_points_are_named():
    with pytest.raises(ValueError, match="at least 4 distinct points"):
        interpolate([[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(ValueError, match="finite"):
        smooth([[0, 0, 0], [1, 0, 0], [2, np.nan, 0], [3, 0, 0]])
