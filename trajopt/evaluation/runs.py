"""One run of the evaluation (a Dask task): search every leg of the scenario with the run's
planner and seed, score the path (L, nodes, T, S, C, A), and for Tables 5 and 6 fly it (the
corridor, min snap and retiming of :func:`trajopt.route.fly_route`) and score the flight.

A run that fails is a row with its status, never an exception: ``no_path`` (or the search's
own status: ``stalled`` for a potential field in a local minimum, ``range`` for a path longer
than ``range_max``), ``infeasible`` (a flight whose bounds cannot all hold), ``error``
(anything else, with its message). Path metrics are on the joined polyline of all legs, so C,
A and S include the turns at each stop.
"""

from __future__ import annotations

import math
import time

import numpy as np

from constraints import InfeasibleError, InputError, NoPathError
from search import plan, planner_options

from ..metrics import path_metrics, payload_metrics, slow_in_mid_air_s
from ..route import fly_route, route_of
from .scenarios import scenario
from .tables import RunSpec

__all__ = ["run_spec", "error_result", "PATH_COLUMNS", "FLIGHT_COLUMNS", "FLIGHT_DT"]

PATH_COLUMNS = ("algorithm", "run", "seed", "status", "L", "nodes", "T", "S", "1-S", "C", "A", "message")
FLIGHT_COLUMNS = ("algorithm", "run", "seed", "status", "flight_time_s", "a_lat_max", "swing_max_deg",
                  "slow_in_mid_air_s", "bounds_ok", "failed_bounds", "planning_s", "message")
FLIGHT_DT = 0.05  # s between the samples a flight is scored on

_WARM = set()  # (scenario, planner) pairs this process has run once: the first run of a kernel pays its load


def _options(planner: dict, leg, spec: RunSpec) -> tuple[str, dict]:
    opts = dict(planner)
    algorithm = opts.pop("algorithm")
    accepted = planner_options(algorithm)
    if "seed" in accepted:
        opts["seed"] = spec.seed
    if "limits" in accepted and leg.grid is not None and not leg.grid.is_2d:
        opts.setdefault("limits", leg.limits)
    counts = spec.iterations.get(leg.domain, {})
    if algorithm in counts:
        opts.update(iterations=counts[algorithm], time_limit_s=600.0)  # the count binds, not the clock
    return algorithm, opts


def _search(spec: RunSpec):
    """(results per searched leg, the whole polyline (M, 3), nodes, T) or raises NoPathError."""
    sc = scenario(spec.scenario)
    results, pieces, nodes, T = [], [], 0, 0.0
    for leg in sc.legs:
        if leg.given:
            pieces.append(np.array([leg.start, leg.goal]))
            continue
        algorithm, opts = _options(spec.planner, leg, spec)
        res = plan(leg.grid, leg.start, leg.goal, algorithm, **opts)
        results.append(res)
        pieces.append(res.path)
        nodes += res.nodes_expanded
        T += res.time_s
    path = np.vstack([pieces[0]] + [p[1:] for p in pieces[1:]])
    return results, path, nodes, T


def _warm(spec: RunSpec):
    """Run the spec's first leg once, untimed, the first time this process meets its planner
    on its scenario: numba's cached kernels and OMPL load on first use, and that is not the
    search's time."""
    key = (spec.scenario, spec.planner.get("algorithm"))
    if key in _WARM:
        return
    _WARM.add(key)
    leg = next(leg for leg in scenario(spec.scenario).legs if not leg.given)
    algorithm, opts = _options(spec.planner, leg, spec)
    try:
        plan(leg.grid, leg.start, leg.goal, algorithm, **opts)
    except Exception:  # noqa: BLE001  (the timed run reports whatever this was)
        pass


def _nan_row(spec, status, message) -> dict:
    row = {k: math.nan for k in PATH_COLUMNS}
    row.update(algorithm=spec.label, run=spec.run, seed=spec.seed, status=status, message=message)
    return row


