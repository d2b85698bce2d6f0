"""Trajectory benchmark: closed-form min-snap, the corridor QP per qpsolvers backend, toppra, the
smooth time map, the NLP, and the examples end to end (examples/delivery.json: the whole mission).

    python benchmarks/trajectory.py           # about a minute
    python benchmarks/trajectory.py --quick   # fewer repeats

Times are the best of ``--repeat`` warm runs, in milliseconds, measured in one process.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from constraints import Limits  # noqa: E402
from trajopt.optim.minsnap import allocate_times, closed_form  # noqa: E402
from trajopt.optim.qp import default_solver, qp  # noqa: E402
from trajopt.timing import toppra_profile  # noqa: E402


def best_of(fn, repeat):
    fn()
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best, out


def walk(n, seed=0):
    """n + 1 waypoints of a horizontal random walk at z = 2 m, steps of 8 m."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.uniform(-1.2, 1.2, n))
    xy = np.vstack([[0.0, 0.0], np.cumsum(8.0 * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
    return np.c_[xy, np.full(n + 1, 2.0)]


def corridor_boxes(w, margin=1.5):
    lo = np.minimum(w[:-1], w[1:]) - margin
    hi = np.maximum(w[:-1], w[1:]) + margin
    lo[:, 2], hi[:, 2] = 0.5, 4.5
    return np.hstack([lo, hi])


#: a 5 s budget per call, in each backend's own words (qpsolvers passes them through)
LIMITS = {
    "clarabel": {"time_limit": 5.0},
    "osqp": {"time_limit": 5.0, "max_iter": 100000},
    "scs": {"time_limit_secs": 5.0, "max_iters": 100000},
    "highs": {"time_limit": 5.0, "output_flag": False},
    "piqp": {"max_iter": 250},  # PIQP has no time limit: its iterations are bounded instead
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else args.repeat
    rows = []
    lim = Limits()
    for n in (10, 100, 1000):
        w = walk(n)
        T = allocate_times(w, lim.v_max, lim.a_max)
        ms, _ = best_of(lambda: closed_form(w, T), 20 * repeat)  # sub-millisecond: many repeats for a stable best
        rows.append(("closed-form min-snap", f"{n} segments", "scipy solve_banded", ms, "", "< 0.3 ms at 100" if n == 100 else ""))
    import qpsolvers

    slow = set()
    for n in (10, 50, 100):
        w = walk(n, seed=n)
        T = allocate_times(w, lim.v_max, lim.a_max)
        boxes = corridor_boxes(w)
        for solver in sorted(qpsolvers.available_solvers):
            if solver in slow:
                rows.append(("corridor QP, knots free in their boxes", f"{n} segments", solver, float("nan"),
                             "skipped: over 5 s at a smaller size", ""))
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run = lambda: qp(w, T, boxes=boxes, z_band=(0.5, 4.5), tan_gamma=np.tan(lim.gamma_max),  # noqa: E731
                                 pass_waypoints=False, solver=solver, solver_options=LIMITS.get(solver, {}))
                t0 = time.perf_counter()
                tr, res = run()
                first = time.perf_counter() - t0
                if first > 5.0:
                    slow.add(solver)
                    ms = 1e3 * first
                else:  # the fast backends get every repeat (a best of two is at the mercy of the machine)
                    ms, (tr, res) = best_of(run, repeat if first < 0.2 else max(1, repeat // 2))
            rows.append(("corridor QP, knots free in their boxes", f"{n} segments", solver, ms, str(res)[:60],
                         "< 30 ms at 100" if n == 100 else ""))
        # the default backend with every knot at its waypoint (as the retiming re-solves it)
        ms, (tr, res) = best_of(lambda: qp(w, T, boxes=boxes, z_band=(0.5, 4.5), tan_gamma=np.tan(lim.gamma_max),
                                           pass_waypoints=True), repeat)
        rows.append(("corridor QP, knots at the waypoints", f"{n} segments", default_solver(), ms, str(res)[:60],
                     "< 30 ms at 100" if n == 100 else ""))
        if n == 100:  # what FAST_OPTIONS saves: each backend with its own defaults
            for solver, options, what in [("piqp", {"kkt_solver": "sparse_ldlt"}, "PIQP's general sparse LDL"),
                                          ("clarabel", {"iterative_refinement_enable": True},
                                           "Clarabel with iterative refinement (its default)")]:
                if solver not in qpsolvers.available_solvers:
                    continue
                ms, (tr, res) = best_of(lambda: qp(w, T, boxes=boxes, z_band=(0.5, 4.5), tan_gamma=np.tan(lim.gamma_max),
                                                   pass_waypoints=False, solver=solver, solver_options=options),
                                        max(1, repeat // 2))
                rows.append((f"corridor QP, knots free, {what}", f"{n} segments", solver, ms, str(res)[:60], ""))
    w = walk(50, seed=3)
    base = closed_form(w, allocate_times(w, lim.v_max, lim.a_max))
    for grid in (200, 1000):
        ms, ref = best_of(lambda: toppra_profile(base, lim, n_grid=grid), repeat)
        total = ref.duration_s
        rows.append(("toppra, speed + acceleration + lateral + heading rate", f"{grid} gridpoints, 50 segments", "seidel",
                     ms, f"profile {total:.1f} s", "< 20 ms at 1000" if grid == 1000 else ""))
    from trajopt.timing.time_map import time_map

    ms, tm = best_of(lambda: time_map(base, lim), repeat)
    rows.append(("retiming: smooth time map of the same curve (caps, passes, smoothing, C^3 pieces)", "50 segments",
                 "numpy + numba", ms, f"{tm.trajectory.duration:.1f} s flight before the final stretch (toppra {total:.1f} s)", ""))
    from trajopt.optim.nlp import nlp

    cases = {
        "corner, corridor +-0.6 m": (np.array([[0, 0, 2.0], [20, 0, 2.0], [20, 20, 2.0]]),
                                     np.array([[-0.6, -0.6, 1, 20.6, 0.6, 3.0], [19.4, -0.6, 1, 20.6, 20.6, 3.0]]), 1.5),
        "climb, 14.9 deg average": (np.array([[0, 0, 1.0], [20, 0, 1.0], [50, 0, 9.0], [70, 0, 9.0]]), None, 1.0),
    }
    nlim = Limits(h_min=0.5, h_max=20.0)
    for label, (w, boxes, scale) in cases.items():
        T = allocate_times(w, nlim.v_max, nlim.a_max) * scale
        tq, res = qp(w, T, boxes=boxes, z_band=(0.5, 20.0), pass_waypoints=True)
        ms, (tn, nres) = best_of(lambda: nlp(w, T, nlim, boxes=boxes, z_band=(0.5, 20.0), x0=res.x, pass_waypoints=True),
                                 max(1, repeat // 2))
        rows.append(("NLP (CasADi + IPOPT), curvature + climb + lateral", label, "ipopt", ms,
                     f"{nres}, {nres.iterations} iterations", ""))
    from trajopt.mission import add_reference
    from trajopt.solve import read_task, solve
    from trajopt.timing import reference_duration

    for name in ("free_space", "warehouse", "city", "delivery"):
        task = read_task(str(ROOT / "examples" / f"{name}.json"))
        ms, sol = best_of(lambda: solve(task), repeat)  # the fastest of several: one run is at the mercy of the machine
        traj = sol.trajectory
        if name == "delivery":
            tops = add_reference(sol.mission)  # the yardstick, outside the timed plan
            rows.append((f"end to end, the whole mission ({len(sol.mission.flights)} flights, in one process, the fastest "
                          f"of {repeat})", f"examples/{name}.json", "", ms, f"{traj.duration:.1f} s flight, toppra bound "
                         f"{tops:.1f} s ({traj.duration / tops:.3f}x; target 1.05x)", "< 100 ms warm"))
            continue
        rows.append((f"end to end (search, corridor, QP, retime, check; the fastest of {repeat})", f"examples/{name}.json", "", ms,
                     f"{traj.duration:.1f} s flight, toppra bound {reference_duration(traj, sol.limits):.1f} s", ""))
    print(f"`python benchmarks/trajectory.py{' --quick' if args.quick else ''}` "
          f"({platform.machine()}, {os.cpu_count()} cpus, numpy {np.__version__}):\n")
    print("| stage | size | solver | time (ms) | result | target |")
    print("| --- | --- | --- | ---: | --- | --- |")
    for stage, size, solver, ms, result, target in rows:
        print(f"| {stage} | {size} | {solver} | {ms:.2f} | {result} | {target} |")


if __name__ == "__main__":
    main()
