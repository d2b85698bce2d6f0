"""The command line: ``trajopt solve task.json [-o trajectory.json] [--csv trajectory.csv]
[--plot figure.png] [--dt 0.05]`` and ``trajopt render worlds|delivery``. ``python -m
trajopt.solve`` takes the same arguments as ``trajopt solve``. Run with ``--help``.

The exit status comes from the error's class, never its text: 0 success; 2 an
:class:`~constraints.errors.InputError` (the input is wrong; the message names the field);
3 an :class:`~constraints.errors.InfeasibleError` (well formed, but it cannot be done: no path,
a point in an obstacle, or bounds that cannot all hold); 1 anything else.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import traceback
import warnings
from pathlib import Path

from constraints import InputError, TimeLimitError
from constraints.budget import CAPS, MAX_TIME_LIMIT_S

from . import evaluate_cmd, exports, html, render, robustness_cmd
from ..maps import map_files
from .exports import parse_origin
from .exits import EXIT_CODES, EXIT_INFEASIBLE, EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, exit_code  # noqa: F401  (re-exported)
from .exits import Parser as _Parser, parse as _parse
from .files import check_targets, write_all
from .signals import alarm, interrupts
from .output import csv_text, document_text, figure_png, output_document
from .batch import run_batch
from .task import is_map, read_task, sample_estimate, solve
from ..mission.workers import keep_freed_memory
from ..mission.workers import shutdown as shutdown_workers

__all__ = ["main", "solve_main", "console", "solve_console", "exit_now", "exit_code", "EXIT_OK", "EXIT_INTERNAL", "EXIT_INPUT", "EXIT_INFEASIBLE"]

TASK_HELP = """\
The task file is JSON: a plain list of points [[x, y, z], ...] (the waypoints, joined in free
space), or an object in which only "waypoints" is required:

  {
    "waypoints": [[5, 5, 1], [95, 95, 1]],          points [x, y, z] in metres, visited in order
    "world": "warehouse",                           optional; one of
             "warehouse" | "city" | {"scenario": "city", "seed": 3, "n_buildings": 100}
             | {"size": [100, 100, 5], "resolution": 1.0, "origin": [0, 0, 0],
                "boxes": [[xmin, ymin, zmin, xmax, ymax, zmax], ...]}
             | {"movingai": "maze.map", "resolution": 1.0, "height": 5.0}   (.map or .3dmap)
             | {"ros_map": "map.yaml", "height": 5.0}       (unknown cells are occupied)
             | {"geojson": "buildings.geojson", "resolution": 5.0, "origin": [lat, lon, alt],
                "height_property": "height"}    (origin: the coordinates are lon/lat)
                                                    a map's relative path is from the task's folder
    "limits": {"v_max": 5.0, "a_max": 2.5, "jerk_max": 10.0, "a_lat_max": 2.5,
               "yaw_rate_max_deg": 30, "gamma_max_deg": 30, "h_min": 10, "h_max": 95,
               "r_min": 2.0, "range_max": 15000, "safety_distance": 0.5,
               "uav_size": [0.8, 0.8, 0.4], "ascent_speed_max": 2.0, "ascent_accel_max": 1.0},
                                                    optional; any subset, the rest default;
                                                    h_min and h_max (both or neither) are the
                                                    altitude band: without them there is none,
                                                    or the world's (warehouse 0.5-4.5 m, city
                                                    10-95 m)
    "planner": {"algorithm": "hybrid", "lam": 1.0, "seed": 0}
                                                    optional, with a world; any option of
                                                    search.plan for that algorithm
    "time_limit_s": 10.0                            optional; planning stops after it (exit 3)
  }

The delivery mission: "world": "delivery" (or {"scenario": "delivery", "seed": 0}) plans
start -> warehouse exit -> ascent -> the delivery points -> back to the start, with an
optional "mission" object (all fields optional):

    "mission": {"route": ["D1", "D2", "D3", "D4", "D5", "D6"], "stop_at_deliveries": true,
                "hover_s": 0.0, "vertical_columns": true, "indoor_band": [0.5, 4.5],
                "outdoor_band": [10.0, 95.0], "boundary_margin": 4.0}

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
limit and ok for each bound), metrics (L, N, T, S, 1-S, C, A), dt, the limits used, the segments
(durations and coefficients) and, with a world, its real obstacle boxes. Without -o it goes
to standard output.

