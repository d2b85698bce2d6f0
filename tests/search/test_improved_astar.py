"""improved_astar: exact against a Dijkstra over (cell, incoming move) states; the filters."""

import math

import numpy as np
import pytest

from constraints import InputError, Limits, UnreachablePointError
from search import NoPathError, OccupancyGrid, plan
from search.graph import shortest_length, turn_state_objective
from search.improved_astar import turn_astar_cells
from search.moves import move_set, turn_costs

from .checks import assert_collision_free, turn_objective


@pytest.fixture(params=["default", "switched at once"])
def column_switch(request, monkeypatch):
    """The exact search as configured, and with the columns' distances in its heuristic from
    its first expansion (what a long search switches to)."""
    import search.improved_astar as ia

    if request.param != "default":
        monkeypatch.setattr(ia, "MASK_COST", 1e-9)
        monkeypatch.setattr(ia, "COLUMN_SWITCH", 1e-9)
    return request.param


@pytest.mark.parametrize("seed", range(36))
def test_exact_mode_equals_dijkstra_over_direction_states(seed, column_switch):
    rng = np.random.default_rng(100 + seed)
    is_2d = seed % 2 == 0
    shape = (13, 11, 1) if is_2d else (8, 7, 4)
    occ = rng.random(shape) < rng.uniform(0.1, 0.35)
    free = np.argwhere(~occ)
    s, t = free[rng.integers(len(free))], free[rng.integers(len(free))]
    gamma = None if is_2d else math.radians([30, 40, 60, 90, 20, 15][(seed // 2) % 6])
    moves = move_set(is_2d, False, None, gamma)
    turn = turn_costs(moves, [0.0, 0.3, 1.0, 4.0][seed % 4], 0.5, ["cosine", "step"][(seed // 4) % 2])
    cells, obj, _ = turn_astar_cells(occ, s, t, moves, turn, None, rng.uniform(0.3, 1.0))
    ref = turn_state_objective(occ, s, t, moves.offsets, turn)
    if np.isinf(ref):
        assert len(cells) == 0
        return
    assert obj == pytest.approx(ref, rel=1e-12, abs=1e-12)
    # the returned cells realise that objective
    steps = np.diff(cells, axis=0)
    idx = [int(np.flatnonzero((moves.offsets == d).all(axis=1))[0]) for d in steps]
    length = moves.cost[idx].sum()
    pen = sum(turn[a, b] for a, b in zip([len(moves)] + idx[:-1], idx))
    assert length + pen == pytest.approx(obj, rel=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_the_columns_distances_are_a_consistent_heuristic(seed):
    """For every legal move between cells of the band, the columns' distance to the goal falls
    by at most the move's cost (so the exact search stays exact when it takes them in), on
    seeded grids, under climb bounds down to 10 deg, with and without corner cutting."""
    from search.improved_astar import _column_distances
    from search.moves import column_edges, move_free

    rng = np.random.default_rng(300 + seed)
    shape = (12, 10, 4)
    occ = rng.random(shape) < rng.uniform(0.15, 0.4)
    allowed = np.ones(shape[2], bool)
    allowed[rng.integers(shape[2])] = seed % 3 != 0  # sometimes a level outside the band
    moves = move_set(False, bool(seed % 2), None, math.radians([30, 15, 10, 45, 90, 20][seed % 6]))
    col_off, col_w = column_edges(moves)
    free2 = (~occ[:, :, allowed]).any(axis=2)
    free = np.argwhere(~occ & allowed[None, None, :])
    t = free[rng.integers(len(free))]
    h = _column_distances(free2, t[0], t[1], col_off, col_w).reshape(shape[:2])
    checked = 0
    for i, j, k in free:
        for m in range(len(moves)):
            i2, j2, k2 = np.array([i, j, k]) + moves.offsets[m]
            if not (0 <= i2 < shape[0] and 0 <= j2 < shape[1] and 0 <= k2 < shape[2] and allowed[k2]):
                continue
            if move_free(occ, i, j, k, m, moves.guards, moves.guard_start):
                assert h[i, j] <= moves.cost[m] + h[i2, j2] + 1e-12, (seed, m)
                checked += 1
    assert checked > 100


def test_the_columns_heuristic_cuts_the_states_a_search_out_of_a_cup_expands():
    """From inside a cup whose bottom faces the goal the octile heuristic floods the cup before
    the way round: switched to the columns' distances, the search expands fewer states for
    the same objective."""
    import search.improved_astar as ia

    occ = np.zeros((60, 60, 1), bool)
    occ[40, 10:51] = occ[20:41, 10] = occ[20:41, 50] = True  # the cup, open to -x
    moves = move_set(True)
    turn = turn_costs(moves, 1.0, 0.5)
    old = ia.COLUMN_SWITCH, ia.MASK_COST
    try:
        ia.COLUMN_SWITCH = 1e9
        never = ia.turn_astar_cells(occ, (30, 30, 0), (55, 30, 0), moves, turn)
        ia.COLUMN_SWITCH, ia.MASK_COST = 1e-9, 1e-9
        switched = ia.turn_astar_cells(occ, (30, 30, 0), (55, 30, 0), moves, turn)
    finally:
        ia.COLUMN_SWITCH, ia.MASK_COST = old
    assert switched[1] == pytest.approx(never[1], rel=1e-12)
    assert switched[2] < 0.6 * never[2], (switched[2], never[2])


@pytest.mark.parametrize("seed", range(40))
def test_switching_at_any_expansion_keeps_the_search_exact(seed, monkeypatch):
    """The columns' distances taken in after a seeded number of expansions (the open states
    keyed anew there) give the objective of the search that never takes them, on seeded 3-D
    grids with bands, climb bounds and corner cutting."""
    import search.improved_astar as ia

    rng = np.random.default_rng(700 + seed)
    shape = tuple(int(v) for v in rng.integers(6, 14, 2)) + (int(rng.integers(2, 5)),)
    occ = rng.random(shape) < rng.uniform(0.1, 0.4)
    allowed = rng.random(shape[2]) < 0.8
    allowed[rng.integers(shape[2])] = True
    free = np.argwhere(~occ & allowed[None, None, :])
    if len(free) < 2:
        return
    s, t = free[rng.integers(len(free))], free[rng.integers(len(free))]
    moves = move_set(False, bool(rng.integers(2)), None, math.radians(float(rng.choice([10, 20, 30, 45, 90]))))
    turn = turn_costs(moves, float(rng.uniform(0, 5)), 0.5)
    monkeypatch.setattr(ia, "COLUMN_SWITCH", 1e9)
    never = turn_astar_cells(occ, s, t, moves, turn, allowed)
    monkeypatch.setattr(ia, "MASK_COST", 1e-9)  # the columns counted at the first expansion
    n_free = int((~occ & allowed[None, None, :]).any(axis=2).sum())
    at = int(rng.integers(1, max(2, never[2])))  # switch after this many expansions
    monkeypatch.setattr(ia, "COLUMN_SWITCH", (at - 0.5) * len(moves) / (n_free * len(ia.column_edges(moves)[1])))
    switched = turn_astar_cells(occ, s, t, moves, turn, allowed)
    assert np.isinf(never[1]) == np.isinf(switched[1])
    if np.isfinite(never[1]):
        assert switched[1] == pytest.approx(never[1], rel=1e-12, abs=1e-12)


def test_move_set_under_the_paper_climb_bound():
    m = move_set(False, False, None, math.radians(30))
    climbs = m.offsets[m.offsets[:, 2] != 0]
    assert len(m) == 8 + 32 and len(climbs) == 32
    gamma = np.degrees(np.arctan2(np.abs(climbs[:, 2]), np.hypot(climbs[:, 0], climbs[:, 1])))
    assert gamma.max() <= 30 and gamma.min() == pytest.approx(np.degrees(np.arctan(1 / math.sqrt(8))))
    assert not m.lattice
    full = move_set(False, False, None, math.radians(90))
    assert len(full) == 26 and full.lattice
    assert len(move_set(True)) == 8 and len(move_set(True, level=1)) == 4


def test_no_band_unless_the_limits_give_one():
    """Without limits the search has the paper's climb bound and range but no altitude band
    (the grid's own extent bounds it); a band in the limits refuses a goal outside it."""
    grid = OccupancyGrid(np.zeros((8, 8, 6), bool))
    res = plan(grid, (0.5, 0.5, 0.5), (7.5, 7.5, 5.5), "improved_astar")
    assert np.allclose(res.path[-1], (7.5, 7.5, 5.5))
    with pytest.raises(UnreachablePointError, match=r"goal .*outside the altitude band \[0.5, 4.5\]"):
        plan(grid, (0.5, 0.5, 0.5), (7.5, 7.5, 5.5), "improved_astar", limits=Limits(h_min=0.5, h_max=4.5))


def _tower_world():
    """20 x 20 x 6 m, 1 m cells: a wall across y with a gap only at the top two levels."""
    occ = np.zeros((20, 20, 6), bool)
    occ[:, 9:11, :4] = True
    return OccupancyGrid(occ, resolution=1.0)


def test_altitude_band_and_climb_bound_hold_on_every_move():
    g = _tower_world()
    lim = Limits(h_min=0.5, h_max=5.5)
    res = plan(g, (10.5, 2.5, 0.5), (10.5, 17.5, 0.5), "improved_astar", limits=lim)
    c = res.path[1:-1]
    assert (c[:, 2] >= 0.5).all() and (c[:, 2] <= 5.5).all()
    d = np.diff(res.cells, axis=0).astype(float)
    climb = np.degrees(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))
    assert climb.max() <= 30 + 1e-9
    assert res.cells[:, 2].max() >= 4  # it had to climb over the wall
    assert_collision_free(g, res.path)
    # a band below the gap leaves no way over
    with pytest.raises(NoPathError, match="altitude band"):
        plan(g, (10.5, 2.5, 0.5), (10.5, 17.5, 0.5), "improved_astar", limits=Limits(h_min=0.5, h_max=3.5))


def test_start_outside_the_altitude_band_is_named():
    g = _tower_world()
    with pytest.raises(UnreachablePointError, match=r"start .*altitude 5.5 m.*\[0.5, 4.5\]") as e:
        plan(g, (10.5, 2.5, 5.5), (10.5, 17.5, 0.5), "improved_astar", limits=Limits(h_min=0.5, h_max=4.5))
    assert isinstance(e.value, ValueError) and e.value.field == "start"


def test_lam_zero_is_shortest_and_turn_penalty_never_worsens_the_objective():
    rng = np.random.default_rng(7)
    for _ in range(10):
        occ = rng.random((40, 30)) < 0.3
        occ[0, 0] = occ[-1, -1] = False
        g = OccupancyGrid(occ, resolution=2.0)
        s, t = g.cell_to_world((0, 0, 0)), g.cell_to_world((39, 29, 0))
        ref = shortest_length(occ, (0, 0), (39, 29))
        if np.isinf(ref):
            continue
        r0 = plan(g, s, t, "improved_astar", lam=0.0)
        assert r0.length == pytest.approx(2.0 * ref)
        exact = plan(g, s, t, "improved_astar", lam=2.0)
        greedy = plan(g, s, t, "improved_astar", lam=2.0, exact=False)
        astar = plan(g, s, t, "astar")
        j = [turn_objective(r.path, 2.0, 2.0, 0.5) for r in (exact, greedy, astar)]
        assert j[0] <= j[1] + 1e-9 and j[0] <= j[2] + 1e-9
        assert exact.length >= astar.length - 1e-9


def test_variable_step_paths_are_collision_free_and_reach_the_goal():
    rng = np.random.default_rng(3)
    for seed in range(8):
        occ = rng.random((60, 50)) < 0.2
        occ[:3, :3] = occ[-3:, -3:] = False
        g = OccupancyGrid(occ, resolution=1.0)
        try:
            res = plan(g, (1.5, 1.5), (58.5, 48.5), "improved_astar", variable_step=True, step_divisor=[2, 5][seed % 2])
        except NoPathError:
            continue
        assert_collision_free(g, res.path)
        assert np.abs(np.diff(res.cells, axis=0)).max() > 1  # long steps were taken
        assert np.allclose(res.path[-1], (58.5, 48.5, 0.5))


def test_range_bound_replans_then_fails_with_status_range():
    rng = np.random.default_rng(2)
    occ = rng.random((40, 30)) < 0.25
    occ[0, 0] = occ[-1, -1] = False
    g = OccupancyGrid(occ)
    s, t = (0.5, 0.5), (39.5, 29.5)
    smooth = plan(g, s, t, "improved_astar", lam=20.0)
    short = plan(g, s, t, "improved_astar", lam=0.0)
    assert smooth.length > short.length + 1.0  # on this draw the penalty buys a longer, straighter path
    lim = Limits(range_max=(smooth.length + short.length) / 2)
    res = plan(g, s, t, "improved_astar", lam=20.0, limits=lim)
    assert res.length <= lim.range_max and res.info["replans"] and res.info["lam_used"] < 20.0
    # a re-planned path is the least objective at a smaller lam: not offered to the way back
    assert res.info["global_cells"] is None and smooth.info["global_cells"] is not None
    with pytest.raises(NoPathError) as e:
        plan(g, s, t, "improved_astar", limits=Limits(range_max=short.length - 1.0))
    assert e.value.status == "range" and "range bound" in e.value.reason


def test_jps_option_errors_name_the_cause():
    g2 = OccupancyGrid(np.zeros((10, 10), bool))
    with pytest.raises(ValueError, match="connectivity"):
        plan(g2, (0.5, 0.5), (9.5, 9.5), "improved_astar", jps=True, connectivity=4)
    g3 = OccupancyGrid(np.zeros((10, 10, 5), bool))
    with pytest.raises(ValueError, match="gamma_max_deg=90"):
        plan(g3, (0.5, 0.5, 0.5), (9.5, 9.5, 0.5), "improved_astar", jps=True, limits=Limits(gamma_max_deg=45))


def test_bad_option_values_are_named():
    g = OccupancyGrid(np.zeros((10, 10), bool))
    s, t = (0.5, 0.5), (9.5, 9.5)
    for alg, opts, match in [
        ("apf", {"max_iter": -5}, "max_iter"), ("enhanced_apf", {"seed": None}, "seed"),
        ("enhanced_apf", {"patience": 0}, "patience"), ("hybrid", {"influence": 0}, "influence"),
        ("hybrid", {"corner_radius": float("nan")}, "corner_radius"), ("hybrid", {"rdp_epsilon": -1}, "rdp_epsilon"),
        ("astar", {"connectivity": [8]}, "connectivity"), ("improved_astar", {"step_divisor": 0}, "step_divisor"),
        ("apf", {"eta": True}, "eta"),
    ]:
        with pytest.raises(ValueError, match=match):
            plan(g, s, t, alg, **opts)
    with pytest.raises(TypeError, match="exact"):
        plan(g, s, t, "improved_astar", exact="yes")
    assert plan(g, s, t, "improved_astar", lam=np.float32(1.0)).length > 0
    with pytest.raises(ValueError, match="gamma_max"):
        plan(OccupancyGrid(np.zeros((10, 10, 5), bool)), (0.5, 0.5, 0.5), (9.5, 9.5, 0.5), "improved_astar",
             limits=Limits(gamma_max_deg=2))


def test_bad_options_are_named():
    g = OccupancyGrid(np.zeros((10, 10), bool))
    with pytest.raises(ValueError, match="turn_kernel"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "improved_astar", turn_kernel="cubic")
    with pytest.raises(ValueError, match="lam"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "improved_astar", lam=-1)
    with pytest.raises(TypeError, match="lamda"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "improved_astar", lamda=1.0)
    with pytest.raises(TypeError, match="limits"):
        plan(g, (0.5, 0.5), (9.5, 9.5), "improved_astar", limits={"h_min": 0})
    g3 = OccupancyGrid(np.zeros((10, 10, 5), bool))
    with pytest.raises(ValueError, match="jps"):
        plan(g3, (0.5, 0.5, 0.5), (9.5, 9.5, 0.5), "improved_astar", jps=True)


def test_exact_mode_memory_guard(monkeypatch):
    import search.planners as planners

    monkeypatch.setattr(planners, "EXACT_STATE_BUDGET_BYTES", 1000)
    g = OccupancyGrid(np.zeros((30, 30), bool))
    with pytest.raises(ValueError, match="exact=False"):
        plan(g, (0.5, 0.5), (29.5, 29.5), "improved_astar")
    assert plan(g, (0.5, 0.5), (29.5, 29.5), "improved_astar", exact=False).length > 0


def test_same_query_same_path():
    rng = np.random.default_rng(11)
    occ = rng.random((50, 50)) < 0.3
    i = np.arange(50)
    occ[i, i] = occ[np.minimum(i + 1, 49), i] = False  # a staircase keeps the goal reachable
    g = OccupancyGrid(occ)
    a = plan(g, (0.5, 0.5), (49.5, 49.5), "improved_astar")
    b = plan(g, (0.5, 0.5), (49.5, 49.5), "improved_astar")
    assert np.array_equal(a.path, b.path)


@pytest.mark.parametrize("kernel", ["cosine", "step"])
def test_the_turn_table_is_eq_22_between_every_pair_of_moves_and_a_copy_each_time(kernel):
    """turn[a, b] = lam k f(theta_ab) (Eq. 22: f = 1 - cos; Eq. 10: the step), theta the angle
    between the moves' directions, the start's row 0; the table is made once per move set and
    weights, so each call must hand out its own copy."""
    moves = move_set(False, False, None, math.radians(30.0))
    u = moves.offsets / np.linalg.norm(moves.offsets, axis=1)[:, None]
    for lam, k in ((1.0, 0.5), (0.3, 2.0)):
        turn = turn_costs(moves, lam, k, kernel)
        theta = np.arccos(np.clip(u @ u.T, -1.0, 1.0))
        f = 1.0 - np.cos(theta) if kernel == "cosine" else np.where(theta < 1e-6, 0.0, np.where(theta <= math.radians(60) + 1e-6, 0.5, 1.0))
        assert np.allclose(turn[:-1], lam * k * f, atol=1e-12) and not turn[-1].any()
        turn[:] = 99.0  # the caller's own copy
        assert np.allclose(turn_costs(moves, lam, k, kernel)[:-1], lam * k * f, atol=1e-12)


@pytest.mark.parametrize("seed", range(24))
def test_the_way_back_is_the_way_there_reversed_at_the_same_objective(seed):
    """reverse_of: the opposite query's cells reversed, taken without a search, have the
    objective a fresh search of this query finds (the oracle), on seeded 2-D and 3-D grids
    under climb bounds, turn weights and kernels; every step a legal move, the path free."""
    from search.moves import reversible

    rng = np.random.default_rng(500 + seed)
    is_2d = bool(rng.random() < 0.3)
    shape = (14, 12, 1) if is_2d else (10, 9, 4)
    occ = rng.random(shape) < rng.uniform(0.05, 0.3)
    free = np.argwhere(~occ)
    a, b = free[rng.integers(len(free))] + 0.5, free[rng.integers(len(free))] + 0.5
    if is_2d:
        a[2] = b[2] = 0.5
    grid = OccupancyGrid(occ)
    limits = None if is_2d else Limits(gamma_max_deg=float(rng.choice([20.0, 30.0, 45.0, 90.0])), h_min=0.0,
                                       h_max=float(shape[2]))
    opts = dict(lam=float(rng.choice([0.0, 0.7, 2.0])), turn_kernel=str(rng.choice(["cosine", "step"])), limits=limits,
                corner_cutting=bool(rng.random() < 0.3), adaptive_heuristic=bool(rng.random() < 0.3))
    try:
        there = plan(grid, a, b, "improved_astar", **opts)
    except NoPathError:
        return
    back = plan(grid, b, a, "improved_astar", reverse_of=there.info["global_cells"], **opts)
    fresh = plan(grid, b, a, "improved_astar", **opts)
    assert back.info.get("reversed") and back.nodes_expanded == 0
    assert np.array_equal(back.cells, there.cells[::-1])
    assert back.info["objective_cells"] == pytest.approx(fresh.info["objective_cells"], rel=1e-12, abs=1e-12)
    assert_collision_free(grid, back.path)
    moves = move_set(is_2d, opts["corner_cutting"], None, None if is_2d else math.radians(limits.gamma_max_deg))
    assert reversible(moves, turn_costs(moves, opts["lam"], 0.5, opts["turn_kernel"]))


def test_a_way_back_that_is_not_one_is_searched_or_refused():
    grid = OccupancyGrid(np.zeros((9, 9, 1), bool))
    a, b = np.array([0.5, 0.5, 0.5]), np.array([7.5, 6.5, 0.5])
    there = plan(grid, a, b, "improved_astar")
    with pytest.raises(InputError, match="reverse_of"):  # not from this query's goal to its start
        plan(grid, a, b, "improved_astar", reverse_of=there.info["global_cells"])
    with pytest.raises(InputError, match="reverse_of"):
        plan(grid, b, a, "improved_astar", reverse_of=[[1, 2]])
    occ = np.zeros((9, 9, 1), bool)
    occ[4, 2:8] = True  # the way there is blocked now: its reverse is not a path, so the search runs
    back = plan(OccupancyGrid(occ), b, a, "improved_astar", reverse_of=there.info["global_cells"])
    assert not back.info.get("reversed") and back.nodes_expanded > 0
    assert_collision_free(OccupancyGrid(occ), back.path)


def test_reversible_needs_every_moves_opposite_and_a_symmetric_turn_penalty():
    from search.moves import MoveSet, reversible

    moves = move_set(False, False, None, math.radians(30.0))
    turn = turn_costs(moves, 1.0, 0.5)
    assert reversible(moves, turn)
    skewed = turn.copy()
    skewed[0, 1] += 1e-9
    assert not reversible(moves, skewed)
    started = turn.copy()
    started[-1, 0] = 0.1  # a cost to the first move: the goal's end has none
    assert not reversible(moves, started)
    keep = np.flatnonzero(~(moves.offsets == [1, 0, 0]).all(axis=1))  # (1, 0, 0) gone, (-1, 0, 0) kept
    starts = moves.guard_start
    guards = np.concatenate([moves.guards[starts[m]:starts[m + 1]] for m in keep])
    gstart = np.concatenate([[0], np.cumsum([starts[m + 1] - starts[m] for m in keep])])
    one_way = MoveSet(moves.offsets[keep], moves.cost[keep], guards, gstart, moves.lattice)
    assert not reversible(one_way, turn_costs(one_way, 1.0, 0.5))


def test_only_an_exact_search_leaves_its_cells_for_the_way_back():
    """global_cells: the cells the opposite query may take reversed, left only by an exact
    search (the greedy and the variable-step variants' paths are not an optimum whose reverse
    is one; a re-plan for the range leaves none either, tested with the range's re-plans)."""
    grid = OccupancyGrid(np.zeros((12, 10, 1), bool))
    a, b = np.array([0.5, 0.5, 0.5]), np.array([10.5, 7.5, 0.5])
    assert plan(grid, a, b, "improved_astar").info["global_cells"] is not None
    for opts in ({"exact": False}, {"variable_step": True}):
        assert plan(grid, a, b, "improved_astar", **opts).info["global_cells"] is None, opts
