"""OccupancyGrid: cell convention, boxes, bad input, map measures, inflation."""

import numpy as np
import pytest

from search import OccupancyGrid, point_box_distance


# ------------------------------------------------------------------ cell convention
def test_cell_centres_follow_origin_and_resolution():
    g = OccupancyGrid(np.zeros((4, 6, 2), bool), resolution=0.5, origin=(10.0, -2.0, 1.0))
    assert np.allclose(g.cell_to_world((0, 0, 0)), [10.25, -1.75, 1.25])
    assert np.allclose(g.cell_to_world((3, 5, 1)), [11.75, 0.75, 1.75])
    assert g.world_to_cell([10.25, -1.75, 1.25]).tolist() == [0, 0, 0]
    assert g.world_to_cell([11.99, 0.99, 1.99]).tolist() == [3, 5, 1]
    # a point on a face between two cells belongs to the upper one; the world's top face to the last cell
    assert g.world_to_cell([10.5, -2.0, 1.5]).tolist() == [1, 0, 1]
    assert g.world_to_cell([12.0, 1.0, 2.0]).tolist() == [3, 5, 1]
    assert np.allclose(g.size, [2.0, 3.0, 1.0])
    cells = np.array([[0, 1, 0], [2, 3, 1]])
    assert (g.world_to_cell(g.cell_to_world(cells)) == cells).all()


def test_point_outside_the_world_is_named():
    g = OccupancyGrid(np.zeros((4, 4, 1), bool))
    with pytest.raises(ValueError, match=r"start \[5.0, 1.0, 0.5\] is outside the world"):
        g.world_to_cell([5.0, 1.0, 0.5], name="start")
    assert g.contains([4.0, 4.0, 0.0]) and not g.contains([4.01, 1.0, 0.0])


def test_2d_map_ignores_z():
    g = OccupancyGrid(np.zeros((3, 3), bool), origin=(0, 0, 7))
    assert g.is_2d and g.shape == (3, 3, 1)
    assert g.world_to_cell([1.5, 2.5, 123.0]).tolist() == [1, 2, 0]
    assert np.allclose(g.cell_to_world((1, 2, 0)), [1.5, 2.5, 7.5])


def test_grid_is_immutable():
    occ = np.zeros((3, 3, 1), bool)
    g = OccupancyGrid(occ)
    occ[0, 0, 0] = True  # the grid keeps its own copy
    assert not g.occupied[0, 0, 0]
    with pytest.raises(ValueError):
        g.occupied[1, 1, 0] = True


# ------------------------------------------------------------------ from_boxes
def test_from_boxes_marks_cells_whose_interior_a_box_overlaps():
    g = OccupancyGrid.from_boxes((6, 5, 2), 1.0, [(1, 1, 0, 3, 2, 1)])
    expected = np.zeros((6, 5, 2), bool)
    expected[1:3, 1:2, 0:1] = True
    assert (g.occupied == expected).all()
    assert g.boxes.shape == (1, 6)


def test_thin_box_blocks_and_touching_box_does_not():
    thin = OccupancyGrid.from_boxes((5, 5, 1), 1.0, [(2.2, 2.2, 0.1, 2.3, 2.3, 0.2)])
    assert np.argwhere(thin.occupied).tolist() == [[2, 2, 0]]
    flat = OccupancyGrid.from_boxes((5, 5, 1), 1.0, [(2.5, 0, 0, 2.5, 5, 1)])  # zero thickness inside column 2
    assert np.argwhere(flat.occupied[:, 0, 0]).ravel().tolist() == [2]
    on_face = OccupancyGrid.from_boxes((5, 5, 1), 1.0, [(3, 0, 0, 3, 5, 1)])  # lies on the face x = 3
    assert not on_face.occupied.any()
    touching = OccupancyGrid.from_boxes((5, 5, 1), 1.0, [(0, 0, 0, 2, 1, 1)])
    assert np.argwhere(touching.occupied).tolist() == [[0, 0, 0], [1, 0, 0]]


