"""Render results/: ``trajopt render worlds --out results/worlds`` (the world figures) and
``trajopt render delivery --task examples/delivery.json --out results/delivery`` (plans the
delivery mission and writes its trajectory JSON and CSV, figures and summary.md). Both run
from ``make run``; ``python -m trajopt.render`` takes the same arguments."""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from constraints import InfeasibleError, InputError
from constraints.kinematics import JUDGING_SPEED

from .. import worlds
from ..metrics import STOP_RADIUS_M
from ..mission import PAPER_HYBRID, add_reference
from ..mission import plan as mission_plan
from ..mission.workers import resolve_workers, shutdown
from . import html, plotting
from .browser import screenshot
from ..payload import pendulum_summary, simulate_pendulum
from .files import write_all
from .output import csv_text, document_text, output_document
from .task import is_delivery, read_task, solve

__all__ = ["render_worlds", "render_delivery", "summary_markdown", "main"]

COMMAND = "trajopt render worlds --out {out}"
DELIVERY_COMMAND = "trajopt render delivery --task {task} --out {out}"


def render_worlds(out: Path, seed: int = 0) -> list[Path]:
    """The world figures and their README into out; the paths written."""
    written = []
    for make in (worlds.warehouse, lambda: worlds.city(seed), lambda: worlds.delivery(seed)):
        written += plotting.world_figures(make(), out)
    readme = out / "README.md"
    lines = [
        "# World figures",
        "",
        f"Made by `{COMMAND.format(out=out)}` (also `make run`); city seed {seed}.",
        "The paper's Figures 1 (warehouse) and 2 (city) are the models these reproduce;",
        "the choices the paper leaves open (shelf footprint, walls, exit bay, building sizes",
        "and heights) are listed in `trajopt/worlds.py`.",
        "",
    ] + [f"- `{p.name}`" for p in written]
    readme.write_text("\n".join(lines) + "\n")
    return written + [readme]


#: warm plans timed after the first, the fastest reported
WARM_RUNS = 5


def _cold_command(task: Path) -> tuple[float, str, str]:
    """Wall time of the planning command in a fresh interpreter (imports, kernel cache, JIT):
    the fastest of WARM_RUNS runs, as the warm figure (each run is a new process, so each is
    cold; the fastest is the one the rest of the machine disturbed least); the command; and
    what it read the packages' modules from (:func:`_bytecode_words`, before the runs)."""
    read_from = _bytecode_words()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "trajopt.solve", str(task), "-o", str(Path(tmp) / "t.json")]
        best = float("inf")
        for _ in range(WARM_RUNS):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
        return best, f"trajopt solve {task} -o /tmp/t.json", read_from


#: the packages whose bytecode :func:`_stale_bytecode` reads
PACKAGES = ("trajopt", "search", "constraints")


def _bytecode_current(source: Path) -> bool:
    """Whether Python would load the module at source from its cached bytecode, by the rule of
    CPython's loader: the cache's magic number is this interpreter's, and its header holds the
    source's mtime (whole seconds) and size, or, for hash-based bytecode, the source's hash
    (unless unchecked)."""
    try:
        with open(importlib.util.cache_from_source(str(source)), "rb") as f:
            head = f.read(16)
    except OSError:
        return False
    if len(head) < 16 or head[:4] != importlib.util.MAGIC_NUMBER:
        return False
    flags = int.from_bytes(head[4:8], "little")
    if flags & 0b1:  # hash-based: checked against the source unless unchecked
        return not flags & 0b10 or head[8:16] == importlib.util.source_hash(source.read_bytes())
    st = source.stat()
    return (int.from_bytes(head[8:12], "little") == int(st.st_mtime) & 0xFFFFFFFF
            and int.from_bytes(head[12:16], "little") == st.st_size & 0xFFFFFFFF)


