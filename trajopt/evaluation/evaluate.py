"""``evaluate``: the paper's section 5 as one call. Runs every table's runs as Dask tasks,
adds F and the statistics, and writes ``DIR/tableN.csv`` (one row per run),
``DIR/tableN_flight.csv`` (Tables 5 and 6), the figures and ``DIR/summary.md``."""

from __future__ import annotations

import csv
import logging
import math
import os
import platform
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from constraints import InputError

from .execute import cluster_client, run_all
from .figures import draw_all
from .runs import FLIGHT_COLUMNS, PATH_COLUMNS
from .stats import FTests, RowStats, add_composite, f_tests, row_stats, weight_sensitivity
from .summary import summary_markdown
from .tables import ALL_TABLES, TABLE8_COLUMNS, row_labels, specs_for

__all__ = ["evaluate", "EvaluationResult", "TableResult", "read_table", "DEFAULT_OUT"]

log = logging.getLogger(__name__)

DEFAULT_OUT = Path("results") / "evaluation"


@dataclass
class TableResult:
    """One table: its runs (``rows``, F set), the flights (Tables 5 and 6), each row's
    statistics, the weight-sensitivity check, the tests on F, and each row's first successful
    run's path."""

    table: int
    labels: list
    rows: list
    flights: list | None
    stats: list
    sensitivity: list
    tests: FTests
    paths: dict = field(default_factory=dict)

    def stat(self, label) -> RowStats:
        return next(s for s in self.stats if s.label == label)


@dataclass
class EvaluationResult:
    """The evaluation: a :class:`TableResult` per table, where it ran, how long it took (s),
    the files written, the runs per row of each table, the ``command`` that makes it again,
    whether the run counts are the paper's, whether only a ``subset`` of rows ran, and
    ``status`` ("ok": every run is a row, whatever its own status)."""

    tables: dict
    out: Path
    where: str
    elapsed_s: float
    files: list
    quick: bool
    runs: dict
    command: str = "python -m trajopt.evaluate"
    paper_counts: bool = True
    subset: bool = False
    status: str = "ok"


