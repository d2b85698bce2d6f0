"""The smooth time map: the curve is kept, the result is continuous up to jerk, and on a straight
line it comes close to the closed-form time optimum."""

import math

import numpy as np
import pytest

from constraints import Limits, check, from_limits
from trajopt.optim.minsnap import allocate_times, closed_form
from trajopt.timing.stretch import required_stretch
from trajopt.timing.time_map import time_map
from trajopt.trajectory import falling_factorial

LIM = Limits(h_min=0.0, h_max=50.0)


def _base(w):
    w = np.asarray(w, float)
    return closed_form(w, allocate_times(w, LIM.v_max, LIM.a_max) * 1.5)


def _jumps(tr, order):
    c, T = tr.coeffs, tr.durations
    k = np.arange(order, 8)
    f = np.array([falling_factorial(j, order) for j in k])
    left = (c[:-1, :, order:] * f).sum(axis=2) / T[:-1, None] ** order
    right = c[1:, :, order] * math.factorial(order) / T[1:, None] ** order
    return np.abs(left - right).max() / max(1.0, np.abs(left).max())


def test_straight_line_is_close_to_the_trapezoid_optimum():
    base = _base([[0, 0, 5], [100, 0, 5]])
    r = time_map(base, LIM)
    tr = r.trajectory
    alpha = required_stretch(tr.sample(0.01), LIM)
    optimum = 100 / LIM.v_max + LIM.v_max / LIM.a_max  # rest to rest, no jerk bound: 22 s
    assert optimum <= tr.duration * alpha <= 1.15 * optimum
    assert alpha <= 1.02  # the caps and passes already hold the bounds, up to the grid
    assert np.allclose(tr.position([0.0, tr.duration]), [[0, 0, 5], [100, 0, 5]], atol=1e-9)


def test_the_time_optimal_reference_is_the_passes_under_the_caps_alone():
    # the retiming compares the time map with unsmoothed_s to decide whether to re-solve: it
    # must not carry the caps the rounds lowered (a round whose worst need was 10.5 made it
    # 86 s against 51 s, and the re-solve that flies 35 s was skipped). At the default jerk
    # bound this flight now needs no round, at 5 m/s^3 it takes lowering rounds
    lim = Limits(h_min=0.0, h_max=50.0, jerk_max=5.0)
    base = _base([[0.65, 9.61, 14.22], [-2.31, 21.13, 14.91], [24.09, 32.26, 19.0], [7.92, 29.38, 17.41],
                  [30.5, 39.24, 16.04]])
    first, r = time_map(base, lim, rounds=0), time_map(base, lim)
    assert r.rounds > first.rounds  # a round with lowered caps was kept
    assert r.unsmoothed_s == first.unsmoothed_s


def test_from_rest_the_first_build_holds_the_acceleration_at_the_ramps_corner():
    """The jerk ramp from rest hands over to constant acceleration with a jerk step, which a
    C^3 piece of piece_s across it overshot by 8 % (a second round on every city flight of the
    mission). Short pieces there and the accelerations' room at margin^2: on a straight line
    the first build needs no stretch, the pieces near each end are a quarter as long, and the
    acceleration within 3 s of either end stays under a_max (dense samples)."""
    from trajopt.timing.time_map import END_PIECE_SHARE

    base = _base([[0, 0, 5], [100, 0, 5]])
    r = time_map(base, LIM)
    tr = r.trajectory
    assert r.rounds == 0 and r.worst_need <= 1.0
    assert tr.durations[0] == pytest.approx(END_PIECE_SHARE, rel=0.05)
    assert tr.durations[-1] == pytest.approx(END_PIECE_SHARE, rel=0.05)
    assert tr.durations.max() > 2 * END_PIECE_SHARE  # long pieces in between
    t = np.concatenate([np.linspace(0, 3, 3001), np.linspace(tr.duration - 3, tr.duration, 3001)])
    acc = np.linalg.norm(tr.evaluate(t, 2), axis=1)
    assert acc.max() <= LIM.a_max


