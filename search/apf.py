"""Artificial potential fields on the grid, numba: the classic field and the enhanced one (4.2).

Both move a point through continuous space in *cell units* (cell (i, j, k) is the unit cube at
(i, j, k)); every step is accepted only if its end lies in a free cell and the step has grid
line of sight, so the polyline they return is collision-free on the grid by construction.
Altitude band and climb bound (3-D) are hard filters on every step (section 3.2): a step that
leaves the band or climbs too steeply is not taken.

Classic (``apf``): attraction ``xi`` towards the goal (conic: unit direction), repulsion
``eta (1/d - 1/d0) / d^2`` from the nearest obstacle within the influence distance d0; fixed
step. It stops, honestly, when it makes no progress for ``patience`` steps (a local minimum),
when no step is free, or when it runs out of iterations.

Enhanced (``enhanced_apf``):

- memory (Eq. 27): visited cells remember a learned potential, raised on each visit to what the
  best way on costs (an LRTA*-style update), so explored ground pushes the vehicle away and a
  shallow minimum fills instead of holding it. The paper sums ``alpha_i / d_i^2`` over
  remembered points and calls it an attraction that guides *away* from explored regions; only a
  push does that, and a fixed sum does not fill a minimum, so ours is the learned form;
- virtual target (Eq. 28): on a local minimum, a temporary target replaces the goal: the
  farthest visible point of the shortest grid route from the stall point to ground at least one
  cell closer to the goal (found breadth-first), so the attraction leads out of the trap along
  a feasible direction, as the paper's Figure 9 sketches; the goal takes over at the route's end;
- density-adaptive repulsion (Eq. 29-30): the influence distance is ``D_base (1 + rho)``, rho
  the local obstacle density around the point;
- multi-direction exploration: at each step the force direction and the eight compass
  directions are scored by the potential they lead to plus a turn penalty, and the best free
  one is taken;
- random jump: when a virtual target does not help (stalled again while following one), a
  seeded random jump of 1-3 cells;
- adaptive step: ``0.8 clearance / D`` clipped to [0.1, 0.8] cells.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numpy as np
from numba import njit

from .field import (
    advance_on_route, cell_index, classic_step, clearance, compass, escape_route, explore, force, norm3,
    random_jump, remember_and_move, step_ok,
)
from .moves import move_set
from .transforms import box_mean, feature_transform

__all__ = ["apf_path", "FieldProblem"]

SUCCESS, STALLED, BLOCKED, MAX_ITER = 0, 1, 2, 3
STATUS = {SUCCESS: "success", STALLED: "stalled in a local minimum", BLOCKED: "no free step", MAX_ITER: "out of iterations"}


class FieldProblem(NamedTuple):
    """Everything the field kernel reads, in cell units (one argument instead of two dozen).

    occ (nx, ny, nz) bool; near (3, nx, ny, nz) the nearest obstacle cell of each cell;
    has_obst: any obstacle at all; rho (nx, ny, nz) local density (Eq. 29) or (1, 1, 1);
    start (3,); targets (W + 1, 3), the via points then the goal; switch_r: hand-over radius;
    enhanced: the enhanced field of 4.2; xi, eta: attraction and repulsion gains; d_base: the
    influence distance D_base; step0: the classic step; patience: steps without progress
    that make a local minimum; max_iter; memory_weight (Eq. 27); w_turn: the exploration's
    turn penalty; seed; z_lo, z_hi: the altitude band; tan_g: tan of the climb bound (-1: none);
    off, guards, gstart: the lattice of the escape-route search (:class:`search.moves.MoveSet`).
    """

    occ: np.ndarray
    near: np.ndarray
    has_obst: bool
    rho: np.ndarray
    start: np.ndarray
    targets: np.ndarray
    switch_r: float
    enhanced: bool
    xi: float
    eta: float
    d_base: float
    step0: float
    patience: int
    max_iter: int
    memory_weight: float
    w_turn: float
    seed: int
    z_lo: float
    z_hi: float
    tan_g: float
    off: np.ndarray
    guards: np.ndarray
    gstart: np.ndarray


@njit(cache=True, nogil=True)
def _apf(pb, memory):
    """The field from the problem's start through its targets: (points (n, 3) in cells, status,
    iterations, virtual targets used, random jumps). memory: (nx ny nz,) zeros for the enhanced
    field's learned potential of visited cells (or (1,)), zeros again on return: the cells it
    touched are reset, so one buffer serves every call (a fresh one per call was most of a
    corner's kernel time on the mission)."""
    touched = np.empty(pb.max_iter + 1, np.int64)
    count = np.zeros(1, np.int64)
    out = _apf_run(pb, memory, touched, count)
    for k in range(count[0]):
        memory[touched[k]] = 0.0
    return out


@njit(cache=True, nogil=True)
def _apf_run(pb, memory, touched, count):
    (occ, near, has_obst, rho, start, targets, switch_r, enhanced, xi, eta, d_base, step0, patience, max_iter,
     memory_weight, w_turn, seed, z_lo, z_hi, tan_g, off, guards, gstart) = pb
    nx, ny, nz = occ.shape
    three_d = nz > 1
    np.random.seed(seed)
    cap = 2 * max_iter + 4  # a step and a jump per iteration at most
    pts = np.empty((cap, 3))
    p = start.copy()
    pts[0] = p
    n = 1
    # pursuit: the targets are taken in turn, the next one once within switch_r of the current
    T = targets.shape[0]
    goal = targets[T - 1].copy()
    ti = 0
    aim = targets[0].copy()
    tgt = aim.copy()
    following_virtual = False
    tmp, a, b, q, best, f = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    heading = np.zeros(3)
    dirs = compass(three_d)
    best_d = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
    last_improve = 0
    virtual_count = 0
    jumps = 0
    n_cells = nx * ny * nz if enhanced else 1
    # the escape-route search's arrays, made at its first search (most calls never search)
    parent = np.empty(1, np.int64)
    stamp = np.zeros(1, np.int32)
    queue = np.empty(1, np.int64)
    route = np.empty((0, 3), np.int64)
    r_idx = 0
    searches = 0  # escape-route searches so far: each stamps its visited cells with its own id
    c0 = np.empty(3, np.int64)
    for it in range(max_iter):
        if ti < T - 1 and norm3(p[0] - aim[0], p[1] - aim[1], p[2] - aim[2]) <= switch_r:
            ti += 1
            aim[:] = targets[ti]
            if not following_virtual:
                tgt[:] = aim
                best_d = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
        dg = norm3(p[0] - goal[0], p[1] - goal[1], p[2] - goal[2])
        if ti == T - 1 and dg <= max(step0, 0.8) + 1e-9:
            for c in range(3):
                a[c] = p[c]
                b[c] = goal[c]
            # the last step obeys the same filters as every other (free, band, climb)
            if step_ok(occ, p, goal, z_lo, z_hi, tan_g, three_d, a, b):
                pts[n] = goal
                n += 1
                return pts[:n], SUCCESS, it, virtual_count, jumps
        if following_virtual:
            # the virtual target is the farthest point of the escape route in sight
            r_next = advance_on_route(occ, tan_g, p, route, r_idx, three_d, a, b)
            moved_on = r_next > r_idx
            r_idx = r_next
            for c in range(3):
                tgt[c] = route[r_idx, c] + 0.5
            if not three_d:
                tgt[2] = aim[2]
            if moved_on:  # progress is measured towards the new target
                best_d = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
            if r_idx == route.shape[0] - 1 and norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2]) <= 0.5:
                following_virtual = False
                tgt[:] = aim
                best_d = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
        d = clearance(near, has_obst, p, nx, ny, nz, tmp)
        ci = cell_index(p, nx, ny, nz)
        d0 = d_base * (1.0 + rho.ravel()[ci]) if enhanced else d_base
        f[0], f[1], f[2] = force(xi, eta, p, tgt, d, d0, three_d, tmp)
        if enhanced:
            step = min(0.8, max(0.1, 0.8 * d / d0))  # the adaptive step
            moved, best_v = explore(occ, near, has_obst, rho, xi, eta, d_base, w_turn, z_lo, z_hi, tan_g, p, tgt, f,
                                   heading, memory, dirs, step, three_d, q, best, a, b, tmp)
            if moved:
                remember_and_move(near, has_obst, rho, xi, eta, d_base, memory_weight, p, tgt, best, best_v, ci,
                                  heading, memory, tmp)
                touched[count[0]] = ci
                count[0] += 1
        else:
            if norm3(f[0], f[1], f[2]) < 1e-9:
                return pts[:n], STALLED, it, 0, 0
            moved = classic_step(occ, step0, z_lo, z_hi, tan_g, p, f, three_d, q, a, b)
            if not moved:
                return pts[:n], BLOCKED, it, 0, 0
        if moved:
            pts[n] = p
            n += 1
        dtn = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
        if dtn < best_d - 0.25:
            best_d = dtn
            last_improve = it
        if it - last_improve < patience and moved:
            continue
        # a local minimum (or no free step)
        if not enhanced:
            return pts[:n], STALLED, it, 0, 0
        need_jump = following_virtual or not moved
        if not need_jump:
            # a virtual target (Eq. 28): the vehicle is led out along the shortest route to
            # ground at least a cell closer to the goal than where it stalled
            for c in range(3):
                c0[c] = min(max(int(math.floor(p[c])), 0), occ.shape[c] - 1)
            d_stall = norm3(p[0] - aim[0], p[1] - aim[1], p[2] - aim[2])
            searches += 1
            if parent.shape[0] < n_cells:
                parent = np.empty(n_cells, np.int64)
                stamp = np.zeros(n_cells, np.int32)
                queue = np.empty(n_cells, np.int64)
            route = escape_route(occ, c0, aim, d_stall, off, guards, gstart, z_lo, z_hi, n_cells,
                                  parent, stamp, searches, queue)
            if route.shape[0] > 0:
                r_idx = 0
                for c in range(3):
                    tgt[c] = route[0, c] + 0.5
                if not three_d:
                    tgt[2] = aim[2]
                following_virtual = True
                virtual_count += 1
            else:
                need_jump = True
        if need_jump:
            # the virtual target did not help (or there is none): a seeded random jump
            if random_jump(occ, z_lo, z_hi, tan_g, p, three_d, q, a, b):
                pts[n] = p
                n += 1
                jumps += 1
            following_virtual = False
            tgt[:] = aim
        best_d = norm3(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
        last_improve = it
    return pts[:n], MAX_ITER, max_iter, virtual_count, jumps


def _obstacle_maps(grid, d_base_cells: float, need_density: bool):
    """Nearest obstacle cell per cell (3, nx, ny, nz) int32 and the local density rho (Eq. 29)
    (:mod:`search.transforms`: scipy.ndimage's results, compiled)."""

    def nearest():
        occ = grid.occupied
        if not occ.any():
            return np.zeros((3,) + occ.shape, np.int32)
        return feature_transform(~occ)

    def density():
        w = max(1, int(np.floor(d_base_cells + 0.5)))
        occ = grid.occupied.astype(np.float32)
        size = (2 * w + 1, 2 * w + 1, 1 if grid.is_2d else 2 * w + 1)
        # the fraction of occupied cells in the window clipped to the grid, like local_density
        num = box_mean(occ, size)
        den = box_mean(np.ones_like(occ), size)
        return np.ascontiguousarray(num / np.maximum(den, 1e-12), dtype=np.float64)

    rho = grid.cached(("density", round(d_base_cells, 9)), density) if need_density else np.zeros((1, 1, 1))
    return grid.cached("nearest_obstacle", nearest), rho


def _units(grid, points) -> np.ndarray:
    """Grid units of a point (3,) or points (W, 3): finite (x, y, z) ones directly (the
    callers' points are the query's or between its waypoints: to_units' checks were 0.4 ms of a
    corner's 0.6 on the mission), anything else through to_units, which names what is wrong."""
    p = np.asarray(points, float)
    if p.shape[-1:] == (3,) and p.ndim <= 2 and np.isfinite(p).all():
        return (p - grid.origin) / grid.resolution
    return grid.to_units(p)


_scratch = threading.local()


def _memory(n: int) -> np.ndarray:
    """At least (n,) zeros, this thread's buffer for the field's memory (the kernel leaves it
    zero, and reads only its first n)."""
    buf = getattr(_scratch, "memory", None)
    if buf is None or buf.shape[0] < n:
        buf = _scratch.memory = np.zeros(n)
    return buf


def apf_path(grid, start, goal, enhanced: bool, xi=1.0, eta=2.0, influence=3.0, step=0.5, patience=40,
             max_iter=None, memory_weight=1.0, turn_weight=0.2, seed=0, z_band=None, gamma_max=None,
             via=None, switch_radius=2.0):
    """Run the field from start to goal (metres, (3,)); returns (path (M, 3) metres, status,
    iterations, virtual targets used, random jumps).

    via: (W, 3) metres, intermediate targets pursued in turn before the goal, each handed over
    once within switch_radius (cells) of it (how the hybrid rounds a corner).

    influence (cells): the repulsion distance d0 (the base D_base of Eq. 30 when enhanced);
    step (cells): the classic field's step; patience: steps without 0.25 cells of progress that
    make a local minimum; max_iter: default 50 x the start-goal distance in cells + 2000;
    memory_weight: the share of the LRTA*-style memory update (Eq. 27's weight, 0: no memory); turn_weight: the exploration score's turn penalty;
    z_band: (z_lo, z_hi) metres; gamma_max: climb bound, radians.
    """
    problem = field_problem(grid, enhanced, xi, eta, influence, step, patience, memory_weight, turn_weight, z_band,
                            gamma_max)
    return run_field(grid, problem, start, goal, via, switch_radius, seed, max_iter)


def field_problem(grid, enhanced: bool, xi=1.0, eta=2.0, influence=3.0, step=0.5, patience=40, memory_weight=1.0,
                  turn_weight=0.2, z_band=None, gamma_max=None) -> FieldProblem:
    """The :class:`FieldProblem` of a field on grid (the options of :func:`apf_path`), its start,
    targets, hand-over radius, seed and iterations left to :func:`run_field`: made once for the
    hybrid's corners on one grid (what it reads of the grid was a third of a corner's time)."""
    occ = np.ascontiguousarray(grid.occupied)
    near, rho = _obstacle_maps(grid, float(influence), enhanced)
    if z_band is None or grid.is_2d:
        z_lo, z_hi = -1e18, 1e18
    else:
        z_lo, z_hi = ((np.asarray(z_band, float) - grid.origin[2]) / grid.resolution).tolist()
    tan_g = -1.0 if gamma_max is None or grid.is_2d else math.tan(min(gamma_max, math.pi / 2 - 1e-9))
    moves = move_set(grid.is_2d, False, None, None if grid.is_2d or gamma_max is None else float(gamma_max))
    return FieldProblem(
        occ, near, bool(occ.any()), rho, np.zeros(3), np.zeros((1, 3)), 0.0, bool(enhanced), float(xi), float(eta),
        float(influence), float(step), int(patience), 0, float(memory_weight), float(turn_weight), 0, float(z_lo),
        float(z_hi), float(tan_g), moves.offsets, moves.guards, moves.guard_start,
    )


def run_field(grid, problem: FieldProblem, start, goal, via=None, switch_radius=2.0, seed=0, max_iter=None):
    """:func:`apf_path` with the grid's part of the problem made (:func:`field_problem`)."""
    s, t = _units(grid, start), _units(grid, goal)  # each named by to_units should it be no point
    targets = t[None, :] if via is None or len(via) == 0 else np.vstack([_units(grid, via), t])
    if grid.is_2d:
        s[2] = 0.5
        targets[:, 2] = 0.5
    if max_iter is None:
        max_iter = int(50 * np.linalg.norm(np.diff(np.vstack([s, targets]), axis=0), axis=1).sum()) + 2000
    return _run(grid, problem, s.astype(np.float64), np.ascontiguousarray(targets, np.float64),
                float(np.asarray(start, float)[2]), switch_radius, seed, max_iter)


def corner_field(grid, problem: FieldProblem, start, corner, goal, switch_radius, seed, max_iter):
    """:func:`run_field` from start through corner to goal, each three floats (metres) that
    the caller made: the hybrid's corner rounding, which calls it per corner (the arrays
    :func:`run_field` reads its points through were half of a corner's time outside the
    kernel; a point's :meth:`~search.grid.OccupancyGrid.to_units` reads floats by floats)."""
    s = grid.to_units(start)
    targets = np.array([grid.to_units(corner), grid.to_units(goal)])
    return _run(grid, problem, s, targets, float(start[2]), switch_radius, seed, max_iter)


def _run(grid, problem: FieldProblem, s, targets, z, switch_radius, seed, max_iter):
    """The kernel from s (3,) through targets (W + 1, 3), cell units (float64, owned: a 2-D
    map's z is set here); z: the path's height on a 2-D map (m)."""
    if grid.is_2d:
        s[2] = 0.5
        targets[:, 2] = 0.5
    problem = problem._replace(start=s, targets=targets, switch_r=float(switch_radius), max_iter=int(max_iter),
                               seed=int(seed))
    pts, status, iters, n_virtual, n_jumps = _apf(problem, _memory(problem.occ.size if problem.enhanced else 1))
    path = pts * grid.resolution + grid.origin
    if grid.is_2d:
        path[:, 2] = z
    return path, STATUS[status], int(iters), int(n_virtual), int(n_jumps)
