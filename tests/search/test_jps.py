"""jps: the same lengths as Dijkstra on the same move graph, with far fewer expansions on open maps."""

import numpy as np
import pytest

from search import NoPathError, OccupancyGrid, plan
from search.graph import shortest_length

from .checks import assert_collision_free
from .movingai import MOVINGAI, needs_movingai, read_map, read_scen


@pytest.mark.parametrize("seed", range(36))
def test_jps_equals_dijkstra_on_random_grids(seed, random_query):
    rng = np.random.default_rng(500 + seed)
    shape = [(31, 23, 1), (12, 10, 8)][seed % 2]
    occ, s, t = random_query(rng, shape, 0.15 + 0.1 * (seed % 3))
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


def test_jps_tables_are_per_move_set_whatever_ran_first():
    """improved_astar(jps=True) in 3-D builds its moves in another order than jps does; each must
    still equal Dijkstra when the other ran first in the same process."""
    from constraints import Limits

    rng = np.random.default_rng(21)
    lim = Limits(h_min=0.0, h_max=100.0, gamma_max_deg=90)
    for _ in range(6):
        occ = rng.random((14, 12, 8)) < 0.1
        free = np.argwhere(~occ)
        s, t = free[rng.integers(len(free))], free[rng.integers(len(free))]
        ref = shortest_length(occ, s, t)
        if np.isinf(ref):
            continue
        g = OccupancyGrid(occ)
        a = plan(g, g.cell_to_world(s), g.cell_to_world(t), "improved_astar", jps=True, lam=0.0, limits=lim)
        b = plan(g, g.cell_to_world(s), g.cell_to_world(t), "jps")
        assert b.length == pytest.approx(ref, abs=1e-9)
        assert a.length == pytest.approx(ref, abs=1e-9)


def test_2d_straight_jump_rule_equals_the_general_pruning_rule():
    """Every 3 x 3 neighbourhood and straight move: the fast 2-D forced-neighbour test agrees
    with Harabor's definition evaluated by the local Dijkstra."""
    import itertools

    from search.jps import _kept, _tables
    from search.moves import move_set

    moves = move_set(True, False)
    natural, _, _ = _tables(moves, False, True)
    memo = np.full((1 << 14, 2), -1, np.int64)
    straight = [m for m, d in enumerate(moves.offsets) if np.abs(d).sum() == 1]
    for bits in itertools.product((False, True), repeat=8):
        ring = iter(bits)
        occ = np.zeros((3, 3, 1), bool)
        for dx, dy in itertools.product((-1, 0, 1), repeat=2):
            if (dx, dy) != (0, 0):
                occ[1 + dx, 1 + dy, 0] = next(ring)
        for m in straight:
            dx, dy = moves.offsets[m, :2]
            if occ[1 - dx, 1 - dy, 0]:
                continue  # the parent must be free
            _, forced = _kept(occ, 1, 1, 0, m, moves.offsets, natural, memo, False, len(moves))
            px, py = abs(dy), abs(dx)
            fast = any(occ[1 - dx + sg * px, 1 - dy + sg * py, 0] and not occ[1 + sg * px, 1 + sg * py, 0] for sg in (-1, 1))
            assert forced == fast, (bits, m)
