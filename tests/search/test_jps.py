"""jps: the same lengths as Dijkstra on the same move graph, with far fewer expansions on open maps."""

import numpy as np
import pytest

from search import NoPathError, OccupancyGrid, plan
from search.graph import shortest_length

from .checks import assert_collision_free
from .movingai import MOVINGAI, needs_movingai, read_map, read_scen


@pytest.mark.parametrize("seed", range(36))
def test_jps_equals_dijkstra_on_random_grids(seed):
    rng = np.random.default_rng(500 + seed)
    shape = [(31, 23, 1), (12, 10, 8)][seed % 2]
    occ = rng.random(shape) < 0.15 + 0.1 * (seed % 3)
    free = np.argwhere(~occ)
    s, t = free[rng.integers(len(free))], free[rng.integers(len(free))]
    g = OccupancyGrid(occ, resolution=2.0, origin=(-4.0, 1.0, 0.0))
    for cut in (False, True):
        ref = shortest_length(occ, s, t, corner_cutting=cut)
        if np.isinf(ref):
            with pytest.raises(NoPathError):
                plan(g, g.cell_to_world(s), g.cell_to_world(t), "jps", corner_cutting=cut)
            continue
        res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "jps", corner_cutting=cut)
        assert res.length == pytest.approx(2.0 * ref, abs=1e-9)
        steps = np.abs(np.diff(res.cells, axis=0))
        assert (steps.max(axis=1) == 1).all() and not occ[tuple(res.cells.T)].any()
        if not cut:
            assert_collision_free(g, res.path)


@pytest.mark.parametrize("shape, density", [((120, 90, 1), 0.01), ((40, 40, 12), 0.001)])
def test_jps_expands_far_fewer_nodes_on_open_maps(shape, density):
    """Open space with a wall across the middle that leaves a gap at one end: A* floods the
    region in front of the wall, JPS jumps across it."""
    rng = np.random.default_rng(1)
    occ = rng.random(shape) < density
    occ[shape[0] // 2, : shape[1] - 4, :] = True
    s = (1, 1, 0 if shape[2] == 1 else 1)
    t = (shape[0] - 2, shape[1] - 3, 0 if shape[2] == 1 else shape[2] - 2)
    occ[s] = occ[t] = False
    g = OccupancyGrid(occ)
    a = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar")
    j = plan(g, g.cell_to_world(s), g.cell_to_world(t), "jps")
    assert j.length == pytest.approx(a.length)
    assert j.nodes_expanded * 5 < a.nodes_expanded


@needs_movingai
@pytest.mark.parametrize("name", sorted(p.name for p in MOVINGAI.glob("*.map.scen")) if MOVINGAI.exists() else [])
def test_jps_matches_movingai_optima(name):
    scen = read_scen(MOVINGAI / name)
    occ = read_map(MOVINGAI / name.replace(".scen", ""))
    g = OccupancyGrid(occ)
    rows = scen[:: max(1, len(scen) // 12)][:12] + [max(scen, key=lambda r: r[-1])]
    for (sx, sy), (gx, gy), opt in rows:
        res = plan(g, g.cell_to_world((sx, sy, 0)), g.cell_to_world((gx, gy, 0)), "jps")
        assert res.length == pytest.approx(opt, abs=1e-4), (sx, sy, gx, gy)
