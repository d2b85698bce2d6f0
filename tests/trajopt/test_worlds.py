"""The paper's worlds (Table 2) and worlds from task files."""

import itertools

import numpy as np
import pytest
from scipy import ndimage

from constraints import Limits
from search.boxes import box_gap
from trajopt import worlds
from trajopt.worlds import DELIVERY_POINTS, TAKEOFF_POINT, TRANSITION_POINT, city, city_boxes, delivery, warehouse, world_from_spec

RADIUS = Limits().inflation_radius


def test_warehouse_layout():
    w = warehouse()
    g = w.grid
    assert g.shape == (100, 100, 5) and g.resolution == 1.0
    boxes = g.boxes
    shelves = boxes[:20]
    centres = (shelves[:, :2] + shelves[:, 3:5]) / 2
    expected = sorted(itertools.product([20, 40, 60, 80], [10, 30, 50, 70, 90]))
    assert sorted(map(tuple, centres.tolist())) == [tuple(map(float, c)) for c in expected]
    assert np.allclose(shelves[:, 3:5] - shelves[:, :2], 12.0)  # 12 x 12 m footprints
    assert np.allclose(shelves[:, 2], 0) and np.allclose(shelves[:, 5], 5)  # floor to roof
    # adjacent shelves are 8 m apart along both axes
    assert box_gap(shelves[0], shelves[1]) == pytest.approx(8.0)
    assert box_gap(shelves[0], shelves[5]) == pytest.approx(8.0)
    inflated = g.inflate(RADIUS)
    assert inflated.is_free(w.points["start"]) and inflated.is_free(w.points["goal"])


def test_warehouse_only_way_out_is_the_exit_bay():
    g = warehouse().grid.inflate(RADIUS).layer(1.0)
    free = ~g.occupied[:, :, 0]
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    start = tuple(g.world_to_cell(worlds.WAREHOUSE_START)[:2])
    goal = tuple(g.world_to_cell(worlds.WAREHOUSE_GOAL)[:2])
    region = labels == labels[start]
    assert region[goal]  # start and goal connected
    # the region touches the world's edge only at the open north-east corner
    edge = np.zeros_like(region)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
    ex, ey = np.nonzero(region & edge)
    assert len(ex) > 0 and (ex >= worlds.EXIT_BAY).all() and (ey >= worlds.EXIT_BAY).all()


def _protected():
    return [TRANSITION_POINT[:2], TAKEOFF_POINT[:2]] + [p[:2] for p in DELIVERY_POINTS]


def _fp_point_gap(p, b):
    return float(np.hypot(max(b[0] - p[0], p[0] - b[3], 0), max(b[1] - p[1], p[1] - b[4], 0)))


@pytest.mark.parametrize("seed", range(25))
def test_city_keeps_spacing_and_clearances(seed):
    b = city_boxes(seed)
    assert b.shape == (100, 6)
    assert (b[:, :3] >= 0).all() and (b[:, 3] <= 2000).all() and (b[:, 4] <= 2000).all() and (b[:, 5] <= 100).all()
    fp = b[:, [0, 1, 3, 4]]
    dx = np.maximum(np.maximum(fp[:, None, 0] - fp[None, :, 2], fp[None, :, 0] - fp[:, None, 2]), 0)
    dy = np.maximum(np.maximum(fp[:, None, 1] - fp[None, :, 3], fp[None, :, 1] - fp[:, None, 3]), 0)
    gap = np.hypot(dx, dy) + np.eye(len(b)) * 1e9
    assert gap.min() >= worlds.CITY_MIN_SPACING
    for p in _protected():
        assert min(_fp_point_gap(p, row) for row in b) >= worlds.CITY_KEEP_OUT
    # footprint gap to the warehouse (compare footprints only: give both the same z range)
    warehouse_fp = np.array([0, 0, 0, 100, 100, 1.0])
    assert min(box_gap(warehouse_fp, [r[0], r[1], 0, r[3], r[4], 1]) for r in b) >= worlds.CITY_KEEP_OUT
    g = city(seed).grid.inflate(RADIUS)
    for p in [TRANSITION_POINT, TAKEOFF_POINT, *DELIVERY_POINTS]:
        assert g.is_free(p), f"seed {seed}: {p} blocked"


