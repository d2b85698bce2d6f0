"""A* through search.plan: exact against Dijkstra on the move graph and the Moving AI optima."""

import numpy as np
import pytest

from search import NoPathError, OccupancyGrid, SearchResult, algorithms, plan
from search.graph import shortest_length

from .movingai import MOVINGAI, needs_movingai, read_3dmap, read_3dscen, read_map, read_scen


@pytest.mark.parametrize("seed", range(32))
def test_astar_equals_dijkstra_on_random_grids(seed, random_query):
    rng = np.random.default_rng(seed)
    shape = [(30, 24, 1), (12, 10, 8)][seed % 2]
    occ, s, t = random_query(rng, shape, 0.25 + 0.1 * (seed % 3))
    g = OccupancyGrid(occ, resolution=0.5, origin=(3.0, -1.0, 2.0))
    for cut in (False, True):
        ref = shortest_length(occ, s, t, corner_cutting=cut)
        if np.isinf(ref):
            with pytest.raises(NoPathError):
                plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", corner_cutting=cut)
            continue
        res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", corner_cutting=cut)
        assert res.length == pytest.approx(ref * 0.5, abs=1e-9)
        # every step is a legal move between free cells
        steps = np.diff(res.cells, axis=0)
        assert (np.abs(steps).max(axis=1) == 1).all()
        assert not occ[tuple(res.cells.T)].any()
        assert np.allclose(res.path[0], g.cell_to_world(s)) and np.allclose(res.path[-1], g.cell_to_world(t))


@pytest.mark.parametrize("connectivity, level", [(4, 1), (8, 2)])
def test_connectivity_on_2d_maps(connectivity, level, random_query):
    rng = np.random.default_rng(99)
    occ, s, t = random_query(rng, (20, 20, 1), 0.2)
    g = OccupancyGrid(occ)
    res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", connectivity=connectivity)
    assert (np.abs(np.diff(res.cells, axis=0)).sum(axis=1) <= level).all()
    if connectivity == 4:
        assert res.length == pytest.approx(np.abs(np.diff(res.cells, axis=0)).sum())


def _sample(rows, n, seed=0):
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(rows), size=min(n, len(rows)), replace=False)
    return [rows[i] for i in sorted(idx)]


@needs_movingai
@pytest.mark.parametrize(
    "map_name, scen_name",
    [
        ("maze512-32-9.map", "maze512-32-9.map.scen"),
        ("Boston_2_256.map", "Boston_2_256.map.scen"),
        ("random-32-32-20.map", "random-32-32-20-random-1.scen"),
        ("warehouse-10-20-10-2-1.map", "warehouse-10-20-10-2-1-random-1.scen"),
    ],
)
def test_astar_matches_published_optima_2d(map_name, scen_name):
    g = OccupancyGrid(read_map(MOVINGAI / map_name))
    rows = read_scen(MOVINGAI / scen_name)
    for (sx, sy), (gx, gy), optimum in _sample(rows, 25) + [max(rows, key=lambda r: r[2])]:
        res = plan(g, g.cell_to_world((sx, sy, 0)), g.cell_to_world((gx, gy, 0)), "astar")
        assert res.length == pytest.approx(optimum, abs=1e-4), (sx, sy, gx, gy)


@needs_movingai
def test_astar_matches_published_optima_3d():
    g = OccupancyGrid(read_3dmap(MOVINGAI / "A1.3dmap"))
    rows = read_3dscen(MOVINGAI / "A1.3dmap.3dscen")
    short = [r for r in rows if r[2] < 150]  # keep the test quick: short queries from across the file
    for s, t, optimum in _sample(short, 20, seed=1):
        res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar")
        assert res.length == pytest.approx(optimum, abs=1e-4), (s, t)


def test_plan_validates_its_query():
    occ = np.zeros((10, 10, 1), bool)
    occ[5, 5, 0] = True
    g = OccupancyGrid(occ)
    assert "astar" in algorithms()
    with pytest.raises(ValueError, match=r"algorithm: unknown 'a_star' \(valid: .*astar"):
        plan(g, (0.5, 0.5, 0), (9.5, 9.5, 0), "a_star")
    with pytest.raises(TypeError, match=r"corner_cuting: not an option of astar"):
        plan(g, (0.5, 0.5, 0), (9.5, 9.5, 0), "astar", corner_cuting=True)
    with pytest.raises(ValueError, match=r"start \[5.5, 5.5, 0.0\] is inside an obstacle \(cell \(5, 5, 0\)"):
        plan(g, (5.5, 5.5, 0), (9.5, 9.5, 0), "astar")
    with pytest.raises(ValueError, match=r"goal \[12.0, 1.0, 0.0\] is outside the world"):
        plan(g, (0.5, 0.5, 0), (12, 1, 0), "astar")
    with pytest.raises(ValueError, match=r"connectivity: 26 is not valid on a 2-D map \(valid: 4, 8\)"):
        plan(g, (0.5, 0.5, 0), (9.5, 9.5, 0), "astar", connectivity=26)
    wall = np.zeros((10, 10, 1), bool)
    wall[4, :, 0] = True
    with pytest.raises(NoPathError, match="no path from start"):
        plan(OccupancyGrid(wall), (0.5, 0.5, 0), (9.5, 9.5, 0), "astar")


