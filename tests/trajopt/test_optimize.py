"""optimize and retime: every bound on dense samples, acceleration continuous, jerk bounded;
random waypoints give a trajectory whose report holds or an error naming the constraint."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from constraints import Limits, check, from_limits
from trajopt import InfeasibleError, optimize
from trajopt.timing import reference_duration


def _dense_report(traj, limits, dt=0.004, **kw):
    return check(traj.sample(dt), from_limits(limits, knots=traj.knots, **kw))


def _assert_smooth(traj, limits, dt=0.004):
    s = traj.sample(dt)
    step = np.linalg.norm(np.diff(s["a"], axis=0), axis=1)
    dts = np.diff(s["t"])
    # acceleration is continuous: no step larger than jerk_max * dt allows
    assert (step <= limits.jerk_max * dts * 1.05 + 1e-9).all()


def test_free_space_waypoints_retimed_meet_every_bound_on_dense_samples():
    lim = Limits(h_min=0.5, h_max=20.0)
    w = np.array([[0, 0, 2.0], [30, 0, 2.0], [30, 30, 6.0], [0, 40, 6.0]])
    tr = optimize(w, lim, reference=True)
    assert tr.report.ok
    rep = _dense_report(tr, lim)
    assert rep.ok, rep
    _assert_smooth(tr, lim)
    assert np.allclose(tr.position(tr.knots[[0, -1]]), w[[0, -1]])
    # within twice toppra's time-optimal profile along the curve it retimed
    assert tr.duration <= 2.0 * tr.reference_duration_s


def test_warehouse_corridor_trajectory_is_collision_free_and_within_bounds(warehouse_world):
    from search import plan
    from trajopt.corridor import build_corridor

    w = warehouse_world
    lim = Limits()
    grid = w.grid.inflate(lim.inflation_radius)
    path = plan(grid, w.points["start"], w.points["goal"], "hybrid").path
    cor = build_corridor(grid, path, lim.z_band)
    tr = optimize(None, lim, corridor=cor, obstacles=w.boxes)
    rep = _dense_report(tr, lim, boxes=w.boxes, corridor=tr.corridor)
    assert rep.ok, rep
    assert rep["clearance"].worst >= lim.inflation_radius
    _assert_smooth(tr, lim)


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="waypoints"):
        optimize([[0, 0, 1]])
    with pytest.raises(ValueError, match=r"waypoints\[1\]"):
        optimize([[0, 0, 1], [1, float("nan"), 1]])
    with pytest.raises(ValueError, match="method"):
        optimize([[0, 0, 1], [5, 0, 1]], method="magic")
    with pytest.raises(ValueError, match="corridor"):
        optimize([[0, 0, 1], [5, 0, 1]], corridor=np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"climb_exempt\[0\]"):
        optimize([[0, 0, 1], [5, 0, 1]], climb_exempt=[3])
    with pytest.raises(InfeasibleError, match="altitude") as e:
        optimize([[0, 0, 1], [50, 0, 9]], Limits(h_min=0.5, h_max=4.5))  # above the band the limits give
    assert e.value.failed == ["altitude"]


def test_free_space_has_no_altitude_band_unless_the_limits_give_one():
    tr = optimize([[0, 0, 10], [80, 0, 40], [160, 30, 80]])
    assert tr.report.ok and "altitude_min" not in tr.report
    assert np.allclose(tr.position([0.0, tr.duration]), [[0, 0, 10], [160, 30, 80]], atol=1e-9)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 6))
def test_random_waypoints_hold_everywhere_or_name_the_constraint(seed, n):
    rng = np.random.default_rng(seed)
    lim = Limits(h_min=0.5, h_max=30.0)
    w = np.c_[rng.uniform(0, 60, (n, 2)), rng.uniform(1, 9, n)]  # mostly gentle climbs, some too steep
    try:
        tr = optimize(w, lim)
    except InfeasibleError as e:
        assert e.failed and all(isinstance(f, str) for f in e.failed)
        assert all(f in e.reason for f in e.failed)
        return
    rep = _dense_report(tr, lim)
    # the report was made on 0.02 s samples; 0.004 s ones may find a sliver between them, no more
    for c in rep.values():
        assert c.ok or -c.margin <= 2e-3 * max(1.0, abs(c.limit)), c


def test_out_and_back_is_not_stretched_by_a_sample_at_walking_pace(warehouse_world):
    """Review regression: one slow sample with a high heading rate once set the stretch of the
    whole flight (429 s). A sample below the speed threshold is not judged on heading."""
    from trajopt import plan_route

    tr = plan_route(warehouse_world, [[5, 5, 1], [50, 50, 1.5], [5, 5, 1]], Limits())
    assert tr.report.ok and tr.duration < 3.5 * reference_duration(tr, Limits())


def test_a_chord_steeper_than_the_climb_bound_is_named():
    with pytest.raises(InfeasibleError, match=r"climb_angle: waypoints\[0\] -> waypoints\[1\] climbs at 45.0 deg") as e:
        optimize([[0, 0, 1.0], [3, 0, 4.0]], Limits())
    assert e.value.failed == ["climb_angle"]
    tr = optimize([[0, 0, 1.0], [0, 0, 4.0]], Limits(), climb_exempt=[0])  # a vertical ascent, exempt
    assert tr.report.ok


def test_the_pieces_of_a_long_tube_keep_their_stretch_and_the_flight_never_idles():
    # one long straight segment in a wide box (as the corridor of a long city street gives):
    # cut into pieces, each piece keeps its own stretch of the box, so the free knots cannot
    # bunch up and the curve does not idle (walking pace) in the middle of the tube
    from trajopt.corridor import Corridor
    from trajopt.metrics import slow_in_mid_air_s
    from trajopt.optimizer import _Geometry, split_long

    w = np.array([[1000.0, 0.0, 30.0], [0.0, 0.0, 30.0], [0.0, 300.0, 30.0]])  # the first tube runs towards -x
    boxes = np.array([[-10.0, -10.0, 20.0, 1010.0, 10.0, 40.0], [-10.0, -10.0, 20.0, 10.0, 310.0, 40.0]])
    g, dur = split_long(_Geometry(w, boxes, (), np.arange(3)), np.array([200.0, 60.0]), 8.0)
    assert len(g.w) > 30 and np.isclose(dur.sum(), 260.0)
    for i in range(len(g.w) - 1):  # each piece lies in its box, and its box is its own stretch
        b = g.boxes[i]
        for p in (g.w[i], g.w[i + 1]):
            assert np.all(p >= b[:3] - 1e-9) and np.all(p <= b[3:] + 1e-9)
        ax = int(np.argmax(np.abs(g.w[i + 1] - g.w[i])))
        piece = abs(g.w[i + 1, ax] - g.w[i, ax])
        assert b[ax + 3] - b[ax] <= 1.5 * piece + 1e-9  # a quarter piece either side
    # a knot lies in the boxes of both its pieces: neighbouring knots stay half a piece apart
    lo = np.maximum(g.boxes[:-1, 0], g.boxes[1:, 0])
    hi = np.minimum(g.boxes[:-1, 3], g.boxes[1:, 3])
    first = slice(0, int(np.flatnonzero(g.w[1:, 0] <= 1e-9)[0]))  # the knots inside the first tube
    order = np.argsort(lo[first])
    assert np.all(lo[first][order][1:] - hi[first][order][:-1] > 0)  # the knots' ranges do not overlap
    lim = Limits(h_min=10.0, h_max=95.0)
    traj = optimize(None, lim, corridor=Corridor(w, boxes), dt_check=0.05)
    assert traj.report.ok
    s = traj.sample(0.05)
    assert slow_in_mid_air_s(s, 0.05, w[[0, -1]]) == 0.0  # at walking pace only near the two stops
    knots = traj.position(traj.knots)[:, 0]
    first_leg = knots[knots > 10.0]
    assert np.all(np.diff(first_leg) < 0)  # the knots run along the tube in order


def _grow_by_hand(occ, r0, kz_lo, kz_hi, max_cells):
    """The face-by-face growth written out in Python (independent of the compiled one)."""
    r = r0.copy()
    grown = True
    while grown:
        grown = False
        for axis in range(3):
            for side, step in ((0, -1), (1, 1)):
                c = r[axis, side] + step
                lo_b, hi_b = (kz_lo, kz_hi) if axis == 2 else (0, occ.shape[axis] - 1)
                if not lo_b <= c <= hi_b or abs(c - r0[axis, side]) > max_cells:
                    continue
                slab = r.copy()
                slab[axis] = (c, c)
                if not occ[slab[0, 0]:slab[0, 1] + 1, slab[1, 0]:slab[1, 1] + 1, slab[2, 0]:slab[2, 1] + 1].any():
                    r[axis, side] = c
                    grown = True
    return r


def _corridor_by_the_loop(grid, path, z_band, max_growth=10.0):
    """The corridor the way docs/trajectories.md describes it, segment by segment in Python
    (the supercover's cells, the split at the middle, the growth): the oracle of the compiled
    pass. None where a segment is blocked."""
    occ, res = grid.occupied, grid.resolution
    if z_band is None or grid.is_2d:
        kz_lo, kz_hi = 0, occ.shape[2] - 1
    else:
        z = grid.origin[2] + (np.arange(occ.shape[2]) + 0.5) * res
        inside = np.flatnonzero((z >= z_band[0] - 0.5 * res) & (z <= z_band[1] + 0.5 * res))
        kz_lo, kz_hi = int(inside[0]), int(inside[-1])
    pts, boxes = [path[0]], []
    stack = [(path[i], path[i + 1]) for i in range(len(path) - 1)][::-1]
    while stack:
        a, b = stack.pop()
        cells = grid.segment_cells(a, b)
        if occ[cells[:, 0], cells[:, 1], cells[:, 2]].any():
            return None
        r = np.stack([cells.min(axis=0), cells.max(axis=0)], axis=1)
        if occ[r[0, 0]:r[0, 1] + 1, r[1, 0]:r[1, 1] + 1, r[2, 0]:r[2, 1] + 1].any():
            m = 0.5 * (a + b)
            stack += [(m, b), (a, m)]
            continue
        r = _grow_by_hand(occ, r, min(kz_lo, r[2, 0]), max(kz_hi, r[2, 1]), int(np.floor(max_growth / res)))
        lo, hi = grid.origin + r[:, 0] * res, grid.origin + (r[:, 1] + 1) * res
        if grid.is_2d:
            lo[2] = hi[2] = a[2]
        elif z_band is not None:
            lo[2] = max(lo[2], min(z_band[0], a[2], b[2]))
            hi[2] = min(hi[2], max(z_band[1], a[2], b[2]))
        boxes.append(np.concatenate([lo, hi]))
        pts.append(b)
    return np.array(pts), np.array(boxes)


@pytest.mark.parametrize("seed", range(12))
def test_the_compiled_corridor_is_the_segment_by_segment_one(seed):
    from search import OccupancyGrid
    from trajopt.corridor import build_corridor

    rng = np.random.default_rng(seed)
    flat = seed % 3 == 2  # a 2-D map (one layer) for every third seed
    shape = (24, 20, 1) if flat else (24, 20, 6)
    grid = OccupancyGrid(rng.random(shape) < 0.03, 0.5, origin=(-3.0, 1.0, 0.0))
    free = grid.cell_to_world(np.argwhere(~grid.occupied))
    band = None if seed % 3 == 1 or flat else (0.4, 2.6)
    for _ in range(20):
        path = free[rng.choice(len(free), size=int(rng.integers(2, 6)), replace=False)]
        path = path + rng.uniform(-0.2, 0.2, path.shape)  # off the cell centres (and onto faces: rounding)
        if rng.random() < 0.3:
            path = np.round(path * 2) / 2  # on cell faces and edges
        if flat:
            path[:, 2] = path[0, 2]
        want = _corridor_by_the_loop(grid, path, band)
        if want is None:
            with pytest.raises(ValueError, match="not in free space"):
                build_corridor(grid, path, band)
            continue
        got = build_corridor(grid, path, band)
        assert np.array_equal(got.waypoints, want[0]) and np.array_equal(got.boxes, want[1])


def test_a_corridor_names_the_segment_end_outside_the_world():
    from search import OccupancyGrid
    from trajopt.corridor import build_corridor

    grid = OccupancyGrid(np.zeros((10, 10, 4), bool), 1.0)
    with pytest.raises(ValueError, match="segment end q"):
        build_corridor(grid, np.array([[1.0, 1, 1], [5, 5, 1], [12, 5, 1]]))
    with pytest.raises(ValueError, match="segment end p"):
        build_corridor(grid, np.array([[-1.0, 1, 1], [5, 5, 1]]))
    blocked = np.zeros((10, 10, 4), bool)
    blocked[3, :, :] = True
    with pytest.raises(ValueError, match="not in free space"):  # the blocked segment comes before the end outside
        build_corridor(OccupancyGrid(blocked, 1.0), np.array([[1.0, 1, 1], [5, 5, 1], [12, 5, 1]]))
    with pytest.raises(ValueError, match=r"segment end q.*finite"):  # a NaN: named as an end, after what comes before it
        build_corridor(grid, np.array([[1.0, 1, 1], [5, 5, 1], [np.nan, 5, 1]]))
    with pytest.raises(ValueError, match="not in free space"):
        build_corridor(OccupancyGrid(blocked, 1.0), np.array([[1.0, 1, 1], [5, 5, 1], [np.nan, 5, 1]]))
    flat = OccupancyGrid(np.zeros((10, 10), bool), 1.0)  # a 2-D map names the end at its layer's height
    with pytest.raises(ValueError, match=r"segment end q \[12\.0, 5\.0, 0\.5\]"):
        build_corridor(flat, np.array([[1.0, 1, 3], [12, 5, 3]]))


@pytest.mark.parametrize("seed", range(6))
def test_a_grown_corridor_box_is_free_and_cannot_grow_on_any_face(seed):
    # the compiled face-by-face growth: the box covers free cells only, holds the box it grew
    # from, and every face sits at a bound or against an occupied cell of the next layer
    from search.free_boxes import grow_box

    def _free(occ, r):
        return not occ[r[0, 0]:r[0, 1] + 1, r[1, 0]:r[1, 1] + 1, r[2, 0]:r[2, 1] + 1].any()

    def _grow(occ, r, kz_lo, kz_hi, max_cells):
        return grow_box(occ, np.ascontiguousarray(r, np.int64), int(kz_lo), int(kz_hi), int(max_cells))

    rng = np.random.default_rng(seed)
    occ = rng.random((14, 12, 6)) < 0.12
    free_cells = np.argwhere(~occ)
    c = free_cells[rng.integers(len(free_cells))]
    r0 = np.stack([c, c], axis=1).astype(np.int64)
    kz_lo, kz_hi, max_cells = 1, 4, int(rng.integers(1, 6))
    kz_lo, kz_hi = min(kz_lo, c[2]), max(kz_hi, c[2])
    r = _grow(occ, r0, kz_lo, kz_hi, max_cells)
    assert _free(occ, r) and np.all(r[:, 0] <= r0[:, 0]) and np.all(r[:, 1] >= r0[:, 1])
    assert np.all(r[:, 0] >= r0[:, 0] - max_cells) and np.all(r[:, 1] <= r0[:, 1] + max_cells)
    for axis in range(3):
        lo_b, hi_b = (kz_lo, kz_hi) if axis == 2 else (0, occ.shape[axis] - 1)
        for side, step in ((0, -1), (1, 1)):
            nxt = r[axis, side] + step
            if nxt < lo_b or nxt > hi_b or abs(nxt - r0[axis, side]) > max_cells:
                continue
            slab = r.copy()
            slab[axis] = (nxt, nxt)
            assert not _free(occ, slab), (axis, side)


def _two_bands_flight():
    from trajopt.corridor import Corridor

    w = np.array([[0.0, 0.0, 2.0], [20.0, 0.0, 2.0], [40.0, 5.0, 6.0]])
    boxes = np.array([[-1.0, -1.0, 1.0, 21.0, 1.0, 3.0], [19.0, -1.0, 1.0, 41.0, 6.0, 7.0]])
    return Corridor(w, boxes), Limits(h_min=0.5, h_max=8.0)


def test_a_band_per_segment_is_reported_on_the_reports_own_samples():
    """segment_bands: the report's altitude rows are the worst margins over each piece's own
    band, rebased on the lowest low and highest high. The oracle: an Altitude check with those
    bands over a sampling every millisecond (about the curve's true extremes), which the
    report's samples, every 0.02 s at most, can fall short of by millimetres but not pass."""
    from constraints import Altitude

    cor, lim = _two_bands_flight()
    bands = np.array([[1.0, 3.0], [1.0, 7.0]])
    traj = optimize(None, lim, corridor=cor, segment_bands=bands)
    piece_bands = np.repeat(bands, np.diff(traj.knot_map), axis=0)
    fine = traj.sample_with_knots(0.001, "pa")
    want = {c.name: c for c in Altitude(None, None, piece_bands, traj.knots).check(fine)}
    # the oracle's own sampling misses an extreme between its samples by up to |z''| dt^2 / 8
    missed = float(np.abs(fine["a"][:, 2]).max()) * 0.001**2 / 8.0
    for name, sign in (("altitude_min", -1.0), ("altitude_max", 1.0)):
        got = traj.report[name]
        assert got.limit == want[name].limit == {"altitude_min": 1.0, "altitude_max": 7.0}[name] and got.ok
        short = sign * (want[name].worst - got.worst)  # how far the report's worst falls short of the true one
        assert -missed - 1e-12 <= short <= 5e-3, name


def test_a_segment_band_the_flight_leaves_fails_and_bad_bands_are_refused():
    cor, lim = _two_bands_flight()
    with pytest.raises(InfeasibleError) as e:  # the second segment climbs to 6 m, its band stops at 4 m
        optimize(None, lim, corridor=cor, segment_bands=[[1.0, 3.0], [1.0, 4.0]])
    assert "altitude_max" in e.value.failed
    from constraints import InputError

    for bad in ([[1.0, 3.0]], [[1.0, 3.0], [5.0, 4.0]], [[1.0, np.nan], [1.0, 7.0]], "high"):
        with pytest.raises(InputError, match="segment_bands"):
            optimize(None, lim, corridor=cor, segment_bands=bad)
    with pytest.raises(InputError, match="segment_bands"):
        optimize(cor.waypoints, lim, segment_bands=[[1.0, 3.0], [1.0, 7.0]])