def _stale_bytecode(root: Path | None = None) -> tuple[int, int]:
    """(stale, modules): how many of the modules of trajopt, search and constraints under root
    (default: where this package is) Python would compile from source, not load from their
    bytecode (:func:`_bytecode_current`), and how many there are. Where Python may not write
    bytecode (PYTHONDONTWRITEBYTECODE, as on this project's machines), a stale module is
    compiled at every start of a command that imports it: ``make bytecode`` writes it, as pip
    does for a package it installs."""
    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    sources = [src for package in PACKAGES for src in (root / package).rglob("*.py")]
    return sum(not _bytecode_current(src) for src in sources), len(sources)


def _bytecode_words() -> str:
    """What the cold command reads the packages' modules from, for the summary."""
    stale, modules = _stale_bytecode()
    if not modules:
        return "the packages' modules not found beside this one"
    if not stale:
        return f"the packages' {modules} modules read from their bytecode"
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        return (f"{stale} of the packages' {modules} modules without current bytecode, compiled at each start where "
                "imported: `make bytecode` writes it")
    return f"{stale} of the packages' {modules} modules without current bytecode until the first run writes it"


#: the warm plans of :func:`_kept_memory_plan`, in a process of their own
_KEPT_PLAN = """
import sys
from trajopt.io.task import read_task, solve
from trajopt.mission.workers import keep_freed_memory
if not keep_freed_memory():
    print("nan")
    raise SystemExit
task = read_task(sys.argv[1])
solve(task)
print(min(solve(task).planning_time_s for _ in range(int(sys.argv[2]))))
"""


def _kept_memory_plan(task: Path) -> float | None:
    """The fastest of WARM_RUNS warm plans (s) as a program that plans again and again can have
    them: in a process that keeps its freed memory (:func:`keep_freed_memory`, as the workers and
    ``trajopt solve`` do), a fresh one, so that this process's allocator stays as it was; None
    where the allocator cannot be told to."""
    out = subprocess.run([sys.executable, "-c", _KEPT_PLAN, str(task), str(WARM_RUNS)], check=True, capture_output=True,
                         text=True).stdout.split()
    value = float(out[-1]) if out else math.nan
    return None if math.isnan(value) else value


#: plans timed on the workers: their times spread wider than one process's (the two workers'
#: hand-overs and the pool's messages add their own jitter to the machine's), the fastest of 5
#: read 0.117 s where the fastest of 12 had read 0.094 s a minute before; the summary gives the
#: fastest and the median of these
PARALLEL_RUNS = 10


def _parallel_plan(t_in):
    """(the fastest of PARALLEL_RUNS plans with the flights on one worker process per CPU, after
    one that starts the workers, and the median of their planning times, s), or None on a
    machine with one CPU."""
    workers = resolve_workers("auto")
    if workers < 2:
        return None
    solve(t_in, workers=workers)
    try:
        runs = [solve(t_in, workers=workers) for _ in range(PARALLEL_RUNS)]
    finally:
        shutdown()
    return min(runs, key=lambda x: x.planning_time_s), float(statistics.median(r.planning_time_s for r in runs))


def _other_flights_plan(t_in):
    """The fastest of WARM_RUNS plans with the flights the other way than by default
    (``trajopt.mission.plan.FLIGHTS_ON_A_THREAD`` flipped: on a thread beside the search, or
    in line after it): what the thread saves or costs on this machine, beside the default."""
    before = mission_plan.FLIGHTS_ON_A_THREAD
    mission_plan.FLIGHTS_ON_A_THREAD = not before
    try:
        return min((solve(t_in) for _ in range(WARM_RUNS)), key=lambda x: x.planning_time_s)
    finally:
        mission_plan.FLIGHTS_ON_A_THREAD = before


def _flights_mode(sol) -> dict:
    m = sol.mission
    return {"flights_on_a_thread": bool(m.info.get("flights_on_a_thread")), "planning_time_s": sol.planning_time_s,
            "stages_s": m.stages, "plan_mission_s": m.planning_time_s}


