"""Command line: ``python -m trajopt.solve task.json [-o trajectory.json] [--csv trajectory.csv]
[--plot figure.png] [--dt 0.05]``. Run with ``--help`` for the task file."""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3

TASK_HELP = """\
The task file is JSON. Only "waypoints" is required:

  {
    "waypoints": [[5, 5, 1], [95, 95, 1]],          points [x, y, z] in metres, visited in order
    "world": "warehouse",                           optional; one of
             "warehouse" | "city" | {"scenario": "city", "seed": 3, "n_buildings": 100}
             | {"size": [100, 100, 5], "resolution": 1.0, "origin": [0, 0, 0],
                "boxes": [[xmin, ymin, zmin, xmax, ymax, zmax], ...]}
    "limits": {"v_max": 5.0, "a_max": 2.5, "jerk_max": 10.0, "a_lat_max": 2.5,
               "yaw_rate_max_deg": 30, "gamma_max_deg": 30, "h_min": 0.5, "h_max": 4.5,
               "r_min": 2.0, "range_max": 15000, "safety_distance": 0.5,
               "uav_size": [0.8, 0.8, 0.4], "ascent_speed_max": 2.0, "ascent_accel_max": 1.0},
                                                    optional; any subset, the rest default
    "planner": {"algorithm": "hybrid", "lam": 1.0, "seed": 0}
                                                    optional, with a world; any option of
                                                    search.plan for that algorithm
  }

The delivery mission: "world": "delivery" (or {"scenario": "delivery", "seed": 0}) plans
start -> warehouse exit -> ascent -> the delivery points -> back to the start, with an
optional "mission" object (all fields optional):

    "mission": {"route": ["D1", "D2", "D3", "D4", "D5", "D6"], "stop_at_deliveries": true,
                "hover_s": 0.0, "indoor_band": [0.5, 4.5], "outdoor_band": [10.0, 95.0],
                "boundary_margin": 4.0}

There "waypoints" is optional (given, they are the delivery points, in place of the route);
limits.h_min and h_max are not accepted (each domain has its band), and the limits take two
more fields, "ascent_speed_max" (2 m/s) and "ascent_accel_max" (1 m/s^2), for the vertical
column, which is exempt from the climb angle. The output adds "mission": flights, arrival
times, junctions, the exempt windows, each leg's metrics, the paper's parts beside its
Tables 5-7, and the payload figures.

Without a world the waypoints are joined in free space (through every waypoint); with one,
a path is searched between consecutive waypoints on the grid inflated by the vehicle's
bounding sphere plus the safety distance, wrapped in a corridor of free boxes, optimised and
retimed. The output JSON holds status, duration_s, length_m, planning_time_s, waypoints,
samples (t, p, v, a every dt seconds, first at 0, last at the end), constraints (worst value,
limit and ok for each bound), metrics (L, N, T, S, C, A), the limits used, the segments
(durations and coefficients) and, with a world, its real obstacle boxes. Without -o it goes
to standard output.

Exit status: 0 success; 2 the input is wrong (the message names the field); 3 the task is
well formed but cannot be done (a point in an obstacle, no path, or bounds that cannot all
hold: the message says which). A failed run writes no file.
"""


class TaskError(Exception):
    """Exit 2: the input is wrong."""


class Infeasible(Exception):
    """Exit 3: the task cannot be done."""


def read_task(path: str) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise TaskError(f"{path}: cannot read ({e.strerror})") from None
    try:
        task = json.loads(text)
    except json.JSONDecodeError as e:
        raise TaskError(f"{path}: not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None
    if not isinstance(task, dict):
        raise TaskError(f"{path}: expected a JSON object with at least \"waypoints\"")
    unknown = sorted(set(task) - {"waypoints", "world", "limits", "planner", "mission"})
    if unknown:
        raise TaskError(f"{unknown[0]}: unknown field (known: waypoints, world, limits, planner, mission)")
    mission = _is_delivery(task.get("world"))
    if "mission" in task and not mission:
        raise TaskError('mission: only used with the "delivery" world')
    if "planner" in task and not isinstance(task["planner"], dict):
        raise TaskError("planner: expected an object such as {\"algorithm\": \"hybrid\", \"lam\": 1.0}")
    if mission and "waypoints" in task and isinstance(task.get("mission"), dict) and "route" in task["mission"]:
        raise TaskError("mission.route: not used when waypoints give the delivery points; give one or the other")
    if "waypoints" not in task:
        if mission:
            return task
        raise TaskError("waypoints: required (a list of at least two points [x, y, z])")
    wp = task["waypoints"]
    if not isinstance(wp, list) or len(wp) < (1 if mission else 2):
        raise TaskError("waypoints: expected a list of at least " + ("one delivery point" if mission else "two points")
                        + " [x, y, z]")
    for i, p in enumerate(wp):
        def finite(v):
            try:
                return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)) and abs(v) < 1e9
            except OverflowError:  # an integer too large for a float
                return False

        if not isinstance(p, list) or len(p) != 3 or not all(finite(v) for v in p):
            raise TaskError(f"waypoints[{i}]: expected [x, y, z] with three finite numbers (metres, below 1e9), "
                            f"got {json.dumps(p)[:80]}")
    if "planner" in task and not isinstance(task["planner"], dict):
        raise TaskError("planner: expected an object such as {\"algorithm\": \"hybrid\", \"lam\": 1.0}")
    if "planner" in task and "world" not in task:
        raise TaskError("planner: only used with a world (without one the waypoints are joined in free space)")
    return task


