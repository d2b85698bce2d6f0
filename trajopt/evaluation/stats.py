"""The statistics of a table: F for every run (Eq. 16-20, min-max over the table's successful
runs, nodes as N), mean and sd per row, the weight-sensitivity check of section 3.3, one-way
ANOVA and Tukey HSD on F between rows (scipy.stats)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..metrics import PAPER_WEIGHTS, composite_score

__all__ = ["add_composite", "row_stats", "weight_sensitivity", "f_tests", "RowStats", "FTests", "METRICS",
           "WEIGHT_STEP"]

METRICS = ("L", "nodes", "T", "S", "1-S", "C", "A", "F")
WEIGHT_STEP = 0.05  # section 3.3: each weight moved by this much, the rest renormalised


def _ok(rows):
    return [r for r in rows if r["status"] == "ok"]


def add_composite(rows: list[dict], weights=None) -> list[dict]:
    """Set ``F`` on every row (in place; NaN where the status is not ``ok``): the composite score
    over the table's successful runs, ``nodes`` as the paper's N. Returns the rows."""
    ok = _ok(rows)
    scores = composite_score([{"L": r["L"], "N": r["nodes"], "T": r["T"], "S": r["S"], "C": r["C"], "A": r["A"]}
                              for r in ok], weights) if ok else []
    for r in rows:
        r["F"] = math.nan
    for r, f in zip(ok, scores):
        r["F"] = f
    return rows


@dataclass(frozen=True)
class RowStats:
    """One row of a table: its runs, how many succeeded, and mean and sd (ddof 1; NaN for a
    single run) of each metric over the successful runs (NaN when none did)."""

    label: str
    runs: int
    ok: int
    mean: dict
    sd: dict
    statuses: dict = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return self.ok / self.runs if self.runs else math.nan


def row_stats(rows: list[dict], labels) -> list[RowStats]:
    """:class:`RowStats` for each label in order (rows carry ``algorithm`` = the label)."""
    out = []
    for label in labels:
        mine = [r for r in rows if r["algorithm"] == label]
        ok = _ok(mine)
        mean, sd = {}, {}
        for k in METRICS:
            v = np.array([r[k] for r in ok], float)
            mean[k] = float(v.mean()) if len(v) else math.nan
            sd[k] = float(v.std(ddof=1)) if len(v) > 1 else math.nan  # one run has no spread to speak of
        statuses = {}
        for r in mine:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        out.append(RowStats(label, len(mine), len(ok), mean, sd, statuses))
    return out


def _ranking(rows, labels, weights) -> list[str]:
    scored = add_composite([dict(r) for r in rows], weights)
    means = {lab: np.mean([r["F"] for r in scored if r["algorithm"] == lab and r["status"] == "ok"] or [np.inf])
             for lab in labels}
    return sorted(labels, key=lambda lab: (means[lab], lab))


def weight_sensitivity(rows: list[dict], labels) -> list[dict]:
    """Each of the six weights moved by +-:data:`WEIGHT_STEP` (clipped at 0), the others scaled
    so that all sum to 1: does the ranking of the rows by mean F change? One dict per change:
    ``metric``, ``delta``, ``ranking`` (best first), ``changed`` (against the paper's weights)
    and ``best_same``."""
    labels = [lab for lab in labels if any(r["algorithm"] == lab and r["status"] == "ok" for r in rows)]
    base = _ranking(rows, labels, PAPER_WEIGHTS)
    out = []
    for metric in PAPER_WEIGHTS:
        for delta in (-WEIGHT_STEP, WEIGHT_STEP):
            w = dict(PAPER_WEIGHTS)
            w[metric] = max(0.0, w[metric] + delta)
            others = sum(v for k, v in w.items() if k != metric)
            scale = (1.0 - w[metric]) / others
            w = {k: (v if k == metric else v * scale) for k, v in w.items()}
            ranking = _ranking(rows, labels, w)
            out.append({"metric": metric, "delta": delta, "ranking": ranking, "changed": ranking != base,
                        "best_same": ranking[:1] == base[:1]})
    return out


@dataclass(frozen=True)
class FTests:
    """One-way ANOVA of F between the rows with two or more successful runs (``anova_p``,
    ``anova_f``; NaN when fewer than two such rows, or F is constant) and Tukey HSD:
    ``tukey_p[(a, b)]`` for every pair of them; ``best`` the row with the lowest mean F among
    all rows with a successful run."""

    anova_f: float
    anova_p: float
    tukey_p: dict
    best: str | None
    groups: tuple


def f_tests(rows: list[dict], labels) -> FTests:
    from scipy import stats  # 0.3 s to import: not on the command line's start

    groups = [(lab, np.array([r["F"] for r in rows if r["algorithm"] == lab and r["status"] == "ok"], float)) for lab in labels]
    groups = [(lab, g) for lab, g in groups if len(g)]
    if not groups:
        return FTests(math.nan, math.nan, {}, None, ())
    best = min(groups, key=lambda lg: lg[1].mean())[0]  # over every row with a successful run, as the claims
    groups = [(lab, g) for lab, g in groups if len(g) >= 2]
    data = [g for _, g in groups]
    if len(groups) < 2 or np.ptp(np.concatenate(data)) == 0 or all(np.ptp(g) == 0 for g in data):
        return FTests(math.nan, math.nan, {}, best, tuple(lab for lab, _ in groups))
    anova = stats.f_oneway(*data)
    tukey = stats.tukey_hsd(*data)
    names = [lab for lab, _ in groups]
    pairs = {(names[i], names[j]): float(tukey.pvalue[i, j]) for i in range(len(names)) for j in range(len(names)) if i != j}
    return FTests(float(anova.statistic), float(anova.pvalue), pairs, best, tuple(names))