def _flight(spec: RunSpec, results) -> dict:
    sc = scenario(spec.scenario)
    row = {k: math.nan for k in FLIGHT_COLUMNS}
    row.update(algorithm=spec.label, run=spec.run, seed=spec.seed, message="", failed_bounds="")
    t0 = time.perf_counter()
    gamma = None if sc.flight_grid.is_2d else sc.flight_limits.gamma_max
    try:
        route = route_of(sc.flight_grid, results, gamma, start=sc.legs[0].start)
        traj = fly_route(sc.world, sc.flight_grid, route, sc.flight_limits, dt_check=FLIGHT_DT)
    except InfeasibleError as e:
        row.update(status="infeasible", message=str(e)[:300], bounds_ok=False, failed_bounds=" ".join(e.failed or ()),
                   planning_s=time.perf_counter() - t0)
        return row
    except Exception as e:  # noqa: BLE001  (a row, not a lost evaluation)
        row.update(status="error", message=f"{type(e).__name__}: {e}"[:300], planning_s=time.perf_counter() - t0)
        return row
    planning_s = time.perf_counter() - t0
    try:
        samples = traj.sample(FLIGHT_DT)
        pay = payload_metrics(samples, sc.world.boxes)
        slow = slow_in_mid_air_s(samples, FLIGHT_DT, sc.stops)
    except Exception as e:  # noqa: BLE001
        row.update(status="error", message=f"{type(e).__name__}: {e}"[:300], planning_s=planning_s)
        return row
    row.update(status="ok", flight_time_s=traj.duration, a_lat_max=pay["a_lat_max"],
               swing_max_deg=math.degrees(pay["swing_angle_max"]), slow_in_mid_air_s=slow,
               bounds_ok=bool(traj.report.ok), failed_bounds=" ".join(traj.report.failed()), planning_s=planning_s)
    return row


def error_result(spec: RunSpec, exc: BaseException) -> dict:
    """The result of a run that died outside its own guard (a worker lost, a crash): an
    ``error`` row, so the evaluation goes on."""
    flight = None
    if spec.fly:
        flight = {k: math.nan for k in FLIGHT_COLUMNS}
        flight.update(algorithm=spec.label, run=spec.run, seed=spec.seed, status="error", message="the run failed",
                      failed_bounds="", bounds_ok=False)
    return {"key": spec.key, "table": spec.table, "row": _nan_row(spec, "error", f"{type(exc).__name__}: {exc}"[:300]),
            "flight": flight, "path": None}


def run_spec(spec: RunSpec) -> dict:
    """``{"key", "table", "row": {PATH_COLUMNS...}, "flight": {FLIGHT_COLUMNS...} or None,
    "path": the searched polyline as a list, None when the search failed}`` for one run; never
    raises for a run that fails (see the module docstring)."""
    try:
        return _run(spec)
    except Exception as e:  # noqa: BLE001  (one bad run is a row, never a lost evaluation)
        return error_result(spec, e)


def _run(spec: RunSpec) -> dict:
    _warm(spec)
    flight, path = None, None
    try:
        results, path, nodes, T = _search(spec)
        m = path_metrics(path)
    except NoPathError as e:
        row, path = _nan_row(spec, e.status or "no_path", str(e)[:300]), None
    except (InfeasibleError, InputError) as e:
        row, path = _nan_row(spec, "infeasible" if isinstance(e, InfeasibleError) else "error", str(e)[:300]), None
    else:
        row = {"algorithm": spec.label, "run": spec.run, "seed": spec.seed, "status": "ok", "L": m["L"], "nodes": nodes,
               "T": T, "S": m["S"], "1-S": 1.0 - m["S"], "C": m["C"], "A": m["A"], "message": ""}
        if spec.fly:
            flight = _flight(spec, results)
    if spec.fly and flight is None:
        flight = {k: math.nan for k in FLIGHT_COLUMNS}
        flight.update(algorithm=spec.label, run=spec.run, seed=spec.seed, status="no_path", message="no path to fly",
                      failed_bounds="", bounds_ok=False)
    # the path, for the figures of each planner's path (Figures 11-19, 22)
    return {"key": spec.key, "table": spec.table, "row": row, "flight": flight,
            "path": None if path is None else path.tolist()}