Many tasks: --batch DIR_OR_GLOB --out OUTDIR plans every task file into OUTDIR/<name>.json, one
line per task in OUTDIR/batch.jsonl; a rerun skips what is done. --time-limit SECONDS stops a
plan that takes longer (exit 3, no file). Caps on every input: docs/budgets.md.

Flight-stack files: --qgc (QGroundControl .plan), --wpl (QGC WPL 110), --px4 (setpoints, NED
CSV), --geojson (the track); --origin LAT,LON,ALT places the world's local ENU origin on the globe
(needed by --qgc and --wpl); conventions in docs/maps.md.

Exit status: 0 success; 2 the input is wrong (the message names the field); 3 the task is
well formed but cannot be done (a point in an obstacle, no path, or bounds that cannot all
hold: the message says which); 1 an internal error (a bug: please report it) or an interrupt.
A failed run writes no file.
"""


def add_solve_arguments(ap: argparse.ArgumentParser):
    ap.add_argument("task", nargs="?", help="the task file (JSON, see below); not with --batch")
    ap.add_argument("--batch", metavar="DIR_OR_GLOB", help="plan every task file of a folder (its *.json) or a glob "
                                                           "into --out: OUTDIR/<name>.json each, OUTDIR/batch.jsonl a "
                                                           "line per task; a rerun skips the tasks already done")
    ap.add_argument("--out", metavar="OUTDIR", help="the folder of a --batch")
    ap.add_argument("--workers", type=int, default=1, help="processes for a --batch, or for the searches and "
                                                           "flights of the delivery mission (default 1; with "
                                                           "--scheduler, ignored: the "
                                                           "cluster's workers)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="run a --batch's tasks on the Dask cluster at ADDRESS "
                                                           "(tcp://host:8786), as the evaluation does")
    ap.add_argument("-o", "--output", help="the trajectory JSON (default: standard output)")
    ap.add_argument("--csv", help="samples as CSV: t,x,y,z,vx,vy,vz,ax,ay,az")
    ap.add_argument("--plot", help="a top-view figure (PNG)")
    ap.add_argument("--html", help="an interactive 3-D page (self-contained HTML, opens offline): the obstacles, the "
                                   "trajectory coloured by speed, lateral acceleration, swing, heading rate or climb, "
                                   "the time profiles and the report")
    ap.add_argument("--dt", type=float, default=0.05, help="sample spacing in seconds (default 0.05)")
    ap.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                    help="stop planning after SECONDS (also the task's \"time_limit_s\"; the shorter holds): exit 3, "
                         "a line naming the stage, no file")
    ap.add_argument("--origin", help="where the world's (0, 0, 0) is on the globe: LAT,LON,ALT (degrees, degrees, "
                                     "metres above mean sea level); needed by --qgc and --wpl, and for lon/lat in "
                                     "--geojson")
    ap.add_argument("--qgc", help="a QGroundControl .plan mission: the planned path's waypoints (takeoff and land "
                                  "for the delivery mission), altitudes relative to home = the origin")
    ap.add_argument("--wpl", help="the same mission as a QGC WPL 110 waypoint file (MAVLink, ArduPilot)")
    ap.add_argument("--px4", help="setpoints every --dt s for a PX4 offboard node (CSV: timestamp in microseconds, "
                                  "x,y,z,vx,vy,vz,ax,ay,az in local NED, yaw along the velocity)")
    ap.add_argument("--geojson", help="the flown track (LineString) and the waypoints or delivery points (Points): "
                                      "[lon, lat, alt] with --origin, else local metres")


def run_solve(args) -> int:
    """Solve the task of args and write its outputs (all or none); the exit status."""
    warnings.simplefilter("ignore")  # numerical warnings would add lines; errors say what went wrong
    with interrupts():
        return _run_solve(args)


def _run_solve(args) -> int:
    try:
        if not (math.isfinite(args.dt) and args.dt > 0):
            raise InputError("--dt", f"expected a number of seconds > 0, got {args.dt:g}")
        if args.time_limit is not None and not (math.isfinite(args.time_limit) and 0 < args.time_limit <= MAX_TIME_LIMIT_S):
            raise InputError("--time-limit", f"expected a number of seconds in (0, {MAX_TIME_LIMIT_S:g}], got "
                                             f"{args.time_limit:g}")
        if args.batch is not None:
            return _run_batch(args)
        if args.scheduler is not None:
            raise InputError("--scheduler", "only with --batch (a single task runs here)")
        if args.task is None:
            raise InputError("task", "required (a task file), or --batch DIR_OR_GLOB --out OUTDIR")
        exports = {"--qgc": args.qgc, "--wpl": args.wpl, "--px4": args.px4, "--geojson": args.geojson,
                   "--html": args.html}
        check_targets({"-o": args.output, "--csv": args.csv, "--plot": args.plot, **exports}, inputs=[args.task])
        origin = parse_origin(args.origin) if args.origin is not None else None
        for flag in ("--qgc", "--wpl"):
            if exports[flag] and origin is None:
                raise InputError(flag, "needs --origin LAT,LON,ALT (the world is local ENU metres)")
        task = read_task(args.task)
        world = task.get("world") if isinstance(task, dict) else None
        if is_map(world):  # no output may replace a map file the task reads
            check_targets({"-o": args.output, "--csv": args.csv, "--plot": args.plot, **exports},
                          inputs=[args.task, *((m, "a map file the task reads") for m in map_files(world))])
        sample_estimate(task, args.dt)
        limit = min([v for v in (task.get("time_limit_s"), args.time_limit) if v is not None], default=None)
        if not 1 <= args.workers <= CAPS["workers"]:
            raise InputError("--workers", f"expected a whole number in [1, {CAPS['workers']}], got {args.workers}")
        with alarm(limit):
            sol = solve(task, limit, workers=args.workers)
        try:
            doc = output_document(sol, task.get("waypoints", []), args.dt)
        except InputError as e:  # too many samples at this dt
            raise (e.at("--dt") if e.field == "dt" else e) from None
        text = document_text(doc)
        outputs = {}
        if args.output:
            outputs[args.output] = text.encode()
        if args.csv:
            outputs[args.csv] = csv_text(sol.trajectory, args.dt).encode()
        if args.plot:
            outputs[args.plot] = figure_png(sol.trajectory, sol.world, args.dt)
        outputs.update(_exports(args, sol, task, origin))
        write_all(outputs)
        if not args.output:
            sys.stdout.write(text + "\n")
        c = doc["constraints"]
        print(f"trajopt: {doc['duration_s']:.1f} s, {doc['length_m']:.1f} m, planned in {sol.planning_time_s:.2f} s; "
              f"{sum(v['ok'] for v in c.values())}/{len(c)} bounds hold", file=sys.stderr)
        return EXIT_OK
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as e:  # never a traceback on the command line
        if isinstance(e, SystemError) and isinstance(e.__context__, TimeLimitError):
            e = e.__context__  # the timer fired inside a compiled kernel, which reports it so
        code = exit_code(e)
        if isinstance(e, MemoryError):
            print("error: the task needs more memory than this machine gives it (lower the resolution, the "
                  "number of points, or the limits that make a long flight)", file=sys.stderr)
        elif code == EXIT_INPUT:
            what = "cannot use a file: " if isinstance(e, OSError) else ""
            print(f"error: {what}{one_line(str(e))}", file=sys.stderr)
        elif code == EXIT_INFEASIBLE:
            print(f"cannot be done: {one_line(str(e))}", file=sys.stderr)
        else:
            where = traceback.extract_tb(e.__traceback__)[-1] if e.__traceback__ else None
            at = f" at {Path(where.filename).name}:{where.lineno}" if where else ""
            print(f"internal error (a bug in trajopt; please report it with the task file): {type(e).__name__}{at}: "
                  f"{one_line(str(e))}", file=sys.stderr)
        return code


def one_line(text: str) -> str:
    """text as one printable line: every character that is not printable (a newline, or one of
    the separators str.splitlines also breaks at) written as its escape, as a task's field names
    can hold any character."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)




