"""``trajopt robustness [--out DIR] [--scenarios NAMES] [--seed N] [--no-figures]``: the
robustness scenarios of paper section 5.4 (:mod:`trajopt.disturbances`): per scenario
``DIR/<scenario>/trajectory.json`` (the output format of ``trajopt solve``), ``figure.png`` (like
the paper's Figures 25-27, with the payload swing over time from the simulated pendulum and
from the quasi-static formula), for the intruder ``obstacles.json`` (its radius and its centre
over time); and ``DIR/summary.md`` with the paper's figures beside ours. ``python -m
trajopt.robustness`` takes the same arguments."""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import time
from pathlib import Path


from constraints import InfeasibleError, InputError, NoPathError

from .. import worlds
from ..disturbances import SCENARIOS, START
from ..payload import simulate_pendulum
from . import plotting
from .exits import EXIT_INFEASIBLE, EXIT_INPUT, Parser, parse
from .files import write_all
from .output import document_text, output_document
from .task import Solution

__all__ = ["add_arguments", "run", "main", "DEFAULT_OUT", "summary_text"]

DEFAULT_OUT = Path("results/robustness")
COMMAND = "trajopt robustness --out {out}"


def _names(text: str):
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected one or more of {', '.join(SCENARIOS)}, got {text!r}")
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown scenario {unknown[0]!r} (valid: {', '.join(SCENARIOS)})")
    return names


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def add_arguments(ap):
    ap.add_argument("--out", default=str(DEFAULT_OUT), help=f"output directory (default {DEFAULT_OUT})")
    ap.add_argument("--scenarios", type=_names, default=tuple(SCENARIOS),
                    help=f"which to run, comma-separated (default all: {', '.join(SCENARIOS)})")
    ap.add_argument("--seed", type=_seed, default=0, help="the noise's seed (noisy_points, wind_gust; default 0)")
    ap.add_argument("--no-figures", dest="figures", action="store_false", help="skip the figures")


def _run_one(name, world, seed):
    fn = SCENARIOS[name]
    return fn(world, seed=seed) if name != "dynamic_obstacle" else fn(world)


def run(args) -> int:
    out = Path(args.out)
    world = worlds.city()
    results, files = {}, {}
    for name in args.scenarios:
        t0 = time.perf_counter()
        try:
            sc = _run_one(name, world, args.seed)
        except InputError as e:
            print(f"error: {name}: {e}", file=sys.stderr)
            return EXIT_INPUT
        except (InfeasibleError, NoPathError) as e:  # no partial output: nothing is written
            print(f"error: {name}: {e}", file=sys.stderr)
            return EXIT_INFEASIBLE
        pendulum = simulate_pendulum(sc.trajectory)
        doc = output_document(Solution(sc.trajectory, sc.world, sc.path, sc.limits, sc.planning_time_s), sc.path, 0.05)
        doc["scenario"] = {"name": name, "ours": sc.ours, "paper": sc.paper,
                           "pendulum": {"cable_length_m": pendulum.cable_length,
                                        "worst_swing_deg": math.degrees(pendulum.worst_swing),
                                        "quasi_static_worst_deg": math.degrees(pendulum.worst_quasi_static)}}
        files[out / name / "trajectory.json"] = document_text(doc).encode()
        for fname, data in sc.files.items():
            files[out / name / fname] = (json.dumps(data, separators=(",", ":")) + "\n").encode()
        if args.figures:
            buf = io.BytesIO()
            plotting.robustness_figure(sc, pendulum).savefig(buf, format="png")
            files[out / name / "figure.png"] = buf.getvalue()
        results[name] = (sc, pendulum)
        print(f"{name}: {sc.trajectory.duration:.1f} s, {sc.trajectory.length():.1f} m, "
              f"{sum(c.ok for c in sc.trajectory.report.values())}/{len(sc.trajectory.report)} bounds hold "
              f"({time.perf_counter() - t0:.1f} s)")
    files[out / "summary.md"] = summary_text(results, out, args.seed, args.figures).encode()
    for path in files:
        path.parent.mkdir(parents=True, exist_ok=True)
    write_all({str(k): v for k, v in files.items()})
    print(out / "summary.md")
    return 0


