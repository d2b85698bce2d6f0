"""Flight-stack files out, each read back: the QGC .plan, the WPL file (by pymavlink), the PX4
setpoints in NED, the GeoJSON track; a hand-computed point for each convention."""

import json
import math

import numpy as np
import pytest

from trajopt.io import exports
from trajopt.maps import enu_transformer
from trajopt.solve import main as solve_main

ORIGIN = (47.3977, 8.5456, 488.0)
TASK = {"waypoints": [[5, 5, 1], [50, 50, 1.5], [95, 95, 1]], "world": "warehouse"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("exports")
    (d / "task.json").write_text(json.dumps(TASK))
    files = {k: str(d / f) for k, f in (("o", "out.json"), ("qgc", "m.plan"), ("wpl", "m.waypoints"), ("px4", "sp.csv"),
                                         ("geojson", "track.geojson"))}
    code = solve_main([str(d / "task.json"), "-o", files["o"], "--qgc", files["qgc"], "--wpl", files["wpl"],
                       "--px4", files["px4"], "--geojson", files["geojson"], "--origin", ",".join(map(str, ORIGIN)),
                       "--dt", "0.1"])
    assert code == 0
    return files, json.loads(open(files["o"]).read())


def _back_to_enu(lat, lon, alt_rel):
    e, n = enu_transformer(ORIGIN)[0](np.asarray(lon), np.asarray(lat))
    return np.column_stack([e, n, alt_rel])


def test_the_plan_file_maps_back_to_our_waypoints(exported):
    files, doc = exported
    plan = json.loads(open(files["qgc"]).read())
    assert plan["fileType"] == "Plan" and plan["mission"]["plannedHomePosition"] == list(ORIGIN)
    items = plan["mission"]["items"]
    assert all(it["command"] == 16 and it["frame"] == 3 for it in items)  # NAV_WAYPOINT, relative altitude
    lat, lon, alt = (np.array([it["params"][k] for it in items]) for k in (4, 5, 6))
    assert np.abs(_back_to_enu(lat, lon, alt) - np.array(doc["path"])).max() < 0.05


def test_pymavlink_loads_the_waypoint_file_with_the_same_points(exported):
    from pymavlink import mavwp

    files, doc = exported
    loader = mavwp.MAVWPLoader()
    n = loader.load(files["wpl"])
    assert n == len(doc["path"]) + 1  # home, then the path
    home = loader.wp(0)
    assert (home.x, home.y, home.z) == pytest.approx(ORIGIN, abs=1e-6)
    pts = [loader.wp(i) for i in range(1, n)]
    back = _back_to_enu([p.x for p in pts], [p.y for p in pts], [p.z for p in pts])
    assert np.abs(back - np.array(doc["path"])).max() < 0.05
    assert all(p.command == 16 and p.frame == 3 for p in pts)


def test_the_px4_setpoints_are_our_samples_in_ned(exported):
    files, doc = exported
    rows = np.loadtxt(files["px4"], delimiter=",", skiprows=1)
    s = doc["samples"]
    p, v, a = (np.array(s[k]) for k in ("p", "v", "a"))
    assert np.array_equal(rows[:, 0], np.rint(np.array(s["t"]) * 1e6))
    for cols, x in ((slice(1, 4), p), (slice(4, 7), v), (slice(7, 10), a)):
        assert np.allclose(rows[:, cols], np.column_stack([x[:, 1], x[:, 0], -x[:, 2]]), atol=2e-6)
    moving = np.hypot(v[:, 0], v[:, 1]) > 0.5
    assert np.allclose(np.cos(rows[moving, 10]), v[moving, 1] / np.hypot(v[moving, 0], v[moving, 1]), atol=1e-5)


def test_the_geojson_track_maps_back(exported):
    files, doc = exported
    gj = json.loads(open(files["geojson"]).read())
    line = np.array(gj["features"][0]["geometry"]["coordinates"])
    back = _back_to_enu(line[:, 1], line[:, 0], line[:, 2] - ORIGIN[2])
    assert np.abs(back - np.array(doc["samples"]["p"])).max() < 0.05
    names = [f["properties"]["name"] for f in gj["features"][1:]]
    assert names == ["waypoints[0]", "waypoints[1]", "waypoints[2]"]


def test_hand_computed_conventions():
    # on the equator one metre east is 1 / a radians of longitude (a = 6378137 m, WGS84)
    g = exports.to_geodetic([[1000.0, 0.0, 12.0]], (0.0, 0.0, 100.0))[0]
    assert g[0] == pytest.approx(0.0, abs=1e-9)
    assert g[1] == pytest.approx(math.degrees(1000.0 / 6378137.0), rel=1e-9)
    assert g[2] == pytest.approx(112.0)

    class East:  # flying east at 2 m/s, 3 m up: NED (0, t*2, -3), yaw pi/2
        duration = 1.0

        def sample(self, dt):
            t = np.array([0.0, 0.5, 1.0])
            return {"t": t, "p": np.column_stack([2 * t, 0 * t, 3 + 0 * t]), "v": np.tile([2.0, 0, 0], (3, 1)),
                    "a": np.zeros((3, 3))}

    rows = np.loadtxt(exports.px4_csv(East(), 0.5).splitlines()[1:], delimiter=",")
    assert np.allclose(rows[1], [500000, 0.0, 1.0, -3.0, 0.0, 2.0, 0.0, 0, 0, 0, math.pi / 2])


def test_the_mission_exports_take_off_and_land(tmp_path):
    plan = exports.qgc_plan(np.array([[0, 0, 0.0], [10, 0, 5], [20, 0, 0]]), ORIGIN, 5.0, delivery=True)
    assert [it["command"] for it in plan["mission"]["items"]] == [22, 16, 21]  # takeoff, waypoint, land


@pytest.mark.parametrize("args, field", [(["--qgc", "x.plan"], "--qgc"), (["--wpl", "x.txt"], "--wpl"),
                                         (["--qgc", "x.plan", "--origin", "91,0,0"], "--origin")])
def test_geodetic_files_need_a_valid_origin(tmp_path, capsys, args, field):
    (tmp_path / "task.json").write_text(json.dumps(TASK))
    code = solve_main([str(tmp_path / "task.json"), *[str(tmp_path / a) if a.endswith((".plan", ".txt")) else a
                                                       for a in args]])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0]
