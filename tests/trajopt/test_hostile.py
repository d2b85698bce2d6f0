"""Hostile input, budgets and batches: every input gets exit 0, 2 or 3 with one line and no
traceback; a time limit and a memory cap stop work cleanly; batches lose nothing."""

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from constraints import InfeasibleError, InputError, Limits
from trajopt.solve import main as solve_main

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable
#: a refusal before any work takes well under 2 s (docs/budgets.md); the tests allow 10 s so that a
#: loaded machine cannot fail them, while a refusal after the work (tens of seconds) still does
REFUSED_QUICKLY_S = 10.0


def _run(task_bytes: bytes, *args):
    """(exit status, standard error lines, the output file's document or None)."""
    with tempfile.TemporaryDirectory() as d:
        task, out = Path(d) / "task.json", Path(d) / "out.json"
        task.write_bytes(task_bytes)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = solve_main([str(task), "-o", str(out), *args])
        doc = json.loads(out.read_text()) if out.exists() else None
        return code, err.getvalue().strip().splitlines(), doc


def _recheck(doc):
    """An exit-0 output re-checked with numpy alone: positions integrate the velocities,
    velocities the accelerations, the speed and acceleration bounds hold, the clearance to the
    output's obstacle boxes."""
    s = doc["samples"]
    t, p, v, a = (np.array(s[k], float) for k in ("t", "p", "v", "a"))
    dt = np.diff(t)[:, None]
    assert np.abs(np.diff(p, axis=0) - 0.5 * (v[1:] + v[:-1]) * dt).max() < 1e-2
    assert np.abs(np.diff(v, axis=0) - 0.5 * (a[1:] + a[:-1]) * dt).max() < 5e-2
    lim = doc["limits"]
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 1e-6
    tangential = np.abs(np.einsum("ij,ij->i", a[moving], v[moving]) / speed[moving])
    lateral = np.linalg.norm(np.cross(v[moving], a[moving]), axis=1) / speed[moving]
    # the bounds of the report: speed, acceleration along the path, lateral acceleration (on
    # these 0.05 s samples, which fall between the report's own; 1e-3 for the peaks between)
    assert speed.max() <= lim["v_max"] * (1 + 1e-3)
    assert tangential.max() <= lim["a_max"] * (1 + 1e-3)
    assert lateral.max() <= lim["a_lat_max"] * (1 + 1e-3)
    boxes = np.array(doc.get("world", {}).get("boxes", []), float).reshape(-1, 6)
    if len(boxes):
        d = np.maximum(np.maximum(boxes[None, :, :3] - p[:, None], p[:, None] - boxes[None, :, 3:]), 0.0)
        assert np.linalg.norm(d, axis=2).min() >= 0.5  # the bounding sphere at least


points = st.lists(st.tuples(st.floats(0, 60), st.floats(0, 60), st.floats(1, 10)), min_size=2, max_size=4)
json_values = st.recursive(st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats(allow_nan=False)
                           | st.text(max_size=8),
                           lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
                           max_leaves=12)
FIELDS = ["waypoints", "world", "limits", "planner", "mission", "time_limit_s", "junk"]


