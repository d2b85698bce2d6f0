"""Move sets for the turn-aware planners: the lattice moves, plus gentle climbs under a climb bound.

On a 26-connected lattice every move that changes level climbs at 35.3 deg (1, 1, 1), 45 deg
(1, 0, 1) or 90 deg (0, 0, 1), so a climb-angle bound of 30 deg (Eq. 13) would forbid climbing
altogether. Under a bound gamma_max the level-changing moves are instead the moves
``(dx, dy, +-1)`` whose horizontal offset lies on the Chebyshev ring of radius
``r = ceil(1 / tan(gamma_max))`` cells and whose angle ``atan(1 / hypot(dx, dy))`` is at most
gamma_max (for 30 deg: r = 2, the 16 offsets (2, 0), (2, 1), (2, 2) and their mirror images,
climbing at 26.6, 24.1 and 19.5 deg). In-level moves are the 8 (or 4) lattice moves. A vertical
move is in the set only when gamma_max is 90 deg. With gamma_max >= 45 deg the set is the plain
26-connected lattice restricted to angles <= gamma_max.

Every move carries the cells that must be free for it (relative offsets, the destination
included): without corner cutting, every cell of the move's bounding box (the Moving AI rule,
which for the lattice moves is the usual one); with corner cutting, the destination for lattice
moves and the supercover of the centre-to-centre segment for the longer climbs.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from constraints.errors import InputError

from .line_of_sight import segment_cells_units

__all__ = ["MoveSet", "move_set", "column_edges", "turn_costs", "TURN_KERNELS", "move_free", "steps_free"]


@dataclass(frozen=True)
class MoveSet:
    """offsets (K, 3) int64 cells; cost (K,) float64 cells (Euclidean length); guards (G, 3)
    int64 relative cells that must be free, move m owning rows guard_start[m]:guard_start[m+1];
    lattice: True when every move is a unit lattice move (the octile heuristic is then
    consistent; otherwise the planners use a consistent bound built for the gentle climbs)."""

    offsets: np.ndarray
    cost: np.ndarray
    guards: np.ndarray
    guard_start: np.ndarray
    lattice: bool

    @property
    def directions(self) -> np.ndarray:
        """Unit vectors (K, 3) of the moves."""
        return self.offsets / self.cost[:, None]

    def __len__(self) -> int:
        return len(self.offsets)


def _bbox_cells(d) -> list[tuple[int, int, int]]:
    ranges = [range(min(0, v), max(0, v) + 1) for v in d]
    return [c for c in itertools.product(*ranges) if any(c)]


def _supercover_cells(d) -> list[tuple[int, int, int]]:
    r = max(abs(v) for v in d) + 1
    shape = (2 * r + 1,) * 3
    a = np.full(3, r + 0.5)
    cells = segment_cells_units(shape, a, a + np.asarray(d, float))
    return [tuple(int(v) for v in c - r) for c in cells if any(c - r)]


@lru_cache(maxsize=64)
def move_set(is_2d: bool, corner_cutting: bool = False, level: int | None = None, gamma_max: float | None = None) -> MoveSet:
    """The moves of a 2-D map (nz = 1) or a 3-D grid.

    level: how many axes one lattice move may change (2-D: 1 or 2; 3-D: 1, 2 or 3; default
    all). gamma_max: climb-angle bound in radians (None: no bound, the plain lattice); ignored
    on a 2-D map.
    """
    dims = 2 if is_2d else 3
    level = dims if level is None else int(level)
    moves = []
    for d in itertools.product((-1, 0, 1), repeat=dims):
        if any(d) and sum(1 for v in d if v) <= level:
            moves.append(tuple(d) + (0,) * (3 - dims))
    lattice = True
    if not is_2d and gamma_max is not None:
        if not math.radians(5.0) - 1e-12 <= gamma_max <= math.pi / 2 + 1e-12:
            raise InputError(
                "gamma_max", f"expected a climb bound in [5, 90] deg, got {math.degrees(gamma_max):g} deg "
                "(below 5 deg a climb would need a horizontal run of more than 11 cells per level)"
            )
        flat = [d for d in moves if d[2] == 0]
        tan_g = math.tan(min(gamma_max, math.pi / 2 - 1e-12))
        r = max(1, math.ceil(1.0 / tan_g - 1e-9))
        climbs = []
        for dx, dy in itertools.product(range(-r, r + 1), repeat=2):
            if max(abs(dx), abs(dy)) != r:
                continue
            if math.atan2(1.0, math.hypot(dx, dy)) > gamma_max + 1e-12:
                continue
            if r == 1 and abs(dx) + abs(dy) > level - 1:
                continue  # respect the connectivity on the plain lattice
            climbs += [(dx, dy, 1), (dx, dy, -1)]
        if gamma_max >= math.pi / 2 - 1e-12 and level >= 1:
            climbs += [(0, 0, 1), (0, 0, -1)]
        moves = flat + climbs
        lattice = r == 1
    off = np.array(moves, dtype=np.int64).reshape(-1, 3)
    cost = np.linalg.norm(off, axis=1)
    guards, start = [], [0]
    for d in moves:
        if corner_cutting:
            cells = [d] if max(abs(v) for v in d) == 1 else _supercover_cells(d)
        else:
            cells = _bbox_cells(d)
        cells = sorted(set(cells) - {d}) + [d]  # destination last
        guards += cells
        start.append(len(guards))
    arrays = [off, cost, np.array(guards, np.int64).reshape(-1, 3), np.array(start, np.int64)]
    for a in arrays:
        a.setflags(write=False)  # shared through the cache
    return MoveSet(*arrays, lattice)


@lru_cache(maxsize=64)
def _column_edges(moves_key) -> tuple[np.ndarray, np.ndarray]:
    off, cost, guards, gstart = (np.frombuffer(b, dt).reshape(shape) for b, dt, shape in moves_key)
    unit = {}  # the in-plane unit steps of the moves, at their least cost
    for m in range(len(off)):
        o = (int(off[m, 0]), int(off[m, 1]))
        if max(abs(o[0]), abs(o[1])) == 1 and off[m, 2] == 0:
            unit[o] = min(unit.get(o, math.inf), float(cost[m]))
    edges = dict(unit)
    for m in range(len(off)):
        o = (int(off[m, 0]), int(off[m, 1]))
        if o == (0, 0) or o in unit and off[m, 2] == 0:
            continue
        # the cheapest way over unit steps through the columns the move's cells lie in (which
        # it needs free, on its own levels): if no dearer than the move, the move adds no edge
        cols = {(int(g[0]), int(g[1])) for g in guards[gstart[m]:gstart[m + 1]]} | {(0, 0)}
        best, todo = {(0, 0): 0.0}, [(0.0, (0, 0))]
        while todo:
            d, c = heapq.heappop(todo)
            if d > best.get(c, math.inf):
                continue
            for (dx, dy), w in unit.items():
                n = (c[0] + dx, c[1] + dy)
                if n in cols and d + w < best.get(n, math.inf):
                    best[n] = d + w
                    heapq.heappush(todo, (d + w, n))
        if best.get(o, math.inf) > cost[m] - 1e-12:  # kept unless the unit steps are clearly no dearer
            edges[o] = min(edges.get(o, math.inf), float(cost[m]))
    out_off = np.array(sorted(edges), np.int64).reshape(-1, 2)
    out_w = np.array([edges[tuple(o)] for o in out_off.tolist()], np.float64)
    for a in (out_off, out_w):
        a.setflags(write=False)
    return out_off, out_w


def column_edges(moves: MoveSet) -> tuple[np.ndarray, np.ndarray]:
    """The moves projected onto the map's columns (x, y): offsets (E, 2) int64 and costs (E,)
    cells, such that every move from a cell to another costs at least the shortest way between
    their columns over these edges, through columns free at some level the move uses. Each
    in-plane unit step is an edge at its least cost; any other move is an edge (at its cost)
    unless unit steps through the columns its cells lie in reach its offset as cheaply (a climb
    (2, 1, 1) of sqrt 6 over the unit steps (1, 0) and (1, 1), 2.41, through cells it needs
    free). The shortest way to the goal's column over them is a consistent heuristic for the
    turn-penalty search (:func:`search.improved_astar.turn_astar_cells`)."""
    key = tuple((a.tobytes(), a.dtype.str, a.shape) for a in (moves.offsets, moves.cost, moves.guards, moves.guard_start))
    return _column_edges(key)


def _cosine(theta):
    """Eq. 22: 1 - cos(theta)."""
    return 1.0 - np.cos(theta)


def _step(theta):
    """Eq. 10: 0 for a straight continuation, 0.5 up to 60 deg, 1 beyond."""
    return np.where(theta <= 1e-9, 0.0, np.where(theta <= math.radians(60) + 1e-9, 0.5, 1.0))


TURN_KERNELS = {"cosine": _cosine, "step": _step}


def turn_costs(moves: MoveSet, lam: float, k: float, kernel: str = "cosine") -> np.ndarray:
    """lambda * C_turn between consecutive moves (Eq. 21-22 or Eq. 10), in cell lengths.

    Returns (K + 1, K) float64: entry [a, b] is the penalty for move b after move a; row K is
    the start, which has no incoming direction and costs nothing.
    """
    if kernel not in TURN_KERNELS:
        raise InputError("turn_kernel", f"unknown {kernel!r} (valid: {', '.join(TURN_KERNELS)})")
    u = np.ascontiguousarray(moves.directions, np.float64)
    # the same table for every search with these moves and weights (0.1 ms a search to make)
    return _turn_table(u.tobytes(), len(u), lam, k, kernel).copy()


@lru_cache(maxsize=64)
def _turn_table(directions: bytes, n: int, lam, k, kernel: str) -> np.ndarray:
    u = np.frombuffer(directions).reshape(n, -1)
    cosang = np.clip(u @ u.T, -1.0, 1.0)
    theta = np.arccos(cosang)
    theta[np.isclose(cosang, 1.0, rtol=0, atol=1e-12)] = 0.0
    table = np.zeros((len(u) + 1, len(u)))
    table[:-1] = lam * k * TURN_KERNELS[kernel](theta)
    table.setflags(write=False)
    return table


def reversible(moves: MoveSet, turn: np.ndarray) -> bool:
    """Whether every path's reverse is a path of the same cost under these moves and turn
    penalties (K + 1, K) (:func:`turn_costs`): each move's opposite is a move of the same cost
    needing the same cells (move m from c and its opposite from c + offsets[m]), the penalty of
    b after a is that of a's opposite after b's, and the start's row costs nothing (nor does
    the goal). Then a least-cost path reversed is a least-cost path of the opposite query."""
    turn = np.ascontiguousarray(turn, float)
    # the same answer for every search with these moves and table (0.12 ms a search to work out)
    return _reversible_of(_moves_key(moves), turn.tobytes(), turn.shape)


@lru_cache(maxsize=64)
def _reversible_of(moves_key, turn: bytes, shape: tuple) -> bool:
    opposite = _opposites_of(moves_key)
    if opposite is None:
        return False
    turn = np.frombuffer(turn).reshape(shape)
    K = len(opposite)
    if turn.shape != (K + 1, K) or turn[K].any():
        return False
    return bool(np.array_equal(turn[:K], turn[:K][np.ix_(opposite, opposite)].T))


def _opposites(moves: MoveSet):
    """(K,) each move's opposite (offset negated, the same cost and the same cells), or None."""
    return _opposites_of(_moves_key(moves))


