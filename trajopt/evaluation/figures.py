"""The evaluation's figures (matplotlib, imported here only): F per planner per scenario
(Figure 20), the radar of the six normalised metrics (Figure 21), each planner's path (Figures
11-19), the ablation's paths (Figure 22), lambda against L, C, A, S and F (Figures 23-24), and
the flight time and worst swing per planner. Each is a PNG; :func:`draw_all` returns the paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.plotting import plot_world_top
from ..paper import PAPER_NAMES
from .scenarios import scenario
from .tables import TABLE_SCENARIO

__all__ = ["draw_all", "METRIC_AXES"]

METRIC_AXES = ("L", "nodes", "T", "1-S", "C", "A")  # the radar's axes: every one lower-is-better


def _figure(w, h):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=110)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    return path


def _name(label):
    return PAPER_NAMES.get(label, label)


def f_boxplots(result, path: Path) -> Path | None:
    tables = [t for t in (5, 6, 7) if t in result.tables]
    if not tables:
        return None
    fig = _figure(5.2 * len(tables), 4.2)
    for i, t in enumerate(tables):
        tr = result.tables[t]
        ax = fig.add_subplot(1, len(tables), i + 1)
        data = [[r["F"] for r in tr.rows if r["algorithm"] == lab and r["status"] == "ok"] for lab in tr.labels]
        ax.boxplot([d if d else [np.nan] for d in data])
        ax.set_xticks(range(1, len(tr.labels) + 1))  # not boxplot's labels: renamed in matplotlib 3.9
        ax.set_xticklabels([_name(lab) for lab in tr.labels])
        ax.set_title(f"Table {t}: {TABLE_SCENARIO[t]}")
        ax.set_ylabel("F (lower is better)")
        ax.tick_params(axis="x", rotation=60, labelsize=7)
    return _save(fig, path)


def radar(result, path: Path) -> Path | None:
    t = next((t for t in (7, 6, 5) if t in result.tables), None)
    if t is None:
        return None
    tr = result.tables[t]
    stats = [s for s in tr.stats if s.ok]
    if not stats:
        return None
    M = np.array([[s.mean[k] for k in METRIC_AXES] for s in stats], float)
    lo, hi = M.min(axis=0), M.max(axis=0)
    N = np.where(hi > lo, (M - lo) / np.where(hi > lo, hi - lo, 1), 0.0)
    angles = np.linspace(0, 2 * np.pi, len(METRIC_AXES), endpoint=False)
    fig = _figure(6.5, 6.5)
    ax = fig.add_subplot(111, projection="polar")
    for s, row in zip(stats, N):
        ax.plot(np.r_[angles, angles[:1]], np.r_[row, row[:1]], lw=1.8 if s.label == "hybrid" else 1.0,
                label=_name(s.label))
    ax.set_xticks(angles)
    ax.set_xticklabels(["L", "nodes", "T", "1 - S", "C", "A"])
    ax.set_ylim(0, 1)
    ax.set_title(f"Table {t}: each metric min-max scaled over the planners (smaller is better)", fontsize=9)
    ax.legend(loc="upper right", bbox_to_anchor=(1.35, 1.1), fontsize=7)
    return _save(fig, path)


def paths(result, table: int, path: Path, title: str) -> Path | None:
    tr = result.tables.get(table)
    if tr is None or not tr.paths:
        return None
    world = scenario(TABLE_SCENARIO[table]).world
    n = len(tr.labels)
    cols = 3 if n > 4 else 2
    rows = int(np.ceil(n / cols))
    fig = _figure(5.0 * cols, 4.4 * rows)
    for i, lab in enumerate(tr.labels):
        ax = fig.add_subplot(rows, cols, i + 1)
        p = tr.paths.get(lab)
        plot_world_top(world, ax=ax, path=None if p is None else np.asarray(p),
                       title=f"{_name(lab)}" + (" (no run found a path)" if p is None else ""))
    fig.suptitle(title)
    return _save(fig, path)


def lambda_trends(result, path: Path) -> Path | None:
    tr = result.tables.get(9)
    if tr is None:
        return None
    stats = [s for s in tr.stats if s.ok]
    lam = np.array([float(s.label.split("=")[1]) for s in stats])
    fig = _figure(13, 3.4)
    for i, (key, name) in enumerate((("L", "L (m)"), ("C", "turns C"), ("A", "mean turn A (deg)"), ("S", "S (Eq. 15)"),
                                     ("F", "F"))):
        ax = fig.add_subplot(1, 5, i + 1)
        ax.errorbar(lam, [s.mean[key] for s in stats], yerr=[s.sd[key] for s in stats], marker="o", ms=3, capsize=2)
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel("lambda")
        ax.set_title(name)
    fig.suptitle("Table 9: the turn penalty lambda on the warehouse (mean ± sd)")
    return _save(fig, path)


def flights(result, path: Path) -> Path | None:
    tables = [t for t in (5, 6) if t in result.tables and result.tables[t].flights is not None]
    if not tables:
        return None
    fig = _figure(11, 3.8 * len(tables))
    for i, t in enumerate(tables):
        tr = result.tables[t]
        for j, (key, name) in enumerate((("flight_time_s", "flight time (s)"), ("swing_max_deg", "worst swing (deg)"))):
            ax = fig.add_subplot(len(tables), 2, 2 * i + j + 1)
            vals = [[f[key] for f in tr.flights if f["algorithm"] == lab and f["status"] == "ok"] for lab in tr.labels]
            means = [np.mean(v) if v else np.nan for v in vals]
            sds = [np.std(v, ddof=1) if len(v) > 1 else 0.0 for v in vals]
            ax.bar(range(len(tr.labels)), means, yerr=sds, color="tab:blue", capsize=2)
            ax.set_xticks(range(len(tr.labels)))
            ax.set_xticklabels([_name(lab) for lab in tr.labels], rotation=60, fontsize=7)
            ax.set_title(f"Table {t} ({TABLE_SCENARIO[t]}): {name}")
    return _save(fig, path)


def draw_all(result, out: Path) -> list[Path]:
    """Every figure whose tables were run, into ``out``; the paths written."""
    out = Path(out)
    made = [f_boxplots(result, out / "fig20_F_boxplots.png"), radar(result, out / "fig21_radar.png"),
            paths(result, 5, out / "paths_warehouse.png", "Table 5: each planner's path on the warehouse (first successful run)"),
            paths(result, 6, out / "paths_city.png", "Table 6: each planner's path on the city (first successful run)"),
            paths(result, 8, out / "fig22_ablation.png", "Table 8: the ablation's paths on the city (first successful run)"),
            lambda_trends(result, out / "fig23_lambda.png"), flights(result, out / "flight_per_planner.png")]
    return [p for p in made if p is not None]