def test_box_faces_on_cell_faces_survive_rounding():
    # 0.3 / 0.1 is 2.9999999999999996 in floating point: still the face of cell 3
    g = OccupancyGrid.from_boxes((1.0, 0.2, 0.1), 0.1, [(0.3, 0.0, 0.0, 0.5, 0.1, 0.1)])
    assert np.argwhere(g.occupied[:, 0, 0]).ravel().tolist() == [3, 4]


def test_from_boxes_with_origin_and_2d_size():
    g = OccupancyGrid.from_boxes((4, 4), 2.0, [(-8, -8, 0, -6, -6, 0)], origin=(-10, -10, 0))
    assert g.shape == (2, 2, 1)
    assert np.argwhere(g.occupied).tolist() == [[1, 1, 0]]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(occupied=np.zeros((3, 3, 3), int)), "occupied: expected a boolean array, got dtype int"),
        (dict(occupied=np.zeros((3, 3, 3, 3), bool)), r"occupied: expected shape \(nx, ny, nz\)"),
        (dict(occupied=np.zeros((0, 3, 3), bool)), "every dimension must be >= 1"),
        (dict(occupied=np.zeros((3, 3, 3), bool), resolution=0), "resolution: expected a number > 0, got 0"),
        (dict(occupied=np.zeros((3, 3, 3), bool), resolution=-1.0), "resolution: expected a number > 0, got -1.0"),
        (dict(occupied=np.zeros((3, 3, 3), bool), resolution=float("nan")), "resolution"),
        (dict(occupied=np.zeros((3, 3, 3), bool), origin=(0, 0)), "origin: expected 3 numbers"),
    ],
)
def test_constructor_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        OccupancyGrid(**kwargs)


@pytest.mark.parametrize(
    "size, resolution, boxes, message",
    [
        ((10, 10, 2), 1.0, [(5, 1, 0, 4, 2, 1)], r"boxes\[0\] = .*: xmin 5 exceeds xmax 4"),
        ((10, 10, 2), 1.0, [(1, 1, 0, 2, 2, 1), (1, 1, 1.5, 2, 2, 1)], r"boxes\[1\] .*zmin 1.5 exceeds zmax 1"),
        ((10, 10, 2), 1.0, [(8, 8, 0, 11, 9, 1)], r"boxes\[0\] = .* lies outside the world \[0, 10\]"),
        ((10, 10, 2), 1.0, [(-1, 8, 0, 1, 9, 1)], "lies outside the world"),
        ((10, 10, 2), 1.0, [(1, 2, 3)], "expected rows of 6 numbers"),
        ((10, 10, 2), 1.0, [(1, 2, 0, float("nan"), 3, 1)], r"boxes\[0\].*finite"),
        ((10, 10, 2), 0.0, [], "resolution: expected a number > 0"),
        ((10, 10.5, 2), 1.0, [], r"size\[1\] = 10.5 is not a positive whole multiple of resolution 1"),
        ((10, -10, 2), 1.0, [], r"size: every value must be > 0"),
    ],
)
def test_from_boxes_rejects_bad_input(size, resolution, boxes, message):
    with pytest.raises(ValueError, match=message):
        OccupancyGrid.from_boxes(size, resolution, boxes)


# ------------------------------------------------------------------ map measures
def test_coverage_ratio_by_hand():
    occ = np.zeros((10, 10), bool)
    occ[2:4, 2:4] = True  # 4 cells inside the span
    occ[8, 8] = True  # outside it
    g = OccupancyGrid(occ)
    # cells (1,1)..(5,5): 25 cells, 4 occupied
    assert g.coverage_ratio((1.5, 1.5, 0), (5.5, 5.5, 0)) == pytest.approx(4 / 25)
    assert g.coverage_ratio((5.5, 5.5, 0), (1.5, 1.5, 0)) == pytest.approx(4 / 25)  # order-free
    assert g.coverage_ratio((0.5, 0.5, 0), (0.5, 0.5, 0)) == 0.0
    assert g.coverage_ratio((2.5, 2.5, 0), (3.5, 3.5, 0)) == 1.0


