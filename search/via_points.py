"""Paths as via points, the representation the genetic algorithm and particle swarm search:
start, K via points, goal, in cell units (cell (i, j, k) is the unit cube at (i, j, k)).

The fitness of a path (lower is better, numba): its length plus ``collision`` times the length
of it that lies in occupied cells (sampled every half cell), plus ``lam`` times the turn penalty sum(1 - cos theta) (the paper's smoothness
term, Eq. 21-22; 0 by default for the canonical baselines), plus the same collision weight on
every metre that climbs steeper than the bound or leaves the altitude band. A path is
*feasible* when every segment has line of sight on the grid (the exact supercover check), and
in 3-D keeps the band and the climb bound: only a feasible path is ever returned.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .line_of_sight import segment_blocked

__all__ = ["path_costs", "initial_population", "clip_into"]


@njit(cache=True, nogil=True)
def _path_cost(pts, occ, collision, lam, z_lo, z_hi, tan_g, a, b):
    """(cost, feasible) of one polyline pts (M, 3) in cell units."""
    nx, ny, nz = occ.shape
    three_d = nz > 1
    cost = 0.0
    feasible = True
    prev_x, prev_y, prev_z, prev_l = 0.0, 0.0, 0.0, 0.0
    for s in range(pts.shape[0] - 1):
        dx = pts[s + 1, 0] - pts[s, 0]
        dy = pts[s + 1, 1] - pts[s, 1]
        dz = pts[s + 1, 2] - pts[s, 2]
        seg = math.sqrt(dx * dx + dy * dy + dz * dz)
        cost += seg
        if seg < 1e-12:
            continue
        # the length inside obstacles, sampled every half cell
        n = int(math.ceil(seg / 0.5))
        inside = 0
        for k in range(n + 1):
            f = k / n
            i = min(max(int(pts[s, 0] + f * dx), 0), nx - 1)
            j = min(max(int(pts[s, 1] + f * dy), 0), ny - 1)
            m = min(max(int(pts[s, 2] + f * dz), 0), nz - 1)
            if occ[i, j, m]:
                inside += 1
        cost += collision * inside * seg / (n + 1)
        if inside > 0:
            feasible = False  # a sample in an obstacle: no need for the exact check below
        if three_d:
            h = math.sqrt(dx * dx + dy * dy)
            if tan_g >= 0 and abs(dz) > tan_g * h + 1e-12:
                cost += collision * (abs(dz) - tan_g * h)
                feasible = False
            for p in (pts[s], pts[s + 1]):
                if p[2] < z_lo or p[2] > z_hi:
                    cost += collision * max(z_lo - p[2], p[2] - z_hi)
                    feasible = False
        if feasible:
            for c in range(3):
                a[c] = pts[s, c]
                b[c] = pts[s + 1, c]
            if segment_blocked(occ, a, b):
                feasible = False
        if lam > 0 and prev_l > 1e-12:
            cos = (prev_x * dx + prev_y * dy + prev_z * dz) / (prev_l * seg)
            cost += lam * (1.0 - min(max(cos, -1.0), 1.0))
        prev_x, prev_y, prev_z, prev_l = dx, dy, dz, seg
    return cost, feasible


@njit(cache=True, nogil=True)
def path_costs(via, start, goal, occ, collision, lam, z_lo, z_hi, tan_g):
    """(costs (P,), feasible (P,)) of P candidate paths start -> via[p] (K, 3) -> goal."""
    P, K = via.shape[0], via.shape[1]
    costs = np.empty(P)
    feasible = np.empty(P, np.bool_)
    pts = np.empty((K + 2, 3))
    a, b = np.empty(3), np.empty(3)
    for p in range(P):
        pts[0] = start
        for k in range(K):
            pts[k + 1] = via[p, k]
        pts[K + 1] = goal
        costs[p], feasible[p] = _path_cost(pts, occ, collision, lam, z_lo, z_hi, tan_g, a, b)
    return costs, feasible


def clip_into(via, lo, hi):
    """Via points (P, K, 3) clipped into the box [lo, hi] (cell units), in place."""
    np.clip(via, lo, hi, out=via)
    return via


def initial_population(rng, n, k, start, goal, lo, hi, two_d):
    """n paths of k via points: evenly spaced on the straight line start-goal, each moved by a
    random offset of up to half the world's extent (uniform per axis), clipped into the box."""
    f = (np.arange(1, k + 1) / (k + 1))[None, :, None]
    line = start[None, None, :] + f * (goal - start)[None, None, :]
    extent = hi - lo
    via = line + rng.uniform(-0.5, 0.5, size=(n, k, 3)) * extent[None, None, :]
    if two_d:
        via[:, :, 2] = start[2]
    return clip_into(via, lo, hi)
