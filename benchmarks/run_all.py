"""Run every benchmark script and write their tables into one markdown file (``make bench``
writes ``docs/benchmarks.md``). Measurements, not tests: figures vary by about 10 % run to
run on a shared machine.

    python benchmarks/run_all.py [--out docs/benchmarks.md] [--quick]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: (script, what it measures, arguments)
SCRIPTS = [
    ("search.py", "Search speed and memory against pyastar2d and scipy (the `bench` extra)", []),
    ("warehouse_paths.py", "The warehouse (paper Table 5) beside ours", []),
    ("trajectory.py", "Every trajectory stage, the QP per backend, the examples end to end", []),
    ("flights_thread.py", "The mission's flights on a thread beside the search, and in line", []),
    ("ompl_motion_check.py", "How the sampling planners check a motion", []),
    ("planners.py", "The paper's nine planners on its two scenarios (Tables 5 and 6)", []),
]


def _table(stdout: str) -> str:
    """A script's output from its own header line on (solver banners before it are dropped)."""
    lines = stdout.strip().splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("`python benchmarks/")), 0)
    return "\n".join(lines[start:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=HERE.parent / "docs" / "benchmarks.md")
    ap.add_argument("--quick", action="store_true", help="fewer repeats (trajectory.py)")
    args = ap.parse_args(argv)
    parts = ["# Benchmarks", "",
             "Written by `make bench` (`python benchmarks/run_all.py`), which runs each script below; each",
             "table says the command that printed it and the machine. Measurements, not tests: figures vary",
             "by about 10 % run to run on a shared machine. Targets are in each table's last column.", ""]
    failed = 0
    for script, title, extra in SCRIPTS:
        cmd = [sys.executable, str(HERE / script), *extra, *(["--quick"] if args.quick and script == "trajectory.py" else [])]
        print(f"running {script} ...", file=sys.stderr, flush=True)
        run = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE.parent)
        parts += [f"## {title}", ""]
        if run.returncode:
            failed += 1
            parts += [f"`{script}` failed (exit {run.returncode}):", "", "```", run.stderr.strip()[-2000:], "```", ""]
        else:
            parts += [_table(run.stdout), ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(parts) + "\n")
    print(args.out)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
