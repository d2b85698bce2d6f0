"""``trajopt solve --batch DIR_OR_GLOB --out OUTDIR``: many task files, nothing lost.

Each task's result goes to ``OUTDIR/<name>.json`` (written atomically: a temporary file renamed
into place, so a result is either whole or absent) and one line per task to
``OUTDIR/batch.jsonl`` (name, exit status, message, planning time), appended with a single
``write`` to a file opened for appending, so lines from two processes never interleave. A bad or
impossible task is a line, never the end of the batch. A rerun skips every task whose result is
already there and whole (resuming after a crash or Ctrl-C) and says how many it skipped. With
``--workers N`` the tasks run in N processes of this machine.
"""

from __future__ import annotations

import glob
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from constraints import InputError

from .exits import EXIT_INFEASIBLE, EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, exit_code
from .files import write_all
from .output import document_text, output_document
from .task import read_task, sample_estimate, solve

__all__ = ["task_files", "run_batch", "LOG_NAME"]

LOG_NAME = "batch.jsonl"


def task_files(pattern: str) -> list[Path]:
    """The task files of a folder (its ``*.json``) or a glob, sorted; InputError when there
    are none or two share a name (their results would overwrite each other)."""
    p = Path(pattern)
    files = sorted(p.glob("*.json")) if p.is_dir() else sorted(Path(f) for f in glob.glob(pattern))
    files = [f for f in files if f.is_file() and f.name != LOG_NAME]
    if not files:
        raise InputError("--batch", f"no task files in {pattern}")
    seen = {}
    for f in files:
        if f.stem in seen:
            raise InputError("--batch", f"{seen[f.stem]} and {f} share the name {f.stem!r}: their results would collide")
        seen[f.stem] = f
    return files


def _done(out: Path) -> bool:
    """A whole, successful result (a file that parses and says so)."""
    try:
        return json.loads(out.read_text()).get("status") == "success"
    except (OSError, ValueError, AttributeError):
        return False


def solve_one(task_path: str, out_path: str, dt: float, time_limit_s) -> dict:
    """One task: its result written (atomically) on success; the log line's fields."""
    t0 = time.perf_counter()
    name = Path(task_path).stem
    try:
        task = read_task(task_path)
        sample_estimate(task, dt)
        sol = solve(task, time_limit_s)
        doc = output_document(sol, task.get("waypoints", []), dt)
        write_all({out_path: document_text(doc).encode()})
        return {"name": name, "exit": EXIT_OK, "message": "", "planning_time_s": sol.planning_time_s,
                "output": str(out_path)}
    except KeyboardInterrupt:
        raise
    except Exception as e:  # a task's failure is its line, never the batch's end
        code = exit_code(e)
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if code == EXIT_INTERNAL:
            msg = f"internal error (a bug in trajopt; please report it with the task file): {type(e).__name__}: {msg}"
        return {"name": name, "exit": code, "message": msg, "planning_time_s": time.perf_counter() - t0, "output": None}


def _append(log: Path, row: dict):
    line = (json.dumps(row, separators=(",", ":")) + "\n").encode()
    fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, line)  # one write on an O_APPEND file: whole lines, whatever else appends
        os.fsync(fd)
    finally:
        os.close(fd)


def run_batch(pattern: str, out_dir: str, dt: float = 0.05, time_limit_s=None, workers: int = 1) -> int:
    """Plan every task of the batch (see the module docstring); the exit status (0 when every
    task planned, 2 or 3 when one could not, by the worst: an internal error 1)."""
    files = task_files(pattern)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} is a file, expected a folder")
    out.mkdir(parents=True, exist_ok=True)
    log = out / LOG_NAME
    todo = [f for f in files if not _done(out / f"{f.stem}.json")]
    skipped = len(files) - len(todo)
    counts = {EXIT_OK: 0, EXIT_INPUT: 0, EXIT_INFEASIBLE: 0, EXIT_INTERNAL: 0}
    jobs = [(str(f), str(out / f"{f.stem}.json"), dt, time_limit_s) for f in todo]
    workers = min(workers, len(jobs), os.cpu_count() or 1)  # more processes than tasks or cores help nothing
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(solve_one, *job) for job in jobs]
            for fut in as_completed(futures):
                row = fut.result()
                _append(log, row)
                counts[row["exit"]] += 1
    else:
        for job in jobs:
            row = solve_one(*job)
            _append(log, row)
            counts[row["exit"]] += 1
    print(f"batch: {len(files)} tasks, {skipped} already done (skipped), {counts[EXIT_OK]} planned, "
          f"{counts[EXIT_INPUT]} bad input, {counts[EXIT_INFEASIBLE]} cannot be done, {counts[EXIT_INTERNAL]} internal "
          f"errors; results in {out}, one line per task in {log}", file=sys.stderr)
    for code in (EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE):
        if counts[code]:
            return code
    return EXIT_OK
