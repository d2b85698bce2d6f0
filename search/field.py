"""The potential field's primitives, compiled by numba, in cell units (cell (i, j, k) is the
unit cube at (i, j, k)): free cells and steps (the band, the climb bound, line of sight), the
clearance and the push from the nearest obstacle, the potential (Eq. 30), the force, one step
of the classic and of the enhanced field (exploration, memory Eq. 27), the random jump, and
the breadth-first escape route behind the virtual target (Eq. 28). :mod:`search.apf` runs them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .astar import unwind
from .line_of_sight import segment_blocked

__all__ = ["norm3", "cell_free", "clearance", "potential", "cell_index", "step_ok", "escape_route", "compass",
           "advance_on_route", "force", "explore", "remember_and_move", "classic_step", "random_jump"]


@njit(cache=True, inline="always")
def norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True, nogil=True)
def cell_free(occ, q):
    nx, ny, nz = occ.shape
    if q[0] < 0 or q[1] < 0 or q[2] < 0 or q[0] > nx or q[1] > ny or q[2] > nz:
        return False
    i = min(int(math.floor(q[0])), nx - 1)
    j = min(int(math.floor(q[1])), ny - 1)
    k = min(int(math.floor(q[2])), nz - 1)
    return not occ[i, j, k]


@njit(cache=True, nogil=True)
def clearance(near, has_obst, q, nx, ny, nz, out):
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
    d = norm3(dx, dy, dz)
    if d > 1e-12:
        out[0] = dx / d
        out[1] = dy / d
        out[2] = dz / d
    return max(d, 1e-3)


@njit(cache=True, nogil=True)
def potential(q, tgt, near, has_obst, rho, xi, eta, d_base, adaptive, nx, ny, nz, tmp):
    """Attractive (conic) + repulsive potential at q (Eq. 30 influence when adaptive)."""
    u = xi * norm3(q[0] - tgt[0], q[1] - tgt[1], q[2] - tgt[2])
    d = clearance(near, has_obst, q, nx, ny, nz, tmp)
    i = min(max(int(math.floor(q[0])), 0), nx - 1)
    j = min(max(int(math.floor(q[1])), 0), ny - 1)
    k = min(max(int(math.floor(q[2])), 0), nz - 1)
    d0 = d_base * (1.0 + rho[i, j, k]) if adaptive else d_base
    if d < d0:
        u += 0.5 * eta * (1.0 / d - 1.0 / d0) ** 2
    return u, d, d0


@njit(cache=True, inline="always")
def cell_index(q, nx, ny, nz):
    i = min(max(int(math.floor(q[0])), 0), nx - 1)
    j = min(max(int(math.floor(q[1])), 0), ny - 1)
    k = min(max(int(math.floor(q[2])), 0), nz - 1)
    return (i * ny + j) * nz + k


@njit(cache=True, nogil=True)
def step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
    if not cell_free(occ, q):
        return False
    if three_d:
        if q[2] < z_lo or q[2] > z_hi:
            return False
        if tan_g >= 0:
            h = norm3(q[0] - p[0], q[1] - p[1], 0.0)
            if abs(q[2] - p[2]) > tan_g * h + 1e-12:
                return False
    for c in range(3):
        a[c] = p[c]
        b[c] = q[c]
    return not segment_blocked(occ, a, b)


@njit(cache=True, nogil=True)
def escape_route(occ, c0, goal, d_stall, off, guards, gstart, z_lo, z_hi, max_expand, parent, stamp, sid, queue):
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
        if norm3(i + 0.5 - goal[0], j + 0.5 - goal[1], k + 0.5 - goal[2]) < d_stall - 1.0:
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


@njit(cache=True, nogil=True)
def compass(three_d):
    """The exploration directions: 8 compass directions (+ up and down in 3-D), (n, 3)."""
    dirs = np.zeros((10 if three_d else 8, 3))
    for r in range(8):
        dirs[r, 0] = math.cos(r * math.pi / 4)
        dirs[r, 1] = math.sin(r * math.pi / 4)
    if three_d:
        dirs[8, 2] = 1.0
        dirs[9, 2] = -1.0
    return dirs


@njit(cache=True, nogil=True)
def advance_on_route(occ, tan_g, p, route, r_idx, three_d, a, b):
    """The index of the farthest point of the escape route in sight from p (and not steeper
    than the climb bound), from r_idx on."""
    while r_idx + 1 < route.shape[0]:
        for c in range(3):
            a[c] = p[c]
            b[c] = route[r_idx + 1, c] + 0.5
        if not three_d:
            b[2] = p[2]
        elif tan_g >= 0 and abs(b[2] - a[2]) > tan_g * norm3(b[0] - a[0], b[1] - a[1], 0.0) + 1e-12:
            break  # in sight but too steep to fly straight at
        if segment_blocked(occ, a, b):
            break
        r_idx += 1
    return r_idx


@njit(cache=True, nogil=True)
def force(xi, eta, p, tgt, d, d0, three_d, tmp):
    """Minus the gradient of the attractive (conic) and repulsive potentials at p (tmp holds
    the unit push from the nearest obstacle)."""
    dt = max(norm3(tgt[0] - p[0], tgt[1] - p[1], tgt[2] - p[2]), 1e-12)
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
    return fx, fy, fz


@njit(cache=True, nogil=True)
def explore(occ, near, has_obst, rho, xi, eta, d_base, w_turn, z_lo, z_hi, tan_g, p, tgt, f, heading, memory, dirs,
            step, three_d, q, best, a, b, tmp):
    """Multi-direction exploration: the force direction f and the compass directions, each
    scored by step + potential there + learned memory + turn; the best free one into best.
    Returns (found, its score)."""
    nx, ny, nz = occ.shape
    fn = norm3(f[0], f[1], f[2])
    best_v = 1e300
    moved = False
    for r in range(-1, dirs.shape[0]):
        if r < 0:
            if fn < 1e-12:
                continue
            ux, uy, uz = f[0] / fn, f[1] / fn, f[2] / fn
        else:
            ux, uy, uz = dirs[r, 0], dirs[r, 1], dirs[r, 2]
        q[0] = p[0] + step * ux
        q[1] = p[1] + step * uy
        q[2] = p[2] + step * uz
        if not step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
            continue
        uq, _, _ = potential(q, tgt, near, has_obst, rho, xi, eta, d_base, True, nx, ny, nz, tmp)
        v = step + uq + memory[cell_index(q, nx, ny, nz)]
        v += w_turn * (1.0 - (ux * heading[0] + uy * heading[1] + uz * heading[2]))
        if v < best_v:
            best_v = v
            best[0] = q[0]
            best[1] = q[1]
            best[2] = q[2]
            moved = True
    return moved, best_v


@njit(cache=True, nogil=True)
def remember_and_move(near, has_obst, rho, xi, eta, d_base, memory_weight, p, tgt, best, best_v, ci, heading, memory,
                      tmp):
    """Memory (Eq. 27): raise the potential of the cell being left to what the best way on
    costs, so explored ground pushes the vehicle away (an LRTA*-style update that fills a local
    minimum instead of sitting in it); then step to best and turn the heading."""
    nx, ny, nz = near.shape[1], near.shape[2], near.shape[3]
    up, _, _ = potential(p, tgt, near, has_obst, rho, xi, eta, d_base, True, nx, ny, nz, tmp)
    deficit = best_v - (up + memory[ci])
    if deficit > 0:
        memory[ci] += memory_weight * deficit
    hx, hy, hz = best[0] - p[0], best[1] - p[1], best[2] - p[2]
    hn = norm3(hx, hy, hz)
    heading[0], heading[1], heading[2] = hx / hn, hy / hn, hz / hn
    p[:] = best


@njit(cache=True, nogil=True)
def classic_step(occ, step0, z_lo, z_hi, tan_g, p, f, three_d, q, a, b):
    """The classic field's step along the force, halved up to three times until free; False
    when no step is free. In 3-D a force steeper than the climb bound is flattened to it first
    (its vertical part cut to tan_g times its horizontal one): the field still decides where to
    go, the bound how steeply (unflattened, a drone leaving a rooftop was pushed straight up and
    never took a first step)."""
    fx, fy, fz = f[0], f[1], f[2]
    if three_d and tan_g >= 0:
        fh = norm3(fx, fy, 0.0)
        if abs(fz) > tan_g * fh:
            fz = math.copysign(tan_g * fh, fz)
    fn = norm3(fx, fy, fz)
    if fn <= 0.0:
        return False
    step = step0
    for _ in range(4):
        q[0] = p[0] + step * fx / fn
        q[1] = p[1] + step * fy / fn
        q[2] = p[2] + step * fz / fn
        if step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
            p[:] = q
            return True
        step *= 0.5
    return False


@njit(cache=True, nogil=True)
def random_jump(occ, z_lo, z_hi, tan_g, p, three_d, q, a, b):
    """A seeded random jump of 1-3 cells to a free point in reach (32 tries); True if taken."""
    for _ in range(32):
        vx, vy = np.random.normal(), np.random.normal()
        vz = 0.3 * np.random.normal() if three_d else 0.0
        vn = norm3(vx, vy, vz)
        if vn < 1e-9:
            continue
        length = 1.0 + 2.0 * np.random.random()
        q[0] = p[0] + length * vx / vn
        q[1] = p[1] + length * vy / vn
        q[2] = p[2] + length * vz / vn
        if step_ok(occ, p, q, z_lo, z_hi, tan_g, three_d, a, b):
            p[:] = q
            return True
    return False
