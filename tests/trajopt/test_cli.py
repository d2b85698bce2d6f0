"""The command line as a function and as the ``trajopt`` console script: exit codes come from
the error's class (never its text), first contact (a plain list of points, free space at any
altitude) just works, and ``main`` returns the status instead of exiting."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import trajopt.io.cli as cli
import trajopt.solve as solve_module
from constraints import (
    InfeasibleError, InputError, InputTypeError, NoPathError, TrajoptError, UnreachablePointError,
)

ROOT = Path(__file__).resolve().parents[2]


def _task(tmp_path, task) -> str:
    path = tmp_path / "task.json"
    path.write_text(json.dumps(task))
    return str(path)


@pytest.mark.parametrize("error, code", [
    (InputError("limits.v_max", "must be > 0, got 0"), 2),
    (InputTypeError("lamda", "not an option of hybrid"), 2),
    (InfeasibleError("bounds that do not hold: curvature", failed=["curvature"]), 3),
    (NoPathError("astar: no path"), 3),
    (UnreachablePointError("waypoints[1]", "[5.0, 5.0, 1.0] is inside an obstacle"), 3),
    (TrajoptError("a new kind of error"), 1),
    (ValueError("a plain ValueError is a bug, not an input error"), 1),
    (ZeroDivisionError("division by zero"), 1),
])
def test_each_error_class_has_its_exit_code(tmp_path, capsys, monkeypatch, error, code):
    def fail(task, *args, **kwargs):
        raise error

    monkeypatch.setattr(cli, "solve", fail)
    out = tmp_path / "out.json"
    assert cli.main(["solve", _task(tmp_path, [[0, 0, 10], [50, 0, 10]]), "-o", str(out)]) == code
    assert solve_module.main([_task(tmp_path, [[0, 0, 10], [50, 0, 10]]), "-o", str(out)]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0] == err[1] and str(error).splitlines()[0] in err[0]
    assert not out.exists()


def test_the_exit_code_does_not_depend_on_the_message(tmp_path, monkeypatch, capsys):
    # an input error whose text says "inside an obstacle" is still an input error
    monkeypatch.setattr(cli, "solve", lambda task, *args, **kwargs: (_ for _ in ()).throw(InputError("world", "inside an obstacle")))
    assert cli.main(["solve", _task(tmp_path, [[0, 0, 1], [1, 0, 1]])]) == 2


def test_an_input_error_carries_its_field_and_takes_a_prefix():
    e = InputError(("route", 2), "'D3' again right after itself")
    assert e.field == "route[2]" and str(e) == "route[2]: 'D3' again right after itself"
    assert str(e.prefixed("mission")) == "mission.route[2]: 'D3' again right after itself"
    assert str(InputError("start", "[1, 2, 3] is inside", sep=" ").at("waypoints", 3)) == "waypoints[3] [1, 2, 3] is inside"
    assert isinstance(e, ValueError) and isinstance(UnreachablePointError("goal", "x"), (ValueError, InfeasibleError))


def test_a_plain_list_of_points_is_a_task_in_free_space(tmp_path, capsys):
    out = tmp_path / "out.json"
    assert cli.main(["solve", _task(tmp_path, [[0, 0, 10], [80, 0, 40], [160, 30, 80]]), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    p = np.asarray(doc["samples"]["p"])
    assert np.allclose(p[[0, -1]], [[0, 0, 10], [160, 30, 80]], atol=1e-6) and p[:, 2].max() > 79
    assert doc["limits"]["h_min"] is None and "altitude_min" not in doc["constraints"]
    assert all(c["ok"] for c in doc["constraints"].values())


@pytest.mark.parametrize("z", [10.0, 80.0])
def test_free_space_waypoints_at_any_altitude_plan(tmp_path, capsys, z):
    out = tmp_path / "out.json"
    assert cli.main(["solve", _task(tmp_path, {"waypoints": [[0, 0, z], [50, 0, z]]}), "-o", str(out)]) == 0, \
        capsys.readouterr().err
    assert json.loads(out.read_text())["duration_s"] > 0


def test_a_band_in_the_limits_still_holds_in_free_space(tmp_path, capsys):
    task = {"waypoints": [[0, 0, 10], [50, 0, 10]], "limits": {"h_min": 0.5, "h_max": 4.5}}
    assert cli.main(["solve", _task(tmp_path, task)]) == 3
    assert "outside the altitude band [0.5, 4.5]" in capsys.readouterr().err


def test_the_warehouse_band_applies_where_the_warehouse_is(tmp_path, capsys):
    out = tmp_path / "out.json"
    assert cli.main(["solve", _task(tmp_path, {"waypoints": [[5, 5, 1], [95, 95, 1]], "world": "warehouse"}),
                     "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert (doc["limits"]["h_min"], doc["limits"]["h_max"]) == (0.5, 4.5)
    assert doc["constraints"]["altitude_max"]["limit"] == 4.5


def test_a_half_band_is_an_input_error(tmp_path, capsys):
    assert cli.main(["solve", _task(tmp_path, {"waypoints": [[0, 0, 10], [50, 0, 10]], "limits": {"h_max": 95}})]) == 2
    assert "limits.h_min: an altitude band needs both ends" in capsys.readouterr().err


def test_main_returns_and_never_exits(tmp_path):
    assert cli.main(["solve", str(tmp_path / "missing.json")]) == 2
    assert solve_module.main([str(tmp_path / "missing.json")]) == 2


def test_the_console_script_and_python_m_take_the_same_arguments(tmp_path):
    script = Path(sys.executable).with_name("trajopt")
    if not script.exists():
        pytest.skip(f"the console script is not installed beside {sys.executable} (pip install -e .)")
    task = _task(tmp_path, [[0, 0, 10], [40, 0, 10]])
    runs = [[str(script), "solve", task, "-o", str(tmp_path / "a.json")],
            [sys.executable, "-m", "trajopt.solve", task, "-o", str(tmp_path / "b.json")]]
    for cmd in runs:
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONHASHSEED": "0"})
        assert done.returncode == 0, done.stderr
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert a["samples"] == b["samples"]
    help_ = subprocess.run([str(script), "--help"], capture_output=True, text=True)
    assert help_.returncode == 0 and "solve" in help_.stdout and "render" in help_.stdout


@pytest.mark.parametrize("task, code, message", [
    ({"world": "delivery", "limits": 5}, 2, "limits: expected an object"),
    ({"world": "delivery", "limits": "h_max"}, 2, "limits: expected an object"),
    ({"waypoints": [[1, 1, 1], [5, 5, 1]], "world": {"size": [10, 10, 5], "resolution": 1e-9}}, 2,
     "world.resolution: 1e-09 m over a world of"),
    ({"waypoints": [[1, 1, 1], [5, 5, 1]], "world": {"size": [10, 10, 5], "boxes": [[1, 1, 1, 2, 2, 2], [1, 2]]}}, 2,
     "world.boxes"),
    ({"world": "delivery", "waypoints": [[5000, 500, 30]]}, 2, "outdoor: waypoints[0] [5000.0, 500.0, 30.0] is outside"),
])
def test_malformed_tasks_the_review_found(tmp_path, capsys, task, code, message):
    assert cli.main(["solve", _task(tmp_path, task)]) == code
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_a_world_error_keeps_its_field_as_parts():
    from trajopt.worlds import world_from_spec

    with pytest.raises(InputError) as e:
        world_from_spec({"size": [10, 10, 5], "boxes": [[1, 1, 1, 2, 2, 2], [3, 3, 3, 2, 4, 4]]})
    assert e.value.path == ("world", "boxes", 1) and str(e.value).startswith("world.boxes[1] = ")


def test_render_exit_codes_come_from_the_class_too(tmp_path, capsys):
    assert cli.main(["render", "delivery", "--task", _task(tmp_path, [[0, 0, 1], [5, 0, 1]]), "--no-cold",
                     "--out", str(tmp_path / "out")]) == 2
    assert "world: render delivery needs the delivery world" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_help_and_bad_arguments_return_instead_of_exiting(capsys):
    assert cli.main(["--help"]) == 0 and cli.main(["solve", "--help"]) == 0
    assert cli.main([]) == 2 and cli.main(["bogus"]) == 2 and solve_module.main([]) == 2
