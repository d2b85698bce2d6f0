"""plan_route on the warehouse: visits the points in order, keeps the clearance from the real
shelves and walls, and holds every bound on dense samples."""

import numpy as np
import pytest

from constraints import Limits, check, from_limits
from search import NoPathError
from trajopt import plan_route
from trajopt.timing import reference_duration


def test_warehouse_route_visits_the_points_and_keeps_clear(warehouse_world):
    w = warehouse_world
    lim = Limits()
    pts = [w.points["start"], [50.0, 50.0, 1.5], w.points["goal"]]
    tr = plan_route(w, pts, lim)
    assert np.allclose(tr.position(tr.knots[tr.route.visit]), pts, atol=1e-6)
    s = tr.sample(0.005)
    rep = check(s, from_limits(lim, boxes=w.boxes, corridor=tr.corridor, knots=tr.knots))
    assert rep.ok, rep
    assert rep["clearance"].worst >= lim.body_radius + lim.safety_distance
    assert tr.route.planning_time_s > 0 and len(tr.route.legs) == 2


def test_route_errors_name_the_point(warehouse_world):
    w = warehouse_world
    with pytest.raises(ValueError, match=r"waypoints\[1\] .*inside an obstacle"):
        plan_route(w, [w.points["start"], [20.0, 10.0, 1.0]])  # the middle of a shelf
    with pytest.raises(ValueError, match="planner.algorithm"):
        plan_route(w, [w.points["start"], w.points["goal"]], planner={"algorithm": "dijkstra"})


def test_unreachable_point_is_no_path():
    from search import OccupancyGrid
    from trajopt.worlds import Domain, World

    occ = np.zeros((20, 20, 5), bool)
    occ[10, :, :] = True  # a full wall
    world = World("walled", (Domain("world", OccupancyGrid(occ)),))
    with pytest.raises(NoPathError):
        plan_route(world, [[3.5, 3.5, 1.5], [16.5, 3.5, 1.5]], Limits())


def test_repeated_points_are_one_visit_and_2d_worlds_have_one_altitude(warehouse_world):
    from search import OccupancyGrid
    from trajopt.worlds import Domain, World

    w = warehouse_world
    tr = plan_route(w, [w.points["start"], w.points["start"], w.points["goal"]], Limits())
    assert tr.report.ok and len(tr.route.visit) == 2
    flat = World("flat", (Domain("world", OccupancyGrid(np.zeros((20, 20), bool))),))
    with pytest.raises(ValueError, match=r"waypoints\[1\]: a 2-D world has one altitude"):
        plan_route(flat, [[1.5, 1.5, 0.2], [10.5, 10.5, 0.8]], Limits(h_min=0.0, h_max=4.5))


def test_long_city_leg_is_timed_close_to_the_toppra_bound(city_world):
    # the retiming stretches each piece by what it needs, not the whole flight by the worst piece

    w = city_world
    lim = Limits(h_min=10.0, h_max=95.0)
    tr = plan_route(w, [w.points["D1"], w.points["D2"]], lim)
    assert tr.report.ok, tr.report
    # toppra's time-optimal profile along the QP's curve: measured 1.04 times it (the uniform
    # stretch of the input curve alone: 1.9)
    assert tr.duration <= 1.15 * reference_duration(tr, lim), tr.info["candidates"]


@pytest.mark.parametrize("algorithm", ["rrt_star", "informed_rrt_star"])
def test_sampling_planners_route_through_the_warehouse_and_every_bound_holds(algorithm, warehouse_world):
    pytest.importorskip("ompl")
    pts = [[5, 5, 1], [95, 95, 1]]
    tr = plan_route(warehouse_world, pts, planner={"algorithm": algorithm, "iterations": 3000, "seed": 0})
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position(tr.knots[tr.route.visit]), pts, atol=1e-6)
    assert tr.route.legs[0].algorithm == algorithm and tr.route.legs[0].nodes_expanded > 100


@pytest.mark.parametrize("algorithm", ["ga", "pso"])
def test_metaheuristics_route_through_the_warehouse_and_every_bound_holds(algorithm, warehouse_world):
    # a seed for which the swarm or population finds a feasible path in the 3-D warehouse (not
    # every seed does: then the route is NoPathError, which the search tests cover)
    pts = [[5, 5, 1], [95, 95, 1]]
    tr = plan_route(warehouse_world, pts, planner={"algorithm": algorithm, "seed": 2})
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position(tr.knots[tr.route.visit]), pts, atol=1e-6)
    assert tr.route.legs[0].nodes_expanded > 1000


def test_aco_routes_through_the_warehouse_and_every_bound_holds(warehouse_world):
    pts = [[5, 5, 1], [95, 95, 1]]
    tr = plan_route(warehouse_world, pts, planner={"algorithm": "aco", "seed": 0})
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position(tr.knots[tr.route.visit]), pts, atol=1e-6)