@pytest.mark.parametrize("length, jerk_max", [(0.01, 70.0), (0.01, 10.0), (0.3, 200.0), (2.0, 10.0)])
def test_a_flight_shorter_than_its_short_end_pieces_is_retimed(length, jerk_max):
    """A hop so short that no quarter piece fits in it (or the two ends' short pieces overlap)
    is still retimed: the knots from both ends merge, each piece on its segment."""
    lim = Limits(h_min=0.0, h_max=50.0, jerk_max=jerk_max)
    w = np.array([[0, 0, 5], [length, 0, 5]])
    r = time_map(closed_form(w, allocate_times(w, lim.v_max, lim.a_max)), lim)
    tr = r.trajectory
    assert (tr.durations > 0).all() and tr.knot_map[0] == 0 and tr.knot_map[-1] == tr.n_segments
    assert np.allclose(tr.position([0.0, tr.duration]), w, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_the_curve_is_kept_and_continuous_up_to_jerk(seed):
    rng = np.random.default_rng(seed)
    w = np.c_[np.cumsum(rng.uniform(5, 25, (5, 2)) * rng.choice([-1, 1], (5, 2)), axis=0), rng.uniform(4, 8, 5)]
    base = _base(w)
    r = time_map(base, LIM)
    tr = r.trajectory
    # every point of the retimed trajectory lies on the base curve (dense polyline of it)
    ref = base.position(np.linspace(0, base.duration, 200_001))
    q = tr.position(np.linspace(0, tr.duration, 3000))
    from scipy.spatial import cKDTree

    d, _ = cKDTree(ref).query(q)
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1).max()
    assert d.max() <= 1e-3 + step
    for order in range(4):
        assert _jumps(tr, order) < 1e-6, order
    # the base's knots are knots of the result, in order
    assert np.all(np.diff(r.trajectory.knot_map) >= 1) and r.trajectory.knot_map[-1] == tr.n_segments
    assert np.allclose(tr.position(tr.knots[r.trajectory.knot_map]), base.position(base.knots), atol=1e-9)
    # after the uniform stretch every time-dependent bound holds on dense samples
    alpha = required_stretch(tr.sample(0.01), LIM)
    from trajopt.trajectory import Trajectory

    out = Trajectory(tr.coeffs, tr.durations * alpha)
    rep = check(out.sample(0.005), from_limits(LIM))
    for name in ("speed", "acceleration", "jerk", "lateral_acceleration", "heading_rate"):
        assert rep[name].ok or -rep[name].margin <= 2e-3 * rep[name].limit, rep[name]


def test_corridor_hull_is_checked():
    base = _base([[0, 0, 5], [50, 0, 5], [50, 50, 5]])
    # boxes that hold the base curve's hull by construction (its own control-point bounds)
    cps = base.bernstein(0)
    boxes = np.hstack([cps.min(axis=1) - 1e-6, cps.max(axis=1) + 1e-6])
    r = time_map(base, LIM, corridor=boxes)
    assert r is not None and r.trajectory.corridor.shape == (r.trajectory.n_segments, 6)
    tiny = boxes.copy()
    tiny[:, 3:] = tiny[:, :3] + 1e-3  # no curve fits: nothing is returned
    assert time_map(base, LIM, corridor=tiny) is None


@pytest.mark.parametrize("n", [4, 5, 50, 5000])
def test_the_not_a_knot_spline_is_scipys_interpolant(n):
    from scipy.interpolate import make_interp_spline

    from trajopt.timing.time_map import _not_a_knot_spline

    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.01, 0.03, n))
    y = np.sin(3 * x) + rng.normal(0, 0.01, n)
    t = np.concatenate([x, rng.uniform(x[0], x[-1], 500)])
    ref = make_interp_spline(x, y, k=3)
    for ours, theirs, scale in zip(_not_a_knot_spline(x, y)(t), (ref(t), ref.derivative(1)(t), ref.derivative(2)(t)),
                                   (1.0, 1e2, 1e4)):
        assert np.abs(ours - theirs).max() <= 1e-12 * scale


