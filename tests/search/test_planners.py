"""theta_star, RDP, the potential fields and the hybrid; properties every planner must keep."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from constraints import Limits
from search import NoPathError, OccupancyGrid, algorithms, plan
from search.rdp import simplify

from .checks import assert_collision_free

ALL = ["astar", "improved_astar", "jps", "theta_star", "apf", "enhanced_apf", "hybrid"]


def test_every_design_name_is_registered():
    assert set(ALL) <= set(algorithms())


@pytest.mark.parametrize("seed", range(30))
def test_theta_star_never_longer_than_astar_and_every_segment_is_in_sight(seed, random_query):
    occ, s, t = random_query(900 + seed, [(30, 24, 1), (12, 10, 8)][seed % 2], 0.15 + 0.1 * (seed % 3))
    g = OccupancyGrid(occ, resolution=0.5)
    try:
        a = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar")
    except NoPathError:
        with pytest.raises(NoPathError):
            plan(g, g.cell_to_world(s), g.cell_to_world(t), "theta_star")
        return
    th = plan(g, g.cell_to_world(s), g.cell_to_world(t), "theta_star")
    assert th.length <= a.length + 1e-9
    for p, q in zip(th.path[:-1], th.path[1:]):
        assert g.line_of_sight(p, q)
    assert_collision_free(g, th.path)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), eps=st.floats(0.0, 3.0))
def test_rdp_keeps_ends_never_lengthens_and_only_free_chords(seed, eps, random_query):
    occ, s, t = random_query(seed, (25, 20, 1), 0.25)
    g = OccupancyGrid(occ)
    try:
        res = plan(g, g.cell_to_world(s), g.cell_to_world(t), "astar")
    except NoPathError:
        return
    out = simplify(g, res.path, eps)
    assert np.array_equal(out[0], res.path[0]) and np.array_equal(out[-1], res.path[-1])
    L = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()  # noqa: E731
    assert L(out) <= L(res.path) + 1e-9
    for p, q in zip(out[:-1], out[1:]):
        assert g.line_of_sight(p, q)
    # the kept points are a subsequence of the input
    idx = [int(np.flatnonzero((res.path == p).all(axis=1))[0]) for p in out]
    assert idx == sorted(idx)


def test_rdp_merges_collinear_points_and_respects_the_climb_bound():
    g = OccupancyGrid(np.zeros((20, 20, 10), bool))
    line = np.array([[0.5, 0.5, 0.5], [5.5, 0.5, 0.5], [10.5, 0.5, 0.5], [15.5, 0.5, 0.5]])
    assert len(simplify(g, line, 0.1)) == 2
    # up at 29 deg, then level and back: the chord would climb at 66 deg
    z1 = 0.5 + 8.0 * np.tan(np.radians(29))
    zig = np.array([[0.5, 0.5, 0.5], [8.5, 0.5, z1], [2.5, 0.5, z1]])
    assert len(simplify(g, zig, 10.0)) == 2
    assert len(simplify(g, zig, 10.0, gamma_max=np.radians(30))) == 3


def _u_trap():
    """60 x 60, a U open to the west; start inside it, goal beyond its closed east side."""
    occ = np.zeros((60, 60), bool)
    occ[32:34, 20:40] = True
    occ[14:34, 20:22] = True
    occ[14:34, 38:40] = True
    return OccupancyGrid(occ), (27.5, 30.5), (52.5, 30.5)


def test_apf_stalls_honestly_in_a_u_trap_and_enhanced_apf_escapes_it():
    g, s, t = _u_trap()
    with pytest.raises(NoPathError) as e:
        plan(g, s, t, "apf")
    assert e.value.status == "stalled" and "local minimum" in e.value.reason
    assert e.value.partial is not None and e.value.partial.status == "stalled"
    assert_collision_free(g, e.value.partial.path)
    res = plan(g, s, t, "enhanced_apf")
    assert np.allclose(res.path[0], (27.5, 30.5, 0.5)) and np.allclose(res.path[-1], (52.5, 30.5, 0.5))
    assert res.info["virtual_targets"] >= 1
    assert_collision_free(g, res.path)


@pytest.mark.parametrize("k", range(4))
def test_enhanced_apf_escapes_u_traps_in_every_orientation(k):
    g, s, t = _u_trap()
    occ = np.rot90(g.occupied[:, :, 0], k)
    rot = lambda p: np.array([[p[0], p[1]], [60 - p[1], p[0]], [60 - p[0], 60 - p[1]], [p[1], 60 - p[0]]][k])  # noqa: E731
    g2 = OccupancyGrid(occ)
    s2, t2 = rot(s), rot(t)
    res = plan(g2, s2, t2, "enhanced_apf")
    assert_collision_free(g2, res.path)
    assert np.allclose(res.path[-1][:2], t2)


def test_enhanced_apf_same_seed_same_path():
    g, s, t = _u_trap()
    for seed in (3, 4):
        a = plan(g, s, t, "enhanced_apf", seed=seed)
        b = plan(g, s, t, "enhanced_apf", seed=seed)
        assert np.array_equal(a.path, b.path)
        assert_collision_free(g, a.path)


def test_the_fields_memory_is_left_as_it_was_found():
    """One buffer holds the enhanced field's learned potential for every call: it is zero again
    after a search that learns (the U trap's virtual targets), so a search after another on
    another map gives the same path as one on its own (the oracle: a fresh buffer)."""
    import search.apf as apf

    g, s, t = _u_trap()
    a = plan(g, s, t, "enhanced_apf", seed=3)
    assert a.info["virtual_targets"] >= 1 and not apf._scratch.memory.any()
    other = OccupancyGrid(np.rot90(g.occupied[:, :, 0], 1))
    plan(other, (30.5, 27.5), (30.5, 52.5), "enhanced_apf")
    apf._scratch.memory = np.full(apf._scratch.memory.shape[0] * 2, 0.0)  # a larger buffer is read in its first cells
    b = plan(g, s, t, "enhanced_apf", seed=3)
    del apf._scratch.memory  # a fresh one
    c = plan(g, s, t, "enhanced_apf", seed=3)
    assert np.array_equal(a.path, b.path) and np.array_equal(a.path, c.path)


def test_fields_end_with_a_step_that_obeys_the_climb_bound():
    g = OccupancyGrid(np.zeros((12, 12, 6), bool))
    lim = Limits(h_min=0.5, h_max=5.5)
    for alg in ("apf", "enhanced_apf"):
        try:
            res = plan(g, (5.5, 5.5, 1.5), (5.5, 5.7, 2.2), alg, limits=lim)
        except NoPathError as e:
            assert e.status == "stalled"
            continue
        d = np.diff(res.path, axis=0)
        assert np.degrees(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1]))).max() <= 30 + 1e-6


def test_a_point_on_an_obstacle_face_is_rejected():
    occ = np.zeros((6, 6), bool)
    occ[0, :] = True
    g = OccupancyGrid(occ)
    for alg in ALL:
        with pytest.raises(ValueError, match="start .*boundary of an obstacle"):
            plan(g, (1.0, 0.5), (5.5, 5.5), alg)


def test_fields_keep_the_altitude_band_and_climb_bound_in_3d():
    occ = np.zeros((40, 12, 12), bool)
    occ[19:21, :, :5] = True  # a wall to climb over
    g = OccupancyGrid(occ)
    lim = Limits(h_min=0.5, h_max=8.0)  # the band is active: levels 8-11 are out of it
    for alg in ("enhanced_apf", "hybrid", "improved_astar"):
        res = plan(g, (3.5, 6.5, 1.5), (36.5, 6.5, 1.5), alg, limits=lim)
        assert res.path[:, 2].max() > 5.0  # it went over
        d = np.diff(res.path, axis=0)
        climb = np.degrees(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))
        assert climb.max() <= 30 + 1e-6, alg
        assert res.path[:, 2].min() >= 0.5 - 1e-9 and res.path[:, 2].max() <= 8.0 + 1e-9
        assert_collision_free(g, res.path)


@pytest.mark.parametrize("seed", range(12))
def test_every_planner_returns_collision_free_paths_from_start_to_goal(seed, random_query):
    occ, s, t = random_query(300 + seed, [(40, 30, 1), (14, 12, 6)][seed % 2], 0.2)
    g = OccupancyGrid(occ, resolution=2.0, origin=(10.0, -5.0, 0.0))
    rng = np.random.default_rng(seed)
    # off-centre points inside their cells, as users give them
    ps = g.cell_to_world(s) + rng.uniform(-0.8, 0.8, 3) * (1, 1, 0 if g.is_2d else 0.2)
    pt = g.cell_to_world(t) + rng.uniform(-0.8, 0.8, 3) * (1, 1, 0 if g.is_2d else 0.2)
    lim = Limits(h_min=0.0, h_max=12.0)
    reached = 0
    for alg in ALL:
        opts = {"limits": lim} if alg in ("improved_astar", "apf", "enhanced_apf", "hybrid") and not g.is_2d else {}
        try:
            res = plan(g, ps, pt, alg, **opts)
        except NoPathError:
            continue
        assert np.allclose(res.path[0][:2], ps[:2]) and np.allclose(res.path[-1][:2], pt[:2]), alg
        assert_collision_free(g, res.path)
        again = plan(g, ps, pt, alg, **opts)
        assert np.array_equal(res.path, again.path), alg
        reached += 1
    try:
        plan(g, ps, pt, "astar")
    except NoPathError:
        return
    # astar, jps, theta_star always; in 2-D improved_astar and hybrid too (in 3-D their gentle
    # climbs can find no room in 20 % clutter)
    assert reached >= (5 if g.is_2d else 3)


def test_warehouse_hybrid_is_smoother_than_astar_at_about_the_same_length(warehouse_world):
    from trajopt.metrics import path_metrics

    w = warehouse_world
    g = w.grid.inflate(1.1).layer(1.0)
    s, t = w.points["start"], w.points["goal"]
    a = path_metrics(plan(g, s, t, "astar").path)
    res = plan(g, s, t, "hybrid")
    h = path_metrics(res.path)
    assert h["C"] < a["C"] and h["A"] < a["A"]
    assert h["L"] <= 1.01 * a["L"]
    assert_collision_free(g, res.path)
    assert_collision_free(w.grid.inflate(1.1), res.path)  # and in the 3-D world it was cut from


def test_any_object_with_the_four_limits_serves_as_limits():
    """read_limits takes any object with h_min, h_max, gamma_max and range_max (not only
    constraints.Limits); the potential fields read the band from it too."""
    from types import SimpleNamespace

    grid = OccupancyGrid(np.zeros((12, 12, 6), bool))
    duck = SimpleNamespace(h_min=0.5, h_max=5.5, gamma_max=math.radians(30), range_max=15000.0)
    for alg in ("improved_astar", "hybrid", "enhanced_apf"):
        a = plan(grid, (0.5, 0.5, 0.5), (11.5, 11.5, 2.5), alg, limits=duck)
        b = plan(grid, (0.5, 0.5, 0.5), (11.5, 11.5, 2.5), alg, limits=Limits(h_min=0.5, h_max=5.5))
        assert np.array_equal(a.path, b.path), alg


def test_the_classic_field_flattens_a_steep_force_to_the_climb_bound():
    # just above a roof the repulsion points almost straight up; the classic field still takes
    # its steps, each no steeper than the climb bound (unflattened it took none)
    occ = np.zeros((40, 10, 8), bool)
    occ[:12, :, :2] = True  # a roof 2 cells high under the start
    g = OccupancyGrid(occ)
    lim = Limits(h_min=0.0, h_max=8.0, gamma_max_deg=30)
    try:
        path = plan(g, (6.5, 5.5, 2.3), (36.5, 5.5, 2.5), "apf", limits=lim).path
    except NoPathError as e:
        path = e.partial.path
    assert len(path) > 5
    d = np.diff(path, axis=0)
    assert (np.abs(d[:, 2]) <= np.tan(np.radians(30)) * np.hypot(d[:, 0], d[:, 1]) + 1e-9).all()
    assert_collision_free(g, path)


def test_the_field_refuses_a_point_that_is_not_a_finite_x_y_z():
    from constraints import InputError
    from search.apf import apf_path

    occ = np.zeros((30, 20, 1), bool)
    occ[10:12, 0:14, 0] = True
    g = OccupancyGrid(occ, resolution=1.0)
    assert apf_path(g, [2.5, 5.5, 0.5], [25.5, 5.5, 0.5], True)[1] == "success"
    for bad in ([2.5, np.nan, 0.5], [2.5, 5.5, 0.5, 1.0]):
        with pytest.raises(InputError):
            apf_path(g, bad, [25.5, 5.5, 0.5], True)
