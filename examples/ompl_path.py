"""Any planner's path through trajopt: plan in the warehouse with OMPL's RRT* yourself, then
let ``trajopt.optimize(path, limits, world=...)`` build the corridor, optimise and retime it.

    python examples/ompl_path.py [--seed 0] [--iterations 3000]

OMPL checks states against the real shelf boxes at its own resolution (a state is valid when
it keeps the vehicle's bounding sphere plus the safety distance from every box); its segments
may still clip a blocked cell of our inflated grid, which ``optimize`` repairs when the segment
keeps the clearance to the boxes themselves.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def ompl_warehouse_path(world, clearance: float, start, goal, seed: int = 0, iterations: int = 3000) -> np.ndarray:
    """An RRT* path (M, 3) m on the warehouse floor at the start's height, from OMPL alone
    (stopped after ``iterations`` planner iterations: the same seed gives the same path)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from search import point_box_distance

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    z = float(start[2])
    boxes = world.boxes
    lo, hi = world.grid.bounds
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    for k in range(2):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: bool(point_box_distance([s[0], s[1], z], boxes) >= clearance))
    si.setStateValidityCheckingResolution(0.002)  # about 0.2 m: OMPL's own motion check
    si.setup()
    pdef = ob.ProblemDefinition(si)
    a, b = space.allocState(), space.allocState()
    a[0], a[1], b[0], b[1] = float(start[0]), float(start[1]), float(goal[0]), float(goal[1])
    pdef.setStartAndGoalStates(a, b)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.RRTstar(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]

    def stop():
        count[0] += 1
        return count[0] > iterations

    planner.solve(ob.PlannerTerminationCondition(stop))
    if not pdef.hasExactSolution():
        raise RuntimeError("OMPL found no path in the iterations given")
    path = pdef.getSolutionPath()
    return np.array([[path.getState(i)[0], path.getState(i)[1], z] for i in range(path.getStateCount())])


def main(argv=None):
    from constraints import Limits
    from trajopt import optimize, worlds

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iterations", type=int, default=3000, help="RRT* iterations (default 3000)")
    args = ap.parse_args(argv)
    world = worlds.warehouse()
    limits = Limits(h_min=0.5, h_max=4.5)
    path = ompl_warehouse_path(world, limits.inflation_radius, [5.0, 5.0, 1.0], [95.0, 95.0, 1.0], args.seed,
                               args.iterations)
    traj = optimize(path, limits, world=world)
    held = sum(c.ok for c in traj.report.values())
    print(f"OMPL RRT*: {len(path)} points, {np.linalg.norm(np.diff(path, axis=0), axis=1).sum():.1f} m; "
          f"trajopt: {traj.duration:.1f} s, {traj.length():.1f} m, {held}/{len(traj.report)} bounds hold")
    return traj


if __name__ == "__main__":
    main(sys.argv[1:])
    sys.exit(0)