@pytest.mark.parametrize("n, ramp_m", [(60, 3.0), (3000, 0.5), (3000, 12.5)])
def test_the_smoothing_near_the_ends_is_the_whole_flights_arc_length_average(n, ramp_m):
    # the arc-length average is made only over the stretches near the ends where it is read:
    # the same as averaging the whole flight (the old way, written out here)
    from scipy.ndimage import minimum_filter1d, uniform_filter1d

    from trajopt.timing.time_map import _smooth

    rng = np.random.default_rng(n)
    tau = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.03, n - 1))])
    sp = np.abs(rng.normal(3.0, 1.0, n))
    sp[[0, -1]] = 0.0
    G = rng.uniform(0.5, 2.0, n)
    eps, dt_u, dx, smooth_s = 0.05, 0.01, 0.05, 1.0

    def average(E, m):
        for _ in range(3):
            E = uniform_filter1d(E, size=m, mode="nearest")
        return E

    w = sp**2 + eps**2
    rho = G * w
    F = np.sqrt(G)
    t0 = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(tau) / (F[1:] + F[:-1]))])
    tu = np.arange(0.0, t0[-1] + dt_u, dt_u)
    m = max(1, int(round(smooth_s / 3.0 / dt_u)))
    S_t = np.interp(t0, tu, average(minimum_filter1d(np.interp(tu, t0, rho), size=3 * m, mode="nearest"), m))
    x = np.concatenate([[0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(tau))])
    xu = np.arange(0.0, x[-1] + dx, dx)
    S_x = np.interp(x, xu, average(np.interp(xu, x, rho), max(1, int(round(ramp_m / 3.0 / dx)))))
    d = np.minimum(x, x[-1] - x)
    b = np.clip((d - ramp_m) / ramp_m, 0.0, 1.0)
    b = b * b * (3.0 - 2.0 * b)
    whole = np.minimum((b * S_t + (1.0 - b) * S_x) / w, G)
    assert np.allclose(_smooth(G, tau, sp, smooth_s, ramp_m), whole, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("alpha", [0.93, 0.999, 1.0])
def test_stretched_samples_are_the_stretched_trajectorys_own(alpha):
    # the report after a shrink reads the time map's samples, scaled: they must be what the
    # shrunk trajectory gives at those times, every knot at its own knot time
    from trajopt.timing.stretch import stretched_samples

    tr = _base([[0, 0, 5], [30, 10, 8], [45, 40, 12], [20, 60, 12]])
    s = tr.sample_with_knots(0.02)
    out = tr.retimed(tr.durations * alpha)
    got = stretched_samples(s, alpha, tr.knots, out.knots)
    assert np.all(np.isin(out.knots, got["t"])) and np.all(np.diff(got["t"]) > 0)
    assert np.diff(got["t"]).max() <= 0.02 + 1e-12
    for k, d in zip("pvaj", range(4)):
        want = out.evaluate(got["t"], d)
        assert np.allclose(got[k], want, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(want).max())), k


def test_a_shrunk_time_map_is_reported_on_its_own_samples_as_on_fresh_ones():
    from trajopt.timing.stretch import BETWEEN_SAMPLES, fit_time, report_of, stretch_need

    tr = _base([[0, 0, 5], [40, 0, 5], [40, 40, 12], [80, 40, 12]])
    tm = time_map(tr, LIM)
    s = tm.trajectory.sample_with_knots(0.02)
    worst = float(stretch_need(s, LIM).max())
    assert worst < 1.0  # the map leaves its margin: the stretch shrinks it
    reused = fit_time(tm.trajectory, LIM, None, None, (), 0.02, worst_need=worst, samples=s)
    fresh = fit_time(tm.trajectory, LIM, None, None, (), 0.02, worst_need=worst)
    assert reused[2] == fresh[2] and np.array_equal(reused[0].durations, fresh[0].durations)
    again = report_of(reused[0], LIM, None, None, (), 0.02)[0]
    assert list(reused[1]) == list(again)
    for name, c in again.items():
        assert reused[1][name].ok == c.ok
        assert reused[1][name].worst == pytest.approx(c.worst, rel=BETWEEN_SAMPLES, abs=1e-9), name


