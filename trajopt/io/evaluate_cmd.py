"""``trajopt evaluate [--tables 5,6,7,8,9] [--runs N] [--quick] [--scheduler ADDRESS]
[--workers N] [--planners A,B] [--out DIR] [--no-figures]``: the paper's evaluation (see
:mod:`trajopt.evaluation`), with a progress bar on standard error. ``python -m
trajopt.evaluate`` takes the same arguments."""

from __future__ import annotations

import argparse
import sys

from constraints import InputError

from ..evaluation import ALL_TABLES, DEFAULT_OUT, evaluate
from .exits import EXIT_INPUT, Parser, parse

__all__ = ["add_arguments", "run"]


def _tables(text: str):
    try:
        return tuple(int(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected table numbers such as 5,6,7, got {text!r}") from None


def add_arguments(ap: argparse.ArgumentParser):
    ap.add_argument("--tables", type=_tables, default=ALL_TABLES, help="tables to run, e.g. 5,6 (default: 5,6,7,8,9)")
    ap.add_argument("--runs", type=int, default=None, help="runs per row (default the paper's: 10, 15 for Table 9)")
    ap.add_argument("--quick", action="store_true", help="2 runs per row and small budgets: a first look, and CI's")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="a Dask scheduler to run on, e.g. tcp://host:8786 (default: a LocalCluster on this machine)")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster processes (default: one per core)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help=f"output directory (default {DEFAULT_OUT})")
    ap.add_argument("--planners", type=lambda t: tuple(x.strip() for x in t.split(",") if x.strip()), default=None,
                    help="only these rows, e.g. astar,hybrid (planner names, ablation variants, lambda=1)")
    ap.add_argument("--no-figures", dest="figures", action="store_false", help="skip the figures")


class _Progress:
    """A tqdm bar on standard error (a plain count where tqdm is missing)."""

    def __init__(self):
        self.bar = None
        self.done = 0

    def start(self, n):
        try:
            from tqdm import tqdm
        except ImportError:
            tqdm = None
        self.n = n
        if tqdm is not None:
            self.bar = tqdm(total=n, unit="run", file=sys.stderr, desc="evaluation", leave=False)

    def step(self, result):
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.done % 20 == 0 or self.done == self.n:
            print(f"evaluation: {self.done}/{self.n} runs", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run(args) -> int:

    progress = _Progress()
    try:
        result = evaluate(args.tables, args.runs, args.quick, args.scheduler, args.workers, args.out, args.figures,
                          on_result=progress.step, on_start=progress.start, planners=args.planners)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:  # the scheduler cannot be reached, the output cannot be written
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT
    finally:
        progress.close()
    ok = sum(s.ok for tr in result.tables.values() for s in tr.stats)
    total = sum(s.runs for tr in result.tables.values() for s in tr.stats)
    print(f"{result.out / 'summary.md'}: tables {', '.join(map(str, result.tables))}, {ok} of {total} runs ok, "
          f"{result.elapsed_s:.0f} s on {result.where}")
    return 0


def main(argv=None) -> int:
    ap = Parser(prog="python -m trajopt.evaluate", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    args, code = parse(ap, argv)
    return code if args is None else run(args)
