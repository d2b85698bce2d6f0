"""Trajectory and minimum snap: the closed form against an analytic optimum, the QP (qpsolvers)
and cvxpy; continuity; Bernstein bounds; the corridor, band and climb inequalities on dense
samples."""

import math

import numpy as np
import pytest
import scipy.sparse as sp

from constraints import ClimbAngle, CorridorContainment, check
from trajopt.optim.minsnap import allocate_times, closed_form, snap_cost, trapezoid_time
from trajopt.optim.qp import qp, qp_cvxpy
from trajopt.optim.minsnap import NC
from trajopt.trajectory import Trajectory, falling_factorial


def _walk(seed, n):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(0, 6, (n + 1, 3)), axis=0)


def test_one_segment_rest_to_rest_is_the_degree_7_smoothstep():
    """The analytic min-snap between two rest states: p0 + (p1 - p0)(35 s^4 - 84 s^5 + 70 s^6 - 20 s^7)."""
    w = np.array([[1.0, 2.0, 3.0], [11.0, -4.0, 5.0]])
    tr = closed_form(w, [7.0])
    s = np.linspace(0, 1, 101)
    ref = w[0] + (w[1] - w[0]) * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)[:, None]
    assert np.allclose(tr.position(7.0 * s), ref, atol=1e-10)


@pytest.mark.parametrize("seed", range(8))
def test_closed_form_equals_the_qp_and_cvxpy(seed):
    n = [1, 2, 3, 5, 8, 12, 20, 30][seed]
    w = _walk(seed, n)
    rng = np.random.default_rng(seed)
    T = allocate_times(w, 5.0, 2.5) * rng.uniform(0.4, 2.5, n)  # uneven durations on purpose
    cf = closed_form(w, T)
    q, res = qp(w, T)
    cv = qp_cvxpy(w, T)
    assert res.status == "solved"
    t = np.linspace(0, cf.duration, 2000)
    scale = max(1.0, np.abs(w).max())
    assert np.abs(cf.position(t) - q.position(t)).max() <= 1e-6 * scale
    assert np.abs(cf.position(t) - cv.position(t)).max() <= 1e-6 * scale
    assert snap_cost(cf) <= snap_cost(q) * (1 + 1e-6) + 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_passes_the_waypoints_at_rest_and_is_smooth_to_the_6th_derivative(seed):
    w = _walk(seed, 2 + 3 * seed)
    T = allocate_times(w, 5.0, 2.5)
    tr = closed_form(w, T)
    assert np.allclose(tr.position(tr.knots), w, atol=1e-8)
    for d in (1, 2, 3):
        assert np.allclose(tr.evaluate([0.0, tr.duration], d), 0.0, atol=1e-8)
    for i in range(1, tr.n_segments):  # left and right limits at each interior knot
        left = Trajectory(tr.coeffs[i - 1:i], tr.durations[i - 1:i])
        right = Trajectory(tr.coeffs[i:i + 1], tr.durations[i:i + 1])
        for d in range(7):
            a, b = left.evaluate([left.duration], d)[0], right.evaluate([0.0], d)[0]
            assert np.allclose(a, b, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(a).max())), (i, d)


def test_boundary_velocity_and_acceleration_are_met():
    w = _walk(3, 4)
    tr = closed_form(w, allocate_times(w, 5, 2.5), v0=[1, 0, 0], a0=[0, 0.5, 0], vT=[0, -1, 0.2], aT=[0.1, 0, 0])
    assert np.allclose(tr.velocity([0.0])[0], [1, 0, 0]) and np.allclose(tr.acceleration([0.0])[0], [0, 0.5, 0])
    assert np.allclose(tr.velocity([tr.duration])[0], [0, -1, 0.2]) and np.allclose(tr.acceleration([tr.duration])[0], [0.1, 0, 0])


def test_sample_first_at_zero_last_at_the_end():
    tr = closed_form(_walk(1, 3), [2.0, 3.0, 1.234])
    s = tr.sample(0.5)
    assert s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(tr.duration) and np.all(np.diff(s["t"]) > 0)
    assert np.all(np.diff(s["t"])[:-1] == pytest.approx(0.5))
    assert s["p"].shape == s["v"].shape == s["a"].shape == s["j"].shape == (len(s["t"]), 3)
    with pytest.raises(ValueError, match="dt"):
        tr.sample(0)


def test_bernstein_points_bound_the_curve_and_its_velocity():
    tr = closed_form(_walk(5, 6), allocate_times(_walk(5, 6), 5, 2.5))
    for d in (0, 1):
        cps = tr.bernstein(d)
        for i in range(tr.n_segments):
            t = tr.knots[i] + np.linspace(0, 1, 300) * tr.durations[i]
            x = tr.evaluate(t, d)
            assert (x >= cps[i].min(axis=0) - 1e-9).all() and (x <= cps[i].max(axis=0) + 1e-9).all()
        # the end control points are the curve's values
        assert np.allclose(cps[:, 0], tr.evaluate(tr.knots[:-1], d), atol=1e-9)