def _is_delivery(world) -> bool:
    return world == "delivery" or (isinstance(world, dict) and world.get("scenario") == "delivery")


def solve(task: dict):
    """(trajectory, world or None, planner path (M, 3), limits, planning time s)."""
    from constraints import Limits
    from search import NoPathError

    from .optimizer import InfeasibleError, optimize

    try:
        limits = Limits.from_dict(task.get("limits"))
    except (ValueError, TypeError) as e:
        raise TaskError(str(e)) from None
    if _is_delivery(task.get("world")):
        return _solve_mission(task, limits)
    waypoints = np.asarray(task["waypoints"], float)
    t0 = time.perf_counter()
    world = None
    try:
        if "world" in task:
            from .route import plan_route
            from .worlds import world_from_spec

            try:
                world = world_from_spec(task["world"])
            except ValueError as e:
                raise TaskError(str(e)) from None
            planner = task.get("planner")
            try:
                traj = plan_route(world, waypoints, limits, planner=planner)
            except (ValueError, TypeError) as e:
                msg = str(e)
                if any(k in msg for k in ("inside an obstacle", "boundary of an obstacle", "altitude band")):
                    raise Infeasible(msg) from None  # well formed, but that point cannot be flown to
                raise TaskError(msg) from None
            path = traj.info["path"]
        else:
            try:
                traj = optimize(waypoints, limits)
            except ValueError as e:
                raise TaskError(str(e)) from None
            path = waypoints
    except NoPathError as e:
        raise Infeasible(f"no path: {e.reason}") from None
    except InfeasibleError as e:
        raise Infeasible(e.reason) from None
    return traj, world, path, limits, time.perf_counter() - t0


def _solve_mission(task: dict, limits):
    """The delivery mission: the world's route (or the task's waypoints as delivery points)."""
    from search import NoPathError

    from .mission import MissionOptions, plan_mission
    from .optimizer import InfeasibleError
    from .worlds import world_from_spec

    for key in ("h_min", "h_max"):
        if key in (task.get("limits") or {}):
            raise TaskError(f"limits.{key}: the delivery mission takes its altitude bands from mission.indoor_band "
                            "and mission.outdoor_band")
    try:
        world = world_from_spec(task["world"])
        options = MissionOptions.from_dict(task.get("mission"))
    except (ValueError, TypeError) as e:
        raise TaskError(str(e)) from None
    t0 = time.perf_counter()
    try:
        m = plan_mission(world, limits, options, planner=task.get("planner"), deliveries=task.get("waypoints"))
    except NoPathError as e:
        raise Infeasible(f"no path: {e.reason}") from None
    except InfeasibleError as e:
        raise Infeasible(e.reason) from None
    except (ValueError, TypeError) as e:
        msg = str(e)
        if any(k in msg for k in ("inside an obstacle", "boundary of an obstacle", "altitude band")):
            raise Infeasible(msg) from None
        raise TaskError(msg) from None
    traj = m.trajectory
    traj.info["mission"] = m
    return traj, world, m.path(), m.limits, time.perf_counter() - t0


def output_document(traj, world, path, waypoints, limits, planning_s, dt) -> dict:
    from .metrics import path_metrics

    s = traj.sample(dt)
    m = path_metrics(np.asarray(path, float))
    doc = {
        "status": "success",
        "duration_s": traj.duration,
        "length_m": traj.length(),
        "planning_time_s": planning_s,
        "waypoints": np.asarray(waypoints, float).tolist(),
        "dt": dt,
        "samples": {"t": s["t"].tolist(), "p": s["p"].tolist(), "v": s["v"].tolist(), "a": s["a"].tolist()},
        "constraints": traj.report.to_dict(),
        "metrics": {"L": m["L"], "N": m["N"], "T": planning_s, "S": m["S"], "1-S": 1.0 - m["S"], "C": m["C"], "A": m["A"]},
        "limits": limits.to_dict(),
        "segments": {"durations": traj.durations.tolist(), "coeffs": traj.coeffs.tolist(),
                     "basis": "p_i(s) = sum_k coeffs[i][axis][k] s^k, s = (t - t_i) / durations[i] in [0, 1]"},
        "path": np.asarray(path, float).tolist(),
    }
    mission = traj.info.get("mission")
    if mission is not None:
        from .mission import summary

        doc["waypoints"] = mission.visited_points().tolist()
        doc["mission"] = summary(mission, dt)
    if world is not None:
        doc["world"] = {"name": world.name, "boxes": np.asarray(world.boxes, float).tolist(),
                        "domains": [{"name": d.name, "size": d.grid.size.tolist(), "resolution": d.grid.resolution,
                                     "origin": d.grid.origin.tolist()} for d in world.domains]}
    return doc


