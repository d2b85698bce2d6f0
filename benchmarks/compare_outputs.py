"""Compare two trajectory files written by ``trajopt solve`` (the output JSON): the samples
t, p, v, a must agree to a tolerance, timings apart. Prints one row per file pair and exits 1
when any differs.

    python benchmarks/compare_outputs.py BEFORE.json AFTER.json [--tol 1e-9]
    python benchmarks/compare_outputs.py BEFORE_DIR AFTER_DIR [--tol 1e-9]   (every *.json in both)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

KEYS = ("t", "p", "v", "a")


def largest_difference(a: dict, b: dict) -> dict:
    """key -> the largest absolute difference of that sample array (inf when the shapes differ)."""
    out = {}
    for k in KEYS:
        x, y = np.asarray(a["samples"][k], float), np.asarray(b["samples"][k], float)
        out[k] = float(np.abs(x - y).max()) if x.shape == y.shape else float("inf")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--tol", type=float, default=1e-9, help="largest allowed absolute difference (default 1e-9)")
    args = ap.parse_args(argv)
    if args.before.is_dir():
        pairs = [(f, args.after / f.name) for f in sorted(args.before.glob("*.json")) if (args.after / f.name).exists()]
    else:
        pairs = [(args.before, args.after)]
    print("| file | samples | " + " | ".join(f"max |d{k}|" for k in KEYS) + " | same |")
    print("|---" * (len(KEYS) + 3) + "|")
    bad = 0
    for fa, fb in pairs:
        a, b = json.loads(fa.read_text()), json.loads(fb.read_text())
        d = largest_difference(a, b)
        same = all(v <= args.tol for v in d.values())
        bad += not same
        print(f"| {fa.name} | {len(a['samples']['t'])} | " + " | ".join(f"{d[k]:.1e}" for k in KEYS)
              + f" | {'yes' if same else 'NO'} |")
    return 1 if bad or not pairs else 0


if __name__ == "__main__":
    sys.exit(main())
