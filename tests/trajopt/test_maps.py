"""Maps in: Moving AI, ROS map_server and GeoJSON readers, against files the tests write (and
the shared Moving AI benchmarks where present), and every malformed kind refused with exit 2
and one line naming the file."""

import json

import numpy as np
import pytest

from constraints import InputError, Limits, Prism
from search import OccupancyGrid, plan
from trajopt import plan_route
from trajopt.maps import cell_boxes, enu_transformer, read_geojson, read_movingai, read_ros_map, read_scenarios
from trajopt.solve import main as solve_main

from ..search.movingai import MOVINGAI, needs_movingai


# ------------------------------------------------------------------- rasters
@pytest.mark.parametrize("seed", range(6))
def test_merged_cell_boxes_cover_exactly_the_occupied_cells(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((23, 17, [1, 4][seed % 2])) < 0.35
    boxes = cell_boxes(occ, 0.5, (1.0, -2.0, 0.0))
    size = np.array(occ.shape, float) * 0.5
    grid = OccupancyGrid.from_boxes(size if occ.shape[2] > 1 else size[:2], 0.5, boxes, (1.0, -2.0, 0.0))
    assert np.array_equal(grid.occupied, occ)
    assert len(boxes) < occ.sum()  # merged, not one per cell


# ------------------------------------------------------------------ Moving AI
def _write_map(path, rows):
    path.write_text(f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows) + "\n")


def test_a_written_moving_ai_map_is_read_cell_for_cell(tmp_path):
    rows = ["....@.....", ".@@.@.TT..", ".@..@.....", ".@.......W", "....O....."]
    _write_map(tmp_path / "m.map", rows)
    w = read_movingai(tmp_path / "m.map", resolution=2.0)
    occ = w.grid.occupied[:, :, 0]
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            assert occ[x, y] == (ch not in ".GS"), (x, y, ch)
    assert w.grid.resolution == 2.0 and w.grid.is_2d
    extruded = read_movingai(tmp_path / "m.map", resolution=1.0, height=3.0)
    assert extruded.grid.shape == (10, 5, 3) and (extruded.grid.occupied == occ[:, :, None]).all()


