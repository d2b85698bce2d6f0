"""The task file: read it (:func:`read_task`), check it (:func:`parse_task`) and carry it out
(:func:`solve`, a :class:`Solution`).

A task is a JSON object with at least ``waypoints`` (or, for the delivery mission, a world),
or a plain JSON list of ``[x, y, z]`` points, which is a task with those waypoints. Without a
world there is no altitude band unless ``limits`` gives one; with a world that has a band
(the warehouse's 0.5-4.5 m, the city's 10-95 m) that band applies unless ``limits`` gives one.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from constraints import InputError, Limits, check_time, time_limit
from constraints.budget import CAPS, MAX_TIME_LIMIT_S
from constraints.errors import is_unicode_text

from ..mission import MissionOptions, MissionResult, plan_mission
from ..optimizer import check_least_duration, optimize
from ..route import limits_in, plan_route
from ..trajectory import Trajectory
from ..maps import MAP_KEYS, world_from_map
from ..worlds import World, world_from_spec

__all__ = ["read_task", "parse_task", "solve", "Solution", "TASK_FIELDS"]

TASK_FIELDS = ("waypoints", "world", "limits", "planner", "mission", "time_limit_s")


@dataclass
class Solution:
    """A solved task: the trajectory (with its report), the world (None in free space), the
    planner's polyline (M, 3) m (the waypoints in free space), the limits used (band filled
    in), the planning wall time (s), and the :class:`~trajopt.mission.MissionResult` for the
    delivery mission (else None)."""

    trajectory: Trajectory
    world: World | None
    path: np.ndarray
    limits: Limits
    planning_time_s: float
    mission: MissionResult | None = None


def _depth(value, limit: int) -> int:
    """The nesting depth of parsed JSON, counted until it passes ``limit``."""
    stack, deepest = [(value, 1)], 0
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, dict)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return deepest


def _bad_value(value):
    """(field path, problem) of the first value JSON allows and no task can use, else None:
    a string that is not Unicode text (an escaped lone surrogate, which no file name or output
    can hold: the value's field, or the object that holds such a field name), or an integer
    beyond a float's range (every numeric check would overflow on it)."""
    stack = [(value, ())]
    while stack:
        v, at = stack.pop()
        if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 2**1023:
            return at or ("task",), "an integer too large for any number of a task (it overflows a float)"
        items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
        for k, x in items:
            for text in (k, x):
                if isinstance(text, str) and not is_unicode_text(text):
                    where = (at or ("task",)) if text is k and text is not x else at + (k,)
                    return where, "holds a lone surrogate (\\ud800-\\udfff escaped alone): not Unicode text"
            stack.append((x, at + (k,)))
    return None


def read_task(path: str) -> dict:
    """The task in a file, checked (:func:`parse_task`); InputError naming the file (a file
    over the size cap, not UTF-8 text, not JSON, or nested deeper than any real task)."""
    p = Path(path)
    if p.exists() and not p.is_file():
        raise InputError(path, "not a regular file (a directory, a device or a pipe)")
    try:
        size = p.stat().st_size
        if size > CAPS["task_file_bytes"]:
            raise InputError(path, f"{size / 2**20:.0f} MB: a task file may have at most "
                                   f"{CAPS['task_file_bytes'] // 2**20} MB")
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(path, f"cannot read ({e.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(path, f"not UTF-8 text (byte {e.start})") from None
    try:
        task = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(path, f"not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None
    except RecursionError:
        raise InputError(path, f"JSON nested deeper than {CAPS['json_depth']} levels") from None
    except ValueError as e:  # an integer of thousands of digits, which Python refuses to convert
        raise InputError(path, f"not a task: {str(e).splitlines()[0][:80]}") from None
    bad = _bad_value(task)
    if bad is not None:
        raise InputError(*bad)
    if _depth(task, CAPS["json_depth"]) > CAPS["json_depth"]:
        raise InputError(path, f"JSON nested deeper than {CAPS['json_depth']} levels (a task nests 4 deep)")
    if not isinstance(task, (dict, list)):
        raise InputError(path, "expected a JSON object with at least \"waypoints\", or a list of [x, y, z] points")
    task = parse_task(task)
    world = task.get("world") if isinstance(task, dict) else None
    if is_map(world):  # a map's relative path is the task file's folder's
        for key in MAP_KEYS:
            if isinstance(world.get(key), str) and not Path(world[key]).is_absolute():
                world[key] = str(Path(path).resolve().parent / world[key])
    return task


def is_map(world) -> bool:
    """Whether a task's ``world`` is a map file (Moving AI, ROS map_server, GeoJSON)."""
    return isinstance(world, dict) and any(k in world for k in MAP_KEYS)


def world_of(spec) -> World:
    """The world of a task's ``world`` value: a map file or a built-in/custom world."""
    return world_from_map(spec) if is_map(spec) else world_from_spec(spec)


def _finite(v) -> bool:
    try:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)) and abs(v) < 1e9
    except OverflowError:  # an integer too large for a float
        return False


def is_delivery(world) -> bool:
    return world == "delivery" or (isinstance(world, dict) and world.get("scenario") == "delivery")


def parse_task(task) -> dict:
    """The task as a dict (a plain list of points becomes ``{"waypoints": [...]}``), every
    field checked; InputError naming the field and the value."""
    if isinstance(task, list):
        task = {"waypoints": task}
    if not isinstance(task, dict):
        raise InputError("task", f"expected an object or a list of points, got {type(task).__name__}")
    unknown = sorted(set(task) - set(TASK_FIELDS))
    if unknown:
        raise InputError(unknown[0], f"unknown field (known: {', '.join(TASK_FIELDS)})")
    mission = is_delivery(task.get("world"))
    if "mission" in task and not mission:
        raise InputError("mission", 'only used with the "delivery" world')
    if "time_limit_s" in task:
        v = task["time_limit_s"]
        if isinstance(v, bool) or not _finite(v) or not 0 < v <= MAX_TIME_LIMIT_S:
            raise InputError("time_limit_s", f"expected a number of seconds in (0, {MAX_TIME_LIMIT_S:g}], got "
                                             f"{json.dumps(v)[:40]}")
    if "planner" in task and not isinstance(task["planner"], dict):
        raise InputError("planner", "expected an object such as {\"algorithm\": \"hybrid\", \"lam\": 1.0}")
    if mission and "waypoints" in task and isinstance(task.get("mission"), dict) and "route" in task["mission"]:
        raise InputError(("mission", "route"), "not used when waypoints give the delivery points; give one or the other")
    if "waypoints" not in task:
        if mission:
            return task
        raise InputError("waypoints", "required (a list of at least two points [x, y, z])")
    wp = task["waypoints"]
    if isinstance(wp, list) and len(wp) > CAPS["waypoints"]:
        raise InputError("waypoints", f"{len(wp)} points: at most {CAPS['waypoints']}")
    if not isinstance(wp, list) or len(wp) < (1 if mission else 2):
        raise InputError("waypoints", "expected a list of at least " + ("one delivery point" if mission else "two points")
                         + " [x, y, z]")
    for i, p in enumerate(wp):
        if not isinstance(p, list) or len(p) != 3 or not all(_finite(v) for v in p):
            raise InputError(("waypoints", i), f"expected [x, y, z] with three finite numbers (metres, below 1e9), "
                                               f"got {json.dumps(p)[:80]}")
    if "planner" in task and "world" not in task:
        raise InputError("planner", "only used with a world (without one the waypoints are joined in free space)")
    return task


def solve(task: dict, time_limit_s: float | None = None, workers=1) -> Solution:
    """Carry out a parsed task: the delivery mission, a route through a world, or the
    waypoints joined in free space, within the task's ``time_limit_s`` and this one (the
    shorter holds). workers: processes the delivery mission's flights are planned on (see
    :func:`trajopt.mission.plan_mission`; one flight otherwise, planned here). Raises InputError, InfeasibleError (NoPathError, UnreachablePointError and
    TimeLimitError among them)."""
    limits_s = [v for v in (task.get("time_limit_s"), time_limit_s) if v is not None]
    with time_limit(min(limits_s) if limits_s else None):
        return _solve(task, workers)


def sample_estimate(task: dict, dt: float) -> None:
    """InputError before any work when the waypoints' straight-line length alone, flown at
    v_max, would make more samples than a trajectory may have (at dt, and at the 0.02 s of the
    checks)."""
    wp = task.get("waypoints")
    if not wp or is_delivery(task.get("world")):
        return
    limits = Limits.from_dict(task.get("limits"))
    for step, field in ((0.02, "waypoints"), (dt, "--dt")):  # the checks' samples, then the output's
        check_least_duration(wp, limits, step, field)


def _solve(task: dict, workers=1) -> Solution:
    if is_delivery(task.get("world")):
        return _solve_mission(task, workers)
    t0 = time.perf_counter()
    check_time("world (building it or reading its map)")
    world = world_of(task["world"]) if "world" in task else None
    limits = Limits.from_dict(task.get("limits"))
    if world is not None:
        limits = limits_in(world, limits)
    waypoints = np.asarray(task["waypoints"], float)
    if world is None:
        traj = optimize(waypoints, limits)
        return Solution(traj, None, waypoints, limits, time.perf_counter() - t0)
    traj = plan_route(world, waypoints, limits, planner=task.get("planner"))
    return Solution(traj, world, traj.route.path, limits, time.perf_counter() - t0)


def _solve_mission(task: dict, workers=1) -> Solution:
    """The delivery mission: the world's route (or the task's waypoints as delivery points)."""
    raw = task.get("limits")
    for key in ("h_min", "h_max"):
        if isinstance(raw, dict) and key in raw:
            raise InputError(("limits", key), "the delivery mission takes its altitude bands from mission.indoor_band "
                                              "and mission.outdoor_band")
    limits = Limits.from_dict(raw)
    world = world_from_spec(task["world"])
    options = MissionOptions.from_dict(task.get("mission"))
    t0 = time.perf_counter()
    m = plan_mission(world, limits, options, planner=task.get("planner"), deliveries=task.get("waypoints"),
                     workers=workers)
    return Solution(m.trajectory, world, m.path(), m.limits, time.perf_counter() - t0, m)
