"""What each of the paper's tables runs: one :class:`RunSpec` per run, each carrying its own
seed, so that a table comes out the same whichever worker ran which run.

* Tables 5, 6, 7: the nine planners on the warehouse, the city and the mission (flown through
  the corridor, min snap and retiming too for Tables 5 and 6).
* Table 8: the ablation on the city, the hybrid with each stage swapped for its standard form.
* Table 9: the hybrid's turn penalty lambda on the warehouse, the paper's values and three more.

The sampling planners run to a fixed iteration count per leg (never to the clock, which would
make a run depend on the machine): :data:`SAMPLING_ITERATIONS`, chosen so that their search
time on the reference machine (x86_64, 2 cores) is about the paper's T (Table 5: RRT* 0.199 s,
Informed RRT* 0.282 s; Table 6: 0.332 s and 0.435 s over the 7 legs).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..paper import PLANNER_ORDER

__all__ = ["RunSpec", "specs_for", "row_labels", "TABLE8_COLUMNS", "TABLE_SCENARIO", "ABLATION", "LAMBDAS", "SAMPLING_ITERATIONS", "PAPER_RUNS",
           "QUICK_RUNS", "TABLE_TITLES", "ALL_TABLES"]

ALL_TABLES = (5, 6, 7, 8, 9)
TABLE_SCENARIO = {5: "warehouse", 6: "city", 7: "mission", 8: "city", 9: "warehouse"}
TABLE_TITLES = {5: "Table 5: the warehouse (start -> goal)", 6: "Table 6: the city (take-off -> D1 ... D6 -> take-off)",
                7: "Table 7: the whole delivery (indoor leg, exit, ascent, city tour)",
                8: "Table 8: the ablation on the city", 9: "Table 9: the turn penalty lambda on the warehouse"}
#: the paper's run counts, and --quick's
PAPER_RUNS = {5: 10, 6: 10, 7: 10, 8: 10, 9: 15}
QUICK_RUNS = 2

#: Table 8: variant -> (global planner, local planner) of the hybrid
ABLATION = {"base": ("astar", "apf"), "variant_1": ("improved_astar", "apf"),
            "variant_2": ("astar", "enhanced_apf"), "hybrid": ("improved_astar", "enhanced_apf")}
TABLE8_COLUMNS = ("global_planner", "local_planner")
#: Table 9: the paper's lambdas, then 5, 10 and 20 (where our warehouse starts to turn less)
LAMBDAS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0, 10.0, 20.0)

#: iterations per leg of the sampling planners, by the leg's domain (see the module docstring)
SAMPLING_ITERATIONS = {"indoor": {"rrt_star": 4000, "informed_rrt_star": 4500},
                       "outdoor": {"rrt_star": 300, "informed_rrt_star": 400}}
#: --quick: about a quarter of that indoors, the same outdoors (already small)
QUICK_SAMPLING_ITERATIONS = {"indoor": {"rrt_star": 1000, "informed_rrt_star": 1000},
                             "outdoor": {"rrt_star": 300, "informed_rrt_star": 400}}


@dataclass(frozen=True)
class RunSpec:
    """One run of one row of a table: the planner ``{"algorithm": name, **options}`` on the
    table's scenario with ``seed``; ``label`` is the row (the planner, the ablation variant, or
    ``lambda=<value>``); ``fly``: also fly the path (Tables 5 and 6); ``iterations``: the
    sampling planners' per-domain iteration counts."""

    table: int
    label: str
    run: int
    seed: int
    planner: dict = field(hash=False)
    fly: bool = False
    iterations: dict = field(default_factory=dict, hash=False)

    @property
    def scenario(self) -> str:
        return TABLE_SCENARIO[self.table]

    @property
    def key(self) -> str:
        """A name unique in an evaluation (the Dask task key)."""
        return f"table{self.table}-{self.label}-run{self.run}"


def _rows(table: int) -> list[tuple[str, dict]]:
    """(label, planner) of each row of a table, in the paper's order."""
    if table in (5, 6, 7):
        return [(alg, {"algorithm": alg}) for alg in PLANNER_ORDER]
    if table == 8:
        return [(name, {"algorithm": "hybrid", "global_planner": g, "local_planner": lo}) for name, (g, lo) in ABLATION.items()]
    if table == 9:
        return [(f"lambda={lam:g}", {"algorithm": "hybrid", "lam": lam}) for lam in LAMBDAS]
    raise ValueError(f"no table {table}")


def row_labels(table: int) -> list[str]:
    """The rows of a table, in the paper's order."""
    return [label for label, _ in _rows(table)]


def specs_for(table: int, runs: int | None = None, quick: bool = False, rows=None) -> list[RunSpec]:
    """Every run of a table: each row (or only those named in ``rows``) ``runs`` times
    (default the paper's count; --quick's :data:`QUICK_RUNS`), run k with seed k."""
    n = (QUICK_RUNS if quick else PAPER_RUNS[table]) if runs is None else runs
    iterations = QUICK_SAMPLING_ITERATIONS if quick else SAMPLING_ITERATIONS
    return [RunSpec(table, label, k, k, planner, fly=table in (5, 6), iterations=iterations)
            for label, planner in _rows(table) if rows is None or label in rows for k in range(n)]