def render_delivery(task: Path, out: Path, dt: float = 0.05, cold: bool = True) -> tuple[list[Path], str]:
    """Plan the mission of ``task``, write trajectory.json / .csv, the figures and summary.md
    into out; return the paths and the short table printed to the terminal. cold: also time
    the cold command, and the warm plans in a process that keeps its freed memory
    (:func:`_kept_memory_plan`; both in fresh processes)."""
    t_in = read_task(str(task))
    if not is_delivery(t_in.get("world")):
        raise InputError("world", f"render delivery needs the delivery world, got {t_in.get('world')!r}")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    solve(t_in)  # the first plan in this process: loads the kernel cache, imports the solvers
    cold_s = time.perf_counter() - t0
    # warm: the fastest of WARM_RUNS more plans (a shared machine's noise is +-30 % on one run;
    # they are the same plan, so any one's output is the output)
    sol = min((solve(t_in) for _ in range(WARM_RUNS)), key=lambda x: x.planning_time_s)
    other = _other_flights_plan(t_in)
    parallel = _parallel_plan(t_in)
    kept_s = _kept_memory_plan(task) if cold else None
    add_reference(sol.mission)  # toppra's bound on the same curves: the yardstick, not part of the plan
    pendulum = simulate_pendulum(sol.mission.trajectory)  # the slung load, after planning (not timed)
    command_s, command, read_from = _cold_command(task) if cold else (float("nan"), "", "")
    doc = output_document(sol, t_in.get("waypoints", []), dt)
    doc["mission"]["planning_time_cold_s"] = cold_s
    if kept_s is not None:
        doc["mission"]["planning_time_freed_memory_kept_s"] = kept_s
    doc["mission"]["flights_on_a_thread"] = bool(sol.mission.info.get("flights_on_a_thread"))
    doc["mission"]["flights_modes"] = [_flights_mode(sol), _flights_mode(other)]  # the default first
    if parallel is not None:
        fastest, median_s = parallel
        doc["mission"]["parallel"] = {"workers": fastest.mission.workers, "planning_time_s": fastest.planning_time_s,
                                      "median_s": median_s, "runs": PARALLEL_RUNS, "stages_s": fastest.mission.stages}
    m = sol.mission
    doc["mission"]["pendulum"] = pendulum_summary(pendulum, {n: m.arrivals[n] for n in m.route if n in m.arrivals})
    files = {out / "trajectory.json": document_text(doc).encode(), out / "trajectory.csv": csv_text(sol.trajectory, dt).encode()}
    write_all({str(k): v for k, v in files.items()})
    m = sol.mission
    page = out / "mission.html"
    write_all({str(page): html.trajectory_page(m.trajectory, sol.world, m.limits, m.points, columns=m.columns, dt=dt,
                                               title="trajopt: the delivery mission").encode()})
    written = list(files) + [page] + plotting.mission_figures(sol.mission, sol.world, out, dt, pendulum=pendulum)
    shot = screenshot(page, out / "mission_page.png")
    if shot is not None:
        written.append(shot)
    text, short = summary_markdown(doc, task, out, cold_s, command_s, command, read_from)
    (out / "summary.md").write_text(text)
    return written + [out / "summary.md"], short


def _mode_words(on_thread: bool) -> str:
    return "on a thread beside the search" if on_thread else "in line after the search"


def _stage_lines(mi) -> list:
    """Where the warm plan's time goes, with the flights in line (the stages add up to the
    planning time) and on a thread beside the search (the stages overlap)."""
    def split(stages):
        return ", ".join(f"{k[:-2].replace('_', ' ')} {v:.3f}" for k, v in stages.items() if k != "flights_s")

    lines = []
    for mode in mi.get("flights_modes", []):
        if mode["flights_on_a_thread"]:
            lines += ["With the flights on a thread beside the search, each as soon as its legs are (the "
                      "search's compiled kernels run without Python's lock, so a flight runs meanwhile; each stage is "
                      f"its thread's wall time, its waits for the other thread included, so they overlap; the fastest "
                      f"of {WARM_RUNS}: {mode['planning_time_s']:.3f} s) (s): {split(mode['stages_s'])} (the flights "
                      f"from the first one handed over to the last one's end, {mode['stages_s']['flights_s']:.3f}).", ""]
        else:
            lines += ["Where the warm plan's time goes in one process, with the flights in line after the search "
                      f"(the fastest of {WARM_RUNS}: {mode['planning_time_s']:.3f} s; the stages add up to "
                      f"`plan_mission`'s own {mode['plan_mission_s']:.3f} s, the task's reading and checks aside) (s): "
                      f"{split(mode['stages_s'])} (the flights: qp, time map, retime other and their part of other, "
                      f"{mode['stages_s']['flights_s']:.3f}).", ""]
    return lines[:-1]


