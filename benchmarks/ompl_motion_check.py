"""How the sampling planners check a motion: our line-of-sight validator against OMPL's own
discretised check (states every half cell), on the same seeded grid, seeds and iterations.

    python benchmarks/ompl_motion_check.py

Prints, per seed, the time of each and how many segments of the discretised check's path lack
line of sight on the grid (they graze cell corners between samples and would need a repair).
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from search import OccupancyGrid, plan  # noqa: E402
from search.line_of_sight import segment_blocked  # noqa: E402
from search.sampling import _ompl  # noqa: E402

N, DENSITY, ITERATIONS = 60, 0.12, 4000


def discretised(occ, iterations, seed):
    """RRT* with OMPL's default motion check at half a cell: (seconds, segments without line of
    sight, segments), or None when it finds no path."""
    ob, og, ou = _ompl()
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(float(N))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: not occ[min(int(s[0]), N - 1), min(int(s[1]), N - 1), 0])
    si.setStateValidityCheckingResolution(0.5 / (N * math.sqrt(2)))  # a fraction of the space's extent
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s, g = space.allocState(), space.allocState()
    s[0], s[1], g[0], g[1] = 0.5, 0.5, N - 0.5, N - 0.5
    pdef.setStartAndGoalStates(s, g)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ou.RNG.setSeed(seed + 1)
    planner = og.RRTstar(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]

    def stop():
        count[0] += 1
        return count[0] > iterations

    t0 = time.perf_counter()
    planner.solve(ob.PlannerTerminationCondition(stop))
    sec = time.perf_counter() - t0
    if not pdef.hasExactSolution():
        return None
    path = pdef.getSolutionPath()
    pts = np.array([[path.getState(i)[0], path.getState(i)[1], 0.5] for i in range(path.getStateCount())])
    bad = sum(bool(segment_blocked(occ, pts[i].copy(), pts[i + 1].copy())) for i in range(len(pts) - 1))
    return sec, bad, len(pts) - 1


def main():
    rng = np.random.default_rng(5)
    occ = rng.random((N, N, 1)) < DENSITY
    occ[:3, :3] = occ[-3:, -3:] = False
    grid = OccupancyGrid(occ)
    plan(grid, (0.5, 0.5), (N - 0.5, N - 0.5), "rrt_star", iterations=ITERATIONS)  # compile the kernels
    print(f"`python benchmarks/ompl_motion_check.py` ({platform.machine()}, {os.cpu_count()} cpus; RRT*, {N} x {N} "
          f"grid {DENSITY:.0%} blocked, {ITERATIONS} iterations):\n")
    print("| seed | line-of-sight validator (s) | length (m) | OMPL's discretised check (s) | its segments without line of sight |")
    print("| ---: | ---: | ---: | ---: | --- |")
    for seed in range(5):
        t0 = time.perf_counter()
        res = plan(grid, (0.5, 0.5), (N - 0.5, N - 0.5), "rrt_star", iterations=ITERATIONS, seed=seed)
        ours = time.perf_counter() - t0
        d = discretised(occ, ITERATIONS, seed)
        other = "no path" if d is None else f"{d[0]:.3f} | {d[1]} of {d[2]}"
        print(f"| {seed} | {ours:.3f} | {res.length:.1f} | {other} |")


if __name__ == "__main__":
    main()