def test_length_of_a_straight_move():
    tr = closed_form(np.array([[0.0, 0, 0], [3.0, 4.0, 0]]), [4.0])
    assert tr.length() == pytest.approx(5.0, rel=1e-10)


def test_trapezoid_time():
    assert trapezoid_time(100.0, 5.0, 2.5) == pytest.approx(100 / 5 + 5 / 2.5)
    assert trapezoid_time(4.0, 5.0, 2.5) == pytest.approx(2 * math.sqrt(4 / 2.5))


def _zigzag():
    w = np.array([[0, 0, 2], [10, 0, 2], [10, 10, 2], [20, 10, 2], [20, 20, 2.0]])
    boxes = []
    for a, b in zip(w[:-1], w[1:]):
        lo, hi = np.minimum(a, b) - 0.6, np.maximum(a, b) + 0.6
        boxes.append([*lo, *hi])
    return w, np.array(boxes)


def test_corridor_qp_stays_inside_where_the_closed_form_does_not():
    w, boxes = _zigzag()
    T = allocate_times(w, 5, 2.5)
    cf = closed_form(w, T)
    s_cf = cf.sample(0.01)
    assert not check(s_cf, [CorridorContainment(boxes, cf.knots)]).ok  # min snap overshoots the turns
    tr, res = qp(w, T, boxes=boxes)
    assert res.status == "solved"
    rep = check(tr.sample(0.01), [CorridorContainment(boxes, tr.knots)])
    assert rep.ok, rep
    assert np.allclose(tr.position(tr.knots), w, atol=1e-5)


def test_qp_altitude_band_and_climb_bound_hold_on_dense_samples():
    w = np.array([[0, 0, 1.0], [20, 0, 1.0], [50, 0, 9.0], [70, 0, 9.0]])  # climbs at 14.9 deg on average
    T = allocate_times(w, 5, 2.5)
    cf = closed_form(w, T)
    gamma = math.radians(25)
    assert not check(cf.sample(0.01), [ClimbAngle(gamma, v_min=0.01)]).ok  # it climbs steeper in between
    tr, res = qp(w, T, z_band=(0.8, 9.2), tan_gamma=math.tan(gamma))
    assert res.status == "solved"
    s = tr.sample(0.01)
    assert check(s, [ClimbAngle(gamma, v_min=0.01)]).ok
    assert s["p"][:, 2].min() >= 0.8 - 1e-6 and s["p"][:, 2].max() <= 9.2 + 1e-6
    same = qp_cvxpy(w, T, z_band=(0.8, 9.2), tan_gamma=math.tan(gamma))
    assert np.abs(same.position(s["t"]) - s["p"]).max() < 1e-4


def test_an_impossible_corridor_is_a_status_not_a_crash():
    w, boxes = _zigzag()
    boxes = boxes.copy()
    boxes[1, :3] += 20  # box 1 no longer contains its waypoints
    boxes[1, 3:] += 20
    tr, res = qp(w, allocate_times(w, 5, 2.5), boxes=boxes)
    assert tr is None and res.status != "solved"