def _parts_table(doc, cold_s, command_s, command) -> tuple[list, list]:
    """The paper's parts beside its hybrid rows: (markdown rows, the terminal's short table)."""
    mi = doc["mission"]
    parts = mi["parts"]
    nodes = {"indoor": 0, "outdoor": 0}
    for leg in mi["legs"]:
        if leg["domain"] in nodes and (leg["domain"] == "outdoor" or leg["name"] == "start -> indoor_goal"):
            nodes[leg["domain"]] += leg["nodes_expanded"]
    nodes["overall"] = nodes["indoor"] + nodes["outdoor"]
    nodes["whole mission"] = sum(leg["nodes_expanded"] for leg in mi["legs"])

    def fmt(r, n):
        return (f"{r['L']:.2f} | {r['N']} | {n} | {r['T']:.3f} | {r['S']:.4f} | {r['1-S']:.4f} | {r['C']} | {r['A']:.1f}")

    head = "| part | source | L (m) | N (waypoints) | search nodes | T (s) | S | 1 - S | C | A (deg) |\n" + "|---" * 10 + "|"
    lines, short = [head], ["part            L (m)    C    A (deg)  1-S     paper L   C     A     1-S"]
    names = [k for k in mi["arrivals"] if k not in ("start", "indoor_goal", "transition", "takeoff")]
    via = f"{names[0]}..{names[-1]}" if len(names) > 1 else (names[0] if names else "")
    for key, label in (("indoor", "indoor (start -> indoor goal)"), ("outdoor", f"outdoor (take-off -> {via} -> take-off)"),
                       ("overall", "overall (indoor + exit + ascent + outdoor)"), ("whole mission", "whole mission (and back to start)")):
        r = parts[key]
        lines.append(f"| {label} | trajopt | {fmt(r, nodes[key])} |")
        pk = "overall" if key == "overall" else key
        paper = PAPER_HYBRID.get(pk) if key != "whole mission" else None
        if paper:
            lines.append(f"| | paper (hybrid, Table {dict(indoor=5, outdoor=6, overall=7)[pk]}) | {paper['L']:.2f} | | "
                         f"{paper['N']} | {paper['T']:.3f} | | {paper['1-S']:.4f} | {paper['C']:g} | {paper['A']:.1f} |")
        short.append(f"{key:<15} {r['L']:8.1f} {r['C']:4d} {r['A']:8.1f}  {r['1-S']:.4f}"
                     + (f"   {paper['L']:8.1f} {paper['C']:5.1f} {paper['A']:5.1f} {paper['1-S']:.4f}" if paper else ""))
    par = doc["mission"].get("parallel")
    short.append(f"planning time {doc['planning_time_s']:.3f} s warm"
                 + (f" ({par['planning_time_s']:.3f} s with the flights on {par['workers']} workers)" if par else "")
                 + f" (target 0.10 s; the paper 1.409 s), {cold_s:.2f} s first in a fresh process"
                 + (f", {command_s:.2f} s the cold command" if command else ""))
    short.append(f"flight {doc['duration_s']:.1f} s, {doc['length_m']:.1f} m; "
                 f"{sum(v['ok'] for v in doc['constraints'].values())}/{len(doc['constraints'])} bounds hold")
    return lines, short


