"""``trajopt solve --batch DIR_OR_GLOB --out OUTDIR``: many task files, nothing lost.

Each task's result goes to ``OUTDIR/<name>.json`` (written atomically: a temporary file renamed
into place, so a result is either whole or absent) and one line per task to
``OUTDIR/batch.jsonl`` (name, exit status, message, planning time), appended with a single
``write`` to a file opened for appending, so lines from two processes never interleave. A bad or
impossible task is a line, never the end of the batch; so is an entry of the folder or glob
that is not a task file (a folder, a dangling link). A rerun skips every task whose result is
already there, whole and made from the same task (its ``batch.fingerprint``: the task file's
bytes, the map files it reads and the sample step), resuming after a crash or Ctrl-C, and says
how many it skipped; a task changed since its result is planned again.

Where the tasks run is one of :data:`EXECUTORS`, each the same function of (jobs, workers,
scheduler) yielding (log row, result text) as tasks finish: ``local`` (this process), ``processes``
(``--workers N`` processes of this machine), ``dask`` (``--scheduler ADDRESS``: the tasks on a
Dask cluster, as the evaluation's runs). The workers return the results; this process alone
writes them, so a cluster needs no shared folder.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from constraints import InputError, TimeLimitError

from ..evaluation.execute import cluster_client
from ..maps import map_files
from .exits import EXIT_INFEASIBLE, EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, exit_code
from .files import write_all
from .output import document_text, output_document
from .signals import alarm, held
from .task import is_map, read_task, sample_estimate, solve

__all__ = ["task_files", "run_batch", "fingerprint", "solve_one", "EXECUTORS", "LOG_NAME"]

LOG_NAME = "batch.jsonl"


def task_files(pattern: str) -> list[Path]:
    """The entries of a folder (its ``*.json``) or a glob, sorted, the batch log excepted
    (an entry that is not a readable file gets its log line as bad input); InputError when
    there are none or two share a name (their results would overwrite each other)."""
    p = Path(pattern)
    files = sorted(p.glob("*.json")) if p.is_dir() else sorted(Path(f) for f in glob.glob(pattern))
    files = [f for f in files if f.name != LOG_NAME]
    if not files:
        raise InputError("--batch", f"no task files in {pattern}")
    seen = {}
    for f in files:
        if f.stem in seen:
            raise InputError("--batch", f"{seen[f.stem]} and {f} share the name {f.stem!r}: their results would collide")
        seen[f.stem] = f
    return files


def fingerprint(task_path, dt: float) -> str | None:
    """What a result was made from: SHA-256 of the task file's bytes, of every map file it
    reads and of the sample step; None when the task file cannot be read."""
    h = hashlib.sha256()
    try:
        h.update(Path(task_path).read_bytes())
    except OSError:
        return None
    h.update(f"\0dt={float(dt)!r}".encode())
    try:
        task = read_task(str(task_path))
    except InputError:  # a bad task has no map to read; its bytes say it all
        return h.hexdigest()
    world = task.get("world") if isinstance(task, dict) else None
    if is_map(world):
        for f in map_files(world):
            h.update(f"\0{f}\0".encode())
            try:
                h.update(Path(f).read_bytes())
            except OSError:
                h.update(b"\0missing")
    return h.hexdigest()


def _done(out: Path, print_: str | None) -> str:
    """"done" (a whole, successful result of this very task), "changed" (a result of another
    version of it) or "" (none)."""
    try:
        doc = json.loads(out.read_text())
        ok = doc.get("status") == "success"
    except (OSError, ValueError, AttributeError):
        return ""
    if not ok:
        return ""
    made = doc.get("batch")
    return "done" if print_ is not None and isinstance(made, dict) and made.get("fingerprint") == print_ else "changed"


def solve_one(task_path: str, dt: float, time_limit_s, print_: str | None) -> tuple[dict, str | None]:
    """One task: (its log line's fields, the result's text on success, else None)."""
    t0 = time.perf_counter()
    name = Path(task_path).stem
    try:
        task = read_task(task_path)
        sample_estimate(task, dt)
        limit = min([v for v in (task.get("time_limit_s"), time_limit_s) if v is not None], default=None)
        with alarm(limit):  # the backstop of the command line, in this worker's main thread
            sol = solve(task, limit)
        doc = output_document(sol, task.get("waypoints", []), dt)
        doc["batch"] = {"task": str(task_path), "fingerprint": print_}
        return ({"name": name, "exit": EXIT_OK, "message": "", "planning_time_s": sol.planning_time_s},
                document_text(doc))
    except KeyboardInterrupt:
        raise
    except Exception as e:  # a task's failure is its line, never the batch's end
        return _failed(name, e, time.perf_counter() - t0), None


def _failed(name: str, e: BaseException, spent: float) -> dict:
    if isinstance(e, SystemError) and isinstance(e.__context__, TimeLimitError):
        e = e.__context__  # the timer fired inside a compiled kernel, which reports it so
    code = exit_code(e)
    msg = str(e).splitlines()[0] if str(e) else type(e).__name__
    if code == EXIT_INTERNAL:
        msg = f"internal error (a bug in trajopt; please report it with the task file): {type(e).__name__}: {msg}"
    return {"name": name, "exit": code, "message": msg, "planning_time_s": spent}


def _run_local(jobs, workers, scheduler):
    for job in jobs:
        yield solve_one(*job)


def _run_processes(jobs, workers, scheduler):
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(solve_one, *job): job for job in jobs}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as e:  # noqa: BLE001  (a worker process died: that task's line)
                yield _failed(Path(futures[fut][0]).stem, e, 0.0), None


def _run_dask(jobs, workers, scheduler):
    from dask.distributed import as_completed as dask_completed  # heavy: only for a cluster

    try:
        with cluster_client(scheduler, workers) as (client, _):
            futures = {client.submit(solve_one, *job, pure=False): job for job in jobs}
            for fut in dask_completed(list(futures)):
                try:
                    yield fut.result()
                except Exception as e:  # noqa: BLE001  (a worker lost: that task's line)
                    yield _failed(Path(futures[fut][0]).stem, e, 0.0), None
                fut.release()
    except InputError as e:  # the cluster's own errors name its option: here that is --scheduler
        if e.path[:1] != ("scheduler",):
            raise
        raise e.at("--scheduler") from None


#: where a batch's tasks run: name -> function(jobs, workers, scheduler) yielding (row, text)
EXECUTORS = {"local": _run_local, "processes": _run_processes, "dask": _run_dask}


def _check_no_input_replaced(files, out: Path):
    """InputError before any work when a result (OUTDIR/<name>.json) or the log would replace
    a task file or a map file a task reads (--out the tasks' own folder, say)."""
    targets = {(out / f"{f.stem}.json").resolve(): f"the result of {f.name}" for f in files}
    targets[(out / LOG_NAME).resolve()] = "the log"
    for f in files:
        inputs = [f]
        try:
            world = read_task(str(f)).get("world")
            inputs += [Path(m) for m in map_files(world)] if is_map(world) else []
        except (InputError, AttributeError):
            pass  # a bad task: its own line says why
        for path in inputs:
            what = targets.get(path.resolve())
            if what is not None:
                raise InputError("--out", f"{out}: {what} would replace {path} (a task or map file); give another folder")


def _append(log: Path, row: dict):
    line = (json.dumps(row, separators=(",", ":")) + "\n").encode()
    fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, line)  # one write on an O_APPEND file: whole lines, whatever else appends
        os.fsync(fd)
    finally:
        os.close(fd)