def _corridor_walk(seed, n):
    """n + 1 waypoints of a horizontal random walk with 1.5 m boxes around each segment, and
    the climb bound (the benchmark's corridor QP, seeded)."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.uniform(-1.2, 1.2, n))
    xy = np.vstack([[0.0, 0.0], np.cumsum(8.0 * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
    w = np.c_[xy, 2.0 + np.r_[0.0, np.cumsum(rng.uniform(-0.8, 0.8, n))]]
    boxes = np.hstack([np.minimum(w[:-1], w[1:]) - 1.5, np.maximum(w[:-1], w[1:]) + 1.5])
    return w, boxes


@pytest.mark.parametrize("seed", range(6))
def test_the_default_backend_and_clarabel_find_the_same_optimum(seed):
    """PIQP's multistage factorisation against Clarabel's general LDL on the same corridor QPs
    (knots free or at their waypoints, uneven durations): the same snap cost to 1e-7 and both
    inside the corridor on dense samples; with the knots at their waypoints the same curve to
    1 mm. (With free knots the cost is flat along some moves of the knots: on seed 3 the two
    default runs differ by 0.41 m at the same cost to 4e-10; at 1e-12 tolerances both
    backends give one curve, 0.05 m from PIQP's default run.)"""
    pytest.importorskip("piqp")
    n = [3, 8, 15, 30, 50, 80][seed]
    w, boxes = _corridor_walk(seed, n)
    T = allocate_times(w, 5.0, 2.5) * np.random.default_rng(seed).uniform(0.6, 1.8, n)
    fixed = seed % 2 == 0
    kw = dict(boxes=boxes, z_band=(-20.0, 30.0), tan_gamma=math.tan(math.radians(25)), pass_waypoints=fixed)
    ours, res = qp(w, T, **kw)
    ref, ref_res = qp(w, T, solver="clarabel", **kw)
    assert res.solver == "piqp" and res.status == "solved", res
    assert ref_res.status == "solved", ref_res
    assert abs(snap_cost(ours) - snap_cost(ref)) <= 1e-7 * snap_cost(ref)
    if fixed:
        t = np.linspace(0, ref.duration, 4000)
        assert np.abs(ours.position(t) - ref.position(t)).max() < 1e-3
    assert check(ours.sample(0.01), [CorridorContainment(boxes, ours.knots)]).ok


@pytest.mark.parametrize("fixed", [False, True])
def test_the_climb_rows_set_aside_give_the_whole_qps_optimum_or_the_whole_qp_is_solved(monkeypatch, caplog, fixed):
    """PIQP solves the QP without the rows that couple the axes (the climb rows), its
    variables axis by axis (``_solve_apart``), and keeps that optimum only where it meets the
    rows set aside: then it is the whole QP's (the same snap cost as Clarabel on the whole QP
    to 1e-7, the climb bound held on dense samples); where it does not, the whole QP is
    solved. Every QP tries the relaxation here, on chords that climb at up to 0.2 or 0.95 of
    the bound, so both happen."""
    import logging

    import trajopt.optim.qp as Q

    pytest.importorskip("piqp")
    monkeypatch.setattr(Q, "GENTLE_CLIMB_SHARE", 10.0)
    gamma = math.radians(25)
    broke = []
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        n = int(rng.integers(3, 12))
        heading = np.cumsum(rng.uniform(-1.5, 1.5, n))
        xy = np.vstack([[0.0, 0.0], np.cumsum(8.0 * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
        share = 0.95 if seed % 2 else 0.2  # of the bound, the steepest a chord climbs
        w = np.c_[xy, np.r_[0.0, np.cumsum(rng.uniform(-share, share, n) * 8.0 * math.tan(gamma))]]
        boxes = np.hstack([np.minimum(w[:-1], w[1:]) - 1.5, np.maximum(w[:-1], w[1:]) + 1.5])
        T = allocate_times(w, 5.0, 2.5)
        kw = dict(boxes=boxes, tan_gamma=math.tan(gamma), pass_waypoints=fixed)
        caplog.clear()
        with caplog.at_level(logging.DEBUG, logger="trajopt.optim.qp"):
            ours, res = qp(w, T, **kw)
        broke.append("do not hold" in caplog.text)
        assert broke[-1] != ("meets them" in caplog.text), caplog.text  # kept, or the whole QP solved
        ref, ref_res = qp(w, T, solver="clarabel", **kw)
        assert res.status == "solved" and ref_res.status == "solved", (res, ref_res)
        assert abs(snap_cost(ours) - snap_cost(ref)) <= 1e-7 * snap_cost(ref)
        assert check(ours.sample(0.01), [ClimbAngle(gamma, v_min=0.01)]).ok
    assert any(broke) and not all(broke), broke


def test_a_relaxation_that_fails_leaves_the_whole_qp_to_its_backend(monkeypatch):
    """Where the QP without the climb rows cannot be made or solved, PIQP still gets the
    whole QP (named, so no other backend may take it); without the multistage setting the
    relaxation is not tried at all."""
    import trajopt.optim.qp as Q

    pytest.importorskip("piqp")
    w, boxes = _corridor_walk(2, 6)
    T = allocate_times(w, 5.0, 2.5)
    kw = dict(boxes=boxes, tan_gamma=math.tan(math.radians(25)), pass_waypoints=False)
    ref, _ = qp(w, T, **kw)

    def broken(self):
        raise RuntimeError("no relaxation")

    monkeypatch.setattr(Q._Forms, "axes_apart", broken)
    forms = Q._Forms(*Q._qp_parts(w, T, **kw))
    assert forms.apart
    x, status, detail = Q._solve(forms, "piqp", Q.FAST_OPTIONS["piqp"])  # the multistage attempt itself
    assert status == "solved", detail
    ours = Q.to_trajectory(x, T, w, ref.method)
    assert abs(snap_cost(ours) - snap_cost(ref)) <= 1e-7 * snap_cost(ref)
    ours, res = qp(w, T, solver="piqp", solver_options={"kkt_solver": "sparse_ldlt"}, **kw)
    assert res.status == "solved", res
    assert not Q._by_stages("piqp", Q._piqp_options({"kkt_solver": "sparse_ldlt"}))
    assert Q._by_stages("piqp", Q._piqp_options(Q.FAST_OPTIONS["piqp"])) and not Q._by_stages("clarabel", {})


def test_the_qp_axis_by_axis_is_the_qp_with_its_variables_reordered():
    """The relaxed QP of ``_Forms.axes_apart`` is the QP's P, q, A and the rows that touch one
    axis, each variable moved to its place in the order (axis, piece, coefficient): against
    scipy's permutation of the same matrices."""
    import trajopt.optim.qp as Q

    w, boxes = _corridor_walk(4, 9)
    N = len(w) - 1
    T = allocate_times(w, 5.0, 2.5)
    parts = list(Q._qp_parts(w, T, boxes=boxes, tan_gamma=math.tan(math.radians(25)), pass_waypoints=False))
    parts[1] = np.random.default_rng(4).normal(size=len(parts[1]))  # a linear term that shows its order
    forms = Q._Forms(*parts)
    whole = forms.two_sided()
    apart, new, (R, lo, hi, own) = forms.axes_apart()
    old = np.argsort(new)
    n = len(whole.q)
    for i, a, k in ((0, 0, 0), (3, 1, 5), (N - 1, 2, NC - 1)):  # (piece, axis, coefficient) -> (axis, piece, coefficient)
        assert new[(i * 3 + a) * NC + k] == (a * N + i) * NC + k
    assert sorted(new.tolist()) == list(range(n))
    for got, want in ((apart.P, whole.P[old][:, old]), (apart.A, whole.A[:, old])):
        assert (abs(got - want)).max() == 0 and got.has_sorted_indices
    np.testing.assert_array_equal(apart.q, whole.q[old])
    axes = (np.arange(n) // NC) % 3
    G = whole.G.tocsr()
    coupled = np.array([len(set(axes[G.indices[G.indptr[i]:G.indptr[i + 1]]].tolist())) > 1 for i in range(G.shape[0])])
    assert coupled.any() and len(R) == coupled.sum()
    assert (abs(apart.G - G[~coupled][:, old])).max() == 0 and apart.G.has_sorted_indices
    x = np.random.default_rng(5).normal(size=n)  # the rows set aside are the whole QP's coupled rows
    np.testing.assert_allclose(np.einsum("rak,rak->r", R, x.reshape(N, 3, NC)[own]), G[coupled] @ x, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(hi, whole.hi[coupled])
    np.testing.assert_array_equal(apart.lo, whole.lo[~coupled])
    np.testing.assert_array_equal(apart.hi, whole.hi[~coupled])


def test_a_default_backend_that_does_not_solve_hands_the_qp_to_the_next(monkeypatch):
    """The default (PIQP) stopping short is not the plan's failure: Clarabel solves it, and
    the result names Clarabel. A backend the caller names is the only one tried."""
    import trajopt.optim.qp as Q

    pytest.importorskip("piqp")
    real, tried = Q._solve, []

    def piqp_stops_short(forms, name, options, named=True):
        tried.append(name)
        if name == "piqp":
            return None, Q.SolveStatus.NOT_SOLVED, "PIQP_MAX_ITER_REACHED"
        return real(forms, name, options, named)

    monkeypatch.setattr(Q, "_solve", piqp_stops_short)
    w, boxes = _corridor_walk(1, 6)
    T = allocate_times(w, 5.0, 2.5)
    tr, res = qp(w, T, boxes=boxes)
    assert tr is not None and res.solver == "clarabel" and res.status == "solved"
    assert tried == ["piqp", "piqp", "clarabel"]  # its fast options, its own defaults, then the next backend
    tried.clear()
    tr, res = qp(w, T, boxes=boxes, solver="piqp")
    assert tr is None and res.solver == "piqp" and tried == ["piqp", "piqp"]


def test_under_a_time_limit_the_qp_goes_to_a_backend_the_limit_can_stop():
    """PIQP takes no time limit of its own (a long solve in C could overrun the caller's):
    under one, the default is the first preferred backend that does (Clarabel)."""
    from constraints import time_limit

    pytest.importorskip("piqp")
    w, boxes = _corridor_walk(2, 6)
    T = allocate_times(w, 5.0, 2.5)
    _, free = qp(w, T, boxes=boxes)
    with time_limit(60.0):
        tr, res = qp(w, T, boxes=boxes)
    assert free.solver == "piqp" and res.solver == "clarabel" and res.status == "solved"


def test_under_a_time_limit_the_callers_options_go_to_the_backend_that_solves(monkeypatch):
    """With PIQP skipped under a time limit, Clarabel is the first backend: it gets the
    caller's options, then its own defaults."""
    import trajopt.optim.qp as Q
    from constraints import time_limit

    pytest.importorskip("piqp")
    with time_limit(60.0):
        tried = Q._attempts("piqp", {"max_iter": 5}, named=False)
    assert tried[0] == ("clarabel", {"iterative_refinement_enable": False, "max_iter": 5})
    assert tried[1] == ("clarabel", {"max_iter": 5})
    assert Q._attempts("piqp", {}, named=False) == [("piqp", {"kkt_solver": "sparse_multistage"}), ("piqp", {}),
                                                     ("clarabel", {"iterative_refinement_enable": False}),
                                                     ("clarabel", {})]


@pytest.mark.parametrize("words, proves", [("Clarabel.rs terminated with status PrimalInfeasible", True),
                                           ("PIQP_PRIMAL_INFEASIBLE", True),
                                           ("Clarabel.rs terminated with status AlmostPrimalInfeasible", False),
                                           ("Clarabel.rs terminated with status DualInfeasible", False),
                                           ("PIQP_DUAL_INFEASIBLE", False), ("PIQP_MAX_ITER_REACHED", False)])
def test_only_a_primal_infeasibility_certificate_ends_the_search(words, proves):
    import trajopt.optim.qp as Q

    assert bool(Q._INFEASIBLE.search(words)) == proves


def test_an_infeasibility_certificate_ends_the_search_for_a_backend():
    """A QP the default backend proves infeasible is not handed to the next one (that would
    double the cost of every coarse split the mission tries before a finer one)."""
    pytest.importorskip("piqp")
    w, boxes = _zigzag()
    boxes = boxes.copy()
    boxes[1, :3] += 20
    boxes[1, 3:] += 20
    tr, res = qp(w, allocate_times(w, 5, 2.5), boxes=boxes, pass_waypoints=False)
    assert tr is None and res.solver == "piqp" and "INFEASIBLE" in res.detail.upper()


def test_path_allocation_is_one_trapezoid_over_the_whole_polyline():
    w = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0], [100, 0, 0]], float)
    T = allocate_times(w, 5.0, 2.5, strategy="path")
    assert T.sum() == pytest.approx(trapezoid_time(100.0, 5.0, 2.5))
    assert T[0] == pytest.approx(2.0 + 1.0)  # 5 m to reach 5 m/s in 2 s, then 5 m at 5 m/s
    with pytest.raises(ValueError, match="strategy"):
        allocate_times(w, 5.0, 2.5, strategy="even")


def test_path_allocation_gives_a_tiny_segment_a_share_of_its_own_time():
    from trajopt.optim.minsnap import PATH_FLOOR

    w = np.array([[0, 0, 0], [100, 0, 0], [100.05, 0, 0], [200, 0, 0]], float)  # a 5 cm segment at cruise speed
    T = allocate_times(w, 5.0, 2.5, strategy="path")
    assert T[1] == pytest.approx(PATH_FLOOR * trapezoid_time(0.05, 5.0, 2.5))  # not 0.05 / 5 = 0.01 s
    assert T[0] == pytest.approx(allocate_times(w[[0, 1, 3]], 5.0, 2.5, strategy="path")[0])  # the rest: the profile's


@pytest.mark.parametrize("seed, fixed", [(0, False), (1, True), (2, [2, 4])])
def test_the_two_sided_rows_bound_the_same_set_as_the_one_sided(seed, fixed):
    """qp_problem (the faces' two-sided rows) and qp_matrices (one side a row) state the same
    QP: every one-sided row is one side of exactly one two-sided row at the same bound, every
    finite side is a one-sided row, and on seeded points both forms measure the same worst
    violation (the boxes' two faces in one row nearly halve the rows)."""
    from trajopt.optim.qp import qp_matrices, qp_problem

    w, boxes = _corridor_walk(seed, 6)
    T = allocate_times(w, 5.0, 2.5)
    kw = dict(boxes=boxes, z_band=(-20.0, 30.0), tan_gamma=math.tan(math.radians(25)), pass_waypoints=fixed)
    P, q, A, b, G, h = qp_matrices(w, T, **kw)
    two = qp_problem(w, T, **kw)
    assert (two.P != P).nnz == 0 and (two.A != A).nnz == 0 and np.array_equal(two.b, b)
    G1, G2 = G.toarray(), two.G.toarray()
    assert len(G2) < 0.7 * len(G1)
    sides = np.zeros((len(G2), 2), int)  # how many one-sided rows gave each side (lo, hi)
    for g, bound in zip(G1, h):
        up = np.flatnonzero(np.all(G2 == g, axis=1))
        down = np.flatnonzero(np.all(G2 == -g, axis=1))
        assert len(up) + len(down) == 1
        if len(up):
            assert two.hi[up[0]] == bound
            sides[up[0], 1] += 1
        else:
            assert two.lo[down[0]] == -bound
            sides[down[0], 0] += 1
    assert np.array_equal(sides > 0, np.isfinite(np.c_[two.lo, two.hi]))
    rng = np.random.default_rng(seed)
    for _ in range(20):
        x = rng.normal(0.0, 5.0, len(q))
        one_worst = (G1 @ x - h).max()
        two_worst = max((G2 @ x - two.hi).max(), (two.lo - G2 @ x).max())
        assert two_worst == pytest.approx(one_worst, abs=1e-9)


def test_piqp_on_the_two_sided_rows_finds_the_optimum_it_finds_on_the_doubled_rows():
    """PIQP's own call with the two-sided rows against PIQP through qpsolvers with each row's
    sides as two rows: the same snap cost to 1e-8 on a 40-piece corridor with free knots."""
    import trajopt.optim.qp as Q

    pytest.importorskip("piqp")
    w, boxes = _corridor_walk(4, 40)
    T = allocate_times(w, 5.0, 2.5)
    forms = Q._Forms(*Q._qp_parts(w, T, boxes=boxes, tan_gamma=math.tan(math.radians(25)), pass_waypoints=False))
    options = Q._piqp_options(Q.FAST_OPTIONS["piqp"])
    x2, s2, _ = Q._solve(forms, "piqp", Q.FAST_OPTIONS["piqp"])
    x1, s1, _ = Q._solve_qpsolvers(*forms.one_sided(), "piqp", options)
    assert s1 == s2 == Q.SolveStatus.SOLVED
    cost = lambda x: 0.5 * x @ (forms.P @ x)  # noqa: E731
    assert cost(x2) == pytest.approx(cost(x1), rel=1e-8)
    P, q, A, b, G, h = forms.one_sided()
    assert np.abs(A @ x2 - b).max() < 1e-6 and (G @ x2 - h).max() < 1e-6


def test_an_unknown_piqp_setting_is_a_status_that_names_it_when_piqp_is_named():
    """Named, PIQP reports a setting it does not have; as the default it leaves it out (as
    qpsolvers did: options written for another backend, such as a time limit, must not cost
    the default its solve), and solves with the rest."""
    import trajopt.optim.qp as Q

    pytest.importorskip("piqp")
    w, boxes = _corridor_walk(1, 4)
    T = allocate_times(w, 5.0, 2.5)
    tr, res = qp(w, T, boxes=boxes, solver="piqp", solver_options={"max_iterz": 3})
    assert tr is None and res.status == Q.SolveStatus.FAILED and "max_iterz" in res.detail
    tr, res = qp(w, T, boxes=boxes, solver_options={"time_limit": 1.0})
    assert tr is not None and res.solver == "piqp" and res.status == Q.SolveStatus.SOLVED
    tr, res = qp(w, T, boxes=boxes, solver_options={"time_limit": 1.0, "max_iter": 2})
    assert res.solver == "clarabel"  # the rest was applied: PIQP stopped at 2 iterations, Clarabel solved


def test_rows_without_a_finite_side_are_left_out():
    """A box unbounded upwards and downwards (inf faces) bounds nothing on that axis: no row
    of it reaches the solver (PIQP warns about such rows), and the QP still solves."""
    from trajopt.optim.qp import qp_problem

    w, boxes = _corridor_walk(2, 5)
    boxes = boxes.copy()
    boxes[:, 2], boxes[:, 5] = -np.inf, np.inf
    two = qp_problem(w, allocate_times(w, 5.0, 2.5), boxes=boxes, pass_waypoints=False)
    assert np.all(np.isfinite(two.lo) | np.isfinite(two.hi))
    # x and y rows of 8 control points a piece, none on z; the start's and the end's own rows are
    # implied by the boundary states
    assert len(two.lo) == 5 * 2 * 8 - 2 * 2
    tr, res = qp(w, allocate_times(w, 5.0, 2.5), boxes=boxes, pass_waypoints=False)
    assert res.status == "solved"


def _equality_rows_by_numpy(w, T, fixed, start, end):
    """The equality rows as numpy built them for all knots and axes at once, block by block
    (the oracle of the compiled pass)."""
    N = len(T)
    nx = N * 3 * NC
    D = [(np.arange(d, NC), np.array([falling_factorial(j, d) for j in range(d, NC)])) for d in range(5)]
    a3 = np.arange(3)
    rows, cols, vals = [], [], []
    for d in range(4):  # the boundary rows: axis a, derivative d -> rows 8 a + 2 d (start), + 1 (end)
        kk, fac = D[d]
        rows += [8 * a3 + 2 * d, np.repeat(8 * a3 + 2 * d + 1, len(kk))]
        cols += [a3 * NC + d, (((N - 1) * 3 + a3) * NC)[:, None] + kk]
        vals += [np.full(3, float(math.factorial(d))), np.tile(fac, 3)]
    b = np.empty(24)
    b[0::2] = np.asarray(start, float)[:4].T.ravel()
    b[1::2] = np.asarray(end, float)[:4].T.ravel()
    if N > 1:
        knots = np.arange(1, N)
        is_fixed = np.zeros(N - 1, bool)
        is_fixed[[i - 1 for i in fixed if 0 < i < N]] = True
        fk, m = knots[is_fixed], N - 1
        mf, mfree = len(fk), m - len(fk)
        per_axis = 2 * mf + mfree + 4 * m
        base = 24 + per_axis * a3[:, None]  # (3, 1): the first knot row of each axis
        left = ((knots - 1)[None, :] * 3 + a3[:, None]) * NC  # (3, m) first column of segment i - 1
        right = (knots[None, :] * 3 + a3[:, None]) * NC
        k = np.arange(NC)
        if mf:
            rows += [np.repeat(base + np.arange(mf), NC, axis=1), base + mf + np.arange(mf)]
            cols += [left[:, is_fixed][:, :, None] + k, right[:, is_fixed]]
            vals += [np.ones(3 * mf * NC), np.ones(3 * mf)]
        if mfree:
            rows += [np.repeat(base + 2 * mf + np.arange(mfree), NC + 1, axis=1)]
            cols += [np.concatenate([left[:, ~is_fixed][:, :, None] + k, right[:, ~is_fixed][:, :, None]], axis=2)]
            vals += [np.tile(np.r_[np.ones(NC), -1.0], 3 * mfree)]
        for d in range(1, 5):
            kk, fac = D[d]
            lf, rf = (T[1:] / T[:-1]) ** (d / 2), (T[:-1] / T[1:]) ** (d / 2)
            rows += [np.repeat(base + 2 * mf + mfree + (d - 1) * m + np.arange(m), len(kk) + 1, axis=1)]
            cols += [np.concatenate([left[:, :, None] + kk, (right + d)[:, :, None]], axis=2)]
            vals += [np.tile(np.hstack([lf[:, None] * fac[None, :], (-math.factorial(d) * rf)[:, None]]).ravel(), 3)]
        rhs = np.zeros((3, per_axis))
        if mf:
            rhs[:, :mf] = rhs[:, mf:2 * mf] = w[fk].T
        b = np.concatenate([b, rhs.ravel()])
    r, c, v = (np.concatenate([np.ravel(x) for x in xs]) for xs in (rows, cols, vals))
    return sp.csc_matrix((v, (r, c)), shape=(len(b), nx)), b


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_equality_rows_are_the_numpy_blocks(seed):
    from trajopt.optim.minsnap import boundary_state
    from trajopt.optim.qp import _equality_rows

    rng = np.random.default_rng(seed)
    N = [1, 2, 3, 7, 20, 41][seed]
    w = rng.normal(0.0, 20.0, (N + 1, 3))
    T = rng.uniform(0.05, 40.0, N)
    fixed = {int(i) for i in rng.choice(np.arange(0, N + 2), size=min(N + 2, 1 + seed), replace=False)}  # ends and outside too
    start = boundary_state([w[0], rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)], T[0], "start")
    end = boundary_state([w[-1], None, rng.normal(size=3), None], T[-1], "end")
    A, b = _equality_rows(w, T, fixed, start, end)
    A0, b0 = _equality_rows_by_numpy(w, T, fixed, start, end)
    assert A.shape == A0.shape and np.array_equal(b, b0)
    assert np.array_equal(A.indptr, A0.indptr) and np.array_equal(A.indices, A0.indices) and np.array_equal(A.data, A0.data)


@pytest.mark.parametrize("n", [1, 2, 17, 111])
def test_the_objectives_block_diagonal_is_the_kronecker_product(n):
    from trajopt.optim.minsnap import snap_gram
    from trajopt.optim.qp import _block_diagonal

    scale = np.random.default_rng(n).uniform(0.01, 100.0, n)
    got = _block_diagonal(scale, snap_gram())
    want = sp.kron(sp.diags(scale), sp.csc_matrix(snap_gram())).tocsc()
    want.eliminate_zeros()
    want.sort_indices()
    assert got.shape == want.shape
    assert np.array_equal(got.indptr, want.indptr) and np.array_equal(got.indices, want.indices)
    assert np.array_equal(got.data, want.data)


@pytest.mark.parametrize("seed", range(8))
def test_the_compiled_csc_is_scipys_from_the_same_entries(seed):
    # duplicates summed, explicit zeros kept, empty columns and rows, entries in any order
    from trajopt.optim.qp import _csc

    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(1, 40)), int(rng.integers(1, 60)))
    m = int(rng.integers(0, 400))
    r, c = rng.integers(0, shape[0], m), rng.integers(0, shape[1], m)
    v = np.where(rng.random(m) < 0.1, 0.0, rng.normal(size=m))
    got = _csc(r, c, v, shape)
    want = sp.csc_matrix((v, (r, c)), shape=shape)
    assert got.shape == want.shape and got.has_sorted_indices
    assert np.array_equal(got.indptr, want.indptr) and np.array_equal(got.indices, want.indices)
    # a duplicate's sum in scipy's order: the same up to rounding where three or more meet
    assert np.allclose(got.data, want.data, rtol=1e-15, atol=1e-15)
    if len(set(zip(r.tolist(), c.tolist()))) == m:
        assert np.array_equal(got.data, want.data)
    # each entry once: bit for bit
    keys = np.unique(r * shape[1] + c, return_index=True)[1]
    once = _csc(r[keys], c[keys], v[keys], shape)
    assert np.array_equal(once.data, sp.csc_matrix((v[keys], (r[keys], c[keys])), shape=shape).data)
    # an entry outside the matrix is refused, as scipy refuses it
    for bad_r, bad_c in ((shape[0], 0), (0, shape[1]), (-1, 0)):
        with pytest.raises(ValueError):
            _csc(np.append(r, bad_r), np.append(c, bad_c), np.append(v, 1.0), shape)


