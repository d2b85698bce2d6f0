"""Every planner of the paper's evaluation on its two scenarios, beside its Tables 5 and 6:
per planner the median over seeds of length, search nodes, time, 1 - S, turns C and mean
turning angle A, with the spread (min-max) of the length.

    python benchmarks/planners.py [--seeds 10] [--quick]

Indoor: the warehouse inflated by 1.1 m, on its z = 1 m layer, start -> goal (Table 5's
query), and the same on the raw grid (what the paper's 135.48 m for A* suggests it used). Outdoor: the city (seed 0) inflated by 1.1 m, 26-connected, the band 10-95 m,
take-off -> D1 -> ... -> D6 -> take-off (Table 6's route), the legs' polylines joined. Metrics on the
planner's own path (no RDP). The sampling planners run 0.5 s per leg; the deterministic ones
give the same row for every seed. Targets: RRT* and Informed RRT* within 5 % of Theta*'s
median length; GA, PSO and ACO at least 5 x faster than the paper's time with a median length
no worse than the paper's.

Our worlds are built from the paper's description, not its files, so lengths differ world to
world (our A* is 157 m indoors on the inflated grid, the paper's 135 m). The length target is
therefore judged twice, both printed: on L itself, and on L / L(A*), each planner's length over
standard A*'s on the same scenario, against the same ratio of the paper's rows.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from search import NoPathError, plan  # noqa: E402
from trajopt.metrics import path_metrics  # noqa: E402
from trajopt.paper import PLANNER_ORDER, TABLE5, TABLE6  # noqa: E402
from trajopt.evaluation.scenarios import scenario  # noqa: E402
from trajopt.worlds import warehouse  # noqa: E402

#: the paper's rows (mean): L, nodes, T (s), 1 - S, C, A
PAPER = {name: {alg: tuple(cell[0] for cell in row.values()) for alg, row in table.items()}
         for name, table in (("indoor", TABLE5), ("outdoor", TABLE6))}
ORDER = list(PLANNER_ORDER)
SEEDED = {"ga", "rrt_star", "pso", "aco", "informed_rrt_star", "hybrid"}
SAMPLING = {"rrt_star", "informed_rrt_star"}


def scenarios():
    """The evaluation's warehouse and city (``trajopt.evaluation.scenarios``), and the warehouse
    on its raw grid: name -> (grid, legs, limits or None)."""
    wh, city = scenario("warehouse"), scenario("city")
    leg = wh.legs[0]
    raw = warehouse().grid.layer(float(leg.start[2]))
    query = [(leg.start, leg.goal)]
    return {"indoor": (leg.grid, query, None), "indoor, raw grid": (raw, query, None),
            "outdoor": (city.legs[0].grid, [(g.start, g.goal) for g in city.legs], city.legs[0].limits)}


def run(grid, legs, limits, alg, seed):
    opts = {}
    if alg in SEEDED:
        opts["seed"] = seed
    if alg in SAMPLING:
        opts["time_limit_s"] = 0.5
    if limits is not None and alg not in ("astar", "theta_star"):
        opts["limits"] = limits
    path, nodes, t = [], 0, 0.0
    for a, b in legs:
        t0 = time.perf_counter()
        res = plan(grid, a, b, alg, **opts)
        t += time.perf_counter() - t0
        nodes += res.nodes_expanded
        path.append(res.path if not path else res.path[1:])
    m = path_metrics(np.vstack(path))
    return m["L"], nodes, t, 1.0 - m["S"], m["C"], m["A"]


def target(alg, med, base, ref) -> str:
    """The issue's target for this row and whether our median meets it."""
    yes = {True: "met", False: "NOT met"}
    if alg in SAMPLING and "theta_star" in base:
        bound = 1.05 * base["theta_star"]
        return f"L <= 1.05 L(Theta*) = {bound:.1f}: {yes[med[0] <= bound]}"
    if alg in ("ga", "pso", "aco"):
        t_bound = ref[alg][2] / 5
        rel, rel_paper = med[0] / base["astar"], ref[alg][0] / ref["astar"][0]
        return (f"T <= {t_bound:.3f}: {yes[med[2] <= t_bound]}; L <= {ref[alg][0]:g}: {yes[med[0] <= ref[alg][0]]}; "
                f"L / L(A*) <= {rel_paper:.3f}: {yes[rel <= rel_paper]}")
    return ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--quick", action="store_true", help="3 seeds")
    args = ap.parse_args(argv)
    seeds = range(3 if args.quick else args.seeds)
    print(f"`python benchmarks/planners.py{' --quick' if args.quick else ''}` ({platform.machine()}, {os.cpu_count()} cpus, "
          f"numpy {np.__version__}; median over {len(seeds)} seeds, length spread min-max):\n")
    print("| scenario | planner | L (m) | L spread | L / L(A*) (paper) | nodes | T (s) | 1 - S | C | A (deg) "
          "| paper L / nodes / T / 1-S / C / A | found | target |")
    print("| --- | --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | --- | --- | --- |")
    for name, (grid, legs, limits) in scenarios().items():
        runs = {alg: measure(grid, legs, limits, alg, seeds) for alg in ORDER}
        base = {alg: np.median(np.array(rows)[:, 0]) for alg, rows in runs.items() if rows}
        ref = PAPER[name.split(",")[0]]
        for alg in ORDER:
            paper = " / ".join(f"{v:g}" for v in ref[alg])
            n = len(seeds) if alg in SEEDED else 1
            if not runs[alg]:
                print(f"| {name} | {alg} | | | | | | | | | {paper} | 0 of {n} | |")
                continue
            r = np.array(runs[alg])
            med = np.median(r, axis=0)
            ratio = f"{med[0] / base['astar']:.3f} ({ref[alg][0] / ref['astar'][0]:.3f})"
            print(f"| {name} | {alg} | {med[0]:.2f} | {r[:, 0].min():.1f}-{r[:, 0].max():.1f} | {ratio} | {med[1]:.0f} | "
                  f"{med[2]:.3f} | {med[3]:.4f} | {med[4]:.1f} | {med[5]:.1f} | {paper} | {len(r)} of {n} | "
                  f"{target(alg, med, base, ref)} |")


def measure(grid, legs, limits, alg, seeds):
    """The rows of every seed whose run found a path (a seeded planner: every seed; else one)."""
    try:
        run(grid, legs[:1], limits, alg, 0)  # warm: numba's cache and OMPL's import
    except NoPathError:
        pass
    rows = []
    for seed in (seeds if alg in SEEDED else [0]):
        try:
            rows.append(run(grid, legs, limits, alg, seed))
        except NoPathError:
            pass
    return rows

if __name__ == "__main__":
    main()
