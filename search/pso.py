"""Particle swarm optimisation over via-point paths (the paper's PSO baseline; it gives no
parameters, so these are the standard ones: Shi and Eberhart's inertia falling linearly from
0.9 to 0.4, both acceleration coefficients 1.5, 40 particles over 150 iterations, which makes
the 6040 fitness evaluations the paper's Table 5 prints for its PSO): each particle is K via points (cell units), pulled towards its
own best and the swarm's best under :func:`search.via_points.path_costs`, its velocity clamped
to a fraction of the world's extent. Seeded through numpy's generator."""

from __future__ import annotations

import numpy as np

from .via_points import clip_into, initial_population, path_costs

__all__ = ["pso_path"]


def pso_path(occ, start, goal, lo, hi, two_d, *, particles, iterations, via_points, inertia, inertia_end,
             cognitive, social, max_velocity, collision, lam, z_lo, z_hi, tan_g, seed):
    """(best via points (K, 3), its cost, feasible, fitness evaluations) in cell units."""
    rng = np.random.default_rng(seed)
    x = initial_population(rng, particles, via_points, start, goal, lo, hi, two_d)
    vmax = max_velocity * (hi - lo)
    v = rng.uniform(-1, 1, size=x.shape) * vmax
    cost, feas = path_costs(x, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
    evaluations = particles
    best_x, best_cost, best_feas = x.copy(), cost.copy(), feas.copy()

    def leader():
        score = np.where(best_feas, best_cost, best_cost + 1e12)  # a feasible best leads first
        return int(np.argmin(score))

    g = leader()
    for it in range(iterations):
        w = inertia + (inertia_end - inertia) * it / max(1, iterations - 1)  # linearly decreasing inertia
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = w * v + cognitive * r1 * (best_x - x) + social * r2 * (best_x[g][None] - x)
        v = np.clip(v, -vmax, vmax)
        x = clip_into(x + v, lo, hi)
        if two_d:
            x[:, :, 2] = start[2]
        cost, feas = path_costs(x, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
        evaluations += particles
        better = (feas & ~best_feas) | ((feas == best_feas) & (cost < best_cost))
        best_x[better], best_cost[better], best_feas[better] = x[better], cost[better], feas[better]
        g = leader()
    return best_x[g], float(best_cost[g]), bool(best_feas[g]), evaluations
