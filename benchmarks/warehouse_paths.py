"""The paper's indoor comparison (Table 5) beside ours, on the warehouse of trajopt.worlds.

    python benchmarks/warehouse_paths.py

Planned from [5, 5, 1] to [95, 95, 1] on the z = 1 m layer, once on the raw grid (what the
paper's numbers appear to use) and once on the grid inflated by 1.1 m (what the toolkit flies).
The paper's "smoothness" column is 1 - S (see docs/worlds.md, Metrics). Times are single warm runs in
milliseconds; the paper's are MATLAB seconds and are not comparable.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from search import NoPathError, plan  # noqa: E402
from trajopt.metrics import path_metrics  # noqa: E402
from trajopt.paper import TABLE5  # noqa: E402
from trajopt.worlds import warehouse  # noqa: E402

PAPER = {alg: tuple(TABLE5[alg][k][0] for k in ("L", "N", "1-S", "C", "A"))  # Table 5
         for alg in ("astar", "theta_star", "apf", "hybrid")}


def main():
    w = warehouse()
    s, t = w.points["start"], w.points["goal"]
    print(f"`python benchmarks/warehouse_paths.py` ({platform.machine()}, {os.cpu_count()} cpus, numpy {np.__version__}):\n")
    print("| grid | planner | L (m) | nodes | time (ms) | 1 - S | C | A (deg) | paper L / nodes / 1-S / C / A |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for label, grid in (("raw", w.grid.layer(1.0)), ("inflated 1.1 m", w.grid.inflate(1.1).layer(1.0))):
        for alg in ("astar", "theta_star", "improved_astar", "hybrid", "apf", "enhanced_apf"):
            try:
                plan(grid, s, t, alg)
                r = plan(grid, s, t, alg)
            except NoPathError as e:
                print(f"| {label} | {alg} | {e.status} | | | | | | |")
                continue
            m = path_metrics(r.path)
            p = PAPER.get(alg)
            paper = " / ".join(f"{v:g}" for v in p) if p else ""
            print(f"| {label} | {alg} | {m['L']:.2f} | {r.nodes_expanded} | {1e3 * r.time_s:.2f} | {1 - m['S']:.4f} | "
                  f"{m['C']} | {m['A']:.1f} | {paper} |")


if __name__ == "__main__":
    main()
