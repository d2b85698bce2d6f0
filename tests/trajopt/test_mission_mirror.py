"""A flight whose problem mirrors an earlier one's is that flight reversed (the descent, the way
back indoors): the mirror test on the problems, and the fallback to the flight's own
optimisation where the reversed curve breaks a bound on its own samples."""

from dataclasses import replace

import numpy as np
import pytest

import trajopt.mission.plan as plan
from constraints import Limits
from trajopt.mission import MissionOptions


@pytest.fixture(scope="module")
def columns(delivery_world):
    m = plan.validate(delivery_world, Limits(), MissionOptions(), None)
    _, ascent, descent, _ = plan.boundary_pieces(m)
    return m, ascent, descent


def test_the_descent_mirrors_the_ascent_and_nothing_else(columns):
    m, ascent, descent = columns
    up, down = plan.flight_problem(m, [ascent]), plan.flight_problem(m, [descent])
    assert down.mirrors(up) and up.mirrors(down) and not up.mirrors(up)
    corridor, leg = descent
    wider = corridor.boxes.copy()
    wider[0, 3] += 1.0
    assert not plan.flight_problem(m, [(replace(corridor, boxes=wider), leg)]).mirrors(up)
    moved = corridor.waypoints.copy()
    moved[-1, 2] += 0.5
    assert not plan.flight_problem(m, [(replace(corridor, waypoints=moved), leg)]).mirrors(up)
    # the same segments in another domain's band are another problem
    other = replace(m, options=replace(m.options, outdoor_band=(10.0, 90.0)))
    assert not plan.flight_problem(other, [descent]).mirrors(up)


def test_a_problem_that_differs_only_in_its_columns_knots_or_free_joints_is_no_mirror(columns):
    m, ascent, descent = columns
    up, down = plan.flight_problem(m, [ascent]), plan.flight_problem(m, [descent])
    for change in ({"exempt": []}, {"free": {1}}, {"ends": [0]}, {"kinds": ["indoor"]}):
        assert not replace(down, **change).mirrors(up), change
    assert replace(down).mirrors(up)


def test_a_mirrored_flight_is_checked_and_flown_on_its_own_where_the_check_fails(columns, monkeypatch):
    m, ascent, descent = columns
    up = plan.fly(m, [ascent], 0.02, "qp")
    down = plan.fly_mirrored(m, [descent], up, 0.02, "qp")
    assert down.trajectory.info["mirror_of"] == up.name and down.trajectory.report.ok
    assert down.name == "takeoff -> transition"
    assert down.trajectory.duration == pytest.approx(up.trajectory.duration, rel=1e-12)  # summed the other way
    assert np.array_equal(down.trajectory.knot_map, [0, down.trajectory.n_segments])
    # the report is the reversed curve's own, on its own samples: the same worst values to
    # within what a peak between samples can hide
    assert down.trajectory.report is not up.trajectory.report
    for name, c in up.trajectory.report.items():
        assert down.trajectory.report[name].worst == pytest.approx(c.worst, rel=5e-3, abs=1e-9), name

    real = plan.report_of

    def failing(traj, *args, **kw):
        rep, cons = real(traj, *args, **kw)
        rep["speed"] = replace(rep["speed"], worst=rep["speed"].limit * 2.0)
        return rep, cons

    monkeypatch.setattr(plan, "report_of", failing)
    own = plan.fly_mirrored(m, [descent], up, 0.02, "qp")
    assert "mirror_of" not in own.trajectory.info and own.trajectory.report.ok
    assert own.trajectory.duration == pytest.approx(up.trajectory.duration, rel=1e-6)