def test_coverage_ratio_3d_is_a_volume_ratio():
    occ = np.zeros((4, 4, 4), bool)
    occ[1, 1, :2] = True
    g = OccupancyGrid(occ)
    assert g.coverage_ratio((0.5, 0.5, 0.5), (1.5, 1.5, 3.5)) == pytest.approx(2 / 16)


def test_local_density_by_hand():
    occ = np.zeros((10, 10), bool)
    occ[4, 4] = occ[5, 5] = occ[0, 0] = True
    g = OccupancyGrid(occ)
    # window of 1 cell around (5, 5): 3 x 3 = 9 cells, 2 occupied
    assert g.local_density((5.5, 5.5, 0), radius=1.0) == pytest.approx(2 / 9)
    # clipped at the corner: cells (0..1, 0..1), 1 occupied of 4
    assert g.local_density((0.5, 0.5, 0), radius=1.0) == pytest.approx(1 / 4)
    # radius 2 -> 5 x 5 window around (5, 5)
    rho = g.local_density(np.array([[5.5, 5.5, 0], [9.5, 9.5, 0]]), radius=2.0)
    assert rho == pytest.approx([2 / 25, 0.0])
    with pytest.raises(ValueError, match="radius"):
        g.local_density((5.5, 5.5, 0), radius=0)


def test_local_density_3d_matches_counting():
    rng = np.random.default_rng(4)
    occ = rng.random((9, 8, 7)) < 0.3
    g = OccupancyGrid(occ, resolution=2.0)
    for cell in [(0, 0, 0), (4, 4, 3), (8, 7, 6), (2, 6, 1)]:
        i, j, k = cell
        window = occ[max(i - 2, 0) : i + 3, max(j - 2, 0) : j + 3, max(k - 2, 0) : k + 3]
        assert g.local_density(g.cell_to_world(cell), radius=4.0) == pytest.approx(window.mean())


def test_occupied_in_counts_the_cells_of_each_block():
    """The summed-area count against slicing, on seeded blocks (empty ones included)."""
    rng = np.random.default_rng(11)
    for shape in [(9, 8, 7), (12, 5, 1)]:
        occ = rng.random(shape) < 0.3
        g = OccupancyGrid(occ)
        n = np.array(shape)
        a, b = rng.integers(0, n + 1, (40, 3)), rng.integers(0, n + 1, (40, 3))
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        brute = [occ[l[0]:h[0], l[1]:h[1], l[2]:h[2]].sum() for l, h in zip(lo, hi)]
        assert np.array_equal(g.occupied_in(lo, hi), brute)


def test_clearance_against_brute_force():
    rng = np.random.default_rng(7)
    for shape, res in [((12, 9, 1), 1.0), ((7, 6, 5), 0.5)]:
        occ = rng.random(shape) < 0.15
        g = OccupancyGrid(occ, resolution=res, origin=(1.0, 2.0, 3.0))
        occupied = g.cell_to_world(np.argwhere(occ))
        centres = g.cell_to_world(np.argwhere(np.ones(shape, bool)))
        brute = np.linalg.norm(centres[:, None, :] - occupied[None, :, :], axis=2).min(axis=1)
        assert np.allclose(g.clearance_map().ravel(), brute)
        assert g.clearance(centres[5]) == pytest.approx(brute[5])
    assert np.isinf(OccupancyGrid(np.zeros((3, 3, 1), bool)).clearance_map()).all()


# ------------------------------------------------------------------ inflation
def _cell_gap(g, a, b):
    """Distance between the cubes of cells a and b (index arrays)."""
    d = np.maximum(np.abs(np.asarray(a) - np.asarray(b)) - 1, 0) * g.resolution
    if g.is_2d:
        d = d[..., :2]
    return np.linalg.norm(d, axis=-1)


