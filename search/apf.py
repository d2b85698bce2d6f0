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

import numpy as np
from numba import njit

from .astar import unwind
from .line_of_sight import segment_blocked
from .moves import move_set

__all__ = ["apf_path"]

SUCCESS, STALLED, BLOCKED, MAX_ITER = 0, 1, 2, 3
STATUS = {SUCCESS: "success", STALLED: "stalled in a local minimum", BLOCKED: "no free step", MAX_ITER: "out of iterations"}


@njit(cache=True, inline="always")
def _norm(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def _free(occ, q):
    nx, ny, nz = occ.shape
    if q[0] < 0 or q[1] < 0 or q[2] < 0 or q[0] > nx or q[1] > ny or q[2] > nz:
        return False
    i = min(int(math.floor(q[0])), nx - 1)
    j = min(int(math.floor(q[1])), ny - 1)
    k = min(int(math.floor(q[2])), nz - 1)
    return not occ[i, j, k]


@njit(cache=True)
def _clearance(near, has_obst, q, nx, ny, nz, out):
    """Distance (cells) from q to the nearest obstacle cell (its box) and the unit push (out)."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if not has_obst:
        return 1e9
    i = min(max(int(math.floor(q[0])), 0), nx - 1)
    j = min(max(int(math.floor(q[1])), 0), ny - 1)
    k = min(max(int(math.floor(q[2])), 0), nz - 1)
    oi = near[0, i, j, k]
    oj = near[1, i, j, k]
    ok = near[2, i, j, k]
    cx = min(max(q[0], oi), oi + 1.0)
    cy = min(max(q[1], oj), oj + 1.0)
    cz = min(max(q[2], ok), ok + 1.0)
    dx = q[0] - cx
    dy = q[1] - cy
    dz = q[2] - cz
    d = _norm(dx, dy, dz)
    if d > 1e-12:
        out[0] = dx / d
        out[1] = dy / d
        out[2] = dz / d
    return max(d, 1e-3)


@njit(cache=True)
def _field(q, tgt, near, has_obst, rho, xi, eta, d_base, adaptive, nx, ny, nz, tmp):
    """Attractive (conic) + repulsive potential at q (Eq. 30 influence when adaptive)."""
    u = xi * _norm(q[0] - tgt[0], q[1] - tgt[1], q[2] - tgt[2])
    d = _clearance(near, has_obst, q, nx, ny, nz, tmp)
    i = min(max(int(math.floor(q[0])), 0), nx - 1)
    j = min(max(int(math.floor(q[1])), 0), ny - 1)
    k = min(max(int(math.floor(q[2])), 0), nz - 1)
    d0 = d_base * (1.0 + rho[i, j, k]) if adaptive else d_base
    if d < d0:
        u += 0.5 * eta * (1.0 / d - 1.0 / d0) ** 2
    return u, d, d0


@njit(cache=True, inline="always")
def _cell(q, nx, ny, nz):
    i = min(max(int(math.floor(q[0])), 0), nx - 1)
    j = min(max(int(math.floor(q[1])), 0), ny - 1)
    k = min(max(int(math.floor(q[2])), 0), nz - 1)
    return (i * ny + j) * nz + k


@njit(cache=True)
def _step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
    if not _free(occ, q):
        return False
    if three_d:
        if q[2] < z_lo or q[2] > z_hi:
            return False
        if tan_g >= 0:
            h = _norm(q[0] - p[0], q[1] - p[1], 0.0)
            if abs(q[2] - p[2]) > tan_g * h + 1e-12:
                return False
    for c in range(3):
        a[c] = p[c]
        b[c] = q[c]
    return not segment_blocked(occ, a, b)


@njit(cache=True)
def _escape_route(occ, c0, goal, d_stall, off, guards, gstart, z_lo, z_hi, max_expand, parent, stamp, sid, queue):
    """Cells (L, 3) of a shortest (breadth-first) route from cell c0 to the nearest cell at least
    one cell closer to the goal than the stall point; empty when none within max_expand cells."""
    nx, ny, nz = occ.shape
    K = off.shape[0]
    s = (c0[0] * ny + c0[1]) * nz + c0[2]
    stamp[s] = sid
    parent[s] = -1
    head = 0
    tail = 0
    queue[tail] = s
    tail += 1
    found = -1
    while head < tail and head < max_expand:
        c = queue[head]
        head += 1
        k = c % nz
        j = (c // nz) % ny
        i = c // (nz * ny)
        if _norm(i + 0.5 - goal[0], j + 0.5 - goal[1], k + 0.5 - goal[2]) < d_stall - 1.0:
            found = c
            break
        for m in range(K):
            ok = True
            for g in range(gstart[m], gstart[m + 1]):
                a = i + guards[g, 0]
                b = j + guards[g, 1]
                e = k + guards[g, 2]
                if a < 0 or b < 0 or e < 0 or a >= nx or b >= ny or e >= nz or occ[a, b, e]:
                    ok = False
                    break
            if not ok:
                continue
            k2 = k + off[m, 2]
            if k2 + 0.5 < z_lo or k2 + 0.5 > z_hi:
                continue
            c2 = ((i + off[m, 0]) * ny + (j + off[m, 1])) * nz + k2
            if stamp[c2] == sid:
                continue
            stamp[c2] = sid
            parent[c2] = c
            if tail < queue.shape[0]:
                queue[tail] = c2
                tail += 1
    if found < 0:
        return np.empty((0, 3), np.int64)
    return unwind(parent, s, found, ny, nz)


@njit(cache=True)
def _apf(occ, near, has_obst, rho, start, targets, switch_r, enhanced, xi, eta, d_base, step0, patience, max_iter,
         memory_weight, w_turn, seed, z_lo, z_hi, tan_g, off, guards, gstart):
    nx, ny, nz = occ.shape
    three_d = nz > 1
    np.random.seed(seed)
    cap = 2 * max_iter + 4  # a step and a jump per iteration at most
    pts = np.empty((cap, 3))
    p = start.copy()
    pts[0] = p
    n = 1
    memory = np.zeros(nx * ny * nz if enhanced else 1)  # learned potential of visited cells
    # pursuit: the targets are taken in turn, the next one once within switch_r of the current
    T = targets.shape[0]
    goal = targets[T - 1].copy()
    ti = 0
    aim = targets[0].copy()
    tgt = aim.copy()
    following_virtual = False
    tmp = np.empty(3)
    a = np.empty(3)
    b = np.empty(3)
    q = np.empty(3)
    best = np.empty(3)
    heading = np.zeros(3)
    n_dir = 10 if three_d else 8  # 8 compass directions (+ up, down in 3-D)
    dirs = np.zeros((n_dir, 3))
    for r in range(8):
        dirs[r, 0] = math.cos(r * math.pi / 4)
        dirs[r, 1] = math.sin(r * math.pi / 4)
    if three_d:
        dirs[8, 2] = 1.0
        dirs[9, 2] = -1.0
    best_d = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
    last_improve = 0
    virtual_count = 0
    jumps = 0
    n_cells = nx * ny * nz if enhanced else 1
    parent = np.empty(n_cells, np.int64)
    stamp = np.zeros(n_cells, np.int32)
    queue = np.empty(n_cells, np.int64)
    route = np.empty((0, 3), np.int64)
    r_idx = 0
    searches = 0  # escape-route searches so far: each stamps its visited cells with its own id
    c0 = np.empty(3, np.int64)
    for it in range(max_iter):
        if ti < T - 1 and _norm(p[0] - aim[0], p[1] - aim[1], p[2] - aim[2]) <= switch_r:
            ti += 1
            aim[:] = targets[ti]
            if not following_virtual:
                tgt[:] = aim
                best_d = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
        dg = _norm(p[0] - goal[0], p[1] - goal[1], p[2] - goal[2])
        if ti == T - 1 and dg <= max(step0, 0.8) + 1e-9:
            for c in range(3):
                a[c] = p[c]
                b[c] = goal[c]
            # the last step obeys the same filters as every other (free, band, climb)
            if _step_ok(occ, p, goal, z_lo, z_hi, tan_g, three_d, a, b):
                pts[n] = goal
                n += 1
                return pts[:n], SUCCESS, it, virtual_count, jumps
        if following_virtual:
            # the virtual target is the farthest point of the escape route in sight
            moved_on = False
            while r_idx + 1 < route.shape[0]:
                for c in range(3):
                    a[c] = p[c]
                    b[c] = route[r_idx + 1, c] + 0.5
                if not three_d:
                    b[2] = p[2]
                elif tan_g >= 0 and abs(b[2] - a[2]) > tan_g * _norm(b[0] - a[0], b[1] - a[1], 0.0) + 1e-12:
                    break  # in sight but too steep to fly straight at
                if segment_blocked(occ, a, b):
                    break
                r_idx += 1
                moved_on = True
            for c in range(3):
                tgt[c] = route[r_idx, c] + 0.5
            if not three_d:
                tgt[2] = aim[2]
            if moved_on:  # progress is measured towards the new target
                best_d = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
            if r_idx == route.shape[0] - 1 and _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2]) <= 0.5:
                following_virtual = False
                tgt[:] = aim
                best_d = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
                last_improve = it
        # the force at p: minus the gradient of the attractive and repulsive potentials
        d = _clearance(near, has_obst, p, nx, ny, nz, tmp)
        ci = _cell(p, nx, ny, nz)
        d0 = d_base * (1.0 + rho.ravel()[ci]) if enhanced else d_base
        dt = max(_norm(tgt[0] - p[0], tgt[1] - p[1], tgt[2] - p[2]), 1e-12)
        fx = xi * (tgt[0] - p[0]) / dt
        fy = xi * (tgt[1] - p[1]) / dt
        fz = xi * (tgt[2] - p[2]) / dt
        if d < d0:
            mag = eta * (1.0 / d - 1.0 / d0) / (d * d)
            fx += mag * tmp[0]
            fy += mag * tmp[1]
            fz += mag * tmp[2]
        if not three_d:
            fz = 0.0
        fn = _norm(fx, fy, fz)
        moved = False
        if enhanced:
            # multi-direction exploration: the force direction and the compass directions, each
            # scored by step + potential there + learned memory + turn; take the best free one
            step = min(0.8, max(0.1, 0.8 * d / d0))
            best_v = 1e300
            for r in range(-1, n_dir):
                if r < 0:
                    if fn < 1e-12:
                        continue
                    ux, uy, uz = fx / fn, fy / fn, fz / fn
                else:
                    ux, uy, uz = dirs[r, 0], dirs[r, 1], dirs[r, 2]
                q[0] = p[0] + step * ux
                q[1] = p[1] + step * uy
                q[2] = p[2] + step * uz
                if not _step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
                    continue
                uq, _, _ = _field(q, tgt, near, has_obst, rho, xi, eta, d_base, True, nx, ny, nz, tmp)
                v = step + uq + memory[_cell(q, nx, ny, nz)]
                v += w_turn * (1.0 - (ux * heading[0] + uy * heading[1] + uz * heading[2]))
                if v < best_v:
                    best_v = v
                    best[0] = q[0]
                    best[1] = q[1]
                    best[2] = q[2]
                    moved = True
            if moved:
                # memory (Eq. 27): raise the potential of the cell being left to what the best
                # way on costs, so explored ground pushes the vehicle away (an LRTA*-style update
                # that fills a local minimum instead of sitting in it)
                up, _, _ = _field(p, tgt, near, has_obst, rho, xi, eta, d_base, True, nx, ny, nz, tmp)
                deficit = best_v - (up + memory[ci])
                if deficit > 0:
                    memory[ci] += memory_weight * deficit
                hx, hy, hz = best[0] - p[0], best[1] - p[1], best[2] - p[2]
                hn = _norm(hx, hy, hz)
                heading[0], heading[1], heading[2] = hx / hn, hy / hn, hz / hn
                p[:] = best
        else:
            if fn < 1e-9:
                return pts[:n], STALLED, it, 0, 0
            step = step0
            for _ in range(4):
                q[0] = p[0] + step * fx / fn
                q[1] = p[1] + step * fy / fn
                q[2] = p[2] + step * fz / fn
                if _step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
                    p[:] = q
                    moved = True
                    break
                step *= 0.5
            if not moved:
                return pts[:n], BLOCKED, it, 0, 0
        if moved:
            pts[n] = p
            n += 1
        dtn = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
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
            d_stall = _norm(p[0] - aim[0], p[1] - aim[1], p[2] - aim[2])
            searches += 1
            route = _escape_route(occ, c0, aim, d_stall, off, guards, gstart, z_lo, z_hi, n_cells, parent, stamp,
                                  searches, queue)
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
            # the virtual target did not help (or there is none): a seeded random jump of 1-3 cells
            for _ in range(32):
                vx, vy = np.random.normal(), np.random.normal()
                vz = 0.3 * np.random.normal() if three_d else 0.0
                vn = _norm(vx, vy, vz)
                if vn < 1e-9:
                    continue
                length = 1.0 + 2.0 * np.random.random()
                q[0] = p[0] + length * vx / vn
                q[1] = p[1] + length * vy / vn
                q[2] = p[2] + length * vz / vn
                if _step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
                    p[:] = q
                    pts[n] = p
                    n += 1
                    jumps += 1
                    break
            following_virtual = False
            tgt[:] = aim
        best_d = _norm(p[0] - tgt[0], p[1] - tgt[1], p[2] - tgt[2])
        last_improve = it
    return pts[:n], MAX_ITER, max_iter, virtual_count, jumps


def _obstacle_maps(grid, d_base_cells: float, need_density: bool):
    """Nearest obstacle cell per cell (3, nx, ny, nz) int32 and the local density rho (Eq. 29)."""
    from scipy import ndimage

    def nearest():
        occ = grid.occupied
        if not occ.any():
            return np.zeros((3,) + occ.shape, np.int32)
        _, idx = ndimage.distance_transform_edt(~occ, return_indices=True)
        return np.ascontiguousarray(idx.astype(np.int32))

    def density():
        w = max(1, int(np.floor(d_base_cells + 0.5)))
        occ = grid.occupied.astype(np.float32)
        size = (2 * w + 1, 2 * w + 1, 1 if grid.is_2d else 2 * w + 1)
        # the fraction of occupied cells in the window clipped to the grid, like local_density
        num = ndimage.uniform_filter(occ, size=size, mode="constant", cval=0.0)
        den = ndimage.uniform_filter(np.ones_like(occ), size=size, mode="constant", cval=0.0)
        return np.ascontiguousarray(num / np.maximum(den, 1e-12), dtype=np.float64)

    rho = grid.cached(("density", round(d_base_cells, 9)), density) if need_density else np.zeros((1, 1, 1))
    return grid.cached("nearest_obstacle", nearest), rho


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
    occ = np.ascontiguousarray(grid.occupied)
    s = grid.to_units(start)
    t = grid.to_units(goal)
    targets = t[None, :] if via is None or len(via) == 0 else np.vstack([grid.to_units(np.asarray(via, float)), t])
    if grid.is_2d:
        s[2] = 0.5
        targets[:, 2] = 0.5
    if max_iter is None:
        max_iter = int(50 * np.linalg.norm(np.diff(np.vstack([s, targets]), axis=0), axis=1).sum()) + 2000
    near, rho = _obstacle_maps(grid, float(influence), enhanced)
    if z_band is None or grid.is_2d:
        z_lo, z_hi = -1e18, 1e18
    else:
        z_lo, z_hi = ((np.asarray(z_band, float) - grid.origin[2]) / grid.resolution).tolist()
    tan_g = -1.0 if gamma_max is None or grid.is_2d else math.tan(min(gamma_max, math.pi / 2 - 1e-9))
    moves = move_set(grid.is_2d, False, None, None if grid.is_2d or gamma_max is None else float(gamma_max))
    pts, status, iters, n_virtual, n_jumps = _apf(
        occ, near, bool(occ.any()), rho, s.astype(np.float64), np.ascontiguousarray(targets, np.float64),
        float(switch_radius), bool(enhanced), float(xi),
        float(eta), float(influence), float(step), int(patience), int(max_iter), float(memory_weight),
        float(turn_weight), int(seed), float(z_lo), float(z_hi), float(tan_g), moves.offsets, moves.guards,
        moves.guard_start,
    )
    path = pts * grid.resolution + grid.origin
    if grid.is_2d:
        path[:, 2] = np.asarray(start, float)[2]
    return path, STATUS[status], int(iters), int(n_virtual), int(n_jumps)