@st.composite
def tasks(draw):
    kind = draw(st.sampled_from(["valid", "mutated", "json", "bytes"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "json":
        return json.dumps(draw(json_values)).encode()
    pts = [list(q) for q in draw(points)]
    task = {"waypoints": pts, "limits": {"h_min": 0.5, "h_max": 20.0}}
    if kind == "mutated":
        task[draw(st.sampled_from(FIELDS))] = draw(json_values)
    return json.dumps(task).encode()


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(tasks())
@example(b'{"waypoints": [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], "world": {"\\u001e": null}}')  # a field named with a separator
def test_every_task_gets_0_2_or_3_one_line_no_traceback(task):
    code, err, doc = _run(task)
    assert code in (0, 2, 3), err
    assert len(err) == 1 and "Traceback" not in err[0], err
    if code:
        assert doc is None
    else:
        _recheck(doc)


def test_not_text_deep_json_and_a_huge_city_are_input_errors():
    for blob, words in ((b"\xff\xfe\x00\x01", "UTF-8"), (b"[" * 10000 + b"]" * 10000, "nested"),
                        (json.dumps({"waypoints": [[100, 100, 30], [900, 900, 30]],
                                     "world": {"scenario": "city", "n_buildings": 3_000_000_000}}).encode(), "n_buildings")):
        t0 = time.perf_counter()
        code, err, doc = _run(blob)
        assert code == 2 and len(err) == 1 and words in err[0] and doc is None
        assert time.perf_counter() - t0 < REFUSED_QUICKLY_S


def test_limits_beyond_any_vehicle_are_input_errors():
    for key, value in (("v_max", 1e9), ("a_max", 1e6), ("jerk_max", 1e12)):
        code, err, doc = _run(json.dumps({"waypoints": [[0, 0, 1], [10, 0, 1]], "limits": {key: value}}).encode())
        assert code == 2 and f"limits.{key}" in err[0] and doc is None


def test_too_many_waypoints_or_samples_are_refused_before_any_work():
    many = json.dumps({"waypoints": [[i, 0, 1] for i in range(20_001)]}).encode()
    code, err, _ = _run(many)
    assert code == 2 and "at most 10000" in err[0]
    far = json.dumps({"waypoints": [[0, 0, 1], [3e7, 0, 1]]}).encode()  # 6e6 s at 5 m/s
    t0 = time.perf_counter()
    code, err, _ = _run(far)
    assert code == 2 and "samples" in err[0] and time.perf_counter() - t0 < REFUSED_QUICKLY_S


def test_the_time_limit_stops_within_a_second_with_exit_3_and_no_file():
    # a 14-point city route takes about 4 s (the mission, 0.5 s warm, no longer outlasts a 0.5 s limit)
    task = _task(world="city", waypoints=_city_route(14))
    t0 = time.perf_counter()
    code, err, doc = _run(task, "--time-limit", "0.5")
    elapsed = time.perf_counter() - t0
    assert code == 3 and len(err) == 1 and "time limit 0.5 s reached in" in err[0] and doc is None
    assert elapsed < 0.5 + 1.0 + 0.5  # the limit, the second allowed, reading the task
    # the task's own limit; the mission's search and corridors alone take longer than 0.05 s
    code, err, doc = _run(json.dumps({"world": "delivery", "time_limit_s": 0.05}).encode())
    assert code == 3 and "time limit 0.05 s" in err[0]


def test_a_grid_over_the_memory_cap_is_refused_without_allocating_it(tmp_path):
    # 1.6e9 cells: 25.6 GB to plan on, over the 1 GiB cap; under an address-space limit of 3 GB
    # the process would die allocating even the grid's 1.6 GB of bools
    task = tmp_path / "big.json"
    task.write_text(json.dumps({"waypoints": [[1, 1, 1], [300, 300, 5]],
                                "world": {"size": [400, 400, 10], "resolution": 0.1}}))
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30)); "
            "from trajopt.solve import main; sys.exit(main(sys.argv[1:]))")
    env = dict(os.environ, TRAJOPT_MEMORY_CAP_GIB="1")
    t0 = time.perf_counter()
    r = subprocess.run([PY, "-c", code, str(task), "-o", str(tmp_path / "o.json")], capture_output=True, text=True,
                       env=env, timeout=120, cwd=ROOT)
    assert r.returncode == 2, r.stderr
    assert "memory cap of 1 GiB" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.json").exists()
    assert time.perf_counter() - t0 < 30


