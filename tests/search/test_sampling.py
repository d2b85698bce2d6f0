"""The sampling planners through OMPL: RRT*, Informed RRT* and any OMPL planner by name, each
checked independently of OMPL (dense sampling on the occupancy array, the query's own points,
the same seed twice, a walled-off goal, more iterations giving shorter paths)."""

import numpy as np
import pytest

from constraints import InputError, InputTypeError, Limits, NoPathError
from search import OccupancyGrid, plan

from .checks import assert_collision_free

pytest.importorskip("ompl")

PLANNERS = [("rrt_star", {}), ("informed_rrt_star", {}), ("ompl", {"planner": "BITstar"}),
            ("ompl", {"planner": "RRTConnect"})]


def _free_query(random_query, seed, shape, density):
    """A random grid whose start and goal cells are connected (so a path exists)."""
    from search.graph import shortest_length

    for k in range(50):
        occ, s, t = random_query(seed * 100 + k, shape, density)
        if np.isfinite(shortest_length(occ, s, t)) and np.abs(s - t).sum() > 4:
            return occ, s, t
    raise AssertionError("no connected query")


@pytest.mark.parametrize("alg, opts", PLANNERS)
@pytest.mark.parametrize("seed", range(4))
def test_paths_start_and_end_at_the_query_and_every_segment_is_in_sight(alg, opts, seed, random_query):
    shape = [(30, 24, 1), (14, 12, 6)][seed % 2]
    occ, s, t = _free_query(random_query, 700 + seed, shape, 0.2)
    g = OccupancyGrid(occ, resolution=0.5, origin=(1.0, -2.0, 0.0))
    a, b = g.cell_to_world(s) + 0.05, g.cell_to_world(t) - 0.05  # off-centre points
    lim = Limits(h_min=0.0, h_max=3.0, gamma_max_deg=90)  # the oracle connects without a climb bound
    res = plan(g, a, b, alg, iterations=3000, seed=seed, limits=lim, **opts)
    assert np.allclose(res.path[0], g.to_units(a) * 0.5 + g.origin) and np.allclose(res.path[-1], g.to_units(b) * 0.5 + g.origin)
    assert_collision_free(g, res.path)
    assert res.nodes_expanded >= 2 and res.algorithm == alg


@pytest.mark.parametrize("alg, opts", PLANNERS)
def test_the_same_seed_and_iterations_give_the_same_path(alg, opts):
    occ = np.zeros((40, 40, 1), bool)
    occ[18:22, 0:30, 0] = True
    g = OccupancyGrid(occ)
    runs = [plan(g, (2.5, 2.5), (37.5, 2.5), alg, iterations=800, seed=seed, **opts).path for seed in (3, 3, 4)]
    assert np.array_equal(runs[0], runs[1])
    assert alg == "ompl" and opts["planner"] == "RRTConnect" or not np.array_equal(runs[0], runs[2])


@pytest.mark.parametrize("alg, opts", PLANNERS)
def test_a_walled_off_goal_is_no_path_within_the_time_limit(alg, opts):
    import time

    occ = np.zeros((20, 20, 1), bool)
    occ[10, :, 0] = True
    t0 = time.perf_counter()
    with pytest.raises(NoPathError, match="no path"):
        plan(OccupancyGrid(occ), (2.5, 2.5), (17.5, 2.5), alg, time_limit_s=0.2, **opts)
    assert time.perf_counter() - t0 < 5.0  # the limit, plus OMPL's setup and a first compile


def _two_walls():
    """A 60 x 40 map with two staggered walls: the shortest path weaves between them."""
    occ = np.zeros((60, 40, 1), bool)
    occ[20:24, 0:30, 0] = True
    occ[38:42, 10:40, 0] = True
    return OccupancyGrid(occ)


@pytest.mark.parametrize("alg", ["rrt_star", "informed_rrt_star"])
def test_more_iterations_give_shorter_paths(alg):
    g = _two_walls()
    med = {}
    for n in (300, 3000):
        lengths = [plan(g, (2.5, 2.5), (57.5, 37.5), alg, iterations=n, seed=seed).length for seed in range(7)]
        med[n] = float(np.median(lengths))
    assert med[3000] < med[300], med


@pytest.mark.parametrize("alg", ["rrt_star", "informed_rrt_star"])
def test_a_longer_time_limit_gives_shorter_paths(alg):
    # what a user of the time limit sees (not reproducible run by run, so compared as medians
    # over seeds; 20x the time is thousands more samples on any machine)
    g = _two_walls()
    med = {}
    for limit in (0.02, 0.4):
        lengths = [plan(g, (2.5, 2.5), (57.5, 37.5), alg, time_limit_s=limit, seed=seed).length for seed in range(5)]
        med[limit] = float(np.median(lengths))
    assert med[0.4] < med[0.02], med


def test_options_are_named_when_wrong():
    g = OccupancyGrid(np.zeros((10, 10, 1), bool))
    with pytest.raises(InputError, match=r"planner: unknown OMPL planner 'RRTstarr' \(valid: .*BITstar"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "ompl", planner="RRTstarr")
    with pytest.raises(InputTypeError, match=r"planner_params.rnage: not a parameter of RRTstar .*range"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "rrt_star", planner_params={"rnage": 2.0})
    with pytest.raises(InputError, match="time_limit_s"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "rrt_star", time_limit_s=0)
    res = plan(g, (0.5, 0.5), (9.5, 9.5), "rrt_star", planner_params={"range": 2.0}, iterations=300)
    assert np.abs(np.diff(res.path, axis=0)).max() <= 2.0 + 1e-9  # the range reached OMPL


def test_in_3d_the_band_bounds_the_states_and_the_climb_bound_every_motion():
    g = OccupancyGrid(np.zeros((20, 20, 10), bool))
    lim = Limits(h_min=2.0, h_max=6.0, gamma_max_deg=20)
    res = plan(g, (1.5, 1.5, 2.5), (18.5, 18.5, 5.5), "rrt_star", iterations=2000, limits=lim)
    assert res.path[:, 2].min() >= 2.0 - 1e-9 and res.path[:, 2].max() <= 6.0 + 1e-9
    d = np.diff(res.path, axis=0)
    assert (np.abs(d[:, 2]) <= np.tan(np.radians(20)) * np.hypot(d[:, 0], d[:, 1]) + 1e-9).all()