def test_result_keeps_exact_endpoints_and_is_reproducible():
    g = OccupancyGrid(np.zeros((10, 10, 1), bool))
    res = plan(g, (0.2, 0.3, 0), (9.9, 9.1, 0), "astar")
    assert isinstance(res, SearchResult) and res.status == "success" and res.algorithm == "astar"
    assert np.allclose(res.path[0], [0.2, 0.3, 0.5]) and np.allclose(res.path[-1], [9.9, 9.1, 0.5])
    assert np.allclose(res.path[1], [0.5, 0.5, 0.5])  # the start cell's centre follows the start
    again = plan(g, (0.2, 0.3, 0), (9.9, 9.1, 0), "astar")
    assert np.array_equal(res.path, again.path) and res.nodes_expanded == again.nodes_expanded
    assert res.options == {"connectivity": None, "corner_cutting": False, "unit_cost": False}


def _axis_graph_length(occ, s, t):
    """Oracle: scipy's Dijkstra on the 4- (2-D) or 6-connected (3-D) graph of free cells."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    idx = np.arange(occ.size).reshape(occ.shape)
    rows, cols = [], []
    for ax in range(3):
        if occ.shape[ax] < 2:
            continue
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        free = ~occ[tuple(a)] & ~occ[tuple(b)]
        rows.append(idx[tuple(a)][free])
        cols.append(idx[tuple(b)][free])
    r, c = np.concatenate(rows), np.concatenate(cols)
    g = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(occ.size, occ.size))
    d = dijkstra(g, directed=False, indices=idx[tuple(s)])
    return d[idx[tuple(t)]]


@pytest.mark.parametrize("seed", range(12))
def test_axis_connected_search_is_optimal_against_scipy(seed, random_query):
    # 4-connected in 2-D, 6-connected in 3-D: every move costs 1, so the bucket-queue kernel
    # with the Manhattan heuristic
    shape = [(30, 24, 1), (12, 10, 6)][seed % 2]
    occ, s, t = random_query(2000 + seed, shape, 0.25)
    g = OccupancyGrid(occ)
    ref = _axis_graph_length(occ, s, t)
    conn = 4 if g.is_2d else 6
    if not np.isfinite(ref):
        with pytest.raises(NoPathError):
            plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", connectivity=conn)
        return
    res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", connectivity=conn)
    assert res.length == pytest.approx(ref, abs=1e-9)
    assert (np.abs(np.diff(res.cells, axis=0)).sum(axis=1) == 1).all()


@pytest.mark.parametrize("seed", range(12))
def test_unit_cost_search_takes_the_fewest_moves_against_scipy(seed, random_query):
    # pyastar2d's diagonal problem (every move costs 1, corners may be cut) and its variants:
    # the number of moves equals scipy's Dijkstra on the same move graph with unit weights
    from scipy.sparse.csgraph import dijkstra

    from search.graph import move_graph

    shape = [(30, 24, 1), (12, 10, 6)][seed % 2]
    occ, s, t = random_query(3000 + seed, shape, 0.3)
    g = OccupancyGrid(occ)
    idx = np.arange(occ.size).reshape(occ.shape)
    for cut in (True, False):
        graph = move_graph(occ, corner_cutting=cut)
        graph.data[:] = 1.0
        ref = dijkstra(graph, indices=idx[tuple(s)])[idx[tuple(t)]]
        if not np.isfinite(ref):
            with pytest.raises(NoPathError):
                plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", corner_cutting=cut, unit_cost=True)
            continue
        res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar", corner_cutting=cut, unit_cost=True)
        assert len(res.cells) - 1 == ref
        assert (np.abs(np.diff(res.cells, axis=0)).max(axis=1) == 1).all() and not occ[tuple(res.cells.T)].any()
