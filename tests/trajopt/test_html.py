"""The interactive page: its figure data holds the obstacles, the decimated line (its worst
speed and lateral acceleration the trajectory's own) and the report; in headless Chromium it
renders without a JavaScript error."""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest

from constraints import Kinematics
from trajopt.io.browser import chromium, render_page
from trajopt.io.html import decimate, trajectory_page
from trajopt.solve import main as solve_main

ROOT = Path(__file__).resolve().parents[2]


def _figure_data(text: str) -> list:
    """The traces of the page's plotly figure, read from the HTML itself."""
    start = text.index("Plotly.newPlot(")
    k = text.index("[", start)
    data, _ = json.JSONDecoder().raw_decode(text[k:])
    return data


def _arr(v) -> np.ndarray:
    """A trace's array as plotly writes it: a list, or a typed array {"dtype", "bdata"[, "shape"]}."""
    if isinstance(v, dict) and "bdata" in v:
        a = np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
        shape = v.get("shape")
        return a.reshape([int(n) for n in str(shape).split(",")]) if shape else a
    return np.asarray(v, float)


def _check_page(text, traj, boxes, dt=0.05):
    data = _figure_data(text)
    meshes = [d for d in data if d["type"] == "mesh3d"]
    assert sum(len(_arr(m["x"])) for m in meshes) == 8 * len(boxes)  # every box, 8 corners each
    line = next(d for d in data if d["type"] == "scatter3d" and d["name"] == "trajectory")
    s = traj.sample(dt)
    k = Kinematics(s["v"], s["a"])
    custom = _arr(line["customdata"]).reshape(-1, 4)  # t, speed, lateral, swing per point
    assert custom[:, 1].max() == pytest.approx(k.speed.max(), abs=1e-6)
    assert custom[:, 2].max() == pytest.approx(k.lateral_acceleration.max(), abs=1e-6)
    n = len(_arr(line["x"]))
    assert n == len(custom) and (n < len(s["t"]) or len(s["t"]) <= 4000)
    table = re.findall(r"<tr><td>(\w+)</td>", text)
    assert set(table) == set(traj.report)
    report = json.loads(re.search(r"<script type='application/json' id='trajopt-data'>(.*?)</script>", text).group(1))
    assert set(report["report"]) == set(traj.report)


def test_the_warehouse_page_holds_the_obstacles_the_line_and_the_report(tmp_path):
    page = tmp_path / "w.html"
    assert solve_main([str(ROOT / "examples" / "warehouse.json"), "-o", str(tmp_path / "w.json"), "--html", str(page)]) == 0
    from trajopt.io.task import read_task, solve

    sol = solve(read_task(str(ROOT / "examples" / "warehouse.json")))
    _check_page(page.read_text(), sol.trajectory, sol.world.boxes)


@pytest.fixture(scope="module")
def mission_page(tmp_path_factory):
    from trajopt import worlds
    from trajopt.mission import plan_mission

    m = plan_mission(worlds.delivery())
    world = worlds.delivery()
    text = trajectory_page(m.trajectory, world, m.limits, m.points, columns=m.columns, title="mission")
    path = tmp_path_factory.mktemp("page") / "mission.html"
    path.write_text(text)
    return path, m, world


def test_the_mission_page_is_light_and_holds_its_data(mission_page):
    path, m, world = mission_page
    assert path.stat().st_size < 10 * 2**20
    _check_page(path.read_text(), m.trajectory, world.boxes)


def test_decimation_keeps_each_quantitys_worst_sample():
    rng = np.random.default_rng(2)
    vals = {k: rng.random(50_000) for k in ("a", "b")}
    idx = decimate(vals, 50_000, max_points=3000)
    assert len(idx) <= 3 * 3000 and idx[0] == 0 and idx[-1] == 49_999
    for v in vals.values():
        assert int(np.argmax(v)) in set(idx.tolist())


@pytest.mark.skipif(chromium() is None, reason="no chromium on this machine (.ci/run installs Debian's chromium)")
def test_the_mission_page_renders_in_headless_chromium(mission_page, tmp_path):
    import imageio.v3 as iio

    path, _, _ = mission_page
    ok, errors = render_page(path, tmp_path / "shot.png")
    assert ok and errors == []
    img = iio.imread(tmp_path / "shot.png").astype(float)
    assert img.std() > 10.0  # not a blank page
    assert (np.abs(np.diff(img[..., :3], axis=1)).sum(axis=2) > 30).mean() > 0.005  # drawn lines and edges
