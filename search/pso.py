"""Particle swarm optimisation over via-point paths (the paper's PSO baseline; it gives no
parameters, so these are standard ones): each particle is K via points (cell units), pulled
towards its own best and its neighbourhood's best under :func:`search.via_points.path_costs`,
its velocity clamped to a fraction of the world's extent. Shi and Eberhart's inertia falls
linearly from 0.9 to 0.4, both acceleration coefficients are 1.5, and 40 particles fly 150
iterations: the 6040 fitness evaluations the paper's Table 5 prints for its PSO.

The neighbourhood is a ring (Kennedy and Mendes' lbest topology: particle i follows the best of
particles i - n .. i + n); ``neighbours=0`` is the global-best swarm. The ring is the default
because the global-best swarm converges early: on the city tour it found no feasible path on
some legs for 2 of 10 seeds (``benchmarks/planners.py``). Seeded through numpy's generator."""

from __future__ import annotations

import numpy as np

from constraints.budget import check_time

from .via_points import clip_into, initial_population, path_costs

__all__ = ["pso_path"]


def _leaders(best_cost, best_feas, ring):
    """Index (P,) of the particle each one follows: the best (a feasible best first) of its
    ring neighbourhood ring (P, 2n + 1), or of the whole swarm when ring is None."""
    score = np.where(best_feas, best_cost, best_cost + 1e12)
    if ring is None:
        return np.full(len(score), int(np.argmin(score)))
    return ring[np.arange(len(score)), np.argmin(score[ring], axis=1)]


def pso_path(occ, start, goal, lo, hi, two_d, *, particles, iterations, via_points, inertia, inertia_end,
             cognitive, social, max_velocity, neighbours, collision, lam, z_lo, z_hi, tan_g, seed):
    """(best via points (K, 3), its cost, feasible, fitness evaluations) in cell units."""
    rng = np.random.default_rng(seed)
    x = initial_population(rng, particles, via_points, start, goal, lo, hi, two_d)
    vmax = max_velocity * (hi - lo)
    v = rng.uniform(-1, 1, size=x.shape) * vmax
    cost, feas = path_costs(x, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
    evaluations = particles
    best_x, best_cost, best_feas = x.copy(), cost.copy(), feas.copy()
    n = min(neighbours, (particles - 1) // 2)
    ring = None if n <= 0 else (np.arange(particles)[:, None] + np.arange(-n, n + 1)[None, :]) % particles
    for it in range(iterations):
        check_time()  # a time limit (or a signal) is honoured between generations
        w = inertia + (inertia_end - inertia) * it / max(1, iterations - 1)  # linearly decreasing inertia
        lead = _leaders(best_cost, best_feas, ring)
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = w * v + cognitive * r1 * (best_x - x) + social * r2 * (best_x[lead] - x)
        v = np.clip(v, -vmax, vmax)
        x = clip_into(x + v, lo, hi)
        if two_d:
            x[:, :, 2] = start[2]
        cost, feas = path_costs(x, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
        evaluations += particles
        better = (feas & ~best_feas) | ((feas == best_feas) & (cost < best_cost))
        best_x[better], best_cost[better], best_feas[better] = x[better], cost[better], feas[better]
    g = _leaders(best_cost, best_feas, None)[0]
    return best_x[g], float(best_cost[g]), bool(best_feas[g]), evaluations