def _not_implied_by_numpy(R, lo, hi, piece, w, known):
    keep = np.ones(len(R), bool)
    at = np.flatnonzero(known[piece] | known[piece + 1])
    if len(at) == 0:
        return keep
    R, lo, hi, piece = R[at], lo[at], hi[at], piece[at]
    nnz = np.count_nonzero(R.reshape(len(R), -1), axis=1)
    c0 = R[:, :, 0]
    first = (nnz == 1) & (np.count_nonzero(c0, axis=1) == 1) & known[piece]
    last = (nnz == NC) & np.any((c0 != 0) & np.all(R == R[:, :, :1], axis=2), axis=1) & known[piece + 1]

    def holds(value):
        return (value <= hi + 1e-12 * np.maximum(1.0, np.abs(hi))) & (value >= lo - 1e-12 * np.maximum(1.0, np.abs(lo)))

    first &= holds(np.einsum("ma,ma->m", c0, w[piece]))
    last &= holds(np.einsum("ma,ma->m", c0, w[piece + 1]))
    keep[at] = ~(first | last)
    return keep


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_implied_rows_are_the_numpy_ones(seed):
    # rows on p(0) alone, on p(1) alone (one axis's weights all equal), dense rows and near
    # misses, against knots fixed or free, with sides that hold, fail, touch or are infinite
    from trajopt.optim.qp import _not_implied

    rng = np.random.default_rng(seed)
    N, m = int(rng.integers(1, 12)), 300
    w = rng.normal(0.0, 30.0, (N + 1, 3))
    known = rng.random(N + 1) < 0.6
    piece = rng.integers(0, N, m)
    R = np.zeros((m, 3, NC))
    kind = rng.integers(0, 5, m)
    axis = rng.integers(0, 3, m)
    weight = rng.choice([1.0, -1.0, 0.5, 2.0], m)
    for i in range(m):
        if kind[i] == 0:
            R[i, axis[i], 0] = weight[i]
        elif kind[i] == 1:
            R[i, axis[i], :] = weight[i]
        elif kind[i] == 2:
            R[i] = rng.normal(size=(3, NC))
        elif kind[i] == 3:  # one weight off
            R[i, axis[i], :] = weight[i]
            R[i, axis[i], int(rng.integers(1, NC))] *= 1.0 + 1e-9
        else:  # two axes at p(0)
            R[i, axis[i], 0] = weight[i]
            R[i, (axis[i] + 1) % 3, 0] = 1.0
    at = np.where(kind == 1, piece + 1, piece)
    value = weight * w[at, axis]
    shift = rng.choice([-1.0, 0.0, 1e-13, 1.0, np.inf], (m, 2))
    lo, hi = value - np.abs(np.minimum(shift[:, 0], 1.0)) * np.sign(rng.normal(size=m)), value + shift[:, 1]
    lo[rng.random(m) < 0.2] = -np.inf
    got = _not_implied(R, lo, hi, piece, w, known)
    assert np.array_equal(got, _not_implied_by_numpy(R, lo, hi, piece, w, known))
    assert 0 < (~got).sum() < m  # both kinds occur