def _caps_by_numpy(k, seg, limits, exempt, slow):
    """The caps as numpy expressions over the grid (the oracle of the compiled pass)."""
    sp, moving, vh = k.speed, k.moving, k.horizontal_speed
    big = 1e6

    def cap(num, den, on):
        ok = on & (den > 1e-12)
        return np.where(ok, np.minimum(num / np.where(ok, den, 1.0), big), big)

    F = np.minimum(np.full(len(sp), big), cap(limits.v_max, sp, moving))
    F = np.minimum(F, np.sqrt(cap(limits.a_lat_max, k.lateral_acceleration, moving)))
    F = np.minimum(F, np.maximum(cap(limits.yaw_rate_max, k.heading_rate, vh > 1e-9), cap(slow, sp, moving)))
    col = np.isin(seg, list(exempt))
    bad = moving & ((k.curvature > limits.kappa_max) | ((k.climb_angle > limits.gamma_max) & ~col))
    F = np.where(bad, np.minimum(F, cap(slow, sp, moving)), F)
    F = np.where(col, np.minimum(F, cap(limits.ascent_speed_max, np.abs(k.v[:, 2]), col)), F)
    return F**2, np.where(col, min(limits.a_max, limits.ascent_accel_max), limits.a_max)


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_caps_are_the_numpy_expressions(seed):
    from constraints import Kinematics
    from trajopt.timing.time_map import _caps

    rng = np.random.default_rng(seed)
    n = 400
    v, a = rng.normal(0.0, 3.0, (n, 3)), rng.normal(0.0, 3.0, (n, 3))
    v[:40] = 0.0  # at rest
    v[40:80, :2] = 0.0  # straight up or down
    v[80:120] *= 1e-10  # barely moving
    a[120:160] = 0.0  # straight and steady
    seg = rng.integers(0, 6, n)
    for exempt in ((), (1, 4)):
        k = Kinematics(v, a)
        G, a_t = _caps(k, seg, LIM, exempt, 0.4)
        G0, a0 = _caps_by_numpy(Kinematics(v, a), seg, LIM, exempt, 0.4)
        assert np.array_equal(G, G0) and np.array_equal(a_t, a0)


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_spread_is_scipys_maximum_filter(seed):
    """The needs' spread (a running maximum, the running minimum of the negated needs) against
    scipy's maximum_filter1d with the nearest end repeated, bit for bit: zeros, ties, windows
    from 1 to longer than the data."""
    from scipy.ndimage import maximum_filter1d

    from trajopt.timing.time_map import _dilate_kernel

    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(1, 300))
        a = np.round(np.abs(rng.normal(0.0, 1.0, n)), 1)  # rounded: equal values side by side
        a[rng.random(n) < 0.3] = 0.0
        for size in (1, 3, 2 * int(rng.integers(1, 40)) + 1, 2 * n + 1):
            got = np.empty(n)
            _dilate_kernel()(a, size, got)
            want = maximum_filter1d(a, size=size, mode="nearest")
            assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), (n, size)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_smoothing_is_numpys_and_scipys(seed):
    """The smoothing's compiled pass (resample, erode, three box filters, read back) against
    np.interp, scipy's minimum_filter1d and uniform_filter1d, bit for bit: on seeded random
    profiles, with repeated grid points, points outside the grid, a NaN and every window
    size from 1 to longer than the data."""
    from scipy.ndimage import minimum_filter1d, uniform_filter1d

    from trajopt.timing.time_map import _average_kernel

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    xs = np.cumsum(rng.exponential(1.0, n))
    xs[rng.integers(1, n)] = xs[rng.integers(0, n)]
    if n > 2 and seed % 2:
        xs[1] = xs[0]  # the first point repeated
    xs = np.sort(xs)  # a repeated point or two
    ys = rng.normal(0.0, 5.0, n)
    u = np.arange(-2.0, xs[-1] + 3.0, float(rng.uniform(0.05, 0.7)))
    at = np.sort(np.concatenate([rng.uniform(u[0] - 1.0, u[-1] + 1.0, 50), u[:3], [u[-1]]]))
    u = np.sort(np.concatenate([u, xs[:3]]))  # grid points on the data's (repeated) points too
    at_nan = np.append(at, np.nan)
    for erode in (0, 1, 2, 7, len(u) + 5):
        for m in (1, 2, 3, 8, len(u) + 3):
            want = np.interp(u, xs, ys)
            if erode:
                want = minimum_filter1d(want, size=erode, mode="nearest")
            for _ in range(3):
                want = uniform_filter1d(want, size=m, mode="nearest")
            want = np.interp(at_nan, u, want)
            got = np.empty(len(at_nan))
            _average_kernel()(u, xs, ys, erode, m, at_nan, got)
            assert np.array_equal(got, want, equal_nan=True), (erode, m)


