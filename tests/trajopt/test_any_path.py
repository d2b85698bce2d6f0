"""Any planner's path through the optimiser: optimize(path, limits, world=...) builds the
corridor, repairs what another planner judged free at its own resolution, refuses what is not."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from constraints import InfeasibleError, Limits
from trajopt import optimize, worlds

ROOT = Path(__file__).resolve().parents[2]
LIM = Limits(h_min=0.5, h_max=4.5)


@pytest.fixture(scope="module")
def warehouse():
    return worlds.warehouse()


def test_a_path_that_clips_an_inflated_cell_is_repaired_and_flown(warehouse):
    # the shelf [14, 4, 26, 16]; 1.3 m from its corner (26, 16): clear of the real box by more
    # than the 1.1 m clearance, but through cells the 1 m inflated grid blocks
    corner = np.array([26.0, 16.0])
    p = corner + 1.3 * np.array([np.cos(np.radians(45)), np.sin(np.radians(45))])
    path = np.array([[20.0, 18.5, 1.0], [p[0], p[1], 1.0], [30.0, 8.0, 1.0]])
    dense = np.vstack([a + np.linspace(0, 1, 400)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:])])
    assert warehouse.obstacles.distance(dense).min() >= LIM.inflation_radius  # the other planner's path is clear
    grid = warehouse.grid.inflate(LIM.inflation_radius)
    assert not all(grid.line_of_sight(a, b) for a, b in zip(path[:-1], path[1:]))  # as given, not corridor-ready
    tr = optimize(path, LIM, world=warehouse)
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position([0.0, tr.duration]), path[[0, -1]], atol=1e-6)
    assert tr.report["clearance"].worst >= LIM.inflation_radius


def test_a_segment_through_a_shelf_is_refused_naming_it_and_its_clearance(warehouse):
    path = np.array([[10.0, 10.0, 1.0], [30.0, 10.0, 1.0], [30.0, 25.0, 1.0]])  # straight through [14, 26] x [4, 16]
    with pytest.raises(InfeasibleError) as e:
        optimize(path, LIM, world=warehouse)
    assert "path[0] -> path[1]" in str(e.value) and "0.00 m" in str(e.value) and e.value.failed == ["clearance"]


def test_a_point_too_near_a_shelf_is_refused(warehouse):
    with pytest.raises(InfeasibleError, match=r"path\[1\]"):
        optimize(np.array([[10.0, 20.0, 1.0], [14.5, 17.0, 1.0], [10.0, 25.0, 1.0]]), LIM, world=warehouse)


def test_a_world_and_a_corridor_are_one_too_many(warehouse):
    from constraints import InputError

    with pytest.raises(InputError, match="corridor"):
        optimize([[5, 5, 1], [10, 5, 1]], LIM, world=warehouse, corridor=np.zeros((1, 6)))


def test_the_ompl_example_flies_an_ompl_path_through_the_warehouse():
    pytest.importorskip("ompl")
    spec = importlib.util.spec_from_file_location("ompl_path", ROOT / "examples" / "ompl_path.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    tr = mod.main(["--seed", "3"])
    assert tr.report.ok, tr.report
    assert np.allclose(tr.position([0.0])[0], [5, 5, 1]) and np.allclose(tr.position([tr.duration])[0], [95, 95, 1])
