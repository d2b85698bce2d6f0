"""GA, PSO (and ACO) behind search.plan, checked independently: dense sampling on the occupancy
array, the query's own points, the same seed twice, a walled-off goal."""

import numpy as np
import pytest

from constraints import Limits, NoPathError
from search import OccupancyGrid, plan

from .checks import assert_collision_free

META = ["ga", "pso", "aco"]


@pytest.mark.parametrize("alg", META)
def test_returned_paths_are_feasible_and_most_queries_find_one(alg, random_query):
    found = 0
    for seed in range(8):
        shape = [(30, 24, 1), (14, 12, 6)][seed % 2]
        occ, s, t = random_query(1300 + seed, shape, 0.12)
        g = OccupancyGrid(occ, resolution=0.5, origin=(1.0, -2.0, 0.0))
        a, b = g.cell_to_world(s) + 0.05, g.cell_to_world(t) - 0.05
        try:
            res = plan(g, a, b, alg, seed=seed, limits=Limits(h_min=0.0, h_max=3.0))
        except NoPathError as e:
            assert e.status == "no_path" and ("no feasible path" in e.reason or "no ant reached" in e.reason)
            continue
        found += 1
        assert np.allclose(res.path[0], g.to_units(a) * 0.5 + g.origin) and np.allclose(res.path[-1], g.to_units(b) * 0.5 + g.origin)
        assert_collision_free(g, res.path)
        if not g.is_2d:  # the band and the climb bound hold on every segment
            d = np.diff(res.path, axis=0)
            if alg == "aco":  # a lattice walk: the connectors to the exact points are not filtered (as A*'s)
                d = d[1:-1]
            assert (np.abs(d[:, 2]) <= np.tan(np.radians(30)) * np.hypot(d[:, 0], d[:, 1]) + 1e-9).all()
            assert res.path[:, 2].min() >= -1e-9 and res.path[:, 2].max() <= 3.0 + 1e-9
    assert found >= 5, found


@pytest.mark.parametrize("alg", META)
def test_the_same_seed_gives_the_same_path(alg, warehouse_world):
    g = warehouse_world.grid.layer(1.0)
    runs = [plan(g, (5, 5, 1), (95, 95, 1), alg, seed=s).path for s in (1, 1, 2)]
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])


@pytest.mark.parametrize("alg", META)
def test_a_walled_off_goal_is_no_path(alg):
    occ = np.zeros((20, 20, 1), bool)
    occ[10, :, 0] = True
    with pytest.raises(NoPathError, match="no feasible path|no ant reached"):
        plan(OccupancyGrid(occ), (2.5, 2.5), (17.5, 2.5), alg)


def test_aco_nodes_are_ant_steps_and_more_iterations_do_not_lengthen():
    g = OccupancyGrid(np.zeros((30, 30, 1), bool))
    short = plan(g, (0.5, 0.5), (29.5, 29.5), "aco", iterations=2, ants=3)
    long = plan(g, (0.5, 0.5), (29.5, 29.5), "aco", iterations=40, ants=10)
    assert short.nodes_expanded >= 29 * 2 * 3 // 3 and long.nodes_expanded > short.nodes_expanded
    assert long.length <= short.length + 1e-9  # the best ant so far is kept: it can only improve


def test_nodes_are_fitness_evaluations():
    g = OccupancyGrid(np.zeros((20, 20, 1), bool))
    assert plan(g, (0.5, 0.5), (19.5, 19.5), "pso").nodes_expanded == 40 * 151  # the paper's 6040
    assert plan(g, (0.5, 0.5), (19.5, 19.5), "ga").nodes_expanded == 50 * 100  # the paper's 5000
    assert plan(g, (0.5, 0.5), (19.5, 19.5), "ga", population=10, generations=5).nodes_expanded == 60


@pytest.mark.parametrize("alg", META)
def test_the_shortcut_keeps_points_of_the_bare_path_and_never_lengthens_it(alg, random_query):
    for seed in range(3):
        occ, s, t = random_query(1700 + seed, (30, 24, 1), 0.12)
        g = OccupancyGrid(occ)
        a, b = g.cell_to_world(s), g.cell_to_world(t)
        try:
            bare = plan(g, a, b, alg, seed=seed, shortcut=False)
        except NoPathError:
            continue
        short = plan(g, a, b, alg, seed=seed)  # the shortcut draws no random numbers
        assert short.length <= bare.length + 1e-9
        rows = [np.flatnonzero((np.abs(bare.path - p) < 1e-12).all(axis=1)) for p in short.path]
        assert all(len(r) for r in rows) and np.all(np.diff([r[0] for r in rows]) > 0)  # a subsequence, in order
        assert_collision_free(g, short.path)


def test_the_shortcut_holds_the_climb_bound_in_3d():
    from search.rdp import shortcut

    g = OccupancyGrid(np.zeros((4, 14, 12), bool))
    # out along y and back, climbing at 10 deg all the way: every chord across the turn climbs
    # steeper than that (the same rise over less ground), so the turn must stay
    y = np.concatenate([np.arange(1.5, 11.6, 1.0), np.arange(10.5, 1.4, -1.0)])
    z = 1.5 + np.tan(np.radians(10)) * np.arange(len(y))
    path = np.column_stack([np.full_like(y, 1.5), y, z])
    out = shortcut(g, path, np.radians(10))
    d = np.diff(out, axis=0)
    assert (np.abs(d[:, 2]) <= np.tan(np.radians(10)) * np.hypot(d[:, 0], d[:, 1]) + 1e-9).all()
    assert len(out) == 3 and np.allclose(out[1], [1.5, 11.5, z[10]])
    assert len(shortcut(g, path, None)) == 2  # without the bound the chord goes straight up


def test_pso_follows_a_ring_by_default_and_the_global_best_on_request(warehouse_world):
    g = warehouse_world.grid.layer(1.0)
    ring = plan(g, (5, 5, 1), (95, 95, 1), "pso", seed=3)
    star = plan(g, (5, 5, 1), (95, 95, 1), "pso", seed=3, neighbours=0)
    wide = plan(g, (5, 5, 1), (95, 95, 1), "pso", seed=3, neighbours=1000)  # clipped to 19 a side (39 of the 40)
    assert not np.array_equal(ring.path, star.path)
    assert np.array_equal(wide.path, plan(g, (5, 5, 1), (95, 95, 1), "pso", seed=3, neighbours=19).path)