@pytest.mark.parametrize("seed", range(8))
def test_the_end_knots_keep_away_from_the_knots_as_a_brute_force_search_finds(seed):
    """The short pieces' knots near the rest ends: none within 0.3 h of a knot already there,
    the nearest found either side by a search of the increasing knots; a brute force over every
    pair of an added knot and a knot is the oracle."""
    from trajopt.timing.time_map import _with_end_knots

    rng = np.random.default_rng(seed)
    tb = np.cumsum(rng.exponential(2.0, int(rng.integers(1, 12))))
    tt = np.sort(np.concatenate([tb, rng.uniform(0.0, tb[-1], int(rng.integers(0, 30)))]))
    h, end_s = float(rng.uniform(0.1, 0.6)), (float(rng.uniform(0.0, 3.0)), float(rng.uniform(0.0, 3.0)))
    got_tt, got_parent = _with_end_knots(tt, tb, tb[-1], h, end_s)
    # the brute force
    extra = np.concatenate([np.arange(h, end_s[0] + 1e-9, h), tb[-1] - np.arange(h, end_s[1] + 1e-9, h)])
    extra = extra[(extra > 0.0) & (extra < tb[-1])]
    want = tt
    if len(extra):
        near = np.array([min(abs(e - t) for t in tt) < 0.3 * h for e in extra])
        want = np.sort(np.concatenate([tt, extra[~near]]))
        want = want[np.concatenate([np.diff(want) > 0.3 * h, [True]]) | np.isin(want, tb)]
    assert np.array_equal(got_tt, want)
    assert np.all(np.diff(got_parent) >= 0) and got_parent[-1] == len(tb) - 1


@pytest.mark.parametrize("seed", range(4))
def test_the_grid_is_fine_near_every_knot_and_coarse_only_in_a_long_segments_middle(seed):
    """The time map's grid against its spec on seeded segment lengths (short ones, long
    ones, a long one just under and over the threshold): it holds every knot, rises, steps
    dtau (or less) within LONG_SEGMENT_EDGE_S of every knot, LONG_SEGMENT_STEP dtau (or less)
    only in a long segment's middle, and a short segment's points are the uniform n = max(8,
    ceil(T / dtau)) of before, bit for bit."""
    from trajopt.timing.time_map import LONG_SEGMENT_EDGE_S as E, LONG_SEGMENT_STEP as S, _grid
    from trajopt.trajectory import Trajectory

    rng = np.random.default_rng(seed)
    dtau = 0.02
    limit = 2 * E + 2 * S * dtau
    T = np.concatenate([rng.uniform(0.05, 3.0, 4), rng.uniform(limit, 40.0, 3), [limit - 1e-6, limit + 1e-6]])
    rng.shuffle(T)
    traj = Trajectory(np.zeros((len(T), 3, 8)), T)
    tau, seg = _grid(traj, dtau)
    knots = traj.knots
    assert np.all(np.diff(tau) > 0) and set(knots.tolist()) <= set(tau.tolist())
    assert np.array_equal(seg[:-1], np.searchsorted(knots, tau[:-1], side="right") - 1)
    steps, at = np.diff(tau), seg[:-1]
    start = tau[:-1] - knots[at]
    end = knots[at + 1] - tau[1:]
    near = (start < E - 1e-9) | (end < E - 1e-9)
    assert steps[near].max() <= dtau * (1 + 1e-9)
    assert steps.max() <= S * dtau * (1 + 1e-9)
    coarse = steps > dtau * (1 + 1e-9)
    assert np.all(T[at[coarse]] > limit)
    for i in np.flatnonzero(T <= limit):  # short: the uniform points, bit for bit
        n = max(8, int(np.ceil(T[i] / dtau)))
        assert np.array_equal(tau[seg == i][:n], knots[i] + np.arange(n) / n * T[i])