def _payload_rows(doc) -> list:
    """What the payload feels, each figure beside its bound (markdown rows)."""
    mi, c = doc["mission"], doc["constraints"]
    pay = mi["payload"]
    return [
        "| figure | worst | bound |",
        "|---|---|---|",
        f"| lateral acceleration | {pay['a_lat_max']:.2f} m/s^2 | {c['lateral_acceleration']['limit']:.2f} |",
        f"| payload swing angle atan(v omega / g) | {pay['swing_angle_max_deg']:.1f} deg | (follows from the lateral bound) |",
        f"| heading rate (where speed >= {JUDGING_SPEED:g} m/s) | {math.degrees(c['heading_rate']['worst']):.1f} deg/s | "
        f"{math.degrees(c['heading_rate']['limit']):.0f} |",
        f"| climb angle (outside the ascent and descent columns) | {math.degrees(c['climb_angle']['worst']):.1f} deg | "
        f"{math.degrees(c['climb_angle']['limit']):.0f} |",
        f"| vertical speed in the columns | {c['ascent_speed']['worst']:.2f} m/s | {c['ascent_speed']['limit']:.2f} |",
        f"| vertical acceleration in the columns | {c['ascent_acceleration']['worst']:.2f} m/s^2 | "
        f"{c['ascent_acceleration']['limit']:.2f} |",
        f"| minimum clearance (centre to nearest real box) | {c['clearance']['worst']:.2f} m | >= "
        f"{c['clearance']['limit']:.2f} (bounding sphere + safety distance) |",
        f"| time below {JUDGING_SPEED:g} m/s in mid-air (tight corners, > {STOP_RADIUS_M:g} m from any stop) | "
        f"{mi['slow_in_mid_air_s']:.1f} s | target under 2 s |",
        f"| sideways drift in the ascent and descent columns (per axis) | {mi['column_drift_m']:.2g} m | "
        + ("0.5 (vertical columns: at rest at both ends, straight up and down) |" if mi["options"]["vertical_columns"]
           else f"{mi['options']['boundary_margin']:g} (the column's box) |"),
    ] + _pendulum_rows(mi.get("pendulum"))


PENDULUM_NOTE = [
    "The quasi-static swing atan(v omega / g) is the angle a load would settle at in a steady turn (what the",
    "paper reports, and what the lateral-acceleration bound caps at atan(2.5 / 9.81) = 14.3 deg). The",
    "simulated load (`trajopt.payload`, a spherical pendulum integrated by solve_ivp) swings further: the",
    "acceleration changes within a fraction of the pendulum's 2 s period (10 m/s^3 reaches 2.5 m/s^2 in",
    "0.25 s), so a step of tilt phi leaves it swinging between 0 and 2 phi, and with no damping what each",
    "manoeuvre leaves adds to what the last one left. Bounding the real swing needs the pendulum in the",
    "planning (input shaping, or the load's state in the optimisation), which trajopt does not do yet.",
    "",
]


def _pendulum_rows(pe) -> list:
    """The simulated slung load beside the quasi-static swing (markdown rows), if simulated."""
    if not pe:
        return []
    res = [f"{n} {max(v):.1f}" for n, v in pe["residual_swing_deg"].items() if v]
    larger = "simulated" if pe["worst_swing_deg"] > pe["quasi_static_worst_deg"] else "quasi-static"
    return [
        f"| payload swing, simulated spherical pendulum (cable {pe['cable_length_m']:g} m, damping "
        f"{pe['damping_per_s']:g} 1/s) | {pe['worst_swing_deg']:.1f} deg at t = {pe['worst_at_t']:.1f} s | "
        f"quasi-static worst {pe['quasi_static_worst_deg']:.1f} deg on the same samples ({larger} is larger) |",
        f"| residual swing at each delivery point (largest over {pe['residual_window_s']:g} s from arrival) | "
        f"{', '.join(res)} deg | (the load keeps swinging where it is to be released) |",
    ]


