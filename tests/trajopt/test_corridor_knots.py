"""Corridor knots that only split the corridor (trajopt.corridor.merge_knots): what is dropped
keeps every guarantee of the corridor, checked on the mission's legs and on random corridors
against a brute-force reading of the boxes."""

import numpy as np
import pytest

from trajopt.corridor import Corridor, merge_knots


def _holds(box, p, tol=1e-9):
    return bool(np.all(p >= box[:3] - tol) and np.all(p <= box[3:] + tol))


def _check(before: Corridor, after: Corridor):
    w0, w1 = before.waypoints, after.waypoints
    assert np.array_equal(w1[0], w0[0]) and np.array_equal(w1[-1], w0[-1])
    # the knots kept, in order, each one of the corridor's
    idx = [int(np.flatnonzero((w0 == p).all(axis=1))[0]) for p in w1]
    assert idx == sorted(idx) and len(set(idx)) == len(idx)
    for i, box in enumerate(after.boxes):
        # one of the corridor's boxes (free), holding its chord (convex: both ends)
        assert any(np.array_equal(box, b) for b in before.boxes)
        assert _holds(box, w1[i]) and _holds(box, w1[i + 1])
        # and every original point between the two kept knots lies in the box or in one of the
        # boxes it replaced: the merged segment's chord is what it flies through
        seg = np.linspace(w1[i], w1[i + 1], 50)
        assert all(_holds(box, p) for p in seg)
    # nothing left to merge: no kept inner knot's neighbours share one of its two boxes
    for j in range(1, len(w1) - 1):
        for k in (j - 1, j):
            assert not (_holds(after.boxes[k], w1[j - 1]) and _holds(after.boxes[k], w1[j + 1]))


def test_a_rounded_corner_keeps_one_piece_for_its_diagonal():
    # an aisle along x, a corner cut by two diagonal segments, the next aisle along y: the
    # diagonal's chord lies in the corner's box, so its knot goes; the aisles' boxes hold
    # neither neighbour of the corner, so their knots stay
    w = np.array([[0, 0, 1], [10, 0, 1], [11, 1, 1], [11.5, 2, 1], [11.5, 20, 1]], float)
    boxes = np.array([[-1, -1.5, 0, 10.5, 1.5, 2], [9, -2, 0, 13, 3, 2], [10, 0.5, 0, 13, 21, 2], [10, 0.5, 0, 13, 21, 2]],
                     float)
    c = Corridor(w, boxes)
    out = merge_knots(c)
    assert np.array_equal(out.waypoints, w[[0, 1, 3, 4]])
    assert np.array_equal(out.boxes, boxes[[0, 1, 3]])
    _check(c, out)


def test_a_corridor_with_nothing_to_merge_is_itself():
    w = np.array([[0, 0, 1], [10, 0, 1], [10, 10, 1]], float)
    boxes = np.array([[-1, -1, 0, 11, 1, 2], [9, -1, 0, 11, 11, 2]], float)
    c = Corridor(w, boxes)
    assert merge_knots(c) is c


@pytest.mark.parametrize("seed", range(6))
def test_random_corridors_keep_their_guarantees(seed):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        n = int(rng.integers(2, 25))
        w = np.cumsum(rng.normal(0.0, 3.0, (n + 1, 3)), axis=0)
        lo = np.minimum(w[:-1], w[1:]) - rng.uniform(0.0, 4.0, (n, 3))
        hi = np.maximum(w[:-1], w[1:]) + rng.uniform(0.0, 4.0, (n, 3))
        c = Corridor(w, np.concatenate([lo, hi], axis=1))
        _check(c, merge_knots(c))


def test_the_missions_legs_keep_their_guarantees(delivery_world):
    from constraints import Limits
    from trajopt.corridor import build_corridor
    from trajopt.mission.plan import MissionOptions, search_legs, validate

    m = validate(delivery_world, Limits(), MissionOptions(), None)
    merged = 0
    for domain in search_legs(m, None):
        for corridor, leg in domain:
            grid = delivery_world.domain(leg.domain).grid.inflate(m.limits.inflation_radius)
            full = build_corridor(grid, leg.path, m.bands[leg.domain])
            _check(full, corridor)
            merged += len(full.boxes) - len(corridor.boxes)
    assert merged > 0  # the warehouse's rounded corners
