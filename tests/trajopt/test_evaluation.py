"""The evaluation (paper section 5) on a tiny configuration: two planners, one scenario, two
runs, on a Dask LocalCluster, and once through a scheduler and a worker started as separate
processes. Checked against what it cannot fool: composite_score recomputed from the CSV, the
same CSV from one worker and from two, the summary's cells recomputed from the CSV."""

import math
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.distributed")

from constraints import InputError  # noqa: E402
from search import plan  # noqa: E402
from trajopt.evaluation import ABLATION, evaluate, read_table, run_spec, specs_for  # noqa: E402
from trajopt.evaluation.scenarios import scenario  # noqa: E402
from trajopt.metrics import composite_score  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TINY = dict(tables=(5,), planners=("astar", "hybrid"), runs=2)
TIMING = {"T", "F", "planning_s"}  # wall-clock columns (F through T)


def _rows_without_timing(path):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in read_table(path)]


def _same(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for k in ra:
            va, vb = ra[k], rb[k]
            assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), (k, va, vb)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny evaluation on two workers and on one (with figures on the first)."""
    two = tmp_path_factory.mktemp("two")
    one = tmp_path_factory.mktemp("one")
    r2 = evaluate(**TINY, workers=2, out=two)
    r1 = evaluate(**TINY, workers=1, out=one, figures=False)
    return r2, r1


def test_the_csv_has_one_row_per_run_and_its_f_is_composite_score_over_its_rows(tiny):
    r2, _ = tiny
    rows = read_table(r2.out / "table5.csv")
    assert [(r["algorithm"], r["run"], r["seed"]) for r in rows] == [("astar", 0, 0), ("astar", 1, 1), ("hybrid", 0, 0), ("hybrid", 1, 1)]
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 4
    expected = composite_score([{"L": r["L"], "N": r["nodes"], "T": r["T"], "S": r["S"], "C": r["C"], "A": r["A"]} for r in ok])
    assert np.allclose([r["F"] for r in ok], expected, rtol=0, atol=1e-12)
    header = (r2.out / "table5.csv").read_text().splitlines()[0].split(",")
    assert set("algorithm,run,seed,status,L,nodes,T,S,C,A,F".split(",")) <= set(header)
    flights = read_table(r2.out / "table5_flight.csv")
    assert len(flights) == 4 and all(f["status"] == "ok" and f["bounds_ok"] for f in flights)
    assert all(f["flight_time_s"] > 0 and 0 <= f["swing_max_deg"] < 90 for f in flights)


def test_the_same_seeds_give_the_same_csv_on_one_worker_and_on_two(tiny):
    r2, r1 = tiny
    for name in ("table5.csv", "table5_flight.csv"):
        _same(_rows_without_timing(r2.out / name), _rows_without_timing(r1.out / name))


def _summary_cells(text, table_heading, row_name):
    block = text.split(table_heading, 1)[1]
    line = next(ln for ln in block.splitlines() if ln.startswith(f"| {row_name} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_the_summary_prints_the_csv_mean_and_sd(tiny):
    r2, _ = tiny
    text = (r2.out / "summary.md").read_text()
    rows = read_table(r2.out / "table5.csv")
    for label, shown in (("astar", "Standard A*"), ("hybrid", "Hybrid A*-APF")):
        cells = _summary_cells(text, "## Table 5", shown)
        mine = [r for r in rows if r["algorithm"] == label and r["status"] == "ok"]
        assert cells[1] == f"{len(mine)}/2"
        for col, key, digits in ((2, "L", 2), (3, "nodes", 0), (4, "T", 3), (5, "1-S", 4), (7, "C", 1), (8, "A", 1), (9, "F", 3)):
            v = np.array([r[key] for r in mine])
            assert cells[col] == f"{v.mean():.{digits}f} ± {v.std(ddof=1):.{digits}f}", (label, key, cells[col])
    assert "paper" in text and "135.48" in text  # the paper's row beside ours
    assert re.search(r"F is lowest for the hybrid\": (holds|does not hold)", text)


def test_the_figures_are_written_and_linked(tiny):
    r2, _ = tiny
    text = (r2.out / "summary.md").read_text()
    for name in ("fig20_F_boxplots.png", "fig21_radar.png", "paths_warehouse.png", "flight_per_planner.png"):
        assert (r2.out / name).stat().st_size > 10_000 and f"]({name})" in text


def test_the_library_prints_nothing(tmp_path, capsys):
    evaluate(tables=(9,), planners=("lambda=1",), runs=1, workers=1, out=tmp_path, figures=False)
    out = capsys.readouterr()
    assert out.out == ""


def test_the_ablation_variants_are_what_their_names_say():
    specs = {s.label: s for s in specs_for(8, runs=1)}
    assert {k: (s.planner["global_planner"], s.planner["local_planner"]) for k, s in specs.items()} == ABLATION
    assert ABLATION["variant_1"] == ("improved_astar", "apf") and ABLATION["base"] == ("astar", "apf")
    # behaviour, not only names: Variant 1's leg is the hybrid with the classic field, and the
    # classic field's leg differs from the enhanced one's somewhere on the tour
    sc = scenario("city")
    row = run_spec(specs["variant_1"])["row"]
    L_apf = L_enh = 0.0
    for leg in sc.legs:
        a = plan(leg.grid, leg.start, leg.goal, "hybrid", local_planner="apf", limits=leg.limits)
        e = plan(leg.grid, leg.start, leg.goal, "hybrid", limits=leg.limits)
        assert a.info["local_planner"] == "apf" and e.info["local_planner"] == "enhanced_apf"
        L_apf += a.length
        L_enh += e.length
    assert row["status"] == "ok" and row["L"] == pytest.approx(L_apf, abs=1e-9)
    assert abs(L_apf - L_enh) > 1e-6
    base = plan(sc.legs[0].grid, sc.legs[0].start, sc.legs[0].goal, "hybrid", global_planner="astar", limits=sc.legs[0].limits)
    lam0 = plan(sc.legs[0].grid, sc.legs[0].start, sc.legs[0].goal, "hybrid", lam=0.0, limits=sc.legs[0].limits)
    assert np.array_equal(base.path, lam0.path)  # standard A* as the global stage: no turn penalty


def test_a_failed_run_is_a_row_with_its_status():
    spec = next(s for s in specs_for(6, runs=1) if s.label == "apf")
    res = run_spec(spec)
    assert res["row"]["status"] == "stalled" and math.isnan(res["row"]["L"]) and res["row"]["message"]
    assert res["flight"]["status"] == "no_path"


@pytest.mark.parametrize("kwargs, field", [(dict(tables=(4,)), "tables"), (dict(tables=(5,), runs=0), "runs"),
                                           (dict(tables=(5,), planners=("dijkstra",)), "planners"),
                                           (dict(tables=(8,), planners=("astar",)), "planners")])
def test_bad_arguments_name_the_field_and_write_nothing(tmp_path, kwargs, field):
    with pytest.raises(InputError, match=field):
        evaluate(out=tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


def test_the_cli_answers_bad_arguments_with_one_line_and_exit_2(tmp_path):
    from trajopt.io.cli import main

    assert main(["evaluate", "--tables", "4", "--out", str(tmp_path)]) == 2
    assert main(["evaluate", "--tables", "five", "--out", str(tmp_path)]) == 2


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_through_a_scheduler_and_a_worker_in_their_own_processes(tmp_path, tiny):
    r2, _ = tiny
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard"], cwd=ROOT, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        deadline = time.time() + 60
        while True:  # until the worker has joined
            try:
                with Client(address, timeout="5s") as c:
                    if c.scheduler_info()["workers"]:
                        break
            except OSError:
                pass
            assert time.time() < deadline, "the scheduler and worker did not come up in 60 s"
            time.sleep(0.5)
        out = tmp_path / "remote"
        run = subprocess.run([sys.executable, "-m", "trajopt.evaluate", "--tables", "5", "--planners", "astar,hybrid",
                              "--runs", "2", "--scheduler", address, "--out", str(out), "--no-figures"],
                             cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        assert f"the Dask cluster at {address}" in (out / "summary.md").read_text()
        for name in ("table5.csv", "table5_flight.csv"):
            _same(_rows_without_timing(out / name), _rows_without_timing(r2.out / name))
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_quick_writes_every_table_figure_and_claim(tmp_path):
    """`trajopt evaluate --quick` end to end, as CI's first look: every file, every section."""
    from trajopt.io.cli import main

    out = tmp_path / "quick"
    assert main(["evaluate", "--quick", "--workers", "2", "--out", str(out)]) == 0
    for t in (5, 6, 7, 8, 9):
        rows = read_table(out / f"table{t}.csv")
        assert rows and all(r["status"] in ("ok", "no_path", "stalled", "range", "infeasible", "error") for r in rows)
        assert all(math.isnan(r["F"]) == (r["status"] != "ok") for r in rows)  # F on exactly the ok rows
    assert {r["global_planner"] + "+" + r["local_planner"] for r in read_table(out / "table8.csv")} == \
        {g + "+" + lo for g, lo in ABLATION.values()}
    assert sorted({r["lam"] for r in read_table(out / "table9.csv")}) == [0, 0.5, 1, 1.5, 2, 2.5, 3, 5, 10, 20]
    text = (out / "summary.md").read_text()
    for heading in ("## Table 5", "## Table 6", "## Table 7", "## Table 8", "## Table 9", "## The paper's claims"):
        assert heading in text
    assert "lambda = 1 minimises F" in text and "the variants ranked by mean turning angle" in text
    assert "--quick" in text  # the summary says it is not the paper's run counts
    for name in ("fig20_F_boxplots.png", "fig21_radar.png", "paths_warehouse.png", "paths_city.png",
                 "fig22_ablation.png", "fig23_lambda.png", "flight_per_planner.png"):
        assert (out / name).exists(), name


