"""The trajectory's evaluation against numpy's polynomial evaluation (the oracle)."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from trajopt.trajectory import HORNER_BLOCK, Trajectory


def _oracle(traj, t, d):
    """The d-th derivative at times t by numpy: each segment's power series in s = (t - t_i) / T_i."""
    knots = traj.knots
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, traj.n_segments - 1)
    s = (t - knots[i]) / traj.durations[i]
    out = np.empty((len(t), 3))
    for m in range(len(t)):
        for a in range(3):
            out[m, a] = P.polyval(s[m], P.polyder(traj.coeffs[i[m], a], d)) / traj.durations[i[m]] ** d
    return out


@pytest.mark.parametrize("seed", range(5))
def test_every_derivative_is_numpys_polynomial(seed):
    """Position to snap at seeded random times (in and out of order, one sample in a segment,
    runs longer than the kernel's block) equal numpy's polyval of the derivative's series."""
    rng = np.random.default_rng(seed)
    n_seg = int(rng.integers(1, 9))
    traj = Trajectory(rng.normal(0.0, 3.0, (n_seg, 3, 8)), rng.uniform(0.2, 4.0, n_seg))
    t = np.concatenate([np.sort(rng.uniform(0.0, traj.duration, 3 * HORNER_BLOCK + 7)),
                        rng.uniform(0.0, traj.duration, 40), traj.knots])
    for derivs in ((0,), (0, 1, 2, 3), (1, 2), (4,), (3, 0), (0, 1, 2, 3, 4)):
        got = traj._evaluate_many(t, derivs)
        for d, g in zip(derivs, got):
            want = _oracle(traj, t, d)
            assert np.allclose(g, want, rtol=1e-11, atol=1e-9 * np.abs(want).max()), (derivs, d)


def test_the_compiled_horner_is_the_per_sample_scheme_bit_for_bit():
    """The blocked kernel against the scheme written sample by sample in Python (each chain
    b_j = b_j x + b_(j-1), top-down, then b_0 = b_0 x + c_k; Python floats, no fused
    multiply-add): the same numbers bit for bit, on unit durations (so the derivatives' scales
    are exact factorials), segments in and out of order, runs longer than a block."""
    from trajopt.trajectory import _horner_kernel

    rng = np.random.default_rng(7)
    coeffs = rng.normal(0.0, 3.0, (5, 3, 8))
    seg = np.concatenate([np.zeros(HORNER_BLOCK + 9, np.int64), rng.integers(0, 5, 60), [4, 4, 1]])
    s = rng.uniform(0.0, 1.0, len(seg))
    fact = [1.0, 1.0, 2.0, 6.0, 24.0]
    for derivs in ((0,), (0, 1, 2, 3), (2, 1), (4, 0)):
        got = _horner_kernel()(coeffs, np.ones(5), seg, s, np.asarray(derivs, np.int64))
        top = max(derivs)
        for m in range(len(s)):
            for a in range(3):
                c, x = coeffs[seg[m], a], float(s[m])
                b = [float(c[7]), 0.0, 0.0, 0.0, 0.0]
                for k in range(6, -1, -1):
                    for j in range(top, 0, -1):
                        b[j] = b[j] * x + b[j - 1]
                    b[0] = b[0] * x + float(c[k])
                for q, d in enumerate(derivs):
                    assert got[q, m, a] == b[d] * fact[d], (derivs, m, a)


@pytest.mark.parametrize("seed", range(5))
def test_reversed_flies_the_curve_backwards(seed):
    """q(t) = p(T - t) against numpy's evaluation of the original (the oracle): positions and
    accelerations equal at mirrored times, velocities and jerks of opposite sign; what is
    recorded per segment or knot mirrored; reversing twice gives the coefficients back."""
    rng = np.random.default_rng(seed)
    n_seg = int(rng.integers(1, 9))
    traj = Trajectory(rng.normal(0.0, 3.0, (n_seg, 3, 8)), rng.uniform(0.2, 40.0, n_seg),
                      waypoints=rng.normal(size=(n_seg + 1, 3)), corridor=rng.normal(size=(n_seg, 6)),
                      knot_map=np.array([0, n_seg // 2, n_seg]), climb_exempt=(0,))
    back = traj.reversed()
    t = np.concatenate([rng.uniform(0.0, traj.duration, 200), traj.knots])
    for d, sign in enumerate((1, -1, 1, -1, 1)):
        want = sign * _oracle(traj, traj.duration - t, d)
        assert np.allclose(back.evaluate(t, d), want, rtol=1e-10, atol=1e-10 * np.abs(want).max()), d
    assert np.allclose(back.knots, traj.duration - traj.knots[::-1], rtol=0, atol=1e-9 * traj.duration)
    assert np.array_equal(back.waypoints, traj.waypoints[::-1]) and np.array_equal(back.corridor, traj.corridor[::-1])
    # waypoint i of the reversed flight is waypoint K - 1 - i of this one, at the mirrored knot
    assert np.allclose(back.knots[back.knot_map], traj.duration - traj.knots[traj.knot_map][::-1], atol=1e-9 * traj.duration)
    assert back.climb_exempt == (n_seg - 1,) and back.report is None
    again = back.reversed()
    assert np.allclose(again.coeffs, traj.coeffs, rtol=0, atol=1e-12 * np.abs(traj.coeffs).max())
    assert np.array_equal(again.durations, traj.durations) and np.array_equal(again.knot_map, traj.knot_map)