@pytest.mark.parametrize("shape, radius", [((15, 12, 1), 0.9), ((15, 12, 1), 2.5), ((8, 9, 6), 1.1), ((8, 9, 6), 0.4)])
def test_inflate_cells_against_brute_force(shape, radius):
    rng = np.random.default_rng(11)
    occ = rng.random(shape) < 0.06
    g = OccupancyGrid(occ, resolution=0.8)
    inflated = g.inflate(radius)
    cells = np.argwhere(np.ones(shape, bool))
    obstacles = np.argwhere(occ)
    gap = _cell_gap(g, cells[:, None, :], obstacles[None, :, :]).min(axis=1)
    assert (inflated.occupied.ravel() == (gap < radius)).all()
    assert (inflated.occupied | ~occ).all()  # a superset
    assert inflated.inflation_radius == radius
    assert g.inflate(0) is g


def test_inflate_boxes_against_brute_force_and_keeps_clearance():
    rng = np.random.default_rng(3)
    boxes = []
    for _ in range(6):
        lo = rng.uniform(0, 40, 3) * [1, 1, 0.2]
        boxes.append(np.concatenate([lo, lo + rng.uniform(0.1, 9, 3) * [1, 1, 0.2]]))
    boxes = np.array(boxes)
    boxes[:, 3:] = np.minimum(boxes[:, 3:], [50, 50, 10])
    g = OccupancyGrid.from_boxes((50, 50, 10), 5.0, boxes)
    radius = 1.3
    inflated = g.inflate(radius)
    # brute force: distance between each cell cube and each box
    cells = np.argwhere(np.ones(g.shape, bool))
    lo = cells * 5.0
    hi = lo + 5.0
    gap = np.maximum(np.maximum(boxes[None, :, :3] - hi[:, None, :], lo[:, None, :] - boxes[None, :, 3:]), 0)
    dist = np.linalg.norm(gap, axis=2).min(axis=1)
    assert (inflated.occupied.ravel() == (dist < radius)).all()
    # physical invariant: any point of any free cell keeps the radius from every box
    free = np.argwhere(~inflated.occupied)
    pts = (free + rng.random(free.shape)) * 5.0
    assert point_box_distance(pts, boxes).min() >= radius - 1e-9
    # the box route is less conservative than inflating the rasterised cells
    assert inflated.occupied.sum() <= OccupancyGrid(g.occupied, 5.0).inflate(radius).occupied.sum()


def test_inflate_rejects_negative_radius():
    g = OccupancyGrid(np.zeros((3, 3, 1), bool))
    with pytest.raises(ValueError, match="radius: expected a number >= 0, got -1"):
        g.inflate(-1)


def test_layer_is_a_2d_map_at_that_height():
    g = OccupancyGrid.from_boxes((10, 10, 5), 1.0, [(2, 2, 0, 4, 4, 2), (6, 6, 3, 8, 8, 5)])
    low = g.layer(1.0)
    assert low.is_2d and low.occupied[2:4, 2:4, 0].all() and not low.occupied[6:8, 6:8, 0].any()
    assert np.allclose(low.cell_to_world((0, 0, 0)), [0.5, 0.5, 1.0])
    high = g.layer(4.5)
    assert high.occupied[6:8, 6:8, 0].all() and not high.occupied[2:4, 2:4, 0].any()


def test_inflating_twice_adds_the_radii():
    boxes = [(9.5, 9.5, 0, 10.5, 10.5, 1)]
    g = OccupancyGrid.from_boxes((20, 20, 1), 1.0, boxes)
    assert np.array_equal(g.inflate(1.0).inflate(1.0).occupied, g.inflate(2.0).occupied)
    assert g.inflate(1.0).inflate(1.0).inflation_radius == 2.0
    cells = OccupancyGrid(g.occupied)
    # on cells: growing by 1 then 1 is a superset of growing by 2 (each step rounds up to whole cells)
    assert (cells.inflate(1.0).inflate(1.0).occupied >= cells.inflate(2.0).occupied).all()