def test_city_is_reproducible():
    assert np.array_equal(city_boxes(3), city_boxes(3))
    assert not np.array_equal(city_boxes(3), city_boxes(4))
    assert np.array_equal(city(5).grid.occupied, city(5).grid.occupied)


def _crosses(a, b, box):
    """Does the horizontal segment a-b (xy) cross the footprint of box?"""
    t0, t1 = 0.0, 1.0
    d = b - a
    for ax, (lo, hi) in enumerate([(box[0], box[3]), (box[1], box[4])]):
        if abs(d[ax]) < 1e-12:
            if not lo <= a[ax] <= hi:
                return False
            continue
        ta, tb = sorted(((lo - a[ax]) / d[ax], (hi - a[ax]) / d[ax]))
        t0, t1 = max(t0, ta), min(t1, tb)
    return t0 <= t1


@pytest.mark.parametrize("seed", range(6))
def test_city_heights_make_some_legs_go_around_and_some_over(seed):
    b = city_boxes(seed)
    stops = np.vstack([TAKEOFF_POINT, DELIVERY_POINTS, TAKEOFF_POINT])
    around = over = 0
    for a, c in zip(stops[:-1], stops[1:]):
        for row in b:
            if _crosses(a[:2], c[:2], row):
                if row[5] > max(a[2], c[2]) + RADIUS:
                    around += 1  # taller than both ends of the leg
                elif row[5] < min(a[2], c[2]) - RADIUS:
                    over += 1  # lower than both ends: fly over it
    assert around >= 1 and over >= 1
    heights = b[:, 5]
    assert (heights > DELIVERY_POINTS[:, 2].max()).any() and (heights < DELIVERY_POINTS[:, 2].min()).any()


def test_delivery_joins_two_resolutions_at_the_exit():
    w = delivery()
    indoor, outdoor = w.domain("indoor"), w.domain("outdoor")
    assert indoor.resolution == 1.0 and outdoor.resolution == 20.0
    assert (w.boundaries[0].path == np.array([[95, 95, 1], [100, 100, 5], [100, 100, 25]])).all()
    assert w.boundaries[0].between == ("indoor", "outdoor")
    # the warehouse is a building of the city, and nothing is counted twice
    assert outdoor.grid.occupied[0:4, 0:4, 0].all()
    assert len(w.boxes) == 20 + 6 + 100  # shelves, walls and roof slabs, buildings
    assert len(np.unique(w.boxes, axis=0)) == len(w.boxes)
    # the boundary points are clear for the planners on both sides
    assert indoor.grid.inflate(RADIUS).is_free(w.points["start"])
    assert indoor.grid.inflate(RADIUS).is_free(w.points["indoor_goal"])
    og = outdoor.grid.inflate(RADIUS)
    assert og.is_free(TAKEOFF_POINT) and og.is_free(TRANSITION_POINT)
    # the exit zone and the ascent column keep the clearance from every real box; they are
    # flown as given, not searched: on the 20 m grid the column's foot (100, 100) is the corner
    # of the warehouse's cell, so the grid's closed-cube line of sight reports it blocked
    assert not outdoor.grid.line_of_sight(TRANSITION_POINT, TAKEOFF_POINT)
    from search import point_box_distance

    s = np.linspace(0, 1, 200)[:, None]
    path = w.boundaries[0].path
    pts = np.vstack([path[0] + s * (path[1] - path[0]), path[1] + s * (path[2] - path[1])])
    assert point_box_distance(pts, w.boxes).min() >= RADIUS
    assert w.deliveries.shape == (6, 3) and np.array_equal(w.deliveries, DELIVERY_POINTS)
    with pytest.raises(ValueError, match="has 2 domains"):
        w.grid


