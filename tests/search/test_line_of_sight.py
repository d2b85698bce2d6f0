"""Grid line of sight (3-D supercover) against an exact slab oracle and dense sampling."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from search import OccupancyGrid


def _slab_hits(a, b, lo, hi, pad):
    """Does segment a-b meet the box [lo - pad, hi + pad]? (Liang-Barsky clipping)"""
    t0, t1 = 0.0, 1.0
    d = b - a
    for ax in range(3):
        l, h = lo[ax] - pad, hi[ax] + pad
        if abs(d[ax]) < 1e-15:
            if a[ax] < l or a[ax] > h:
                return False
            continue
        ta, tb = (l - a[ax]) / d[ax], (h - a[ax]) / d[ax]
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def _oracle_cells(shape, a, b, pad):
    cells = set()
    for i in range(shape[0]):
        for j in range(shape[1]):
            for k in range(shape[2]):
                c = np.array([i, j, k], float)
                if _slab_hits(a, b, c, c + 1.0, pad):
                    cells.add((i, j, k))
    return cells


coord = st.one_of(st.integers(0, 6).map(float), st.floats(0, 6, allow_nan=False), st.sampled_from([0.5, 1.5, 2.5]))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    nz=st.sampled_from([1, 4]),
    frame=st.sampled_from([(1.0, (0.0, 0.0, 0.0)), (0.5, (-3.0, 2.0, 1.0)), (20.0, (100.0, -40.0, 0.0))]),
    a=st.tuples(coord, coord, coord),
    b=st.tuples(coord, coord, coord),
)
def test_supercover_agrees_with_exact_oracle_and_dense_sampling(seed, nz, frame, a, b):
    shape = (6, 6, nz)
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < 0.3
    res, origin = frame
    g = OccupancyGrid(occ, resolution=res, origin=origin)
    to_world = lambda u: np.asarray(origin) + res * u  # noqa: E731
    a = np.array(a)
    b = np.array(b)
    a[2] = min(a[2], nz)
    b[2] = min(b[2], nz)
    if nz == 1:
        a[2] = b[2] = 0.5  # a 2-D map puts query points on its layer
    cells = {tuple(c) for c in g.segment_cells(to_world(a), to_world(b)).tolist()}
    # never misses a cell the segment goes through: dense samples and strict crossings
    ts = np.linspace(0, 1, 4001)
    samples = a + ts[:, None] * (b - a)
    dense = {tuple(c) for c in np.minimum(np.floor(samples).astype(int), np.array(shape) - 1).tolist()}
    assert dense <= cells
    assert _oracle_cells(shape, a, b, pad=-1e-7) <= cells
    # never invents one it does not touch
    assert cells <= _oracle_cells(shape, a, b, pad=1e-7)
    blocked = any(occ[c] for c in cells)
    assert g.line_of_sight(to_world(a), to_world(b)) == (not blocked)


def test_diagonal_through_a_corner_checks_both_side_cells():
    occ = np.zeros((3, 3), bool)
    occ[1, 0] = True
    g = OccupancyGrid(occ)
    assert not g.line_of_sight((0.5, 0.5, 0), (1.5, 1.5, 0))  # passes the corner (1, 1)
    cells = g.segment_cells((0.5, 0.5, 0), (1.5, 1.5, 0)).tolist()
    assert cells == [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0]]
    assert g.line_of_sight((0.5, 1.5, 0), (2.5, 2.5, 0))


def test_segment_along_a_face_checks_both_sides():
    occ = np.zeros((4, 4, 1), bool)
    occ[1, 2, 0] = True
    g = OccupancyGrid(occ)
    assert not g.line_of_sight((0.5, 2.0, 0.5), (3.5, 2.0, 0.5))  # y = 2 is the face of row 2
    assert g.line_of_sight((0.5, 1.5, 0.5), (3.5, 1.5, 0.5))


def test_long_3d_segment_and_world_bounds():
    g = OccupancyGrid.from_boxes((100, 100, 10), 1.0, [(40, 40, 0, 60, 60, 6)])
    assert not g.line_of_sight((1, 1, 1), (99, 99, 1))
    assert g.line_of_sight((1, 1, 8), (99, 99, 8))  # over the block
    assert g.line_of_sight((1, 99, 1), (99, 99, 9))
    with pytest.raises(ValueError, match="segment end q .* is outside the world"):
        g.line_of_sight((1, 1, 1), (101, 1, 1))


def test_ends_within_rounding_of_the_world_edge_still_see_the_edge_cells():
    occ = np.zeros((5, 5, 1), bool)
    occ[4, :, 0] = True  # the last column
    g = OccupancyGrid(occ)
    x = 5 + 4e-9  # accepted as inside the world (rounding), must not escape the check
    assert not g.line_of_sight((x, 0.5, 0.5), (x, 4.5, 0.5))
    assert len(g.segment_cells((x, 0.5, 0.5), (x, 4.5, 0.5))) == 5
    city = OccupancyGrid(np.ones((3, 3, 1), bool), resolution=20.0)
    assert not city.line_of_sight((-1.5e-9, 10, 10), (-1.5e-9, 50, 10))
