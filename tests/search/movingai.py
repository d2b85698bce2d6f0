"""Readers for the Moving AI benchmark files (formats in the benchmark folder's SOURCES.md)."""

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MOVINGAI = Path(os.environ.get("TRAJOPT_MOVINGAI", ROOT.parent / "shared" / "benchmarks" / "movingai"))

needs_movingai = pytest.mark.skipif(
    not MOVINGAI.is_dir(), reason=f"Moving AI benchmarks not found at {MOVINGAI} (set TRAJOPT_MOVINGAI)"
)


def read_map(path) -> np.ndarray:
    """Occupancy (W, H) bool, indexed [x, y] with x the column and y the row."""
    lines = Path(path).read_text().splitlines()
    h = int(lines[1].split()[1])
    w = int(lines[2].split()[1])
    rows = lines[4 : 4 + h]
    chars = np.array([list(r[:w]) for r in rows])
    passable = np.isin(chars, [".", "G", "S"])
    return ~passable.T


def read_scen(path) -> list[tuple[tuple[int, int], tuple[int, int], float]]:
    out = []
    for line in Path(path).read_text().splitlines()[1:]:
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) < 9:
            continue
        out.append(((int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
    return out


def read_3dmap(path) -> np.ndarray:
    lines = Path(path).read_text().splitlines()
    X, Y, Z = (int(v) for v in lines[0].split()[1:4])
    occ = np.zeros((X, Y, Z), bool)
    vox = np.array([l.split() for l in lines[1:] if l.strip()], dtype=np.int64)
    occ[vox[:, 0], vox[:, 1], vox[:, 2]] = True
    return occ


def read_3dscen(path):
    out = []
    for line in Path(path).read_text().splitlines()[2:]:
        f = line.split()
        if len(f) >= 7:
            out.append((tuple(int(v) for v in f[0:3]), tuple(int(v) for v in f[3:6]), float(f[6])))
    return out
