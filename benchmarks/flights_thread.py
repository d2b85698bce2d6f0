"""The delivery mission's warm plan in one process, with its flights on a thread beside the
search (``trajopt.mission.plan.FLIGHTS_ON_A_THREAD``; off by default) and in line after it (the default), the
two alternating plan by plan in one process, so that the machine's swings of speed fall on
both alike (runs of separate processes minutes apart differ by more than the thread saves).

    python benchmarks/flights_thread.py [--runs 15]

Prints the fastest and the median planning time of each (``planning_time_s``, s) and the
process's CPU time per plan (all its threads): what the thread saves on wall time, and what
its hand-overs of Python's lock cost in CPU time. With the second CPU busy elsewhere the
thread saves nothing.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trajopt.io.task import read_task, solve  # noqa: E402
from trajopt.mission import plan as mission_plan  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15, help="plans of each, alternating")
    args = ap.parse_args(argv)
    task = read_task(str(ROOT / "examples" / "delivery.json"))
    modes = {"on a thread beside the search": True, "in line after the search": False}
    before = mission_plan.FLIGHTS_ON_A_THREAD
    wall = {m: [] for m in modes}
    cpu = {m: [] for m in modes}
    coeffs = {}
    try:
        for m, on in modes.items():  # the first plan of each loads the kernels and solvers
            mission_plan.FLIGHTS_ON_A_THREAD = on
            solve(task)
        for _ in range(args.runs):
            for m, on in modes.items():
                mission_plan.FLIGHTS_ON_A_THREAD = on
                c0 = time.process_time()
                sol = solve(task)
                cpu[m].append(time.process_time() - c0)
                wall[m].append(sol.planning_time_s)
                coeffs[m] = sol.trajectory.coeffs
                threaded = sol.mission.info.get("flights_on_a_thread")
                if on and not threaded:
                    print("(this process may run on one CPU only or plans under a time limit: the flights flew in line)")
    finally:
        mission_plan.FLIGHTS_ON_A_THREAD = before
    same = np.array_equal(*coeffs.values())
    print(f"`python benchmarks/flights_thread.py --runs {args.runs}` ({platform.machine()}, {os.cpu_count()} cpus, "
          f"numpy {np.__version__}; {args.runs} plans of each, alternating; the same trajectory: {same}):\n")
    print("| the flights | warm planning, fastest (s) | median (s) | CPU time a plan, median (s) |")
    print("| --- | ---: | ---: | ---: |")
    for m in modes:
        print(f"| {m} | {min(wall[m]):.3f} | {statistics.median(wall[m]):.3f} | {statistics.median(cpu[m]):.3f} |")
    t, s = (statistics.median(wall[m]) for m in modes)
    print(f"\nThe thread's median against in line: {t / s:.3f}x.")


if __name__ == "__main__":
    main()
