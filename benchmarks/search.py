"""Search benchmark: our planners against pyastar2d and scipy's Dijkstra, measured in one run.

    python benchmarks/search.py            # everything (about a minute)
    python benchmarks/search.py --quick    # fewer repeats, no 1000 x 1000 x 50 memory run

Times are the best of ``--repeat`` warm runs (the first run of each planner, which loads or
compiles the numba kernels, is not counted), as ``SearchResult.time_s`` reports them: the whole
``search.plan`` call, path building included. "nodes" is what each planner counts as an
expansion (jump points for JPS, iterations for the fields). Peers: pyastar2d (C++ A*, the
``bench`` extra) and ``scipy.sparse.csgraph.dijkstra`` on the same move graph as ours.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from constraints import Limits  # noqa: E402
from search import NoPathError, OccupancyGrid, plan  # noqa: E402
from search.graph import move_graph  # noqa: E402

MOVINGAI = Path(os.environ.get("TRAJOPT_MOVINGAI", ROOT.parent / "shared" / "benchmarks" / "movingai"))


#: the limits of the outdoor rows: an altitude band of 5-95 m, the paper's climb bound and range
OUTDOOR = Limits(h_min=5.0, h_max=95.0)


def best_of(fn, repeat):
    fn()  # warm: numba cache load or compile
    best, out = np.inf, None
    for _ in range(repeat):
        out = fn()
        best = min(best, out[0])
    return best, out


def run_plan(grid, s, t, algorithm, repeat, **options):
    def once():
        r = plan(grid, s, t, algorithm, **options)
        return r.time_s, r

    try:
        sec, (_, r) = best_of(once, repeat)
        return {"ms": 1e3 * sec, "nodes": r.nodes_expanded, "length": r.length}
    except NoPathError as e:
        return {"ms": float("nan"), "nodes": 0, "length": float("nan"), "note": e.status}


def read_map(path):
    lines = Path(path).read_text().splitlines()
    h, w = int(lines[1].split()[1]), int(lines[2].split()[1])
    chars = np.array([list(r[:w]) for r in lines[4 : 4 + h]])
    return ~np.isin(chars, [".", "G", "S"]).T


def longest_query(scen):
    rows = [line.split("\t") for line in Path(scen).read_text().splitlines()[1:] if line.strip()]
    r = max(rows, key=lambda f: float(f[8]))
    return (int(r[4]), int(r[5])), (int(r[6]), int(r[7])), float(r[8])


def maze_rows(repeat):
    rows = []
    occ = read_map(MOVINGAI / "maze512-32-9.map")
    (sx, sy), (gx, gy), opt = longest_query(MOVINGAI / "maze512-32-9.map.scen")
    g = OccupancyGrid(occ)
    s, t = g.cell_to_world((sx, sy, 0)), g.cell_to_world((gx, gy, 0))
    case = f"maze512-32-9 longest (opt {opt:.2f})"
    ours = {}
    for alg, opts, label in [("astar", {}, "astar 8-conn"), ("jps", {}, "jps"), ("astar", {"connectivity": 4}, "astar 4-conn"),
                             ("astar", {"corner_cutting": True, "unit_cost": True}, UNIT_8),
                             ("improved_astar", {}, "improved_astar")]:
        ours[label] = run_plan(g, s, t, alg, repeat, **opts)
        rows.append((case, label, ours[label]))
    # scipy Dijkstra on the same 8-connected move graph (graph built once, not timed)
    from scipy.sparse.csgraph import dijkstra

    graph = move_graph(occ)
    si = np.ravel_multi_index((sx, sy, 0), occ.shape + (1,))
    ti = np.ravel_multi_index((gx, gy, 0), occ.shape + (1,))

    def sp():
        t0 = time.perf_counter()
        d = dijkstra(graph, indices=si)
        return time.perf_counter() - t0, d[ti]

    sec, (_, d) = best_of(sp, repeat)
    rows.append((case, "scipy dijkstra (peer)", {"ms": 1e3 * sec, "nodes": int(graph.shape[0]), "length": float(d),
                                                "vs": ours["astar 8-conn"]["ms"] / (1e3 * sec), "vs_of": "astar 8-conn"}))
    try:
        import pyastar2d
    except ImportError:
        rows.append((case, "pyastar2d (peer)", {"ms": float("nan"), "nodes": 0, "length": float("nan"),
                                                "note": "not installed: pip install -e '.[bench]'"}))
        return rows
    w = np.where(occ, np.inf, 1.0).astype(np.float32)
    # pyastar2d's problems: diagonal = 8-connected, corners cut, every move costs 1; 4-connected
    for diag, mine in ((True, UNIT_8), (False, "astar 4-conn")):
        def pa():
            t0 = time.perf_counter()
            p = pyastar2d.astar_path(w, (sx, sy), (gx, gy), allow_diagonal=diag)
            return time.perf_counter() - t0, p

        sec, (_, p) = best_of(pa, repeat)
        length = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        label = "pyastar2d diagonal (peer)" if diag else "pyastar2d 4-conn (peer)"
        row = {"ms": 1e3 * sec, "nodes": 0, "length": length, "vs": ours[mine]["ms"] / (1e3 * sec), "vs_of": mine}
        if diag:
            row["note"] = (f"astar 8-conn (octile, no corner cutting)/peer {ours['astar 8-conn']['ms'] / (1e3 * sec):.2f}, "
                           f"jps/peer {ours['jps']['ms'] / (1e3 * sec):.2f}")
        rows.append((case, label, row))
    return rows


def warehouse_rows(repeat):
    from trajopt.worlds import warehouse

    w = warehouse()
    g = w.grid.inflate(1.1).layer(1.0)
    s, t = w.points["start"], w.points["goal"]
    case = "warehouse 100x100 (1 m, inflated 1.1 m, z = 1 m)"
    rows = []
    for alg, opts, label in [
        ("astar", {}, "astar"), ("jps", {}, "jps"), ("theta_star", {}, "theta_star"),
        ("improved_astar", {}, "improved_astar (exact)"),
        ("improved_astar", {"adaptive_heuristic": True}, "improved_astar (exact, (1-P) h)"),
        ("improved_astar", {"exact": False, "adaptive_heuristic": True, "variable_step": True}, "improved_astar (paper variant)"),
        ("improved_astar", {"jps": True}, "improved_astar (jps)"),
        ("hybrid", {}, "hybrid"), ("apf", {}, "apf"), ("enhanced_apf", {}, "enhanced_apf"),
    ]:
        rows.append((case, label, run_plan(g, s, t, alg, repeat, **opts)))
    return rows


def city_rows(repeat):
    from trajopt.worlds import delivery

    d = delivery(0)
    g = d.domain("outdoor").grid.inflate(1.1)
    stops = ["takeoff", "D1", "D2", "D3", "D4", "D5", "D6", "takeoff"]
    case = "city 2 km (20 m, 26-conn), 7 legs takeoff-D1..D6-takeoff: worst leg"
    rows = []
    for alg, opts, label in [("astar", {}, "astar"), ("jps", {}, "jps"), ("theta_star", {}, "theta_star"),
                             ("improved_astar", {"limits": OUTDOOR}, "improved_astar (exact)"),
                             ("hybrid", {"limits": OUTDOOR}, "hybrid")]:
        legs = [run_plan(g, d.points[a], d.points[b], alg, repeat, **opts) for a, b in zip(stops[:-1], stops[1:])]
        worst = max(legs, key=lambda r: r["ms"])
        rows.append((case, label, {"ms": worst["ms"], "nodes": worst["nodes"], "length": sum(r["length"] for r in legs),
                                   "note": f"total {sum(r['ms'] for r in legs):.2f} ms, length = all legs"}))
    return rows


def random_rows(repeat):
    from scipy import ndimage

    rng = np.random.default_rng(0)
    occ = rng.random((1000, 1000)) < 0.30
    lab, _ = ndimage.label(~occ)  # 4-connected components: connected under every move rule
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    free = np.argwhere(lab == big)
    s_cell = free[np.argmin(free.sum(axis=1))]
    t_cell = free[np.argmax(free.sum(axis=1))]
    g = OccupancyGrid(occ)
    s, t = g.cell_to_world((*s_cell, 0)), g.cell_to_world((*t_cell, 0))
    case = "random 1000x1000, 30 % blocked, corner to corner"
    rows = []
    ours = {}
    for alg, opts, label in [("astar", {}, "astar"), ("jps", {}, "jps"), ("improved_astar", {}, "improved_astar (exact)"),
                             ("theta_star", {}, "theta_star")]:
        ours[label] = run_plan(g, s, t, alg, max(1, repeat // 2), **opts)
        rows.append((case, label, ours[label]))
    try:
        import pyastar2d

        w = np.where(occ, np.inf, 1.0).astype(np.float32)

        def pa():
            t0 = time.perf_counter()
            p = pyastar2d.astar_path(w, tuple(s_cell), tuple(t_cell), allow_diagonal=True)
            return time.perf_counter() - t0, p

        sec, (_, p) = best_of(pa, max(1, repeat // 2))
        rows.append((case, "pyastar2d diagonal (peer)", {"ms": 1e3 * sec, "nodes": 0,
                                                         "length": float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()),
                                                         "vs": ours["astar"]["ms"] / (1e3 * sec), "vs_of": "astar"}))
    except ImportError:
        pass
    return rows


MEMORY_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
from search import OccupancyGrid, plan
from trajopt.worlds import delivery
d = delivery(0)
g = OccupancyGrid.from_boxes(size=(2000, 2000, 100), resolution=2.0, boxes=d.domain("outdoor").grid.boxes).inflate(1.1)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
opts = json.loads({opts!r})
t0 = time.perf_counter()
r = plan(g, d.points["takeoff"], d.points["D3"], {alg!r}, **opts)
print(json.dumps({{"s": time.perf_counter() - t0, "nodes": r.nodes_expanded, "length": r.length,
                  "grid_mb": base / 1024, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def memory_rows():
    case = "city at 2 m: 1000x1000x50, takeoff-D3 (cold process)"
    rows = []
    for alg, opts, label in [("astar", {}, "astar"), ("jps", {}, "jps"), ("theta_star", {}, "theta_star")]:
        code = MEMORY_CHILD.format(root=str(ROOT), alg=alg, opts=json.dumps(opts))
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        if out.returncode != 0:
            rows.append((case, label, {"ms": float("nan"), "nodes": 0, "length": float("nan"),
                                       "note": out.stderr.strip().splitlines()[-1][:60]}))
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append((case, label, {"ms": 1e3 * r["s"], "nodes": r["nodes"], "length": r["length"],
                                   "note": f"peak RSS {r['peak_mb']:.0f} MB (grid alone {r['grid_mb']:.0f} MB); time includes kernel load"}))
    return rows


#: our A* on pyastar2d's diagonal problem
UNIT_8 = "astar 8-conn, corners cut, unit cost"

TARGETS = {  # case prefix -> planner -> the target
    "maze512": {"jps": "<= pyastar2d", UNIT_8: "<= pyastar2d", "astar 4-conn": "<= pyastar2d"},
    "warehouse": {"improved_astar (exact)": "< 2 ms"},
    "city 2 km": {"astar": "< 4 ms", "jps": "< 4 ms", "improved_astar (exact)": "< 4 ms"},
    "random": {"astar": "< 300 ms", "jps": "< 300 ms", "improved_astar (exact)": "< 300 ms"},
    "city at 2 m": {"astar": "< 2 GB", "jps": "< 2 GB", "theta_star": "< 2 GB"},
}


def target_for(case, label):
    prefix = max((c for c in TARGETS if case.startswith(c)), key=len, default=None)
    return TARGETS[prefix].get(label, "") if prefix else ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="3 repeats, no memory run")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else args.repeat
    rows = []
    if (MOVINGAI / "maze512-32-9.map").exists():
        rows += maze_rows(repeat)
    rows += warehouse_rows(repeat) + city_rows(repeat) + random_rows(repeat)
    if not args.quick:
        rows += memory_rows()
    import platform

    print(f"`python benchmarks/search.py{' --quick' if args.quick else ''}` "
          f"({platform.processor() or platform.machine()}, {os.cpu_count()} cpus, numpy {np.__version__}):")
    print()
    print("| case | planner | time (ms) | nodes | length (m) | ratio | target |")
    print("| --- | --- | ---: | ---: | ---: | --- | --- |")
    for case, label, r in rows:
        ratio = f"ours/peer {r['vs']:.2f} ({r['vs_of']})" if "vs" in r else ""
        note = r.get("note", "")
        ms = "stalled" if note == "stalled" else f"{r['ms']:.2f}"
        tail = "" if note in ("", "stalled") else f" {note}"
        print(f"| {case} | {label} | {ms} | {r['nodes']} | {r['length']:.2f} | {ratio}{tail} | {target_for(case, label)} |")


if __name__ == "__main__":
    main()