def _f(x, fmt=".1f"):
    return "" if x is None else format(x, fmt)


def summary_text(results, out, seed, figures: bool = True) -> str:
    """summary.md: the paper's figures of section 5.4 beside ours."""
    lines = ["# Robustness (paper section 5.4)", "",
             f"Made by `{COMMAND.format(out=out)}` (also `make run`), seed {seed}. The leg: our take-off point "
             f"{list(START)} to D1 in the city (the paper's S (102, 102, 3) lies in the exit bay, under the city's "
             "10-95 m band). Every bound of the report is checked on samples every 0.02 s; the swing is the "
             "quasi-static atan(v omega / g) the paper reports, and a simulated 1 m pendulum beside it "
             "(`trajopt.payload`).", ""]
    for name, (sc, pend) in results.items():
        o, p, rep = sc.ours, sc.paper, sc.trajectory.report
        held = "every bound holds" if rep.ok else f"FAILS: {', '.join(rep.failed())}"
        lines += [f"## {name.replace('_', ' ')}", "", f"{sc.trajectory.duration:.1f} s, {held}. "
                  f"Swing: quasi-static worst {math.degrees(pend.worst_quasi_static):.1f} deg, simulated pendulum "
                  f"worst {math.degrees(pend.worst_swing):.1f} deg. Files: `{name}/trajectory.json`"
                  + (f", `{name}/figure.png`" if figures else "")
                  + (", `dynamic_obstacle/obstacles.json`" if name == "dynamic_obstacle" else "") + ".", ""]
        lines += _rows(name, o, p, sc)
        lines += ["", f"![{name}]({name}/figure.png)", ""] if figures else [""]
    return "\n".join(lines) + "\n"


