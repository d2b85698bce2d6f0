"""Independent checks the planner tests share: dense sampling against the occupancy array."""

import itertools

import numpy as np


def assert_collision_free(grid, path, step_cells: float = 0.02):
    """Every point sampled every ``step_cells`` along the path lies in a free cell.

    Samples that fall exactly on a cell face are read in every cell that shares it, so a path
    squeezing through the corner between two blocked cells fails (the closed-cube rule).
    """
    path = np.asarray(path, float)
    occ = grid.occupied
    shape = np.array(occ.shape)
    for a, b in zip(path[:-1], path[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / (grid.resolution * step_cells))) + 1)
        u = (a + np.linspace(0, 1, n)[:, None] * (b - a) - grid.origin) / grid.resolution
        if grid.is_2d:
            u[:, 2] = 0.5
        for shift in itertools.product((-1e-7, 1e-7), repeat=3):
            c = np.floor(u + np.array(shift)).astype(int)
            c = np.clip(c, 0, shape - 1)
            hit = occ[tuple(c.T)]
            assert not hit.any(), f"segment {a.tolist()} -> {b.tolist()} meets an occupied cell near {u[hit][0].tolist()}"


def turn_objective(path, resolution, lam, k):
    """length / resolution + lam k sum(1 - cos theta) of a polyline (cells), the cosine kernel."""
    p = np.asarray(path, float)
    d = np.diff(p, axis=0)
    d = d[np.linalg.norm(d, axis=1) > 1e-12]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cos = np.clip((u[:-1] * u[1:]).sum(axis=1), -1, 1)
    return np.linalg.norm(d, axis=1).sum() / resolution + lam * k * (1 - cos).sum()
