"""Sampling planners through OMPL (the Open Motion Planning Library's Python bindings, ``pip
install ompl``): RRT* and Informed RRT* of the paper's evaluation, and any geometric planner of
OMPL by name.

The state space is the grid's own box in cell units (in 3-D its z range cut to the altitude
band). A state is valid when its cell is free; a *motion* is valid when the straight segment
has line of sight on the grid (the same supercover check the corridor and the other planners
use, compiled by numba) and, in 3-D, climbs no steeper than the climb bound. OMPL's own
discretised motion check is replaced by that, so every segment of a returned path has line of
sight and can be wrapped in a corridor.

Reproducible: OMPL's random generator is seeded with ``seed`` before each run. With
``iterations`` given the run stops after that many planner iterations and the same seed gives
the same path on any machine; with only ``time_limit_s`` it stops on the clock, and the path
depends on how many iterations fit. ``nodes_expanded`` is the number of vertices of the
planner's tree or roadmap (the paper's "Number of Search Nodes" for RRT*).

OMPL is imported on first use, with its logging silenced. The objects of a run are released
when it returns (the validator and the space information hold each other; the cycle is
broken), and what some planners still keep is not reported at exit: standard error is closed
after the last ``atexit`` handler of this module, so nothing of the bindings' shutdown reaches
a user of the CLI or a test log.
"""

from __future__ import annotations

import atexit
import gc
import math
import os
import re
import sys
import time

import numpy as np

from constraints.budget import check_time, time_left
from constraints.errors import InputError, InputTypeError, NoPathError

__all__ = ["ompl_planners", "sampling_path", "planner_setters"]

#: names in ``ompl.geometric`` that are Planner classes but not planners to offer (the base)
_NOT_GEOMETRIC = {"Planner"}


_QUIET_EXIT = []


def _ompl():
    from ompl import base as ob  # heavy: a compiled library, imported on first use
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)  # OMPL logs to standard error; the library never prints
    if not _QUIET_EXIT:
        # some planners (BITstar) keep objects the bindings count as leaked at interpreter exit,
        # and nanobind reports them on standard error after every user's output is done
        atexit.register(_silence_stderr_at_exit)
        _QUIET_EXIT.append(True)
    return ob, og, ou


def _silence_stderr_at_exit():
    try:
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
    except OSError:
        pass


def ompl_planners() -> list[str]:
    """Names of the geometric planners the installed OMPL bindings offer."""
    ob, og, _ = _ompl()
    return sorted(n for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)
                  and n not in _NOT_GEOMETRIC)


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


#: parameters that are fractions (a probability), wherever OMPL has them
FRACTIONS = {"goal_bias", "prune_threshold", "informed_sampling", "sample_rejection"}


def setter_type(planner_cls, setter: str) -> str:
    """The type a setter takes, from the binding's signature (``setRange(self, distance:
    float)``): "float", "int", "bool" or another type's name ("" when it does not say)."""
    doc = (getattr(getattr(planner_cls, setter), "__doc__", None) or "").splitlines()
    m = re.match(r"\w+\(self, \w+: ([\w.:]+)\)", doc[0]) if doc else None
    return m.group(1) if m else ""


def planner_setters(planner_cls) -> dict[str, str]:
    """A planner's parameters: snake_case name -> its OMPL setter (``range`` -> ``setRange``)."""
    skip = {"setProblemDefinition", "setName", "setup"}
    return {_snake(m[3:]): m for m in dir(planner_cls) if m.startswith("set") and len(m) > 3 and m not in skip}


