"""A genetic algorithm over via-point paths (the paper's GA baseline; it gives no parameters,
so these are the textbook ones): a chromosome is K via points between start and goal (cell
units), the fitness :func:`search.via_points.path_costs` (length, depth in obstacles, and
optionally the turn penalty), tournament selection, blend crossover of whole via points,
Gaussian mutation, elitism, a fixed number of generations. Seeded through numpy's generator."""

from __future__ import annotations

import numpy as np

from constraints.budget import check_time

from .via_points import clip_into, initial_population, path_costs

__all__ = ["ga_path"]


def ga_path(occ, start, goal, lo, hi, two_d, *, population, generations, via_points, tournament, crossover_rate,
            mutation_rate, mutation_scale, elite, collision, lam, z_lo, z_hi, tan_g, seed):
    """(best via points (K, 3), its cost, feasible, fitness evaluations) in cell units."""
    rng = np.random.default_rng(seed)
    pop = initial_population(rng, population, via_points, start, goal, lo, hi, two_d)
    costs, feas = path_costs(pop, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
    evaluations = population
    sigma = mutation_scale * (hi - lo)
    for _ in range(generations):
        check_time()  # a time limit (or a signal) is honoured between generations
        order = np.argsort(costs, kind="stable")
        children = [pop[order[:elite]]]
        n = population - elite
        # tournament selection: the best of `tournament` random individuals, twice per child
        picks = rng.integers(0, population, size=(2, n, tournament))
        parents = np.take_along_axis(picks, np.argmin(costs[picks], axis=2)[..., None], axis=2)[..., 0]
        a, b = pop[parents[0]], pop[parents[1]]
        # blend crossover per via point (a child takes each point from between its parents)
        w = rng.random((n, via_points, 1))
        cross = rng.random((n, 1, 1)) < crossover_rate
        child = np.where(cross, w * a + (1 - w) * b, a)
        # Gaussian mutation of single via points
        hit = rng.random((n, via_points, 1)) < mutation_rate
        child = child + hit * rng.normal(size=child.shape) * sigma
        if two_d:
            child[:, :, 2] = start[2]
        children.append(clip_into(child, lo, hi))
        pop = np.concatenate(children)
        costs, feas = path_costs(pop, start, goal, occ, collision, lam, z_lo, z_hi, tan_g)
        evaluations += population
    best = int(np.argmin(np.where(feas, costs, np.inf))) if feas.any() else int(np.argmin(costs))
    return pop[best], float(costs[best]), bool(feas[best]), evaluations