def test_an_internal_error_says_it_is_a_bug(monkeypatch, capsys, tmp_path):
    from trajopt.io import cli

    monkeypatch.setattr(cli, "solve", lambda *a, **k: 1 / 0)
    (tmp_path / "t.json").write_text(json.dumps({"waypoints": [[0, 0, 1], [5, 0, 1]]}))
    assert cli.main(["solve", str(tmp_path / "t.json")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a bug in trajopt" in err[0] and "ZeroDivisionError" in err[0]


@pytest.mark.parametrize("call", [
    lambda: __import__("trajopt").optimize(np.array([[0, 0, 1], [np.nan, 1, 1]]), Limits()),
    lambda: __import__("trajopt").optimize(np.array([[0, 0, 1], [np.inf, 1, 1]]), Limits()),
    lambda: __import__("trajopt").optimize(np.zeros((3, 2)), Limits()),
    lambda: __import__("trajopt").optimize("abc", Limits()),
    lambda: __import__("trajopt").optimize([[0, 0, 1], [5, 0, 1]], Limits(), time_limit_s=-1),
])
def test_library_calls_reject_bad_arrays_naming_the_argument(call):
    with pytest.raises(InputError) as e:
        call()
    assert str(e.value).split(":")[0].split("[")[0] in ("waypoints", "time_limit_s")


# ------------------------------------------------------------------------- batches
def _good(i):
    return {"waypoints": [[0, 0, 2], [10 + i, 0, 2], [10 + i, 8, 3]], "limits": {"h_min": 0.5, "h_max": 20}}


def _write_batch(d: Path, n_good=40, n_bad=5, n_impossible=5, prefix="t"):
    d.mkdir(parents=True, exist_ok=True)
    for i in range(n_good):
        (d / f"{prefix}good{i:02d}.json").write_text(json.dumps(_good(i)))
    for i in range(n_bad):
        (d / f"{prefix}bad{i}.json").write_text(['{"waypoints": [[0, 0]]}', "not json", '{"world": 3}', "[]",
                                                 '{"waypoints": [[0,0,1],[1,1,1]], "junk": 1}'][i])
    for i in range(n_impossible):  # a waypoint inside a box
        (d / f"{prefix}impossible{i}.json").write_text(json.dumps({
            "waypoints": [[1, 1, 1], [5 + i, 5, 1]], "world": {"size": [20, 20, 5], "boxes": [[4, 4, 0, 8, 8, 5]]}}))


def _log(out: Path) -> list:
    return [json.loads(line) for line in (out / "batch.jsonl").read_text().splitlines()]


def test_a_batch_of_50_with_5_bad_and_5_impossible_gives_40_results_and_50_lines(tmp_path, capsys):
    _write_batch(tmp_path / "tasks")
    out = tmp_path / "out"
    code = solve_main(["--batch", str(tmp_path / "tasks"), "--out", str(out)])
    assert code == 2  # the worst: bad input
    rows = _log(out)
    assert len(rows) == 50 and len({r["name"] for r in rows}) == 50
    assert sorted(r["exit"] for r in rows) == [0] * 40 + [2] * 5 + [3] * 5
    assert len(list(out.glob("*good*.json"))) == 40 and not list(out.glob("*bad*.json"))
    assert not list(out.glob(".trajopt-*"))
    again = solve_main(["--batch", str(tmp_path / "tasks"), "--out", str(out)])
    assert again == 2 and "40 already done (skipped)" in capsys.readouterr().err
    assert len(_log(out)) == 60  # only the 10 without a result ran again


def test_a_batch_killed_half_way_and_rerun_runs_no_task_twice(tmp_path):
    # 80 tasks of a few milliseconds, the log watched every 10 ms: with 30 and 50 ms a busy
    # machine let the batch finish before the signal came (once in 30 runs)
    n = 80
    _write_batch(tmp_path / "tasks", n_good=n, n_bad=0, n_impossible=0)
    out = tmp_path / "out"
    cmd = [PY, "-m", "trajopt.solve", "--batch", str(tmp_path / "tasks"), "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (out / "batch.jsonl").exists() and len((out / "batch.jsonl").read_text().splitlines()) >= 5:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    first = _log(out)  # every line whole
    assert 5 <= len(first) < n and not list(out.glob(".trajopt-*"))
    # a task's result is on disk exactly when its line is in the log
    assert sorted(p.stem for p in out.glob("tgood*.json")) == sorted(r_["name"] for r_ in first)
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and f"{len(first)} already done (skipped)" in r.stderr
    rows = _log(out)
    assert sorted(r_["name"] for r_ in rows) == sorted(f"tgood{i:02d}" for i in range(n))  # each once
    assert len(list(out.glob("tgood*.json"))) == n


def test_two_processes_writing_into_one_folder_both_succeed(tmp_path):
    _write_batch(tmp_path / "a", n_good=12, n_bad=0, n_impossible=0, prefix="a")
    _write_batch(tmp_path / "b", n_good=12, n_bad=0, n_impossible=0, prefix="b")
    out = tmp_path / "out"
    procs = [subprocess.Popen([PY, "-m", "trajopt.solve", "--batch", str(tmp_path / k), "--out", str(out)], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for k in ("a", "b")]
    assert [p.wait(timeout=300) for p in procs] == [0, 0]
    rows = _log(out)
    assert len(rows) == 24 and all(r["exit"] == 0 for r in rows)
    assert len(list(out.glob("*.json"))) == 24 + 0 and not list(out.glob(".trajopt-*"))
    for f in out.glob("*good*.json"):
        assert json.loads(f.read_text())["status"] == "success"
    assert math.isfinite(sum(r["planning_time_s"] for r in rows))


@pytest.mark.parametrize("call, field", [
    (lambda w: __import__("trajopt").plan_route(w, [[5, 5, 1], [np.nan, 5, 1]], Limits()), "waypoints[1]"),
    (lambda w: __import__("trajopt").plan_route(w, "abc", Limits()), "waypoints"),
    (lambda w: __import__("trajopt").plan_route(w, [[5, 5, 1], [6, 5]], Limits()), "waypoints"),
    (lambda w: __import__("search").plan(w.grid, "x", [5, 5, 1], "astar"), "start"),
    (lambda w: __import__("search").plan(w.grid, [5, 5, 1], [np.inf, 5, 1], "astar"), "goal"),
    (lambda w: __import__("trajopt.maps", fromlist=["read_movingai"]).read_movingai(123), "path"),
    (lambda w: __import__("trajopt.maps", fromlist=["read_geojson"]).read_geojson(None), "path"),
])
def test_routes_plans_and_readers_name_a_bad_argument(warehouse_world, call, field):
    with pytest.raises(InputError) as e:
        call(warehouse_world)
    assert str(e.value).startswith(field)


# ------------------------------------------------------------------ found by the hostile review
def _task(**task) -> bytes:
    return json.dumps(task).encode()


@pytest.mark.parametrize("z", [0.0, 0.7, 1.0])
def test_a_2d_world_flies_at_the_waypoints_altitude_wherever_it_is_in_the_layer(z):
    world = {"size": [40, 40, 1], "resolution": 1, "boxes": [[10, 0, 0, 12, 30, 1]]}
    code, err, doc = _run(_task(world=world, waypoints=[[2, 2, z], [30, 5, z], [5, 35, z]]))
    assert code == 0, err
    assert np.allclose(np.array(doc["samples"]["p"])[:, 2], z)


def test_a_path_that_changes_altitude_on_a_2d_map_is_an_input_error_naming_the_point():
    from search.grid import OccupancyGrid
    from trajopt.corridor import build_corridor

    grid = OccupancyGrid(np.zeros((20, 20), bool), 1.0)
    with pytest.raises(InputError) as e:
        build_corridor(grid, [[1, 1, 0.5], [5, 5, 0.5], [9, 9, 0.8]])
    assert str(e.value).startswith("path[2]")


@pytest.mark.parametrize("params, words", [
    ({"range": "abc"}, "planner.planner_params.range: expected a number"),
    ({"range": [1]}, "planner.planner_params.range: expected a number"),
    ({"range": -3}, "planner.planner_params.range: expected a number >= 0"),
    ({"goal_bias": 5}, "planner.planner_params.goal_bias: expected a fraction"),
    ({"goal_bias": True}, "planner.planner_params.goal_bias: expected a number"),
    ({"tree_pruning": 1}, "planner.planner_params.tree_pruning: expected true or false"),
])
def test_ompl_planner_params_are_checked_against_the_setters_types(params, words):
    task = _task(world="warehouse", waypoints=[[5, 5, 1], [50, 50, 1.5]],
                 planner={"algorithm": "rrt_star", "planner_params": params})
    code, err, doc = _run(task)
    assert code == 2 and err[0].startswith("error: " + words), err


@pytest.mark.parametrize("planner, field", [
    ({"algorithm": "ga", "generations": 10**8}, "planner.generations"),
    ({"algorithm": "ga", "population": 10**5}, "planner.population"),
    ({"algorithm": "ga", "population": 5000, "generations": 5000}, "planner.generations"),
    ({"algorithm": "pso", "iterations": 10**8}, "planner.iterations"),
    ({"algorithm": "aco", "iterations": 10**8}, "planner.iterations"),
    ({"algorithm": "aco", "ants": 1000, "iterations": 100_000}, "planner.iterations"),
    ({"algorithm": "aco", "max_steps": 10**9}, "planner.max_steps"),
    ({"algorithm": "rrt_star", "iterations": 10**8}, "planner.iterations"),
    ({"algorithm": "rrt_star", "time_limit_s": 1e12}, "planner.time_limit_s"),
    ({"algorithm": "enhanced_apf", "max_iter": 10**8}, "planner.max_iter"),
])
def test_planner_work_beyond_the_caps_is_refused_at_once(planner, field):
    t0 = time.perf_counter()
    code, err, _ = _run(_task(world="warehouse", waypoints=[[5, 5, 1], [50, 50, 1.5]], planner=planner))
    assert code == 2 and err[0].startswith(f"error: {field}"), err
    assert time.perf_counter() - t0 < REFUSED_QUICKLY_S


@pytest.mark.parametrize("planner", [{"algorithm": "aco", "ants": 10, "iterations": 1_000_000},
                                     # one iteration of 1000 ants alone takes 7.5 s: the clock is read between groups of ants
                                     {"algorithm": "aco", "ants": 1000, "iterations": 10_000, "alpha": 0, "beta": 0,
                                      "max_steps": 50_000},
                                     {"algorithm": "ga", "population": 1000, "generations": 9000}])
def test_a_long_metaheuristic_stops_at_the_time_limit(planner):
    t0 = time.perf_counter()
    code, err, doc = _run(_task(world="warehouse", waypoints=[[5, 5, 1], [95, 95, 1]], planner=planner),
                          "--time-limit", "1")
    assert code == 3 and "time limit 1 s reached in search" in err[0] and doc is None, err
    assert time.perf_counter() - t0 < 1.0 + 1.0 + 0.5


def _city_route(n, seed=2, lo=600.0, hi=1000.0):
    """n free points at 30 m in the city, seeded."""
    from trajopt.worlds import world_from_spec

    grid = world_from_spec("city").grid.inflate(2.0)
    rng, pts = np.random.default_rng(seed), []
    while len(pts) < n:
        p = np.array([rng.uniform(lo, hi), rng.uniform(lo, hi), 30.0])
        if not grid.occupied[tuple(grid.world_to_cell(p))]:
            pts.append(p.round(1).tolist())
    return pts


def test_the_time_limit_holds_inside_one_long_solver_call():
    # 14 city points: the corridor QP and the NLP take seconds each in one call of C code; the
    # solvers get the time left as their own limit
    task = _task(world="city", waypoints=_city_route(14))
    for limit in (1.0, 1.5):  # the route takes about 4 s
        t0 = time.perf_counter()
        code, err, doc = _run(task, "--time-limit", str(limit))
        assert code == 3 and len(err) == 1 and f"time limit {limit:g} s reached in" in err[0] and doc is None, err
        assert time.perf_counter() - t0 < limit + 1.0 + 0.5


def test_waypoints_farther_apart_than_the_range_are_refused_before_any_search():
    t0 = time.perf_counter()
    code, err, _ = _run(_task(world="city", waypoints=_city_route(40, lo=50, hi=1950)))
    assert code == 3 and "range: the waypoints are" in err[0] and "15000 m" in err[0], err
    assert time.perf_counter() - t0 < REFUSED_QUICKLY_S


def test_limits_that_make_the_flight_endless_are_refused_without_the_memory_for_it(tmp_path):
    # jerk_max 1e-15 m/s^3: the fastest timing of the curve takes 1e6 s (a_lat_max 1e-12 once made
    # the smoothing's arrays for such a timing take 24 GB). Under a 3 GB address space the
    # refusal must come first
    task = tmp_path / "t.json"
    task.write_text(json.dumps({"waypoints": [[0, 0, 1], [20, 0, 1], [20, 20, 1]], "limits": {"jerk_max": 1e-15}}))
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30)); "
            "from trajopt.solve import main; sys.exit(main(sys.argv[1:]))")
    r = subprocess.run([PY, "-c", code, str(task), "-o", str(tmp_path / "o.json")], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert r.returncode == 3 and "the fastest timing of the curve under the limits takes" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("limits, words", [
    ({"a_lat_max": 1e-12}, "limits.a_lat_max 1e-12 m/s^2 is below 0.125 m/s^2"),
    ({"yaw_rate_max_deg": 1e-9}, "limits.yaw_rate_max_deg 1e-09 deg/s is below 14.3 deg/s"),
    ({"a_max": 1e-9}, "waypoints: 40 m of path takes at least 4e+05 s"),
])
def test_bounds_met_only_below_the_judging_speed_or_flights_too_slow_to_sample_are_input_errors(limits, words):
    # a heading-rate bound of 1e-9 deg/s was once met by flying the corners at 0.42 m/s, where
    # it is not judged: its letter, not its intent
    code, err, _ = _run(_task(waypoints=[[0, 0, 1], [20, 0, 1], [20, 20, 1]], limits=limits))
    assert code == 2 and err[0].startswith("error: " + words), err


def test_a_mission_too_slow_to_sample_is_refused_before_any_search():
    t0 = time.perf_counter()
    code, err, _ = _run(_task(world="delivery", limits={"v_max": 0.001}))
    assert code == 2 and err[0].startswith("error: limits.v_max:") and "samples" in err[0], err
    assert time.perf_counter() - t0 < REFUSED_QUICKLY_S


def test_improved_astar_checks_its_search_states_against_the_memory_cap():
    # 3.2 M cells: 77 MB of grid (under 1 GiB) but 2.6 GB of states (41 incoming moves a cell)
    from constraints.budget import GIB, set_memory_cap
    from search import plan
    from search.grid import OccupancyGrid

    grid = OccupancyGrid(np.zeros((400, 400, 20), bool), 1.0)
    set_memory_cap(GIB)
    try:
        with pytest.raises(InputError) as e:
            plan(grid, [1.5, 1.5, 2.5], [398.5, 398.5, 15.5], "improved_astar")
    finally:
        set_memory_cap(None)
    assert "improved A*'s" in str(e.value) and "memory cap of 1 GiB" in str(e.value)


@pytest.mark.parametrize("n, words", [(401, "at most 400"), (390, "the 2000 m city is full")])
def test_a_city_with_more_buildings_than_fit_is_refused_within_two_seconds(n, words):
    t0 = time.perf_counter()
    code, err, _ = _run(_task(world={"scenario": "city", "n_buildings": n}, waypoints=[[100, 100, 30], [900, 900, 30]]))
    assert code == 2 and "n_buildings" in err[0] and words in err[0], err
    assert time.perf_counter() - t0 < REFUSED_QUICKLY_S


def test_a_batch_replans_a_task_changed_since_its_result_and_logs_entries_that_are_not_tasks(tmp_path, capsys):
    tasks, out = tmp_path / "tasks", tmp_path / "out"
    _write_batch(tasks, n_good=3, n_bad=0, n_impossible=0)
    (tasks / "folder.json").mkdir()  # a folder named like a task
    (tasks / "dangling.json").symlink_to(tmp_path / "nowhere.json")
    assert solve_main(["--batch", str(tasks), "--out", str(out)]) == 2
    rows = {r["name"]: r for r in _log(out)}
    assert rows["folder"]["exit"] == 2 and "not a regular file" in rows["folder"]["message"]
    assert rows["dangling"]["exit"] == 2 and "cannot read" in rows["dangling"]["message"]
    first = json.loads((out / "tgood01.json").read_text())
    (tasks / "tgood01.json").write_text(json.dumps(_good(20)))  # changed after its result
    capsys.readouterr()
    assert solve_main(["--batch", str(tasks), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "2 already done (skipped), 1 changed since their result (planned again)" in err
    again = json.loads((out / "tgood01.json").read_text())
    assert again["waypoints"] == _good(20)["waypoints"] != first["waypoints"]
    assert [r["name"] for r in _log(out)[5:]] == sorted(["dangling", "folder", "tgood01"])


def test_a_batch_runs_on_a_dask_cluster_and_this_process_writes_the_results(tmp_path):
    from dask.distributed import LocalCluster

    tasks, out = tmp_path / "tasks", tmp_path / "out"
    _write_batch(tasks, n_good=4, n_bad=1, n_impossible=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        code = solve_main(["--batch", str(tasks), "--out", str(out), "--scheduler", cluster.scheduler_address])
    assert code == 2
    rows = _log(out)
    assert sorted(r["exit"] for r in rows) == [0, 0, 0, 0, 2, 3]
    for r in rows:
        assert (r["output"] is not None) == (r["exit"] == 0)
    assert len(list(out.glob("tgood*.json"))) == 4 and not list(out.glob(".trajopt-*"))
    assert solve_main(["--scheduler", "tcp://x:1", str(tasks / "tgood00.json")]) == 2


@pytest.mark.parametrize("task, field", [
    ({"world": {"size": [20, 20, 5], "resolution": "1"}, "waypoints": [[1, 1, 1], [10, 10, 2]]}, "world.resolution"),
    ({"world": {"size": [20, 20, 5], "resolution": True}, "waypoints": [[1, 1, 1], [10, 10, 2]]}, "world.resolution"),
    ({"world": {"size": ["20", 20, 5]}, "waypoints": [[1, 1, 1], [10, 10, 2]]}, "world.size[0]"),
    ({"world": {"size": [20, 20, 5], "boxes": [[1, 1, 0, "2", 2, 2]]}, "waypoints": [[5, 5, 1], [10, 10, 2]]},
     "world.boxes[0][3]"),
    ({"world": "delivery", "mission": {"indoor_band": ["1", 4]}}, "mission.indoor_band[0]"),
])
def test_strings_and_booleans_are_not_taken_for_numbers(task, field):
    code, err, _ = _run(_task(**task))
    assert code == 2 and err[0].startswith(f"error: {field}: expected a number"), err


# ------------------------------------------------------------------ the second hostile review
def test_waypoints_a_micrometre_apart_are_an_input_error_not_a_wild_flight():
    # a 10 m route through a 1e-6 m first segment once flew out to x = 944 m with every bound "held"
    code, err, doc = _run(_task(waypoints=[[0, 0, 1], [1e-6, 0, 1], [10, 0, 1]]))
    assert code == 2 and err[0].startswith("error: waypoints[1]: 1e-06 m from the point before it"), err
    with pytest.raises(InputError, match=r"waypoints\[1\]"):
        __import__("trajopt").optimize([[0, 0, 1], [0.005, 0, 1], [10, 0, 1]], Limits())
    code, err, doc = _run(_task(waypoints=[[0, 0, 1], [0, 0, 1], [10, 0, 1]]))  # the same point: one visit
    assert code == 0 and doc["samples"]["p"][-1][0] == pytest.approx(10.0)


def test_map_files_are_refused_before_their_parsing_or_decoding_passes_the_memory_cap(tmp_path):
    import imageio.v3 as iio

    from constraints.budget import set_memory_cap
    from trajopt.maps import read_movingai, read_ros_map

    vox = tmp_path / "v.3dmap"
    vox.write_text("voxel 64 64 64\n" + "".join(f"{i % 64} {i // 64 % 64} {i // 4096}\n" for i in range(200_000)))
    iio.imwrite(tmp_path / "m.png", np.full((3000, 3000, 3), 254, np.uint8))  # all free: a small PNG
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1.0\norigin: [0, 0, 0]\n")
    set_memory_cap(8 * 2**20)
    try:
        with pytest.raises(InputError, match="reading v.3dmap would need"):
            read_movingai(vox)
        with pytest.raises(InputError, match="decoding the 3000 x 3000 map image would need"):
            read_ros_map(tmp_path / "m.yaml")
    finally:
        set_memory_cap(None)
    assert read_movingai(vox).grid.occupied.sum() == 200_000


def _checkerboard(path: Path, n: int):
    rows = ["".join("@" if (i + j) % 2 else "." for i in range(n)) for j in range(n)]
    path.write_text(f"type octile\nheight {n}\nwidth {n}\nmap\n" + "\n".join(rows) + "\n")


def test_a_batch_task_stuck_in_reading_its_map_stops_at_the_time_limit(tmp_path):
    """The limit strikes while the world is built (the message names that stage: a limit
    checked only after it would name a later one). The map takes about 6 s to read and inflate
    on the machine of the last measurement (1.6 s for the 512 x 512 map this test used, whose
    wall-clock bound, 2.5 s, was above that and failed once under load); the clock here only
    guards against a hang, well under the whole build's time."""
    tasks, out = tmp_path / "tasks", tmp_path / "out"
    tasks.mkdir()
    _checkerboard(tasks / "checker.map", 1024)  # 524 000 boxes: seconds of reading and inflating
    (tasks / "checker.json").write_text(json.dumps({"waypoints": [[0.5, 1.5, 0.5], [2.5, 1.5, 0.5]],
                                                    "world": {"movingai": "checker.map"}}))
    warm = tmp_path / "warm"  # the same stages on a small map first: compiling a kernel is not the task's time
    warm.mkdir()
    _checkerboard(warm / "checker.map", 16)
    (warm / "checker.json").write_text((tasks / "checker.json").read_text())
    solve_main(["--batch", str(warm), "--out", str(tmp_path / "warm_out")])
    t0 = time.perf_counter()
    assert solve_main(["--batch", str(tasks), "--out", str(out), "--time-limit", "1"]) == 3
    assert time.perf_counter() - t0 < 1.0 + 3.0
    (row,) = _log(out)
    assert row["exit"] == 3 and "time limit 1 s reached in world (building it or reading its map)" in row["message"]


def test_a_batch_never_replaces_its_task_files(tmp_path):
    tasks = tmp_path / "tasks"
    _write_batch(tasks, n_good=2, n_bad=0, n_impossible=0)
    before = {f.name: f.read_text() for f in tasks.iterdir()}
    capture = io.StringIO()
    with contextlib.redirect_stderr(capture):
        code = solve_main(["--batch", str(tasks), "--out", str(tasks)])
    assert code == 2 and "--out" in capture.getvalue() and "would replace" in capture.getvalue()
    assert {f.name: f.read_text() for f in tasks.iterdir()} == before


def test_an_output_never_replaces_a_map_file_the_task_reads(tmp_path):
    _checkerboard(tmp_path / "small.map", 8)
    text = (tmp_path / "small.map").read_text()
    task = tmp_path / "t.json"
    task.write_text(json.dumps({"waypoints": [[0.5, 0.5, 0.5], [6.5, 0.5, 0.5]], "world": {"movingai": "small.map"}}))
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = solve_main([str(task), "-o", str(tmp_path / "small.map")])
    assert code == 2 and "is a map file the task reads" in err.getvalue()
    assert (tmp_path / "small.map").read_text() == text


LONG = "a" * 300


@pytest.mark.parametrize("task, words", [
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]], "planner": {"algorithm": ["hybrid"]}},
     "planner.algorithm: unknown"),
    ({"world": {"scenario": ["city"]}, "waypoints": [[100, 100, 30], [900, 900, 30]]}, "world.scenario: unknown"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]], "planner": {"seed": 10**20}}, "planner.seed"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]], "planner": {"influence": 1e300}},
     "planner.influence"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]],
      "planner": {"algorithm": "improved_astar", "step_divisor": 10**20}}, "planner.step_divisor"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]], "limits": {"uav_size": [1e300, 1, 1]}},
     "limits.uav_size"),
    ({"world": "delivery", "mission": {"hover_s": 1e300}}, "mission.hover_s"),
    ({"world": "delivery", "mission": {"hover_s": 80_000}}, "mission.hover_s: 4.8e+05 s of hovering"),
    ({"world": {"size": [1e300, 1e300, 1e300], "resolution": 1e300}, "waypoints": [[1, 1, 1], [9, 9, 1]]},
     "world.size: expected at most"),
    ({"world": {"movingai": f"{LONG}.map"}, "waypoints": [[0, 0, 1], [10, 0, 1]]}, "cannot use a file"),
])
def test_bad_values_the_second_review_found_are_input_errors(task, words):
    code, err, _ = _run(json.dumps(task).encode())
    assert code == 2 and err[0].startswith("error: " + words), err