def csv_text(traj, dt) -> str:
    s = traj.sample(dt)
    rows = np.column_stack([s["t"], s["p"], s["v"], s["a"]])
    buf = io.StringIO()
    buf.write("t,x,y,z,vx,vy,vz,ax,ay,az\n")
    np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
    return buf.getvalue()


def figure_png(traj, world, dt) -> bytes:
    from matplotlib.figure import Figure

    from .plotting import plot_world_top

    p = traj.sample(dt)["p"]
    if world is not None:
        fig = plot_world_top(world, path=p, title="trajopt: planned trajectory (top view)")
    else:
        fig = Figure(figsize=(6, 5))
        ax = fig.add_subplot()
        ax.plot(p[:, 0], p[:, 1], color="tab:red")
        w = traj.waypoints
        ax.plot(w[:, 0], w[:, 1], "ko", ms=4)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title("trajopt: planned trajectory (top view)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    return buf.getvalue()


def check_targets(targets: dict):
    """Fail before any work is written: every output must be a file in an existing folder,
    and no two outputs the same file."""
    seen = {}
    for option, path in targets.items():
        if path is None:
            continue
        key = Path(path).resolve()
        if key in seen:
            raise TaskError(f"{option}: {path} is also the file of {seen[key]}")
        seen[key] = option
    for option, path in targets.items():
        if path is None:
            continue
        p = Path(path)
        if p.is_dir():
            raise TaskError(f"{option}: {path} is a directory, expected a file name")
        if not p.resolve().parent.is_dir():
            raise TaskError(f"{option}: the folder of {path} does not exist")
        if not os.access(p.resolve().parent, os.W_OK):
            raise TaskError(f"{option}: cannot write into the folder of {path}")


def write_all(outputs: dict):
    """Write {path: bytes} atomically: every file goes to a temporary name in its folder first
    and is renamed only when all of them were written; a file replaced before a later rename
    fails is restored."""
    temps, done = [], []
    umask = os.umask(0)
    os.umask(umask)
    try:
        for path, data in outputs.items():
            fd, tmp = tempfile.mkstemp(prefix=".trajopt-", dir=Path(path).resolve().parent)
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.chmod(tmp, 0o666 & ~umask)
            temps.append((tmp, path))
        for tmp, path in temps:
            backup = None
            if os.path.exists(path):
                backup = tmp + ".old"
                os.replace(path, backup)
            done.append((path, backup))  # recorded before the rename, so a failure restores it
            os.replace(tmp, path)
        for _, backup in done:
            if backup:
                os.unlink(backup)
    except BaseException:
        for path, backup in reversed(done):
            if backup and os.path.exists(backup):
                os.replace(backup, path)
            elif not backup and os.path.exists(path):
                os.unlink(path)
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other input error
        self.exit(EXIT_INPUT, f"error: {message} (see --help)\n")


def main(argv=None) -> int:
    ap = _Parser(prog="python -m trajopt.solve", description="Plan a payload-safe drone trajectory from a task file.",
                 epilog=TASK_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", help="the task file (JSON, see below)")
    ap.add_argument("-o", "--output", help="the trajectory JSON (default: standard output)")
    ap.add_argument("--csv", help="samples as CSV: t,x,y,z,vx,vy,vz,ax,ay,az")
    ap.add_argument("--plot", help="a top-view figure (PNG)")
    ap.add_argument("--dt", type=float, default=0.05, help="sample spacing in seconds (default 0.05)")
    args = ap.parse_args(argv)
    import warnings

    warnings.simplefilter("ignore")  # numerical warnings would add lines; errors say what went wrong
    try:
        if not (math.isfinite(args.dt) and args.dt > 0):
            raise TaskError(f"--dt: expected a number of seconds > 0, got {args.dt:g}")
        check_targets({"-o": args.output, "--csv": args.csv, "--plot": args.plot})
        task = read_task(args.task)
        traj, world, path, limits, planning_s = solve(task)
        try:
            doc = output_document(traj, world, path, task.get("waypoints", []), limits, planning_s, args.dt)
        except ValueError as e:  # too many samples at this dt
            raise TaskError(str(e).replace("dt:", "--dt:", 1)) from None
        text = json.dumps(doc, indent=1)
        outputs = {}
        if args.output:
            outputs[args.output] = text.encode()
        if args.csv:
            outputs[args.csv] = csv_text(traj, args.dt).encode()
        if args.plot:
            outputs[args.plot] = figure_png(traj, world, args.dt)
        write_all(outputs)
        if not args.output:
            sys.stdout.write(text + "\n")
        c = doc["constraints"]
        print(f"trajopt: {doc['duration_s']:.1f} s, {doc['length_m']:.1f} m, planned in {planning_s:.2f} s; "
              f"{sum(v['ok'] for v in c.values())}/{len(c)} bounds hold", file=sys.stderr)
        return EXIT_OK
    except TaskError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except Infeasible as e:
        print(f"cannot be done: {e}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as e:  # never a traceback on the command line
        print(f"internal error: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
