"""``summary.md`` of an evaluation: each table as the paper prints it (mean +- sd per row over
the successful runs, the success rate, the paper's row beside ours), the statistics on F, what
the payload feels per planner, and the paper's qualitative claims each with our result."""

from __future__ import annotations

import math

import numpy as np

from ..metrics import PAPER_WEIGHTS
from constraints.kinematics import JUDGING_SPEED
from search import planner_options

from ..metrics import STOP_RADIUS_M
from ..paper import PAPER_NAMES, PLANNER_ORDER, TABLES
from .stats import WEIGHT_STEP
from .tables import ABLATION, PAPER_RUNS, SAMPLING_ITERATIONS, QUICK_SAMPLING_ITERATIONS, TABLE_TITLES

__all__ = ["summary_markdown", "claims"]

GRAPH_PLANNERS = ("astar", "theta_star", "hybrid")  # the paper's "graph-based planners" (section 5.2.1)
#: the planners without a seed: their spread over runs is timing noise
UNSEEDED = tuple(a for a in PLANNER_ORDER if "seed" not in planner_options(a))


def _pm(mean, sd, digits):
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    if isinstance(sd, float) and math.isnan(sd):
        return f"{mean:.{digits}f} (1 run)"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def _paper_cell(cell, digits):
    return f"{cell[0]:.{digits}f} ± {cell[1]:.{digits}f}" if isinstance(cell, tuple) else f"{cell:.{digits}f}"