def _run_batch(args) -> int:
    if args.task is not None:
        raise InputError("--batch", f"takes the tasks from DIR_OR_GLOB; drop the task file {args.task!r}")
    if not args.out:
        raise InputError("--out", "required with --batch (the folder of the results)")
    given = [f for f, v in (("-o", args.output), ("--csv", args.csv), ("--plot", args.plot), ("--html", args.html),
                            ("--qgc", args.qgc),
                            ("--wpl", args.wpl), ("--px4", args.px4), ("--geojson", args.geojson)) if v]
    if given:
        raise InputError(given[0], "not with --batch (a batch writes OUTDIR/<name>.json per task)")
    if args.workers < 1:
        raise InputError("--workers", f"expected a whole number >= 1, got {args.workers}")
    return run_batch(args.batch, args.out, args.dt, args.time_limit, args.workers, args.scheduler)


def _exports(args, sol, task, origin) -> dict:
    """The flight-stack files asked for: path -> bytes."""
    out = {}
    delivery = sol.mission is not None
    points = sol.path
    if args.qgc:
        out[args.qgc] = exports.dumps(exports.qgc_plan(points, origin, sol.limits.v_max, delivery)).encode()
    if args.wpl:
        out[args.wpl] = exports.wpl_text(points, origin, delivery).encode()
    if args.px4:
        out[args.px4] = exports.px4_csv(sol.trajectory, args.dt).encode()
    if args.html:
        m = sol.mission
        named = dict(m.points) if delivery else {}
        out[args.html] = html.trajectory_page(sol.trajectory, sol.world, sol.limits, named,
                                              None if delivery else task.get("waypoints"),
                                              m.columns if delivery else (), args.dt, f"trajopt: {Path(args.task).name}"
                                              ).encode()
    if args.geojson:
        named = (dict(sol.mission.points) if delivery
                 else {f"waypoints[{i}]": p for i, p in enumerate(task.get("waypoints", []))})
        out[args.geojson] = exports.dumps(exports.geojson_track(sol.trajectory, args.dt, named, origin)).encode()
    return out


