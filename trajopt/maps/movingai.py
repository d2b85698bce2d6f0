"""Moving AI benchmark maps (https://movingai.com/benchmarks/formats.html): 2-D grid maps
(``.map``), 3-D voxel maps (``.3dmap``) and their scenario files (``.scen``, ``.3dscen``).

A ``.map`` is a header (``type``, ``height H``, ``width W``, ``map``) and H rows of W characters:
``.``, ``G`` and ``S`` are passable, everything else (``@``, ``O``, ``T``, ``W``) is not. Cell
(x, y) is the x-th character of row y, and it becomes our cell (x, y): world point
((x + 0.5) r, (y + 0.5) r) for resolution r, so a scenario's coordinates need no flip (the
map's y axis points down the file, ours up the world: the map is mirrored, distances are not).
A ``.3dmap`` is ``voxel X Y Z`` and one line ``x y z`` per occupied voxel.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from constraints import InputError
from constraints.budget import check_memory

from search.grid import BYTES_PER_CELL

from .raster import MAX_MAP_CELLS, world_from_cells
from .source import as_path, read_text

__all__ = ["read_movingai", "read_scenarios", "Query", "PASSABLE"]

PASSABLE = ".GS"


@dataclass(frozen=True)
class Query:
    """One scenario line: start and goal cells (x, y[, z]) and the published optimal length
    (in cells: multiply by the resolution for metres)."""

    start: tuple
    goal: tuple
    optimal: float

    def points(self, resolution: float = 1.0, z: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The start and goal as world points (3,) m (cell centres; z for a 2-D map)."""
        def centre(c):
            c = list(c) + [None] * (3 - len(c))
            xyz = [(v + 0.5) * resolution if v is not None else (0.5 * resolution if z is None else z) for v in c]
            return np.array(xyz, float)

        return centre(self.start), centre(self.goal)


def _map_cells(path: Path, text: str) -> np.ndarray:
    lines = text.splitlines()
    header = {}
    k = 0
    while k < len(lines) and lines[k].strip() != "map":
        parts = lines[k].split()
        if len(parts) == 2:
            header[parts[0]] = parts[1]
        k += 1
    if k == len(lines):
        raise InputError(str(path), "not a Moving AI map: no 'map' line after the header")
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InputError(str(path), "the header needs 'height H' and 'width W' (whole numbers)") from None
    if h < 1 or w < 1 or h * w > MAX_MAP_CELLS:
        raise InputError(str(path), f"a {w} x {h} map is empty or too large (at most {MAX_MAP_CELLS:.3g} cells)")
    rows = lines[k + 1:k + 1 + h]
    if len(rows) < h or any(len(r) < w for r in rows):
        short = next((i for i, r in enumerate(rows) if len(r) < w), len(rows))
        raise InputError(str(path), f"truncated: row {short} of {h} is missing or shorter than the width {w}")
    chars = np.frombuffer("".join(r[:w] for r in rows).encode("latin-1"), dtype=np.uint8).reshape(h, w)
    free = np.isin(chars, np.frombuffer(PASSABLE.encode(), dtype=np.uint8))
    return (~free).T[:, :, None]  # (x, y, 1)


#: what parsing a voxel list holds per byte of its text: the int64 numbers (at most 4 bytes a
#: byte: "0 0 0" is 6 bytes for 3 numbers) and the text itself
VOXEL_BYTES_PER_BYTE = 6
_NOT_VOXELS, _DIGIT = re.compile(r"[^0-9 \t\r\n]"), re.compile(r"[0-9]")


def _voxel_cells(path: Path, text: str) -> np.ndarray:
    first, _, body = text.partition("\n")  # the head line; the body is left to numpy
    head = first.split()
    if len(head) != 4 or head[0] != "voxel":
        raise InputError(str(path), "not a Moving AI voxel map: the first line must be 'voxel X Y Z'")
    try:
        dims = tuple(int(v) for v in head[1:])
    except ValueError:
        raise InputError(str(path), "the first line must be 'voxel X Y Z' with whole numbers") from None
    if min(dims) < 1 or np.prod(dims, dtype=float) > MAX_MAP_CELLS:
        raise InputError(str(path), f"a {dims} voxel map is empty or too large (at most {MAX_MAP_CELLS:.3g} cells)")
    # parsed by numpy, 8 bytes a number (a list of Python strings took 30 bytes a byte of file)
    check_memory(VOXEL_BYTES_PER_BYTE * len(body) + float(np.prod(dims, dtype=float)) * (2 + BYTES_PER_CELL),
                 f"reading {path.name}", str(path))
    if _NOT_VOXELS.search(body):
        raise InputError(str(path), "each voxel line must be three whole numbers 'x y z'")
    vox = np.fromstring(body, dtype=np.int64, sep=" ") if _DIGIT.search(body) else np.zeros(0, np.int64)
    if len(vox) % 3:
        raise InputError(str(path), "each voxel line must be three whole numbers 'x y z'")
    vox = vox.reshape(-1, 3)
    if len(vox) and ((vox < 0).any() or (vox >= np.array(dims)).any()):
        i = int(np.flatnonzero(((vox < 0) | (vox >= np.array(dims))).any(axis=1))[0])
        raise InputError(str(path), f"voxel {vox[i].tolist()} (line {i + 2}) lies outside {list(dims)}")
    occ = np.zeros(dims, bool)
    occ[vox[:, 0], vox[:, 1], vox[:, 2]] = True
    return occ


def read_movingai(path, resolution: float = 1.0, height: float | None = None, name: str | None = None):
    """The :class:`~trajopt.worlds.World` of a ``.map`` (2-D, extruded to ``height`` m when
    given, else one layer) or ``.3dmap`` (voxels) file; InputError naming the file otherwise."""
    path = as_path(path)
    text = read_text(path)
    if path.suffix == ".3dmap" or text.startswith("voxel"):
        occ, height = _voxel_cells(path, text), None
    else:
        occ = _map_cells(path, text)
    return world_from_cells(occ, resolution, (0.0, 0.0, 0.0), name or path.stem, str(path), height)


def read_scenarios(path) -> list[Query]:
    """The queries of a ``.scen`` (2-D: bucket, map, width, height, sx, sy, gx, gy, optimal) or
    ``.3dscen`` (sx sy sz gx gy gz optimal ratio) file."""
    path = as_path(path)
    out = []
    for n, line in enumerate(read_text(path).splitlines()):
        f = line.split()
        if not f or f[0] == "version" or (n == 1 and path.suffix == ".3dscen"):
            continue
        try:
            if path.suffix == ".3dscen":
                out.append(Query(tuple(int(v) for v in f[0:3]), tuple(int(v) for v in f[3:6]), float(f[6])))
            else:
                out.append(Query((int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
        except (IndexError, ValueError):
            raise InputError(str(path), f"line {n + 1} is not a scenario line") from None
    return out