def _check(tables, runs, workers, rows) -> tuple:
    if isinstance(tables, (str, bytes)):
        raise InputError("tables", f"expected a list of table numbers such as [5, 6], got {tables!r}")
    if isinstance(rows, (str, bytes)):
        raise InputError("planners", f"expected a list of row names such as [\"astar\", \"hybrid\"], got {rows!r}")
    try:
        tables = tuple(int(t) for t in tables)
    except (TypeError, ValueError):
        raise InputError("tables", f"expected table numbers among {', '.join(map(str, ALL_TABLES))}, got {tables!r}") from None
    bad = [t for t in tables if t not in ALL_TABLES]
    if bad or not tables:
        raise InputError("tables", f"expected table numbers among {', '.join(map(str, ALL_TABLES))}, got {list(tables)}")
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or runs < 1):
        raise InputError("runs", f"expected a whole number >= 1, got {runs!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("workers", f"expected a whole number >= 1, got {workers!r}")
    tables = tuple(sorted(set(tables)))
    if rows is not None:
        known = {lab for t in tables for lab in row_labels(t)}
        unknown = [r for r in rows if r not in known]
        if unknown or not rows:
            raise InputError("planners", f"{unknown or list(rows)} are not rows of tables {', '.join(map(str, tables))} "
                                         f"(their rows: {', '.join(sorted(known))})")
        empty = [t for t in tables if not set(rows) & set(row_labels(t))]
        if empty:
            raise InputError("planners", f"none of {list(rows)} is a row of table {empty[0]}")
    return tables


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def write_csv(path: Path, rows: list[dict], columns) -> Path:
    """rows as CSV with these columns (NaN as an empty cell, floats in full)."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in columns})
    return path


def read_table(path) -> list[dict]:
    """A table CSV back as rows: numbers as floats (an empty cell NaN), run and seed as ints."""
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            out = {}
            for k, v in r.items():
                if k in ("run", "seed"):
                    out[k] = int(v)
                elif k in ("algorithm", "status", "message", "failed_bounds", "global_planner", "local_planner"):
                    out[k] = v
                elif k == "bounds_ok":
                    out[k] = v == "True"
                else:
                    out[k] = float(v) if v != "" else math.nan
            rows.append(out)
    return rows


#: the files an evaluation writes (an earlier evaluation's are removed from ``out`` first)
OUTPUT_PATTERNS = ("table*.csv", "fig*.png", "paths_*.png", "flight_per_planner.png", "summary.md")


def _previous_outputs(out: Path) -> list[Path]:
    return sorted({p for pattern in OUTPUT_PATTERNS for p in out.glob(pattern) if p.is_file()})


def _command(tables, runs, quick, rows) -> str:
    parts = ["python -m trajopt.evaluate"]
    if tuple(tables) != ALL_TABLES:
        parts.append("--tables " + ",".join(map(str, tables)))
    if runs is not None:
        parts.append(f"--runs {runs}")
    if quick:
        parts.append("--quick")
    if rows is not None:
        parts.append("--planners " + ",".join(rows))
    return " ".join(parts)


def _table_result(table, specs, results) -> TableResult:
    labels = list(dict.fromkeys(s.label for s in specs))
    rows = [r["row"] for r in results]
    if table == 8:
        for r, s in zip(rows, specs):
            r["global_planner"], r["local_planner"] = s.planner["global_planner"], s.planner["local_planner"]
    if table == 9:
        for r, s in zip(rows, specs):
            r["lam"] = s.planner["lam"]
    add_composite(rows)
    flights = [r["flight"] for r in results] if specs and specs[0].fly else None
    paths = {}
    for r in sorted(results, key=lambda r: r["row"]["run"]):  # each row's first successful run
        if r.get("path") is not None:
            paths.setdefault(r["row"]["algorithm"], r["path"])
    return TableResult(table, labels, rows, flights, row_stats(rows, labels), weight_sensitivity(rows, labels),
                       f_tests(rows, labels), paths)


def evaluate(tables=ALL_TABLES, runs: int | None = None, quick: bool = False, scheduler: str | None = None,
             workers: int | None = None, out=DEFAULT_OUT, figures: bool = True, on_result=None,
             on_start=None, planners=None) -> EvaluationResult:
    """Run the tables (numbers among 5-9) and write their files into ``out``.

    runs: runs per row (default the paper's: 10, 15 for Table 9; ``quick``: 2, with small
    sampling budgets); scheduler: a Dask scheduler's address (default: a LocalCluster of
    ``workers`` processes, one per core); figures: draw them (matplotlib); planners: only
    these rows (planner names, ablation variants or ``lambda=<value>``); on_start(n) before
    the runs and on_result(result) after each (the CLI's progress bar). Files are written into
    a temporary directory and moved into ``out`` when all are done, so a failed evaluation
    leaves no half-written table. Raises :class:`InputError` for bad arguments.
    """
    tables = _check(tables, runs, workers, planners)
    rows = None if planners is None else tuple(planners)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("out", f"{str(out)!r} exists and is not a directory")
    try:  # where the files will go must be writable before any run starts
        out.parent.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryDirectory(prefix=".evaluation-", dir=out.parent).cleanup()
    except OSError as e:
        raise InputError("out", f"cannot write into {str(out.parent)!r}: {e.strerror or e}") from None
    specs = {t: specs_for(t, runs, quick, rows) for t in tables}
    everything = [s for t in tables for s in specs[t]]
    t0 = time.perf_counter()
    if on_start is not None:
        on_start(len(everything))
    with cluster_client(scheduler, workers) as (client, where):
        results = run_all(everything, client, on_result)
    by_table = {t: [r for r in results if r["table"] == t] for t in tables}
    done = {t: _table_result(t, specs[t], by_table[t]) for t in tables}
    elapsed = time.perf_counter() - t0
    if scheduler is None:
        where = f"{where}; {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    result = EvaluationResult(done, out, where, elapsed, [], quick, {t: len(specs[t]) // max(1, len(done[t].labels)) for t in tables},
                              command=_command(tables, runs, quick, rows), paper_counts=runs is None and not quick,
                              subset=rows is not None)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".evaluation-", dir=out.parent))
    try:
        files = []
        for t, tr in done.items():
            columns = PATH_COLUMNS + ("F",) + (TABLE8_COLUMNS if t == 8 else ()) + (("lam",) if t == 9 else ())
            files.append(write_csv(tmp / f"table{t}.csv", tr.rows, columns))
            if tr.flights is not None:
                files.append(write_csv(tmp / f"table{t}_flight.csv", tr.flights, FLIGHT_COLUMNS))
        if figures:
            files += draw_all(result, tmp)
        result.files = [out / f.relative_to(tmp) for f in files] + [out / "summary.md"]
        (tmp / "summary.md").write_text(summary_markdown(result))
        out.mkdir(parents=True, exist_ok=True)
        for old in _previous_outputs(out):  # an earlier evaluation's files would mix with these
            old.unlink()
        for f in sorted(tmp.rglob("*")):
            if f.is_file():
                target = out / f.relative_to(tmp)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(f, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    log.info("evaluation written to %s in %.1f s", out, elapsed)
    return result