def _solve_parser(prog: str) -> _Parser:
    ap = _Parser(prog=prog, description="Plan a payload-safe drone trajectory from a task file.",
                 epilog=TASK_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_solve_arguments(ap)
    return ap


def solve_main(argv=None, own_process: bool = False) -> int:
    """``python -m trajopt.solve ARGS`` as a function: the exit status (never ``sys.exit``).
    own_process: the command runs in a process of its own, which then keeps its freed memory
    for the next flight (:func:`~trajopt.mission.workers.keep_freed_memory`; a program that
    calls this function keeps its own allocator)."""
    args, code = _parse(_solve_parser("python -m trajopt.solve"), argv)
    if args is None:
        return code
    if own_process:
        keep_freed_memory()
    return run_solve(args)


def main(argv=None, own_process: bool = False) -> int:
    """The ``trajopt`` console script: ``trajopt solve ...``, ``trajopt render ...``, ``trajopt
    evaluate ...``, ``trajopt robustness ...``; the exit
    status (never ``sys.exit``). own_process: as for :func:`solve_main`, for ``solve`` (the
    other commands time plans in their process as a caller's would run)."""
    ap = _Parser(prog="trajopt", description="Payload-aware trajectory planning for cargo drones.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sp = sub.add_parser("solve", help="plan a trajectory from a task file", description="Plan a payload-safe drone "
                        "trajectory from a task file.", epilog=TASK_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_solve_arguments(sp)
    sp.set_defaults(run=run_solve)
    rp = sub.add_parser("render", help="make the figures and tables of results/", description=render.__doc__)
    render.add_arguments(rp)
    rp.set_defaults(run=render.run)
    ep = sub.add_parser("evaluate", help="rerun the paper's evaluation (Tables 5-9)", description=evaluate_cmd.__doc__)
    evaluate_cmd.add_arguments(ep)
    ep.set_defaults(run=evaluate_cmd.run)
    bp = sub.add_parser("robustness", help="the robustness scenarios of section 5.4", description=robustness_cmd.__doc__)
    robustness_cmd.add_arguments(bp)
    bp.set_defaults(run=robustness_cmd.run)
    args, code = _parse(ap, argv)
    if args is None:
        return code
    if own_process and args.run is run_solve:
        keep_freed_memory()
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())


def exit_now(code: int):
    """End the process with ``code`` once the outputs are written: the streams and the log
    handlers flushed, the interpreter's teardown skipped (freeing numba's and the solvers'
    modules one by one took 0.3 s of the cold command's 2.2 s; every file is already closed,
    and nothing else is left to do)."""
    sys.stdout.flush()
    sys.stderr.flush()
    logging.shutdown()
    shutdown_workers(now=True)  # atexit is skipped too: the workers end with the command
    os._exit(code)


def console():
    """The ``trajopt`` console script: :func:`main` in a process of its own, then
    :func:`exit_now`."""
    exit_now(main(own_process=True))


def solve_console():
    """``python -m trajopt.solve``: :func:`solve_main` in a process of its own, then
    :func:`exit_now`."""
    exit_now(solve_main(own_process=True))