def test_world_from_spec_design_example():
    w = world_from_spec({"size": [100, 100, 5], "resolution": 1.0, "origin": [0, 0, 0], "boxes": [[14, 4, 0, 26, 16, 5]]})
    assert w.grid.shape == (100, 100, 5)
    assert w.grid.occupied[14:26, 4:16, :].all() and w.grid.occupied.sum() == 12 * 12 * 5
    assert w.boxes.tolist() == [[14, 4, 0, 26, 16, 5]]
    assert world_from_spec({"size": [10, 10, 2]}).grid.occupied.sum() == 0
    d = w.to_dict()
    assert d["boxes"] == [[14, 4, 0, 26, 16, 5]] and d["domains"][0]["resolution"] == 1.0


def test_world_from_spec_scenarios():
    assert world_from_spec("warehouse").name == "warehouse"
    c = world_from_spec({"scenario": "city", "seed": 3})
    assert np.array_equal(c.grid.boxes, city_boxes(3))
    assert world_from_spec("delivery").name == "delivery"


@pytest.mark.parametrize(
    "spec, message",
    [
        ({"resolution": 1.0}, r"world.size: required"),
        ({"size": [10, 10, 2], "box": []}, r"world.box: unknown field"),
        ({"size": [10, 10]}, None),
        ({"size": [10, 10, 2], "boxes": [[1, 1, 0, 20, 2, 1]]}, r"world.boxes\[0\] = .* lies outside the world"),
        ({"size": [10, 10, 2], "boxes": [[3, 1, 0, 2, 2, 1]]}, r"world.boxes\[0\] = .*xmin 3 exceeds xmax 2"),
        ({"size": [10, 10, 2], "resolution": -1}, r"world.resolution: expected a number > 0"),
        ({"size": [10, "x", 2]}, r"world.size\[1\]: expected a number, got 'x'"),
        ("harbour", r"world.scenario: unknown scenario 'harbour' \(known: warehouse, city, delivery\)"),
        ({"scenario": "city", "seed": -2}, r"world.seed: expected a whole number >= 0"),
        ({"scenario": "warehouse", "seed": 1}, r"world.seed: not an option of scenario 'warehouse'"),
        (42, "world: expected a scenario name or an object"),
    ],
)
def test_world_from_spec_rejects_bad_input(spec, message):
    if message is None:  # a 2-D size is a valid 2-D map
        assert world_from_spec(spec).grid.is_2d
        return
    with pytest.raises(ValueError, match=message):
        world_from_spec(spec)


def test_warehouse_optimal_grid_path_length():
    """The number the README quotes beside the paper's 135.48 m (Table 5, standard A*).

    Optimal 8-connected path, no corner cutting, on the raw (not inflated) layer z = 1, from
    the cell of [5, 5] to the cell of [95, 95]: 90 diagonal steps would do in free space
    (127.28 m); the shelves force 24 diagonal pairs into straight pairs: 141.34 m. The paper's
    135.48 m (76 diagonal + 28 straight) needs 14 such pairs, which no 12 x 12 m layout gives.
    """
    from search.graph import shortest_length

    g = warehouse().grid.layer(1.0)
    s = g.world_to_cell(worlds.WAREHOUSE_START)
    t = g.world_to_cell(worlds.WAREHOUSE_GOAL)
    length = shortest_length(g.occupied, s, t)
    assert length == pytest.approx(66 * np.sqrt(2) + 48)  # 141.34 m
    assert length == pytest.approx(141.34, abs=0.005)
    # the planners search the inflated grid: narrower aisles, a longer way round
    assert shortest_length(warehouse().grid.inflate(RADIUS).layer(1.0).occupied, s, t) > length