def summary_markdown(doc, task, out, cold_s, command_s, command, read_from="") -> tuple[str, str]:
    """summary.md's text and the short table for the terminal (read_from: what the cold
    command read the packages' modules from, :func:`_bytecode_words`)."""
    mi, c = doc["mission"], doc["constraints"]
    lines, short = _parts_table(doc, cold_s, command_s, command)
    text = [
        "# The delivery mission",
        "",
        f"Made by `{DELIVERY_COMMAND.format(task=task, out=out)}` (part of `make run`) from `{task}`.",
        "Files: `trajectory.json` and `trajectory.csv` (the formats of docs/design.md; not committed, `make run`",
        "writes them), `overview_3d.png`, `top.png`, `indoor.png`, `exit_3d.png`, `profiles.png`, and the interactive",
        "page [`mission.html`](mission.html) (turn, zoom, hover; `mission_page.png` is it in headless Chromium).",
        "",
        f"Flight: {doc['duration_s']:.1f} s, {doc['length_m']:.1f} m flown (range {c['range']['limit']:.0f} m), "
        f"{len(mi['flights'])} rest-to-rest flight" + ("s (" if len(mi["flights"]) > 1 else " (")
        + ("a stop at each delivery point" + (f", {mi['options']['hover_s']:g} s hover" if mi['options']['hover_s'] else "")
           if mi["options"]["stop_at_deliveries"] else "through the delivery points without stopping")
        + ("; at rest at the foot and the top of each vertical column" if mi["options"]["vertical_columns"] else "") + ")."
        + (f" Toppra's time-optimal bound on the same curves: {mi['reference_flight_time_s']:.1f} s, so the flight takes "
           f"{doc['duration_s'] / mi['reference_flight_time_s']:.3f}x it (target 1.05x)." if mi.get("reference_flight_time_s") else ""),
        "",
        "## Planning time",
        "",
        f"- warm (the fastest of {WARM_RUNS} plans after the first in the same process, the flights "
        f"{_mode_words(mi.get('flights_on_a_thread'))}): **{doc['planning_time_s']:.3f} s** (target 0.10 s; the paper: "
        "1.409 s in MATLAB)",
        *([f"- the same with the flights {_mode_words(mode['flights_on_a_thread'])} "
           f"(`trajopt.mission.plan.FLIGHTS_ON_A_THREAD = {mode['flights_on_a_thread']}`; `python "
           f"benchmarks/flights_thread.py` alternates the two): {mode['planning_time_s']:.3f} s"
           for mode in mi.get("flights_modes", [])[1:]]),
        *([f"- warm in one process with freed memory kept for the next flight (`trajopt.mission.workers.keep_freed_memory()`, "
           f"what the workers and `trajopt solve` do in their own processes; the library leaves a caller's allocator "
           f"alone; the fastest of {WARM_RUNS} in a fresh process): "
           f"{mi['planning_time_freed_memory_kept_s']:.3f} s"] if mi.get("planning_time_freed_memory_kept_s") else []),
        *([f"- warm, on {mi['parallel']['workers']} worker processes (`trajopt solve --workers "
           f"{mi['parallel']['workers']}`, `plan_mission(..., workers={mi['parallel']['workers']})`, one per CPU of this "
           f"machine; the legs searched and the flights flown there, the same trajectory): "
           f"**{mi['parallel']['planning_time_s']:.3f} s**, the fastest of {mi['parallel']['runs']} plans after one that "
           f"starts the workers (their median {mi['parallel']['median_s']:.3f} s); the legs' searches "
           f"{mi['parallel']['stages_s']['search_s']:.3f} s and the flights' stages "
           f"{sum(mi['parallel']['stages_s'][k] for k in ('qp_s', 'time_map_s', 'retime_other_s')):.3f} s summed over "
           f"the workers, the flights {mi['parallel']['stages_s']['flights_s']:.3f} s from the first one handed over to "
           "the last one's end"] if mi.get("parallel") else []),
        f"- first plan in a fresh process (kernel cache, solver imports): {cold_s:.3f} s",
        f"- the cold command `{command}`: {command_s:.2f} s wall (the fastest of {WARM_RUNS} fresh processes, "
        f"{read_from or 'its modules as they were'}; target 2.0 s)" if command else "",
        "",
        *_stage_lines(mi),
        "",
        "## The paper's metrics",
        "",
        "L path length; N waypoints of the planner's polyline after RDP (N of docs/worlds.md); search nodes, the",
        "paper's 'Number of Search Nodes' column (nodes expanded); T search time of the part's legs (for the",
        "whole mission: every stage); S Eq. 15 (1 is straight); 1 - S the tables' 'Smoothness' column (it falls",
        "as paths get smoother); C turns above 5 deg; A mean turning angle over those turns. The paper's",
        "overall row adds its indoor and outdoor rows (135.11 + 6634.80 = 6769.91 m of its 6770.94);",
        "our overall adds the exit (8.1 m) and the 20 m ascent, and the whole mission also flies back.",
        "",
        *lines,
        "",
        "Our paths are the polylines the trajectory follows, after RDP: a few long segments with real",
        "turns, so 1 - S is larger than the paper's, whose paths have thousands of points (small angles",
        "average down). The paper's text gives other outdoor figures than its Table 6 (6500.42 m, 40.1",
        "turns, 34.7 deg against 6634.80 m, 45, 40.0 deg); the table is quoted here. Indoors, with 12 m",
        "shelves at the Table 2 centres, every near-shortest route weaves between shelves (see",
        "docs/search.md): 16 turns, not the paper's 4.",
        "",
        "Where the paper is inconsistent about the mission, we follow Table 2: six delivery points (its",
        "text says five), the take-off point 20 m above the transition point ([100, 100, 25] over",
        "[100, 100, 5]; its text says 10 m), the transition point [100, 100, 5] (section 5.4 uses",
        "(102, 102, 3)). The exit from the indoor goal [95, 95, 1] to the transition point climbs at",
        "29.5 deg, just inside the 30 deg bound; the vertical column is exempt from the climb angle",
        "and bounded instead by ascent_speed_max and ascent_accel_max.",
        "",
        "## What the payload feels (the whole trajectory, dense samples)",
        "",
        *_payload_rows(doc),
        "",
        *(PENDULUM_NOTE if mi.get("pendulum") else []),
        "## Every bound on dense samples",
        "",
        "| bound | worst | limit | ok |",
        "|---|---|---|---|",
        *[f"| {k} | {v['worst']:.4g} | {v['limit']:.4g} | {'yes' if v['ok'] else 'NO'} |" for k, v in c.items()],
        "",
        "![overview](overview_3d.png)",
        "",
    ]
    return "\n".join(x for x in text if x is not None) + "\n", "\n".join(short)


def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument("what", choices=["worlds", "delivery"], help="which results to render")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default results/<what>)")
    parser.add_argument("--seed", type=int, default=0, help="city seed (worlds)")
    parser.add_argument("--task", type=Path, default=Path("examples/delivery.json"),
                        help="the mission (delivery; default examples/delivery.json)")
    parser.add_argument("--no-cold", action="store_true", help="skip timing the cold command (delivery)")


def run(args) -> int:
    """Render what args asks for; prints the paths written (this is the command line). The exit
    status as ``trajopt solve``'s: 2 input error, 3 cannot be done, 1 a file error."""
    out = args.out or Path("results") / args.what
    try:
        if args.what == "worlds":
            written = render_worlds(out, args.seed)
        else:
            written, short = render_delivery(args.task, out, cold=not args.no_cold)
            print(short)
    except (InputError, InfeasibleError) as exc:
        print(f"{'cannot be done' if isinstance(exc, InfeasibleError) else 'error'}: {exc}", file=sys.stderr)
        return 3 if isinstance(exc, InfeasibleError) else 2
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for p in written:
        print(p)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="trajopt render", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))