def test_a_lone_surrogate_and_a_file_name_too_long_are_input_errors(tmp_path):
    code, err, _ = _run(b'{"waypoints": [[0, 0, 1], [10, 0, 1]], "world": {"movingai": "\\ud800.map"}}')
    assert code == 2 and err[0].startswith("error: world.movingai: holds a lone surrogate"), err
    (tmp_path / "t.json").write_text(json.dumps({"waypoints": [[0, 0, 1], [10, 0, 1]]}))
    for argv in ([str(tmp_path / f"{LONG}.json")], [str(tmp_path / "t.json"), "-o", str(tmp_path / f"{LONG}.json")],
                 ["--batch", str(tmp_path / LONG), "--out", str(tmp_path / "out")]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            assert solve_main(argv) == 2
        assert err.getvalue().startswith("error: cannot use a file: [Errno 36] File name too long")
    code, err, _ = _run(_task(waypoints=[[0, 0, 1], [10, 0, 1]]), "--qgc", str(tmp_path / "q.plan"),
                        "--origin", "45,10,1e308")
    assert code == 2 and "--origin" in err[0]


# ------------------------------------------------------------------ the review of the change
def test_the_time_maps_refusal_is_a_true_lower_bound_at_the_checks_own_step():
    from trajopt.timing.time_map import _check_duration
    from trajopt.trajectory import MAX_SAMPLES

    tau = np.linspace(0.0, 1000.0, 1001)
    limits, margin, dt = Limits(), 0.97, 0.02
    for factor, refused in ((0.99, False), (1.01, True)):
        speed = margin * 1000.0 / (factor * MAX_SAMPLES * dt)  # the margin-free fastest: factor x the checkable
        G = np.full_like(tau, speed**2)
        if refused:
            with pytest.raises(InfeasibleError, match="longer than can be checked"):
                _check_duration(G, tau, dt, limits, margin)
        else:
            _check_duration(G, tau, dt, limits, margin)  # a 39 600 s flight can be checked: no refusal


def test_the_time_limit_is_not_taken_for_a_broken_map_image(tmp_path, monkeypatch):
    import imageio.v3 as iio

    from constraints import TimeLimitError
    from trajopt.maps import read_ros_map

    iio.imwrite(tmp_path / "m.png", np.full((20, 20), 254, np.uint8))
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 1.0\norigin: [0, 0, 0]\n")

    def late(*a, **k):  # the timer firing inside the decoder's own Python code
        raise TimeLimitError(1.0, "world")

    monkeypatch.setattr(iio, "imread", late)
    with pytest.raises(TimeLimitError):
        read_ros_map(tmp_path / "m.yaml")


def test_map_files_named_with_a_lone_surrogate_are_bad_input(tmp_path):
    (tmp_path / "s.yaml").write_text('image: "\\ud800.png"\nresolution: 1.0\norigin: [0, 0, 0]\n')
    task = tmp_path / "t.json"
    task.write_text(json.dumps({"waypoints": [[1, 1, 0], [5, 5, 0]], "world": {"ros_map": "s.yaml"}}))
    for argv in ([str(task), "-o", str(tmp_path / "o.json")], ["--batch", str(task), "--out", str(tmp_path / "out")]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            assert solve_main(argv) == 2, err.getvalue()


@pytest.mark.parametrize("task, field", [
    ({"waypoints": [[0, 0, 1], [10, 0, 1]], "limits": {"uav_size": [1, 1, 10**400]}}, "limits.uav_size[2]"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]], "planner": {"lam": 10**400}}, "planner.lam"),
    ({"world": "delivery", "mission": {"hover_s": -10**400}}, "mission.hover_s"),
    ({"world": "warehouse", "waypoints": [[5, 5, 1], [50, 50, 1.5]],
      "planner": {"algorithm": "rrt_star", "planner_params": {"range": 10**400}}}, "planner.planner_params.range"),
])
def test_integers_beyond_a_float_are_input_errors(task, field):
    code, err, _ = _run(json.dumps(task).encode())
    assert code == 2 and err[0].startswith(f"error: {field}: an integer too large"), err