def _rows(name, o, p, sc) -> list:
    head = ["| figure | ours | paper (hybrid) | paper (baseline) |", "|---|---|---|---|"]
    if name == "dynamic_obstacle":
        b, h = p["basic_apf"], p["hybrid"]
        so = o["sensor_only"]
        return head + [
            f"| path length (m) | {o['L_m']:.1f} | {h['L_m']} | {b['L_m']} (basic APF) |",
            f"| planning time per replan (s) | median {_f(o['replan_s_median'], '.3f')}, worst "
            f"{_f(o['replan_s_worst'], '.3f')} over {o['timed_replans']} replans (this flight's {o['replans']} and the "
            f"intruder 1-2 s earlier and later) | {h['planning_s']} | |",
            f"| closest approach to the intruder (m) | {o['min_distance_to_centre_m']:.1f} to its centre, "
            f"{o['min_clearance_to_surface_m']:.1f} to its surface | {h['min_distance_m']} | |",
            f"| the first plan, not replanned: clearance to its surface (m) | {o['without_replanning_clearance_m']:.1f} "
            "(a collision) | | |",
            f"| with only a sensor's constant-velocity prediction | {so['status']}: {so['replans']} replans from "
            f"{_f(so['first_seen_s'])} s, {so['replans_kept'] or 'none'} kept; clearance {so['clearance_m']:.1f} m | | |",
            f"| swing, worst / mean (deg) | {o['swing_max_deg']:.1f} / {o['swing_mean_deg']:.2f} | "
            f"{h['swing_max_deg']} / {h['swing_mean_deg']} | {b['swing_max_deg']} (basic APF) |",
            "", f"The intruder (radius 20 m, 10 m/s, 55 m up) leaves (10, 480) at {o['intruder_start_s']:.1f} s, the "
            "time that puts it where the first plan crosses y = 480 m when the first plan gets there, and stops at "
            "(180, 480); before it leaves, it waits at its start. The replanner (every 1 s, 30 s ahead, 0.2 s "
            "latency) knows its announced track (as ADS-B or a UTM service shares a flight plan) and goes over it "
            "half a minute ahead. With only a sensor that extrapolates what it sees, the intruder is a hovering drone "
            "54 m away until it darts off: the vehicle, then 23 m (under 5 s) from the crossing at 4.8 m/s, has "
            "1.9 m to spare outside the 21.1 m the intruder's sphere and our clearance need, and braking alone takes "
            "7 m (a turn back, a 9.4 m radius): no manoeuvre under the bounds gets out of its way, and the report "
            "says so (the collision is reported, not hidden). The paper's minimum distance of 186.9 m says its "
            "vehicle and intruder never came near each other.",
        ]
    if name == "noisy_points":
        b, h = p["baseline"], p["hybrid"]
        base = o["baseline_polyline"]
        return head + [
            f"| clean path length (m) | {o['clean_L_m']:.1f} | {p['clean_L_m']} | |",
            f"| fixes (every {p['sample_spacing_m']:g} m, sigma {p['sigma_m']:g} m) | {o['fixes']} | about {p['points']} | |",
            f"| path length (m) | {o['L_m']:.1f} | {h['L_m']} | {b['L_m']} |",
            f"| curvature, worst / mean (1/m; bound 0.5) | {o['kappa_max']:.4f} / {o['kappa_mean']:.4f} | "
            f"{h['kappa_max']} | {b['kappa_max']} |",
            f"| heading rate, worst / mean (deg/s; bound 30) | {o['heading_rate_max_deg_s']:.1f} / "
            f"{o['heading_rate_mean_deg_s']:.1f} | {h['heading_rate_max_deg_s']} / {h['heading_rate_mean_deg_s']} | "
            f"{b['heading_rate_max_deg_s']} / {b['heading_rate_mean_deg_s']} |",
            f"| the noisy fixes joined by straight lines: length (m), curvature at the fixes (1/m) | "
            f"{base['L_m']:.1f}, {base['kappa_max']:.3f} | | |",
            f"| farthest from the clean path (m) | {o['max_distance_from_clean_m']:.1f} | | |",
            "", "Smoothing: a least-squares cubic B-spline through the fixes with a knot every 25 m of arc (the paper's "
            "control point interval), sampled there, clipped into the clean path's corridor, with the corridor's own "
            "knots where the box changes (points whose chord would climb steeper than 30 deg are left out); the "
            "corridor QP passes through the smoothed points and keeps the curve in the clean corridor, and the "
            "retiming holds the heading rate. The curvature at the fixes of the straight-line baseline is the "
            "circle through three consecutive fixes (a polyline's own curvature is infinite at its corners); the "
            "paper does not say how it measured its 1.6362 1/m.",
        ]
    b, h = p["basic_apf"], p["hybrid"]
    return head + [
        f"| largest cross-track deviation (m) | {o['deviation_max_m']:.1f} (measured; push {o['push_max_m']:.0f}) | "
        f"{h['deviation_max_m']} | {b['deviation_max_m']} (basic APF) |",
        f"| lateral load on the recovery, worst / RMS (g) | {o['a_lat_max_g']:.3f} / {o['a_lat_rms_g']:.3f} "
        f"(bound {o['threshold_g']:.3f}) | {h['a_lat_max_g']} / {h['a_lat_rms_g']} (its threshold "
        f"{p['threshold_g']}) | {b['a_lat_max_g']} / {b['a_lat_rms_g']} |",
        f"| replanning time (s) | {o['replan_s']:.3f} | | |",
        f"| recovery path length (m), from the gust's peak to D1 | {o['L_m']:.1f} | | |",
        "", f"The gust pushes the vehicle sideways by A exp(-(s - s_c)^2 / (2 sigma^2)), A = {p['A_m']:g} m, s_c = "
        f"{p['centre']:g} L, sigma = {p['width']:g} L; at its peak the vehicle measures its position (N(0, "
        f"{p['sensor_sigma_m']:g} m) noise) and replans from that moving state back to the clean path at 0.6 L and "
        "on to D1: the trajectory of this scenario is that recovery, which starts in the displaced state (its "
        "velocity and acceleration on the pushed track). The lateral load is v^2 kappa / g, as the paper's.",
    ]


def main(argv=None) -> int:
    ap = Parser(prog="python -m trajopt.robustness", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    args, code = parse(ap, argv)
    return code if args is None else run(args)