def test_one_layer_map_ignores_box_z_everywhere():
    g = OccupancyGrid.from_boxes((10, 10, 1), 1.0, [(2, 2, 1, 4, 4, 1)])  # flat in z, on the top face
    assert g.occupied.sum() == 4
    assert g.inflate(0.1).occupied.sum() == 16  # the 4 cells and the ring that touches them


def test_large_origin_keeps_faces_on_faces():
    o = np.array([0.0, 5e6, 0.0])
    g = OccupancyGrid.from_boxes((1.0, 1.0, 0.1), 0.1, [(0.0, 5e6 + 0.3, 0.0, 0.1, 5e6 + 0.5, 0.1)], origin=o)
    assert np.argwhere(g.occupied[0, :, 0]).ravel().tolist() == [3, 4]
    assert g.world_to_cell(o + [0.05, 0.3, 0.05]).tolist() == [0, 3, 0]


def test_xy_points_need_a_2d_map():
    g = OccupancyGrid(np.zeros((3, 3, 3), bool))
    with pytest.raises(ValueError, match="need a 2-D map; this grid has 3 layers"):
        g.world_to_cell([1.0, 1.0])
    with pytest.raises(ValueError, match=r"point \[1.0, nan, 1.0\]: coordinates must be finite"):
        g.world_to_cell([1.0, float("nan"), 1.0])


def test_derived_arrays_are_shared_by_content_only(monkeypatch):
    import search.grid as grid_module

    monkeypatch.setattr(grid_module, "_SHARED", grid_module.OrderedDict())
    rng = np.random.default_rng(3)
    occ = rng.random((12, 9, 4)) < 0.2
    a, b = OccupancyGrid(occ, 0.5), OccupancyGrid(occ.copy(), 0.5)  # the same map, made twice
    assert b.clearance_map() is a.clearance_map()
    for other in (OccupancyGrid(occ, 0.25), OccupancyGrid(occ, 0.5, origin=(1.0, 0.0, 0.0)),
                  OccupancyGrid(~occ, 0.5)):  # another resolution, origin or content
        assert other.clearance_map() is not a.clearance_map()
    # what is shared is what the grid would build itself
    flipped = occ.copy()
    flipped[0, 0, 0] = not flipped[0, 0, 0]
    c = OccupancyGrid(flipped, 0.5)
    assert not np.array_equal(c.clearance_map(), a.clearance_map())
    assert np.array_equal(c.clearance_map(), OccupancyGrid(flipped, 0.5).clearance_map())


def test_shared_derived_arrays_stay_within_their_bytes(monkeypatch):
    import search.grid as grid_module

    monkeypatch.setattr(grid_module, "_SHARED", grid_module.OrderedDict())
    monkeypatch.setattr(grid_module, "SHARED_BYTES", 3 * 10 * 10 * 8)  # three 10 x 10 clearance maps
    grids = [OccupancyGrid(np.eye(10, dtype=bool)[:, np.roll(np.arange(10), k)], 1.0) for k in range(5)]
    for g in grids:
        g.clearance_map()
    assert len(grid_module._SHARED) == 3
    assert sum(v.nbytes for v in grid_module._SHARED.values()) <= grid_module.SHARED_BYTES
    # the oldest went first; a grid keeps its own arrays whatever the shared store dropped
    assert all(key[0] != grids[0]._content_key() for key in grid_module._SHARED)
    assert grids[0].clearance_map() is grids[0].clearance_map()