def _planner_table(tr) -> list[str]:
    paper = TABLES[tr.table]
    lines = ["| planner | ok | L (m) | nodes | T (s) | 1 - S (paper's smoothness) | S (Eq. 15) | C | A (deg) | F | "
             "paper: L / nodes / T / 1 - S / C / A |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for st in tr.stats:
        m, s = st.mean, st.sd
        p = paper.get(st.label)
        pcell = " / ".join(f"{p[k][0]:g}" for k in ("L", "N", "T", "1-S", "C", "A")) if p else ""
        lines.append(f"| {PAPER_NAMES.get(st.label, st.label)} | {st.ok}/{st.runs} | {_pm(m['L'], s['L'], 2)} | "
                     f"{_pm(m['nodes'], s['nodes'], 0)} | {_pm(m['T'], s['T'], 3)} | {_pm(m['1-S'], s['1-S'], 4)} | "
                     f"{_pm(m['S'], s['S'], 4)} | {_pm(m['C'], s['C'], 1)} | {_pm(m['A'], s['A'], 1)} | "
                     f"{_pm(m['F'], s['F'], 3)} | {pcell} |")
    return lines


def _ablation_table(tr) -> list[str]:
    paper = TABLES[8]
    lines = ["| variant | global planner | local planner | ok | L (m) | 1 - S | A (deg) | T (s) | C | F | "
             "paper: L / 1 - S / A / T |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for st in tr.stats:
        g, lo = ABLATION[st.label]
        p = paper[st.label]
        m, s = st.mean, st.sd
        lines.append(f"| {st.label} | {g} | {lo} | {st.ok}/{st.runs} | {_pm(m['L'], s['L'], 2)} | {_pm(m['1-S'], s['1-S'], 4)} | "
                     f"{_pm(m['A'], s['A'], 1)} | {_pm(m['T'], s['T'], 3)} | {_pm(m['C'], s['C'], 1)} | {_pm(m['F'], s['F'], 3)} | "
                     f"{p['L']:g} / {p['1-S']:g} / {p['A']:g} / {p['T']:g} |")
    return lines


def _lambda_table(tr) -> list[str]:
    paper = TABLES[9]
    lines = ["| lambda | ok | L (m) | C | A (deg) | 1 - S | S | T (s) | F | paper: L / C / A / 1 - S / T / F |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for st in tr.stats:
        lam = float(st.label.split("=")[1])
        p = paper.get(lam)
        pcell = (f"{p['L'][0]:g} / {p['C'][0]:g} / {p['A'][0]:g} / {p['1-S']:g} / {p['T'][0]:g} / {p['F']:g}" if p
                 else "(not in the paper)")
        m, s = st.mean, st.sd
        lines.append(f"| {lam:g} | {st.ok}/{st.runs} | {_pm(m['L'], s['L'], 2)} | {_pm(m['C'], s['C'], 1)} | "
                     f"{_pm(m['A'], s['A'], 1)} | {_pm(m['1-S'], s['1-S'], 4)} | {_pm(m['S'], s['S'], 4)} | "
                     f"{_pm(m['T'], s['T'], 3)} | {_pm(m['F'], s['F'], 3)} | {pcell} |")
    return lines


def _failures(tr) -> list[str]:
    out = []
    for st in tr.stats:
        bad = {k: v for k, v in st.statuses.items() if k != "ok"}
        if bad:
            why = ", ".join(f"{v} {k}" for k, v in sorted(bad.items()))
            example = next((r["message"] for r in tr.rows if r["algorithm"] == st.label and r["status"] != "ok"), "")
            out.append(f"- {st.label}: {st.ok} of {st.runs} runs ok ({why}); e.g. \"{example[:160]}\"")
    return out


def _tests(tr) -> list[str]:
    t = tr.tests
    lines = []
    if t.best is None:
        return ["- Too few successful runs for statistics on F."]
    if math.isnan(t.anova_p):
        lines.append(f"- Lowest mean F: {t.best}. ANOVA not computed (F constant, or fewer than two rows with two runs).")
    else:
        lines.append(f"- One-way ANOVA on F between the {len(t.groups)} rows with at least two successful runs: "
                     f"F = {t.anova_f:.3g}, p = {t.anova_p:.3g}.")
        others = [g for g in t.groups if g != t.best]
        if t.best in t.groups:
            cells = ", ".join(f"{g} p = {t.tukey_p[(t.best, g)]:.3g}" for g in others)
            lines.append(f"- Lowest mean F: **{t.best}**. Tukey HSD, {t.best} against each other row: {cells}.")
        else:
            lines.append(f"- Lowest mean F: **{t.best}** (one successful run: not in the tests).")
    same = _same_paths(tr)
    if same:
        lines.append("- Caution: " + "; ".join(", ".join(g) for g in same) + " give identical paths (the same L, C, A "
                     "and S in every run), so between them F, the ANOVA and Tukey HSD measure only the search's node "
                     "count and T (timing noise), not the path.")
    changed = [c for c in tr.sensitivity if c["changed"]]
    best_moved = [c for c in tr.sensitivity if not c["best_same"]]
    lines.append(f"- Weight sensitivity (each of the six weights {WEIGHT_STEP:+g} and {-WEIGHT_STEP:+g}, the others "
                 f"rescaled to sum to 1; {len(tr.sensitivity)} changes): the ranking by mean F changes under "
                 f"{len(changed)}, the best row under {len(best_moved)}"
                 + ("" if not best_moved else ": " + "; ".join(f"{c['metric']} {c['delta']:+g} makes {c['ranking'][0]} best"
                                                                for c in best_moved)) + ".")
    return lines


def _same_paths(tr) -> list[list[str]]:
    """Groups of rows whose every successful run has the same path metrics L, S, C, A (their F
    differs by the node count and T only)."""
    keys = {}
    for st in tr.stats:
        mine = [r for r in tr.rows if r["algorithm"] == st.label and r["status"] == "ok"]
        if not mine:
            continue
        sig = {tuple(round(r[k], 9) for k in ("L", "S", "C", "A")) for r in mine}
        if len(sig) == 1:
            keys.setdefault(sig.pop(), []).append(st.label)
    return [g for g in keys.values() if len(g) > 1]


def _flight_table(tr) -> list[str]:
    lines = ["| planner | flown (every bound held) | flight time (s) | worst lateral acc. (m/s²) | worst swing (deg) | "
             "walking pace in mid-air (s) | what failed |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for label in tr.labels:
        mine = [f for f in tr.flights if f["algorithm"] == label]
        ok = [f for f in mine if f["status"] == "ok"]

        def ms(key, digits):
            v = np.array([f[key] for f in ok], float)
            return _pm(float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else math.nan, digits) if len(v) else "-"

        failed = sorted({f"{f['status']}" + (f" ({f['failed_bounds']})" if f["failed_bounds"] else "")
                         for f in mine if f["status"] != "ok"})
        example = next((f["message"] for f in mine if f["status"] not in ("ok", "no_path")), "")
        why = ", ".join(failed) + (f" (\"{example[:120]}\")" if example else "")
        lines.append(f"| {PAPER_NAMES.get(label, label)} | {len(ok)}/{len(mine)} | {ms('flight_time_s', 1)} | "
                     f"{ms('a_lat_max', 2)} | {ms('swing_max_deg', 2)} | {ms('slow_in_mid_air_s', 1)} | {why} |")
    return lines


def _spearman(x, y):
    from scipy import stats  # 0.3 s to import: not on the command line's start

    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan, math.nan
    r = stats.spearmanr(x, y)
    return float(r.statistic), float(r.pvalue)


def _smooth_vs_flight(tr) -> list[str]:
    """Does a smoother path give a calmer, faster flight? Spearman over the flown runs."""
    pairs = [(r, f) for r, f in zip(tr.rows, tr.flights) if r["status"] == "ok" and f["status"] == "ok"]
    if len(pairs) < 3:
        return ["- Too few flown runs to say."]
    one_minus_s = np.array([r["1-S"] for r, _ in pairs])
    A = np.array([r["A"] for r, _ in pairs])
    C = np.array([r["C"] for r, _ in pairs])
    out = []
    for name, x in (("1 - S", one_minus_s), ("turns C", C), ("mean turning angle A", A)):
        for what, key in (("flight time", "flight_time_s"), ("worst swing", "swing_max_deg")):
            rho, p = _spearman(x, np.array([f[key] for _, f in pairs]))
            if not math.isnan(rho):
                out.append(f"- {name} against {what}: Spearman rho = {rho:+.2f} (p = {p:.2g}, {len(pairs)} flown runs).")
    return out


def claims(result) -> list[str]:
    """The paper's qualitative claims, each with our result, true or not."""
    out = []
    for t in (5, 6, 7):
        tr = result.tables.get(t)
        if tr is None:
            continue
        st = {s.label: s for s in tr.stats if s.ok}
        graph = [g for g in GRAPH_PLANNERS if g in st]
        if "hybrid" in graph:
            verdicts = []
            for key in ("C", "A"):
                low = min(st[g].mean[key] for g in graph)
                tied = [g for g in graph if st[g].mean[key] <= low + 1e-9]
                verdicts.append("hybrid" in tied and (len(tied) == 1 or "tied"))
            cs = ", ".join(f"{g} C {st[g].mean['C']:.1f} / A {st[g].mean['A']:.1f} deg" for g in graph)
            verdict = ("holds" if all(v is True for v in verdicts) else "holds with a tie" if all(verdicts)
                       else "does not hold")
            out.append(f"- Table {t}, \"the hybrid has the fewest turns and the lowest mean turning angle among the graph "
                       f"planners\": {verdict} ({cs}).")
        if st:
            means = sorted(((s.mean["F"], lab) for lab, s in st.items()), key=lambda x: x[0])
            rank = [lab for _, lab in means].index("hybrid") + 1 if "hybrid" in st else None
            best = st[means[0][1]]
            partial = "" if best.ok == best.runs else f" over its {best.ok} of {best.runs} runs that found a path"
            complete = [(f, lab) for f, lab in means if st[lab].ok == st[lab].runs]
            among = (f"; among the rows whose every run succeeded the lowest is {complete[0][1]} {complete[0][0]:.3f}"
                     if partial and complete else "")
            out.append(f"- Table {t}, \"F is lowest for the hybrid\": {'holds' if means[0][1] == 'hybrid' else 'does not hold'} "
                       f"(lowest: {means[0][1]} {means[0][0]:.3f}{partial}" + (f"; the hybrid ranks {rank} of {len(means)} at "
                                                                               f"{st['hybrid'].mean['F']:.3f}" if rank else "")
                       + among + ").")
    tr = result.tables.get(9)
    st = [] if tr is None else [s for s in tr.stats if s.ok]
    if st and any(s.label == "lambda=1" for s in st):
        best = min(st, key=lambda s: s.mean["F"])
        at1 = next(s for s in st if s.label == "lambda=1")
        same = [s.label for s in st if s is not best and all(abs(s.mean[k] - best.mean[k]) < 1e-9 for k in ("L", "C", "A", "S"))]
        note = (f"; but {', '.join(same)} give the same path as {best.label} (the same L, C, A and S), so between them F "
                "differs only through the node count and T, the timing noise" if same else "")
        out.append(f"- Table 9, \"lambda = 1 minimises F\": {'holds' if best.label == 'lambda=1' else 'does not hold'} "
                   f"(lowest mean F at {best.label}, {best.mean['F']:.3f}; at lambda=1 {at1.mean['F']:.3f}{note}).")
    tr = result.tables.get(8)
    if tr is not None:
        st = {s.label: s for s in tr.stats if s.ok}
        paper = TABLES[8]
        for key, name in (("A", "mean turning angle"), ("L", "length")):
            ours = sorted(st, key=lambda v: st[v].mean[key])
            theirs = sorted(paper, key=lambda v: paper[v][key])
            out.append(f"- Table 8, the variants ranked by {name} (best first): ours {' < '.join(ours)}; the paper's "
                       f"{' < '.join(theirs)}: {'the same' if ours == theirs else 'different'}.")
    return out


def _budget_note(result) -> list[str]:
    counts = QUICK_SAMPLING_ITERATIONS if result.quick else SAMPLING_ITERATIONS
    lines = ["The sampling planners run to a fixed iteration count per leg (so a run's path does not depend on the "
             "machine): " + "; ".join(f"{dom}: " + ", ".join(f"{a} {n}" for a, n in c.items()) for dom, c in counts.items())
             + ". The counts were chosen so that their search time on the reference machine is about the paper's T; "
             "the T columns show what it was in this run. At the city's count a leg often ends without a path "
             "(OMPL calls our line-of-sight check through Python, about 10 us a motion), and such a run is a row "
             "with status no_path: `docs/benchmarks.md` has them at 0.5 s per leg, where they find nearly every leg."]
    return lines


def summary_markdown(result) -> str:
    """The summary of an :class:`~trajopt.evaluation.evaluate.EvaluationResult` as markdown."""
    counts = (" (the paper's counts)" if result.paper_counts else
              " (not the paper's counts: " + ", ".join(f"{t}: {n}" for t, n in PAPER_RUNS.items()) + ")")
    subset = (["F is min-max scaled over the rows that ran (`--planners`), so it is not comparable with a full "
               "evaluation's.", ""] if result.subset else [])
    lines = ["# The paper's evaluation (section 5), rerun", "",
             f"Made by `{result.command}` on {result.where}, in {result.elapsed_s:.0f} s. Runs per row: "
             + ", ".join(f"Table {t} {n}" for t, n in result.runs.items()) + counts + ". Run k has seed k.", "", *subset,
             "How to read it:", "",
             "- Each cell is mean ± sd over the row's runs whose status is ok; `ok` is how many were. A run that failed "
             "is a row of `tableN.csv` with its status, never dropped.",
             "- The paper's 'Smoothness' column falls as paths get smoother: it is 1 - S, printed beside S of Eq. 15 "
             "(1 = straight).",
             "- F (Eq. 16-20) is min-max scaled over every successful run of every row of its table, with the paper's "
             "weights (" + ", ".join(f"{k} {v:g}" for k, v in PAPER_WEIGHTS.items()) + ") and the node column as N; "
             "lower is better. F includes T, so it carries timing noise. A row's F is over its successful runs only: "
             "a planner that fails on the hard legs is scored on the easy ones, so read F beside `ok`.",
             f"- {', '.join(PAPER_NAMES[a] for a in UNSEEDED)} take no seed: their spread over runs is timing noise "
             "only (T, and F through T).",
             "- Our worlds are built from the paper's description, not its files: lengths differ world to world "
             "(the README explains the warehouse's shelves).", "", *_budget_note(result), ""]
    for t, tr in result.tables.items():
        lines += [f"## {TABLE_TITLES[t]}", ""]
        lines += _ablation_table(tr) if t == 8 else _lambda_table(tr) if t == 9 else _planner_table(tr)
        lines += [""]
        fails = _failures(tr)
        if fails:
            lines += ["Runs that failed:", "", *fails, ""]
        lines += ["Statistics on F:", "", *_tests(tr), ""]
        if tr.flights is not None:
            lines += ["### What the payload feels (beyond the paper)", "",
                      "Every run's path flown through the corridor, min snap and retiming (`trajopt.route.fly_route`); "
                      "the worst values over the flight, mean ± sd over the flown runs. 'Walking pace in mid-air' is the "
                      f"time below {JUDGING_SPEED:g} m/s more than {STOP_RADIUS_M:g} m from any stop, where corners too "
                      "tight for the curve are slowed for. A flight is flown only when every bound holds on dense "
                      "samples; the rest are `infeasible` rows naming the bound.", "", *_flight_table(tr), "", "Does a smoother path give a calmer, faster flight?", "",
                      *_smooth_vs_flight(tr), ""]
    lines += ["## The paper's claims beside ours", "", *claims(result), ""]
    figs = [f for f in result.files if f.suffix == ".png"]
    if figs:
        lines += ["## Figures", ""] + [f"- [{f.name}]({f.relative_to(result.out).as_posix()})" for f in figs] + [""]
    return "\n".join(lines)
