"""Render figures into results/: ``python -m trajopt.render worlds --out results/worlds``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

COMMAND = "python -m trajopt.render worlds --out {out}"


def render_worlds(out: Path, seed: int = 0) -> list[Path]:
    from . import plotting, worlds

    written = []
    for make in (worlds.warehouse, lambda: worlds.city(seed), lambda: worlds.delivery(seed)):
        written += plotting.world_figures(make(), out)
    readme = out / "README.md"
    lines = [
        "# World figures",
        "",
        f"Made by `{COMMAND.format(out=out)}` (also `make run`); city seed {seed}.",
        "The paper's Figures 1 (warehouse) and 2 (city) are the models these reproduce;",
        "the choices the paper leaves open (shelf footprint, walls, exit bay, building sizes",
        "and heights) are listed in `trajopt/worlds.py`.",
        "",
    ] + [f"- `{p.name}`" for p in written]
    readme.write_text("\n".join(lines) + "\n")
    return written + [readme]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trajopt.render", description=__doc__)
    parser.add_argument("what", choices=["worlds"], help="which figures to render")
    parser.add_argument("--out", type=Path, default=Path("results/worlds"), help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="city seed")
    args = parser.parse_args(argv)
    try:
        written = render_worlds(args.out, args.seed)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