def sampling_path(grid, start, goal, planner_name: str, time_limit_s: float, iterations, seed: int,
                  z_band=None, gamma_max=None, params=None):
    """Plan with OMPL's ``planner_name`` from start to goal (world coordinates, (3,) metres):
    (path (M, 3) metres, the exact start first and the exact goal last; tree vertices).

    z_band: (low, high) metres, the altitude band as the state bounds (3-D); gamma_max: the
    climb bound, radians, on every motion (3-D); params: {name: value} for the planner's
    setters (see :func:`planner_setters`). Raises NoPathError when no exact solution is found
    within the time limit or the iterations."""
    ob, og, ou = _ompl()
    if planner_name not in ompl_planners():
        raise InputError("planner", f"unknown OMPL planner {planner_name!r} (valid: {', '.join(ompl_planners())})")
    cls = getattr(og, planner_name)
    setters = planner_setters(cls)
    for key, value in (params or {}).items():
        if key not in setters:
            raise InputTypeError(("planner_params", key), f"not a parameter of {planner_name} "
                                                          f"(its parameters: {', '.join(sorted(setters))})")
        kind = setter_type(cls, setters[key])
        if kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise InputTypeError(("planner_params", key), f"expected true or false, got {value!r}")
            continue
        if kind not in ("int", "float"):
            raise InputTypeError(("planner_params", key), f"{cls.__name__}.{setters[key]} cannot be set from a task "
                                                          f"(it takes {('a ' + kind) if kind else 'no value'})")
        integer = kind == "int"
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer) if integer else
                                                                  (int, float, np.integer, np.floating)) \
                or not (isinstance(value, (int, np.integer)) or math.isfinite(value)) or value < 0:
            raise InputTypeError(("planner_params", key), f"expected {'an integer' if integer else 'a number'} >= 0, "
                                                          f"got {value!r}")
        if key in FRACTIONS and not 0.0 <= value <= 1.0:
            raise InputTypeError(("planner_params", key), f"expected a fraction in [0, 1], got {value!r}")
    occ = np.ascontiguousarray(grid.occupied)
    dims = 2 if grid.is_2d else 3
    lo = np.zeros(3)
    hi = np.asarray(grid.shape, float)
    if dims == 3 and z_band is not None:
        lo[2] = max(lo[2], (z_band[0] - grid.origin[2]) / grid.resolution)
        hi[2] = min(hi[2], (z_band[1] - grid.origin[2]) / grid.resolution)
    s_u, g_u = grid.to_units(np.asarray(start, float)), grid.to_units(np.asarray(goal, float))
    layer = 0.5  # the z of a 2-D map in cell units
    tan_g = -1.0 if dims == 2 or gamma_max is None else math.tan(min(gamma_max, math.pi / 2 - 1e-9))
    try:
        out = _solve(ob, og, ou, cls, params or {}, occ, dims, lo, hi, s_u, g_u, layer, tan_g, time_limit_s, iterations,
                     seed)
    finally:
        gc.collect()  # OMPL objects of this run (the validator holds the space information) go now
    check_time()  # stopped by the caller's time limit: that, not "no path"
    if out is None:
        how = f"{iterations} iterations" if iterations is not None else f"{time_limit_s:g} s"
        raise NoPathError(f"{planner_name}: no path from start {np.round(start, 6).tolist()} to goal "
                          f"{np.round(goal, 6).tolist()} found in {how} (seed {seed})", status="no_path")
    units, vertices = out
    path = units * grid.resolution + grid.origin
    if dims == 2:
        path[:, 2] = np.asarray(start, float)[2]
    path[0], path[-1] = start, goal
    return path, vertices


def _spare_space_information(ob):
    space = ob.RealVectorStateSpace(1)
    bounds = ob.RealVectorBounds(1)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    return ob.SpaceInformation(space)


def _solve(ob, og, ou, cls, params, occ, dims, lo, hi, s_u, g_u, layer, tan_g, time_limit_s, iterations, seed):
    from .line_of_sight import segment_blocked  # numba: compiled on first use

    space = ob.RealVectorStateSpace(dims)
    bounds = ob.RealVectorBounds(dims)
    for k in range(dims):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    nx, ny, nz = occ.shape
    a, b = np.empty(3), np.empty(3)

    def valid(state):
        x, y = state[0], state[1]
        z = state[2] if dims == 3 else layer
        i, j, k = min(int(x), nx - 1), min(int(y), ny - 1), min(int(z), nz - 1)
        return i >= 0 and j >= 0 and k >= 0 and not occ[i, j, k]

    class LineOfSight(ob.MotionValidator):
        """A motion is valid when its segment has line of sight (and, in 3-D, is not too steep)."""

        def checkMotion(self, s1, s2, *last_valid):
            a[0], a[1], b[0], b[1] = s1[0], s1[1], s2[0], s2[1]
            if dims == 3:
                a[2], b[2] = s1[2], s2[2]
                if tan_g >= 0 and abs(b[2] - a[2]) > tan_g * math.hypot(b[0] - a[0], b[1] - a[1]) + 1e-12:
                    return False
            else:
                a[2] = b[2] = layer
            return not segment_blocked(occ, a, b)

    si.setStateValidityChecker(valid)
    validator = LineOfSight(si)
    si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s, g = space.allocState(), space.allocState()
    for k in range(dims):
        s[k], g[k] = float(s_u[k]), float(g_u[k])
    pdef.setStartAndGoalStates(s, g)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ou.RNG.setSeed(int(seed) + 1)  # every RNG the planner and its samplers make follows from it
    planner = cls(si)
    setters = planner_setters(cls)
    for key, value in params.items():
        try:
            getattr(planner, setters[key])(value)
        except (TypeError, ValueError, RuntimeError, OverflowError) as e:  # the binding's own check of the value
            raise InputTypeError(("planner_params", key), f"{value!r} is not accepted by {cls.__name__}."
                                                          f"{setters[key]} ({str(e).splitlines()[0][:80]})") from None
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]
    left = time_left()  # the caller's time limit, when it ends before this planner's own
    t_end = time.perf_counter() + float(time_limit_s if left is None else min(time_limit_s, left))

    def stop():
        count[0] += 1
        if iterations is not None and count[0] > iterations:
            return True
        return time.perf_counter() > t_end

    try:
        status = planner.solve(ob.PlannerTerminationCondition(stop))
        exact = pdef.hasExactSolution() if hasattr(pdef, "hasExactSolution") else "Exact" in str(status)
        if not exact:
            return None
        path = pdef.getSolutionPath()
        units = np.array([[path.getState(i)[k] for k in range(dims)] for i in range(path.getStateCount())])
        if dims == 2:
            units = np.column_stack([units, np.full(len(units), layer)])
        data = ob.PlannerData(si)
        planner.getPlannerData(data)
        return units, int(data.numVertices())
    finally:
        # the validator keeps the space information alive and the space information keeps the
        # validator: hand it one bound to a throw-away space so that both can be released
        si.setMotionValidator(LineOfSight(_spare_space_information(ob)))