def _moves_key(moves: MoveSet) -> tuple:
    """A move set's arrays as a hashable key (the caches' by content)."""
    return tuple((a.tobytes(), a.dtype.str, a.shape) for a in (moves.offsets, moves.cost, moves.guards, moves.guard_start))


@lru_cache(maxsize=64)
def _opposites_of(moves_key):
    off, cost, guards, gstart = (np.frombuffer(b, dt).reshape(shape) for b, dt, shape in moves_key)
    index = {tuple(o): m for m, o in enumerate(off.tolist())}
    out = np.empty(len(off), np.int64)
    for m, o in enumerate(off.tolist()):
        r = index.get(tuple(-v for v in o))
        if r is None or cost[r] != cost[m]:
            return None
        # the cells each needs free besides its two ends (which lie on the path, so are free)
        ends = {(0, 0, 0), tuple(o)}
        cells = {tuple(g) for g in guards[gstart[m]:gstart[m + 1]].tolist()} - ends
        back = {tuple(v + w for v, w in zip(o, g)) for g in guards[gstart[r]:gstart[r + 1]].tolist()} - ends
        if cells != back:
            return None
        out[m] = r
    out.setflags(write=False)
    return out


@njit(cache=True, inline="always")
def move_free(occ, i, j, k, m, guards, gstart):
    """Move m from cell (i, j, k) is legal: every cell it needs (guards of m) is inside and free."""
    nx, ny, nz = occ.shape
    for q in range(gstart[m], gstart[m + 1]):
        a = i + guards[q, 0]
        b = j + guards[q, 1]
        c = k + guards[q, 2]
        if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz or occ[a, b, c]:
            return False
    return True


@njit(cache=True, inline="always")
def steps_free(occ, i, j, k, m, d, off, guards, gstart):
    """d repetitions of move m from (i, j, k), each with its own free-cell rule. For a lattice
    move this is exactly the segment's closed-cube supercover; for a gentle climb it is a
    superset of it (the conservative side)."""
    for r in range(d):
        if not move_free(occ, i + r * off[m, 0], j + r * off[m, 1], k + r * off[m, 2], m, guards, gstart):
            return False
    return True
