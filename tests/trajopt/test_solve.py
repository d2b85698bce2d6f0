"""python -m trajopt.solve: the examples end to end, re-checked from the JSON alone; malformed
tasks exit 2 with one line and no file; impossible ones exit 3."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trajopt.solve import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def _run(tmp_path, capsys, task, *extra):
    if isinstance(task, dict):
        path = tmp_path / "task.json"
        path.write_text(json.dumps(task))
    else:
        path = task
    out = tmp_path / "out.json"
    code = main([str(path), "-o", str(out), *extra])
    err = capsys.readouterr().err
    return code, out, err


def _recheck(doc, dt):
    """What anyone can verify with numpy from the output alone."""
    s = doc["samples"]
    t, p, v, a = (np.asarray(s[k], float) for k in ("t", "p", "v", "a"))
    assert t[0] == 0.0 and t[-1] == pytest.approx(doc["duration_s"])
    assert np.allclose(np.diff(t)[:-1], dt) and 0 < np.diff(t)[-1] <= dt + 1e-9
    # positions follow from velocities, velocities from accelerations (trapezoid rule)
    h = np.diff(t)[:, None]
    assert np.abs(p[1:] - p[:-1] - 0.5 * h * (v[1:] + v[:-1])).max() < 1e-3
    assert np.abs(v[1:] - v[:-1] - 0.5 * h * (a[1:] + a[:-1])).max() < 1e-3
    lim = doc["limits"]
    assert set(lim) >= {"v_max", "a_max", "jerk_max", "a_lat_max", "yaw_rate_max_deg", "gamma_max_deg", "h_min",
                        "h_max", "r_min", "range_max", "safety_distance", "uav_size"}
    assert np.linalg.norm(v, axis=1).max() <= lim["v_max"] * (1 + 1e-6)
    assert p[:, 2].min() >= lim["h_min"] - 1e-6 and p[:, 2].max() <= lim["h_max"] + 1e-6
    assert all(c["ok"] for c in doc["constraints"].values())
    assert np.allclose(p[0], doc["waypoints"][0], atol=1e-6) and np.allclose(p[-1], doc["waypoints"][-1], atol=1e-6)
    if "world" in doc:
        boxes = np.asarray(doc["world"]["boxes"], float)
        d = np.maximum(np.maximum(boxes[None, :, :3] - p[:, None], p[:, None] - boxes[None, :, 3:]), 0)
        radius = 0.5 * np.linalg.norm(lim["uav_size"]) + lim["safety_distance"]
        assert np.linalg.norm(d, axis=2).min() >= radius - 1e-6


@pytest.mark.parametrize("name", ["free_space", "warehouse"])
def test_examples_end_to_end(tmp_path, capsys, name):
    code, out, err = _run(tmp_path, capsys, EXAMPLES / f"{name}.json", "--csv", str(tmp_path / "s.csv"),
                          "--plot", str(tmp_path / "f.png"), "--dt", "0.02")
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["status"] == "success" and doc["planning_time_s"] > 0
    assert set(doc["metrics"]) >= {"L", "N", "T", "S", "C", "A"}
    _recheck(doc, 0.02)
    csv = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    assert (tmp_path / "s.csv").read_text().splitlines()[0] == "t,x,y,z,vx,vy,vz,ax,ay,az"
    assert csv.shape == (len(doc["samples"]["t"]), 10)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("task, field", [
    ({}, "waypoints"),
    ({"waypoints": [[0, 0, 1]]}, "waypoints"),
    ({"waypoints": [[0, 0, 1], [1, "a", 1]]}, r"waypoints\[1\]"),
    ({"waypoints": [[0, 0, 1], [5, 0, 1]], "limits": {"v_maxx": 3}}, "limits.v_maxx"),
    ({"waypoints": [[0, 0, 1], [5, 0, 1]], "limits": {"v_max": -1}}, "limits.v_max"),
    ({"waypoints": [[0, 0, 1], [5, 0, 1]], "world": "moon"}, "world"),
    ({"waypoints": [[5, 5, 1], [95, 95, 1]], "world": "warehouse", "planner": {"algorithm": "hybrid", "lamda": 1}}, "lamda"),
    ({"waypoints": [[0, 0, 1], [5, 0, 1]], "extra": 1}, "extra"),
])
def test_malformed_tasks_exit_2_with_one_line_and_no_file(tmp_path, capsys, task, field):
    code, out, err = _run(tmp_path, capsys, task)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    import re

    assert re.search(field, err), err
    assert not out.exists() and not list(tmp_path.glob(".trajopt-*"))


def test_not_json_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{ waypoints: oops")
    code, out, err = _run(tmp_path, capsys, bad)
    assert code == 2 and "not valid JSON" in err and not out.exists()


@pytest.mark.parametrize("task, why", [
    ({"waypoints": [[5, 5, 1], [20, 10, 1]], "world": "warehouse"}, "inside an obstacle"),
    ({"waypoints": [[0, 0, 1], [20, 0, 8]], "limits": {"h_min": 0.5, "h_max": 4.5}}, "altitude"),
    ({"waypoints": [[3.5, 3.5, 1.5], [16.5, 3.5, 1.5]],
      "world": {"size": [20, 20, 5], "boxes": [[10, 0, 0, 11, 20, 5]]}}, "no path"),
])
def test_impossible_tasks_exit_3(tmp_path, capsys, task, why):
    code, out, err = _run(tmp_path, capsys, task)
    assert code == 3 and why in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_module_entry_point_and_help():
    r = subprocess.run([sys.executable, "-m", "trajopt.solve", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "waypoints" in r.stdout and "Exit status" in r.stdout
    r = subprocess.run([sys.executable, "-m", "trajopt.solve", "missing.json"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "cannot read" in r.stderr and "Traceback" not in r.stderr


def test_a_failed_write_leaves_no_file(tmp_path, capsys):
    (tmp_path / "adir").mkdir()
    out = tmp_path / "p.json"
    code = main([str(EXAMPLES / "free_space.json"), "-o", str(out), "--plot", str(tmp_path / "adir")])
    err = capsys.readouterr().err
    assert code == 2 and "--plot" in err and not out.exists()


def test_without_output_the_json_goes_to_stdout_alone(tmp_path, capsys):
    code = main([str(EXAMPLES / "free_space.json"), "--dt", "0.5"])
    cap = capsys.readouterr()
    assert code == 0 and json.loads(cap.out)["status"] == "success" and "trajopt:" in cap.err


def test_too_many_samples_is_an_input_error(tmp_path, capsys):
    code, out, err = _run(tmp_path, capsys, {"waypoints": [[0, 0, 1], [20, 0, 1]]}, "--dt", "1e-6")
    assert code == 2 and "--dt" in err and not out.exists()


def test_two_outputs_on_one_file_and_huge_numbers_are_input_errors(tmp_path, capsys):
    code = main([str(EXAMPLES / "free_space.json"), "-o", str(tmp_path / "a.json"), "--csv", str(tmp_path / "a.json")])
    assert code == 2 and "--csv" in capsys.readouterr().err and not (tmp_path / "a.json").exists()
    code, out, err = _run(tmp_path, capsys, {"waypoints": [[0, 0, 1], [10**400, 0, 1]]})
    assert code == 2 and "waypoints[1]" in err and len(err.strip().splitlines()) == 1