@needs_movingai
def test_a_benchmark_query_is_planned_at_its_published_length():
    w = read_movingai(MOVINGAI / "maze512-32-9.map")
    queries = read_scenarios(MOVINGAI / "maze512-32-9.map.scen")
    q = queries[len(queries) // 2]
    s, g = q.points(1.0)
    res = plan(w.grid, s, g, "astar")
    assert res.length == pytest.approx(q.optimal, abs=1e-6)


def test_a_voxel_map_is_read(tmp_path):
    (tmp_path / "v.3dmap").write_text("voxel 4 3 2\n0 0 0\n3 2 1\n1 1 0\n")
    w = read_movingai(tmp_path / "v.3dmap")
    assert w.grid.shape == (4, 3, 2)
    assert set(map(tuple, np.argwhere(w.grid.occupied))) == {(0, 0, 0), (3, 2, 1), (1, 1, 0)}
    (tmp_path / "v.3dscen").write_text("version 1\nv.3dmap\n0 1 0 3 0 1 4.2 1.0\n")
    (q,) = read_scenarios(tmp_path / "v.3dscen")
    assert q.start == (0, 1, 0) and q.goal == (3, 0, 1) and q.optimal == 4.2


# --------------------------------------------------------------------- ROS map
def _write_ros(tmp_path, img, negate=0, name="m"):
    import imageio.v3 as iio

    iio.imwrite(tmp_path / f"{name}.pgm", img)
    (tmp_path / f"{name}.yaml").write_text(f"image: {name}.pgm\nresolution: 0.5\norigin: [-2.0, -1.0, 0.0]\n"
                                           f"negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return tmp_path / f"{name}.yaml"


@pytest.mark.parametrize("negate", [0, 1])
def test_a_ros_map_marks_occupied_and_unknown_cells(tmp_path, negate):
    free, wall, unknown = (254, 0, 205) if not negate else (1, 255, 50)
    img = np.full((6, 8), free, np.uint8)
    img[0, 2:5] = wall  # the top row: the largest y
    img[5, 0] = unknown
    w = read_ros_map(_write_ros(tmp_path, img, negate))
    occ = w.grid.occupied[:, :, 0]
    expect = np.zeros((8, 6), bool)
    expect[2:5, 5] = True  # x 2..4 at the top (y = 5)
    expect[0, 0] = True  # unknown counts as occupied
    assert np.array_equal(occ, expect)
    assert np.allclose(w.grid.origin, [-2.0, -1.0, 0.0]) and w.grid.resolution == 0.5
    # the first wall cell's centre in the world
    assert w.grid.is_free(np.array([-2.0 + 2.25, -1.0 + 5.25, 0.25])) is False


# --------------------------------------------------------------------- GeoJSON
L_SHAPE = [[0, 0], [40, 0], [40, 10], [10, 10], [10, 40], [0, 40], [0, 0]]
BUILDINGS = [(L_SHAPE, 30.0), ([[60, 0], [80, 0], [80, 20], [60, 20], [60, 0]], 20.0),
             ([[0, 60], [20, 60], [20, 80], [0, 80], [0, 60]], 50.0)]
ORIGIN = [47.3977, 8.5456, 488.0]


def _write_geojson(path, lonlat=False):
    to_geo = enu_transformer(ORIGIN)[1]
    feats = []
    for ring, h in BUILDINGS:
        ring = np.array(ring, float)
        if lonlat:
            lon, lat = to_geo(ring[:, 0], ring[:, 1])
            ring = np.column_stack([lon, lat])
        feats.append({"type": "Feature", "properties": {"height": h},
                      "geometry": {"type": "Polygon", "coordinates": [ring.tolist()]}})
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


@pytest.mark.parametrize("lonlat", [False, True])
def test_geojson_buildings_are_prisms_in_local_metres_in_both_coordinate_forms(tmp_path, lonlat):
    path = _write_geojson(tmp_path / "b.geojson", lonlat)
    w = read_geojson(path, resolution=2.0, origin=ORIGIN if lonlat else None)
    assert len(w.prisms) == 3
    for pr, (ring, h) in zip(w.prisms, BUILDINGS):
        assert np.abs(pr.ring - np.array(ring[:-1], float)).max() < 1e-3 and pr.z_high == h
    # the grid covers each footprint: the L's arms are blocked, its inner corner free
    assert not w.grid.is_free(np.array([5.0, 35.0, 5.0])) and not w.grid.is_free(np.array([35.0, 5.0, 5.0]))
    assert w.grid.is_free(np.array([25.0, 25.0, 5.0]))


def test_the_clearance_is_to_the_polygon_not_its_bounding_box(tmp_path):
    import shapely

    w = read_geojson(_write_geojson(tmp_path / "b.geojson"), resolution=2.0)
    lim = Limits(h_min=5.0, h_max=40.0)
    tr = plan_route(w, [[30, 30, 10], [30, 120, 10]], lim)  # from the L's inner corner, out past it
    assert tr.report.ok, tr.report
    p = tr.sample(0.05)["p"]
    inside_bbox = (p[:, 0] < 40) & (p[:, 1] < 40)
    assert inside_bbox.any()  # it flies inside the L's bounding box ...
    poly = shapely.Polygon(L_SHAPE)
    dh = shapely.distance(shapely.points(p[:, :2]), poly)
    assert dh[inside_bbox].min() >= lim.inflation_radius  # ... and keeps its clearance to the L itself
    assert tr.report["clearance"].worst >= lim.inflation_radius
    ref = min(float(np.min(np.hypot(shapely.distance(shapely.points(p[:, :2]), shapely.Polygon(r)),
                                    np.maximum(p[:, 2] - h, 0.0)))) for r, h in BUILDINGS)
    assert tr.report["clearance"].worst == pytest.approx(ref, abs=0.05)  # the report's exact distance, sampled


def test_prism_distance_against_shapely():
    import shapely

    rng = np.random.default_rng(5)
    pr = Prism(np.array(L_SHAPE, float), 0.0, 30.0)
    q = rng.uniform([-20, -20, -5], [60, 60, 50], (500, 3))
    dh = shapely.distance(shapely.points(q[:, :2]), shapely.Polygon(L_SHAPE))
    dz = np.maximum(np.maximum(0.0 - q[:, 2], q[:, 2] - 30.0), 0.0)
    assert np.allclose(pr.distance(q), np.hypot(dh, dz), atol=1e-9)


# ------------------------------------------------------------- malformed maps
def _task(tmp_path, world):
    t = tmp_path / "task.json"
    t.write_text(json.dumps({"waypoints": [[1, 1, 1], [3, 3, 1]], "world": world}))
    return str(t)


@pytest.mark.parametrize("kind", ["movingai_truncated", "movingai_huge", "ros_no_image", "ros_bad_yaml",
                                  "ros_broken_image", "geojson_bad_json", "geojson_no_height", "movingai_missing"])
def test_a_malformed_map_exits_2_with_one_line_naming_the_file(tmp_path, capsys, kind):
    if kind == "movingai_truncated":
        (tmp_path / "m.map").write_text("type octile\nheight 4\nwidth 5\nmap\n.....\n..\n")
        world, name = {"movingai": "m.map"}, "m.map"
    elif kind == "movingai_huge":
        (tmp_path / "m.map").write_text("type octile\nheight 100000\nwidth 100000\nmap\n")
        world, name = {"movingai": "m.map"}, "m.map"
    elif kind == "movingai_missing":
        world, name = {"movingai": "nowhere.map"}, "nowhere.map"
    elif kind == "ros_no_image":
        (tmp_path / "r.yaml").write_text("image: gone.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n")
        world, name = {"ros_map": "r.yaml"}, "r.yaml"
    elif kind == "ros_bad_yaml":
        (tmp_path / "r.yaml").write_text("image: [unclosed\n")
        world, name = {"ros_map": "r.yaml"}, "r.yaml"
    elif kind == "ros_broken_image":
        (tmp_path / "r.pgm").write_bytes(b"P5\n8 6\n255\n\x00\x01")  # truncated pixels
        (tmp_path / "r.yaml").write_text("image: r.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n")
        world, name = {"ros_map": "r.yaml"}, "r.pgm"
    elif kind == "geojson_bad_json":
        (tmp_path / "b.geojson").write_text('{"type": "FeatureCollection", "features": [')
        world, name = {"geojson": "b.geojson"}, "b.geojson"
    else:
        (tmp_path / "b.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [L_SHAPE]}}]}))
        world, name = {"geojson": "b.geojson"}, "b.geojson"
    code = solve_main([_task(tmp_path, world), "-o", str(tmp_path / "out.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and name in err[0] and err[0].startswith("error:"), err
    assert not (tmp_path / "out.json").exists()


def test_a_map_option_that_is_not_one_is_named(tmp_path):
    with pytest.raises(InputError, match="world.seed"):
        from trajopt.maps import world_from_map

        world_from_map({"movingai": "x.map", "seed": 3})