def test_a_batch_result_with_a_malformed_record_is_planned_again(tmp_path, capsys):
    tasks, out = tmp_path / "tasks", tmp_path / "out"
    _write_batch(tasks, n_good=1, n_bad=0, n_impossible=0)
    assert solve_main(["--batch", str(tasks), "--out", str(out)]) == 0
    doc = json.loads((out / "tgood00.json").read_text())
    doc["batch"] = 3
    (out / "tgood00.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert solve_main(["--batch", str(tasks), "--out", str(out)]) == 0
    assert "1 changed since their result" in capsys.readouterr().err


def test_the_yield_manoeuvre_spaces_its_own_braking_path():
    from trajopt.optimizer import MIN_WAYPOINT_SPACING
    from trajopt.replan import _spaced

    path = np.array([[0, 0, 1], [0.003, 0, 1], [0.5, 0, 1], [0.504, 0, 1], [1.0, 0, 1], [1.002, 0, 1]])
    out = _spaced(path)
    assert (np.linalg.norm(np.diff(out, axis=0), axis=1) >= MIN_WAYPOINT_SPACING).all()
    assert np.array_equal(out[0], path[0]) and np.array_equal(out[-1], path[-1])


def test_an_interrupt_while_held_acts_once_the_block_ends():
    from trajopt.io.signals import held

    done = []
    # Python's own Ctrl-C handler, whatever this process inherited (a shell's background job
    # starts with SIGINT ignored, and then an interrupt rightly does nothing)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with held():
                signal.raise_signal(signal.SIGINT)
                done.append("after the signal")  # the block runs on
        assert done == ["after the signal"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, inherited)