def test_a_run_that_raises_is_an_error_row_and_the_rest_go_on(tmp_path, monkeypatch):
    import trajopt.evaluation.runs as runs

    real = runs._search

    def flaky(spec):
        if spec.label == "astar" and spec.run == 1:
            raise RuntimeError("boom")
        return real(spec)

    monkeypatch.setattr(runs, "_search", flaky)
    res = [run_spec(s) for s in specs_for(5, runs=2, rows=("astar",))]
    assert [r["row"]["status"] for r in res] == ["ok", "error"] and "boom" in res[1]["row"]["message"]
    assert res[1]["flight"]["status"] == "error"


def test_an_output_path_that_is_a_file_is_refused_before_any_run(tmp_path):
    f = tmp_path / "taken"
    f.write_text("x")
    with pytest.raises(InputError, match="out"):
        evaluate(tables=(5,), planners=("astar",), runs=1, out=f)


def test_an_earlier_evaluations_files_are_replaced_not_mixed(tmp_path):
    out = tmp_path / "ev"
    out.mkdir()
    (out / "table6.csv").write_text("stale")
    (out / "paths_city.png").write_text("stale")
    (out / "notes.txt").write_text("mine")  # not an evaluation file: left alone
    evaluate(tables=(9,), planners=("lambda=1",), runs=1, workers=1, out=out, figures=False)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "summary.md", "table9.csv"]
    text = (out / "summary.md").read_text()
    assert "--tables 9 --runs 1 --planners lambda=1" in text and "not the paper's counts" in text
    assert "not comparable" in text and "(1 run)" in text