def test_the_shared_store_counts_the_arrays_of_a_tuple(monkeypatch):
    # the padded copy the A* kernels read is a tuple of three arrays: it counts in full
    import search.grid as grid_module
    from search.astar import padded

    monkeypatch.setattr(grid_module, "_SHARED", grid_module.OrderedDict())
    g = OccupancyGrid(np.zeros((30, 30, 3), bool), 1.0)
    value = g.cached("padded", lambda: padded(g.occupied))
    assert grid_module._nbytes(value) == sum(v.nbytes for v in value) > 32 * 32 * 5
    monkeypatch.setattr(grid_module, "SHARED_BYTES", grid_module._nbytes(value) + 10)
    for k in range(3):  # other maps' padded copies push the oldest out
        other = OccupancyGrid(np.eye(30, dtype=bool)[:, :, None].repeat(3, axis=2) & (k >= 0), 1.0, origin=(k, 0, 0))
        other.cached("padded", lambda: padded(other.occupied))
    assert sum(grid_module._nbytes(v) for v in grid_module._SHARED.values()) <= grid_module.SHARED_BYTES
    assert len(grid_module._SHARED) == 1


def test_a_pickled_grid_is_read_only_and_leaves_its_derived_arrays_behind():
    import pickle

    g = OccupancyGrid.from_boxes((10, 10, 4), 1.0, [[2, 2, 0, 4, 4, 3]])
    g.clearance_map()
    h = pickle.loads(pickle.dumps(g))
    assert h._cache == {} and np.array_equal(h.occupied, g.occupied)
    for arr in (h.occupied, h.origin, h.boxes):
        assert not arr.flags.writeable
    assert np.array_equal(h.clearance_map(), g.clearance_map())


def test_a_single_points_fast_path_reads_it_as_the_general_path_does():
    """world_to_cell, to_units and line_of_sight take one finite point by a path of their own
    (floats, not arrays): the same cells and units as the (1, 3) array path, on faces and
    within the snapping tolerance of them, on the world's faces and just outside them, on 2-D maps and with large origins."""
    from search.line_of_sight import segment_blocked

    rng = np.random.default_rng(7)
    for trial in range(120):
        shape = tuple(int(n) for n in rng.integers(1, 9, 3))
        if trial % 4 == 0:
            shape = shape[:2] + (1,)
        res = float(rng.choice([1.0, 0.3, 20.0, 0.1]))
        origin = rng.normal(0.0, 50.0, 3).round(int(rng.integers(0, 3))) + (1e6 if trial % 7 == 0 else 0.0)
        grid = OccupancyGrid(rng.random(shape) < 0.25, res, origin)
        for _ in range(25):
            u = rng.random(3) * np.array(shape) * 1.1 - 0.05 * np.array(shape)
            if rng.random() < 0.5:  # on faces, or within the snapping tolerance of one
                u = np.round(u * 2) / 2 - rng.choice([0.0, 3e-10, -3e-10, 3e-9], 3)
            p = origin + u * res
            for form in (p, p.tolist(), tuple(p.tolist()), p.astype(np.float32)):
                ref = np.asarray(form, float)[None]
                for name in ("world_to_cell", "to_units"):
                    try:
                        want = getattr(grid, name)(ref)[0]
                    except ValueError as e:
                        with pytest.raises(ValueError, match="outside the world"):
                            getattr(grid, name)(form)
                        assert "outside the world" in str(e)
                        continue
                    got = getattr(grid, name)(form)
                    assert got.dtype == want.dtype and got.shape == (3,)
                    np.testing.assert_array_equal(got, want)
            if not grid.contains(p[None])[0]:
                continue
            q = origin + rng.random(3) * np.array(shape) * res
            a, b = (np.minimum(np.maximum(grid.to_units(x[None])[0], 0.0), np.asarray(shape, float)) for x in (p, q))
            assert grid.line_of_sight(p, q) == (not segment_blocked(grid.occupied, a, b))
    # what the fast path does not take goes the general way, which names the problem
    grid = OccupancyGrid(np.zeros((4, 4, 4), bool))
    for bad in ([1.0, np.nan, 1.0], (1.0, 2.0, np.inf), np.array([1.0, 1.0, np.nan])):
        with pytest.raises(ValueError, match="finite"):
            grid.world_to_cell(bad)
    with pytest.raises(ValueError):
        grid.to_units([True, 1.0, "x"])