def run_batch(pattern: str, out_dir: str, dt: float = 0.05, time_limit_s=None, workers: int = 1,
              scheduler: str | None = None) -> int:
    """Plan every task of the batch (see the module docstring); the exit status (0 when every
    task planned, 2 or 3 when one could not, by the worst: an internal error 1). scheduler: a
    Dask scheduler's address (the tasks then run on that cluster)."""
    files = task_files(pattern)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} is a file, expected a folder")
    out.mkdir(parents=True, exist_ok=True)
    log = out / LOG_NAME
    _check_no_input_replaced(files, out)
    prints = {f: fingerprint(f, dt) for f in files}
    state = {f: _done(out / f"{f.stem}.json", prints[f]) for f in files}
    todo = [f for f in files if state[f] != "done"]
    skipped, changed = len(files) - len(todo), sum(state[f] == "changed" for f in files)
    counts = {EXIT_OK: 0, EXIT_INPUT: 0, EXIT_INFEASIBLE: 0, EXIT_INTERNAL: 0}
    jobs = [(str(f), dt, time_limit_s, prints[f]) for f in todo]
    if scheduler:
        kind = "dask"
    else:
        workers = min(workers, len(jobs), os.cpu_count() or 1)  # more processes than tasks or cores help nothing
        kind = "processes" if workers > 1 else "local"
    for row, text in EXECUTORS[kind](jobs, workers, scheduler):
        target = out / f"{row['name']}.json"
        row["output"] = str(target) if text is not None else None
        with held():  # a task's result and its line together: a rerun skips what the log lists
            if text is not None:
                write_all({str(target): text.encode()})
            _append(log, row)
        counts[row["exit"]] += 1
    print(f"batch: {len(files)} tasks, {skipped} already done (skipped), {changed} changed since their result "
          f"(planned again), {counts[EXIT_OK]} planned, {counts[EXIT_INPUT]} bad input, {counts[EXIT_INFEASIBLE]} "
          f"cannot be done, {counts[EXIT_INTERNAL]} internal errors; results in {out}, one line per task in {log}",
          file=sys.stderr)
    for code in (EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE):
        if counts[code]:
            return code
    return EXIT_OK
